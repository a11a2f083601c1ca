"""[Morris06]'s experiment as ``RabbitWalkToRun-v0``: pushed from rest into walking, the designed
walk-to-run transition step (``baselines/data/rabbit_walk_run_transitions.json``), running on, and
the paper's knee-error stop. :mod:`legged_envs.train.studies.rabbit.walk_run_design` (the transition),
:mod:`legged_envs.rabbit_walk_run` (the env), :mod:`legged_envs.baselines.rabbit.walk_run` (its expert).
About 60 s in all (the ten seeds' runs most of it).
"""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import legged_envs  # noqa: F401
from legged_envs import baselines
from legged_envs.base import asset_path
from legged_envs.baselines.rabbit.gaits import load_gaits, transitions_path, walking_gaits_path
from legged_envs.baselines.rabbit.walk_run import RabbitWalkToRunController, walk_to_run
from legged_envs.rabbit_walk_run import REFERENCE_FILE
from legged_envs.train.studies.rabbit.walk_run_design import (
    TransitionProblem,
    TransitionSettings,
    load_transition,
    write_reference,
)

KEY = "torso12_rotor1_friction0"


@pytest.fixture(scope="module")
def transition():
    return load_transition({})


def test_stored_transition_meets_its_constraints_and_ends_at_the_running_takeoff(transition):
    """Re-evaluated in the design model from its stored design vector: the takeoff state equals the
    running gait's x_s^{-*} (EQ within 1e-4), every INEQ >= -1e-4, the Sec. 4.4 figures inside their
    limits (not the margins), the stored figures the design's; it starts at the walking post-impact state."""
    info = transition.info
    assert info["transition"] and info["feasible"] and info["relaxed_limits"] == []
    assert info["command"].startswith(
        ("python -m legged_envs.train.studies.rabbit.walk_run_design", "python -m baselines.rabbit.walk_run_design")
    )
    walking = load_gaits(walking_gaits_path(), KEY)[0]
    running = min(load_gaits(None, KEY), key=lambda g: abs(g.speed - transition.speed))
    assert running.speed == pytest.approx(transition.speed)
    np.testing.assert_array_equal(transition.x_s_plus, walking.x_s_plus)
    np.testing.assert_array_equal(transition.alpha_f, running.alpha_f)  # the running gait's flight
    prob = TransitionProblem(walking, running, TransitionSettings(**info["settings"]))
    x = np.array(info["design_vector"])
    prob.setup_sizes(x)
    _, eq, ineq = prob.evaluate(x)
    assert np.abs(eq).max() < 1e-4 and ineq.min() > -1e-4
    m = prob.metrics(prob.simulate(x))
    assert m["takeoff_state_error"] < 1e-5
    assert m["peak_torque"] < 100.0 and m["peak_joint_speed"] < 5.0 and m["max_friction_ratio"] < 0.7
    assert m["min_normal_force"] > 0.0 and m["min_swing_height_after_rise"] > 0.07
    assert 0.0 < m["knee_range"][0] and m["knee_range"][1] < np.radians(70)
    for key, value in info["design_metrics"].items():
        assert np.asarray(m[key]) == pytest.approx(np.asarray(value), rel=1e-6, abs=1e-9), key


def test_the_envs_reference_data_are_the_shipped_gaits(tmp_path):
    """``assets/rabbit_walk_run_reference.json`` is what ``--write-reference`` writes from the shipped
    walking gait, transitions and running gaits (it was not left behind by a redesign)."""
    out = tmp_path / "reference.json"
    shipped = json.loads(open(asset_path(REFERENCE_FILE)).read())
    write_reference(out, shipped["command"], transitions_path())
    assert json.loads(out.read_text()) == shipped


@pytest.mark.parametrize("seed", range(10))
def test_pushed_walking_one_transition_step_then_running(seed):
    """Seeds 0-9 of the push range (300-450 N), the paper's stop on (0.3 rad): 4-6 walking impacts at
    0.80-0.95 m/s (measured 0.84-0.90), the change at the first impact after 4 s, one transition step
    (stance 0.52 s against the design's 0.534, flight 0.15 s), then 20 running steps with flight, the
    knee error below 0.15 rad (measured at most 0.10). The report holds 200 running steps."""
    r = walk_to_run(seed, running_steps=20, env_kwargs={"knee_error_limit": 0.3})
    assert r["ended"] is None
    assert 300.0 <= r["push_peak"] <= 450.0
    assert 4 <= r["walking_impacts"] <= 6 and 0.80 < r["walking_speed"] < 0.95
    assert 4.0 < r["change_time"] < 4.0 + 0.75  # a walking step after the command
    assert r["transition_stance_time"] == pytest.approx(0.53, abs=0.04)
    assert r["transition_flight_time"] == pytest.approx(0.15, abs=0.03)
    assert r["running_steps"] == 20
    assert 0.5 < r["step_time"] < 0.62 and 0.13 < r["flight_time"] < 0.18
    assert r["peak_knee_error_env"] < 0.15


def test_knee_error_stop_ends_a_collapse_before_the_fall():
    """No torque from rest: with the stop (0.3 rad) the episode ends as ``knee_tracking_error`` while the
    hip is still above 0.7 m; without it (the default) it ends later as ``hip_too_low``."""
    ends = {}
    for limit in (0.3, None):
        env = gym.make("RabbitWalkToRun-v0", knee_error_limit=limit)
        env.reset(seed=0)
        steps = 0
        while steps < 1000:
            _, _, terminated, _, info = env.step(np.zeros(4))
            steps += 1
            if terminated:
                break
        ends[limit] = (info["termination_reason"], steps, info["z_position"], info["knee_error"])
    assert ends[0.3][0] == "knee_tracking_error" and ends[0.3][2] > 0.7 and ends[0.3][3] > 0.3
    assert ends[None][0] == "hip_too_low" and ends[None][1] > ends[0.3][1] + 50


def test_knee_error_stop_fires_when_the_torque_saturates():
    """The paper's cause: the running controller's torque saturated at 60 N m (the transition asks for
    90) leaves the stance knee behind in the transition step: the stop ends it before any running step."""
    r = walk_to_run(0, running_steps=5, env_kwargs={"knee_error_limit": 0.3}, running_kwargs={"torque_saturation": 60})
    assert r["ended"] == "knee_tracking_error" and r["running_steps"] == 0
    assert 4.0 < r["duration"] < 6.0


def test_push_comes_from_the_seed_and_acts_at_the_hip():
    """The peak is drawn from the seed within the range, fixed by the option ``push_force``; the force
    is a half sine (impulse 2 F T / pi); without a push the robot stays standing (no impact in 2 s)."""
    env = gym.make("RabbitWalkToRun-v0")
    peaks = []
    for seed in (0, 0, 1):
        env.reset(seed=seed)
        peaks.append(env.unwrapped.push_peak)
    assert peaks[0] == peaks[1] != peaks[2] and all(300.0 <= p <= 450.0 for p in peaks)
    env.reset(seed=0, options={"push_force": 400.0})
    impulse = sum(env.step(np.zeros(4))[4]["push_force"] * env.unwrapped.dt for _ in range(200))
    assert impulse == pytest.approx(2 * 400.0 * 0.2 / np.pi, rel=0.02)
    expert = baselines.make_expert(env)
    assert isinstance(expert, RabbitWalkToRunController)
    obs, info = env.reset(seed=0, options={"push_force": 0.0})
    expert.reset()
    for _ in range(1000):
        obs, _, terminated, _, info = env.step(expert.act(obs))
        assert not terminated
    assert expert.events == [] and abs(info["x_velocity"]) < 0.01


def test_without_the_run_command_it_walks_on():
    """``run_time=None``: no transition, and no ``stopped_running`` end for walking (8 s)."""
    env = gym.make("RabbitWalkToRun-v0", run_time=None)
    expert = baselines.make_expert(env)
    obs, _ = env.reset(seed=0)
    expert.reset()
    for _ in range(4000):
        obs, _, terminated, _, info = env.step(expert.act(obs))
        assert not terminated and obs[-1] == 0.0
    assert expert.mode == "walking" and len(expert.events) >= 10 and info["x_position"] > 5.0
