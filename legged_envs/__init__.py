"""legged_envs: legged running on classic controllers, as Gymnasium environments on MuJoCo.

Importing the package registers the suite's environments with Gymnasium::

    import gymnasium as gym
    import legged_envs  # noqa: F401

    env = gym.make("RaibertHopper-v0")
"""

from gymnasium.envs.registration import register, registry

from legged_envs.stack import stack, stack_line

__version__ = "0.1.0"
__all__ = ["ENVIRONMENTS", "ENV_IDS", "register_envs", "stack", "stack_line"]

#: (id, entry point, max_episode_steps, constructor keywords) of every environment in the suite;
#: the quadruped's three gaits are one environment class with its ``gait`` keyword
ENVIRONMENTS = (
    ("RaibertHopper-v0", "legged_envs.raibert_hopper:RaibertHopperEnv", 1000, {}),
    ("RabbitRun-v0", "legged_envs.rabbit_run:RabbitRunEnv", 5000, {}),
    ("RabbitWalkToRun-v0", "legged_envs.rabbit_walk_run:RabbitWalkToRunEnv", 5000, {}),
    ("QuadTrot-v0", "legged_envs.quadruped:QuadrupedEnv", 2000, {}),
    ("QuadPace-v0", "legged_envs.quadruped:QuadrupedEnv", 2000, {"gait": "pace"}),
    ("QuadBound-v0", "legged_envs.quadruped:QuadrupedEnv", 2000, {"gait": "bound"}),
    ("QuadRun-v0", "legged_envs.quadruped:QuadRunEnv", 2000, {}),
)

ENV_IDS = tuple(env_id for env_id, *_ in ENVIRONMENTS)


def register_envs() -> None:
    """Register the suite's environments (idempotent)."""
    for env_id, entry_point, max_steps, kwargs in ENVIRONMENTS:
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps, kwargs=kwargs)


register_envs()
