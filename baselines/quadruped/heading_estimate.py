"""The quadruped's heading estimate: the yaw rate and heading the heading servo of
:class:`~baselines.quadruped.virtual_leg.QuadrupedController` holds (an addition to [Raibert86]).

The paper controls no yaw; the controller's heading servo holds the *heading*, integrated from
the yaw rate, at a reference that turns at the commanded yaw rate (zero without ``turning``) and
stays within ``max_heading_error`` of it. :class:`HeadingEstimate` is that integral. The yaw rate
comes from the rate gyro (observation ``yaw_rate``, with ``turning=True``):
``d yaw/dt = (w_y sin roll + w_z cos roll) / cos pitch``. The 45-entry observation of
``QuadTrot-v0`` has no yaw sensor, so there it comes from the stance kinematics: the feet stay
where they are on the ground, so the line between two of them turns by minus the body's yaw.

``estimator="settled"`` (the trot's default):

* *stance*: in every step in which at least two feet have been on the ground for
  ``settle_fraction`` (0.19) of the last stance time ``T_s`` (46 ms at 1.0 m/s, 41 ms at
  1.5 m/s; the support pair, or all four feet in a double support), the rate is minus the
  rotation of those feet (a least-squares rigid turn about their centroid; for two feet, the
  turn of the line between them), plus the turn of the feet's own creep (``foot_creep``,
  :meth:`HeadingEstimate.foot_creep_turn`). A foot slides after it lands: summed over the 70
  landings of 20 s at (1.25, -0.5) m/s, the line turns 2.2, 1.0, 0.45, 0.23, 0.09, 0.02 deg in
  the first six steps after touchdown. Loaded, the feet still creep (24 / 18 mm/s mean
  fore-aft / sideways at (1.0, 0.5) m/s), most in compression, 45-90 ms after touchdown: at
  (1.0, 0.5) m/s, 20 s, that creep turned the support line by 0.6 deg; the creep model takes
  out 0.5 of it. A fixed settling time was right at one speed only (heading change over 20 s
  with the creep model at (1.0, +-0.5) / (1.5, +-0.5) m/s: 35 ms -0.90, +0.83 / -0.83, +0.87
  deg; 45 ms -0.10, +0.11 / +0.49, -0.48; 50 ms +0.33, -0.49 / +1.21, -1.27), the best one
  scaling with ``T_s`` (0.240 s at 1.0 m/s, 0.214 s at 1.5 m/s); over 60 s, seed 1, at
  (1.5, 0.5) m/s: 45 ms 2.26 deg, 0.19 T_s 1.46 deg;
* *flight* (no foot down): the angular momentum about the vertical is conserved,
  ``L = A yaw_rate + B`` with ``A`` the yaw inertia of body and legs and ``B`` the legs' swing
  (the leg mass points of :data:`LEG_MASS_POINTS` moving relative to the body, from the hip
  angles and lengths, and the body's pitch and roll rates, which carry part of ``L`` when the
  body is tilted); ``L`` is taken from the last measured stance step and
  ``yaw_rate = (L - B) / A`` follows the swinging legs. In the same 20 s the body turned 3.1 deg
  in flight; holding the last stance rate missed 0.68 deg of it, the momentum model 0.51 deg
  (the rest: the feet creep a few mm/s under load in the last stance steps, so ``L`` at lift-off
  is measured low);
* in between (a foot down but not yet settled) the last rate is held.

``estimator="stance"`` (the pace's and the bound's default) is the estimate used before: the
line between the support pair's feet in states 2-3 of Table I, held otherwise.

Heading change over 60 s on the 25-cell grid (forward 0-1.5 m/s x sideways +-0.5 m/s, seed 0):
``python -m baselines.quadruped.heading`` (``reports/quadruped/heading.md``); with a fixed 35 ms
settling time and no creep model (the estimate of the previous release) it was under 2 deg in 23
cells and at most 2.67 deg (at (1.0, 0.5) m/s); with ``"stance"`` 14 cells were over 2 deg, at
most 5.42 deg; with the gyro 0.32 deg. What the kinematics still cannot see: the yaw impulse of a
landing (held-rate window) and the part of the feet's creep that is not linear in the estimated
force (late in stance, as the leg unloads).

Like the controller, the estimate reads only the observation (and the controller's own last
command, for the creep model); it is written by hand: no library estimates a legged robot's yaw
from its leg kinematics and joint torques for this model.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from legged_envs.quadruped import foot_vectors_body, pitch_roll_rotation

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
    the servo's reference; ``contact_time``: how long each foot has been on the ground (s).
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
        foot_creep: float = 1.6e-3,
        max_heading_error: float = 0.2,
    ):
        if estimator not in ("settled", "stance"):
            raise ValueError(f"heading_estimator must be 'settled' or 'stance', got {estimator!r}")
        if not 0 <= settle_fraction < math.inf:
            raise ValueError(
                f"heading_settle_fraction must be finite and >= 0 (of the stance time), got {settle_fraction}"
            )
        if not 0 <= foot_creep < math.inf:
            raise ValueError(f"foot_creep must be finite and >= 0 (m/s per N; 0: off), got {foot_creep}")
        c = constants
        self.obs_index = obs_index
        self.dt = dt
        self.estimator = estimator
        self.settle_fraction = float(settle_fraction)
        self.foot_creep = float(foot_creep)
        self.max_heading_error = max_heading_error
        self._legs = legs
        self.has_gyro = "yaw_rate" in obs_index
        self._hips = np.asarray(c["hip_positions"], dtype=np.float64)
        # the momentum model (flight): fixed per estimate
        self._leg_point_mass = np.tile([point[0] for point in LEG_MASS_POINTS], 4)
        self._total_mass = float(c["total_mass"])
        self._body_only_mass = self._total_mass - self._leg_point_mass.sum()
        self._body_inertia = np.asarray(c["body_inertia"], dtype=np.float64)
        #: the creep model runs only in the estimate without a gyro ("settled")
        self.models_creep = foot_creep > 0 and estimator == "settled" and not self.has_gyro
        # the air spring's force law (model constants), for the feet's ground forces
        self._stroke = float(c["spring_stroke"])
        self._spring_coefficients = tuple(float(v) for v in c["spring_coefficients"])
        self._spring_ref = float(c["spring_ref"])
        self._ctrl_mid, self._ctrl_half = c["ctrl_mid"], c["ctrl_half"]
        self.reset()

    def reset(self) -> None:
        self.heading = 0.0  # integral of the yaw-rate estimate (rad)
        self.yaw_rate = 0.0  # heading rate estimate (rad/s)
        self.heading_reference = 0.0  # turns at the commanded yaw rate
        self.contact_time = np.zeros(4)  # how long each foot has been on the ground
        self._prev_mass_points: np.ndarray | None = None  # the legs' mass points one step before
        self._yaw_momentum: float | None = None  # angular momentum about the vertical, last measured
        self._applied_hip_torques: np.ndarray | None = None  # (4, 2) the last command's hip torques (N m)

    def take_over(self, other: HeadingEstimate) -> None:
        """Continue ``other``'s estimate (its :data:`MEMORY`; a change of gait)."""
        for name in MEMORY:
            value = getattr(other, name)
            setattr(self, name, value.copy() if isinstance(value, np.ndarray) else value)

    def record_command(self, action: np.ndarray) -> None:
        """The hip torques the controller's command applies until the next step (creep model)."""
        if self.models_creep:
            self._applied_hip_torques = (self._ctrl_mid + self._ctrl_half * action).reshape(4, 3)[:, :2]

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
        i = self.obs_index
        dt = self.dt
        if self.has_gyro:
            pitch, roll = o[i["pitch"]], o[i["roll"]]
            self.yaw_rate = (o[i["pitch_rate"]] * math.sin(roll) + o[i["yaw_rate"]] * math.cos(roll)) / math.cos(pitch)
        elif self.estimator == "stance":
            if prev_feet is not None and in_stance:
                a, b = support_pair
                if contact[a] and contact[b] and prev_contact[a] and prev_contact[b]:
                    now = feet[a, :2] - feet[b, :2]
                    before = prev_feet[a, :2] - prev_feet[b, :2]
                    # the line between the feet turns by minus the body's yaw
                    turn = math.atan2(before[0] * now[1] - before[1] * now[0], before @ now)
                    self.yaw_rate = -turn / dt
        else:
            self.contact_time = np.where(contact, self.contact_time + dt, 0.0)
            # the legs' mass points in the heading frame (from the body's COM), and the angular
            # momentum about the vertical through the system's COM: L = A yaw_rate + B
            pitch, roll = o[i["pitch"]], o[i["roll"]]
            rot = pitch_roll_rotation(pitch, roll)
            axis = foot_vectors_body(o[self._legs["hip_x"]], o[self._legs["hip_y"]], np.ones(4))
            w, r = o[self._legs["hydraulic_length"]], o[self._legs["leg_length"]]
            dist = np.stack([a + b * w + c * r for _, a, b, c in LEG_MASS_POINTS], axis=1)
            points = (self._hips[:, None, :] + axis[:, None, :] * dist[:, :, None]).reshape(-1, 3) @ rot.T
            momentum = None
            if self._prev_mass_points is not None:
                m = self._leg_point_mass
                total = self._total_mass
                m_body = self._body_only_mass
                v = (points - self._prev_mass_points) / dt  # relative to the body, heading frame
                com = m @ points / total  # system COM from the body's
                com_v = m @ v / total
                rho, rho_v = points - com, v - com_v
                A = m @ (rho[:, 0] ** 2 + rho[:, 1] ** 2) + m_body * (com[0] ** 2 + com[1] ** 2)
                B = m @ (rho[:, 0] * rho_v[:, 1] - rho[:, 1] * rho_v[:, 0]) + m_body * (
                    com[0] * com_v[1] - com[1] * com_v[0]
                )
                # the body's own spin, (rot I w)_z, w = (roll_rate, pitch_rate, w_z), with
                # w_z = (yaw_rate cos pitch - pitch_rate sin roll) / cos roll
                inertia = self._body_inertia
                e = rot[2]
                q = o[i["pitch_rate"]]
                A += e[2] * inertia[2] * math.cos(pitch) / math.cos(roll)
                B += e[0] * inertia[0] * o[i["roll_rate"]] + e[1] * inertia[1] * q
                B -= e[2] * inertia[2] * q * math.sin(roll) / math.cos(roll)
                momentum = (A, B)
            self._prev_mass_points = points
            # a landing foot has settled after a share of the stance time T_s (the slide scales with it)
            settle_time = self.settle_fraction * stance_time
            settled = contact & prev_contact & (self.contact_time >= settle_time - 1e-9)
            if prev_feet is not None and settled.sum() >= 2:
                before = prev_feet[settled, :2] - prev_feet[settled, :2].mean(axis=0)
                now = feet[settled, :2] - feet[settled, :2].mean(axis=0)
                # the feet turn by minus the body's yaw (least-squares turn about their centroid)
                turn = math.atan2(
                    float((before[:, 0] * now[:, 1] - before[:, 1] * now[:, 0]).sum()), float((before * now).sum())
                )
                self.yaw_rate = -turn / dt
                if self.models_creep and self._applied_hip_torques is not None:
                    # the feet creep under their tangential load: the part of the turn that is
                    # theirs, not the body's (see foot_creep_turn)
                    self.yaw_rate += self.foot_creep_turn(o, rot, settled, now)
                if momentum is not None:
                    self._yaw_momentum = momentum[0] * self.yaw_rate + momentum[1]
            elif not contact.any() and momentum is not None and self._yaw_momentum is not None:
                self.yaw_rate = (self._yaw_momentum - momentum[1]) / momentum[0]
        self.heading += self.yaw_rate * dt
        limit = self.max_heading_error
        reference = self.heading_reference + yaw_command * dt
        self.heading_reference = self.heading + min(max(reference - self.heading, -limit), limit)

    def foot_creep_turn(self, o: np.ndarray, rot: np.ndarray, feet: np.ndarray, rho: np.ndarray) -> float:
        """The turn rate (rad/s) of the ``feet`` (a mask) about their centroid that is their creep,
        not the body's yaw (``foot_creep``).

        A foot on the ground is not fixed: under a tangential ground force ``G`` it creeps at
        ``v = -foot_creep G`` (the model's friction is a soft constraint; measured on the trot at
        (1.0, 0.5) m/s, feet down for 35 ms or more: 24 / 18 mm/s mean fore-aft / sideways, linear
        in the force with slope 1.65 / 1.58 mm/s per N, r = 0.99; ``tests/test_quadruped.py``
        checks it). ``G`` from :meth:`leg_ground_force`; ``rho``: the feet's positions about
        their centroid (heading frame)."""
        creep = self.foot_creep
        cross = square = 0.0
        for k, leg in enumerate(np.flatnonzero(feet)):
            force = self.leg_ground_force(o, rot, int(leg))
            cross -= creep * (rho[k, 0] * force[1] - rho[k, 1] * force[0])
            square += rho[k, 0] ** 2 + rho[k, 1] ** 2
        return cross / square if square > 0 else 0.0

    def leg_ground_force(self, o: np.ndarray, rot: np.ndarray, leg: int) -> tuple[float, float]:
        """The ground's horizontal force on the foot of ``leg`` (N, heading frame), the leg taken as
        a massless strut: ``J^T G = -(tau_x, tau_y, F_s)``, ``J`` the foot's Jacobian in the hip
        angles and the leg length, ``tau`` the hip torques of the last command
        (:meth:`record_command`), ``F_s`` the air spring's force at its measured length (the
        machine measured the spring pressure). The columns of ``J`` are orthogonal (``r e_x``,
        ``r e_y``, ``u``, with ``|e_x| = cos hy``), so
        ``G = -tau_x / (r cos^2 hy) e_x - tau_y / r e_y - F_s u``. Against the simulator's contact
        forces (trot at (1.0, 0.5) m/s): r = 0.999 fore-aft and sideways."""
        hx, hy = float(o[self._legs["hip_x"]][leg]), float(o[self._legs["hip_y"]][leg])
        rl = float(o[self._legs["leg_length"]][leg])
        a, b, c = self._spring_coefficients
        x = self._stroke - float(o[self._legs["spring_length"]][leg]) - self._spring_ref
        spring = a * x + b * x * x + c * x * x * x
        tau_x, tau_y = self._applied_hip_torques[leg]
        sx, cx, sy, cy = math.sin(hx), math.cos(hx), math.sin(hy), math.cos(hy)
        # foot = r u, u = (cos hy sin hx, sin hy, -cos hy cos hx); e_x = du/d hx, e_y = du/d hy
        g_x = -tau_x / (rl * cy * cy)
        g_y = -tau_y / rl
        force = (
            g_x * cx * cy - g_y * sx * sy - spring * sx * cy,
            g_y * cy - spring * sy,
            g_x * sx * cy + g_y * cx * sy + spring * cx * cy,
        )
        return (
            rot[0, 0] * force[0] + rot[0, 1] * force[1] + rot[0, 2] * force[2],
            rot[1, 0] * force[0] + rot[1, 1] * force[1] + rot[1, 2] * force[2],
        )
