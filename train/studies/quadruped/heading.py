"""Heading, turning and sideways steps of the QuadTrot expert, measured on long runs.

``python -m legged_envs.train.studies.quadruped.heading`` writes ``results/quadruped/heading.md`` (the committed
copy is ``reports/quadruped/heading.md``: ``--output`` it to replace that; the command
that made it heads the file, with its run time):

* **heading hold**: the heading change over ``--seconds`` (60 s) in each cell of the 25-cell grid
  forward {0, 0.5, 1.0, 1.25, 1.5} x sideways {-0.5, -0.25, 0, 0.25, 0.5} m/s, for
  ``QuadTrot-v0`` (no yaw sensor: the expert's heading comes from the stance kinematics) and
  for ``turning=True`` at zero yaw-rate command (the rate gyro), with the heading-frame speed
  error over the second half of each run;
* **yaw-rate steps** (``turning=True``): from 0 to +-0.3 and +-0.5 rad/s at forward 0, 0.5, 1.0
  and 1.5 m/s; the error of the mean yaw rate from 3 s after the step to the end;
* **sideways steps**: from 0 to +-0.3 and +-0.5 m/s at forward 0, 1.0 and 1.5 m/s; the overshoot
  of the step-by-step mean sideways velocity (each step: one lift-off to the next) beyond the
  command, as a share of the command.
"""

from __future__ import annotations

import argparse
import itertools
from typing import Any

import numpy as np

from legged_envs.baselines.quadruped import QuadrupedController
from legged_envs.quadruped import QuadrupedEnv
from legged_envs.rollout import Trace, run_episode
from legged_envs.train.studies import harness

FORWARD = (0.0, 0.5, 1.0, 1.25, 1.5)
SIDEWAYS = (-0.5, -0.25, 0.0, 0.25, 0.5)
YAW_STEPS = [(f, w) for f in (0.0, 0.5, 1.0, 1.5) for w in (0.3, -0.3, 0.5, -0.5)]
SIDEWAYS_STEPS = [(f, s) for f in (0.0, 1.0, 1.5) for s in (0.3, -0.3, 0.5, -0.5)]
#: when the step commands change (s), and how long after it the yaw-rate error is measured from
STEP_TIME = 3.0
YAW_SETTLE = 3.0


def step_response(
    first: list[float],
    second: list[float] | None,
    at: float,
    seconds: float,
    *,
    turning: bool = False,
    seed: int = 0,
) -> Trace:
    """The expert's episode with the command ``first`` until ``at`` seconds, then ``second``
    (``env.set_command``, as a joystick; ``None``: no change); the controller's state is the info
    entry ``controller_state``."""
    env = QuadrupedEnv(turning=turning)
    ctrl = QuadrupedController(env.design_constants)
    switch = round(at / env.dt)

    def on_step(step, obs, action, reward, info, env) -> None:
        info["controller_state"] = ctrl.state
        if second is not None and step + 1 == switch:
            env.unwrapped.set_command(second)

    trace = run_episode(
        env, ctrl, seed=seed, options={"command": first}, max_steps=round(seconds / env.dt), on_step=on_step
    )
    env.close()
    return trace


def heading_change_deg(trace: Trace) -> float:
    """Heading at the end of the episode minus at its reset (deg)."""
    yaw = np.unwrap(np.r_[trace.initial_info["yaw"], trace["yaw"]])
    return float(np.degrees(yaw[-1] - yaw[0]))


def step_means(trace: Trace, component: int) -> tuple[np.ndarray, np.ndarray]:
    """(time, mean) of the tracked velocity's ``component`` over each step of the trot, from one
    lift-off (the controller enters state 5 or 10) to the next."""
    state = trace["controller_state"]
    liftoffs = np.flatnonzero(np.isin(state[1:], (5, 10)) & ~np.isin(state[:-1], (5, 10))) + 1
    v = trace["tracked_velocity"][:, component]
    means = np.array([v[a:b].mean() for a, b in itertools.pairwise(liftoffs)])
    return trace.time[liftoffs[1:]], means


def overshoot(trace: Trace, component: int, target: float, after: float) -> float:
    """Largest step-mean beyond ``target`` after ``after`` seconds, as a share of ``target``
    (negative: it never got there)."""
    t, means = step_means(trace, component)
    late = means[t > after]
    peak = late.max() if target > 0 else late.min()
    return float((peak - target) / target)


def _grid_cell(job: tuple[bool, float, float, float]) -> dict[str, Any]:
    turning, forward, sideways, seconds = job
    command = [forward, sideways, 0.0] if turning else [forward, sideways]
    trace = step_response(command, None, seconds, seconds, turning=turning)
    half = trace.time > seconds / 2
    error = (trace["tracked_velocity"][half] - np.asarray(command)).mean(axis=0)
    return {
        "turning": turning,
        "command": command,
        "survived": not trace.terminated,
        "yaw_drift_deg": heading_change_deg(trace),
        "speed_error": error[:2].tolist(),
    }


def _yaw_step(job: tuple[float, float, float]) -> dict[str, Any]:
    forward, rate, seconds = job
    trace = step_response([forward, 0.0, 0.0], [forward, 0.0, rate], STEP_TIME, seconds, turning=True)
    late = trace.time > STEP_TIME + YAW_SETTLE
    return {
        "command": [forward, 0.0, rate],
        "survived": not trace.terminated,
        "yaw_rate_error": float(trace["tracked_velocity"][late, 2].mean() - rate),
        "speed_error": float(trace["tracked_velocity"][late, 0].mean() - forward),
    }


def _sideways_step(job: tuple[float, float, float]) -> dict[str, Any]:
    forward, sideways, seconds = job
    trace = step_response([forward, 0.0], [forward, sideways], STEP_TIME, seconds)
    t, means = step_means(trace, 1)
    return {
        "command": [forward, sideways],
        "survived": not trace.terminated,
        "overshoot": overshoot(trace, 1, sideways, STEP_TIME),
        "final": float(means[t > seconds - 2.0].mean()),
    }


def measure(args: argparse.Namespace, run: harness.Run) -> dict[str, Any]:
    """The three sets of runs of the module docstring."""
    seconds, step_seconds, processes = args.seconds, args.step_seconds, args.processes
    grid = [(turning, f, s, seconds) for turning in (False, True) for f in FORWARD for s in SIDEWAYS]
    return {
        "grid": harness.map_cases(_grid_cell, grid, processes),
        "yaw_steps": harness.map_cases(_yaw_step, [(f, w, step_seconds) for f, w in YAW_STEPS], processes),
        "sideways_steps": harness.map_cases(
            _sideways_step, [(f, s, step_seconds) for f, s in SIDEWAYS_STEPS], processes
        ),
    }


def render(results: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    seconds, step_seconds = args.seconds, args.step_seconds
    lines = [
        "# QuadTrot expert: heading hold, turning, sideways steps",
        "",
        run.stack_line() + ".",
        f"Written by `{run.command}` ({run.elapsed:.0f} s). Seed 0. Targets of issue 11: heading drift under 2 deg",
        "over 60 s in every cell; yaw-rate error under 0.05 rad/s at +-0.3 and +-0.5 rad/s; sideways",
        "step overshoot under 20 %.",
        "",
        f"## Heading change over {seconds:g} s (deg) and heading-frame speed error over the second half (m/s)",
        "",
        "`QuadTrot-v0` has no yaw sensor: its expert integrates the heading from the stance kinematics",
        "(the turn of the feet that have been on the ground for 0.19 of the stance time; in flight, the",
        "yaw rate that conserves the angular momentum about the vertical as the legs swing; held while a",
        "landing foot settles; see `legged_envs.baselines.quadruped.heading_estimate`). What it cannot see: the yaw",
        "impulse of a landing, and the settled feet's remaining slip (a median 10-12 mm/s in the trot on",
        "the model's elliptic friction cones: `python -m legged_envs.train.studies.quadruped.physics_check`).",
        "`turning=True` adds the rate gyro (and the yaw-rate command, here 0).",
        "",
        "| forward | sideways | QuadTrot-v0 heading | error (x, y) | turning=True heading | error (x, y) |",
        "|---|---|---|---|---|---|",
    ]
    cells = {(r["turning"], r["command"][0], r["command"][1]): r for r in results["grid"]}

    def cell(r: dict[str, Any]) -> str:
        if not r["survived"]:
            return "fell | -"
        return f"{r['yaw_drift_deg']:+.2f} | ({r['speed_error'][0]:+.3f}, {r['speed_error'][1]:+.3f})"

    for f, s in itertools.product(FORWARD, SIDEWAYS):
        lines.append(f"| {f:g} | {s:g} | {cell(cells[(False, f, s)])} | {cell(cells[(True, f, s)])} |")
    for turning, label in ((False, "QuadTrot-v0"), (True, "turning=True")):
        drifts = [abs(r["yaw_drift_deg"]) for r in results["grid"] if r["turning"] == turning]
        within = sum(d < 2.0 for d in drifts)
        lines.append(
            f"\nLargest |heading change|, {label}: **{max(drifts):.2f} deg**; under the 2 deg target in "
            f"{within} of {len(drifts)} cells."
        )
    lines += [
        "",
        f"## Yaw-rate steps (turning=True; step at {STEP_TIME:g} s, {step_seconds:g} s runs, mean from "
        f"{STEP_TIME + YAW_SETTLE:g} s)",
        "",
        "| forward (m/s) | yaw rate (rad/s) | yaw-rate error (rad/s) | forward speed error (m/s) |",
        "|---|---|---|---|",
    ]
    for r in results["yaw_steps"]:
        f, _, w = r["command"]
        body = f"{r['yaw_rate_error']:+.4f} | {r['speed_error']:+.3f}" if r["survived"] else "fell | -"
        lines.append(f"| {f:g} | {w:+g} | {body} |")
    worst = max(abs(r["yaw_rate_error"]) for r in results["yaw_steps"])
    lines += [
        f"\nLargest |yaw-rate error|: **{worst:.4f} rad/s**.",
        "",
        f"## Sideways steps (from 0 at {STEP_TIME:g} s, {step_seconds:g} s runs; step-by-step means)",
        "",
        "| forward (m/s) | sideways (m/s) | overshoot | mean over the last 2 s (m/s) |",
        "|---|---|---|---|",
    ]
    for r in results["sideways_steps"]:
        f, s = r["command"]
        body = f"{100 * r['overshoot']:.1f} % | {r['final']:+.3f}" if r["survived"] else "fell | -"
        lines.append(f"| {f:g} | {s:+g} | {body} |")
    worst = max(r["overshoot"] for r in results["sideways_steps"])
    within = sum(r["overshoot"] < 0.2 for r in results["sideways_steps"])
    lines.append(
        f"\nLargest overshoot: **{100 * worst:.1f} %**; under the 20 % target in {within} of "
        f"{len(results['sideways_steps'])} steps."
    )
    return "\n".join(lines) + "\n"


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=60.0, help="length of the heading-hold runs (s)")
    parser.add_argument("--step-seconds", type=float, default=15.0, help="length of the step runs (s)")
    parser.add_argument("--processes", type=int, default=2, help="worker processes")


def check(args: argparse.Namespace) -> str | None:
    if not (args.seconds > 0 and args.step_seconds > STEP_TIME + YAW_SETTLE + 2.0 and args.processes >= 1):
        return f"--seconds must be > 0, --step-seconds > {STEP_TIME + YAW_SETTLE + 2.0:g}, --processes >= 1"
    return None


STUDY = harness.Study(
    module="legged_envs.train.studies.quadruped.heading",
    description=__doc__.split("\n")[0],
    output="quadruped/heading.md",
    arguments=arguments,
    run=measure,
    render=render,
    check=check,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
