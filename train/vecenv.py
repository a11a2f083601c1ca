"""The vector environments of a run: one factory per sub-env, frame stacking, VecNormalize.

Every training sub-env is ``gymnasium.make(env_id, **env_kwargs)``, optionally wrapped by the
expert's :class:`~baselines.residual.ResidualActionWrapper`, then by SB3's ``Monitor``, then (for
the training envs) by :class:`SnapshotWrapper`, which lets a checkpoint save and restore every
sub-env's full state through ``env_method`` (also inside ``SubprocVecEnv`` workers). The vector
env is then wrapped as the RL Zoo does: ``VecFrameStack`` if ``frame_stack`` is set, then
``VecNormalize`` with the keywords of :func:`train.hyperparams.normalize_kwargs`.
"""

from __future__ import annotations

import pickle
import time
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    SubprocVecEnv,
    VecEnvWrapper,
    VecFrameStack,
    VecNormalize,
)

import legged_envs  # noqa: F401  (registers the ids, in subprocesses too)
from baselines.residual import ResidualActionWrapper
from train.hyperparams import normalize_kwargs


class SnapshotWrapper(gym.Wrapper):
    """Outermost wrapper of every training sub-env: snapshot / restore everything below it
    (the Monitor's running episode and the whole env stack, simulator included), through
    ``env_method`` so that it works in subprocesses too."""

    _monitor_fields = ("rewards", "needs_reset", "episode_returns", "episode_lengths", "episode_times")

    def get_snapshot(self) -> bytes:
        inner = self.env
        monitor_state = None
        if isinstance(inner, Monitor):
            monitor_state = {k: getattr(inner, k) for k in self._monitor_fields}
            monitor_state["total_steps"] = inner.total_steps
            monitor_state["t_elapsed"] = time.time() - inner.t_start  # the `t` column goes on from here
            inner = inner.env
        return pickle.dumps({"env": inner, "monitor": monitor_state})

    def set_snapshot(self, blob: bytes) -> None:
        state = pickle.loads(blob)
        holder = self.env if isinstance(self.env, Monitor) else self
        holder.env.close()
        holder.env = state["env"]
        if state["monitor"] is not None and isinstance(self.env, Monitor):
            monitor_state = dict(state["monitor"])
            self.env.t_start = time.time() - monitor_state.pop("t_elapsed", 0.0)
            for k, v in monitor_state.items():
                setattr(self.env, k, v)


class EpisodeEnd(gym.Wrapper):
    """Names how every episode ends in its last step's ``info["termination_reason"]``: the env's
    own reason when it terminates (a fall, ``stopped_running``), ``"time_limit"`` when it is
    truncated, so that the Monitor logs one reason per episode (the ``termination_reason``
    column of the Monitor CSVs)."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            info.setdefault("termination_reason", "time_limit" if truncated else "terminated")
        return obs, reward, terminated, truncated, info


#: the ``info`` keys every Monitor row records besides SB3's r, l, t
MONITOR_INFO_KEYS = ("termination_reason",)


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
        env = gym.make(self.env_id, **self.env_kwargs)
        if self.residual_scale is not None:
            env = ResidualActionWrapper(env, scale=self.residual_scale, append_expert_action=self.append_expert_action)
        env = Monitor(
            EpisodeEnd(env),
            self.monitor_file,
            override_existing=not self.monitor_append,
            info_keywords=MONITOR_INFO_KEYS,
        )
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
    """The VecEnv of a run, *without* VecNormalize (see :func:`wrap_normalize`).

    Sub-env ``i`` logs its episodes to ``<monitor_prefix><i>.monitor.csv`` (no log without a
    prefix), appending with ``monitor_append``; ``snapshot`` adds :class:`SnapshotWrapper`.
    """
    factories = [
        EnvFactory(
            env_id=cfg["env_id"],
            env_kwargs=dict(cfg["env_kwargs"]),
            residual_scale=cfg["residual_scale"] if cfg["residual"] else None,
            append_expert_action=bool(cfg.get("append_expert_action", False)),
            monitor_file=None if monitor_prefix is None else f"{monitor_prefix}{i}",
            monitor_append=monitor_append,
            snapshot=snapshot,
        )
        for i in range(n_envs)
    ]
    if vec_env == "subproc":
        return SubprocVecEnv(factories)
    return DummyVecEnv(factories)


def wrap_frame_stack(venv, cfg):
    """``VecFrameStack`` with the run's ``frame_stack`` hyperparameter, if set."""
    n = cfg["hyperparams"].get("frame_stack")
    if n:
        return VecFrameStack(venv, int(n))
    return venv


def find_vec_normalize(venv):
    """The first ``VecNormalize`` in a stack of VecEnv wrappers, or None."""
    v = venv
    while isinstance(v, VecEnvWrapper):
        if isinstance(v, VecNormalize):
            return v
        v = v.venv
    return None


def base_venv(venv):
    """The innermost VecEnv below all VecEnv wrappers."""
    while isinstance(venv, VecEnvWrapper):
        venv = venv.venv
    return venv


def wrap_normalize(venv, cfg, *, training: bool):
    """Fresh ``VecNormalize`` statistics as the run's ``normalize`` hyperparameter asks, or ``venv`` itself."""
    kwargs = normalize_kwargs(cfg["hyperparams"])
    if kwargs is None:
        return venv
    return VecNormalize(venv, training=training, **kwargs)
