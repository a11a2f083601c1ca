"""Performance benchmark: environment step rate against raw MuJoCo physics, in one run.

    python -m train.benchmark_speed [--steps 3000] [--rounds 5]

For every registered environment (and Gymnasium's ``Hopper-v5`` as the reference), the
same control sequence is replayed through

* ``env.step`` of the environment as ``gymnasium.make`` returns it (with its wrappers), and
* raw ``mujoco.mj_step(model, data, nstep=frame_skip)`` on a copy of the same model, with
  the controls the environment would have written,

and the expert's ``act`` is timed on the recorded observations. Rounds alternate between
the three so that machine noise hits them alike; the figures are medians over rounds, and
the ratios (env rate / raw rate, expert time / env step time) are what to compare across
machines.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

import baselines
import legged_envs


def record_rollout(env_id: str, steps: int, use_expert: bool):
    """Actions, observations and controls of one rollout (expert, or random if none)."""
    env = gym.make(env_id)
    expert = baselines.make_expert(env) if use_expert else None
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    if expert:
        expert.reset()
    actions, observations, controls, resets = [], [], [], []
    for _ in range(steps):
        action = expert.act(obs) if expert else rng.uniform(-1, 1, env.action_space.shape)
        observations.append(obs)
        actions.append(np.asarray(action, dtype=np.float64))
        obs, _, terminated, truncated, _ = env.step(action)
        controls.append(env.unwrapped.data.ctrl.copy())
        resets.append(terminated or truncated)
        if terminated or truncated:
            obs, _ = env.reset()
            if expert:
                expert.reset()
    env.close()
    return np.array(actions), np.array(observations), np.array(controls), resets


def time_env(env_id, actions, resets) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    step = env.step
    started = time.perf_counter()
    for action, reset in zip(actions, resets, strict=True):
        step(action)
        if reset:
            env.reset()
    elapsed = time.perf_counter() - started
    env.close()
    return elapsed


def time_raw(env_id, controls, resets) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    model = env.unwrapped.model
    data = mujoco.MjData(model)
    mujoco.mj_copyData(data, model, env.unwrapped.data)
    start_state = mujoco.MjData(model)
    mujoco.mj_copyData(start_state, model, data)
    nstep = env.unwrapped.frame_skip
    started = time.perf_counter()
    for ctrl, reset in zip(controls, resets, strict=True):
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep=nstep)
        if reset:
            mujoco.mj_copyData(data, model, start_state)
    elapsed = time.perf_counter() - started
    env.close()
    return elapsed


def time_expert(env_id, observations) -> float:
    env = gym.make(env_id)
    expert = baselines.make_expert(env)
    expert.reset()
    act = expert.act
    started = time.perf_counter()
    for obs in observations:
        act(obs)
    return time.perf_counter() - started


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--env", nargs="+", default=[*legged_envs.ENV_IDS, "Hopper-v5"])
    args = parser.parse_args(argv)

    rows = []
    for env_id in args.env:
        ours = env_id in legged_envs.ENV_IDS
        actions, observations, controls, resets = record_rollout(env_id, args.steps, use_expert=ours)
        env_times, raw_times, expert_times = [], [], []
        for _ in range(args.rounds):
            env_times.append(time_env(env_id, actions, resets))
            raw_times.append(time_raw(env_id, controls, resets))
            if ours:
                expert_times.append(time_expert(env_id, observations))
        env_rate = args.steps / statistics.median(env_times)
        raw_rate = args.steps / statistics.median(raw_times)
        expert_us = 1e6 * statistics.median(expert_times) / args.steps if ours else float("nan")
        env_us = 1e6 / env_rate
        rows.append((env_id, env_rate, raw_rate, env_rate / raw_rate, expert_us, expert_us / env_us))

    print(f"{args.steps} steps x {args.rounds} rounds, medians; raw = mj_step with nstep=frame_skip")
    print(f"{'environment':<20}{'env steps/s':>13}{'raw steps/s':>13}{'env/raw':>9}{'expert us':>11}{'expert/env':>12}")
    for env_id, env_rate, raw_rate, ratio, expert_us, expert_share in rows:
        print(f"{env_id:<20}{env_rate:>13.0f}{raw_rate:>13.0f}{ratio:>9.2f}{expert_us:>11.1f}{expert_share:>12.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
