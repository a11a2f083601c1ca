"""The support pair's hips: the attitude servo of [Raibert86] eqs. (5)-(6) and the heading servo.

In compression and thrust (Table I states 2-3, 7-8: "erect body with hip A") the body is erected
about the virtual hip by the linear servos

    u_x = -k_p,x (phi_P - phi_P,d) - k_v,x phidot_P,    u_y = -k_p,y (phi_R - phi_R,d) - k_v,y phidot_R

(eqs. (5)-(6), ``phi_P,d = phi_R,d = 0``), the virtual hip torque shared equally by the two hips of
the pair (eq. (23), ``tau = tau_1 + tau_2``). The paper's ``k_f f`` term turns a hydraulic valve
signal into a torque servo; here the hip actuators are torque sources, so it is implicit. A
positive ``hip_x`` torque pitches the body nose down and a positive ``hip_y`` torque rolls it right
side up (negative roll), hence the sign of the roll servo relative to eq. (6). In loading and
unloading the support hips have zero torque; in flight they hold the angles the legs had when they
left the ground (Table I: "don't move hip A", :func:`hold`, eq. (10)).

Addition, on every gait: the heading servo (:func:`heading_servo`; the paper controls no yaw).
With two feet pinned the axial leg forces make yaw unstable: a yawed body splays the legs sideways
in opposite directions, and the leg forces push the hips further the same way. Equal and opposite
sideways hip torques (no net roll torque) servo the heading error ``e`` (the heading estimate
against its reference, which turns at the commanded yaw rate): with the feet pinned, ``e`` splays
the pair by the antisymmetric sideways hip angle ``a = sum_i s_i hy_i / 2 = -g e`` (``s_i`` = +1
front, -1 rear leg; ``g = |x_hip| / r``), and the gains act on that angle. Hooks (:class:`Hooks`):
``servo_whole_stance``, ``roll_gain_scale`` (the pace), ``pitch_rhythm`` (with
``pitch_torque_limit``), ``roll_by_length``, ``heading_fore_aft`` (the bound).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from legged_envs.baselines.quadruped.body import Body
from legged_envs.baselines.quadruped.heading_estimate import HeadingEstimate
from legged_envs.baselines.quadruped.memory import Memory
from legged_envs.baselines.quadruped.params import Parameters

#: the hip angles and rates of legs 0..3: (hip_x, hip_y, hip_x_rate, hip_y_rate)
Hips = tuple[list[float], list[float], list[float], list[float]]


# ----------------------------------------------------------------------------------- hooks
def whole_stance(phase: int, on_ground: bool) -> bool:
    """The pace's ``servo_whole_stance``: the attitude servo also in loading and unloading while the
    pair touches the ground (Table I: zero hip torque there). A lateral pair supports the body half
    the hip spacing to the side of the COM, which rolls it fast while the torque is off."""
    return phase in (1, 4) and on_ground


def rhythmic_pitch(p: Parameters, body: Body, m: Memory, pitch: float, pitch_rate: float) -> float:
    """The bound's eq. (5) about a rhythmic reference (``pitch_rhythm`` = ``w_b`` rad/s; 0: the level
    reference), the virtual-hip torque clipped to ``pitch_torque_limit`` (Discussion: "it does not
    seem wise to servo the body to a fixed upright posture").

    Each stance of a bound reverses the pitch rate: the front pair lands rotating nose down and
    leaves rotating nose up, the rear pair the other way. The reference takes the rate of a stance
    of pair sign ``s`` (+1 front, -1 rear) from ``s w_b`` to ``-s w_b`` linearly over the pair's last
    stance time ``T_s``; its integral, the pitch reference, starts and ends at ``s w_b T_f / 2``
    (``T_f``: the last flight), so that the flight that follows takes the body to the mirror image
    and the oscillation is centred on level."""
    j = 0 if m.state <= 5 else 1
    sign = body.pair_front[j]
    omega = p.pitch_rhythm
    t_s = max(m.pair_stance_time[j], body.dt)
    x = min((m.time - m.touchdown_time) / t_s, 1.0)
    rate_d = sign * omega * (1.0 - 2.0 * x)
    pitch_d = sign * omega * (0.5 * m.flight_time + t_s * (x - x * x))
    u = -p.k_p_pitch * (pitch - pitch_d) - p.k_v_pitch * (pitch_rate - rate_d)
    limit = p.pitch_torque_limit
    return min(max(u, -limit), limit)


def stiffer_roll(p: Parameters, u_y: float) -> float:
    """The pace's ``roll_gain_scale``: the roll servo's output of eq. (6) times this factor. A
    lateral pair's offset support rolls the body every stance; a stiffer servo rocks it less."""
    return u_y * p.roll_gain_scale


def shared_roll_torque(u_y: float) -> float:
    """Eq. (23): each hip of the pair takes half the virtual hip's roll torque."""
    return 0.5 * u_y


def no_roll_torque(u_y: float) -> float:
    """The bound's ``roll_by_length``: no sideways hip torque for roll (roll is servoed by the pair's
    differential leg length, :mod:`~legged_envs.baselines.quadruped.leg_lengths`): for a pair standing side by
    side, a sideways torque on both legs is a lateral force at one end of the body, which yaws it."""
    return 0.0


def sideways_heading_torques(body: Body, j: int, r: list[float], u_yaw: float, tau_x, tau_y) -> None:
    """The heading servo's torque ``u_yaw`` as equal and opposite sideways hip torques of the front
    and rear legs of the support pair ``pairs[j]``, scaled by ``g = |x_hip| / r``."""
    a, b = body.pairs[j]
    g = body.pair_reach[j] / ((r[a] + r[b]) / 2)
    tau_y[a] += body.front_sign[a] * g * u_yaw
    tau_y[b] += body.front_sign[b] * g * u_yaw


def fore_aft_heading_torques(body: Body, j: int, r: list[float], u_yaw: float, tau_x, tau_y) -> None:
    """The bound's ``heading_fore_aft``: both legs of a bound pair sit at the same end of the body, so
    equal sideways torques would roll it (and push that end sideways); equal and opposite fore-aft
    torques of its left and right leg, ``-/+ u_yaw / 2``, give the yaw torque instead (a positive
    ``hip_x`` torque pushes its foot's end of the body back)."""
    a, b = body.pairs[j]
    tau_x[a] -= body.half_side[a] * u_yaw
    tau_x[b] -= body.half_side[b] * u_yaw


class Hooks(NamedTuple):
    """The named hooks of the support-hip servo (the defaults: eqs. (5)-(6) and the trot's heading
    servo)."""

    #: the pace: ``(phase, on_ground) -> bool``, servo in states 1 and 4 too (:func:`whole_stance`)
    servo_whole_stance: Callable[[int, bool], bool] | None
    #: the bound: ``(p, body, m, pitch, pitch_rate) -> u_x`` on the ground (:func:`rhythmic_pitch`)
    pitch_rhythm: Callable[..., float] | None
    #: the pace: ``(p, u_y) -> u_y`` (:func:`stiffer_roll`)
    roll_gain_scale: Callable[[Parameters, float], float] | None
    #: each hip's share of the roll torque: :func:`shared_roll_torque`, the bound's
    #: :func:`no_roll_torque` (``roll_by_length``)
    roll_torque: Callable[[float], float]
    #: the heading torques: :func:`sideways_heading_torques`, the bound's
    #: :func:`fore_aft_heading_torques` (``heading_fore_aft``)
    heading_torques: Callable[..., None]


def hooks(p: Parameters) -> Hooks:
    """The hooks that ``p`` turns on."""
    return Hooks(
        servo_whole_stance=whole_stance if p.servo_whole_stance else None,
        pitch_rhythm=rhythmic_pitch if (p.pitch_rhythm or p.pitch_torque_limit < math.inf) else None,
        roll_gain_scale=stiffer_roll if p.roll_gain_scale != 1.0 else None,
        roll_torque=no_roll_torque if p.roll_by_length else shared_roll_torque,
        heading_torques=fore_aft_heading_torques if p.heading_fore_aft else sideways_heading_torques,
    )


# ------------------------------------------------------------------------------ the servo
def support_hips(
    p: Parameters,
    body: Body,
    hooks: Hooks,
    m: Memory,
    heading: HeadingEstimate,
    phase: int,
    j: int,
    on_ground: bool,
    attitude: tuple[float, float, float, float],
    hips: Hips,
    r: list[float],
    yaw_command: float,
    tau_x: list[float],
    tau_y: list[float],
) -> None:
    """The hip torques of the support pair ``pairs[j]`` (into ``tau_x``, ``tau_y``; ``attitude`` the
    pitch, roll and their rates, ``r`` the leg lengths): the attitude and heading servos in states
    2-3, the hold in flight, zero torque in loading and unloading (Table I)."""
    whole = hooks.servo_whole_stance is not None and hooks.servo_whole_stance(phase, on_ground)
    if phase in (2, 3) or whole:
        pitch, roll, pitch_rate, roll_rate = attitude
        # the rhythmic reference while the pair is down (the start-up's too: from the reset, as if
        # the pair had landed then); eq. (5) in the states 2-3 steps after the pair has left
        if hooks.pitch_rhythm is not None and on_ground:
            u_x = hooks.pitch_rhythm(p, body, m, pitch, pitch_rate)
        else:
            u_x = -p.k_p_pitch * pitch - p.k_v_pitch * pitch_rate
        u_y = p.k_p_roll * roll + p.k_v_roll * roll_rate
        if hooks.roll_gain_scale is not None:
            u_y = hooks.roll_gain_scale(p, u_y)
        half_y = hooks.roll_torque(u_y)
        for leg in body.pairs[j]:
            tau_x[leg] = 0.5 * u_x
            tau_y[leg] = half_y
        heading_servo(p, body, hooks, heading, j, r, yaw_command, tau_x, tau_y)
    elif phase == 5:
        hold(p, m, body.pairs[j], hips, tau_x, tau_y)  # "don't move hip": as the legs left the ground


def heading_servo(
    p: Parameters,
    body: Body,
    hooks: Hooks,
    heading: HeadingEstimate,
    j: int,
    r: list[float],
    yaw_command: float,
    tau_x: list[float],
    tau_y: list[float],
) -> None:
    """The heading servo of the support pair ``pairs[j]``, added to its hip torques: the heading
    estimate against its reference and the yaw rate against the command."""
    error = heading.heading - heading.heading_reference
    u_yaw = p.k_p_yaw * error + p.k_v_yaw * (heading.yaw_rate - yaw_command)
    hooks.heading_torques(body, j, r, u_yaw, tau_x, tau_y)


def hold(p: Parameters, m: Memory, legs, hips: Hips, tau_x: list[float], tau_y: list[float]) -> None:
    """The hold of Table I ("don't move hip"): the hips of ``legs`` servoed (eq. (10)) to the angles
    they had when the hold began, into ``tau_x``, ``tau_y``."""
    hx, hy, hx_rate, hy_rate = hips
    k_p, k_v = p.k_p_hip, p.k_v_hip
    for leg in legs:
        if not m.hold_valid[leg]:
            m.held_hips[leg] = (hx[leg], hy[leg])
            m.hold_valid[leg] = True
        held_x, held_y = m.held_hips[leg]
        tau_x[leg] = -k_p * (hx[leg] - held_x) - k_v * hx_rate[leg]
        tau_y[leg] = -k_p * (hy[leg] - held_y) - k_v * hy_rate[leg]
