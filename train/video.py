"""The one video recorder of the suite: frames taken by the episode runner's per-step hook.

A frame is rendered every ``round(1 / (FPS * dt))`` control steps (``dt``: the env's control
period), starting after the first step, and the file is written at the matching frame rate
``1 / (every * dt)``, so the clip plays in real time at about :data:`FPS` frames per second.
Frames come from the env's default camera (``render_mode="rgb_array"``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np

from legged_envs.rollout import Policy, Trace, run_episode

__all__ = ["FPS", "VideoRecorder", "frame_interval", "record_video"]

#: target frame rate of every video (frames per second of simulated time)
FPS = 30.0


def frame_interval(dt: float, fps: float = FPS) -> int:
    """Control steps between two frames for a frame rate of about ``fps``."""
    return max(1, round(1.0 / (fps * dt)))


class VideoRecorder:
    """An ``on_step`` hook for :func:`legged_envs.rollout.run_episode` that collects frames
    for ``seconds`` of simulated time, then stops the episode."""

    def __init__(self, dt: float, seconds: float, fps: float = FPS):
        if seconds <= 0:
            raise ValueError(f"a video needs a positive length in seconds, got {seconds!r}")
        self.every = frame_interval(dt, fps)
        self.fps = 1.0 / (self.every * dt)
        self.n_steps = round(seconds / dt)
        self.frames: list[np.ndarray] = []

    def __call__(self, step: int, obs, action, reward, info, env: gym.Env) -> bool:
        if step % self.every == 0:
            self.frames.append(env.render())
        return step + 1 >= self.n_steps

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimsave(path, self.frames, fps=self.fps, macro_block_size=8)
        return path


def record_video(
    env: gym.Env,
    policy: Policy,
    path: str | Path,
    seconds: float,
    *,
    seed: int | None = 0,
    options: dict[str, Any] | None = None,
) -> Trace:
    """Play ``policy`` on ``env`` (made with ``render_mode="rgb_array"``) for up to ``seconds``
    and write the clip to ``path``; returns the episode's trace."""
    if env.render_mode != "rgb_array":
        raise ValueError(f"record_video needs an env made with render_mode='rgb_array', got {env.render_mode!r}")
    recorder = VideoRecorder(env.unwrapped.dt, seconds)
    trace = run_episode(env, policy, seed=seed, options=options, on_step=recorder)
    recorder.save(path)
    return trace
