"""RaibertHopper-v0's contact options and physics timestep, measured with its expert.

``python -m legged_envs.train.studies.hopper_physics_check`` prints one row per variant of the model's
``<option>`` (contact cone / impratio, timestep at the same 100 Hz control: ``frame_skip =
0.01 / timestep``) and command: the expert's speed error (mean true hip speed over 5-10 s
minus the command), stride length (hip travel from touchdown to touchdown), hop height (apex
hip height above the standing height, 1.0 m - static compression), largest |pitch|, whether
it fell, env+expert steps per second, and the foot creep: the horizontal speed of the
foot's material point at the contact while loaded (normal force > 50 N), sampled at every
control step by :func:`legged_envs.contact.loaded_contact_slip`.

The model file's figures::

    python -m legged_envs.train.studies.hopper_physics_check                      # seed 0, 10 s, 0.5 / 1.0
    m/s, all variants
    python -m legged_envs.train.studies.hopper_physics_check --variants 0 5 6 --seeds 0 1 2 --commands 0.3 0.5
    1.0 --seconds 15
    # the contact (the foot's time constant; the table in the model file):
    python -m legged_envs.train.studies.hopper_physics_check --variants 7 0 2 4 8 9 --seeds 0 1 2 --commands
    0.5 1.0 --seconds 15

The variants are applied to the loaded model (``model.opt``) before the expert is built from
``design_constants``, so the figures are those of the model file with the option changed.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import legged_envs  # noqa: F401
from legged_envs import baselines
from legged_envs.contact import PhysicsVariant, loaded_contact_slip
from legged_envs.stack import stack_line

CONTROL_DT = 0.01


#: the model file first, then the contact and timestep alternatives
VARIANTS = (
    PhysicsVariant("model file"),
    PhysicsVariant("elliptic, impratio 100", cone="elliptic", impratio=100.0),
    PhysicsVariant("contact timeconst 0.004 s", contact_timeconst=0.004),
    PhysicsVariant(
        "contact timeconst 0.004 s, elliptic, impratio 100", cone="elliptic", impratio=100.0, contact_timeconst=0.004
    ),
    PhysicsVariant("contact timeconst 0.002 s", contact_timeconst=0.002),
    PhysicsVariant("timestep 1 ms", timestep=0.001),
    PhysicsVariant("timestep 0.25 ms", timestep=0.00025),
    PhysicsVariant("shipped before: foot 0.004 s mixed with the floor's 0.02 s", contact_timeconst=0.012),
    PhysicsVariant("contact timeconst 0.0015 s", contact_timeconst=0.0015),
    PhysicsVariant("contact timeconst 0.001 s", contact_timeconst=0.001),
)


def make_env(variant: PhysicsVariant, seconds: float):
    """RaibertHopper-v0 with ``variant`` applied, at the same 100 Hz control."""
    steps = round(seconds / CONTROL_DT)
    timestep = variant.timestep or gym.make("RaibertHopper-v0").unwrapped.model.opt.timestep
    env = gym.make("RaibertHopper-v0", frame_skip=round(CONTROL_DT / timestep), max_episode_steps=steps)
    # the foot's priority="1" makes its solref the contact's; the grounds are set alike
    variant.apply(env.unwrapped.model, ("foot", "floor", "terrain"))
    env.unwrapped.model.opt.timestep = timestep
    assert abs(env.unwrapped.dt - CONTROL_DT) < 1e-12
    return env


def measure(variant: PhysicsVariant, command: float, seconds: float = 10.0, seed: int = 0, creep: bool = True) -> dict:
    env = make_env(variant, seconds)
    base = env.unwrapped
    model, data = base.model, base.data
    expert = baselines.make_expert(env)
    obs, _ = env.reset(seed=seed, options={"command": command})
    expert.reset()
    contact_index = base.observation_names.index("foot_contact")
    standing = base.design_constants["rest_leg_length"] - (
        base.design_constants["total_mass"]
        * base.design_constants["gravity"]
        / base.design_constants["spring_stiffness"]
    )
    foot_id = model.geom("foot").id
    floor_ids = {model.geom("floor").id, model.geom("terrain").id}
    scratch = mujoco.MjData(model)
    t, x, vx, z, pitch, contact, creep_speeds = [], [], [], [], [], [], []
    fell, wall = None, 0.0
    steps = round(seconds / CONTROL_DT)
    for k in range(steps):
        start = time.perf_counter()
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        wall += time.perf_counter() - start
        t.append((k + 1) * CONTROL_DT)
        x.append(info["x_position"])
        vx.append(info["x_velocity"])
        z.append(info["z_position"])
        pitch.append(info["pitch"])
        contact.append(obs[contact_index] > 0.5)
        if creep:
            creep_speeds += loaded_contact_slip(model, data, scratch, {foot_id}, floor_ids)
        if terminated:
            fell = info.get("termination_reason")
            break
        if truncated:
            break
    t, x, vx, z, contact = map(np.asarray, (t, x, vx, z, contact))
    steady = t > 5.0
    touchdowns = np.flatnonzero(contact[1:] & ~contact[:-1]) + 1
    touchdowns = touchdowns[t[touchdowns] > 5.0]
    strides = np.diff(x[touchdowns])
    # apex of each flight after 5 s
    apexes = []
    flights = np.flatnonzero(~contact[1:] & contact[:-1]) + 1
    for lift in flights[t[flights] > 5.0]:
        later = touchdowns[touchdowns > lift]
        if len(later):
            apexes.append(z[lift : later[0]].max())
    env.close()
    return {
        "variant": variant.name,
        "command": command,
        "speed_error": float(vx[steady].mean() - command) if steady.any() else float("nan"),
        "stride": float(np.median(strides)) if len(strides) else float("nan"),
        "hop_height": float(np.median(apexes) - standing) if apexes else float("nan"),
        "max_pitch_deg": float(np.degrees(np.abs(pitch).max())),
        "fell": fell,
        "steps_per_s": len(t) / wall,
        "creep_median_mm_s": float(np.median(creep_speeds) * 1000) if creep_speeds else float("nan"),
        "creep_p90_mm_s": float(np.percentile(creep_speeds, 90) * 1000) if creep_speeds else float("nan"),
        "loaded_samples": len(creep_speeds),
    }


def timing(variant: PhysicsVariant, command: float, seconds: float, seed: int) -> float:
    """env+expert steps/s without the creep sampling."""
    return measure(variant, command, seconds, seed, creep=False)["steps_per_s"]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commands", type=float, nargs="+", default=[0.5, 1.0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--variants", type=int, nargs="+", help="indices into VARIANTS (default: all)")
    args = parser.parse_args(argv)
    print(stack_line())
    variants = [VARIANTS[i] for i in args.variants] if args.variants else VARIANTS
    m = gym.make("RaibertHopper-v0").unwrapped.model
    print(
        f"RaibertHopper-v0, expert, seeds {args.seeds}, {args.seconds:g} s, mujoco {mujoco.__version__}; "
        f"model file: timestep {m.opt.timestep * 1000:g} ms, {mujoco.mjtCone(m.opt.cone).name}, "
        f"impratio {m.opt.impratio:g}"
    )
    print(
        "| variant | seed | cmd m/s | speed err m/s (after 5 s) | stride m | hop height m | max pitch deg | fell "
        "| steps/s | creep median mm/s | creep p90 mm/s | loaded samples |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for variant in variants:
        for seed in args.seeds:
            for command in args.commands:
                row(variant, command, args.seconds, seed)


def row(variant: PhysicsVariant, command: float, seconds: float, seed: int) -> None:
    r = measure(variant, command, seconds, seed)
    r["steps_per_s"] = timing(variant, command, seconds, seed)
    print(
        f"| {r['variant']} | {seed} | {command:.2f} | {r['speed_error']:+.4f} | {r['stride']:.4f} | "
        f"{r['hop_height']:.4f} | {r['max_pitch_deg']:.2f} | {r['fell'] or 'no'} | "
        f"{r['steps_per_s']:.0f} | {r['creep_median_mm_s']:.2f} | {r['creep_p90_mm_s']:.2f} | "
        f"{r['loaded_samples']} |",
        flush=True,
    )


if __name__ == "__main__":
    main()
