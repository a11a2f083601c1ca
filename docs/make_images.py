"""Render the image strip of each environment's documentation page: the expert running.

    MUJOCO_GL=egl python docs/make_images.py            # every registered id
    MUJOCO_GL=egl python docs/make_images.py QuadRun-v0  # some of them

For each id, one episode of the expert (``legged_envs.baselines.make_expert``) from ``reset(seed=SEED)``,
rendered by the env's default camera (``render_mode="rgb_array"``) at the simulated times
:data:`TIMES`, the frames side by side in ``docs/images/<id>.png``; beside it
``docs/images/<id>.json`` records how the strip was made (seed, times, the episode's command,
frame size, the stack), which the page's caption reads. The docs build only includes these
committed files, so building the docs renders nothing.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import matplotlib
import numpy as np

import legged_envs
from legged_envs import baselines
from legged_envs.rollout import run_episode

#: where the strips go (committed)
IMAGES = Path(__file__).resolve().parent / "images"
#: simulated times of the frames (s)
TIMES = (1.0, 2.0, 3.0, 4.0)
#: the episode's seed
SEED = 0
#: size of one frame (pixels)
WIDTH, HEIGHT = 240, 180
#: the command that reproduces the strips
COMMAND = "MUJOCO_GL=egl python docs/make_images.py"


def save_strip(frames: list[np.ndarray], labels: list[str], path: Path) -> None:
    """Write ``frames`` side by side, each under its label, as a PNG at the frames' own resolution."""
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    dpi, label_px = 100, 22
    height, width = frames[0].shape[:2]
    fig = plt.figure(figsize=(width * len(frames) / dpi, (height + label_px) / dpi), dpi=dpi)
    for i, (frame, label) in enumerate(zip(frames, labels, strict=True)):
        ax = fig.add_axes((i / len(frames), 0.0, 1.0 / len(frames), height / (height + label_px)))
        ax.imshow(frame, interpolation="nearest")
        ax.set_axis_off()
        fig.text(
            (i + 0.5) / len(frames),
            1.0 - 0.5 * label_px / (height + label_px),
            label,
            ha="center",
            va="center",
            fontsize=10,
        )
    fig.savefig(path, dpi=dpi, metadata={"Software": None})
    plt.close(fig)


def render_strip(env_id: str, images: Path = IMAGES) -> Path:
    """Render ``env_id``'s strip and its JSON record into ``images``; return the PNG's path."""
    env = gym.make(env_id, render_mode="rgb_array", width=WIDTH, height=HEIGHT)
    try:
        base = env.unwrapped
        steps = [round(t / base.dt) for t in TIMES]
        frames: list[np.ndarray] = []

        def on_step(step, obs, action, reward, info, env) -> bool:
            # ``step`` counts from 0 after the first env step: the time is (step + 1) * dt
            if step + 1 in steps:
                frames.append(env.render())
            return len(frames) == len(steps)

        expert = baselines.make_expert(env)
        trace = run_episode(env, expert, seed=SEED, on_step=on_step)
        if len(frames) != len(steps):
            raise RuntimeError(
                f"{env_id}: the expert's episode ended after {len(trace.time)} steps, before {TIMES[-1]} s"
            )
        command = [float(v) for v in np.atleast_1d(trace.initial_info["command"])]
    finally:
        env.close()
    images.mkdir(parents=True, exist_ok=True)
    png = images / f"{env_id}.png"
    save_strip(frames, [f"t = {t:g} s" for t in TIMES], png)
    record = {
        "env_id": env_id,
        "expert": f"{type(expert).__module__}.{type(expert).__qualname__}",
        "seed": SEED,
        "times_s": list(TIMES),
        "command": command,
        "command_names": list(base.command_names),
        "frame_size": [WIDTH, HEIGHT],
        "produced_by": COMMAND,
        "stack": legged_envs.stack_line(),
    }
    (images / f"{env_id}.json").write_text(json.dumps(record, indent=1) + "\n")
    return png


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("env_ids", nargs="*", help=f"ids to render (default: all of {list(legged_envs.ENV_IDS)})")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.env_ids) - set(legged_envs.ENV_IDS))
    if unknown:
        parser.error(f"unknown id(s) {unknown}; the suite's ids are {list(legged_envs.ENV_IDS)}")
    for env_id in args.env_ids or legged_envs.ENV_IDS:
        start = time.perf_counter()
        png = render_strip(env_id)
        print(f"{png} ({png.stat().st_size / 1024:.0f} KB, {time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
