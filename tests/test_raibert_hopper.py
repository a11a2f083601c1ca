"""RaibertHopper-v0 model and its three-part expert, on short closed-loop runs.

Tolerances come from measured runs (seeds 0-2, 15 s, mujoco 4.2.0, the model file's 0.003 s foot
contact): steady speed error over 8-15 s -0.007..0.000 m/s at 0.3 m/s and -0.013..+0.009 m/s at
1.0 m/s, within 0.03 and 0.07 (60 s runs settle under 0.01 m/s; the evaluation command reports
those); |pitch| 1.60-1.65 deg at 0.3 m/s and 4.50-4.90 deg at 1.0 m/s (seed 1: 4.90), below 5.0.
The paper's configuration (the paper's machine, eqs. (1)-(2) alone): 60 s figures and the
neutral-point measurement from ``python -m legged_envs.train.studies.paper_check``.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import legged_envs  # noqa: F401
from legged_envs import baselines
from legged_envs.baselines.raibert_hopper import COMPRESSION, FLIGHT, PAPER, THRUST, RaibertHopperController
from legged_envs.raibert_hopper import PAPER_ENV_KWARGS, RaibertHopperEnv
from legged_envs.rollout import run_episode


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


def longest_contact(trace) -> float:
    """Longest stretch (s) with the foot switch closed: no flight phase."""
    longest = current = 0
    for closed in trace.observation("foot_contact") > 0.5:
        current = current + 1 if closed else 0
        longest = max(longest, current)
    return longest * trace.dt


def test_standing_still_ends_the_episode_as_stopped_running():
    # no thrust: the hopper stands on its foot; stopped_running_time (1.0 s) later the episode ends
    env = gym.make("RaibertHopper-v0").unwrapped
    trace = run_episode(env, lambda obs: np.zeros(2), seed=0, max_steps=500)
    assert trace.termination_reason == "stopped_running"
    assert trace.duration == pytest.approx(1.01)
    assert longest_contact(trace) == pytest.approx(trace.duration)
    # switched off, standing goes on until the unpowered body tips over
    env = gym.make("RaibertHopper-v0", stopped_running_time=None).unwrapped
    trace = run_episode(env, lambda obs: np.zeros(2), seed=0, max_steps=500)
    assert trace.termination_reason != "stopped_running" and trace.duration > 1.5
    with pytest.raises(ValueError, match="stopped_running_time"):
        gym.make("RaibertHopper-v0", stopped_running_time=0.0)


def test_hopping_in_place_is_running():
    # the expert's longest contact, hopping in place: 0.42 s (the push-off from standing; measured,
    # seeds 0-2 and 0-1 m/s over 20 s: 0.41-0.44 s), well under stopped_running_time
    env = gym.make("RaibertHopper-v0").unwrapped
    trace = run_episode(env, baselines.make_expert(env), seed=2, options={"command": 0.0}, max_steps=800)
    assert not trace.terminated, trace.termination_reason
    assert longest_contact(trace) < 0.5


def test_expert_survives_command_resampling():
    # a new command every 2 s (seed 4: 0.94, 0.54, 0.90, 0.48, 0.43 m/s): no fall; 2 s is shorter
    # than the run-up (about 5 s), so the speed lags (measured 0.30-0.99 m/s, within 0.44 of the command
    # over the second second of each interval; mean after 2 s 0.66 m/s, largest |speed| 1.21 m/s)
    env = gym.make("RaibertHopper-v0", command_resample_interval=2.0).unwrapped
    trace = run_episode(env, baselines.make_expert(env), seed=4, max_steps=999)
    assert not trace.terminated, trace.termination_reason
    commands = trace["command"][:, 0]
    assert len(np.unique(commands)) == 5
    speed = trace["tracked_velocity"][:, 0]
    assert 0.0 < speed[trace.time > 2.0].mean() < 1.0 and np.abs(speed).max() < 1.5


def test_paper_machine_has_its_body_centre_of_mass_at_the_hip():
    packaged, machine = RaibertHopperEnv(), RaibertHopperEnv(**PAPER_ENV_KWARGS)
    body = machine.model.body("body").id
    assert machine.model.body_ipos[body, 2] == 0.0  # [Raibert86] Sec. II
    assert packaged.model.body_ipos[body, 2] == pytest.approx(0.4)
    # mass and inertia unchanged; the drawn body moves with its centre of mass
    assert machine.design_constants["total_mass"] == packaged.design_constants["total_mass"]
    np.testing.assert_array_equal(machine.model.body_inertia, packaged.model.body_inertia)
    capsule = machine.model.geom("body_geom").id
    assert packaged.model.geom_pos[capsule, 2] - machine.model.geom_pos[capsule, 2] == pytest.approx(0.4)
    with pytest.raises(ValueError, match="body_com_height"):
        RaibertHopperEnv(body_com_height=float("nan"))


def test_paper_switch_turns_the_refinements_off():
    constants = RaibertHopperEnv().design_constants
    paper = RaibertHopperController(constants, paper=True)
    assert paper.paper and not RaibertHopperController(constants).paper
    for name, value in PAPER.items():
        assert getattr(paper, name) == value
    assert paper.leg_angle_pitch_share == paper.speed_integral_gain == 0.0 and paper.neutral_point_scale == 1.0
    env = gym.make("RaibertHopper-v0")
    assert baselines.make_expert(env, paper=True).placement_gain == PAPER["placement_gain"]


@pytest.mark.parametrize(("command", "low", "high"), [(0.8, 0.33, 0.45), (1.6, 0.8, 1.0)])
def test_paper_controller_hops_on_the_paper_machine(command, low, high):
    # eqs. (1)-(2) alone on the paper's machine; measured (15 s, seeds 0-2): mean speed over
    # 8-15 s 0.41-0.42 m/s at 0.8 m/s and 0.90-0.96 m/s at 1.6 m/s (the steady error of eq. (2)
    # alone; 60 s, seeds 0-1, after 30 s: 0.42 and 0.89), |pitch| under 9.1 deg
    env = RaibertHopperEnv(command_range=(0.0, 2.0), **PAPER_ENV_KWARGS)
    trace = run_episode(
        env, baselines.make_expert(env, paper=True), seed=1, options={"command": command}, max_steps=1500
    )
    assert not trace.terminated, trace.termination_reason
    speed = trace["tracked_velocity"][trace.time > 8.0, 0].mean()
    assert low < speed < high
    assert np.degrees(np.abs(trace["pitch"])).max() < 10.0


def test_paper_controller_is_slow_because_its_neutral_point_is_too_far_forward():
    # legged_envs.train.studies.neutral_point.hopper_neutral_point, 20 s at 0.8 m/s; measured (seeds 0-2, 0.003 s foot
    # contact): T_s of eq. (2) within 4.5 ms of the stance, speed estimate 1.4-1.8 % above the true
    # speed, foot 2.9-3.3 mm further from the hip than from the centre of mass, the hip servo 6.5-8.4 mm
    # beyond eq. (2)'s target, neutral point needed alpha = 0.75-0.78 of dx T_s / 2 (r^2 0.86-0.91),
    # eq. (2)'s steady flight speed 0.54-0.57 of the command against 0.55-0.60 measured (mean tracked
    # velocity 0.49-0.54), largest stable k_x 0.135-0.145 (60 s, seed 0: alpha 0.757). The stance is
    # timed as the controller times it: a foot switch opening within min_stance_time of touchdown is
    # the landing chatter of the stiff contact, not a lift-off
    from legged_envs.train.studies.neutral_point import hopper_neutral_point

    m = hopper_neutral_point(20.0, seed=0)
    assert not m["failed"] and m["strides"] >= 10
    assert m["Ts_controller"] == pytest.approx(m["Ts_true"], abs=0.01)
    assert m["speed_estimate"] == pytest.approx(m["speed_true"], rel=0.03)
    assert abs(m["xf_hip"] - m["xf_com"]) < 0.005
    assert 0.65 < m["alpha"] < 0.8 and m["r2"] > 0.7
    assert 0.004 < m["placement_error"] < 0.01
    assert m["speed_ratio_predicted"] == pytest.approx(m["speed_ratio_flight"], abs=0.04)
    assert 0.45 < m["speed_ratio_predicted"] < 0.62 and 0.4 < m["speed_ratio"] < 0.55
    # even at the largest stable placement gain eq. (2) would not reach the command
    gap = (1.0 - m["alpha"]) * m["Ts_controller"] / 2.0
    limit = m["placement_gain_limit"]
    assert 0.1 < limit < 0.2 and limit / (limit + gap) < 0.8
