"""HZD running controller for RABBIT (seed 003, Sec. 3), the expert of ``RabbitRun-v0``.

Equation numbers refer to seed 003 (Morris, Westervelt, Chevallereau, Buche, Grizzle,
"Achieving Bipedal Running with RABBIT: Six Steps toward Infinity", 2006).

Coordinates (those of ``assets/rabbit.xml``): ``q = (x, z, pitch, hip_1, knee_1, hip_2, knee_2)``
with the hip as the floating base; q_b = (hip_st, knee_st, hip_sw, knee_sw) are the actuated
body coordinates of eq. (9) after *relabeling* (the stance leg first, eq. (6)), and the
torso pitch is the unactuated absolute orientation (q_5 of the paper).

* **Stance** (Sec. 3.3): virtual constraints ``y = q_b - h_{d,s}[a_s](theta_s(q))`` (eq. 10a) with
  ``theta_s = pitch + hip_st + knee_st / 2``, the absolute angle of the line from the stance foot
  to the hip (femur and tibia are equally long), monotonic over stance. ``h_{d,s}`` is a Bézier
  polynomial in ``s = (theta_s - theta_s^+) / (theta_s^- - theta_s^+)`` whose control points
  alpha_0..alpha_M fix the boundary values of eq. (12): ``h(theta^+) = a_{s,0} = alpha_0``,
  ``h'(theta^+) = a_{s,1} = M (alpha_1 - alpha_0) / Delta``, ``h'(theta^-) = a_{s,M-1} =
  M (alpha_M - alpha_{M-1}) / Delta``, ``h(theta^-) = a_{s,M} = alpha_M``.
  The outputs are zeroed by input-output linearization on the model's dynamics
  (``mj_fullM``/``qfrc_bias`` of the controller's own copy of the MuJoCo model, the stance foot
  held as a holonomic constraint), ``y'' = v`` with a high-gain PD or the finite-time
  controller of Bhat and Bernstein (ref. [1] of the seed). Takeoff is the control decision
  ``theta_s = theta_s^-`` (Sec. 3.6).
* **Flight** (Sec. 3.4): time-scaled virtual constraints (eqs. 10b, 14, 15),
  ``theta_f = t_f / T_f``, with the flight time ``T_f`` estimated at takeoff by eq. (17) from the
  centre of mass height and vertical velocity at takeoff and the design landing height
  ``y_{cm,f}^{-*}``; input-output linearization of the free-flight dynamics.
* **Takeoff update** (eq. 17, Sec. 3.6): ``a_f`` is set at takeoff; the first two control
  points continue the measured joint positions and velocities (on the periodic orbit these
  equal a_{f,0}^*, a_{f,1}^* of eq. (22)), the others are the design values.
* **Landing update** (eq. 16, Sec. 3.5): at touchdown of the swing foot the legs are
  relabeled (eq. 6) and ``a_{s,0} = q_b^+``, ``theta_s^+ = theta_s(q^+)`` (the measured
  post-impact configuration), the remaining coefficients at their design values, so that the
  stance constraints hold at the start of stance.

Additions to the paper's controller, needed in MuJoCo and documented where they act:

* the (soft, ~2 ms) impact is sampled after it is over: from touchdown until the landing foot
  has stopped (boom hip velocity + leg kinematics, at most 5 control periods) the last flight
  torque is held, then eq. (16) is applied to the measured post-impact state;
* ``landing_velocity_update`` (default on): a_{s,1} is matched to the measured post-impact
  velocity as well, so that ydot = 0 at the start of stance (eq. 16 keeps a_{s,1}^*);
* past the planned flight time the flight constraints continue along the landing direction;
* a stride-to-stride speed regulator (``speed_gain``): foot placement, the landing hip moved
  forward in proportion to the last stride's speed excess (at 0.58 m/s the HZD controller
  alone is slowly unstable in MuJoCo; with the regulator it converges, see rabbit_poincare);
* ``torque_saturation`` (default 100 N m, the design limit of Sec. 4.4; the actuators take
  150 N m): the commanded torque is clipped there, which acts only in the landing transient.

The controller reads only the observation (joint encoders, torso angle and rate, foot contact
switches, command). Its model copy (compiled from the environment's XML with the same
keywords) supplies the mass matrix, bias forces and kinematics; base velocities are not read:
in stance they follow from the fixed stance foot, in flight they do not enter the joint
dynamics (Galilean invariance).

**Measured** (``python -m baselines.rabbit_hzd``, 201 running steps per run, seeds 0-2, every
shipped gait of the 12 kg and the 17 kg families): no falls; average speed within 0.02 m/s of
the command; flight 27-41 % of the stride; the Sec. 4.4 quantities of the running robot are
tabled next to their limits (the landing approach reaches 45.9 deg against 45 deg, joint
speeds 5.1 rad/s against 5 rad/s, and 6.8 rad/s on the 1.3-1.5 m/s gaits designed with that
limit relaxed).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from math import comb
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from baselines.base import Controller
from legged_envs.rabbit_run import RabbitRunEnv, build_rabbit_model

#: theta_s = C_THETA . q (stance coordinates, stance leg first)
C_THETA = np.array([0.0, 0.0, 1.0, 1.0, 0.5, 0.0, 0.0])
#: permutation that swaps the legs in q (and in the 4-vector of joint torques: SWAP_U)
SWAP_Q = np.array([0, 1, 2, 5, 6, 3, 4])
SWAP_U = np.array([2, 3, 0, 1])
GAITS_FILE = "rabbit_gaits.json"


# ----------------------------------------------------------------------------- Bézier
_BINOM = {m: np.array([comb(m, k) for k in range(m + 1)], dtype=float) for m in range(12)}


def bezier_coefficients(alpha: np.ndarray) -> np.ndarray:
    """Monomial coefficients of a Bézier polynomial and its first two derivatives.

    Returns C of shape (3 k, M + 1) such that ``C @ (1, s, ..., s^M)`` stacks the value, the
    first and the second derivative with respect to s."""
    alpha = np.asarray(alpha, dtype=float)
    k, m1 = alpha.shape
    m = m1 - 1
    # Bernstein basis in monomials: B_{i,m}(s) = sum_j (-1)^(j-i) C(m,j) C(j,i) s^j
    basis = np.zeros((m1, m1))
    for i in range(m1):
        for j in range(i, m1):
            basis[i, j] = (-1) ** (j - i) * comb(m, j) * comb(j, i)
    c0 = alpha @ basis
    c1 = np.zeros_like(c0)
    c1[:, :-1] = c0[:, 1:] * np.arange(1, m1)
    c2 = np.zeros_like(c0)
    c2[:, :-1] = c1[:, 1:] * np.arange(1, m1)
    return np.vstack([c0, c1, c2])


def bezier_eval(coeffs: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, d/ds, d2/ds2 from :func:`bezier_coefficients`."""
    m1 = coeffs.shape[1]
    pw = [1.0]
    for _ in range(m1 - 1):
        pw.append(pw[-1] * s)
    out = coeffs @ np.array(pw)
    k = len(out) // 3
    return out[:k], out[k : 2 * k], out[2 * k :]


def bezier(alpha: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bézier polynomial with control points ``alpha`` (k x (M+1)) at ``s``: value, d/ds, d2/ds2."""
    return bezier_eval(bezier_coefficients(alpha), float(s))


# ------------------------------------------------------------------------------- gaits
@dataclass
class Gait:
    """One designed periodic running gait (the design values ``*`` of Sec. 4)."""

    speed: float
    alpha_s: np.ndarray  # (4, Ms+1) stance Bézier control points, stance coordinates
    theta_plus: float
    theta_minus: float
    alpha_f: np.ndarray  # (4, Mf+1) flight Bézier control points (takeoff leg labels)
    y_cm_minus: float  # y_{cm,f}^{-*}: CoM height at landing on the orbit
    x_s_plus: np.ndarray  # (10,) post-impact state (pitch, q_b, rates), stance coordinates
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def a_s1(self) -> np.ndarray:
        """d h_{d,s} / d theta at theta^+ (a_{s,1}^* of eq. 12)."""
        m = self.alpha_s.shape[1] - 1
        return m * (self.alpha_s[:, 1] - self.alpha_s[:, 0]) / (self.theta_minus - self.theta_plus)

    def to_dict(self) -> dict[str, Any]:
        return {
            "speed": self.speed,
            "alpha_s": self.alpha_s.tolist(),
            "theta_plus": self.theta_plus,
            "theta_minus": self.theta_minus,
            "alpha_f": self.alpha_f.tolist(),
            "y_cm_minus": self.y_cm_minus,
            "x_s_plus": self.x_s_plus.tolist(),
            "info": self.info,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Gait:
        return cls(
            speed=float(d["speed"]),
            alpha_s=np.array(d["alpha_s"], dtype=float),
            theta_plus=float(d["theta_plus"]),
            theta_minus=float(d["theta_minus"]),
            alpha_f=np.array(d["alpha_f"], dtype=float),
            y_cm_minus=float(d["y_cm_minus"]),
            x_s_plus=np.array(d["x_s_plus"], dtype=float),
            info=dict(d.get("info", {})),
        )


def gaits_path() -> Path:
    return Path(str(resources.files("baselines").joinpath("data", GAITS_FILE)))


def load_gaits(path: str | Path | None = None, model_key: str | None = None) -> list[Gait]:
    """The shipped gait family (sorted by speed) for the model variant ``model_key``."""
    with open(gaits_path() if path is None else path) as f:
        data = json.load(f)
    families = data["families"]
    key = model_key if model_key is not None else data["default_family"]
    if key not in families:
        raise ValueError(f"no gait family for model variant {key!r}; shipped: {sorted(families)}")
    gaits = [Gait.from_dict(g) for g in families[key]["gaits"]]
    return sorted(gaits, key=lambda g: g.speed)


def model_key(constants: dict[str, Any]) -> str:
    """Name of the gait family for a model variant (torso mass, rotor inertia, friction)."""
    return (
        f"torso{constants.get('torso_mass', 12.0):g}"
        f"_rotor{int(bool(constants.get('rotor_inertia', True)))}"
        f"_friction{int(bool(constants.get('joint_friction', False)))}"
    )


def interpolate_gait(gaits: list[Gait], speed: float) -> Gait:
    """Linear interpolation of the design parameters between the two nearest gaits."""
    speeds = np.array([g.speed for g in gaits])
    if speed <= speeds[0] or len(gaits) == 1:
        return gaits[0]
    if speed >= speeds[-1]:
        return gaits[-1]
    i = int(np.searchsorted(speeds, speed)) - 1
    g0, g1 = gaits[i], gaits[i + 1]
    w = (speed - g0.speed) / (g1.speed - g0.speed)

    def mix(a, b):
        return (1 - w) * np.asarray(a) + w * np.asarray(b)

    return Gait(
        speed=float(speed),
        alpha_s=mix(g0.alpha_s, g1.alpha_s),
        theta_plus=float(mix(g0.theta_plus, g1.theta_plus)),
        theta_minus=float(mix(g0.theta_minus, g1.theta_minus)),
        alpha_f=mix(g0.alpha_f, g1.alpha_f),
        y_cm_minus=float(mix(g0.y_cm_minus, g1.y_cm_minus)),
        x_s_plus=mix(g0.x_s_plus, g1.x_s_plus),
    )


# --------------------------------------------------------------------------- dynamics
class RabbitDynamics:
    """The controller's own copy of the MuJoCo model (contacts off): M, bias, Jacobians.

    All methods work in *model* coordinates of the copy, where leg 1 plays the stance leg
    (the caller relabels with SWAP_Q / SWAP_U; the legs are identical).
    """

    def __init__(
        self, model_path: str, torso_mass: float = 12.0, rotor_inertia: bool = True, joint_friction: bool = False
    ):
        self.model = build_rabbit_model(model_path, torso_mass, rotor_inertia, joint_friction)
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.nv = m.nv
        self.foot_site = [m.site("foot_1").id, m.site("foot_2").id]
        self.tibia_body = [m.body("tibia_1").id, m.body("tibia_2").id]
        self.torso = m.body("torso").id
        self.mass = float(m.body_subtreemass[self.torso])
        self.gravity = float(-m.opt.gravity[2])
        self.foot_radius = float(m.geom("foot_1").size[0])
        self.static_friction = np.array(
            [m.dof_frictionloss[m.joint(n).dofadr[0]] for n in ("hip_1", "knee_1", "hip_2", "knee_2")]
        )
        self.M = np.zeros((self.nv, self.nv))
        self._jp = np.zeros((3, self.nv))
        self._jd = np.zeros((3, self.nv))
        self._jc = np.zeros((3, self.nv))
        n = self.nv
        self._A_stance = np.zeros((n + 6, n + 6))
        self._A_stance[3:n, n : n + 4] = -np.eye(4)
        self._A_stance[n + 2 :, 3:n] = np.eye(4)

    def set_position(self, q: np.ndarray) -> None:
        d = self.data
        d.qpos[:] = q
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)

    def forward(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mass matrix and ``bias - passive`` forces at (q, qd)."""
        d = self.data
        d.qpos[:] = q
        d.qvel[:] = qd
        d.qacc_warmstart[:] = 0
        mujoco.mj_forward(self.model, d)
        mujoco.mj_fullM(self.model, d, self.M)
        # viscous joint friction is in qfrc_passive; static friction (frictionloss) is not
        # modelled by the controller
        return self.M, d.qfrc_bias - d.qfrc_passive

    def foot_pos(self, leg: int) -> np.ndarray:
        return self.data.site_xpos[self.foot_site[leg]][[0, 2]].copy()

    def foot_jac(self, leg: int) -> np.ndarray:
        mujoco.mj_jacSite(self.model, self.data, self._jp, None, self.foot_site[leg])
        return self._jp[[0, 2]].copy()

    def foot_jacdot_qd(self, leg: int, qd: np.ndarray) -> np.ndarray:
        """J_dot * qd of the foot point (needs forward() at the same state)."""
        mujoco.mj_jacDot(
            self.model, self.data, self._jd, None, self.data.site_xpos[self.foot_site[leg]], self.tibia_body[leg]
        )
        return self._jd[[0, 2]] @ qd

    def com(self) -> np.ndarray:
        return self.data.subtree_com[self.torso][[0, 2]].copy()

    def com_jac(self) -> np.ndarray:
        mujoco.mj_jacSubtreeCom(self.model, self.data, self._jc, self.torso)
        return self._jc[[0, 2]].copy()

    def angular_momentum_about(self, point: np.ndarray, qd: np.ndarray) -> float:
        """Angular momentum about the y axis through ``point`` (x, z); needs forward()."""
        mujoco.mj_subtreeVel(self.model, self.data)
        d = self.data
        l_com = d.subtree_angmom[self.torso][1]
        r = self.com() - point
        v = d.subtree_linvel[self.torso][[0, 2]]
        # L_y = L_com,y + (r x m v)_y with (r x v)_y = r_z v_x - r_x v_z
        return float(l_com + self.mass * (r[1] * v[0] - r[0] * v[1]))

    # ------------------------------------------------------------ computed torque
    def stance_solve(self, q, qd, v_out, hd, dhd, ddhd, stab=(0.0, 0.0), foot_ref=None):
        """Input-output linearization in stance (foot 1 of the copy held as a holonomic constraint).

        Solves M qdd + b = S u + J' lam, J qdd = -Jdot qd (- Baumgarte terms), and
        ``y'' = q_b'' - h' theta'' - h'' theta'^2 = v_out`` for (qdd, u, lam).
        """
        M, b = self.forward(q, qd)
        J = self.foot_jac(0)
        jdqd = self.foot_jacdot_qd(0, qd)
        th_dot = C_THETA @ qd
        n = self.nv
        A = self._A_stance.copy()
        A[:n, :n] = M
        A[:n, n + 4 :] = -J.T
        A[n : n + 2, :n] = J
        A[n + 2 :, :n] -= np.outer(dhd, C_THETA)
        acc = -jdqd
        if foot_ref is not None:
            acc = acc - stab[0] * (self.foot_pos(0) - foot_ref) - stab[1] * (J @ qd)
        rhs = np.concatenate([-b, acc, v_out + ddhd * (th_dot * th_dot)])
        z = np.linalg.solve(A, rhs)
        return z[:n], z[n : n + 4], z[n + 4 :]

    def flight_solve(self, q, qd, qb_dd_des):
        """Input-output linearization in flight: M qdd + b = S u with q_b'' prescribed."""
        M, b = self.forward(q, qd)
        n = self.nv
        # unactuated rows (x, z, pitch): M_uu qdd_u = -b_u - M_ua qb_dd
        Muu = M[:3, :3]
        Mua = M[:3, 3:]
        qdd_u = np.linalg.solve(Muu, -b[:3] - Mua @ qb_dd_des)
        qdd = np.concatenate([qdd_u, qb_dd_des])
        u = M[3:n] @ qdd + b[3:n]
        return qdd, u

    def impact(self, q, qd_minus, leg: int):
        """Rigid impact map (eq. 5): post-impact velocity and impulse with foot ``leg`` landing."""
        M, _ = self.forward(q, qd_minus)
        J = self.foot_jac(leg)
        n = self.nv
        A = np.zeros((n + 2, n + 2))
        A[:n, :n] = M
        A[:n, n:] = -J.T
        A[n:, :n] = J
        rhs = np.concatenate([M @ qd_minus, np.zeros(2)])
        z = np.linalg.solve(A, rhs)
        return z[:n], z[n:]


# ------------------------------------------------------------------- output control
def output_feedback(y, dy, eps: float, kind: str = "pd", alpha: float = 0.9) -> np.ndarray:
    """v for y'' = v: high-gain PD (Kp = 1/eps^2, Kd = 2/eps) or the finite-time controller
    psi_alpha of Bhat and Bernstein (seed ref. [1]), scaled by eps as in Westervelt et al."""
    if kind == "pd":
        return -y / eps**2 - 2.0 * dy / eps
    x1, x2 = y, eps * dy
    phi = x1 + np.sign(x2) * np.abs(x2) ** (2 - alpha) / (2 - alpha)
    psi = -np.sign(x2) * np.abs(x2) ** alpha - np.sign(phi) * np.abs(phi) ** (alpha / (2 - alpha))
    return psi / eps**2


# --------------------------------------------------------------------- the expert
class RabbitHZDController(Controller):
    """The HZD running controller of seed 003 (Sec. 3) for ``RabbitRunEnv``.

    Public state for tests and plots: ``phase`` ("stance" or "flight"), ``stance_leg`` (0 for
    leg 1, 1 for leg 2), ``y`` and ``dy`` (the virtual-constraint output of the last step),
    ``theta`` (theta_s in stance, theta_f in flight), ``gait`` (the gait in use), ``events``
    (list of (time, event) with event in "takeoff", "landing").
    """

    def __init__(
        self,
        design_constants: dict[str, Any],
        gaits: list[Gait] | None = None,
        eps_stance: float = 0.04,
        eps_flight: float = 0.04,
        output_control: str = "pd",
        finite_time_alpha: float = 0.9,
        gait_file: str | None = None,
        max_impact_steps: int = 5,
        impact_end_speed: float = 0.1,
        landing_velocity_update: bool = True,
        speed_gain: float = 0.15,
        max_speed_bias: float = 0.15,
        torque_saturation: float | None = 100.0,
    ):
        super().__init__(design_constants)
        c = self.constants
        self.dyn = RabbitDynamics(
            c["model_path"], c.get("torso_mass", 12.0), c.get("rotor_inertia", True), c.get("joint_friction", False)
        )
        self.gaits = gaits if gaits is not None else load_gaits(gait_file, model_key(c))
        self.eps_stance = float(eps_stance)
        self.eps_flight = float(eps_flight)
        self.output_control = output_control
        self.alpha_ft = float(finite_time_alpha)
        self.max_impact_steps = int(max_impact_steps)
        self.landing_velocity_update = bool(landing_velocity_update)
        self.speed_gain = float(speed_gain)
        self.max_speed_bias = float(max_speed_bias)
        self.impact_end_speed = float(impact_end_speed)
        self.torque_limit = float(c["torque_limit"])
        # the gaits are designed under 100 N m (Sec. 4.4) while the actuators take 150 N m; the
        # landing transient (soft impact, leg exchange) can ask for more than the design limit
        # for a few milliseconds, so the command is saturated there (None: actuator limit only)
        self.torque_saturation = self.torque_limit if torque_saturation is None else float(torque_saturation)
        if not 0.0 < self.torque_saturation <= self.torque_limit:
            raise ValueError(
                f"torque_saturation must lie in (0, {self.torque_limit}] N m (the actuator limit); "
                f"got {torque_saturation!r}"
            )
        names = list(c["observation_names"])
        self._i = {n: names.index(n) for n in names}
        self.reset()

    def reset(self) -> None:
        self.phase = "stance"
        self.stance_leg = 0
        self.time = 0.0
        self.gait: Gait | None = None
        self.a_s: dict[str, Any] | None = None
        self.a_f: dict[str, Any] | None = None
        self.y = np.zeros(4)
        self.dy = np.zeros(4)
        self.theta = 0.0
        self.events: list[tuple[float, str]] = []
        self.last_u = np.zeros(4)
        self.last_grf = np.zeros(2)
        self.t_flight = 0.0
        self._impact_steps: int | None = None
        self.speed_bias = 0.0
        self.last_stride_speed = float("nan")
        self._stride_speed_sum = 0.0
        self._stride_samples = 0

    # ---------------------------------------------------------- observation helpers
    def _state(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) in relabeled model coordinates (stance/first leg = leg 1 of the copy).

        Base x is set to 0 and z to the measured hip height; base velocities are filled in
        by the caller (stance) or set to 0 (flight)."""
        q = np.zeros(7)
        qd = np.zeros(7)
        q[1] = obs[10]
        q[2:7] = obs[0:5]
        qd[2:7] = obs[5:10]
        if self.stance_leg == 1:
            q = q[SWAP_Q]
            qd = qd[SWAP_Q]
        return q, qd

    def _stance_base_velocity(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        self.dyn.set_position(q)
        J = self.dyn.foot_jac(0)
        qd = qd.copy()
        qd[0:2] = -J[:, 2:] @ qd[2:]  # the stance foot does not move (J[:, :2] = I)
        return qd

    # --------------------------------------------------------------- transitions
    def _begin_stance(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Landing update w_f^s, eq. (16): a_{s,0} = q_b^+, theta^+ = theta_s(q^+).

        With ``landing_velocity_update`` (and ``qd`` given) a_{s,1} is also matched to the
        measured post-impact velocity, a_{s,1} = qdot_b^+ / thetadot^+, so that ydot = 0 at
        the start of stance too (eq. 16 keeps a_{s,1} = a_{s,1}^*; on the periodic orbit of
        the rigid model the two coincide)."""
        g = self.gait
        th_plus = float(C_THETA @ q)
        th_minus = g.theta_minus
        if th_minus - th_plus < 0.05:  # degenerate landing far behind: keep a usable stance
            th_plus = th_minus - 0.05
        m = g.alpha_s.shape[1] - 1
        alpha = g.alpha_s.copy()
        alpha[:, 0] = q[3:7]
        a_s1 = g.a_s1
        if qd is not None and self.landing_velocity_update:
            th_dot = float(C_THETA @ qd)
            if th_dot > 0.2:
                a_s1 = qd[3:7] / th_dot
        alpha[:, 1] = alpha[:, 0] + a_s1 * (th_minus - th_plus) / m
        self.a_s = {
            "alpha": alpha,
            "coeffs": bezier_coefficients(alpha),
            "theta_plus": th_plus,
            "theta_minus": th_minus,
        }
        self.phase = "stance"

    def _begin_flight(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Takeoff update w_s^f, eq. (17): T_f from the CoM state at takeoff; a_f (eq. 22)."""
        g = self.gait
        self.dyn.set_position(q)
        foot = self.dyn.foot_pos(0)
        y_cm = self.dyn.com()[1] - foot[1]  # CoM height above the stance foot's centre
        dy_cm = float((self.dyn.com_jac() @ qd)[1])
        grav = self.dyn.gravity
        disc = dy_cm**2 - 2 * grav * (g.y_cm_minus - y_cm)
        t_f = (dy_cm + np.sqrt(max(disc, 0.0))) / grav
        t_f = float(max(t_f, 0.04))
        m = g.alpha_f.shape[1] - 1
        alpha = g.alpha_f.copy()
        alpha[:, 0] = q[3:7]
        alpha[:, 1] = q[3:7] + qd[3:7] * t_f / m
        alpha[2, -2:] -= self.speed_bias  # landing hip further forward when running too fast
        self.a_f = {"alpha": alpha, "coeffs": bezier_coefficients(alpha), "T_f": t_f}
        self.t_flight = 0.0
        self.phase = "flight"

    def _pick_gait(self, command: float) -> None:
        """Gait for the next stride: the shipped family interpolated at the command."""
        self.gait = interpolate_gait(self.gaits, float(command))

    def _stride_speed_update(self, command: float) -> None:
        """Stride-to-stride speed correction (an addition to the paper's controller): the
        landing posture of the next flight (the swing hip's final Bézier points, a_{f,M-1},
        a_{f,M}) is moved forward by ``speed_gain`` rad per m/s of the last stride's speed
        excess (boom hip velocity averaged over the stride), bounded by ``max_speed_bias`` rad:
        foot placement as in Raibert's speed control. Proportional only: a persistent
        placement offset already changes the speed stride after stride (the plant integrates)."""
        if self._stride_samples >= 10:
            v_stride = self._stride_speed_sum / self._stride_samples
            self.last_stride_speed = v_stride
            self.speed_bias = float(
                np.clip(self.speed_gain * (v_stride - command), -self.max_speed_bias, self.max_speed_bias)
            )
        self._stride_speed_sum = 0.0
        self._stride_samples = 0

    # ----------------------------------------------------------------------- act
    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        contact = obs[13:15] > 0.5
        self._stride_speed_sum += float(obs[11])  # boom: hip forward velocity
        self._stride_samples += 1
        if self.gait is None:  # first call of an episode: start in stance on the loaded foot
            self.stance_leg = 0 if contact[0] or not contact[1] else 1
            self._pick_gait(float(obs[15]))
            q, _ = self._state(obs)
            self._begin_stance(q)
        if self.phase == "flight":
            swing = 1 - self.stance_leg
            if contact[swing] and self.t_flight > 0.01:
                # landing: relabel (eq. 6); the stance parameters are updated (eq. 16) once the
                # (soft, few-millisecond) impact is over, from the post-impact configuration
                self.stance_leg = swing
                self.events.append((self.time, "landing"))
                self._stride_speed_update(float(obs[15]))
                self._pick_gait(float(obs[15]))
                self.phase = "stance"
                self._impact_steps = 0
        q, qd = self._state(obs)
        if self._impact_steps is not None:
            # impact in progress: the rigid model treats it as instantaneous; hold the last
            # torque until the landing foot has stopped (boom hip velocity + leg kinematics)
            self.dyn.set_position(q)
            v_foot = obs[11:13] + self.dyn.foot_jac(0)[:, 2:] @ qd[2:]
            if self._impact_steps < self.max_impact_steps and np.hypot(*v_foot) > self.impact_end_speed:
                self._impact_steps += 1
                self.time += self.dt
                return self.ctrl_to_action(self.last_u)
            self._impact_steps = None
            self._begin_stance(q, self._stance_base_velocity(q, qd))
        if self.phase == "stance":
            qd = self._stance_base_velocity(q, qd)
            th = float(C_THETA @ q)
            if th >= self.a_s["theta_minus"]:
                self.events.append((self.time, "takeoff"))
                self._begin_flight(q, qd)
        if self.phase == "stance":
            u = self._stance_torque(q, qd)
        else:
            u = self._flight_torque(q, qd)
        self.time += self.dt
        if self.phase == "flight":
            self.t_flight += self.dt
        u = np.clip(u, -self.torque_saturation, self.torque_saturation)
        u_model = u[SWAP_U] if self.stance_leg == 1 else u
        self.last_u = u_model
        return self.ctrl_to_action(u_model)

    def _stance_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        a = self.a_s
        th = float(C_THETA @ q)
        th_dot = float(C_THETA @ qd)
        delta = a["theta_minus"] - a["theta_plus"]
        s = float(np.clip((th - a["theta_plus"]) / delta, 0.0, 1.0))
        b, db, ddb = bezier_eval(a["coeffs"], s)
        hd, dhd, ddhd = b, db / delta, ddb / delta**2
        self.y = q[3:7] - hd
        self.dy = qd[3:7] - dhd * th_dot
        self.theta = th
        v = output_feedback(self.y, self.dy, self.eps_stance, self.output_control, self.alpha_ft)
        _, u, lam = self.dyn.stance_solve(q, qd, v, hd, dhd, ddhd)
        self.last_grf = lam
        return u

    def _flight_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        a = self.a_f
        t_f = a["T_f"]
        s = self.t_flight / t_f
        if s < 1.0:
            b, db, ddb = bezier_eval(a["coeffs"], s)
            hd, dhd, ddhd = b, db / t_f, ddb / t_f**2
        else:
            # past the planned landing (the ground is not there yet): continue along the
            # landing direction at the landing rate h'(1), so that the foot keeps approaching
            # the ground as designed, for at most 0.25 T_f, then hold
            _, db1, _ = bezier_eval(a["coeffs"], 1.0)
            s_ext = min(s, 1.25)
            hd = a["alpha"][:, -1] + db1 * (s_ext - 1.0)
            dhd = db1 / t_f if s < 1.25 else np.zeros(4)
            ddhd = np.zeros(4)
        qd = qd.copy()
        qd[0:2] = 0.0  # base velocity does not enter the joint dynamics
        self.y = q[3:7] - hd
        self.dy = qd[3:7] - dhd
        self.theta = min(s, 1.0)
        v = output_feedback(self.y, self.dy, self.eps_flight, self.output_control, self.alpha_ft)
        _, u = self.dyn.flight_solve(q, qd, ddhd + v)
        return u


# --------------------------------------------------------------------- rollouts
def rollout(
    env: Any,
    controller: RabbitHZDController,
    n_steps: int,
    command: float | None = None,
    seed: int | None = 0,
    record: bool = True,
    push: tuple[float, float] | None = None,
    stop_on_termination: bool = True,
    contact_forces: bool = True,
    max_landings: int | None = None,
) -> dict[str, Any]:
    """Run the expert on ``env`` (a RabbitRunEnv, possibly wrapped) and record a trace.

    ``push = (time_s, impulse_Ns)``: a horizontal impulse applied to the torso at that time (as
    a force over one control period). Returns a dict of equal-length arrays (``time``, ``obs``,
    ``action``, every scalar info key, controller ``phase`` (1 stance, 0 flight),
    ``stance_leg``, ``y`` (T x 4), applied ``torque`` (T x 4), stance ``grf`` from the
    simulator (T x 2 per foot: tangential, normal)) plus ``terminated``, ``steps``.
    ``max_landings``: stop after that many landings (running steps) of the controller."""
    base = env.unwrapped
    options = None if command is None else {"command": command}
    obs, info = env.reset(seed=seed, options=options)
    controller.reset()
    trace: dict[str, list] = {
        "time": [],
        "obs": [],
        "action": [],
        "phase": [],
        "stance_leg": [],
        "y": [],
        "torque": [],
        "grf_1": [],
        "grf_2": [],
    }
    terminated = False
    torso = base.model.body("torso").id
    foot_geoms = [base.model.geom("foot_1").id, base.model.geom("foot_2").id]
    force6 = np.zeros(6)
    k = 0
    n_events = landings = 0
    for k in range(n_steps):
        action = controller.act(obs)
        if push is not None:
            t_push, impulse = push
            on = abs(k * base.dt - t_push) < 0.5 * base.dt
            base.data.xfrc_applied[torso, 0] = impulse / base.dt if on else 0.0
        obs_next, _, terminated, truncated, info = env.step(action)
        if record:
            trace["time"].append(base.data.time)
            trace["obs"].append(obs_next)
            trace["action"].append(action)
            trace["phase"].append(1.0 if controller.phase == "stance" else 0.0)
            trace["stance_leg"].append(float(controller.stance_leg))
            trace["y"].append(controller.y.copy())
            trace["torque"].append(base.data.actuator_force.copy())
            grf = np.zeros((2, 2))
            d = base.data
            for c in range(d.ncon if contact_forces else 0):
                con = d.contact[c]
                for leg in (0, 1):
                    if foot_geoms[leg] in (con.geom1, con.geom2):
                        mujoco.mj_contactForce(base.model, d, c, force6)
                        # contact frame: normal first; the plane's normal is +z
                        frame = con.frame.reshape(3, 3)
                        f_world = frame.T @ force6[:3]
                        sign = 1.0 if con.geom2 == foot_geoms[leg] else -1.0
                        grf[leg] += sign * f_world[[0, 2]]
            trace["grf_1"].append(grf[0])
            trace["grf_2"].append(grf[1])
            for key, value in info.items():
                if np.isscalar(value) and not isinstance(value, str):
                    trace.setdefault(key, []).append(float(value))
        obs = obs_next
        if terminated and stop_on_termination:
            break
        if max_landings is not None and len(controller.events) > n_events:
            n_events = len(controller.events)
            landings += controller.events[-1][1] == "landing"
            if landings >= max_landings:
                break
        if truncated:
            break
    if push is not None:
        base.data.xfrc_applied[torso] = 0.0
    out: dict[str, Any] = {}
    n = len(trace["time"])
    for key, values in trace.items():
        if len(values) == n:
            out[key] = np.array(values)
    out["terminated"] = bool(terminated)
    out["termination_reason"] = info.get("termination_reason")
    out["steps"] = k + 1
    out["events"] = list(controller.events)
    return out


def stride_metrics(trace: dict[str, Any], dt: float, skip_strides: int = 2) -> dict[str, Any]:
    """The Sec. 4.4 quantities measured on a closed-loop trace of :func:`rollout`.

    Strides are delimited by the controller's landing events; the first ``skip_strides``
    (start-up from the launch state) are left out. Friction ratio = |F_t| / F_n of the
    simulator's contact force on the stance foot (samples with F_n > 50 N, the impact
    included); swing clearance = lowest swing-foot point during stance, after the impact;
    approach angle = landing-foot velocity direction from vertical in the step before touchdown.
    """
    t = trace["time"]
    landings = [tt for tt, ev in trace["events"] if ev == "landing"]
    takeoffs = [tt for tt, ev in trace["events"] if ev == "takeoff"]
    if len(landings) < skip_strides + 2:
        return {"strides": 0}
    t0, t1 = landings[skip_strides], landings[-1]
    sel = (t > t0 + 1e-9) & (t <= t1 + 1e-9)
    x = trace["x_position"]
    n_str = len(landings) - 1 - skip_strides
    speed = (np.interp(t1, t, x) - np.interp(t0, t, x)) / (t1 - t0)
    flight_times = []
    for tl in landings[skip_strides + 1 :]:
        prev = [to for to in takeoffs if to < tl]
        if prev:
            flight_times.append(tl - prev[-1])
    stride = (t1 - t0) / n_str
    phase = trace["phase"][sel]
    leg = trace["stance_leg"][sel].astype(int)
    obs = trace["obs"][sel]
    grf = np.stack([trace["grf_1"][sel], trace["grf_2"][sel]], axis=1)  # (T, 2 legs, (t, n))
    idx = np.arange(len(leg))
    g_st = grf[idx, leg]
    loaded = g_st[:, 1] > 50.0
    friction = float(np.max(np.abs(g_st[loaded, 0]) / g_st[loaded, 1])) if loaded.any() else float("nan")
    heights = np.stack([trace["foot_1_height"][sel], trace["foot_2_height"][sel]], axis=1)
    swing_h = heights[idx, 1 - leg]
    in_stance = phase > 0.5
    # the first 20 ms after a landing belong to the impact / leg exchange
    t_sel = t[sel]
    after_impact = np.ones_like(in_stance)
    for tl in landings:
        after_impact &= ~((t_sel > tl) & (t_sel < tl + 0.02))
    clearance = float(swing_h[in_stance & after_impact].min())
    approach = []
    xs = np.stack([trace["foot_1_x"], trace["foot_2_x"]], axis=1)
    hs = np.stack([trace["foot_1_height"], trace["foot_2_height"]], axis=1)
    legs_all = trace["stance_leg"].astype(int)
    for tl in landings[skip_strides:]:
        k = int(np.searchsorted(t, tl - 1e-9))  # the sample in which the contact appeared
        if k < 2 or k + 1 >= len(t):
            continue
        lg = legs_all[k + 1]  # relabeled at the next control step
        vx = (xs[k - 1, lg] - xs[k - 2, lg]) / dt
        vz = (hs[k - 1, lg] - hs[k - 2, lg]) / dt
        approach.append(float(np.degrees(np.arctan2(abs(vx), -vz))))
    torque = trace["torque"][sel]
    return {
        "strides": n_str,
        "average_speed": float(speed),
        "stride_time": float(stride),
        "flight_time": float(np.mean(flight_times)),
        "flight_fraction": float(np.mean(flight_times) / stride),
        "peak_torque": float(np.abs(torque).max()),
        "peak_torque_outside_impact": float(np.abs(torque[after_impact]).max()),
        "torque_p99": float(np.percentile(np.abs(torque), 99)),
        "max_friction_ratio": friction,
        "min_swing_clearance": clearance,
        "max_approach_angle_deg": float(max(approach)) if approach else float("nan"),
        "peak_joint_speed": float(np.abs(obs[:, 6:10]).max()),
        "knee_range": [float(obs[:, [2, 4]].min()), float(obs[:, [2, 4]].max())],
        "hip_range": [float(obs[:, [1, 3]].min()), float(obs[:, [1, 3]].max())],
        "max_abs_y_end_of_stance": float(
            max(
                np.abs(trace["y"][max(int(np.searchsorted(t, tt - 1e-9)) - 1, 0)]).max()
                for tt in takeoffs
                if t0 < tt < t1
            )
        ),
    }


# ------------------------------------------------------------------ evaluation
def stride_speeds(trace: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(landing times, average hip speed of each stride between successive landings)."""
    landings = np.array([tt for tt, ev in trace["events"] if ev == "landing"])
    if len(landings) < 2:
        return landings, np.zeros(0)
    x = np.interp(landings, trace["time"], trace["x_position"])
    return landings, np.diff(x) / np.diff(landings)


def saturated_fraction(trace: dict[str, Any], controller: RabbitHZDController) -> float:
    """Share of the control periods of a :func:`rollout` trace with a joint at the saturation."""
    return float(np.mean(np.abs(trace["torque"]).max(axis=1) >= controller.torque_saturation - 1e-6))


def evaluate_expert(
    speed: float,
    steps: int = 201,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    controller_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run the expert for ``steps`` running steps (landings) at the command ``speed``.

    Returns ``survived``, ``steps`` (landings reached), ``termination_reason``, the
    :func:`stride_metrics` of the run (Sec. 4.4 quantities measured on the MuJoCo closed loop,
    the first two start-up strides left out), ``speed_error`` (average speed minus command) and
    ``torque_saturated_fraction`` (share of control periods with a joint at the saturation)."""
    env = RabbitRunEnv(**(env_kwargs or {}))
    ctrl = RabbitHZDController(env.design_constants, **(controller_kwargs or {}))
    nearest = min(ctrl.gaits, key=lambda g: abs(g.speed - speed)).info["design_metrics"]
    stride_time = nearest["stance_time"] + nearest["flight_time"]
    n_max = int(np.ceil(1.5 * (steps + 3) * stride_time / env.dt))
    trace = rollout(env, ctrl, n_max, command=speed, seed=seed, max_landings=steps + 1)
    env.close()
    n_landings = sum(ev == "landing" for _, ev in trace["events"])
    metrics = stride_metrics(trace, env.dt)
    return {
        "command": float(speed),
        "seed": int(seed),
        "survived": not trace["terminated"] and n_landings >= steps,
        "steps": int(n_landings),
        "termination_reason": trace["termination_reason"],
        "seconds": float(trace["time"][-1]),
        "speed_error": metrics.get("average_speed", float("nan")) - float(speed),
        "torque_saturated_fraction": saturated_fraction(trace, ctrl),
        **metrics,
    }


def push_recovery(
    speed: float,
    impulse: float,
    seed: int = 0,
    push_time: float = 4.0,
    after: float = 8.0,
    tolerance: float = 0.03,
    env_kwargs: dict[str, Any] | None = None,
    controller_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """A horizontal push of ``impulse`` N s on the torso at ``push_time`` s (one control period).

    ``survived``: no fall within ``after`` s of the push; ``recovered``: the last three strides
    average within ``tolerance`` m/s of the speed of the three strides before the push;
    ``strides_to_recover``: strides after the push until every later stride speed is within
    2 ``tolerance`` of that pre-push speed (NaN if never)."""
    env = RabbitRunEnv(**(env_kwargs or {}))
    ctrl = RabbitHZDController(env.design_constants, **(controller_kwargs or {}))
    trace = rollout(
        env, ctrl, int(round((push_time + after) / env.dt)), command=speed, seed=seed, push=(push_time, impulse)
    )
    env.close()
    landings, v = stride_speeds(trace)
    before = v[(landings[1:] <= push_time)][-3:]
    after_push = v[landings[:-1] > push_time]
    v_ref = float(np.mean(before)) if len(before) else float("nan")
    survived = not trace["terminated"]
    recovered = bool(survived and len(after_push) >= 3 and abs(np.mean(after_push[-3:]) - v_ref) <= tolerance)
    off = np.flatnonzero(np.abs(after_push - v_ref) > 2 * tolerance)
    strides = float(off[-1] + 1) if len(off) else 0.0
    if not recovered or (len(off) and off[-1] >= len(after_push) - 1):
        strides = float("nan")
    return {
        "command": float(speed),
        "impulse": float(impulse),
        "seed": int(seed),
        "survived": survived,
        "recovered": recovered,
        "pre_push_speed": v_ref,
        "strides_to_recover": strides,
        "termination_reason": trace["termination_reason"],
    }


def largest_push(
    speed: float,
    direction: float,
    seed: int = 0,
    step: float = 2.5,
    max_impulse: float = 40.0,
    **kwargs: Any,
) -> dict[str, Any]:
    """Largest push (multiples of ``step`` N s, sign ``direction``) the expert recovers from;
    pushes are tried in increasing size until the first one it does not recover from."""
    best: dict[str, Any] | None = None
    tried = []
    impulse = step
    while impulse <= max_impulse + 1e-9:
        r = push_recovery(speed, direction * impulse, seed=seed, **kwargs)
        tried.append(r)
        if not r["recovered"]:
            break
        best = r
        impulse += step
    return {"largest": best, "first_failure": tried[-1] if not tried[-1]["recovered"] else None}


def _evaluate_job(args: tuple) -> dict[str, Any]:
    kind, speed, seed, steps, env_kwargs = args
    if kind == "run":
        return evaluate_expert(speed, steps=steps, seed=seed, env_kwargs=env_kwargs)
    return {"command": speed, "seed": seed, "direction": kind, **largest_push(speed, kind, seed, env_kwargs=env_kwargs)}


def main(argv: list[str] | None = None) -> int:
    """``python -m baselines.rabbit_hzd``: the long closed-loop evaluation of the expert
    (200+ running steps per shipped gait and seed, the Sec. 4.4 table, pushes)."""
    import argparse
    import json as _json
    from concurrent.futures import ProcessPoolExecutor

    ap = argparse.ArgumentParser(description=main.__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", type=float, nargs="*", default=None, help="commands (default: every shipped gait)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--steps", type=int, default=201, help="running steps (landings) per run")
    ap.add_argument("--torso-mass", type=float, default=12.0)
    ap.add_argument(
        "--push-speeds", type=float, nargs="*", default=[], help="commands at which to find the largest pushes (seed 0)"
    )
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="JSON file for every run's figures")
    args = ap.parse_args(argv)
    if args.steps < 3:
        ap.error(f"--steps must be at least 3 (two start-up strides are left out); got {args.steps}")
    env_kwargs = {"torso_mass": args.torso_mass}
    env = RabbitRunEnv(**(env_kwargs or {}))
    shipped = sorted({round(g.speed, 3) for g in load_gaits(None, model_key(env.design_constants))})
    env.close()
    speeds = args.speeds or shipped
    jobs = [("run", v, s, args.steps, env_kwargs) for v in speeds for s in args.seeds]
    jobs += [(d, v, 0, 0, env_kwargs) for v in args.push_speeds for d in (1.0, -1.0)]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(_evaluate_job, jobs))
    runs = [r for r in results if "survived" in r]
    print(f"RabbitRun-v0 expert, torso {args.torso_mass} kg, {args.steps} running steps per run, seeds {args.seeds}")
    print()
    print(
        "| command (m/s) | runs without fall | steps | speed error (m/s) | flight fraction | peak torque (N m) "
        "| time saturated | friction | swing clearance (m) | approach (deg) | joint speed (rad/s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for v in speeds:
        rs = [r for r in runs if r["command"] == v]
        ok = [r for r in rs if r.get("strides", 0)]

        def worst(key, fn=max, rs=ok):
            vals = [r[key] for r in rs if np.isfinite(r[key])]
            return fn(vals) if vals else float("nan")

        print(
            f"| {v:.2f} | {sum(r['survived'] for r in rs)}/{len(rs)} | {min(r['steps'] for r in rs)} "
            f"| {worst('speed_error', lambda a: max(a, key=abs)):+.4f} | {worst('flight_fraction', min):.3f} "
            f"| {worst('peak_torque'):.1f} | {worst('torque_saturated_fraction'):.4f} "
            f"| {worst('max_friction_ratio'):.3f} | {worst('min_swing_clearance', min):.3f} "
            f"| {worst('max_approach_angle_deg'):.1f} | {worst('peak_joint_speed'):.2f} |"
        )
    print()
    print(
        "limits (Sec. 4.4): |error| <= 0.03, flight >= 0.25, torque < 100, friction < 0.7, clearance > 0.07, "
        "approach < 45, joint speed < 5; worst value over seeds shown"
    )
    pushes = [r for r in results if "direction" in r]
    if pushes:
        print()
        print(
            "| command (m/s) | direction | largest push recovered (N s) | strides to recover "
            "| next push (N s) | next push: fell or not recovered |"
        )
        print("|---|---|---|---|---|---|")
        for r in pushes:
            best, fail = r["largest"], r["first_failure"]
            print(
                f"| {r['command']:.2f} | {'forward' if r['direction'] > 0 else 'backward'} "
                f"| {abs(best['impulse']) if best else 0:.1f} "
                f"| {best['strides_to_recover'] if best else float('nan'):.0f} "
                f"| {abs(fail['impulse']) if fail else float('nan'):.1f} "
                f"| {('not recovered' if fail['survived'] else 'fell') if fail else '-'} |"
            )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(_json.dumps(results, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
