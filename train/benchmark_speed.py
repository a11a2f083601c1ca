"""Performance benchmark: environment step rate against raw MuJoCo physics, in one run.

    python -m legged_envs.train.benchmark_speed [--steps 3000] [--rounds 5]
    python -m legged_envs.train.benchmark_speed --training [--train-steps 8192] [--rounds 3]
    python -m legged_envs.train.benchmark_speed --engines .venv/bin/python .venv-low/bin/python [--env ...]

For every registered environment (and Gymnasium's ``Hopper-v5`` as the reference), the
same control sequence is replayed through

* ``env.step`` of the environment as ``gymnasium.make`` returns it (with its wrappers), and
* raw ``mujoco.mj_step(model, data, nstep=frame_skip)`` on a copy of the same model, with
  the controls the environment would have written,

and the expert's ``act`` is timed on the recorded observations. Rounds alternate between
the three so that machine noise hits them alike; the figures are medians over rounds, and
the ratios (env rate / raw rate, expert time / env step time) are what to compare across
machines.

``--training`` measures what a user sees instead: SB3 PPO training steps per second (one env,
one torch thread, the learning study's PPO entry ``train/hyperparams/study-ppo.yml`` and its
VecNormalize) for every id from scratch and as a residual on its expert, and Gymnasium's
``Hopper-v5`` with the same settings, the rounds alternating between them; the ratios residual /
plain and plain / Hopper-v5 are what to compare.

``--engines`` compares stacks instead: the same env and raw timings run under each given
interpreter (its own installed mujoco; ``./tasks.sh range`` makes ``.venv-low`` on the lowest
supported one), one process per interpreter and round with the rounds alternating, and prints
each engine's rates against the first's.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import legged_envs
from legged_envs import baselines
from legged_envs.stack import stack_line
from legged_envs.train.usage import DefaultsHelpFormatter

#: the PPO entry the training mode times (the learning study's)
STUDY_PPO = Path(__file__).resolve().parent / "hyperparams" / "study-ppo.yml"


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


def time_training(env_id: str, residual: bool, steps: int) -> float:
    """Seconds of ``PPO.learn(steps)`` with the study's entry (model construction not counted)."""
    import torch as th
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from legged_envs.baselines.residual import ResidualActionWrapper
    from legged_envs.train.hyperparams import algo_kwargs, hyperparams_entry, normalize_kwargs

    th.set_num_threads(1)
    hp, _ = hyperparams_entry(STUDY_PPO, env_id, residual, allow_default=True)

    def make():
        env = gym.make(env_id)
        return ResidualActionWrapper(env, scale=hp["residual_scale"]) if residual else env

    venv = VecNormalize(DummyVecEnv([make]), **normalize_kwargs(hp))
    kwargs = algo_kwargs(hp, int(np.prod(venv.action_space.shape)))
    model = PPO(hp.get("policy", "MlpPolicy"), venv, seed=0, device="cpu", **kwargs)
    started = time.perf_counter()
    model.learn(total_timesteps=steps)
    elapsed = time.perf_counter() - started
    venv.close()
    return elapsed


def training_table(env_ids: list[str], steps: int, rounds: int) -> None:
    """Training steps/s, plain and residual, every id and the reference in every round."""
    cases = [(e, r) for e in env_ids for r in ((False, True) if e in legged_envs.ENV_IDS else (False,))]
    times: dict[tuple[str, bool], list[float]] = {c: [] for c in cases}
    for _ in range(rounds):
        for case in cases:
            times[case].append(time_training(*case, steps))
    rate = {c: steps / statistics.median(t) for c, t in times.items()}
    reference = rate.get(("Hopper-v5", False))
    print(stack_line())
    print(f"PPO training, {steps} steps x {rounds} rounds, medians; study entry {STUDY_PPO.name}, 1 env, 1 thread")
    print(
        f"{'environment':<20}{'plain steps/s':>15}{'residual steps/s':>18}{'residual/plain':>16}{'plain/Hopper-v5':>17}"
    )
    for env_id in env_ids:
        plain, res = rate[env_id, False], rate.get((env_id, True))
        cells = f"{plain:>15.0f}" + (f"{res:>18.0f}{res / plain:>16.2f}" if res else f"{'-':>18}{'-':>16}")
        print(f"{env_id:<20}{cells}" + (f"{plain / reference:>17.2f}" if reference else ""))


def speed_rows(env_ids: list[str], steps: int, rounds: int) -> list[dict]:
    """Per id: env and raw steps/s, their ratio, the expert's microseconds a step and share."""
    rows = []
    for env_id in env_ids:
        ours = env_id in legged_envs.ENV_IDS
        actions, observations, controls, resets = record_rollout(env_id, steps, use_expert=ours)
        env_times, raw_times, expert_times = [], [], []
        for _ in range(rounds):
            env_times.append(time_env(env_id, actions, resets))
            raw_times.append(time_raw(env_id, controls, resets))
            if ours:
                expert_times.append(time_expert(env_id, observations))
        env_rate = steps / statistics.median(env_times)
        raw_rate = steps / statistics.median(raw_times)
        expert_us = 1e6 * statistics.median(expert_times) / steps if ours else float("nan")
        rows.append(
            {
                "env": env_id,
                "env_rate": env_rate,
                "raw_rate": raw_rate,
                "env_per_raw": env_rate / raw_rate,
                "expert_us": expert_us,
                "expert_per_env": expert_us * env_rate / 1e6,
            }
        )
    return rows


def engines_table(pythons: list[str], env_ids: list[str], steps: int, rounds: int) -> None:
    """Env and raw steps/s of the same ids under each interpreter in ``pythons`` (each its own
    installed stack, e.g. ``.venv`` and the range task's ``.venv-low``), one process per
    interpreter and round, the rounds alternating; medians, and each against the first."""
    runs: dict[str, list[list[dict]]] = {py: [] for py in pythons}
    versions = {}
    for _ in range(rounds):
        for py in pythons:
            argv = [
                py,
                "-m",
                "legged_envs.train.benchmark_speed",
                "--json",
                "--rounds",
                "1",
                "--steps",
                str(steps),
                "--env",
            ]
            out = subprocess.run([*argv, *env_ids], check=True, capture_output=True, text=True).stdout
            result = json.loads(out)
            versions[py] = result["stack"]
            runs[py].append(result["rows"])
    print(f"{steps} steps x {rounds} rounds, one process per interpreter and round, medians")
    for i, py in enumerate(pythons):
        print(f"engine {i}: {versions[py]}")
    header = f"{'environment':<20}" + "".join(f"{f'env/s {i}':>11}{f'raw/s {i}':>11}" for i in range(len(pythons)))
    print(header + "".join(f"{f'env {i}/0':>9}{f'raw {i}/0':>9}" for i in range(1, len(pythons))))
    for k, env_id in enumerate(env_ids):
        keys = ("env_rate", "raw_rate")
        rate = {py: [statistics.median(r[k][key] for r in runs[py]) for key in keys] for py in pythons}
        line = f"{env_id:<20}" + "".join(f"{rate[py][0]:>11.0f}{rate[py][1]:>11.0f}" for py in pythons)
        first = rate[pythons[0]]
        print(line + "".join(f"{rate[py][0] / first[0]:>9.2f}{rate[py][1] / first[1]:>9.2f}" for py in pythons[1:]))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m legged_envs.train.benchmark_speed",
        description=__doc__.split("\n\n")[0],
        formatter_class=DefaultsHelpFormatter,
    )
    parser.add_argument("--steps", type=int, default=3000, help="environment steps per timing")
    parser.add_argument("--rounds", type=int, default=5, help="rounds (the figures are medians over them)")
    parser.add_argument("--env", nargs="+", default=[*legged_envs.ENV_IDS, "Hopper-v5"], help="environment ids")
    parser.add_argument("--training", action="store_true", help="SB3 PPO training steps/s, plain and residual")
    parser.add_argument("--train-steps", type=int, default=8192, help="training steps per timing (--training)")
    parser.add_argument(
        "--engines", nargs="+", metavar="PYTHON", help="compare env step rates under these interpreters' stacks"
    )
    parser.add_argument("--json", action="store_true", help="print the table as JSON (with the stack)")
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.steps < 1 or args.rounds < 1:
        parser.error(f"--steps and --rounds must be >= 1, got {args.steps} and {args.rounds}")
    if args.training:
        training_table(args.env, args.train_steps, args.rounds)
        return 0
    if args.engines:
        engines_table(args.engines, args.env, args.steps, args.rounds)
        return 0
    rows = speed_rows(args.env, args.steps, args.rounds)
    if args.json:
        print(json.dumps({"stack": stack_line(), "rows": rows}))
        return 0
    print(stack_line())
    print(f"{args.steps} steps x {args.rounds} rounds, medians; raw = mj_step with nstep=frame_skip")
    print(f"{'environment':<20}{'env steps/s':>13}{'raw steps/s':>13}{'env/raw':>9}{'expert us':>11}{'expert/env':>12}")
    for r in rows:
        print(
            f"{r['env']:<20}{r['env_rate']:>13.0f}{r['raw_rate']:>13.0f}{r['env_per_raw']:>9.2f}"
            f"{r['expert_us']:>11.1f}{r['expert_per_env']:>12.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
