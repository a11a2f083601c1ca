"""legged-train: train PPO / SAC / TD3 / TQC on the suite, from scratch or as a residual on the expert.

Examples::

    legged-train --env RaibertHopper-v0 --algo ppo --timesteps 200000
    legged-train --env RaibertHopper-v0 --algo ppo --residual --residual-scale 0.3 --bc-init
    legged-train --env RaibertHopper-v0 --algo sac n_envs=1 --set learning_starts=5000
    legged-train --resume runs/RaibertHopper-v0-ppo-seed0

Hyperparameters come from ``train/hyperparams/<algo>.yml`` (the RL Zoo's format, keyed by env
id; residual runs use the key ``<env id>-residual``; ids without an entry use ``default`` /
``default-residual``), then ``--hyperparams FILE``'s entry replaces it, then ``key=value``
overrides (positional or ``--set``, values parsed as YAML) are applied one by one.

This module is the command line (as ``rl_zoo3/train.py``): :func:`main` turns the arguments into
a :class:`~legged_envs.train.config.RunSettings` (resolved into the run's
:class:`~legged_envs.train.config.RunConfig`) or
a run directory to resume, and :class:`TrainOptions`, and calls :func:`run` or :func:`resume`,
which ``legged-sweep``, ``legged-compare`` and ``legged-tune`` call directly. The rest lives where
the RL Zoo keeps it: :mod:`legged_envs.train.config` (what a run is), :mod:`legged_envs.train.hyperparams` (the Zoo's
files), :mod:`legged_envs.train.vecenv` (environments),
:mod:`legged_envs.train.runs` (the run directory, checkpoints, :func:`~legged_envs.train.runs.load_run`),
:mod:`legged_envs.train.callbacks` and :mod:`legged_envs.train.experiment` (model, training, resume; the Zoo's
``exp_manager``). It imports SB3 only once :func:`~legged_envs.train.usage.require_train_extra` has found
the ``train`` extra, so that without it the command ends in one line, not a traceback.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import legged_envs
from legged_envs.train import runs
from legged_envs.train.config import RunConfig, RunSettings, check_ids
from legged_envs.train.usage import DefaultsHelpFormatter, UsageError, report, require_train_extra

PROG = "legged-train"
#: flags that may be given with --resume (everything else comes from the run's config)
RESUME_FLAGS = {"timesteps", "device", "progress_bar", "resume", "threads"}


# ----------------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Train an SB3 agent on a legged_envs environment, from scratch or as a residual on the expert.",
        epilog="Hyperparameter overrides: positional key=value or --set key=value (values parsed as YAML).",
        formatter_class=DefaultsHelpFormatter,
    )
    p.add_argument("overrides", nargs="*", default=[], metavar="key=value", help="hyperparameter overrides")
    p.add_argument("--env", help=f"environment id ({', '.join(legged_envs.ENV_IDS)})")
    p.add_argument("--algo", help="ppo, sac, td3 or tqc")
    p.add_argument("--residual", action="store_true", help="learn a residual on the expert's action")
    p.add_argument(
        "--residual-scale", type=float, default=None, help="residual scale (default: residual_scale, else 0.3)"
    )
    p.add_argument("--bc-init", action="store_true", help="initialize the policy by behaviour cloning of the expert")
    p.add_argument("--bc-steps", type=int, default=20_000, help="expert steps recorded for --bc-init")
    p.add_argument("--bc-epochs", type=int, default=20, help="epochs of behaviour cloning")
    p.add_argument("--bc-log-std", type=float, default=-2.0, help="PPO log_std after behaviour cloning")
    p.add_argument("--timesteps", type=int, default=None, help="total environment steps (default: n_timesteps)")
    p.add_argument("--seed", type=int, default=0, help="seed of the model and the environments")
    p.add_argument("--n-envs", type=int, default=None, help="parallel environments (default: n_envs)")
    p.add_argument("--vec-env", choices=("dummy", "subproc"), default="dummy", help="SB3 vector env class")
    p.add_argument("--env-kwargs", nargs="+", default=[], metavar="key=value", help="environment keywords")
    p.add_argument("--hyperparams", metavar="FILE", help="YAML file in the RL Zoo's format")
    p.add_argument("--set", action="append", default=[], metavar="key=value", help="hyperparameter override")
    p.add_argument("--output", metavar="DIR", help="run directory (default: runs/<env>-<algo>[-residual]-seed<N>)")
    p.add_argument("--eval-freq", type=int, default=10_000, help="evaluate every N steps (0: never)")
    p.add_argument("--eval-episodes", type=int, default=5, help="episodes per evaluation")
    p.add_argument("--save-freq", type=int, default=50_000, help="checkpoint every N steps (0: only at the end)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue a run from its last checkpoint")
    p.add_argument("--device", default="cpu", help="torch device")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 is fastest for small MLPs)")
    p.add_argument("--no-progress-bar", dest="progress_bar", action="store_false", help="no progress bar")
    return p


def settings_from_args(args: argparse.Namespace) -> RunSettings:
    """The new run that the parsed arguments ask for."""
    check_ids(args.env, args.algo)  # before the key=value items, as ever
    return RunSettings(
        env=args.env,
        algo=args.algo,
        residual=args.residual,
        residual_scale=args.residual_scale,
        env_kwargs=tuple(args.env_kwargs),
        hyperparams=args.hyperparams,
        overrides=(*args.overrides, *args.set),
        n_envs=args.n_envs,
        timesteps=args.timesteps,
        seed=args.seed,
        vec_env=args.vec_env,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        save_freq=args.save_freq,
        bc_init=args.bc_init,
        bc_steps=args.bc_steps,
        bc_epochs=args.bc_epochs,
        bc_log_std=args.bc_log_std,
    )


def _explicit_flags(parser: argparse.ArgumentParser, args: argparse.Namespace) -> set[str]:
    return {a.dest for a in parser._actions if a.dest != "help" and getattr(args, a.dest, None) != a.default}


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def check_device(device: str) -> None:
    """Raise :class:`UsageError` unless ``device`` is a torch device this machine has (or ``auto``):
    SB3 would quietly train on the CPU instead of a missing CUDA device."""
    import torch as th

    if device == "auto":
        return
    try:
        dev = th.device(device)
    except (RuntimeError, TypeError, ValueError):
        raise UsageError(f"--device {device!r} is not a torch device (cpu, cuda, cuda:<N>, mps or auto)") from None
    if dev.type == "cuda":
        if not th.cuda.is_available():
            raise UsageError(f"--device {device!r}: no CUDA device is available here (torch {th.__version__})")
        if dev.index is not None and dev.index >= th.cuda.device_count():
            raise UsageError(f"--device {device!r}: this machine has {th.cuda.device_count()} CUDA device(s)")
    elif dev.type == "mps":
        if not th.backends.mps.is_available():
            raise UsageError(f"--device {device!r}: MPS is not available here")
    elif dev.type != "cpu":
        raise UsageError(f"--device {device!r} is not supported (cpu, cuda, cuda:<N>, mps or auto)")


def default_output(config: RunConfig) -> Path:
    mode = "-residual" if config.residual else ""
    return Path("runs") / f"{config.env_id}-{config.algo}{mode}-seed{config.seed}"


# ----------------------------------------------------------------------------- training
@dataclass(frozen=True)
class TrainOptions:
    """How a run is trained, not part of what it is: ``command`` is what its ``command.txt``
    records (the command line that stands for the call), ``manifest_fields`` go into its
    manifest from its first write on, and again on resume (a sweep records there where it ran)."""

    command: str
    device: str = "cpu"
    threads: int = 1
    progress_bar: bool = True
    manifest_fields: dict[str, Any] | None = field(default=None, hash=False)


def _prepare_new(config: RunConfig, out: Path, options: TrainOptions) -> runs.RunLock:
    """A new run's config and directory written, its writer lock taken (before anything is read,
    written or deleted there) and returned, to be held until training ends."""
    from legged_envs.train.experiment import dry_build

    if out.exists() and not out.is_dir():
        raise UsageError(f"output {str(out)!r} exists and is not a directory")
    check_device(options.device)
    cfg = config.to_dict()
    runs.check_output_dir(out, cfg)  # refused before the lock file is touched
    runs.check_not_in_use(out)
    dry_build(config, options.device)
    lock = runs.RunLock(out).acquire()
    try:
        runs.check_output_dir(out, cfg)
        runs.start_run(out, cfg, options.command, options.manifest_fields)
    except BaseException:
        lock.release()
        raise
    return lock


def _prepare_resume(out: Path, timesteps: int | None, options: TrainOptions) -> tuple[RunConfig, bool, runs.RunLock]:
    """``(config, from a checkpoint, lock)`` of a run checked for ``--resume`` and made ready."""
    check_device(options.device)
    runs.check_not_in_use(out)
    runs.check_resume(out, timesteps)  # refused before the lock file is touched
    lock = runs.RunLock(out).acquire()
    try:
        point = runs.check_resume(out, timesteps)  # again, as the one writer
        warning = point.warning(PROG)
        if warning is not None:
            print(warning, file=sys.stderr, flush=True)
        if point.ckpt is None:
            print(f"{PROG}: run {out} has no checkpoint yet (stopped before its first); starting it over", flush=True)
        cfg = runs.prepare_resume(out, point, options.command, options.manifest_fields)
        return RunConfig.from_dict(cfg), point.ckpt is not None, lock
    except BaseException:
        lock.release()
        raise


def run(config: RunConfig, output: str | Path | None, options: TrainOptions) -> int:
    """Train a new run of ``config`` in ``output`` (None: ``runs/<env>-<algo>[-residual]-seed<N>``),
    or start over the same run killed before its first checkpoint there. Returns the exit code:
    0, or 2 with the one-line reason on stderr."""
    out = Path(output) if output else default_output(config)
    try:
        lock = _prepare_new(config, out, options)
    except UsageError as exc:
        return report(PROG, exc)
    with lock:
        return _train(config, out, options, False)


def resume(run_dir: str | Path, timesteps: int | None, options: TrainOptions) -> int:
    """Continue the run in ``run_dir`` from its last checkpoint, to ``timesteps`` (None: its
    config's). Returns the exit code, as :func:`run`."""
    out = Path(run_dir)
    try:
        config, from_checkpoint, lock = _prepare_resume(out, timesteps, options)
    except UsageError as exc:
        return report(PROG, exc)
    with lock:
        return _train(config, out, options, from_checkpoint)


def main(argv: list[str] | None = None, *, manifest_fields: dict[str, Any] | None = None) -> int:
    """``legged-train``: the arguments as a :class:`~legged_envs.train.config.RunConfig` (or a run to resume)
    and :class:`TrainOptions`, then :func:`run` (or :func:`resume`)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its message
        return int(exc.code or 0)
    options = TrainOptions(
        command=shlex.join([PROG, *argv]),
        device=args.device,
        threads=args.threads,
        progress_bar=args.progress_bar,
        manifest_fields=manifest_fields,
    )
    try:
        require_train_extra(PROG)
        if args.resume is not None:
            extra = _explicit_flags(parser, args) - RESUME_FLAGS
            if extra:
                raise UsageError(
                    f"--resume takes the run's own config; only --timesteps, --device and "
                    f"--no-progress-bar may be given (got {', '.join(_flag(e) for e in sorted(extra))})"
                )
        else:
            config = settings_from_args(args).resolve()
    except UsageError as exc:
        return report(PROG, exc)
    if args.resume is not None:
        return resume(args.resume, args.timesteps, options)
    return run(config, args.output, options)


def _train(config: RunConfig, out: Path, options: TrainOptions, from_checkpoint: bool) -> int:
    """Train the prepared run (its lock held) and print where its files are."""

    import torch as th

    from legged_envs.train.experiment import run_training

    th.set_num_threads(max(1, options.threads))
    mode = "residual" if config.residual else "scratch"
    print(f"{PROG}: {config.algo} on {config.env_id} ({mode}), {config.timesteps} steps -> {out}")
    summary = run_training(config, out, options.device, options.progress_bar, from_checkpoint)
    best = summary["best_mean_reward"]
    best_text = "n/a" if best is None else f"{best:.1f} at {summary['best_num_timesteps']} steps"
    files = runs.RunFiles(out)
    print(
        f"{PROG}: done: {summary['num_timesteps']} steps, "
        f"{summary['steps_per_second']} steps/s over {summary['steps_this_session']} steps this session; "
        f"best eval return {best_text}\n"
        f"  run dir     {out}\n  final model {files.final_model}\n"
        f"  best model  {files.best} ({files.best_pointer.name})\n  checkpoints {files.checkpoints}\n"
        f"  tensorboard tensorboard --logdir {files.tb}\n"
        f"  load        legged_envs.train.runs.load_run({str(out)!r}, 'best')"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
