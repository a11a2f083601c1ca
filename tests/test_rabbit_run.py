"""Tests of RabbitRun-v0, its HZD expert and the shipped gaits (seed 003)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from baselines.rabbit_hzd import (
    C_THETA,
    RabbitDynamics,
    RabbitHZDController,
    bezier,
    load_gaits,
    rollout,
    stride_metrics,
)
from legged_envs.base import asset_path
from legged_envs.rabbit_run import OBSERVATION_NAMES, RabbitRunEnv


@pytest.fixture(scope="module")
def env():
    e = RabbitRunEnv()
    yield e
    e.close()


@pytest.fixture(scope="module")
def gaits():
    return load_gaits()


# ----------------------------------------------------------------------- model
def test_model_matches_parameters(env):
    m = env.model
    # parameters.md section 2
    assert m.body("torso").mass[0] == pytest.approx(12.0)
    for leg in (1, 2):
        femur, tibia = m.body(f"femur_{leg}"), m.body(f"tibia_{leg}")
        assert femur.mass[0] == pytest.approx(6.8)
        assert tibia.mass[0] == pytest.approx(3.2)
        assert femur.inertia[1] == pytest.approx(0.47)
        assert tibia.inertia[1] == pytest.approx(0.20)
        assert femur.ipos[2] == pytest.approx(-0.11)
        assert tibia.ipos[2] == pytest.approx(-0.24)
        assert tibia.pos[2] == pytest.approx(-0.4)
        assert m.site(f"foot_{leg}").pos[2] == pytest.approx(-0.4)
    assert m.body("torso").ipos[2] == pytest.approx(0.24)
    assert m.body("torso").inertia[1] == pytest.approx(1.33)
    assert m.body_subtreemass[m.body("torso").id] == pytest.approx(32.0)
    assert np.allclose(m.dof_armature[3:], 0.83)
    assert np.allclose(m.actuator_ctrlrange, [[-150, 150]] * 4)
    assert np.allclose(m.dof_frictionloss, 0.0) and np.allclose(m.dof_damping, 0.0)
    assert m.nu == 4 and m.nq == 7


def test_model_keywords():
    e = RabbitRunEnv(torso_mass=17.0, rotor_inertia=False, joint_friction=True)
    m = e.model
    assert m.body("torso").mass[0] == pytest.approx(17.0)
    assert np.allclose(m.dof_armature, 0.0)
    assert np.allclose(m.dof_damping[3:], [16.5, 5.48, 16.5, 5.48])
    assert np.allclose(m.dof_frictionloss[3:], [15.0, 8.84, 15.0, 8.84])
    assert e.design_constants["torso_mass"] == 17.0
    e.close()


def test_rigid_impact_map_stops_the_landing_foot():
    dyn = RabbitDynamics(asset_path("rabbit.xml"))
    rng = np.random.default_rng(0)
    q = np.array([0.0, 0.75, 0.1, -0.4, 0.5, 0.3, 0.6])
    qd = rng.normal(size=7)
    qd_plus, impulse = dyn.impact(q, qd, 1)
    dyn.forward(q, qd_plus)
    assert np.abs(dyn.foot_jac(1) @ qd_plus).max() < 1e-9
    # momentum balance: M (qd+ - qd-) = J' impulse
    M, _ = dyn.forward(q, qd)
    assert np.allclose(M @ (qd_plus - qd), dyn.foot_jac(1).T @ impulse, atol=1e-8)


def test_bezier_boundary_conditions_eq12():
    alpha = np.random.default_rng(1).normal(size=(4, 6))
    b0, db0, _ = bezier(alpha, 0.0)
    b1, db1, _ = bezier(alpha, 1.0)
    assert np.allclose(b0, alpha[:, 0]) and np.allclose(b1, alpha[:, -1])
    assert np.allclose(db0, 5 * (alpha[:, 1] - alpha[:, 0]))
    assert np.allclose(db1, 5 * (alpha[:, -1] - alpha[:, -2]))
    h = 1e-6
    bh, _, _ = bezier(alpha, 0.3 + h)
    bm, dbm, _ = bezier(alpha, 0.3)
    assert np.allclose((bh - bm) / h, dbm, atol=1e-4)


# ------------------------------------------------------------------------ env
def test_observation_and_info(env):
    obs, info = env.reset(seed=0, options={"command": 0.8})
    assert obs.shape == (len(OBSERVATION_NAMES),) == env.observation_space.shape
    assert obs[OBSERVATION_NAMES.index("command_forward_speed")] == pytest.approx(0.8)
    assert obs[OBSERVATION_NAMES.index("foot_1_contact")] == 1.0
    assert obs[OBSERVATION_NAMES.index("foot_2_contact")] == 0.0
    assert info["foot_1_height"] == pytest.approx(0.0, abs=2e-3)
    assert info["foot_2_height"] > 0.05
    obs, reward, term, trunc, info = env.step(np.zeros(4))
    terms = sum(info[f"reward_{k}"] for k in ("tracking", "alive", "upright", "energy"))
    assert reward == pytest.approx(terms)
    assert env.dt == pytest.approx(0.002)


def test_fall_terminates_with_reason(env):
    env.reset(seed=0)
    for _ in range(600):
        _, _, term, _, info = env.step(np.zeros(4))  # limp robot
        if term:
            break
    assert term and info["termination_reason"] in ("hip_too_low", "torso_tipped", "knee_on_ground")


# --------------------------------------------------------------------- expert
@pytest.fixture(scope="module")
def run_1ms(env, gaits):
    """~2.4 s of running at 1.0 m/s (measured: no fall, |y| < 1e-3 rad at takeoff)."""
    ctrl = RabbitHZDController(env.design_constants)
    trace = rollout(env, ctrl, 1200, command=1.0, seed=0)
    return trace, ctrl


def test_phase_sequence_and_relabeling(run_1ms):
    trace, _ = run_1ms
    events = trace["events"]
    kinds = [e for _, e in events]
    assert len(kinds) >= 6
    assert kinds[0] == "takeoff"
    assert all(a != b for a, b in zip(kinds, kinds[1:], strict=False))  # alternate
    # the stance leg changes at every landing and only there
    legs = trace["stance_leg"]
    changes = np.flatnonzero(np.diff(legs) != 0)
    assert len(changes) == kinds.count("landing")
    phase = trace["phase"]
    assert set(np.unique(phase)) == {0.0, 1.0}
    # in flight neither foot is loaded, in stance (after the impact) the stance foot is
    obs = trace["obs"]
    flight = phase == 0.0
    assert obs[flight, 13:15].sum(axis=1).max() <= 1.0  # at most the landing sample
    assert obs[flight, 13:15].sum(axis=1).mean() < 0.1


def test_virtual_constraints_zeroed_within_stance():
    """Knock the joints off the stance constraint surface (up to 0.04 rad) early in the first
    stance; by the end of that stance the outputs are back below 5 mrad (measured ~0.5 mrad)."""
    e = RabbitRunEnv(reset_noise_scale=0.0)
    ctrl = RabbitHZDController(e.design_constants)
    obs, _ = e.reset(seed=3, options={"command": 1.0})
    ctrl.reset()
    ctrl.act(obs)
    e.data.qpos[3:7] += [0.03, -0.03, 0.04, 0.04]
    e.data.qpos[2] -= 0.03  # keep the stance foot roughly in place
    mujoco.mj_forward(e.model, e.data)
    obs = e._get_obs()
    y_start = y_end = None
    for _ in range(400):
        action = ctrl.act(obs)
        if ctrl.phase == "flight":
            break
        y_end = np.abs(ctrl.y).max()
        y_start = y_end if y_start is None else y_start
        obs, _, term, _, _ = e.step(action)
        assert not term
    assert y_start > 0.02
    assert y_end is not None and y_end < 5e-3
    e.close()


def test_closed_loop_keeps_running(run_1ms, env):
    trace, _ = run_1ms
    assert not trace["terminated"], trace["termination_reason"]
    m = stride_metrics(trace, env.dt, skip_strides=1)
    assert m["strides"] >= 2
    assert abs(m["average_speed"] - 1.0) < 0.06
    assert m["flight_fraction"] >= 0.25
    assert m["max_abs_y_end_of_stance"] < 5e-3
    assert m["max_friction_ratio"] < 0.7
    assert m["min_swing_clearance"] > 0.05


def test_expert_runs_at_the_slowest_gait(env, gaits):
    ctrl = RabbitHZDController(env.design_constants)
    v = gaits[0].speed
    trace = rollout(env, ctrl, 900, command=v, seed=1)
    assert not trace["terminated"], trace["termination_reason"]
    assert trace["x_position"][-1] > 0.5 * v * trace["time"][-1]


# ---------------------------------------------------------------------- gaits
def test_stored_gaits_satisfy_their_constraints(gaits):
    assert len(gaits) >= 2
    speeds = [g.speed for g in gaits]
    assert min(speeds) <= 0.6 and max(speeds) >= 0.99
    for g in gaits:
        m = g.info["design_metrics"]
        assert m["peak_torque"] < 100.0
        assert m["peak_joint_speed"] < 5.0
        assert 0.0 <= m["knee_range"][0] and m["knee_range"][1] <= np.radians(70)
        assert np.radians(-70) <= m["hip_range"][0] and m["hip_range"][1] <= np.radians(50)
        assert m["min_swing_clearance"] > 0.07
        assert m["max_friction_ratio"] < 0.7 and m["impact_friction_ratio"] < 0.7
        assert m["flight_fraction"] >= 0.25
        assert m["approach_angle_deg"] < 45.0
        assert m["periodicity_error"] < 1e-3
        assert abs(m["speed"] - g.info["target_speed"]) < 1e-3
        assert "command" in g.info
        # boundary conditions: theta_s is theta^+ at the post-impact state (eq. 16)
        assert float(C_THETA[2:] @ g.x_s_plus[:5]) == pytest.approx(g.theta_plus, abs=1e-9)


def test_stored_gait_is_periodic_in_the_design_model(gaits):
    from baselines.rabbit_gait_design import DesignSettings, GaitProblem

    g = gaits[len(gaits) // 2]
    prob = GaitProblem(g.info["target_speed"], DesignSettings(**g.info["settings"]))
    r = prob.simulate(np.array(g.info["design_vector"]))
    assert np.abs(r["xs_new"] - g.x_s_plus).max() < 1e-3
    assert r["step"] / (r["T_s"] + r["T_f"]) == pytest.approx(g.speed, abs=1e-3)
