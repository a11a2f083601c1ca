"""Report of RABBIT's HZD walking gait and its expert (``reports/rabbit/walking.md``).

Run as ``python -m legged_envs.train.studies.rabbit.walking_report --output reports/rabbit/walking.md`` (default
output: ``results/rabbit/walking.md``, the results file ``walking.json`` beside it; about 3 min on 2
shared cores). It re-evaluates the stored
gait (:mod:`legged_envs.train.studies.rabbit.walking_design`; nothing is re-optimized), computes its restricted
Poincaré map on the zero dynamics of the design model and on the MuJoCo closed loop, and walks the
expert (:mod:`legged_envs.baselines.rabbit.walking`) for 60 s on seeds 0-4, next to the walking figures
that [Morris06] Sec. 5.2 and Westervelt, Buche, Grizzle 2004 give.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from legged_envs.baselines.rabbit.gaits import load_gaits, walking_gaits_path
from legged_envs.baselines.rabbit.walking import mujoco_restricted_map, step_speeds, walk
from legged_envs.train.studies import harness
from legged_envs.train.studies.rabbit.walking_design import (
    WalkingProblem,
    WalkingSettings,
    restricted_map,
    zero_dynamics_steps,
)

SEEDS = (0, 1, 2, 3, 4)
DURATION = 60.0


def design_rows(m: dict[str, Any], st: dict[str, Any]) -> list[str]:
    """The design table: figure, value, the Sec. 4.4 limit, the design margin."""
    deg = np.degrees
    rows = [
        ("average speed (m/s)", f"{m['speed']:.4f}", "0.8 ([Morris06] Sec. 5.2)", "EQ"),
        ("step length (m)", f"{m['step_length']:.3f}", "-", "-"),
        ("step time (s)", f"{m['step_time']:.3f}", "-", "-"),
        ("peak torque (N m)", f"{m['peak_torque']:.1f}", "100", f"{st['torque_max']:g}"),
        ("peak joint speed (rad/s)", f"{m['peak_joint_speed']:.2f}", "5", f"{st['joint_speed']:g}"),
        ("knee range (deg)", "{:.1f} .. {:.1f}".format(*deg(m["knee_range"])), "0 .. 70", "-"),
        ("femur about the torso (deg)", "{:.1f} .. {:.1f}".format(*deg(m["hip_range"])), "-70 .. 50", "-"),
        ("torso pitch (deg, + forward)", "{:.1f} .. {:.1f}".format(*deg(m["pitch_range"])), "-", "-"),
        ("max required friction, stance", f"{m['max_friction_ratio']:.3f}", "0.7", f"{st['friction']:g}"),
        ("required friction, impact impulse", f"{m['impact_friction_ratio']:.3f}", "0.7", f"{st['friction']:g}"),
        ("min normal force, stance (N)", f"{m['min_normal_force']:.0f}", "> 0", f"{st['min_normal_force']:g}"),
        ("peak swing-foot height (m)", f"{m['max_swing_height']:.3f}", "0.07 (at mid-step, see text)", "-"),
        ("swing-foot approach at impact (deg from vertical)", f"{m['approach_angle_deg']:.1f}", "45", "-"),
        (
            "old stance foot after impact, vertical (m/s)",
            f"{m['old_stance_foot_velocity_after_impact'][1]:.3f}",
            "> 0 (lifts off)",
            f"{st['liftoff_speed']:g}",
        ),
        ("energy per distance (integral of u^2 dt / step, N^2 m s)", f"{m['energy_per_distance']:.0f}", "-", "cost"),
        ("periodicity error (largest entry of x_s^+ - x_s^{+*})", f"{m['periodicity_error']:.1e}", "-", "EQ"),
    ]
    out = ["| figure | design | limit (Sec. 4.4) | margin designed to |", "|---|---|---|---|"]
    return out + [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]


def closed_loop_rows(results: list[dict[str, Any]]) -> list[str]:
    out = [
        "| seed | survival (s) | fell | steps | mean speed (m/s) | step time (s) | step length (m) "
        "| peak torque (N m) | peak abs y (rad) | stance-foot creep per step (mm) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        out.append(
            f"| {r['seed']} | {r['survival']:.1f} | {r['reason'] or 'no'} | {r['steps']} | {r['mean_speed']:.4f} "
            f"| {r['step_time']:.3f} | {r['step_length']:.3f} | {r['peak_torque']:.1f} | {max(r['peak_abs_y']):.4f} "
            f"| {1000 * r['stance_foot_creep']:.1f} |"
        )
    return out


def basin_rows(zd: dict[str, Any]) -> list[str]:
    out = [
        f"One step on the zero dynamics from the post-impact state with its rates scaled (theta_s'^+ = "
        f"{zd['theta_dot_plus']:.3f} rad/s on the orbit). Below x{zd['lower_edge_scale']:.4f} (theta_s'^+ = "
        f"{zd['lower_edge_theta_dot']:.3f} rad/s) the stance does not reach theta_s^- (theta_s' falls to zero):",
        "the lower edge of the orbit's basin on the zero dynamics (above it rho(zeta) > zeta up to zeta*, slope < 1,",
        "so every later step is faster), what a push from rest has to give; a figure of the rigid design model.",
        "Above x1.25 the stance asks for more friction than the 0.7 of Sec. 4.4.",
        "",
        "| rates x | speed (m/s) | step time (s) | least theta_s' (rad/s) | least normal force (N) "
        "| largest friction ratio | peak torque (N m) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in zd["rows"]:
        out.append(
            f"| {r['scale']:g} | {r['speed']:.3f} | {r['step_time']:.3f} | {r['min_theta_dot']:.3f} "
            f"| {r['min_normal_force']:.0f} | {r['max_friction_ratio']:.2f} | {r['peak_torque']:.0f} |"
        )
    return out


def measure(args: argparse.Namespace, run: harness.Run) -> dict[str, Any]:
    """The stored gait's design figures, its restricted maps and steps, and the expert's walks."""
    gait = load_gaits(walking_gaits_path())[0]
    prob = WalkingProblem(gait.info["target_speed"], WalkingSettings(**gait.info["settings"]))
    return {
        "gait": {k: gait.info[k] for k in ("command", "iterations", "seconds", "settings")},
        "design": prob.metrics(prob.simulate(np.array(gait.info["design_vector"]))),
        "restricted_map": restricted_map(gait),
        "mujoco_restricted_map": mujoco_restricted_map(),
        "zero_dynamics_steps": zero_dynamics_steps(gait),
        "step_speeds": [step_speeds(c) for c in (0.82, 0.9, 1.2)],
        "walks": [walk(seed, DURATION) for seed in args.seeds],
    }


def render(results: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    gait, m, rm, rm_mj = results["gait"], results["design"], results["restricted_map"], results["mujoco_restricted_map"]
    zd, conv, walks = results["zero_dynamics_steps"], results["step_speeds"], results["walks"]
    st = gait["settings"]
    speeds = [r["mean_speed"] for r in walks]
    lines = [
        "# RABBIT: an HZD walking gait at 0.8 m/s and its expert in MuJoCo",
        "",
        run.stack_line() + ".",
        f"Written by `{run.command}` ({run.elapsed:.0f} s). The gait: `{gait['command']}` "
        f"(`baselines/data/rabbit_walking_gaits.json`, {gait['iterations']} SLSQP iterations of the last stage, "
        f"{gait['seconds']:.0f} s for both stages).",
        "",
        "[Morris06] Sec. 5.2: RABBIT was pushed into the basin of attraction of a walking controller",
        "(average about 0.8 m/s), walked, changed to running in one step and ran six steps. That walking is",
        "the HZD walking of Westervelt, Grizzle, Koditschek 2003 (stance with the virtual constraints",
        "enforced, an instantaneous impact, relabeling; no flight), run on RABBIT by Westervelt, Buche,",
        "Grizzle 2004. Here: the gait designed with the running design's machinery minus the flight",
        "(`legged_envs.train.studies.rabbit.walking_design`), the controller `RabbitHZDWalkingController`",
        "(`legged_envs.baselines.rabbit.walking`), 12 kg torso, rotor inertia, no joint friction "
        "(the env's default model).",
        "",
        "## The gait (design model)",
        "",
        *design_rows(m, st),
        "",
        "The swing-foot clearance of the running design (7 cm throughout stance) cannot hold for a foot that",
        "leaves and meets the ground: the walking design asks `0.07 * 4 s (1 - s)` m at phase s (7 cm at",
        "mid-step), an approximation of this project, not a figure of the papers.",
        "",
        "## Restricted Poincaré map",
        "",
        "zeta = sigma^2 / 2 just before the impact (sigma: angular momentum about the stance foot), as",
        "rho(zeta) = delta_zero^2 zeta - V_zero(theta^-), the map of the hybrid zero dynamics of Westervelt",
        "et al. 2003 (affine in zeta); [Morris06] Sec. 3.8 and Fig. 2(b) for running.",
        "",
        "| model | zeta* ((kg m^2/s)^2) | slope d rho / d zeta | delta_zero^2 |",
        "|---|---|---|---|",
        f"| design model (zero dynamics, rates scaled 0.97 / 1 / 1.03) | {rm['zeta_star']:.1f} | "
        f"**{rm['slope']:.4f}** | {rm['delta_zero_sq']:.4f} |",
        f"| MuJoCo closed loop (launched with rates x0.9 and x1.1, {len(rm_mj['zeta'])} step pairs) | "
        f"{rm_mj['zeta_star']:.1f} | {rm_mj['slope']:.4f} | - |",
        "",
        "A slope below 1 in magnitude: the walking orbit is locally exponentially stable on the zero",
        "dynamics (as [Morris06] Sec. 3.8 reads the running map); for comparison, [Morris06]'s example",
        "running gait (0.58 m/s): 0.67 (Fig. 2(b)).",
        "",
        "## Faster and slower steps on the zero dynamics",
        "",
        *basin_rows(zd),
        "",
        "In MuJoCo (`legged_envs.baselines.rabbit.walking.step_speeds`, 10 s, no noise), the speed "
        "of each of the first",
        "steps from a start with the rates scaled:",
        "",
        "| rates x | fell | first impact (s) | speeds of steps 1-8 (m/s) |",
        "|---|---|---|---|",
        *[
            f"| {c['scale']:g} | {'yes' if c['fell'] else 'no'} | {c['first_impact']:.2f} | "
            + ", ".join(f"{v:.3f}" for v in c["speeds"][:8])
            + " |"
            for c in conv
        ],
        "",
        f"## Closed loop in MuJoCo ({DURATION:g} s, seeds {SEEDS[0]}-{SEEDS[-1]})",
        "",
        "`RabbitRunEnv(stopped_running_time=None)` (walking has no flight phase), started from the gait's",
        "post-impact state with uniform noise of 0.005 rad and rad/s on the joint angles and rates drawn",
        "from the seed (a start from `options['state']` has no reset noise of the env's own). Mean speed:",
        "the hip's advance after the first 2 s over the time; step time and length: between the landings",
        "after 2 s; peak abs y: the largest virtual-constraint output after 2 s outside the impact period.",
        "",
        *closed_loop_rows(walks),
        "",
        f"Mean speed over the seeds {np.mean(speeds):.4f} m/s (error {np.mean(speeds) - 0.8:+.4f} against",
        f"the design's 0.8; largest {max(abs(v - 0.8) for v in speeds):.4f}); no speed regulator. Against the",
        f"design model the steps take {np.mean([r['step_time'] for r in walks]):.3f} s instead of "
        f"{m['step_time']:.3f} s and are {np.mean([r['step_length'] for r in walks]):.3f} m instead of",
        f"{m['step_length']:.3f} m long, of which the stance foot's forward creep in the soft contact (last",
        "column; the running expert's creeps < 1 mm/s) accounts for a few mm; the rest is not diagnosed",
        "(the soft impact, sampled at the 2 ms control period, against the rigid map of eq. (5)).",
        "",
        "## Beside the papers",
        "",
        "| | average speed (m/s) | step time (s) | step length (m) |",
        "|---|---|---|---|",
        f"| this gait, design model | {m['speed']:.3f} | {m['step_time']:.3f} | {m['step_length']:.3f} |",
        f"| this expert, MuJoCo (mean of seeds) | {np.mean(speeds):.3f} | "
        f"{np.mean([r['step_time'] for r in walks]):.3f} | {np.mean([r['step_length'] for r in walks]):.3f} |",
        "| [Morris06] Sec. 5.2, the walking before the transition | about 0.8 | not given | not given |",
        "| Westervelt, Buche, Grizzle 2004, hardware (the seeds' reference figures, "
        "`shared/reference/parameters.md`) | 0.7 "
        "| 0.547 (170 steps in 93 s) | 0.383 (0.7 m/s x 0.547 s) |",
        "",
    ]
    return "\n".join(lines)


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS), help="seeds of the expert's walks")


STUDY = harness.Study(
    module="legged_envs.train.studies.rabbit.walking_report",
    description=__doc__.split("\n\n")[0],
    output="rabbit/walking.md",
    arguments=arguments,
    run=measure,
    render=render,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
