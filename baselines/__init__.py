"""The papers' controllers, as expert policies for the suite's environments.

``make_expert(env)`` returns the expert for any environment of the suite made with
``gymnasium.make`` (wrapped or not), built from the environment's fixed design constants::

    env = gymnasium.make("RaibertHopper-v0")
    expert = legged_envs.baselines.make_expert(env)
    obs, _ = env.reset(seed=0)
    expert.reset()
    obs, reward, terminated, truncated, info = env.step(expert.act(obs))
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from legged_envs.baselines.base import Controller

#: environment class name -> "module:ControllerClass"
EXPERTS = {
    "RaibertHopperEnv": "legged_envs.baselines.raibert_hopper:RaibertHopperController",
    "RabbitRunEnv": "legged_envs.baselines.rabbit.hzd:RabbitHZDController",
    "RabbitWalkToRunEnv": "legged_envs.baselines.rabbit.walk_run:RabbitWalkToRunController",
    "QuadrupedEnv": "legged_envs.baselines.quadruped.virtual_leg:QuadrupedController",
    "QuadRunEnv": "legged_envs.baselines.quadruped.gait_choice:GaitChoiceController",
}


def expert_class_for(env_class_name: str) -> type[Controller]:
    try:
        target = EXPERTS[env_class_name]
    except KeyError:
        raise ValueError(
            f"no expert controller for environment class {env_class_name!r}; experts exist for {sorted(EXPERTS)}"
        ) from None
    module_name, class_name = target.split(":")
    return getattr(import_module(module_name), class_name)


def make_expert(env: Any, **controller_kwargs: Any) -> Controller:
    """The expert controller for ``env`` (a suite environment, possibly wrapped)."""
    base = env.unwrapped
    controller_cls = expert_class_for(type(base).__name__)
    return controller_cls(base.design_constants, **controller_kwargs)


__all__ = ["EXPERTS", "Controller", "expert_class_for", "make_expert"]
