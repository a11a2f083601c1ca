"""Videos of the learning study: for each env id and method, its best and its median finished run,
and the expert on the same episode, as the study report shows them::

    MUJOCO_GL=egl python -m legged_envs.train.study_videos --runs reports/study/runs \\
        --output reports/study/videos

A run's rank is its last evaluation's mean return (the study's final score); the best is the
highest, the median the lower middle of the sorted runs (a run that exists, for an even count
too); a cell of one run has its best only. Each clip plays the run's own training task (its env
keywords: the command resampled every 2 s) from its first evaluation episode's seed (run seed +
:data:`legged_envs.train.evaluation.EVAL_SEED_OFFSET`), with the run's ``--which`` model and the
overlay of :mod:`legged_envs.train.video`; the expert's clip of an env plays the episode of the
best run of its first method. ``videos.json`` lists every clip (run, final return, seed, the
episode's return, length and ending) with the stack; a clip whose run, model, seed and length are
unchanged is kept, not rendered again (software rendering is 0.5-1 s a frame).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from legged_envs.fileio import atomic_write_json
from legged_envs.stack import stack, stack_line
from legged_envs.train import runs
from legged_envs.train.evaluation import EVAL_SEED_OFFSET
from legged_envs.train.usage import UsageError, report

PROG = "legged_envs.train.study_videos"
#: the index of the clips, in the output folder
INDEX = "videos.json"
#: frames per second of the study's clips (half the suite's default: the clips are rendered in software)
FPS = 15.0


def ranked_cells(folder: Path) -> dict[tuple[str, str], list[tuple[float, Path]]]:
    """(env id, method) -> its finished runs as (final mean return, run dir), highest first."""
    from legged_envs.train.study_report import method_of

    cells: dict[tuple[str, str], list[tuple[float, Path]]] = {}
    for run_dir in sorted(folder.iterdir()) if folder.is_dir() else []:
        if not runs.is_run_dir(run_dir):
            continue
        cfg, evaluations = runs.read_config(run_dir), runs.read_evaluations(run_dir)
        if evaluations and runs.run_state(run_dir, cfg["timesteps"]) == "finished":
            key = (cfg["env_id"], method_of(cfg, run_dir.name))
            cells.setdefault(key, []).append((float(evaluations[-1]["mean_reward"]), run_dir))
    if not cells:
        raise UsageError(f"no finished run directories in {str(folder)!r}")
    return {key: sorted(found, key=lambda item: (-item[0], item[1].name)) for key, found in sorted(cells.items())}


def planned_clips(cells: dict, which: str, seconds: float) -> list[dict[str, Any]]:
    """The clips to have: best and median of every cell, then one expert clip per env id."""
    clips, expert_done = [], set()
    for (env_id, method), found in cells.items():
        picks = {"best": found[0], "median": found[len(found) // 2]} if len(found) > 1 else {"best": found[0]}
        for rank, (score, run_dir) in picks.items():
            seed = int(runs.read_config(run_dir)["seed"]) + EVAL_SEED_OFFSET
            clip = {"env_id": env_id, "method": method, "rank": rank, "run": run_dir.name, "which": which}
            clips.append({**clip, "final_return": score, "seed": seed, "seconds": seconds})
            if env_id not in expert_done:
                expert_done.add(env_id)
                expert = {"env_id": env_id, "method": "expert", "rank": "expert", "run": run_dir.name}
                clips.append({**expert, "which": "expert", "seed": seed, "seconds": seconds})
    for clip in clips:
        clip["file"] = "-".join(dict.fromkeys((clip["env_id"], clip["method"], clip["rank"]))) + ".mp4"
    return clips


def render_clip(clip: dict[str, Any], runs_dir: Path, output: Path) -> dict[str, Any]:
    """Record one clip (the run's env stack and model, or the expert in the run's env) and return
    its episode's return, length and ending."""
    import numpy as np

    from legged_envs.train.benchmark import Policy, trained_policies
    from legged_envs.train.benchmark_report import EXPERT
    from legged_envs.train.config import RunConfig
    from legged_envs.train.video import record_video

    if clip["which"] == "expert":  # in the run's env (its keywords), without loading its model
        config = RunConfig.from_dict(runs.read_config(runs_dir / clip["run"]))
        policy = Policy(EXPERT, EXPERT, 0, 0, config.env_id, env_kwargs=dict(config.env_kwargs))
    else:
        policy = trained_policies([runs_dir / clip["run"]], [0], clip["which"])[0]
    env, actor = policy.make({}, max_steps=10**9, render=True)
    print(f"{PROG}: rendering {clip['seconds']:g} s of {clip['run']} ({clip['method']}) -> {output / clip['file']}")
    trace = record_video(env, actor, output / clip["file"], clip["seconds"], seed=clip["seed"], fps=FPS)
    env.close()
    ended = trace.termination_reason if trace.terminated else "recorded to the end"
    return {"episode_return": float(np.sum(trace.reward)), "episode_steps": len(trace.reward), "ended": ended}


def make_videos(runs_dir: Path, output: Path, which: str, seconds: float, command: str) -> dict[str, Any]:
    """Render the missing or changed clips into ``output`` and write its index; returns the index."""
    old = json.loads((output / INDEX).read_text()) if (output / INDEX).is_file() else {"videos": []}
    kept = {tuple(c[k] for k in ("file", "run", "which", "seed", "seconds")): c for c in old["videos"]}
    clips = []
    for clip in planned_clips(ranked_cells(runs_dir), which, seconds):
        key = tuple(clip[k] for k in ("file", "run", "which", "seed", "seconds"))
        if key in kept and (output / clip["file"]).is_file():
            clips.append({**kept[key], **clip})
        else:
            clips.append({**clip, **render_clip(clip, runs_dir, output)})
    index = {"program": PROG, "command": command, "stack": stack(), "stack_line": stack_line(), "videos": clips}
    output.mkdir(parents=True, exist_ok=True)
    atomic_write_json(output / INDEX, index, indent=1, sort_keys=False)
    return index


def main(argv: list[str] | None = None) -> int:
    import shlex

    argv = sys.argv[1:] if argv is None else list(argv)
    p = argparse.ArgumentParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=Path, required=True, help="a folder of run directories (the exported runs)")
    p.add_argument("--output", type=Path, required=True, help="the folder of the clips and videos.json")
    p.add_argument("--which", choices=("best", "final"), default="final", help="the model of each run")
    p.add_argument("--seconds", type=float, default=6.0, help="the length of each clip (s)")
    args = p.parse_args(argv)
    command = f"python -m {PROG} " + shlex.join(argv)
    try:
        if not args.seconds > 0:
            raise UsageError(f"--seconds must be positive, got {args.seconds!r}")
        index = make_videos(args.runs, args.output, args.which, args.seconds, command)
    except UsageError as exc:
        return report(PROG, exc)
    print(f"{PROG}: {len(index['videos'])} clips -> {args.output / INDEX}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
