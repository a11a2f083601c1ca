"""Benchmark statistics, perturbations and the report."""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import imageio.v3
import mujoco
import numpy as np
import pytest

import legged_envs
from legged_envs.metrics import SETTLING_TIME
from legged_envs.perturbations import PerturbationWrapper
from legged_envs.train import benchmark, benchmark_report, evaluate, stats
from legged_envs.train import video as video_module


def test_iqm_of_a_fixed_array():
    # the middle 50 % of 1..8 is 3, 4, 5, 6
    assert stats.iqm(np.arange(1, 9)) == pytest.approx(4.5)
    assert stats.iqm([1, 2, 3, 4, 100, 200, 300, 1000]) == pytest.approx(np.mean([3, 4, 100, 200]))


def test_bootstrap_interval_covers_the_true_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(0)
    trials, covered = 200, 0
    for i in range(trials):
        sample = rng.normal(1.0, 2.0, size=30)
        _, low, high = stats.bootstrap_interval(sample, np.mean, n_resamples=500, seed=i)
        covered += low <= 1.0 <= high
    assert 0.88 <= covered / trials <= 0.99


def test_stratified_bootstrap_keeps_each_stratum():
    point, low, high = stats.stratified_bootstrap_interval([[0.0, 0.0, 0.0], [10.0, 10.0, 10.0]], np.mean)
    # each stratum is constant, so every resample has the same mean
    assert point == low == high == pytest.approx(5.0)


def test_probability_of_improvement_known_cases():
    assert stats.probability_of_improvement([2, 3], [0, 1]) == 1.0
    assert stats.probability_of_improvement([0, 1], [2, 3]) == 0.0
    assert stats.probability_of_improvement([1, 1], [1, 1]) == 0.5


def test_half_failure_level_interpolates():
    assert stats.half_failure_level([0, 1, 2], [1.0, 1.0, 0.0]) == pytest.approx(1.5)
    assert stats.half_failure_level([0, 1], [1.0, 0.9]) == float("inf")


@pytest.mark.parametrize("env_id", legged_envs.ENV_IDS)
def test_push_changes_centre_of_mass_velocity_by_impulse_over_mass(env_id):
    env = PerturbationWrapper(gym.make(env_id), push_impulse=10.0, push_window=(0.0, 0.0))
    env.reset(seed=0)
    base = env.unwrapped
    model, data = base.model, base.data
    model.opt.gravity[:] = 0.0  # no gravity and lifted clear of the floor: only the push acts
    data.qpos[2 if model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE else 1] += 2.0  # lift clear of the floor
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    mujoco.mj_forward(model, data)  # velocities of the state after the step
    mujoco.mj_subtreeVel(model, data)
    velocity = data.subtree_linvel[1]
    expected = info["push_impulse"] / env.total_mass
    np.testing.assert_allclose(velocity, expected, atol=1e-6 + 1e-3 * np.abs(expected).max())


def test_friction_change_reaches_the_contact():
    env = PerturbationWrapper(gym.make("RaibertHopper-v0"), friction_scale=0.25)
    env.reset(seed=0)
    env.step(np.zeros(2))
    data = env.unwrapped.data
    assert data.ncon > 0
    assert data.contact.friction[0][0] == pytest.approx(0.25)  # floor 1.0 x 0.25


def test_mass_and_actuator_changes_and_their_reset():
    env = PerturbationWrapper(gym.make("RaibertHopper-v0"), mass_scale=(0.5, 0.5), actuator_scale=0.5)
    nominal_mass = env.unwrapped.model.body_mass[1]
    nominal_range = env.unwrapped.model.actuator_forcerange[1, 1]
    _, info = env.reset(seed=0)
    assert env.unwrapped.model.body_mass[1] == pytest.approx(0.5 * nominal_mass)
    assert env.unwrapped.model.actuator_forcerange[1, 1] == pytest.approx(0.5 * nominal_range)
    assert info["perturbation"]["mass_scale"] == 0.5
    with pytest.raises(ValueError, match="mass_scale"):
        PerturbationWrapper(gym.make("RaibertHopper-v0"), mass_scale=(1.2, 0.8))


def test_sensor_noise_leaves_the_command_alone():
    env = PerturbationWrapper(gym.make("RaibertHopper-v0"), sensor_noise=0.1)
    clean = gym.make("RaibertHopper-v0")
    obs, _ = env.reset(seed=3, options={"command": 0.4})
    ref, _ = clean.reset(seed=3, options={"command": 0.4})
    assert obs[-1] == ref[-1] == 0.4
    assert np.abs(obs[:-1] - ref[:-1]).max() > 0.01


BENCHMARK_ARGS = ["--env", "RaibertHopper-v0", "--seeds", "0", "1", "--episodes", "1", "--seconds", "6"]
BENCHMARK_ARGS += ["--sweeps", "push", "--video-seconds", "1"]


@pytest.fixture(scope="module")
def benchmark_run(tmp_path_factory):
    """One small benchmark run: (its output folder, its arguments)."""
    output = tmp_path_factory.mktemp("benchmark")
    argv = [*BENCHMARK_ARGS, "--output", str(output)]
    assert benchmark.main(argv) == 0
    return output, benchmark.parse_args(argv)


def produced_by(report: str) -> list[str]:
    """The words of a report's "Produced by `...`" command."""
    (command,) = re.findall(r"Produced by `([^`]+)`", report)
    return shlex.split(command)


def test_benchmark_report_and_zero_residual_row(benchmark_run):
    output, _ = benchmark_run
    report = (output / "report.md").read_text()
    parsed = json.loads((output / "results.json").read_text())
    env_result = parsed["environments"]["RaibertHopper-v0"]
    assert env_result["zero_residual_equals_expert"] is True
    assert "equals the expert episode for episode: **yes**" in report
    expert = env_result["episodes"]["expert"]
    zero = env_result["episodes"]["expert + zero residual"]
    assert [e["return"] for e in expert] == [e["return"] for e in zero]
    assert len(expert) == 2 and {e["seed"] for e in expert} == {0, 1}
    assert "push" in env_result["robustness"]
    assert (output / "RaibertHopper-v0_robustness.png").stat().st_size > 1000
    assert env_result["summary"]["expert"]["return"]["runs"] == 2


def test_two_results_compare_episode_by_episode(benchmark_run, tmp_path, capsys):
    from legged_envs.train import benchmark_compare

    output, _ = benchmark_run
    a = json.loads((output / "results.json").read_text())
    b = json.loads((output / "results.json").read_text())
    fell = b["environments"]["RaibertHopper-v0"]["sweeps_raw"]["push"]["expert"][1][0]  # push=1.0, seed 0
    fell.update(survived=False, survival_time=3.25, termination_reason="body_tipped", **{"return": fell["return"] / 2})
    (tmp_path / "b.json").write_text(json.dumps(b))
    argv = [str(output / "results.json"), str(tmp_path / "b.json"), "--output", str(tmp_path / "cmp.md")]
    assert benchmark_compare.main(argv) == 0
    expert = json.loads((tmp_path / "cmp.json").read_text())["environments"]["RaibertHopper-v0"]["expert"]
    # 2 seeds x (nominal + 3 push levels) episodes, one changed
    assert (expert["episodes"], expert["same_outcome"], expert["identical_return"]) == (8, 7, 7)
    assert expert["max_relative_difference"] == pytest.approx(0.5) and expert["median_relative_difference"] == 0.0
    text = (tmp_path / "cmp.md").read_text()
    assert "Episodes whose outcome differs: 1." in text
    assert "- RaibertHopper-v0, expert, push=1, seed 0: A survived; B fell at 3.25 s (body_tipped)" in text
    b["settings"]["seconds"] = 7.0
    (tmp_path / "b.json").write_text(json.dumps(b))
    assert benchmark_compare.main(argv) == 2
    assert "played different episodes" in capsys.readouterr().err
    assert a["settings"]["sweeps"]["push"][1] == [0.5, 1.0, 1.5]  # the levels the counts above assume


def test_report_from_results_reproduces_the_report(benchmark_run, tmp_path):
    output, _ = benchmark_run
    copy = tmp_path / "copy"
    shutil.copytree(output, copy)
    for plot in copy.glob("*.png"):
        plot.unlink()
    assert benchmark.main(["--report-from", str(copy / "results.json")]) == 0
    assert (copy / "report.md").read_text() == (output / "report.md").read_text()
    assert sorted(p.name for p in copy.glob("*.png")) == sorted(p.name for p in output.glob("*.png"))


def test_pieces_run_apart_merge_into_the_report_each_would_give(benchmark_run, tmp_path, capsys):
    """A benchmark run in pieces (one per id, as a study's cells finish) renders one report whose
    sections are each piece's own, byte for byte; pieces of other settings or the same id are refused."""
    hopper, _ = benchmark_run
    trot = tmp_path / "trot"
    trot_args = [*BENCHMARK_ARGS, "--output", str(trot)]
    trot_args[1] = "QuadTrot-v0"
    assert benchmark.main(trot_args) == 0
    merged = tmp_path / "merged"
    pieces = [str(hopper / "results.json"), str(trot / "results.json")]
    assert benchmark.main(["--merge", *pieces, "--output", str(merged)]) == 0
    text = (merged / "report.md").read_text()
    assert "from 2 pieces" in text
    for piece, env_id in ((hopper, "RaibertHopper-v0"), (trot, "QuadTrot-v0")):
        own = (piece / "report.md").read_text()
        assert own[own.index(f"## {env_id}") :].rstrip("\n") in text  # the piece's section, unchanged
        assert f"`{' '.join(produced_by(own))}`" in text  # the piece's command, named
        assert (merged / f"{env_id}_expert.mp4").read_bytes() == (piece / f"{env_id}_expert.mp4").read_bytes()
    results = json.loads((merged / "results.json").read_text())
    assert list(results["environments"]) == ["RaibertHopper-v0", "QuadTrot-v0"] and len(results["pieces"]) == 2
    capsys.readouterr()
    assert benchmark.main(["--merge", pieces[0], pieces[0], "--output", str(tmp_path / "x")]) == 2
    assert "repeats ['RaibertHopper-v0']" in capsys.readouterr().err
    other = json.loads((trot / "results.json").read_text())
    other["settings"]["seconds"] = 7.0
    (trot / "results.json").write_text(json.dumps(other))
    assert benchmark.main(["--merge", *pieces, "--output", str(merged)]) == 2
    assert "has other settings than" in capsys.readouterr().err
    other["settings"]["seconds"], other["stack"]["mujoco"] = 6.0, "4.0.1"
    (trot / "results.json").write_text(json.dumps(other))
    assert benchmark.main(["--merge", *pieces, "--output", str(merged)]) == 2
    assert "was made on another stack than" in capsys.readouterr().err
    assert benchmark.main(["--merge", str(tmp_path / "none.json"), "--output", str(merged)]) == 2
    assert "--merge: " in capsys.readouterr().err


def test_report_header_command_reparses_to_the_same_arguments(benchmark_run):
    output, args = benchmark_run
    words = produced_by((output / "report.md").read_text())
    assert words[0] == "legged-benchmark"
    assert benchmark.parse_args(words[1:]) == args
    # quoting survives: a sweep name with a space is one word
    for argv in (["--sweeps", "push", "body mass", "--levels", "body mass=1.2,1.4"], ["--sweeps"]):
        other = benchmark.parse_args(argv)
        assert benchmark.parse_args(shlex.split(benchmark.command_line(other))[1:]) == other


def test_videos_play_at_about_30_fps(benchmark_run):
    output, _ = benchmark_run
    (video,) = output.glob("RaibertHopper-v0_expert.mp4")
    fps = imageio.v3.immeta(video)["fps"]
    assert 25 <= fps <= 35
    frames = sum(1 for _ in imageio.v3.imiter(video))
    assert abs(frames - fps * 1.0) <= 1  # 1 s of video
    for env_id in legged_envs.ENV_IDS:
        dt = gym.make(env_id).unwrapped.dt
        assert 25 <= 1.0 / (video_module.frame_interval(dt) * dt) <= 35


def test_default_episode_length_is_the_registered_one():
    for env_id, _, max_steps, _ in legged_envs.ENVIRONMENTS:
        assert benchmark.DEFAULT_SECONDS >= max_steps * gym.make(env_id).unwrapped.dt - 1e-9
    assert benchmark.parse_args([]).seconds == benchmark.DEFAULT_SECONDS
    assert benchmark.DEFAULT_SECONDS > SETTLING_TIME


def test_legged_evaluate_header_and_report_from(tmp_path):
    output = tmp_path / "experts"
    argv = ["--env", "RaibertHopper-v0", "--seeds", "0", "--commands", "1", "--seconds", "6"]
    argv += ["--video-seconds", "0", "--output", str(output)]
    assert evaluate.main(argv) == 0
    report = (output / "report.md").read_text()
    words = produced_by(report)
    assert words[0] == "legged-evaluate" and "--env" in words
    assert evaluate.parse_args(words[1:]) == evaluate.parse_args(argv)
    (output / "report.md").unlink()
    assert evaluate.main(["--report-from", str(output / "results.json")]) == 0
    assert (output / "report.md").read_text() == report


def test_report_from_a_missing_file_is_one_line(tmp_path, capsys):
    assert benchmark.main(["--report-from", str(tmp_path / "results.json")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_benchmark_rejects_bad_arguments(capsys):
    with pytest.raises(SystemExit):
        benchmark.parse_args(["--env", "NoSuchEnv-v0"])
    assert "unknown environment" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        benchmark.parse_args(["--runs", "/nonexistent/run"])
    assert "not a training run directory" in capsys.readouterr().err


def test_uneven_ground_rises_only_when_asked():
    def terrain_contacts(roughness):
        env = PerturbationWrapper(gym.make("RaibertHopper-v0"), terrain_roughness=roughness)
        from legged_envs import baselines

        expert = baselines.make_expert(env)
        obs, _ = env.reset(seed=0, options={"command": 0.8})
        expert.reset()
        model, data = env.unwrapped.model, env.unwrapped.data
        terrain = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "terrain")
        touches = 0
        for _ in range(400):
            obs, *_ = env.step(expert.act(obs))
            touches += sum(terrain in (c.geom1, c.geom2) for c in data.contact[: data.ncon])
        return touches

    assert terrain_contacts(0.0) == 0
    assert terrain_contacts(0.03) > 0


def test_speed_benchmark_compares_engines_in_one_run(capsys):
    # the same timings in two interpreters (here the same one twice: ratios near 1), the rounds
    # alternating; each engine's stack is printed
    from legged_envs.train import benchmark_speed

    assert benchmark_speed.main(["--json", "--steps", "20", "--rounds", "1", "--env", "RaibertHopper-v0"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["stack"].startswith("Stack: mujoco ") and result["rows"][0]["env"] == "RaibertHopper-v0"
    assert result["rows"][0]["env_rate"] > 0 and 0 < result["rows"][0]["expert_per_env"] < 10
    argv = ["--engines", sys.executable, sys.executable, "--steps", "20", "--rounds", "2", "--env", "RaibertHopper-v0"]
    assert benchmark_speed.main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("engine 0: Stack: mujoco ") and lines[2].startswith("engine 1: Stack: mujoco ")
    row = lines[-1].split()
    assert row[0] == "RaibertHopper-v0" and len(row) == 7
    assert 0.2 < float(row[5]) < 5 and 0.2 < float(row[6]) < 5
    with pytest.raises(SystemExit):
        benchmark_speed.main(["--rounds", "0"])


def test_a_sweep_level_at_the_nominal_value_is_not_a_second_column(monkeypatch):
    # before: --levels "push=0,1" gave the columns 0 | 0 | 1 (the nominal episodes, then level 0 again)
    calls = []

    def fake_condition(policies, kwargs, episodes, max_steps, progress, label, executor):
        calls.append(label)
        return {"expert": [{"survived": label.endswith("=1")}]}, None

    monkeypatch.setattr(benchmark, "evaluate_condition", fake_condition)
    args = type("Args", (), {"seconds": 10.0, "executor": None, "episodes": 1})()
    nominal = {"expert": [{"survived": True}]}
    curve, _ = benchmark.run_sweep("push", ("push_impulse", [0.0, 1.0], "m/s"), [], nominal, 20.0, args, 100, None)
    assert calls == ["push=1"]
    assert curve["levels"] == [0.0, 1.0] and curve["success"]["expert"] == [1.0, 1.0]


def test_a_trained_policy_meets_in_the_benchmark_the_stack_it_was_trained_in(tmp_path):
    """Policy.make is the training stack (legged_envs.train.vecenv.EnvFactory) with the perturbation below the
    residual wrapper: at the nominal condition the policy sees, step for step, what load_run's
    evaluation env shows it. The benchmark's episode length wins over the run's own (a run
    trained with max_episode_steps in its env kwargs made gym.make fail here before)."""
    from legged_envs.baselines.residual import ResidualActionWrapper
    from legged_envs.rollout import run_episode
    from legged_envs.train import runs
    from legged_envs.train import train as legged_train

    run_dir = tmp_path / "run"
    train = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--residual", "--timesteps", "64", "--eval-freq", "0"]
    train += ["--no-progress-bar", "n_envs=1", "n_steps=64", "batch_size=64", "n_epochs=1"]
    train += ["--env-kwargs", "max_episode_steps=80", "--output", str(run_dir)]
    assert legged_train.main(train) == 0
    (policy,) = benchmark.trained_policies([run_dir], [0], "final")
    env, actor = policy.make({"sensor_noise": 0.02}, 120)
    assert isinstance(env, ResidualActionWrapper) and isinstance(env.env, PerturbationWrapper)
    assert env.spec.max_episode_steps == 120 and env.scale == 0.3

    model, venv = runs.load_run(run_dir, "final")
    venv.seed(7)
    obs, observations, actions = venv.reset(), [], []
    for _ in range(80):
        action = model.predict(obs, deterministic=True)[0]
        obs, _, done, _ = venv.step(action)
        actions.append(action[0])
        if done[0]:
            break
        observations.append(venv.get_original_obs()[0])
    env, actor = policy.make({}, 80)
    trace = run_episode(env, actor, seed=7, max_steps=80)
    assert len(trace.action) == len(actions) and np.array_equal(trace.action, np.asarray(actions, dtype=np.float64))
    assert np.array_equal(trace.obs[: len(observations)], np.asarray(observations))


def test_a_bc_run_has_one_label_in_the_bars_and_the_learning_curves(monkeypatch, tmp_path):
    cfg = {"env_id": "RaibertHopper-v0", "algo": "ppo", "residual": True, "bc_init": True}
    monkeypatch.setattr(benchmark, "read_config", lambda run: cfg)
    monkeypatch.setattr(benchmark, "read_evaluations", lambda run: [{"num_timesteps": 0, "mean_reward": 1.0}])
    monkeypatch.setattr(benchmark, "eval_monitor_file", lambda run: None)
    curves = benchmark.learning_curves("RaibertHopper-v0", [tmp_path])
    assert benchmark_report.run_group(cfg) == "PPO residual + BC"
    assert {c["group"] for c in curves["runs"]} == {"PPO residual + BC"}


def test_every_policy_plays_the_same_task_whatever_its_run_was_trained_on():
    """The study's runs train with the command resampled every 2 s; the benchmark gives the experts,
    the zero-residual row and the runs the same task (fixed commands unless
    --command-resample-interval), and refuses runs whose other env keywords differ."""

    def run(kwargs):
        return benchmark.Policy("PPO residual (seed 0)", "PPO residual", 0, 0, "RaibertHopper-v0", env_kwargs=kwargs)

    trained = {"command_resample_interval": 2.0, "command_range": [0.0, 1.0]}
    assert benchmark.common_task("RaibertHopper-v0", [run(trained), run(dict(trained))]) == {
        "command_range": [0.0, 1.0]
    }
    assert benchmark.common_task("RaibertHopper-v0", [run(trained)], 3.0) == {
        "command_range": [0.0, 1.0],
        "command_resample_interval": 3.0,
    }
    assert benchmark.common_task("RaibertHopper-v0", []) == {}
    ablation = {**trained, "stopped_running_time": None}  # the stall-rule ablation: judged by the registered rule
    assert benchmark.common_task("RaibertHopper-v0", [run(trained), run(ablation)]) == {"command_range": [0.0, 1.0]}
    task = {"command_range": [0.0, 1.0]}
    experts = benchmark.expert_policies("RaibertHopper-v0", [0, 1], env_kwargs=task)
    assert {p.group for p in experts} == {benchmark.EXPERT, benchmark.ZERO_RESIDUAL}
    assert all(p.env_kwargs == task for p in experts)
    with pytest.raises(benchmark.UsageError, match="different env keywords"):
        benchmark.common_task("RaibertHopper-v0", [run(trained), run({"command_range": [0.0, 0.5]})])


def test_command_regimes_pair_each_episode_with_the_experts_of_its_seed():
    def episode(seed, speed, ret, survived=True):
        return {"seed": seed, "command": [speed], "return": ret, "survived": survived, "distance": ret / 10}

    speeds = [0.0, 0.2, 0.5, 0.6, 0.9, 1.2]
    env = {
        "episodes": {
            "expert": [episode(s, v, 100.0 + s) for s, v in enumerate(speeds)],
            "expert + zero residual": [episode(s, v, 100.0 + s) for s, v in enumerate(speeds)],
            "PPO residual": [episode(s, v, 50.0 + s, survived=s != 1) for s, v in enumerate(speeds)],
        }
    }
    speeds_said, table = benchmark_report.command_regime_cells(env)
    assert speeds_said == ["0.00-0.40", "0.40-0.80", "0.80-1.20"]
    assert list(table) == ["PPO residual"]  # the expert and its sanity row are the reference, not rows
    low, middle, high = table["PPO residual"]
    # the distance over the episodes survived only: a fall's distance is no figure
    assert low == {
        "ratio": pytest.approx((50 / 100 + 51 / 101) / 2),
        "distance_ratio": 0.5,
        "survived": 1,
        "episodes": 2,
    }
    assert middle["episodes"] == 2 and high["episodes"] == 2  # the top speed falls in the last third
    assert high["ratio"] == pytest.approx((54 / 104 + 55 / 105) / 2)
    lines = benchmark_report.command_regimes(env)
    assert "| PPO residual | 0.50 / 0.50, 1 of 2 | 0.51 / 0.51, 2 of 2 | 0.52 / 0.52, 2 of 2 |" in lines
    env["episodes"]["PPO residual"][0]["survived"] = False
    assert benchmark_report.command_regime_cells(env)[1]["PPO residual"][0]["distance_ratio"] is None
    assert "| PPO residual | 0.50 / n/a, 0 of 2 |" in benchmark_report.command_regimes(env)[4]
    assert benchmark_report.command_regime_cells({"episodes": {"expert": env["episodes"]["expert"]}}) == ([], {})
    older = {"episodes": {"expert": [{"return": 1.0}] * 6, "PPO residual": [{"return": 1.0}] * 6}}  # no seeds
    assert benchmark_report.command_regime_cells(older) == ([], {})
