"""QuadPace-v0: the virtual-leg expert on the lateral pairs (A = left legs 1, 2; B = right legs 4, 3).

Short closed-loop runs (10 s of simulated time each). Tolerances come from measured runs (the
figures are in the comments: seed 0, whole strides from 5 s, ``evaluate.stride_metrics``), with
margin. At 10 s the sideways error is at most 0.031 m/s (with the roll servo at 1.5 times the
trot's gains and the per-step speed integral, before, it was still 0.09-0.19 m/s); the 60 s
figures over the whole grid are in ``reports/quadruped/pace.md``
(``python -m legged_envs.train.studies.quadruped.gaits --gait pace``).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import legged_envs  # noqa: F401  (registers the environments)
from legged_envs import baselines
from legged_envs.baselines.quadruped import PAPER_OFF, QuadrupedController
from legged_envs.baselines.quadruped.virtual_leg import GAIT_DEFAULTS
from legged_envs.quadruped import QuadrupedEnv
from legged_envs.train.studies.quadruped.evaluate import evaluate_expert, stride_boundaries

PACE = {"gait": "pace"}


def _run(command, seconds=10.0, seed=0, **controller_kwargs):
    return evaluate_expert(
        command, seconds=seconds, seed=seed, settle=5.0, env_kwargs=PACE, controller_kwargs=controller_kwargs
    )


@pytest.fixture(scope="module")
def forward_run():
    return evaluate_expert((0.75, 0.0), seconds=10.0, seed=0, settle=5.0, env_kwargs=PACE, record=True)


def test_pace_pairs_are_the_lateral_legs():
    ctrl = QuadrupedController(QuadrupedEnv(gait="pace").design_constants)
    assert ctrl.pairs == ((0, 1), (3, 2))


def test_expert_paces_without_falling_and_tracks_forward_speed(forward_run):
    r = forward_run
    assert r["survived"], r["termination_reason"]
    # measured: 8 whole strides from 5 s (period 0.6 s), stride speed error (+0.021, -0.008)
    assert r["strides"] >= 6
    assert abs(r["stride_speed_error"][0]) < 0.04
    assert abs(r["stride_speed_error"][1]) < 0.03


def test_lateral_pairs_touch_down_together_and_alternate(forward_run):
    trace = forward_run["trace"]
    c = np.stack([trace.observation(f"foot_contact_{leg}") for leg in range(1, 5)], axis=1) > 0.5
    sel = trace.time > 5.0
    left, right = c[sel][:, :2].any(axis=1), c[sel][:, 2:].any(axis=1)
    # a pace: the left legs and the right legs alternate, never a diagonal pair alone
    assert left.mean() > 0.3 and right.mean() > 0.3
    assert (left & right).mean() < 0.05
    assert forward_run["touchdown_spread_ms"] < 10.0
    assert forward_run["states_visited"] == list(range(1, 11))


@pytest.mark.parametrize(
    "command, lateral_tolerance",
    [
        ((0.0, 0.0), 0.05),  # measured lateral stride error -0.008
        ((1.0, 0.0), 0.05),  # -0.004
        ((0.5, 0.3), 0.08),  # -0.031
        ((0.5, -0.3), 0.08),  # +0.009
    ],
)
def test_expert_runs_and_tracks_over_whole_strides(command, lateral_tolerance):
    r = _run(command)
    assert r["survived"], r["termination_reason"]
    forward_error, lateral_error = r["stride_speed_error"]
    assert abs(forward_error) < 0.05  # measured |error| <= 0.013 (at (0.5, 0.3))
    assert abs(lateral_error) < lateral_tolerance
    if command[1]:
        # the body goes the commanded way sideways, at least two thirds of the command at 10 s
        # (measured: 0.269 and -0.291 m/s for +-0.3)
        lateral_speed = command[1] + lateral_error
        assert lateral_speed * np.sign(command[1]) > 0.2


def test_rolling_is_not_terminated_as_a_fall(forward_run):
    r = forward_run
    # the body rolls by design in the pace (measured stride amplitude 3.5 deg, peak |roll| 4.5
    # deg over 10 s; the trot's amplitude at the same command 0.22 deg), and the episode runs
    # on: the roll limit max_tilt (0.6 rad = 34 deg) leaves a margin of more than 3x
    assert r["roll_amplitude_deg"] > 2.5
    peak = np.degrees(np.abs(r["trace"]["roll"]).max())
    assert peak < math.degrees(QuadrupedEnv(gait="pace")._max_tilt) / 3.0
    assert r["survived"]
    trot = evaluate_expert((0.75, 0.0), seconds=6.0, seed=0, settle=3.0)
    assert trot["roll_amplitude_deg"] < 0.2 * r["roll_amplitude_deg"]


def test_pace_survives_command_resampling():
    # gymnasium.make's default command range for the pace, resampled every 2 s (measured: 2000
    # steps without termination for seeds 0-2)
    env = gym.make("QuadPace-v0", command_resample_interval=2.0)
    expert = baselines.make_expert(env)
    obs, _ = env.reset(seed=1)
    expert.reset()
    for _ in range(2000):
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        assert not terminated, info.get("termination_reason")
        if truncated:
            break
    env.close()


def test_stride_boundaries_are_lift_offs_of_pair_a(forward_run):
    trace = forward_run["trace"]
    edges = stride_boundaries(trace, ((0, 1), (3, 2)))
    c = np.stack([trace.observation(f"foot_contact_{leg}") for leg in (1, 2)], axis=1) > 0.5
    on = c.any(axis=1)
    assert len(edges) > 10
    assert (~on[edges]).all() and on[edges - 1].all()
    period = np.diff(trace.time[edges])
    assert abs(period[-5:].mean() - forward_run["stride_period"]) < 0.05


def test_paper_switch_turns_the_pace_additions_off():
    constants = QuadrupedEnv(gait="pace").design_constants
    default = QuadrupedController(constants)
    paper = QuadrupedController(constants, paper=True)
    trot = QuadrupedController(QuadrupedEnv().design_constants)
    additions = GAIT_DEFAULTS["pace"]
    assert additions, "the pace has additions"
    for name, value in additions.items():
        assert name in PAPER_OFF
        assert default.params[name] == value != PAPER_OFF[name]
        assert paper.params[name] == PAPER_OFF[name]
        assert trot.params[name] == PAPER_OFF[name]  # the trot runs none of them
    # an explicit keyword wins over the gait default
    assert QuadrupedController(constants, command_slew=math.inf).params["command_slew"] == math.inf
    # in behaviour: the default start-up thrusts on all four legs; the paper's shortens pair B
    env = QuadrupedEnv(gait="pace")
    obs, _ = env.reset(seed=0)
    lo, hi = constants["hydraulic_length_range"]
    for ctrl, expected in ((default, default.params["L3"]), (paper, paper.params["L1"])):
        ctrl.reset()
        w_b = ctrl.act(obs)[3 * 3 + 2] * env.unwrapped._ctrl_half[11] + env.unwrapped._ctrl_mid[11] + lo
        assert w_b == pytest.approx(expected, abs=1e-6)
    assert hi > paper.params["L3"]


@pytest.mark.parametrize(
    "name, value",
    [
        ("command_slew", 0.0),
        ("command_slew", -1.0),
        ("roll_gain_scale", 0.0),
        ("stride_integral", -0.01),
        ("stride_integral", math.inf),
    ],
)
def test_bad_pace_keywords_raise(name, value):
    with pytest.raises(ValueError, match=name):
        QuadrupedController(QuadrupedEnv(gait="pace").design_constants, **{name: value})


def test_unknown_keyword_is_refused_in_one_line_with_the_closest_one():
    """A keyword that is not a parameter (``roll_rocking``: removed, measured worse) is a TypeError
    naming it and, where one is close, the keyword meant."""
    constants = QuadrupedEnv(gait="pace").design_constants
    with pytest.raises(
        TypeError, match=r"unexpected keyword argument 'roll_gain_scal'; did you mean 'roll_gain_scale'\?"
    ):
        QuadrupedController(constants, roll_gain_scal=2.0)
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'roll_rocking'") as raised:
        QuadrupedController(constants, roll_rocking=0.1)
    assert "\n" not in str(raised.value)
    assert "roll_rocking" not in PAPER_OFF and "roll_rocking" not in GAIT_DEFAULTS["pace"]


def _controller_trace(command, seconds, **controller_kwargs):
    """Step the pace expert for ``seconds``; per step the state, the integral and the velocity of eq. (3)."""
    env = QuadrupedEnv(gait="pace")
    ctrl = QuadrupedController(env.design_constants, **controller_kwargs)
    obs, _ = env.reset(seed=0, options={"command": list(command)})
    ctrl.reset()
    states, offsets, forward = [], [], []
    for _ in range(round(seconds / env.dt)):
        obs, _, terminated, _, _ = env.step(ctrl.act(obs))
        assert not terminated
        states.append(ctrl.state)
        offsets.append(ctrl.placement_offset.copy())
        forward.append(ctrl.velocity[0])
    env.close()
    return np.array(states), np.array(offsets), np.array(forward)


def test_stride_integral_updates_once_per_whole_stride():
    states, offsets, _ = _controller_trace((0.5, 0.3), 6.0)
    changed = np.flatnonzero(np.any(np.diff(offsets, axis=0) != 0, axis=1)) + 1
    lift_off_a = np.flatnonzero((states[1:] == 5) & (states[:-1] != 5)) + 1
    lift_off_b = np.flatnonzero((states[1:] == 10) & (states[:-1] != 10)) + 1
    # the integral moves at lift-offs of pair A only (one update a stride, two steps)
    assert set(changed) <= set(lift_off_a)
    assert len(changed) >= len(lift_off_a) - 1 and len(lift_off_b) >= len(lift_off_a) - 1
    # stride_integral=0: the per-step integral (k_i) of the trot, at the lift-offs of both pairs
    states, offsets, _ = _controller_trace((0.5, 0.3), 6.0, stride_integral=0.0)
    changed = set(np.flatnonzero(np.any(np.diff(offsets, axis=0) != 0, axis=1)) + 1)
    lift_off_b = set(np.flatnonzero((states[1:] == 10) & (states[:-1] != 10)) + 1)
    assert changed & lift_off_b


def test_thrust_velocity_takes_the_forward_speed_of_the_thrust():
    states, _, forward = _controller_trace((0.25, 0.0), 3.0)
    moved = np.flatnonzero(np.diff(forward) != 0) + 1
    # the forward velocity of eq. (3) moves in the thrust states (3, 8) only
    assert len(moved) > 20 and np.isin(states[moved], (3, 8)).all()
    states, _, forward = _controller_trace((0.25, 0.0), 3.0, thrust_velocity=False)
    moved = np.flatnonzero(np.diff(forward) != 0) + 1
    # the trot's: the stance average, set at lift-off (states 5, 10)
    assert len(moved) > 4 and np.isin(states[moved], (5, 10)).all()


def test_paper_pace_turns_away_which_is_why_it_makes_no_forward_speed():
    """The paper's controller (no yaw control) paces in place: the heading leaves by 10 deg within
    2 s and the yaw rate reaches hundreds of deg/s, so the heading-frame speed stays near zero
    (the paper table of reports/quadruped/pace.md). Measured at 1.0 m/s, 3 s: past 10 deg at 1.3 /
    1.7 s (seeds 0 / 1), peak |yaw rate| 189 deg/s; the expert: never past 10 deg, peak 9 deg/s."""
    paper = evaluate_expert(
        (1.0, 0.0), seconds=3.0, seed=0, settle=1.5, env_kwargs=PACE, controller_kwargs={"paper": True}
    )
    assert paper["heading_10deg_s"] is not None and paper["heading_10deg_s"] < 2.5
    assert paper["peak_yaw_rate_deg_s"] > 100.0
    expert = evaluate_expert((1.0, 0.0), seconds=3.0, seed=0, settle=1.5, env_kwargs=PACE)
    assert expert["heading_10deg_s"] is None and expert["peak_yaw_rate_deg_s"] < 30.0
