"""legged-compare: scratch, residual and BC-init runs of one algorithm on one id against its expert.

A ``legged-sweep`` preset::

    legged-compare --env RaibertHopper-v0 --timesteps 100000 --seeds 0 1 2
    legged-compare --env RaibertHopper-v0 --timesteps 100000 --modes scratch residual bc
    legged-compare --env QuadTrot-v0 --timesteps 300000 --address HEAD:6379 --output /shared/compare

The runs are the ``legged-sweep`` grid of ``--env``, ``--algo``, ``--modes`` and ``--seeds``
(:mod:`legged_envs.train.sweep`): one ``legged-train`` run directory each in
``<output>/runs/<env>-<algo>-<mode>-seed<N>``, trained as Ray tasks on a local Ray (``--num-cpus``
of this machine's cores, all by default), on the cluster at ``--address``, or one after another
in this process (``--serial``); finished runs are skipped, interrupted ones resume from their last
checkpoint. Then the expert plays the same evaluation episodes, ``--throughput-steps`` optionally
measures training throughput alone (plain PPO vs PPO with the expert in the loop, one run each,
one after the other in this process, nothing else of this recipe running), and ``summary.json``,
``summary.md`` and ``curves.png`` (evaluation return vs steps, mean and range over seeds, the
expert's score as a horizontal line) are written.

With ``--benchmark`` it ends with :mod:`legged_envs.train.benchmark`'s report of these runs against the
expert on common seeds (``<output>/benchmark/report.md``), so one command goes from nothing to
the report.

Modes: ``scratch`` (plain), ``residual`` (``--residual``), ``bc`` (scratch + ``--bc-init``),
``residual-bc`` (both).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.fileio import atomic_write_json, atomic_write_text
from legged_envs.train import runs, sweep
from legged_envs.train.cluster import SerialExecutor
from legged_envs.train.usage import DefaultsHelpFormatter, UsageError, report, require_train_extra

PROG = "legged_envs.train.compare"
#: mode -> the legged-sweep flag of that variant (the mode is the variant's name in the run directory)
MODES = {"scratch": "--scratch", "residual": "--residual", "bc": "--bc-init", "residual-bc": "--residual-bc"}


def sweep_argv(args, output: Path, **changes: Any) -> list[str]:
    """The ``legged-sweep`` command line of the comparison (``changes``: other modes, seeds,
    timesteps, eval_freq or save_freq than the command line's)."""
    a = {**vars(args), **changes}
    argv = ["--env", a["env"], "--algo", a["algo"], *(MODES[m] for m in a["modes"]), "--timesteps", str(a["timesteps"])]
    argv += ["--eval-freq", str(a["eval_freq"]), "--eval-episodes", str(a["eval_episodes"])]
    argv += ["--save-freq", str(a["save_freq"]), "--output", str(output)]
    if a["residual_scale"] is not None:
        argv += ["--residual-scale", str(a["residual_scale"])]
    for item in a["set"]:
        argv += ["--set", item]
    return [*argv, "--seeds", *map(str, a["seeds"])]


def run_dirs(args, out: Path) -> dict[tuple[str, int], Path]:
    """The run directory of every (mode, seed) of the comparison."""
    specs = {s.name: s for s in sweep.grid(sweep.build_parser().parse_args(sweep_argv(args, out)), out)}
    names = {(m, seed): sweep.run_name(args.env, args.algo, m, seed) for m in args.modes for seed in args.seeds}
    return {key: Path(specs[name].run_dir) for key, name in names.items()}


def expert_score(env_id: str, n_episodes: int, seed: int, env_kwargs: dict | None = None) -> dict[str, float]:
    """The expert on the evaluation episodes of the runs of ``seed`` (:mod:`legged_envs.train.evaluation`)."""
    from legged_envs.train.evaluation import reference_returns

    rewards = reference_returns(env_id, dict(env_kwargs or {}), seed, n_episodes, "expert")
    return {"mean": float(np.mean(rewards)), "std": float(np.std(rewards))}


def load_curve(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(steps, mean evaluation return) of a run's evaluations; empty arrays if it has none."""
    ev = runs.read_evaluations(run_dir)
    return np.array([e["num_timesteps"] for e in ev], dtype=int), np.array([e["mean_reward"] for e in ev])


def summarize(args, dirs: dict[tuple[str, int], Path], expert: dict, throughput: dict | None) -> dict[str, Any]:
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
            run_dir = dirs[mode, seed]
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
        marker = "o" if len(steps) < 10 else None  # one or a few evaluations: a line alone would not show
        (line,) = ax.plot(steps, r.mean(0), marker=marker, label=f"{mode} (n={len(curves)})")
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
        f"Expert: {e['mean']:.1f} ± {e['std']:.1f}",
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
    """One plain and one residual run alone, evaluation off: steps/s with the expert in the loop."""
    out = out / "throughput"
    argv = sweep_argv(args, out, modes=["scratch", "residual"], seeds=args.seeds[:1], timesteps=args.throughput_steps)
    specs = sweep.grid(sweep.build_parser().parse_args([*argv, "--eval-freq", "0", "--save-freq", "0"]), out)
    _, failures = sweep.run_grid(specs, SerialExecutor())
    if failures:
        raise UsageError(f"throughput runs failed: {failures[0]}")
    return {
        "steps": args.throughput_steps,
        "steps_per_second": {
            mode: runs.read_manifest(spec.run_dir)["summary"]["steps_per_second"]
            for mode, spec in zip(("scratch", "residual"), specs, strict=True)
        },
    }


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="legged-compare",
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
    p.add_argument("--address", help="Ray cluster address HOST:PORT (default: RAY_ADDRESS, else a local Ray)")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray, runs at once (default: all)")
    p.add_argument("--serial", action="store_true", help="train one run after another in this process, without Ray")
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
        require_train_extra(PROG)
        if args.throughput_steps < 0:
            raise UsageError(f"--throughput-steps must be >= 0, got {args.throughput_steps}")
        out = Path(args.output or f"results/compare-{args.env}-{args.algo}-{args.timesteps}").resolve()
        dirs = run_dirs(args, out)
    except UsageError as exc:
        return report(PROG, exc)
    code = 0
    if not args.report_only:
        where = ["--serial"] if args.serial else ["--address", args.address] if args.address else []
        where += [] if args.num_cpus is None else ["--num-cpus", str(args.num_cpus)]
        code = sweep.main([*where, *sweep_argv(args, out)])
        if code == 2:  # the sweep has said what was wrong
            return code
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "command.txt", "a") as f:
        f.write(shlex.join(["python", "-m", PROG, *argv]) + "\n")
    expert = expert_score(args.env, args.expert_episodes, args.seeds[0])
    throughput = None
    try:
        if args.throughput_steps > 0 and not args.report_only:
            throughput = measure_throughput(args, out)
    except UsageError as exc:
        return report(PROG, exc)
    result = summarize(args, dirs, expert, throughput)
    atomic_write_json(out / "summary.json", result, sort_keys=False)
    atomic_write_text(out / "summary.md", markdown(result))
    plot(result, out / "curves.png")
    print(markdown(result))
    print(f"[compare] results in {out}/ (summary.md, summary.json, curves.png)")
    if args.benchmark:
        from legged_envs.train import benchmark

        done = [str(d) for d in dirs.values() if runs.is_run_dir(d)]
        bench = ["--env", args.env, "--runs", *done, "--output", str(out / "benchmark")]
        code = max(code, benchmark.main([*bench, *shlex.split(args.benchmark_args)]) or 0)
    return code


if __name__ == "__main__":
    sys.exit(main())
