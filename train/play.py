"""Drive a robot of the suite from the keyboard in MuJoCo's viewer, the expert or a trained run acting.

Usage (console script ``legged-play``)::

    legged-play --env QuadTrot-v0                      # the expert; Up/Down, Left/Right change the command
    legged-play --env QuadTrot-v0 --turning            # adds the yaw-rate command ([ and ])
    legged-play --env RaibertHopper-v0 --policy runs/RaibertHopper-v0-ppo-residual-seed0

The viewer is MuJoCo's passive viewer (:func:`mujoco.viewer.launch_passive`) on the environment's
own model and data; the Gymnasium environment is stepped at real time (one control period,
``env.unwrapped.dt``, per step) and the viewer synced after each step. Keys:

========================  ====================================================================
Up / Down                 forward speed (the command's first component) +- 0.1 m/s
Left / Right              sideways speed +- 0.1 m/s (left positive), where the env has one
``[`` / ``]``             yaw rate +- 0.1 rad/s (turning left positive), with ``turning=True``
Space                     pause / go on
Backspace or R            reset the episode (the command stays)
Escape                    close
========================  ====================================================================

The command is clamped to the environment's ``command_range`` and set with its ``set_command``
(fixed: never resampled); a component whose range is a single value (the bound's sideways speed)
has no keys. Each episode starts at the current command (the first at the middle of the range)
and ends on a fall, not at the registered time limit. The command, the measured speed
(``info["tracked_velocity"]``), the gait (``QuadRun-v0``), the time and the keys are drawn on the
viewer (``Handle.set_texts``, from a thread of its own; printed once a second where a MuJoCo
lacks it). The viewer's own shortcuts stay: its Backspace, which resets the simulator's data
itself, is followed by the environment's reset; its ``[`` and ``]``, which switch to the model's
cameras, are undone; its R also toggles reflections, and its letter keys its rendering flags.

For scripted runs (the tests, under ``xvfb-run``): ``--script "1.0:UP,2.0:SPACE"`` presses keys at
those seconds through the same handler as the keyboard, ``--seconds`` closes the viewer after
that long, ``--screenshot shot.png`` renders the last frame off-screen (``mujoco.Renderer``, with
``MUJOCO_GL=egl`` unless set) from the model's tracking camera and ``--print-command`` prints the
reset and final commands as one JSON line. Without a display it says so in one line (exit 2).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import re
import sys
import threading
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

# the viewer uses its own GLFW window; the off-screen screenshot needs a headless context
if sys.platform == "linux":
    os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np

import legged_envs
from legged_envs import baselines
from legged_envs.base import TRACKING_CAMERA
from legged_envs.train.usage import DefaultsHelpFormatter, UsageError, report, require_train_extra

PROG = "legged-play"
#: change of the speed commands (m/s) and of the yaw-rate command (rad/s) per key press
SPEED_STEP = 0.1
YAW_RATE_STEP = 0.1
#: the command components the arrow keys and brackets drive, by name (forward is always the first)
SIDEWAYS = "lateral_speed"
YAW_RATE = "yaw_rate"
#: GLFW's key codes (what mujoco.viewer passes to key_callback), numbered as GLFW numbers them
_GLFW_NUMBERS = {
    "SPACE": 32,
    "R": 82,
    "LEFT_BRACKET": 91,
    "RIGHT_BRACKET": 93,
    "ESCAPE": 256,
    "BACKSPACE": 259,
    "RIGHT": 262,
    "LEFT": 263,
    "DOWN": 264,
    "UP": 265,
}


def _key_codes() -> dict[str, int]:
    """The key codes from the ``glfw`` package where it imports (it ships with mujoco), else GLFW's numbers."""
    try:
        import glfw
    except Exception:  # no glfw package or no library to load: the numbers are GLFW's ABI
        return dict(_GLFW_NUMBERS)
    return {name: int(getattr(glfw, f"KEY_{name}", number)) for name, number in _GLFW_NUMBERS.items()}


KEYS = _key_codes()
#: the names --script accepts for each key (upper case), beside the names of KEYS
KEY_ALIASES = {"ESC": "ESCAPE", "[": "LEFT_BRACKET", "]": "RIGHT_BRACKET"}


class CommandKeys:
    """What a key press does to the command and the run: pure, no viewer (unit-tested alone).

    ``press(keycode)`` returns ``"command"`` when the command changed (read :attr:`command`),
    ``"pause"`` when the pause toggled (read :attr:`paused`), ``"reset"``, ``"close"``, or ``None``
    for a key it does not handle (one the env has no command for, or a command already at its
    bound: clamped to ``command_range``).
    """

    def __init__(
        self,
        command_names: Sequence[str],
        command_range: Any,
        command: Any = None,
        *,
        speed_step: float = SPEED_STEP,
        yaw_rate_step: float = YAW_RATE_STEP,
    ):
        self.names = tuple(command_names)
        self.range = np.asarray(command_range, dtype=np.float64).reshape(len(self.names), 2)
        start = self.range.mean(axis=1) if command is None else np.asarray(command, dtype=np.float64)
        self.command = np.clip(start, self.range[:, 0], self.range[:, 1])
        self.paused = False
        # keycode -> (component, change); a component with a one-value range has no keys
        self._moves: dict[int, tuple[int, float]] = {}
        self._add_keys(0, "UP", "DOWN", speed_step)
        if SIDEWAYS in self.names:
            self._add_keys(self.names.index(SIDEWAYS), "LEFT", "RIGHT", speed_step)
        if YAW_RATE in self.names:
            self._add_keys(self.names.index(YAW_RATE), "LEFT_BRACKET", "RIGHT_BRACKET", yaw_rate_step)
        self._actions = {KEYS["SPACE"]: "pause", KEYS["BACKSPACE"]: "reset", KEYS["R"]: "reset"}
        self._actions[KEYS["ESCAPE"]] = "close"

    def _add_keys(self, index: int, up: str, down: str, step: float) -> None:
        low, high = self.range[index]
        if high > low:
            self._moves[KEYS[up]] = (index, step)
            self._moves[KEYS[down]] = (index, -step)

    def has_key(self, name: str) -> bool:
        """Whether the key called ``name`` (a name of :data:`KEYS`) does something here."""
        code = KEYS[name]
        return code in self._moves or code in self._actions

    def press(self, keycode: int) -> str | None:
        if keycode in self._moves:
            index, change = self._moves[keycode]
            low, high = self.range[index]
            value = round(min(max(self.command[index] + change, low), high), 6)
            if value == self.command[index]:
                return None
            self.command = self.command.copy()
            self.command[index] = value
            return "command"
        action = self._actions.get(keycode)
        if action == "pause":
            self.paused = not self.paused
        return action

    def help_lines(self) -> list[tuple[str, str]]:
        """(keys, what they do) of every key this env has."""
        lines = [("Up / Down", f"forward speed +-{SPEED_STEP:g} m/s")]
        if self.has_key("LEFT"):
            lines.append(("Left / Right", f"sideways speed +-{SPEED_STEP:g} m/s"))
        if self.has_key("LEFT_BRACKET"):
            lines.append(("[ / ]", f"yaw rate +-{YAW_RATE_STEP:g} rad/s"))
        lines += [("Space", "pause"), ("Backspace / R", "reset"), ("Esc", "close")]
        return lines


# ----------------------------------------------------------------------------- the command line
def parse_script(text: str) -> list[tuple[float, int]]:
    """``"1.0:UP,2.0:SPACE"`` as ``[(1.0, keycode), (2.0, keycode)]``, in time order."""
    events = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        at, sep, name = item.partition(":")
        key = KEY_ALIASES.get(name.strip().upper(), name.strip().upper())
        try:
            seconds = float(at)
        except ValueError:
            seconds = math.nan
        if not sep or key not in KEYS or not math.isfinite(seconds) or seconds < 0:
            raise ValueError(
                f"--script item {item!r} is not SECONDS:KEY with SECONDS >= 0 and KEY one of "
                f"{', '.join([*KEYS, '[', ']', 'ESC'])}"
            )
        events.append((seconds, KEYS[key]))
    return sorted(events, key=lambda event: event[0])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG, description=__doc__.split("\n\n")[0], formatter_class=DefaultsHelpFormatter
    )
    ids = ", ".join(legged_envs.ENV_IDS)
    parser.add_argument("--env", help=f"environment id, one of {ids} (with a run: the run's own if omitted)")
    parser.add_argument(
        "--policy",
        default="expert",
        help="'expert' (the env's expert controller) or the run directory of a legged-train run (its best model)",
    )
    parser.add_argument("--which", choices=("best", "final", "latest"), default="best", help="the run's model")
    parser.add_argument("--turning", action="store_true", help="the quadruped's yaw-rate command (turning=True)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--seconds", type=float, help="close the viewer after this long (default: when closed)")
    parser.add_argument("--script", default="", help='key presses at given seconds, e.g. "1.0:UP,2.0:SPACE"')
    parser.add_argument("--screenshot", type=Path, help="write the last frame as a PNG at close (off-screen render)")
    parser.add_argument(
        "--print-command", action="store_true", help="print the reset and the final command as one JSON line at close"
    )
    return parser


def parse_args(argv=None) -> argparse.Namespace:
    """The arguments, checked: a wrong value is a one-line :class:`UsageError`."""
    args = build_parser().parse_args(argv)
    if args.env is not None and args.env not in legged_envs.ENV_IDS:
        raise UsageError(f"unknown environment id {args.env!r}; registered: {', '.join(legged_envs.ENV_IDS)}")
    if args.env is None and args.policy == "expert":
        raise UsageError("--env is required with --policy expert")
    if args.seconds is not None and not (math.isfinite(args.seconds) and args.seconds > 0):
        raise UsageError(f"--seconds must be a positive number, got {args.seconds!r}")
    try:
        args.script = parse_script(args.script)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.policy != "expert":
        require_train_extra(PROG)
        from legged_envs.train.runs import is_run_dir

        if not is_run_dir(args.policy):
            raise UsageError(f"--policy {args.policy!r} is neither 'expert' nor a run directory (no config.yml)")
    return args


def check_display() -> None:
    """A one-line :class:`UsageError` on Linux without a display (GLFW would abort the interpreter)."""
    if sys.platform == "linux" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("no display (DISPLAY is not set): run on a desktop or under xvfb-run")


def check_display_opens() -> None:
    """A one-line :class:`UsageError` if GLFW cannot open the display (a DISPLAY with no server
    behind it): the viewer's thread would print MuJoCo's error and end the process."""
    try:
        import glfw
    except Exception as exc:  # no glfw package, or no GLFW library to load
        raise UsageError(f"the viewer needs GLFW, which does not load here: {exc}") from None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        opened = glfw.init()
    if not opened:
        # pyglfw's warnings read "(65550) b'X11: Failed to open display :1'"
        why = "; ".join(re.sub(r"^\(\d+\) b?'(.*)'$", r"\1", str(w.message)) for w in caught) or "glfwInit failed"
        where = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or "the display"
        raise UsageError(f"cannot open the display {where} ({why}): run on a desktop or under xvfb-run")
    glfw.terminate()  # the viewer's thread initializes GLFW again, for itself


# --------------------------------------------------------------------------------- the policy
class ExpertActor:
    """The env's expert, behind the actor interface of :class:`legged_envs.train.dataset.RunActor`."""

    def __init__(self):
        self.expert = None

    def wrap(self, env: gym.Env) -> gym.Env:
        self.expert = baselines.make_expert(env)
        return env

    def reset(self, seed: int | None) -> None:
        self.expert.reset()

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.expert.act(obs)

    def description(self) -> str:
        return "the expert"


def make_actor(args: argparse.Namespace):
    """``(env_id, env_kwargs, actor)``; a run is loaded as legged-dataset loads one (its
    normalization, its residual wrapper, deterministic actions)."""
    if args.policy == "expert":
        return args.env, {}, ExpertActor()
    run_dir = Path(args.policy)
    from legged_envs.train.dataset import RunActor
    from legged_envs.train.runs import read_config

    env_id = args.env or read_config(run_dir)["env_id"]
    actor = RunActor(run_dir, args.which, env_id)
    return env_id, actor.env_kwargs, actor


def make_env(env_id: str, env_kwargs: dict[str, Any], turning: bool) -> gym.Env:
    """The env without the registered time limit (an episode ends on a fall, or a reset)."""
    kwargs = dict(env_kwargs)
    if turning:
        kwargs["turning"] = True
    spec = replace(gym.spec(env_id), max_episode_steps=None)
    try:
        return gym.make(spec, **kwargs)
    except TypeError as exc:
        if turning and "turning" in str(exc):
            raise UsageError(
                f"--turning: {env_id} has no yaw-rate command (QuadTrot-v0, QuadPace-v0 and QuadBound-v0 have)"
            ) from None
        raise


# -------------------------------------------------------------------------------- the viewer
@dataclass
class Status:
    """What the overlay shows."""

    command: np.ndarray
    tracked: np.ndarray
    gait: str | None
    time: float
    episode: int
    paused: bool
    last_end: str | None = None


def _units(name: str) -> str:
    return "rad/s" if name == YAW_RATE else "m/s"


def _short(name: str) -> str:
    return {"forward_speed": "forward", SIDEWAYS: "sideways", YAW_RATE: "yaw rate"}.get(name, name)


def overlay(names: Sequence[str], status: Status) -> tuple[str, str]:
    """The two columns (labels, values) of the status overlay."""
    rows = []
    for i, name in enumerate(names):
        rows.append((f"command {_short(name)}", f"{status.command[i]:+.2f} {_units(name)}"))
    for i, name in enumerate(names):
        rows.append((f"measured {_short(name)}", f"{status.tracked[i]:+.2f} {_units(name)}"))
    if status.gait is not None:
        rows.append(("gait", status.gait))
    rows.append(("time", f"{status.time:.1f} s (episode {status.episode})" + ("  PAUSED" if status.paused else "")))
    if status.last_end:
        rows.append(("last episode", status.last_end))
    return "\n".join(label for label, _ in rows), "\n".join(value for _, value in rows)


def terminal_line(names: Sequence[str], status: Status) -> str:
    values = zip(names, status.command, status.tracked, strict=True)
    parts = [f"{_short(n)} {c:+.2f}/{v:+.2f} {_units(n)}" for n, c, v in values]
    gait = f"  gait {status.gait}" if status.gait is not None else ""
    paused = "  PAUSED" if status.paused else ""
    return f"t={status.time:6.1f} s  command/measured: {', '.join(parts)}{gait}{paused}"


class Camera:
    """The viewer's camera on the robot, from the side, following it (the body of the model's
    ``side`` camera); :meth:`restore` puts back the view last seen following it."""

    def __init__(self, viewer, model):
        import mujoco

        self.viewer = viewer
        self.tracking = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, TRACKING_CAMERA)
        body = int(model.cam_bodyid[cam_id]) if cam_id >= 0 else 1
        distance = float(np.linalg.norm(model.cam_pos[cam_id])) if cam_id >= 0 else 4.0
        self.view = (body, distance, 90.0, -10.0)
        self.restore()

    def remember(self) -> None:
        cam = self.viewer.cam
        if cam.type == self.tracking:
            self.view = (int(cam.trackbodyid), float(cam.distance), float(cam.azimuth), float(cam.elevation))

    def restore(self) -> None:
        with self.viewer.lock():
            cam = self.viewer.cam
            cam.type = self.tracking
            cam.trackbodyid, cam.distance, cam.azimuth, cam.elevation = self.view


def screenshot(model, data, path: Path) -> None:
    """Render ``data`` off-screen from the model's tracking camera into a PNG (320 x 240)."""
    import imageio.v2 as imageio
    import mujoco

    renderer = mujoco.Renderer(model, 240, 320)
    try:
        renderer.update_scene(data, camera=TRACKING_CAMERA)
        pixels = renderer.render()
    finally:
        renderer.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(path, pixels)


class TextOverlay:
    """Draws the latest texts on the viewer from a thread of its own: ``Handle.set_texts`` waits for
    the viewer's next frame (half a second under Xvfb's software OpenGL), which the real-time loop
    must not wait for. :meth:`show` only hands the texts over."""

    def __init__(self, viewer):
        self.viewer = viewer
        self._texts = None
        self._ready = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="legged-play-texts", daemon=True)
        self._thread.start()

    def show(self, texts: list[tuple[Any, Any, str, str]]) -> None:
        with self._ready:
            self._texts = texts
            self._ready.notify()

    def _run(self) -> None:
        while True:
            with self._ready:
                self._ready.wait_for(lambda: self._texts is not None or self._closed)
                if self._closed:
                    return
                texts, self._texts = self._texts, None
            self.viewer.set_texts(texts)

    def stop(self) -> None:
        """No more texts (call before closing the viewer)."""
        with self._ready:
            self._closed = True
            self._ready.notify()

    def join(self) -> None:
        """Wait for a ``set_texts`` in progress (call after closing the viewer)."""
        self._thread.join(timeout=5.0)


def open_viewer(viewer_module, base, presses: queue.SimpleQueue):
    """``(viewer, its threads, text overlay or None)``: MuJoCo's passive viewer of ``base``, its key
    presses into ``presses``."""
    before = set(threading.enumerate())
    try:
        viewer = viewer_module.launch_passive(
            base.model, base.data, key_callback=presses.put, show_left_ui=False, show_right_ui=False
        )
    except RuntimeError as exc:  # macOS outside mjpython, a GLFW window that cannot open
        raise UsageError(f"the viewer did not open: {exc}") from None
    viewer_threads = [t for t in threading.enumerate() if t not in before]
    texts = TextOverlay(viewer) if hasattr(viewer, "set_texts") else None
    if texts is None:
        print(f"{PROG}: this MuJoCo's viewer has no text overlay: the status is printed once a second", flush=True)
    return viewer, viewer_threads, texts


def close_viewer(viewer, viewer_threads: list[threading.Thread], texts) -> None:
    """Close the viewer of :func:`open_viewer`, its overlay and threads."""
    if texts is not None:
        texts.stop()
    viewer.close()
    if texts is not None:
        texts.join()
    for thread in viewer_threads:  # its GLFW teardown must end before the interpreter's
        thread.join(timeout=10.0)


class PlayLoop:
    """The viewer's real-time loop over one env: the keys pressed (the viewer's and a ``--script``'s),
    one env step per control period, the episode started again on a fall or a reset (the
    environment's or the viewer's own), and the status on the overlay (printed once a second where
    the viewer has none)."""

    def __init__(self, env: gym.Env, actor, keys: CommandKeys, seed: int | None):
        self.env, self.actor, self.keys = env, actor, keys
        self.base = env.unwrapped
        self.pressed = 0
        self.obs, self.info = self._reset(seed)
        info = self.info
        self.status = Status(keys.command, np.asarray(info["tracked_velocity"]), info.get("gait"), 0.0, 1, False)
        key_help = keys.help_lines()
        self.help_texts = ("\n".join(k for k, _ in key_help), "\n".join(v for _, v in key_help))
        self.last_print = self.last_text = self.last_reset = -math.inf

    def _reset(self, seed: int | None):
        obs, info = self.env.reset(seed=seed, options={"command": self.keys.command})
        self.actor.reset(seed)
        return obs, info

    def _new_episode(self, now: float, counted: bool = True) -> None:
        self.obs, self.info = self._reset(None)
        self.status.episode += int(counted)
        self.last_reset = now

    def run(self, viewer, texts, presses: queue.SimpleQueue, script: list[tuple[float, int]], seconds) -> None:
        """Until the viewer closes, Escape, or ``seconds`` of wall time."""
        camera = Camera(viewer, self.base.model)
        start = next_step = self.last_reset = time.perf_counter()
        while viewer.is_running():
            now = time.perf_counter()
            if seconds is not None and now - start >= seconds:
                break
            while script and script[0][0] <= now - start:
                presses.put(script.pop(0)[1])
            if self._take_presses(viewer, camera, presses, now):
                break
            self._step(now)
            self._show(texts, now)
            camera.remember()
            viewer.sync()
            if self.base.data.time < self.status.time - 1e-9:
                # the viewer reset the data itself (its Backspace, after our reset): start the episode again
                self._new_episode(now, counted=now - self.last_reset > 0.5)
                viewer.sync()
            # real time: one control period per step; a schedule fallen far behind starts again
            next_step = max(next_step + self.base.dt, time.perf_counter() - 0.1)
            time.sleep(max(0.0, next_step - time.perf_counter()))

    def _take_presses(self, viewer, camera: Camera, presses: queue.SimpleQueue, now: float) -> bool:
        """Act on the keys pressed since the last step; whether one asked to close."""
        close = False
        while not presses.empty():
            code = presses.get()
            self.pressed += 1
            event = self.keys.press(code)
            if code in (KEYS["LEFT_BRACKET"], KEYS["RIGHT_BRACKET"]):  # the viewer's own [ and ]: undo
                camera.restore()
            if event == "command":
                self.base.set_command(self.keys.command)
            elif event == "reset":
                viewer.sync()  # the viewer's own Backspace resets the data at a sync: before ours
                self._new_episode(now)
            close |= event == "close"
        return close

    def _step(self, now: float) -> None:
        status = self.status
        status.paused = self.keys.paused
        if not self.keys.paused:
            self.obs, _, terminated, _, self.info = self.env.step(self.actor.act(self.obs))
            if terminated:
                status.last_end = f"{self.info.get('termination_reason', 'ended')} at {self.base.data.time:.1f} s"
                self._new_episode(now)
        status.command = self.keys.command
        status.tracked = np.asarray(self.info["tracked_velocity"])
        status.gait = self.info.get("gait")
        status.time = float(self.base.data.time)

    def _show(self, texts, now: float) -> None:
        import mujoco

        names = self.base.command_names
        if texts is not None and now - self.last_text >= 0.05:
            font, grid = mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos
            texts.show(
                [
                    (font, grid.mjGRID_TOPLEFT, *overlay(names, self.status)),
                    (font, grid.mjGRID_BOTTOMLEFT, *self.help_texts),
                ]
            )
            self.last_text = now
        elif texts is None and now - self.last_print >= 1.0:
            print(terminal_line(names, self.status), flush=True)
            self.last_print = now


def play(args: argparse.Namespace) -> dict[str, Any]:
    """Open the viewer on ``args``' env and policy and run :class:`PlayLoop`; what was played."""
    env_id, env_kwargs, actor = make_actor(args)
    env = actor.wrap(make_env(env_id, env_kwargs, args.turning))
    base = env.unwrapped
    keys = CommandKeys(base.command_names, base.command_range)
    reset_command = keys.command.copy()
    loop = PlayLoop(env, actor, keys, args.seed)
    check_display_opens()
    import mujoco.viewer  # only now: GLFW needs the display checked above

    presses: queue.SimpleQueue[int] = queue.SimpleQueue()
    viewer, viewer_threads, texts = open_viewer(mujoco.viewer, base, presses)
    start = time.perf_counter()
    try:
        loop.run(viewer, texts, presses, list(args.script), args.seconds)
    finally:
        played = time.perf_counter() - start
        close_viewer(viewer, viewer_threads, texts)
    if args.screenshot is not None:
        screenshot(base.model, base.data, args.screenshot)
    result = play_record(env_id, actor, base, reset_command, keys.command, loop.pressed, played)
    env.close()
    return result


def play_record(env_id: str, actor, base, reset_command, command, pressed: int, played: float) -> dict[str, Any]:
    """What :func:`play` returns: the env, the policy, the commands, the keys pressed, the times."""
    return {
        "env": env_id,
        "policy": actor.description(),
        "command_names": list(base.command_names),
        "reset_command": reset_command.tolist(),
        "command": command.tolist(),
        "keys_pressed": pressed,
        "seconds": round(played, 3),
        "sim_time": round(float(base.data.time), 3),
    }


def main(argv=None) -> int:
    try:
        args = parse_args(argv)
        check_display()
        result = play(args)
    except UsageError as exc:
        return report(PROG, exc)
    if args.print_command:
        print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
