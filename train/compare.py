"""compare: scratch vs residual (vs BC-init) PPO on one environment, several seeds, vs the expert.

::

    python -m train.compare --env RaibertHopper-v0 --timesteps 100000 --seeds 0 1 2
    python -m train.compare --env RaibertHopper-v0 --timesteps 100000 --modes scratch residual bc

Each (mode, seed) is one ``legged-train`` run under ``<output>/runs/<mode>-seed<N>`` (at most
two at a time: ``--jobs 1|2``). The recipe is resumable: finished runs are skipped, interrupted
ones continue from their last checkpoint (``--resume``). Then it evaluates the expert on the
same evaluation episodes, optionally measures training throughput alone (``--throughput-steps``:
plain PPO vs PPO with the expert in the loop, one run each, nothing else of this recipe
running), and writes ``summary.json``, ``summary.md`` and ``curves.png`` (evaluation return vs
steps, mean and range over seeds, the expert's score as a horizontal line).

With ``--benchmark`` it ends with :mod:`train.benchmark`'s report of these runs against the
expert on common seeds (``<output>/benchmark/report.md``), so one command goes from nothing to
the report.

Modes: ``scratch`` (plain PPO), ``residual`` (``--residual``), ``bc`` (scratch + ``--bc-init``),
``residual-bc`` (both).
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.fileio import atomic_write_json, atomic_write_text
from train import runs
from train.usage import DefaultsHelpFormatter, UsageError, report, require_train_extra

MODES = {
    "scratch": [],
    "residual": ["--residual"],
    "bc": ["--bc-init"],
    "residual-bc": ["--residual", "--bc-init"],
}


def train_command(args, mode: str, seed: int, run_dir: Path) -> list[str] | None:
    state = runs.run_state(run_dir, args.timesteps)
    base = [sys.executable, "-m", "train.train", "--no-progress-bar", "--threads", "1"]
    if state == "finished":
        return None
    if state == "resumable":
        return [*base, "--resume", str(run_dir), "--timesteps", str(args.timesteps)]
    if run_dir.exists():  # started but killed before its first checkpoint: start again
        shutil.rmtree(run_dir)
    cmd = [
        *base,
        "--env",
        args.env,
        "--algo",
        args.algo,
        "--seed",
        str(seed),
        "--timesteps",
        str(args.timesteps),
    ]
    cmd += [
        "--output",
        str(run_dir),
        "--eval-freq",
        str(args.eval_freq),
        "--eval-episodes",
        str(args.eval_episodes),
    ]
    cmd += ["--save-freq", str(args.save_freq), *MODES[mode]]
    if mode.startswith("residual") and args.residual_scale is not None:
        cmd += ["--residual-scale", str(args.residual_scale)]
    for item in args.set:
        cmd += ["--set", item]
    return cmd


def run_all(jobs: list[tuple[str, list[str], Path]], max_parallel: int) -> None:
    running: list[tuple[str, subprocess.Popen, Any]] = []
    pending = list(jobs)
    while pending or running:
        while pending and len(running) < max_parallel:
            name, cmd, log = pending.pop(0)
            log.parent.mkdir(parents=True, exist_ok=True)
            fh = open(log, "a")
            fh.write(f"\n$ {' '.join(cmd)}\n")
            fh.flush()
            print(f"[compare] start {name}", flush=True)
            running.append((name, subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT), fh))
        time.sleep(2)
        for item in list(running):
            name, proc, fh = item
            if proc.poll() is not None:
                fh.close()
                running.remove(item)
                status = "done" if proc.returncode == 0 else f"FAILED (exit {proc.returncode}, see log)"
                print(f"[compare] {name}: {status}", flush=True)


def expert_score(env_id: str, n_episodes: int, seed: int, env_kwargs: dict | None = None) -> dict[str, float]:
    """The expert on the evaluation episodes of the runs (eval env seed = run seed + 10000)."""
    import gymnasium as gym
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from train.experiment import EVAL_SEED_OFFSET
    from train.expert_policy import ExpertPolicy

    venv = DummyVecEnv([lambda: Monitor(gym.make(env_id, **(env_kwargs or {})))])
    venv.seed(seed + EVAL_SEED_OFFSET)
    rewards, lengths = evaluate_policy(
        ExpertPolicy(venv), venv, n_eval_episodes=n_episodes, return_episode_rewards=True
    )
    venv.close()
    return {
        "mean": float(np.mean(rewards)),
        "std": float(np.std(rewards)),
        "mean_length": float(np.mean(lengths)),
    }


def load_curve(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(steps, mean evaluation return) of a run's evaluations; empty arrays if it has none."""
    ev = runs.read_evaluations(run_dir)
    return np.array([e["num_timesteps"] for e in ev], dtype=int), np.array([e["mean_reward"] for e in ev])


def summarize(args, out: Path, expert: dict, throughput: dict | None) -> dict[str, Any]:
    result: dict[str, Any] = {
        "env": args.env,
        "algo": args.algo,
        "timesteps": args.timesteps,
        "seeds": args.seeds,
        "eval": {"freq": args.eval_freq, "episodes": args.eval_episodes},
        "expert": expert,
        "modes": {},
        "throughput_alone": throughput,
    }
    for mode in args.modes:
        per_seed = {}
        for seed in args.seeds:
            run_dir = out / "runs" / f"{mode}-seed{seed}"
            steps, rewards = load_curve(run_dir)
            summary = runs.read_manifest(run_dir).get("summary") or {}
            per_seed[seed] = {
                "finished": runs.run_state(run_dir, args.timesteps) == "finished",
                "final_eval": float(rewards[-1]) if len(rewards) else None,
                "best_eval": float(rewards.max()) if len(rewards) else None,
                "steps_per_second": summary.get("steps_per_second"),
                "curve": {"steps": steps.tolist(), "mean_reward": rewards.tolist()},
            }
        finals = [s["final_eval"] for s in per_seed.values() if s["final_eval"] is not None]
        bests = [s["best_eval"] for s in per_seed.values() if s["best_eval"] is not None]
        sps = [s["steps_per_second"] for s in per_seed.values() if s["steps_per_second"]]
        result["modes"][mode] = {
            "final_eval_mean": float(np.mean(finals)) if finals else None,
            "final_eval_std": float(np.std(finals)) if finals else None,
            "best_eval_mean": float(np.mean(bests)) if bests else None,
            "steps_per_second_mean": float(np.mean(sps)) if sps else None,
            "seeds": per_seed,
        }
    return result


def plot(result: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for mode, data in result["modes"].items():
        curves = [s["curve"] for s in data["seeds"].values() if s["curve"]["steps"]]
        if not curves:
            continue
        n = min(len(c["steps"]) for c in curves)
        steps = np.array(curves[0]["steps"][:n])
        r = np.array([c["mean_reward"][:n] for c in curves])
        (line,) = ax.plot(steps, r.mean(0), label=f"{mode} (n={len(curves)})")
        ax.fill_between(steps, r.min(0), r.max(0), color=line.get_color(), alpha=0.2)
    ax.axhline(result["expert"]["mean"], color="k", ls="--", label="expert")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"evaluation return ({result['eval']['episodes']} episodes)")
    ax.set_title(f"{result['algo'].upper()} on {result['env']}: mean and range over seeds")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown(result: dict[str, Any]) -> str:
    e = result["expert"]
    lines = [
        f"# {result['algo'].upper()} on {result['env']}, {result['timesteps']} steps, seeds {result['seeds']}",
        "",
        f"Expert: {e['mean']:.1f} ± {e['std']:.1f} (episode length {e['mean_length']:.0f})",
        "",
        "| mode | final eval (mean ± std over seeds) | best eval (mean) | steps/s (mean, runs in parallel) |",
        "|---|---|---|---|",
    ]
    for mode, d in result["modes"].items():
        fe = "n/a" if d["final_eval_mean"] is None else f"{d['final_eval_mean']:.1f} ± {d['final_eval_std']:.1f}"
        be = "n/a" if d["best_eval_mean"] is None else f"{d['best_eval_mean']:.1f}"
        sp = "n/a" if d["steps_per_second_mean"] is None else f"{d['steps_per_second_mean']:.0f}"
        lines.append(f"| {mode} | {fe} | {be} | {sp} |")
    t = result.get("throughput_alone")
    if t:
        lines += ["", f"Throughput alone ({t['steps']} steps each, one run at a time):"]
        for mode, sps in t["steps_per_second"].items():
            lines.append(f"- {mode}: {sps} steps/s")
    return "\n".join(lines) + "\n"


def measure_throughput(args, out: Path) -> dict[str, Any]:
    """One plain-PPO and one residual-PPO run alone, eval off: steps/s with the expert in the loop."""
    result = {"steps": args.throughput_steps, "steps_per_second": {}}
    for mode in ("scratch", "residual"):
        run_dir = out / "throughput" / mode
        if runs.run_state(run_dir, args.throughput_steps) != "finished":
            if run_dir.exists():
                shutil.rmtree(run_dir)
            cmd = [
                sys.executable,
                "-m",
                "train.train",
                "--no-progress-bar",
                "--threads",
                "1",
                "--env",
                args.env,
            ]
            cmd += ["--algo", args.algo, "--timesteps", str(args.throughput_steps), "--eval-freq", "0"]
            cmd += ["--save-freq", "0", "--output", str(run_dir), *MODES[mode]]
            for item in args.set:
                cmd += ["--set", item]
            run_all([(f"throughput-{mode}", cmd, out / "logs" / f"throughput-{mode}.log")], 1)
        result["steps_per_second"][mode] = runs.read_manifest(run_dir)["summary"]["steps_per_second"]
    return result


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m train.compare",
        description=__doc__.split("\n")[0],
        formatter_class=DefaultsHelpFormatter,
    )
    p.add_argument("--env", default="RaibertHopper-v0", help="environment id")
    p.add_argument("--algo", default="ppo", help="algorithm of every run")
    p.add_argument("--timesteps", type=int, default=100_000, help="environment steps per run")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds (a list)")
    p.add_argument("--modes", nargs="+", default=["scratch", "residual"], choices=sorted(MODES), help="run modes")
    p.add_argument("--residual-scale", type=float, default=None, help="residual scale (default: the hyperparameters')")
    p.add_argument("--eval-freq", type=int, default=10_000, help="evaluate every N steps")
    p.add_argument("--eval-episodes", type=int, default=5, help="episodes per evaluation")
    p.add_argument("--save-freq", type=int, default=20_000, help="checkpoint every N steps")
    p.add_argument("--jobs", type=int, default=2, choices=(1, 2), help="training processes at once (max 2)")
    p.add_argument("--throughput-steps", type=int, default=0, help="also measure steps/s alone (0: skip)")
    p.add_argument("--expert-episodes", type=int, default=10, help="evaluation episodes of the expert")
    p.add_argument("--set", action="append", default=[], metavar="key=value", help="hyperparameter override")
    p.add_argument("--output", default=None, help="output folder (default: results/compare-<env>-<algo>-<timesteps>)")
    p.add_argument("--report-only", action="store_true", help="summarize what exists, train nothing")
    p.add_argument(
        "--benchmark",
        action="store_true",
        help="end with the benchmark report of these runs against the expert in <output>/benchmark",
    )
    p.add_argument("--benchmark-args", default="", help="extra legged-benchmark arguments, e.g. '--episodes 2'")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    try:
        require_train_extra("train.compare")
    except UsageError as exc:
        return report("train.compare", exc)
    out = Path(args.output or f"results/compare-{args.env}-{args.algo}-{args.timesteps}")
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "command.txt", "a") as f:
        f.write(shlex.join(["python", "-m", "train.compare", *argv]) + "\n")

    jobs = []
    for seed in [] if args.report_only else args.seeds:
        for mode in args.modes:
            run_dir = out / "runs" / f"{mode}-seed{seed}"
            cmd = train_command(args, mode, seed, run_dir)
            if cmd is None:
                print(f"[compare] {mode}-seed{seed}: finished, skipped")
            else:
                jobs.append((f"{mode}-seed{seed}", cmd, out / "logs" / f"{mode}-seed{seed}.log"))
    run_all(jobs, args.jobs)
    expert = expert_score(args.env, args.expert_episodes, args.seeds[0])
    throughput = None
    if args.throughput_steps > 0 and not args.report_only:
        throughput = measure_throughput(args, out)
    elif all(runs.run_state(out / "throughput" / m, 1) == "finished" for m in ("scratch", "residual")):
        throughput = {"steps": None, "steps_per_second": {}}  # measured earlier: report it
        for m in ("scratch", "residual"):
            summary = runs.read_manifest(out / "throughput" / m)["summary"]
            throughput["steps"] = summary["num_timesteps"]
            throughput["steps_per_second"][m] = summary["steps_per_second"]
    result = summarize(args, out, expert, throughput)
    atomic_write_json(out / "summary.json", result, sort_keys=False)
    atomic_write_text(out / "summary.md", markdown(result))
    plot(result, out / "curves.png")
    print(markdown(result))
    print(f"[compare] results in {out}/ (summary.md, summary.json, curves.png)")
    if args.benchmark:
        from train import benchmark

        run_dirs = sorted(str(d) for d in (out / "runs").iterdir() if runs.is_run_dir(d))
        benchmark.main(
            [
                "--env",
                args.env,
                "--runs",
                *run_dirs,
                "--output",
                str(out / "benchmark"),
                *shlex.split(args.benchmark_args),
            ]
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
