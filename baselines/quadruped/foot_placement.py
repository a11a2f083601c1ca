"""Foot placement of [Raibert86], eqs. (3)-(4) and (7)-(8): the recovery pair's hips in flight.

The virtual foot is placed from the projection of the COM at

    x_fd = xdot T_s / 2 + k_x (xdot - xdot_d),    y_fd = ydot T_s / 2 + k_y (ydot - ydot_d)

(eqs. (3)-(4)), with ``T_s`` the last stance's duration and ``xdot``, ``ydot`` the velocity
estimated the paper's way: the feet fixed in stance, hip kinematics and gyro
(:func:`velocity_estimate`), held in flight ("the control system assumes that the forward running
velocity does not change during flight"). The sideways velocity is the estimate averaged over the
thrust phase of the latest support, the forward one over the whole stance
(:func:`average_velocity`). Both feet of the recovery pair go to the virtual foot's target from
their own hips (eqs. (7)-(8)), turned into hip angles by the leg kinematics with the measured pitch
and roll (the kinematic transformation of Sec. V) at the landing length ``L2`` plus the spring's
stroke, and servoed there by eq. (10) (:func:`recovery_hips`). In loading the recovery hips are
held (Table I: "don't move hip B").

Additions, on every gait: a slow integral of the speed error per step (``k_i``, the error clipped
to ``integral_band``, the offset to ``max_offset``; ``k_i = 0`` gives eqs. (3)-(4)) shifts the
target, which removes the steady speed error the paper reports; with a yaw-rate command
(``turn_feedforward``) the velocity is expressed in the heading frame of the coming stance and each
foot lands turned about the COM by half the stance's commanded turn (the yaw analogue of the
neutral point ``xdot T_s / 2``). Hooks (:class:`Hooks`): ``slew_command``, ``thrust_velocity``,
``stride_integral``, ``start_up_both_pairs`` (the pace), ``stride_velocity`` (the bound; an option
of the pace).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from legged_envs.baselines.quadruped.body import Body
from legged_envs.baselines.quadruped.leg_kinematics import Rotation, hip_angles_to_foot
from legged_envs.baselines.quadruped.memory import Memory
from legged_envs.baselines.quadruped.params import STRIDE_BAND, Parameters
from legged_envs.baselines.quadruped.support_servo import Hips, hold


# ----------------------------------------------------------------------------------- hooks
def slew_command(p: Parameters, m: Memory, cmd: tuple[float, float], dt: float) -> tuple[float, float]:
    """The pace's ``command_slew``: the speed command followed moves toward the joystick's at most
    ``command_slew`` m/s per s. A step in the command asks a lateral pair for one big sideways step
    on top of its sway, which it cannot catch."""
    step = p.command_slew * dt
    s_x, s_y = m.slewed_command
    cmd = (s_x + min(max(cmd[0] - s_x, -step), step), s_y + min(max(cmd[1] - s_y, -step), step))
    m.slewed_command = cmd
    return cmd


def thrust_forward_velocity(m: Memory, v_x: float) -> None:
    """The pace's ``thrust_velocity``: the forward velocity of eq. (3) averaged over the thrust
    phase, as the sideways one is (a thrust sample; the stance average is then not taken)."""
    m.thrust_forward_sum += v_x
    m.velocity[0] = m.thrust_forward_sum / m.thrust_n


def stride_mean_error(m: Memory, command: np.ndarray) -> np.ndarray:
    """The ``stride_velocity`` of the bound (and an option of the pace): the feedback terms of eqs.
    (3)-(4) and the speed integral act on the mean velocity of the last whole stride (two steps),
    kept here at each lift-off; the neutral point keeps the last step's (Discussion: the running
    velocities "would normally vary on alternate steps"). The integral's error."""
    last = m.previous_step_velocity
    m.stride_mean_velocity = m.step_velocity if last is None else 0.5 * (last + m.step_velocity)
    m.previous_step_velocity = m.step_velocity
    return m.stride_mean_velocity - command


def stride_integral(
    p: Parameters, m: Memory, vstep_sum: np.ndarray, command: np.ndarray, error: np.ndarray
) -> tuple[float, np.ndarray]:
    """The pace's ``stride_integral``: the speed integral updated once per whole stride (two steps,
    lift-off of pair A to the next) from the stride's mean velocity, the error clipped to
    :data:`~legged_envs.baselines.quadruped.params.STRIDE_BAND`, with its own gain (Discussion: the velocities
    "vary on alternate steps, so the control system should accommodate those variations in a
    systematic way"). The gain and error of this lift-off (gain 0 at a lift-off of pair B)."""
    m.stride_sum += vstep_sum
    m.stride_n += m.vstep_n
    gain = 0.0
    if m.state == 5 and m.stride_n:
        error = m.stride_sum / m.stride_n - command
        error = np.clip(error, -STRIDE_BAND, STRIDE_BAND)
        gain = p.stride_integral
        m.stride_sum = np.zeros(2)
        m.stride_n = 0
    return gain, error


def hold_in_start_up(m: Memory) -> bool:
    """The pace's ``start_up_both_pairs`` (with the start-up thrust on all four legs,
    :mod:`~legged_envs.baselines.quadruped.leg_lengths`): the recovery pair holds its hips through the
    start-up, so the first flight is a vertical hop; standing on a lateral pair alone, the
    start-up would tip the body toward the other pair."""
    return m.starting


class Hooks(NamedTuple):
    """The named hooks of the foot placement (``None``: eqs. (3)-(4), (7)-(8) and the trot's
    additions alone)."""

    #: the pace: ``(p, m, cmd, dt) -> cmd`` (:func:`slew_command`)
    slew_command: Callable[..., tuple[float, float]] | None
    #: the pace: ``(m, v_x)`` (:func:`thrust_forward_velocity`)
    thrust_velocity: Callable[[Memory, float], None] | None
    #: the bound: ``(m, command) -> error`` (:func:`stride_mean_error`); the foot target's
    #: feedback terms then read ``m.stride_mean_velocity``
    stride_velocity: Callable[[Memory, np.ndarray], np.ndarray] | None
    #: the pace: ``(p, m, vstep_sum, command, error) -> (gain, error)`` (:func:`stride_integral`)
    stride_integral: Callable[..., tuple[float, np.ndarray]] | None
    #: the pace: ``(m) -> bool`` (:func:`hold_in_start_up`)
    start_up_both_pairs: Callable[[Memory], bool] | None


def hooks(p: Parameters) -> Hooks:
    """The hooks that ``p`` turns on."""
    return Hooks(
        slew_command=slew_command if p.command_slew < math.inf else None,
        thrust_velocity=thrust_forward_velocity if p.thrust_velocity else None,
        stride_velocity=stride_mean_error if p.stride_velocity else None,
        stride_integral=stride_integral if p.stride_integral else None,
        start_up_both_pairs=hold_in_start_up if p.start_up_both_pairs else None,
    )


# --------------------------------------------------------------------------- the velocity
def followed_command(p: Parameters, hooks: Hooks, m: Memory, cmd: tuple[float, float], dt: float):
    """The speed command the placement follows (forward, sideways; m/s), from the joystick's ``cmd``."""
    if hooks.slew_command is not None:
        cmd = hooks.slew_command(p, m, cmd, dt)
    m.last_command = cmd
    return cmd


def velocity_estimate(m: Memory, feet: list[list[float]], contact: list[bool], dt: float) -> tuple[float, float]:
    """The velocity estimate of Sec. V from the feet fixed in stance (hip kinematics and gyro;
    ``feet`` the soles from the COM in the heading frame): the mean motion of the feet down now and
    one step before; held while there are none."""
    if m.prev_feet is not None:
        before = m.prev_contact.tolist()
        both = [leg for leg in range(4) if contact[leg] and before[leg]]
        if both:
            prev = m.prev_feet.tolist()
            n = len(both)
            d_x = sum(feet[leg][0] - prev[leg][0] for leg in both) / n
            d_y = sum(feet[leg][1] - prev[leg][1] for leg in both) / n
            m.est_v = (-d_x / dt, -d_y / dt)
    return m.est_v


def start_thrust(m: Memory) -> None:
    """A new thrust phase: a new thrust average."""
    m.thrust_sum, m.thrust_n = 0.0, 0
    m.thrust_forward_sum = 0.0


def average_velocity(hooks: Hooks, m: Memory, phase: int, on_ground: bool, v_est: tuple[float, float]) -> None:
    """The velocity of eqs. (3)-(4) from this step's estimate ``v_est``: summed over the stance
    (forward) and averaged over the thrust phase (sideways: the velocity the body takes into the
    flight and the next stance) while the support pair is down in states 1-4; and summed over the
    whole step, lift-off to lift-off, flight included (the mean running speed the integral sees)."""
    v_x, v_y = v_est
    if phase != 5 and on_ground:
        m.stance_sum += v_x
        m.stance_n += 1
        if phase == 3:
            m.thrust_sum += v_y
            m.thrust_n += 1
            m.velocity[1] = m.thrust_sum / m.thrust_n
            if hooks.thrust_velocity is not None:
                hooks.thrust_velocity(m, v_x)
    sum_x, sum_y = m.vstep_sum
    m.vstep_sum = (sum_x + v_x, sum_y + v_y)
    m.vstep_n += 1


def end_of_step(p: Parameters, hooks: Hooks, m: Memory) -> None:
    """At a lift-off: the forward velocity of eq. (3) becomes the stance's average, the step's mean
    velocity ``step_velocity`` is taken and the speed integral ``placement_offset`` updated; the
    next step's sums start."""
    if m.stance_n and hooks.thrust_velocity is None:
        m.velocity[0] = m.stance_sum / m.stance_n
    m.stance_sum, m.stance_n = 0.0, 0
    vstep_sum = np.array(m.vstep_sum)
    m.step_velocity = vstep_sum / max(m.vstep_n, 1)
    command = np.array(m.last_command)
    error = m.step_velocity - command
    if hooks.stride_velocity is not None:
        error = hooks.stride_velocity(m, command)
    # saturate (not gate) the error: it limits the wind-up while speeding up without biasing the
    # integral when the step speed oscillates about the command
    error = np.clip(error, -p.integral_band, p.integral_band)
    gain = p.k_i
    if hooks.stride_integral is not None:
        gain, error = hooks.stride_integral(p, m, vstep_sum, command, error)
    m.placement_offset = np.clip(m.placement_offset + gain * error, -p.max_offset, p.max_offset)
    m.vstep_sum = (0.0, 0.0)
    m.vstep_n = 0


# ------------------------------------------------------------------------- the placement
def foot_target(p: Parameters, hooks: Hooks, m: Memory, cmd: tuple[float, float], yaw_command: float):
    """The virtual foot's target ``(x_f, y_f)`` from the projection of the COM (heading frame),
    eqs. (3)-(4) plus the speed integral, and half the stance's commanded turn (rad)."""
    v_x, v_y = m.velocity.tolist()
    turn = yaw_command if p.turn_feedforward else 0.0
    if turn:
        # the velocity in the heading frame of the coming stance: turned by the commanded yaw rate
        # over the time from the thrust phase to the middle of the next stance
        angle = turn * (0.75 * m.stance_time + m.flight_time)
        ca, sa = math.cos(angle), math.sin(angle)
        v_x, v_y = ca * v_x + sa * v_y, -sa * v_x + ca * v_y
    e_x, e_y = v_x, v_y
    if hooks.stride_velocity is not None:
        e_x, e_y = m.stride_mean_velocity.tolist()
    offset_x, offset_y = m.placement_offset.tolist()
    x_f = v_x * m.stance_time / 2.0 + p.k_x * (e_x - cmd[0]) + offset_x
    y_f = v_y * m.stance_time / 2.0 + p.k_y * (e_y - cmd[1]) + offset_y
    return x_f, y_f, turn * m.stance_time / 2.0


def hip_targets(body: Body, rot: Rotation, x_f: float, y_f: float, r: float) -> tuple[float, float]:
    """Hip angles that put a foot at (x_f, y_f) from its hip's projection (heading frame) with leg
    length ``r`` (the kinematic transformation of Sec. V), clipped to the joint ranges."""
    hx, hy = hip_angles_to_foot(rot, x_f, y_f, r)
    (hx_low, hx_high), (hy_low, hy_high) = body.hx_range, body.hy_range
    hx = hx_low if hx < hx_low else hx_high if hx > hx_high else hx
    return hx, (hy_low if hy < hy_low else hy_high if hy > hy_high else hy)


def recovery_hips(
    p: Parameters,
    body: Body,
    hooks: Hooks,
    m: Memory,
    phase: int,
    j: int,
    rot: Rotation,
    cmd: tuple[float, float],
    yaw_command: float,
    hips: Hips,
    tau_x: list[float],
    tau_y: list[float],
) -> None:
    """The hip torques of the recovery pair ``pairs[1 - j]`` (into ``tau_x``, ``tau_y``): held in
    loading (Table I), else both feet servoed (eq. (10)) to the virtual foot's target (eqs. (7)-(8))."""
    recovery = body.pairs[1 - j]
    start_up = hooks.start_up_both_pairs
    if phase == 1 or (start_up is not None and start_up(m)):
        hold(p, m, recovery, hips, tau_x, tau_y)  # "don't move hip B"
        return
    x_f, y_f, half_turn = foot_target(p, hooks, m, cmd, yaw_command)
    r_land = p.L2 + body.stroke
    hx, hy, hx_rate, hy_rate = hips
    k_p, k_v = p.k_p_hip, p.k_v_hip
    for leg in recovery:
        # each foot lands turned by half the stance's commanded turn about the COM
        hip_x, hip_y, _ = body.hip_rows[leg]
        hx_d, hy_d = hip_targets(body, rot, x_f - half_turn * hip_y, y_f + half_turn * hip_x, r_land)
        tau_x[leg] = -k_p * (hx[leg] - hx_d) - k_v * hx_rate[leg]
        tau_y[leg] = -k_p * (hy[leg] - hy_d) - k_v * hy_rate[leg]
        m.hold_valid[leg] = False
