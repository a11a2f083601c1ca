"""The files of a ``legged-train`` run directory (the layout :mod:`legged_envs.train.runs` describes): their
names and paths (:class:`RunFiles`), reading a run, its one writer (:class:`RunLock`) and the
start of a new run (:func:`check_output_dir`, :func:`start_run`).

Needs only the core install (and PyYAML); :mod:`legged_envs.train.checkpoints` saves and restores models,
:mod:`legged_envs.train.resume` continues a run.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import signal
import time
from pathlib import Path
from typing import Any

import yaml

from legged_envs.fileio import atomic_write_json, atomic_write_text
from legged_envs.stack import stack
from legged_envs.train.usage import UsageError

MODEL_FILE = "model.zip"
VECNORMALIZE_FILE = "vecnormalize.pkl"
ENV_STATE_FILE = "env_state.pkl"
REPLAY_BUFFER_FILE = "replay_buffer.pkl"
META_FILE = "meta.json"
LOCK_FILE = ".lock"
CORRUPT_DIR = "corrupt"
BEST_DIR = "best"
#: the newest checkpoints that keep their replay buffer (off-policy): the latest and a fallback
REPLAY_BUFFERS_KEPT = 2
#: the test-only kill hook's environment variable (:func:`kill_point`)
KILL_ENV = "LEGGED_TRAIN_TEST_KILL_AT"
#: config keys that may differ between two invocations of the same run
VOLATILE_KEYS = {"timesteps", "hyperparams_source"}
#: keys every legged-train config has
CONFIG_KEYS = {"env_id", "algo", "residual", "residual_scale", "env_kwargs", "hyperparams", "seed", "n_envs"}


def read_json(path: Path) -> Any:
    with open(path) as f:
        return json.load(f)


def kill_point(moment: str, steps: int) -> None:
    """Test-only hook: SIGKILL this process if ``$LEGGED_TRAIN_TEST_KILL_AT`` is ``<moment>:<N>``
    and ``steps >= N`` (a no-op without the variable)."""
    spec = os.environ.get(KILL_ENV)
    if spec:
        name, _, at = spec.partition(":")
        if name == moment and steps >= int(at):
            os.kill(os.getpid(), signal.SIGKILL)


class RunFiles:
    """Paths and pointer files of a run directory."""

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        self.config = self.root / "config.yml"
        self.command = self.root / "command.txt"
        self.manifest = self.root / "manifest.json"
        self.monitor = self.root / "monitor"
        self.tb = self.root / "tb"
        self.checkpoints = self.root / "checkpoints"
        self.latest = self.checkpoints / "latest.json"
        self.best = self.root / "best"
        self.best_pointer = self.best / "best.json"
        self.final = self.root / "final"
        self.final_model = self.final / MODEL_FILE
        self.evaluations = self.root / "evaluations.json"
        self.demonstrations = self.root / "demonstrations.npz"

    def latest_checkpoint(self) -> Path | None:
        if not self.latest.is_file():
            return None
        return self.checkpoints / read_json(self.latest)["dir"]

    def best_dir(self) -> Path | None:
        if not self.best_pointer.is_file():
            return None
        return self.best / read_json(self.best_pointer)["dir"]

    def best_record(self) -> dict[str, Any] | None:
        """``{"dir", "num_timesteps", "mean_reward"}`` of the best model so far, or None."""
        return read_json(self.best_pointer) if self.best_pointer.is_file() else None

    def update_manifest(self, **fields: Any) -> None:
        manifest = read_json(self.manifest) if self.manifest.is_file() else {}
        manifest.update(fields)
        atomic_write_json(self.manifest, manifest)

    def monitor_prefix(self, kind: str) -> str:
        """Prefix of the Monitor files of the ``"train"`` or ``"eval"`` envs (sub-env ``i``: prefix + ``i``)."""
        old = f"{self.monitor / kind}_"
        return old if Path(f"{old}0.monitor.csv").is_file() else f"{self.monitor / kind}{os.sep}"


# --------------------------------------------------------------------------- reading a run
def is_run_dir(path: str | os.PathLike) -> bool:
    return RunFiles(path).config.is_file()


def read_config(run_dir: str | os.PathLike) -> dict[str, Any]:
    path = RunFiles(run_dir).config
    if not path.is_file():
        raise UsageError(f"{str(run_dir)!r} is not a run directory (no config.yml)")
    try:
        cfg = yaml.safe_load(path.read_text())
    except yaml.YAMLError:
        raise UsageError(f"{str(path)!r} is corrupt (malformed YAML)") from None
    if not isinstance(cfg, dict) or not CONFIG_KEYS <= set(cfg):
        raise UsageError(f"{str(path)!r} is not a legged-train config")
    return cfg


def dump_config(cfg: dict[str, Any]) -> str:
    return yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None)


def comparable(cfg: dict[str, Any]) -> dict[str, Any]:
    """The config without what may change between invocations of one run (the step budget)."""
    out = {k: v for k, v in cfg.items() if k not in VOLATILE_KEYS}
    out["hyperparams"] = {k: v for k, v in cfg["hyperparams"].items() if k != "n_timesteps"}
    return out


def config_difference(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """The config keys in which two runs differ (the step budget aside); [] for the same run."""
    a, b = comparable(a), comparable(b)
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def read_manifest(run_dir: str | os.PathLike) -> dict[str, Any]:
    """The run's manifest (status, checkpoints, ``summary`` once finished); ``{}`` if it has none."""
    files = RunFiles(run_dir)
    return read_json(files.manifest) if files.manifest.is_file() else {}


def read_evaluations(run_dir: str | os.PathLike) -> list[dict[str, Any]]:
    """The evaluation history (``num_timesteps``, ``mean_reward``, ``std_reward``, ``mean_ep_length``); [] if none."""
    files = RunFiles(run_dir)
    return read_json(files.evaluations) if files.evaluations.is_file() else []


def eval_monitor_file(run_dir: str | os.PathLike) -> Path | None:
    """The Monitor CSV of the evaluation episodes (new or old layout), or None."""
    path = Path(f"{RunFiles(run_dir).monitor_prefix('eval')}0.monitor.csv")
    return path if path.is_file() else None


def run_state(run_dir: str | os.PathLike, timesteps: int) -> str:
    """What a sweep does with a run of ``timesteps`` steps in ``run_dir``.

    ``"finished"``: trained to at least ``timesteps``, skip it; ``"resumable"``: it has a
    checkpoint, continue it with ``legged-train --resume run_dir --timesteps N``; ``"new"``: no
    run, or one killed before its first checkpoint, start it (legged-train starts it over).
    """
    files = RunFiles(run_dir)
    manifest = read_manifest(run_dir)
    finished = manifest.get("status") == "finished" and manifest.get("num_timesteps", 0) >= timesteps
    if finished and files.final.is_dir():
        return "finished"
    return "resumable" if files.latest.is_file() else "new"


# ------------------------------------------------------------------------- one writer
class RunLock:
    """The run directory's writer lock: an exclusive ``flock`` on ``<run>/.lock``, held by the one
    process that trains the run until it exits (the kernel drops it when the process dies, so a
    killed run can be resumed at once). The file holds the holder's pid, for the message."""

    def __init__(self, run_dir: str | os.PathLike):
        self.path = Path(run_dir) / LOCK_FILE
        self._fd: int | None = None

    def acquire(self, *, record_pid: bool = True) -> RunLock:
        """Take the lock (writing this process's pid into it with ``record_pid``), or raise
        :class:`UsageError` naming the process that holds it."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise UsageError(
                f"run directory {str(self.path.parent)!r} is in use by another writer (pid {holder}); "
                "wait for it to end or stop it, or use another --output"
            ) from None
        if record_pid:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self) -> RunLock:
        return self if self._fd is not None else self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def check_not_in_use(run_dir: str | os.PathLike) -> None:
    """Raise :class:`UsageError` if a process holds ``run_dir``'s writer lock (nothing is written
    for a directory that does not exist)."""
    if (Path(run_dir) / LOCK_FILE).is_file():
        RunLock(run_dir).acquire(record_pid=False).release()


# ---------------------------------------------------------------------------- starting a run
def check_output_dir(out: Path, cfg: dict[str, Any]) -> None:
    """Refuse an output directory that holds something else than the start of this very run."""
    if not out.exists():
        return
    if not out.is_dir():
        raise UsageError(f"output {str(out)!r} exists and is not a directory")
    files = RunFiles(out)
    if not files.config.is_file():
        if any(p.name != LOCK_FILE for p in out.iterdir()):
            raise UsageError(f"output dir {str(out)!r} is not empty and holds no legged-train run; refusing")
        return
    diff = config_difference(read_config(out), cfg)
    if diff:
        raise UsageError(f"output dir {str(out)!r} holds a different run (differs in {', '.join(diff)}); refusing")
    if files.final.is_dir():
        raise UsageError(f"output dir {str(out)!r} holds this run, already finished; use another --output")
    if files.latest.is_file():
        raise UsageError(f"output dir {str(out)!r} holds this run, unfinished; continue it with --resume {out}")


def start_run(out: Path, cfg: dict[str, Any], command: str, manifest_fields: dict[str, Any] | None = None) -> RunFiles:
    """Write a new run's config, command and manifest (with ``manifest_fields``, e.g. where it runs),
    after :func:`check_output_dir`; returns its files.

    The same run killed before its first checkpoint is started over: its partial outputs go.
    """
    files = RunFiles(out)
    if files.config.is_file():
        for stale in (files.best, files.checkpoints, files.tb, files.monitor, files.final):
            shutil.rmtree(stale, ignore_errors=True)
        for stale in (files.evaluations, files.manifest, files.demonstrations):
            stale.unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(files.config, dump_config(cfg))
    atomic_write_text(files.command, command + "\n")
    files.update_manifest(status="starting", created=time.time(), stack=stack(), **(manifest_fields or {}))
    return files


def checkpoint_steps(path: Path) -> int | None:
    """N of a ``step_<N>`` directory, or None."""
    digits = path.name.removeprefix("step_")
    return int(digits) if path.name.startswith("step_") and digits.isdigit() else None


def short_message(exc: BaseException) -> str:
    """``Type: first line of the message`` (at most 120 characters) of an exception."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    text = f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__
    return text if len(text) <= 120 else text[:117] + "..."
