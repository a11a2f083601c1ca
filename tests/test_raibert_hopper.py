"""RaibertHopper-v0 model and its three-part expert, on short closed-loop runs.

Tolerances come from measured runs (seeds 0-2, 15 s): steady speed error over 8-15 s within
0.03 m/s at 0.3 m/s and 0.07 m/s at 1.0 m/s (60 s runs settle under 0.01 m/s; the
evaluation command reports those); |pitch| below 4.5 deg.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import baselines
import legged_envs  # noqa: F401
from baselines.raibert_hopper import COMPRESSION, FLIGHT, THRUST


def run_expert(command, seconds, seed=0, **env_kwargs):
    env = gym.make("RaibertHopper-v0", max_episode_steps=int(seconds * 100), **env_kwargs)
    expert = baselines.make_expert(env)
    obs, _ = env.reset(seed=seed, options={"command": command})
    expert.reset()
    trace = {"x_velocity": [], "pitch": [], "z": [], "phase": [], "contact": []}
    for _ in range(int(seconds * 100)):
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        trace["x_velocity"].append(info["x_velocity"])
        trace["pitch"].append(info["pitch"])
        trace["z"].append(info["z_position"])
        trace["phase"].append(expert.phase)
        trace["contact"].append(obs[env.unwrapped.observation_names.index("foot_contact")])
        assert not terminated, f"fell: {info.get('termination_reason')}"
        if truncated:
            break
    return {k: np.array(v) for k, v in trace.items()}


def test_model_matches_the_reference_parameter_set():
    env = gym.make("RaibertHopper-v0").unwrapped
    m = env.model
    assert m.body("body").mass[0] == pytest.approx(10.0)
    assert m.body("body").inertia[1] == pytest.approx(10.0)
    assert m.body("body").ipos[2] == pytest.approx(0.4)  # body COM 0.4 m above the hip
    assert m.body("leg").mass[0] == pytest.approx(1.0)
    assert m.body("leg").inertia[1] == pytest.approx(1.0)
    foot_z = m.geom("foot").pos[2]
    assert -foot_z == pytest.approx(1.0)  # 1.0 m rest length
    assert m.body("leg").ipos[2] - foot_z == pytest.approx(0.5)  # leg COM 0.5 m above the foot
    assert m.jnt_stiffness[m.joint("leg_spring").id] == pytest.approx(1000.0)
    assert env.design_constants["dt"] == pytest.approx(0.01)
    # planar: the root moves only in x, z and pitch
    root = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(3)]
    assert root == ["root_x", "root_z", "root_pitch"]


def test_hops_from_rest_and_sequences_its_phases():
    trace = run_expert(0.0, 8.0)
    phases = [p for i, p in enumerate(trace["phase"]) if i == 0 or p != trace["phase"][i - 1]]
    # after the first push-off the cycle is flight -> compression -> thrust -> flight ...
    cycle = phases[phases.index(FLIGHT) :]
    assert len(cycle) >= 3 * 8  # at least 8 hops in 8 s
    for a, b in zip(cycle, cycle[1:], strict=False):
        assert (a, b) in {(FLIGHT, COMPRESSION), (COMPRESSION, THRUST), (THRUST, FLIGHT)}
    # real flight phases: the hip rises well above its standing height
    assert trace["z"].max() > 1.1
    assert (trace["contact"] == 0).mean() > 0.25


@pytest.mark.parametrize(("command", "tolerance"), [(0.3, 0.03), (1.0, 0.07)])
def test_tracks_commanded_speed(command, tolerance):
    trace = run_expert(command, 15.0, seed=1)
    steady = trace["x_velocity"][800:]
    assert abs(steady.mean() - command) < tolerance
    assert np.abs(np.degrees(trace["pitch"])).max() < 5.0


def test_hop_in_place_stays_in_place():
    trace = run_expert(0.0, 10.0, seed=2)
    assert abs(trace["x_velocity"][300:].mean()) < 0.01
    assert np.abs(np.degrees(trace["pitch"])).max() < 1.0


def test_expert_memory_resets_between_episodes():
    env = gym.make("RaibertHopper-v0")
    expert = baselines.make_expert(env)
    obs, _ = env.reset(seed=0, options={"command": 0.5})
    first = [expert.act(obs)]
    for _ in range(150):
        obs, *_ = env.step(expert.act(obs))
    assert expert.phase != THRUST or expert.stance_time != expert._stance_time_guess
    obs, _ = env.reset(seed=0, options={"command": 0.5})
    expert.reset()
    np.testing.assert_array_equal(expert.act(obs), first[0])


def test_expert_reads_design_constants_not_live_state():
    # a slower control rate changes what the expert is built with
    env = gym.make("RaibertHopper-v0", frame_skip=10)
    assert baselines.make_expert(env).dt == pytest.approx(0.005)


def test_make_expert_rejects_foreign_environments():
    with pytest.raises(ValueError, match="no expert"):
        baselines.make_expert(gym.make("CartPole-v1"))
