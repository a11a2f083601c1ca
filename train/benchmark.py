"""The benchmark: experts against learned policies on the same seeds, with robustness sweeps
and statistics across runs.

Usage (console script ``legged-benchmark``)::

    legged-benchmark --output results/benchmark                      # experts, every env
    legged-benchmark --runs results/compare-*/runs/* --output results/benchmark

Policies per environment: the expert; the expert through the residual wrapper with a zero
residual (a sanity row that must equal the expert); and every training run given with
``--runs`` (its best model by evaluation, restored with its own normalization statistics),
grouped by mode (scratch, residual, ...). Run *r* of every policy plays the same episodes
(seeds ``r * episodes + j``), so all policies meet the same commands and the same pushes.
For the expert, a run is one block of those seeds.

Per episode: return, survival and time to fall, speed-tracking error (RMS after the
settling time, and steady-state), distance, body attitude RMS, cost of transport (actuator
work per weight per distance), peak actuator effort relative to its limit. Across runs:
mean and IQM with 95 % bootstrap intervals, and the probability of improvement over the
expert. Robustness: sweeps of pushes, body mass, ground friction, sensor noise and actuator
strength (:mod:`legged_envs.perturbations`), reported as success-rate curves and the push
impulse at which half of the episodes fall.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

import baselines
import legged_envs
from legged_envs.perturbations import PerturbationWrapper
from train import stats
from train.evaluate import gait_plot_module

SETTLING_TIME = 2.0
EXPERT, ZERO_RESIDUAL = "expert", "expert + zero residual"
METRICS = (
    ("return", "return", ""),
    ("survived", "survival rate", ""),
    ("time_to_fall", "time to fall or end", "s"),
    ("speed_error_rms", "speed error RMS", "m/s"),
    ("steady_state_speed_error", "steady-state speed error", "m/s"),
    ("distance", "distance", "m"),
    ("attitude_rms_deg", "attitude RMS", "deg"),
    ("cost_of_transport", "cost of transport", ""),
    ("peak_effort", "peak actuator effort / limit", ""),
)
#: robustness sweeps: name -> (wrapper keyword, levels, unit). Push levels are velocity
#: changes (m/s); the impulse is that times the robot's mass. Each curve also gets the
#: nominal condition as its point at NOMINAL_LEVEL.
DEFAULT_SWEEPS = {
    "push": ("push_impulse", [0.5, 1.0, 1.5], "m/s (impulse / mass)"),
    "body mass": ("mass_scale", [1.25], "x nominal"),
    "ground friction": ("friction_scale", [0.3], "x nominal"),
    "sensor noise": ("sensor_noise", [0.02], "std (obs units)"),
    "actuator strength": ("actuator_scale", [0.7], "x nominal"),
    "uneven ground": ("terrain_roughness", [0.015], "height std, m"),
}

NOMINAL_LEVEL = {
    "push_impulse": 0.0,
    "mass_scale": 1.0,
    "friction_scale": 1.0,
    "sensor_noise": 0.0,
    "actuator_scale": 1.0,
    "terrain_roughness": 0.0,
}


# ---------------------------------------------------------------- policies
@dataclass
class Policy:
    """A policy to benchmark: how to wrap the env, and how to act."""

    label: str
    group: str
    run_index: int
    env_id: str
    residual_scale: float | None = None
    append_expert_action: bool = False
    model: Any = None
    normalizer: Any = None
    env_kwargs: dict | None = None
    expert_kwargs: dict | None = None

    def make_env(self, perturbation: dict[str, Any], max_steps: int, render: bool = False) -> gym.Env:
        kwargs = dict(self.env_kwargs or {})
        if render:
            kwargs.update(render_mode="rgb_array", width=320, height=240)
        env = gym.make(self.env_id, max_episode_steps=max_steps, **kwargs)
        # the expert is designed from the nominal model, before any perturbation
        self._expert = baselines.make_expert(env) if self.group == EXPERT else None
        env = PerturbationWrapper(env, **perturbation)
        if self.residual_scale is not None:
            from baselines.residual import ResidualActionWrapper

            env = ResidualActionWrapper(env, scale=self.residual_scale, append_expert_action=self.append_expert_action)
        return env

    def reset(self) -> None:
        if self._expert is not None:
            self._expert.reset()

    def act(self, obs: np.ndarray, env: gym.Env) -> np.ndarray:
        if self.group == EXPERT:
            return self._expert.act(obs)
        if self.model is None:  # zero residual
            return np.zeros(env.action_space.shape)
        x = obs if self.normalizer is None else self.normalizer.normalize_obs(obs[None])[0]
        action, _ = self.model.predict(x, deterministic=True)
        return action


def expert_policies(env_id: str, n_runs: int, residual_scale: float = 0.3) -> list[Policy]:
    policies = [Policy(EXPERT, EXPERT, r, env_id) for r in range(n_runs)]
    policies += [Policy(ZERO_RESIDUAL, ZERO_RESIDUAL, r, env_id, residual_scale=residual_scale) for r in range(n_runs)]
    return policies


def trained_policies(run_dirs: list[Path], which: str = "best") -> list[Policy]:
    """One Policy per training run, grouped by (algorithm, mode)."""
    from train.train import find_vec_normalize, load_run, read_config

    policies, counters = [], {}
    for run_dir in sorted(run_dirs):
        cfg = read_config(run_dir)
        if cfg["hyperparams"].get("frame_stack"):
            raise ValueError(f"{run_dir}: frame-stacked runs are not supported by the benchmark")
        mode = "residual" if cfg["residual"] else "scratch"
        if cfg.get("bc_init"):
            mode += " + BC"
        group = f"{cfg['algo'].upper()} {mode}"
        model, venv = load_run(run_dir, which)
        key = (cfg["env_id"], group)
        counters[key] = counters.get(key, -1) + 1
        policies.append(
            Policy(
                label=f"{group} (seed {cfg['seed']})",
                group=group,
                run_index=counters[key],
                env_id=cfg["env_id"],
                residual_scale=cfg["residual_scale"] if cfg["residual"] else None,
                append_expert_action=bool(cfg.get("append_expert_action", False)),
                model=model,
                normalizer=find_vec_normalize(venv),
                env_kwargs=dict(cfg["env_kwargs"]),
            )
        )
    return policies


# ---------------------------------------------------------------- episodes
def actuator_limits(model) -> np.ndarray:
    """Largest force each actuator can exert: its force range, or for a motor ctrl x gear."""
    limits = np.where(
        model.actuator_forcelimited.astype(bool),
        np.abs(model.actuator_forcerange).max(axis=1),
        np.abs(model.actuator_ctrlrange).max(axis=1) * np.abs(model.actuator_gear[:, 0]),
    )
    return limits


def run_episode(policy: Policy, seed: int, perturbation: dict[str, Any], max_steps: int, trace=False):
    env = policy.make_env(perturbation, max_steps)
    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    policy.reset()
    limits = actuator_limits(base.model)
    mass = float(base.model.body_subtreemass[1])
    weight = mass * float(-base.model.opt.gravity[2])
    total, work, peak = 0.0, 0.0, 0.0
    speeds, commands, attitude, times = [], [], [], []
    recorded: dict[str, list] = {"obs": [], "action": []}
    x0 = base.data.qpos[0].item()
    fell, step = False, 0
    for step in range(1, max_steps + 1):
        action = policy.act(obs, env)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        work += info.get("actuator_work", 0.0)
        peak = max(peak, float(np.max(np.abs(base.data.actuator_force) / limits)))
        n_cmd = len(info["command"])
        speeds.append([info["x_velocity"], info.get("y_velocity", 0.0)][:n_cmd])
        commands.append(info["command"])
        attitude.append(info.get("pitch", 0.0) ** 2 + info.get("roll", 0.0) ** 2)
        times.append(step * base.dt)
        if trace:
            recorded["obs"].append(obs)
            recorded["action"].append(action)
            for key, value in info.items():
                if np.ndim(value) <= 1 and not isinstance(value, str | dict):
                    recorded.setdefault(key, []).append(value)
        if terminated:
            fell = True
            break
        if truncated:
            break
    distance = base.data.qpos[0].item() - x0
    env.close()
    t = np.asarray(times)
    error = np.asarray(speeds) - np.asarray(commands)
    settled = t > SETTLING_TIME
    half = t > t[-1] / 2
    metrics = {
        "seed": seed,
        "return": total,
        "survived": float(not fell),
        "time_to_fall": float(t[-1]),
        "termination_reason": info.get("termination_reason") if fell else None,
        "speed_error_rms": float(np.sqrt(np.mean(np.sum(error[settled] ** 2, axis=1)))) if settled.any() else np.nan,
        "steady_state_speed_error": float(np.linalg.norm(error[half].mean(axis=0))),
        "distance": distance,
        "attitude_rms_deg": float(np.degrees(np.sqrt(np.mean(np.asarray(attitude)[settled]))))
        if settled.any()
        else np.nan,
        "cost_of_transport": work / (weight * abs(distance)) if abs(distance) > 0.05 else np.nan,
        "peak_effort": peak,
        "command": np.asarray(commands[0]).tolist(),
    }
    if trace:
        rec = {k: np.asarray(v, dtype=np.float64) for k, v in recorded.items()}
        rec["time"] = t
        return metrics, rec
    return metrics


def episode_seeds(run_index: int, episodes: int) -> list[int]:
    return [run_index * episodes + j for j in range(episodes)]


def evaluate_condition(policies, perturbation, episodes, max_steps, progress, label):
    """Per-episode metrics of every policy under one perturbation."""
    results = {}
    for policy in policies:
        for seed in episode_seeds(policy.run_index, episodes):
            progress.set_postfix_str(f"{policy.env_id} {label} {policy.label} seed {seed}")
            metrics = run_episode(policy, seed, perturbation, max_steps)
            metrics["run"] = policy.run_index
            results.setdefault(policy.group, []).append(metrics)
            progress.update(1)
    return results


def run_scores(episodes: list[dict], key: str) -> np.ndarray:
    """Per-run score: the mean of ``key`` over the run's episodes (NaN episodes skipped)."""
    runs = sorted({e["run"] for e in episodes})
    scores = []
    for r in runs:
        values = [e[key] for e in episodes if e["run"] == r and e[key] is not None and np.isfinite(e[key])]
        scores.append(np.mean(values) if values else np.nan)
    return np.asarray(scores)


def summarize_group(episodes: list[dict]) -> dict[str, Any]:
    summary = {}
    for key, _, _ in METRICS:
        scores = run_scores(episodes, key)
        scores = scores[np.isfinite(scores)]
        if scores.size == 0:
            summary[key] = None
            continue
        mean = stats.bootstrap_interval(scores, np.mean)
        iqm = stats.bootstrap_interval(scores, stats.iqm)
        summary[key] = {"mean": mean, "iqm": iqm, "runs": int(scores.size)}
    return summary


# ---------------------------------------------------------------- report
def fmt(entry, digits=3) -> str:
    if entry is None:
        return "n/a"
    m, lo, hi = entry["mean"]
    return f"{m:.{digits}g} [{lo:.{digits}g}, {hi:.{digits}g}]"


def nominal_table(summaries: dict[str, dict]) -> str:
    keys = [k for k, _, _ in METRICS]
    header = "| policy | runs | " + " | ".join(f"{name}{f' ({u})' if u else ''}" for _, name, u in METRICS) + " |"
    lines = [header, "|" + "---|" * (len(keys) + 2)]
    for group, summary in summaries.items():
        runs = max((v["runs"] for v in summary.values() if v), default=0)
        lines.append(f"| {group} | {runs} | " + " | ".join(fmt(summary[k]) for k in keys) + " |")
    return "\n".join(lines)


def iqm_table(summaries: dict[str, dict]) -> str:
    lines = ["| policy | return IQM [95% CI] | speed error RMS IQM [95% CI] |", "|---|---|---|"]
    for group, summary in summaries.items():
        cells = []
        for key in ("return", "speed_error_rms"):
            entry = summary[key]
            cells.append("n/a" if entry is None else "{:.3g} [{:.3g}, {:.3g}]".format(*entry["iqm"]))
        lines.append(f"| {group} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def bar_chart(env_id, summaries, path: Path) -> None:
    keys = [
        ("return", "return"),
        ("speed_error_rms", "speed error RMS (m/s)"),
        ("cost_of_transport", "cost of transport"),
    ]
    fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 3.6))
    groups = list(summaries)
    for ax, (key, label) in zip(axes, keys, strict=True):
        for i, group in enumerate(groups):
            entry = summaries[group][key]
            if entry is None:
                continue
            m, lo, hi = entry["mean"]
            ax.bar(i, m, yerr=[[m - lo], [hi - m]], capsize=4, color=f"C{i}")
        expert = summaries.get(EXPERT, {}).get(key)
        if expert is not None:
            ax.axhline(expert["mean"][0], color="k", ls="--", lw=1, label="expert")
        ax.set_xticks(range(len(groups)), [g.replace(" + ", "\n+ ") for g in groups], fontsize=7)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{env_id}: mean over runs, 95% bootstrap intervals")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def robustness_plot(env_id, sweeps_result, path: Path) -> None:
    fig, axes = plt.subplots(1, len(sweeps_result), figsize=(3.6 * len(sweeps_result), 3.4), squeeze=False)
    for ax, (sweep, data) in zip(axes[0], sweeps_result.items(), strict=True):
        for i, (group, rates) in enumerate(data["success"].items()):
            ls = "--" if group == EXPERT else "-"
            ax.plot(data["levels"], rates, marker="o", ls=ls, color="k" if group == EXPERT else f"C{i}", label=group)
        ax.set_xlabel(f"{sweep} ({data['unit']})")
        ax.set_ylabel("success rate (no fall)")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{env_id}: robustness")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def learning_curves(env_id, run_dirs: list[Path], expert_return: float | None, path: Path) -> bool:
    """Evaluation return against steps and against wall-clock time, one line per run."""
    from train.train import read_config

    runs = [d for d in run_dirs if read_config(d)["env_id"] == env_id and (d / "evaluations.json").is_file()]
    if not runs:
        return False
    fig, (ax_steps, ax_time) = plt.subplots(1, 2, figsize=(11, 3.8))
    colors: dict[str, str] = {}
    for run in runs:
        cfg = read_config(run)
        group = f"{cfg['algo'].upper()} {'residual' if cfg['residual'] else 'scratch'}"
        color = colors.setdefault(group, f"C{len(colors)}")
        evals = json.loads((run / "evaluations.json").read_text())
        steps = [e["num_timesteps"] for e in evals]
        returns = [e["mean_reward"] for e in evals]
        label = group if group not in ax_steps.get_legend_handles_labels()[1] else None
        ax_steps.plot(steps, returns, color=color, label=label, alpha=0.8)
        eval_monitor = run / "monitor" / "eval_0.monitor.csv"
        if eval_monitor.is_file():
            rows = np.genfromtxt(eval_monitor, delimiter=",", skip_header=2, ndmin=2)
            if rows.size:
                # the monitor logs every evaluation episode; each evaluation ends a block
                per_eval = max(1, len(rows) // max(1, len(evals)))
                wall = rows[per_eval - 1 :: per_eval, 2][: len(returns)]
                ax_time.plot(wall / 60.0, returns[: len(wall)], color=color, alpha=0.8)
    for ax in (ax_steps, ax_time):
        if expert_return is not None:
            ax.axhline(expert_return, color="k", ls="--", lw=1, label="expert" if ax is ax_steps else None)
        ax.set_ylabel("evaluation return")
        ax.grid(alpha=0.3)
    ax_steps.set_xlabel("environment steps")
    ax_time.set_xlabel("wall-clock time (min)")
    ax_steps.legend(fontsize=8)
    fig.suptitle(f"{env_id}: learning curves (each line one training seed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def expert_return_over_training_episodes(env_id: str, seeds=(0, 1)) -> float:
    """The expert's mean return over episodes as long as the training evaluations' (the
    registered time limit), the reference line of the learning curves."""
    steps = gym.spec(env_id).max_episode_steps
    policy = Policy(EXPERT, EXPERT, 0, env_id)
    return float(np.mean([run_episode(policy, seed, {}, steps)["return"] for seed in seeds]))


def record_video(policy: Policy, path: Path, seconds: float) -> None:
    import imageio.v2 as imageio

    env = policy.make_env({}, max_steps=10**9, render=True)
    obs, _ = env.reset(seed=0)
    policy.reset()
    dt = env.unwrapped.dt
    every = max(1, round(1.0 / (25 * dt)))
    frames = []
    for step in range(int(seconds / dt)):
        obs, _, terminated, _, _ = env.step(policy.act(obs, env))
        if step % every == 0:
            frames.append(env.render())
        if terminated:
            break
    env.close()
    imageio.mimsave(path, frames, fps=25, macro_block_size=8)


# ---------------------------------------------------------------- main
def benchmark(args) -> dict[str, Any]:
    output: Path = args.output
    output.mkdir(parents=True, exist_ok=True)
    started = time.time()
    run_dirs = [Path(d) for d in args.runs]
    learned = trained_policies(run_dirs, args.which) if run_dirs else []
    results: dict[str, Any] = {"settings": {k: str(v) for k, v in vars(args).items()}, "environments": {}}
    report = [
        "# Benchmark: experts and learned policies",
        "",
        f"Produced by `{' '.join(['legged-benchmark', *sys.argv[1:]])}` in {{elapsed}} on this machine. "
        f"Runs per policy: {args.seeds}; episodes per run: {args.episodes}; episode length: "
        f"{args.seconds:g} s; tracking figures exclude the first {SETTLING_TIME:g} s. Cells: mean over runs "
        "[95% percentile-bootstrap interval over runs]. Run *r* of every policy plays the same "
        "episode seeds, so every policy meets the same commands and pushes.",
        "",
    ]
    sweeps = {name: DEFAULT_SWEEPS[name] for name in args.sweeps}
    for name, levels in args.levels.items():
        keyword, _, unit = sweeps[name]
        sweeps[name] = (keyword, levels, unit)
    for env_id in args.env:
        probe = gym.make(env_id).unwrapped
        dt, mass = probe.dt, float(probe.model.body_subtreemass[1])
        probe.close()
        max_steps = int(round(args.seconds / dt))
        policies = expert_policies(env_id, args.seeds) + [p for p in learned if p.env_id == env_id]
        # the zero-residual sanity row is checked on the nominal episodes only
        swept = [p for p in policies if p.group != ZERO_RESIDUAL]
        n_sweep_levels = sum(len(levels) for _, levels, _ in sweeps.values())
        total = (len(policies) + n_sweep_levels * len(swept)) * args.episodes
        progress = tqdm(total=total, desc=f"benchmark {env_id}", unit="episode")
        nominal = evaluate_condition(policies, {}, args.episodes, max_steps, progress, "nominal")
        summaries = {group: summarize_group(eps) for group, eps in nominal.items()}
        expert_runs = run_scores(nominal[EXPERT], "return")
        improvement = {
            group: stats.probability_of_improvement_interval(run_scores(eps, "return"), expert_runs)
            for group, eps in nominal.items()
            if group != EXPERT
        }
        zero_matches = [
            {k: v for k, v in a.items() if k != "run"} == {k: v for k, v in b.items() if k != "run"}
            for a, b in zip(nominal[EXPERT], nominal[ZERO_RESIDUAL], strict=True)
        ]
        sweep_results = {}
        for sweep, (keyword, levels, unit) in sweeps.items():
            success: dict[str, list[float]] = {}
            raw: dict[str, list] = {}
            for level in levels:
                perturbation = {keyword: level}
                if keyword == "push_impulse":  # one push at a random time, after the start
                    perturbation = {keyword: level * mass, "push_window": (SETTLING_TIME, args.seconds - 1.0)}
                condition = evaluate_condition(
                    swept, perturbation, args.episodes, max_steps, progress, f"{sweep}={level:g}"
                )
                for group, eps in condition.items():
                    success.setdefault(group, []).append(float(np.mean([e["survived"] for e in eps])))
                    raw.setdefault(group, []).append(eps)
            # the nominal episodes are the curve's point at the nominal level
            nominal_level = NOMINAL_LEVEL[keyword]
            order = np.argsort([*levels, nominal_level], kind="stable")
            levels = [[*levels, nominal_level][i] for i in order]
            for group, eps in nominal.items():
                if group not in success:
                    continue
                rates = [*success[group], float(np.mean([e["survived"] for e in eps]))]
                success[group] = [rates[i] for i in order]
            sweep_results[sweep] = {"keyword": keyword, "levels": list(levels), "unit": unit, "success": success}
            results.setdefault("sweeps_raw", {}).setdefault(env_id, {})[sweep] = raw
        progress.close()

        env_out = {"summary": summaries, "episodes": nominal, "robustness": sweep_results}
        env_out["probability_of_improvement_over_expert"] = improvement
        env_out["zero_residual_equals_expert"] = all(zero_matches)
        results["environments"][env_id] = env_out

        report += [
            f"## {env_id}",
            "",
            nominal_table(summaries),
            "",
            "Interquartile mean:",
            "",
            iqm_table(summaries),
            "",
        ]
        report.append(
            "Zero-residual sanity row equals the expert episode for episode: "
            + ("**yes**" if all(zero_matches) else "**NO**")
        )
        report.append("")
        if improvement:
            report += ["Probability that a run of the policy beats a run of the expert on return:", ""]
            report += [f"- {g}: {p:.2f} [{lo:.2f}, {hi:.2f}]" for g, (p, lo, hi) in improvement.items()]
            report.append("")
        bar_chart(env_id, summaries, output / f"{env_id}_bars.png")
        report += [f"![bars]({env_id}_bars.png)", ""]
        if sweep_results:
            robustness_plot(env_id, sweep_results, output / f"{env_id}_robustness.png")
            report += ["Robustness (success rate = share of episodes without a fall):", ""]
            for sweep, data in sweep_results.items():
                header = f"| {sweep} ({data['unit']}) | " + " | ".join(f"{lv:g}" for lv in data["levels"]) + " |"
                report += [header, "|" + "---|" * (len(data["levels"]) + 1)]
                report += [
                    f"| {g} | " + " | ".join(f"{r:.2f}" for r in rates) + " |" for g, rates in data["success"].items()
                ]
                if data["keyword"] == "push_impulse":
                    report.append("")
                    for g, rates in data["success"].items():
                        level = stats.half_failure_level(data["levels"], rates)
                        if np.isfinite(level):
                            report.append(
                                f"- {g}: half the episodes fall at a push of {level * mass:.1f} N s ({level:.2f} m/s)"
                            )
                        else:
                            report.append(f"- {g}: more than half the episodes survive every push tried")
                report.append("")
            report += [f"![robustness]({env_id}_robustness.png)", ""]
        if run_dirs:
            expert_return = expert_return_over_training_episodes(env_id)
        if run_dirs and learning_curves(env_id, run_dirs, expert_return, output / f"{env_id}_learning.png"):
            report += [f"![learning curves]({env_id}_learning.png)", ""]
        module = gait_plot_module(env_id)
        for policy in [p for p in policies if p.run_index == 0 and p.group != ZERO_RESIDUAL]:
            _, trace = run_episode(policy, 0, {}, max_steps, trace=True)
            tag = policy.group.replace(" ", "_").replace("+", "")
            if module is not None:
                module.plot_gait(trace, output / f"{env_id}_{tag}_gait.png")
                report += [f"Gait of {policy.group}: ![gait]({env_id}_{tag}_gait.png)", ""]
            if args.video_seconds > 0:
                record_video(policy, output / f"{env_id}_{tag}.mp4", args.video_seconds)
                report += [f"Video of {policy.group}: [{env_id}_{tag}.mp4]({env_id}_{tag}.mp4)", ""]
        if module is not None and hasattr(module, "report_section") and args.extra:
            report += [module.report_section(output), ""]
    elapsed = f"{(time.time() - started) / 60:.1f} min"
    (output / "report.md").write_text("\n".join(report).replace("{elapsed}", elapsed) + "\n")
    tmp = output / "results.json.tmp"
    tmp.write_text(json.dumps(results, indent=1, default=float))
    tmp.replace(output / "results.json")
    print(f"report: {output / 'report.md'}  ({elapsed})")
    return results


def parse_args(argv=None):
    parser = argparse.ArgumentParser(prog="legged-benchmark", description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", nargs="+", default=list(legged_envs.ENV_IDS))
    parser.add_argument("--runs", nargs="*", default=[], help="training run directories (from legged-train)")
    parser.add_argument("--which", default="best", choices=["best", "final", "latest"])
    parser.add_argument("--seeds", type=int, default=3, help="runs per policy (expert: seed blocks)")
    parser.add_argument("--episodes", type=int, default=2, help="episodes per run")
    parser.add_argument("--seconds", type=float, default=5.0, help="episode length")
    parser.add_argument("--sweeps", nargs="*", default=list(DEFAULT_SWEEPS), choices=list(DEFAULT_SWEEPS))
    parser.add_argument(
        "--levels",
        nargs="*",
        default=[],
        metavar="SWEEP=V1,V2",
        help='levels of a sweep instead of its default, e.g. "body mass=0.8,1.2,1.4" (push: m/s)',
    )
    parser.add_argument("--video-seconds", type=float, default=3.0, help="0 disables videos")
    parser.add_argument(
        "--extra", action="store_true", help="add per-robot sections (RabbitRun: constraint table, Poincaré map)"
    )
    parser.add_argument("--output", type=Path, default=Path("results/benchmark"))
    args = parser.parse_args(argv)
    unknown = [e for e in args.env if e not in legged_envs.ENV_IDS]
    if unknown:
        parser.error(f"unknown environment id(s) {unknown}; registered: {list(legged_envs.ENV_IDS)}")
    for run in args.runs:
        if not (Path(run) / "config.yml").is_file():
            parser.error(f"{run!r} is not a training run directory (no config.yml)")
    levels = {}
    for item in args.levels:
        name, _, values = item.partition("=")
        if name not in args.sweeps:
            parser.error(f"--levels: unknown or unselected sweep {name!r}; sweeps: {args.sweeps}")
        try:
            levels[name] = sorted(float(v) for v in values.split(","))
        except ValueError:
            parser.error(f"--levels: {item!r} is not SWEEP=V1,V2,... with numbers")
    args.levels = levels
    if args.seeds < 1 or args.episodes < 1:
        parser.error("--seeds and --episodes must be at least 1")
    if args.seconds <= SETTLING_TIME:
        parser.error(f"--seconds must exceed the settling time of {SETTLING_TIME:g} s")
    return args


def main(argv=None) -> int:
    benchmark(parse_args(argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
