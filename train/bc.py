"""Behaviour cloning: supervised pre-training of an SB3 policy on expert demonstrations.

:func:`behavior_clone` fits a PPO / SAC / TD3 / TQC policy's deterministic action by MSE: the
Gaussian mean for PPO, whose ``log_std`` is also set low, the squashed actor mean for SAC/TQC,
the actor for TD3. The demonstrations come from :mod:`legged_envs.train.expert_policy`.

It is written directly against SB3 and torch on purpose: the ``imitation`` package pins old
Gymnasium / SB3 versions incompatible with this suite's (Gymnasium >= 1.0, SB3 >= 2.4).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy


def _deterministic_action_fn(model: Any) -> tuple[Callable[[Any], Any], list, Callable[[], None]]:
    """(obs tensor -> deterministic action tensor, parameters to train, after-training hook)."""
    policy = model.policy
    if isinstance(policy, ActorCriticPolicy):  # PPO, A2C

        def forward(obs):
            features = policy.extract_features(obs, policy.pi_features_extractor)
            latent_pi = policy.mlp_extractor.forward_actor(features)
            return policy.action_net(latent_pi)

        params = [
            *policy.pi_features_extractor.parameters(),
            *policy.mlp_extractor.policy_net.parameters(),
            *policy.action_net.parameters(),
        ]
        return forward, params, lambda: None
    actor = getattr(model, "actor", None)
    if actor is None:
        raise ValueError(f"behaviour cloning does not know the policy of {type(model).__name__}")
    if hasattr(actor, "get_action_dist_params"):  # SAC, TQC: squashed Gaussian

        def forward(obs):
            mean, _, _ = actor.get_action_dist_params(obs)
            return th.tanh(mean)

        return forward, list(actor.parameters()), lambda: None

    # TD3 / DDPG: deterministic actor with a target copy
    def sync_target():
        target = getattr(model, "actor_target", None)
        if target is not None:
            target.load_state_dict(actor.state_dict())

    return (lambda obs: actor(obs)), list(actor.parameters()), sync_target


def behavior_clone(
    model: Any,
    observations: np.ndarray,
    actions: np.ndarray,
    *,
    epochs: int = 20,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    log_std: float | None = -2.0,
    seed: int = 0,
    progress: Callable[[int, int, float], None] | None = None,
) -> dict[str, float]:
    """Fit ``model``'s deterministic action to ``actions`` by MSE; returns losses.

    ``observations`` must be what the policy network sees (normalize them with the training
    ``VecNormalize`` first: ``vec_normalize.normalize_obs(raw)``). Targets are clipped to the
    action space. For PPO the Gaussian ``log_std`` is then set to ``log_std`` (default -2, std
    0.14) so that exploration does not wash out the cloned behaviour; for SAC/TQC the squashed
    mean ``tanh(mu)`` is fitted (targets clipped to ±0.97 to keep ``mu`` finite); for TD3 the
    actor is fitted and copied to its target network. Critics are left untouched. The model's
    own optimizers are not used (a separate Adam), so their state stays as constructed.
    ``progress(epoch, epochs, loss)``, if given, is called after each epoch (1-based epoch).
    """
    obs = np.asarray(observations, dtype=np.float32)
    act = np.asarray(actions, dtype=np.float32).reshape(len(obs), -1)
    if len(obs) != len(act) or len(obs) == 0:
        raise ValueError(f"need as many observations as actions (>0), got {len(obs)} and {len(act)}")
    if obs.shape[1:] != model.observation_space.shape:
        raise ValueError(f"observations have shape {obs.shape[1:]}, the model expects {model.observation_space.shape}")
    low = model.action_space.low.reshape(1, -1)
    high = model.action_space.high.reshape(1, -1)
    squashed = not isinstance(model.policy, ActorCriticPolicy) and hasattr(
        getattr(model, "actor", None), "get_action_dist_params"
    )
    margin = 0.03 if squashed else 0.0
    act = np.clip(act, low + margin * (high - low) / 2, high - margin * (high - low) / 2)
    forward, params, after = _deterministic_action_fn(model)
    device = model.device
    obs_t = th.as_tensor(obs, device=device)
    act_t = th.as_tensor(act, device=device)
    optimizer = th.optim.Adam(params, lr=learning_rate)
    generator = th.Generator().manual_seed(seed)
    model.policy.set_training_mode(True)
    losses = []
    n = len(obs_t)
    for epoch in range(epochs):
        perm = th.randperm(n, generator=generator)
        total = 0.0
        for start in range(0, n, batch_size):
            idx = perm[start : start + batch_size].to(device)
            loss = th.nn.functional.mse_loss(forward(obs_t[idx]), act_t[idx])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(idx)
        losses.append(total / n)
        if progress is not None:
            progress(epoch + 1, epochs, losses[-1])
    model.policy.set_training_mode(False)
    after()
    is_ppo = isinstance(model.policy, ActorCriticPolicy)
    if log_std is not None and is_ppo and hasattr(model.policy, "log_std"):
        with th.no_grad():
            model.policy.log_std.fill_(float(log_std))
    with th.no_grad():
        final = float(th.nn.functional.mse_loss(forward(obs_t), act_t))
    return {"first_epoch_loss": losses[0], "last_epoch_loss": losses[-1], "final_mse": final}
