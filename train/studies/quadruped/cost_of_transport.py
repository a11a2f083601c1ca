"""Cost of transport against speed for the trot, the pace and the bound of the quadruped expert.

``python -m legged_envs.train.studies.quadruped.cost_of_transport`` runs the current expert
(:func:`legged_envs.baselines.make_expert`, i.e. ``QuadrupedController`` with the gait's pairs) in each gait
of ``QuadrupedEnv`` at a fixed forward command, for each speed of the gait's command range
(``GAIT_COMMAND_RANGE``; ``--step`` apart, zero left out), ``--seeds`` seeds each, and measures
the cost of transport after ``--settle`` seconds: the suite's one definition,
``episode_metrics(trace)["cost_of_transport"]`` = actuator work / (m g |distance|)
(:mod:`legged_envs.metrics`), evaluated on the settled part of the episode
(:func:`settled_part`). It writes ``results/quadruped/cost_of_transport.md`` (``--output reports/...`` replaces the
committed copy; the command in its
header, one row per gait and speed), its results beside it (``.json``) and the figure
(``.png``): energy per
distance against speed, one curve per gait over the speeds it runs, each gait's minimum marked,
in the manner of the animal data of Hoyt and Taylor (Nature 292, 1981, Fig. 2). A gait *runs*
at a speed when every seed runs the whole episode without a fall and its mean speed over the
settled part is within ``RUN_TOLERANCE`` (0.04 m/s) or ``RUN_TOLERANCE_SHARE`` (15 %) of the
command, whichever is larger; other speeds are marked on the figure
(x: fell, o: did not reach the speed) and left out of the curve. ``--beyond SPEED`` also runs each
gait above its command range, ``--step`` apart up to ``SPEED``, until it fails to run at
:data:`BEYOND_STOP` speeds in a row, so that the curves cover the speeds each gait runs, not only
the ones its env asks for. Each row also gives the stride period and the work per stride (work
per metre = work per stride / stride length).

The report also gives the cost-minimising gait at each speed and the switch speeds that follow
from the curves (:func:`cheapest_schedule`), the figures behind
``legged_envs.quadruped.QUAD_RUN_GAIT_SCHEDULE``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs import baselines
from legged_envs.metrics import episode_metrics
from legged_envs.quadruped import GAIT_COMMAND_RANGE, GAITS, QuadrupedEnv
from legged_envs.rollout import Trace, run_episode
from legged_envs.train.studies import harness
from legged_envs.train.studies.quadruped.evaluate import stride_metrics

#: a gait runs at a speed when its mean settled speed is within RUN_TOLERANCE m/s or
#: RUN_TOLERANCE_SHARE of the command, whichever is larger
RUN_TOLERANCE = 0.04
RUN_TOLERANCE_SHARE = 0.15
#: ``--beyond`` stops a gait after this many speeds in a row where it does not run
BEYOND_STOP = 2
#: the gaits in the order of the figure
GAIT_ORDER = ("trot", "pace", "bound")
COLORS = {"trot": "tab:blue", "pace": "tab:green", "bound": "tab:red"}
#: top of the figure's cost axis (the slowest trots cost far more: see the table)
Y_TOP = 4.0


def trace_segment(trace: Trace, start: float, end: float | None = None) -> Trace:
    """The rows of ``trace`` with ``start < time <= end`` (``end`` None: to the end), as a trace
    of its own (time restarting at zero, its reset state the state at ``start``), so that
    :func:`episode_metrics` gives the figures (work and distance, hence the cost of transport)
    of that part alone."""
    k = int(np.searchsorted(trace.time, start + 1e-9))
    stop = len(trace) if end is None else int(np.searchsorted(trace.time, end + 1e-9))
    if stop <= k:
        raise ValueError(f"the segment ({start!r}, {end!r}] s holds no row of a {trace.duration:g} s episode")
    if k == 0:
        t0, initial_obs, initial_info = 0.0, trace.initial_obs, trace.initial_info
    else:
        t0, initial_obs = trace.time[k - 1], trace.obs[k - 1]
        initial_info = {**trace.initial_info, **{key: v[k - 1] for key, v in trace.info.items()}}
    rows = slice(k, stop)
    return dataclasses.replace(
        trace,
        time=trace.time[rows] - t0,
        obs=trace.obs[rows],
        action=trace.action[rows],
        reward=trace.reward[rows],
        actuator_force=trace.actuator_force[rows],
        info={key: v[rows] for key, v in trace.info.items()},
        initial_obs=initial_obs,
        initial_info=initial_info,
    )


def settled_part(trace: Trace, settle: float) -> Trace:
    """The rows of ``trace`` after ``settle`` seconds (:func:`trace_segment`)."""
    return trace_segment(trace, settle)


def measure_one(gait: str, speed: float, seed: int, seconds: float, settle: float) -> dict[str, Any]:
    """One episode of the current expert in ``gait`` at forward speed ``speed``: survival, the
    settled mean speed and the cost of transport of the settled part, and the stride period. A
    speed above the gait's ``GAIT_COMMAND_RANGE`` (``--beyond``) widens the env's forward range
    to it."""
    (low, high), lateral = GAIT_COMMAND_RANGE[gait]
    env = QuadrupedEnv(gait=gait, command_range=((low, max(high, speed)), lateral))
    expert = baselines.make_expert(env)
    trace = run_episode(env, expert, seed=seed, options={"command": [speed, 0.0]}, max_steps=round(seconds / env.dt))
    gear = env._actuator_gear.copy()
    env.close()
    out: dict[str, Any] = {
        "gait": gait,
        "speed": speed,
        "seed": seed,
        "survived": not trace.terminated,
        "termination_reason": trace.termination_reason,
        "t_end": trace.duration,
        "mean_speed": float("nan"),
        "cost_of_transport": float("nan"),
        "work_per_distance": float("nan"),
        "stride_period": float("nan"),
        "in_range": speed <= high + 1e-9,
    }
    if trace.duration > settle + 1.0:
        part = settled_part(trace, settle)
        metrics = episode_metrics(part, settling_time=0.0)
        out["mean_speed"] = metrics["distance"] / part.duration
        out["cost_of_transport"] = metrics["cost_of_transport"]
        out["work_per_distance"] = metrics["cost_of_transport"] * part.mass * part.gravity
        out["pitch_rms_deg"] = metrics["pitch_rms_deg"]
        out["roll_rms_deg"] = metrics["roll_rms_deg"]
        out["work_shares"] = work_shares(part, gear)
        out["positive_cost_of_transport"] = positive_work(part, gear) / (
            part.mass * part.gravity * abs(metrics["distance"])
        )
        out["stride_period"] = stride_metrics(part, GAITS[gait], [speed, 0.0])["stride_period"]
    return out


#: the actuator groups of the work breakdown, and the observation entry each one moves
WORK_GROUPS = {"hip_x": "hip_x", "hip_y": "hip_y", "hydraulic": "hydraulic_length"}


def work_shares(trace: Trace, gear: np.ndarray) -> dict[str, float]:
    """The share of the actuator work (the step sum of ``|F dl|`` that ``info["actuator_work"]``
    totals) done by the fore-aft hips, the sideways hips and the hydraulic leg actuators: each
    actuator's force after a step times the change of its joint over the step, from the
    observation (hip angles, hydraulic lengths), over the trace."""
    names = list(trace.constants["observation_names"])
    obs = np.vstack((trace.initial_obs, trace.obs))
    force = trace.actuator_force * gear
    out = {}
    for group, entry in WORK_GROUPS.items():
        k = ["hip_x", "hip_y", "hydraulic"].index(group)
        columns = [names.index(f"{entry}_{leg}") for leg in range(1, 5)]
        out[group] = float(np.abs(force[:, k::3] * np.diff(obs[:, columns], axis=0)).sum())
    total = sum(out.values())
    return {g: w / total for g, w in out.items()} if total > 0 else out


def positive_work(trace: Trace, gear: np.ndarray) -> float:
    """The actuators' positive work over the trace (J): the step sum of ``max(F dl, 0)`` with the
    force and joint change of :func:`work_shares`. Not the suite's cost of transport (which counts
    ``|F dl|``, negative work too): the report shows the ranking of the gaits under this one as
    well, since the two common definitions of mechanical cost differ in it."""
    names = list(trace.constants["observation_names"])
    obs = np.vstack((trace.initial_obs, trace.obs))
    force = trace.actuator_force * gear
    total = 0.0
    for k, entry in enumerate(WORK_GROUPS.values()):
        columns = [names.index(f"{entry}_{leg}") for leg in range(1, 5)]
        total += float(np.maximum(force[:, k::3] * np.diff(obs[:, columns], axis=0), 0.0).sum())
    return total


def _measure_args(args: tuple) -> dict[str, Any]:
    return measure_one(*args)


def gait_speeds(gait: str, step: float) -> list[float]:
    """The forward speeds measured for ``gait``: its command range in ``step`` steps, zero left out
    (no cost of transport without travel)."""
    low, high = GAIT_COMMAND_RANGE[gait][0]
    speeds = np.arange(max(low, step), high + 1e-9, step)
    return [round(float(s), 6) for s in speeds]


def measure_beyond(gaits: list[str], args) -> list[dict[str, Any]]:
    """Each gait above its command range (``--beyond``): ``--step`` apart from the top of its
    range up to ``args.beyond``, all seeds at each speed, until it fails to run (every seed the
    whole run, within the speed tolerance) at :data:`BEYOND_STOP` speeds in a row."""
    runs: list[dict[str, Any]] = []
    for gait in gaits:
        speed, misses = GAIT_COMMAND_RANGE[gait][0][1], 0
        while misses < BEYOND_STOP:
            speed = round(speed + args.step, 6)
            if speed > args.beyond + 1e-9:
                break
            group = [measure_one(gait, speed, seed, args.seconds, args.settle) for seed in range(args.seeds)]
            runs += group
            misses = 0 if summarize(group)[0]["runs"] else misses + 1
    return runs


def summarize(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (gait, speed): whether the gait runs there (every seed, see the module
    docstring), and the mean over the seeds of the speed and the cost of transport."""
    rows = []
    keys = sorted({(r["gait"], r["speed"]) for r in runs}, key=lambda k: (GAIT_ORDER.index(k[0]), k[1]))
    for gait, speed in keys:
        group = [r for r in runs if r["gait"] == gait and r["speed"] == speed]
        survived = all(r["survived"] for r in group)
        mean_speed = float(np.mean([r["mean_speed"] for r in group]))
        cot = float(np.mean([r["cost_of_transport"] for r in group]))
        reached = survived and abs(mean_speed - speed) <= max(RUN_TOLERANCE, RUN_TOLERANCE_SHARE * speed)
        rows.append(
            {
                "gait": gait,
                "speed": speed,
                "runs": bool(reached),
                "survived": survived,
                "falls": sum(not r["survived"] for r in group),
                "seeds": len(group),
                "reasons": sorted({r["termination_reason"] for r in group if r["termination_reason"]}),
                "first_fall_s": min((r["t_end"] for r in group if not r["survived"]), default=None),
                "mean_speed": mean_speed,
                "cost_of_transport": cot,
                "cot_spread": float(np.ptp([r["cost_of_transport"] for r in group])),
                "positive_cost_of_transport": float(
                    np.mean([r.get("positive_cost_of_transport", np.nan) for r in group])
                ),
                "work_per_distance": float(np.mean([r["work_per_distance"] for r in group])),
                "work_shares": {
                    g: float(np.mean([r["work_shares"][g] for r in group if "work_shares" in r] or [np.nan]))
                    for g in WORK_GROUPS
                },
                "stride_period": float(np.mean([r.get("stride_period", np.nan) for r in group])),
                "in_range": all(r.get("in_range", True) for r in group),
                "pitch_rms_deg": float(np.mean([r.get("pitch_rms_deg", np.nan) for r in group])),
                "roll_rms_deg": float(np.mean([r.get("roll_rms_deg", np.nan) for r in group])),
            }
        )
    return rows


def cheapest_schedule(
    rows: list[dict[str, Any]], key: str = "cost_of_transport"
) -> tuple[list[tuple[float, str]], list[tuple[str, float]]]:
    """The cheapest running gait at each measured speed, and the schedule that follows:
    ``[(gait, from_speed), ...]`` with the first gait from 0 and each switch speed halfway
    between the last speed of one gait and the first of the next (the form of
    ``QuadRunEnv``'s ``gait_schedule``). A gait that is cheapest only at isolated speeds between
    two stretches of another is dropped (one switch per crossing, no chattering)."""
    speeds = sorted({r["speed"] for r in rows})
    best: list[tuple[float, str]] = []
    for s in speeds:
        running = [r for r in rows if r["speed"] == s and r["runs"]]
        if running:
            best.append((s, min(running, key=lambda r: r[key])["gait"]))
    # merge runs of one gait, dropping one-speed islands inside another gait's stretch
    segments: list[list] = []
    for s, g in best:
        if segments and segments[-1][0] == g:
            segments[-1][2] = s
        else:
            segments.append([g, s, s])
    changed = True
    while changed and len(segments) > 2:
        changed = False
        for k in range(1, len(segments) - 1):
            if segments[k][1] == segments[k][2] and segments[k - 1][0] == segments[k + 1][0]:
                segments[k - 1][2] = segments[k + 1][2]
                del segments[k : k + 2]
                changed = True
                break
    schedule: list[tuple[str, float]] = []
    for k, (g, first, _) in enumerate(segments):
        start = 0.0 if k == 0 else round(0.5 * (segments[k - 1][2] + first), 3)
        schedule.append((g, start))
    return best, schedule


def plot(rows: list[dict[str, Any]], path: Path, title: str) -> None:
    """Energy per distance (J/m, left axis; cost of transport on the right) against speed: one
    curve per gait over the speeds where it runs, its minimum marked; falls as x."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.transforms import blended_transform_factory

    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    strip = blended_transform_factory(ax.transData, ax.transAxes)  # x: speed, y: share of the axes
    ok_cots = [r["cost_of_transport"] for r in rows if r["runs"]]
    top = min(1.08 * max(ok_cots), Y_TOP) if ok_cots else 1.0
    for k, gait in enumerate(GAIT_ORDER):
        group = [r for r in rows if r["gait"] == gait]
        if not group:
            continue
        ok = [r for r in group if r["runs"]]
        color = COLORS[gait]
        if ok:
            v = np.array([r["mean_speed"] for r in ok])
            cot = np.array([r["cost_of_transport"] for r in ok])
            ax.plot(v, cot, "-o", color=color, ms=4, label=gait)
            i = int(np.argmin(cot))
            ax.plot(v[i], cot[i], "*", color=color, ms=16, mec="k")
            ax.annotate(
                f"min {cot[i]:.2f} at {v[i]:.2f} m/s",
                (v[i], cot[i]),
                textcoords="offset points",
                xytext=(-40, 12 + 14 * k),
                color=color,
                fontsize=8,
            )
        else:
            ax.plot([], [], "-o", color=color, label=f"{gait} (runs at no speed)")
        # commands where the gait does not run: a strip above the speed axis, one row per gait
        y = 0.03 + 0.035 * k
        fell = [r["speed"] for r in group if not r["survived"]]
        slow = [r["speed"] for r in group if r["survived"] and not r["runs"]]
        ax.plot(fell, [y] * len(fell), "x", color=color, ms=7, mew=2, transform=strip)
        ax.plot(slow, [y] * len(slow), "o", color=color, mfc="none", ms=6, transform=strip)
    ax.set_xlabel("speed (m/s, mean over the settled run)")
    ax.set_ylabel("cost of transport  (actuator work / (m g distance))")
    ax.set_title(title, fontsize=9)
    ax.set_ylim(0.0, top)
    ax.grid(alpha=0.3)
    ax.legend(
        title=f"x: fell at that command; o: missed it (strip at the bottom)\nCoT above {top:.1f}: off the scale",
        fontsize=8,
        title_fontsize=7,
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def why_lines(rows: list[dict[str, Any]]) -> list[str]:
    """Work per metre = work per stride / stride length, per gait, at the fastest speed where
    two gaits or more run: which of the two makes a gait dear."""
    common = [s for s in sorted({r["speed"] for r in rows}) if sum(r["runs"] for r in rows if r["speed"] == s) >= 2]
    if not common:
        return []
    s = common[-1]
    parts = []
    for r in rows:
        if r["speed"] == s and r["runs"]:
            length = r["mean_speed"] * r["stride_period"]
            parts.append(
                f"{r['gait']} {r['work_per_distance']:.0f} J/m = {stride_work(r):.0f} J per stride / "
                f"{length:.2f} m per stride ({r['stride_period']:.3f} s)"
            )
    return [
        "",
        f"Work per metre as work per stride over stride length, at {s:g} m/s (the fastest speed where two gaits "
        "or more run): " + "; ".join(parts) + ".",
    ]


def stride_work(row: dict[str, Any]) -> float:
    """Actuator work per stride (J): work per metre times the stride length (settled mean speed
    times the stride period)."""
    return row["work_per_distance"] * row["mean_speed"] * row["stride_period"]


def render(results: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    rows = results["rows"]
    best, schedule = cheapest_schedule(rows)
    beyond = (
        f" With `--beyond {args.beyond:g}` each gait is also run above its command range, {args.step:g} m/s apart, "
        f"until it fails to run at {BEYOND_STOP} speeds in a row (rows marked *beyond its range*): the "
        "speeds each gait runs, all of which the cost-minimising schedule below may use."
        if getattr(args, "beyond", None) is not None
        else ""
    )
    lines = [
        "# Quadruped: cost of transport against speed, trot / pace / bound",
        "",
        run.stack_line() + ".",
        f"Written by `{run.command}` ({run.elapsed:.0f} s wall clock).",
        "",
        f"Each gait of `QuadrupedEnv(gait=...)` with the current expert "
        "(`legged_envs.baselines.make_expert`) at a fixed forward "
        f"command (lateral 0), {args.seconds:g} s per run, seeds {', '.join(map(str, range(args.seeds)))}; the cost "
        f"of transport is `episode_metrics(trace)['cost_of_transport']` (actuator work / (m g |distance|), "
        f"`legged_envs.metrics`, the suite's one definition) on the part after {args.settle:g} s. A gait *runs* at a "
        f"speed when no seed falls and the settled mean speed is within {RUN_TOLERANCE:g} m/s or "
        f"{100 * RUN_TOLERANCE_SHARE:g} % of the command, whichever is larger.{beyond}",
        "",
        f"![cost of transport]({run.figure('.png').name})",
        "",
        "## Minimum of each gait",
        "",
        "| gait | speeds where it runs (m/s) | top speed where it runs (m/s) | minimum CoT | at speed (m/s) |",
        "|---|---|---|---|---|",
    ]
    for gait in GAIT_ORDER:
        ok = [r for r in rows if r["gait"] == gait and r["runs"]]
        if not ok:
            lines.append(f"| {gait} | none | - | - | - |")
            continue
        k = min(ok, key=lambda r: r["cost_of_transport"])
        span = ", ".join(f"{r['speed']:g}" for r in ok)
        top = max(r["speed"] for r in ok)
        lines.append(f"| {gait} | {span} | {top:g} | {k['cost_of_transport']:.3f} | {k['mean_speed']:.2f} |")
    lines += ["", "## Cheapest gait at each speed", ""]
    if best:
        lines.append("| command (m/s) | " + " | ".join(f"{s:g}" for s, _ in best) + " |")
        lines.append("|---|" + "---|" * len(best))
        lines.append("| gait | " + " | ".join(g for _, g in best) + " |")
        sched = ", ".join(f"({g!r}, {s:g})" for g, s in schedule)
        lines += [
            "",
            f"Schedule that follows (gait from speed, switch halfway between the measured speeds): `({sched})` "
            "(compare `legged_envs.quadruped.QUAD_RUN_GAIT_SCHEDULE`).",
        ]
        positive, _ = cheapest_schedule(rows, key="positive_cost_of_transport")
        lines += [
            "",
            "Counting the actuators' positive work only (`positive_work`, the other common definition of "
            "mechanical cost; not the suite's): cheapest gait at each speed "
            + ", ".join(f"{s:g} {g}" for s, g in positive)
            + ("; the same ranking." if positive == best else "."),
        ]
        lines += why_lines(rows)
    else:
        lines.append("No gait runs at any measured speed.")
    return "\n".join(lines + _all_runs_lines(rows)) + "\n"


def _all_runs_lines(rows: list[dict[str, Any]]) -> list[str]:
    """The table of every gait and speed (mean over the seeds)."""
    lines = [
        "",
        "## All runs (mean over the seeds)",
        "",
        "*Work shares*: the part of the actuator work done by the fore-aft hips, the sideways hips and the "
        "hydraulic leg actuators (`work_shares`; they add up to the work the cost of transport divides).",
        "",
        "| gait | command (m/s) | runs | falls / seeds | mean speed (m/s) | CoT | CoT spread | CoT, positive work "
        "| work per metre (J/m) | stride (s) | work per stride (J) | pitch rms (deg) | roll rms (deg) "
        "| work shares hip x / hip y / hydraulic (%) | note |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        note = ""
        if r["falls"]:
            note = f"{'/'.join(r['reasons'])}, first at {r['first_fall_s']:.1f} s"
        elif not r["runs"]:
            note = "did not reach the speed"
        if not r["in_range"]:
            note = "; ".join(filter(None, ["beyond its range", note]))
        jpm = r["work_per_distance"]
        w = r.get("work_shares", {})
        shares = " / ".join(f"{100 * w[g]:.0f}" if np.isfinite(w.get(g, np.nan)) else "-" for g in WORK_GROUPS)
        lines.append(
            f"| {r['gait']} | {r['speed']:g} | {'yes' if r['runs'] else 'no'} | {r['falls']} / {r['seeds']} "
            f"| {r['mean_speed']:.3f} | {r['cost_of_transport']:.3f} | {r['cot_spread']:.3f} "
            f"| {r['positive_cost_of_transport']:.3f} | {jpm:.1f} | {r['stride_period']:.3f} | {stride_work(r):.0f} "
            f"| {r['pitch_rms_deg']:.2f} | {r['roll_rms_deg']:.2f} | {shares} | {note} |"
        )
    return lines


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--gaits", nargs="+", default=list(GAIT_ORDER), choices=sorted(GAITS))
    parser.add_argument("--step", type=float, default=0.1, help="speed step (m/s)")
    parser.add_argument("--seconds", type=float, default=25.0, help="length of each run (s)")
    parser.add_argument("--settle", type=float, default=5.0, help="seconds left out at the start of each run")
    parser.add_argument("--seeds", type=int, default=2, help="seeds 0..N-1 per speed")
    parser.add_argument("--processes", type=int, default=1, help="worker processes (at most 2)")
    parser.add_argument(
        "--beyond",
        type=float,
        default=None,
        help="also measure each gait above its command range, --step apart up to this speed (m/s), until it "
        f"fails to run at {BEYOND_STOP} speeds in a row (its top speed)",
    )


def check(args: argparse.Namespace) -> str | None:
    if not (args.step > 0 and args.seconds > args.settle + 1.0 and args.settle >= 0 and args.seeds >= 1):
        return "--step must be > 0, --seconds > --settle + 1, --settle >= 0, --seeds >= 1"
    if not 1 <= args.processes <= 2:
        return "--processes must be 1 or 2"
    if args.beyond is not None and not 0 < args.beyond < 10:
        return "--beyond must be a speed in (0, 10) m/s"
    return None


def measure(args: argparse.Namespace, run: harness.Run) -> dict[str, Any]:
    """Every run (``runs``: :func:`measure_one`), their :func:`summarize` rows, and the figure."""
    gaits = [g for g in GAIT_ORDER if g in args.gaits]
    jobs = [
        (g, s, seed, args.seconds, args.settle)
        for g in gaits
        for s in gait_speeds(g, args.step)
        for seed in range(args.seeds)
    ]
    runs = harness.map_cases(_measure_args, jobs, args.processes)
    if args.beyond is not None:
        runs += measure_beyond(gaits, args)
    rows = summarize(runs)
    plot(rows, run.figure(".png"), f"Quadruped expert, cost of transport vs speed ({run.command.split(' -m ')[1]})")
    return {"rows": rows, "runs": runs}


STUDY = harness.Study(
    module="legged_envs.train.studies.quadruped.cost_of_transport",
    description=__doc__.split("\n")[0],
    output="quadruped/cost_of_transport.md",
    arguments=arguments,
    run=measure,
    render=render,
    check=check,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
