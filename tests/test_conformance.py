"""Conformance suite: every registered environment of the suite goes through these tests."""

from __future__ import annotations

import copy
import inspect
import math
import os
import pickle
import re
import warnings

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import legged_envs
from legged_envs.base import asset_path

ENV_IDS = legged_envs.ENV_IDS
N_STEPS = 200
#: each environment's packaged model file
MODEL_FILES = {
    "RaibertHopper-v0": "raibert_hopper.xml",
    "RabbitRun-v0": "rabbit.xml",
    "RabbitWalkToRun-v0": "rabbit.xml",
    **{env_id: "quadruped.xml" for env_id in ("QuadTrot-v0", "QuadPace-v0", "QuadBound-v0", "QuadRun-v0")},
}


def random_actions(env, n, seed=123):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(n, *env.action_space.shape))


def rollout(env, actions, seed):
    """Observations, rewards, flags and infos of a rollout from reset(seed)."""
    obs, info = env.reset(seed=seed)
    trace = [(obs, info)]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        trace.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            obs, info = env.reset()
            trace.append((obs, info))
    return trace


def assert_same_trace(a, b):
    assert len(a) == len(b)
    for item_a, item_b in zip(a, b, strict=True):
        for x, y in zip(item_a, item_b, strict=True):
            if isinstance(x, dict):
                assert x.keys() == y.keys()
                for key in x:
                    np.testing.assert_array_equal(x[key], y[key], err_msg=key)
            else:
                np.testing.assert_array_equal(x, y)


def unexpected_warnings(caught):
    """Warning messages other than the infinite-observation-bounds one (allowed)."""
    return [str(w.message) for w in caught if "infinit" not in str(w.message).lower()]


@pytest.fixture(params=ENV_IDS)
def env_id(request):
    return request.param


def test_every_environment_is_registered_and_importable():
    assert "RaibertHopper-v0" in ENV_IDS
    for env_id in ENV_IDS:
        assert env_id in gym.registry


def test_make_with_module_prefix_registers_on_demand(env_id):
    env = gym.make(f"legged_envs:{env_id}")
    assert env.spec.id == env_id
    env.close()


def test_gymnasium_check_env_without_warnings_beyond_infinite_bounds(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert unexpected_warnings(caught) == []


def test_sb3_check_env_without_warnings_beyond_infinite_bounds(env_id):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, warn=True)
    assert unexpected_warnings(caught) == []


def test_same_seed_gives_identical_rollouts(env_id):
    env_a, env_b = gym.make(env_id), gym.make(env_id)
    actions = random_actions(env_a, N_STEPS)
    assert_same_trace(rollout(env_a, actions, seed=7), rollout(env_b, actions, seed=7))


def test_reset_with_same_seed_gives_same_state(env_id):
    env = gym.make(env_id)
    obs1, info1 = env.reset(seed=11)
    state1 = (env.unwrapped.data.qpos.copy(), env.unwrapped.data.qvel.copy())
    env.step(env.action_space.sample())
    obs2, info2 = env.reset(seed=11)
    np.testing.assert_array_equal(obs1, obs2)
    np.testing.assert_array_equal(state1[0], env.unwrapped.data.qpos)
    np.testing.assert_array_equal(state1[1], env.unwrapped.data.qvel)
    np.testing.assert_array_equal(info1["command"], info2["command"])
    obs3, _ = env.reset(seed=12)
    assert not np.array_equal(obs1, obs3)


@pytest.mark.parametrize("clone", [pickle.loads, copy.deepcopy], ids=["pickle", "deepcopy"])
def test_pickle_and_deepcopy_keep_state_mid_episode(env_id, clone):
    env = gym.make(env_id)
    actions = random_actions(env, 100)
    env.reset(seed=3)
    for action in actions[:50]:
        env.step(action)
    twin = clone(pickle.dumps(env)) if clone is pickle.loads else clone(env)
    np.testing.assert_array_equal(twin.unwrapped.data.qpos, env.unwrapped.data.qpos)
    for action in actions[50:]:
        out_a, out_b = env.step(action), twin.step(action)
        assert_same_trace([out_a], [out_b])
        if out_a[2] or out_a[3]:
            break
    # the random generator travels too: the next reset samples the same command
    np.testing.assert_array_equal(env.reset()[1]["command"], twin.reset()[1]["command"])


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec(env_id, mode):
    envs = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode)
    try:
        obs, info = envs.reset(seed=0)
        assert obs.shape == (2, *envs.single_observation_space.shape)
        assert not np.array_equal(obs[0], obs[1])  # sub-environments are seeded apart
        for _ in range(5):
            obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert np.isfinite(obs).all() and reward.shape == (2,)
        assert "x_velocity" in info
    finally:
        envs.close()


def test_reward_is_sum_of_terms_and_info_matches_simulator(env_id):
    env = gym.make(env_id)
    env.reset(seed=5)
    data = env.unwrapped.data
    for action in random_actions(env, 50):
        obs, reward, terminated, truncated, info = env.step(action)
        terms = [value for key, value in info.items() if key.startswith("reward_")]
        assert len(terms) >= 3
        total = 0.0
        for value in terms:
            total += value
        assert reward == total
        assert info["x_position"] == data.qpos[0]
        assert info["x_velocity"] == data.qvel[0]
        np.testing.assert_array_equal(info["command"], env.unwrapped.command)
        # the tracking term compares the command with the tracked velocity, nothing else
        tracked = info["tracked_velocity"]
        assert tracked.shape == info["command"].shape
        sigma = env.unwrapped._tracking_sigma
        kernel = math.exp(-float(np.sum((tracked - info["command"]) ** 2)) / sigma**2)
        assert info["reward_tracking"] == pytest.approx(env.unwrapped.reward_weights["tracking"] * kernel, rel=1e-12)
        if terminated:
            assert isinstance(info["termination_reason"], str) and info["termination_reason"]
            break


def test_reward_terms_are_weighted_by_the_weight_keywords(env_id):
    weights = gym.make(env_id).unwrapped.reward_weights
    keyword = {name: "energy_cost_weight" if name == "energy" else f"{name}_reward_weight" for name in weights}
    doubled = gym.make(env_id, **{keyword[name]: 2.0 * w for name, w in weights.items()}).unwrapped
    assert doubled.reward_weights == {name: 2.0 * w for name, w in weights.items()}
    env = gym.make(env_id).unwrapped
    env.reset(seed=2)
    doubled.reset(seed=2)
    for action in random_actions(env, 20):
        out, out2 = env.step(action), doubled.step(action)
        terms = {key: value for key, value in out[4].items() if key.startswith("reward_")}
        assert terms.keys() == {f"reward_{name}" for name in weights}
        for key, value in terms.items():
            assert out2[4][key] == 2.0 * value, key  # exact: a power of two
        assert out2[1] == 2.0 * out[1]
        if out[2]:
            break
    with pytest.raises(ValueError, match="weight of reward term 'alive'"):
        gym.make(env_id, alive_reward_weight=float("nan"))


def observation_table(doc: str) -> dict[int, str]:
    """Index -> name of every entry of the **Observation** table of an environment's docstring
    (an RST simple table; a row ``4-7  hip_x_1..4`` stands for ``hip_x_1`` to ``hip_x_4``)."""
    lines = [line.strip() for line in doc.split("**Observation**", 1)[1].splitlines()]
    rules = [k for k, line in enumerate(lines) if line and set(line) <= {"=", " "}]
    table: dict[int, str] = {}
    for line in filter(None, lines[rules[1] + 1 : rules[2]]):
        index, name = line.split()[:2]
        first, _, last = index.partition("-")
        first, last = int(first), int(last or first)
        numbered = re.fullmatch(r"(\w*?)(\d+)\.\.(\d+)", name)
        if numbered:
            stem, start, stop = numbered.groups()
            names = [f"{stem}{k}" for k in range(int(start), int(stop) + 1)]
        else:
            names = [name]
        assert len(names) == last - first + 1, f"row {line!r}: {len(names)} names for indices {index}"
        for k, entry in enumerate(names, start=first):
            assert k not in table, f"index {k} appears twice in the table"
            table[k] = entry
    return table


def test_every_observation_name_is_in_the_docstring_table(env_id):
    """Each class's table lists its entries; a task built on a robot (QuadRunEnv on
    QuadrupedEnv) lists only those it appends, and its parent's table gives the rest."""
    env_class = type(gym.make(env_id).unwrapped)
    table: dict[int, str] = {}
    for cls in reversed(env_class.__mro__):
        if "observation_names" in vars(cls) and "**Observation**" in (cls.__doc__ or ""):
            table.update(observation_table(cls.__doc__))
    assert table == dict(enumerate(env_class.observation_names))


def test_command_option_fixes_the_command(env_id):
    env = gym.make(env_id)
    n = len(env.unwrapped.command_names)
    low, high = env.unwrapped.command_range.T
    value = low + (high - low) * np.linspace(0.25, 0.75, n)  # inside command_range
    _, info = env.reset(seed=0, options={"command": value})
    np.testing.assert_allclose(info["command"], value)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    np.testing.assert_allclose(info["command"], value)
    with pytest.raises(ValueError, match="command"):
        env.reset(options={"command": [np.nan] * n})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"comand": value})


def test_command_outside_its_range_is_refused_with_the_way_to_widen_it(env_id):
    env = gym.make(env_id)
    low, high = env.unwrapped.command_range.T
    for outside in (high + 0.1, low - 0.1, high * 0 + 50.0):
        with pytest.raises(ValueError, match=r"outside command_range .*wider command_range"):
            env.reset(options={"command": outside})
    widened = gym.make(env_id, command_range=np.stack((low, high + 0.1), axis=1))
    _, info = widened.reset(seed=0, options={"command": high + 0.1})
    np.testing.assert_allclose(info["command"], high + 0.1)


def test_resampled_commands_stay_in_range(env_id):
    dt = gym.make(env_id).unwrapped.dt
    env = gym.make(env_id, command_resample_interval=dt)
    low, high = env.unwrapped.command_range.T
    _, info = env.reset(seed=3)
    commands = [info["command"]]
    for _ in range(30):
        *_, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        commands.append(info["command"])
        if terminated or truncated:
            break
    commands = np.array(commands)
    assert len({tuple(c) for c in commands}) > 5
    assert (commands >= low).all() and (commands <= high).all()


def float_keywords(env_id) -> list[str]:
    """The constructor keywords of an environment whose default is a float (weights,
    thresholds, widths, model figures)."""
    signature = inspect.signature(type(gym.make(env_id).unwrapped).__init__)
    return [p.name for p in signature.parameters.values() if isinstance(p.default, float)]


def test_non_finite_keywords_are_refused_naming_the_keyword(env_id):
    names = float_keywords(env_id)
    assert "tracking_sigma" in names and "alive_reward_weight" in names
    for name in names:
        for bad in (float("nan"), float("inf"), "fast"):
            with pytest.raises(ValueError, match=name):
                gym.make(env_id, **{name: bad})
    for width in (0.0, -0.25):
        with pytest.raises(ValueError, match="tracking_sigma"):
            gym.make(env_id, tracking_sigma=width)
    for bad in (float("nan"), True, "2"):  # True is not a number of seconds
        with pytest.raises(ValueError, match="command_resample_interval"):
            gym.make(env_id, command_resample_interval=bad)
    n = len(gym.make(env_id).unwrapped.command_names)
    with pytest.raises(ValueError, match="command_range"):
        gym.make(env_id, command_range=[("0", "1")] * n)
    env = gym.make(env_id)
    with pytest.raises(ValueError, match="options\\['command'\\]"):
        env.reset(seed=0, options={"command": ["0.5"] * n})  # a string is not a speed


def test_another_robots_model_is_refused_naming_xml_file(env_id):
    for other_file in set(MODEL_FILES.values()):
        if other_file != MODEL_FILES[env_id]:
            with pytest.raises(ValueError, match=r"xml_file .* is not a \w+ model: it has no "):
                gym.make(env_id, xml_file=asset_path(other_file))


def test_command_resampled_mid_episode_when_asked(env_id):
    dt = gym.make(env_id).unwrapped.dt
    env = gym.make(env_id, command_resample_interval=3 * dt)
    _, info = env.reset(seed=1)
    commands = [info["command"]]
    steps = 10
    for _ in range(steps):
        *_, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        commands.append(info["command"])
        if terminated or truncated:
            break
    assert len({tuple(c) for c in commands}) >= 2


def test_rgb_array_render_is_not_blank(env_id):
    env = gym.make(env_id, render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5.0  # not one flat colour


def test_default_camera_follows_the_robot(env_id):
    """Frames come from a model camera that tracks the robot's root body, so the robot stays in
    the frame wherever it runs (here: moved 20 m forward)."""
    env = gym.make(env_id, render_mode="rgb_array", width=160, height=120).unwrapped
    env.reset(seed=0)
    model, data = env.model, env.data
    camera = env.mujoco_renderer.camera_id
    root = model.jnt_bodyid[0]
    assert model.body_parentid[root] == 0  # the robot's root body, child of the world
    assert camera >= 0 and model.cam_bodyid[camera] == root
    tracking_modes = (mujoco.mjtCamLight.mjCAMLIGHT_TRACK, mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM)
    assert int(model.cam_mode[camera]) in {int(mode) for mode in tracking_modes}
    robot_geoms = np.flatnonzero(model.geom_bodyid != 0)
    renderer = mujoco.Renderer(model, 120, 160)
    renderer.enable_segmentation_rendering()

    def robot_pixels() -> int:
        renderer.update_scene(data, camera=camera)
        ids, types = np.moveaxis(renderer.render(), -1, 0)
        return int(np.isin(ids[types == mujoco.mjtObj.mjOBJ_GEOM], robot_geoms).sum())

    at_start = robot_pixels()
    data.qpos[0] += 20.0
    mujoco.mj_forward(model, data)
    moved = robot_pixels()
    renderer.close()
    env.close()
    assert at_start > 0.005 * 120 * 160  # the robot is in view at the start
    assert moved == pytest.approx(at_start, rel=0.05)
    with pytest.raises(ValueError, match="camera_name 'top'"):
        gym.make(env_id, render_mode="rgb_array", camera_name="top")


def test_bad_actions_raise_clear_errors(env_id):
    env = gym.make(env_id).unwrapped  # no passive checker in between
    env.reset(seed=0)
    shape = env.action_space.shape
    bad = np.zeros(shape)
    bad[0] = np.nan
    with pytest.raises(ValueError, match=r"\[0\].*not finite"):
        env.step(bad)
    bad[0] = np.inf
    with pytest.raises(ValueError, match="not finite"):
        env.step(bad)
    with pytest.raises(ValueError, match=rf"expected \({shape[0]},\)"):
        env.step(np.zeros(shape[0] + 1))
    with pytest.raises(ValueError, match="numeric"):
        env.step("forward")


def test_out_of_range_actions_are_clipped(env_id):
    env_a, env_b = gym.make(env_id).unwrapped, gym.make(env_id).unwrapped
    env_a.reset(seed=0)
    env_b.reset(seed=0)
    action = np.linspace(-3.0, 3.0, env_a.action_space.shape[0])  # partly out of range
    out_a = env_a.step(action)
    out_b = env_b.step(np.clip(action, -1.0, 1.0))
    assert_same_trace([out_a], [out_b])
    huge = np.zeros(env_a.action_space.shape)
    huge[:2] = 1e308  # finite, though their sum is not: clipped like any other large entry
    out_a = env_a.step(huge)
    out_b = env_b.step(np.clip(huge, -1.0, 1.0))
    assert_same_trace([out_a], [out_b])


def test_unstable_simulation_ends_episode_with_reason(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    env.unwrapped.data.qvel[:] = 1e30  # an exploding state
    obs, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
    assert terminated
    assert info["termination_reason"] == "simulation_unstable"
    assert np.isfinite(obs).all() and np.isfinite(reward)


def test_bad_constructor_arguments_raise(env_id):
    with pytest.raises(ValueError, match="frame_skip"):
        gym.make(env_id, frame_skip=0)
    with pytest.raises(ValueError, match="command_range"):
        gym.make(env_id, command_range="fast")
    with pytest.raises(FileNotFoundError, match="xml_file"):
        gym.make(env_id, xml_file="no_such_model.xml")
    with pytest.raises(ValueError, match="render_mode"):
        gym.make(env_id, render_mode="ascii")


def test_expert_exists_and_follows_the_interface(env_id):
    from legged_envs import baselines

    env = gym.make(env_id)
    expert = baselines.make_expert(env)
    obs, _ = env.reset(seed=0)
    expert.reset()
    for _ in range(200):  # past the first stance and flight
        action = expert.act(obs)
        # float32, the action space's dtype (it was float64: contains() was False on every step)
        assert action.dtype == np.float32 and env.action_space.contains(action)
        assert action.shape == env.action_space.shape and np.all(np.abs(action) <= 1.0)
        obs, *_ = env.step(action)


def test_expert_refuses_a_bad_observation_in_one_line_and_remembers_nothing_of_it(env_id):
    # before: one NaN stayed in the trot's, pace's and QuadRun's memory (NaN actions for 98-197
    # of the next 300 good steps, and a fall); RABBIT's expert raised a bare IndexError
    from legged_envs import baselines

    env = gym.make(env_id)
    clean, poisoned = baselines.make_expert(env), baselines.make_expert(env)
    obs, _ = env.reset(seed=0)
    clean.reset()
    poisoned.reset()
    for step in range(300):
        if step == 50:
            bad = obs.copy()
            bad[0] = np.nan
            with pytest.raises(ValueError, match=r"not finite; expected finite") as error:
                poisoned.act(bad)
            assert "\n" not in str(error.value) and repr(env.unwrapped.observation_names[0]) in str(error.value)
            with pytest.raises(ValueError, match=r"observation has shape \(3,\), expected"):
                poisoned.act(obs[:3])
        action = clean.act(obs)
        np.testing.assert_array_equal(poisoned.act(obs), action)
        obs, _, terminated, truncated, _ = env.step(action)
        assert not (terminated or truncated)


def test_a_keyword_typo_names_the_keyword_meant(env_id):
    with pytest.raises(TypeError, match=r"unexpected keyword 'frameskip'; did you mean 'frame_skip'\?"):
        gym.make(env_id, frameskip=5)


def _info_layout(info):
    """``{key: (type, shape, dtype)}`` of an info: what Minari's DataCollector stacks step by step."""
    return {k: (type(v), np.shape(v), getattr(v, "dtype", None)) for k, v in info.items()}


def test_reset_info_has_the_keys_types_and_shapes_of_step_info(env_id):
    # before: reset's info lacked actuator_work and the reward terms (QuadTrot-v0: 15 keys against
    # step's 21), and Minari's DataCollector(record_infos=True) failed at the first step
    env = gym.make(env_id)
    _, info = env.reset(seed=0)
    layout = _info_layout(info)
    assert info["actuator_work"] == 0.0
    assert all(info[f"reward_{name}"] == 0.0 for name in env.unwrapped.reward_weights)
    for action in random_actions(env, 150):
        _, _, terminated, truncated, info = env.step(action)
        if terminated:  # only the step that ends an episode names why
            assert set(info) - set(layout) <= {"termination_reason", "instability"}
            info = {k: v for k, v in info.items() if k in layout}
        assert _info_layout(info) == layout
        if terminated or truncated:
            _, info = env.reset()
            assert _info_layout(info) == layout


def test_headless_render_modes_say_what_to_do_in_one_line(monkeypatch):
    # before: render_mode="human" with no display ended the interpreter with SIGABRT (a GLFW
    # assertion), and rgb_array on MuJoCo's default GLFW backend raised mujoco.FatalError
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match=r"needs a display and DISPLAY is not set: .*xvfb-run") as error:
        gym.make("QuadTrot-v0", render_mode="human")
    assert "\n" not in str(error.value)
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    with pytest.raises(RuntimeError, match=r"set MUJOCO_GL=egl"):
        gym.make("RaibertHopper-v0", render_mode="rgb_array")
    monkeypatch.setenv("MUJOCO_GL", "egl")
    gym.make("RaibertHopper-v0", render_mode="rgb_array").close()


def test_gymnasium_record_video_works_with_the_video_extra(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = gym.make("RaibertHopper-v0", render_mode="rgb_array", width=96, height=72)
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda episode: True, video_length=10, disable_logger=True)
    env.reset(seed=0)
    for _ in range(12):
        env.step(env.action_space.sample())
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    assert video.stat().st_size > 0


def test_a_command_range_beyond_the_experts_is_warned_about(env_id):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym.make(env_id).close()  # the default range: no warning
    env = gym.make(env_id)
    wide = np.array(env.unwrapped.expert_command_range(), dtype=float).reshape(len(env.unwrapped.command_names), 2)
    wide[0, 1] += 1000.0
    with pytest.warns(UserWarning, match=r"goes beyond .* the range its expert was tested over"):
        gym.make(env_id, command_range=wide.tolist()).close()
