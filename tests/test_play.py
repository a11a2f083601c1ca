"""legged-play (train/play.py): the keys and the command without a display, the one-line errors, and
the viewer itself under Xvfb.

The Xvfb test is skipped where ``xvfb-run`` is absent; on Debian or Ubuntu install it with
``apt-get install xvfb`` (the package ships ``xvfb-run``). It runs the console script in a
subprocess: the viewer opens, a scripted Up press changes the command, and the off-screen
screenshot at close shows the robot (rendered with ``MUJOCO_GL=egl`` unless the environment sets
another backend).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import legged_envs  # noqa: F401  (registers the ids)
from legged_envs.train import play
from legged_envs.train.play import KEYS, CommandKeys

ROOT = Path(__file__).resolve().parents[1]
GLFW_CODES = {"UP": 265, "DOWN": 264, "LEFT": 263, "RIGHT": 262, "SPACE": 32, "BACKSPACE": 259, "R": 82}


def keys_for(env_id: str, **env_kwargs) -> CommandKeys:
    base = gym.make(env_id, **env_kwargs).unwrapped
    return CommandKeys(base.command_names, base.command_range)


def press(keys: CommandKeys, *names: str) -> list[str | None]:
    return [keys.press(KEYS[name]) for name in names]


def test_the_key_codes_are_glfws():
    assert {name: KEYS[name] for name in GLFW_CODES} == GLFW_CODES
    assert (KEYS["ESCAPE"], KEYS["LEFT_BRACKET"], KEYS["RIGHT_BRACKET"]) == (256, 91, 93)


def test_up_and_down_change_the_forward_speed_from_the_middle_of_the_range():
    keys = keys_for("RaibertHopper-v0")
    assert keys.command.tolist() == [0.5]
    assert press(keys, "UP") == ["command"]
    assert keys.command.tolist() == [0.6]
    assert press(keys, "DOWN", "DOWN", "DOWN") == ["command"] * 3
    assert keys.command.tolist() == [0.3]


def test_the_command_is_clamped_to_the_range():
    keys = CommandKeys(("forward_speed",), [(0.0, 1.0)], [0.95])
    assert press(keys, "UP", "UP") == ["command", None]  # at the bound: nothing changes
    assert keys.command.tolist() == [1.0]
    keys = CommandKeys(("forward_speed",), [(0.0, 1.0)], [0.05])
    assert press(keys, "DOWN", "DOWN") == ["command", None]
    assert keys.command.tolist() == [0.0]


def test_an_id_without_a_sideways_command_ignores_left_and_right():
    keys = keys_for("RaibertHopper-v0")
    assert press(keys, "LEFT", "RIGHT", "LEFT_BRACKET", "RIGHT_BRACKET") == [None] * 4
    assert keys.command.tolist() == [0.5]
    assert not keys.has_key("LEFT")
    # the bound's sideways range is the one value 0: no keys either
    keys = keys_for("QuadBound-v0")
    assert press(keys, "LEFT", "RIGHT") == [None, None]
    assert keys.command[1] == 0.0


def test_left_and_right_change_the_sideways_speed_within_its_range():
    keys = keys_for("QuadTrot-v0")
    assert keys.command.tolist() == [0.75, 0.0]
    assert press(keys, "LEFT") == ["command"]
    assert keys.command.tolist() == [0.75, 0.1]
    assert press(keys, "RIGHT", "RIGHT") == ["command", "command"]
    assert keys.command.tolist() == [0.75, -0.1]
    for _ in range(10):
        keys.press(KEYS["RIGHT"])
    assert keys.command.tolist() == [0.75, -0.5]  # QuadTrot's lateral range is (-0.5, 0.5)
    assert press(keys, "LEFT_BRACKET") == [None]  # no yaw-rate command without turning=True


def test_the_brackets_change_the_yaw_rate_with_turning():
    keys = keys_for("QuadTrot-v0", turning=True)
    assert press(keys, "LEFT_BRACKET", "LEFT_BRACKET", "RIGHT_BRACKET") == ["command"] * 3
    assert keys.command.tolist() == [0.75, 0.0, 0.1]
    assert [line[0] for line in keys.help_lines()][:3] == ["Up / Down", "Left / Right", "[ / ]"]


def test_space_pauses_backspace_and_r_reset_escape_closes():
    keys = keys_for("QuadTrot-v0")
    before = keys.command.copy()
    assert press(keys, "SPACE") == ["pause"] and keys.paused
    assert press(keys, "SPACE") == ["pause"] and not keys.paused
    assert press(keys, "BACKSPACE", "R", "ESCAPE") == ["reset", "reset", "close"]
    assert keys.press(ord("Q")) is None  # any other key is left to the viewer
    np.testing.assert_array_equal(keys.command, before)


def test_a_script_is_key_presses_at_given_seconds():
    assert play.parse_script("2.0:SPACE, 1.0:up,3:[") == [(1.0, KEYS["UP"]), (2.0, KEYS["SPACE"]), (3.0, 91)]
    assert play.parse_script("") == []
    for bad in ("UP", "1.0:NOPE", "-1:UP", "x:UP"):
        with pytest.raises(ValueError, match="is not SECONDS:KEY"):
            play.parse_script(bad)


def test_the_overlay_shows_command_speed_gait_and_time():
    status = play.Status(np.array([1.2, 0.0]), np.array([1.18, 0.01]), "trot", 3.25, 2, True)
    labels, values = play.overlay(("forward_speed", "lateral_speed"), status)
    assert labels.splitlines() == [
        "command forward",
        "command sideways",
        "measured forward",
        "measured sideways",
        "gait",
        "time",
    ]
    assert values.splitlines()[0] == "+1.20 m/s" and "trot" in values and "PAUSED" in values


def one_stderr_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    return lines[0]


def test_without_a_display_it_says_so_in_one_line(monkeypatch, capsys):
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    viewer_imported = "mujoco.viewer" in sys.modules
    assert play.main(["--env", "RaibertHopper-v0"]) == 2
    assert one_stderr_line(capsys) == (
        "legged-play: error: no display (DISPLAY is not set): run on a desktop or under xvfb-run"
    )
    assert viewer_imported or "mujoco.viewer" not in sys.modules


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--env", "Nope-v0"], "unknown environment id 'Nope-v0'"),
        ([], "--env is required with --policy expert"),
        (["--env", "QuadTrot-v0", "--policy", "{tmp}"], "is neither 'expert' nor a run directory"),
        (["--env", "QuadTrot-v0", "--script", "1:NOPE"], "is not SECONDS:KEY"),
        (["--env", "QuadTrot-v0", "--seconds", "0"], "--seconds must be a positive number"),
    ],
)
def test_bad_arguments_are_one_line(argv, message, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert play.main(argv) == 2
    line = one_stderr_line(capsys)
    assert line.startswith("legged-play: error: ") and message in line


def legged_play() -> list[str]:
    script = Path(sys.executable).with_name("legged-play")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "legged_envs.train.play"]


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run: apt-get install xvfb")
def test_the_viewer_under_xvfb_takes_a_scripted_key_and_shows_the_robot(tmp_path):
    import imageio.v2 as imageio

    shot = tmp_path / "shot.png"
    command = [*legged_play(), "--env", "RaibertHopper-v0", "--seconds", "3", "--script", "1.0:UP"]
    command += ["--screenshot", str(shot), "--print-command"]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run(["xvfb-run", "-a", *command], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    result = json.loads(done.stdout.splitlines()[-1])
    assert result["keys_pressed"] == 1
    assert result["reset_command"] == [0.5]
    assert result["command"] == pytest.approx([0.6])
    assert result["sim_time"] > 0.5  # the env was stepped while the viewer was open
    pixels = imageio.imread(shot)
    assert pixels.shape == (240, 320, 3)
    assert pixels.std() > 10.0  # not a blank frame: floor, sky and the robot
