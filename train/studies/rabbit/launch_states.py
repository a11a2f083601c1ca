"""Write ``RabbitRun-v0``'s launch states (``assets/rabbit_launch_states.json``) from the gaits.

The env starts every episode at the post-impact state of the shipped gait nearest its command
(:func:`legged_envs.rabbit_run.load_launch_states`); after the gaits change
(:mod:`legged_envs.train.studies.rabbit.gait_design`), rewrite them with::

    python -m legged_envs.train.studies.rabbit.launch_states

(``--gaits``: the gaits file, default the shipped ``baselines/data/rabbit_gaits.json``; ``--out``:
the file written, default the packaged ``assets/rabbit_launch_states.json``). The command is
stored in the file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from legged_envs.base import asset_path
from legged_envs.baselines.rabbit.dynamics import RabbitDynamics
from legged_envs.baselines.rabbit.gaits import gaits_path, load_gaits
from legged_envs.rabbit_run import LAUNCH_STATES_FILE, StanceFoot, save_launch_states


def write_launch_states(gaits_file: Path, out: str | Path, command: str) -> None:
    """Write the launch states of ``RabbitRun-v0`` (``assets/rabbit_launch_states.json``) from the
    gaits in ``gaits_file``: the post-impact state of every gait of every family with rotor
    inertia and without joint friction (the env's default model at each torso mass), the
    stance foot on the floor at x = 0, rounded to 6 decimals (speeds to 3)."""
    states: dict[float, list[tuple[float, list[float], list[float]]]] = {}
    for key in sorted(json.loads(Path(gaits_file).read_text())["families"]):
        gaits = load_gaits(gaits_file, key)
        settings = gaits[0].info["settings"]
        if not (settings["rotor_inertia"] and not settings["joint_friction"]):
            continue
        dyn = RabbitDynamics(asset_path("rabbit.xml"), settings["torso_mass"])
        stance_foot = StanceFoot(dyn.model, dyn.data)
        rows = []
        for g in gaits:
            q, qd = stance_foot.state(g.x_s_plus)
            rows.append((round(g.speed, 3), [round(float(v), 6) for v in q[2:7]], [round(float(v), 6) for v in qd]))
        states[float(settings["torso_mass"])] = rows
    save_launch_states(str(out), states, command)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gaits", type=Path, default=None, help="the gaits file (default: the shipped gaits)")
    ap.add_argument(
        "--out",
        type=Path,
        default=Path(asset_path(LAUNCH_STATES_FILE)),
        help="the launch states file to write (default: the packaged assets/rabbit_launch_states.json)",
    )
    args = ap.parse_args(argv)
    command = "python -m legged_envs.train.studies.rabbit.launch_states " + " ".join(
        sys.argv[1:] if argv is None else argv
    )
    write_launch_states(args.gaits or gaits_path(), args.out, command.rstrip())
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
