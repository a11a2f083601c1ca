"""Reference hashes of the experts' episodes: the check that a refactor changed no behaviour.

Each hash is the SHA-256 of an expert episode's observations, actions and rewards, as bytes:
every registered id, seeds 0-1, the fixed command and the command resampled every 2 s, 1500
steps (or until the episode ends). A hash depends on the MuJoCo build, so the file records the
stack it was made on and ``--check`` refuses another stack::

    python tests/expert_hashes.py --write results/expert_hashes.json   # before the change
    python tests/expert_hashes.py --check results/expert_hashes.json   # after: exit 1 if any differs

``tests/expert_hashes.json`` holds the hashes of the experts as they are (made with ``--write``
whenever an expert changes on purpose; the changelog says when)::

    python tests/expert_hashes.py --check tests/expert_hashes.json

Not collected by pytest (the name does not start with ``test_``): a full pass runs 24 episodes,
about 20 s on one core.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

import gymnasium
import numpy as np

import legged_envs  # noqa: F401  (registers the ids)
from legged_envs import baselines
from legged_envs.stack import versions

IDS = legged_envs.ENV_IDS
SEEDS = (0, 1)
COMMANDS = {"fixed": {}, "resampled": {"command_resample_interval": 2.0}}
STEPS = 1500


def episode_hash(env_id: str, seed: int, env_kwargs: dict, steps: int = STEPS) -> str:
    """The SHA-256 of one expert episode's observations, actions and rewards."""
    env = gymnasium.make(env_id, **env_kwargs)
    expert = baselines.make_expert(env)
    digest = hashlib.sha256()
    obs, _ = env.reset(seed=seed)
    expert.reset()
    for _ in range(steps):
        action = np.asarray(expert.act(obs), dtype=np.float64)
        digest.update(obs.tobytes() + action.tobytes())
        obs, reward, terminated, truncated, _ = env.step(action)
        digest.update(np.float64(reward).tobytes())
        if terminated or truncated:
            break
    env.close()
    return digest.hexdigest()


def all_hashes(ids=IDS) -> dict[str, str]:
    return {
        f"{env_id} seed {seed} {name}": episode_hash(env_id, seed, kwargs)
        for env_id in ids
        for seed in SEEDS
        for name, kwargs in COMMANDS.items()
    }


def stack() -> dict[str, str]:
    """The versions a hash depends on (the commit aside: the hashes compare commits)."""
    found = versions()
    return {k: found[k] for k in ("mujoco", "numpy", "gymnasium") if k in found}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", metavar="FILE", help="write the hashes of this checkout to FILE")
    mode.add_argument("--check", metavar="FILE", help="compare this checkout's hashes with FILE")
    parser.add_argument("--ids", nargs="+", default=list(IDS), choices=IDS, metavar="ID")
    args = parser.parse_args(argv)
    hashes = all_hashes(args.ids)
    if args.write:
        with open(args.write, "w") as f:
            json.dump({"stack": stack(), "hashes": hashes}, f, indent=1)
        print(f"{len(hashes)} hashes -> {args.write}")
        return 0
    with open(args.check) as f:
        reference = json.load(f)
    if reference["stack"] != stack():
        print(f"reference made on {reference['stack']}, this stack is {stack()}: hashes not comparable")
        return 2
    differ = [k for k, v in hashes.items() if reference["hashes"].get(k) != v]
    for key in differ:
        print(f"differs: {key}")
    print(f"{len(hashes) - len(differ)} of {len(hashes)} identical")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
