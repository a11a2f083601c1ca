"""The gait-choice report: ``QuadRun-v0``'s expert on a speed ramp, against each single gait.

``python -m legged_envs.train.studies.quadruped.gait_choice`` runs ``QuadRun-v0`` on a speed ramp, 0 to
the top of its command range and back over ``--seconds`` (60 s), for ``--seeds`` seeds, and each
single gait on the same ramp within the speeds where it runs
(``reports/quadruped/cost_of_transport.json``), and writes ``results/quadruped/gait_choice.md``
(``--output`` the committed ``reports/quadruped/gait_choice.md`` to replace it)
(where it switches, falls, the cost of transport over the ramp against each single gait), its
results beside it (``.json``) and ``gait_choice.png`` beside it (speed, command, active gait,
pitch and roll over the ramp).
Each ``--schedule`` runs another gait schedule after the default one. The expert is
:class:`~legged_envs.baselines.quadruped.gait_choice.GaitChoiceController`.

The margins of its gait and speed changes are :mod:`~legged_envs.train.studies.quadruped.gait_margins`.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.baselines.quadruped.gait_choice import GaitChoiceController
from legged_envs.baselines.quadruped.virtual_leg import QuadrupedController
from legged_envs.metrics import episode_metrics
from legged_envs.quadruped import GAIT_COMMAND_RANGE, RUN_GAITS, QuadRunEnv, QuadrupedEnv
from legged_envs.rollout import Trace, run_episode
from legged_envs.train.studies import harness
from legged_envs.train.studies.quadruped.cost_of_transport import trace_segment

#: where the single-gait speed ranges are read from (written by legged_envs.train.studies.quadruped.cost_of_transport)
COT_RESULTS = Path("reports/quadruped/cost_of_transport.json")
#: the comparison window reaches this far beyond a gait's measured speeds (half the speed step of
#: the cost-of-transport sweep, m/s)
WINDOW_MARGIN = 0.05
#: the transition figures of a gait change are taken over this long after it (s)
TRANSITION_TIME = 1.0


def ramp_command(t: float, seconds: float, top: float) -> float:
    """The forward command of the ramp: 0 to ``top`` over the first half of ``seconds``, back to 0
    over the second half (m/s)."""
    half = 0.5 * seconds
    return top * max(0.0, min(t / half, (seconds - t) / half, 1.0))


def run_ramp(
    seconds: float,
    top: float,
    seed: int,
    gait: str | None = None,
    speed_range: tuple[float, float] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    expert_kwargs: dict[str, Any] | None = None,
) -> Trace:
    """One ramp episode. ``gait`` None: ``QuadRunEnv`` with its expert (:class:`GaitChoiceController`,
    with ``expert_kwargs``); else ``QuadrupedEnv(gait=gait)`` with its expert, the ramp command
    clipped to ``speed_range``.
    The info entries ``controller_gait`` (index in ``RUN_GAITS`` of the gait the controller runs),
    ``controller_state`` (Table I) and ``ramp_command`` are recorded each step."""
    if gait is None:
        env = QuadRunEnv(command_range=((0.0, top), (0.0, 0.0)), **(env_kwargs or {}))
        ctrl: Any = GaitChoiceController(env.design_constants, **(expert_kwargs or {}))
    else:
        env = QuadrupedEnv(gait=gait, command_range=((0.0, top), (0.0, 0.0)), **(env_kwargs or {}))
        ctrl = QuadrupedController(env.design_constants)
    low, high = speed_range if speed_range is not None else (0.0, top)
    dt = env.dt

    def command(t: float) -> float:
        return min(max(ramp_command(t, seconds, top), low), high)

    def hook(step, obs, action, reward, info, env) -> None:
        info["ramp_command"] = ramp_command((step + 1) * dt, seconds, top)
        info["controller_state"] = ctrl.state
        info["controller_gait"] = RUN_GAITS.index(ctrl.gait if gait is None else gait)
        env.unwrapped.set_command([command((step + 1) * dt), 0.0])

    trace = run_episode(
        env, ctrl, seed=seed, options={"command": [command(0.0), 0.0]}, max_steps=round(seconds / dt), on_step=hook
    )
    env.close()
    if gait is None:
        trace.text["gait_changes"] = json.dumps(ctrl.changes)
    return trace


def _window_cot(trace: Trace, mask: np.ndarray) -> float:
    """Cost of transport (``episode_metrics``, the suite's definition) over the rows of ``mask``:
    each stretch of consecutive rows is a :func:`trace_segment`; the stretches' work and distance
    add up (work = CoT x m g |distance|)."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    work = distance = 0.0
    for first, last in zip(edges[::2], edges[1::2], strict=True):
        if last - first < 2:
            continue
        start = trace.time[first - 1] if first > 0 else 0.0
        part = trace_segment(trace, start, trace.time[last - 1])
        m = episode_metrics(part, settling_time=0.0)
        if np.isfinite(m["cost_of_transport"]):
            work += m["cost_of_transport"] * part.mass * part.gravity * abs(m["distance"])
            distance += abs(m["distance"])
    return work / (trace.mass * trace.gravity * distance) if distance > 0 else float("nan")


def gait_ranges(path: Path = COT_RESULTS) -> dict[str, tuple[float, float] | None]:
    """The lowest and highest command at which each gait runs, from the cost-of-transport results
    (None where it runs at no speed, or the file is missing). A gait that runs from the first
    speed measured for it runs from the bottom of its ``GAIT_COMMAND_RANGE`` (0 for the trot)."""
    if not path.is_file():
        return {g: None for g in RUN_GAITS}
    record = json.loads(path.read_text())
    rows = record.get("results", record)["rows"]  # the harness's results file, or the former {"rows": ...}
    out: dict[str, tuple[float, float] | None] = {}
    for g in RUN_GAITS:
        speeds = [r["speed"] for r in rows if r["gait"] == g and r["runs"]]
        if not speeds:
            out[g] = None
            continue
        low = min(speeds)
        if low == min(r["speed"] for r in rows if r["gait"] == g):
            low = min(low, GAIT_COMMAND_RANGE[g][0][0])
        out[g] = (low, max(speeds))
    return out


def summarize_ramp(trace: Trace) -> dict[str, Any]:
    m = episode_metrics(trace, settling_time=0.0)
    changes = []
    for t, old, new in json.loads(trace.text.get("gait_changes", "[]")):
        k = min(int(round(t / trace.dt)), len(trace) - 1)
        after = slice(k, min(len(trace), k + int(round(TRANSITION_TIME / trace.dt))))
        changes.append(
            {
                "time": t,
                "from": old,
                "to": new,
                "command": float(trace["command"][k, 0]),
                "speed": float(np.mean(trace["forward_velocity"][max(0, k - 100) : k + 1])),
                "pitch_max_deg": float(np.degrees(np.abs(trace["pitch"][after]).max())),
                "roll_max_deg": float(np.degrees(np.abs(trace["roll"][after]).max())),
                "height_min": float(trace["z_position"][after].min()),
            }
        )
    return {
        "seed": trace.seed,
        "survived": not trace.terminated,
        "termination_reason": trace.termination_reason,
        "t_end": trace.duration,
        "cost_of_transport": m["cost_of_transport"],
        "distance": m["distance"],
        "pitch_max_deg": float(np.degrees(np.abs(trace["pitch"]).max())),
        "roll_max_deg": float(np.degrees(np.abs(trace["roll"]).max())),
        "speed_error_rms": float(np.sqrt(np.mean((trace["forward_velocity"] - trace["command"][:, 0]) ** 2))),
        "changes": changes,
    }


def plot_ramp(trace: Trace, path: Path, title: str) -> None:
    """Speed and command, requested and active gait, pitch and roll over the ramp."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trace.time
    n = max(1, int(round(0.5 / trace.dt)))
    speed = np.convolve(trace["forward_velocity"], np.ones(n) / n, mode="same")
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 7.0), sharex=True)
    ax = axes[0]
    ax.plot(t, trace["forward_velocity"], color="0.8", lw=0.5, label="forward velocity")
    ax.plot(t, speed, color="k", lw=1.2, label="forward velocity, 0.5 s mean")
    ax.plot(t, trace["ramp_command"], "--", color="tab:orange", label="command")
    ax.set_ylabel("m/s")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title, fontsize=9)
    ax = axes[1]
    ax.step(t, trace["gait_index"], where="post", color="tab:gray", lw=3, alpha=0.5, label="asked for (env)")
    ax.step(t, trace["controller_gait"], where="post", color="tab:blue", label="run (controller)")
    ax.set_yticks(range(len(RUN_GAITS)), RUN_GAITS)
    ax.set_ylim(-0.5, len(RUN_GAITS) - 0.5)
    ax.legend(fontsize=8, loc="upper left")
    ax = axes[2]
    ax.plot(t, np.degrees(trace["pitch"]), lw=0.7, label="pitch")
    ax.plot(t, np.degrees(trace["roll"]), lw=0.7, label="roll")
    ax.set_ylabel("deg")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8, loc="upper left")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _singles(seconds, top, seeds, ranges, cache) -> dict[str, list[tuple[Trace, dict[str, Any]]]]:
    """Each single gait on the ramp to ``top`` (clipped to its speeds), per seed (cached by top)."""
    if top not in cache:
        cache[top] = {}
        for g in RUN_GAITS:
            if ranges[g] is None:
                continue
            cache[top][g] = []
            for seed in range(seeds):
                trace = run_ramp(seconds, top, seed, gait=g, speed_range=ranges[g])
                row = summarize_ramp(trace)
                row["speed_range"] = ranges[g]
                cache[top][g].append((trace, row))
    return cache[top]


def compare_singles(run_traces, singles, ranges) -> dict[str, list[dict[str, Any]]]:
    """For each single gait and seed: its CoT and QuadRun-v0's on the same window (the rows where
    the ramp command is inside the gait's speeds, up to the first fall of either)."""
    out: dict[str, list[dict[str, Any]]] = {}
    for g, pairs in singles.items():
        out[g] = []
        for (trace, row), run_trace in zip(pairs, run_traces, strict=True):
            row = dict(row)
            cmd = trace["ramp_command"]
            window = (cmd >= ranges[g][0] - WINDOW_MARGIN) & (cmd <= ranges[g][1] + WINDOW_MARGIN)
            n = min(len(run_trace), len(trace))
            both = window[:n].copy()
            if trace.terminated or run_trace.terminated:
                both[n - 1 :] = False  # up to the first fall only
            row["window_cot"] = _window_cot(trace, np.r_[both, np.zeros(len(trace) - n, dtype=bool)])
            row["window_cot_run"] = _window_cot(run_trace, np.r_[both, np.zeros(len(run_trace) - n, dtype=bool)])
            out[g].append(row)
    return out


def compare_stints(run_traces, singles, schedule, hysteresis) -> list[dict[str, Any]]:
    """Where QuadRun-v0 runs a gait other than the schedule's first, against the first gait alone
    on the same rows of the same ramp (same seed, same command at each row; up to the first fall
    of either): per seed and gait, the CoT of both over the rows where the controller runs that
    gait and the command is at or above its from-speed (*asked for by the schedule*), and over the
    rows below it (*the hysteresis band*, going down)."""
    first = schedule[0][0]
    if first not in singles:
        return []
    out = []
    for run_trace, (trace, _) in zip(run_traces, singles[first], strict=True):
        n = min(len(run_trace), len(trace))
        for g, from_speed in schedule[1:]:
            if g == first:
                continue
            runs_g = np.zeros(len(run_trace), dtype=bool)
            runs_g[:n] = run_trace["controller_gait"][:n] == RUN_GAITS.index(g)
            command = run_trace["ramp_command"]
            for part, mask in (
                ("asked for by the schedule", runs_g & (command >= from_speed)),
                ("the hysteresis band", runs_g & (command < from_speed)),
            ):
                if mask.sum() < 2:
                    continue
                cot_run = _window_cot(run_trace, mask)
                cot_first = _window_cot(trace, np.r_[mask[:n], np.zeros(len(trace) - n, dtype=bool)])
                out.append(
                    {
                        "seed": run_trace.seed,
                        "gait": g,
                        "part": part,
                        "seconds": float(mask.sum() * run_trace.dt),
                        "commands": (float(command[mask].min()), float(command[mask].max())),
                        "cot_run": cot_run,
                        "cot_first": cot_first,
                        "first": first,
                    }
                )
    return out


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=60.0, help="length of the ramp, 0 -> top -> 0 (s)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1")
    parser.add_argument("--cot-results", type=Path, default=COT_RESULTS, help="single-gait speed ranges")
    parser.add_argument(
        "--schedule",
        type=parse_schedule_option,
        action="append",
        default=[],
        help="another gait schedule to run after the default (QUAD_RUN_GAIT_SCHEDULE), as gait:from_speed,... "
        "(repeatable)",
    )
    parser.add_argument(
        "--hysteresis",
        type=float,
        default=None,
        help="gait_hysteresis (m/s) of the --schedule runs (default: QuadRunEnv's)",
    )


def check(args: argparse.Namespace) -> str | None:
    if not (args.seconds > 2.0 and args.seeds >= 1):
        return "--seconds must be > 2 and --seeds >= 1"
    for schedule in args.schedule:  # checked by the env
        try:
            QuadRunEnv(gait_schedule=schedule, **_hysteresis(args)).close()
        except ValueError as error:
            return str(error)
    return None


def _hysteresis(args: argparse.Namespace) -> dict[str, float]:
    return {} if args.hysteresis is None else {"gait_hysteresis": args.hysteresis}


def measure(args: argparse.Namespace, run: harness.Run) -> dict[str, Any]:
    """One section per schedule (the default, then each ``--schedule``): its ramp runs, each single
    gait on the same ramp against them, and the figure of seed 0."""
    ranges = gait_ranges(args.cot_results)
    cache: dict[float, Any] = {}
    sections = []
    for k, schedule in enumerate([None, *args.schedule]):
        env_kwargs = {} if schedule is None else {"gait_schedule": schedule, **_hysteresis(args)}
        env = QuadRunEnv(**env_kwargs)
        top = float(env.command_range[0, 1])
        section = {
            "schedule": env.gait_schedule,
            "default": schedule is None,
            "hysteresis": float(env.design_constants["gait_hysteresis"]),
            "top": top,
            "png": run.figure(f"{'' if k == 0 else f'_{k + 1}'}.png"),
        }
        env.close()
        run_traces = [run_ramp(args.seconds, top, seed, env_kwargs=env_kwargs) for seed in range(args.seeds)]
        section["runs"] = [summarize_ramp(trace) for trace in run_traces]
        singles = _singles(args.seconds, top, args.seeds, ranges, cache)
        section["singles"] = compare_singles(run_traces, singles, ranges)
        section["stints"] = compare_stints(run_traces, singles, section["schedule"], section["hysteresis"])
        sched = ", ".join(f"{g} from {s:g}" for g, s in section["schedule"])
        plot_ramp(run_traces[0], section["png"], f"QuadRun-v0 expert, ramp 0 -> {top:g} -> 0 m/s, seed 0 ({sched})")
        sections.append(section)
    return {"sections": sections}


def parse_schedule_option(text: str) -> tuple[tuple[str, float], ...]:
    """``"trot:0,bound:0.85"`` -> ``(("trot", 0.0), ("bound", 0.85))`` (checked by the env)."""
    try:
        return tuple((g.strip(), float(v)) for g, v in (item.split(":") for item in text.split(",")))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--schedule must be gait:from_speed,..., got {text!r}") from None


def _fmt(x: float, spec: str = ".3f") -> str:
    return "-" if x is None or not np.isfinite(x) else format(x, spec)


def render_report(results: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    sections = results["sections"]
    lines = [
        "# QuadRun-v0: gait choice by cost of transport on a speed ramp",
        "",
        run.stack_line() + ".",
        f"Written by `{run.command}` ({run.elapsed:.0f} s wall clock).",
        "",
        "`QuadRun-v0` with its expert (`GaitChoiceController`) on a forward-speed ramp from 0 to the top of its "
        f"command range and back over {args.seconds:g} s (lateral 0), seeds {', '.join(map(str, range(args.seeds)))}, "
        "and each single gait on the same ramp. Cost of transport: `episode_metrics(trace)['cost_of_transport']` "
        "(actuator work / (m g |distance|), the suite's one definition). Section 1 runs the default schedule, the "
        "cost-minimising one measured by `python -m "
        "legged_envs.train.studies.quadruped.cost_of_transport`; a `--schedule` section "
        "runs another one (e.g. through every gait that runs, to show the gait changes on the ramp), whose saving "
        "is negative where it runs a costlier gait.",
    ]
    for k, section in enumerate(sections):
        lines += ["", *render_section(section, k + 1)]
    return "\n".join(lines) + "\n"


def _stint_lines(stints: list[dict[str, Any]]) -> list[str]:
    """Where QuadRun-v0 runs another gait than the schedule's first, against that gait alone."""
    if not stints:
        return []
    lines: list[str] = []
    first = stints[0]["first"]
    lines += [
        "",
        f"Where QuadRun-v0 runs another gait than the {first}, against the {first} alone on the same rows of "
        "the same ramp (*asked for by the schedule*: the command at or above the gait's from-speed, where the "
        "default schedule asks for the cheapest gait; *the "
        "hysteresis band*: below it, going down, where the schedule keeps the gait; *saving* = 1 - "
        f"CoT(QuadRun) / CoT({first})):",
        "",
        f"| seed | gait | part of the ramp | seconds | commands (m/s) | CoT QuadRun-v0 | CoT {first} alone | saving |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in stints:
        saving = 1.0 - s["cot_run"] / s["cot_first"] if s["cot_first"] else float("nan")
        lo, hi = s["commands"]
        lines.append(
            f"| {s['seed']} | {s['gait']} | {s['part']} | {s['seconds']:.1f} | {lo:.2f}-{hi:.2f} "
            f"| {_fmt(s['cot_run'])} | {_fmt(s['cot_first'])} | {_fmt(100 * saving, '+.1f')} % |"
        )
    return lines


def render_section(section, number) -> list[str]:
    runs, singles, top = section["runs"], section["singles"], section["top"]
    sched = ", ".join(f"{g} from {s:g} m/s" for g, s in section["schedule"])
    which = "the default, `QUAD_RUN_GAIT_SCHEDULE`" if section["default"] else "`--schedule`"
    mean_cot = float(np.mean([r["cost_of_transport"] for r in runs]))
    lines = [
        f"## {number}. Schedule {which}: {sched}",
        "",
        f"Hysteresis {section['hysteresis']:g} m/s; ramp 0 -> {top:g} -> 0 m/s. Falls: "
        f"{sum(not r['survived'] for r in runs)} of {len(runs)}; gait changes: "
        f"{sum(len(r['changes']) for r in runs)}; mean CoT over the ramp {mean_cot:.3f}.",
        "",
        f"![ramp]({Path(section['png']).name})",
        "",
        "| seed | fell | CoT over the ramp | distance (m) | speed error rms (m/s) | max pitch (deg) | max roll (deg) "
        "| gait changes (time s: from -> to at command m/s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        fell = f"{r['termination_reason']} at {r['t_end']:.1f} s" if not r["survived"] else "no"
        ch = "; ".join(f"{c['time']:.1f}: {c['from']} -> {c['to']} at {c['command']:.2f}" for c in r["changes"])
        lines.append(
            f"| {r['seed']} | {fell} | {_fmt(r['cost_of_transport'])} | {r['distance']:.1f} "
            f"| {r['speed_error_rms']:.3f} | {r['pitch_max_deg']:.1f} | {r['roll_max_deg']:.1f} | {ch or 'none'} |"
        )
    lines += [
        "",
        f"Each gait change, the {TRANSITION_TIME:g} s after it (largest |pitch|, |roll|, lowest body height):",
        "",
        "| seed | time (s) | change | command (m/s) | speed (m/s) | max pitch (deg) | max roll (deg) | min z (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    if not any(r["changes"] for r in runs):
        lines.append("| - | - | none | - | - | - | - | - |")
    for r in runs:
        for c in r["changes"]:
            lines.append(
                f"| {r['seed']} | {c['time']:.2f} | {c['from']} -> {c['to']} | {c['command']:.2f} | {c['speed']:.2f} "
                f"| {c['pitch_max_deg']:.1f} | {c['roll_max_deg']:.1f} | {c['height_min']:.3f} |"
            )
    lines += [
        "",
        "Against each single gait on the same ramp:",
        "",
        "Each gait alone (`QuadrupedEnv(gait=...)` and its expert) on the same ramp, the command clipped to the "
        "speeds where it runs in `reports/quadruped/cost_of_transport.md`. *Window*: the rows where the ramp "
        f"command is inside that gait's range (+-{WINDOW_MARGIN:g} m/s), the same rows for both (up to the first "
        "fall); *saving* = 1 - CoT(QuadRun) / CoT(gait) on the window.",
        "",
        "| gait | its speeds (m/s) | seed | fell | CoT over its clipped ramp | CoT on the window | QuadRun-v0 on the "
        "window | saving |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for g in RUN_GAITS:
        if g not in singles:
            lines.append(f"| {g} | runs at no speed | - | - | - | - | - | - |")
            continue
        for r in singles[g]:
            fell = f"{r['termination_reason']} at {r['t_end']:.1f} s" if not r["survived"] else "no"
            saving = 1.0 - r["window_cot_run"] / r["window_cot"] if r["window_cot"] else float("nan")
            lo, hi = r["speed_range"]
            lines.append(
                f"| {g} | {lo:g}-{hi:g} | {r['seed']} | {fell} | {_fmt(r['cost_of_transport'])} "
                f"| {_fmt(r['window_cot'])} | {_fmt(r['window_cot_run'])} | {_fmt(100 * saving, '+.1f')} % |"
            )
    lines += _stint_lines(section.get("stints", []))
    # the best single gait that runs the whole ramp
    whole = [
        (float(np.mean([r["cost_of_transport"] for r in rows])), g)
        for g, rows in singles.items()
        if rows[0]["speed_range"][0] <= 0.0 and rows[0]["speed_range"][1] >= top and all(r["survived"] for r in rows)
    ]
    if whole:
        best, g = min(whole)
        lines += [
            "",
            f"Best single gait over the whole ramp: **{g}**, mean CoT {best:.3f}; QuadRun-v0 {mean_cot:.3f} "
            f"(saving {100 * (1 - mean_cot / best):+.1f} %).",
        ]
    return lines


STUDY = harness.Study(
    module="legged_envs.train.studies.quadruped.gait_choice",
    description=__doc__.split("\n")[0],
    output="quadruped/gait_choice.md",
    arguments=arguments,
    run=measure,
    render=render_report,
    check=check,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
