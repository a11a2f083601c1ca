"""Design a periodic HZD walking gait for RABBIT by constrained optimization.

Walking as in Westervelt, Grizzle, Koditschek 2003 ("Hybrid zero dynamics of planar biped
walkers", IEEE TAC 48(1), [Morris06] ref. [21]) and Westervelt, Buche, Grizzle 2004 (IJRR 23(6),
the RABBIT walking experiments, [Morris06] ref. [19]): a single-support phase with the virtual
constraints enforced, then the swing foot's instantaneous impact with the ground (double support
of zero duration), relabeling; no flight. [Morris06] Sec. 5.2 started the six running steps from
such a walking controller (about 0.8 m/s). Run as::

    python -m legged_envs.train.studies.rabbit.walking_design --speed 0.8 --out baselines/data/rabbit_walking_gaits.json

The machinery is that of the running design, :mod:`legged_envs.train.studies.rabbit.gait_problem` ([Morris06]
Sec. 4), minus the flight phase:

* **Design model**: the same contact-free copy of the MuJoCo model and the same stance
  integration (:meth:`~legged_envs.train.studies.rabbit.gait_problem.GaitProblem.integrate_stance`: the stance
  foot a holonomic constraint, the Bézier virtual constraints of eq. (10a) on q_b =
  (hip_st, knee_st, hip_sw, knee_sw) in theta_s enforced, RK4 on a fixed grid in theta_s from
  theta_s^+ to theta_s^-); at theta_s^- the swing foot meets the ground (EQ) and the rigid impact
  map of eq. (5) acts with the landing foot the only contact (the old stance foot leaves the
  ground without an impulse: INEQ on its post-impact velocity, the impact hypotheses of
  Westervelt et al. 2003);
  then relabeling (eq. 6).
* **Independent terms**: the post-impact state x_s^{+*} (10), the stance control points
  alpha_{s,2..Ms} (4 each, Ms = 5 as for running) and theta_s^-; dependent: theta_s^+, alpha_{s,0},
  alpha_{s,1} (eqs. 16, 23: from x_s^{+*}).
* **Cost** J: as for running, the integral of the squared torques divided by the step length.
* **EQ**: periodicity ``x_s^+ = x_s^{+*}`` after the impact and relabeling, the swing foot on the
  ground at theta_s^-, the average speed (and with ``--setting step_time=T`` the step period).
* **INEQ** (those of [Morris06] Sec. 4.4 that apply to walking, with the design margins of
  :class:`WalkingSettings`): |torque|, knee and femur ranges, |joint rates|, required friction in
  stance and in the impact impulse, positive normal force in stance; the swing foot above
  ``swing_clearance * 4 s (1 - s)`` at the interior grid points (s the stance's phase in
  [0, 1]; the running design's 7 cm everywhere cannot hold for a foot that leaves and meets
  the ground: a parabolic profile with 7 cm at mid-step is this module's reading, approximate);
  the swing foot's approach at impact within 45 deg of vertical (as the running landing,
  -zdot - |xdot| >= ``approach_speed``), a positive impulse, the old
  stance foot leaving the ground upwards after the impact; theta_s increasing.

The restricted Poincaré map of the walking orbit on the zero dynamics (the one-dimensional map of
[Morris06] Sec. 3.8, whose walking original is Westervelt et al. 2003): :func:`restricted_map`.
Section, theorem and equation numbers of the two Westervelt papers are not cited: neither paper
is among the seeds; [Morris06]'s are checked against it.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.baselines.rabbit.bezier import bezier_coefficients
from legged_envs.baselines.rabbit.dynamics import C_THETA, SWAP_Q
from legged_envs.baselines.rabbit.gaits import (
    Gait,
    load_gaits,
    model_key,
    store_gait,
    walking_gaits_path,
)
from legged_envs.train.studies.rabbit.gait_problem import MS, GaitProblem


@dataclass
class WalkingSettings:
    """Limits of [Morris06] Sec. 4.4 that apply to walking and the design margins used."""

    torque_max: float = 90.0  # limit 100 N m
    knee_min: float = 0.02  # limit 0 rad
    knee_max: float = 1.17  # limit 70 deg
    hip_min: float = -1.17  # limit -70 deg
    hip_max: float = 0.82  # limit 50 deg
    swing_clearance: float = 0.07  # m at mid-step (profile 4 s (1 - s), see the module docstring)
    friction: float = 0.6  # limit 0.7
    joint_speed: float = 4.5  # limit 5 rad/s
    min_normal_force: float = 30.0  # N, the stance foot stays loaded
    approach_speed: float = 0.05  # m/s: -zdot - approach_tan |xdot| of the swing foot at impact
    approach_tan: float = 1.0  # tangent of the approach limit from vertical (1: 45 deg; 0: only downwards)
    liftoff_speed: float = 0.05  # m/s, the old stance foot moves up after the impact
    n_stance: int = 20
    torso_mass: float = 12.0
    rotor_inertia: bool = True
    joint_friction: bool = False
    step_time: float = 0.0  # s, EQ on the step period; 0 leaves it to the optimizer

    def relaxed_limits(self) -> list[str]:
        """The Sec. 4.4 limits these settings go beyond."""
        beyond = {
            "torque_max": self.torque_max > 100.0,
            "knee_min": self.knee_min < 0.0,
            "knee_max": self.knee_max > np.radians(70),
            "hip_min": self.hip_min < -np.radians(70),
            "hip_max": self.hip_max > np.radians(50),
            "swing_clearance": self.swing_clearance < 0.07,
            "friction": self.friction > 0.7,
            "joint_speed": self.joint_speed > 5.0,
            "approach_tan": self.approach_tan < 1.0,
        }
        return [name for name, out in beyond.items() if out]


class WalkingProblem(GaitProblem):
    """J, EQ, INEQ of one walking step for a vector of independent terms (module docstring)."""

    def __init__(self, speed: float, settings: WalkingSettings, model_path: str | None = None):
        super().__init__(speed, settings, model_path)  # type: ignore[arg-type]
        self.n_var = 10 + 4 * (MS - 1) + 1

    def unpack(self, x: np.ndarray) -> dict[str, Any]:
        return {"xs": x[:10], "a_s_free": x[10 : 10 + 4 * (MS - 1)].reshape(4, MS - 1), "theta_minus": x[-1]}

    @staticmethod
    def pack(xs, a_s_free, th_minus) -> np.ndarray:  # type: ignore[override]
        return np.concatenate([xs, np.ravel(a_s_free), [th_minus]])

    def simulate(self, x: np.ndarray) -> dict[str, Any]:
        """One step of the design model from x_s^{+*}: stance to theta_s^-, impact (eq. 5), relabeling (eq. 6)."""
        p = self.unpack(x)
        q, qd = self.stance_foot.state(p["xs"])  # foot 1 on the floor at x = 0
        th_p = float(C_THETA @ q)
        th_m = float(p["theta_minus"])
        th_dot_p = float(C_THETA @ qd)
        delta = th_m - th_p
        a_s = np.zeros((4, MS + 1))
        a_s[:, 0] = q[3:7]
        a_s[:, 1] = q[3:7] + (qd[3:7] / th_dot_p) * delta / MS
        a_s[:, 2:] = p["a_s_free"]
        q0, qd0 = q, qd
        q, qd, rec, t_s, energy = self.integrate_stance(
            q, qd, bezier_coefficients(a_s), th_p, th_m, np.array([0, self.r])
        )
        self.dyn.forward(q, qd)
        foot2 = self.dyn.foot_pos(1)
        v_foot2 = self.dyn.foot_jac(1) @ qd
        qd_plus, impulse = self.dyn.impact(q, qd, 1)
        self.dyn.forward(q, qd_plus)
        v_foot1_plus = self.dyn.foot_jac(0) @ qd_plus
        xs_new = np.concatenate([q[SWAP_Q][2:7], qd_plus[SWAP_Q][2:7]])
        return {
            "p": p,
            "a_s": a_s,
            "theta_plus": th_p,
            "theta_minus": th_m,
            "T_s": t_s,
            "energy": energy,
            "step": float(foot2[0]),
            "foot2_landing": foot2,
            "v_foot2": v_foot2,
            "v_foot1_plus": v_foot1_plus,
            "impulse": impulse,
            "stance": {k: np.array(v) for k, v in rec.items()},
            "xs_new": xs_new,
            "q_plus": q0,
            "qd_plus0": qd0,
            "q_minus": q,
            "qd_minus": qd,
            "qd_plus": qd_plus,
        }

    def _terms(self, r: dict[str, Any]) -> tuple[float, np.ndarray, np.ndarray]:
        st = self.st
        stance, step, t_s = r["stance"], r["step"], r["T_s"]
        cost = 1e-4 * r["energy"] / max(step, 0.05)
        eq = np.concatenate(
            [
                (r["xs_new"] - r["p"]["xs"]) * np.array([1, 1, 1, 1, 1, 0.1, 0.1, 0.1, 0.1, 0.1]) * 10,
                [10 * (r["foot2_landing"][1] - self.r)],
                [step / t_s - self.speed],
                [10 * (t_s - st.step_time)] if st.step_time > 0 else [],
            ]
        )
        qb, rates, u, lam = stance["q"][:, 3:7], stance["qd"][:, 3:7], stance["u"].ravel(), stance["lam"]
        s = np.linspace(0.0, 1.0, len(stance["swing_h"]))[1:-1]
        ineq = [
            (st.torque_max - u) / 50,
            (st.torque_max + u) / 50,
            (st.joint_speed - rates.ravel()) / 2,
            (st.joint_speed + rates.ravel()) / 2,
            qb[:, [1, 3]].ravel() - st.knee_min,
            st.knee_max - qb[:, [1, 3]].ravel(),
            qb[:, [0, 2]].ravel() - st.hip_min,
            st.hip_max - qb[:, [0, 2]].ravel(),
            10 * (stance["swing_h"][1:-1] - st.swing_clearance * 4 * s * (1 - s)),
            (lam[:, 1] - st.min_normal_force) / 300,
            (st.friction * lam[:, 1] - lam[:, 0]) / 300,
            (st.friction * lam[:, 1] + lam[:, 0]) / 300,
            stance["th_dot"] - 0.3,
            [r["theta_minus"] - r["theta_plus"] - 0.15],
            [-r["v_foot2"][1] - st.approach_tan * abs(r["v_foot2"][0]) - st.approach_speed],
            [r["v_foot1_plus"][1] - st.liftoff_speed],
            [r["impulse"][1] / 10],
            [(st.friction * r["impulse"][1] - abs(r["impulse"][0])) / 10],
        ]
        return cost, eq, np.concatenate(ineq)

    def bounds(self) -> list[tuple[float, float]]:
        st = self.st
        hip, knee = (st.hip_min, st.hip_max), (st.knee_min, st.knee_max)
        qb = [hip, knee, hip, knee]
        b = [(-0.4, 0.5), *qb, (-4.0, 4.0)] + [(-st.joint_speed, st.joint_speed)] * 4
        b += [bb for bb in qb for _ in range(MS - 1)]
        return b + [(0.05, 0.6)]

    def to_gait(self, x: np.ndarray, extra: dict[str, Any] | None = None) -> Gait:
        """The walking gait as a :class:`~legged_envs.baselines.rabbit.gaits.Gait` without flight (``alpha_f``
        empty, ``y_cm_minus`` unused = 0)."""
        r = self.simulate(x)
        return Gait(
            speed=float(r["step"] / r["T_s"]),
            alpha_s=r["a_s"],
            theta_plus=r["theta_plus"],
            theta_minus=r["theta_minus"],
            alpha_f=np.zeros((4, 0)),
            y_cm_minus=0.0,
            x_s_plus=r["p"]["xs"].copy(),
            info={"walking": True, "design_metrics": self.metrics(r), "design_vector": x.tolist(), **(extra or {})},
        )

    def metrics(self, r: dict[str, Any]) -> dict[str, Any]:
        stance = r["stance"]
        qb, lam = stance["q"][:, 3:7], stance["lam"]
        imp = r["impulse"]
        return {
            "speed": float(r["step"] / r["T_s"]),
            "step_length": float(r["step"]),
            "step_time": float(r["T_s"]),
            "peak_torque": float(np.abs(stance["u"]).max()),
            "peak_joint_speed": float(np.abs(stance["qd"][:, 3:7]).max()),
            "knee_range": [float(qb[:, [1, 3]].min()), float(qb[:, [1, 3]].max())],
            "hip_range": [float(qb[:, [0, 2]].min()), float(qb[:, [0, 2]].max())],
            "pitch_range": [float(stance["q"][:, 2].min()), float(stance["q"][:, 2].max())],
            "max_swing_height": float(stance["swing_h"].max()),
            "min_normal_force": float(lam[:, 1].min()),
            "max_friction_ratio": float(np.max(np.abs(lam[:, 0]) / lam[:, 1])),
            "impact_friction_ratio": float(abs(imp[0]) / imp[1]),
            "approach_angle_deg": float(np.degrees(np.arctan2(abs(r["v_foot2"][0]), -r["v_foot2"][1]))),
            "impact_impulse": [float(imp[0]), float(imp[1])],
            "swing_foot_velocity_at_impact": [float(v) for v in r["v_foot2"]],
            "old_stance_foot_velocity_after_impact": [float(v) for v in r["v_foot1_plus"]],
            "energy_per_distance": float(r["energy"] / r["step"]),
            "periodicity_error": float(np.abs(r["xs_new"] - r["p"]["xs"]).max()),
        }


def initial_guess(speed: float, step: float = 0.42, knee: float = 0.3, pitch: float = 0.05) -> np.ndarray:
    """A hand-made symmetric walking step (used only to start the first optimization): the legs
    at +-theta^- with the knees bent ``knee``, the swing knee folded at mid-step."""
    th = float(np.arcsin(0.5 * step / (0.8 * np.cos(0.5 * knee))))
    hip_front, hip_back = -th - 0.5 * knee - pitch, th - 0.5 * knee - pitch
    t_step = step / speed
    rate = (hip_back - hip_front) / t_step
    xs = np.array([pitch, hip_front, knee, hip_back, knee, 0.0, rate, 0.0, -rate, 2.0])
    a_s_free = np.array(
        [
            np.linspace(hip_front, hip_back, 6)[2:],
            [knee + 0.05, knee + 0.05, knee, knee],
            np.linspace(hip_back, hip_front, 6)[2:],
            [0.9, 0.8, 0.5, knee],
        ]
    )
    return WalkingProblem.pack(xs, a_s_free, th)


def design(speed: float, settings: WalkingSettings, maxiter: int, x0: np.ndarray | None = None, verbose: bool = True):
    """Solve one walking gait (feasibility restoration, then SLSQP, as ``gait_design.design_family``).

    Without a start ``x0``: from :func:`initial_guess`, first with the approach limit relaxed to
    "downwards" (``approach_tan=0``), then from that solution with the settings given (from the
    hand-made guess directly, SLSQP ends in a crouched gait of 2.5 times the cost)."""
    t0 = time.perf_counter()
    if x0 is None:  # continuation: first without the 45 deg approach limit, then with it
        x0 = np.array(
            design(speed, replace(settings, approach_tan=0.0), maxiter, initial_guess(speed), verbose).info[
                "design_vector"
            ]
        )
    prob = WalkingProblem(speed, settings)
    x0 = prob.feasibility(x0, max_nfev=80, verbose=verbose)
    x, res = prob.solve(x0, maxiter=maxiter, verbose=verbose)
    x, res, f, ok = prob.restore_and_polish(x, res, maxiter, verbose)
    elapsed = time.perf_counter() - t0
    if verbose:
        print(f"speed {speed}: feasible={ok} J={f:.4f} ({res.nit} iterations, {elapsed:.0f} s): {res.message}")
    extra = {
        "target_speed": speed,
        "optimizer_success": bool(res.success),
        "feasible": ok,
        "optimizer_message": str(res.message),
        "iterations": int(res.nit),
        "seconds": round(elapsed, 1),
    }
    return prob.to_gait(x, extra)


def sigma_about_stance_foot(prob: WalkingProblem, q: np.ndarray, qd: np.ndarray) -> float:
    """Angular momentum of the whole robot about the stance foot (foot 1), kg m^2/s."""
    prob.dyn.forward(q, qd)
    return prob.dyn.angular_momentum_about(prob.dyn.foot_pos(0), qd)


def restricted_map(gait: Gait, scales=(0.97, 1.0, 1.03), settings: WalkingSettings | None = None) -> dict[str, Any]:
    """The restricted Poincaré map on the walking zero dynamics, in the design model.

    zeta = sigma^2 / 2 just before the impact (sigma: angular momentum about the stance foot), as
    rho(zeta^-) of Westervelt et al. 2003 (the map of the hybrid zero dynamics, affine in zeta:
    rho(zeta) = delta_zero^2 zeta - V_zero(theta^-)) and [Morris06] Sec. 3.8, Fig. 2(b). A start
    on the zero dynamics is the gait's post-impact state with its rates scaled by c (q_b' =
    a_{s,1} theta' scales with theta', so the outputs and their rates stay zero); two steps of the
    design model give zeta_k^- and zeta_{k+1}^-. The slope is the fit through the pairs of
    ``scales``; ``delta_zero_sq`` = (sigma^+ / sigma^-)^2 at the orbit, the slope the theory gives."""
    st = settings or WalkingSettings(**gait.info["settings"])
    prob = WalkingProblem(gait.speed, st)
    x = np.array(gait.info["design_vector"])
    pairs = []
    for c in scales:
        xk = x.copy()
        xk[5:10] *= c
        r1 = prob.simulate(xk)
        z1 = 0.5 * sigma_about_stance_foot(prob, r1["q_minus"], r1["qd_minus"]) ** 2
        x2 = x.copy()
        x2[:10] = r1["xs_new"]
        r2 = prob.simulate(x2)
        z2 = 0.5 * sigma_about_stance_foot(prob, r2["q_minus"], r2["qd_minus"]) ** 2
        pairs.append((z1, z2))
    z, zn = np.array(pairs).T
    r = prob.simulate(x)
    s_minus = sigma_about_stance_foot(prob, r["q_minus"], r["qd_minus"])
    q_plus, qd_plus = prob.stance_foot.state(r["xs_new"])
    s_plus = sigma_about_stance_foot(prob, q_plus, qd_plus)
    slope, intercept = np.polyfit(z, zn, 1)
    return {
        "zeta": z,
        "zeta_next": zn,
        "slope": float(slope),
        "zeta_star": float(-intercept / (slope - 1.0)),
        "zeta_orbit": float(0.5 * s_minus**2),
        "delta_zero_sq": float((s_plus / s_minus) ** 2),
    }


def zero_dynamics_steps(gait: Gait, scales=(0.82, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4)) -> dict[str, Any]:
    """One step of the design model on the walking zero dynamics from the gait's post-impact state
    with its rates scaled by each of ``scales`` (as :func:`restricted_map`): the step's speed, time,
    least theta_s', least normal force, largest friction ratio and torque; and the smallest scale
    (by bisection, to 1e-4) whose stance still reaches theta_s^- (below it theta_s' falls to zero:
    the robot falls back): the lower edge of the orbit's basin on the zero dynamics (below zeta*,
    rho(zeta) > zeta since the slope is below 1, so every later step is faster), i.e. how much a
    push from rest must give to enter it."""
    prob = WalkingProblem(gait.speed, WalkingSettings(**gait.info["settings"]))
    x = np.array(gait.info["design_vector"])

    def step(c: float) -> dict[str, Any] | None:
        xk = x.copy()
        xk[5:10] *= c
        try:
            r = prob.simulate(xk)
        except FloatingPointError:
            return None
        return r if r["stance"]["th_dot"].min() > 0.06 else None  # 0.05: the integrator's floor

    rows = []
    for c in scales:
        r = step(c)
        if r is not None:
            lam = r["stance"]["lam"]
            rows.append(
                {
                    "scale": c,
                    "speed": r["step"] / r["T_s"],
                    "step_time": r["T_s"],
                    "min_theta_dot": float(r["stance"]["th_dot"].min()),
                    "min_normal_force": float(lam[:, 1].min()),
                    "max_friction_ratio": float(np.max(np.abs(lam[:, 0]) / np.maximum(lam[:, 1], 1e-9))),
                    "peak_torque": float(np.abs(r["stance"]["u"]).max()),
                }
            )
    lo, hi = 0.5, 1.0
    while hi - lo > 1e-4:
        lo, hi = (lo, 0.5 * (lo + hi)) if step(0.5 * (lo + hi)) is not None else (0.5 * (lo + hi), hi)
    q, qd = prob.stance_foot.state(x[:10])
    th_dot = float(C_THETA @ qd)
    return {"rows": rows, "lower_edge_scale": hi, "lower_edge_theta_dot": hi * th_dot, "theta_dot_plus": th_dot}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speed", type=float, default=0.8)
    ap.add_argument("--maxiter", type=int, default=80)
    ap.add_argument("--torso-mass", type=float, default=12.0)
    ap.add_argument("--setting", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--start-from", type=Path, default=None, help="start from the stored walking gait nearest --speed")
    ap.add_argument("--out", type=Path, default=None, help="JSON file to write or update")
    args = ap.parse_args(argv)
    numeric = {k: v for k, v in asdict(WalkingSettings()).items() if not isinstance(v, bool)}
    overrides = _parse(args.setting, numeric, ap)
    settings = WalkingSettings(torso_mass=args.torso_mass, **overrides)
    key = model_key(asdict(settings))
    x0 = None
    if args.start_from is not None:
        fam = load_gaits(args.start_from, key)
        x0 = np.array(min(fam, key=lambda g: abs(g.speed - args.speed)).info["design_vector"])
    gait = design(args.speed, settings, args.maxiter, x0)
    if not gait.info["feasible"]:
        print("no feasible gait found; nothing written")
        return 1
    gait.info["command"] = "python -m legged_envs.train.studies.rabbit.walking_design " + " ".join(
        sys.argv[1:] if argv is None else argv
    )
    gait.info["settings"] = asdict(settings)
    gait.info["relaxed_limits"] = settings.relaxed_limits()
    gait.info["restricted_map"] = {k: v for k, v in restricted_map(gait, settings=settings).items() if np.ndim(v) == 0}
    out = args.out or walking_gaits_path()
    store_gait(out, key, gait)
    print(f"wrote {out}: {gait.info['design_metrics']}")
    return 0


def _parse(items: list[str], numeric: dict[str, Any], ap: argparse.ArgumentParser) -> dict[str, Any]:
    """``NAME=VALUE`` overrides of the numeric WalkingSettings fields."""
    out: dict[str, Any] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in numeric or name == "torso_mass":
            ap.error(f"--setting {item!r}: expected NAME=VALUE with NAME one of {', '.join(sorted(numeric))}")
        out[name] = type(numeric[name])(value)
    return out


if __name__ == "__main__":
    raise SystemExit(main())
