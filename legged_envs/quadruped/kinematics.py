"""The quadruped's legs ([Raibert86] Sec. V): the gaits' leg pairs and the kinematics of a
two-axis hip and a telescoping leg, shared by the environment's on-board estimate and the expert.

The on-board estimator (:meth:`~legged_envs.quadruped.QuadrupedEnv._update_estimators`)
evaluates the same two maps in plain floats, foot by foot, which for four legs is several times
cheaper than small numpy operations."""

from __future__ import annotations

import math

import numpy as np

#: legs in the paper's numbering (Table I footnote): 1 left front, 2 left rear, 3 right rear,
#: 4 right front; diagonal pair A = legs 1 and 3, pair B = legs 2 and 4 (0-based indices here)
PAIR_A = (0, 2)
PAIR_B = (1, 3)

#: the pairs (A, B) of each virtual-leg gait, 0-based leg indices: "Diagonal legs form pairs in
#: the trot, lateral legs form pairs in the pace, and the front legs and rear legs each form a
#: pair in the bound" ([Raibert86] Sec. IV, Fig. 8). Pace: A = left legs 1, 2, B = right legs
#: 4, 3; bound: A = front legs 1, 4, B = rear legs 2, 3 (front leg first where a pair has one).
GAITS: dict[str, tuple[tuple[int, int], tuple[int, int]]] = {
    "trot": (PAIR_A, PAIR_B),
    "pace": ((0, 1), (3, 2)),
    "bound": ((0, 3), (1, 2)),
}


def pitch_roll_rotation(pitch: float, roll: float) -> np.ndarray:
    """Rotation from the body frame to the heading frame (yaw removed): Ry(pitch) Rx(roll).

    Positive pitch is nose down, positive roll is left side up (rotations about +y, +x)."""
    sp, cp = math.sin(pitch), math.cos(pitch)
    sr, cr = math.sin(roll), math.cos(roll)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


def foot_vectors_body(hip_x: np.ndarray, hip_y: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Vectors from each hip to the point at ``length`` along its leg, in the body frame (4x3).

    ``foot = r (cos hy sin hx, sin hy, -cos hy cos hx)``: hip_x sweeps fore-aft (positive
    forward), hip_y sideways (positive left), the second axis carried by the first."""
    chy = np.cos(hip_y)
    return np.stack((length * chy * np.sin(hip_x), length * np.sin(hip_y), -length * chy * np.cos(hip_x)), axis=1)


def hip_angles_for_foot(rotation: np.ndarray, x_f: float, y_f: float, length: float) -> tuple[float, float]:
    """Hip angles ``(hip_x, hip_y)`` that put the foot at ``(x_f, y_f)`` from the hip's projection
    (heading frame) with leg length ``length``: the inverse of :func:`foot_vectors_body` under
    ``rotation`` (:func:`pitch_roll_rotation`), the kinematic transformation of Sec. V. The
    foot stays at least half the leg length below the hip; angles are not clipped to the joint
    ranges."""
    horiz2 = x_f * x_f + y_f * y_f
    h = math.sqrt(max(length * length - horiz2, 0.25 * length * length))
    d = rotation.T @ np.array([x_f, y_f, -h])  # hip-to-foot vector in the body frame
    return math.atan2(d[0], -d[2]), math.asin(max(-1.0, min(1.0, d[1] / length)))
