"""Report on the quadruped's pair gaits (pace, bound): the expert over each gait's command grid.

``python -m legged_envs.train.studies.quadruped.gaits --gait pace`` runs, single process:

* the expert (``QuadrupedController`` with the gait's defaults, ``GAIT_DEFAULTS``) for
  ``--seconds`` per run over the gait's grid of commands and ``--seeds``; the steady speed error
  is measured over whole strides after ``--settle`` (``evaluate.stride_metrics``), and the
  oscillation of roll and pitch per stride (amplitude = mean (max - min) / 2; RMS);
* the trot (QuadTrot-v0's expert) at the same commands, for its roll and pitch beside the gait's;
* the paper's controller alone (``paper=True``) on the same grid;
* each of the gait's additions switched off in turn (shorter runs), and the variants of the
  additions the paper names that are not on by default;

and writes ``results/quadruped/<gait>.md`` (``--output`` the committed ``reports/quadruped/<gait>.md``
to replace it) with the command in its header; for the bound, the failure section of
:mod:`~legged_envs.train.studies.quadruped.bound_check`. (The gait plot after Figs. 13-14 is
``train/gait_plots/quadruped.py``, which needs matplotlib's figure of a recorded trace: the report
names the plot file and the command that draws it, :data:`PLOT_COMMAND`.)
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np

from legged_envs.baselines.quadruped.virtual_leg import GAIT_DEFAULTS, PAPER_OFF
from legged_envs.train.studies import harness
from legged_envs.train.studies.quadruped import bound_check
from legged_envs.train.studies.quadruped.evaluate import evaluate_expert

#: the command grid of each gait: forward speeds x lateral speeds (m/s)
GRIDS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "pace": ((0.0, 0.25, 0.5, 0.75, 1.0), (-0.3, 0.0, 0.3)),
    "bound": ((0.5, 0.7, 0.9, 1.0, 1.2), (0.0,)),
}
#: forward speeds of the grid at which the trot is run for comparison (every lateral speed)
TROT_FORWARD = (0.0, 0.5, 1.0)
#: target of the issue: steady speed error over whole strides (m/s)
TARGET_ERROR = 0.05
#: commands of the ablation runs (a subset of the grid), their length and seeds
ABLATION_COMMANDS = {
    "pace": ((0.0, 0.3), (0.0, -0.3), (0.5, 0.3), (0.5, 0.0), (1.0, -0.3), (1.0, 0.0)),
    "bound": ((0.5, 0.0), (0.7, 0.0), (0.9, 0.0), (1.0, 0.0), (1.2, 0.0)),
}
#: the command that draws the gait plot of the report (train/gait_plots; not run from here)
PLOT_COMMAND = (
    'python -c "from legged_envs.train.studies.quadruped.evaluate import evaluate_expert; '
    "from legged_envs.train.gait_plots.quadruped import plot_gait; "
    "plot_gait(evaluate_expert({command}, seconds=8.0, seed=0, settle=0.0, env_kwargs={{'gait': '{gait}'}}, "
    "record=True)['trace'], 'reports/quadruped/{gait}_gait.png')\""
)
#: the command of each gait's plot (inside the gait's command range: the bound's lateral speed is 0)
PLOT_COMMANDS = {"pace": (0.5, 0.3), "bound": (0.7, 0.0)}
#: variants of the paper-named additions that are off by default (keyword values)
VARIANTS = {
    "bound": ({"start_up_time": 0.12},),
    "pace": ({"stride_velocity": True},),
}


def _run(gait: str, command, seconds: float, seed: int, settle: float, ctrl: dict | None = None) -> dict[str, Any]:
    r = evaluate_expert(
        tuple(command), seconds=seconds, seed=seed, settle=settle, env_kwargs={"gait": gait}, controller_kwargs=ctrl
    )
    r.pop("trace", None)
    err = ", ".join(f"{e:+.3f}" for e in r["stride_speed_error"])
    print(
        f"  {gait} {tuple(command)} seed {seed} {ctrl or ''}: t_end {r['t_end']:.1f} s, stride error ({err})",
        flush=True,
    )
    return r


def _fmt(x: float, digits: int = 3) -> str:
    return "nan" if x is None or not math.isfinite(x) else f"{x:+.{digits}f}"


def heading_cell(runs: list[dict[str, Any]]) -> str:
    """When |heading| first passed 10 deg over the runs (s, earliest-latest) and the peak |yaw rate|."""
    times = sorted(r["heading_10deg_s"] for r in runs if r["heading_10deg_s"] is not None)
    span = f"{times[0]:.1f}-{times[-1]:.1f} s" if times else "never"
    return f"{span} / {max(r['peak_yaw_rate_deg_s'] for r in runs):.0f}"


def _grid_table(results: dict, commands, seeds, with_error: bool = True, heading: bool = False) -> list[str]:
    """The grid's table; ``heading`` adds a last column from every run (the fallen ones too): when
    |heading| passed 10 deg and the peak |yaw rate| (deg/s)."""
    lines = [
        "| command (fwd, lat) | survived | stride speed error fwd / lat (mean over seeds) "
        "| worst seed abs. error fwd / lat | roll amp / RMS (deg) | pitch amp / RMS (deg) | stride (s) |"
        + (" heading past 10 deg / peak yaw rate (deg/s) |" if heading else ""),
        "|---|---|---|---|---|---|---|" + ("---|" if heading else ""),
    ]
    for c in commands:
        rs = [results[(c, s)] for s in seeds]
        tail = f" {heading_cell(rs)} |" if heading else ""
        ok = [r for r in rs if r["survived"]]
        surv = f"{len(ok)}/{len(rs)}"
        if len(ok) < len(rs):
            surv += (
                " ("
                + ", ".join(
                    f"s{r['seed']} {r['t_end']:.1f} s {r['termination_reason']}" for r in rs if not r["survived"]
                )
                + ")"
            )
        if ok and with_error:
            e = np.array([r["stride_speed_error"] for r in ok])
            err = f"{_fmt(e[:, 0].mean())} / {_fmt(e[:, 1].mean())}"
            worst = f"{np.abs(e[:, 0]).max():.3f} / {np.abs(e[:, 1]).max():.3f}"
            ra = np.mean([r["roll_amplitude_deg"] for r in ok])
            rr = np.mean([r["roll_stride_rms_deg"] for r in ok])
            pa = np.mean([r["pitch_amplitude_deg"] for r in ok])
            pr = np.mean([r["pitch_stride_rms_deg"] for r in ok])
            per = np.mean([r["stride_period"] for r in ok])
            lines.append(
                f"| ({c[0]:.2f}, {c[1]:+.2f}) | {surv} | {err} | {worst} "
                f"| {ra:.2f} / {rr:.2f} | {pa:.2f} / {pr:.2f} | {per:.3f} |" + tail
            )
        else:
            lines.append(f"| ({c[0]:.2f}, {c[1]:+.2f}) | {surv} | - | - | - | - | - |" + tail)
    return lines


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--gait", choices=sorted(GRIDS), required=True)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--settle", type=float, default=20.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--trot-seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--paper-seconds", type=float, default=20.0, help="length of the paper=True runs")
    parser.add_argument("--ablation-seconds", type=float, default=20.0)
    parser.add_argument("--ablation-seeds", type=int, nargs="+", default=[0])


def _commands(gait: str) -> list[tuple[float, float]]:
    forward, lateral = GRIDS[gait]
    return [(f, y) for f in forward for y in lateral]


def _ablations(gait: str) -> list[dict[str, Any]]:
    """The controller keywords of the ablation rows: the defaults, each of the gait's additions at
    its ``PAPER_OFF`` value, and the gait's :data:`VARIANTS`."""
    defaults = GAIT_DEFAULTS.get(gait, {})
    switched = [{k: PAPER_OFF[k]} for k, v in defaults.items() if v != PAPER_OFF[k]]
    return [{}, *switched, *VARIANTS.get(gait, ())]


def measure(args: argparse.Namespace, run: harness.Run) -> dict[str, Any]:
    """The runs of the module docstring, each a dict of :func:`evaluate_expert`'s metrics."""
    gait, start = args.gait, time.perf_counter()
    commands = _commands(gait)
    out: dict[str, Any] = {}
    out["expert"] = [_run(gait, c, args.seconds, s, args.settle) for c in commands for s in args.seeds]
    print(f"expert grid done ({time.perf_counter() - start:.0f} s)", flush=True)
    trot_commands = [c for c in commands if c[0] in TROT_FORWARD]
    out["trot"] = [_run("trot", c, args.seconds, s, args.settle) for c in trot_commands for s in args.trot_seeds]
    print(f"trot grid done ({time.perf_counter() - start:.0f} s)", flush=True)
    paper_settle = min(args.settle, args.paper_seconds / 2)
    paper = {"paper": True}
    out["paper"] = [_run(gait, c, args.paper_seconds, s, paper_settle, paper) for c in commands for s in args.seeds]
    print(f"paper grid done ({time.perf_counter() - start:.0f} s)", flush=True)
    abl_settle = min(args.settle, args.ablation_seconds / 2)
    out["ablation"] = {
        (", ".join(f"{k}={v}" for k, v in kw.items()) or "defaults"): [
            _run(gait, c, args.ablation_seconds, s, abl_settle, kw)
            for c in ABLATION_COMMANDS[gait]
            for s in args.ablation_seeds
        ]
        for kw in _ablations(gait)
    }
    print(f"ablation done ({time.perf_counter() - start:.0f} s)", flush=True)
    if gait == "bound":  # the bound's failure diagnostics
        out["failure"] = bound_check.measure_failure(GRIDS[gait][0], tuple(args.seeds), args.seconds)
    return out


def _by_case(runs: list[dict[str, Any]]) -> dict[tuple, dict[str, Any]]:
    """``{(command, seed): run}`` with each run's command a tuple again (after the JSON round trip)."""
    out = {}
    for r in runs:
        r = {**r, "command": tuple(r["command"])}
        out[(r["command"], r["seed"])] = r
    return out


def _summary_lines(gait: str, expert: dict, trot: dict, commands, seeds) -> list[str]:
    ok = [r for r in expert.values() if r["survived"]]
    falls = len(expert) - len(ok)
    worst = max((abs(e) for r in ok for e in r["stride_speed_error"]), default=float("nan"))
    met = [
        c
        for c in commands
        if all(
            expert[(c, s)]["survived"] and max(abs(e) for e in expert[(c, s)]["stride_speed_error"]) < TARGET_ERROR
            for s in seeds
        )
    ]
    pace_ra = np.mean([r["roll_amplitude_deg"] for r in ok]) if ok else float("nan")
    pace_rr = np.mean([r["roll_stride_rms_deg"] for r in ok]) if ok else float("nan")
    trot_ok = [r for r in trot.values() if r["survived"]]
    trot_ra = np.mean([r["roll_amplitude_deg"] for r in trot_ok])
    trot_rr = np.mean([r["roll_stride_rms_deg"] for r in trot_ok])
    pace_pa = np.mean([r["pitch_amplitude_deg"] for r in ok]) if ok else float("nan")
    trot_pa = np.mean([r["pitch_amplitude_deg"] for r in trot_ok])
    return [
        "## Summary",
        "",
        f"* falls: {falls} of {len(expert)} runs;",
        f"* worst steady stride speed error of any surviving run and component: {worst:.3f} m/s; "
        f"commands where every seed meets the target: {len(met)} of {len(commands)}"
        + ("" if len(met) == len(commands) else f" (misses: {', '.join(str(c) for c in commands if c not in met)})")
        + ";",
        f"* roll: {gait} amplitude {pace_ra:.2f} deg, RMS {pace_rr:.2f} deg; trot at the same commands amplitude "
        f"{trot_ra:.2f} deg, RMS {trot_rr:.2f} deg (means over the grid);",
        f"* pitch: {gait} amplitude {pace_pa:.2f} deg; trot {trot_pa:.2f} deg.",
    ]


def _ablation_lines(ablation: dict[str, list[dict[str, Any]]]) -> list[str]:
    lines = [
        "| controller keywords (on top of the gait defaults) | survived "
        "| worst stride speed error of a survivor | mean roll amp (deg) |",
        "|---|---|---|---|",
    ]
    for name, runs in ablation.items():
        rs = list(_by_case(runs).values())
        ok_r = [r for r in rs if r["survived"]]
        werr = max((abs(e) for r in ok_r for e in r["stride_speed_error"]), default=float("nan"))
        ra = np.mean([r["roll_amplitude_deg"] for r in ok_r]) if ok_r else float("nan")
        fails = ", ".join(f"{r['command']} s{r['seed']} at {r['t_end']:.1f} s" for r in rs if not r["survived"])
        lines.append(f"| {name} | {len(ok_r)}/{len(rs)}{' (' + fails + ')' if fails else ''} | {werr:.3f} | {ra:.2f} |")
    return lines


def render(results: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    gait = args.gait
    commands = _commands(gait)
    trot_commands = [c for c in commands if c[0] in TROT_FORWARD]
    expert, trot, paper = (_by_case(results[k]) for k in ("expert", "trot", "paper"))
    defaults = GAIT_DEFAULTS.get(gait, {})
    abl_settle = min(args.settle, args.ablation_seconds / 2)
    lines = [
        f"# Quadruped {gait}: the virtual-leg expert over its command grid",
        "",
        run.stack_line() + ".",
        f"Written by `{run.command}` ({run.elapsed:.0f} s wall clock, one process).",
        "",
        f"`QuadrupedEnv(gait={gait!r})` (`gymnasium.make('Quad{gait.capitalize()}-v0')`), expert "
        f"`QuadrupedController` with the gait's defaults `GAIT_DEFAULTS[{gait!r}]` = `{defaults}` "
        "(see `baselines/quadruped/params.py` and the part modules for what each does, "
        "`reports/quadruped/virtual_leg_history.md` for why). "
        f"Runs of {args.seconds:.0f} s at a fixed command, seeds {args.seeds}; metrics over the whole strides "
        f"(lift-off of pair A to the next) that start after {args.settle:.0f} s (`evaluate.stride_metrics`). "
        f"Target: no falls, steady stride speed error under {TARGET_ERROR} m/s.",
        "",
        *_summary_lines(gait, expert, trot, commands, args.seeds),
        "",
        f"## The {gait} expert",
        "",
        *_grid_table(expert, commands, args.seeds),
        "",
        f"## The trot at the same commands (QuadTrot-v0's expert, seeds {args.trot_seeds})",
        "",
        *_grid_table(trot, trot_commands, args.trot_seeds),
        "",
        f"## The paper's controller alone (`paper=True`, {args.paper_seconds:.0f} s runs)",
        "",
        "`paper=True` sets `PAPER_OFF` (no heading servo, no speed integral, no start-up hold, no state "
        f"time-outs and none of the {gait} additions): Table I with the pairs regrouped, eqs. (3)-(10). "
        "The last column is why its forward speed error is about minus the command: the paper controls no "
        "yaw, and when the heading leaves by 10 deg early and the yaw rate peaks at hundreds of deg/s, the "
        "body turns on the spot and the heading frame, which the command and the speed are in, turns with it.",
        "",
        *_grid_table(paper, commands, args.seeds, heading=True),
        "",
        f"## Additions switched off one at a time, and the paper-named variants ({args.ablation_seconds:.0f} s, "
        f"seeds {args.ablation_seeds}, settle {abl_settle:.0f} s)",
        "",
        *_ablation_lines(results["ablation"]),
        "",
        f"Ablation commands: {list(ABLATION_COMMANDS[gait])}.",
        "",
        f"Gait plot after Figs. 13-14 (command {PLOT_COMMANDS[gait]}, seed 0, 8 s): `{gait}_gait.png`, drawn by",
        f"`{PLOT_COMMAND.format(gait=gait, command=PLOT_COMMANDS[gait])}`.",
        "",
    ]
    if "failure" in results:
        lines += bound_check.failure_lines(results["failure"])
    return "\n".join(lines)


STUDY = harness.Study(
    module="legged_envs.train.studies.quadruped.gaits",
    description=__doc__.split("\n")[0],
    output="quadruped/{gait}.md",
    arguments=arguments,
    run=measure,
    render=render,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
