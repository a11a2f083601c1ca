"""Why the bound falls: per-stride diagnostics of QuadBound-v0's expert ([Raibert86] Sec. IV).

[Raibert86] Sec. IV: "In the bound, the virtual legs do not provide support under the center of
mass ... the control system might be extended to tolerate the pitching motions that occur when
the virtual feet do not reach far enough under the body." This module measures, on recorded
runs of the expert (``evaluate_expert(..., env_kwargs={"gait": "bound"}, record=True)``):

* **virtual-foot reach**: where each pair's virtual foot (the mean of its two soles) stands
  relative to the centre of mass in stance (heading frame), against where it would have to be
  for the axial leg forces to pass under the centre of mass, and how far the hips can sweep;
* **the pitch moment the hips must carry**: the moment of the pair's axial air-spring forces about
  the centre of mass (each force acts along its leg, through its hip, so its moment is
  ``z_hip F_x - x_hip F_z``), against the stance hip torques and their limit;
* **pitch growth per stride**: the per-stride pitch amplitude ((max - min) / 2, between lift-offs
  of the front pair, as :func:`~legged_envs.train.studies.quadruped.evaluate.stride_metrics`), its steady median,
  and how the last strides before a fall grow;
* **landing length and stance energy**: the hydraulic length each pair lands with, against the
  ``L2`` it is lengthened to for landing, and the hydraulic work of each stance (a pair that lands
  short is lengthened under load), beside the longest flight and the highest body; the slowest speed
  also with ``landing_extension`` off (``reports/quadruped/virtual_leg_history.md``).

``python -m legged_envs.train.studies.quadruped.bound_check`` writes, as ``results/quadruped/bound_check.md``,
the section that ``python -m legged_envs.train.studies.quadruped.gaits --gait bound`` writes into
``reports/quadruped/bound.md`` (:func:`measure_failure`, :func:`failure_lines`).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from legged_envs.baselines.quadruped.virtual_leg import QuadrupedController
from legged_envs.quadruped import foot_vectors_body, pitch_roll_rotation
from legged_envs.train.studies import harness
from legged_envs.train.studies.quadruped.evaluate import evaluate_expert, stride_boundaries

#: the speeds and seeds of the diagnostic runs (the bound's command range, GAIT_COMMAND_RANGE)
SPEEDS = (0.5, 0.7, 0.9, 1.0, 1.2)
#: landings are counted after this time (s): the start-up thrust from standing lengthens the legs under load
START_UP_SECONDS = 1.0


def stride_diagnostics(trace) -> dict[str, Any]:
    """Per-stride and stance figures of one recorded bound run (see the module docstring)."""
    c = trace.constants
    pairs = tuple(tuple(p) for p in c["pairs"])
    hips = np.asarray(c["hip_positions"], dtype=np.float64)
    names = list(c["observation_names"])
    obs = np.asarray(trace.obs)

    def block(q: str) -> np.ndarray:
        return obs[:, [names.index(f"{q}_{i}") for i in range(1, 5)]]

    hx, hy, r = block("hip_x"), block("hip_y"), block("leg_length")
    contact = block("foot_contact") > 0.5
    pitch, roll = obs[:, names.index("pitch")], obs[:, names.index("roll")]
    forces = np.asarray(trace["spring_force"])
    tau_limit = float(c["hip_x_torque_limit"])
    hip_tau = np.clip(np.asarray(trace.action)[:, 0::3], -1.0, 1.0) * tau_limit
    n = len(trace.time)
    reach = {0: [], 1: []}
    moment = {0: [], 1: []}
    hip_moment = {0: [], 1: []}
    saturated = {0: 0, 1: 0}
    steps = {0: 0, 1: 0}
    for k in range(n):
        rot = pitch_roll_rotation(float(pitch[k]), float(roll[k]))
        feet = (hips + foot_vectors_body(hx[k], hy[k], r[k])) @ rot.T
        hips_h = hips @ rot.T
        for j, pair in enumerate(pairs):
            legs = [leg for leg in pair if contact[k, leg]]
            if len(legs) < 2:
                continue
            steps[j] += 1
            reach[j].append(float(feet[list(pair), 0].mean()))
            m = 0.0
            for leg in legs:
                d = hips_h[leg] - feet[leg]
                f = forces[k, leg] * d / np.linalg.norm(d)
                m += hips_h[leg, 2] * f[0] - hips_h[leg, 0] * f[2]
            moment[j].append(m)
            hip_moment[j].append(float(hip_tau[k, list(pair)].sum()))
            saturated[j] += int(np.any(np.abs(hip_tau[k, list(pair)]) >= 0.999 * tau_limit))
    edges = stride_boundaries(trace, pairs)
    p_deg = np.degrees(pitch)
    amplitudes = [0.5 * float(np.ptp(p_deg[a:b])) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    # flights (no foot on the ground) and the pitch rate at their start (the lift-off)
    airborne = ~contact.any(axis=1)
    d = np.diff(airborne.astype(int))
    starts, ends = np.flatnonzero(d == 1) + 1, np.flatnonzero(d == -1) + 1
    flights, rates = [], []
    for a in starts:
        b = ends[ends > a]
        b = int(b[0]) if len(b) else n
        flights.append((b - a) * float(c["dt"]))
        rates.append(abs(float(obs[a, names.index("pitch_rate")])))
    # landings of each pair (a foot of it down after none was) with the pair's mean hydraulic length
    # then, and the hydraulic work F w' of that stance (to the pair's lift-off): a pair that lands
    # short of L2 and is lengthened under load pumps energy into the bounce (landing_extension)
    w = block("hydraulic_length")
    power = np.asarray(trace.actuator_force)[:, 2::3] * np.gradient(w, float(c["dt"]), axis=0)
    landing_lengths, stance_work = [], []
    for pair in pairs:
        down = contact[:, list(pair)].any(axis=1)
        edges_down = np.flatnonzero(np.diff(down.astype(int)) == 1) + 1
        edges_up = np.flatnonzero(np.diff(down.astype(int)) == -1) + 1
        for a in edges_down[trace.time[edges_down] > START_UP_SECONDS]:
            b = edges_up[edges_up > a]
            b = int(b[0]) if len(b) else n
            landing_lengths.append(float(w[a, list(pair)].mean()))
            stance_work.append(float(power[a:b, list(pair)].sum() * float(c["dt"])))
    out: dict[str, Any] = {
        "landing_lengths": landing_lengths,
        "stance_work": stance_work,
        "apex": float(np.max(trace["z_position"])) if n else math.nan,
        "strides": len(amplitudes),
        "amplitudes": amplitudes,
        "final_peak_pitch_deg": float(np.abs(p_deg[edges[-1] :]).max()) if len(edges) else math.nan,
        "flights": flights,
        "liftoff_pitch_rates": rates,
    }
    for j, name in enumerate(("front", "rear")):
        out[f"{name}_virtual_foot_x"] = float(np.mean(reach[j])) if reach[j] else math.nan
        out[f"{name}_leg_moment"] = float(np.mean(np.abs(moment[j]))) if moment[j] else math.nan
        out[f"{name}_hip_moment"] = float(np.mean(np.abs(hip_moment[j]))) if hip_moment[j] else math.nan
        out[f"{name}_saturated_share"] = saturated[j] / steps[j] if steps[j] else math.nan
    return out


def reach_limit(constants: dict[str, Any], leg_length: float) -> dict[str, float]:
    """How close to the centre of mass the front feet can land (level body), at ``leg_length``:
    the hip sweep that would put a foot under the centre of mass, against the hip range."""
    x_hip = float(np.abs(np.asarray(constants["hip_positions"])[:, 0]).max())
    sweep = float(constants["hip_x_range"][1])
    needed = math.asin(min(1.0, x_hip / leg_length))
    return {
        "hip_x": x_hip,
        "sweep_needed": needed,
        "sweep_available": sweep,
        "nearest_x": x_hip - leg_length * math.sin(sweep),
    }


def run_diagnostics(
    speeds=SPEEDS, seeds=(0, 1, 2), seconds: float = 60.0, settle: float = 5.0, controller_kwargs=None
) -> list[dict]:
    """One recorded expert run per (speed, seed): its metrics and :func:`stride_diagnostics`."""
    rows = []
    for v in speeds:
        for seed in seeds:
            r = evaluate_expert(
                (v, 0.0),
                seconds=seconds,
                seed=seed,
                settle=settle,
                env_kwargs={"gait": "bound"},
                controller_kwargs=controller_kwargs,
                record=True,
            )
            trace = r.pop("trace")
            d = stride_diagnostics(trace)
            rows.append({**r, **d, "constants": trace.constants})
    return rows


#: the leg length of the reach figures (m)
REACH_LEG_LENGTH = 0.56


def measure_failure(speeds=SPEEDS, seeds=(0, 1, 2), seconds: float = 60.0) -> dict[str, Any]:
    """The runs of the failure section (see the module docstring), JSON-able: ``rows`` (each speed
    and seed with the defaults), ``off`` (the slowest speed with ``landing_extension`` off), the
    reach figures of :func:`reach_limit` at :data:`REACH_LEG_LENGTH` and the landing length ``L2``."""
    rows = run_diagnostics(speeds, seeds, seconds)
    constants = rows[0]["constants"]
    off = run_diagnostics(speeds[:1], seeds, seconds, controller_kwargs={"landing_extension": math.inf})
    for row in rows + off:
        del row["constants"]
    return {
        "seeds": list(seeds),
        "seconds": seconds,
        "reach": reach_limit(constants, REACH_LEG_LENGTH),
        "L2": QuadrupedController(constants).params["L2"],
        "rows": rows,
        "off": off,
    }


def _reach_lines(rows: list[dict[str, Any]], lim: dict[str, float], seeds, seconds: float) -> list[str]:
    lines = [
        "## Why the bound falls (measured; `legged_envs.train.studies.quadruped.bound_check`)",
        "",
        f"Runs of {seconds:.0f} s at each speed, seeds {list(seeds)}, all strides from the start.",
        "",
        "**Virtual-foot reach.** With the axial leg forces acting through the hips, the ground "
        "reaction of a pair passes under the centre of mass only if its virtual foot stands there "
        f"(x = 0). The hips sit {lim['hip_x']:.3f} m ahead of and behind the centre of mass; a "
        f"0.56 m leg would need a fore-aft sweep of {lim['sweep_needed']:.3f} rad to put its foot under "
        f"the centre of mass, and the hip range is +-{lim['sweep_available']:.3f} rad (Table II): at full "
        f"sweep the front feet land no nearer than {lim['nearest_x']:.3f} m ahead of it (level body), "
        "with no sweep left for the stance. The feet measured in stance:",
        "",
        "| speed (m/s) | seed | survived (s) | front virtual foot x (m) | rear virtual foot x (m) "
        "| leg-force pitch moment front / rear (N m, mean abs) | stance hip torque front / rear (N m, mean abs) "
        "| hip torque at its limit, front / rear (share of stance steps) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['command'][0]:.1f} | {row['seed']} | {row['t_end']:.1f} | {row['front_virtual_foot_x']:+.3f} "
            f"| {row['rear_virtual_foot_x']:+.3f} | {row['front_leg_moment']:.0f} / {row['rear_leg_moment']:.0f} "
            f"| {row['front_hip_moment']:.0f} / {row['rear_hip_moment']:.0f} "
            f"| {row['front_saturated_share']:.2f} / {row['rear_saturated_share']:.2f} |"
        )
    return lines


def _growth_lines(rows: list[dict[str, Any]]) -> list[str]:
    lines = [
        "",
        "**Pitch growth per stride.** Per-stride pitch amplitude ((max - min) / 2 between lift-offs of "
        "the front pair): the median over the run, and the last five strides before the fall "
        "(oldest first).",
        "",
        "The last two columns: the flights (no foot down) and the pitch rate at their lift-off, median "
        "over the run against the last three.",
        "",
        "| speed (m/s) | seed | end | strides | median amplitude (deg) | last five strides (deg) "
        "| peak pitch after the last lift-off of A (deg) | flight (ms): median / last three "
        "| lift-off pitch rate (rad/s): median / last three |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        amps = row["amplitudes"]
        med = float(np.median(amps)) if amps else math.nan
        last = ", ".join(f"{a:.1f}" for a in amps[-5:])
        end = f"{row['t_end']:.1f} s {row['termination_reason'] or 'survived'}"
        fl, rt = row["flights"], row["liftoff_pitch_rates"]
        fls = f"{1000 * np.median(fl):.0f} / " + ", ".join(f"{1000 * x:.0f}" for x in fl[-3:]) if fl else "-"
        rts = f"{np.median(rt):.2f} / " + ", ".join(f"{x:.2f}" for x in rt[-3:]) if rt else "-"
        lines.append(
            f"| {row['command'][0]:.1f} | {row['seed']} | {end} | {row['strides']} | {med:.1f} | {last} "
            f"| {row['final_peak_pitch_deg']:.1f} | {fls} | {rts} |"
        )
    return lines


def _landing_lines(rows: list[dict[str, Any]], off: list[dict[str, Any]], l2: float) -> list[str]:
    lines = [
        "",
        "**Landing length and stance energy.** Table I lengthens a pair for landing (to L2) only in the "
        "flight after the other pair's stance; when the pitched body brings it down earlier, it lands "
        "short and the L2 / L3 schedule lengthens it under load. Per run: the landings (a foot of the "
        f"pair down after none was, after the first {START_UP_SECONDS:.0f} s) whose mean hydraulic length was "
        "more than 0.02 m short of "
        f"L2 = {l2:.3f} m, the shortest landing length, the largest hydraulic work of one stance "
        "(sum of F dw/dt over the pair, touchdown to lift-off), the longest flight and the highest "
        "body (centre of mass) height of the run:",
        "",
        "| speed (m/s) | seed | controller | end | landings short / all | shortest landing (m) "
        "| stance hydraulic work: median / max (J) | longest flight (ms) | highest body (m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, group in (("defaults", rows), ("landing_extension=inf", off)):
        for row in group:
            ll, sw = np.asarray(row["landing_lengths"]), np.asarray(row["stance_work"])
            end = f"{row['t_end']:.1f} s {row['termination_reason'] or 'survived'}"
            lines.append(
                f"| {row['command'][0]:.1f} | {row['seed']} | {name} | {end} | {int((ll < l2 - 0.02).sum())} / "
                f"{len(ll)} | {ll.min():.3f} | {np.median(sw):.1f} / {sw.max():.1f} "
                f"| {1000 * max(row['flights'], default=math.nan):.0f} | {row['apex']:.3f} |"
            )
    return lines


def failure_lines(failure: dict[str, Any]) -> list[str]:
    """Markdown lines: why the bound falls, from :func:`measure_failure`'s results."""
    rows = failure["rows"]
    return [
        *_reach_lines(rows, failure["reach"], failure["seeds"], failure["seconds"]),
        *_growth_lines(rows),
        *_landing_lines(rows, failure["off"], failure["L2"]),
        "",
    ]


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--speeds", type=float, nargs="+", default=list(SPEEDS))


STUDY = harness.Study(
    module="legged_envs.train.studies.quadruped.bound_check",
    description=__doc__.split("\n")[0],
    output="quadruped/bound_check.md",
    arguments=arguments,
    run=lambda args, run: measure_failure(tuple(args.speeds), tuple(args.seeds), args.seconds),
    render=lambda results, args, run: "\n".join(failure_lines(results)) + "\n",
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
