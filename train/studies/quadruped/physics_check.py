"""The quadruped's contact options and physics timestep, measured with its experts.

``python -m legged_envs.train.studies.quadruped.physics_check`` prints one row per variant of the model's
``<option>`` / foot contact (the cone and ``impratio``, ``noslip_iterations``, the foot contact's
time constant, the timestep at the same 200 Hz control: ``frame_skip = 0.005 / timestep``),
gait, command and seed: whether the expert fell, its heading change over the run, the
heading-frame speed error over the second half, the largest |roll| and |pitch| after the first
2 s, env+expert steps per second (the slip sampling's own time taken out), and the slip of the
loaded feet: the horizontal speed of each foot's material point at its contact while it carries
more than 50 N (:func:`legged_envs.contact.loaded_contact_slip`), sampled at every control step.

The model file's figures (the table in ``assets/quadruped.xml``)::

    python -m legged_envs.train.studies.quadruped.physics_check --variants 0 1 2 3 4 --seeds 0 1
    python -m legged_envs.train.studies.quadruped.physics_check --variants 0 5 6 --gaits trot pace bound --seeds 0 1 2

``--expert KEY=VALUE`` (repeatable) builds the expert with that keyword of
:class:`~legged_envs.baselines.quadruped.QuadrupedController` (a number, or a name). The variants are applied
to the loaded
model (``model.opt`` and the feet's geoms) before the expert is built from ``design_constants``.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import mujoco
import numpy as np

from legged_envs.baselines.quadruped import QuadrupedController
from legged_envs.contact import PhysicsVariant, loaded_contact_slip
from legged_envs.quadruped import QuadrupedEnv
from legged_envs.stack import stack_line

CONTROL_DT = 0.005
FEET = tuple(f"foot_{i}" for i in range(1, 5))
GROUNDS = ("floor", "terrain")
#: a forward and a sideways command per gait (m/s), inside each gait's command range
COMMANDS = {
    "trot": ((1.0, 0.5), (1.0, 0.0), (0.0, 0.0), (1.5, -0.5)),
    "pace": ((0.5, 0.0), (1.0, 0.0)),
    "bound": ((0.8, 0.0), (1.2, 0.0)),
}


#: the model file first, then the contact and timestep alternatives
VARIANTS = (
    PhysicsVariant("model file"),
    PhysicsVariant("pyramidal, impratio 1 (MuJoCo's default; the earlier file)", cone="pyramidal", impratio=1.0),
    PhysicsVariant("impratio 10", impratio=10.0),
    PhysicsVariant("pyramidal, impratio 1, noslip 5", cone="pyramidal", impratio=1.0, noslip_iterations=5),
    PhysicsVariant("contact 0.004 s", contact_timeconst=0.004),
    PhysicsVariant("timestep 1 ms", timestep=0.001),
    PhysicsVariant("timestep 0.25 ms", timestep=0.00025),
    PhysicsVariant("timestep 2.5 ms", timestep=0.0025),
)


def make_env(variant: PhysicsVariant, gait: str, turning: bool = False) -> QuadrupedEnv:
    """The quadruped with ``gait`` and ``variant`` applied, at the same 200 Hz control."""
    timestep = variant.timestep or QuadrupedEnv(gait=gait).model.opt.timestep
    env = QuadrupedEnv(gait=gait, turning=turning, frame_skip=round(CONTROL_DT / timestep))
    variant.apply(env.model, FEET + GROUNDS)
    env.model.opt.timestep = timestep
    assert abs(env.dt - CONTROL_DT) < 1e-12
    return env


def measure(
    variant: PhysicsVariant, gait: str, command: tuple[float, float], seconds: float, seed: int, turning: bool, **expert
) -> dict:
    """One expert episode of ``seconds`` on ``variant`` (``turning``: with the rate gyro, yaw-rate
    command 0): the row's figures."""
    env = make_env(variant, gait, turning)
    ctrl = QuadrupedController(env.design_constants, **expert)
    model, data, scratch = env.model, env.data, mujoco.MjData(env.model)
    feet = {model.geom(n).id for n in FEET}
    grounds = {model.geom(n).id for n in GROUNDS}
    obs, info = env.reset(seed=seed, options={"command": [*command, 0.0] if turning else list(command)})
    ctrl.reset()
    yaw0, slips, wall, sampling = info["yaw"], [], 0.0, 0.0
    tracked, roll, pitch, yaw, fell = [], [], [], [yaw0], None
    for k in range(round(seconds / CONTROL_DT)):
        start = time.perf_counter()
        obs, _, terminated, _, info = env.step(ctrl.act(obs))
        mid = time.perf_counter()
        slips += loaded_contact_slip(model, data, scratch, feet, grounds)
        sampling += time.perf_counter() - mid
        wall += mid - start
        tracked.append(info["tracked_velocity"][:2])
        yaw.append(info["yaw"])
        if (k + 1) * CONTROL_DT > 2.0:
            roll.append(abs(info["roll"]))
            pitch.append(abs(info["pitch"]))
        if terminated:
            fell = info.get("termination_reason")
            break
    env.close()
    half = np.asarray(tracked)[len(tracked) // 2 :]
    error = half.mean(axis=0) - np.asarray(command)
    return {
        "fell": fell,
        "heading_change_deg": float(np.degrees(np.unwrap(yaw)[-1] - yaw0)),
        "speed_error": error.tolist(),
        "max_roll_deg": math.degrees(max(roll, default=math.nan)),
        "max_pitch_deg": math.degrees(max(pitch, default=math.nan)),
        "steps_per_s": len(yaw[1:]) / wall,
        "slip_median_mm_s": float(np.median(slips) * 1000) if slips else math.nan,
        "slip_p90_mm_s": float(np.percentile(slips, 90) * 1000) if slips else math.nan,
        "loaded_samples": len(slips),
    }


def row(
    variant: PhysicsVariant,
    gait: str,
    command: tuple[float, float],
    seconds: float,
    seed: int,
    turning: bool,
    **expert: Any,
) -> str:
    r = measure(variant, gait, command, seconds, seed, turning, **expert)
    return (
        f"| {variant.name} | {gait} | ({command[0]:g}, {command[1]:g}) | {seed} | {r['fell'] or 'no'} | "
        f"{r['heading_change_deg']:+.2f} | ({r['speed_error'][0]:+.3f}, {r['speed_error'][1]:+.3f}) | "
        f"{r['max_roll_deg']:.1f} | {r['max_pitch_deg']:.1f} | {r['steps_per_s']:.0f} | "
        f"{r['slip_median_mm_s']:.1f} | {r['slip_p90_mm_s']:.1f} | {r['loaded_samples']} |"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m legged_envs.train.studies.quadruped.physics_check", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--gaits", nargs="+", choices=sorted(COMMANDS), default=["trot"])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--commands", nargs="+", metavar="F,S", help="forward,sideways commands (default: per gait)")
    parser.add_argument("--turning", action="store_true", help="turning=True: the rate gyro, yaw-rate command 0")
    parser.add_argument("--variants", type=int, nargs="+", help="indices into VARIANTS (default: all)")
    parser.add_argument("--expert", nargs="+", default=[], metavar="KEY=VALUE", help="controller keywords")
    args = parser.parse_args(argv)
    if not args.seconds > 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")
    variants = [VARIANTS[i] for i in args.variants] if args.variants else VARIANTS
    try:
        commands = [tuple(float(v) for v in c.split(",", 1)) for c in args.commands or []]
    except ValueError:
        parser.error(f"--commands takes forward,sideways pairs in m/s (e.g. 1.0,0.5), got {args.commands}")
    expert = {}
    for item in args.expert:
        key, sep, value = item.partition("=")
        if not sep or not key:
            parser.error(f"--expert takes KEY=VALUE controller keywords (e.g. k_p_yaw=400), got {item!r}")
        try:
            expert[key] = float(value)
        except ValueError:
            expert[key] = value
    m = QuadrupedEnv().model
    print(stack_line())
    print(
        f"quadruped experts, {args.seconds:g} s, seeds {args.seeds}, expert {expert or 'as shipped'}; model file: "
        f"timestep {m.opt.timestep * 1000:g} ms, {mujoco.mjtCone(m.opt.cone).name}, impratio {m.opt.impratio:g}, "
        f"noslip {m.opt.noslip_iterations}"
    )
    print(
        "| variant | gait | command m/s | seed | fell | heading change deg | speed error (x, y) m/s "
        "| max roll deg | max pitch deg | steps/s | slip median mm/s | slip p90 mm/s | loaded samples |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for variant in variants:
        for gait in args.gaits:
            for command in commands or COMMANDS[gait]:
                for seed in args.seeds:
                    print(row(variant, gait, command, args.seconds, seed, args.turning, **expert), flush=True)


if __name__ == "__main__":
    main()
