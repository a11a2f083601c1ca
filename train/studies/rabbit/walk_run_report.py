"""Report of [Morris06]'s experiment in ``RabbitWalkToRun-v0`` (``reports/rabbit/walk_to_run.md``).

Run as ``python -m legged_envs.train.studies.rabbit.walk_run_report --output reports/rabbit/walk_to_run.md``
(default output: ``results/rabbit/walk_to_run.md``, the results file ``walk_to_run.json`` beside it;
about 8 min on 2 shared cores). It
re-evaluates the stored transition (:mod:`legged_envs.train.studies.rabbit.walk_run_design`; nothing is
re-optimized) and runs the expert (:mod:`legged_envs.baselines.rabbit.walk_run`: pushed from rest, walking,
the transition step, running) on seeds 0-9 of the push range for up to 200 running steps with
[Morris06]'s knee-error stop on (0.3 rad), next to the figures of [Morris06] Sec. 5.2.
"""

from __future__ import annotations

import argparse
from functools import partial
from multiprocessing import get_context
from typing import Any

import numpy as np

from legged_envs.baselines.rabbit.gaits import load_gaits, model_key, walking_gaits_path
from legged_envs.baselines.rabbit.walk_run import walk_to_run
from legged_envs.train.studies import harness
from legged_envs.train.studies.rabbit.walk_run_design import TransitionProblem, TransitionSettings, load_transition

SEEDS = tuple(range(10))
RUNNING_STEPS = 200
#: [Morris06]'s stop, on in the report's runs
KNEE_LIMIT = 0.3
#: m, RABBIT's body length: leg (femur + tibia, 0.8) and torso (0.625), the seeds' reference figures
BODY_LENGTH = 0.8 + 0.625


def design_rows(m: dict[str, Any], st: dict[str, Any]) -> list[str]:
    """The transition's design table: figure, value, the Sec. 4.4 limit, the design margin."""
    deg = np.degrees
    rows = [
        ("stance time, transition step (s)", f"{m['stance_time']:.3f}", "-", "-"),
        ("flight time after it (the running gait's, s)", f"{m['running_flight_time']:.3f}", "-", "-"),
        ("hip advance in the stance (m)", f"{m['hip_advance_in_stance']:.3f}", "-", "-"),
        (
            "theta_s' at its start / at takeoff (rad/s)",
            f"{m['theta_dot_plus']:.3f} / {m['theta_dot_minus']:.3f}",
            "-",
            "-",
        ),
        ("peak torque (N m)", f"{m['peak_torque']:.1f}", "100", f"{st['torque_max']:g}"),
        ("peak joint speed (rad/s)", f"{m['peak_joint_speed']:.2f}", "5", f"{st['joint_speed']:g}"),
        ("knee range (deg)", "{:.1f} .. {:.1f}".format(*deg(m["knee_range"])), "0 .. 70", "-"),
        ("femur about the torso (deg)", "{:.1f} .. {:.1f}".format(*deg(m["hip_range"])), "-70 .. 50", "-"),
        ("torso pitch (deg, + forward)", "{:.1f} .. {:.1f}".format(*deg(m["pitch_range"])), "-", "-"),
        ("max required friction, stance", f"{m['max_friction_ratio']:.3f}", "0.7", f"{st['friction']:g}"),
        ("min normal force, stance (N)", f"{m['min_normal_force']:.0f}", "> 0", f"{st['min_normal_force']:g}"),
        (
            f"least swing-foot height from phase {st['clearance_rise']:g} on (m)",
            f"{m['min_swing_height_after_rise']:.3f}",
            "0.07",
            f"{st['swing_clearance']:g}",
        ),
        ("energy (integral of u^2 dt, N^2 m^2 s)", f"{m['energy']:.0f}", "-", "cost"),
        ("takeoff state error (largest entry of x_t^- - x_s^{-*})", f"{m['takeoff_state_error']:.1e}", "-", "EQ"),
    ]
    out = ["| figure | design | limit (Sec. 4.4) | margin designed to |", "|---|---|---|---|"]
    return out + [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]


def run_rows(results: list[dict[str, Any]]) -> list[str]:
    out = [
        "| seed | push peak (N) | command (m/s) | walking impacts | walking speed (m/s) | change at (s) "
        "| transition stance / flight (s) | running steps | ended | step time (s) | flight time (s) "
        "| step length (m) | running speed (m/s) | peak knee error (rad) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        out.append(
            f"| {r['seed']} | {r['push_peak']:.0f} | {r['command']:.3f} | {r['walking_impacts']} "
            f"| {r['walking_speed']:.3f} | {r['change_time']:.2f} "
            f"| {r['transition_stance_time']:.3f} / {r['transition_flight_time']:.3f} | {r['running_steps']} "
            f"| {r['ended'] or 'no'} | {r['step_time']:.3f} | {r['flight_time']:.3f} | {r['step_length']:.3f} "
            f"| {r['running_speed']:.3f} | {r['peak_knee_error_env']:.3f} |"
        )
    return out


def paper_rows(results: list[dict[str, Any]], asked: int) -> list[str]:
    def mean(key: str) -> float:
        return float(np.mean([r[key] for r in results]))

    held = [r["running_steps"] for r in results]
    ended = [r["ended"] for r in results if r["ended"] is not None]
    ends = ", ".join(f"{reason} in {ended.count(reason)}" for reason in sorted(set(ended))) or "none stopped or fell"
    step, flight, length = mean("step_time"), mean("flight_time"), mean("step_length")
    return [
        "| | [Morris06] Sec. 5.2 (hardware) | this expert, MuJoCo (mean of the seeds) |",
        "|---|---|---|",
        "| start | pushed forward by an experimenter | at rest, pushed at the hip (half sine, 0.2 s, "
        f"{min(r['push_peak'] for r in results):.0f}-{max(r['push_peak'] for r in results):.0f} N) |",
        f"| walking speed (m/s) | about 0.8 | {mean('walking_speed'):.3f} |",
        f'| walking before the change | "stable walking" (steps not given) | {mean("walking_impacts"):.1f} '
        f"walking impacts (the change commanded at 4 s, taken at {mean('change_time'):.2f} s) |",
        "| walk to run | in a single step | in a single step (the designed transition) |",
        f"| running steps | 6, then the knee-error stop | {min(held)}-{max(held)} of {asked} asked "
        f"({ends} of {len(results)} runs) |",
        f"| running speed (m/s) | about 0.6 | {mean('running_speed'):.3f} (command {mean('command'):.3f}) |",
        f"| step time (ms) | 431 | {1000 * step:.0f} |",
        f"| flight time (ms) | 107 (25 % of the step) | {1000 * flight:.0f} ({100 * flight / step:.0f} %) |",
        f"| stride (cm) | about 50 (36 % of body length) | a step {100 * length:.0f} "
        f"({100 * length / BODY_LENGTH:.0f} % of {BODY_LENGTH:.3f} m), two steps {200 * length:.0f} |",
    ]


def render(report: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    gait, m, results, asked = report["transition"], report["design"], report["runs"], args.running_steps
    st = gait["settings"]
    lines = [
        "# RABBIT: [Morris06]'s experiment, pushed into walking, walk to run in one step, run on",
        "",
        f"{run.stack_line()}.",
        f"Written by `{run.command}` ({run.elapsed:.0f} s). The transition: `{gait['command']}` "
        f"(`baselines/data/rabbit_walk_run_transitions.json`, {gait['iterations']} SLSQP iterations, "
        f"{gait['seconds']:.0f} s); the env's reference data: "
        "`python -m legged_envs.train.studies.rabbit.walk_run_design --write-reference`.",
        "",
        "[Morris06] Sec. 5.2: RABBIT was pushed forward into the basin of a walking controller (about 0.8 m/s),",
        "walked, changed to running in a single step and ran six steps, until the control software stopped it",
        "when the stance knee's tracking error passed 0.3 rad (actuator saturation, the paper suspects).",
        "Here: `RabbitWalkToRun-v0` (`legged_envs.rabbit_walk_run`) and its expert",
        "(`legged_envs.baselines.rabbit.walk_run.RabbitWalkToRunController`): the HZD walking gait of",
        "`reports/rabbit/walking.md`, then at the first walking impact after the run command one",
        "transition stance designed from the walking orbit's post-impact state to the running gait's takeoff",
        f"state (the {gait['speed']:.2f} m/s running gait), its flight, then the running expert of `RabbitRun-v0`.",
        "",
        "## The transition step (design model)",
        "",
        "Independent terms: the Bézier points alpha_{t,2..6} and theta_t^- (alpha_{t,0}, alpha_{t,1} from the",
        "walking post-impact state, eq. 23); cost: the integral of the squared torques; EQ: the state at",
        "theta_t^- equal to the running gait's takeoff state x_s^{-*} (from there the running gait's own flight",
        "and landing follow); INEQ: the Sec. 4.4 limits that apply to a stance, with the gaits' margins.",
        "",
        *design_rows(m, st),
        "",
        "The swing foot leaves the floor at the walking impact, so the 7 cm clearance of the running design",
        f"is asked only from phase {st['clearance_rise']:g} of the stance on, rising linearly to it before",
        "(this project's reading, approximate). Into the 0.7 and the 0.58 m/s running gaits",
        "(`python -m legged_envs.train.studies.rabbit.walk_run_design --running-speed 0.7 --start-from "
        "baselines/data/rabbit_walk_run_transitions.json --out ...`, and 0.58) the optimizer found no",
        "feasible transition (at 0.7 m/s SLSQP stalls with the takeoff EQ 0.035 off and the 90 N m torque",
        "margin active; at 0.58 m/s it ends further off); the expert therefore runs into",
        f"the {gait['speed']:.2f} m/s gait and its gait schedule and speed regulator bring it to the command.",
        "",
        f"## The sequence in MuJoCo (seeds {results[0]['seed']}-{results[-1]['seed']}, up to {asked} running steps)",
        "",
        f"`RabbitWalkToRun-v0` with `knee_error_limit={KNEE_LIMIT}` (the paper's stop), `reset(seed=seed)`: the push's",
        "peak and the command (0.58-0.8 m/s) drawn from the seed. Walking speed: the hip's advance between",
        "the second and the last walking impact; running steps: landing to landing after the landing that",
        "ends the transition step; flight time: control periods in which neither foot sensor reads contact;",
        "step length: landing foot to landing foot; peak knee error: the env's, after the change.",
        "",
        *run_rows(results),
        "",
        "## Beside the paper",
        "",
        *paper_rows(results, asked),
        "",
        'The paper\'s 431 ms is a step (its flight, 107 ms, is "25 % of the step duration", Summary), and its',
        "50 cm stride agrees with two steps at about 0.6 m/s (0.6 x 0.431 x 2 = 0.52 m), not with one",
        "(0.26 m): the stride row gives both. The running gaits here are designed under Sec. 4.4's limits",
        "for the model of `assets/rabbit.xml` (no shock absorbers, which lengthened the hardware's shanks",
        "by about 5 cm, Sec. 5.1); the paper gives neither its gait's step time nor its push.",
        "",
        "## What is approximate",
        "",
        "* The push: a horizontal force at the hip, a half sine of 0.2 s from t = 0.1 s, its peak drawn",
        "  uniformly from 300-450 N (38-57 N s): a force profile chosen here, the experimenter's push unmeasured.",
        "* The rest start: the walking gait's post-impact posture at zero velocity, both feet down.",
        "* The change: commanded at 4 s (the env's `run_time`), taken at the next walking impact.",
        "* The knee-error stop measures the stance knee against the designed constraints (the env cannot",
        "  see the controller's), which differ from the controller's by its landing update (eq. 16).",
        "* The transition's swing-foot clearance profile (above).",
        "",
    ]
    return "\n".join(lines)


def _one(seed: int, running_steps: int = RUNNING_STEPS) -> dict[str, Any]:
    return walk_to_run(seed, running_steps, env_kwargs={"knee_error_limit": KNEE_LIMIT})


def measure(args: argparse.Namespace, run: harness.Run) -> dict[str, Any]:
    """The stored transition's design figures and the expert's runs of the seeds."""
    settings = TransitionSettings()
    gait = load_transition({"torso_mass": settings.torso_mass})
    walking = load_gaits(walking_gaits_path(), model_key(gait.info["settings"]))[0]
    running = min(load_gaits(None, model_key(gait.info["settings"])), key=lambda g: abs(g.speed - gait.speed))
    prob = TransitionProblem(walking, running, TransitionSettings(**gait.info["settings"]))
    m = prob.metrics(prob.simulate(np.array(gait.info["design_vector"])))
    with get_context("spawn").Pool(args.processes) as pool:
        results = pool.map(partial(_one, running_steps=args.running_steps), args.seeds)
    transition = {"speed": gait.speed, **{k: gait.info[k] for k in ("command", "iterations", "seconds", "settings")}}
    return {"transition": transition, "design": m, "runs": results}


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--running-steps", type=int, default=RUNNING_STEPS, help="running steps asked of each run")


STUDY = harness.Study(
    module="legged_envs.train.studies.rabbit.walk_run_report",
    description=__doc__.split("\n\n")[0],
    output="rabbit/walk_to_run.md",
    arguments=arguments,
    run=measure,
    render=render,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
