"""RABBIT's expert when the command changes: resampled commands and speed steps.

``python -m legged_envs.train.studies.rabbit.transitions`` measures the two things a joystick does to the
expert of ``RabbitRun-v0`` and prints them as tables (``reports/rabbit/transitions.md``):

* :func:`resampling_run`: an episode of ``RabbitRun-v0`` whose command is redrawn every
  ``command_resample_interval`` s from ``command_range`` (the training task with resampling).
  Clean = it runs to the end; otherwise it fell (``hip_too_low``, ...) or it stopped running
  (``stopped_running``: no flight phase for two step periods, the env's own termination).
* :func:`step_response`: the robot runs at ``v0``; after ``settle`` s the command steps to
  ``v1`` (``env.set_command``, as a joystick). A *stride* here is one running step, landing to landing (the
  controller's stride-to-stride regulator acts once per running step); its speed is the hip's
  forward travel over it divided by its duration. Settled = every stride from then on (at
  least ``confirm`` of them) within ``tolerance`` m/s of ``v1``; ``strides`` counts the strides
  of the new command before that.

Speeds are measured on the simulator's hip, not on the expert's estimate.
"""

from __future__ import annotations

import argparse
import itertools
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from legged_envs.baselines.rabbit.gaits import load_gaits, model_key
from legged_envs.baselines.rabbit.hzd import RabbitHZDController
from legged_envs.fileio import atomic_write_json
from legged_envs.rollout import run_episode
from legged_envs.stack import stack_line
from legged_envs.train.studies.rabbit.evaluate import family_env


def _hook(
    controller: RabbitHZDController,
    landings: list[tuple[float, float]],
    switch=None,
    stop=None,
    stance: list[tuple[float, float, bool]] | None = None,
):
    """An ``on_step`` hook of :func:`~legged_envs.rollout.run_episode`: appends (time, hip x) at
    each landing of ``controller``; ``switch = (time, command)`` sets the env's command then
    (``set_command``, as a joystick); ``stop(landings)`` ends the episode when true; ``stance``
    gets (time, max |y|, torque at the saturation) of every stance step after the impact."""
    seen = [0]

    def on_step(step, obs, action, reward, info, env) -> bool:
        base = env.unwrapped
        if switch is not None and abs(base.data.time - switch[0]) < 0.5 * base.dt:
            base.set_command(switch[1])
        if stance is not None and controller.phase == "stance" and not controller.impact_in_progress:
            saturated = bool(np.abs(controller.last_u).max() >= controller.torque_saturation - 1e-9)
            stance.append((float(base.data.time), float(np.abs(controller.y).max()), saturated))
        events = controller.events[seen[0] :]
        seen[0] = len(controller.events)
        if any(kind == "landing" for _, kind in events):
            landings.append((float(base.data.time), float(info["x_position"])))
            return bool(stop is not None and stop(landings))
        return False

    return on_step


def resampling_run(
    torso_mass: float,
    interval: float,
    command_range: tuple[float, float],
    seed: int,
    seconds: float = 60.0,
    controller_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One episode with the command redrawn every ``interval`` s; outcome ``"clean"`` (ran
    ``seconds``), ``"fell"`` or ``"stopped running"``, with the env's termination reason."""
    env = family_env({"torso_mass": torso_mass, "command_range": command_range, "command_resample_interval": interval})
    ctrl = RabbitHZDController(env.design_constants, **(controller_kwargs or {}))
    landings: list[tuple[float, float]] = []
    trace = run_episode(env, ctrl, seed=seed, max_steps=int(round(seconds / env.dt)), on_step=_hook(ctrl, landings))
    env.close()
    reason = trace.termination_reason
    commands = trace["command"]
    return {
        "torso_mass": float(torso_mass),
        "interval": float(interval),
        "command_range": [float(v) for v in command_range],
        "seed": int(seed),
        "outcome": "clean" if reason is None else "stopped running" if reason == "stopped_running" else "fell",
        "termination_reason": reason,
        "seconds": float(trace.duration),
        "commands": int(1 + np.count_nonzero(np.diff(commands.reshape(len(commands), -1)[:, 0]))),
        "landings": len(landings),
    }


def step_response(
    torso_mass: float,
    v0: float,
    v1: float,
    seed: int = 0,
    settle: float = 3.0,
    tolerance: float = 0.03,
    confirm: int = 10,
    max_strides: int = 80,
    controller_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The command steps from ``v0`` to ``v1`` after ``settle`` s (see the module docstring);
    ``strides`` (None if not settled within ``max_strides`` strides of the new command), the
    slowest and fastest stride after the step, the outcome, and for the first stance after the
    step (the first under the new command's gait) the largest virtual-constraint output |y|
    (rad) and the share of its control periods with a torque at the saturation."""
    env = family_env({"torso_mass": torso_mass})
    ctrl = RabbitHZDController(env.design_constants, **(controller_kwargs or {}))
    landings: list[tuple[float, float]] = []
    stance: list[tuple[float, float, bool]] = []

    def new_strides(marks: list[tuple[float, float]]) -> np.ndarray:
        t, x = np.array(marks).T if marks else (np.zeros(0), np.zeros(0))
        speeds = np.diff(x) / np.diff(t)
        return speeds[t[:-1] >= settle - 1e-9]  # strides begun under the new command

    def settled(marks: list[tuple[float, float]]) -> bool:
        v = new_strides(marks)
        return len(v) >= max_strides or (len(v) >= confirm and bool(np.all(np.abs(v[-confirm:] - v1) <= tolerance)))

    max_steps = int(round((settle + 2.0 * max_strides * 0.6) / env.dt))
    trace = run_episode(
        env,
        ctrl,
        seed=seed,
        options={"command": v0},
        max_steps=max_steps,
        on_step=_hook(ctrl, landings, (settle, v1), settled, stance),
    )
    dt = env.dt
    env.close()
    v = new_strides(landings)
    off = np.flatnonzero(np.abs(v - v1) > tolerance)
    first_in = int(off[-1] + 1) if len(off) else 0
    done = trace.termination_reason is None and len(v) - first_in >= confirm
    # the gait changes at the first landing the expert registers with the new command
    after = [t for t, _ in landings if t > settle + 0.5 * dt]
    first = [(y, sat) for t, y, sat in stance if len(after) >= 1 and after[0] < t < (after[1:] or [np.inf])[0]]
    return {
        "torso_mass": float(torso_mass),
        "v0": float(v0),
        "v1": float(v1),
        "seed": int(seed),
        "outcome": "ran" if trace.termination_reason is None else trace.termination_reason,
        "strides": first_in if done else None,
        "slowest": float(v.min()) if len(v) else float("nan"),
        "fastest": float(v.max()) if len(v) else float("nan"),
        "first_stance_max_y": max((y for y, _ in first), default=float("nan")),
        "first_stance_saturated": float(np.mean([sat for _, sat in first])) if first else float("nan"),
        "stride_speeds": v.tolist(),
    }


def _job(args: tuple[str, dict[str, Any]]) -> dict[str, Any]:
    kind, kwargs = args
    return resampling_run(**kwargs) if kind == "resampling" else step_response(**kwargs)


def _pair(text: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two speeds A:B in m/s, e.g. 0.5:1.5; got {text!r}") from None
    return low, high


def _print_resampling(runs: list[dict[str, Any]], who: str, args: argparse.Namespace) -> None:
    print(f"RabbitRun-v0, {who}: command resampled every interval, {args.seconds:g} s episodes, seeds {args.seeds}")
    print()
    print("| torso (kg) | command range (m/s) | interval (s) | clean | fell | stopped running | commands per run |")
    print("|---|---|---|---|---|---|---|")
    for m, r, i in itertools.product(args.torso_masses, args.ranges, args.intervals):
        rs = [x for x in runs if x["torso_mass"] == m and tuple(x["command_range"]) == r and x["interval"] == i]
        count = {k: sum(x["outcome"] == k for x in rs) for k in ("clean", "fell", "stopped running")}
        print(
            f"| {m:g} | {r[0]:g}-{r[1]:g} | {i:g} | {count['clean']}/{len(rs)} | {count['fell']} "
            f"| {count['stopped running']} | {min(x['commands'] for x in rs)}-{max(x['commands'] for x in rs)} |"
        )
    print()
    bad = [x for x in runs if x["outcome"] != "clean"]
    failures = "".join(
        f"; {x['torso_mass']:g} kg {x['command_range']} every {x['interval']:g} s seed {x['seed']}: "
        f"{x['termination_reason']} after {x['seconds']:.1f} s"
        for x in bad
    )
    print(f"clean: {len(runs) - len(bad)} of {len(runs)}{failures}")


def _cell(x: dict[str, Any]) -> str:
    if x["outcome"] == "stopped_running":
        return "S"
    if x["outcome"] != "ran":
        return "F"
    return "-" if x["strides"] is None else str(x["strides"])


def _print_step_table(steps: list[dict[str, Any]], speeds: list[float], mass: float, who: str) -> None:
    rs = {(x["v0"], x["v1"]): x for x in steps if x["torso_mass"] == mass}
    print()
    print(
        f"Speed steps, torso {mass:g} kg, {who}: strides (running steps) after the step until every later stride "
        f"is within 0.03 m/s of the new command (rows: from, columns: to; F = fell, S = stopped running, "
        f"- = not settled in 80 strides)"
    )
    print()
    print("| from \\ to | " + " | ".join(f"{v:.2f}" for v in speeds) + " |")
    print("|---" * (len(speeds) + 1) + "|")
    for a in speeds:
        print(f"| {a:.2f} | " + " | ".join("" if (a, b) not in rs else _cell(rs[(a, b)]) for b in speeds) + " |")
    done = [x["strides"] for x in rs.values() if x["strides"] is not None]
    print()
    if done:
        print(
            f"{len(done)} of {len(rs)} steps settled; strides: median {np.median(done):.0f}, max {max(done)}; "
            f"slowest stride after a step down {min(x['slowest'] for x in rs.values()):.3f} m/s"
        )
    else:
        print(f"0 of {len(rs)} steps settled")


def _print_pairs(steps: list[dict[str, Any]], who: str) -> None:
    print(f"Speed steps, {who}: the first stance under the new command's gait, and the outcome")
    print()
    print(
        "| torso (kg) | step (m/s) | outcome | strides to settle | max abs(y) in the first stance (rad) "
        "| share of it at the torque saturation | slowest stride (m/s) |"
    )
    print("|---|---|---|---|---|---|---|")
    for x in steps:
        print(
            f"| {x['torso_mass']:g} | {x['v0']:g} -> {x['v1']:g} | {x['outcome']} | {_cell(x)} "
            f"| {x['first_stance_max_y']:.3f} | {x['first_stance_saturated']:.2f} | {x['slowest']:.3f} |"
        )


def main(argv: list[str] | None = None) -> int:
    """``python -m legged_envs.train.studies.rabbit.transitions``: the expert under resampled commands and under
    a step between every ordered pair of shipped gait speeds (or the ``--pairs`` given), for
    each torso mass."""
    ap = argparse.ArgumentParser(description=main.__doc__.split("\n\n")[0])
    ap.add_argument("--torso-masses", type=float, nargs="+", default=[12.0, 17.0])
    ap.add_argument("--intervals", type=float, nargs="*", default=[1.0, 2.0, 4.0], help="resampling intervals (s)")
    ap.add_argument("--ranges", type=_pair, nargs="*", default=[(0.5, 1.0), (0.5, 1.5)], help="LOW:HIGH (m/s)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--seconds", type=float, default=60.0, help="length of a resampling episode")
    ap.add_argument("--steps", action=argparse.BooleanOptionalAction, default=True, help="the speed steps")
    ap.add_argument("--pairs", type=_pair, nargs="*", default=None, help="V0:V1 steps instead of every shipped pair")
    ap.add_argument("--step-seed", type=int, default=0)
    ap.add_argument("--paper", action="store_true", help="the paper's controller (every addition off)")
    ap.add_argument("--no-gait-schedule", action="store_true", help="the expert with gait_window=None")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=None, help="JSON file for every run's figures")
    args = ap.parse_args(argv)
    print(stack_line())
    ctrl_kwargs: dict[str, Any] = {"paper": True} if args.paper else {}
    if args.no_gait_schedule:
        ctrl_kwargs["gait_window"] = None
    who = "the paper's controller" if args.paper else "the expert" + (" without gait schedule" * args.no_gait_schedule)
    jobs = [
        ("resampling", {"torso_mass": m, "interval": i, "command_range": r, "seed": s, "seconds": args.seconds})
        for m, r, i, s in itertools.product(args.torso_masses, args.ranges, args.intervals, args.seeds)
    ]
    shipped = {
        m: sorted({round(g.speed, 3) for g in load_gaits(None, model_key({"torso_mass": m}))})
        for m in args.torso_masses
    }
    if args.steps:
        jobs += [
            ("step", {"torso_mass": m, "v0": a, "v1": b, "seed": args.step_seed})
            for m in args.torso_masses
            for a, b in (args.pairs if args.pairs is not None else itertools.permutations(shipped[m], 2))
        ]
    for _, kwargs in jobs:
        kwargs["controller_kwargs"] = ctrl_kwargs
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(_job, jobs))
    runs = [r for r in results if "interval" in r]
    steps = [r for r in results if "v0" in r]
    if runs:
        _print_resampling(runs, who, args)
    if steps and args.pairs is not None:
        _print_pairs(steps, who)
    elif steps:
        for m in args.torso_masses:
            _print_step_table(steps, shipped[m], m, who)
    if args.out is not None:
        atomic_write_json(args.out, results, indent=1, sort_keys=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
