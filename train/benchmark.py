"""The benchmark: experts against learned policies on the same seeds, with robustness sweeps
and statistics across runs.

Usage (console script ``legged-benchmark``)::

    legged-benchmark --output results/benchmark                      # experts, every env
    legged-benchmark --runs results/compare-*/runs/* --output results/benchmark
    legged-benchmark --report-from results/benchmark/results.json    # re-render, run nothing
    legged-benchmark --runs results/sweep/runs/* --ray HEAD:6379     # episodes as Ray tasks
    legged-benchmark --merge a/results.json b/results.json --output results/benchmark  # pieces, one report

Every episode depends only on its policy and seed, so the episodes run one after another here or,
with ``--ray [ADDRESS]``, as Ray tasks (:mod:`legged_envs.train.cluster`) with the same numbers bit for bit.

Policies per environment: the expert; the expert through the residual wrapper with a zero
residual (a sanity row that must equal the expert); and every training run given with
``--runs`` (its best model by evaluation, restored with its own normalization statistics),
grouped by mode (scratch, residual, ...). ``--seeds`` lists seed blocks: run *r* of every
policy plays block ``b = seeds[r]``, the episodes with seeds ``b * episodes + j``, so all
policies meet the same commands and the same pushes. The expert plays one run per block; the
*k*-th training run of a group plays block ``seeds[k]``.

Per episode: the metrics of :mod:`legged_envs.metrics` (return, survival and time to fall,
speed-tracking error after the settling time and steady-state, distance, body attitude RMS,
cost of transport, peak actuator effort relative to its limit). Across runs: mean and IQM
with 95 % bootstrap intervals, and the probability of improvement over the expert.
Robustness: sweeps of pushes, body mass, ground friction, sensor noise and actuator strength
(:mod:`legged_envs.perturbations`), reported as success-rate curves and the push impulse at
which half of the episodes fall. This module computes the results object (``results.json``,
``traces.npz``, the videos); :mod:`legged_envs.train.benchmark_report` renders the report from it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import legged_envs
from legged_envs import baselines
from legged_envs.metrics import SETTLING_TIME, episode_metrics
from legged_envs.rollout import Trace, run_episode, save_traces
from legged_envs.train import benchmark_report, cluster, reporting, stats, usage
from legged_envs.train.benchmark_report import EXPERT, METRICS, run_group
from legged_envs.train.config import RunConfig
from legged_envs.train.evaluate import add_extra_section
from legged_envs.train.runs import eval_monitor_file, is_run_dir, read_config, read_evaluations
from legged_envs.train.usage import UsageError
from legged_envs.train.vecenv import EnvFactory
from legged_envs.train.video import VIDEO_SIZE, record_video

PROGRAM = "legged-benchmark"
ZERO_RESIDUAL = "expert + zero residual"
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
#: default episode length (s): the registered one of every environment (max_episode_steps x dt)
DEFAULT_SECONDS = 10.0
#: episode figures that must be equal for the zero-residual row to equal the expert (all but timing)
TIMING_KEYS = ("policy_ms_per_step",)


# ---------------------------------------------------------------- policies
@dataclass
class Policy:
    """A policy to benchmark: how to wrap the env, and what acts in it."""

    label: str
    group: str
    run_index: int
    block: int
    env_id: str
    residual_scale: float | None = None
    append_expert_action: bool = False
    model: Any = None
    normalizer: Any = None
    env_kwargs: dict | None = None

    def make(self, perturbation: dict[str, Any], max_steps: int, render: bool = False):
        """``(env, actor)``: the wrapped env and what :func:`~legged_envs.rollout.run_episode` plays in it.

        The env is the training stack of the policy's run (:class:`legged_envs.train.vecenv.EnvFactory`: its
        env kwargs and residual wrapper) with the perturbation below the residual wrapper, episodes
        of ``max_steps`` steps, and no episode log."""
        kwargs = dict(self.env_kwargs or {})
        if render:
            kwargs.update(render_mode="rgb_array", width=VIDEO_SIZE[0], height=VIDEO_SIZE[1])
        env = EnvFactory(
            env_id=self.env_id,
            env_kwargs=kwargs,
            residual_scale=self.residual_scale,
            append_expert_action=self.append_expert_action,
            max_episode_steps=max_steps,
            perturbation=dict(perturbation),
            monitor=False,
        )()
        if self.group == EXPERT:  # designed from the nominal model (a perturbation acts from the reset on)
            return env, baselines.make_expert(env)
        if self.model is None:  # zero residual
            shape = env.action_space.shape
            return env, lambda obs: np.zeros(shape)
        return env, self._model_action

    def _model_action(self, obs: np.ndarray) -> np.ndarray:
        x = obs if self.normalizer is None else self.normalizer.normalize_obs(obs[None])[0]
        action, _ = self.model.predict(x, deterministic=True)
        return action


def expert_policies(
    env_id: str, blocks: list[int], residual_scale: float = 0.3, env_kwargs: dict | None = None
) -> list[Policy]:
    """The expert and the zero-residual row, one run per seed block, on the task ``env_kwargs``."""
    kwargs = dict(env_kwargs or {})
    policies = [Policy(EXPERT, EXPERT, r, b, env_id, env_kwargs=kwargs) for r, b in enumerate(blocks)]
    policies += [
        Policy(ZERO_RESIDUAL, ZERO_RESIDUAL, r, b, env_id, residual_scale=residual_scale, env_kwargs=kwargs)
        for r, b in enumerate(blocks)
    ]
    return policies


#: the env keywords that set the evaluation task, which the benchmark gives every policy alike
#: (``--command-resample-interval``; default: fixed commands, the registered task), whatever a run
#: was trained with (the study's runs: the command resampled every 2 s; its stall-rule ablation:
#: ``stopped_running_time`` 3 s or off, judged here under the registered rule)
TASK_KEYS = ("command_resample_interval", "stopped_running_time")


def common_task(env_id: str, learned: list[Policy], resample_interval: float | None = None) -> dict[str, Any]:
    """The env keywords every policy of ``env_id`` plays with: its runs' training keywords but for
    :data:`TASK_KEYS`, the same for all of them (runs whose other keywords differ are refused: the
    experts and the runs must meet the same episodes), and the command resampled every
    ``resample_interval`` seconds if given."""
    tasks = {
        json.dumps({k: v for k, v in (p.env_kwargs or {}).items() if k not in TASK_KEYS}, sort_keys=True)
        for p in learned
        if p.env_id == env_id
    }
    if len(tasks) > 1:
        raise UsageError(
            f"the runs of {env_id} were trained with different env keywords ({' vs '.join(sorted(tasks))}); "
            "benchmark each set in its own call"
        )
    task = json.loads(tasks.pop()) if tasks else {}
    if resample_interval:
        task["command_resample_interval"] = float(resample_interval)
    return task


def trained_policies(run_dirs: list[Path], blocks: list[int], which: str = "best") -> list[Policy]:
    """One Policy per training run; the k-th run of a group plays seed block ``blocks[k]``."""
    from legged_envs.train.runs import load_run
    from legged_envs.train.vecenv import find_vec_normalize

    policies, counters = [], {}
    for run_dir in sorted(run_dirs):
        cfg = read_config(run_dir)
        if cfg["hyperparams"].get("frame_stack"):
            raise UsageError(f"{run_dir}: frame-stacked runs are not supported by the benchmark")
        group = run_group(cfg)
        key = (cfg["env_id"], group)
        counters[key] = counters.get(key, -1) + 1
        if counters[key] >= len(blocks):
            raise UsageError(
                f"{cfg['env_id']} {group} has more training runs than the {len(blocks)} seed blocks of --seeds; "
                "give at least one block per run"
            )
        model, venv = load_run(run_dir, which)
        config = RunConfig.from_dict(cfg)
        policies.append(
            Policy(
                label=f"{group} (seed {config.seed})",
                group=group,
                run_index=counters[key],
                block=blocks[counters[key]],
                env_id=config.env_id,
                residual_scale=config.sub_env_residual_scale,
                append_expert_action=config.append_expert_action,
                model=model,
                normalizer=find_vec_normalize(venv),
                env_kwargs=dict(config.env_kwargs),
            )
        )
    return policies


# ---------------------------------------------------------------- episodes
def play(policy: Policy, seed: int, perturbation: dict[str, Any], max_steps: int) -> Trace:
    env, actor = policy.make(perturbation, max_steps)
    trace = run_episode(env, actor, seed=seed, max_steps=max_steps)
    env.close()
    return trace


def episode_record(trace: Trace, policy: Policy) -> dict[str, Any]:
    """One episode of results.json: its seed, run, first command and metrics."""
    return {
        "seed": trace.seed,
        "run": policy.run_index,
        "command": trace["command"][0].tolist(),
        **episode_metrics(trace),
    }


def episode_seeds(block: int, episodes: int) -> list[int]:
    return [block * episodes + j for j in range(episodes)]


def play_episode(job: tuple[Policy, int, dict[str, Any], int]) -> Trace:
    """``play(policy, seed, perturbation, max_steps)``: what an executor maps (here, or as Ray tasks)."""
    return play(*job)


def evaluate_condition(policies, perturbation, episodes, max_steps, progress, label, executor):
    """Per-episode records of every policy under one perturbation, grouped by policy group,
    and the trace of each group's first episode of run 0 (what its gait plot draws). The
    episodes are played by ``executor`` (:mod:`legged_envs.train.cluster`: one after another, or as Ray
    tasks); each depends only on its policy and seed, so both give the same numbers."""
    results: dict[str, list] = {}
    first_traces: dict[str, Trace] = {}
    jobs = [(p, seed, perturbation, max_steps) for p in policies for seed in episode_seeds(p.block, episodes)]
    progress.set_postfix_str(f"{policies[0].env_id} {label}")
    for (policy, *_), trace in zip(jobs, executor.map(play_episode, jobs), strict=True):
        results.setdefault(policy.group, []).append(episode_record(trace, policy))
        if policy.run_index == 0:
            first_traces.setdefault(policy.group, trace)
        progress.update(1)
    return results, first_traces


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


def same_episode(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Two episode records with equal figures (NaN equal to NaN), apart from run and timing."""
    keys = (set(a) | set(b)) - {"run", *TIMING_KEYS}

    def equal(x, y) -> bool:
        return x == y or (isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y))

    return all(equal(a.get(k), b.get(k)) for k in keys)


def sweep_condition(keyword: str, level: float, mass: float, seconds: float) -> dict[str, Any]:
    """The wrapper keywords of one sweep level."""
    if keyword == "push_impulse":  # one push at a random time, after the settling time
        return {keyword: level * mass, "push_window": (SETTLING_TIME, seconds - 1.0)}
    return {keyword: level}


def run_sweep(sweep, spec, policies, nominal, mass, args, max_steps, progress) -> tuple[dict, dict]:
    """Success rates of one sweep (the nominal episodes are its point at the nominal level),
    and the episode records of each level."""
    keyword, levels, unit = spec
    levels = [level for level in levels if level != NOMINAL_LEVEL[keyword]]  # the nominal episodes are that point
    success: dict[str, list[float]] = {}
    raw: dict[str, list] = {}
    for level in levels:
        condition, _ = evaluate_condition(
            policies,
            sweep_condition(keyword, level, mass, args.seconds),
            args.episodes,
            max_steps,
            progress,
            f"{sweep}={level:g}",
            args.executor,
        )
        for group, eps in condition.items():
            success.setdefault(group, []).append(float(np.mean([e["survived"] for e in eps])))
            raw.setdefault(group, []).append(eps)
    all_levels = [*levels, NOMINAL_LEVEL[keyword]]
    order = np.argsort(all_levels, kind="stable")
    for group in success:
        rates = [*success[group], float(np.mean([e["survived"] for e in nominal[group]]))]
        success[group] = [rates[i] for i in order]
    curve = {"keyword": keyword, "levels": [all_levels[i] for i in order], "unit": unit, "success": success}
    return curve, raw


# ---------------------------------------------------------------- learning curves
def expert_return_over_training_episodes(env_id: str, seeds=(0, 1)) -> float:
    """The expert's mean return over episodes as long as the training evaluations' (the
    registered time limit), the reference line of the learning curves."""
    steps = gym.spec(env_id).max_episode_steps
    policy = Policy(EXPERT, EXPERT, 0, 0, env_id)
    return float(np.mean([float(np.sum(play(policy, seed, {}, steps).reward)) for seed in seeds]))


def learning_curves(env_id: str, run_dirs: list[Path]) -> dict[str, Any] | None:
    """Evaluation return against steps and wall-clock time of each run of ``env_id`` (None if none)."""
    curves = []
    for run in run_dirs:
        cfg = read_config(run)
        evals = read_evaluations(run)
        if cfg["env_id"] != env_id or not evals:
            continue
        curve = {
            "group": run_group(cfg),
            "steps": [e["num_timesteps"] for e in evals],
            "returns": [e["mean_reward"] for e in evals],
            "wall_minutes": [],
        }
        monitor = eval_monitor_file(run)
        if monitor is not None:
            rows = np.genfromtxt(monitor, delimiter=",", skip_header=2, ndmin=2)
            if rows.size:
                # the monitor logs every evaluation episode; each evaluation ends a block
                per_eval = max(1, len(rows) // len(evals))
                curve["wall_minutes"] = (rows[per_eval - 1 :: per_eval, 2][: len(evals)] / 60.0).tolist()
        curves.append(curve)
    if not curves:
        return None
    return {"expert_return": expert_return_over_training_episodes(env_id), "runs": curves}


# ---------------------------------------------------------------- one environment
def benchmark_environment(env_id: str, args, learned: list[Policy], sweeps: dict, traces: dict) -> dict[str, Any]:
    """The results of one environment; its gait traces go into ``traces``, its videos to disk."""
    probe = gym.make(env_id).unwrapped
    dt, mass = probe.dt, float(probe.model.body_subtreemass[1])
    probe.close()
    max_steps = round(args.seconds / dt)
    task = common_task(env_id, learned, getattr(args, "command_resample_interval", None))
    runs = [dataclasses.replace(p, env_kwargs=task) for p in learned if p.env_id == env_id]
    policies = expert_policies(env_id, args.seeds, env_kwargs=task) + runs
    # the zero-residual sanity row is checked on the nominal episodes only
    swept = [p for p in policies if p.group != ZERO_RESIDUAL]
    n_sweep_levels = sum(len(levels) for _, levels, _ in sweeps.values())
    total = (len(policies) + n_sweep_levels * len(swept)) * args.episodes
    progress = tqdm(total=total, desc=f"benchmark {env_id}", unit="episode")
    nominal, first_traces = evaluate_condition(
        policies, {}, args.episodes, max_steps, progress, "nominal", args.executor
    )
    expert_runs = run_scores(nominal[EXPERT], "return")
    out: dict[str, Any] = {
        "env_kwargs": task,
        "mass": mass,
        "summary": {group: summarize_group(eps) for group, eps in nominal.items()},
        "episodes": nominal,
        "probability_of_improvement_over_expert": {
            group: stats.probability_of_improvement_interval(run_scores(eps, "return"), expert_runs)
            for group, eps in nominal.items()
            if group != EXPERT
        },
        "zero_residual_equals_expert": all(
            same_episode(a, b) for a, b in zip(nominal[EXPERT], nominal[ZERO_RESIDUAL], strict=True)
        ),
        "robustness": {},
        "sweeps_raw": {},
    }
    for sweep, spec in sweeps.items():
        out["robustness"][sweep], out["sweeps_raw"][sweep] = run_sweep(
            sweep, spec, swept, nominal, mass, args, max_steps, progress
        )
    progress.close()
    out["learning_curves"] = learning_curves(env_id, [Path(d) for d in args.runs]) if args.runs else None
    out["gaits"] = [gait_record(p, first_traces[p.group], args, dt, traces) for p in swept if p.run_index == 0]
    return out


def gait_record(policy: Policy, trace: Trace, args, dt: float, traces: dict) -> dict[str, Any]:
    """A policy's gait for the report: its first nominal episode (into ``traces``) and a video."""
    name = f"{policy.env_id}_{policy.group.replace(' ', '_').replace('+', '')}"
    traces[name] = trace
    video = None
    if args.video_seconds > 0:
        path = args.output / f"{name}.mp4"
        print(
            f"{PROGRAM}: rendering {args.video_seconds:g} s of {policy.group} video -> {path}",
            file=sys.stderr,
            flush=True,
        )
        env, actor = policy.make({}, round(args.video_seconds / dt), render=True)
        record_video(env, actor, path, args.video_seconds, seed=0)
        env.close()
        video = f"{name}.mp4"
    return {"group": policy.group, "name": name, "trace": name, "video": video}


def benchmark(args) -> dict[str, Any]:
    """Run the benchmark; write ``traces.npz`` and the videos, return the results object."""
    started = time.time()
    args.output.mkdir(parents=True, exist_ok=True)
    run_dirs = [Path(d) for d in args.runs]
    learned = trained_policies(run_dirs, args.seeds, args.which) if run_dirs else []
    sweeps = {name: DEFAULT_SWEEPS[name] for name in args.sweeps}
    for name, levels in args.levels.items():
        keyword, _, unit = sweeps[name]
        sweeps[name] = (keyword, levels, unit)
    results: dict[str, Any] = {
        "program": PROGRAM,
        "command": command_line(args),
        "settling_time": SETTLING_TIME,
        "settings": {
            "seeds": list(args.seeds),
            "episodes": args.episodes,
            "seconds": args.seconds,
            "sweeps": {name: list(spec) for name, spec in sweeps.items()},
            "extra": args.extra,
        },
        "traces": reporting.TRACES_FILE,
        "environments": {},
    }
    traces: dict[str, Trace] = {}
    for env_id in args.env:
        results["environments"][env_id] = benchmark_environment(env_id, args, learned, sweeps, traces)
        if args.extra:
            add_extra_section(env_id, results["environments"][env_id], traces)
    save_traces(args.output / reporting.TRACES_FILE, traces)
    results["elapsed_minutes"] = (time.time() - started) / 60.0
    return results


# ---------------------------------------------------------------- command line
def command_line(args: argparse.Namespace) -> str:
    """The command that reproduces the report (every option, defaults included)."""
    return reporting.command_line(
        PROGRAM,
        [
            ("--env", args.env),
            ("--runs", [str(r) for r in args.runs] or None),
            ("--which", args.which),
            ("--seeds", args.seeds),
            ("--episodes", args.episodes),
            ("--seconds", args.seconds),
            ("--sweeps", args.sweeps),
            (
                "--levels",
                [f"{name}={','.join(map(reporting.word, values))}" for name, values in args.levels.items()] or None,
            ),
            ("--command-resample-interval", args.command_resample_interval),
            ("--video-seconds", args.video_seconds),
            ("--extra", args.extra),
            ("--output", str(args.output)),
        ],
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROGRAM, description=__doc__.split("\n\n")[0], formatter_class=usage.DefaultsHelpFormatter
    )
    parser.add_argument("--env", nargs="+", default=list(legged_envs.ENV_IDS), help="environment ids")
    parser.add_argument("--runs", nargs="*", default=[], help="training run directories (from legged-train)")
    parser.add_argument("--which", default="best", choices=["best", "final", "latest"], help="model of each run")
    parser.add_argument(
        "--seeds",
        nargs="+",
        type=int,
        default=[0, 1, 2],
        help="seed blocks: run r of every policy plays the episodes with seeds seeds[r] * episodes + j "
        "(the expert: one run per block; the k-th training run of a group: block seeds[k])",
    )
    parser.add_argument("--episodes", type=int, default=2, help="episodes per run")
    parser.add_argument(
        "--seconds",
        type=float,
        default=DEFAULT_SECONDS,
        help=f"episode length (must exceed the {SETTLING_TIME:g} s settling time)",
    )
    parser.add_argument(
        "--sweeps", nargs="*", default=list(DEFAULT_SWEEPS), choices=list(DEFAULT_SWEEPS), help="robustness sweeps"
    )
    parser.add_argument(
        "--levels",
        nargs="*",
        default=[],
        metavar="SWEEP=V1,V2",
        help='levels of a sweep instead of its default, e.g. "body mass=0.8,1.2,1.4" (push: m/s)',
    )
    parser.add_argument(
        "--command-resample-interval",
        type=float,
        default=None,
        metavar="SECONDS",
        help="every policy's task: the command resampled every SECONDS (default: fixed commands, the registered "
        "task, whatever the runs were trained on)",
    )
    parser.add_argument("--video-seconds", type=float, default=3.0, help="0 disables videos")
    parser.add_argument(
        "--extra", action="store_true", help="add per-robot sections (RabbitRun: constraint table, Poincaré map)"
    )
    parser.add_argument("--output", type=Path, default=Path("results/benchmark"), help="output folder")
    parser.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="play the episodes as Ray tasks (the cluster extra): on the cluster at ADDRESS, else at "
        "RAY_ADDRESS, else on a local Ray; the numbers are the same as without",
    )
    reporting.add_report_from_option(parser)
    parser.add_argument(
        "--merge",
        nargs="+",
        type=Path,
        default=None,
        metavar="RESULTS_JSON",
        help="render one report into --output from the results.json of pieces run apart (each its own "
        "--env ids, the same other settings); runs no episode",
    )
    return parser


def parse_args(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    unknown = [e for e in args.env if e not in legged_envs.ENV_IDS]
    if unknown:
        parser.error(f"unknown environment id(s) {unknown}; registered: {list(legged_envs.ENV_IDS)}")
    for run in args.runs:
        if not is_run_dir(run):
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
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    if len(set(args.seeds)) != len(args.seeds) or min(args.seeds) < 0:
        parser.error(f"--seeds must be distinct non-negative seed blocks, got {args.seeds}")
    if args.seconds <= SETTLING_TIME:
        parser.error(f"--seconds must exceed the settling time of {SETTLING_TIME:g} s")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        if args.merge:
            results, output = reporting.merged_results(args.merge, args.output, PROGRAM), args.output
            results = reporting.read_results(reporting.write_results(output, results), PROGRAM)
        else:
            args.executor = cluster.executor(args.ray if args.report_from is None else None)
            results, output = reporting.results_for(args, benchmark, PROGRAM)
    except UsageError as exc:
        return usage.report(PROGRAM, exc)
    path = benchmark_report.write(results, output)
    print(f"report: {path}  ({results['elapsed_minutes']:.1f} min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
