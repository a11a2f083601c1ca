"""The callback of a ``legged-train`` run: checkpoints at clean points, evaluation, the best model."""

from __future__ import annotations

import math
import os
import shutil

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import sync_envs_normalization

from legged_envs.train import runs
from legged_envs.train.evaluation import evaluate_seeded
from legged_envs.train.vecenv import find_vec_normalize


def _next_multiple(steps: int, every: int) -> float:
    """The first multiple of ``every`` after ``steps`` (never, if ``every`` is 0)."""
    return (steps // every + 1) * every if every > 0 else math.inf


class RunCallback(BaseCallback):
    """Atomic checkpoints every ``save_freq`` steps, taken at the start of a rollout (the last
    update is done and no rollout data is held, so that a resumed run continues exactly), and an
    evaluation every ``eval_freq`` steps on ``eval_env`` (one deterministic episode per seed of
    ``eval_seeds``, the same episodes at every evaluation: :mod:`legged_envs.train.evaluation`; VecNormalize
    statistics synchronised), the best model kept in the run directory.

    A resumed run (``start_steps`` > 0) keeps the evaluation history and the best model up to
    its checkpoint.
    """

    def __init__(
        self,
        files: runs.RunFiles,
        eval_env,
        *,
        save_freq: int,
        eval_freq: int,
        eval_seeds: list[int],
        start_steps: int,
    ):
        super().__init__()
        self.files = files
        self.eval_env = eval_env
        self.save_freq, self.eval_freq, self.eval_seeds = int(save_freq), int(eval_freq), list(eval_seeds)
        self.next_save = _next_multiple(start_steps, self.save_freq)
        self.next_eval = _next_multiple(start_steps, self.eval_freq)
        self.history = [h for h in runs.read_evaluations(files.root) if h["num_timesteps"] <= start_steps]
        best = files.best_record()
        self.best_mean = -math.inf if best is None else float(best["mean_reward"])
        self.best_steps = None if best is None else int(best["num_timesteps"])
        # a best model after the checkpoint (of a killed session) is the one this run makes
        # again, evaluated the same; a previous best left by a kill inside save_best goes
        for old in files.best.glob("step_*"):
            if best is None or old.name != best["dir"]:
                shutil.rmtree(old, ignore_errors=True)

    def _on_training_start(self) -> None:
        # the policy before any update (a residual run's: its expert's own score)
        if self.num_timesteps == 0 and self.eval_freq > 0 and not self.history:
            self.evaluate()

    # the start of a rollout is a clean point: the last update is done, no rollout data
    def _on_rollout_start(self) -> None:
        if self.num_timesteps >= self.next_save:
            runs.save_checkpoint(self.files, self.model, self.training_env, self.eval_env)
            self.next_save = _next_multiple(self.num_timesteps, self.save_freq)

    def _on_step(self) -> bool:
        runs.kill_point("step", self.num_timesteps)  # test-only hook (no-op)
        if self.num_timesteps >= self.next_eval:
            self.evaluate()
            self.next_eval = _next_multiple(self.num_timesteps, self.eval_freq)
        return True

    def evaluate(self) -> None:
        if self.eval_env is None:
            return
        if find_vec_normalize(self.training_env) is not None:
            sync_envs_normalization(self.training_env, self.eval_env)
        steps = int(self.num_timesteps)
        rewards, lengths = evaluate_seeded(
            self.model,
            self.eval_env,
            self.eval_seeds,
            after_episode=(lambda i: runs.kill_point("eval", steps)) if os.environ.get(runs.KILL_ENV) else None,
        )
        mean, std = float(np.mean(rewards)), float(np.std(rewards))
        self.history.append(
            {"num_timesteps": steps, "mean_reward": mean, "std_reward": std, "mean_ep_length": float(np.mean(lengths))}
        )
        runs.write_evaluations(self.files, self.history)
        self.logger.record("eval/mean_reward", mean)
        self.logger.record("eval/mean_ep_length", float(np.mean(lengths)))
        if mean > self.best_mean:
            self.best_mean, self.best_steps = mean, steps
            runs.save_best(self.files, self.model, self.training_env, steps, mean)
        print(
            f"eval at {steps} steps: return {mean:.1f} +- {std:.1f}, episode length {np.mean(lengths):.0f} steps",
            flush=True,
        )


def actor_parameters(model) -> list:
    """The tensors that decide the policy's actions: the actor's parameters (PPO: the policy
    network, action head and log std; SAC/TD3/TQC: the actor) and SAC's entropy coefficient."""
    policy = model.policy
    if hasattr(model, "actor") and model.actor is not None:
        params = list(model.actor.parameters())
    else:
        params = [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters()]
        params += [policy.log_std] if isinstance(getattr(policy, "log_std", None), th.nn.Parameter) else []
        if not policy.share_features_extractor:
            params += list(policy.pi_features_extractor.parameters())
    log_ent_coef = getattr(model, "log_ent_coef", None)
    return params + ([log_ent_coef] if isinstance(log_ent_coef, th.Tensor) else [])


class CriticWarmup(BaseCallback):
    """The critic learns for the first ``steps`` environment steps while the policy stays as it
    started (Silver et al., "Residual Policy Learning", 2018): every update of that span is run as
    usual and the actor's tensors are put back to what they were before it, so the residual stays
    at its start (zero) until the value function has learned the expert's returns.

    The actor is copied at the end of each rollout and restored at the start of the next, before
    any checkpoint is taken there (put this callback first), so a resumed run is unchanged."""

    def __init__(self, steps: int):
        super().__init__()
        self.steps = int(steps)
        self._saved: list | None = None

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        if self.num_timesteps < self.steps:
            self._saved = [p.detach().clone() for p in actor_parameters(self.model)]

    def _restore(self) -> None:
        if self._saved is not None:
            with th.no_grad():
                for p, saved in zip(actor_parameters(self.model), self._saved, strict=True):
                    p.copy_(saved)
            self._saved = None

    def _on_rollout_start(self) -> None:
        self._restore()

    def _on_training_end(self) -> None:
        self._restore()


class InfoLogger(BaseCallback):
    """The suite's own TensorBoard tags from the training envs' ``info``, as means over the steps
    since the logger last wrote: each weighted reward term per step (``reward/<term>``), the
    tracking error (``tracking/speed_error``, |tracked - commanded| of the first command component),
    and of the episodes ended in that span their count (``episodes/ended``) and the share of each
    ending (``termination/<reason>``, ``time_limit`` the survivors'). The values are recorded at the
    end of every rollout; PPO writes the log after each rollout, so its span is one rollout, while
    SAC's rollouts are single steps and its log is written every few episodes, so its span runs over
    all the rollouts since (a span ends when the logger has been written, which empties it)."""

    def __init__(self):
        super().__init__()
        self._sums: dict[str, float] = {}
        self._steps = 0
        self._endings: list[str] = []
        self._recorded: list[str] = []

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            self._steps += 1
            for key, value in info.items():
                if key.startswith("reward_"):
                    self._sums[key] = self._sums.get(key, 0.0) + float(value)
            if "command" in info and "tracked_velocity" in info:
                error = abs(float(info["tracked_velocity"][0]) - float(info["command"][0]))
                self._sums["speed_error"] = self._sums.get("speed_error", 0.0) + error
            if "episode" in info:
                self._endings.append(str(info.get("termination_reason", "unknown")))
        return True

    def _written_since(self) -> bool:
        """Whether the logger wrote (and emptied) its values since this callback last recorded."""
        return bool(self._recorded) and not any(tag in self.logger.name_to_value for tag in self._recorded)

    def _on_rollout_end(self) -> None:
        if self._steps == 0:
            return
        records = {}
        for key, total in self._sums.items():
            tag = "tracking/speed_error" if key == "speed_error" else f"reward/{key.removeprefix('reward_')}"
            records[tag] = total / self._steps
        if self._endings:
            records["episodes/ended"] = len(self._endings)
            for reason in sorted(set(self._endings)):
                records[f"termination/{reason}"] = self._endings.count(reason) / len(self._endings)
        for tag, value in records.items():
            self.logger.record(tag, value)
        self._recorded = list(records)

    def _on_rollout_start(self) -> None:
        if self._written_since():
            self._sums, self._steps, self._endings, self._recorded = {}, 0, [], []
