"""The quadruped as the virtual-leg controller sees it: fixed figures from the design constants.

:class:`Body` holds the gait's pairing of the legs into two virtual legs ([Raibert86] Sec. IV),
the hip positions and what the control parts derive from them, the joint and actuator ranges and
the control period, as plain ints and floats (the control step computes on floats,
:mod:`~legged_envs.baselines.quadruped.leg_kinematics`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: a leg's (x, y, z) or a pair's two values, as floats
Floats = tuple[float, ...]


@dataclass(frozen=True, slots=True)
class Body:
    """The fixed figures of the machine the control parts read (design constants; legs 0..3)."""

    #: the gait's virtual legs A and B, each a pair of 0-based leg indices
    #: (``legged_envs.quadruped.GAITS``; the trot: A = legs 1, 3, B = legs 2, 4 of Table I)
    pairs: tuple[tuple[int, int], tuple[int, int]]
    #: per leg: its hip's position from the COM in the body frame (m)
    hip_rows: tuple[Floats, ...]
    #: per leg: +1 front, -1 rear; half the sign of its side (+0.5 left, -0.5 right)
    front_sign: Floats
    half_side: Floats
    #: per pair: the mean front sign of its legs (+1 front pair, -1 rear pair, 0 diagonal or lateral)
    pair_front: Floats
    #: per pair: the mean |x| of its hips (m; the heading servo's lever)
    pair_reach: Floats
    #: per pair: +1 / -1 where its first leg is the left / right one of a pair standing side by
    #: side (the bound's pairs), 0 otherwise
    pair_left: Floats
    #: the air spring's stroke (m): its length when unloaded
    stroke: float
    #: the ranges of the hydraulic length (m) and of the fore-aft and sideways hip angles (rad)
    w_range: Floats
    hx_range: Floats
    hy_range: Floats
    #: per actuator (hip_x, hip_y, hydraulic length of legs 1..4): the middle and half-width of
    #: its control range (the normalized action is ``(u - mid) / half``)
    ctrl_mid: Floats
    ctrl_half: Floats
    #: the control period (s)
    dt: float

    @classmethod
    def from_constants(cls, c: dict[str, Any], dt: float) -> Body:
        """The body of ``QuadrupedEnv.design_constants`` ``c`` (its ``pairs`` the gait's)."""
        pairs = tuple(tuple(int(leg) for leg in pair) for pair in c["pairs"])
        hips = np.asarray(c["hip_positions"], dtype=np.float64)
        return cls(
            pairs=pairs,
            hip_rows=tuple(tuple(float(v) for v in hip) for hip in hips),
            front_sign=tuple(float(v) for v in np.sign(hips[:, 0])),
            half_side=tuple(0.5 * float(v) for v in np.sign(hips[:, 1])),
            pair_front=tuple(float(np.sign(hips[list(pair), 0]).mean()) for pair in pairs),
            pair_reach=tuple(float(np.abs(hips[list(pair), 0]).mean()) for pair in pairs),
            pair_left=tuple(
                0.0 if hips[a, 1] == hips[b, 1] else (1.0 if hips[a, 1] > hips[b, 1] else -1.0) for a, b in pairs
            ),
            stroke=float(c["spring_stroke"]),
            w_range=tuple(float(v) for v in c["hydraulic_length_range"]),
            hx_range=tuple(float(v) for v in c["hip_x_range"]),
            hy_range=tuple(float(v) for v in c["hip_y_range"]),
            ctrl_mid=tuple(float(v) for v in c["ctrl_mid"]),
            ctrl_half=tuple(float(v) for v in c["ctrl_half"]),
            dt=float(dt),
        )
