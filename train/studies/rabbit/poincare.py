"""Poincaré return map of RABBIT's simulated closed loop ([Morris06], Sec. 3.8, Fig. 2(b)).

Everything here is computed numerically on the *MuJoCo* closed loop (``RabbitRunEnv`` driven by
``RabbitHZDController``), not on the design model:

* Poincaré section = takeoff, ``theta_s = theta_s^-`` (Sec. 3.6). A point on the section is the
  stance-coordinate state ``x = (pitch, q_b, pitch_rate, q_b_rates)`` (10 numbers, stance leg
  first) at the instant theta_s crosses theta_s^-, linearly interpolated between the two
  control steps around the crossing.
* :meth:`ClosedLoop.return_map` restarts the simulation at a section point (stance foot on the floor,
  base velocity from the fixed foot) with the controller just before its takeoff decision, runs
  one step (flight, landing, stance) and returns the next section point.
* :func:`fixed_point` iterates the map from the running gait; :func:`jacobian` takes central
  differences in the 9 coordinates of the section (the pitch is solved from
  ``theta_s = theta_s^-``) at the fixed point refined by Newton steps (:func:`analyze`); its
  eigenvalues decide local exponential stability. This is the one 9-D figure of the project
  (``python -m legged_envs.train.studies.rabbit.poincare`` and the suite's reports both call :func:`analyze`), for
  the paper's controller (``paper=True``, whose return map depends on the section point only).
* :func:`natural_restricted_map` evaluates ``zeta = sigma^2 / 2`` just before liftoff (sigma =
  angular momentum of the whole robot about the stance foot, kg m^2/s, as in Fig. 2; zeta in
  (kg m^2/s)^2, the kinetic-energy-like coordinate of the zero dynamics) at successive takeoffs of
  uninterrupted runs launched faster and slower than the gait, giving pairs
  ``zeta_{k+1} = rho(zeta_k)`` and the slope at the fixed point (used for the reported slope);
  :func:`restricted_map` does the same by restarting at section points with the fixed
  point's velocities scaled (kept for comparison: restarts disturb the soft contact and the
  controller's memory, so it is less reliable).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.baselines.rabbit.dynamics import C_THETA
from legged_envs.baselines.rabbit.gaits import Gait, load_gaits, model_key
from legged_envs.baselines.rabbit.hzd import RabbitHZDController
from legged_envs.fileio import atomic_write_json
from legged_envs.rabbit_run import FAMILY_COMMAND_RANGE, RabbitRunEnv
from legged_envs.stack import stack_line

#: central-difference steps of the 9-D Jacobian (pitch, q_b; their rates): 0.01 rad, 0.04 rad/s.
#: The map is sampled at the 2 ms control period (the landing is detected at a control step), so a
#: restart at a section point reproduces the uninterrupted run only to ~0.01 rad/s; these are the
#: smallest steps above that jitter (``--step-scales``, ``reports/rabbit/morris06.md``)
SECTION_STEP = np.array([1e-2] * 5 + [4e-2] * 5)
#: strides run from the launch state before the fixed point is refined (every figure of the analysis)
N_STRIDES = 8
#: Newton iterations refining the fixed point, each with a fresh Jacobian
N_NEWTON = 2


class ClosedLoop:
    """A RabbitRunEnv + RabbitHZDController pair sampled at takeoff.

    It goes through public entry points only: the env's ``reset`` (with ``options["state"]``
    for a restart) and ``step`` and what they return, the controller's ``act``,
    ``start_stance``, ``relabeled_state``, ``theta_minus``, its model copy ``dyn`` and
    stance-state helper ``stance_foot``."""

    def __init__(self, env: Any, controller: RabbitHZDController, command: float):
        self.env = env.unwrapped
        self.ctrl = controller
        self.command = float(command)
        self.dyn = controller.dyn
        self.foot_depth = 0.0  # stance-foot penetration at takeoff, measured on the orbit

    # ------------------------------------------------------------- helpers
    def _obs_state(self, obs: np.ndarray, leg: int) -> np.ndarray:
        """Stance-coordinate state (10) from an observation, stance leg ``leg`` first."""
        q, qd = self.ctrl.relabeled_state(obs, leg)
        return np.concatenate([q[2:7], qd[2:7]])

    def zeta(self, xs: np.ndarray) -> float:
        """zeta = sigma^2 / 2, sigma = angular momentum about the stance foot (Fig. 2)."""
        q = np.zeros(7)
        q[2:7] = xs[:5]
        qd = np.zeros(7)
        qd[2:7] = xs[5:]
        qd = self.ctrl.stance_foot.base_velocity(q, qd)
        self.dyn.forward(q, qd)
        sigma = self.dyn.angular_momentum_about(self.dyn.foot_pos(0), qd)
        return 0.5 * sigma * sigma

    def reset(self, seed: int | None = None, state: tuple[np.ndarray, np.ndarray] | None = None):
        """Reset the env at the command (from ``state`` = (qpos, qvel) if given); (obs, info)."""
        options: dict[str, Any] = {"command": self.command}
        if state is not None:
            options["state"] = state
        return self.env.reset(seed=seed, options=options)

    def run_until_takeoffs(
        self, obs: np.ndarray, info: dict[str, Any], n_takeoffs: int, max_steps: int = 3000, collect: bool = False
    ):
        """Step the closed loop from the observation ``obs`` (and ``info``) of the env's current
        state; section points at the next takeoffs."""
        env, ctrl = self.env, self.ctrl
        prev = None
        points = []
        for _ in range(max_steps):
            leg_before, phase_before = ctrl.stance_leg, ctrl.phase
            if phase_before == "stance":
                th_prev_state = self._obs_state(obs, leg_before)
            action = ctrl.act(obs)
            if phase_before == "stance" and ctrl.phase == "flight":
                xs_now = th_prev_state
                if prev is not None:
                    th0 = float(C_THETA[2:7] @ prev[:5])
                    th1 = float(C_THETA[2:7] @ xs_now[:5])
                    w = (ctrl.theta_minus - th0) / (th1 - th0) if th1 > th0 else 1.0
                    xs = prev + float(np.clip(w, 0.0, 1.0)) * (xs_now - prev)
                else:
                    xs = xs_now
                points.append(xs)
                if collect:  # penetration of the takeoff foot (the env reports its height)
                    self.foot_depth = -info[f"foot_{leg_before + 1}_height"]
                if len(points) >= n_takeoffs:
                    return points, False
            prev = self._obs_state(obs, ctrl.stance_leg) if ctrl.phase == "stance" else None
            obs, _, terminated, truncated, info = env.step(action)
            if terminated:
                return points, True
        return points, True

    def set_section_state(self, xs: np.ndarray, gait: Gait) -> tuple[np.ndarray, dict[str, Any]]:
        """Restart the robot at section point ``xs`` (stance on leg 1, the foot sunk as on the
        orbit) and the controller at takeoff; returns the env's (obs, info)."""
        q, qd = self.ctrl.stance_foot.state(xs, self.foot_depth)
        obs, info = self.reset(state=(q, qd))
        self.ctrl.start_stance(q, gait, take_off=True)
        return obs, info

    def return_map(self, xs: np.ndarray, gait: Gait) -> np.ndarray | None:
        obs, info = self.set_section_state(xs, gait)
        pts, failed = self.run_until_takeoffs(obs, info, 2)
        if failed or len(pts) < 2:
            return None
        return pts[1]


def fixed_point(loop: ClosedLoop, n_strides: int = 30, seed: int = 0) -> tuple[np.ndarray, list[np.ndarray]]:
    """Run from the launch state; the last takeoff state approximates the fixed point."""
    obs, info = loop.reset(seed)
    loop.ctrl.reset()
    pts, failed = loop.run_until_takeoffs(obs, info, n_strides, collect=True)
    if failed:
        raise RuntimeError(f"the closed loop fell after {len(pts)} takeoffs")
    return pts[-1], pts


def section_coordinates(xs: np.ndarray) -> np.ndarray:
    """9 coordinates of a section point: q_b and the 5 rates (pitch follows from theta_s)."""
    return np.concatenate([xs[1:5], xs[5:]])


def section_point(z: np.ndarray, theta_minus: float) -> np.ndarray:
    qb = z[:4]
    pitch = theta_minus - qb[0] - 0.5 * qb[1]
    return np.concatenate([[pitch], qb, z[4:]])


def jacobian(loop: ClosedLoop, xs: np.ndarray, gait: Gait, theta_minus: float, scale: float = 1.0) -> np.ndarray:
    """Central-difference Jacobian of the return map on the 9-D section at ``xs``
    (steps ``scale`` times :data:`SECTION_STEP`)."""
    z0 = section_coordinates(xs)
    steps = scale * np.concatenate([SECTION_STEP[1:5], SECTION_STEP[5:]])
    jac = np.zeros((9, 9))
    for k in range(9):
        images = []
        for sign in (1.0, -1.0):
            z = z0.copy()
            z[k] += sign * steps[k]
            image = loop.return_map(section_point(z, theta_minus), gait)
            if image is None:
                raise RuntimeError(f"perturbation {k} of the section fell")
            images.append(section_coordinates(image))
        jac[:, k] = (images[0] - images[1]) / (2.0 * steps[k])
    return jac


def natural_restricted_map(
    loop: ClosedLoop, scales=(0.88, 1.12), n_takeoffs: int = 7, seed: int = 0
) -> dict[str, np.ndarray]:
    """Pairs (zeta_k, zeta_{k+1}) at successive takeoffs of uninterrupted closed-loop runs
    launched with the launch-state velocities scaled (as Fig. 2(b) of [Morris06] is built: zeta
    at the end of successive stance phases); no restarts of the simulation in between."""
    z0, z1 = [], []
    for c in scales:
        loop.reset(seed)  # the launch state of this seed, then its velocities scaled
        obs, info = loop.reset(state=(loop.env.data.qpos.copy(), loop.env.data.qvel.copy() * c))
        loop.ctrl.reset()
        pts, _ = loop.run_until_takeoffs(obs, info, n_takeoffs)
        zs = [loop.zeta(p) for p in pts]
        z0 += zs[:-1]
        z1 += zs[1:]
    return {"zeta": np.array(z0), "zeta_next": np.array(z1)}


def restricted_map(
    loop: ClosedLoop, xs_star: np.ndarray, gait: Gait, scales: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """zeta_{k+1} = rho(zeta_k) from section points with the fixed point's velocities scaled
    (points on the stance constraint surface at takeoff)."""
    scales = np.linspace(0.9, 1.1, 5) if scales is None else np.asarray(scales)
    z0, z1 = [], []
    for c in scales:
        xs = xs_star.copy()
        xs[5:] *= c
        nxt = loop.return_map(xs, gait)
        if nxt is None:
            continue
        z0.append(loop.zeta(xs))
        z1.append(loop.zeta(nxt))
    return {"zeta": np.array(z0), "zeta_next": np.array(z1)}


def linearize(loop: ClosedLoop, x0: np.ndarray, gait: Gait, scales: tuple[float, ...] = ()) -> dict[str, Any]:
    """The fixed point near ``x0`` refined by :data:`N_NEWTON` Newton steps on the 9-D section,
    each with the central-difference Jacobian (:func:`jacobian`) at the current point, and the
    Jacobian and eigenvalues at the refined point (``RuntimeError`` if a restart falls);
    ``scales``: also the spectral radius there with the steps scaled by each (``radius_by_scale``)."""
    th_minus = gait.theta_minus
    xs = x0
    for _ in range(N_NEWTON):
        image = loop.return_map(xs, gait)
        if image is None:
            raise RuntimeError("the return map from the approximate fixed point fell")
        jac = jacobian(loop, xs, gait, th_minus)
        z = section_coordinates(xs)
        xs = section_point(z + np.linalg.solve(np.eye(9) - jac, section_coordinates(image) - z), th_minus)
    image = loop.return_map(xs, gait)
    if image is None:
        raise RuntimeError("the return map from the refined fixed point fell")
    jac = jacobian(loop, xs, gait, th_minus)
    eigenvalues = np.linalg.eigvals(jac)
    by_scale = {}
    for scale in scales:
        try:
            by_scale[float(scale)] = float(np.abs(np.linalg.eigvals(jacobian(loop, xs, gait, th_minus, scale))).max())
        except RuntimeError:
            by_scale[float(scale)] = float("nan")
    return {
        "radius_by_scale": by_scale,
        "xs_star": xs,
        "fixed_point_residual": float(np.abs(image - xs).max()),
        "jacobian": jac,
        "eigenvalues": eigenvalues,
        "spectral_radius": float(np.abs(eigenvalues).max()),
    }


def analyze(
    env: Any, controller: RabbitHZDController, command: float, with_jacobian: bool = True, scales: tuple = ()
) -> dict[str, Any]:
    """Fixed point, Jacobian eigenvalues and the restricted map of the MuJoCo closed loop.

    The fixed point is approached by running :data:`N_STRIDES` steps from the launch state; with
    ``with_jacobian`` it is refined and the map linearized there (:func:`linearize`; if a restart
    falls, ``jacobian_error`` says so, ``spectral_radius`` is NaN and ``eigenvalues`` empty). The
    9-D map is a function of the section point only for a controller without memory across
    strides: use it with ``paper=True`` (the speed regulator and the gait schedule remember the
    last stride's speed). The restricted-map slope ``rho_slope`` comes from uninterrupted runs."""
    loop = ClosedLoop(env, controller, command)
    x0, pts = fixed_point(loop, N_STRIDES)
    gait = controller.gait
    out: dict[str, Any] = {
        "convergence": [float(np.abs(p - pts[-1]).max()) for p in pts],
        "xs_star": x0,
        "fixed_point_residual": float(np.abs(pts[-1] - pts[-2]).max()),
    }
    if with_jacobian:
        try:
            out.update(linearize(loop, x0, gait, scales))
        except RuntimeError as exc:
            out.update(jacobian_error=str(exc), spectral_radius=float("nan"), eigenvalues=np.zeros(0))
        rm = restricted_map(loop, out["xs_star"], gait)
        out["restricted_map_restart"] = rm
        if len(rm["zeta"]) >= 3:
            out["rho_slope_restart"] = float(np.polyfit(rm["zeta"], rm["zeta_next"], 1)[0])
    out["zeta_star"] = z_star = loop.zeta(out["xs_star"])
    nat = natural_restricted_map(loop)
    out["restricted_map"] = nat
    near = np.abs(nat["zeta"] - z_star) < 0.25 * z_star
    if near.sum() >= 3:
        out["rho_slope"] = float(np.polyfit(nat["zeta"][near], nat["zeta_next"][near], 1)[0])
    return out


def plot_restricted_map(result: dict[str, Any], out_path: Path, title: str = "") -> None:
    """rho against the identity, as in Fig. 2(b) of [Morris06]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rm = result["restricted_map"]
    fig, ax = plt.subplots(figsize=(4.5, 4.0))
    order = np.argsort(rm["zeta"])  # the pairs of both runs, as one curve rho(zeta)
    z, zn = rm["zeta"][order], rm["zeta_next"][order]
    lo, hi = min(z.min(), zn.min()), max(z.max(), zn.max())
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="identity")
    ax.plot(z, zn, "o-", label=r"$\rho(\zeta)$")
    ax.plot([result["zeta_star"]], [result["zeta_star"]], "r*", ms=12, label=r"$\zeta^*$")
    ax.set_xlabel(r"$\zeta_k$  ((kg m$^2$/s)$^2$)")
    ax.set_ylabel(r"$\zeta_{k+1}$")
    slope = result.get("rho_slope")
    ax.set_title(title + (f"  slope {slope:.3f}" if slope is not None else ""))
    ax.legend()
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


def _analyze_job(args: tuple) -> dict[str, Any]:
    speed, torso_mass, paper, scales = args
    env = RabbitRunEnv(torso_mass=torso_mass, command_range=FAMILY_COMMAND_RANGE)
    ctrl = RabbitHZDController(env.design_constants, paper=paper)
    try:
        res = analyze(env, ctrl, speed, with_jacobian=paper, scales=scales)
        res["error"] = None
    except RuntimeError as exc:  # a closed loop that falls has no fixed point to report
        res = {"error": str(exc)}
    env.close()
    res.update(speed=speed, torso_mass=torso_mass, paper=paper)
    return res


def main(argv: list[str] | None = None) -> int:
    """``python -m legged_envs.train.studies.rabbit.poincare``: fixed point, restricted-map slope and Jacobian
    eigenvalues of the MuJoCo closed loop at several speeds, next to the published slopes."""
    ap = argparse.ArgumentParser(description=main.__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", type=float, nargs="*", default=None, help="commands (default: every shipped gait)")
    ap.add_argument("--torso-mass", type=float, default=12.0)
    ap.add_argument(
        "--step-scales",
        type=float,
        nargs="*",
        default=[],
        help="also print the spectral radius with the Jacobian's steps scaled by each (the method's check)",
    )
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--plots", type=Path, default=None, help="folder for one Fig. 2(b)-style plot per speed")
    ap.add_argument("--out", type=Path, default=None, help="JSON file for the figures")
    args = ap.parse_args(argv)
    print(stack_line())
    key = model_key({"torso_mass": args.torso_mass, "rotor_inertia": True, "joint_friction": False})
    speeds = args.speeds or sorted({round(g.speed, 3) for g in load_gaits(None, key)})
    jobs = [(v, args.torso_mass, paper, tuple(args.step_scales)) for v in speeds for paper in (False, True)]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(_analyze_job, jobs))
    published = {0.5: 0.695, 0.58: 0.67, 0.75: 0.708, 1.0: 0.729, 1.25: 0.754, 1.5: 0.785}
    print(f"Poincaré map of the RabbitRun-v0 closed loop, torso {args.torso_mass} kg (section: takeoff)")
    print()
    print(
        "| speed (m/s) | zeta* ((kg m^2/s)^2) | slope, expert | slope, paper's controller "
        "| spectral radius, paper's controller (9-D) | published slope |"
    )
    print("|---|---|---|---|---|---|")
    for v in speeds:
        exp = next(r for r in results if r["speed"] == v and not r["paper"])
        hzd = next(r for r in results if r["speed"] == v and r["paper"])

        def f(r, k):
            return f"{r[k]:.3f}" if r.get(k) is not None and np.isfinite(r[k]) else "-"

        ref = published.get(round(v, 2))
        ref_txt = (
            "-" if ref is None else f"{ref} ({'[Morris06], 12 kg' if round(v, 2) == 0.58 else 'IJRR 2005, 17 kg'})"
        )
        print(
            f"| {v:.2f} | {f(exp, 'zeta_star')} | {f(exp, 'rho_slope')} | {f(hzd, 'rho_slope')} "
            f"| {f(hzd, 'spectral_radius')} | {ref_txt} |"
        )
        if args.plots is not None and exp.get("error") is None:
            args.plots.mkdir(parents=True, exist_ok=True)
            plot_restricted_map(exp, args.plots / f"rabbit_poincare_{v:.2f}.png", title=f"expert, {v} m/s")
    notes = [
        f"{r['speed']:.2f} m/s, {'paper' if r['paper'] else 'expert'}: {r.get('error') or r['jacobian_error']}"
        for r in results
        if r.get("error") or r.get("jacobian_error")
    ]
    if notes:
        print()
        print("- (not computed): " + "; ".join(notes))
    if args.step_scales:
        print()
        print("| speed (m/s) | " + " | ".join(f"steps x {c:g}" for c in args.step_scales) + " |")
        print("|---" * (len(args.step_scales) + 1) + "|")
        for r in (r for r in results if r["paper"]):
            radii = r.get("radius_by_scale", {})
            print(
                f"| {r['speed']:.2f} | "
                + " | ".join(f"{radii.get(c, float('nan')):.3f}" for c in args.step_scales)
                + " |"
            )
        print()
        print(
            f"spectral radius of the paper's controller with the steps scaled (x 1 = {SECTION_STEP[0]:g} rad, "
            f"{SECTION_STEP[5]:g} rad/s)"
        )
    if args.out is not None:
        keep = ("speed", "torso_mass", "paper", "error", "zeta_star", "rho_slope", "spectral_radius")
        rows = [
            {k: r.get(k) for k in keep} | {"eigenvalues_abs": np.abs(r.get("eigenvalues", [])).tolist()}
            for r in results
        ]
        atomic_write_json(args.out, rows, indent=1, sort_keys=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
