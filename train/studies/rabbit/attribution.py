"""Each addition to [Morris06] in RABBIT's expert measured where it is claimed: the paper's
controller with one addition on, with all of them, the expert, and the expert with one off.

Run as ``python -m legged_envs.train.studies.rabbit.attribution --speeds 0.58 --seeds 0 1 2 --steps 61``: it
writes ``results/rabbit/attribution.md`` (``--output`` to change it; every run's figures in the
results file ``.json`` beside it); the table is reported in ``reports/rabbit/closed_loop.md``. The
additions are the names of :data:`legged_envs.baselines.rabbit.hzd.ADDITIONS`
(``RabbitHZDController(paper=True, with_additions=(name,))``;
``python -m legged_envs.train.studies.rabbit.evaluate --paper --with NAME`` runs one row over the
whole family). The rows here are those of the transition and tracking additions
(:data:`MEASURED`); the speed regulator and the gait schedule have their own tables
(``closed_loop.md``, ``transitions.md``), and the gait schedule does nothing at a fixed command
unless the robot runs more than 0.15 m/s faster than it.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from legged_envs.baselines.rabbit.hzd import ADDITIONS
from legged_envs.train.studies import harness
from legged_envs.train.studies.rabbit.evaluate import evaluate_expert

#: the additions measured one at a time, in the order of the module docstring of ``hzd.py``
MEASURED = (
    "impact_hold",
    "landing_velocity_update",
    "flight_overrun",
    "takeoff_state_update",
    "torque_saturation",
    "stance_pd",
)


def configurations(expert_minus: tuple[str, ...] = ()) -> list[tuple[str, dict[str, Any]]]:
    """(row label, controller keywords) of every row of the table: the paper's controller, plus
    each of :data:`MEASURED`, plus all of them, the expert, and the expert minus each of
    ``expert_minus``."""
    rows: list[tuple[str, dict[str, Any]]] = [("paper's controller", {"paper": True})]
    rows += [(f"paper + {n}", {"paper": True, "with_additions": (n,)}) for n in MEASURED]
    rows.append(("paper + all six above", {"paper": True, "with_additions": MEASURED}))
    rows.append(("expert", {}))
    rows += [(f"expert - {n}", {"without_additions": (n,)}) for n in expert_minus]
    return rows


def _job(args: tuple) -> dict[str, Any]:
    label, kwargs, speed, seed, steps = args
    r = evaluate_expert(speed, steps=steps, seed=seed, controller_kwargs=kwargs)
    keep = ("command", "seed", "survived", "steps", "termination_reason", "speed_error", "torque_saturated_fraction")
    return {"label": label, **{k: r.get(k) for k in keep}, "peak_torque": r.get("peak_torque", float("nan"))}


def table(results: list[dict[str, Any]], labels: list[str], speeds: list[float], steps: int) -> list[str]:
    """The markdown table: one row per configuration and speed, the seeds' figures side by side."""
    out = [
        "| controller | command (m/s) | runs without fall | steps held, per seed | speed error per seed (m/s) "
        "| mean speed error (m/s) | time at its torque limit, per seed | ended |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for v in speeds:
        for label in labels:
            rs = sorted((r for r in results if r["label"] == label and r["command"] == v), key=lambda r: r["seed"])
            err = [r["speed_error"] for r in rs]
            ended = sorted({r["termination_reason"] for r in rs if not r["survived"] and r["termination_reason"]})
            finite = [e for e in err if np.isfinite(e)]
            saturated = " / ".join(f"{r['torque_saturated_fraction']:.3f}" for r in rs)
            out.append(
                f"| {label} | {v:.2f} | {sum(r['survived'] for r in rs)}/{len(rs)} "
                f"| {' / '.join(str(r['steps']) for r in rs)} | {' / '.join(f'{e:+.3f}' for e in err)} "
                f"| {np.mean(finite) if finite else float('nan'):+.3f} "
                f"| {saturated} | {', '.join(ended) or '-'} |"
            )
    out.append("")
    out.append(
        f"Runs of {steps} running steps (landings) at a fixed command from the env's launch state; speed error: the "
        "average speed over the strides after the first two (to the fall, if it fell) minus the command; time at "
        "its torque limit: share of control periods with a joint at the controller's saturation (150 N m, the "
        "actuators', without torque_saturation; 100 N m with it)."
    )
    return out


def measure(args: argparse.Namespace, run: harness.Run) -> dict[str, Any]:
    """Every configuration's runs at every speed and seed."""
    rows = configurations(tuple(args.expert_minus))
    jobs = [(label, kw, v, s, args.steps) for v in args.speeds for label, kw in rows for s in args.seeds]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(_job, jobs))
    return {"labels": [label for label, _ in rows], "runs": results}


def render(results: dict[str, Any], args: argparse.Namespace, run: harness.Run) -> str:
    lines = [
        *run.header("RABBIT: each addition to [Morris06] on the paper's controller and off the expert"),
        "RabbitRun-v0, 12 kg torso.",
        "",
        *table(results["runs"], results["labels"], args.speeds, args.steps),
    ]
    return "\n".join(lines) + "\n"


def arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.58])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=61, help="running steps (landings) per run")
    parser.add_argument(
        "--expert-minus",
        nargs="*",
        default=[],
        choices=sorted(ADDITIONS),
        metavar="ADDITION",
        help="also the expert with each of these off (default: none)",
    )
    parser.add_argument("--jobs", type=int, default=2)


STUDY = harness.Study(
    module="legged_envs.train.studies.rabbit.attribution",
    description="The paper's controller plus each addition, and the expert minus each (RabbitRun-v0, 12 kg torso).",
    output="rabbit/attribution.md",
    arguments=arguments,
    run=measure,
    render=render,
)

if __name__ == "__main__":
    raise SystemExit(harness.main(STUDY))
