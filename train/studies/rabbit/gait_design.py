"""Design periodic running gaits for RABBIT by constrained optimization ([Morris06], Sec. 4).

Run as (each shipped gait stores the command and the settings that produced it)::

    python -m legged_envs.train.studies.rabbit.gait_design --speeds 0.58 0.5 0.75 1.0 \
        --out baselines/data/rabbit_gaits.json
    python -m legged_envs.train.studies.rabbit.gait_design --speeds 1.1 1.2 --setting torque_max=95 \
        --setting joint_speed=4.8 --start-from baselines/data/rabbit_gaits.json \
        --out baselines/data/rabbit_gaits.json
    python -m legged_envs.train.studies.rabbit.gait_design --torso-mass 17 --start-family torso12_rotor1_friction0 \
        --start-from baselines/data/rabbit_gaits.json --speeds 0.58 0.5 0.75 1.0 1.25 ...

Each speed starts from the solution nearest to it (continuation, :func:`design_family`);
``--setting NAME=VALUE`` overrides a design margin of
:class:`~legged_envs.train.studies.rabbit.gait_problem.DesignSettings`. One gait's problem (the design
model, J, EQ, INEQ of Table 1 and the solver) is
:class:`~legged_envs.train.studies.rabbit.gait_problem.GaitProblem`. After the gaits change, the env's
launch states follow them: ``python -m legged_envs.train.studies.rabbit.launch_states`` rewrites
``assets/rabbit_launch_states.json`` (the post-impact state of every gait).

**Shipped families.** 12 kg torso (as built): 0.5, 0.58, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4,
1.5 m/s; 17 kg torso (IJRR 2005): 0.5, 0.58, 0.75, 1.0, 1.25, 1.4, 1.5 m/s. Up to 1.2 m/s
(12 kg) and 1.25 m/s (17 kg) every limit of Sec. 4.4 holds with margin. Above, the optimizer
found no gait with joint speeds under 5 rad/s (from the 1.2/1.25 m/s gaits it stalls with the
joint-speed, torque and knee-range constraints active); the 1.3 to 1.5 m/s gaits are designed
with the joint-speed limit raised to 6.5 rad/s, every other limit kept, and carry
``info["relaxed_limits"] == ["joint_speed"]``. (Sec. 4.4 lists the limits of [Morris06]'s
0.58 m/s example; the IJRR 2005 family runs to 2.75 m/s, which no 5 rad/s bound allows.)
Design margins: 90 N m and 4.5 rad/s for the 12 kg gaits up to 1.0 m/s, 95 N m and 4.8 rad/s
(6.5 rad/s where relaxed) for the others (the closed loop saturates the torque at 100 N m).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.baselines.rabbit.gaits import Gait, gaits_path, load_gaits, model_key, store_gait
from legged_envs.train.studies.rabbit.gait_problem import DesignSettings, GaitProblem


def initial_guess(problem: GaitProblem, speed: float) -> np.ndarray:
    """A hand-made running posture sequence (used only to start the first optimization)."""
    th_dot = speed / 0.75
    pitch = 0.1
    th_m = 0.15
    xs = np.array([pitch, -0.55, 0.4, 0.0, 1.0, 0.0, th_dot - 1.0, 2.0, -3.0, 1.0])
    a_s_free = np.array(
        [
            [-0.5, -0.45, -0.35, -0.3],  # stance hip
            [0.7, 0.85, 0.85, 0.7],  # stance knee
            [-0.2, -0.5, -0.75, -0.8],  # swing hip
            [1.1, 1.1, 0.9, 0.6],  # swing knee
        ]
    )
    # flight: leg 1 (takeoff leg) folds to the swing posture, leg 2 reaches the landing posture
    a_f_free = np.array(
        [
            [-0.2, -0.05, 0.0],
            [0.9, 1.0, 1.0],
            [-0.75, -0.65, -0.55],
            [0.5, 0.45, 0.4],
        ]
    )
    return GaitProblem.pack(xs, a_s_free, th_m, a_f_free, 0.1)


def design_family(
    speeds: list[float],
    settings: DesignSettings,
    maxiter: int,
    start: Gait | None = None,
    verbose: bool = True,
    on_result: Any = None,
) -> list[Gait]:
    """Design gaits for ``speeds`` by continuation (each start = the previous solution)."""
    gaits: list[Gait] = []
    done: dict[float, np.ndarray] = {}
    if start is not None:
        done[start.speed] = np.array(start.info["design_vector"])
    for v in speeds:
        prob = GaitProblem(v, settings)
        if done:
            nearest = min(done, key=lambda s: abs(s - v))
            x0 = done[nearest]
        else:
            x0 = prob.feasibility(initial_guess(prob, v), verbose=verbose)
        t0 = time.perf_counter()
        prob.setup_sizes(x0)
        _, e0, i0 = prob.evaluate(x0)
        if np.abs(e0).max() > 1e-3 or i0.min() < -1e-3:  # restore feasibility first
            x0 = prob.feasibility(x0, max_nfev=25, verbose=verbose)
        x, res = prob.solve(x0, maxiter=maxiter, verbose=verbose)
        x, res, f, ok = prob.restore_and_polish(x, res, maxiter, verbose)
        elapsed = time.perf_counter() - t0
        if verbose:
            print(
                f"speed {v}: success={res.success} feasible={ok} J={f:.4f} "
                f"({res.nit} iterations, {elapsed:.0f} s): {res.message}",
                flush=True,
            )
        gait = prob.to_gait(
            x,
            {
                "target_speed": v,
                "optimizer_success": bool(res.success),
                "feasible": ok,
                "optimizer_message": str(res.message),
                "iterations": int(res.nit),
                "seconds": round(elapsed, 1),
            },
        )
        gaits.append(gait)
        if ok:
            done[v] = x
        if on_result is not None:
            on_result(gait)
    return gaits


def parse_settings(items: list[str], parser: argparse.ArgumentParser) -> dict[str, float]:
    """``NAME=VALUE`` overrides of the numeric DesignSettings fields (clear error otherwise)."""
    numeric = {
        name: type(value)
        for name, value in asdict(DesignSettings()).items()
        if isinstance(value, (int, float)) and not isinstance(value, bool) and name != "torso_mass"
    }
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in numeric:
            parser.error(f"--setting {item!r}: expected NAME=VALUE with NAME one of {', '.join(sorted(numeric))}")
        try:
            out[name] = numeric[name](value)
        except ValueError:
            parser.error(f"--setting {item!r}: {value!r} is not a valid {numeric[name].__name__}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.58, 0.5, 0.75, 1.0, 1.25, 1.5])
    ap.add_argument("--maxiter", type=int, default=60)
    ap.add_argument("--torso-mass", type=float, default=12.0)
    ap.add_argument("--no-rotor-inertia", action="store_true")
    ap.add_argument("--joint-friction", action="store_true")
    ap.add_argument(
        "--setting",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a DesignSettings margin, e.g. --setting torque_max=95 (repeatable)",
    )
    ap.add_argument(
        "--start-family",
        default=None,
        help="with --start-from: the family (model key) to start from, e.g. torso12_rotor1_friction0",
    )
    ap.add_argument("--out", type=Path, default=None, help="JSON file to write or update")
    ap.add_argument(
        "--start-from",
        type=Path,
        default=None,
        help="start the continuation from the gait nearest the first speed in this file",
    )
    ap.add_argument(
        "--start-vector",
        type=Path,
        default=None,
        help="start from a saved design vector (.npy) designed at the first speed",
    )
    args = ap.parse_args(argv)
    overrides = parse_settings(args.setting, ap)
    settings = DesignSettings(
        torso_mass=args.torso_mass,
        rotor_inertia=not args.no_rotor_inertia,
        joint_friction=args.joint_friction,
        **overrides,
    )
    key = model_key(
        {
            "torso_mass": settings.torso_mass,
            "rotor_inertia": settings.rotor_inertia,
            "joint_friction": settings.joint_friction,
        }
    )
    command = "python -m legged_envs.train.studies.rabbit.gait_design " + " ".join(
        sys.argv[1:] if argv is None else argv
    )
    start = None
    if args.start_from is not None:
        try:
            fam = load_gaits(args.start_from, args.start_family or key)
        except (OSError, ValueError, KeyError) as exc:
            ap.error(f"--start-from {args.start_from}: {exc}")
        start = min(fam, key=lambda g: abs(g.speed - args.speeds[0]))
    if args.start_vector is not None:
        start = GaitProblem(args.speeds[0], settings).to_gait(np.load(args.start_vector))
    out = args.out or gaits_path()

    def save(gait: Gait) -> None:
        if gait.info.get("feasible"):
            gait.info["command"] = command
            gait.info["settings"] = asdict(settings)
            gait.info["relaxed_limits"] = settings.relaxed_limits()
            store_gait(out, key, gait)

    design_family(args.speeds, settings, args.maxiter, start, on_result=save)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
