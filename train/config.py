"""What a ``legged-train`` run is: :class:`RunConfig`, resolved from :class:`RunSettings`.

:class:`RunSettings` holds what is asked for a new run, as ``legged-train``'s flags say it (a
hyperparameter file, ``key=value`` overrides, the step budget, ...); :meth:`RunSettings.resolve`
checks every input and resolves the hyperparameters (the RL Zoo's file entry, then the
overrides) into a :class:`RunConfig`, what the run is. A run directory's ``config.yml`` holds
:meth:`RunConfig.to_dict` (:func:`legged_envs.train.runs.start_run`); :meth:`RunConfig.from_dict` reads one
back. ``legged-train`` (:mod:`legged_envs.train.train`) turns its arguments into these, and
``legged-sweep``, ``legged-compare`` and ``legged-tune`` build them directly and call
:func:`legged_envs.train.train.run`.

The residual scale's rule (a finite number >= 0) is :func:`check_residual_scale`, checked where a
config is resolved and where a :class:`RunConfig` is made.

Like the rest of :mod:`legged_envs.train.runs`'s reading side, this module needs only the core install until
:meth:`RunSettings.resolve` looks the algorithm up (SB3).
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import legged_envs
from legged_envs.train.hyperparams import (
    RESIDUAL_KEYS,
    algorithms,
    default_hyperparams_file,
    hyperparams_entry,
    normalize_kwargs,
    parse_key_value,
    validate_hyperparams,
)
from legged_envs.train.usage import UsageError

#: the version of config.yml's format
CONFIG_VERSION = 1
#: a residual run's scale when neither the entry nor the settings give one
DEFAULT_RESIDUAL_SCALE = 0.3
VEC_ENVS = ("dummy", "subproc")


def check_residual_scale(scale: Any) -> None:
    """Raise :class:`UsageError` unless ``scale`` is a residual scale: a finite number >= 0."""
    if not (isinstance(scale, int | float) and math.isfinite(scale) and scale >= 0):
        raise UsageError(f"residual scale must be a finite number >= 0, got {scale!r}")


@dataclass(frozen=True)
class BCSettings:
    """Behaviour cloning of the expert before training (``--bc-init``)."""

    steps: int = 20_000
    epochs: int = 20
    log_std: float = -2.0


@dataclass(frozen=True)
class RunConfig:
    """A run, resolved: what ``config.yml`` holds, field for field and in its order.

    The mappings (``env_kwargs``, ``hyperparams``, ``hyperparams_source``) are the run's own:
    make another config with :func:`dataclasses.replace` rather than change them.
    """

    env_id: str
    algo: str
    residual: bool
    residual_scale: float | None
    append_expert_action: bool
    env_kwargs: dict[str, Any]
    seed: int
    n_envs: int
    vec_env: str
    timesteps: int
    eval_freq: int
    eval_episodes: int
    save_freq: int
    bc_init: bool
    bc: BCSettings | None
    hyperparams: dict[str, Any]
    hyperparams_source: dict[str, Any] = field(default_factory=dict)
    config_version: int = CONFIG_VERSION

    def __post_init__(self) -> None:
        if self.residual:
            check_residual_scale(self.residual_scale)
        elif self.residual_scale is not None:
            raise UsageError("a residual scale needs a residual run")

    @property
    def sub_env_residual_scale(self) -> float | None:
        """The scale of each sub-env's residual wrapper; None: no wrapper (a plain run)."""
        return self.residual_scale if self.residual else None

    def to_dict(self) -> dict[str, Any]:
        """The ``config.yml`` mapping (a copy), keys in the file's order."""
        return {
            "config_version": self.config_version,
            "env_id": self.env_id,
            "algo": self.algo,
            "residual": self.residual,
            "residual_scale": self.residual_scale,
            "append_expert_action": self.append_expert_action,
            "env_kwargs": copy.deepcopy(self.env_kwargs),
            "seed": self.seed,
            "n_envs": self.n_envs,
            "vec_env": self.vec_env,
            "timesteps": self.timesteps,
            "eval_freq": self.eval_freq,
            "eval_episodes": self.eval_episodes,
            "save_freq": self.save_freq,
            "bc_init": self.bc_init,
            "bc": None if self.bc is None else dataclasses.asdict(self.bc),
            "hyperparams": copy.deepcopy(self.hyperparams),
            "hyperparams_source": copy.deepcopy(self.hyperparams_source),
        }

    @classmethod
    def from_dict(cls, cfg: dict[str, Any]) -> RunConfig:
        """The config of a ``config.yml`` mapping (as :func:`legged_envs.train.runs.read_config` reads it);
        keys an older file lacks take the values the code read them with."""
        bc = cfg.get("bc")
        return cls(
            env_id=cfg["env_id"],
            algo=cfg["algo"],
            residual=cfg["residual"],
            residual_scale=cfg["residual_scale"],
            append_expert_action=bool(cfg.get("append_expert_action", False)),
            env_kwargs=copy.deepcopy(cfg["env_kwargs"]),
            seed=cfg["seed"],
            n_envs=cfg["n_envs"],
            vec_env=cfg.get("vec_env", "dummy"),
            timesteps=cfg.get("timesteps", cfg["hyperparams"].get("n_timesteps")),
            eval_freq=cfg.get("eval_freq", 0),
            eval_episodes=cfg.get("eval_episodes", 0),
            save_freq=cfg.get("save_freq", 0),
            bc_init=bool(cfg.get("bc_init", False)),
            bc=None if not bc else BCSettings(**bc),
            hyperparams=copy.deepcopy(cfg["hyperparams"]),
            hyperparams_source=copy.deepcopy(cfg.get("hyperparams_source", {})),
            config_version=cfg.get("config_version", CONFIG_VERSION),
        )


def as_config(cfg: RunConfig | dict[str, Any]) -> RunConfig:
    """``cfg`` as a :class:`RunConfig` (a ``config.yml`` mapping is read with :meth:`RunConfig.from_dict`)."""
    return cfg if isinstance(cfg, RunConfig) else RunConfig.from_dict(cfg)


def check_ids(env_id: str | None, algo: str | None) -> None:
    """Raise :class:`UsageError` unless ``env_id`` is one of the suite's and ``algo`` an algorithm."""
    if env_id is None:
        raise UsageError("--env is required (or --resume RUN_DIR)")
    if env_id not in legged_envs.ENV_IDS:
        close = difflib.get_close_matches(env_id, legged_envs.ENV_IDS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise UsageError(f"unknown env id {env_id!r}{hint}; available: {', '.join(legged_envs.ENV_IDS)}")
    algos = algorithms()
    if (algo or "").lower() not in algos:
        raise UsageError(f"unknown algorithm {algo!r}; available: {', '.join(algos)}")


@dataclass(frozen=True)
class RunSettings:
    """What is asked for a new run, as ``legged-train``'s flags say it (their names and defaults).

    ``env_kwargs`` and ``overrides`` are ``key=value`` items, each value read as YAML (as on the
    command line); ``hyperparams`` is a file in the RL Zoo's format (None: the shipped file of the
    algorithm). :meth:`resolve` gives the :class:`RunConfig`.
    """

    env: str | None
    algo: str | None
    residual: bool = False
    residual_scale: float | None = None
    env_kwargs: tuple[str, ...] = ()
    hyperparams: str | None = None
    overrides: tuple[str, ...] = ()
    n_envs: int | None = None
    timesteps: int | None = None
    seed: int = 0
    vec_env: str = "dummy"
    eval_freq: int = 10_000
    eval_episodes: int = 5
    save_freq: int = 50_000
    bc_init: bool = False
    bc_steps: int = 20_000
    bc_epochs: int = 20
    bc_log_std: float = -2.0

    def resolve(self) -> RunConfig:
        """The run's config, every input checked (:class:`UsageError`, the first problem found)."""
        check_ids(self.env, self.algo)
        env_id, algo = self.env, self.algo.lower()
        env_kwargs = dict(parse_key_value(item, "--env-kwargs entry") for item in self.env_kwargs)
        hp, source = self._entry(env_id, algo)
        for k, v in (parse_key_value(item, "override") for item in self.overrides):
            hp[k] = v
        if self.n_envs is not None:
            hp["n_envs"] = self.n_envs
        if self.timesteps is not None:
            hp["n_timesteps"] = self.timesteps
        validate_hyperparams(hp, algo, algorithms()[algo])
        self._resolve_residual(hp)
        n_envs = hp.get("n_envs", 1)
        if not (isinstance(n_envs, int) and n_envs >= 1):
            raise UsageError(f"n_envs must be a positive integer, got {n_envs!r}")
        timesteps = hp.get("n_timesteps", 100_000)
        if not (isinstance(timesteps, int | float) and timesteps >= 1 and float(timesteps).is_integer()):
            raise UsageError(f"timesteps must be a positive integer, got {timesteps!r}")
        hp["n_timesteps"] = int(timesteps)
        self._check_schedule(hp)
        normalize_kwargs(hp)  # validates
        return RunConfig(
            env_id=env_id,
            algo=algo,
            residual=bool(self.residual),
            residual_scale=float(hp["residual_scale"]) if self.residual else None,
            append_expert_action=bool(hp.get("append_expert_action", False)) if self.residual else False,
            env_kwargs=env_kwargs,
            seed=int(self.seed),
            n_envs=int(n_envs),
            vec_env=self.vec_env,
            timesteps=int(hp["n_timesteps"]),
            eval_freq=int(self.eval_freq),
            eval_episodes=int(self.eval_episodes),
            save_freq=int(self.save_freq),
            bc_init=bool(self.bc_init),
            bc=BCSettings(int(self.bc_steps), int(self.bc_epochs), float(self.bc_log_std)) if self.bc_init else None,
            hyperparams=hp,
            hyperparams_source=source,
        )

    def _entry(self, env_id: str, algo: str) -> tuple[dict[str, Any], dict[str, str]]:
        """The hyperparameter file's entry for the run, and where it came from."""
        if self.hyperparams is not None:
            hp, key = hyperparams_entry(Path(self.hyperparams), env_id, self.residual, allow_default=True)
            return hp, {"file": str(Path(self.hyperparams).resolve()), "key": key}
        hp, key = hyperparams_entry(default_hyperparams_file(algo), env_id, self.residual, allow_default=True)
        return hp, {"file": f"train/hyperparams/{algo}.yml (shipped)", "key": key}

    def _resolve_residual(self, hp: dict[str, Any]) -> None:
        """The residual keys of ``hp``: the scale of the settings over the entry's, else the default."""
        if self.residual_scale is not None:
            if not self.residual:
                raise UsageError("--residual-scale needs --residual")
            hp["residual_scale"] = self.residual_scale
        if self.residual:
            hp.setdefault("residual_scale", DEFAULT_RESIDUAL_SCALE)
            check_residual_scale(hp["residual_scale"])
        elif RESIDUAL_KEYS & set(hp):
            raise UsageError(f"{' / '.join(sorted(RESIDUAL_KEYS & set(hp)))} need --residual")

    def _check_schedule(self, hp: dict[str, Any]) -> None:
        """The evaluation, checkpoint and behaviour-cloning settings."""
        for name in ("eval_freq", "save_freq", "eval_episodes", "bc_steps", "bc_epochs"):
            if getattr(self, name) < 0:
                raise UsageError(f"--{name.replace('_', '-')} must be >= 0, got {getattr(self, name)}")
        if self.eval_freq > 0 and self.eval_episodes < 1:
            raise UsageError(f"--eval-episodes must be >= 1 when --eval-freq > 0, got {self.eval_episodes}")
        if self.bc_init and hp.get("frame_stack"):
            raise UsageError("--bc-init does not support frame_stack")
        if self.vec_env not in VEC_ENVS:
            raise UsageError(f"vec_env must be one of {', '.join(VEC_ENVS)}, got {self.vec_env!r}")
