"""QuadBound-v0: the bound's expert (virtual-leg controller, front and rear pairs; [Raibert86] Sec. IV).

Short runs (10 s) of ``QuadrupedController`` on ``QuadrupedEnv(gait="bound")``. The tolerances
were measured on 10 s runs at 0.5, 0.7, 0.9, 1.0 and 1.2 m/s, seeds 0-3 (whole strides after
4 s, ``evaluate.stride_metrics``), with the bound's start-up hold of 0.2 s (``start_up_time``):
all 20 runs lasted 10 s (17 of 20 with the 0.12 s hold of the trot and the pace, the three falls
at 2.8-5.1 s); the stride speed error was -0.077 to -0.030 m/s (the speed integral is still
settling at 4-10 s; the 60 s figures are within 0.05 m/s), the per-stride pitch amplitude 8.0-9.0
deg and the peak pitch 19-26 deg. The 60 s figures over all seeds are in
``reports/quadruped/bound.md``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.quadruped.evaluate import evaluate_expert
from baselines.quadruped.virtual_leg import GAIT_DEFAULTS, PAPER_OFF, START_UP_TIME, QuadrupedController
from legged_envs.quadruped import GAIT_COMMAND_RANGE, QuadrupedEnv

BOUND = {"gait": "bound"}
#: the bound's additions (the keywords of GAIT_DEFAULTS["bound"])
BOUND_KEYWORDS = tuple(GAIT_DEFAULTS["bound"])


def _constants(gait: str) -> dict:
    env = QuadrupedEnv(gait=gait)
    try:
        return env.design_constants
    finally:
        env.close()


@pytest.mark.parametrize(("speed", "seed"), [(0.7, 0), (0.9, 1), (1.2, 0)])
def test_bound_runs_and_tracks_over_whole_strides(speed, seed):
    """10 s without a fall; the mean forward speed over the whole strides after 4 s within 0.09 m/s
    of the command (measured -0.077 to -0.030 m/s over 20 runs, seeds 0-3 at 0.5-1.2 m/s)."""
    r = evaluate_expert((speed, 0.0), seconds=10.0, seed=seed, settle=4.0, env_kwargs=BOUND)
    assert r["survived"], (r["t_end"], r["termination_reason"])
    assert r["strides"] >= 15  # stride period ~0.32 s: 18-19 strides in 6 s
    assert abs(r["stride_speed_error"][0]) < 0.09
    assert abs(r["stride_speed_error"][1]) < 0.01  # commanded zero sideways


def test_pitching_is_not_a_fall():
    """The body pitches by design in the bound (per-stride amplitude 8-9 deg, peak 19-26 deg over the
    20 runs of the module docstring; here 8.8 and 20.5 deg, measured), which the termination rule
    (|pitch| > max_tilt = 0.6 rad) does not call a fall; the trot at the same speed pitches far less
    (its amplitude measured below 2 deg)."""
    bound = evaluate_expert((0.9, 0.0), seconds=8.0, seed=0, settle=3.0, env_kwargs=BOUND, record=True)
    trot = evaluate_expert((0.9, 0.0), seconds=6.0, seed=0, settle=3.0)
    peak = float(np.abs(bound.pop("trace")["pitch"]).max())
    assert bound["survived"]
    assert bound["pitch_amplitude_deg"] > 5.0
    assert math.degrees(peak) > 10.0
    assert peak < QuadrupedEnv(gait="bound")._max_tilt
    assert trot["survived"]
    assert bound["pitch_amplitude_deg"] > 3.0 * trot["pitch_amplitude_deg"]


def test_paper_switch_turns_the_bound_additions_off():
    """Each addition is a keyword with the bound's value in GAIT_DEFAULTS; paper=True sets PAPER_OFF
    (all off); the trot and the pace take the PAPER_OFF values, so they run without them."""
    bound = _constants("bound")
    on = QuadrupedController(bound)
    off = QuadrupedController(bound, paper=True)
    assert set(BOUND_KEYWORDS) >= {"pitch_rhythm", "pitch_torque_limit", "heading_fore_aft", "roll_by_length"}
    for name in BOUND_KEYWORDS:
        assert on.params[name] == GAIT_DEFAULTS["bound"][name]
        assert on.params[name] != PAPER_OFF[name]
        assert off.params[name] == PAPER_OFF[name]
    for gait in ("trot", "pace"):
        ctrl = QuadrupedController(_constants(gait))
        for name in ("pitch_rhythm", "pitch_torque_limit", "hip_rate_feedforward", "heading_fore_aft"):
            assert ctrl.params[name] == PAPER_OFF[name]
    # a keyword given explicitly wins over the gait's default
    assert QuadrupedController(bound, pitch_rhythm=0.0).params["pitch_rhythm"] == 0.0
    assert GAIT_COMMAND_RANGE["bound"][1] == (0.0, 0.0)


def test_paper_controller_alone_falls_in_the_bound():
    """Table I with the pairs regrouped and eqs. (3)-(10) alone (paper=True) do not bound on this
    body: measured mean 2.6 s to a fall over 20 runs (0.5-1.2 m/s, seeds 0-3), none lasting 20 s;
    the defaults at the same command last the 10 s."""
    paper = evaluate_expert(
        (0.9, 0.0), seconds=10.0, seed=0, settle=0.0, env_kwargs=BOUND, controller_kwargs={"paper": True}
    )
    assert not paper["survived"]
    assert paper["termination_reason"] == "body_tipped"
    assert paper["t_end"] < 8.0


@pytest.mark.parametrize(("speed", "seed", "t_fall"), [(0.5, 0, 5.1), (1.2, 2, 2.8)])
def test_start_up_hold_of_the_bound(speed, seed, t_fall):
    """The bound holds the start-up thrust of pair A for 0.2 s (``GAIT_DEFAULTS["bound"]``), the trot
    and the pace for ``START_UP_TIME`` (0.12 s); with 0.12 s these two runs fell (measured at 5.12 s
    and 2.78 s, body_tipped), with 0.2 s they last the 10 s (20 of 20 runs of 10 s, seeds 0-3)."""
    bound = _constants("bound")
    assert QuadrupedController(bound).params["start_up_time"] == 0.2
    assert QuadrupedController(bound, paper=True).params["start_up_time"] == 0.0
    for gait in ("trot", "pace"):
        assert QuadrupedController(_constants(gait)).params["start_up_time"] == START_UP_TIME == 0.12
    short = evaluate_expert(
        (speed, 0.0), seconds=10.0, seed=seed, env_kwargs=BOUND, controller_kwargs={"start_up_time": 0.12}
    )
    assert not short["survived"]
    assert abs(short["t_end"] - t_fall) < 0.1
    assert evaluate_expert((speed, 0.0), seconds=10.0, seed=seed, env_kwargs=BOUND)["survived"]
