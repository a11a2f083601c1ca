"""Evaluation on fixed episodes: every evaluation of a run, of every run with the same seed and of
the expert and the random policy plays the same episodes, so their scores are paired.

Episode ``i`` of an evaluation resets the (one-env) evaluation VecEnv with seed
``run seed + EVAL_SEED_OFFSET + i``: its first command and every resampled command come from that
seed alone, whatever the policy did in the episodes before (with SB3's ``evaluate_policy`` and an
env seeded once, an episode that ends early draws fewer commands and shifts every later
episode). The return and length are the Monitor's (the raw reward, under any VecNormalize).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

#: offset of the evaluation episodes' seeds from the run's seed
EVAL_SEED_OFFSET = 10_000


def episode_seeds(run_seed: int, n_episodes: int) -> list[int]:
    """The seeds of a run's evaluation episodes."""
    return [int(run_seed) + EVAL_SEED_OFFSET + i for i in range(n_episodes)]


def evaluate_seeded(
    policy: Any,
    venv: Any,
    seeds: Sequence[int],
    after_episode: Callable[[int], None] | None = None,
) -> tuple[list[float], list[int]]:
    """``(returns, lengths)`` of one episode per seed of ``policy`` (anything with SB3's
    ``predict(obs, state, episode_start, deterministic)``: a model, the expert's
    :class:`~legged_envs.train.expert_policy.ExpertPolicy`) acting deterministically on ``venv`` (a one-env
    VecEnv whose innermost env has SB3's Monitor); ``after_episode(i)`` is called after episode
    ``i`` (a test's hook)."""
    if venv.num_envs != 1:
        raise ValueError(f"evaluate_seeded plays one env, got a VecEnv of {venv.num_envs}")
    returns, lengths = [], []
    for i, seed in enumerate(seeds):
        venv.seed(int(seed))
        obs = venv.reset()
        state, start = None, np.ones(1, dtype=bool)
        while True:
            action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
            obs, _, dones, infos = venv.step(action)
            start = dones
            if dones[0]:
                episode = infos[0]["episode"]
                returns.append(float(episode["r"]))
                lengths.append(int(episode["l"]))
                break
        if after_episode is not None:
            after_episode(i)
    return returns, lengths


class UniformPolicy:
    """Uniform random actions (seeded), behind SB3's ``predict``: the 0 of a normalized score."""

    def __init__(self, action_space, seed: int):
        self.space = action_space
        self.space.seed(int(seed))

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.stack([self.space.sample() for _ in range(len(obs))]), None


def reference_returns(
    env_id: str, env_kwargs: dict, run_seed: int, n_episodes: int, kind: str, *, unrounded: bool = False
) -> list[float]:
    """The returns of the ``"expert"`` or the ``"random"`` policy on the evaluation episodes of a
    run with seed ``run_seed`` (the plain env, as ``gymnasium.make`` builds it); ``unrounded``: the
    expert's float64 actions (:class:`~legged_envs.train.expert_policy.ExpertPolicy`)."""
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from legged_envs.train.expert_policy import ExpertPolicy

    venv = DummyVecEnv([lambda: Monitor(gym.make(env_id, **env_kwargs))])
    try:
        if kind == "expert":
            policy = ExpertPolicy(venv, unrounded=unrounded)
        elif kind == "random":
            policy = UniformPolicy(venv.action_space, run_seed)
        else:
            raise ValueError(f"kind must be 'expert' or 'random', got {kind!r}")
        returns, _ = evaluate_seeded(policy, venv, episode_seeds(run_seed, n_episodes))
    finally:
        venv.close()
    return returns
