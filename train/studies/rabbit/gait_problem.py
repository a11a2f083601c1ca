"""The optimization problem of RABBIT's running gaits ([Morris06], Sec. 4): the design model,
the terms J, EQ, INEQ of Table 1 and the solver steps, for one gait at one speed.

:class:`GaitProblem` evaluates J, EQ and INEQ for a vector of independent terms and solves them
(:meth:`~GaitProblem.feasibility`, :meth:`~GaitProblem.solve`, :meth:`~GaitProblem.restore_and_polish`);
:class:`DesignSettings` holds the limits of Sec. 4.4 and the design margins. The running family's
continuation and its command line are :mod:`legged_envs.train.studies.rabbit.gait_design`; the walking
gait (:mod:`~legged_envs.train.studies.rabbit.walking_design`), the walk-to-run transition
(:mod:`~legged_envs.train.studies.rabbit.walk_run_design`) and the design model's Poincaré map
(:mod:`~legged_envs.train.studies.rabbit.design_poincare`) subclass :class:`GaitProblem`.


**Design model.** The MuJoCo model itself (the controller's contact-free copy,
:class:`legged_envs.baselines.rabbit.dynamics.RabbitDynamics`): stance = the rigid model with the stance foot as
a holonomic constraint and the virtual constraints enforced (the closed loop of the expert's
stance controller, integrated with RK4 on a fixed grid in theta_s, so the stance ends exactly
at theta_s^-); flight = free dynamics with the time-scaled constraints, integrated with RK4 on
a fixed grid over the flight time T_f of eq. (17); landing = rigid impact map from M and the
contact Jacobian (eq. 5), then relabeling (eq. 6).

**Terms of optimization** (Table 1, adapted to Bézier control points): independent: the
post-impact state x_s^{+*} (10), stance control points alpha_{s,2..Ms} (4 each), theta_s^{-*},
flight control points alpha_{f,2..Mf} (4 each) and the landing CoM height y_{cm,f}^{-*};
dependent: theta_s^{+*}, alpha_{s,0}, alpha_{s,1} (eqs. 16, 23), alpha_{f,0}, alpha_{f,1},
T_f (eqs. 17, 22).

**Cost** J: electrical energy per distance, taken proportional to the integral of the squared
torques divided by the step length (copper losses, I ~ torque).

**EQ**: periodicity ``x_s^+ = x_s^{+*}`` after the landing, the landing foot on the ground at
t = T_f (so that y_{cm,f}^{-*} is the CoM height at landing), the average speed, and, with
``--setting step_time=T``, the step period (none of the shipped gaits sets it).
The third equality of Sec. 4.4, "continuity of required frictional forces on takeoff and
landing", is dropped. Read as: the required friction ratio |F_t| / F_n stays continuous (finite)
where the stance force starts and ends. Here the stance foot stays loaded (F_n >= 30 N, INEQ)
until the takeoff decision theta_s = theta_s^- (Sec. 3.6) lifts it (>= 3 m/s^2), and the ratio is
bounded (< 0.7) over the whole stance and in the landing impulse, so the ratio never meets
F_n -> 0; requiring the forces to vanish at theta_s^- would instead leave the instant the foot
unloads to the (soft) contact, before or after the decision. ``reports/rabbit/morris06.md``.

**INEQ** (Sec. 4.4, with design margins given in ``DesignSettings``): |torque| < 100 N m,
knee in 0..70 deg and femur in -70..50 deg about the torso, swing foot > 7 cm above the floor
in stance, required friction < 0.7 in stance and in the landing impulse, flight >= 25 % of the
step, landing approach within 45 deg of vertical, |joint rates| < 5 rad/s; plus physical
feasibility: positive normal force in stance, the takeoff foot lifting off, the other foot
above the floor in flight, theta_s increasing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares, minimize

from legged_envs.base import asset_path
from legged_envs.baselines.rabbit.bezier import bezier_coefficients, bezier_eval
from legged_envs.baselines.rabbit.dynamics import C_THETA, SWAP_Q, RabbitDynamics
from legged_envs.baselines.rabbit.gaits import Gait
from legged_envs.rabbit_run import StanceFoot

MS = 5  # stance Bézier degree (m_s)
MF = 4  # flight Bézier degree (m_f)


@dataclass
class DesignSettings:
    """Limits of Sec. 4.4 and the design margins used (the optimizer sees the margin values)."""

    torque_max: float = 90.0  # limit 100 N m
    knee_min: float = 0.02  # limit 0 rad
    knee_max: float = 1.17  # limit 70 deg = 1.222 rad
    hip_min: float = -1.17  # limit -70 deg
    hip_max: float = 0.82  # limit 50 deg = 0.873 rad
    swing_clearance: float = 0.08  # limit 7 cm
    friction: float = 0.6  # limit 0.7
    flight_fraction: float = 0.27  # limit 25 %
    approach_margin: float = 0.05  # m/s: -zdot - |xdot| >= margin (limit 45 deg)
    joint_speed: float = 4.5  # limit 5 rad/s
    min_normal_force: float = 30.0  # N, stance foot stays loaded until takeoff
    liftoff_accel: float = 3.0  # m/s^2, takeoff foot accelerates upwards at takeoff
    n_stance: int = 20
    n_flight: int = 10
    torso_mass: float = 12.0
    rotor_inertia: bool = True
    joint_friction: bool = False
    step_time: float = 0.0  # s, EQ: the step period (stance + flight); 0 leaves it to the optimizer

    def relaxed_limits(self) -> list[str]:
        """The Sec. 4.4 limits these settings go beyond (``--setting`` can relax them)."""
        beyond = {
            "torque_max": self.torque_max > 100.0,
            "knee_min": self.knee_min < 0.0,
            "knee_max": self.knee_max > np.radians(70),
            "hip_min": self.hip_min < -np.radians(70),
            "hip_max": self.hip_max > np.radians(50),
            "swing_clearance": self.swing_clearance < 0.07,
            "friction": self.friction > 0.7,
            "flight_fraction": self.flight_fraction < 0.25,
            "approach_margin": self.approach_margin < 0.0,
            "joint_speed": self.joint_speed > 5.0,
        }
        return [name for name, out in beyond.items() if out]


class GaitProblem:
    """Evaluation of J, EQ, INEQ for one vector of independent terms (Table 1)."""

    def __init__(self, speed: float, settings: DesignSettings, model_path: str | None = None):
        self.speed = float(speed)
        self.st = settings
        self.dyn = RabbitDynamics(
            model_path or asset_path("rabbit.xml"), settings.torso_mass, settings.rotor_inertia, settings.joint_friction
        )
        self.r = self.dyn.foot_radius
        self.stance_foot = StanceFoot(self.dyn.model, self.dyn.data)
        self.n_var = 10 + 4 * (MS - 1) + 1 + 4 * (MF - 1) + 1
        self._cache: dict[bytes, Any] = {}
        self.gain_p, self.gain_d = 400.0, 40.0

    # ------------------------------------------------------------------ packing
    def unpack(self, x: np.ndarray) -> dict[str, Any]:
        i = 0
        xs = x[i : i + 10]
        i += 10
        a_s_free = x[i : i + 4 * (MS - 1)].reshape(4, MS - 1)
        i += 4 * (MS - 1)
        th_minus = x[i]
        i += 1
        a_f_free = x[i : i + 4 * (MF - 1)].reshape(4, MF - 1)
        i += 4 * (MF - 1)
        t_f = x[i]
        return {"xs": xs, "a_s_free": a_s_free, "theta_minus": th_minus, "a_f_free": a_f_free, "T_f": t_f}

    @staticmethod
    def pack(xs, a_s_free, th_minus, a_f_free, t_f) -> np.ndarray:
        return np.concatenate([xs, np.ravel(a_s_free), [th_minus], np.ravel(a_f_free), [t_f]])

    # ------------------------------------------------------------------ phases
    def _stance_rhs(self, q, qd, a_s, th_p, th_m, foot_ref):
        th = C_THETA @ q
        th_dot = C_THETA @ qd
        delta = th_m - th_p
        b, db, ddb = bezier_eval(a_s, (th - th_p) / delta)
        hd, dhd, ddhd = b, db / delta, ddb / delta**2
        y = q[3:7] - hd
        dy = qd[3:7] - dhd * th_dot
        v = -self.gain_p * y - self.gain_d * dy
        qdd, u, lam = self.dyn.stance_solve(q, qd, v, hd, dhd, ddhd, stab=(400.0, 40.0), foot_ref=foot_ref)
        return qdd, u, lam, th_dot

    def _flight_rhs(self, q, qd, a_f, t_f, t):
        b, db, ddb = bezier_eval(a_f, t / t_f)
        hd, dhd, ddhd = b, db / t_f, ddb / t_f**2
        y = q[3:7] - hd
        dy = qd[3:7] - dhd
        v = -self.gain_p * y - self.gain_d * dy
        qd0 = qd.copy()
        qd0[0:2] = 0.0
        qdd, u = self.dyn.flight_solve(q, qd0, ddhd + v)
        return qdd, u

    def integrate_stance(self, q, qd, a_s_c, th_p, th_m, foot_ref):
        """Stance of the design model with the virtual constraints enforced, from (q, qd) at
        theta_s^+ to theta_s^-: RK4 on a fixed grid of ``n_stance`` steps in theta_s
        (dX/dtheta = Xdot / theta_dot). Returns (q, qd) at theta_s^-, the grid record (torques u,
        contact forces lam, q, qd, swing-foot height, theta_dot, time), the stance time and the
        integral of |u|^2 dt."""
        st = self.st
        delta = th_m - th_p
        n = st.n_stance
        h = delta / n
        rec = {"u": [], "lam": [], "qd": [], "q": [], "swing_h": [], "th_dot": [], "t": []}
        t_s = 0.0
        energy = 0.0

        def f_st(q, qd):
            qdd, u, lam, th_dot = self._stance_rhs(q, qd, a_s_c, th_p, th_m, foot_ref)
            inv = 1.0 / max(th_dot, 0.05)
            return qd * inv, qdd * inv, inv, float(u @ u) * inv, u, lam, th_dot

        for k in range(n + 1):
            k1 = f_st(q, qd)
            self.dyn.set_position(q)
            rec["u"].append(k1[4])
            rec["lam"].append(k1[5])
            rec["th_dot"].append(k1[6])
            rec["q"].append(q.copy())
            rec["qd"].append(qd.copy())
            rec["swing_h"].append(self.dyn.foot_pos(1)[1] - self.r)
            rec["t"].append(t_s)
            if k == n:
                break
            k2 = f_st(q + 0.5 * h * k1[0], qd + 0.5 * h * k1[1])
            k3 = f_st(q + 0.5 * h * k2[0], qd + 0.5 * h * k2[1])
            k4 = f_st(q + h * k3[0], qd + h * k3[1])
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            qd = qd + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            if not (np.abs(qd).max() < 100 and np.abs(q[2:]).max() < 4):
                raise FloatingPointError("stance diverged")
            t_s += h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            energy += h / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])

        return q, qd, rec, t_s, energy

    def integrate_flight(self, q, qd, a_f_c, t_f, energy):
        """Flight of the design model with the time-scaled constraints enforced, from the takeoff
        state (q, qd) for T_f = ``t_f``: RK4 on a fixed grid of ``n_flight`` steps in time. Returns
        (q, qd) at landing, the grid record (torques u, q, qd, both feet's heights), the takeoff
        foot's vertical acceleration at takeoff and ``energy`` plus the flight's integral of
        |u|^2 dt."""
        nf = self.st.n_flight
        hf = t_f / nf
        frec = {"u": [], "qd": [], "q": [], "foot1_h": [], "foot2_h": []}
        t = 0.0
        liftoff_acc = None
        for k in range(nf + 1):
            qdd1, u1 = self._flight_rhs(q, qd, a_f_c, t_f, min(t, t_f))
            self.dyn.set_position(q)
            frec["u"].append(u1)
            frec["q"].append(q.copy())
            frec["qd"].append(qd.copy())
            frec["foot1_h"].append(self.dyn.foot_pos(0)[1] - self.r)
            frec["foot2_h"].append(self.dyn.foot_pos(1)[1] - self.r)
            if k == 0:
                self.dyn.forward(q, qd)
                J1 = self.dyn.foot_jac(0)
                liftoff_acc = float((J1 @ qdd1 + self.dyn.foot_jacdot_qd(0, qd))[1])
            if k == nf:
                break
            energy_rate = float(u1 @ u1)
            k2 = self._flight_rhs(q + 0.5 * hf * qd, qd + 0.5 * hf * qdd1, a_f_c, t_f, t + 0.5 * hf)
            qd2 = qd + 0.5 * hf * qdd1
            k3 = self._flight_rhs(q + 0.5 * hf * qd2, qd + 0.5 * hf * k2[0], a_f_c, t_f, t + 0.5 * hf)
            qd3 = qd + 0.5 * hf * k2[0]
            k4 = self._flight_rhs(q + hf * (qd + 0.5 * hf * k2[0]), qd + hf * k3[0], a_f_c, t_f, t + hf)
            qd4 = qd + hf * k3[0]
            q = q + hf / 6 * (qd + 2 * qd2 + 2 * qd3 + qd4)
            qd = qd + hf / 6 * (qdd1 + 2 * k2[0] + 2 * k3[0] + k4[0])
            energy += (
                hf / 6 * (energy_rate + 2 * float(k2[1] @ k2[1]) + 2 * float(k3[1] @ k3[1]) + float(k4[1] @ k4[1]))
            )
            t += hf
            if not (np.abs(qd).max() < 100 and np.abs(q[2:]).max() < 4):
                raise FloatingPointError("flight diverged")
        return q, qd, frec, liftoff_acc, energy

    def simulate(self, x: np.ndarray) -> dict[str, Any]:
        """One step of the design model from x_s^{+*}: stance, takeoff, flight, landing."""
        p = self.unpack(x)
        q, qd = self.stance_foot.state(p["xs"])  # foot 1 on the floor at x = 0
        foot_ref = np.array([0.0, self.r])
        th_p = float(C_THETA @ q)
        th_m = float(p["theta_minus"])
        th_dot_p = float(C_THETA @ qd)
        delta = th_m - th_p
        a_s = np.zeros((4, MS + 1))
        a_s[:, 0] = q[3:7]
        a_s[:, 1] = q[3:7] + (qd[3:7] / th_dot_p) * delta / MS
        a_s[:, 2:] = p["a_s_free"]
        a_s_c = bezier_coefficients(a_s)

        # ---- stance, RK4 on a fixed grid in theta (dX/dtheta = Xdot / theta_dot)
        q, qd, rec, t_s, energy = self.integrate_stance(q, qd, a_s_c, th_p, th_m, foot_ref)

        # ---- takeoff (eq. 7, 17, 22)
        self.dyn.forward(q, qd)
        y_cm0 = self.dyn.com()[1] - self.r
        dy_cm0 = float((self.dyn.com_jac() @ qd)[1])
        g = self.dyn.gravity
        # T_f is an independent term here; on the orbit it equals eq. (17) with y_{cm,f}^{-*}
        # the CoM height at t = T_f (the CoM is ballistic), given that T_f is past the apex
        t_f = float(p["T_f"])
        y_cm_land = y_cm0 + dy_cm0 * t_f - 0.5 * g * t_f**2
        disc = dy_cm0**2 - 2 * g * (y_cm_land - y_cm0)
        a_f = np.zeros((4, MF + 1))
        a_f[:, 0] = q[3:7]
        a_f[:, 1] = q[3:7] + qd[3:7] * t_f / MF
        a_f[:, 2:] = p["a_f_free"]
        a_f_c = bezier_coefficients(a_f)

        # ---- flight, RK4 in time
        q, qd, frec, liftoff_acc, energy = self.integrate_flight(q, qd, a_f_c, t_f, energy)

        # ---- landing (eq. 5, 6)
        self.dyn.forward(q, qd)
        foot2 = self.dyn.foot_pos(1)
        J2 = self.dyn.foot_jac(1)
        v_foot2 = J2 @ qd
        qd_plus, impulse = self.dyn.impact(q, qd, 1)
        q_new = q[SWAP_Q]
        qd_new = qd_plus[SWAP_Q]
        xs_new = np.concatenate([q_new[2:7], qd_new[2:7]])
        step = float(foot2[0])
        return {
            "p": p,
            "a_s": a_s,
            "a_f": a_f,
            "theta_plus": th_p,
            "theta_minus": th_m,
            "T_s": t_s,
            "T_f": t_f,
            "disc": disc,
            "y_cm_land": y_cm_land,
            "apex_time": dy_cm0 / g,
            "energy": energy,
            "step": step,
            "stance": {k: np.array(v) for k, v in rec.items()},
            "flight": {k: np.array(v) for k, v in frec.items()},
            "liftoff_acc": liftoff_acc,
            "foot2_landing": foot2,
            "v_foot2": v_foot2,
            "impulse": impulse,
            "xs_new": xs_new,
            "q_minus": q,
            "qd_minus": qd,
            "qd_plus": qd_plus,
        }

    # ------------------------------------------------------- J, EQ, INEQ
    def evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        key = x.tobytes()
        if key in self._cache:
            return self._cache[key]
        try:
            r = self.simulate(x)
            out = self._terms(r)
            if not (np.isfinite(out[0]) and np.isfinite(out[1]).all() and np.isfinite(out[2]).all()):
                raise FloatingPointError
        except (np.linalg.LinAlgError, FloatingPointError, ValueError):
            out = (1e3, np.full(self.n_eq, 10.0), np.full(self.n_ineq, -10.0))
        if len(self._cache) > 200:
            self._cache.clear()
        self._cache[key] = out
        return out

    def _terms(self, r: dict[str, Any]) -> tuple[float, np.ndarray, np.ndarray]:
        st = self.st
        p = r["p"]
        stance, flight = r["stance"], r["flight"]
        step = r["step"]
        t_tot = r["T_s"] + r["T_f"]
        cost = 1e-4 * r["energy"] / max(step, 0.05)
        eq = np.concatenate(
            [
                (r["xs_new"] - p["xs"]) * np.array([1, 1, 1, 1, 1, 0.1, 0.1, 0.1, 0.1, 0.1]) * 10,
                [10 * (r["foot2_landing"][1] - self.r)],
                [step / t_tot - self.speed],
                [10 * (t_tot - st.step_time)] if st.step_time > 0 else [],
            ]
        )
        qb_all = np.vstack([stance["q"][:, 3:7], flight["q"][:, 3:7]])
        rates_all = np.vstack([stance["qd"][:, 3:7], flight["qd"][:, 3:7]])
        u_all = np.vstack([stance["u"], flight["u"]])
        hips = qb_all[:, [0, 2]].ravel()
        knees = qb_all[:, [1, 3]].ravel()
        lam = stance["lam"]
        ineq = [
            (st.torque_max - u_all.ravel()) / 50,
            (st.torque_max + u_all.ravel()) / 50,
            (st.joint_speed - rates_all.ravel()) / 2,
            (st.joint_speed + rates_all.ravel()) / 2,
            knees - st.knee_min,
            st.knee_max - knees,
            hips - st.hip_min,
            st.hip_max - hips,
            10 * (stance["swing_h"] - st.swing_clearance),
            (lam[:, 1] - st.min_normal_force) / 300,
            (st.friction * lam[:, 1] - lam[:, 0]) / 300,
            (st.friction * lam[:, 1] + lam[:, 0]) / 300,
            stance["th_dot"] - 0.3,
            [r["theta_minus"] - r["theta_plus"] - 0.15],
            [r["T_f"] / t_tot - st.flight_fraction],
            [(r["liftoff_acc"] - st.liftoff_accel) / 10],
            10 * flight["foot1_h"][1:],
            10 * (flight["foot2_h"][:-2] - 0.005),
            [-r["v_foot2"][1] - abs(r["v_foot2"][0]) - st.approach_margin],
            [r["impulse"][1] / 10],
            [(st.friction * r["impulse"][1] - abs(r["impulse"][0])) / 10],
            [10 * (r["T_f"] - r["apex_time"])],
        ]
        return cost, eq, np.concatenate(ineq)

    def setup_sizes(self, x0: np.ndarray) -> None:
        r = self.simulate(x0)
        _, eq, ineq = self._terms(r)
        self.n_eq, self.n_ineq = len(eq), len(ineq)

    def jacobians(self, x: np.ndarray, h: float = 1e-6):
        f0, e0, i0 = self.evaluate(x)
        jf = np.zeros(len(x))
        je = np.zeros((len(e0), len(x)))
        ji = np.zeros((len(i0), len(x)))
        for k in range(len(x)):
            xk = x.copy()
            xk[k] += h
            f1, e1, i1 = self.evaluate(xk)
            jf[k] = (f1 - f0) / h
            je[:, k] = (e1 - e0) / h
            ji[:, k] = (i1 - i0) / h
        return jf, je, ji

    def bounds(self) -> list[tuple[float, float]]:
        """Box bounds of the independent terms (physically sensible postures and rates)."""
        st = self.st
        hip, knee = (st.hip_min, st.hip_max), (st.knee_min, st.knee_max)
        qb = [hip, knee, hip, knee]
        b = [(-0.4, 0.5), *qb, (-4.0, 4.0)] + [(-st.joint_speed, st.joint_speed)] * 4
        b += [bb for bb in qb for _ in range(MS - 1)]
        b += [(-0.2, 0.7)]
        b += [bb for bb in qb for _ in range(MF - 1)]
        b += [(0.06, 0.3)]
        return b

    def feasibility(self, x0: np.ndarray, max_nfev: int = 60, verbose: bool = True) -> np.ndarray:
        """Least-squares restoration: EQ and the violated INEQ driven to zero (bounded)."""
        self.setup_sizes(x0)
        lo, hi = np.array(self.bounds()).T
        x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)

        def res(x):
            _, e, i = self.evaluate(x)
            return np.concatenate([e, np.minimum(i, 0.0)])

        sol = least_squares(res, x0, bounds=(lo, hi), max_nfev=max_nfev, diff_step=1e-6, verbose=2 if verbose else 0)
        return sol.x

    def restore_and_polish(self, x: np.ndarray, res: Any, maxiter: int, verbose: bool) -> tuple:
        """``(x, res, cost, feasible)`` after :meth:`solve`: SLSQP can stall away from feasibility,
        so up to twice restore it (:meth:`feasibility`) and polish (:meth:`solve`, half the
        iterations); feasible means every equality within 1e-4 and no inequality below -1e-4."""
        f, e, i = self.evaluate(x)
        for _ in range(2):
            if np.abs(e).max() < 1e-4 and i.min() > -1e-4:
                break
            x = self.feasibility(x, max_nfev=40, verbose=verbose)
            x, res = self.solve(x, maxiter=maxiter // 2, verbose=verbose)
            f, e, i = self.evaluate(x)
        return x, res, f, bool(np.abs(e).max() < 1e-4 and i.min() > -1e-4)

    def solve(self, x0: np.ndarray, maxiter: int = 150, verbose: bool = True) -> tuple[np.ndarray, Any]:
        self.setup_sizes(x0)
        jac_cache: dict[bytes, Any] = {}

        def jac(x):
            key = x.tobytes()
            if key not in jac_cache:
                jac_cache.clear()
                jac_cache[key] = self.jacobians(x)
            return jac_cache[key]

        it = [0]

        def callback(x):
            it[0] += 1
            if verbose and it[0] % 5 == 0:
                f, e, i = self.evaluate(x)
                print(f"  iter {it[0]:4d}  J={f:.4f}  |EQ|={np.abs(e).max():.2e}  min INEQ={i.min():.3e}", flush=True)

        res = minimize(
            lambda x: self.evaluate(x)[0],
            x0,
            jac=lambda x: jac(x)[0],
            method="SLSQP",
            constraints=[
                {"type": "eq", "fun": lambda x: self.evaluate(x)[1], "jac": lambda x: jac(x)[1]},
                {"type": "ineq", "fun": lambda x: self.evaluate(x)[2], "jac": lambda x: jac(x)[2]},
            ],
            bounds=self.bounds(),
            options={"maxiter": maxiter, "ftol": 1e-6},
            callback=callback,
        )
        return res.x, res

    # ------------------------------------------------------------- results
    def to_gait(self, x: np.ndarray, extra: dict[str, Any] | None = None) -> Gait:
        r = self.simulate(x)
        m = self.metrics(r)
        return Gait(
            speed=float(r["step"] / (r["T_s"] + r["T_f"])),
            alpha_s=r["a_s"],
            theta_plus=r["theta_plus"],
            theta_minus=r["theta_minus"],
            alpha_f=r["a_f"],
            y_cm_minus=float(r["y_cm_land"]),
            x_s_plus=r["p"]["xs"].copy(),
            info={"design_metrics": m, "design_vector": x.tolist(), **(extra or {})},
        )

    def metrics(self, r: dict[str, Any]) -> dict[str, float]:
        stance, flight = r["stance"], r["flight"]
        u_all = np.vstack([stance["u"], flight["u"]])
        qb = np.vstack([stance["q"][:, 3:7], flight["q"][:, 3:7]])
        rates = np.vstack([stance["qd"][:, 3:7], flight["qd"][:, 3:7]])
        lam = stance["lam"]
        t_tot = r["T_s"] + r["T_f"]
        return {
            "speed": float(r["step"] / t_tot),
            "step_length": float(r["step"]),
            "stance_time": float(r["T_s"]),
            "flight_time": float(r["T_f"]),
            "flight_fraction": float(r["T_f"] / t_tot),
            "peak_torque": float(np.abs(u_all).max()),
            "peak_joint_speed": float(np.abs(rates).max()),
            "knee_range": [float(qb[:, [1, 3]].min()), float(qb[:, [1, 3]].max())],
            "hip_range": [float(qb[:, [0, 2]].min()), float(qb[:, [0, 2]].max())],
            "min_swing_clearance": float(stance["swing_h"].min()),
            "max_friction_ratio": float(np.max(np.abs(lam[:, 0]) / lam[:, 1])),
            "impact_friction_ratio": float(abs(r["impulse"][0]) / r["impulse"][1]),
            "approach_angle_deg": float(np.degrees(np.arctan2(abs(r["v_foot2"][0]), -r["v_foot2"][1]))),
            "energy_per_distance": float(r["energy"] / r["step"]),
            "periodicity_error": float(np.abs(r["xs_new"] - r["p"]["xs"]).max()),
        }
