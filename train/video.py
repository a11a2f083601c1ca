"""The one video recorder of the suite: frames taken by the episode runner's per-step hook.

A frame is rendered every ``round(1 / (FPS * dt))`` control steps (``dt``: the env's control
period), starting after the first step, and the file is written at the matching frame rate
``1 / (every * dt)``, so the clip plays in real time at about :data:`FPS` frames per second.
Frames come from the env's default camera (``render_mode="rgb_array"``), at :data:`VIDEO_SIZE`
(the models' offscreen buffers are 640x480), each with the time, the command and the measured
speed (``info["tracked_velocity"]``) written in its top-left corner (:func:`overlay`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from legged_envs.rollout import Policy, Trace, run_episode

__all__ = ["FPS", "VIDEO_SIZE", "VideoRecorder", "frame_interval", "overlay", "overlay_lines", "record_video"]

#: target frame rate of every video (frames per second of simulated time)
FPS = 30.0
#: (width, height) of every video, in pixels: the models' offscreen buffer (``<global offwidth>``)
VIDEO_SIZE = (640, 480)
#: text height of the overlay, in pixels
FONT_SIZE = 16


def _numbers(values) -> str:
    return ", ".join(f"{v:+.2f}" for v in np.atleast_1d(np.asarray(values, dtype=float)))


def overlay_lines(time: float, info: dict[str, Any], command_names: tuple[str, ...] = ()) -> list[str]:
    """The overlay's text: the simulated time, the command and the measured (tracked) speed."""
    lines = [f"t = {time:5.2f} s"]
    names = f" ({', '.join(command_names)})" if command_names else ""
    if "command" in info:
        lines.append(f"command{names}: {_numbers(info['command'])}")
    if "tracked_velocity" in info:
        lines.append(f"measured speed: {_numbers(info['tracked_velocity'])}")
    return lines


def overlay(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """``frame`` (H x W x 3, uint8) with ``lines`` written in white on a dark box, top left."""
    image = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(image, "RGBA")
    font = ImageFont.load_default(size=FONT_SIZE)
    step = FONT_SIZE + 4
    width = max(draw.textlength(line, font=font) for line in lines)
    draw.rectangle((4, 4, 14 + width, 10 + step * len(lines)), fill=(0, 0, 0, 160))
    for i, line in enumerate(lines):
        draw.text((9, 7 + step * i), line, fill=(255, 255, 255, 255), font=font)
    return np.asarray(image)


def frame_interval(dt: float, fps: float = FPS) -> int:
    """Control steps between two frames for a frame rate of about ``fps``."""
    return max(1, round(1.0 / (fps * dt)))


class VideoRecorder:
    """An ``on_step`` hook for :func:`legged_envs.rollout.run_episode` that collects frames
    for ``seconds`` of simulated time, then stops the episode; ``text`` writes the time, the
    command and the measured speed on each frame (:func:`overlay`)."""

    def __init__(self, dt: float, seconds: float, fps: float = FPS, *, text: bool = True):
        if seconds <= 0:
            raise ValueError(f"a video needs a positive length in seconds, got {seconds!r}")
        self.every = frame_interval(dt, fps)
        self.fps = 1.0 / (self.every * dt)
        self.n_steps = round(seconds / dt)
        self.dt = dt
        self.text = text
        self.frames: list[np.ndarray] = []

    def __call__(self, step: int, obs, action, reward, info, env: gym.Env) -> bool:
        if step % self.every == 0:
            frame = env.render()
            if self.text:
                names = tuple(getattr(env.unwrapped, "command_names", ()))
                frame = overlay(frame, overlay_lines((step + 1) * self.dt, info, names))
            self.frames.append(frame)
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
    text: bool = True,
    fps: float = FPS,
) -> Trace:
    """Play ``policy`` on ``env`` (made with ``render_mode="rgb_array"``, e.g. at
    :data:`VIDEO_SIZE`) for up to ``seconds`` and write the clip to ``path``, with the overlay
    unless ``text`` is false, at about ``fps`` frames per second; returns the episode's trace."""
    if env.render_mode != "rgb_array":
        raise ValueError(f"record_video needs an env made with render_mode='rgb_array', got {env.render_mode!r}")
    recorder = VideoRecorder(env.unwrapped.dt, seconds, fps, text=text)
    trace = run_episode(env, policy, seed=seed, options=options, on_step=recorder)
    recorder.save(path)
    return trace
