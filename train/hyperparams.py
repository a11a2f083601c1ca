"""Hyperparameters in the RL Zoo's format: file reading, validation, conversion to SB3 keywords.

``train/hyperparams/<algo>.yml`` maps env ids to settings, as the RL Zoo's files do (residual
runs use the key ``<env id>-residual``; ids without an entry use ``default`` /
``default-residual``). Besides the constructor arguments of the algorithm, an entry may hold the
Zoo's own keys (:data:`ZOO_EXTRA_KEYS`: ``n_envs``, ``normalize``, ``frame_stack``, ...) and this
suite's residual keys (:data:`SUITE_KEYS`). :func:`algo_kwargs` turns a validated entry into
constructor keywords (``lin_<x>`` schedules, ``policy_kwargs`` strings, action noise) and
:func:`normalize_kwargs` into ``VecNormalize`` keywords, both as ``rl_zoo3`` does.

SB3 and torch are imported by the functions that need them, so that reading and validating a
file's keys is possible before the command has checked the ``train`` extra.
"""

from __future__ import annotations

import difflib
import inspect
import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from legged_envs.train.usage import UsageError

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
#: keys of this suite's files: the residual mode's (:data:`RESIDUAL_KEYS`) and the critic's
#: warm-up (``critic_warmup_steps``: the policy is held as it started for that many steps)
RESIDUAL_KEYS = {"residual_scale", "append_expert_action", "residual_zero_init"}
SUITE_KEYS = RESIDUAL_KEYS | {"critic_warmup_steps"}
#: constructor arguments set by the command itself, not by hyperparameters
RESERVED_KEYS = {
    "env": "the environment comes from --env",
    "seed": "use --seed",
    "device": "use --device",
    "tensorboard_log": "TensorBoard logs go to <run dir>/tb",
    "verbose": "verbosity is fixed by the command",
    "_init_setup_model": "internal to SB3",
}


# ------------------------------------------------------------------------------------ algos
def algorithms() -> dict[str, type]:
    """The algorithms of ``--algo``: SB3's PPO, SAC, TD3 and sb3-contrib's TQC."""
    from sb3_contrib import TQC
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3, "tqc": TQC}


def is_off_policy(algo_cls: type) -> bool:
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    return issubclass(algo_cls, OffPolicyAlgorithm)


def constructor_keys(algo_cls: type) -> set[str]:
    return {k for k in inspect.signature(algo_cls.__init__).parameters if k != "self"}


# ------------------------------------------------------------------------- hyperparameters
def default_hyperparams_file(algo: str) -> Path:
    return Path(str(resources.files("legged_envs.train").joinpath("hyperparams", f"{algo}.yml")))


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


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _is_integer(v: Any) -> bool:
    return _is_number(v) and float(v).is_integer()


def _is_schedule(v: Any) -> bool:
    """A number or the Zoo's ``lin_<number>``."""
    if isinstance(v, str) and v.startswith("lin_"):
        try:
            v = float(v[4:])
        except ValueError:
            return False
    elif isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            return False
    return _is_number(v) and v > 0


def _is_train_freq(v: Any) -> bool:
    if isinstance(v, list | tuple):
        return len(v) == 2 and _is_integer(v[0]) and v[0] >= 1 and v[1] in ("step", "episode")
    return _is_integer(v) and v >= 1


def _is_ent_coef(v: Any) -> bool:
    if isinstance(v, str) and v.startswith("auto"):
        return v == "auto" or (v.startswith("auto_") and _is_schedule(v[5:]))
    return _is_number(v) and v >= 0


#: value checks of the constructor arguments SB3 takes unchecked (``gamma=2.0`` trains, to NaN):
#: key -> (test, what the value must be); checked where the key is an argument of the algorithm
VALUE_RULES: dict[str, tuple[Any, str]] = {
    "gamma": (lambda v: _is_number(v) and 0 < v <= 1, "a number in (0, 1]"),
    "gae_lambda": (lambda v: _is_number(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "tau": (lambda v: _is_number(v) and 0 < v <= 1, "a number in (0, 1]"),
    "learning_rate": (_is_schedule, "a number > 0 or lin_<number>"),
    "clip_range": (_is_schedule, "a number > 0 or lin_<number>"),
    "clip_range_vf": (lambda v: v is None or _is_schedule(v), "null, a number > 0 or lin_<number>"),
    "ent_coef": (_is_ent_coef, "a number >= 0 (SAC/TQC: or auto, auto_<number>)"),
    "vf_coef": (lambda v: _is_number(v) and v >= 0, "a number >= 0"),
    "max_grad_norm": (lambda v: _is_number(v) and v > 0, "a number > 0"),
    "target_kl": (lambda v: v is None or (_is_number(v) and v > 0), "null or a number > 0"),
    "n_steps": (lambda v: _is_integer(v) and v >= 1, "an integer >= 1"),
    "batch_size": (lambda v: _is_integer(v) and v >= 1, "an integer >= 1"),
    "n_epochs": (lambda v: _is_integer(v) and v >= 1, "an integer >= 1"),
    "buffer_size": (lambda v: _is_integer(v) and v >= 1, "an integer >= 1"),
    "learning_starts": (lambda v: _is_integer(v) and v >= 0, "an integer >= 0"),
    "gradient_steps": (lambda v: _is_integer(v) and (v >= 1 or v == -1), "an integer >= 1, or -1"),
    "train_freq": (_is_train_freq, "an integer >= 1 or [n, step|episode]"),
    "policy_delay": (lambda v: _is_integer(v) and v >= 1, "an integer >= 1"),
    "target_update_interval": (lambda v: _is_integer(v) and v >= 1, "an integer >= 1"),
    "target_policy_noise": (lambda v: _is_number(v) and v >= 0, "a number >= 0"),
    "target_noise_clip": (lambda v: _is_number(v) and v >= 0, "a number >= 0"),
    "sde_sample_freq": (lambda v: _is_integer(v) and v >= -1, "an integer >= -1"),
    "top_quantiles_to_drop_per_net": (lambda v: _is_integer(v) and v >= 0, "an integer >= 0"),
}
#: the same for the Zoo's and the suite's own keys (checked for every algorithm)
EXTRA_VALUE_RULES: dict[str, tuple[Any, str]] = {
    "n_envs": (lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1, "a positive integer"),
    "noise_std": (lambda v: _is_number(v) and v >= 0, "a number >= 0"),
    "frame_stack": (lambda v: v in (None, False) or (_is_integer(v) and v >= 1), "an integer >= 1"),
    "critic_warmup_steps": (lambda v: _is_integer(v) and v >= 0, "a number of steps >= 0"),
}


def check_values(hp: dict[str, Any], algo: str, algo_cls: type) -> None:
    """Raise :class:`UsageError` for the first value out of its range (:data:`VALUE_RULES`), and
    for a PPO ``batch_size`` larger than its rollout (``n_steps * n_envs``; SB3 only warns)."""
    keys = constructor_keys(algo_cls)
    for key, (ok, what) in [*VALUE_RULES.items(), *EXTRA_VALUE_RULES.items()]:
        if key in hp and (key in keys or key in EXTRA_VALUE_RULES) and not ok(hp[key]):
            raise UsageError(f"{key} must be {what}, got {hp[key]!r}")
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    if issubclass(algo_cls, OnPolicyAlgorithm) and "batch_size" in keys:
        defaults = {k: v.default for k, v in inspect.signature(algo_cls.__init__).parameters.items()}
        n_steps, batch = int(hp.get("n_steps", defaults["n_steps"])), int(hp.get("batch_size", defaults["batch_size"]))
        n_envs = int(hp.get("n_envs", 1))
        if batch > n_steps * n_envs:
            raise UsageError(
                f"batch_size={batch} is larger than {algo}'s rollout, n_steps * n_envs = {n_steps} * {n_envs} = "
                f"{n_steps * n_envs}: lower batch_size or raise n_steps / n_envs"
            )
        if n_steps * n_envs < 2:
            raise UsageError(f"n_steps * n_envs must be at least 2 for {algo}, got {n_steps} * {n_envs}")


def validate_hyperparams(hp: dict[str, Any], algo: str, algo_cls: type) -> None:
    """Raise :class:`UsageError` for an unknown, reserved or unsupported key, or a value out of
    its range (:func:`check_values`)."""
    allowed = (constructor_keys(algo_cls) - set(RESERVED_KEYS)) | ZOO_EXTRA_KEYS | SUITE_KEYS
    if not isinstance(hp.get("residual_zero_init", True), bool):
        raise UsageError(f"residual_zero_init must be true or false, got {hp['residual_zero_init']!r}")
    for key in hp:
        if key in RESERVED_KEYS:
            raise UsageError(f"hyperparameter {key!r} cannot be set: {RESERVED_KEYS[key]}")
        if key in UNSUPPORTED_ZOO_KEYS:
            raise UsageError(f"hyperparameter {key!r} (an RL Zoo key) is not supported by legged-train; use rl_zoo3")
        if key not in allowed:
            close = difflib.get_close_matches(key, sorted(allowed), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise UsageError(
                f"unknown hyperparameter {key!r} for {algo}{hint}; valid keys are the arguments of "
                f"{algo_cls.__name__}() and the Zoo's {sorted(ZOO_EXTRA_KEYS)}"
            )
    check_values(hp, algo, algo_cls)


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


def algo_kwargs(hp: dict[str, Any], action_dim: int) -> dict[str, Any]:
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
