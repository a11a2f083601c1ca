"""The experts as Stable-Baselines3 policies, and expert demonstrations.

* :class:`ExpertPolicy` — SB3's ``predict`` signature on top of the suite's controllers, one
  controller per sub-environment of a vector env, each reset on ``episode_start``; usable with
  :func:`stable_baselines3.common.evaluation.evaluate_policy`.
* :func:`collect_demonstrations` / :func:`record_demonstrations` /
  :func:`save_demonstrations` / :func:`load_demonstrations` — expert roll-outs as ``.npz``
  files (``observations``, ``actions``, ``rewards``, ``episode_starts``, ``dones``), written
  atomically. :func:`legged_envs.train.bc.behavior_clone` fits a policy to them.

**Observation normalization.** The expert must read *raw* observations. Under
``VecNormalize`` the observation handed to ``predict`` is normalized, so an
:class:`ExpertPolicy` built from a VecEnv that contains a ``VecNormalize`` (``norm_obs=True``)
reads the raw observation of the latest ``step``/``reset`` with ``VecNormalize.get_original_obs()``
instead of the argument (it checks the shapes agree). That is exactly right inside
``evaluate_policy`` and any loop that calls ``predict`` on the observation the VecEnv just
returned. Elsewhere, build it with ``obs_source=None`` and pass raw observations yourself
(``vec_normalize.unnormalize_obs`` is *not* exact: the normalized observation is clipped).

**Residual environments.** In an environment wrapped by
:class:`legged_envs.baselines.residual.ResidualActionWrapper` the expert is the zero residual, so an
ExpertPolicy built from such a VecEnv returns zeros (the wrappers run the controllers).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

import legged_envs  # noqa: F401  (registers the ids)
from legged_envs.baselines import expert_class_for, make_expert
from legged_envs.baselines.base import Controller
from legged_envs.baselines.residual import ResidualActionWrapper
from legged_envs.fileio import atomic_write_bytes
from legged_envs.train.vecenv import base_venv, find_vec_normalize

DEMO_KEYS = (
    "observations",
    "actions",
    "rewards",
    "next_observations",
    "terminations",
    "truncations",
    "episode_starts",
)


def controllers_from_venv(venv: Any, **controller_kwargs: Any) -> list[Controller]:
    """One fresh expert controller per sub-environment of ``venv`` (any SB3 VecEnv)."""
    base = base_venv(venv)
    if isinstance(base, DummyVecEnv):
        return [make_expert(env, **controller_kwargs) for env in base.envs]
    # sub-environments live elsewhere (SubprocVecEnv): fetch the class and the constants
    constants = venv.get_attr("design_constants")
    specs = venv.get_attr("spec")
    controllers = []
    for i, (spec, dc) in enumerate(zip(specs, constants, strict=True)):
        entry = getattr(spec, "entry_point", None)
        if isinstance(entry, str) and ":" in entry:
            class_name = entry.split(":")[1]
        else:  # not made by gymnasium.make from a string entry point: ask the env itself
            class_name = type(venv.get_attr("unwrapped", indices=[i])[0]).__name__
        controllers.append(expert_class_for(class_name)(dc, **controller_kwargs))
    return controllers


class ExpertPolicy:
    """The suite's expert controllers behind SB3's ``predict`` interface.

    Build it from a VecEnv (``ExpertPolicy(venv)``), or from an env id
    (``ExpertPolicy.from_env_id("RaibertHopper-v0", n_envs=4)``), or from a list of controllers.

    :param venv: the VecEnv the policy will act in; one controller per sub-environment.
    :param controllers: alternatively, the controllers themselves (one per sub-environment).
    :param obs_source: where raw observations come from: ``"auto"`` (default) reads
        ``VecNormalize.get_original_obs()`` when ``venv`` normalizes observations (see the
        module docstring), ``None`` always uses the ``observation`` argument, or a
        ``VecNormalize`` to read from.
    :param unrounded: act with each controller's float64 :meth:`Controller.compute_action` instead
        of its float32 ``act``: the experts as they acted before commit 8dcef5c (the learning study's
        grid was made then; its report pairs the runs with those experts).
    :param controller_kwargs: passed to each controller's constructor.
    """

    def __init__(
        self,
        venv: Any = None,
        *,
        controllers: Sequence[Controller] | None = None,
        obs_source: Any = "auto",
        unrounded: bool = False,
        **controller_kwargs: Any,
    ):
        self.residual = False
        self.unrounded = bool(unrounded)
        self._normalizer = None
        if venv is not None:
            wrapped = venv.env_is_wrapped(ResidualActionWrapper)
            if any(wrapped) and not all(wrapped):
                raise ValueError("some but not all sub-environments are residual: cannot act in both")
            self.residual = all(wrapped)
            normalizer = find_vec_normalize(venv)
            if obs_source == "auto" and normalizer is not None and normalizer.norm_obs:
                self._normalizer = normalizer
            self.action_shape = venv.action_space.shape
            self.n_envs = venv.num_envs
            if controllers is None and not self.residual:
                controllers = controllers_from_venv(venv, **controller_kwargs)
        elif controllers is None:
            raise ValueError("ExpertPolicy needs a VecEnv or a list of controllers")
        if obs_source not in ("auto", None):
            self._normalizer = obs_source
        if controllers is not None:
            self.controllers = list(controllers)
            self.n_envs = len(self.controllers)
        else:
            self.controllers = []
        if venv is None:
            self.action_shape = None
        self._started = False

    @classmethod
    def from_env_id(
        cls, env_id: str, n_envs: int = 1, env_kwargs: dict[str, Any] | None = None, **controller_kwargs
    ) -> ExpertPolicy:
        """Controllers for ``n_envs`` sub-environments of ``gymnasium.make(env_id, **env_kwargs)``."""
        env = gym.make(env_id, **(env_kwargs or {}))
        try:
            controllers = [make_expert(env, **controller_kwargs) for _ in range(n_envs)]
            policy = cls(controllers=controllers)
            policy.action_shape = env.action_space.shape
        finally:
            env.close()
        return policy

    def reset(self, indices: Sequence[int] | None = None) -> None:
        for i in range(len(self.controllers)) if indices is None else indices:
            self.controllers[i].reset()

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Expert actions for a batch of observations (or a single one), SB3 style.

        ``episode_start[i]`` (as passed by ``evaluate_policy``) resets controller ``i`` before
        it acts; the very first call resets every controller. ``deterministic`` is accepted
        for compatibility: the experts are deterministic.
        """
        obs = np.asarray(observation)
        if self._normalizer is not None:
            raw = np.asarray(self._normalizer.get_original_obs())
            if raw.shape != obs.shape and raw.shape[1:] != obs.shape:
                raise ValueError(
                    f"observation of shape {obs.shape} does not match the VecNormalize's raw "
                    f"observation {raw.shape}: call predict on the observation the VecEnv just returned"
                )
            obs = raw.reshape(obs.shape)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        if self.residual:
            zeros = np.zeros((batch.shape[0], *self.action_shape), dtype=np.float32)
            return (zeros[0] if single else zeros), state
        if batch.shape[0] != len(self.controllers):
            raise ValueError(
                f"got {batch.shape[0]} observation(s) but the policy has {len(self.controllers)} "
                "controller(s), one per sub-environment"
            )
        if not self._started:
            self.reset()
            self._started = True
        elif episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            for i in np.flatnonzero(starts):
                self.controllers[i].reset()
        # the controllers' float32 actions (their float64 ones if unrounded), as float64: exactly
        # what running them directly gives
        acts = [c.compute_action if self.unrounded else c.act for c in self.controllers]
        actions = np.stack([np.asarray(act(o), dtype=np.float64) for act, o in zip(acts, batch, strict=True)])
        return (actions[0] if single else actions), state

    def __call__(self, observation: np.ndarray, state: Any = None, episode_start: Any = None):
        return self.predict(observation, state, episode_start)[0]


# --------------------------------------------------------------------------- demonstrations
def collect_demonstrations(
    venv: Any, n_steps: int, policy: Any = None, *, seed: int | None = None
) -> dict[str, np.ndarray]:
    """Roll ``policy`` (default: the expert) out in ``venv`` for ``n_steps`` vector steps.

    Returns arrays of shape ``(n_steps * n_envs, ...)`` in time-major order (step 0 of every
    sub-env, then step 1, ...): ``observations`` (as the VecEnv returns them; give a VecEnv
    without VecNormalize to record raw observations), ``actions`` (what the policy chose),
    ``rewards``, ``next_observations`` (the observation the step led to: at an episode's end the
    last observation of that episode, SB3's ``terminal_observation``, not the next episode's first),
    ``terminations`` and ``truncations`` apart (a truncation is the time limit, SB3's
    ``TimeLimit.truncated``), and ``episode_starts`` (the observation is the first of an episode):
    the transitions of a Minari dataset (:mod:`legged_envs.train.dataset`), in arrays.
    """
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    policy = ExpertPolicy(venv) if policy is None else policy
    if seed is not None:
        venv.seed(seed)
    obs = venv.reset()
    starts = np.ones(venv.num_envs, dtype=bool)
    out: dict[str, list] = {k: [] for k in DEMO_KEYS}
    for _ in range(n_steps):
        actions, _ = policy.predict(obs, episode_start=starts, deterministic=True)
        next_obs, rewards, dones, infos = venv.step(actions)
        out["observations"].append(np.array(obs))
        out["actions"].append(np.array(actions))
        out["rewards"].append(np.array(rewards))
        out["episode_starts"].append(starts.copy())
        dones = np.asarray(dones, dtype=bool)
        truncated = np.array(
            [bool(done and info.get("TimeLimit.truncated", False)) for done, info in zip(dones, infos, strict=True)]
        )
        out["terminations"].append(dones & ~truncated)
        out["truncations"].append(truncated)
        ends = [
            info["terminal_observation"] if done else o for done, info, o in zip(dones, infos, next_obs, strict=True)
        ]
        out["next_observations"].append(np.array(ends))
        obs, starts = next_obs, dones
    return {k: np.concatenate(v, axis=0) for k, v in out.items()}


def save_demonstrations(path: str | os.PathLike, demos: dict[str, np.ndarray]) -> Path:
    """Write demonstrations to ``path`` (``.npz``) atomically; returns the path."""
    missing = [k for k in DEMO_KEYS if k not in demos]
    if missing:
        raise ValueError(f"demonstrations lack {missing}; need {list(DEMO_KEYS)}")
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    atomic_write_bytes(path, lambda f: np.savez_compressed(f, **{k: np.asarray(v) for k, v in demos.items()}))
    return path


def load_demonstrations(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a demonstrations file written by :func:`save_demonstrations`."""
    with np.load(path, allow_pickle=False) as data:
        demos = {k: data[k] for k in data.files}
    missing = [k for k in DEMO_KEYS if k not in demos]
    if missing:
        raise ValueError(f"{path}: not a demonstrations file (missing {missing})")
    return demos


def record_demonstrations(
    env_id: str,
    path: str | os.PathLike,
    n_steps: int,
    *,
    n_envs: int = 1,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
) -> Path:
    """Roll the expert out in ``n_envs`` copies of ``env_id`` (raw observations) and save."""
    kwargs = dict(env_kwargs or {})
    venv = DummyVecEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n_envs)])
    try:
        demos = collect_demonstrations(venv, int(np.ceil(n_steps / n_envs)), seed=seed)
    finally:
        venv.close()
    return save_demonstrations(path, demos)
