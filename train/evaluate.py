"""Evaluate every registered expert controller and write its report.

Usage (console script ``legged-evaluate``)::

    legged-evaluate --output results/experts            # every environment, default seeds
    legged-evaluate --env RaibertHopper-v0 --seeds 0 1 2 3 4 --seconds 60

For each environment, the expert runs one episode per (seed, command) pair; the commands
span the environment's command range. The table gives, per command, the mean over seeds of:
the return, the survival time, the RMS speed-tracking error after a settling time, the
steady-state speed error (mean error over the second half of the episode) and the RMS body
pitch. The output folder gets ``report.md``, ``results.json`` (every episode's figures),
a gait plot per environment in the manner of the seeds' figures, and a short video.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import baselines
import legged_envs

#: seconds excluded from the tracking figures while the robot gets going
SETTLING_TIME = 5.0


def default_commands(env_id: str, n: int = 3) -> list[np.ndarray]:
    """``n`` commands spread over the environment's default command range."""
    env = gym.make(env_id)
    low, high = env.unwrapped.command_range.T
    env.close()
    fractions = np.linspace(0.0, 1.0, n) if n > 1 else np.array([0.5])
    return [low + f * (high - low) for f in fractions]


def run_episode(env_id: str, seed: int, command: np.ndarray, seconds: float, env_kwargs=None):
    """One expert episode; returns its trace (arrays over time)."""
    # stepped for a fixed number of steps here, so without the registered time limit
    env = gym.make(env_id, **(env_kwargs or {})).unwrapped
    n_steps = int(round(seconds / env.dt))
    expert = baselines.make_expert(env)
    obs, info = env.reset(seed=seed, options={"command": command})
    expert.reset()
    records: dict[str, list] = {"obs": [], "action": [], "reward": []}
    info_keys = [k for k, v in info.items() if np.ndim(v) <= 1 and k != "termination_reason"]
    termination = None
    expert_seconds = 0.0
    for _ in range(n_steps):
        started = time.perf_counter()
        action = expert.act(obs)
        expert_seconds += time.perf_counter() - started
        obs, reward, terminated, _, info = env.step(action)
        records["obs"].append(obs)
        records["action"].append(action)
        records["reward"].append(reward)
        for key in info_keys:
            records.setdefault(key, []).append(info.get(key, np.nan))
        if terminated:
            termination = info.get("termination_reason", "terminated")
            break
    dt = env.dt
    env.close()
    trace = {k: np.asarray(v, dtype=np.float64) for k, v in records.items()}
    trace["time"] = dt * np.arange(1, len(trace["reward"]) + 1)
    trace["termination_reason"] = termination
    trace["expert_seconds_per_step"] = expert_seconds / len(trace["reward"])
    return trace


def episode_metrics(trace: dict[str, Any], command: np.ndarray) -> dict[str, Any]:
    t = trace["time"]
    velocity = np.stack([trace[k] for k in ("x_velocity", "y_velocity") if k in trace], axis=1)
    velocity = velocity[:, : len(command)]
    error = velocity - np.asarray(command)[None, : velocity.shape[1]]
    settled = t > SETTLING_TIME
    second_half = t > t[-1] / 2.0
    metrics = {
        "return": float(np.sum(trace["reward"])),
        "survival_time": float(t[-1]),
        "fell": trace["termination_reason"] is not None,
        "termination_reason": trace["termination_reason"],
        "speed_error_rms": float(np.sqrt(np.mean(np.sum(error[settled] ** 2, axis=1))))
        if settled.any()
        else float("nan"),
        "steady_state_speed_error": float(np.linalg.norm(error[second_half].mean(axis=0))),
        "pitch_rms_deg": float(np.degrees(np.sqrt(np.mean(trace["pitch"][settled] ** 2))))
        if settled.any()
        else float("nan"),
        "pitch_max_deg": float(np.degrees(np.abs(trace["pitch"][settled]).max())) if settled.any() else float("nan"),
        "distance": float(trace["x_position"][-1] - trace["x_position"][0]),
        "expert_ms_per_step": 1e3 * trace["expert_seconds_per_step"],
    }
    if "roll" in trace:
        metrics["roll_rms_deg"] = float(np.degrees(np.sqrt(np.mean(trace["roll"][settled] ** 2))))
    return metrics


def gait_plot_module(env_id: str):
    entry_point = gym.spec(env_id).entry_point
    module_name = entry_point.split(":")[0].rsplit(".", 1)[-1]
    try:
        return importlib.import_module(f"train.gait_plots.{module_name}")
    except ModuleNotFoundError:
        return None


def record_video(env_id: str, path: Path, seconds: float, command: np.ndarray, fps: int = 25) -> None:
    import imageio.v2 as imageio

    env = gym.make(env_id, render_mode="rgb_array", width=320, height=240).unwrapped
    expert = baselines.make_expert(env)
    obs, _ = env.reset(seed=0, options={"command": command})
    expert.reset()
    every = max(1, int(round(1.0 / (fps * env.dt))))
    frames = []
    for step in range(int(seconds / env.dt)):
        obs, _, terminated, _, _ = env.step(expert.act(obs))
        if step % every == 0:
            frames.append(env.render())
        if terminated:
            break
    env.close()
    imageio.mimsave(path, frames, fps=fps, macro_block_size=8)


def format_table(rows: list[dict[str, Any]]) -> str:
    header = (
        "| command | runs | return | survival (s) | fell | speed error RMS (m/s) "
        "| steady-state error (m/s) | pitch RMS (deg) | pitch max (deg) |"
    )
    lines = [header, "|" + "---|" * 9]
    for row in rows:
        lines.append(
            f"| {row['command']} | {row['runs']} | {row['return']:.1f} | {row['survival_time']:.1f} "
            f"| {row['falls']}/{row['runs']} | {row['speed_error_rms']:.3f} "
            f"| {row['steady_state_speed_error']:.3f} "
            f"| {row['pitch_rms_deg']:.2f} | {row['pitch_max_deg']:.2f} |"
        )
    return "\n".join(lines)


def summarize(episodes: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for command in dict.fromkeys(e["command_label"] for e in episodes):
        group = [e["metrics"] for e in episodes if e["command_label"] == command]
        row = {"command": command, "runs": len(group), "falls": sum(m["fell"] for m in group)}
        for key in (
            "return",
            "survival_time",
            "speed_error_rms",
            "steady_state_speed_error",
            "pitch_rms_deg",
        ):
            row[key] = float(np.mean([m[key] for m in group]))
        row["pitch_max_deg"] = float(np.max([m["pitch_max_deg"] for m in group]))
        rows.append(row)
    return rows


def evaluate(env_ids, seeds, n_commands, seconds, output: Path, video_seconds: float) -> dict[str, Any]:
    output.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {"seeds": list(seeds), "seconds": seconds, "environments": {}}
    report = [
        "# Expert controllers",
        "",
        f"Produced by `legged-evaluate --output {output} --seeds {' '.join(map(str, seeds))} "
        f"--commands {n_commands} --seconds {seconds:g}`. One episode per (seed, command); "
        f"tracking figures exclude the first {SETTLING_TIME:g} s; steady-state error = |mean error| "
        "over the second half of the episode.",
        "",
    ]
    jobs = [
        (env_id, seed, command)
        for env_id in env_ids
        for command in default_commands(env_id, n_commands)
        for seed in seeds
    ]
    progress = tqdm(jobs, desc="evaluating experts", unit="episode")
    traces: dict[str, dict] = {}
    for env_id, seed, command in progress:
        progress.set_postfix_str(f"{env_id} seed={seed} command={np.round(command, 2).tolist()}")
        trace = run_episode(env_id, seed, command, seconds)
        label = ", ".join(f"{c:.2f}" for c in command)
        episode = {
            "seed": seed,
            "command": command.tolist(),
            "command_label": label,
            "metrics": episode_metrics(trace, command),
        }
        results["environments"].setdefault(env_id, {"episodes": []})["episodes"].append(episode)
        # keep the trace of the fastest command's first seed for the gait plot
        if seed == seeds[0]:
            traces[env_id] = trace
    for env_id in env_ids:
        episodes = results["environments"][env_id]["episodes"]
        rows = summarize(episodes)
        results["environments"][env_id]["summary"] = rows
        names = gym.make(env_id).unwrapped.command_names
        report += [f"## {env_id}", "", f"Command: {', '.join(names)} (m/s).", "", format_table(rows), ""]
        module = gait_plot_module(env_id)
        if module is not None:
            plot_path = output / f"{env_id}_gait.png"
            module.plot_gait(traces[env_id], plot_path)
            report += [f"![gait]({plot_path.name})", ""]
            if hasattr(module, "report_section"):
                report += [module.report_section(output), ""]
        if video_seconds > 0:
            video_path = output / f"{env_id}_expert.mp4"
            record_video(env_id, video_path, video_seconds, default_commands(env_id, n_commands)[-1])
            report += [f"Video: [{video_path.name}]({video_path.name})", ""]
        print(f"\n{env_id}\n" + format_table(rows))
    (output / "report.md").write_text("\n".join(report) + "\n")
    tmp = output / "results.json.tmp"
    tmp.write_text(json.dumps(results, indent=1))
    tmp.replace(output / "results.json")
    print(f"\nreport: {output / 'report.md'}\nraw figures: {output / 'results.json'}")
    return results


def parse_args(argv=None):
    parser = argparse.ArgumentParser(prog="legged-evaluate", description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", nargs="+", default=list(legged_envs.ENV_IDS), help="environment ids (default: all)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--commands", type=int, default=3, help="commands per environment, spread over its range")
    parser.add_argument("--seconds", type=float, default=20.0, help="episode length")
    parser.add_argument("--video-seconds", type=float, default=3.0, help="0 disables the video")
    parser.add_argument("--output", type=Path, default=Path("results/experts"))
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
    evaluate(args.env, args.seeds, args.commands, args.seconds, args.output, args.video_seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
