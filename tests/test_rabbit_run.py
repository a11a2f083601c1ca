"""Tests of RabbitRun-v0, its HZD expert and the shipped gaits ([Morris06])."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from legged_envs.base import asset_path
from legged_envs.baselines.rabbit.bezier import bezier
from legged_envs.baselines.rabbit.dynamics import C_THETA, RabbitDynamics
from legged_envs.baselines.rabbit.gaits import load_gaits, model_key
from legged_envs.baselines.rabbit.hzd import RabbitHZDController
from legged_envs.rabbit_run import (
    LAUNCH_STATES_FILE,
    OBSERVATION_NAMES,
    RabbitRunEnv,
    StanceFoot,
    load_launch_states,
)
from legged_envs.train.studies.rabbit.evaluate import controller_events, evaluate_expert, rollout, stride_metrics
from legged_envs.train.studies.rabbit.gait_problem import DesignSettings

#: the experts' actions are float32: rounding one in [-1, 1] moves it by at most 2^-24, so a torque
#: the controller saturates at 100 N m reaches the 150 N m actuators at most 150 * 2^-24 N m above it
TORQUE_ROUNDING = 150.0 * 2.0**-24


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


def test_reset_from_a_given_state(env):
    env.reset(seed=0, options={"command": 0.8})
    qpos, qvel = env.data.qpos.copy(), env.data.qvel.copy()
    qvel[3] += 0.5
    obs, _ = env.reset(options={"command": 0.8, "state": (qpos, qvel)})
    np.testing.assert_array_equal(env.data.qpos, qpos)
    np.testing.assert_array_equal(env.data.qvel, qvel)
    assert obs[OBSERVATION_NAMES.index("hip_1_rate")] == qvel[3]
    with pytest.raises(ValueError, match=r"options\['state'\] must be \(qpos, qvel\) of 7 and 7 finite numbers"):
        env.reset(options={"state": (qpos[:5], qvel)})


def test_stance_foot_helper_puts_the_foot_still_on_the_floor(env, gaits):
    """The one stance-state helper (env reset, controller, gait design, Poincaré analysis)."""
    stance_foot = StanceFoot(env.model, mujoco.MjData(env.model))
    q, qd = stance_foot.state(gaits[0].x_s_plus, depth=1e-3)
    d = mujoco.MjData(env.model)
    d.qpos[:], d.qvel[:] = q, qd
    mujoco.mj_forward(env.model, d)
    site = env.model.site("foot_1").id
    assert d.site_xpos[site][0] == pytest.approx(0.0, abs=1e-12)
    assert d.site_xpos[site][2] == pytest.approx(stance_foot.radius - 1e-3, abs=1e-12)
    jac = np.zeros((3, env.model.nv))
    mujoco.mj_jacSite(env.model, d, jac, None, site)
    assert np.abs(jac @ qd).max() < 1e-12  # the stance foot does not move


def test_launch_states_are_the_ones_written_from_the_shipped_gaits(tmp_path):
    """assets/rabbit_launch_states.json is regenerated exactly from the shipped gaits."""
    from legged_envs.train.studies.rabbit.launch_states import main

    out = tmp_path / "launch_states.json"
    assert main(["--out", str(out)]) == 0
    shipped = json.loads(Path(asset_path(LAUNCH_STATES_FILE)).read_text())
    written = json.loads(out.read_text())
    assert written["families"] == shipped["families"]
    assert written["command"] == f"python -m legged_envs.train.studies.rabbit.launch_states --out {out}"
    assert sorted(load_launch_states(str(out))) == [12.0, 17.0]
    broken = json.loads(out.read_text())
    broken["families"][0]["states"][0]["qvel"].pop()
    out.write_text(json.dumps(broken))
    with pytest.raises(ValueError, match="expected states with 5 qpos entries"):
        load_launch_states(str(out))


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
    events = controller_events(trace)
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
    contacts = trace.observation("foot_1_contact") + trace.observation("foot_2_contact")
    flight = phase == 0.0
    assert contacts[flight].max() <= 1.0  # at most the landing sample
    assert contacts[flight].mean() < 0.1


def test_virtual_constraints_zeroed_within_stance():
    """Knock the joints off the stance constraint surface (up to 0.04 rad) early in the first
    stance; by the end of that stance the outputs are back below 5 mrad (measured ~0.5 mrad)."""
    e = RabbitRunEnv(reset_noise_scale=0.0)
    ctrl = RabbitHZDController(e.design_constants)
    obs, _ = e.reset(seed=3, options={"command": 1.0})
    ctrl.reset()
    ctrl.act(obs)
    qpos, qvel = e.data.qpos.copy(), e.data.qvel.copy()
    qpos[3:7] += [0.03, -0.03, 0.04, 0.04]
    qpos[2] -= 0.03  # keep the stance foot roughly in place
    obs, _ = e.reset(options={"command": 1.0, "state": (qpos, qvel)})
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
    trace, ctrl = run_1ms
    assert not trace.terminated, trace.termination_reason
    # the landing transient is saturated at the 100 N m design limit, not the 150 N m actuators
    assert ctrl.torque_saturation == 100.0
    assert np.abs(trace.actuator_force).max() <= 100.0 + 1e-9 + TORQUE_ROUNDING
    m = stride_metrics(trace, skip_strides=1)
    assert m["strides"] >= 2
    assert abs(m["average_speed"] - 1.0) < 0.06
    assert m["flight_fraction"] >= 0.25
    assert m["max_abs_y_end_of_stance"] < 5e-3
    assert m["max_friction_ratio"] < 0.7
    assert m["min_swing_clearance"] > 0.05


@pytest.mark.parametrize("which", [0, -1], ids=["slowest", "fastest"])
def test_expert_runs_at_the_ends_of_the_family(gaits, which):
    """12 running steps at the slowest and the fastest shipped gait (200-step runs at every
    gait: ``python -m legged_envs.train.studies.rabbit.evaluate``); tolerance 0.03 m/s as in the issue (measured
    +0.002 m/s at 0.5 m/s and -0.001 m/s at 1.5 m/s over 10 strides)."""
    v = gaits[which].speed
    r = evaluate_expert(v, steps=12, seed=1)
    assert r["survived"], r["termination_reason"]
    assert abs(r["speed_error"]) < 0.03
    assert r["flight_fraction"] >= 0.25
    assert r["peak_torque"] <= 100.0 + 1e-9 + TORQUE_ROUNDING


def test_controller_restarts_in_stance_at_a_given_configuration(env, gaits):
    """The public restart of the Poincaré analysis: stance from a configuration, takeoff at once."""
    ctrl = RabbitHZDController(env.design_constants)
    gait = gaits[0]
    q, qd = ctrl.stance_foot.state(gait.x_s_plus)
    obs, _ = env.reset(options={"command": gait.speed, "state": (q, qd)})
    ctrl.start_stance(q, gait)
    assert ctrl.theta_minus == gait.theta_minus
    ctrl.act(obs)
    assert ctrl.phase == "stance" and ctrl.events == []
    ctrl.start_stance(q, gait, take_off=True)
    assert ctrl.theta_minus < float(C_THETA @ q)
    ctrl.act(obs)
    assert ctrl.phase == "flight" and ctrl.events == [(0.0, "takeoff")]


def test_torque_saturation_is_validated(env):
    with pytest.raises(ValueError, match="torque_saturation must lie in"):
        RabbitHZDController(env.design_constants, torque_saturation=200.0)


# ---------------------------------------------------------------------- gaits
@pytest.mark.parametrize("torso_mass", [12.0, 17.0])
def test_stored_gaits_satisfy_their_constraints(torso_mass):
    gaits = load_gaits(None, model_key({"torso_mass": torso_mass, "rotor_inertia": True, "joint_friction": False}))
    speeds = [g.speed for g in gaits]
    assert min(speeds) <= 0.5 + 1e-6 and max(speeds) >= 1.5 - 1e-6  # the family of the issue
    assert any(abs(v - 0.58) < 1e-3 for v in speeds)  # [Morris06]'s example gait
    assert max(np.diff(sorted(speeds))) <= 0.26  # the expert interpolates between neighbours
    for g in gaits:
        assert g.info["settings"]["torso_mass"] == torso_mass
        # only the joint-speed limit may be relaxed, and only above [Morris06]'s speeds (the
        # optimizer found no gait over 1.25 m/s under 5 rad/s; IJRR 2005 runs to 2.75 m/s)
        relaxed = DesignSettings(**g.info["settings"]).relaxed_limits()
        assert g.info["relaxed_limits"] == relaxed and set(relaxed) <= {"joint_speed"}
        assert not relaxed or g.speed > 1.25
        m = g.info["design_metrics"]
        assert m["peak_torque"] < 100.0
        assert m["peak_joint_speed"] < (g.info["settings"]["joint_speed"] + 1e-6 if relaxed else 5.0)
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
    from legged_envs.train.studies.rabbit.gait_problem import GaitProblem

    g = gaits[len(gaits) // 2]
    prob = GaitProblem(g.info["target_speed"], DesignSettings(**g.info["settings"]))
    r = prob.simulate(np.array(g.info["design_vector"]))
    assert np.abs(r["xs_new"] - g.x_s_plus).max() < 1e-3
    assert r["step"] / (r["T_s"] + r["T_f"]) == pytest.approx(g.speed, abs=1e-3)


def test_the_design_poincare_study_writes_its_results_and_report(tmp_path):
    """``python -m legged_envs.train.studies.rabbit.design_poincare`` on the studies' harness: the
    results file and the report rendered from it; the design model's restricted map of [Morris06]
    as written is neutral at the 0.58 m/s gait (slope 1.005, ``reports/rabbit/morris06.md``)."""
    from legged_envs.train.studies import harness
    from legged_envs.train.studies.rabbit import design_poincare

    out = tmp_path / "design_poincare.md"
    assert harness.main(design_poincare.STUDY, ["--torso-masses", "12", "--output", str(out)]) == 0
    maps = json.loads(out.with_suffix(".json").read_text())["results"]["maps"]
    assert [m["updates"] for m in maps] == [label for label, _, _ in design_poincare.VARIANTS]
    assert maps[0]["slope"] == pytest.approx(1.005, abs=0.002)
    report = out.read_text()
    assert all(f"| **{m['slope']:.3f}** |" in report for m in maps)


def test_the_rabbit_studies_on_the_harness_write_under_results():
    """The studies that write one report default to ``results/rabbit/`` (never ``reports/``)."""
    from legged_envs.train.studies.rabbit import (
        attribution,
        design_poincare,
        timestep_check,
        walk_run_report,
        walking_report,
    )

    studies = (attribution, design_poincare, timestep_check, walk_run_report, walking_report)
    assert {s.STUDY.module for s in studies} == {s.__name__ for s in studies}
    assert sorted(s.STUDY.output for s in studies) == [
        "rabbit/attribution.md",
        "rabbit/design_poincare.md",
        "rabbit/timestep_check.md",
        "rabbit/walk_to_run.md",
        "rabbit/walking.md",
    ]


def test_expert_runs_the_17kg_torso_of_the_running_study():
    """The IJRR 2005 model (17 kg torso) with its own gait family and launch states."""
    r = evaluate_expert(1.0, steps=12, seed=0, env_kwargs={"torso_mass": 17.0})
    assert r["survived"], r["termination_reason"]
    assert abs(r["speed_error"]) < 0.03
    assert r["flight_fraction"] >= 0.25


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--setting", "torque=90"], "expected NAME=VALUE with NAME one of"),
        (["--setting", "torque_max=high"], "is not a valid float"),
    ],
)
def test_gait_design_rejects_bad_settings(argv, message, capsys):
    from legged_envs.train.studies.rabbit.gait_design import main

    with pytest.raises(SystemExit) as exc:
        main(["--speeds", "1.0", *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_expert_changes_speed_between_strides():
    """The command steps from 0.7 to 1.0 m/s mid-run; the expert switches gait at the next
    landing and the stride speeds settle at the new command (measured: 0.698 m/s before,
    within 0.025 m/s of 1.0 from the fourth stride after the step, mean 1.011 m/s)."""
    from legged_envs.train.studies.rabbit.evaluate import stride_speeds

    e = RabbitRunEnv()
    ctrl = RabbitHZDController(e.design_constants)
    obs, _ = e.reset(seed=0, options={"command": 0.7})
    ctrl.reset()
    i_cmd = OBSERVATION_NAMES.index("command_forward_speed")
    t_switch, t_end = 3.0, 7.0
    times, x = [], []
    while e.data.time < t_end:
        seen = obs.copy()
        if e.data.time >= t_switch:
            seen[i_cmd] = 1.0
        obs, _, term, _, info = e.step(ctrl.act(seen))
        assert not term, info["termination_reason"]
        times.append(e.data.time)
        x.append(info["x_position"])
    landings = [t for t, kind in ctrl.events if kind == "landing"]
    landings, v = stride_speeds(landings, np.asarray(times), np.asarray(x))
    before = v[(landings[1:] < t_switch) & (landings[:-1] > 1.0)]
    after = v[landings[:-1] > t_switch + 2.0]
    assert abs(before.mean() - 0.7) < 0.03
    assert len(after) >= 2 and abs(after.mean() - 1.0) < 0.03
    e.close()


def test_expert_evaluation_rejects_too_few_steps(capsys):
    from legged_envs.train.studies.rabbit.evaluate import main

    with pytest.raises(SystemExit) as exc:
        main(["--steps", "2"])
    assert exc.value.code == 2
    assert "--steps must be at least 3" in capsys.readouterr().err


# ------------------------------------------------------------- speed changes
@pytest.mark.parametrize("torso_mass, v0, v1", [(12.0, 0.75, 0.5), (12.0, 0.5, 1.0), (17.0, 1.0, 0.58)])
def test_speed_step_settles_both_ways(torso_mass, v0, v1):
    """A step of the command down (0.75 -> 0.5 fell in 2 of 2 seeds before the gait schedule)
    and up; every later stride within 0.03 m/s of the new command (the whole table:
    ``python -m legged_envs.train.studies.rabbit.transitions``, reports/rabbit/transitions.md)."""
    from legged_envs.train.studies.rabbit.transitions import step_response

    r = step_response(torso_mass, v0, v1, confirm=6, max_strides=30)
    assert r["outcome"] == "ran"
    assert r["strides"] is not None, r["stride_speeds"]


def test_speed_regulator_holds_the_gait_speed_without_steady_error():
    """Fixed command 1.0 m/s (12 kg), the gait that ran fast on the proportional regulator
    alone: the strides 10-50 average +0.0077 m/s off the command with the integral term and
    +0.0195 m/s with ``speed_integral_gain=0`` (measured, seed 0); the bound 0.012 m/s lies
    between the two (every gait over 201 steps: reports/rabbit/closed_loop.md)."""
    from legged_envs.train.studies.rabbit.transitions import step_response

    r = step_response(12.0, 1.0, 1.0, settle=1.0, confirm=10**6, max_strides=50)
    assert r["outcome"] == "ran"
    error = np.asarray(r["stride_speeds"]) - 1.0
    assert len(error) == 50
    assert abs(error[10:].mean()) < 0.012, error.round(3)


def test_speed_integral_acts_only_at_the_command_gait_and_near_its_speed(env, gaits):
    """The integral term of the stride regulator, stride by stride: it sums the speed excess
    per shipped gait (never below 0), not while the gait schedule holds a slower gait, not for excesses beyond
    ``integral_band``; bad gains are refused."""
    ctrl = RabbitHZDController(env.design_constants)
    k = ctrl.speed_integral_gain

    def stride(v_stride, command):
        ctrl._stride_speed_sum, ctrl._stride_samples = v_stride * 100, 100
        ctrl._pick_gait(command)
        ctrl._stride_speed_sum, ctrl._stride_samples = v_stride * 100, 100
        ctrl._stride_speed_update()

    i = int(np.argmin([abs(g.speed - 1.0) for g in gaits]))
    for _ in range(3):
        stride(1.02, 1.0)  # 0.02 m/s fast at the 1.0 m/s gait
    assert ctrl.speed_integral[i] == pytest.approx(3 * k * 0.02)
    assert np.count_nonzero(np.abs(ctrl.speed_integral) > 1e-9) == 1  # the 1.0 m/s gait's entry
    assert ctrl.speed_bias == pytest.approx(ctrl.speed_gain * 0.02 + 3 * k * 0.02)
    before = ctrl.speed_integral.copy()
    stride(1.0, 0.5)  # slowing down: the schedule holds the 0.85 m/s gait
    assert ctrl.gait.speed == pytest.approx(1.0 - ctrl.gait_window)
    stride(1.2, 1.0)  # 0.2 m/s fast: beyond the band
    np.testing.assert_array_equal(ctrl.speed_integral, before)
    ctrl.reset()
    assert not ctrl.speed_integral.any()
    stride(0.98, 1.0)  # slow: one-sided, the integral only slows a gait that runs fast
    assert not ctrl.speed_integral.any()
    assert ctrl.speed_bias == pytest.approx(-ctrl.speed_gain * 0.02)
    for keyword, value in (("speed_integral_gain", -0.01), ("integral_band", 0.0)):
        with pytest.raises(ValueError, match=keyword):
            RabbitHZDController(env.design_constants, **{keyword: value})


def test_resampled_commands_run_cleanly():
    """The command redrawn every second over the whole family (0.5-1.5 m/s): no fall, no stop."""
    from legged_envs.train.studies.rabbit.transitions import resampling_run

    r = resampling_run(12.0, 1.0, (0.5, 1.5), seed=1, seconds=12.0)
    assert r["outcome"] == "clean", r
    assert r["commands"] >= 12 and r["landings"] >= 20


def test_gait_schedule_never_switches_far_below_the_running_speed(env, gaits):
    ctrl = RabbitHZDController(env.design_constants)
    ctrl._stride_speed_sum, ctrl._stride_samples = 1.0 * 100, 100  # a stride run at 1.0 m/s
    ctrl._pick_gait(0.5)
    assert ctrl.gait.speed == pytest.approx(1.0 - ctrl.gait_window)
    ctrl._pick_gait(1.4)  # speeding up: straight to the command
    assert ctrl.gait.speed == pytest.approx(1.4)
    with pytest.raises(ValueError, match="gait_window must be a positive number"):
        RabbitHZDController(env.design_constants, gait_window=0.0)
