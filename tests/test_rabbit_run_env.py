"""Tests of RabbitRun-v0's stall rule, what its observation reads (no root state), and the
paper's configuration of its expert ([Morris06])."""

from __future__ import annotations

import inspect

import mujoco
import numpy as np
import pytest

from legged_envs.baselines.rabbit.hzd import ADDITIONS, PAPER_OFF, RabbitHZDController
from legged_envs.rabbit_run import (
    OBSERVATION_NAMES,
    PAPER_ENV_KWARGS,
    STOPPED_RUNNING_TIME,
    RabbitRunEnv,
)
from legged_envs.rollout import run_episode
from legged_envs.train.studies.rabbit.evaluate import evaluate_expert, rollout


# ------------------------------------------------------------ stopped running
def test_standing_is_not_running():
    """No flight phase for stopped_running_time ends the episode with its own reason."""
    e = RabbitRunEnv(stopped_running_time=0.1)
    e.reset(seed=0, options={"command": 0.8})
    for step in range(200):  # noqa: B007 (the step count is checked below)
        _, _, term, _, info = e.step(np.zeros(4))  # limp: the stance foot stays loaded
        if term:
            break
    assert term and info["termination_reason"] == "stopped_running"
    assert step + 1 == round(0.1 / e.dt) + 1
    with pytest.raises(ValueError, match="stopped_running_time must be a positive finite number"):
        RabbitRunEnv(stopped_running_time=0.0)
    e.close()


def test_stall_of_an_instant_gait_switch_ends_the_episode():
    """The failure of the issue: switching from 0.8 to the 0.55 m/s gait in one stride (no gait
    schedule) leaves the robot standing on both feet; the env ends that episode as
    ``stopped_running`` within two step periods of the last flight."""
    e = RabbitRunEnv()
    ctrl = RabbitHZDController(e.design_constants, gait_window=None)
    from legged_envs.train.studies.rabbit.transitions import _hook

    hook = _hook(ctrl, [], switch=(3.0, 0.55))
    trace = run_episode(e, ctrl, seed=0, options={"command": 0.8}, max_steps=5000, on_step=hook)
    assert trace.termination_reason == "stopped_running"
    flights = np.flatnonzero((trace.observation("foot_1_contact") + trace.observation("foot_2_contact")) == 0)
    assert trace.duration - trace.time[flights[-1]] <= STOPPED_RUNNING_TIME + 0.05
    e.close()


# ------------------------------------------------------------ on-board estimate
def _state_in_flight(e, ctrl, command=1.0):
    obs, _ = e.reset(seed=0, options={"command": command})
    ctrl.reset()
    for _ in range(3000):
        obs, _, term, _, _ = e.step(ctrl.act(obs))
        assert not term
        if ctrl.phase == "flight" and ctrl.t_flight > 0.04 and len(ctrl.events) > 4:
            return obs
    raise AssertionError("no flight phase reached")


def test_observation_reads_no_root_state_in_flight():
    """[Morris06] Sec. 5.3: the machine could not measure the hip in flight. Moving the root
    (hip position and velocity) of the simulator in flight, joints and contacts unchanged, moves
    no observation entry, now or after the next steps."""
    import copy

    e = RabbitRunEnv()
    ctrl = RabbitHZDController(e.design_constants)
    obs = _state_in_flight(e, ctrl)
    moved = copy.deepcopy(e)
    moved.data.qpos[0:2] += (0.3, 0.02)
    moved.data.qvel[0:2] += (0.4, -0.2)
    mujoco.mj_forward(moved.model, moved.data)
    np.testing.assert_array_equal(moved._get_obs(), e._get_obs())
    action = ctrl.act(obs)
    for _ in range(10):  # still in flight: the joints move as without the shift (Galilean invariance)
        o1, *_ = e.step(action)
        o2, *_ = moved.step(action)
        assert o1[OBSERVATION_NAMES.index("foot_1_contact")] + o1[OBSERVATION_NAMES.index("foot_2_contact")] == 0
        np.testing.assert_allclose(o2, o1, rtol=0, atol=1e-9)
    e.close()


def test_observation_reads_no_horizontal_position_in_stance():
    """In stance the hip height and velocity follow from the stance leg: moving the whole robot
    along the floor moves no observation entry over the next steps."""
    import copy

    e = RabbitRunEnv()
    ctrl = RabbitHZDController(e.design_constants)
    obs, _ = e.reset(seed=0, options={"command": 1.0})
    ctrl.reset()
    for _ in range(30):
        obs, *_ = e.step(ctrl.act(obs))
    assert ctrl.phase == "stance"
    moved = copy.deepcopy(e)
    moved.data.qpos[0] += 0.3
    mujoco.mj_forward(moved.model, moved.data)
    action = ctrl.act(obs)
    for _ in range(10):
        o1, *_ = e.step(action)
        o2, *_ = moved.step(action)
        np.testing.assert_allclose(o2, o1, rtol=0, atol=1e-9)
    e.close()


def test_onboard_hip_estimate_follows_the_hip():
    """The estimate against the simulator's hip over 2.4 s of running at 1 m/s (the control
    period of each landing impact aside): stance and flight."""
    e = RabbitRunEnv()
    ctrl = RabbitHZDController(e.design_constants)
    trace = rollout(e, ctrl, 1200, command=1.0, seed=0)
    est = np.stack([trace.observation(n) for n in ("hip_height", "hip_forward_velocity", "hip_vertical_velocity")], 1)
    true = np.stack([trace["z_position"], trace["x_velocity"], trace["z_velocity"]], 1)
    contact = trace.observation("foot_1_contact") + trace.observation("foot_2_contact") > 0
    impact = np.zeros(len(trace), bool)
    impact[1:] = contact[1:] & ~contact[:-1]
    error = np.abs(est - true)[~impact]
    assert error[:, 0].max() < 0.005  # m
    assert error[:, 1].max() < 0.03  # m/s
    assert error[:, 2].max() < 0.1  # m/s
    assert np.abs(est - true)[~contact, 1].mean() < 0.01  # the flight's horizontal velocity


# ------------------------------------------------------------ paper configuration
def test_paper_configuration_runs():
    """``paper=True``: the controller of [Morris06] as written (every addition off) runs the
    0.58 m/s gait of the paper for 12 running steps (figures: reports/rabbit/closed_loop.md)."""
    r = evaluate_expert(0.58, steps=12, seed=0, env_kwargs=PAPER_ENV_KWARGS, controller_kwargs={"paper": True})
    assert r["survived"], r["termination_reason"]
    ctrl = RabbitHZDController(RabbitRunEnv(**PAPER_ENV_KWARGS).design_constants, paper=True, speed_gain=0.3)
    assert ctrl.paper and ctrl.speed_gain == 0.0 and ctrl.gait_window is None
    assert ctrl.torque_saturation == ctrl.torque_limit and ctrl.stance_control == "finite_time"
    assert set(PAPER_OFF) <= set(inspect.signature(RabbitHZDController).parameters)


def test_additions_are_named_keywords_with_the_experts_values():
    """Each addition of :data:`ADDITIONS` is a keyword whose value there is the expert's default
    and whose value in :data:`PAPER_OFF` is the paper's; ``with_additions`` turns one on in the
    paper's controller and ``without_additions`` one off in the expert (the attribution table of
    ``python -m legged_envs.train.studies.rabbit.attribution``)."""
    defaults = {k: p.default for k, p in inspect.signature(RabbitHZDController).parameters.items()}
    for name, on in ADDITIONS.items():
        for key, value in on.items():
            assert defaults[key] == value != PAPER_OFF[key], (name, key)
    c = RabbitRunEnv().design_constants
    one = RabbitHZDController(c, paper=True, with_additions=("takeoff_state_update",))
    assert one.takeoff_state_update and not one.flight_overrun and one.stance_control == "finite_time"
    minus = RabbitHZDController(c, without_additions="torque_saturation")
    assert minus.torque_saturation == minus.torque_limit and minus.takeoff_state_update
    with pytest.raises(ValueError, match="unknown addition"):
        RabbitHZDController(c, with_additions=("impact_holds",))
