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

This module is the command line (as ``rl_zoo3/train.py``): arguments, the resolved config
(:func:`build_config`) and the output directory. The rest lives where the RL Zoo keeps it:
:mod:`train.hyperparams` (the Zoo's files), :mod:`train.vecenv` (environments),
:mod:`train.runs` (the run directory, checkpoints, :func:`~train.runs.load_run`),
:mod:`train.callbacks` and :mod:`train.experiment` (model, training, resume; the Zoo's
``exp_manager``). It imports SB3 only once :func:`~train.usage.require_train_extra` has found
the ``train`` extra, so that without it the command ends in one line, not a traceback.
"""

from __future__ import annotations

import argparse
import difflib
import math
import shlex
import sys
from pathlib import Path
from typing import Any

import legged_envs
from train import runs
from train.hyperparams import (
    RESIDUAL_KEYS,
    algorithms,
    default_hyperparams_file,
    hyperparams_entry,
    normalize_kwargs,
    parse_key_value,
    validate_hyperparams,
)
from train.usage import DefaultsHelpFormatter, UsageError, report, require_train_extra

PROG = "legged-train"
#: flags that may be given with --resume (everything else comes from the run's config)
RESUME_FLAGS = {"timesteps", "device", "progress_bar", "resume", "threads"}


# ------------------------------------------------------------------------------ config
def build_config(args: argparse.Namespace) -> dict[str, Any]:
    """The resolved configuration of a new run (what ``config.yml`` holds), every input checked."""
    env_id = args.env
    if env_id is None:
        raise UsageError("--env is required (or --resume RUN_DIR)")
    if env_id not in legged_envs.ENV_IDS:
        close = difflib.get_close_matches(env_id, legged_envs.ENV_IDS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise UsageError(f"unknown env id {env_id!r}{hint}; available: {', '.join(legged_envs.ENV_IDS)}")
    algos = algorithms()
    algo = (args.algo or "").lower()
    if algo not in algos:
        raise UsageError(f"unknown algorithm {args.algo!r}; available: {', '.join(algos)}")
    algo_cls = algos[algo]

    env_kwargs = dict(parse_key_value(item, "--env-kwargs entry") for item in args.env_kwargs)
    if args.hyperparams is not None:
        hp, key = hyperparams_entry(Path(args.hyperparams), env_id, args.residual, allow_default=True)
        source = {"file": str(Path(args.hyperparams).resolve()), "key": key}
    else:
        hp, key = hyperparams_entry(default_hyperparams_file(algo), env_id, args.residual, allow_default=True)
        source = {"file": f"train/hyperparams/{algo}.yml (shipped)", "key": key}
    overrides = [parse_key_value(item, "override") for item in [*args.overrides, *args.set]]
    for k, v in overrides:
        hp[k] = v
    if args.n_envs is not None:
        hp["n_envs"] = args.n_envs
    if args.timesteps is not None:
        hp["n_timesteps"] = args.timesteps
    validate_hyperparams(hp, algo, algo_cls)
    if args.residual_scale is not None:
        if not args.residual:
            raise UsageError("--residual-scale needs --residual")
        hp["residual_scale"] = args.residual_scale
    if args.residual:
        hp.setdefault("residual_scale", 0.3)
        scale = hp["residual_scale"]
        if not (isinstance(scale, int | float) and math.isfinite(scale) and scale >= 0):
            raise UsageError(f"residual scale must be a finite number >= 0, got {scale!r}")
    elif RESIDUAL_KEYS & set(hp):
        raise UsageError(f"{' / '.join(sorted(RESIDUAL_KEYS & set(hp)))} need --residual")
    n_envs = hp.get("n_envs", 1)
    if not (isinstance(n_envs, int) and n_envs >= 1):
        raise UsageError(f"n_envs must be a positive integer, got {n_envs!r}")
    timesteps = hp.get("n_timesteps", 100_000)
    if not (isinstance(timesteps, int | float) and timesteps >= 1 and float(timesteps).is_integer()):
        raise UsageError(f"timesteps must be a positive integer, got {timesteps!r}")
    hp["n_timesteps"] = int(timesteps)
    for name in ("eval_freq", "save_freq", "eval_episodes", "bc_steps", "bc_epochs"):
        if getattr(args, name) < 0:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 0, got {getattr(args, name)}")
    if args.eval_freq > 0 and args.eval_episodes < 1:
        raise UsageError(f"--eval-episodes must be >= 1 when --eval-freq > 0, got {args.eval_episodes}")
    if args.bc_init and hp.get("frame_stack"):
        raise UsageError("--bc-init does not support frame_stack")
    normalize_kwargs(hp)  # validates
    return {
        "config_version": runs.CONFIG_VERSION,
        "env_id": env_id,
        "algo": algo,
        "residual": bool(args.residual),
        "residual_scale": float(hp["residual_scale"]) if args.residual else None,
        "append_expert_action": bool(hp.get("append_expert_action", False)) if args.residual else False,
        "env_kwargs": env_kwargs,
        "seed": int(args.seed),
        "n_envs": int(n_envs),
        "vec_env": args.vec_env,
        "timesteps": int(hp["n_timesteps"]),
        "eval_freq": int(args.eval_freq),
        "eval_episodes": int(args.eval_episodes),
        "save_freq": int(args.save_freq),
        "bc_init": bool(args.bc_init),
        "bc": {"steps": int(args.bc_steps), "epochs": int(args.bc_epochs), "log_std": float(args.bc_log_std)}
        if args.bc_init
        else None,
        "hyperparams": hp,
        "hyperparams_source": source,
    }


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


def default_output(cfg: dict[str, Any]) -> Path:
    return Path("runs") / f"{cfg['env_id']}-{cfg['algo']}{'-residual' if cfg['residual'] else ''}-seed{cfg['seed']}"


def prepare(
    parser: argparse.ArgumentParser, args: argparse.Namespace, command: str, manifest_fields: dict[str, Any] | None
) -> tuple[dict, Path, bool, runs.RunLock]:
    """``(config, run dir, resume, lock)``: a new run's config and directory written, or a run
    checked for ``--resume``; the run directory's writer lock is taken before anything is read,
    written or deleted there, and held by the caller until training ends."""
    from train.experiment import dry_build

    if args.resume is not None:
        extra = _explicit_flags(parser, args) - RESUME_FLAGS
        if extra:
            raise UsageError(
                f"--resume takes the run's own config; only --timesteps, --device and "
                f"--no-progress-bar may be given (got {', '.join(_flag(e) for e in sorted(extra))})"
            )
        out = Path(args.resume)
        check_device(args.device)
        runs.check_not_in_use(out)
        runs.check_resume(out, args.timesteps)  # refused before the lock file is touched
        lock = runs.RunLock(out).acquire()
        try:
            point = runs.check_resume(out, args.timesteps)  # again, as the one writer
            warning = point.warning(PROG)
            if warning is not None:
                print(warning, file=sys.stderr, flush=True)
            if point.ckpt is None:
                print(
                    f"{PROG}: run {out} has no checkpoint yet (stopped before its first); starting it over", flush=True
                )
            return runs.prepare_resume(out, point, command, manifest_fields), out, point.ckpt is not None, lock
        except BaseException:
            lock.release()
            raise
    cfg = build_config(args)
    out = Path(args.output) if args.output else default_output(cfg)
    if out.exists() and not out.is_dir():
        raise UsageError(f"output {str(out)!r} exists and is not a directory")
    check_device(args.device)
    runs.check_output_dir(out, cfg)  # refused before the lock file is touched
    runs.check_not_in_use(out)
    dry_build(cfg, args.device)
    lock = runs.RunLock(out).acquire()
    try:
        runs.check_output_dir(out, cfg)
        runs.start_run(out, cfg, command, manifest_fields)
    except BaseException:
        lock.release()
        raise
    return cfg, out, False, lock


def main(argv: list[str] | None = None, *, manifest_fields: dict[str, Any] | None = None) -> int:
    """``legged-train``; ``manifest_fields`` are recorded in the run's manifest from its first write
    on, and again on resume (a sweep records there where the run ran)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its message
        return int(exc.code or 0)
    try:
        require_train_extra(PROG)
        cfg, out, resume, lock = prepare(parser, args, shlex.join([PROG, *argv]), manifest_fields)
    except UsageError as exc:
        return report(PROG, exc)
    with lock:
        return _train(cfg, out, args, resume)


def _train(cfg: dict[str, Any], out: Path, args: argparse.Namespace, resume: bool) -> int:
    """Train the prepared run (its lock held) and print where its files are."""

    import torch as th

    from train.experiment import run_training

    th.set_num_threads(max(1, args.threads))
    mode = "residual" if cfg["residual"] else "scratch"
    print(f"{PROG}: {cfg['algo']} on {cfg['env_id']} ({mode}), {cfg['timesteps']} steps -> {out}")
    summary = run_training(cfg, out, args.device, args.progress_bar, resume)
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
        f"  load        train.runs.load_run({str(out)!r}, 'best')"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
