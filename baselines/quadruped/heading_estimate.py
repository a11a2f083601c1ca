"""The quadruped's heading estimate: the yaw rate and heading the heading servo of
:class:`~legged_envs.baselines.quadruped.virtual_leg.QuadrupedController` holds (an addition to [Raibert86]).

The paper controls no yaw; the controller's heading servo holds the *heading*, integrated from
the yaw rate, at a reference that turns at the commanded yaw rate (zero without ``turning``) and
stays within ``max_heading_error`` of it. :class:`HeadingEstimate` is that integral. The yaw rate
comes from the rate gyro (observation ``yaw_rate``, with ``turning=True``):
``d yaw/dt = (w_y sin roll + w_z cos roll) / cos pitch``. The 45-entry observation of
``QuadTrot-v0`` has no yaw sensor, so there it comes from the stance kinematics: the feet stay
where they are on the ground, so the line between two of them turns by minus the body's yaw.

``estimator="settled"`` (the trot's default):

* *stance*: in every step in which at least two feet have been on the ground for
  ``settle_fraction`` (0.19) of the last stance time ``T_s`` (the support pair, or all four feet
  in a double support), the rate is minus the rotation of those feet (a least-squares rigid turn
  about their centroid; for two feet, the turn of the line between them). A foot slides after it
  lands, so the first steps of a stance are left out; the settling time is a share of ``T_s``
  because a fixed one was right at one speed only (measured on the earlier, softer contacts in
  commit 554e23b; the figures: this docstring at cb2eb3e). The feet are taken as fixed once
  settled: on the model's elliptic friction cones (``assets/quadruped.xml``, whose comment has
  the loaded feet's slip, measured by ``python -m legged_envs.train.studies.quadruped.physics_check``)
  the slip is small enough that the earlier model of it, needed on MuJoCo's default pyramidal
  cones, is gone;
* *flight* (no foot down): the angular momentum about the vertical is conserved,
  ``L = A yaw_rate + B`` with ``A`` the yaw inertia of body and legs and ``B`` the legs' swing
  (the leg mass points of :data:`LEG_MASS_POINTS` moving relative to the body, from the hip
  angles and lengths, and the body's pitch and roll rates, which carry part of ``L`` when the
  body is tilted); ``L`` is taken from the last measured stance step and
  ``yaw_rate = (L - B) / A`` follows the swinging legs. It misses less of the body's turn in
  flight than holding the last stance rate (measured on the earlier contacts in commit cf46786;
  the figures: this docstring at cb2eb3e); what it misses comes from the feet's slip under load
  in the last stance steps, so ``L`` at lift-off is measured low;
* in between (a foot down but not yet settled) the last rate is held.

``estimator="stance"`` (the pace's and the bound's default) is the estimate used before: the
line between the support pair's feet in states 2-3 of Table I, held otherwise.

Heading change over 60 s on the 25-cell grid (forward 0-1.5 m/s x sideways +-0.5 m/s, seed 0):
``python -m legged_envs.train.studies.quadruped.heading`` (``reports/quadruped/heading.md``). What the
kinematics cannot see: the yaw impulse of a landing (held-rate window) and the settled feet's
remaining slip.

Like the controller, the estimate reads only the observation; it is written by hand: no library
estimates a legged robot's yaw from its leg kinematics for this model.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: the leg's mass points for the flight model (``assets/quadruped.xml``; 1.40 kg a leg [T2]):
#: (mass kg, a, b, c), at ``a + b w + c r`` from the hip along the leg (w hydraulic, r overall
#: leg length): housing 0.70 kg at 0.12 m, rod 0.414 kg at w - 0.087 m, the unsprung foot
#: 0.286 kg at r - 0.069 m
LEG_MASS_POINTS = ((0.70, 0.12, 0.0, 0.0), (0.414, -0.087, 1.0, 0.0), (0.286, -0.069, 0.0, 1.0))

#: the estimator's memory, handed over whole at a change of gait (``GaitChoiceController``)
MEMORY = ("heading", "yaw_rate", "heading_reference", "contact_time", "_prev_mass_points", "_yaw_momentum")


class HeadingEstimate:
    """The heading and yaw-rate estimate of the quadruped's heading servo (module docstring).

    ``constants``/``obs_index``: the controller's design constants and observation index; ``legs``
    the observation spans of the per-leg quantities (``QuadrupedController._legs``); ``dt`` the
    control period. ``heading``, ``yaw_rate``: the estimates (rad, rad/s); ``heading_reference``:
    the servo's reference; ``contact_time``: how long each foot has been on the ground (s, a list
    of four).

    It runs every control step, so its arithmetic is on plain floats (``math``): a dozen mass
    points and four feet are too few for numpy to pay for its calls.
    """

    def __init__(
        self,
        constants: dict[str, Any],
        obs_index: Any,
        legs: dict[str, Any],
        dt: float,
        *,
        estimator: str,
        settle_fraction: float = 0.19,
        max_heading_error: float = 0.2,
    ):
        if estimator not in ("settled", "stance"):
            raise ValueError(f"heading_estimator must be 'settled' or 'stance', got {estimator!r}")
        if not 0 <= settle_fraction < math.inf:
            raise ValueError(
                f"heading_settle_fraction must be finite and >= 0 (of the stance time), got {settle_fraction}"
            )
        c = constants
        self.obs_index = obs_index
        self.dt = float(dt)
        self.estimator = estimator
        self.settle_fraction = float(settle_fraction)
        self.max_heading_error = max_heading_error
        self._legs = legs
        self.has_gyro = "yaw_rate" in obs_index
        i = obs_index
        # observation positions, looked up once: the body's attitude and rates, and per leg (1..4)
        self._pitch, self._roll = i["pitch"], i["roll"]
        self._pitch_rate, self._roll_rate = i["pitch_rate"], i["roll_rate"]
        self._gyro_yaw = i["yaw_rate"] if self.has_gyro else None
        #: per leg: its observation positions (hip_x, hip_y, hydraulic_length, leg_length, spring_length)
        n = len(obs_index)
        quantities = ("hip_x", "hip_y", "hydraulic_length", "leg_length", "spring_length")
        self._leg_obs = tuple(zip(*(list(range(n))[legs[q]] for q in quantities), strict=True))
        self._hips = tuple(tuple(float(v) for v in hip) for hip in np.asarray(c["hip_positions"], dtype=np.float64))
        # the momentum model (flight): fixed per estimate; the 12 mass points leg by leg
        self._point_distance = tuple((float(a), float(b), float(c_)) for _, a, b, c_ in LEG_MASS_POINTS)
        self._leg_point_mass = tuple(float(point[0]) for _ in range(4) for point in LEG_MASS_POINTS)
        self._total_mass = float(c["total_mass"])
        self._body_inertia = tuple(float(v) for v in c["body_inertia"])
        self.reset()

    def reset(self) -> None:
        self.heading = 0.0  # integral of the yaw-rate estimate (rad)
        self.yaw_rate = 0.0  # heading rate estimate (rad/s)
        self.heading_reference = 0.0  # turns at the commanded yaw rate
        self.contact_time = [0.0] * 4  # how long each foot has been on the ground
        #: the legs' mass points one step before: (x, y) of the 12 points (heading frame)
        self._prev_mass_points: tuple[list[float], list[float]] | None = None
        self._yaw_momentum: float | None = None  # angular momentum about the vertical, last measured

    def take_over(self, other: HeadingEstimate) -> None:
        """Continue ``other``'s estimate (its :data:`MEMORY`; a change of gait)."""
        for name in MEMORY:
            value = getattr(other, name)
            setattr(self, name, value.copy() if isinstance(value, (np.ndarray, list)) else value)

    def update(
        self,
        o: np.ndarray,
        feet: np.ndarray,
        prev_feet: np.ndarray | None,
        contact: np.ndarray,
        prev_contact: np.ndarray,
        yaw_command: float,
        stance_time: float,
        support_pair: tuple[int, int],
        in_stance: bool,
    ) -> None:
        """One control step: the yaw rate (module docstring), its integral ``heading`` and the
        reference. ``feet``/``prev_feet``: the soles from the COM (heading frame) now and one step
        before; ``contact``/``prev_contact`` the foot switches; ``stance_time`` the last ``T_s``;
        ``support_pair`` and ``in_stance`` (states 2-3 of Table I) for ``"stance"``."""
        dt = self.dt
        if self.has_gyro:
            pitch, roll = float(o[self._pitch]), float(o[self._roll])
            self.yaw_rate = (
                float(o[self._pitch_rate]) * math.sin(roll) + float(o[self._gyro_yaw]) * math.cos(roll)
            ) / math.cos(pitch)
        elif self.estimator == "stance":
            if prev_feet is not None and in_stance:
                a, b = support_pair
                if contact[a] and contact[b] and prev_contact[a] and prev_contact[b]:
                    (fa, fb), (pa, pb) = feet[[a, b], :2].tolist(), prev_feet[[a, b], :2].tolist()
                    now_x, now_y = fa[0] - fb[0], fa[1] - fb[1]
                    before_x, before_y = pa[0] - pb[0], pa[1] - pb[1]
                    # the line between the feet turns by minus the body's yaw
                    turn = math.atan2(before_x * now_y - before_y * now_x, before_x * now_x + before_y * now_y)
                    self.yaw_rate = -turn / dt
        else:
            self._update_settled(
                np.asarray(o, dtype=np.float64).tolist(), feet, prev_feet, contact, prev_contact, stance_time
            )
        self.heading += self.yaw_rate * dt
        limit = self.max_heading_error
        reference = self.heading_reference + yaw_command * dt
        self.heading_reference = self.heading + min(max(reference - self.heading, -limit), limit)

    def _update_settled(
        self,
        o: list[float],
        feet: np.ndarray,
        prev_feet: np.ndarray | None,
        contact: np.ndarray,
        prev_contact: np.ndarray,
        stance_time: float,
    ) -> None:
        """The yaw rate of ``estimator="settled"`` (module docstring); ``o`` the observation as floats."""
        dt = self.dt
        contact, prev_contact = contact.tolist(), prev_contact.tolist()
        contact_time = [t + dt if down else 0.0 for t, down in zip(self.contact_time, contact, strict=True)]
        self.contact_time = contact_time
        # the body's attitude: pitch_roll_rotation's rows, rot = Ry(pitch) Rx(roll)
        pitch, roll = o[self._pitch], o[self._roll]
        sp, cp, sr, cr = math.sin(pitch), math.cos(pitch), math.sin(roll), math.cos(roll)
        rot = ((cp, sp * sr, sp * cr), (0.0, cr, -sr), (-sp, cp * sr, cp * cr))
        xs, ys = self._leg_mass_points(o, rot)
        momentum = None
        if self._prev_mass_points is not None:
            momentum = self._momentum_terms(o, rot, (xs, ys), self._prev_mass_points)
        self._prev_mass_points = (xs, ys)
        # a landing foot has settled after a share of the stance time T_s (the slide scales with it)
        settle_time = self.settle_fraction * stance_time - 1e-9
        settled = [leg for leg in range(4) if contact[leg] and prev_contact[leg] and contact_time[leg] >= settle_time]
        if prev_feet is not None and len(settled) >= 2:
            now, before = feet.tolist(), prev_feet.tolist()
            self.yaw_rate = -feet_turn([before[leg] for leg in settled], [now[leg] for leg in settled]) / dt
            if momentum is not None:
                self._yaw_momentum = momentum[0] * self.yaw_rate + momentum[1]
        elif not any(contact) and momentum is not None and self._yaw_momentum is not None:
            self.yaw_rate = (self._yaw_momentum - momentum[1]) / momentum[0]

    def _leg_mass_points(self, o: list[float], rot: tuple) -> tuple[list[float], list[float]]:
        """The legs' mass points in the heading frame (from the body's COM; x and y, all the model
        uses): at a + b w + c r from the hip along the leg's axis u (foot_vectors_body)."""
        (r00, r01, r02), (_, cr, minus_sr) = rot[0], rot[1]
        xs: list[float] = []
        ys: list[float] = []
        for (hip_x, hip_y, hip_z), (k_x, k_y, k_w, k_r, _) in zip(self._hips, self._leg_obs, strict=True):
            hx, hy, w, r = o[k_x], o[k_y], o[k_w], o[k_r]
            chy = math.cos(hy)
            u_x, u_y, u_z = chy * math.sin(hx), math.sin(hy), -chy * math.cos(hx)
            # the hip and the axis in the heading frame
            hip_h_x, hip_h_y = r00 * hip_x + r01 * hip_y + r02 * hip_z, cr * hip_y + minus_sr * hip_z
            u_h_x, u_h_y = r00 * u_x + r01 * u_y + r02 * u_z, cr * u_y + minus_sr * u_z
            for a, b, c in self._point_distance:
                d = a + b * w + c * r
                xs.append(hip_h_x + u_h_x * d)
                ys.append(hip_h_y + u_h_y * d)
        return xs, ys

    def _momentum_terms(self, o: list[float], rot: tuple, points: tuple, prev_points: tuple) -> tuple[float, float]:
        """``(A, B)`` of the angular momentum about the vertical through the system's COM,
        L = A yaw_rate + B. With the points p (mass m, velocity v relative to the body), the system's
        COM c = sum(m p) / M from the body's and the body (m_body = M - sum(m)) at -c:
        A = sum(m |p - c|^2) + m_body |c|^2 = sum(m |p|^2) - M |c|^2 and
        B = sum(m (p - c) x (v - c_v)) + m_body c x c_v = sum(m p x v) - M c x c_v."""
        dt, total = self.dt, self._total_mass
        (xs, ys), (prev_xs, prev_ys) = points, prev_points
        m_x = m_y = m_vx = m_vy = A = B = 0.0
        for m, x, y, x0, y0 in zip(self._leg_point_mass, xs, ys, prev_xs, prev_ys, strict=True):
            vx, vy = (x - x0) / dt, (y - y0) / dt  # relative to the body, heading frame
            m_x += m * x
            m_y += m * y
            m_vx += m * vx
            m_vy += m * vy
            A += m * (x * x + y * y)
            B += m * (x * vy - y * vx)
        com_x, com_y, com_vx, com_vy = m_x / total, m_y / total, m_vx / total, m_vy / total
        A -= total * (com_x * com_x + com_y * com_y)
        B -= total * (com_x * com_vy - com_y * com_vx)
        # the body's own spin, (rot I w)_z, w = (roll_rate, pitch_rate, w_z), with
        # w_z = (yaw_rate cos pitch - pitch_rate sin roll) / cos roll
        i_x, i_y, i_z = self._body_inertia
        e_x, e_y, e_z = rot[2]
        cp, cr, sr = rot[0][0], rot[1][1], -rot[1][2]
        q = o[self._pitch_rate]
        A += e_z * i_z * cp / cr
        B += e_x * i_x * o[self._roll_rate] + e_y * i_y * q
        B -= e_z * i_z * q * sr / cr
        return A, B


def feet_turn(before: list[list[float]], now: list[list[float]]) -> float:
    """The least-squares rigid turn (rad) of the feet ``before`` -> ``now`` (x, y, z each) about
    their centroids; the feet turn by minus the body's yaw."""
    n = len(now)
    now_cx, now_cy = sum(f[0] for f in now) / n, sum(f[1] for f in now) / n
    before_cx, before_cy = sum(f[0] for f in before) / n, sum(f[1] for f in before) / n
    now_x = [f[0] - now_cx for f in now]
    now_y = [f[1] - now_cy for f in now]
    cross = dot = 0.0
    for (bx, by, _), nx, ny in zip(before, now_x, now_y, strict=True):
        bx, by = bx - before_cx, by - before_cy
        cross += bx * ny - by * nx
        dot += bx * nx + by * ny
    return math.atan2(cross, dot)
