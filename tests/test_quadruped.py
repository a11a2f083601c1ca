"""QuadTrot-v0: the model against Table II of [Raibert86], the 10-state machine of Table I, and the
expert trotting closed loop: heading hold, turning, sideways steps, the paper's controller.

Tolerances of the closed-loop tests come from measured runs (numbers in the comments), with
margin; the whole file is a few closed-loop runs of 8-10 s of simulated time. The 60 s figures
over the whole command grid come from ``python -m legged_envs.train.studies.quadruped.heading`` and
``python -m legged_envs.train.studies.paper_check``.
"""

from __future__ import annotations

import copy
import itertools
import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import legged_envs  # noqa: F401  (registers the environments)
from legged_envs import baselines
from legged_envs.base import ObservationIndex, asset_path
from legged_envs.baselines.quadruped import PAPER_OFF, QuadrupedController
from legged_envs.contact import loaded_contact_slip
from legged_envs.quadruped import OBSERVATION_NAMES, OBSERVATION_NAMES_NO_ESTIMATE, TURNING_NAMES, QuadrupedEnv
from legged_envs.rollout import run_episode
from legged_envs.train.studies.quadruped.evaluate import evaluate_expert
from legged_envs.train.studies.quadruped.heading import heading_change_deg, overshoot, step_response

OBS = ObservationIndex(OBSERVATION_NAMES)


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(asset_path("quadruped.xml"))


# ------------------------------------------------------------------- Table II
def test_body_mass_and_inertia_match_table_ii(model):
    body = model.body("body").id
    assert model.body_mass[body] == pytest.approx(25.2)
    # x (roll) 0.257, y (pitch) 1.60; z (yaw) from the English column, 6340 lb in^2 = 1.855
    np.testing.assert_allclose(model.body_inertia[body], [0.257, 1.60, 1.855], atol=1e-9)
    np.testing.assert_allclose(model.body_ipos[body], 0.0, atol=1e-12)


def test_leg_masses_and_inertia_about_the_hip_match_table_ii(model):
    for i in range(1, 5):
        parts = [model.body(f"{name}_{i}").id for name in ("housing", "rod", "lower")]
        assert sum(model.body_mass[p] for p in parts) == pytest.approx(1.40)
        assert model.body_mass[parts[2]] == pytest.approx(0.286)  # unsprung, below the air spring
    # 0.14 kg m^2 about the hip at the reference configuration (hydraulic mid-stroke, spring
    # extended), measured with MuJoCo's own composite inertia
    data = mujoco.MjData(model)
    data.qpos[model.jnt_qposadr[model.joint("hydraulic_1").id]] = 0.229 / 2
    mujoco.mj_forward(model, data)
    hip = data.xpos[model.body("housing_1").id]
    inertia = 0.0
    for name in ("housing_1", "rod_1", "lower_1"):
        b = model.body(name).id
        d = data.xipos[b] - hip
        inertia += model.body_mass[b] * (d[0] ** 2 + d[2] ** 2) + model.body_inertia[b][1]
    assert inertia == pytest.approx(0.14, abs=1e-3)
    assert model.body_subtreemass[model.body("body").id] == pytest.approx(25.2 + 4 * 1.40)


def test_hip_geometry_and_leg_sweep_match_table_ii(model):
    hips = np.array([model.body(f"housing_{i}").pos for i in range(1, 5)])
    # legs 1 left front, 2 left rear, 3 right rear, 4 right front (Table I footnote)
    np.testing.assert_allclose(
        hips, [[0.388, 0.1195, 0], [-0.388, 0.1195, 0], [-0.388, -0.1195, 0], [0.388, -0.1195, 0]]
    )
    assert np.ptp(hips[:, 0]) == pytest.approx(0.776) and np.ptp(hips[:, 1]) == pytest.approx(0.239)
    for i in range(1, 5):
        np.testing.assert_allclose(model.jnt_range[model.joint(f"hip_x_{i}").id], [-0.565, 0.565])
        np.testing.assert_allclose(model.jnt_range[model.joint(f"hip_y_{i}").id], [-0.384, 0.384])
        np.testing.assert_allclose(model.jnt_range[model.joint(f"hydraulic_{i}").id], [0.0, 0.229])
        np.testing.assert_allclose(model.jnt_range[model.joint(f"spring_{i}").id], [0.0, 0.102])


def test_maximum_hip_height_is_0668(model):
    data = mujoco.MjData(model)
    for i in range(1, 5):
        data.qpos[model.jnt_qposadr[model.joint(f"hydraulic_{i}").id]] = 0.229
    mujoco.mj_forward(model, data)
    foot = data.geom_xpos[model.geom("foot_1").id]
    hip = data.xpos[model.body("housing_1").id]
    assert hip[2] - (foot[2] - model.geom("foot_1").size[0]) == pytest.approx(0.668, abs=1e-9)


def test_actuator_limits_match_table_ii(model):
    for i in range(1, 5):
        # x = fore-aft sweep (111 N m), y = sideways sweep (77.6 N m); see the XML comment
        np.testing.assert_allclose(model.actuator(f"hip_x_{i}").ctrlrange, [-111, 111])
        np.testing.assert_allclose(model.actuator(f"hip_y_{i}").ctrlrange, [-77.6, 77.6])
        np.testing.assert_allclose(model.actuator(f"hydraulic_{i}").forcerange, [-765, 765])
        assert model.actuator(f"hydraulic_{i}").forcelimited
    # the fore-aft hip actuator drives the hinge about the lateral (pitch) axis
    np.testing.assert_allclose(np.abs(model.jnt_axis[model.joint("hip_x_1").id]), [0, 1, 0])
    np.testing.assert_allclose(np.abs(model.jnt_axis[model.joint("hip_y_1").id]), [1, 0, 0])


def _spring_force(model, compression):
    j = model.joint("spring_1").id
    a, (b, c) = model.jnt_stiffness[j], model.jnt_stiffnesspoly[j][:2]
    x = compression - model.qpos_spring[model.jnt_qposadr[j]]
    return a * x + b * x**2 + c * x**3


def test_air_spring_is_2100_n_per_m_at_full_extension_and_stiffens(model):
    eps = 1e-6
    k0 = (_spring_force(model, eps) - _spring_force(model, 0.0)) / eps
    assert k0 == pytest.approx(2100, rel=1e-3)
    k_end = (_spring_force(model, 0.102) - _spring_force(model, 0.102 - eps)) / eps
    assert k_end > 10 * k0  # gas-law stiffening
    # the cubic follows the adiabatic gas law within 6 % over the stroke (see the XML)
    q = np.linspace(0, 0.102, 50)
    p0, patm, area, gas = 20 * 6894.76 + 101325.0, 101325.0, 9.4056e-4, 0.15
    gas_law = p0 * area * (gas / (gas - q)) ** 1.4 - patm * area
    np.testing.assert_allclose(_spring_force(model, q), gas_law, rtol=0.06)
    # and MuJoCo applies it: the passive force at 5 cm compression
    data = mujoco.MjData(model)
    data.qpos[model.jnt_qposadr[model.joint("spring_1").id]] = 0.05
    mujoco.mj_forward(model, data)
    assert -data.qfrc_spring[model.jnt_dofadr[model.joint("spring_1").id]] == pytest.approx(_spring_force(model, 0.05))


# --------------------------------------------------------------- environment
def test_observation_layout_and_standing_values():
    env = QuadrupedEnv(reset_noise_scale=0.0)
    obs, info = env.reset(seed=0, options={"command": [0.7, -0.2]})
    assert obs.shape == (len(OBSERVATION_NAMES),) == (45,)
    assert "yaw" not in OBSERVATION_NAMES and not any("position" in n for n in OBSERVATION_NAMES)
    r = obs[OBS.span("leg_length_1", "leg_length_4")]
    w = obs[OBS.span("hydraulic_length_1", "hydraulic_length_4")]
    rs = obs[OBS.span("spring_length_1", "spring_length_4")]
    np.testing.assert_allclose(r, w + rs)  # r = w_l + r_s (eq. (9))
    np.testing.assert_allclose(rs, 0.102)  # standing load is below the air-spring preload
    np.testing.assert_array_equal(obs[OBS.span("foot_contact_1", "foot_contact_4")], 1.0)
    np.testing.assert_allclose(obs[[OBS["command_forward_speed"], OBS["command_lateral_speed"]]], [0.7, -0.2])
    assert obs[OBS["altitude_estimate"]] == pytest.approx(info["z_position"], abs=2e-3)
    env2 = QuadrupedEnv(include_velocity_estimate=False)
    assert env2.reset(seed=0)[0].shape == (len(OBSERVATION_NAMES_NO_ESTIMATE),)


def test_registered_env_and_expert():
    env = gym.make("QuadTrot-v0")
    assert env.spec.max_episode_steps * env.unwrapped.dt == pytest.approx(10.0)
    assert isinstance(baselines.make_expert(env), QuadrupedController)
    cmds = np.array([env.reset(seed=s)[1]["command"] for s in range(20)])
    assert (cmds[:, 0] >= 0).all() and (cmds[:, 0] <= 1.5).all()
    assert (np.abs(cmds[:, 1]) <= 0.5).all() and cmds[:, 1].min() < 0 < cmds[:, 1].max()


# --------------------------------------------------------------- closed loop
@pytest.fixture(scope="module")
def forward_run():
    # measured (seed 0, 10 s): speed error over 5-10 s +0.002 m/s (y -0.001); pitch RMS 1.54 deg
    # (max 2.68), roll RMS 0.16 deg (max 0.30); touchdown spread within a pair 3.9 ms (about one
    # 5 ms control step), lift-off spread 0.0 ms; axial-force difference 10.7 N against 234 N (5 %);
    # forward-velocity estimate minus truth, mean over 3-10 s: +0.026 m/s
    return evaluate_expert((1.0, 0.0), seconds=10.0, seed=0, settle=5.0, record=True)


def test_expert_trots_forward_without_falling_and_tracks_speed(forward_run):
    r = forward_run
    assert r["survived"], r["termination_reason"]
    assert abs(r["speed_error"][0]) < 0.08
    assert abs(r["speed_error"][1]) < 0.05
    assert r["pitch_rms_deg"] < 2.5 and r["roll_rms_deg"] < 1.5
    assert np.abs(np.degrees(r["trace"]["pitch"])).max() < 5.0


def test_diagonal_pairs_touch_down_and_lift_off_together(forward_run):
    r = forward_run
    assert r["touchdown_spread_ms"] < 15.0
    assert r["liftoff_spread_ms"] < 15.0
    assert r["axial_force_difference"] < 0.1 * r["axial_force_mean"]


def test_pairs_alternate(forward_run):
    tr = forward_run["trace"]
    contact = tr["obs"][:, OBS.span("foot_contact_1", "foot_contact_4")] > 0.5
    late = tr["time"] > 2.0
    a = contact[late][:, [0, 2]].any(axis=1)
    b = contact[late][:, [1, 3]].any(axis=1)
    # a trot: the two pairs (almost) never share the ground, each is used about half the time
    assert (a & b).mean() < 0.05
    assert 0.25 < a.mean() < 0.6 and 0.25 < b.mean() < 0.6
    # flight phases exist (a running gait)
    assert (~a & ~b).mean() > 0.05


def test_fsm_visits_states_in_order_and_both_pairs_alternate():
    env = QuadrupedEnv()
    obs, _ = env.reset(seed=1, options={"command": [0.8, 0.0]})
    ctrl = QuadrupedController(env.design_constants)
    seen = []
    support_contacts = []
    for _ in range(int(5.0 / env.dt)):
        obs, *_ = env.step(ctrl.act(obs))
        if not seen or seen[-1] != ctrl.state:
            seen.append(ctrl.state)
        if ctrl.state in (2, 3):  # compression / thrust of pair A: A on the ground, B in the air
            support_contacts.append(obs[OBS.span("foot_contact_1", "foot_contact_4")].copy())
    steady = seen[3:]  # after the start-up
    assert len(steady) > 50
    for s0, s1 in itertools.pairwise(steady):
        assert s1 == s0 % 10 + 1, f"{s0} -> {s1} out of order in {steady}"
    c = np.array(support_contacts)
    assert c[:, [0, 2]].mean() > 0.9 and c[:, [1, 3]].mean() < 0.05


def test_expert_tracks_lateral_command():
    # measured (seed 2, 10 s, command (0.5, 0.4)): survived; speed error over 5-10 s
    # (-0.002, +0.005) m/s (+0.054 with the heading estimate used before, which let the body turn
    # away from the command); pitch RMS 0.63 deg, roll RMS 1.34 deg
    r = evaluate_expert((0.5, 0.4), seconds=10.0, seed=2, settle=5.0)
    assert r["survived"], r["termination_reason"]
    assert abs(r["speed_error"][0]) < 0.1 and abs(r["speed_error"][1]) < 0.12
    assert r["pitch_rms_deg"] < 2.5 and r["roll_rms_deg"] < 3.0


def test_expert_works_without_the_env_estimate():
    # the controller then runs the same stance-kinematics estimate on its own; measured
    # (seed 3, 8 s): speed error over 4-8 s +0.011 m/s
    r = evaluate_expert((0.6, 0.0), seconds=8.0, seed=3, settle=4.0, env_kwargs={"include_velocity_estimate": False})
    assert r["survived"], r["termination_reason"]
    assert abs(r["speed_error"][0]) < 0.15


def test_velocity_estimate_follows_the_true_velocity(forward_run):
    tr = forward_run["trace"]
    # obs[k] is the observation after step k (the trace rule of legged_envs.rollout)
    est = tr["obs"][:-1, OBS["forward_velocity_estimate"]]
    true = tr["forward_velocity"][:-1]
    late = tr["time"][:-1] > 3.0
    # mean bias small (rolling-foot kinematics are exact to first order), tracking within 0.1
    assert abs(est[late].mean() - true[late].mean()) < 0.05


def test_controller_state_survives_deepcopy_mid_trot():
    env = QuadrupedEnv()
    obs, _ = env.reset(seed=4, options={"command": [1.0, 0.0]})
    ctrl = QuadrupedController(env.design_constants)
    for _ in range(300):
        obs, *_ = env.step(ctrl.act(obs))
    env2, ctrl2 = pickle.loads(pickle.dumps(env)), copy.deepcopy(ctrl)
    obs2 = obs.copy()
    for _ in range(100):
        obs, *_ = env.step(ctrl.act(obs))
        obs2, *_ = env2.step(ctrl2.act(obs2))
    np.testing.assert_array_equal(obs, obs2)
    assert ctrl.state == ctrl2.state


def test_expert_survives_command_resampling():
    # piecewise-constant joystick, new command every 4 s; seed 7 jumps from (0.02, -0.31) to
    # (1.04, -0.30) at 8 s, which tipped the body over at 9.4 s before the loading time-out
    env = QuadrupedEnv(command_resample_interval=4.0)
    obs, info = env.reset(seed=7)
    ctrl = QuadrupedController(env.design_constants)
    commands = set()
    for _ in range(int(12.0 / env.dt)):
        obs, _, terminated, _, info = env.step(ctrl.act(obs))
        commands.add(tuple(info["command"]))
        assert not terminated, info.get("termination_reason")
    assert len(commands) >= 3


def test_expert_survives_command_resampling_with_turning():
    # the three-axis joystick, a new command every 3 s (seed 2: forward, sideways and yaw rate all change)
    env = QuadrupedEnv(turning=True, command_resample_interval=3.0)
    trace = run_episode(env, QuadrupedController(env.design_constants), seed=2, max_steps=round(12.0 / env.dt))
    assert not trace.terminated, trace.termination_reason
    commands = np.unique(trace["command"], axis=0)
    assert len(commands) >= 4 and (np.ptp(commands, axis=0) > 0.1).all()


# ------------------------------------------------------------ heading, turning
def test_default_spaces_stay_and_turning_adds_the_yaw_axis():
    env = gym.make("QuadTrot-v0")
    assert env.observation_space.shape == (45,) and env.unwrapped.command_names == ("forward_speed", "lateral_speed")
    turning = gym.make("QuadTrot-v0", turning=True)
    names = turning.unwrapped.observation_names
    assert turning.observation_space.shape == (47,) and names[:45] == OBSERVATION_NAMES
    assert names[45:] == TURNING_NAMES == ("yaw_rate", "command_yaw_rate")
    assert turning.unwrapped.command_names == ("forward_speed", "lateral_speed", "yaw_rate")
    np.testing.assert_array_equal(turning.unwrapped.command_range[2], [-0.5, 0.5])
    obs, info = turning.reset(seed=0, options={"command": [0.5, 0.0, 0.3]})
    assert obs[-1] == 0.3 and info["tracked_velocity"].shape == (3,)
    obs, _, _, _, info = turning.step(np.zeros(12))
    # the gyro reads the body's angular velocity about its z axis; tracked: the heading rate
    assert obs[-2] == turning.unwrapped.data.qvel[5]
    assert info["tracked_velocity"][2] == info["yaw_rate"]
    with pytest.raises(ValueError, match="outside command_range"):
        turning.unwrapped.set_command([0.5, 0.0, 0.8])


@pytest.mark.parametrize(("turning", "limit"), [(False, 0.5), (True, 0.5)])
def test_expert_holds_its_heading_going_diagonally(turning, limit):
    # before: -1.5 deg/s at (1.5, 0.5), -15 deg in 10 s. Measured (10 s, seeds 0 / 1): QuadTrot-v0
    # (heading from the settled stance feet less their creep and, in flight, the angular momentum)
    # +0.07 / +0.20 deg (the support pair's line in states 2-3, held otherwise, as before: -0.80 /
    # -0.68 deg); turning=True (rate gyro) +0.13 / +0.13 deg; speed error at most 0.037 m/s.
    # Over 60 s and the whole grid: reports/quadruped/heading.md
    command = [1.5, 0.5, 0.0] if turning else [1.5, 0.5]
    trace = step_response(command, None, 10.0, 10.0, turning=turning, seed=1)
    assert not trace.terminated, trace.termination_reason
    assert abs(heading_change_deg(trace)) < limit
    error = trace["tracked_velocity"][trace.time > 5.0, :2].mean(axis=0) - command[:2]
    assert np.abs(error).max() < 0.06


@pytest.mark.parametrize(("gait", "limit"), [("trot", 0.015), ("pace", 0.010), ("bound", 0.025)])
def test_loaded_feet_grip(gait, limit):
    # The model's elliptic friction cones with impratio 100 (assets/quadruped.xml): the median slip
    # of the loaded feet (normal force > 50 N), 1-4 s of the expert at 1.0 m/s, measured (seeds
    # 0 / 1 / 2): trot 10.2 / 10.3 / 10.0 mm/s, pace 1.9 / 2.0 / 2.0, bound 14.9 / 17.7 / 17.0; on
    # MuJoCo's default pyramidal cones with impratio 1 (the earlier file) 33.4-34.9, 86.5-87.0 and
    # 41.2-43.6. Over 20 s and more commands: python -m legged_envs.train.studies.quadruped.physics_check
    env = QuadrupedEnv(gait=gait)
    assert env.model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and env.model.opt.impratio == 100
    controller = QuadrupedController(env.design_constants)
    model, data, scratch = env.model, env.data, mujoco.MjData(env.model)
    feet = {model.geom(f"foot_{leg}").id for leg in range(1, 5)}
    grounds = {model.geom("floor").id, model.geom("terrain").id}
    obs, _ = env.reset(seed=0, options={"command": [1.0, 0.0]})
    controller.reset()
    slips = []
    for step in range(800):
        obs, _, terminated, _, _ = env.step(controller.act(obs))
        assert not terminated
        if step >= 200:
            slips += loaded_contact_slip(model, data, scratch, feet, grounds)
    assert len(slips) > 600  # 811-1060 loaded samples
    assert np.median(slips) < limit


def test_heading_estimate_without_a_gyro_follows_the_heading():
    # QuadTrot-v0 has no yaw sensor. At (1.25, -0.5) m/s over 10 s, the estimate minus the true
    # heading change, measured on the model's gripping contacts (seeds 0 / 1): +0.06 / -0.11 deg;
    # with heading_estimator="stance" (the estimate used before) -1.57 / -1.82 deg. The heading
    # itself changed -0.14 / +0.05 deg (+1.55 / +1.73 with "stance")
    env = QuadrupedEnv()
    controller = QuadrupedController(env.design_constants)
    assert controller.params["heading_estimator"] == "settled"
    trace = run_episode(env, controller, seed=0, options={"command": [1.25, -0.5]}, max_steps=round(10.0 / env.dt))
    assert not trace.terminated, trace.termination_reason
    assert abs(np.degrees(controller.heading) - heading_change_deg(trace)) < 0.3
    assert abs(heading_change_deg(trace)) < 0.5
    with pytest.raises(ValueError, match="heading_estimator"):
        QuadrupedController(env.design_constants, heading_estimator="gyro")
    with pytest.raises(ValueError, match="heading_settle_fraction"):
        QuadrupedController(env.design_constants, heading_settle_fraction=-0.1)


@pytest.mark.parametrize("rate", [0.5, -0.3])
def test_expert_follows_a_yaw_rate_step(rate):
    # 0 -> rate at 3 s, forward 1 m/s; measured error of the mean yaw rate over 5-8 s (seeds 0-1):
    # -0.005 / -0.006 rad/s at 0.5, +0.008 / +0.004 at -0.3
    trace = step_response([1.0, 0.0, 0.0], [1.0, 0.0, rate], 3.0, 8.0, turning=True)
    assert not trace.terminated, trace.termination_reason
    late = trace.time > 5.0
    assert abs(trace["tracked_velocity"][late, 2].mean() - rate) < 0.05
    assert heading_change_deg(trace) == pytest.approx(np.degrees(rate * 5.0), abs=12.0)


def test_sideways_step_overshoot_is_bounded():
    # (1, 0) -> (1, 0.5) at 3 s; step-by-step means of the sideways velocity: measured overshoot 22.1 %
    # / 19.8 % (seeds 0 / 1), mean after 8 s 0.533 / 0.519 m/s, on the model's gripping contacts (on the
    # earlier creeping ones 7.4 % / 7.1 % and 0.488 / 0.489 m/s; before the sideways servo, about 80 %).
    # Issue 11's aim was 20 %: reports/quadruped/heading.md has every step
    trace = step_response([1.0, 0.0], [1.0, 0.5], 3.0, 10.0)
    assert not trace.terminated, trace.termination_reason
    assert 0.0 < overshoot(trace, 1, 0.5, 3.0) < 0.3
    assert trace["tracked_velocity"][trace.time > 8.0, 1].mean() == pytest.approx(0.5, abs=0.05)


def test_paper_controller_spins_up_in_yaw():
    # the paper's controller (no heading servo): |heading| > 10 deg after 1.5 s (seed 0; 1.0-1.7 s over
    # the runs of legged_envs.train.studies.paper_check), then about 400 deg/s: it cannot run on this model
    env = QuadrupedEnv()
    controller = QuadrupedController(env.design_constants, paper=True)
    for name, value in PAPER_OFF.items():
        assert controller.params[name] == value
    trace = run_episode(env, controller, seed=0, options={"command": [1.0, 0.0]}, max_steps=round(5.0 / env.dt))
    heading = np.degrees(np.abs(np.unwrap(trace["yaw"]) - trace.initial_info["yaw"]))
    assert trace.time[np.argmax(heading > 10.0)] < 3.0
    assert np.degrees(np.abs(trace["yaw_rate"]).max()) > 200.0


def test_standing_still_ends_the_episode_and_the_expert_trots_in_place():
    # holding every leg at mid-stroke, the machine settles onto its four feet (after a bounce with
    # the feet off the ground) and stands: stopped_running_time (1 s) after the last flight step it ends
    env = QuadrupedEnv()
    trace = run_episode(env, lambda obs: np.zeros(12), seed=0, max_steps=400)
    assert trace.termination_reason == "stopped_running"
    feet = np.stack([trace.observation(f"foot_contact_{leg}") for leg in range(1, 5)], axis=1)
    flight = trace.time[~(feet > 0.5).any(axis=1)]
    assert trace.duration - (flight[-1] if flight.size else 0.0) == pytest.approx(1.005)
    # trotting in place has flight phases: longest stretch with a foot down 0.365 s (the start-up;
    # measured over 20 s at every corner of the command grid, seeds 0-2)
    trace = step_response([0.0, 0.0], None, 8.0, 8.0)
    assert not trace.terminated, trace.termination_reason
    down = np.stack([trace.observation(f"foot_contact_{leg}") for leg in range(1, 5)], axis=1).any(axis=1)
    longest = current = 0
    for d in down:
        current = current + 1 if d else 0
        longest = max(longest, current)
    assert longest * trace.dt < 0.5


def test_metrics_compare_the_command_with_the_heading_frame_velocity(forward_run):
    # the reports' speed error is the heading-frame one (before: world-frame x/y, a false 0.608 m/s at
    # (1.5, 0.5) once the body had turned)
    from legged_envs.metrics import speed_error, tracked_velocity

    trace = forward_run["trace"]
    heading_frame = np.stack((trace["forward_velocity"], trace["lateral_velocity"]), axis=1)
    np.testing.assert_array_equal(tracked_velocity(trace), heading_frame)
    np.testing.assert_array_equal(speed_error(trace), heading_frame - trace["command"])


def test_feet_turn_is_the_rigid_turn_of_the_feet():
    # the stance estimate's geometry: feet turned rigidly by an angle about any point, and moved,
    # give that angle back (to rounding), whatever their number
    from legged_envs.baselines.quadruped.heading_estimate import feet_turn

    rng = np.random.default_rng(0)
    for n, angle in ((2, 0.01), (3, -0.2), (4, 1.0)):
        before = rng.uniform(-0.5, 0.5, size=(n, 3))
        c, s = np.cos(angle), np.sin(angle)
        now = before @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) + [0.3, -0.1, 0.0]
        assert feet_turn(before.tolist(), now.tolist()) == pytest.approx(angle, abs=1e-12)
