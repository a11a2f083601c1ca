"""The margins of ``QuadRun-v0``'s gait changes and speed changes, on ramps and resampled commands.

It measures the margins of the expert's gait changes and speed changes (:func:`margin_check`): the
largest |roll| in the second after each change out of the bound, and falls, on the ramps of
``--ramp-seconds`` (30 and 60 s: the test's and the report's) for ``--seeds`` seeds; and falls of
``QuadRun-v0`` with its command resampled every ``--resample-interval`` s (2), episodes of
``--episode-seconds`` (30), seeds 0 to ``--resampled-seeds`` - 1 (20; ``--first-seed`` shifts
both). ``--unfixed`` runs the expert as it was before the unsynchronized hand-over flight and the
trot's command slew (:data:`UNFIXED_EXPERT`); ``--sync-handover`` and ``--trot-slew`` set one of
the two (``sync_handover_flight=True``; the trot's ``command_slew``, m/s per s, ``inf`` off)::

    python -m legged_envs.train.studies.quadruped.gait_margins --seeds 10
    python -m legged_envs.train.studies.quadruped.gait_margins --seeds 10 --unfixed
    python -m legged_envs.train.studies.quadruped.gait_margins --seeds 0 --trot-slew 0.35

The report is the tables as they are quoted in ``reports/quadruped/gait_change_margins.md``, under
the command and the MuJoCo version that made them.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from legged_envs.baselines.quadruped.gait_choice import GaitChoiceController
from legged_envs.quadruped import RUN_GAITS, QuadRunEnv
from legged_envs.rollout import Trace, run_episode
from legged_envs.train.studies import harness
from legged_envs.train.studies.quadruped.gait_choice import TRANSITION_TIME, run_ramp, summarize_ramp

#: the keywords of ``GaitChoiceController`` that give the expert as it was before the hand-over
#: flight went unsynchronized and the trot's command was slew-limited (``--check --unfixed``)
UNFIXED_EXPERT: dict[str, Any] = {"sync_handover_flight": True, "gait_kwargs": {"trot": {"command_slew": np.inf}}}
#: the speed over the last this many seconds (a running mean) whose lowest value ``--check`` reports
SPEED_WINDOW = 0.5


def run_resampled(
    seed: int, seconds: float = 30.0, interval: float = 2.0, expert_kwargs: dict[str, Any] | None = None
) -> Trace:
    """One ``QuadRun-v0`` episode of ``seconds`` with its command resampled every ``interval`` s (the
    registered keyword ``command_resample_interval``) and its expert (``expert_kwargs``); the info
    entry ``controller_gait`` (index in ``RUN_GAITS``) is recorded each step."""
    env = QuadRunEnv(command_resample_interval=interval)
    ctrl = GaitChoiceController(env.design_constants, **(expert_kwargs or {}))

    def hook(step, obs, action, reward, info, env) -> None:
        info["controller_gait"] = RUN_GAITS.index(ctrl.gait)

    trace = run_episode(env, ctrl, seed=seed, max_steps=round(seconds / env.dt), on_step=hook)
    env.close()
    trace.text["gait_changes"] = json.dumps(ctrl.changes)
    return trace


def summarize_resampled(trace: Trace) -> dict[str, Any]:
    """Whether it fell, the lowest :data:`SPEED_WINDOW` s running mean of the forward speed, and for a
    fall the gait run and the last three commands (time, forward command) before it."""
    n = max(1, int(round(SPEED_WINDOW / trace.dt)))
    v = trace["forward_velocity"]
    mean = np.convolve(v, np.ones(n) / n, mode="valid") if len(v) >= n else v
    command = trace["command"][:, 0]
    steps = [0, *(np.flatnonzero(np.diff(command)) + 1)]
    return {
        "seed": trace.seed,
        "survived": not trace.terminated,
        "termination_reason": trace.termination_reason,
        "t_end": trace.duration,
        "lowest_speed": float(mean.min()),
        "gait": RUN_GAITS[int(trace["controller_gait"][-1])],
        "last_commands": [(float(trace.time[k] - trace.dt), float(command[k])) for k in steps[-3:]],
        "changes": len(json.loads(trace.text.get("gait_changes", "[]"))),
    }


def margin_check(
    ramp_seconds: tuple[float, ...] = (30.0, 60.0),
    seeds: int = 10,
    resampled_seeds: int = 20,
    interval: float = 2.0,
    episode_seconds: float = 30.0,
    first_seed: int = 0,
    expert_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The measurements (module docstring): per ramp length, per seed, each gait change
    (:func:`summarize_ramp`'s figures) and the fall; per resampled episode, :func:`summarize_resampled`."""
    import mujoco

    top = float(QuadRunEnv().command_range[0, 1])
    out: dict[str, Any] = {"mujoco": mujoco.__version__, "ramps": {}, "resampled": []}
    for seconds in ramp_seconds:
        rows = []
        for seed in range(first_seed, first_seed + seeds):
            rows.append(summarize_ramp(run_ramp(seconds, top, seed, expert_kwargs=expert_kwargs)))
        out["ramps"][seconds] = rows
    for seed in range(first_seed, first_seed + resampled_seeds):
        trace = run_resampled(seed, episode_seconds, interval, expert_kwargs=expert_kwargs)
        out["resampled"].append(summarize_resampled(trace))
    return out


def render_check(check: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    """The tables of :func:`margin_check`, headed by the command and the MuJoCo version (the form
    ``reports/quadruped/gait_change_margins.md`` quotes them in)."""
    interval, episode_seconds = args.resample_interval, args.episode_seconds
    lines = [f"`{run.command}` (mujoco {check['mujoco']})", ""]
    for seconds, rows in check["ramps"].items():  # JSON keys: the ramp lengths as strings
        seconds = float(seconds)
        out_of_bound = [c for r in rows for c in r["changes"] if c["from"] == "bound"]
        rolls = [c["roll_max_deg"] for c in out_of_bound]
        lines += [
            f"Ramp 0 -> top -> 0 m/s over {seconds:g} s: falls {sum(not r['survived'] for r in rows)} of "
            f"{len(rows)}; largest |roll| in the {TRANSITION_TIME:g} s after a change out of the bound "
            + (f"{min(rolls):.1f}-{max(rolls):.1f} deg ({len(rolls)} changes)" if rolls else "- (no such change)"),
            "",
            "| seed | fell | change: time s, from -> to, command, speed (m/s), max roll (deg) |",
            "|---|---|---|",
        ]
        for r in rows:
            fell = f"{r['termination_reason']} at {r['t_end']:.2f} s" if not r["survived"] else "no"
            ch = "; ".join(
                f"{c['time']:.2f} {c['from']} -> {c['to']} {c['command']:.2f} {c['speed']:.2f} {c['roll_max_deg']:.1f}"
                for c in r["changes"]
            )
            lines.append(f"| {r['seed']} | {fell} | {ch or 'none'} |")
        lines.append("")
    rows = check["resampled"]
    lines += [
        f"QuadRun-v0, command resampled every {interval:g} s, {episode_seconds:g} s: falls "
        f"{sum(not r['survived'] for r in rows)} of {len(rows)}; lowest {SPEED_WINDOW:g} s mean forward speed "
        f"{min(r['lowest_speed'] for r in rows):.2f} m/s",
        "",
        "| seed | fell | gait changes | lowest speed (m/s) | last commands (s: m/s) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        fell = f"{r['termination_reason']} at {r['t_end']:.2f} s ({r['gait']})" if not r["survived"] else "no"
        last = ", ".join(f"{t:.0f}: {v:.2f}" for t, v in r["last_commands"]) if not r["survived"] else ""
        lines.append(f"| {r['seed']} | {fell} | {r['changes']} | {r['lowest_speed']:.2f} | {last} |")
    return "\n".join(lines) + "\n"


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, default=3, help="ramp seeds 0..N-1 (0: no ramp)")
    parser.add_argument("--ramp-seconds", type=float, nargs="+", default=[30.0, 60.0], help="ramp lengths")
    parser.add_argument("--resampled-seeds", type=int, default=20, help="resampled-command episodes")
    parser.add_argument("--resample-interval", type=float, default=2.0, help="command_resample_interval")
    parser.add_argument("--episode-seconds", type=float, default=30.0, help="resampled episode length")
    parser.add_argument("--first-seed", type=int, default=0, help="the first seed")
    parser.add_argument("--unfixed", action="store_true", help="the expert as before (UNFIXED_EXPERT)")
    parser.add_argument("--trot-slew", type=float, default=None, help="the trot's command_slew (inf: off)")
    parser.add_argument("--sync-handover", action="store_true", help="sync_handover_flight=True")


def check(args: argparse.Namespace) -> str | None:
    if args.seeds < 0:
        return "--seeds must be >= 0"
    if not (all(t > 2.0 for t in args.ramp_seconds) and args.resampled_seeds >= 0 and args.first_seed >= 0):
        return "--ramp-seconds must be > 2, --resampled-seeds and --first-seed >= 0"
    if not (args.resample_interval > 0 and args.episode_seconds > 0):
        return "--resample-interval and --episode-seconds must be > 0"
    if args.trot_slew is not None and not args.trot_slew > 0:
        return "--trot-slew must be > 0 (m/s per s; inf: off)"
    return None


def expert_keywords(args: argparse.Namespace) -> dict[str, Any]:
    """``GaitChoiceController``'s keywords that ``--unfixed``, ``--sync-handover`` and ``--trot-slew`` set."""
    expert_kwargs = dict(UNFIXED_EXPERT) if args.unfixed else {}
    if args.sync_handover:
        expert_kwargs["sync_handover_flight"] = True
    if args.trot_slew is not None:
        expert_kwargs["gait_kwargs"] = {"trot": {"command_slew": args.trot_slew}}
    return expert_kwargs


STUDY = harness.Study(
    module="legged_envs.train.studies.quadruped.gait_margins",
    description=__doc__.split("\n")[0],
    output="quadruped/gait_margins.md",
    arguments=arguments,
    run=lambda args, run: margin_check(
        tuple(args.ramp_seconds),
        args.seeds,
        args.resampled_seeds,
        args.resample_interval,
        args.episode_seconds,
        args.first_seed,
        expert_keywords(args),
    ),
    render=render_check,
    check=check,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
