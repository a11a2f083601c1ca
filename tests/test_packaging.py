"""The wheel carries the models and data files, so `pip install .` gives a working install."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym

import legged_envs

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_contains_every_model_and_data_file(tmp_path):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("legged_envs-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for xml in (ROOT / "assets").glob("*.xml"):
        assert f"legged_envs/assets/{xml.name}" in names
    for data in (ROOT / "baselines" / "data").glob("*.json"):
        assert f"baselines/data/{data.name}" in names
    for hyperparams in (ROOT / "train" / "hyperparams").glob("*.yml"):
        assert f"train/hyperparams/{hyperparams.name}" in names


def test_every_environment_loads_its_packaged_model():
    for env_id in legged_envs.ENV_IDS:
        path = Path(gym.make(env_id).unwrapped.fullpath)
        assert path.is_file() and path.parent.name == "assets"
