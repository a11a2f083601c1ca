"""The built wheel is the install a user gets.

It carries every file of the package folders (modules, models, data), and in a fresh venv with
the core install only (no extras: no SB3, no torch) every module of ``legged_envs`` but
training (``legged_envs.train``, which needs the ``train`` extra) imports, every expert runs, and
``legged-evaluate`` writes its report, gait plot
and video. The wheel is built from a clean copy of the sources with build isolation, as
``pip install .`` builds it, so stale ``build/`` output cannot hide a missing package.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import pytest

import legged_envs

ROOT = Path(__file__).resolve().parents[1]

#: source folder -> where it installs in the wheel (pyproject.toml maps assets/ to legged_envs/assets)
PACKAGE_FOLDERS = {
    "legged_envs": "legged_envs",
    "assets": "legged_envs/assets",
    "baselines": "legged_envs/baselines",
    "train": "legged_envs/train",
}
BUILD_FILES = ("pyproject.toml", "README.md", "LICENSE")
IGNORED = shutil.ignore_patterns("__pycache__", "*.pyc")

# One worker builds the wheel and the venv once for every test of this module.
pytestmark = pytest.mark.xdist_group("packaging")


def source_files() -> dict[str, Path]:
    """Every file of the package folders, keyed by its path inside the wheel."""
    files = {}
    for folder, installed in PACKAGE_FOLDERS.items():
        for path in (ROOT / folder).rglob("*"):
            if path.is_file() and "__pycache__" not in path.parts:
                files[f"{installed}/{path.relative_to(ROOT / folder).as_posix()}"] = path
    return files


def run(*command: str | Path, **kwargs) -> subprocess.CompletedProcess:
    """Run ``command``; on failure, fail the test with its output."""
    result = subprocess.run([str(part) for part in command], capture_output=True, text=True, **kwargs)
    if result.returncode != 0:
        pytest.fail(f"{' '.join(map(str, command))} exited {result.returncode}:\n{result.stdout}\n{result.stderr}")
    return result


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    source = tmp_path_factory.mktemp("source")
    for name in BUILD_FILES:
        shutil.copy2(ROOT / name, source / name)
    for folder in PACKAGE_FOLDERS:
        shutil.copytree(ROOT / folder, source / folder, ignore=IGNORED)
    out = tmp_path_factory.mktemp("wheel")
    run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", out, source)
    (built,) = out.glob("legged_envs-*.whl")
    return built


def fresh_venv(folder: Path, requirement: str) -> tuple[Path, dict[str, str]]:
    """A fresh venv in ``folder`` with ``requirement`` (the built wheel, with extras or not); returns
    its bin folder and an environment in which nothing of the source tree is importable."""
    run(sys.executable, "-m", "venv", folder)
    bin_dir = folder / "bin"
    run(bin_dir / "python", "-m", "pip", "install", "-q", "--no-compile", requirement)
    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MUJOCO_GL"] = os.environ.get("MUJOCO_GL", "egl")
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    return bin_dir, env


@pytest.fixture(scope="module")
def core_venv(wheel, tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """The built wheel with its core dependencies only."""
    return fresh_venv(tmp_path_factory.mktemp("venv"), str(wheel))


@pytest.fixture(scope="module")
def reports_venv(wheel, tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """The built wheel with its ``reports`` extra (what legged-evaluate needs)."""
    return fresh_venv(tmp_path_factory.mktemp("venv-reports"), f"{wheel}[reports]")


def test_wheel_carries_every_file_of_the_package_folders(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = sorted(set(source_files()) - names)
    assert not missing, f"the wheel lacks {missing}; list the package or its data in pyproject.toml"


def test_wheel_metadata(wheel):
    with zipfile.ZipFile(wheel) as archive:
        metadata = archive.read(f"legged_envs-{legged_envs.__version__}.dist-info/METADATA").decode()
        names = archive.namelist()
    assert f"Version: {legged_envs.__version__}" in metadata.splitlines()
    assert "License-Expression: MIT" in metadata.splitlines()
    assert f"legged_envs-{legged_envs.__version__}.dist-info/licenses/LICENSE" in names


CORE_SCRIPT = """
import importlib, importlib.util, pkgutil, sys
from pathlib import Path
import gymnasium as gym
import legged_envs
from legged_envs import baselines

site = Path(sys.prefix).resolve()
assert Path(legged_envs.__file__).resolve().is_relative_to(site), legged_envs.__file__
for name in ("stable_baselines3", "sb3_contrib", "torch"):
    assert importlib.util.find_spec(name) is None, f"{name} is in the core install"
# the core install is gymnasium (with imageio, its MuJoCo extra), mujoco and numpy: the `reports`
# extra's other packages are absent, and every module but training and the studies
# (legged_envs.train) imports without them: the experts' package holds no study and no design tool
REPORTS_EXTRA = {"scipy", "matplotlib", "imageio_ffmpeg", "tqdm", "yaml"}
for name in REPORTS_EXTRA:
    assert importlib.util.find_spec(name) is None, f"{name} is in the core install"
for module in pkgutil.walk_packages(legged_envs.__path__, "legged_envs."):
    if module.name.startswith("legged_envs.train"):  # training and the studies: the `train`, `reports` extras
        continue
    importlib.import_module(module.name)
experts = set()
for env_id in legged_envs.ENV_IDS:
    env = gym.make(env_id)
    expert = baselines.make_expert(env)
    experts.add(type(env.unwrapped).__name__)
    obs, _ = env.reset(seed=0)
    expert.reset()
    for _ in range(STEPS):
        obs, reward, terminated, truncated, _ = env.step(expert.act(obs))
        if terminated or truncated:
            obs, _ = env.reset()
            expert.reset()
    env.close()
assert experts == set(baselines.EXPERTS), (experts, set(baselines.EXPERTS))
print("ok")
"""


def test_core_install_imports_and_runs_every_expert(core_venv, tmp_path):
    bin_dir, env = core_venv
    result = run(bin_dir / "python", "-c", CORE_SCRIPT.replace("STEPS", "300"), cwd=tmp_path, env=env)
    assert result.stdout.strip() == "ok"


def test_core_dependencies_are_gymnasium_mujoco_and_numpy():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    names = {dep.split(">")[0].split("=")[0].split("<")[0].strip() for dep in project["dependencies"]}
    assert names == {"gymnasium[mujoco]", "mujoco", "numpy"}
    assert {"reports", "train", "video"} <= set(project["optional-dependencies"])


def test_legged_evaluate_from_the_wheel(reports_venv, tmp_path):
    bin_dir, env = reports_venv
    out = tmp_path / "experts"
    env_id = "RaibertHopper-v0"
    run(
        bin_dir / "legged-evaluate",
        *("--env", env_id, "--seeds", "0", "--commands", "1", "--seconds", "6", "--video-seconds", "0.5"),
        *("--output", out),
        cwd=tmp_path,
        env=env,
    )
    assert env_id in (out / "report.md").read_text()
    assert env_id in json.dumps(json.loads((out / "results.json").read_text()))
    plots = [path for path in out.rglob("*.png") if env_id in path.name]
    assert plots and all(path.stat().st_size > 0 for path in plots), "no gait plot"
    (video,) = [path for path in out.rglob("*.mp4") if env_id in path.name]
    count = "import sys, imageio.v3 as iio; print(sum(1 for _ in iio.imiter(sys.argv[1])))"
    assert int(run(bin_dir / "python", "-c", count, video, cwd=tmp_path, env=env).stdout) > 0


def test_every_environment_loads_its_packaged_model():
    for env_id in legged_envs.ENV_IDS:
        path = Path(gym.make(env_id).unwrapped.fullpath)
        assert path.is_file() and path.parent.name == "assets"


def test_packaged_task_data_name_the_command_that_made_them():
    """The data files next to the models (QuadRun-v0's default schedule, RABBIT's launch states)
    are what the environments load, and each names the command that measured or wrote it."""
    from legged_envs.quadruped import QUAD_RUN_GAIT_SCHEDULE, QUAD_RUN_TOP_SPEED, load_default_schedule

    schedule, top, hysteresis = load_default_schedule()
    assert (schedule, top) == (QUAD_RUN_GAIT_SCHEDULE, QUAD_RUN_TOP_SPEED)
    assert gym.make("QuadRun-v0").unwrapped.design_constants["gait_hysteresis"] == hysteresis
    assets = Path(legged_envs.__file__).parent / "assets"
    if not assets.is_dir():  # the editable install maps legged_envs.assets onto the checkout's assets/
        assets = Path(gym.make("QuadRun-v0").unwrapped.fullpath).parent
    data = json.loads((assets / "quadruped_gait_schedule.json").read_text())
    for figure in ("schedule", "top_speed", "hysteresis"):
        command = data["provenance"][figure]["command"]
        assert (
            command.startswith(("python -m legged_envs.train.studies.quadruped.", "python -m train.studies.quadruped."))
            and data["provenance"][figure]["report"]
        )
        assert importlib.util.find_spec(command.split()[2]) is not None, command
    launch = json.loads((assets / "rabbit_launch_states.json").read_text())
    assert launch["command"].startswith(
        ("python -m legged_envs.train.studies.rabbit.launch_states", "python -m baselines.rabbit.gait_design")
    )
