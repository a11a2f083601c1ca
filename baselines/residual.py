"""Residual learning on top of the suite's expert controllers.

:class:`ResidualActionWrapper` turns any environment of the suite into a *residual* task:
the agent's action ``a`` in ``[-1, 1]`` is a correction added to the expert's action, and the
environment receives ``clip(expert(obs) + scale * a, -1, 1)``::

    import gymnasium as gym
    from legged_envs.baselines.residual import ResidualActionWrapper, make_residual_env

    env = ResidualActionWrapper(gym.make("RaibertHopper-v0"), scale=0.3)
    # or: env = make_residual_env("RaibertHopper-v0", scale=0.3)

The wrapper must sit directly on the environment (as made by ``gymnasium.make``), below any
observation normalization (``VecNormalize``, ``NormalizeObservation``): the expert always
reads the raw observation.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import legged_envs  # noqa: F401  (registers the suite's ids for make_residual_env)
from legged_envs.base import validate_normalized_action
from legged_envs.baselines import make_expert


class ResidualActionWrapper(gym.Wrapper):
    """The agent's action is a residual on the expert's: ``clip(expert(obs) + scale · a, -1, 1)``.

    :param env: an environment of the suite (possibly wrapped by ``gymnasium.make``'s wrappers),
        whose raw observation the expert reads.
    :param scale: keyword only; how far (in normalized action units) a residual of ±1 moves the
        expert's action. With ``scale=0`` or a zero residual the wrapped environment reproduces
        the expert exactly, step for step.
    :param append_expert_action: append the expert's action (for the current observation) to
        the observation, so that the agent sees what it corrects; ``observation_space`` grows
        by the action dimension (bounds ``[-1, 1]``).
    :param controller: the expert to use (default: ``legged_envs.baselines.make_expert(env)``).

    The expert is called exactly once per observation (after ``reset`` and after every
    ``step``), as when it is run directly, and reset on every ``reset``. Its action for the
    current observation is kept in :attr:`expert_action`; ``info`` of each step carries
    ``"expert_action"`` (what the expert wanted at that step) and ``"applied_action"`` (what the
    environment received). Each sub-environment of a vector env has its own wrapper and so its
    own controller. Pickling and ``copy.deepcopy`` keep the controller's memory (the suite's
    environments pickle their full simulator state).
    """

    def __init__(
        self,
        env: gym.Env,
        *,
        scale: float,
        append_expert_action: bool = False,
        controller: Any = None,
    ):
        super().__init__(env)
        try:
            scale = float(scale)
        except (TypeError, ValueError):
            raise ValueError(f"residual scale must be a finite number >= 0, got {scale!r}") from None
        if not (np.isfinite(scale) and scale >= 0):
            raise ValueError(f"residual scale must be a finite number >= 0, got {scale!r}")
        base_space = env.action_space
        if not isinstance(base_space, spaces.Box):
            raise ValueError(f"ResidualActionWrapper needs a Box action space, got {base_space!r}")
        if controller is None:
            controller = make_expert(env)
        self.controller = controller
        self.scale = scale
        self.append_expert_action = bool(append_expert_action)
        self._action_shape = base_space.shape
        self.action_space = spaces.Box(-1.0, 1.0, shape=base_space.shape, dtype=np.float32)
        if self.append_expert_action:
            obs_space = env.observation_space
            if not (isinstance(obs_space, spaces.Box) and len(obs_space.shape) == 1):
                raise ValueError(f"append_expert_action needs a flat Box observation space, got {obs_space!r}")
            n = int(np.prod(base_space.shape))
            dtype = np.result_type(obs_space.dtype, np.float32)
            self.observation_space = spaces.Box(
                low=np.concatenate([obs_space.low, -np.ones(n)]).astype(dtype),
                high=np.concatenate([obs_space.high, np.ones(n)]).astype(dtype),
                dtype=dtype,
            )
        self.expert_action: np.ndarray | None = None

    # ------------------------------------------------------------------ helpers
    def _expert(self, obs: np.ndarray) -> np.ndarray:
        action = np.asarray(self.controller.act(obs), dtype=np.float64).reshape(self._action_shape)
        self.expert_action = action
        return action

    def _observation(self, obs: np.ndarray) -> np.ndarray:
        if not self.append_expert_action:
            return obs
        return np.concatenate([np.asarray(obs).reshape(-1), self.expert_action]).astype(
            self.observation_space.dtype, copy=False
        )

    def _validate_residual(self, action: Any) -> np.ndarray:
        return validate_normalized_action(action, self._action_shape, "residual action")

    # --------------------------------------------------------------------- API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.controller.reset()
        self._expert(obs)
        return self._observation(obs), info

    def residual_to_action(self, residual: Any) -> np.ndarray:
        """The action the environment receives for ``residual`` at the current observation."""
        if self.expert_action is None:
            raise RuntimeError("call reset() before step(): the expert has not seen an observation yet")
        r = self._validate_residual(residual)
        if self.scale == 0.0:
            return self.expert_action.copy()
        return np.clip(self.expert_action + self.scale * r, -1.0, 1.0)

    def step(self, action: Any):
        applied = self.residual_to_action(action)
        expert_action = self.expert_action
        obs, reward, terminated, truncated, info = self.env.step(applied)
        info = dict(info)
        info["expert_action"] = expert_action
        info["applied_action"] = applied
        self._expert(obs)
        return self._observation(obs), reward, terminated, truncated, info


def make_residual_env(
    env_id: str, *, scale: float, append_expert_action: bool = False, **env_kwargs: Any
) -> ResidualActionWrapper:
    """``ResidualActionWrapper(gymnasium.make(env_id, **env_kwargs), scale=scale, ...)``."""
    return ResidualActionWrapper(gym.make(env_id, **env_kwargs), scale=scale, append_expert_action=append_expert_action)


__all__ = ["ResidualActionWrapper", "make_residual_env"]
