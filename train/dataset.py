"""Minari datasets of the suite's policies, for offline RL and imitation learning.

Usage (console script ``legged-dataset``; needs the ``data`` extra, ``pip install -e ".[data]"``)::

    legged-dataset --env QuadTrot-v0 --policy expert --episodes 100 --output datasets
    legged-dataset --env QuadTrot-v0 --policy expert-noisy --noise-std 0.2 --episodes 100 --output datasets --force
    legged-dataset --env RaibertHopper-v0 --policy reports/study/runs/RaibertHopper-v0-ppo-scratch-seed0 ...

    import os, minari
    os.environ["MINARI_DATASETS_PATH"] = "datasets"
    dataset = minari.load_dataset("legged/QuadTrot-v0/expert-v0")
    env = dataset.recover_environment()

The dataset ``legged/<env id>/<name>-v0`` is written under ``--output`` (Minari's datasets path,
never ``~/.minari``), with Minari's ``DataCollector(record_infos=True)`` over
``gymnasium.make(env_id)``. Policies: ``expert`` (the env's expert controller of ``baselines``),
``expert-noisy`` (the expert's action plus Gaussian noise of std ``--noise-std`` in the normalized
action units, clipped to ``[-1, 1]``: a "medium" mix of good and perturbed steps) and a run
directory of ``legged-train`` (its ``--which`` model, loaded with :func:`legged_envs.train.runs.load_run`:
its observation normalization and residual wrapper, deterministic actions). Episode ``i`` is reset
with seed ``--seed + i`` (the action noise of episode ``i`` also comes from that seed alone), so the
same command writes the same arrays bit for bit. The recorded actions are those the env received,
in the action space's dtype (float32).

``ref_min_score`` and ``ref_max_score`` are the mean returns of a uniform random policy and of the
expert over ``--ref-episodes`` episodes of the same env and length (seeds ``--seed +``
:data:`REF_SEED_OFFSET` ``+ j``, none of the data's), so ``minari.get_normalized_score`` gives
D4RL's normalization: 0 for the random policy, 1 for the expert. The evaluation env
(``recover_environment(eval_env=True)``) is the collecting env's spec (same keywords and time
limit). The metadata also holds the policy's description, the stack (``legged_envs`` key:
:func:`legged_envs.stack.stack`, and its :func:`~legged_envs.stack.stack_line` in the description)
and the seeds.

Infos: reset's and every step's info have the same keys, types and shapes (the suite's envs give
the step-only entries their neutral value at reset). The two entries the suite's envs add only on
the step that ends an episode, ``termination_reason`` and ``instability``, are recorded by
:class:`RecordedInfo` at every step as strings, ``""`` where the env gave none, so each is one
fixed-type column; pass ``step_data_callback=RecordedInfo`` to a ``DataCollector`` of your own for
the same.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import re
import shutil
import sys
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np

import legged_envs
from legged_envs import baselines
from legged_envs.stack import stack, stack_line
from legged_envs.train.usage import DefaultsHelpFormatter, UsageError, report, require_train_extra

PROG = "legged-dataset"
#: the Minari namespace of the suite's datasets: ids ``legged/<env id>/<name>-v<version>``
NAMESPACE = "legged"
DATASET_VERSION = 0
#: the policies named by a word; anything else given to --policy is a run directory
NAMED_POLICIES = ("expert", "expert-noisy")
#: the seeds of the reference episodes are ``seed + REF_SEED_OFFSET + j``, apart from the data's
REF_SEED_OFFSET = 1_000_000
#: the info entries the suite's envs give only on the step that ends an episode (strings)
END_OF_EPISODE_KEYS = ("termination_reason", "instability")
#: second entropy word of the action noise's generator, so that it is not the env's (seeded alike)
NOISE_STREAM = 1
#: the Minari warnings about metadata left out on purpose (no public repository or author yet)
QUIET_METADATA = r"`(author|author_email|code_permalink)` is set to None"
#: the DataCollector's temporary folders (emptied into the dataset, or removed by its close()) are
#: dropped, not cleaned up, so Python warns of each when it collects them
TEMPORARY_FOLDER = r"Implicitly cleaning up <TemporaryDirectory"


class RecordedInfo:
    """Minari ``step_data_callback``: the step data as Minari's default callback makes it, with
    :data:`END_OF_EPISODE_KEYS` in every info (reset's included) as strings, ``""`` where the env
    gave none, so that they are recorded as fixed-type columns."""

    def __call__(self, env, obs, info, action=None, rew=None, terminated=None, truncated=None) -> dict[str, Any]:
        info = dict(info)
        for key in END_OF_EPISODE_KEYS:
            value = info.get(key)
            info[key] = "" if value is None else str(value)
        return {
            "action": action,
            "observation": obs,
            "reward": rew,
            "terminated": terminated,
            "truncated": truncated,
            "info": info,
        }


class CastActions(gym.ActionWrapper):
    """Hands the action to the env in its action space's dtype (the suite's: float32), so that
    what the DataCollector records is in the action space and is exactly what the env received."""

    def action(self, action):
        return np.asarray(action, dtype=self.env.action_space.dtype)


# ------------------------------------------------------------------------------ policies
class ExpertActor:
    """The env's expert controller (``legged_envs.baselines.make_expert``), reset at every episode."""

    name = "expert"

    def wrap(self, env: gym.Env) -> gym.Env:
        self.expert = baselines.make_expert(env)
        return env

    def reset(self, seed: int) -> None:
        self.expert.reset()

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.expert.act(obs)

    def algorithm(self) -> str:
        return f"expert ({type(self.expert).__name__})"

    def description(self) -> str:
        return f"the expert controller {type(self.expert).__name__} of the package baselines (deterministic)"


class NoisyExpertActor(ExpertActor):
    """The expert's action plus Gaussian noise (std in normalized action units), clipped to [-1, 1];
    the noise of an episode comes from its seed alone."""

    name = "expert-noisy"

    def __init__(self, noise_std: float):
        self.noise_std = noise_std

    def reset(self, seed: int) -> None:
        super().reset(seed)
        self.rng = np.random.default_rng([seed, NOISE_STREAM])

    def act(self, obs: np.ndarray) -> np.ndarray:
        action = np.asarray(self.expert.act(obs), dtype=np.float64)
        return np.clip(action + self.rng.normal(0.0, self.noise_std, size=action.shape), -1.0, 1.0)

    def algorithm(self) -> str:
        return f"expert ({type(self.expert).__name__}) + Gaussian action noise, std {self.noise_std:g}"

    def description(self) -> str:
        return (
            f"the expert controller {type(self.expert).__name__} of the package baselines with Gaussian noise "
            f"N(0, {self.noise_std:g}^2) added to every normalized action component, clipped to [-1, 1] "
            "(the noise of episode i seeded from its seed alone)"
        )


class UniformActor:
    """Uniform random actions in [-1, 1], seeded per episode: the 0 of a normalized score."""

    def wrap(self, env: gym.Env) -> gym.Env:
        self.shape = env.action_space.shape
        return env

    def reset(self, seed: int) -> None:
        self.rng = np.random.default_rng([seed, NOISE_STREAM])

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, size=self.shape)


class RunActor:
    """A ``legged-train`` run's model as :func:`legged_envs.train.runs.load_run` loads it: the run's
    observation normalization and residual wrapper, deterministic actions."""

    def __init__(self, run_dir: Path, which: str, env_id: str):
        from legged_envs.train.runs import load_run, read_config
        from legged_envs.train.vecenv import find_vec_normalize

        self.run_dir, self.which = run_dir, which
        self.cfg = read_config(run_dir)
        if self.cfg["env_id"] != env_id:
            raise UsageError(f"{str(run_dir)!r} is a run of {self.cfg['env_id']}, not of --env {env_id}")
        if self.cfg["hyperparams"].get("frame_stack"):
            raise UsageError(f"{str(run_dir)!r}: frame-stacked runs are not supported")
        try:
            self.model, venv = load_run(run_dir, which)
        except (FileNotFoundError, ValueError) as exc:
            raise UsageError(str(exc)) from None
        self.normalizer = find_vec_normalize(venv)
        venv.close()
        mode = "residual" if self.cfg["residual"] else "scratch"
        prefix = f"{self.cfg['env_id']}-"
        default = f"{self.cfg['algo']}-{mode}-seed{self.cfg['seed']}"
        self.name = run_dir.name[len(prefix) :] if run_dir.name.startswith(prefix) else run_dir.name
        if not re.fullmatch(r"[-\w]+", self.name):
            self.name = default

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return dict(self.cfg["env_kwargs"])

    def wrap(self, env: gym.Env) -> gym.Env:
        if not self.cfg["residual"]:
            return env
        from legged_envs.baselines.residual import ResidualActionWrapper

        return ResidualActionWrapper(
            env, scale=self.cfg["residual_scale"], append_expert_action=bool(self.cfg.get("append_expert_action"))
        )

    def reset(self, seed: int) -> None:
        """Nothing to reset (the residual wrapper resets its expert)."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        x = obs if self.normalizer is None else self.normalizer.normalize_obs(obs[None])[0]
        action, _ = self.model.predict(x, deterministic=True)
        return action

    def _mode(self) -> str:
        if self.cfg["residual"]:
            return f"residual on the expert (scale {self.cfg['residual_scale']:g})"
        return "from scratch"

    def algorithm(self) -> str:
        return f"{self.cfg['algo'].upper()} {self._mode()}, seed {self.cfg['seed']}, {self.which} model"

    def description(self) -> str:
        return (
            f"the {self.which} model of the legged-train run {self.run_dir.name} ({self.cfg['algo'].upper()} "
            f"{self._mode()}, seed {self.cfg['seed']}), loaded with legged_envs.train.runs.load_run: its observation "
            "normalization, deterministic actions"
        )


# ------------------------------------------------------------------------------ episodes
@dataclass
class Episode:
    seed: int
    ret: float
    length: int
    terminated: bool


def play(env: gym.Env, actor: Any, seed: int) -> Episode:
    """One episode of ``actor`` in ``env`` (what ``actor.wrap`` returned), reset with ``seed``."""
    obs, _ = env.reset(seed=seed)
    actor.reset(seed)
    ret, length = 0.0, 0
    while True:
        obs, reward, terminated, truncated, _ = env.step(actor.act(obs))
        ret += float(reward)
        length += 1
        if terminated or truncated:
            return Episode(seed, ret, length, bool(terminated))


def reference_scores(make_env, seeds: list[int]) -> tuple[float, float]:
    """``(ref_min_score, ref_max_score)``: the mean returns of the uniform random policy and of the
    expert on the episodes of ``seeds``."""
    scores = []
    for actor in (UniformActor(), ExpertActor()):
        env = make_env()
        acting = actor.wrap(CastActions(env))
        scores.append(float(np.mean([play(acting, actor, s).ret for s in seeds])))
        env.close()
    return scores[0], scores[1]


@contextlib.contextmanager
def datasets_path(path: Path) -> Iterator[None]:
    """Minari's datasets path (``MINARI_DATASETS_PATH``) set to ``path`` for the block."""
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(path)
    try:
        yield
    finally:
        if before is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


# ------------------------------------------------------------------------------ command
class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser whose errors are :class:`UsageError` (one line) instead of usage + exit."""

    def error(self, message: str):
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog=PROG,
        description=__doc__.split("\n\n")[0],
        formatter_class=DefaultsHelpFormatter,
    )
    p.add_argument("--env", required=True, help=f"environment id, one of {', '.join(legged_envs.ENV_IDS)}")
    p.add_argument("--policy", required=True, help="expert, expert-noisy or a legged-train run directory (RUN_DIR)")
    p.add_argument("--episodes", type=int, required=True, help="episodes to record")
    p.add_argument("--output", required=True, help="Minari datasets folder to write the dataset into")
    p.add_argument("--force", action="store_true", help="write into a non-empty --output (replaces the same id)")
    p.add_argument("--seed", type=int, default=0, help="episode i is reset with seed + i")
    p.add_argument("--noise-std", type=float, default=0.1, help="expert-noisy: noise std, normalized action units")
    p.add_argument("--max-steps", type=int, default=None, help="episode length (default: the env's time limit)")
    p.add_argument("--ref-episodes", type=int, default=5, help="episodes of each reference score")
    p.add_argument("--which", choices=("best", "final", "latest"), default="best", help="RUN_DIR: which model")
    p.add_argument("--name", default=None, help="dataset name (default: the policy's; a run's directory name)")
    return p


def check_args(args: argparse.Namespace) -> None:
    """Raise :class:`UsageError` (one line) for a bad argument that needs no file read."""
    if args.env not in legged_envs.ENV_IDS:
        raise UsageError(f"unknown environment id {args.env!r}; registered: {', '.join(legged_envs.ENV_IDS)}")
    if args.episodes < 1:
        raise UsageError(f"--episodes must be >= 1, got {args.episodes}")
    if args.episodes > REF_SEED_OFFSET:
        raise UsageError(f"--episodes must be <= {REF_SEED_OFFSET} (the reference episodes' seeds come after)")
    if args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    if args.ref_episodes < 1:
        raise UsageError(f"--ref-episodes must be >= 1, got {args.ref_episodes}")
    if args.max_steps is not None and args.max_steps < 1:
        raise UsageError(f"--max-steps must be >= 1, got {args.max_steps}")
    if not (np.isfinite(args.noise_std) and args.noise_std >= 0):
        raise UsageError(f"--noise-std must be a finite number >= 0, got {args.noise_std}")
    if args.name is not None and not re.fullmatch(r"[-\w]+", args.name):
        raise UsageError(f"--name must be letters, digits, '-' and '_', got {args.name!r}")
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--output {str(out)!r} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not args.force:
        raise UsageError(f"--output {str(out)!r} exists and is not empty; pass --force to write into it")
    if importlib.util.find_spec("minari") is None or importlib.util.find_spec("jax") is None:
        raise UsageError(f"{PROG} needs the 'data' extra (Minari, h5py, jax): pip install -e '.[data]'")


def make_actor(args: argparse.Namespace):
    if args.policy == "expert":
        return ExpertActor()
    if args.policy == "expert-noisy":
        return NoisyExpertActor(args.noise_std)
    run_dir = Path(args.policy)
    from legged_envs.train.runs import is_run_dir

    if not is_run_dir(run_dir):
        raise UsageError(
            f"--policy {args.policy!r} is neither {' nor '.join(NAMED_POLICIES)} nor a legged-train run directory "
            "(no config.yml)"
        )
    require_train_extra(PROG)
    return RunActor(run_dir, args.which, args.env)


def record_episodes(collector: Any, actor: Any, seeds: list[int]) -> list:
    """Play ``actor`` through the Minari ``collector`` on one episode per seed, one line each."""
    acting = actor.wrap(CastActions(collector))
    episodes = []
    for i, seed in enumerate(seeds):
        ep = play(acting, actor, seed)
        episodes.append(ep)
        print(f"episode {i}: seed {seed}, return {ep.ret:.3f}, length {ep.length}, terminated {ep.terminated}")
    return episodes


def create_dataset(collector, args, actor, dataset_id: str, spec, seeds, ref_seeds, ref_scores) -> None:
    """The Minari dataset of the recorded episodes, its description and the suite's metadata (the
    stack, the policy, the seeds)."""
    ref_min, ref_max = ref_scores
    description = (
        f"{args.env}: {actor.description()}. {len(seeds)} episodes of at most {spec.max_episode_steps} steps, "
        f"reset with seeds {seeds[0]}..{seeds[-1]}. ref_min_score: a uniform random policy's mean return, "
        f"ref_max_score: the expert's, over {len(ref_seeds)} episodes (seeds {ref_seeds[0]}..{ref_seeds[-1]}). "
        "Infos: termination_reason (and instability) are '' except on a step that terminates the episode. "
        f"Made with legged_envs {legged_envs.__version__} ({PROG}). {stack_line()}"
    )
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=QUIET_METADATA, category=UserWarning)
        warnings.filterwarnings("ignore", message=TEMPORARY_FOLDER, category=ResourceWarning)
        dataset = collector.create_dataset(
            dataset_id=dataset_id,
            eval_env=spec,
            algorithm_name=actor.algorithm(),
            author=None,
            author_email=None,
            code_permalink=None,
            ref_min_score=ref_min,
            ref_max_score=ref_max,
            num_episodes_average_score=len(ref_seeds),
            description=description,
            requirements=[f"legged_envs=={legged_envs.__version__}"],
        )
    dataset.storage.update_metadata(
        {
            "legged_envs": {
                "version": legged_envs.__version__,
                "stack": stack(),
                "policy": args.policy if args.policy in NAMED_POLICIES else str(actor.run_dir),
                "policy_description": actor.description(),
                "noise_std": args.noise_std if args.policy == "expert-noisy" else None,
                "episode_seeds": seeds,
                "ref_seeds": ref_seeds,
            }
        }
    )


def write_dataset(args: argparse.Namespace, actor: Any) -> str:
    """Record the episodes and write the dataset; its path."""
    import minari

    env_kwargs = getattr(actor, "env_kwargs", {})
    time_limit = {} if args.max_steps is None else {"max_episode_steps": args.max_steps}

    def make_env() -> gym.Env:
        return gym.make(args.env, **time_limit, **env_kwargs)

    name = args.name or actor.name
    dataset_id = f"{NAMESPACE}/{args.env}/{name}-v{DATASET_VERSION}"
    out = Path(args.output)
    seeds = [args.seed + i for i in range(args.episodes)]
    ref_seeds = [args.seed + REF_SEED_OFFSET + j for j in range(args.ref_episodes)]
    ref_min, ref_max = reference_scores(make_env, ref_seeds)

    out.mkdir(parents=True, exist_ok=True)
    with datasets_path(out.resolve()):
        existing = out / dataset_id
        if existing.exists():  # only with --force (check_args)
            shutil.rmtree(existing)
        env = make_env()
        spec = env.spec
        collector = minari.DataCollector(env, record_infos=True, step_data_callback=RecordedInfo)
        try:
            episodes = record_episodes(collector, actor, seeds)
            create_dataset(collector, args, actor, dataset_id, spec, seeds, ref_seeds, (ref_min, ref_max))
        finally:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message=TEMPORARY_FOLDER, category=ResourceWarning)
                collector.close()
                collector = None  # the collector's emptied temporary folder goes now, quietly
    path = out / dataset_id
    steps = sum(ep.length for ep in episodes)
    print(
        f"dataset {dataset_id}: {len(episodes)} episodes, {steps} steps, ref_min_score {ref_min:.3f}, "
        f"ref_max_score {ref_max:.3f}: {path}"
    )
    return str(path)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except UsageError as exc:
        return report(PROG, exc)
    try:
        check_args(args)
        actor = make_actor(args)
    except UsageError as exc:
        return report(PROG, exc)
    write_dataset(args, actor)
    return 0


if __name__ == "__main__":
    sys.exit(main())
