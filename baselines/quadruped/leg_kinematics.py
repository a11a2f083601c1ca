"""The quadruped's leg kinematics on plain floats, for the virtual-leg controller's control step.

The same maps as :func:`legged_envs.quadruped.pitch_roll_rotation`,
:func:`~legged_envs.quadruped.foot_vectors_body` and :func:`~legged_envs.quadruped.hip_angles_for_foot`
(the kinematic transformation of [Raibert86] Sec. V), written out on ``math`` floats: the
controller evaluates them every control step, and four legs and a 3x3 rotation are too few for
numpy to pay for its calls (as the env's own estimator, ``QuadrupedEnv._update_estimators``).
"""

from __future__ import annotations

import math

#: a 3x3 rotation as its three rows
Rotation = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def rotation_rows(pitch: float, roll: float) -> Rotation:
    """:func:`~legged_envs.quadruped.pitch_roll_rotation` as rows of floats: body frame to heading
    frame, Ry(pitch) Rx(roll) (positive pitch nose down, positive roll left side up)."""
    sp, cp = math.sin(pitch), math.cos(pitch)
    sr, cr = math.sin(roll), math.cos(roll)
    return ((cp, sp * sr, sp * cr), (0.0, cr, -sr), (-sp, cp * sr, cp * cr))


def soles_in_heading_frame(
    hips: tuple[tuple[float, float, float], ...],
    hip_x: list[float],
    hip_y: list[float],
    length: list[float],
    rotation: Rotation,
) -> list[list[float]]:
    """The point at ``length`` along each leg from the COM, in the heading frame (4 rows x, y, z):
    ``rotation (hip + r u)``, ``u = (cos hy sin hx, sin hy, -cos hy cos hx)``
    (:func:`~legged_envs.quadruped.foot_vectors_body`; ``hips`` the hip positions in the body frame)."""
    (r00, r01, r02), (_, r11, r12), (r20, r21, r22) = rotation  # the middle row starts with 0
    feet = []
    for (px, py, pz), hx, hy, r in zip(hips, hip_x, hip_y, length, strict=True):
        chy = math.cos(hy)
        bx = px + r * chy * math.sin(hx)
        by = py + r * math.sin(hy)
        bz = pz - r * chy * math.cos(hx)
        feet.append([r00 * bx + r01 * by + r02 * bz, r11 * by + r12 * bz, r20 * bx + r21 * by + r22 * bz])
    return feet


def hip_angles_to_foot(rotation: Rotation, x_f: float, y_f: float, length: float) -> tuple[float, float]:
    """Hip angles ``(hip_x, hip_y)`` that put the foot at ``(x_f, y_f)`` from the hip's projection
    (heading frame) with leg length ``length``: :func:`~legged_envs.quadruped.hip_angles_for_foot`
    on floats (the foot at least half the leg length below the hip; angles not clipped)."""
    horiz2 = x_f * x_f + y_f * y_f
    z_f = -math.sqrt(max(length * length - horiz2, 0.25 * length * length))
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation
    # the hip-to-foot vector in the body frame: rotation^T (x_f, y_f, z_f)
    d_x = r00 * x_f + r10 * y_f + r20 * z_f
    d_y = r01 * x_f + r11 * y_f + r21 * z_f
    d_z = r02 * x_f + r12 * y_f + r22 * z_f
    return math.atan2(d_x, -d_z), math.asin(max(-1.0, min(1.0, d_y / length)))
