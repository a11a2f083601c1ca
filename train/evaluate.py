"""Evaluate every registered expert controller and write its report.

Usage (console script ``legged-evaluate``)::

    legged-evaluate --output results/experts            # every environment, default seeds
    legged-evaluate --env RaibertHopper-v0 --seeds 0 1 2 3 4 --seconds 60
    legged-evaluate --report-from results/experts/results.json   # re-render, run nothing

For each environment, the expert runs one episode per (seed, command) pair; the commands
span the environment's command range. The table gives, per command, the mean over seeds of
the episode metrics of :mod:`legged_envs.metrics` (return, survival time, RMS speed-tracking
error after the settling time, steady-state speed error, RMS body pitch). The output folder
gets ``results.json`` (every episode's figures), ``traces.npz`` (the episodes the plots draw),
a short video per environment, and ``report.md`` with a gait plot per environment in the
manner of the papers' figures, rendered from those files by :mod:`legged_envs.train.evaluate_report`.

Beside each expert's table the report shows the paper's controller alone on the paper's machine,
at the same commands, seeds and length (``--no-paper`` leaves it out): the configurations are
those of :mod:`legged_envs.train.studies.paper_configurations` (``PAPER_CONFIGURATIONS``; its
``paper_figures`` runs them), with what keeps each from the paper's figures on this model; robots
and gaits the papers did not run (the quadruped's pace, bound and gait choice) say so instead.
"""

from __future__ import annotations

import argparse
import os
import sys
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
from legged_envs.train import evaluate_report, reporting, usage
from legged_envs.train.studies import paper_configurations
from legged_envs.train.usage import UsageError
from legged_envs.train.video import VIDEO_SIZE, record_video

PROGRAM = "legged-evaluate"
#: the per-command averages of the report's table (mean over seeds)
SUMMARY_KEYS = ("return", "survival_time", "speed_error_rms", "steady_state_speed_error", "pitch_rms_deg")


def default_commands(env_id: str, n: int = 3) -> list[np.ndarray]:
    """``n`` commands spread over the environment's default command range."""
    env = gym.make(env_id)
    low, high = env.unwrapped.command_range.T
    env.close()
    fractions = np.linspace(0.0, 1.0, n) if n > 1 else np.array([0.5])
    return [low + f * (high - low) for f in fractions]


def expert_episode(env_id: str, seed: int, command: np.ndarray, seconds: float) -> Trace:
    """One expert episode of ``seconds`` (without the registered time limit)."""
    env = gym.make(env_id).unwrapped
    trace = run_episode(
        env, baselines.make_expert(env), seed=seed, options={"command": command}, max_steps=round(seconds / env.dt)
    )
    env.close()
    return trace


def summarize(episodes: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per command: the mean over its seeds, falls counted, the largest pitch."""
    rows = []
    for command in dict.fromkeys(e["command_label"] for e in episodes):
        group = [e["metrics"] for e in episodes if e["command_label"] == command]
        row = {"command": command, "runs": len(group), "falls": sum(not m["survived"] for m in group)}
        row.update({key: float(np.mean([m[key] for m in group])) for key in SUMMARY_KEYS})
        row["pitch_max_deg"] = float(np.max([m["pitch_max_deg"] for m in group]))
        rows.append(row)
    return rows


def command_label(command: Any) -> str:
    return ", ".join(f"{c:.2f}" for c in command)


def paper_results(env_id: str, commands: list[np.ndarray], args: argparse.Namespace) -> dict[str, Any]:
    """The paper's controller alone at the expert's commands
    (:func:`legged_envs.train.studies.paper_configurations.paper_figures`): its configuration, why it cannot
    give the paper's figures here (``limitation``) or why there are none (``reason``), its episodes
    and their per-command summary (with the quadruped's heading note)."""
    figures = paper_configurations.paper_figures(env_id, [c.tolist() for c in commands], args.seconds, list(args.seeds))
    for episode in figures["episodes"]:
        episode["command_label"] = command_label(episode["command"])
    figures["summary"] = summarize(figures["episodes"]) if figures["episodes"] else []
    for row in figures["summary"]:
        group = [e for e in figures["episodes"] if e["command_label"] == row["command"]]
        if "heading_10deg_s" in group[0]:
            row["note"] = paper_configurations.heading_note(group)
    return figures


def evaluate_environment(env_id: str, args: argparse.Namespace, progress: tqdm) -> tuple[dict[str, Any], Trace]:
    """The results of one environment, and the trace its gait plot draws (the fastest command's
    first seed)."""
    commands = default_commands(env_id, args.commands)
    episodes, gait_trace = [], None
    for command in commands:
        for seed in args.seeds:
            progress.set_postfix_str(f"{env_id} seed={seed} command={np.round(command, 2).tolist()}")
            trace = expert_episode(env_id, seed, command, args.seconds)
            episodes.append(
                {
                    "seed": seed,
                    "command": command.tolist(),
                    "command_label": command_label(command),
                    "metrics": episode_metrics(trace),
                }
            )
            if seed == args.seeds[0]:
                gait_trace = trace
            progress.update(1)
    out: dict[str, Any] = {
        "command_names": list(gym.make(env_id).unwrapped.command_names),
        "episodes": episodes,
        "summary": summarize(episodes),
        "paper": None,
        "video": None,
    }
    if not args.no_paper:
        progress.set_postfix_str(f"{env_id} the paper's controller alone")
        tqdm.write(f"{PROGRAM}: running the paper's controller alone on {env_id}", file=sys.stderr)
        out["paper"] = paper_results(env_id, commands, args)
    if args.video_seconds > 0:
        video = args.output / f"{env_id}_expert.mp4"
        progress.set_postfix_str(
            f"{env_id} rendering a {args.video_seconds:g} s video (software rendering: ~1 s a frame)"
        )
        tqdm.write(
            f"{PROGRAM}: rendering {args.video_seconds:g} s of {env_id} expert video -> {video}", file=sys.stderr
        )
        env = gym.make(env_id, render_mode="rgb_array", width=VIDEO_SIZE[0], height=VIDEO_SIZE[1]).unwrapped
        record_video(
            env, baselines.make_expert(env), video, args.video_seconds, seed=0, options={"command": commands[-1]}
        )
        env.close()
        out["video"] = video.name
    return out, gait_trace


def add_extra_section(env_id: str, env_result: dict[str, Any], traces: dict[str, Trace]) -> None:
    """Compute the env's extra report section (RabbitRun: constraints, Poincaré map), if it has one."""
    extra = reporting.extra_results(env_id)
    env_result["extra"] = None if extra is None else extra[0]
    if extra is not None:
        traces[reporting.extra_trace_name(env_id)] = extra[1]


def evaluate(args: argparse.Namespace) -> dict[str, Any]:
    """Run every episode, record the videos, write ``traces.npz``; return the results object."""
    args.output.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {
        "program": PROGRAM,
        "command": command_line(args),
        "settling_time": SETTLING_TIME,
        "seeds": list(args.seeds),
        "seconds": args.seconds,
        "traces": reporting.TRACES_FILE,
        "environments": {},
    }
    progress = tqdm(total=len(args.env) * args.commands * len(args.seeds), desc="evaluating experts", unit="episode")
    traces = {}
    for env_id in args.env:
        results["environments"][env_id], traces[env_id] = evaluate_environment(env_id, args, progress)
        add_extra_section(env_id, results["environments"][env_id], traces)
    progress.close()
    save_traces(args.output / reporting.TRACES_FILE, traces)
    return results


def command_line(args: argparse.Namespace) -> str:
    """The command that reproduces the report (every option, defaults included)."""
    return reporting.command_line(
        PROGRAM,
        [
            ("--env", args.env),
            ("--seeds", args.seeds),
            ("--commands", args.commands),
            ("--seconds", args.seconds),
            ("--video-seconds", args.video_seconds),
            ("--no-paper", args.no_paper),
            ("--output", str(args.output)),
        ],
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROGRAM,
        description=__doc__.split("\n\n")[0],
        formatter_class=usage.DefaultsHelpFormatter,
    )
    parser.add_argument("--env", nargs="+", default=list(legged_envs.ENV_IDS), help="environment ids")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2], help="episode seeds, one episode each")
    parser.add_argument("--commands", type=int, default=3, help="commands per environment, spread over its range")
    parser.add_argument(
        "--seconds",
        type=float,
        default=20.0,
        help=f"episode length (must exceed the {SETTLING_TIME:g} s settling time)",
    )
    parser.add_argument("--video-seconds", type=float, default=3.0, help="video length; 0 disables the video")
    parser.add_argument("--output", type=Path, default=Path("results/experts"), help="output folder")
    parser.add_argument(
        "--no-paper",
        action="store_true",
        help="leave out the paper's controller alone (legged_envs.train.studies.paper_check), run beside each expert",
    )
    reporting.add_report_from_option(parser)
    return parser


def parse_args(argv=None) -> argparse.Namespace:
    parser = build_parser()
    args = parser.parse_args(argv)
    unknown = [e for e in args.env if e not in legged_envs.ENV_IDS]
    if unknown:
        parser.error(f"unknown environment id(s) {unknown}; registered: {list(legged_envs.ENV_IDS)}")
    if args.seconds <= SETTLING_TIME:
        parser.error(f"--seconds must exceed the settling time of {SETTLING_TIME:g} s")
    if args.commands < 1:
        parser.error("--commands must be at least 1")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        results, output = reporting.results_for(args, evaluate, PROGRAM)
    except UsageError as exc:
        return usage.report(PROGRAM, exc)
    report = evaluate_report.write(results, output)
    for env_id, env_result in results["environments"].items():
        print(f"\n{env_id}\n" + evaluate_report.format_table(env_result["summary"], env_result.get("paper")))
    print(f"\nreport: {report}\nraw figures: {output / reporting.RESULTS_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
