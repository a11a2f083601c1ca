"""What RabbitRun-v0's physics step changes, measured on the expert's closed loop.

``python -m legged_envs.train.studies.rabbit.timestep_check`` writes ``results/rabbit/timestep_check.md``
(``--output`` to change it; the results file ``.json`` beside it) with one row per physics
timestep (the 500 Hz control kept: ``frame_skip = 0.002 / timestep``, the env's ``timestep``
keyword), command and seed (12 kg torso, ``command_range`` = the gait family's 0.5-1.5 m/s):

* the expert's outcome: no fall, speed error (:func:`~legged_envs.train.studies.rabbit.evaluate.stride_metrics`'
  average speed minus the command, the first two strides left out), flight fraction, largest
  stance friction ratio;
* the landing against the rigid impact map (eq. 5 of [Morris06], :meth:`RabbitDynamics.impact`
  from the last flight state, at most 2 ms before touchdown): the largest joint-velocity error
  one control period after the touchdown step, and the largest velocity jump of the map;
* the stance foot's creep: the horizontal speed of the foot's material point at its contact
  while loaded (normal force > 50 N, ``mj_contactForce``), at every control step (a scratch
  ``MjData`` recomputes the contact at the stepped state, so the rollout is not touched);
* env+expert steps per second (the sampling above not counted).

``--poincare`` adds the 9-D spectral radius of the paper's controller at 0.58 m/s
(:func:`legged_envs.train.studies.rabbit.poincare.analyze`, as
``python -m legged_envs.train.studies.rabbit.poincare``), and
``--transitions`` the speed step 0.5 -> 1.0 m/s and a resampling episode
(:mod:`legged_envs.train.studies.rabbit.transitions`) at each timestep.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from typing import Any

import mujoco
import numpy as np

import legged_envs.train.studies.rabbit.evaluate as evaluate
import legged_envs.train.studies.rabbit.transitions as transitions
from legged_envs.baselines.rabbit.dynamics import RabbitDynamics
from legged_envs.baselines.rabbit.hzd import RabbitHZDController
from legged_envs.rabbit_run import FAMILY_COMMAND_RANGE, RabbitRunEnv
from legged_envs.train.studies import harness

LOAD_THRESHOLD = 50.0  # N
TIMESTEPS = (0.00005, 0.0001, 0.0002, 0.0005)


def _slip_speed(model, scratch, data, foot_ids, floor_ids, force6) -> float | None:
    scratch.qpos[:] = data.qpos
    scratch.qvel[:] = data.qvel
    scratch.ctrl[:] = data.ctrl
    scratch.qacc_warmstart[:] = data.qacc_warmstart
    mujoco.mj_forward(model, scratch)
    vel = np.zeros(6)
    for i in range(scratch.ncon):
        c = scratch.contact[i]
        foot = c.geom1 if c.geom1 in foot_ids else c.geom2 if c.geom2 in foot_ids else None
        if foot is None or not ({c.geom1, c.geom2} & floor_ids):
            continue
        mujoco.mj_contactForce(model, scratch, i, force6)
        if force6[0] <= LOAD_THRESHOLD:
            continue
        mujoco.mj_objectVelocity(model, scratch, mujoco.mjtObj.mjOBJ_GEOM, foot, vel, 0)
        point = vel[3:] + np.cross(vel[:3], c.pos - scratch.geom_xpos[foot])
        return float(np.hypot(point[0], point[1]))
    return None


def closed_loop(timestep: float, command: float, seed: int = 0, strides: int = 20) -> dict[str, Any]:
    """The expert at ``command`` for ``strides`` running steps at physics step ``timestep``."""
    env = RabbitRunEnv(timestep=timestep, command_range=FAMILY_COMMAND_RANGE)
    model, data = env.model, env.data
    ctrl = RabbitHZDController(env.design_constants)
    dyn = RabbitDynamics(env.design_constants["model_path"], torso_mass=env.design_constants["torso_mass"])
    foot_ids = {model.geom("foot_1").id, model.geom("foot_2").id}
    floor_ids = {model.geom("floor").id, model.geom("terrain").id}
    touch = [env.observation_names.index("foot_1_contact"), env.observation_names.index("foot_2_contact")]
    scratch, force6 = mujoco.MjData(model), np.zeros(6)
    obs, _ = env.reset(seed=seed, options={"command": command})
    ctrl.reset()
    gait = min(ctrl.gaits, key=lambda g: abs(g.speed - command))
    stride_time = gait.info["design_metrics"]["stance_time"] + gait.info["design_metrics"]["flight_time"]
    n_max = int(np.ceil(1.5 * (strides + 3) * stride_time / env.dt))
    creep, impact_errors, jumps = [], [], []
    pending = None  # (steps to wait, rigid post-impact velocity)
    prev_state, prev_contact = (data.qpos.copy(), data.qvel.copy()), obs[touch] > 0.5
    wall, steps, fell = 0.0, 0, None
    for _ in range(n_max):
        start = time.perf_counter()
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
        wall += time.perf_counter() - start
        steps += 1
        contact = obs[touch] > 0.5
        if pending is not None:
            pending[0] -= 1
            if pending[0] == 0:
                impact_errors.append(float(np.abs(data.qvel[3:7] - pending[1][3:7]).max()))
                pending = None
        landing = [leg for leg in (0, 1) if contact[leg] and not prev_contact.any()]
        if landing and steps > 1:
            qd_plus, _ = dyn.impact(prev_state[0], prev_state[1], landing[0])
            jumps.append(float(np.abs(qd_plus[3:7] - prev_state[1][3:7]).max()))
            pending = [1, qd_plus]
        s = _slip_speed(model, scratch, data, foot_ids, floor_ids, force6)
        if s is not None:
            creep.append(s)
        prev_state, prev_contact = (data.qpos.copy(), data.qvel.copy()), contact
        landings = sum(kind == "landing" for _, kind in ctrl.events)
        if terminated:
            fell = info.get("termination_reason")
            break
        if truncated or landings > strides:
            break
    env.close()
    # the outcome figures from the suite's own evaluation (same run: same seed, same model)
    r = evaluate.evaluate_expert(command, steps=strides, seed=seed, env_kwargs={"timestep": timestep})
    creep_mm = np.asarray(creep) * 1000.0
    return {
        "timestep_ms": timestep * 1000.0,
        "frame_skip": int(round(0.002 / timestep)),
        "command": command,
        "seed": seed,
        "fell": fell or (None if r["survived"] else r["termination_reason"] or "too few steps"),
        "speed_error": r["speed_error"],
        "flight_fraction": r.get("flight_fraction", float("nan")),
        "max_friction_ratio": r.get("max_friction_ratio", float("nan")),
        "impact_error": max(impact_errors) if impact_errors else float("nan"),
        "impact_jump": max(jumps) if jumps else float("nan"),
        "creep_median": float(np.median(creep_mm)) if creep else float("nan"),
        "creep_p90": float(np.percentile(creep_mm, 90)) if creep else float("nan"),
        "steps_per_s": steps / wall,
    }


@contextlib.contextmanager
def physics_step(timestep: float):
    """Every RabbitRunEnv that :mod:`legged_envs.train.studies.rabbit.transitions` makes steps at ``timestep``."""
    original = transitions.family_env

    def family_env(env_kwargs=None):
        return original({"timestep": timestep, **(env_kwargs or {})})

    transitions.family_env = family_env
    try:
        yield
    finally:
        transitions.family_env = original


def spectral_radius(timestep: float, command: float = 0.58) -> dict[str, Any]:
    from legged_envs.train.studies.rabbit.poincare import analyze

    env = RabbitRunEnv(timestep=timestep, command_range=FAMILY_COMMAND_RANGE)
    ctrl = RabbitHZDController(env.design_constants, paper=True)
    try:
        res = analyze(env, ctrl, command, with_jacobian=True)
    except RuntimeError as exc:
        return {"spectral_radius": float("nan"), "rho_slope": float("nan"), "error": str(exc)}
    finally:
        env.close()
    return {
        "spectral_radius": res["spectral_radius"],
        "rho_slope": res.get("rho_slope", float("nan")),
        "error": res.get("jacobian_error"),
    }


def measure(args: argparse.Namespace, run: harness.Run) -> dict[str, Any]:
    """The closed-loop rows, and the speed changes and spectral radii where asked, at each timestep."""
    rows = [
        closed_loop(ms / 1000.0, speed, seed, args.strides)
        for ms in args.timesteps
        for speed in args.speeds
        for seed in args.seeds
    ]
    changes = []
    if args.transitions:
        for ms in args.timesteps:
            with physics_step(ms / 1000.0):
                step = transitions.step_response(12.0, 0.5, 1.0, confirm=6, max_strides=30)
                resample = transitions.resampling_run(12.0, 1.0, (0.5, 1.5), seed=1, seconds=12.0)
            changes.append({"timestep_ms": ms, "step": step, "resampling": resample})
    radii = [{"timestep_ms": ms, **spectral_radius(ms / 1000.0)} for ms in args.timesteps] if args.poincare else []
    return {"mujoco": mujoco.__version__, "closed_loop": rows, "transitions": changes, "poincare": radii}


def render(results: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    lines = [
        *run.header("RabbitRun-v0: what the physics step changes, on the expert's closed loop"),
        "",
        f"RabbitRun-v0, expert, 12 kg, {args.strides} running steps, mujoco {results['mujoco']}",
        "| timestep ms | frame_skip | cmd m/s | seed | fell | speed err m/s | flight frac | max friction ratio "
        "| impact map err rad/s (jump) | creep median mm/s | creep p90 mm/s | steps/s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["closed_loop"]:
        lines.append(
            f"| {r['timestep_ms']:g} | {r['frame_skip']} | {r['command']:.2f} | {r['seed']} | {r['fell'] or 'no'} "
            f"| {r['speed_error']:+.4f} | {r['flight_fraction']:.3f} | {r['max_friction_ratio']:.3f} "
            f"| {r['impact_error']:.3f} ({r['impact_jump']:.2f}) | {r['creep_median']:.2f} "
            f"| {r['creep_p90']:.2f} | {r['steps_per_s']:.0f} |"
        )
    if results["transitions"]:
        lines += [
            "",
            "| timestep ms | step 0.5 -> 1.0 m/s: outcome, strides to settle "
            "| resampling 1 s, 0.5-1.5 m/s, 12 s, seed 1 |",
            "|---|---|---|",
        ]
        for c in results["transitions"]:
            step, resample = c["step"], c["resampling"]
            lines.append(
                f"| {c['timestep_ms']:g} | {step['outcome']}, {step['strides']} | {resample['outcome']} "
                f"({resample['landings']} landings) |"
            )
    if results["poincare"]:
        lines += ["", "| timestep ms | spectral radius, 0.58 m/s, paper=True | restricted-map slope |", "|---|---|---|"]
        for p in results["poincare"]:
            lines.append(
                f"| {p['timestep_ms']:g} | {p['spectral_radius']:.3f} | {p['rho_slope']:.3f} | {p['error'] or ''}"
            )
    return "\n".join(lines) + "\n"


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--timesteps", type=float, nargs="+", default=[t * 1000 for t in TIMESTEPS], help="ms")
    parser.add_argument("--speeds", type=float, nargs="*", default=[0.58, 1.0, 1.5])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--strides", type=int, default=20, help="running steps per run")
    parser.add_argument("--poincare", action="store_true", help="the spectral radius at 0.58 m/s (paper=True)")
    parser.add_argument("--transitions", action="store_true", help="a speed step and a resampling episode")


STUDY = harness.Study(
    module="legged_envs.train.studies.rabbit.timestep_check",
    description=__doc__.splitlines()[0],
    output="rabbit/timestep_check.md",
    arguments=arguments,
    run=measure,
    render=render,
)

__all__ = ["STUDY", "closed_loop", "physics_step", "spectral_radius"]

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
