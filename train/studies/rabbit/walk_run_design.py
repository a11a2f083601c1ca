"""Design RABBIT's one-step walk-to-run transition by constrained optimization ([Morris06] Sec. 5.2).

[Morris06] Sec. 5.2: RABBIT, pushed into the basin of a walking controller (about 0.8 m/s),
"achieved stable walking, followed by a transition to running in a single step, followed by 6
running steps". The paper does not say how its transition step was made; here it is one stance
phase with its own Bézier virtual constraints (eq. 10a, in theta_s, the machinery of the running
and walking gaits), *designed* with the running design's algorithm (Sec. 4.3, Table 1) between
two fixed ends:

* it **starts** at the walking orbit's post-impact state x_w^{+*} (the walking gait of
  :mod:`legged_envs.train.studies.rabbit.walking_design`, after its impact and relabeling): theta_t^+ and the
  dependent points alpha_{t,0} = q_b^+, alpha_{t,1} = alpha_{t,0} + (qdot_b^+ / thetadot^+)
  Delta / M_t (eqs. 16, 23), so the constraints hold at the start of the step;
* it **ends** at the running gait's takeoff state x_s^{-*} (the state at theta_s^{-*} of the
  running orbit, the start of its flight): EQ ``x_t^- = x_s^{-*}`` (10 entries, weighted as the
  periodicity EQ of the running design). The takeoff decision is theta_s = theta_t^- (Sec. 3.6);
  from the takeoff on, the running gait's own flight (its a_f and y_{cm,f}^{-*}, the takeoff
  update of eq. 17) runs as on the running orbit, lands at x_s^{+*} and the running expert
  (:class:`~legged_envs.baselines.rabbit.hzd.RabbitHZDController`) runs on.

**Independent terms**: alpha_{t,2..M_t} (4 each; M_t = :data:`MT` = 6, one degree more than the
gaits' M_s = 5, as both ends are fixed) and theta_t^-. **Cost** J: the integral of the squared
torques over the step (copper losses, as the gaits' energy per distance; the step's distance is
fixed by its two ends). **EQ**: the takeoff state above. **INEQ** (the Sec. 4.4 limits with the
margins of :class:`TransitionSettings`, those of the gaits): |torque| < 90 N m (limit 100),
|joint rates| < 4.5 rad/s (limit 5), knee and femur ranges, required friction < 0.6 (limit 0.7),
stance normal force >= 30 N, theta_s increasing, and the swing foot, which leaves the ground at
the walking impact, above ``swing_clearance * min(1, s / clearance_rise)`` at the interior grid
points (phase s in [0, 1]; 7 cm once past ``clearance_rise`` of the step: the running design's
clearance cannot hold at s = 0, where the walking impact leaves that foot on the floor; this
profile is this module's reading, approximate). The takeoff's own conditions (the foot lifting
off, the flight's landing approach within 45 deg, the landing friction) are those of the running
gait, whose takeoff state the EQ reaches.

Design model: the running design's (:class:`~legged_envs.train.studies.rabbit.gait_problem.GaitProblem`:
MuJoCo's model copy without contacts, the stance foot a holonomic constraint, RK4 on a fixed
grid in theta_s). Run as::

    python -m legged_envs.train.studies.rabbit.walk_run_design --running-speed 0.58 \
        --out baselines/data/rabbit_walk_run_transitions.json

**Shipped**: the transition into the 0.8 m/s running gait (the walking gait's speed). Into the 0.7
and 0.58 m/s gaits (``--running-speed 0.7 --start-from baselines/data/rabbit_walk_run_transitions.json``,
then 0.58) SLSQP found no feasible point: at 0.7 m/s it stalls with the takeoff EQ 0.035 off and the
torque margin (90 N m) active; the expert runs into the 0.8 m/s gait, and the running expert's gait
schedule and speed regulator take it to the command.

The stored record (:func:`load_transition`) is a :class:`~legged_envs.baselines.rabbit.gaits.Gait`: the
transition's stance (``alpha_s``, ``theta_plus``, ``theta_minus``), the running gait's flight
(``alpha_f``, ``y_cm_minus``), ``x_s_plus`` the walking post-impact state, ``speed`` the running
gait's, and in ``info`` the design figures, the command that made it and the two gaits it joins.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.base import asset_path
from legged_envs.baselines.rabbit.bezier import bezier_coefficients
from legged_envs.baselines.rabbit.dynamics import C_THETA
from legged_envs.baselines.rabbit.gaits import (
    Gait,
    load_gaits,
    model_key,
    store_gait,
    transitions_path,
    walking_gaits_path,
)
from legged_envs.fileio import atomic_write_json
from legged_envs.rabbit_walk_run import REFERENCE_FILE
from legged_envs.train.studies.rabbit.gait_problem import DesignSettings, GaitProblem

#: Bézier degree of the transition's stance constraints
MT = 6


@dataclass
class TransitionSettings:
    """Limits of [Morris06] Sec. 4.4 that apply to the transition stance and the margins used."""

    torque_max: float = 90.0  # limit 100 N m
    knee_min: float = 0.02  # limit 0 rad
    knee_max: float = 1.17  # limit 70 deg
    hip_min: float = -1.17  # limit -70 deg
    hip_max: float = 0.82  # limit 50 deg
    swing_clearance: float = 0.07  # m, from s >= clearance_rise on (limit 7 cm)
    clearance_rise: float = 0.5  # phase by which the swing foot is up at swing_clearance
    friction: float = 0.6  # limit 0.7
    joint_speed: float = 4.5  # limit 5 rad/s
    min_normal_force: float = 30.0  # N, the stance foot stays loaded until takeoff
    n_stance: int = 24
    torso_mass: float = 12.0
    rotor_inertia: bool = True
    joint_friction: bool = False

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
        }
        return [name for name, out in beyond.items() if out]


def running_takeoff(running: Gait) -> dict[str, np.ndarray]:
    """The running gait's orbit in its design model: the takeoff state x_s^{-*} (q, qd at
    theta_s^{-*}, stance foot at x = 0) and the rest of the step (flight and landing figures)."""
    prob = GaitProblem(running.speed, DesignSettings(**running.info["settings"]))
    orbit = prob.simulate(np.array(running.info["design_vector"]))
    orbit["q_takeoff"], orbit["qd_takeoff"] = orbit["stance"]["q"][-1], orbit["stance"]["qd"][-1]
    return orbit


class TransitionProblem(GaitProblem):
    """J, EQ, INEQ of the transition stance for a vector of independent terms (module docstring)."""

    def __init__(self, walking: Gait, running: Gait, settings: TransitionSettings, model_path: str | None = None):
        super().__init__(running.speed, settings, model_path)  # type: ignore[arg-type]
        self.walking, self.running = walking, running
        self.n_var = 4 * (MT - 1) + 1
        orbit = running_takeoff(running)
        self.target = np.concatenate([orbit["q_takeoff"][2:7], orbit["qd_takeoff"][2:7]])
        self.running_orbit = orbit

    def unpack(self, x: np.ndarray) -> dict[str, Any]:
        return {"a_free": x[: 4 * (MT - 1)].reshape(4, MT - 1), "theta_minus": x[-1]}

    @staticmethod
    def pack(a_free, th_minus) -> np.ndarray:  # type: ignore[override]
        return np.concatenate([np.ravel(a_free), [th_minus]])

    def start(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the walking post-impact state x_w^{+*}, stance foot on the floor at x = 0."""
        return self.stance_foot.state(self.walking.x_s_plus)

    def alpha(self, x: np.ndarray) -> np.ndarray:
        """The transition's control points alpha_{t,0..M_t}: the first two from x_w^{+*} (eq. 23)."""
        p = self.unpack(x)
        q, qd = self.start()
        th_p = float(C_THETA @ q)
        a = np.zeros((4, MT + 1))
        a[:, 0] = q[3:7]
        a[:, 1] = q[3:7] + (qd[3:7] / float(C_THETA @ qd)) * (float(p["theta_minus"]) - th_p) / MT
        a[:, 2:] = p["a_free"]
        return a

    def simulate(self, x: np.ndarray) -> dict[str, Any]:
        """The transition stance of the design model from x_w^{+*} to theta_t^-."""
        p = self.unpack(x)
        q0, qd0 = self.start()
        th_p, th_m = float(C_THETA @ q0), float(p["theta_minus"])
        a = self.alpha(x)
        q, qd, rec, t_s, energy = self.integrate_stance(
            q0, qd0, bezier_coefficients(a), th_p, th_m, np.array([0.0, self.r])
        )
        return {
            "p": p,
            "a_s": a,
            "theta_plus": th_p,
            "theta_minus": th_m,
            "T_s": t_s,
            "energy": energy,
            "stance": {k: np.array(v) for k, v in rec.items()},
            "x_minus": np.concatenate([q[2:7], qd[2:7]]),
            "q_minus": q,
            "qd_minus": qd,
            "hip_advance": float(q[0] - q0[0]),
        }

    def _terms(self, r: dict[str, Any]) -> tuple[float, np.ndarray, np.ndarray]:
        st = self.st
        stance = r["stance"]
        cost = 1e-4 * r["energy"]
        eq = (r["x_minus"] - self.target) * np.array([1, 1, 1, 1, 1, 0.1, 0.1, 0.1, 0.1, 0.1]) * 10
        qb, rates, u, lam = stance["q"][:, 3:7], stance["qd"][:, 3:7], stance["u"].ravel(), stance["lam"]
        s = np.linspace(0.0, 1.0, len(stance["swing_h"]))[1:-1]
        clearance = st.swing_clearance * np.minimum(1.0, s / st.clearance_rise)  # type: ignore[attr-defined]
        ineq = [
            (st.torque_max - u) / 50,
            (st.torque_max + u) / 50,
            (st.joint_speed - rates.ravel()) / 2,
            (st.joint_speed + rates.ravel()) / 2,
            qb[:, [1, 3]].ravel() - st.knee_min,
            st.knee_max - qb[:, [1, 3]].ravel(),
            qb[:, [0, 2]].ravel() - st.hip_min,
            st.hip_max - qb[:, [0, 2]].ravel(),
            10 * (stance["swing_h"][1:-1] - clearance),
            (lam[:, 1] - st.min_normal_force) / 300,
            (st.friction * lam[:, 1] - lam[:, 0]) / 300,
            (st.friction * lam[:, 1] + lam[:, 0]) / 300,
            stance["th_dot"] - 0.3,
            [r["theta_minus"] - r["theta_plus"] - 0.15],
        ]
        return cost, eq, np.concatenate(ineq)

    def bounds(self) -> list[tuple[float, float]]:
        st = self.st
        hip, knee = (st.hip_min, st.hip_max), (st.knee_min, st.knee_max)
        return [bb for bb in (hip, knee, hip, knee) for _ in range(MT - 1)] + [(-0.2, 0.7)]

    def initial_guess(self) -> np.ndarray:
        """Control points on the straight line from q_b(x_w^{+*}) to q_b(x_s^{-*}), theta_t^- = theta_s^{-*}
        (used only to start the optimization)."""
        q0, _ = self.start()
        qb0, qb1 = q0[3:7], self.running_orbit["q_takeoff"][3:7]
        w = np.arange(2, MT + 1) / MT
        a_free = qb0[:, None] * (1 - w) + qb1[:, None] * w
        return self.pack(a_free, float(C_THETA @ self.running_orbit["q_takeoff"]))

    def metrics(self, r: dict[str, Any]) -> dict[str, Any]:  # type: ignore[override]
        stance = r["stance"]
        qb, lam = stance["q"][:, 3:7], stance["lam"]
        orbit = self.running_orbit
        flight_time = float(orbit["T_f"])
        return {
            "stance_time": float(r["T_s"]),
            "running_flight_time": flight_time,
            "step_time": float(r["T_s"]) + flight_time,
            "hip_advance_in_stance": r["hip_advance"],
            "peak_torque": float(np.abs(stance["u"]).max()),
            "peak_joint_speed": float(np.abs(stance["qd"][:, 3:7]).max()),
            "knee_range": [float(qb[:, [1, 3]].min()), float(qb[:, [1, 3]].max())],
            "hip_range": [float(qb[:, [0, 2]].min()), float(qb[:, [0, 2]].max())],
            "pitch_range": [float(stance["q"][:, 2].min()), float(stance["q"][:, 2].max())],
            "min_swing_height_after_rise": float(
                stance["swing_h"][np.linspace(0, 1, len(stance["swing_h"])) >= self.st.clearance_rise].min()  # type: ignore[attr-defined]
            ),
            "min_normal_force": float(lam[:, 1].min()),
            "max_friction_ratio": float(np.max(np.abs(lam[:, 0]) / lam[:, 1])),
            "theta_dot_plus": float(stance["th_dot"][0]),
            "theta_dot_minus": float(stance["th_dot"][-1]),
            "energy": float(r["energy"]),
            "takeoff_state_error": float(np.abs(r["x_minus"] - self.target).max()),
        }

    def to_gait(self, x: np.ndarray, extra: dict[str, Any] | None = None) -> Gait:
        r = self.simulate(x)
        run = self.running
        return Gait(
            speed=run.speed,
            alpha_s=r["a_s"],
            theta_plus=r["theta_plus"],
            theta_minus=r["theta_minus"],
            alpha_f=run.alpha_f.copy(),
            y_cm_minus=run.y_cm_minus,
            x_s_plus=self.walking.x_s_plus.copy(),
            info={
                "transition": True,
                "design_metrics": self.metrics(r),
                "design_vector": x.tolist(),
                "walking_speed": self.walking.speed,
                "running_speed": run.speed,
                **(extra or {}),
            },
        )


def design(
    walking: Gait,
    running: Gait,
    settings: TransitionSettings,
    maxiter: int,
    x0: np.ndarray | None = None,
    verbose: bool = True,
) -> Gait:
    """Solve the transition (feasibility restoration from ``x0``, default
    :meth:`TransitionProblem.initial_guess`, then SLSQP, as ``gait_design.design_family``)."""
    t0 = time.perf_counter()
    prob = TransitionProblem(walking, running, settings)
    x = prob.feasibility(prob.initial_guess() if x0 is None else x0, max_nfev=80, verbose=verbose)
    x, res = prob.solve(x, maxiter=maxiter, verbose=verbose)
    x, res, f, ok = prob.restore_and_polish(x, res, maxiter, verbose)
    elapsed = time.perf_counter() - t0
    if verbose:
        print(f"transition to {running.speed:.2f} m/s: feasible={ok} J={f:.4f} ({res.nit} iterations, {elapsed:.0f} s)")
    extra = {
        "target_speed": running.speed,
        "optimizer_success": bool(res.success),
        "feasible": ok,
        "optimizer_message": str(res.message),
        "iterations": int(res.nit),
        "seconds": round(elapsed, 1),
    }
    return prob.to_gait(x, extra)


def load_transition(
    constants: dict[str, Any], running_speed: float | None = None, path: str | Path | None = None
) -> Gait:
    """The shipped transition for the model variant of ``constants`` (env ``design_constants`` or
    settings) into the running gait nearest ``running_speed`` (default: the first stored)."""
    family = load_gaits(path or transitions_path(), model_key(constants))
    if running_speed is None:
        return family[0]
    return min(family, key=lambda g: abs(g.speed - running_speed))


def write_reference(out: str | Path, command: str, transitions_file: str | Path | None = None) -> None:
    """Write ``RabbitWalkToRun-v0``'s reference data (``assets/rabbit_walk_run_reference.json``,
    read by :func:`legged_envs.rabbit_walk_run.load_reference`): the walking gait's post-impact
    posture (the env's rest posture) and the stance constraints (Bézier points of q_b in s,
    theta^+, theta^-) of the walking gait, of every shipped transition and of every running gait of
    the env's default model (12 kg torso, rotor inertia, no joint friction), rounded to 9 decimals."""
    key = model_key(asdict(TransitionSettings()))

    def constraint(g: Gait) -> dict[str, Any]:
        return {
            "speed": round(float(g.speed), 6),
            "alpha": np.round(g.alpha_s, 9).tolist(),
            "theta_plus": round(float(g.theta_plus), 9),
            "theta_minus": round(float(g.theta_minus), 9),
        }

    walking = load_gaits(walking_gaits_path(), key)[0]
    doc = {
        "description": (
            "Reference data of RabbitWalkToRun-v0: the rest posture (qpos[2:7] = pitch, hip_1, knee_1, hip_2, "
            "knee_2: the walking gait's post-impact posture, stance on leg 1) and the stance constraints "
            "h_{d,s}(s) of [Morris06] eq. (10a) (Bezier points of q_b = hip_st, knee_st, hip_sw, knee_sw in "
            "s = (theta_s - theta_plus) / (theta_minus - theta_plus)) of the walking gait, the walk-to-run "
            "transitions (by the running speed they run into) and the running gaits, for the knee-error stop."
        ),
        "command": command,
        "model": key,
        "rest": [round(float(v), 9) for v in walking.x_s_plus[:5]],
        "walking": constraint(walking),
        "transitions": [constraint(g) for g in load_gaits(transitions_file or transitions_path(), key)],
        "running": [constraint(g) for g in load_gaits(None, key)],
    }
    atomic_write_json(out, doc, indent=1, sort_keys=False)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--running-speed", type=float, default=0.58, help="the running gait to run into (nearest shipped)")
    ap.add_argument("--maxiter", type=int, default=80)
    ap.add_argument("--out", type=Path, default=None, help="JSON file to write or update")
    ap.add_argument(
        "--start-from", type=Path, default=None, help="start from the stored transition nearest --running-speed"
    )
    ap.add_argument(
        "--write-reference",
        nargs="?",
        const=asset_path(REFERENCE_FILE),
        default=None,
        metavar="PATH",
        help="write RabbitWalkToRun-v0's reference data from the shipped gaits and transitions (default path: "
        "the packaged assets/rabbit_walk_run_reference.json), then stop",
    )
    args = ap.parse_args(argv)
    if args.write_reference is not None:
        command = "python -m legged_envs.train.studies.rabbit.walk_run_design " + " ".join(
            sys.argv[1:] if argv is None else argv
        )
        write_reference(args.write_reference, command.rstrip(), args.out)
        print(f"wrote {args.write_reference}")
        return 0
    settings = TransitionSettings()
    key = model_key(asdict(settings))
    walking = load_gaits(walking_gaits_path(), key)[0]
    running = min(load_gaits(None, key), key=lambda g: abs(g.speed - args.running_speed))
    x0 = None
    if args.start_from is not None:  # continuation from a transition into a neighbouring running gait
        x0 = np.array(load_transition(asdict(settings), args.running_speed, args.start_from).info["design_vector"])
    gait = design(walking, running, settings, args.maxiter, x0)
    if not gait.info["feasible"]:
        print("no feasible transition found; nothing written")
        return 1
    gait.info["command"] = "python -m legged_envs.train.studies.rabbit.walk_run_design " + " ".join(
        sys.argv[1:] if argv is None else argv
    )
    gait.info["settings"] = asdict(settings)
    gait.info["relaxed_limits"] = settings.relaxed_limits()
    gait.info["walking_gait"] = {"file": "baselines/data/rabbit_walking_gaits.json", "command": walking.info["command"]}
    gait.info["running_gait"] = {"file": "baselines/data/rabbit_gaits.json", "command": running.info["command"]}
    out = args.out or transitions_path()
    store_gait(out, key, gait)
    print(f"wrote {out}: {gait.info['design_metrics']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
