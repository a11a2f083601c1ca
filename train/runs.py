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

This module is the run directory's API, its parts by role: :mod:`legged_envs.train.run_files` (the files,
reading a run, the writer's lock, starting a run), :mod:`legged_envs.train.checkpoints` (checkpoints, best and
final models: writing, checking, restoring), :mod:`legged_envs.train.resume` (``--resume``) and, here,
:func:`load_run`, which rebuilds a trained run's env stack (:mod:`legged_envs.train.vecenv`) and model. Their
names are all here too. Reading a run (:func:`read_config`, :func:`read_manifest`,
:func:`read_evaluations`, :func:`run_state`) needs only the core install; the functions that save
or load models import SB3 and torch when called.
"""

from __future__ import annotations

import os
from pathlib import Path

from legged_envs.train.checkpoints import (
    check_checkpoint,
    checkpoint_problem,
    log_sizes,
    restore_best,
    restore_checkpoint,
    restore_eval_env,
    rewind_logs,
    save_best,
    save_checkpoint,
    save_final,
    write_evaluations,
)
from legged_envs.train.config import CONFIG_VERSION, RunConfig
from legged_envs.train.hyperparams import algorithms
from legged_envs.train.resume import ResumePoint, check_resume, prepare_resume
from legged_envs.train.run_files import (
    BEST_DIR,
    CONFIG_KEYS,
    CORRUPT_DIR,
    ENV_STATE_FILE,
    KILL_ENV,
    LOCK_FILE,
    META_FILE,
    MODEL_FILE,
    REPLAY_BUFFER_FILE,
    REPLAY_BUFFERS_KEPT,
    VECNORMALIZE_FILE,
    VOLATILE_KEYS,
    RunFiles,
    RunLock,
    check_not_in_use,
    check_output_dir,
    checkpoint_steps,
    comparable,
    config_difference,
    dump_config,
    eval_monitor_file,
    is_run_dir,
    kill_point,
    read_config,
    read_evaluations,
    read_json,
    read_manifest,
    run_state,
    start_run,
)

__all__ = [
    "BEST_DIR",
    "CONFIG_KEYS",
    "CONFIG_VERSION",
    "CORRUPT_DIR",
    "ENV_STATE_FILE",
    "KILL_ENV",
    "LOCK_FILE",
    "META_FILE",
    "MODEL_FILE",
    "REPLAY_BUFFERS_KEPT",
    "REPLAY_BUFFER_FILE",
    "VECNORMALIZE_FILE",
    "VOLATILE_KEYS",
    "ResumePoint",
    "RunFiles",
    "RunLock",
    "check_checkpoint",
    "check_not_in_use",
    "check_output_dir",
    "check_resume",
    "checkpoint_problem",
    "checkpoint_steps",
    "comparable",
    "config_difference",
    "dump_config",
    "eval_monitor_file",
    "is_run_dir",
    "kill_point",
    "load_run",
    "load_vec_normalize",
    "log_sizes",
    "prepare_resume",
    "read_config",
    "read_evaluations",
    "read_json",
    "read_manifest",
    "restore_best",
    "restore_checkpoint",
    "restore_eval_env",
    "rewind_logs",
    "run_state",
    "save_best",
    "save_checkpoint",
    "save_final",
    "start_run",
    "write_evaluations",
]


def model_dir(run_dir: str | os.PathLike, which: str) -> Path:
    """The directory of a run's ``which`` model: ``"best"`` (by evaluation), ``"final"`` or
    ``"latest"`` (checkpoint); FileNotFoundError if the run has none."""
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
    return directory


def load_run(
    run_dir: str | os.PathLike,
    which: str = "best",
    *,
    device: str = "cpu",
    n_envs: int = 1,
    seed: int | None = None,
):
    """``(model, vec_env)`` of a run, with the wrappers and normalization of its training.

    Everything is rebuilt from the run's ``config.yml`` by the builder of its training envs
    (:func:`legged_envs.train.vecenv.make_stack`): env id, env kwargs, residual wrapper and scale, frame
    stack; VecNormalize statistics come from the chosen model's directory (:func:`model_dir`),
    with ``training=False, norm_reward=False``. SB3 checks that the model's spaces match the env's.
    """
    from legged_envs.train.vecenv import make_stack

    config = RunConfig.from_dict(read_config(run_dir))
    directory = model_dir(run_dir, which)
    venv = make_stack(config, n_envs, training=False, stats=directory, norm_reward=False)
    if seed is not None:
        venv.seed(seed)
    model = algorithms()[config.algo].load(str(directory / MODEL_FILE), env=venv, device=device)
    return model, venv


def load_vec_normalize(directory: Path, venv, *, training: bool):
    """``venv`` under the VecNormalize statistics saved in ``directory``; None if it has none
    (:func:`legged_envs.train.vecenv.load_vec_normalize`)."""
    from legged_envs.train.vecenv import load_vec_normalize as load

    return load(directory, venv, training=training)
