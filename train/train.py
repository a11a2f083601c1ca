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

A run directory holds::

    config.yml            resolved configuration (what load_run and --resume rebuild from)
    command.txt           the exact command line(s) that made / resumed the run
    manifest.json         status, latest checkpoint, best, final, summary (written last)
    monitor/              Monitor CSVs (train_<i>.monitor.csv, eval_0.monitor.csv)
    tb/                   TensorBoard logs
    checkpoints/step_<N>/ model.zip, vecnormalize.pkl, env_state.pkl (environments, random
                          generators), replay_buffer.pkl (off-policy; kept in the latest only)
    checkpoints/latest.json  pointer to the last complete checkpoint (written after it)
    best/step_<N>/ + best/best.json   best model by evaluation, with its VecNormalize statistics
    final/                model.zip, vecnormalize.pkl at the end of training
    evaluations.json      evaluation history
    demonstrations.npz    expert demonstrations (with --bc-init)

Every file is written to a temporary file in its directory, fsynced and ``os.replace``-d; the
pointers are updated last, so a run killed at any moment leaves its last checkpoint loadable.
Checkpoints are taken at clean points only (the start of a rollout, after the policy update),
so that ``--resume`` continues *exactly*: the model, optimizer, VecNormalize statistics and
running returns, the environments' full state (the suite's envs pickle their simulator) and the
random generators are restored; with the dummy vec env a resumed run reproduces the
uninterrupted run bit for bit (PPO and SAC checked by the tests).
"""

from __future__ import annotations

import argparse
import difflib
import inspect
import json
import math
import os
import pickle
import random
import shlex
import shutil
import sys
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import legged_envs
from legged_envs import fileio
from legged_envs.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text

PROG = "legged-train"
CONFIG_VERSION = 1

#: keys of the RL Zoo's hyperparameter files that are not constructor arguments
ZOO_EXTRA_KEYS = {
    "n_envs",
    "normalize",
    "n_timesteps",
    "policy",
    "frame_stack",
    "env_wrapper",
    "callback",
    "vec_env_wrapper",
    "noise_type",
    "noise_std",
    "normalize_kwargs",
}
#: Zoo keys this command recognises but does not implement (use rl_zoo3 for them)
UNSUPPORTED_ZOO_KEYS = {"env_wrapper", "callback", "vec_env_wrapper"}
#: keys of this suite's files (residual mode)
SUITE_KEYS = {"residual_scale", "append_expert_action"}
#: constructor arguments set by the command itself, not by hyperparameters
RESERVED_KEYS = {
    "env": "the environment comes from --env",
    "seed": "use --seed",
    "device": "use --device",
    "tensorboard_log": "TensorBoard logs go to <run dir>/tb",
    "verbose": "verbosity is fixed by the command",
    "_init_setup_model": "internal to SB3",
}
#: flags that may be given with --resume (everything else comes from the run's config)
RESUME_FLAGS = {"timesteps", "device", "progress_bar", "resume", "threads"}


#: callables ``hook(model, train_venv)`` run right after training (used by the tests)
END_HOOKS: list = []


class UsageError(Exception):
    """A problem with the command line or the inputs: reported as one line, exit code 2."""


# ------------------------------------------------------------------------------------ algos
def algorithms() -> dict[str, type]:
    from stable_baselines3 import PPO, SAC, TD3

    algos: dict[str, type] = {"ppo": PPO, "sac": SAC, "td3": TD3}
    try:
        from sb3_contrib import TQC

        algos["tqc"] = TQC
    except ImportError:  # pragma: no cover - sb3-contrib is in the train extra
        pass
    return algos


def is_off_policy(algo_cls: type) -> bool:
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    return issubclass(algo_cls, OffPolicyAlgorithm)


def constructor_keys(algo_cls: type) -> set[str]:
    return {k for k in inspect.signature(algo_cls.__init__).parameters if k != "self"}


# ------------------------------------------------------------------------------ atomic I/O
fsync_dir = fileio.fsync_dir
atomic_write = atomic_write_bytes


def read_json(path: Path) -> Any:
    with open(path) as f:
        return json.load(f)


# ------------------------------------------------------------------------- hyperparameters
def default_hyperparams_file(algo: str) -> Path:
    return Path(str(resources.files("train").joinpath("hyperparams", f"{algo}.yml")))


def load_yaml_file(path: Path, what: str) -> Any:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise UsageError(f"cannot read {what} {str(path)!r}: {exc.strerror}") from None
    try:
        # the Zoo's files use !!float tags and merge keys: the safe loader handles both
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()
        raise UsageError(f"malformed YAML in {what} {str(path)!r}: {' '.join(s.strip() for s in first)}") from None


def hyperparams_entry(path: Path, env_id: str, residual: bool, *, allow_default: bool) -> tuple[dict, str]:
    data = load_yaml_file(path, "hyperparameter file")
    if not isinstance(data, dict):
        raise UsageError(f"hyperparameter file {str(path)!r} must map env ids to settings")
    key = f"{env_id}-residual" if residual else env_id
    candidates = [key] + (["default-residual" if residual else "default"] if allow_default else [])
    for k in candidates:
        if k in data:
            entry = data[k] or {}
            if not isinstance(entry, dict):
                raise UsageError(f"entry {k!r} of {str(path)!r} must be a mapping, got {type(entry).__name__}")
            return dict(entry), k
    raise UsageError(
        f"hyperparameter file {str(path)!r} has no entry {' or '.join(map(repr, candidates))}; "
        f"it has {sorted(map(str, data))}"
    )


def parse_key_value(item: str, what: str) -> tuple[str, Any]:
    key, sep, value = item.partition("=")
    key = key.strip()
    if not sep or not key or not key.replace("_", "a").replace(".", "a").isalnum():
        raise UsageError(f"malformed {what} {item!r}: expected key=value (value parsed as YAML)")
    try:
        parsed = yaml.safe_load(value) if value.strip() else None
    except yaml.YAMLError:
        raise UsageError(f"malformed {what} {item!r}: the value is not valid YAML") from None
    return key, parsed


def validate_hyperparams(hp: dict[str, Any], algo: str, algo_cls: type) -> None:
    allowed = (constructor_keys(algo_cls) - set(RESERVED_KEYS)) | ZOO_EXTRA_KEYS | SUITE_KEYS
    for key in hp:
        if key in RESERVED_KEYS:
            raise UsageError(f"hyperparameter {key!r} cannot be set: {RESERVED_KEYS[key]}")
        if key in UNSUPPORTED_ZOO_KEYS:
            raise UsageError(f"hyperparameter {key!r} (an RL Zoo key) is not supported by {PROG}; use rl_zoo3")
        if key not in allowed:
            close = difflib.get_close_matches(key, sorted(allowed), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise UsageError(
                f"unknown hyperparameter {key!r} for {algo}{hint}; valid keys are the arguments of "
                f"{algo_cls.__name__}() and the Zoo's {sorted(ZOO_EXTRA_KEYS)}"
            )


def _schedule(value: Any, key: str):
    """The Zoo's ``lin_<x>`` strings become linear schedules; numbers stay numbers."""
    if isinstance(value, str):
        if value.startswith("lin_"):
            try:
                start = float(value[4:])
            except ValueError:
                raise UsageError(f"hyperparameter {key}={value!r}: expected lin_<number>") from None

            def schedule(progress_remaining: float) -> float:
                return progress_remaining * start

            return schedule
        try:
            return float(value)
        except ValueError:
            raise UsageError(f"hyperparameter {key}={value!r}: expected a number or lin_<number>") from None
    return value


def eval_policy_kwargs(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if isinstance(value, dict):
        return dict(value)
    if not isinstance(value, str):
        raise UsageError(f"policy_kwargs must be a mapping or a string like the Zoo's, got {value!r}")
    import torch as th

    namespace = {"__builtins__": {}, "dict": dict, "list": list, "tuple": tuple, "nn": th.nn, "th": th}
    try:
        result = eval(value, namespace)  # the Zoo's format: "dict(net_arch=[64, 64], ...)"
    except Exception as exc:
        raise UsageError(f"policy_kwargs {value!r} could not be evaluated: {exc}") from None
    if not isinstance(result, dict):
        raise UsageError(f"policy_kwargs {value!r} must evaluate to a dict")
    return result


def normalize_kwargs(hp: dict[str, Any]) -> dict[str, Any] | None:
    """VecNormalize keywords from the Zoo's ``normalize`` (bool or dict string), or None."""
    value = hp.get("normalize", False)
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value.replace("'", '"').replace("True", "true").replace("False", "false"))
        except yaml.YAMLError:
            raise UsageError(f"normalize={hp['normalize']!r}: expected true/false or a dict") from None
    if value is True:
        kwargs: dict[str, Any] = {}
    elif not value:
        return None
    elif isinstance(value, dict):
        kwargs = dict(value)
    else:
        raise UsageError(f"normalize={value!r}: expected true/false or a dict")
    kwargs.update(hp.get("normalize_kwargs") or {})
    if "gamma" in hp and "gamma" not in kwargs:
        kwargs["gamma"] = float(hp["gamma"])  # as the Zoo does
    return kwargs


def algo_kwargs(hp: dict[str, Any], n_envs: int, action_dim: int) -> dict[str, Any]:
    """Constructor keywords from the (validated) hyperparameters."""
    kwargs = {k: v for k, v in hp.items() if k not in ZOO_EXTRA_KEYS | SUITE_KEYS}
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in kwargs:
            kwargs[key] = _schedule(kwargs[key], key)
    if "policy_kwargs" in kwargs:
        kwargs["policy_kwargs"] = eval_policy_kwargs(kwargs["policy_kwargs"])
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    for key in ("buffer_size", "learning_starts", "n_steps", "batch_size", "n_epochs", "gradient_steps"):
        if isinstance(kwargs.get(key), float) and float(kwargs[key]).is_integer():
            kwargs[key] = int(kwargs[key])
    noise_type = hp.get("noise_type")
    if noise_type is not None:
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        std = float(hp.get("noise_std", 0.1))
        cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}.get(noise_type)
        if cls is None:
            raise UsageError(f"noise_type={noise_type!r}: expected 'normal' or 'ornstein-uhlenbeck'")
        kwargs["action_noise"] = cls(mean=np.zeros(action_dim), sigma=std * np.ones(action_dim))
    return kwargs


# --------------------------------------------------------------------------- environments
class SnapshotWrapper(gym.Wrapper):
    """Outermost wrapper of every training sub-env: snapshot / restore everything below it
    (the Monitor's running episode and the whole env stack, simulator included), through
    ``env_method`` so that it works in subprocesses too."""

    _monitor_fields = ("rewards", "needs_reset", "episode_returns", "episode_lengths", "episode_times")

    def get_snapshot(self) -> bytes:
        from stable_baselines3.common.monitor import Monitor

        inner = self.env
        monitor_state = None
        if isinstance(inner, Monitor):
            monitor_state = {k: getattr(inner, k) for k in self._monitor_fields}
            monitor_state["total_steps"] = inner.total_steps
            inner = inner.env
        return pickle.dumps({"env": inner, "monitor": monitor_state})

    def set_snapshot(self, blob: bytes) -> None:
        from stable_baselines3.common.monitor import Monitor

        state = pickle.loads(blob)
        holder = self.env if isinstance(self.env, Monitor) else self
        holder.env.close()
        holder.env = state["env"]
        if state["monitor"] is not None and isinstance(self.env, Monitor):
            for k, v in state["monitor"].items():
                setattr(self.env, k, v)


@dataclass
class EnvFactory:
    """Picklable maker of one sub-environment (for SubprocVecEnv too)."""

    env_id: str
    env_kwargs: dict[str, Any]
    residual_scale: float | None = None
    append_expert_action: bool = False
    monitor_file: str | None = None
    monitor_append: bool = False
    snapshot: bool = False

    def __call__(self) -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        import legged_envs  # noqa: F401  (registers the ids in subprocesses)

        env = gym.make(self.env_id, **self.env_kwargs)
        if self.residual_scale is not None:
            from baselines.residual import ResidualActionWrapper

            env = ResidualActionWrapper(env, scale=self.residual_scale, append_expert_action=self.append_expert_action)
        env = Monitor(env, self.monitor_file, override_existing=not self.monitor_append)
        if self.snapshot:
            env = SnapshotWrapper(env)
        return env


def make_venv(
    cfg: dict[str, Any],
    n_envs: int,
    *,
    vec_env: str = "dummy",
    monitor_prefix: str | None = None,
    monitor_append: bool = False,
    snapshot: bool = False,
):
    """The VecEnv of a run, *without* VecNormalize (see :func:`wrap_normalize`)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    factories = [
        EnvFactory(
            env_id=cfg["env_id"],
            env_kwargs=dict(cfg["env_kwargs"]),
            residual_scale=cfg["residual_scale"] if cfg["residual"] else None,
            append_expert_action=bool(cfg.get("append_expert_action", False)),
            monitor_file=None if monitor_prefix is None else f"{monitor_prefix}_{i}",
            monitor_append=monitor_append,
            snapshot=snapshot,
        )
        for i in range(n_envs)
    ]
    if vec_env == "subproc":
        return SubprocVecEnv(factories)
    return DummyVecEnv(factories)


def wrap_frame_stack(venv, cfg):
    n = cfg["hyperparams"].get("frame_stack")
    if n:
        from stable_baselines3.common.vec_env import VecFrameStack

        return VecFrameStack(venv, int(n))
    return venv


def find_vec_normalize(venv):
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize

    v = venv
    while isinstance(v, VecEnvWrapper):
        if isinstance(v, VecNormalize):
            return v
        v = v.venv
    return None


def base_venv(venv):
    from stable_baselines3.common.vec_env import VecEnvWrapper

    while isinstance(venv, VecEnvWrapper):
        venv = venv.venv
    return venv


# ----------------------------------------------------------------------------- snapshots
def _write_model_dir(
    directory: Path, model, venv, *, env_state: bool, replay_buffer: bool, meta: dict[str, Any]
) -> None:
    """Write model.zip, vecnormalize.pkl (if normalized), env_state.pkl, replay_buffer.pkl and
    meta.json (the completeness marker, last) into ``directory``, each atomically."""
    directory.mkdir(parents=True, exist_ok=True)
    atomic_write(directory / "model.zip", model.save)
    vn = find_vec_normalize(venv)
    if vn is not None:
        atomic_write(directory / "vecnormalize.pkl", lambda f: pickle.dump(vn, f))
    if env_state:
        import torch as th

        state = {
            "envs": venv.env_method("get_snapshot"),
            "vecnormalize_returns": None if vn is None else vn.returns.copy(),
            "rng": {
                "torch": th.get_rng_state(),
                "numpy": np.random.get_state(),  # noqa: NPY002 (SB3 uses the global generator)
                "random": random.getstate(),
                "action_space": model.action_space.np_random.bit_generator.state,
            },
        }
        atomic_write(directory / "env_state.pkl", lambda f: pickle.dump(state, f))
    if replay_buffer:
        from stable_baselines3.common.save_util import save_to_pkl

        atomic_write(directory / "replay_buffer.pkl", lambda f: save_to_pkl(f, model.replay_buffer))
    atomic_write_json(directory / "meta.json", meta)


class RunFiles:
    """Paths and pointer files of a run directory."""

    def __init__(self, root: Path):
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

    def update_manifest(self, **fields: Any) -> None:
        manifest = read_json(self.manifest) if self.manifest.is_file() else {}
        manifest.update(fields)
        atomic_write_json(self.manifest, manifest)


def save_checkpoint(files: RunFiles, model, venv) -> Path:
    steps = int(model.num_timesteps)
    name = f"step_{steps:010d}"
    directory = files.checkpoints / name
    latest = files.latest_checkpoint()
    if latest is not None and latest.name == name:
        return latest
    if directory.exists():  # left over by a run killed while writing it: never pointed to
        shutil.rmtree(directory)
    off_policy = hasattr(model, "replay_buffer") and model.replay_buffer is not None
    _write_model_dir(
        directory,
        model,
        venv,
        env_state=True,
        replay_buffer=off_policy,
        meta={"num_timesteps": steps, "time": time.time()},
    )
    atomic_write_json(files.latest, {"dir": name, "num_timesteps": steps})
    # only the latest checkpoint keeps its (large) replay buffer
    for old in files.checkpoints.glob("step_*/replay_buffer.pkl"):
        if old.parent.name != name:
            old.unlink(missing_ok=True)
    files.update_manifest(latest_checkpoint=name, num_timesteps=steps)
    return directory


def make_callbacks(files: RunFiles, cfg: dict[str, Any], eval_env, start_steps: int):
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import sync_envs_normalization

    save_freq = int(cfg["save_freq"])
    eval_freq = int(cfg["eval_freq"])
    eval_episodes = int(cfg["eval_episodes"])

    class RunCallback(BaseCallback):
        """Atomic checkpoints at clean points, and evaluation with the best model kept."""

        def __init__(self):
            super().__init__()
            self.next_save = (start_steps // save_freq + 1) * save_freq if save_freq > 0 else math.inf
            self.next_eval = (start_steps // eval_freq + 1) * eval_freq if eval_freq > 0 else math.inf
            history = read_json(files.evaluations) if files.evaluations.is_file() else []
            self.history = [h for h in history if h["num_timesteps"] <= start_steps]
            best = read_json(files.best_pointer) if files.best_pointer.is_file() else None
            self.best_mean = -math.inf if best is None else float(best["mean_reward"])
            self.best_steps = None if best is None else int(best["num_timesteps"])

        # the start of a rollout is a clean point: the last update is done, no rollout data
        def _on_rollout_start(self) -> None:
            if self.num_timesteps >= self.next_save:
                save_checkpoint(files, self.model, self.training_env)
                self.next_save = (self.num_timesteps // save_freq + 1) * save_freq

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                self.evaluate()
                self.next_eval = (self.num_timesteps // eval_freq + 1) * eval_freq
            return True

        def evaluate(self) -> None:
            if eval_env is None:
                return
            if find_vec_normalize(self.training_env) is not None:
                sync_envs_normalization(self.training_env, eval_env)
            rewards, lengths = evaluate_policy(
                self.model,
                eval_env,
                n_eval_episodes=eval_episodes,
                deterministic=True,
                return_episode_rewards=True,
            )
            mean, std = float(np.mean(rewards)), float(np.std(rewards))
            steps = int(self.num_timesteps)
            self.history.append(
                {
                    "num_timesteps": steps,
                    "mean_reward": mean,
                    "std_reward": std,
                    "mean_ep_length": float(np.mean(lengths)),
                }
            )
            atomic_write_json(files.evaluations, self.history)
            self.logger.record("eval/mean_reward", mean)
            self.logger.record("eval/mean_ep_length", float(np.mean(lengths)))
            if mean > self.best_mean:
                self.best_mean, self.best_steps = mean, steps
                name = f"step_{steps:010d}"
                _write_model_dir(
                    files.best / name,
                    self.model,
                    self.training_env,
                    env_state=False,
                    replay_buffer=False,
                    meta={"num_timesteps": steps, "mean_reward": mean},
                )
                atomic_write_json(files.best_pointer, {"dir": name, "num_timesteps": steps, "mean_reward": mean})
                for old in files.best.glob("step_*"):
                    if old.name != name:
                        shutil.rmtree(old, ignore_errors=True)
                files.update_manifest(best={"dir": name, "num_timesteps": steps, "mean_reward": mean})
            if self.verbose:
                print(f"eval at {steps} steps: {mean:.1f} +- {std:.1f}")

    return RunCallback()


# ------------------------------------------------------------------------------ config
def build_config(args: argparse.Namespace) -> dict[str, Any]:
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
    shipped = default_hyperparams_file(algo)
    if args.hyperparams is not None:
        hp, key = hyperparams_entry(Path(args.hyperparams), env_id, args.residual, allow_default=True)
        source = {"file": str(Path(args.hyperparams).resolve()), "key": key}
    else:
        hp, key = hyperparams_entry(shipped, env_id, args.residual, allow_default=True)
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
    elif "residual_scale" in hp or "append_expert_action" in hp:
        raise UsageError("residual_scale / append_expert_action need --residual")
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
    if args.bc_init and hp.get("frame_stack"):
        raise UsageError("--bc-init does not support frame_stack")
    normalize_kwargs(hp)  # validates
    return {
        "config_version": CONFIG_VERSION,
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


#: config keys that may differ between two invocations of the same run
VOLATILE_KEYS = {"timesteps", "hyperparams_source"}


def comparable(cfg: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in cfg.items() if k not in VOLATILE_KEYS}
    out["hyperparams"] = {k: v for k, v in cfg["hyperparams"].items() if k != "n_timesteps"}
    return out


def read_config(run_dir: Path) -> dict[str, Any]:
    path = RunFiles(run_dir).config
    if not path.is_file():
        raise UsageError(f"{str(run_dir)!r} is not a run directory (no config.yml)")
    try:
        cfg = yaml.safe_load(path.read_text())
    except yaml.YAMLError:
        raise UsageError(f"{str(path)!r} is corrupt (malformed YAML)") from None
    needed = {"env_id", "algo", "residual", "residual_scale", "env_kwargs", "hyperparams", "seed", "n_envs"}
    if not isinstance(cfg, dict) or not needed <= set(cfg):
        raise UsageError(f"{str(path)!r} is not a legged-train config")
    return cfg


def dump_config(cfg: dict[str, Any]) -> str:
    return yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None)


# ------------------------------------------------------------------------------ building
def build_model(cfg: dict[str, Any], venv, device: str, tensorboard_log: str | None):
    algo_cls = algorithms()[cfg["algo"]]
    hp = cfg["hyperparams"]
    kwargs = algo_kwargs(hp, cfg["n_envs"], int(np.prod(venv.action_space.shape)))
    policy = hp.get("policy", "MlpPolicy")
    return algo_cls(policy, venv, seed=cfg["seed"], device=device, tensorboard_log=tensorboard_log, verbose=0, **kwargs)


def wrap_normalize(venv, cfg, *, training: bool):
    from stable_baselines3.common.vec_env import VecNormalize

    kwargs = normalize_kwargs(cfg["hyperparams"])
    if kwargs is None:
        return venv
    return VecNormalize(venv, training=training, **kwargs)


def dry_build(cfg: dict[str, Any], device: str) -> None:
    """Build the env and the model once in memory, writing nothing, so that bad env kwargs
    or hyperparameter values fail before the run directory is touched."""
    try:
        venv = make_venv(cfg, 1)
    except (TypeError, ValueError, FileNotFoundError, gym.error.Error) as exc:
        raise UsageError(f"cannot make {cfg['env_id']} with env kwargs {cfg['env_kwargs']}: {exc}") from None
    try:
        venv = wrap_normalize(wrap_frame_stack(venv, cfg), cfg, training=True)
        dry = dict(cfg, n_envs=1)
        hp = dict(cfg["hyperparams"])
        if "buffer_size" in hp:
            hp["buffer_size"] = 1  # do not allocate a replay buffer for the check
        dry["hyperparams"] = hp
        build_model(dry, venv, device, None)
    except UsageError:
        raise
    except (TypeError, ValueError, AssertionError, KeyError, RuntimeError) as exc:
        raise UsageError(f"invalid hyperparameters for {cfg['algo']}: {type(exc).__name__}: {exc}") from None
    finally:
        venv.close()


def check_output_dir(out: Path, cfg: dict[str, Any]) -> None:
    if not out.exists():
        return
    if not out.is_dir():
        raise UsageError(f"output {str(out)!r} exists and is not a directory")
    files = RunFiles(out)
    if not files.config.is_file():
        if any(out.iterdir()):
            raise UsageError(f"output dir {str(out)!r} is not empty and holds no legged-train run; refusing")
        return
    old = read_config(out)
    if comparable(old) != comparable(cfg):
        diff = sorted(
            k for k in set(comparable(old)) | set(comparable(cfg)) if comparable(old).get(k) != comparable(cfg).get(k)
        )
        raise UsageError(f"output dir {str(out)!r} holds a different run (differs in {', '.join(diff)}); refusing")
    if files.final.is_dir():
        raise UsageError(f"output dir {str(out)!r} holds this run, already finished; use another --output")
    if files.latest.is_file():
        raise UsageError(f"output dir {str(out)!r} holds this run, unfinished; continue it with --resume {out}")


def load_checkpoint_files(ckpt: Path, cfg: dict[str, Any]) -> None:
    needed = ["model.zip", "env_state.pkl", "meta.json"]
    if normalize_kwargs(cfg["hyperparams"]) is not None:
        needed.append("vecnormalize.pkl")
    if is_off_policy(algorithms()[cfg["algo"]]):
        needed.append("replay_buffer.pkl")
    missing = [n for n in needed if not (ckpt / n).is_file()]
    if missing:
        raise UsageError(f"checkpoint {str(ckpt)!r} is incomplete (missing {', '.join(missing)})")
    from stable_baselines3.common.save_util import load_from_zip_file

    try:
        data, params, _ = load_from_zip_file(ckpt / "model.zip", device="cpu")
        if data is None or not params:
            raise ValueError("model.zip lacks the model's data or parameters")
        for name in ("env_state.pkl", "vecnormalize.pkl"):
            if (ckpt / name).is_file():
                with open(ckpt / name, "rb") as f:
                    pickle.load(f)
        read_json(ckpt / "meta.json")
    except Exception as exc:
        raise UsageError(f"checkpoint {str(ckpt)!r} is corrupt: {type(exc).__name__}: {exc}") from None


# ------------------------------------------------------------------------------- training
def run_training(cfg: dict[str, Any], out: Path, device: str, progress_bar: bool, resume: bool) -> dict:
    import torch as th

    algos = algorithms()
    algo_cls = algos[cfg["algo"]]
    files = RunFiles(out)
    t_setup = time.time()
    # --- environments
    ckpt = files.latest_checkpoint() if resume else None
    venv = make_venv(
        cfg,
        cfg["n_envs"],
        vec_env=cfg["vec_env"],
        monitor_prefix=str(files.monitor / "train"),
        monitor_append=resume,
        snapshot=True,
    )
    venv = wrap_frame_stack(venv, cfg)
    if ckpt is not None and (ckpt / "vecnormalize.pkl").is_file():
        from stable_baselines3.common.vec_env import VecNormalize

        venv = VecNormalize.load(str(ckpt / "vecnormalize.pkl"), venv)
        venv.training = True
    else:
        venv = wrap_normalize(venv, cfg, training=True)
    eval_env = None
    if cfg["eval_freq"] > 0:
        eval_env = make_venv(cfg, 1, monitor_prefix=str(files.monitor / "eval"), monitor_append=resume)
        eval_env = wrap_frame_stack(eval_env, cfg)
        eval_env = wrap_normalize(eval_env, cfg, training=False)
        if find_vec_normalize(eval_env) is not None:
            find_vec_normalize(eval_env).norm_reward = False
        eval_env.seed(cfg["seed"] + 10_000)

    # --- model
    bc_info = None
    if ckpt is not None:
        with open(ckpt / "env_state.pkl", "rb") as f:
            state = pickle.load(f)
        for i, blob in enumerate(state["envs"]):
            venv.env_method("set_snapshot", blob, indices=[i])
        vn = find_vec_normalize(venv)
        if vn is not None and state["vecnormalize_returns"] is not None:
            vn.returns = state["vecnormalize_returns"].copy()
        model = algo_cls.load(
            str(ckpt / "model.zip"), env=venv, device=device, force_reset=False, tensorboard_log=str(files.tb)
        )
        base_venv(venv)._reset_seeds()  # load() re-seeds the envs' *next reset*: undo
        rng = state["rng"]
        th.set_rng_state(rng["torch"])
        np.random.set_state(rng["numpy"])  # noqa: NPY002
        random.setstate(rng["random"])
        model.action_space.np_random.bit_generator.state = rng["action_space"]
        if is_off_policy(algo_cls):
            model.load_replay_buffer(str(ckpt / "replay_buffer.pkl"))
        start_steps = int(model.num_timesteps)
    else:
        model = build_model(cfg, venv, device, str(files.tb))
        start_steps = 0
        if cfg["bc_init"]:
            bc_info = behaviour_clone_init(cfg, model, venv, files)
    callback = make_callbacks(files, cfg, eval_env, start_steps)
    remaining = cfg["timesteps"] - start_steps
    files.update_manifest(status="running", algo=cfg["algo"], env_id=cfg["env_id"], num_timesteps=start_steps)
    t0 = time.time()
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=callback,
            reset_num_timesteps=ckpt is None,
            tb_log_name="run",
            progress_bar=progress_bar,
        )
    wall = time.time() - t0
    for hook in END_HOOKS:
        hook(model, venv)
    steps_done = int(model.num_timesteps) - start_steps
    # --- the end: a last evaluation, a checkpoint, the final model
    if eval_env is not None and (not callback.history or callback.history[-1]["num_timesteps"] != model.num_timesteps):
        callback.evaluate()
    save_checkpoint(files, model, venv)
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
    summary = {
        "num_timesteps": int(model.num_timesteps),
        "steps_this_session": steps_done,
        "train_seconds": round(wall, 2),
        "setup_seconds": round(t0 - t_setup, 2),
        "steps_per_second": round(steps_done / wall, 1) if wall > 0 else None,
        "best_mean_reward": None if callback.best_steps is None else callback.best_mean,
        "best_num_timesteps": callback.best_steps,
        "bc": bc_info,
    }
    files.update_manifest(status="finished", final="final", summary=summary)
    venv.close()
    if eval_env is not None:
        eval_env.close()
    return summary


def behaviour_clone_init(cfg: dict[str, Any], model, venv, files: RunFiles) -> dict[str, Any]:
    """Expert demonstrations (raw observations) -> VecNormalize statistics -> BC of the policy."""
    from baselines.policies import behavior_clone, collect_demonstrations, save_demonstrations

    bc = cfg["bc"]
    n_envs = cfg["n_envs"]
    demo_env = make_venv(cfg, n_envs)  # raw observations, no monitor: not part of the learning curve
    try:
        demos = collect_demonstrations(demo_env, max(1, math.ceil(bc["steps"] / n_envs)), seed=cfg["seed"] + 20_000)
    finally:
        demo_env.close()
    save_demonstrations(files.demonstrations, demos)
    obs = demos["observations"]
    vn = find_vec_normalize(venv)
    if vn is not None and vn.norm_obs:
        vn.obs_rms.update(obs)  # start normalization from the expert's state distribution
        obs = vn.normalize_obs(obs)
    losses = behavior_clone(model, obs, demos["actions"], epochs=bc["epochs"], log_std=bc["log_std"], seed=cfg["seed"])
    expert_return = float(demos["rewards"].sum() / max(1, demos["dones"].sum()))
    return {**losses, "n_samples": len(obs), "expert_return_per_episode": expert_return}


# ---------------------------------------------------------------------------------- load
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
    from stable_baselines3.common.vec_env import VecNormalize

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
    if directory is None or not (directory / "model.zip").is_file():
        raise FileNotFoundError(f"run {str(run_dir)!r} has no {which} model")
    venv = wrap_frame_stack(make_venv(cfg, n_envs), cfg)
    if normalize_kwargs(cfg["hyperparams"]) is not None:
        stats = directory / "vecnormalize.pkl"
        if not stats.is_file():
            raise FileNotFoundError(f"{str(directory)!r} lacks vecnormalize.pkl, which the run's config needs")
        venv = VecNormalize.load(str(stats), venv)
        venv.training = False
        venv.norm_reward = False
    if seed is not None:
        venv.seed(seed)
    model = algorithms()[cfg["algo"]].load(str(directory / "model.zip"), env=venv, device=device)
    return model, venv


# ----------------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Train an SB3 agent on a legged_envs environment, from scratch or as a residual on the expert.",
        epilog="Hyperparameter overrides: positional key=value or --set key=value (values parsed as YAML).",
    )
    p.add_argument("overrides", nargs="*", default=[], metavar="key=value", help="hyperparameter overrides")
    p.add_argument("--env", help=f"environment id ({', '.join(legged_envs.ENV_IDS)})")
    p.add_argument("--algo", help="ppo, sac, td3 or tqc")
    p.add_argument("--residual", action="store_true", help="learn a residual on the expert's action")
    p.add_argument("--residual-scale", type=float, default=None, help="residual scale (default: from hyperparams, 0.3)")
    p.add_argument("--bc-init", action="store_true", help="initialize the policy by behaviour cloning of the expert")
    p.add_argument("--bc-steps", type=int, default=20_000, help="expert steps recorded for --bc-init")
    p.add_argument("--bc-epochs", type=int, default=20, help="epochs of behaviour cloning")
    p.add_argument("--bc-log-std", type=float, default=-2.0, help="PPO log_std after behaviour cloning")
    p.add_argument("--timesteps", type=int, default=None, help="total environment steps (default: n_timesteps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=None, help="parallel environments (default: n_envs)")
    p.add_argument("--vec-env", choices=("dummy", "subproc"), default="dummy")
    p.add_argument("--env-kwargs", nargs="+", default=[], metavar="key=value", help="environment keywords")
    p.add_argument("--hyperparams", metavar="FILE", help="YAML file in the RL Zoo's format")
    p.add_argument("--set", action="append", default=[], metavar="key=value", help="hyperparameter override")
    p.add_argument("--output", metavar="DIR", help="run directory (default: runs/<env>-<algo>[-residual]-seed<N>)")
    p.add_argument("--eval-freq", type=int, default=10_000, help="evaluate every N steps (0: never)")
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--save-freq", type=int, default=50_000, help="checkpoint every N steps (0: only at the end)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue a run from its last checkpoint")
    p.add_argument("--device", default="cpu")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1: fastest for small MLPs)")
    p.add_argument("--no-progress-bar", dest="progress_bar", action="store_false")
    return p


def _explicit_flags(parser: argparse.ArgumentParser, args: argparse.Namespace) -> set[str]:
    return {a.dest for a in parser._actions if a.dest != "help" and getattr(args, a.dest, None) != a.default}


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its message
        return int(exc.code or 0)
    command = shlex.join([PROG, *argv])
    try:
        if args.resume is not None:
            extra = _explicit_flags(parser, args) - RESUME_FLAGS
            if extra:
                raise UsageError(
                    f"--resume takes the run's own config; only --timesteps, --device and "
                    f"--no-progress-bar may be given (got {', '.join(_flag(e) for e in sorted(extra))})"
                )
            out = Path(args.resume)
            cfg = read_config(out)
            files = RunFiles(out)
            try:
                ckpt = files.latest_checkpoint()
            except (OSError, ValueError, KeyError) as exc:
                raise UsageError(f"{str(files.latest)!r} is corrupt: {exc}") from None
            if ckpt is None:
                raise UsageError(f"run {str(out)!r} has no checkpoint to resume from")
            if not ckpt.is_dir():
                raise UsageError(f"checkpoint {str(ckpt)!r} named by latest.json is missing")
            load_checkpoint_files(ckpt, cfg)
            if args.timesteps is not None:
                if args.timesteps < 1:
                    raise UsageError(f"timesteps must be a positive integer, got {args.timesteps}")
                cfg["timesteps"] = int(args.timesteps)
                cfg["hyperparams"]["n_timesteps"] = int(args.timesteps)
            ckpt_steps = int(read_json(ckpt / "meta.json")["num_timesteps"])
            if cfg["timesteps"] <= ckpt_steps and files.final.is_dir():
                raise UsageError(
                    f"run {str(out)!r} is finished at {ckpt_steps} steps; "
                    f"pass --timesteps N > {ckpt_steps} to extend it"
                )
            if files.final.is_dir():
                shutil.rmtree(files.final)  # being extended: the final model will be rewritten
            atomic_write_text(files.config, dump_config(cfg))
            previous = files.command.read_text() if files.command.is_file() else ""
            atomic_write_text(files.command, previous + command + "\n")
            resume = True
        else:
            cfg = build_config(args)
            out = Path(
                args.output
                or Path("runs")
                / (f"{cfg['env_id']}-{cfg['algo']}{'-residual' if cfg['residual'] else ''}-seed{cfg['seed']}")
            )
            check_output_dir(out, cfg)
            dry_build(cfg, args.device)
            files = RunFiles(out)
            if files.config.is_file():  # this run, killed before its first checkpoint: start over
                for stale in (files.best, files.checkpoints, files.tb, files.monitor, files.final):
                    shutil.rmtree(stale, ignore_errors=True)
                for stale in (files.evaluations, files.manifest, files.demonstrations):
                    stale.unlink(missing_ok=True)
            out.mkdir(parents=True, exist_ok=True)
            atomic_write_text(files.config, dump_config(cfg))
            atomic_write_text(files.command, command + "\n")
            files.update_manifest(status="starting", created=time.time())
            resume = False
    except UsageError as exc:
        print(f"{PROG}: error: {' '.join(str(exc).split())}", file=sys.stderr)  # one line
        return 2

    import torch as th

    th.set_num_threads(max(1, args.threads))
    mode = "residual" if cfg["residual"] else "scratch"
    print(f"{PROG}: {cfg['algo']} on {cfg['env_id']} ({mode}), {cfg['timesteps']} steps -> {out}")
    summary = run_training(cfg, out, args.device, args.progress_bar, resume)
    best = summary["best_mean_reward"]
    best_text = "n/a" if best is None else f"{best:.1f} at {summary['best_num_timesteps']} steps"
    print(
        f"{PROG}: done: {summary['num_timesteps']} steps, "
        f"{summary['steps_per_second']} steps/s over {summary['steps_this_session']} steps this session; "
        f"best eval return {best_text}\n"
        f"  run dir     {out}\n  final model {out / 'final' / 'model.zip'}\n"
        f"  best model  {out / 'best'} (best.json)\n  checkpoints {out / 'checkpoints'}\n"
        f"  tensorboard tensorboard --logdir {out / 'tb'}\n"
        f"  load        train.train.load_run({str(out)!r}, 'best')"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
