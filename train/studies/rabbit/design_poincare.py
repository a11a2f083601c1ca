"""The restricted Poincaré map of [Morris06] Sec. 3.8 and Fig. 2(b) on the *design model* of a
running gait (not the MuJoCo closed loop of :mod:`legged_envs.train.studies.rabbit.poincare`).

Run as ``python -m legged_envs.train.studies.rabbit.design_poincare`` (the shipped 0.58 m/s gaits of both torso
masses; a few seconds per map): it writes ``results/rabbit/design_poincare.md`` (``--output`` to change
it; the results file ``.json`` beside it). The design model is
:class:`~legged_envs.train.studies.rabbit.gait_problem.GaitProblem`'s: the rigid robot (the controller's
contact-free MuJoCo copy), the stance foot a holonomic constraint, the rigid impact map of eq. (5).
The map:

* Section: takeoff, theta_s = theta_s^-. A point of the stance zero dynamics there is the
  orbit's takeoff configuration q^{-*} with the orbit's rates scaled by c (q_b' = a_{s,M-1}
  theta_s' on the surface), so ``zeta_k = c^2 zeta*``; zeta = sigma^2 / 2, sigma the angular
  momentum of the robot about the stance foot (kg m^2/s), as Fig. 2(b) defines it.
* One step: the takeoff update (eq. 17: T_f from the centre of mass state and y_{cm,f}^{-*};
  a_{f,0}, a_{f,1} at their design values, or with ``takeoff_state_update`` from the takeoff
  state), the flight (the time-scaled constraints enforced by a PD, exponential as Sec. 3.4
  asks; theta_f held at 1 past T_f, or with ``flight_overrun`` continued as the expert does)
  until the swing foot meets the floor, the rigid impact and relabeling (eqs. 5, 6), the landing
  update (eq. 16: a_{s,0} = q_b^+, a_{s,1} = a_{s,1}^*, or with ``landing_velocity_update``
  from the post-impact rates), the stance with the constraints enforced (the design model's PD,
  or the finite-time law of Sec. 3.3) to theta_s^-, and zeta there: ``zeta_{k+1} = rho(zeta_k)``.
  The stance controller brings the state back to the stance zero dynamics before theta_s^-, which
  is what makes the map one-dimensional (Sec. 3.8).
* ``slope`` and ``zeta_star``: the least-squares line through the pairs and its intersection
  with the identity.

:func:`zeta_terms` splits sigma* into its centre of mass and its about-the-centre-of-mass parts
and compares it with the momentum a zeta* of 303 ([Morris06] Fig. 2(b)) asks for
(``reports/rabbit/morris06.md``).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from legged_envs.baselines.rabbit.bezier import bezier_coefficients, bezier_eval
from legged_envs.baselines.rabbit.dynamics import C_THETA, SWAP_Q
from legged_envs.baselines.rabbit.gaits import Gait, load_gaits, model_key
from legged_envs.baselines.rabbit.hzd import output_feedback
from legged_envs.train.studies import harness
from legged_envs.train.studies.rabbit.gait_problem import MF, MS, DesignSettings, GaitProblem

#: [Morris06] Fig. 2(b): the fixed point and the slope of its example gait (0.58 m/s)
PAPER_ZETA_STAR = 303.0
PAPER_SLOPE = 0.67


@dataclass(frozen=True)
class Updates:
    """Which of the expert's transition updates the map uses (all off: [Morris06] as written)."""

    takeoff_state_update: bool = False
    landing_velocity_update: bool = False
    flight_overrun: bool = False
    stance_control: str = "pd"  # the design model's PD (400, 40) or "finite_time" (eps 0.05)


PAPER = Updates()
EXPERT = Updates(takeoff_state_update=True, landing_velocity_update=True, flight_overrun=True)


class DesignStep(GaitProblem):
    """One step of the design model from a takeoff state, with the updates of :class:`Updates`."""

    def __init__(self, gait: Gait, updates: Updates = PAPER, n_stance: int | None = None):
        st = DesignSettings(**gait.info["settings"])
        super().__init__(gait.speed, replace(st, n_stance=n_stance or st.n_stance))
        self.gait = gait
        self.up = updates
        orbit = self.simulate(np.array(gait.info["design_vector"]))
        # the takeoff state: the last point of the stance record (simulate's q_minus is pre-landing)
        self.q_minus, self.qd_minus = orbit["stance"]["q"][-1], orbit["stance"]["qd"][-1]
        self.orbit = orbit

    def sigma(self, q: np.ndarray, qd: np.ndarray) -> float:
        """Angular momentum of the robot about the stance foot (foot 1), kg m^2/s."""
        self.dyn.forward(q, qd)
        return self.dyn.angular_momentum_about(self.dyn.foot_pos(0), qd)

    def _stance_rhs(self, q, qd, a_s, th_p, th_m, foot_ref):
        if self.up.stance_control == "pd":
            return super()._stance_rhs(q, qd, a_s, th_p, th_m, foot_ref)
        th, th_dot, delta = C_THETA @ q, C_THETA @ qd, th_m - th_p
        b, db, ddb = bezier_eval(a_s, (th - th_p) / delta)
        hd, dhd, ddhd = b, db / delta, ddb / delta**2
        v = output_feedback(q[3:7] - hd, qd[3:7] - dhd * th_dot, 0.05, "finite_time")
        qdd, u, lam = self.dyn.stance_solve(q, qd, v, hd, dhd, ddhd, stab=(400.0, 40.0), foot_ref=foot_ref)
        return qdd, u, lam, th_dot

    def _flight_accel(self, q, qd, a_f, a_f_c, t_f, t):
        s = t / t_f
        if s <= 1.0:
            b, db, ddb = bezier_eval(a_f_c, s)
            hd, dhd, ddhd = b, db / t_f, ddb / t_f**2
        elif not self.up.flight_overrun:  # theta_f stops at 1: h_{d,f}(1) held
            hd, dhd, ddhd = a_f[:, -1], np.zeros(4), np.zeros(4)
        else:  # as RabbitHZDController._flight_torque: along h'(1) for at most 0.25 T_f
            _, db1, _ = bezier_eval(a_f_c, 1.0)
            hd = a_f[:, -1] + db1 * (min(s, 1.25) - 1.0)
            dhd, ddhd = (db1 / t_f if s < 1.25 else np.zeros(4)), np.zeros(4)
        v = -self.gain_p * (q[3:7] - hd) - self.gain_d * (qd[3:7] - dhd)
        qd0 = qd.copy()
        qd0[0:2] = 0.0
        return self.dyn.flight_solve(q, qd0, ddhd + v)[0]

    def _flight(self, q, qd, a_f, t_f, n: int = 60):
        """RK4 in time until the swing foot (foot 2) reaches the floor (found by bisection)."""
        a_f_c = bezier_coefficients(a_f)

        def rk4(q, qd, t, h):
            def f(q, qd, t):
                return qd, self._flight_accel(q, qd, a_f, a_f_c, t_f, t)

            k1 = f(q, qd, t)
            k2 = f(q + 0.5 * h * k1[0], qd + 0.5 * h * k1[1], t + 0.5 * h)
            k3 = f(q + 0.5 * h * k2[0], qd + 0.5 * h * k2[1], t + 0.5 * h)
            k4 = f(q + h * k3[0], qd + h * k3[1], t + h)
            return q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]), qd + h / 6 * (
                k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]
            )

        def height(q):
            self.dyn.set_position(q)
            return self.dyn.foot_pos(1)[1] - self.r

        h, t = t_f / n, 0.0
        while t < 2.0 * t_f:
            q1, qd1 = rk4(q, qd, t, h)
            if t + h > 0.5 * t_f and height(q1) <= 0.0:
                lo, hi = 0.0, h  # bisection on the step length
                for _ in range(30):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if height(rk4(q, qd, t, mid)[0]) <= 0.0 else (mid, hi)
                q1, qd1 = rk4(q, qd, t, hi)
                return q1, qd1, t + hi
            q, qd, t = q1, qd1, t + h
        raise FloatingPointError("no landing within 2 T_f")

    def step(self, q: np.ndarray, qd: np.ndarray) -> dict[str, Any]:
        """From the takeoff state (q, qd) (foot 1 on the floor at x = 0) to the next takeoff."""
        g, grav = self.gait, self.dyn.gravity
        self.dyn.forward(q, qd)
        y_cm, dy_cm = self.dyn.com()[1] - self.r, float((self.dyn.com_jac() @ qd)[1])
        t_f = (dy_cm + np.sqrt(max(dy_cm**2 - 2 * grav * (g.y_cm_minus - y_cm), 0.0))) / grav  # eq. (17)
        a_f = g.alpha_f.copy()
        if self.up.takeoff_state_update:
            a_f[:, 0] = q[3:7]
            a_f[:, 1] = q[3:7] + qd[3:7] * t_f / MF
        q, qd, t_land = self._flight(q, qd, a_f, t_f)
        qd_plus, _ = self.dyn.impact(q, qd, 1)
        xs = np.concatenate([q[SWAP_Q][2:7], qd_plus[SWAP_Q][2:7]])
        q, qd = self.stance_foot.state(xs)
        th_p, th_m = float(C_THETA @ q), g.theta_minus
        a_s = g.alpha_s.copy()
        a_s[:, 0] = q[3:7]  # eq. (16)
        a_s1 = qd[3:7] / float(C_THETA @ qd) if self.up.landing_velocity_update else g.a_s1
        a_s[:, 1] = a_s[:, 0] + a_s1 * (th_m - th_p) / MS
        q, qd, rec, t_s, _ = self.integrate_stance(q, qd, bezier_coefficients(a_s), th_p, th_m, np.array([0.0, self.r]))
        y_end = q[3:7] - bezier_eval(bezier_coefficients(a_s), 1.0)[0]
        return {
            "q": q,
            "qd": qd,
            "zeta": 0.5 * self.sigma(q, qd) ** 2,
            "T_f": t_f,
            "t_land": t_land,
            "T_s": t_s,
            "y_end": float(np.abs(y_end).max()),
        }


def restricted_map(step: DesignStep, scales=(0.95, 0.975, 1.0, 1.025, 1.05)) -> dict[str, Any]:
    """zeta_{k+1} = rho(zeta_k) from the orbit's takeoff state with its rates scaled by each of
    ``scales``; the fitted slope and fixed point (see the module docstring)."""
    z, zn, y_end = [], [], []
    for c in scales:
        q, qd = step.q_minus.copy(), step.qd_minus * c
        z.append(0.5 * step.sigma(q, qd) ** 2)
        r = step.step(q, qd)
        zn.append(r["zeta"])
        y_end.append(r["y_end"])
    slope, intercept = np.polyfit(z, zn, 1)
    return {
        "zeta": np.array(z),
        "zeta_next": np.array(zn),
        "slope": float(slope),
        "zeta_star": float(intercept / (1.0 - slope)),
        "zeta_orbit": 0.5 * step.sigma(step.q_minus, step.qd_minus) ** 2,
        "max_y_at_takeoff": float(max(y_end)),
    }


def zeta_terms(step: DesignStep) -> dict[str, float]:
    """sigma* at the orbit's takeoff split into M (z x' - x z') of the centre of mass about the
    stance foot and the angular momentum about the centre of mass, and the centre of mass state."""
    q, qd = step.q_minus, step.qd_minus
    sigma = step.sigma(q, qd)  # runs forward()
    r = step.dyn.com() - step.dyn.foot_pos(0)
    v = step.dyn.com_jac() @ qd
    com_term = step.dyn.mass * (r[1] * v[0] - r[0] * v[1])
    rotors = float(step.dyn.model.dof_armature[3:] @ qd[3:])  # the rotors' reflected inertia x joint rates
    return {
        "sigma": sigma,
        "zeta": 0.5 * sigma**2,
        "com_term": float(com_term),
        "about_com": float(sigma - com_term),
        "rotor_term": rotors,
        "mass": float(step.dyn.mass),
        "x": float(r[0]),
        "z": float(r[1]),
        "xdot": float(v[0]),
        "zdot": float(v[1]),
    }


#: the map's variants: (label, updates, stance grid points or None for the gait's own)
VARIANTS = [
    ("[Morris06] as written, design PD in stance", PAPER, None),
    (
        "[Morris06] as written, finite-time stance (eps 0.05), 60 stance steps",
        replace(PAPER, stance_control="finite_time"),
        60,
    ),
    ("[Morris06] as written, design PD, 60 stance steps", PAPER, 60),
    ("the expert's updates (takeoff state, landing velocity, flight overrun)", EXPERT, None),
]


def measure(args: argparse.Namespace, run: harness.Run) -> dict[str, Any]:
    """The restricted map of each variant and :func:`zeta_terms` at the shipped gait nearest each speed."""
    maps, terms = [], []
    for mass in args.torso_masses:
        key = model_key({"torso_mass": mass, "rotor_inertia": True, "joint_friction": False})
        for v in args.speeds:
            gait = min(load_gaits(None, key), key=lambda g: abs(g.speed - v))
            for label, up, n in VARIANTS:
                rm = restricted_map(DesignStep(gait, up, n))
                maps.append({"torso_mass": mass, "speed": gait.speed, "updates": label, **rm})
            terms.append({"torso_mass": mass, "speed": gait.speed, **zeta_terms(DesignStep(gait))})
    return {"maps": maps, "zeta_terms": terms}


def render(results: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    lines = [
        *run.header("RABBIT: the restricted Poincaré map of the design model"),
        "",
        "| torso (kg) | speed (m/s) | updates | zeta* (the orbit's, (kg m^2/s)^2) | slope d rho / d zeta "
        "| the fitted line crosses the identity at "
        "| largest abs y at the next takeoff (rad) |",
        "|---|---|---|---|---|---|---|",
    ]
    for rm in results["maps"]:
        lines.append(
            f"| {rm['torso_mass']:g} | {rm['speed']:.2f} | {rm['updates']} | {rm['zeta_orbit']:.1f} "
            f"| **{rm['slope']:.3f}** | {rm['zeta_star']:.1f} | {rm['max_y_at_takeoff']:.1e} |"
        )
    lines += [
        "",
        f"[Morris06] Fig. 2(b): zeta* = {PAPER_ZETA_STAR:g}, slope {PAPER_SLOPE} (its example gait, 0.58 m/s).",
        "",
        "| torso (kg) | speed (m/s) | sigma* (kg m^2/s) | M (z x' - x z') | about the CoM | M (kg) | x, z of the CoM "
        "(m) | x', z' (m/s) | sigma for zeta* = 303 | x' it asks at this z, x, z' "
        "| zeta with sigma +- sum of I_r N^2 q_j' (rotors) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    sigma_paper = float(np.sqrt(2 * PAPER_ZETA_STAR))
    for t in results["zeta_terms"]:
        xdot_needed = (sigma_paper - t["about_com"] + t["mass"] * t["x"] * t["zdot"]) / (t["mass"] * t["z"])
        lines.append(
            f"| {t['torso_mass']:g} | {t['speed']:.2f} | {t['sigma']:.2f} | {t['com_term']:.2f} "
            f"| {t['about_com']:.2f} | {t['mass']:.1f} | {t['x']:.3f}, {t['z']:.3f} | {t['xdot']:.3f}, {t['zdot']:.3f} "
            f"| {sigma_paper:.2f} | {xdot_needed:.2f} "
            f"| {0.5 * (t['sigma'] + t['rotor_term']) ** 2:.1f}, {0.5 * (t['sigma'] - t['rotor_term']) ** 2:.1f} |"
        )
    return "\n".join(lines) + "\n"


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.58])
    parser.add_argument("--torso-masses", type=float, nargs="+", default=[12.0, 17.0])


STUDY = harness.Study(
    module="legged_envs.train.studies.rabbit.design_poincare",
    description=(
        "The restricted Poincaré map of the design model at the shipped gaits (default 0.58 m/s, both torso "
        "masses), [Morris06] as written and with the expert's transition updates."
    ),
    output="rabbit/design_poincare.md",
    arguments=arguments,
    run=measure,
    render=render,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
