"""The experiment of a ``legged-train`` run (the RL Zoo's ``exp_manager`` role): environments,
model, behaviour-clone initialization, training, resume.

:func:`run_training` builds the training envs (:mod:`legged_envs.train.vecenv`), then either a new model
(:func:`build_model`, optionally initialized by :func:`behaviour_clone_init`) or the model of the
run's latest checkpoint (:func:`legged_envs.train.runs.restore_checkpoint`), trains it with the
:class:`~legged_envs.train.callbacks.RunCallback`, and writes the last checkpoint and the final model. With
the dummy vec env a resumed run reproduces the uninterrupted run bit for bit, evaluations and
best model included, wherever it was killed (PPO and SAC checked by tests/test_resume.py).
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import CallbackList

from legged_envs.train import runs
from legged_envs.train.bc import behavior_clone
from legged_envs.train.callbacks import CriticWarmup, InfoLogger, RunCallback
from legged_envs.train.config import RunConfig
from legged_envs.train.evaluation import episode_seeds
from legged_envs.train.expert_policy import collect_demonstrations, save_demonstrations
from legged_envs.train.hyperparams import algo_kwargs, algorithms
from legged_envs.train.usage import UsageError
from legged_envs.train.vecenv import find_vec_normalize, make_stack, make_venv, wrap_vec

#: callables ``hook(model, train_venv)`` run right after training (used by the tests)
END_HOOKS: list = []
#: offset of the demonstration env seeds from the run's seed (the evaluation's: legged_envs.train.evaluation)
DEMO_SEED_OFFSET = 20_000


def build_model(config: RunConfig, venv, device: str, tensorboard_log: str | None):
    """A new model; a residual run's starts with a mean residual of exactly zero (on its expert)
    unless ``residual_zero_init: false``."""
    algo_cls = algorithms()[config.algo]
    hp = config.hyperparams
    kwargs = algo_kwargs(hp, int(np.prod(venv.action_space.shape)))
    policy = hp.get("policy", "MlpPolicy")
    model = algo_cls(
        policy, venv, seed=config.seed, device=device, tensorboard_log=tensorboard_log, verbose=0, **kwargs
    )
    if config.residual and hp.get("residual_zero_init", True) and not config.bc_init:
        zero_mean_action(model)
    return model


def zero_mean_action(model) -> None:
    """Zero the policy's last layer: its mean (deterministic) action is 0 for every observation,
    so a residual policy starts exactly on its expert (Silver et al. 2018; Johannink et al. 2019).
    SAC's state-dependent log std starts at the policy's ``log_std_init`` (SB3's default -3)."""
    import torch as th

    with th.no_grad():
        actor = getattr(model, "actor", None)
        if actor is None:  # PPO / A2C
            head = model.policy.action_net
        else:  # SAC / TQC: a Linear; TD3: Sequential(..., Linear, Tanh)
            head = [m for m in actor.mu.modules() if isinstance(m, th.nn.Linear)][-1]
            if isinstance(getattr(actor, "log_std", None), th.nn.Linear):
                actor.log_std.weight.zero_()
                actor.log_std.bias.fill_(actor.log_std_init)
        head.weight.zero_()
        head.bias.zero_()
        if getattr(model, "actor_target", None) is not None:
            model.actor_target.load_state_dict(model.actor.state_dict())


def dry_build(config: RunConfig, device: str) -> None:
    """Build the env and the model once in memory, writing nothing, so that bad env kwargs
    or hyperparameter values fail before the run directory is touched."""
    try:
        venv = make_venv(config, 1)
    except (TypeError, ValueError, FileNotFoundError, gym.error.Error) as exc:
        raise UsageError(f"cannot make {config.env_id} with env kwargs {config.env_kwargs}: {exc}") from None
    try:
        venv = wrap_vec(venv, config, training=True)
        hp = dict(config.hyperparams)
        if "buffer_size" in hp:
            hp["buffer_size"] = 1  # do not allocate a replay buffer for the check
        build_model(dataclasses.replace(config, n_envs=1, hyperparams=hp), venv, device, None)
    except UsageError:
        raise
    except (TypeError, ValueError, AssertionError, KeyError, RuntimeError) as exc:
        raise UsageError(f"invalid hyperparameters for {config.algo}: {type(exc).__name__}: {exc}") from None
    finally:
        venv.close()


def make_eval_env(config: RunConfig, files: runs.RunFiles, resume: bool):
    """The evaluation env (one sub-env, its own Monitor files, rewards not normalized), or None."""
    if config.eval_freq <= 0:
        return None
    monitor = {"monitor_prefix": files.monitor_prefix("eval"), "monitor_append": resume, "snapshot": True}
    return make_stack(config, 1, training=False, norm_reward=False, **monitor)


def run_training(config: RunConfig, out: Path, device: str, progress_bar: bool, resume: bool) -> dict:
    """Train (or, with ``resume``, continue from the latest checkpoint) the run in ``out``; returns its summary."""
    files = runs.RunFiles(out)
    t_setup = time.time()
    ckpt = files.latest_checkpoint() if resume else None
    monitor = {"monitor_prefix": files.monitor_prefix("train"), "monitor_append": resume, "snapshot": True}
    # a resumed run's VecNormalize comes from its checkpoint (statistics; running returns: restore_checkpoint)
    venv = make_stack(config, config.n_envs, training=True, stats=ckpt, vec_env=config.vec_env, **monitor)
    eval_env = make_eval_env(config, files, resume)

    model, start_steps, bc_info = start_model(config, files, venv, eval_env, ckpt, device)
    callback = RunCallback(
        files,
        eval_env,
        save_freq=config.save_freq,
        eval_freq=config.eval_freq,
        eval_seeds=episode_seeds(config.seed, config.eval_episodes),
        start_steps=start_steps,
    )
    warmup = int(config.hyperparams.get("critic_warmup_steps", 0))
    # the warm-up first: it restores the actor before the run's callback takes a checkpoint
    callbacks = CallbackList(([CriticWarmup(warmup)] if warmup > start_steps else []) + [callback, InfoLogger()])
    remaining = config.timesteps - start_steps
    files.update_manifest(status="running", algo=config.algo, env_id=config.env_id, num_timesteps=start_steps)
    t0 = time.time()
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=callbacks,
            reset_num_timesteps=ckpt is None,
            tb_log_name="run",
            progress_bar=progress_bar,
        )
    wall = time.time() - t0
    for hook in END_HOOKS:
        hook(model, venv)
    timing = {"steps_this_session": int(model.num_timesteps) - start_steps, "wall": wall, "setup": t0 - t_setup}
    return finish_run(files, model, (venv, eval_env), callback, timing, bc_info)


def start_model(config: RunConfig, files, venv, eval_env, ckpt, device: str):
    """``(model, its steps so far, behaviour-cloning info or None)``: the run's model restored from
    ``ckpt`` (with its evaluation env's state and best model), or built new and, with ``bc_init``,
    cloned."""
    if ckpt is not None:
        model = runs.restore_checkpoint(
            ckpt, algorithms()[config.algo], venv, device=device, tensorboard_log=str(files.tb)
        )
        runs.restore_eval_env(ckpt, eval_env)
        runs.restore_best(ckpt)
        return model, int(model.num_timesteps), None
    model = build_model(config, venv, device, str(files.tb))
    return model, 0, behaviour_clone_init(config, model, venv, files) if config.bc_init else None


def finish_run(files, model, envs: tuple, callback, timing: dict[str, float], bc_info) -> dict:
    """The end of a run: a last evaluation, a checkpoint, the final model and its summary (``envs``:
    the training and the evaluation env, both closed here)."""
    venv, eval_env = envs
    if eval_env is not None and (not callback.history or callback.history[-1]["num_timesteps"] != model.num_timesteps):
        callback.evaluate()
    runs.save_checkpoint(files, model, venv, eval_env)
    steps, wall = timing["steps_this_session"], timing["wall"]
    summary = {
        "num_timesteps": int(model.num_timesteps),
        "steps_this_session": steps,
        "train_seconds": round(wall, 2),
        "setup_seconds": round(timing["setup"], 2),
        "steps_per_second": round(steps / wall, 1) if wall > 0 else None,
        "best_mean_reward": None if callback.best_steps is None else callback.best_mean,
        "best_num_timesteps": callback.best_steps,
        "bc": bc_info,
    }
    runs.save_final(files, model, venv, summary)
    venv.close()
    if eval_env is not None:
        eval_env.close()
    return summary


def _bc_progress(epoch: int, epochs: int, loss: float) -> None:
    """One line per epoch of behaviour cloning (stdout, like legged-train's other lines)."""
    print(f"cloning: epoch {epoch}/{epochs}, loss {loss:.4g}", flush=True)


def behaviour_clone_init(config: RunConfig, model, venv, files: runs.RunFiles) -> dict[str, Any]:
    """Expert demonstrations (raw observations) -> VecNormalize statistics -> BC of the policy."""
    bc = config.bc
    n_envs = config.n_envs
    demo_env = make_venv(config, n_envs)  # raw observations, no monitor: not part of the learning curve
    try:
        n_steps = max(1, math.ceil(bc.steps / n_envs))
        print(f"legged-train: recording {n_steps * n_envs} expert steps for behaviour cloning", flush=True)
        demos = collect_demonstrations(demo_env, n_steps, seed=config.seed + DEMO_SEED_OFFSET)
    finally:
        demo_env.close()
    save_demonstrations(files.demonstrations, demos)
    obs = demos["observations"]
    vn = find_vec_normalize(venv)
    if vn is not None and vn.norm_obs:
        vn.obs_rms.update(obs)  # start normalization from the expert's state distribution
        obs = vn.normalize_obs(obs)
    print(f"legged-train: behaviour cloning, {bc.epochs} epochs on {len(obs)} samples", flush=True)
    losses = behavior_clone(
        model, obs, demos["actions"], epochs=bc.epochs, log_std=bc.log_std, seed=config.seed, progress=_bc_progress
    )
    print(f"legged-train: behaviour cloning done, {', '.join(f'{k} {v:.4g}' for k, v in losses.items())}", flush=True)
    expert_return = float(demos["rewards"].sum() / max(1, (demos["terminations"] | demos["truncations"]).sum()))
    return {**losses, "n_samples": len(obs), "expert_return_per_episode": expert_return}
