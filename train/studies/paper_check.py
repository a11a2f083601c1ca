"""The papers' controllers alone, on the papers' machines, beside the experts.

``python -m legged_envs.train.studies.paper_check`` writes ``results/paper_check.md`` (the committed copy is
``reports/paper_check.md``: ``--output`` it to replace that; the command that made it
heads the file; a few minutes on two cores). For each robot it runs fixed-command episodes of
``--seconds`` (default per robot, :data:`DEFAULT_SECONDS`) for each seed of ``--seeds`` in these
configurations:

* the expert on the packaged model (the suite's default);
* the paper's controller (``paper=True``: every addition off) on the paper's machine (the env
  module's ``PAPER_ENV_KWARGS``);
* the paper's controller on the packaged model, and further rows that show why a paper
  controller needs its machine or cannot run on its model.

Each row gives the runs that survived, the mean survival time, and the mean tracked velocity
(``info["tracked_velocity"]``, the command's frame) over the second half of the surviving runs.
The robots' rows come from :data:`PAPER_CHECKS` (env id -> ``"module:function"``, each function
``(seconds, seeds, processes) -> list[dict]``). The hopper's section adds the measurement of why
eq. (2) alone runs slower than its command (:func:`~legged_envs.train.studies.neutral_point.hopper_neutral_point`).

The papers' configurations themselves (:data:`PAPER_CONFIGURATIONS`, :data:`NO_PAPER_FIGURES`) and
the rows ``legged-evaluate`` shows beside the experts (:func:`paper_figures`) are
:mod:`legged_envs.train.studies.paper_configurations`, re-exported here.
"""

from __future__ import annotations

import argparse
from importlib import import_module
from typing import Any

import numpy as np

from legged_envs.baselines.raibert_hopper import PAPER
from legged_envs.train.studies import harness
from legged_envs.train.studies.neutral_point import HOPPER_MODEL_VARIANTS, hopper_neutral_point, neutral_point_lines
from legged_envs.train.studies.paper_configurations import (
    HOPPER_COMMAND_RANGE,
    NO_PAPER_FIGURES,
    PAPER_CONFIGURATIONS,
    PaperConfiguration,
    heading_note,
    paper_figures,
    run,
)

__all__ = [
    "NO_PAPER_FIGURES",
    "PAPER_CHECKS",
    "PAPER_CONFIGURATIONS",
    "PaperConfiguration",
    "hopper_rows",
    "paper_figures",
    "quad_rows",
    "rabbit_rows",
]

#: env id -> "module:function" giving that robot's rows
PAPER_CHECKS = {
    "RaibertHopper-v0": "legged_envs.train.studies.paper_check:hopper_rows",
    "QuadTrot-v0": "legged_envs.train.studies.paper_check:quad_rows",
    "RabbitRun-v0": "legged_envs.train.studies.paper_check:rabbit_rows",
}

#: default length (s) of each robot's runs: the hopper's aim is 60 s of hopping; the quadruped's
#: paper controller spins up in yaw within seconds (the heading column of the report); RABBIT's
#: 20 s are about 50 running steps
DEFAULT_SECONDS = {"RaibertHopper-v0": 60.0, "QuadTrot-v0": 20.0, "RabbitRun-v0": 20.0}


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
    results = iter(harness.map_cases(run, jobs, processes))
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
                row["note"] = heading_note(runs)
            strides = [r["stride_m"] for r in alive if r.get("stride_m") is not None]
            if strides:
                row["stride_m"] = float(np.mean(strides))
            rows.append(row)
    return rows


def hopper_rows(seconds: float, seeds: list[int], processes: int) -> list[dict[str, Any]]:
    """RaibertHopper-v0: the expert; eqs. (1)-(2) alone (``paper=True``: the paper machine's gains)
    on the paper's machine (body centre of mass at the hip) and on the packaged model (0.4 m above
    the hip); the refinements off with the expert's gains; the expert on the paper's machine (its
    refinements were tuned on the packaged model); eqs. (1)-(2) with larger placement gains (what
    closing eq. (2)'s steady error would take)."""
    config = PAPER_CONFIGURATIONS["RaibertHopper-v0"]
    packaged = {"command_range": HOPPER_COMMAND_RANGE}
    machine = config.env_kwargs
    paper = config.controller_kwargs
    refinements_off = {"leg_angle_pitch_share": 0.0, "neutral_point_scale": 1.0, "speed_integral_gain": 0.0}
    paper_gains = dict(PAPER)  # paper=True's values, with the placement gain free to change
    return _rows(
        "RaibertHopper-v0",
        [
            ("expert, packaged model", packaged, {}, [[0.0], [0.5], [0.8], [1.0]]),
            ("expert without its speed integral", packaged, {"speed_integral_gain": 0.0}, [[0.5], [0.8], [1.0]]),
            ("expert with neutral-point scale 1.0", packaged, {"neutral_point_scale": 1.0}, [[0.5], [0.8], [1.0]]),
            ("expert without either", packaged, {"speed_integral_gain": 0.0, "neutral_point_scale": 1.0}, [[0.8]]),
            (config.label, machine, paper, [[0.0], [0.5], [0.8], [1.0], [1.6]]),
            ("paper (eqs. 1-2), packaged model", packaged, paper, [[0.0], [0.8]]),
            ("eqs. 1-2 with the expert's gains, paper's machine", machine, refinements_off, [[0.0], [0.8]]),
            ("eqs. 1-2 with the expert's gains, packaged model", packaged, refinements_off, [[0.0], [0.8]]),
            ("expert, paper's machine", machine, {}, [[0.0], [0.8]]),
            ("paper, hopping height without its proportional gain", machine, {**paper, "height_gain": 0.0}, [[0.8]]),
            ("eqs. 1-2 with k_x 0.12, paper's machine", machine, {**paper_gains, "placement_gain": 0.12}, [[0.8]]),
            ("eqs. 1-2 with k_x 0.16, paper's machine", machine, {**paper_gains, "placement_gain": 0.16}, [[0.8]]),
        ],
        seconds,
        seeds,
        processes,
    )


#: the trot's additions to [Raibert86] (QuadTrot-v0's expert), by the keywords that make each
TROT_ADDITIONS = {
    "heading servo": ("k_p_yaw", "k_v_yaw"),
    "start-up hold": ("start_up_time",),
    "state time-outs": ("loading_timeout", "compression_timeout"),
    "speed integral": ("k_i",),
    "turning feed-forward": ("turn_feedforward",),
}


def trot_addition_configurations(env_kwargs: dict[str, Any]) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """Each addition of :data:`TROT_ADDITIONS` measured alone: the paper's controller plus the
    heading servo (without it the body spins), that plus each other addition, and the expert
    less each addition (the keywords at their :data:`~legged_envs.baselines.quadruped.virtual_leg.PAPER_OFF`
    values)."""
    from legged_envs.baselines.quadruped import QuadrupedController
    from legged_envs.baselines.quadruped.virtual_leg import PAPER_OFF
    from legged_envs.quadruped import QuadrupedEnv

    expert = QuadrupedController(QuadrupedEnv().design_constants).params

    def on(*names: str) -> dict[str, Any]:
        return {k: expert[k] for name in names for k in TROT_ADDITIONS[name]}

    off = {k: PAPER_OFF[k] for keys in TROT_ADDITIONS.values() for k in keys}
    rows = [("paper + heading servo", env_kwargs, {**PAPER_OFF, **on("heading servo")})]
    rows += [
        (f"paper + heading servo + {name}", env_kwargs, {**PAPER_OFF, **on("heading servo", name)})
        for name in TROT_ADDITIONS
        if name != "heading servo"
    ]
    rows += [(f"expert without its {name}", {}, {k: off[k] for k in keys}) for name, keys in TROT_ADDITIONS.items()]
    return rows


def quad_rows(seconds: float, seeds: list[int], processes: int) -> list[dict[str, Any]]:
    """QuadTrot-v0: the expert; the paper's controller (no heading servo, no speed integral, no
    start-up hold, no time-outs); each addition alone (:func:`trot_addition_configurations`) at
    0.5, 1.0 and 1.5 m/s."""
    commands = [[0.0, 0.0], [1.0, 0.0], [1.5, 0.5]]
    config = PAPER_CONFIGURATIONS["QuadTrot-v0"]
    alone = [[0.5, 0.0], [1.0, 0.0], [1.5, 0.0]]
    return _rows(
        "QuadTrot-v0",
        [
            ("expert", {}, {}, commands),
            (config.label, config.env_kwargs, config.controller_kwargs, commands),
            *[(label, env, ctrl, alone) for label, env, ctrl in trot_addition_configurations(config.env_kwargs)],
        ],
        seconds,
        seeds,
        processes,
    )


def rabbit_rows(seconds: float, seeds: list[int], processes: int) -> list[dict[str, Any]]:
    """RabbitRun-v0: the expert and the paper's controller (``paper=True``: every addition of
    :mod:`legged_envs.baselines.rabbit.hzd` off) on RABBIT as built (``PAPER_ENV_KWARGS`` is empty), at the
    ends and the middle of the default command range."""
    config = PAPER_CONFIGURATIONS["RabbitRun-v0"]
    commands = [[0.5], [0.75], [1.0]]
    return _rows(
        "RabbitRun-v0",
        [
            ("expert", {}, {}, commands),
            (config.label, config.env_kwargs, config.controller_kwargs, commands),
        ],
        seconds,
        seeds,
        processes,
    )


def _fmt(values: list[float] | None) -> str:
    return "-" if values is None else ", ".join(f"{v:+.3f}" for v in values)


#: the notes under each robot's heading
NOTES = {
    "RaibertHopper-v0": [
        "The paper's machine has the body's centre of mass at the hip ([Raibert86] Sec. II); the packaged",
        "model follows the simulation parameter set, with it 0.4 m above the hip. The paper gives no gain",
        "values: `paper=True` uses a softer, well-damped attitude servo (k_p 150, k_v 80) and k_x 0.08",
        "(legged_envs.baselines.raibert_hopper.PAPER); with the expert's gains (k_p 200, k_v 20, k_x 0.05) the speed",
        "swings from hop to hop. Eq. (2) alone hops for 60 s at every command but leaves a steady speed",
        "error: about half the command, and about the 0.8 m/s of [Raibert86] Fig. 5 when commanded",
        "1.6 m/s. Why: the measurement after the table. The rows 'expert without ...' take the expert's",
        "speed integral and its neutral-point scale (0.85) away, one at a time and together; the stride",
        "column is the hip's advance per hop ([Raibert86] Fig. 5 draws strides of about 0.5 m at",
        "about 0.8 m/s).",
    ],
    "QuadTrot-v0": [
        "The paper controls no yaw. On this model a diagonal pair's stance is unstable in yaw: the two",
        "pinned feet and the axial leg forces turn a small yaw into a larger one. Without a heading servo",
        "the body spins up within a second or two (column 'heading') to hundreds of deg/s: the trot",
        "becomes a spin on the spot, the heading-frame speeds mean nothing, and some runs tip over.",
        "The paper's controller therefore cannot run on this model without the expert's heading servo;",
        "the rows 'paper + heading servo ...' add the expert's other additions to it one at a time, and",
        "the rows 'expert without its ...' take each away from the expert, at 0.5, 1.0 and 1.5 m/s.",
    ],
    "RabbitRun-v0": [
        "RABBIT as built is the paper's machine (`legged_envs.rabbit_run.PAPER_ENV_KWARGS` is empty); the",
        "paper's controller is `RabbitHZDController(paper=True)`, every addition of `legged_envs.baselines.rabbit.hzd`",
        "off (`PAPER_OFF`), on the same gaits. Without the expert's stride-to-stride speed regulator its",
        "speed is set by the gait's orbit and its slow return map, not by the command (longer runs and",
        "the return map: `reports/rabbit/closed_loop.md`).",
    ],
}


def render(results: dict[str, Any], args: argparse.Namespace, context: harness.Run) -> str:
    tables, neutral_point, command = results["tables"], results["neutral_point"], context.command
    lines = [
        "# The papers' controllers alone, beside the experts",
        "",
        context.stack_line() + ".",
        f"Written by `{command}` ({context.elapsed:.0f} s). Speeds: the mean tracked velocity (the command's",
        "frame; QuadTrot: heading-frame forward, sideways) over the second half of the surviving runs.",
        "Run lengths: " + ", ".join(f"{env_id} {r[0]['seconds']:g} s" for env_id, r in tables.items() if r) + ".",
        "QuadPace-v0, QuadBound-v0 and QuadRun-v0 have no paper figures: [Raibert86] ran only the trot (Sec. V).",
    ]
    for env_id, rows in tables.items():
        lines += ["", f"## {env_id}", "", *NOTES.get(env_id, []), ""]
        has_note = any("note" in r for r in rows)
        has_stride = any("stride_m" in r for r in rows)
        header = "| configuration | command | survived | mean survival (s) | speed | falls |"
        header += (" heading |" if has_note else "") + (" stride (m) |" if has_stride else "")
        lines += [header, "|---" * (6 + has_note + has_stride) + "|"]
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
            if has_stride:
                cells.append(f"{r['stride_m']:.3f}" if "stride_m" in r else "-")
            lines.append("| " + " | ".join(cells) + " |")
        if env_id == "RaibertHopper-v0" and neutral_point is not None:
            lines += ["", *neutral_point_lines(neutral_point, command)]
    return "\n".join(lines).rstrip("\n") + "\n"


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--seconds", type=float, default=None, help="length of each run (s); default per robot: DEFAULT_SECONDS"
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="seeds of each configuration")
    parser.add_argument("--envs", nargs="+", default=list(PAPER_CHECKS), choices=list(PAPER_CHECKS))
    parser.add_argument("--processes", type=int, default=2, help="worker processes")


def check(args: argparse.Namespace) -> str | None:
    if not ((args.seconds is None or args.seconds >= 15.0) and args.processes >= 1):
        return "--seconds must be >= 15 (the hopper's measurement skips the first 10 s) and --processes >= 1"
    return None


def measure(args: argparse.Namespace, context: harness.Run) -> dict[str, Any]:
    """Each robot's rows (:data:`PAPER_CHECKS`), and the hopper's neutral-point measurement."""
    tables, neutral_point = {}, None
    for env_id in args.envs:
        seconds = args.seconds or DEFAULT_SECONDS[env_id]
        module_name, function = PAPER_CHECKS[env_id].split(":")
        rows = getattr(import_module(module_name), function)(seconds, args.seeds, args.processes)
        tables[env_id] = [dict(r, seconds=seconds) for r in rows]
        if env_id == "RaibertHopper-v0":
            seed = args.seeds[0]
            neutral_point = hopper_neutral_point(seconds, seed=seed)
            neutral_point["variants"] = {
                f"{label} ({seconds:g} s, seed {seed})": hopper_neutral_point(seconds, seed=seed, **scales)
                for label, scales in HOPPER_MODEL_VARIANTS.items()
            }
    return {"tables": tables, "neutral_point": neutral_point}


STUDY = harness.Study(
    module="legged_envs.train.studies.paper_check",
    description=__doc__.split("\n")[0],
    output="paper_check.md",
    arguments=arguments,
    run=measure,
    render=render,
    check=check,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
