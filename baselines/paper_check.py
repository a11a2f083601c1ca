"""The papers' controllers alone, on the papers' machines, beside the experts.

``python -m baselines.paper_check`` writes ``reports/paper_check.md`` (the command that made it
heads the file; about 3 minutes on two cores). For each robot it runs fixed-command episodes of
``--seconds`` (60 s) for each seed of ``--seeds`` in these configurations:

* the expert on the packaged model (the suite's default);
* the paper's controller (``paper=True``: every addition off) on the paper's machine (the env
  module's ``PAPER_ENV_KWARGS``);
* the paper's controller on the packaged model, and further rows that show why a paper
  controller needs its machine or cannot run on its model.

Each row gives the runs that survived, the mean survival time, and the mean tracked velocity
(``info["tracked_velocity"]``, the command's frame) over the second half of the surviving runs.
The robots' rows come from :data:`PAPER_CHECKS` (env id -> ``"module:function"``, each function
``(seconds, seeds, processes) -> list[dict]``).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from importlib import import_module
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import baselines
import legged_envs  # noqa: F401  (registers the environments)
from legged_envs.fileio import atomic_write_text
from legged_envs.quadruped import PAPER_ENV_KWARGS as QUAD_PAPER_ENV_KWARGS
from legged_envs.raibert_hopper import PAPER_ENV_KWARGS as HOPPER_PAPER_ENV_KWARGS
from legged_envs.rollout import run_episode

#: env id -> "module:function" giving that robot's rows (RabbitRun-v0: added by its owner)
PAPER_CHECKS = {
    "RaibertHopper-v0": "baselines.paper_check:hopper_rows",
    "QuadTrot-v0": "baselines.paper_check:quad_rows",
}

#: the hopper rows' command range: wide enough for the paper controller's 1.6 m/s command
HOPPER_COMMAND_RANGE = (0.0, 2.0)


def run(job: tuple[str, dict[str, Any], dict[str, Any], list[float], float, int]) -> dict[str, Any]:
    """One episode: (env id, env keywords, controller keywords, command, seconds, seed) ->
    survival, tracked velocity over the second half and the heading figures (QuadTrot)."""
    env_id, env_kwargs, controller_kwargs, command, seconds, seed = job
    env = gym.make(env_id, **env_kwargs).unwrapped
    trace = run_episode(
        env,
        baselines.make_expert(env, **controller_kwargs),
        seed=seed,
        options={"command": command},
        max_steps=round(seconds / env.dt),
    )
    env.close()
    half = trace.time > trace.time[-1] / 2.0
    out = {
        "survived": not trace.terminated,
        "survival_time": trace.duration,
        "termination_reason": trace.termination_reason,
        "tracked": trace["tracked_velocity"][half].mean(axis=0).tolist(),
    }
    if "yaw" in trace:
        heading = np.degrees(np.unwrap(np.r_[trace.initial_info["yaw"], trace["yaw"]]) - trace.initial_info["yaw"])
        beyond = np.flatnonzero(np.abs(heading[1:]) > 10.0)
        out["heading_10deg_s"] = float(trace.time[beyond[0]]) if beyond.size else None
        out["peak_yaw_rate_deg_s"] = float(np.degrees(np.abs(trace["yaw_rate"]).max()))
    return out


def _rows(
    env_id: str,
    configurations: list[tuple[str, dict[str, Any], dict[str, Any], list[list[float]]]],
    seconds: float,
    seeds: list[int],
    processes: int,
) -> list[dict[str, Any]]:
    jobs = [
        (env_id, env_kwargs, controller_kwargs, command, seconds, seed)
        for _, env_kwargs, controller_kwargs, commands in configurations
        for command in commands
        for seed in seeds
    ]
    with Pool(processes) as pool:
        results = iter(pool.map(run, jobs))
    rows = []
    for label, _, _, commands in configurations:
        for command in commands:
            runs = [next(results) for _ in seeds]
            alive = [r for r in runs if r["survived"]]
            row = {
                "configuration": label,
                "command": command,
                "runs": len(runs),
                "survived": len(alive),
                "mean_survival_s": float(np.mean([r["survival_time"] for r in runs])),
                "speed": np.mean([r["tracked"] for r in alive], axis=0).tolist() if alive else None,
                "falls": sorted({r["termination_reason"] for r in runs if not r["survived"]}),
            }
            if "heading_10deg_s" in runs[0]:
                times = [r["heading_10deg_s"] for r in runs if r["heading_10deg_s"] is not None]
                row["note"] = (
                    f"|heading| > 10 deg after {min(times):.1f}-{max(times):.1f} s; " if times else "heading held; "
                ) + f"peak |yaw rate| {max(r['peak_yaw_rate_deg_s'] for r in runs):.0f} deg/s"
            rows.append(row)
    return rows


def hopper_rows(seconds: float, seeds: list[int], processes: int) -> list[dict[str, Any]]:
    """RaibertHopper-v0: the expert; eqs. (1)-(2) alone (``paper=True``: the paper machine's gains)
    on the paper's machine (body centre of mass at the hip) and on the packaged model (0.4 m above
    the hip); the refinements off with the expert's gains; the expert on the paper's machine (its
    refinements were tuned on the packaged model)."""
    packaged = {"command_range": HOPPER_COMMAND_RANGE}
    machine = {**packaged, **HOPPER_PAPER_ENV_KWARGS}
    paper = {"paper": True}
    refinements_off = {"leg_angle_pitch_share": 0.0, "neutral_point_scale": 1.0, "speed_integral_gain": 0.0}
    return _rows(
        "RaibertHopper-v0",
        [
            ("expert, packaged model", packaged, {}, [[0.0], [0.5], [0.8], [1.0]]),
            ("paper (eqs. 1-2), paper's machine", machine, paper, [[0.0], [0.5], [0.8], [1.0], [1.6]]),
            ("paper (eqs. 1-2), packaged model", packaged, paper, [[0.0], [0.8]]),
            ("eqs. 1-2 with the expert's gains, paper's machine", machine, refinements_off, [[0.0], [0.8]]),
            ("eqs. 1-2 with the expert's gains, packaged model", packaged, refinements_off, [[0.0], [0.8]]),
            ("expert, paper's machine", machine, {}, [[0.0], [0.8]]),
        ],
        seconds,
        seeds,
        processes,
    )


def quad_rows(seconds: float, seeds: list[int], processes: int) -> list[dict[str, Any]]:
    """QuadTrot-v0: the expert; the paper's controller (no heading servo, no speed integral, no
    start-up hold, no time-outs); the expert with only its heading servo off."""
    commands = [[0.0, 0.0], [1.0, 0.0], [1.5, 0.5]]
    return _rows(
        "QuadTrot-v0",
        [
            ("expert", {}, {}, commands),
            ("paper (Table I, eqs. 3-10)", QUAD_PAPER_ENV_KWARGS, {"paper": True}, commands),
            ("expert without its heading servo", {}, {"k_p_yaw": 0.0, "k_v_yaw": 0.0}, commands),
        ],
        seconds,
        seeds,
        processes,
    )


def _fmt(values: list[float] | None) -> str:
    return "-" if values is None else ", ".join(f"{v:+.3f}" for v in values)


def render(tables: dict[str, list[dict[str, Any]]], command: str, elapsed: float) -> str:
    lines = [
        "# The papers' controllers alone, beside the experts",
        "",
        f"Written by `{command}` ({elapsed:.0f} s). Speeds: the mean tracked velocity (the command's",
        "frame; QuadTrot: heading-frame forward, sideways) over the second half of the surviving runs.",
    ]
    notes = {
        "RaibertHopper-v0": [
            "The paper's machine has the body's centre of mass at the hip ([Raibert86] Sec. II); the packaged",
            "model follows the simulation parameter set, with it 0.4 m above the hip. The paper gives no gain",
            "values: `paper=True` uses a softer, well-damped attitude servo (k_p 150, k_v 80) and k_x 0.08",
            "(baselines.raibert_hopper.PAPER); with the expert's gains (k_p 200, k_v 20, k_x 0.05) the speed",
            "swings from hop to hop. Eq. (2) alone leaves a steady speed error (the thrust in the second half",
            "of stance pushes the body forward, which the neutral point dx Ts/2 does not know): the paper's",
            "controller runs at about half the command, and at about the 0.8 m/s of [Raibert86] Fig. 5 when",
            "commanded 1.6 m/s.",
        ],
        "QuadTrot-v0": [
            "The paper controls no yaw. On this model a diagonal pair's stance is unstable in yaw: the two",
            "pinned feet and the axial leg forces turn a small yaw into a larger one. Without a heading servo",
            "the body spins up within a second or two (column 'heading') to hundreds of deg/s: the trot",
            "becomes a spin on the spot, the heading-frame speeds mean nothing, and some runs tip over.",
            "The paper's controller therefore cannot run on this model; the expert's heading servo is the",
            "addition that lets it (the time-outs, start-up hold and speed integral do not).",
        ],
    }
    for env_id, rows in tables.items():
        lines += ["", f"## {env_id}", "", *notes.get(env_id, []), ""]
        has_note = any("note" in r for r in rows)
        header = "| configuration | command | survived | mean survival (s) | speed | falls |"
        lines += [header + (" heading |" if has_note else ""), "|---" * (6 + has_note) + "|"]
        for r in rows:
            cells = [
                r["configuration"],
                _fmt(r["command"]),
                f"{r['survived']}/{r['runs']}",
                f"{r['mean_survival_s']:.1f}",
                _fmt(r["speed"]),
                ", ".join(r["falls"]) or "-",
            ]
            if has_note:
                cells.append(r.get("note", "-"))
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.paper_check", description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="length of each run (s)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="seeds of each configuration")
    parser.add_argument("--envs", nargs="+", default=list(PAPER_CHECKS), choices=list(PAPER_CHECKS))
    parser.add_argument("--processes", type=int, default=2, help="worker processes")
    parser.add_argument("--output", type=Path, default=Path("reports/paper_check.md"))
    args = parser.parse_args(argv)
    if not (args.seconds > 0 and args.processes >= 1):
        parser.error("--seconds must be > 0 and --processes >= 1")
    start = time.perf_counter()
    tables = {}
    for env_id in args.envs:
        module_name, function = PAPER_CHECKS[env_id].split(":")
        tables[env_id] = getattr(import_module(module_name), function)(args.seconds, args.seeds, args.processes)
    command = shlex.join(["python", "-m", "baselines.paper_check", *(argv if argv is not None else sys.argv[1:])])
    text = render(tables, command, time.perf_counter() - start)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.output, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
