"""The environment stack of a run, the one builder of it: training, evaluation, :func:`legged_envs.train.runs.load_run`
and the benchmark (:mod:`legged_envs.train.benchmark`) all make their environments here.

One sub-env (:class:`EnvFactory`) is ``gymnasium.make(env_id, **env_kwargs)`` (with
``max_episode_steps`` if given), then, each only where asked:

1. :class:`~legged_envs.perturbations.PerturbationWrapper` (the benchmark's robustness
   conditions), directly on the environment as it requires;
2. the expert's :class:`~legged_envs.baselines.residual.ResidualActionWrapper` (a residual run): above the
   perturbations, so that the expert, part of the residual policy, reads the observation the
   policy reads (sensor noise included), below everything else;
3. :class:`EpisodeEnd` and SB3's ``Monitor`` (the run's episode log; not in the benchmark, whose
   episodes are traced by :func:`~legged_envs.rollout.run_episode`);
4. :class:`SnapshotWrapper` (the training envs), which lets a checkpoint save and restore every
   sub-env's full state through ``env_method`` (also inside ``SubprocVecEnv`` workers).

The vector env (:func:`make_venv`) is then wrapped as the RL Zoo does (:func:`wrap_vec`):
``VecFrameStack`` if ``frame_stack`` is set, then ``VecNormalize`` with the keywords of
:func:`legged_envs.train.hyperparams.normalize_kwargs`, fresh or with the statistics saved in a model's
directory; :func:`make_stack` is both. SB3 is imported where it is used, so that the benchmark
of the experts alone runs on the core install.
"""

from __future__ import annotations

import pickle
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

import legged_envs  # noqa: F401  (registers the ids, in subprocesses too)
from legged_envs.baselines.residual import ResidualActionWrapper
from legged_envs.perturbations import PerturbationWrapper
from legged_envs.train.config import RunConfig, as_config
from legged_envs.train.hyperparams import normalize_kwargs
from legged_envs.train.run_files import VECNORMALIZE_FILE


def _monitor_class() -> type:
    from stable_baselines3.common.monitor import Monitor

    return Monitor


class SnapshotWrapper(gym.Wrapper):
    """Outermost wrapper of every training sub-env: snapshot / restore everything below it
    (the Monitor's running episode and the whole env stack, simulator included), through
    ``env_method`` so that it works in subprocesses too."""

    _monitor_fields = ("rewards", "needs_reset", "episode_returns", "episode_lengths", "episode_times")

    def get_snapshot(self) -> bytes:
        inner = self.env
        monitor_state = None
        if isinstance(inner, _monitor_class()):
            monitor_state = {k: getattr(inner, k) for k in self._monitor_fields}
            monitor_state["total_steps"] = inner.total_steps
            monitor_state["t_elapsed"] = time.time() - inner.t_start  # the `t` column goes on from here
            inner = inner.env
        return pickle.dumps({"env": inner, "monitor": monitor_state})

    def set_snapshot(self, blob: bytes) -> None:
        state = pickle.loads(blob)
        monitored = isinstance(self.env, _monitor_class())
        holder = self.env if monitored else self
        holder.env.close()
        holder.env = state["env"]
        if state["monitor"] is not None and monitored:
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
    """Picklable maker of one sub-environment (for SubprocVecEnv too), the stack of the module's
    docstring: ``residual_scale`` None: no residual wrapper; ``perturbation`` None: no
    perturbation wrapper (``{}``: the wrapper at its nominal condition); ``monitor``: the
    episode log (to ``monitor_file``, None: in memory only); ``snapshot``: the checkpoint hook."""

    env_id: str
    env_kwargs: dict[str, Any]
    residual_scale: float | None = None
    append_expert_action: bool = False
    monitor_file: str | None = None
    monitor_append: bool = False
    snapshot: bool = False
    max_episode_steps: int | None = None
    perturbation: dict[str, Any] | None = None
    monitor: bool = True

    @classmethod
    def for_run(cls, config: RunConfig, **options: Any) -> EnvFactory:
        """The sub-env of ``config``'s run (its env kwargs and residual wrapper), with ``options``."""
        return cls(
            env_id=config.env_id,
            env_kwargs=dict(config.env_kwargs),
            residual_scale=config.sub_env_residual_scale,
            append_expert_action=config.append_expert_action,
            **options,
        )

    def __call__(self) -> gym.Env:
        kwargs = dict(self.env_kwargs)
        if self.max_episode_steps is not None:  # the caller's episode length, over the run's
            kwargs["max_episode_steps"] = self.max_episode_steps
        env = gym.make(self.env_id, **kwargs)
        if self.perturbation is not None:
            env = PerturbationWrapper(env, **self.perturbation)
        if self.residual_scale is not None:
            env = ResidualActionWrapper(env, scale=self.residual_scale, append_expert_action=self.append_expert_action)
        if self.monitor:
            env = _monitor_class()(
                EpisodeEnd(env),
                self.monitor_file,
                override_existing=not self.monitor_append,
                info_keywords=MONITOR_INFO_KEYS,
            )
        if self.snapshot:
            env = SnapshotWrapper(env)
        return env


def make_venv(
    cfg: RunConfig | dict[str, Any],
    n_envs: int,
    *,
    vec_env: str = "dummy",
    monitor_prefix: str | None = None,
    monitor_append: bool = False,
    snapshot: bool = False,
):
    """The VecEnv of a run, *without* its VecEnv wrappers (see :func:`wrap_vec`).

    Sub-env ``i`` logs its episodes to ``<monitor_prefix><i>.monitor.csv`` (no log without a
    prefix), appending with ``monitor_append``; ``snapshot`` adds :class:`SnapshotWrapper`.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    config = as_config(cfg)
    factories = [
        EnvFactory.for_run(
            config,
            monitor_file=None if monitor_prefix is None else f"{monitor_prefix}{i}",
            monitor_append=monitor_append,
            snapshot=snapshot,
        )
        for i in range(n_envs)
    ]
    if vec_env == "subproc":
        return SubprocVecEnv(factories)
    return DummyVecEnv(factories)


def wrap_frame_stack(venv, cfg: RunConfig | dict[str, Any]):
    """``VecFrameStack`` with the run's ``frame_stack`` hyperparameter, if set."""
    n = as_config(cfg).hyperparams.get("frame_stack")
    if n:
        from stable_baselines3.common.vec_env import VecFrameStack

        return VecFrameStack(venv, int(n))
    return venv


def find_vec_normalize(venv):
    """The first ``VecNormalize`` in a stack of VecEnv wrappers, or None."""
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize

    v = venv
    while isinstance(v, VecEnvWrapper):
        if isinstance(v, VecNormalize):
            return v
        v = v.venv
    return None


def base_venv(venv):
    """The innermost VecEnv below all VecEnv wrappers."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    while isinstance(venv, VecEnvWrapper):
        venv = venv.venv
    return venv


def wrap_normalize(venv, cfg: RunConfig | dict[str, Any], *, training: bool):
    """Fresh ``VecNormalize`` statistics as the run's ``normalize`` hyperparameter asks, or ``venv`` itself."""
    kwargs = normalize_kwargs(as_config(cfg).hyperparams)
    if kwargs is None:
        return venv
    from stable_baselines3.common.vec_env import VecNormalize

    return VecNormalize(venv, training=training, **kwargs)


def load_vec_normalize(directory: Path, venv, *, training: bool):
    """``venv`` under the VecNormalize statistics saved in ``directory``; None if it has none."""
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(directory) / VECNORMALIZE_FILE
    if not path.is_file():
        return None
    venv = VecNormalize.load(str(path), venv)
    venv.training = training
    return venv


def wrap_vec(venv, config: RunConfig, *, training: bool, stats: Path | None = None, norm_reward: bool | None = None):
    """``venv`` under the run's VecEnv wrappers: frame stack, then VecNormalize as the run's
    ``normalize`` asks, fresh or (``stats``) with the statistics saved in that directory, which
    must hold them if the run normalizes; ``norm_reward``: False for the evaluation envs."""
    venv = wrap_frame_stack(venv, config)
    if normalize_kwargs(config.hyperparams) is None:
        return venv
    if stats is None:
        venv = wrap_normalize(venv, config, training=training)
    else:
        loaded = load_vec_normalize(stats, venv, training=training)
        if loaded is None:
            raise FileNotFoundError(f"{str(stats)!r} lacks {VECNORMALIZE_FILE}, which the run's config needs")
        venv = loaded
    if norm_reward is not None:
        venv.norm_reward = norm_reward
    return venv


def make_stack(
    config: RunConfig,
    n_envs: int,
    *,
    training: bool,
    stats: Path | None = None,
    norm_reward: bool | None = None,
    **sub_envs: Any,
):
    """The whole stack of a run: :func:`make_venv` (``sub_envs``: its keywords) under :func:`wrap_vec`."""
    return wrap_vec(
        make_venv(config, n_envs, **sub_envs), config, training=training, stats=stats, norm_reward=norm_reward
    )
