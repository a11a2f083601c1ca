"""ResidualActionWrapper, ExpertPolicy, demonstrations and behaviour cloning."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch

import legged_envs
from legged_envs import baselines
from legged_envs.baselines.residual import ResidualActionWrapper, make_residual_env
from legged_envs.train.bc import behavior_clone
from legged_envs.train.expert_policy import (
    DEMO_KEYS,
    ExpertPolicy,
    collect_demonstrations,
    load_demonstrations,
    record_demonstrations,
    save_demonstrations,
)

ENV_IDS = legged_envs.ENV_IDS
torch.set_num_threads(1)  # small networks: threads only contend
N_STEPS = 250


def run_expert_directly(env_id: str, seed: int, n_steps: int, **env_kwargs):
    env = gym.make(env_id, **env_kwargs)
    expert = baselines.make_expert(env)
    obs, _ = env.reset(seed=seed)
    expert.reset()
    out = []
    for _ in range(n_steps):
        action = expert.act(obs)
        obs, reward, terminated, truncated, _ = env.step(action)
        out.append((np.asarray(action, dtype=np.float64).copy(), obs.copy(), reward, terminated, truncated))
        if terminated or truncated:
            obs, _ = env.reset()
            expert.reset()
    env.close()
    return out


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("scale", [0.3, 0.0])
def test_zero_residual_reproduces_the_expert_step_for_step(env_id, scale):
    # short episodes so that resets (and controller resets) happen inside the comparison
    kwargs = {"max_episode_steps": 100}
    expected = run_expert_directly(env_id, seed=3, n_steps=N_STEPS, **kwargs)
    env = make_residual_env(env_id, scale=scale, **kwargs)
    obs, _ = env.reset(seed=3)
    zero = np.zeros(env.action_space.shape)
    n_resets = 0
    for t, (action, exp_obs, exp_reward, exp_term, exp_trunc) in enumerate(expected):
        obs, reward, terminated, truncated, info = env.step(zero)
        assert np.array_equal(info["applied_action"], np.clip(action, -1, 1)), t
        assert np.array_equal(obs, exp_obs), t
        assert reward == exp_reward and terminated == exp_term and truncated == exp_trunc, t
        if terminated or truncated:
            obs, _ = env.reset()
            n_resets += 1
    assert n_resets >= 2


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_residual_is_added_to_the_expert_and_clipped(env_id):
    env = make_residual_env(env_id, scale=0.5)
    reference = gym.make(env_id)
    obs, _ = env.reset(seed=1)
    reference.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(40):
        residual = rng.uniform(-1.5, 1.5, size=env.action_space.shape)  # beyond [-1, 1]: clipped
        expert_action = env.expert_action.copy()
        obs, reward, terminated, truncated, info = env.step(residual)
        applied = np.clip(expert_action + 0.5 * np.clip(residual, -1, 1), -1, 1)
        assert np.allclose(info["applied_action"], applied)
        ref_obs, ref_reward, *_ = reference.step(applied)
        assert np.array_equal(obs, ref_obs) and reward == ref_reward
        if terminated or truncated:
            break


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_append_expert_action_extends_the_observation(env_id):
    env = make_residual_env(env_id, scale=0.2, append_expert_action=True)
    base = gym.make(env_id)
    n_obs, n_act = base.observation_space.shape[0], base.action_space.shape[0]
    assert env.observation_space.shape == (n_obs + n_act,)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (n_obs + n_act,)
    assert np.array_equal(obs[n_obs:], env.expert_action)
    first = env.expert_action.copy()
    for _ in range(50):
        obs, *_ = env.step(np.zeros(n_act))
        assert np.array_equal(obs[n_obs:], env.expert_action)
    assert np.array_equal(env.observation_space.low[n_obs:], -np.ones(n_act))
    assert not np.array_equal(first, env.expert_action)  # it follows the expert


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_residual_actions_raise_value_error(env_id):
    env = make_residual_env(env_id, scale=0.3)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    nan, inf = np.zeros(n), np.zeros(n)
    nan[0], inf[n - 1] = np.nan, -np.inf
    cases = [
        (nan, r"residual action entries \[0\] are not finite"),
        (inf, rf"residual action entries \[{n - 1}\] are not finite"),
        (np.zeros(n + 1), rf"residual action has shape \({n + 1},\)"),
        ("abc", "residual action must be a numeric array"),
    ]
    for bad, match in cases:
        with pytest.raises(ValueError, match=match):
            env.step(bad)


@pytest.mark.parametrize("scale", [-0.1, float("nan"), "big"])
def test_bad_scale_raises(scale):
    with pytest.raises(ValueError, match="residual scale"):
        make_residual_env("RaibertHopper-v0", scale=scale)


def test_scale_is_keyword_only():
    with pytest.raises(TypeError):
        ResidualActionWrapper(gym.make("RaibertHopper-v0"), 0.3)  # type: ignore[misc]


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_pickle_and_deepcopy_keep_the_controller_memory(env_id, how):
    env = make_residual_env(env_id, scale=0.3)
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    for _ in range(60):
        env.step(rng.uniform(-0.2, 0.2, size=env.action_space.shape))
    clone = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    assert clone.controller is not env.controller
    assert vars(clone.controller).keys() == vars(env.controller).keys()
    for _ in range(80):
        residual = rng.uniform(-0.2, 0.2, size=env.action_space.shape)
        a = env.step(residual)
        b = clone.step(residual)
        assert np.array_equal(a[0], b[0]) and a[1] == b[1] and a[2] == b[2]
        if a[2] or a[3]:
            break


def test_reset_resets_the_controller():
    env = make_residual_env("RaibertHopper-v0", scale=0.3)
    fresh = make_residual_env("RaibertHopper-v0", scale=0.3)
    env.reset(seed=0)
    for _ in range(73):  # leave the controller mid-hop
        env.step(np.zeros(env.action_space.shape))
    obs_a, _ = env.reset(seed=9)
    obs_b, _ = fresh.reset(seed=9)
    assert np.array_equal(obs_a, obs_b) and np.array_equal(env.expert_action, fresh.expert_action)
    for _ in range(120):
        a, b = env.step(np.zeros(2)), fresh.step(np.zeros(2))
        assert np.array_equal(a[0], b[0])


def test_vector_env_has_one_controller_per_sub_env():
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: make_residual_env("RaibertHopper-v0", scale=0.3) for _ in range(2)])
    c0, c1 = (e.controller for e in venv.envs)
    assert c0 is not c1
    venv.seed(11)
    venv.reset()
    expected = [run_expert_directly("RaibertHopper-v0", seed=11 + i, n_steps=120) for i in range(2)]
    for t in range(120):
        obs, rewards, dones, _ = venv.step(np.zeros((2, 2)))
        for i in range(2):
            assert rewards[i] == expected[i][t][2]
            if not dones[i]:
                assert np.array_equal(obs[i], expected[i][t][1])


# ------------------------------------------------------------------------------- ExpertPolicy
def _venv(env_id, n, normalize=False, residual=False, **kwargs):
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    def make():
        env = make_residual_env(env_id, scale=0.3, **kwargs) if residual else gym.make(env_id, **kwargs)
        return Monitor(env)

    venv = DummyVecEnv([make for _ in range(n)])
    return VecNormalize(venv) if normalize else venv


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_expert_policy_matches_the_expert_and_reads_raw_obs_under_vecnormalize(env_id):
    from stable_baselines3.common.evaluation import evaluate_policy

    results = []
    for normalize, residual in [(False, False), (True, False), (False, True)]:
        venv = _venv(env_id, 2, normalize=normalize, residual=residual, max_episode_steps=300)
        venv.seed(21)
        policy = ExpertPolicy(venv)
        rewards, lengths = evaluate_policy(policy, venv, n_eval_episodes=2, return_episode_rewards=True)
        results.append((sorted(rewards), sorted(lengths)))
    assert results[0] == results[1] == results[2]
    # and it is the expert run directly, episode for episode
    direct = []
    for i in range(2):
        env = gym.make(env_id, max_episode_steps=300)
        expert = baselines.make_expert(env)
        obs, _ = env.reset(seed=21 + i)
        expert.reset()
        total, n = 0.0, 0
        while True:
            obs, r, term, trunc, _ = env.step(expert.act(obs))
            total, n = total + r, n + 1
            if term or trunc:
                break
        direct.append(total)
    assert np.allclose(sorted(direct), results[0][0])


def test_expert_policy_resets_on_episode_start_and_from_env_id():
    policy = ExpertPolicy.from_env_id("RaibertHopper-v0", n_envs=2)
    env = gym.make("RaibertHopper-v0")
    obs, _ = env.reset(seed=0)
    batch = np.stack([obs, obs])
    first, _ = policy.predict(batch, episode_start=np.array([True, True]))
    for _ in range(30):
        policy.predict(batch, episode_start=np.array([False, False]))
    moved, _ = policy.predict(batch, episode_start=np.array([False, True]))
    # controller 1 was reset: it acts as on the first call; controller 0 was not
    assert np.array_equal(moved[1], first[1])
    twin = baselines.make_expert(env)
    twin.reset()
    for _ in range(32):
        expected = twin.act(obs)
    assert np.array_equal(moved[0], expected)
    assert policy.controllers[0].__dict__.keys() == twin.__dict__.keys()
    with pytest.raises(ValueError, match="one per sub-environment"):
        policy.predict(np.stack([obs] * 3))


def test_expert_policy_in_residual_env_is_the_zero_residual():
    venv = _venv("RaibertHopper-v0", 2, residual=True)
    obs = venv.reset()
    actions, _ = ExpertPolicy(venv).predict(obs)
    assert actions.shape == (2, *venv.action_space.shape) and not actions.any()


# ----------------------------------------------------------------------------- demonstrations
def test_record_and_load_demonstrations(tmp_path):
    path = record_demonstrations("RaibertHopper-v0", tmp_path / "demos.npz", 300, n_envs=2, seed=4)
    demos = load_demonstrations(path)
    assert set(DEMO_KEYS) <= set(demos)
    assert demos["observations"].shape[0] == demos["actions"].shape[0] == 300
    assert demos["episode_starts"][:2].all() and np.abs(demos["actions"]).max() <= 1.0
    assert [p.name for p in tmp_path.iterdir()] == ["demos.npz"]  # no temporary file left


@pytest.mark.parametrize("policy", ["expert", "zero"])
def test_demonstrations_keep_terminations_truncations_and_next_observations_apart(policy):
    """The expert runs into the 40-step time limit (truncations); zero actions stop the hopper's
    running, which ends the episode after 1 s (terminations, with a 150-step limit)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from legged_envs.train.expert_policy import collect_demonstrations

    limit = 40 if policy == "expert" else 150
    venv = DummyVecEnv([lambda: gym.make("RaibertHopper-v0", max_episode_steps=limit)])

    class Zero:
        def predict(self, obs, **_):
            return np.zeros((1, *venv.action_space.shape), dtype=np.float32), None

    demos = collect_demonstrations(venv, 210, None if policy == "expert" else Zero(), seed=0)
    ends = demos["terminations"] | demos["truncations"]
    assert not (demos["terminations"] & demos["truncations"]).any()
    assert (demos["truncations"] if policy == "expert" else demos["terminations"]).sum() >= 1
    if policy == "expert":
        assert not demos["terminations"].any() and demos["truncations"].sum() == 5  # rows 39, 79, ... 199
    inner = ~ends[:-1]  # within an episode the next observation is the next row's observation
    assert np.array_equal(demos["next_observations"][:-1][inner], demos["observations"][1:][inner])
    assert np.array_equal(demos["episode_starts"][1:], ends[:-1])  # an end is followed by a start
    for t in np.flatnonzero(ends[:-1]):  # at an end: the episode's last observation, not the reset's
        assert not np.array_equal(demos["next_observations"][t], demos["observations"][t + 1])


def test_interrupted_demonstration_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "demos.npz"
    good = {k: np.arange(4.0) for k in DEMO_KEYS}
    save_demonstrations(path, good)

    import legged_envs.train.expert_policy as pol

    real = pol.np.savez_compressed

    def half_then_fail(f, **arrays):
        f.write(b"PK\x03\x04 partial")
        raise RuntimeError("interrupted")

    pol.np.savez_compressed = half_then_fail
    try:
        with pytest.raises(RuntimeError, match="interrupted"):
            save_demonstrations(path, {k: np.zeros(2) for k in DEMO_KEYS})
    finally:
        pol.np.savez_compressed = real
    assert np.array_equal(load_demonstrations(path)["actions"], good["actions"])
    assert [p.name for p in tmp_path.iterdir()] == ["demos.npz"]
    with pytest.raises(ValueError, match="demonstrations lack"):
        save_demonstrations(path, {"observations": np.zeros(1)})


# ---------------------------------------------------------------------------- behaviour cloning
@pytest.fixture(scope="module")
def hopper_demos():
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: gym.make("RaibertHopper-v0")])
    demos = collect_demonstrations(venv, 600, seed=0)
    venv.close()
    return demos


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_behavior_cloning_fits_the_expert(algo, hopper_demos):
    import stable_baselines3 as sb3
    import torch as th

    cls = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]
    env = gym.make("RaibertHopper-v0")
    kwargs = {"policy_kwargs": {"net_arch": [64, 64]}, "seed": 0, "device": "cpu"}
    if algo != "ppo":
        kwargs["buffer_size"] = 100
    model = cls("MlpPolicy", env, **kwargs)
    obs = hopper_demos["observations"]
    obs = (obs - obs.mean(0)) / (obs.std(0) + 1e-8)
    before, _ = model.predict(obs, deterministic=True)
    target = hopper_demos["actions"]
    info = behavior_clone(model, obs, target, epochs=30, batch_size=64, learning_rate=3e-3)
    after, _ = model.predict(obs, deterministic=True)
    mse_before = float(np.mean((before - target) ** 2))
    mse_after = float(np.mean((after - target) ** 2))
    assert mse_after < 0.5 * mse_before and info["last_epoch_loss"] < info["first_epoch_loss"]
    if algo == "ppo":
        assert th.allclose(model.policy.log_std, th.full_like(model.policy.log_std, -2.0))
    if algo == "td3":
        for p, q in zip(model.actor.parameters(), model.actor_target.parameters(), strict=True):
            assert th.equal(p, q)
    with pytest.raises(ValueError, match="observations have shape"):
        behavior_clone(model, obs[:, :3], target)
