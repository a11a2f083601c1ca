"""The run directory of ``legged-train``: the one module that knows its files.

A run directory holds::

    config.yml            resolved configuration (what load_run and --resume rebuild from)
    command.txt           the exact command line(s) that made / resumed the run
    .lock                 the writer's lock (:class:`RunLock`): one process trains a run at a time
    manifest.json         status, the stack it ran on (and each resumed session's), latest
                          checkpoint, best, final, summary (written last)
    monitor/train/        Monitor CSVs of the training envs (<i>.monitor.csv)
    monitor/eval/         Monitor CSV of the evaluation env (0.monitor.csv)
    tb/                   TensorBoard logs
    checkpoints/step_<N>/ model.zip, vecnormalize.pkl, env_state.pkl (training and evaluation
                          environments, random generators), replay_buffer.pkl (off-policy; kept in
                          the REPLAY_BUFFERS_KEPT newest only), best/ (hard links to the best
                          model at that point, restored on resume), meta.json (written last)
    checkpoints/latest.json  pointer to the last complete checkpoint (written after it)
    checkpoints/corrupt/  checkpoints found corrupt by a --resume, moved aside (for inspection)
    best/step_<N>/ + best/best.json   best model by evaluation, with its VecNormalize statistics
    final/                model.zip, vecnormalize.pkl at the end of training
    evaluations.json      evaluation history
    demonstrations.npz    expert demonstrations (with --bc-init)

The training and evaluation Monitor files are kept in separate folders because SB3's
``load_results(folder)`` reads every ``*.monitor.csv`` of a folder. Runs made before that
layout (``monitor/train_<i>.monitor.csv``, ``monitor/eval_0.monitor.csv``) load, resume (they
keep writing their own layout) and are read by :func:`eval_monitor_file` as they are.

Every file is written with :mod:`legged_envs.fileio` (a temporary file in its directory,
fsynced and ``os.replace``-d); the pointers are updated last, so a run killed at any moment
leaves its last checkpoint loadable. A checkpoint holds everything a resumed run needs to go on
*exactly* (:func:`save_checkpoint` / :func:`restore_checkpoint`): the model and its optimizer,
the VecNormalize statistics and running returns, every sub-env's full state (the suite's envs
pickle their simulator) and the random generators of torch, NumPy, ``random`` and the action space;
its ``meta.json`` has the length of every Monitor CSV, to which a resumed run cuts them back (the
episodes after the checkpoint are played again, and logged once).

Every checkpoint is kept; the replay buffer (large) only in the :data:`REPLAY_BUFFERS_KEPT` newest,
so that an off-policy run whose latest checkpoint is found corrupt resumes from the one before
(:func:`check_resume` falls back to the newest intact checkpoint, with one warning line; an older
off-policy checkpoint without its buffer is not intact). A run killed before its first checkpoint
is started over by ``--resume`` (and by ``legged-train`` with its own arguments).

:func:`kill_point` is a test-only hook: ``LEGGED_TRAIN_TEST_KILL_AT=<moment>:<steps>`` in the
environment makes the process ``SIGKILL`` itself at that moment (``step``: after an env step,
``eval``: inside an evaluation, after its first episode, ``checkpoint-write``: inside the write of a
checkpoint's model.zip, between the temporary file and its ``os.replace``), the first time it comes
at ``steps`` or later; the kill-and-resume tests use it to hit a moment exactly.

Reading a run (:func:`read_config`, :func:`read_manifest`, :func:`read_evaluations`,
:func:`run_state`) needs only the core install; the functions that save or load models import
SB3 and torch when called.
"""

from __future__ import annotations

import fcntl
import io
import json
import os
import pickle
import random
import shutil
import signal
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from legged_envs.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text, fsync_dir
from legged_envs.stack import stack
from train.hyperparams import algorithms, is_off_policy, normalize_kwargs
from train.usage import UsageError

CONFIG_VERSION = 1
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


# --------------------------------------------------------------------- starting and resuming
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


@dataclass
class ResumePoint:
    """Where ``--resume`` goes on from: the config to train to, the checkpoint (None: the run was
    killed before its first one and starts over) and its steps, and the newer checkpoints found
    corrupt, skipped (``(dir, problem)``, newest first)."""

    cfg: dict[str, Any]
    ckpt: Path | None
    steps: int
    skipped: list[tuple[Path, str]] = field(default_factory=list)

    def warning(self, prog: str) -> str | None:
        """The one line that says which checkpoints were skipped, or None."""
        if not self.skipped or self.ckpt is None:
            return None
        (newest, problem), *others = self.skipped
        also = f" (and {len(others)} more: {', '.join(p.name for p, _ in others)})" if others else ""
        what = "checkpoint pointer" if newest.name == "latest.json" else "checkpoint"
        return f"{prog}: {what} {newest} is {problem}{also}; resuming from {self.ckpt.name}"


def checkpoint_steps(path: Path) -> int | None:
    """N of a ``step_<N>`` directory, or None."""
    digits = path.name.removeprefix("step_")
    return int(digits) if path.name.startswith("step_") and digits.isdigit() else None


def check_resume(run_dir: Path, timesteps: int | None) -> ResumePoint:
    """Where ``run_dir`` can continue from (to ``timesteps`` if given), else :class:`UsageError`;
    reads only.

    The checkpoint is the newest intact one at or before ``latest.json``'s (each newer one that
    is corrupt or incomplete is skipped, and named in :meth:`ResumePoint.warning`); if none is
    intact, :class:`UsageError`. A run that is not finished and has no checkpoint (killed before
    its first) starts over.
    """
    cfg = read_config(run_dir)
    files = RunFiles(run_dir)
    if timesteps is not None:
        if timesteps < 1:
            raise UsageError(f"timesteps must be a positive integer, got {timesteps}")
        cfg["timesteps"] = int(timesteps)
        cfg["hyperparams"]["n_timesteps"] = int(timesteps)
    found = sorted(
        (n, d) for d in files.checkpoints.glob("step_*") if d.is_dir() and (n := checkpoint_steps(d)) is not None
    )
    skipped: list[tuple[Path, str]] = []
    if not files.latest.is_file():
        if not files.final.is_dir() and read_manifest(run_dir).get("status") != "finished":
            return ResumePoint(cfg, None, 0)  # killed before its first checkpoint: start over
        raise UsageError(f"run {str(run_dir)!r} has no checkpoint to resume from")
    try:
        pointer = read_json(files.latest)
        latest = files.checkpoints / pointer["dir"]
        limit = checkpoint_steps(latest)
        if limit is None:
            raise ValueError(f"not a checkpoint name: {pointer['dir']!r}")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        # a pointer is written atomically: this is damage, not an interrupted write; every
        # checkpoint directory is a candidate (one that is not complete fails its check)
        skipped.append((files.latest, f"corrupt ({_short(exc)})"))
        candidates = [d for _, d in reversed(found)]
    else:
        candidates = [latest] + [d for n, d in reversed(found) if n < limit]
    for ckpt in candidates:
        problem = checkpoint_problem(ckpt, cfg)
        if problem is None:
            break
        skipped.append((ckpt, problem))
    else:
        if not skipped:
            raise UsageError(f"run {str(run_dir)!r} has no checkpoint to resume from")
        (newest, problem), *others = skipped
        older = ", ".join(f"{p.name} {why}" for p, why in others[:3]) + (", ..." if len(others) > 3 else "")
        older = f"; none of the {len(others)} older ones is intact: {older}" if others else ", and it has no older one"
        raise UsageError(f"cannot resume {str(run_dir)!r}: checkpoint {newest} is {problem}{older}")
    ckpt_steps = int(read_json(ckpt / META_FILE)["num_timesteps"])
    if cfg["timesteps"] <= ckpt_steps and files.final.is_dir():
        raise UsageError(
            f"run {str(run_dir)!r} is finished at {ckpt_steps} steps; pass --timesteps N > {ckpt_steps} to extend it"
        )
    return ResumePoint(cfg, ckpt, ckpt_steps, skipped)


def prepare_resume(
    run_dir: Path, point: ResumePoint, command: str, manifest_fields: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Make ``run_dir`` ready to go on from ``point`` (of :func:`check_resume`, with the run's lock
    held): the skipped checkpoints moved to ``checkpoints/corrupt/`` and ``latest.json`` pointed at
    the chosen one, the command and ``manifest_fields`` recorded; a run without a checkpoint is
    started over (:func:`start_run`). Returns the config."""
    files = RunFiles(run_dir)
    previous = files.command.read_text() if files.command.is_file() else ""
    if point.ckpt is None:
        start_run(run_dir, point.cfg, previous + command, manifest_fields)
        return point.cfg
    for path, _ in point.skipped:
        if path.is_dir():
            target = files.checkpoints / CORRUPT_DIR / path.name
            if target.exists():
                shutil.rmtree(target)
            target.parent.mkdir(exist_ok=True)
            os.replace(path, target)
    if point.skipped:
        atomic_write_json(files.latest, {"dir": point.ckpt.name, "num_timesteps": point.steps})
        fsync_dir(files.checkpoints)
    if files.final.is_dir():
        shutil.rmtree(files.final)  # being extended: the final model will be rewritten
    atomic_write_text(files.config, dump_config(point.cfg))
    atomic_write_text(files.command, previous + command + "\n")
    manifest = read_manifest(run_dir)
    sessions = [*manifest.get("resumed", []), {"time": time.time(), "from_steps": point.steps, "stack": stack()}]
    files.update_manifest(resumed=sessions, latest_checkpoint=point.ckpt.name, **(manifest_fields or {}))
    return point.cfg


def _short(exc: BaseException) -> str:
    """``Type: first line of the message`` (at most 120 characters) of an exception."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    text = f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__
    return text if len(text) <= 120 else text[:117] + "..."


def _torch_problem(exc: BaseException) -> str:
    """One line for torch.load's failure: without its long advice about ``weights_only``."""
    text = str(exc)
    if "WeightsUnpickler error:" in text:
        detail = text.split("WeightsUnpickler error:", 1)[1].strip().splitlines()
        return f"{type(exc).__name__}: {detail[0].strip() if detail else 'unreadable'}"
    return _short(exc)


def _check_model_zip(path: Path) -> None:
    """Raise ValueError naming the first unreadable part of an SB3 model.zip."""
    import torch as th

    try:
        archive = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise ValueError(f"{MODEL_FILE}: {exc}") from None
    with archive:
        bad = archive.testzip()  # every member's CRC
        if bad is not None:
            raise ValueError(f"{MODEL_FILE}: {bad} fails its CRC check")
        names = archive.namelist()
        missing = [n for n in ("data", "policy.pth") if n not in names]
        if missing:
            raise ValueError(f"{MODEL_FILE} lacks {', '.join(missing)}")
        try:
            json.loads(archive.read("data"))
        except ValueError as exc:
            raise ValueError(f"{MODEL_FILE}: data: {_short(exc)}") from None
        for name in names:
            if name.endswith(".pth"):
                try:
                    th.load(io.BytesIO(archive.read(name)), map_location="cpu", weights_only=True)
                except Exception as exc:  # torch's unpickler raises many kinds
                    raise ValueError(
                        f"{name} in {MODEL_FILE} is not a readable torch file ({_torch_problem(exc)})"
                    ) from None


def checkpoint_problem(ckpt: Path, cfg: dict[str, Any]) -> str | None:
    """Why checkpoint ``ckpt`` cannot be resumed from (``"incomplete (missing ...)"``,
    ``"corrupt (...)"``, one line), or None if it holds every file the run needs, each readable.

    The replay buffer (large) is checked for truncation only (a pickle ends with its STOP opcode)."""
    needed = [MODEL_FILE, ENV_STATE_FILE, META_FILE]
    if normalize_kwargs(cfg["hyperparams"]) is not None:
        needed.append(VECNORMALIZE_FILE)
    off_policy = is_off_policy(algorithms()[cfg["algo"]])
    if off_policy:
        needed.append(REPLAY_BUFFER_FILE)
    if not ckpt.is_dir():
        return "missing"
    missing = [n for n in needed if not (ckpt / n).is_file()]
    if missing:
        return f"incomplete (missing {', '.join(missing)})"
    try:
        meta = read_json(ckpt / META_FILE)
        if not isinstance(meta, dict) or not isinstance(meta.get("num_timesteps"), int):
            raise ValueError(f"{META_FILE} lacks num_timesteps")
    except (OSError, ValueError) as exc:
        return f"corrupt ({META_FILE}: {_short(exc)})"
    try:
        _check_model_zip(ckpt / MODEL_FILE)
    except (OSError, ValueError) as exc:
        return f"corrupt ({exc})"
    for name in (ENV_STATE_FILE, VECNORMALIZE_FILE):
        if (ckpt / name).is_file():
            try:
                with open(ckpt / name, "rb") as f:
                    state = pickle.load(f)
                if name == ENV_STATE_FILE and not (isinstance(state, dict) and {"envs", "rng"} <= set(state)):
                    raise ValueError("not an environment state")
            except Exception as exc:  # unpickling garbage raises nearly anything
                return f"corrupt ({name}: {_short(exc)})"
    if off_policy:
        path = ckpt / REPLAY_BUFFER_FILE
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            end = f.tell()
            f.seek(max(0, end - 1))
            if end == 0 or f.read(1) != pickle.STOP:
                return f"corrupt ({REPLAY_BUFFER_FILE} is truncated)"
    return None


def check_checkpoint(ckpt: Path, cfg: dict[str, Any]) -> None:
    """Raise :class:`UsageError` unless ``ckpt`` holds every file the run needs, each readable."""
    problem = checkpoint_problem(ckpt, cfg)
    if problem is not None:
        raise UsageError(f"checkpoint {str(ckpt)!r} is {problem}")


# --------------------------------------------------------------------------------- saving
def _write_model_dir(
    directory: Path,
    model,
    venv,
    *,
    env_state: bool,
    replay_buffer: bool,
    meta: dict[str, Any],
    eval_env=None,
    kill_moment: str | None = None,
) -> None:
    """Write model.zip, vecnormalize.pkl (if normalized), env_state.pkl (with the evaluation
    env's, if given), replay_buffer.pkl and meta.json (the completeness marker, last) into
    ``directory``, each atomically (``kill_moment``: the test hook inside the model's write)."""
    from train.vecenv import find_vec_normalize

    def write_model(f) -> None:
        model.save(f)
        if kill_moment is not None:
            kill_point(kill_moment, int(model.num_timesteps))  # written, not yet replaced

    directory.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(directory / MODEL_FILE, write_model)
    vn = find_vec_normalize(venv)
    if vn is not None:
        atomic_write_bytes(directory / VECNORMALIZE_FILE, lambda f: pickle.dump(vn, f))
    if env_state:
        import torch as th

        state = {
            "envs": venv.env_method("get_snapshot"),
            "eval_envs": None if eval_env is None else eval_env.env_method("get_snapshot"),
            "vecnormalize_returns": None if vn is None else vn.returns.copy(),
            "rng": {
                "torch": th.get_rng_state(),
                "numpy": np.random.get_state(),  # noqa: NPY002 (SB3 uses the global generator)
                "random": random.getstate(),
                "action_space": model.action_space.np_random.bit_generator.state,
            },
        }
        atomic_write_bytes(directory / ENV_STATE_FILE, lambda f: pickle.dump(state, f))
    if replay_buffer:
        from stable_baselines3.common.save_util import save_to_pkl

        atomic_write_bytes(directory / REPLAY_BUFFER_FILE, lambda f: save_to_pkl(f, model.replay_buffer))
    atomic_write_json(directory / META_FILE, meta)


def save_checkpoint(files: RunFiles, model, venv, eval_env=None) -> Path:
    """A checkpoint at ``model.num_timesteps`` (call it at a clean point: a rollout's start), with
    the evaluation env's state, so that the evaluations after a resume are those of an
    uninterrupted run."""
    steps = int(model.num_timesteps)
    name = f"step_{steps:010d}"
    directory = files.checkpoints / name
    latest = files.latest_checkpoint()
    if latest is not None and latest.name == name:
        return latest
    if directory.exists():  # left over by a run killed while writing it: never pointed to
        shutil.rmtree(directory)
    off_policy = hasattr(model, "replay_buffer") and model.replay_buffer is not None
    best = files.best_record()
    if best is not None:  # the best model so far, linked: a resume from here restores it
        _link_files(files.best / best["dir"], directory / BEST_DIR)
    _write_model_dir(
        directory,
        model,
        venv,
        env_state=True,
        replay_buffer=off_policy,
        meta={"num_timesteps": steps, "time": time.time(), "log_sizes": log_sizes(files), "best": best},
        eval_env=eval_env,
        kill_moment="checkpoint-write",
    )
    atomic_write_json(files.latest, {"dir": name, "num_timesteps": steps})
    # only the newest checkpoints keep their (large) replay buffer: the latest and a fallback
    buffers = sorted(
        (n, b)
        for b in files.checkpoints.glob(f"step_*/{REPLAY_BUFFER_FILE}")
        if (n := checkpoint_steps(b.parent)) is not None and n <= steps
    )
    for _, old in buffers[:-REPLAY_BUFFERS_KEPT]:
        old.unlink(missing_ok=True)
    files.update_manifest(latest_checkpoint=name, num_timesteps=steps)
    return directory


def _link_files(source: Path, target: Path) -> None:
    """Hard links in ``target`` to the files of ``source`` (copies where links are refused). The
    files of a run are replaced, never changed in place, so a link keeps a file as it was."""
    target.mkdir(parents=True, exist_ok=True)
    for path in source.iterdir():
        if path.is_file() and not path.name.startswith("."):
            (target / path.name).unlink(missing_ok=True)
            try:
                os.link(path, target / path.name)
            except OSError:
                shutil.copy2(path, target / path.name)
    fsync_dir(target)


def restore_best(ckpt: Path) -> None:
    """The best model as it was at checkpoint ``ckpt`` (the one saved with it), in place of a
    best found after it by the session that was stopped: the resumed run finds its own again, so
    that an evaluation the resumed run does not repeat (the end of a shorter session) leaves no
    best. Checkpoints made before the best was saved with them leave the best as it is."""
    meta = read_json(ckpt / META_FILE)
    record = meta.get("best", False)
    if record is False or (record is not None and not (ckpt / BEST_DIR / MODEL_FILE).is_file()):
        return
    files = RunFiles(ckpt.parents[1])
    if files.best_record() == record and (record is None or (files.best / record["dir"] / META_FILE).is_file()):
        return
    if record is None:
        files.best_pointer.unlink(missing_ok=True)
    else:
        tmp = files.best / f".{record['dir']}.restore"
        shutil.rmtree(tmp, ignore_errors=True)
        _link_files(ckpt / BEST_DIR, tmp)
        shutil.rmtree(files.best / record["dir"], ignore_errors=True)
        os.replace(tmp, files.best / record["dir"])
        atomic_write_json(files.best_pointer, record)
    for old in files.best.glob("step_*"):
        if record is None or old.name != record["dir"]:
            shutil.rmtree(old, ignore_errors=True)
    files.update_manifest(best=record)


def log_sizes(files: RunFiles) -> dict[str, int]:
    """Bytes in each Monitor CSV of the run (SB3's Monitor flushes every row), by path in the run."""
    return {str(p.relative_to(files.root)): p.stat().st_size for p in sorted(files.monitor.rglob("*.monitor.csv"))}


def rewind_logs(ckpt: Path) -> None:
    """Cut the Monitor CSVs back to their length at checkpoint ``ckpt``: the episodes logged
    after it are played again by the resumed run and must not be logged twice."""
    files = RunFiles(ckpt.parents[1])
    for name, size in read_json(ckpt / META_FILE).get("log_sizes", {}).items():
        path = files.root / name
        if path.is_file() and path.stat().st_size > size:
            os.truncate(path, size)


def write_evaluations(files: RunFiles, history: list[dict[str, Any]]) -> None:
    atomic_write_json(files.evaluations, history)


def save_best(files: RunFiles, model, venv, steps: int, mean_reward: float) -> None:
    """The model (and its normalization), evaluated at ``steps``, as the new best, replacing the previous best."""
    name = f"step_{steps:010d}"
    record = {"dir": name, "num_timesteps": steps, "mean_reward": mean_reward}
    _write_model_dir(
        files.best / name,
        model,
        venv,
        env_state=False,
        replay_buffer=False,
        meta={"num_timesteps": steps, "mean_reward": mean_reward},
    )
    atomic_write_json(files.best_pointer, record)
    for old in files.best.glob("step_*"):
        if old.name != name:
            shutil.rmtree(old, ignore_errors=True)
    files.update_manifest(best=record)


def save_final(files: RunFiles, model, venv, summary: dict[str, Any]) -> None:
    """The final model, then the manifest's ``finished`` status and ``summary``."""
    tmp_final = files.root / ".final.tmp"
    if tmp_final.exists():
        shutil.rmtree(tmp_final)
    _write_model_dir(
        tmp_final,
        model,
        venv,
        env_state=False,
        replay_buffer=False,
        meta={"num_timesteps": int(model.num_timesteps)},
    )
    os.replace(tmp_final, files.final)
    fsync_dir(files.root)
    files.update_manifest(status="finished", final=files.final.name, summary=summary)


# -------------------------------------------------------------------------------- loading
def load_vec_normalize(directory: Path, venv, *, training: bool):
    """``venv`` under the VecNormalize statistics saved in ``directory``; None if it has none."""
    from stable_baselines3.common.vec_env import VecNormalize

    path = directory / VECNORMALIZE_FILE
    if not path.is_file():
        return None
    venv = VecNormalize.load(str(path), venv)
    venv.training = training
    return venv


def restore_eval_env(ckpt: Path, eval_env) -> None:
    """The evaluation env as checkpoint ``ckpt`` saved it: its Monitor (episode count, the ``t``
    column) and simulator. Its episodes are seeded one by one (:mod:`train.evaluation`), so the
    returns do not depend on it; checkpoints made before it was saved leave the env as built."""
    from train.vecenv import base_venv

    with open(ckpt / ENV_STATE_FILE, "rb") as f:
        blobs = pickle.load(f).get("eval_envs")
    if eval_env is None or blobs is None:
        return
    for i, blob in enumerate(blobs):
        eval_env.env_method("set_snapshot", blob, indices=[i])
    base_venv(eval_env)._reset_seeds()


def restore_checkpoint(ckpt: Path, algo_cls: type, venv, *, device: str, tensorboard_log: str):
    """The model of checkpoint ``ckpt`` in ``venv`` (already under the checkpoint's VecNormalize),
    with the envs, running returns, random generators and replay buffer as they were saved."""
    import torch as th

    from train.vecenv import base_venv, find_vec_normalize

    with open(ckpt / ENV_STATE_FILE, "rb") as f:
        state = pickle.load(f)
    rewind_logs(ckpt)
    for i, blob in enumerate(state["envs"]):
        venv.env_method("set_snapshot", blob, indices=[i])
    vn = find_vec_normalize(venv)
    if vn is not None and state["vecnormalize_returns"] is not None:
        vn.returns = state["vecnormalize_returns"].copy()
    model = algo_cls.load(
        str(ckpt / MODEL_FILE), env=venv, device=device, force_reset=False, tensorboard_log=tensorboard_log
    )
    base_venv(venv)._reset_seeds()  # load() re-seeds the envs' *next reset*: undo
    rng = state["rng"]
    th.set_rng_state(rng["torch"])
    np.random.set_state(rng["numpy"])  # noqa: NPY002
    random.setstate(rng["random"])
    model.action_space.np_random.bit_generator.state = rng["action_space"]
    if is_off_policy(algo_cls):
        model.load_replay_buffer(str(ckpt / REPLAY_BUFFER_FILE))
    return model


def load_run(
    run_dir: str | os.PathLike,
    which: str = "best",
    *,
    device: str = "cpu",
    n_envs: int = 1,
    seed: int | None = None,
):
    """``(model, vec_env)`` of a run, with the wrappers and normalization of its training.

    Everything is rebuilt from the run's ``config.yml``: env id, env kwargs, residual wrapper
    and scale, frame stack; VecNormalize statistics come from the chosen snapshot, with
    ``training=False, norm_reward=False``. ``which``: ``"best"`` (by evaluation), ``"final"``
    or ``"latest"`` (checkpoint). SB3 checks that the model's spaces match the env's.
    """
    from train.vecenv import make_venv, wrap_frame_stack

    run_dir = Path(run_dir)
    cfg = read_config(run_dir)
    files = RunFiles(run_dir)
    if which == "best":
        directory = files.best_dir()
    elif which == "final":
        directory = files.final if files.final.is_dir() else None
    elif which == "latest":
        directory = files.latest_checkpoint()
    else:
        raise ValueError(f"which must be 'best', 'final' or 'latest', got {which!r}")
    if directory is None or not (directory / MODEL_FILE).is_file():
        raise FileNotFoundError(f"run {str(run_dir)!r} has no {which} model")
    venv = wrap_frame_stack(make_venv(cfg, n_envs), cfg)
    if normalize_kwargs(cfg["hyperparams"]) is not None:
        venv = load_vec_normalize(directory, venv, training=False)
        if venv is None:
            raise FileNotFoundError(f"{str(directory)!r} lacks {VECNORMALIZE_FILE}, which the run's config needs")
        venv.norm_reward = False
    if seed is not None:
        venv.seed(seed)
    model = algorithms()[cfg["algo"]].load(str(directory / MODEL_FILE), env=venv, device=device)
    return model, venv
