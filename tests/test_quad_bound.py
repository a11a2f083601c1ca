"""QuadBound-v0: the bound's expert (virtual-leg controller, front and rear pairs; [Raibert86] Sec. IV).

Short runs (10 s) of ``QuadrupedController`` on ``QuadrupedEnv(gait="bound")``. The tolerances
were measured on 10 s runs at 0.5, 0.7, 0.9, 1.0 and 1.2 m/s, seeds 0-3 (whole strides after
4 s, ``evaluate.stride_metrics``), with the bound's defaults (start-up hold of 0.2 s,
``landing_extension`` 0.02 m): all 20 runs lasted 10 s; the stride speed error was -0.029 to +0.043
m/s (before ``landing_extension``: -0.077 to -0.030; the 60 s figures are within 0.02 m/s), the
per-stride pitch amplitude 8.1-9.0 deg and the peak pitch after the first second 8.9-11.8 deg
(19-26 deg before, over the whole run). The 60 s figures over all seeds are in
``reports/quadruped/bound.md``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from legged_envs.baselines.quadruped.virtual_leg import GAIT_DEFAULTS, PAPER_OFF, START_UP_TIME, QuadrupedController
from legged_envs.quadruped import GAIT_COMMAND_RANGE, QuadrupedEnv
from legged_envs.train.studies.quadruped.evaluate import evaluate_expert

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
    """10 s without a fall; the mean forward speed over the whole strides after 4 s within 0.06 m/s
    of the command (measured -0.029 to +0.043 m/s over 20 runs, seeds 0-3 at 0.5-1.2 m/s)."""
    r = evaluate_expert((speed, 0.0), seconds=10.0, seed=seed, settle=4.0, env_kwargs=BOUND)
    assert r["survived"], (r["t_end"], r["termination_reason"])
    assert r["strides"] >= 15  # stride period ~0.32 s: 18-19 strides in 6 s
    assert abs(r["stride_speed_error"][0]) < 0.06
    assert abs(r["stride_speed_error"][1]) < 0.01  # commanded zero sideways


def test_pitching_is_not_a_fall():
    """The body pitches by design in the bound (per-stride amplitude 8-9 deg, peak 9-12 deg after the
    first second over the 20 runs of the module docstring; here 8.7 deg and, over the whole run with
    the start-up, 10.5 deg, measured), which the termination rule
    (|pitch| > max_tilt = 0.6 rad) does not call a fall; the trot at the same speed pitches far less
    (its amplitude measured below 2 deg)."""
    bound = evaluate_expert((0.9, 0.0), seconds=8.0, seed=0, settle=3.0, env_kwargs=BOUND, record=True)
    trot = evaluate_expert((0.9, 0.0), seconds=6.0, seed=0, settle=3.0)
    peak = float(np.abs(bound.pop("trace")["pitch"]).max())
    assert bound["survived"]
    assert bound["pitch_amplitude_deg"] > 5.0
    assert math.degrees(peak) > 7.0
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
        for name in ("pitch_rhythm", "pitch_torque_limit", "heading_fore_aft"):
            assert ctrl.params[name] == PAPER_OFF[name]
    # a keyword given explicitly wins over the gait's default
    assert QuadrupedController(bound, pitch_rhythm=0.0).params["pitch_rhythm"] == 0.0
    assert GAIT_COMMAND_RANGE["bound"][1] == (0.0, 0.0)


def test_bound_parameters_are_the_bound_preset():
    """The bound's controller runs the ``bound`` preset (``params.BOUND``: the trot's parameters,
    ``GAIT_DEFAULTS["bound"]`` and the bound's pitch gains), ``paper=True`` that with ``PAPER_OFF``;
    ``hip_rate_feedforward`` (removed, measured worse) is no keyword."""
    import dataclasses

    from legged_envs.baselines.quadruped.params import BOUND, paper

    bound = _constants("bound")
    k_v_hip = QuadrupedController(bound).params.k_v_hip
    assert QuadrupedController(bound).params == dataclasses.replace(BOUND, k_v_hip=k_v_hip)
    assert QuadrupedController(bound, paper=True).params == dataclasses.replace(paper(BOUND), k_v_hip=k_v_hip)
    assert QuadrupedController(bound, paper=True).params.k_p_pitch == 200.0  # tuning, not an addition
    with pytest.raises(TypeError, match="unexpected keyword argument 'hip_rate_feedforward'"):
        QuadrupedController(bound, hip_rate_feedforward=True)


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


@pytest.mark.parametrize(("speed", "seed", "t_fall"), [(1.2, 0, 2.35), (1.0, 2, 4.0)])
def test_start_up_hold_of_the_bound(speed, seed, t_fall):
    """The bound holds the start-up thrust of pair A for 0.2 s (``GAIT_DEFAULTS["bound"]``), the trot
    and the pace for ``START_UP_TIME`` (0.12 s); with 0.12 s and without ``landing_extension`` these two
    runs fall (measured on the model's gripping contacts at 2.35 s and 4.0 s, body_tipped; 4 of 30 runs
    of 10 s at 0.5, 0.7, 0.9, 1.0, 1.2 m/s, seeds 0-5; on the earlier creeping contacts 5 of 30), with
    the defaults all 30 last the 10 s."""
    bound = _constants("bound")
    assert QuadrupedController(bound).params["start_up_time"] == 0.2
    assert QuadrupedController(bound, paper=True).params["start_up_time"] == 0.0
    for gait in ("trot", "pace"):
        assert QuadrupedController(_constants(gait)).params["start_up_time"] == START_UP_TIME == 0.12
    short = evaluate_expert(
        (speed, 0.0),
        seconds=10.0,
        seed=seed,
        env_kwargs=BOUND,
        controller_kwargs={"start_up_time": 0.12, "landing_extension": math.inf},
    )
    assert not short["survived"]
    assert abs(short["t_end"] - t_fall) < 0.1
    assert evaluate_expert((speed, 0.0), seconds=10.0, seed=seed, env_kwargs=BOUND)["survived"]


def _hydraulic_targets(ctrl: QuadrupedController, action: np.ndarray) -> np.ndarray:
    """The four hydraulic-length set points (m) of an action (``ctrl[2::3] = w_d - w_min``)."""
    c = ctrl.constants
    return (c["ctrl_mid"] + c["ctrl_half"] * action)[2::3] + c["hydraulic_length_range"][0]


@pytest.mark.parametrize("extension", [0.02, math.inf])
def test_landing_extension_limits_the_lengthening_of_a_short_landing(extension):
    """``landing_extension`` (bound: 0.02 m; off: inf, PAPER_OFF): a pair that landed with its
    hydraulic length short of L2 is lengthened in loading and compression to at most its touchdown
    length plus ``landing_extension``, in thrust to that plus L3 - L2; off, the Table I schedule
    (L2, L3). The run-level effect (module docstring; the landing table of reports/quadruped/bound.md):
    at 0.5 m/s the short landings (down to 0.344 m) took up to 91-121 J of hydraulic work in one
    stance and started the spells of long flights that ended in the falls; with it, at most 9.5 J and
    the longest flight 70-105 ms (60 s runs, 0.5-1.2 m/s, seeds 0-2)."""
    env = QuadrupedEnv(gait="bound")
    ctrl = QuadrupedController(env.design_constants, landing_extension=extension)
    p = ctrl.params
    assert QuadrupedController(env.design_constants).params["landing_extension"] == 0.02
    obs, _ = env.reset(seed=0, options={"command": [0.7, 0.0]})
    ctrl.reset()
    seen = set()
    for _ in range(600):  # 3 s: every phase of both pairs' stances
        before = (ctrl.state - 1) % 5 + 1
        if not ctrl.memory.starting and before in (1, 2, 3) and ctrl.touchdown_length < math.inf:
            ctrl.memory.touchdown_length = 0.38  # as if the support pair had landed short of L2
        pair = ctrl.support_pair
        action = ctrl.act(obs)
        phase = (ctrl.state - 1) % 5 + 1
        # (on the gripping contact loading lasts one control step: phase 1 is seen at the landing
        # step, with the touchdown length the controller has just recorded)
        landing = before == 5 and phase == 1
        same_stance = before in (1, 2, 3) and ctrl.support_pair == pair
        if not ctrl.memory.starting and (same_stance or landing) and phase in (1, 2, 3):
            support = list(ctrl.support_pair)
            targets = _hydraulic_targets(ctrl, action)[support]
            low, high = ctrl.constants["hydraulic_length_range"]
            # (where eq. (9)'s differential takes a leg to its stop the mean is not the schedule's)
            if low + 1e-9 < targets.min() and targets.max() < high - 1e-9:
                top = ctrl.touchdown_length + extension + (p["L3"] - p["L2"] if phase == 3 else 0.0)
                expected = min({1: p["L2"], 2: p["L2"], 3: p["L3"]}[phase], top)
                # tolerance: the action is float32, rounded by at most 2^-24 (times ctrl_half: m)
                rounding = float(ctrl.constants["ctrl_half"][2::3].max()) * 2.0**-24
                assert abs(float(targets.mean()) - expected) < 1e-9 + rounding, (phase, targets, expected)
                seen.add(phase)
        obs, _, terminated, _, _ = env.step(action)
        if terminated:
            break
    env.close()
    assert seen == {1, 2, 3}
    with pytest.raises(ValueError, match="landing_extension"):
        QuadrupedController(_constants("bound"), landing_extension=-0.01)
