"""RABBIT's HZD walking gait (``baselines/data/rabbit_walking_gaits.json``) and its expert.

The walking of Westervelt, Grizzle, Koditschek 2003 from which [Morris06] Sec. 5.2 started
running: :mod:`legged_envs.train.studies.rabbit.walking_design` (the gait),
:mod:`legged_envs.baselines.rabbit.walking` (the controller in ``RabbitRunEnv``). About 15 s in all.
"""

from __future__ import annotations

import numpy as np
import pytest

from legged_envs.baselines.rabbit.gaits import load_gaits, walking_gaits_path
from legged_envs.baselines.rabbit.walking import walk
from legged_envs.train.studies.rabbit.walking_design import (
    WalkingProblem,
    WalkingSettings,
    restricted_map,
    zero_dynamics_steps,
)


@pytest.fixture(scope="module")
def gait():
    gaits = load_gaits(walking_gaits_path())
    assert len(gaits) == 1
    return gaits[0]


def test_stored_walking_gait_satisfies_its_constraints_and_is_periodic(gait):
    """Re-evaluated in the design model from its stored design vector: every EQ within 1e-4
    (periodicity after impact and relabeling, the swing foot on the ground at theta_s^-, 0.8 m/s),
    every INEQ >= -1e-4; the Sec. 4.4 figures inside their limits (not the margins)."""
    info = gait.info
    assert (
        info["walking"]
        and info["feasible"]
        and info["command"].startswith(
            ("python -m legged_envs.train.studies.rabbit.walking_design", "python -m baselines.rabbit.walking_design")
        )
    )
    assert info["relaxed_limits"] == []
    prob = WalkingProblem(info["target_speed"], WalkingSettings(**info["settings"]))
    x = np.array(info["design_vector"])
    prob.setup_sizes(x)
    _, eq, ineq = prob.evaluate(x)
    assert np.abs(eq).max() < 1e-4
    assert ineq.min() > -1e-4
    m = prob.metrics(prob.simulate(x))
    assert m["speed"] == pytest.approx(0.8, abs=1e-4)
    assert m["periodicity_error"] < 1e-5
    assert m["peak_torque"] < 100.0 and m["peak_joint_speed"] < 5.0
    assert m["max_friction_ratio"] < 0.7 and m["impact_friction_ratio"] < 0.7
    assert m["approach_angle_deg"] < 45.0 and m["min_normal_force"] > 0.0
    assert m["old_stance_foot_velocity_after_impact"][1] > 0.0  # it leaves the ground
    for key, value in info["design_metrics"].items():  # the stored figures are the design's
        assert np.asarray(m[key]) == pytest.approx(np.asarray(value), rel=1e-6, abs=1e-9), key


def test_restricted_poincare_map_is_a_contraction(gait):
    """The slope of rho on the walking zero dynamics (design model) is below 1 and equals
    delta_zero^2 (Westervelt et al. 2003: rho affine in zeta) within 0.005; its fixed point
    is the gait's zeta^- within 0.5 % (measured: slope 0.440, delta_zero^2 0.440)."""
    rm = restricted_map(gait)
    assert 0.0 < rm["slope"] < 1.0
    assert rm["slope"] == pytest.approx(rm["delta_zero_sq"], abs=5e-3)
    assert rm["zeta_star"] == pytest.approx(rm["zeta_orbit"], rel=5e-3)


def test_zero_dynamics_basin_edge(gait):
    """On the zero dynamics a step from the post-impact state with the rates scaled by less than
    about 0.81 does not reach theta_s^- (measured 0.8079, theta_s'^+ = 1.04 rad/s); faster starts
    walk faster (the table of ``reports/rabbit/walking.md``)."""
    zd = zero_dynamics_steps(gait, scales=(0.9, 1.0, 1.1))
    assert 0.78 < zd["lower_edge_scale"] < 0.84
    speeds = [r["speed"] for r in zd["rows"]]
    assert speeds == sorted(speeds) and speeds[1] == pytest.approx(0.8, abs=1e-4)


@pytest.mark.parametrize("seed", [0, 1])
def test_closed_loop_walks_in_mujoco(seed):
    """10 s in ``RabbitRunEnv(stopped_running_time=None)`` from the gait's post-impact state (noise
    of the seed): no fall, every step landed, mean speed within 0.05 m/s of 0.8 (measured, seeds
    0-4, 60 s: see ``reports/rabbit/walking.md``), the outputs held within 0.01 rad between impacts."""
    r = walk(seed, duration=10.0)
    assert not r["fell"] and r["survival"] == pytest.approx(10.0)
    assert r["steps"] >= 12
    assert abs(r["mean_speed"] - 0.8) < 0.05
    assert max(r["peak_abs_y"]) < 0.01
