"""The one set of episode metrics every report of the suite uses, computed from a :class:`Trace`.

Every figure is a function of one trace (:mod:`legged_envs.rollout`) and the settling time:

==========================  ===========================================================
``return``                  sum of the rewards
``survived``                the episode did not terminate (no fall)
``survival_time``           simulated seconds until the fall or the end (s)
``termination_reason``      the env's reason, None if it did not terminate
``speed_error_rms``         RMS over ``t > settling_time`` of |v - v_cmd| (m/s)
``steady_state_speed_error``  |mean of v - v_cmd| over the second half of the episode (m/s)
``distance``                x at the end minus x at the reset (m)
``pitch_rms_deg``           RMS body pitch over ``t > settling_time`` (deg)
``pitch_max_deg``           largest |pitch| over ``t > settling_time`` (deg)
``roll_rms_deg``            RMS body roll over ``t > settling_time`` (deg; None without roll)
``attitude_rms_deg``        RMS of sqrt(pitch^2 + roll^2) over ``t > settling_time`` (deg)
``cost_of_transport``       actuator work / (weight x |distance|); NaN under 5 cm of travel
``peak_effort``             largest |actuator force| / its limit over the episode
``policy_ms_per_step``      wall-clock milliseconds per policy call
==========================  ===========================================================

Tracking, steady-state, attitude and cost-of-transport figures are NaN when the episode ends
before the settling time: a policy that falls is never shown with better figures than one that
runs (a fall at 1 s would otherwise give a "steady state" and a cost of transport). The
velocity compared with the command is :func:`tracked_velocity`: the environment's own
``info["tracked_velocity"]``, in the command's frame (QuadTrot: the heading frame).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from legged_envs.rollout import Trace

__all__ = ["MIN_TRAVEL", "SETTLING_TIME", "episode_metrics", "heading_departure", "speed_error", "tracked_velocity"]

#: seconds at the start of an episode that tracking and attitude figures leave out, while
#: the robot gets going (about as long as the hopper's run-up to speed)
SETTLING_TIME = 5.0

#: distance (m) under which the cost of transport is not defined (NaN)
MIN_TRAVEL = 0.05


def tracked_velocity(trace: Trace) -> np.ndarray:
    """The velocity compared with the command, (T x n_command): the environment's
    ``info["tracked_velocity"]``, in the command's own frame and order."""
    return trace["tracked_velocity"].reshape(len(trace), -1)


def speed_error(trace: Trace) -> np.ndarray:
    """Tracked velocity minus the command in force at each step (T x n_command)."""
    command = trace["command"].reshape(len(trace), -1)
    return tracked_velocity(trace) - command


def _rms_deg(angle: np.ndarray) -> float:
    return float(np.degrees(np.sqrt(np.mean(angle**2))))


def episode_metrics(trace: Trace, settling_time: float = SETTLING_TIME) -> dict[str, Any]:
    """The metrics of the module docstring for one episode."""
    if len(trace) == 0:
        raise ValueError("episode_metrics needs a trace of at least one step")
    t = trace.time
    settled = t > settling_time
    second_half = t > t[-1] / 2.0
    error = speed_error(trace)
    pitch = trace["pitch"]
    roll = trace.get("roll")
    tilt_squared = pitch**2 + (0.0 if roll is None else roll**2)
    distance = float(trace["x_position"][-1] - trace.initial_info["x_position"])
    work = float(np.sum(trace.get("actuator_work", np.zeros(1))))
    nan = float("nan")
    any_settled = bool(settled.any())
    return {
        "return": float(np.sum(trace.reward)),
        "survived": not trace.terminated,
        "survival_time": trace.duration,
        "termination_reason": trace.termination_reason,
        "speed_error_rms": float(np.sqrt(np.mean(np.sum(error[settled] ** 2, axis=1)))) if any_settled else nan,
        # a policy that falls before the settling time has no steady state and no cost of transport:
        # it is never shown with better figures than one that runs
        "steady_state_speed_error": float(np.linalg.norm(error[second_half].mean(axis=0))) if any_settled else nan,
        "distance": distance,
        "pitch_rms_deg": _rms_deg(pitch[settled]) if any_settled else nan,
        "pitch_max_deg": float(np.degrees(np.abs(pitch[settled]).max())) if any_settled else nan,
        "roll_rms_deg": None if roll is None else (_rms_deg(roll[settled]) if any_settled else nan),
        "attitude_rms_deg": float(np.degrees(np.sqrt(np.mean(tilt_squared[settled])))) if any_settled else nan,
        "cost_of_transport": work / (trace.mass * trace.gravity * abs(distance))
        if abs(distance) > MIN_TRAVEL and any_settled
        else nan,
        "peak_effort": float(np.max(np.abs(trace.actuator_force) / trace.actuator_limits)),
        "policy_ms_per_step": trace.policy_ms_per_step,
    }


def heading_departure(trace: Trace, limit_deg: float = 10.0) -> dict[str, float | None]:
    """How the heading left its start (a robot with ``info["yaw"]`` and ``info["yaw_rate"]``: the
    quadruped): ``heading_10deg_s``, the time |heading - heading at reset| first passed
    ``limit_deg`` (None if never), and ``peak_yaw_rate_deg_s``, the largest |heading rate| (deg/s)."""
    start = trace.initial_info["yaw"]
    heading = np.degrees(np.unwrap(np.r_[start, trace["yaw"]]) - start)
    beyond = np.flatnonzero(np.abs(heading[1:]) > limit_deg)
    return {
        "heading_10deg_s": float(trace.time[beyond[0]]) if beyond.size else None,
        "peak_yaw_rate_deg_s": float(np.degrees(np.abs(trace["yaw_rate"]).max())),
    }
