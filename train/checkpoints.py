"""Checkpoints, the best and the final model of a ``legged-train`` run (the layout
:mod:`legged_envs.train.runs` describes): writing them, checking that one is intact, restoring a run from one.

A checkpoint holds everything a resumed run needs to go on *exactly*: the model and its optimizer,
the VecNormalize statistics and running returns, every sub-env's full state and the random
generators; its ``meta.json`` (written last) has the length of every Monitor CSV, to which a
resumed run cuts them back. SB3 and torch are imported by the functions that use them.
"""

from __future__ import annotations

import io
import json
import os
import pickle
import random
import shutil
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.fileio import atomic_write_bytes, atomic_write_json, fsync_dir
from legged_envs.train.hyperparams import algorithms, is_off_policy, normalize_kwargs
from legged_envs.train.run_files import (
    BEST_DIR,
    ENV_STATE_FILE,
    META_FILE,
    MODEL_FILE,
    REPLAY_BUFFER_FILE,
    REPLAY_BUFFERS_KEPT,
    VECNORMALIZE_FILE,
    RunFiles,
    checkpoint_steps,
    kill_point,
    read_json,
    short_message,
)
from legged_envs.train.usage import UsageError


# ---------------------------------------------------------------------------- intact or not
def _torch_problem(exc: BaseException) -> str:
    """One line for torch.load's failure: without its long advice about ``weights_only``."""
    text = str(exc)
    if "WeightsUnpickler error:" in text:
        detail = text.split("WeightsUnpickler error:", 1)[1].strip().splitlines()
        return f"{type(exc).__name__}: {detail[0].strip() if detail else 'unreadable'}"
    return short_message(exc)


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
            raise ValueError(f"{MODEL_FILE}: data: {short_message(exc)}") from None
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
        return f"corrupt ({META_FILE}: {short_message(exc)})"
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
                return f"corrupt ({name}: {short_message(exc)})"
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
    from legged_envs.train.vecenv import find_vec_normalize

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


# ------------------------------------------------------------------------------- restoring
def restore_eval_env(ckpt: Path, eval_env) -> None:
    """The evaluation env as checkpoint ``ckpt`` saved it: its Monitor (episode count, the ``t``
    column) and simulator. Its episodes are seeded one by one (:mod:`legged_envs.train.evaluation`), so the
    returns do not depend on it; checkpoints made before it was saved leave the env as built."""
    from legged_envs.train.vecenv import base_venv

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

    from legged_envs.train.vecenv import base_venv, find_vec_normalize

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
