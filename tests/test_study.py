"""The learning study's plumbing: the grid file, the export of finished runs and the report.

Tiny runs (a few hundred steps of PPO on the hopper) stand in for the study's; what is checked
is the format: what the export keeps and drops, that an exported run loads and acts as the
original, SB3's ``evaluations.npz``, and the strict ``study.json`` with the fields the issue names.
"""

from __future__ import annotations

import json
import shutil
import socket
import zipfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from legged_envs.train import export, runs, study_diagnosis, study_report, sweep
from legged_envs.train import train as legged_train

TINY = ["--timesteps", "512", "--eval-freq", "256", "--eval-episodes", "2", "--no-progress-bar"]
TINY += ["n_envs=1", "n_steps=256", "batch_size=64", "n_epochs=1"]
STUDY_GRID = Path(__file__).resolve().parent.parent / "train" / "studies" / "learning.yml"


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A sweep-like folder of three finished runs: residual seeds 0 and 1, scratch seed 0."""
    root = tmp_path_factory.mktemp("study") / "results" / "study" / "runs"
    for name, extra in (
        ("RaibertHopper-v0-ppo-residual-seed0", ["--residual", "--seed", "0"]),
        ("RaibertHopper-v0-ppo-residual-seed1", ["--residual", "--seed", "1"]),
        ("RaibertHopper-v0-ppo-scratch-seed0", ["--seed", "0"]),
    ):
        argv = ["--env", "RaibertHopper-v0", "--algo", "ppo", *extra, *TINY, "--output", str(root / name)]
        assert legged_train.main(argv) == 0
    return root


def test_the_study_grid_expands_to_its_planned_runs():
    args = sweep.build_parser().parse_args(["--grid", str(STUDY_GRID), "--output", "/nonexistent"])
    specs = sweep.grid(args, Path("/nonexistent"))
    names = [s.name for s in specs]
    assert len(names) == len(set(names)) == 3 * (5 + 3 + 5 + 5) + 3 * 3
    assert names[0] == "RaibertHopper-v0-ppo-scratch-seed0" and specs[0].timesteps == 1_000_000
    sac = next(s for s in specs if s.name == "QuadTrot-v0-sac-residual-seed2")
    assert sac.timesteps == 100_000 and "--hyperparams" in sac.command and "study-sac.yml" in sac.command
    assert sac.config.hyperparams_source["file"] == str(STUDY_GRID.parent.parent / "hyperparams" / "study-sac.yml")
    assert all("--env-kwargs command_resample_interval=2.0" in s.command for s in specs)
    assert all(s.config.env_kwargs == {"command_resample_interval": 2.0} for s in specs[::10])
    with pytest.raises(Exception, match="--grid takes"):
        sweep.grid(
            sweep.build_parser().parse_args(["--grid", str(STUDY_GRID), "--env", "QuadTrot-v0", "--output", "/x"]),
            Path("/x"),
        )


def test_the_stall_rule_ablation_grid_sets_each_cells_env_kwargs_and_tag(tmp_path):
    grid_file = STUDY_GRID.parent / "stall_rule.yml"
    specs = sweep.grid(sweep.build_parser().parse_args(["--grid", str(grid_file), "--output", "/x"]), Path("/x"))
    assert [s.name for s in specs[:2]] == ["RaibertHopper-v0-ppo-scratch-stall3s-seed0"] + [
        "RaibertHopper-v0-ppo-scratch-stall3s-seed1"
    ]
    assert len(specs) == 6 and specs[-1].name == "RaibertHopper-v0-ppo-scratch-stalloff-seed2"
    from legged_envs.train.hyperparams import parse_key_value

    joined = specs[-1].command
    assert "command_resample_interval=2.0" in joined and "stopped_running_time=null" in joined
    assert parse_key_value("stopped_running_time=null", "env kwarg") == ("stopped_running_time", None)
    assert specs[-1].config.env_kwargs == {"command_resample_interval": 2.0, "stopped_running_time": None}
    assert "stopped_running_time=3.0" in specs[0].command
    assert specs[0].config.env_kwargs["stopped_running_time"] == 3.0
    cfg = {"env_id": "RaibertHopper-v0", "algo": "ppo", "residual": False, "seed": 2}
    assert study_report.method_of(cfg, specs[-1].name) == "ppo_scratch[stalloff]"
    assert study_report.method_of(cfg, "RaibertHopper-v0-ppo-scratch-seed2") == "ppo_scratch"


def test_the_sac_collapse_grid_changes_one_thing_per_cell():
    grid_file = STUDY_GRID.parent / "sac_collapse.yml"
    specs = sweep.grid(sweep.build_parser().parse_args(["--grid", str(grid_file), "--output", "/x"]), Path("/x"))
    names = [s.name for s in specs]
    assert names == [
        f"RaibertHopper-v0-sac-residual-{tag}-seed{i}" for tag in ("gamma999", "stalloff") for i in range(3)
    ]
    gamma, stalloff = specs[0].config, specs[-1].config
    assert gamma.hyperparams["gamma"] == 0.999 and stalloff.hyperparams["gamma"] == 0.99
    assert gamma.env_kwargs == {"command_resample_interval": 2.0} and gamma.timesteps == stalloff.timesteps == 40_000
    assert gamma.save_freq == 20_000
    assert stalloff.env_kwargs == {"command_resample_interval": 2.0, "stopped_running_time": None}

    def without_gamma(h):
        return {k: v for k, v in h.items() if k != "gamma"}

    assert without_gamma(gamma.hyperparams) == without_gamma(stalloff.hyperparams)
    cfg = {"env_id": "RaibertHopper-v0", "algo": "sac", "residual": True, "seed": 0}
    assert study_report.method_of(cfg, names[0]) == "sac_residual[gamma999]"


def test_the_discount_grid_gives_rabbit_the_hoppers_horizon_in_seconds():
    grid_file = STUDY_GRID.parent / "discount.yml"
    specs = sweep.grid(sweep.build_parser().parse_args(["--grid", str(grid_file), "--output", "/x"]), Path("/x"))
    names = [s.name for s in specs]
    assert names == [f"RabbitRun-v0-ppo-{v}-horizon1s-seed{i}" for v in ("residual", "scratch") for i in range(3)]
    main = {
        s.name: s.config
        for s in sweep.grid(sweep.build_parser().parse_args(["--grid", str(STUDY_GRID), "--output", "/x"]), Path("/x"))
    }
    for spec in specs:
        h, baseline = spec.config.hyperparams, main[spec.name.replace("-horizon1s", "")].hyperparams
        # 0.998 per 2 ms and 0.99 per 10 ms look as far ahead: 0.998^5 = 0.99 to 0.1 %
        assert h["gamma"] ** 5 == pytest.approx(baseline["gamma"], rel=1e-3) and h["gae_lambda"] == 0.99
        assert {k: v for k, v in h.items() if k not in ("gamma", "gae_lambda", "n_timesteps")} == {
            k: v for k, v in baseline.items() if k not in ("gamma", "gae_lambda", "n_timesteps")
        }
        assert spec.config.timesteps == 300_000 and spec.config.env_kwargs == {"command_resample_interval": 2.0}


def test_export_keeps_the_compact_artifacts_and_the_run_still_loads(finished, tmp_path):
    into = tmp_path / "exported"
    assert export.main([str(finished), "--into", str(into)]) == 0
    run = into / "RaibertHopper-v0-ppo-residual-seed0"
    kept = {str(p.relative_to(run)) for p in run.rglob("*") if p.is_file()}
    assert {"config.yml", "command.txt", "manifest.json", "evaluations.json", "evaluations.npz"} <= kept
    assert {"monitor/train/0.monitor.csv", "monitor/eval/0.monitor.csv", "final/model.zip"} <= kept
    assert not any(k.startswith(("checkpoints", "tb")) or k.endswith(".lock") for k in kept)
    # no machine: neither the host name nor an absolute path of the checkout
    manifest = json.loads((run / "manifest.json").read_text())
    assert "host" not in manifest and "pid" not in manifest
    assert socket.gethostname() not in (run / "manifest.json").read_text()
    assert str(finished.parents[2]) not in (run / "command.txt").read_text()
    for model_zip in run.rglob("model.zip"):  # SB3 keeps the TensorBoard folder's path in its data
        assert str(finished.parents[2]) not in zipfile.ZipFile(model_zip).read("data").decode()
    # the suite's TensorBoard scalars, as {tag: [[step, value], ...]}: one point per PPO rollout (256 steps)
    scalars = json.loads((run / export.SCALARS_FILE).read_text())
    assert {"reward/tracking", "reward/alive", "tracking/speed_error"} <= set(scalars)  # no episode ended yet
    assert [step for step, _ in scalars["reward/tracking"]] == [256, 512]
    assert all(tag.startswith(export.SCALAR_PREFIXES) for tag in scalars)
    # SB3's evaluations.npz: one row per evaluation (0, 256, 512), eval_episodes columns
    npz = np.load(run / "evaluations.npz")
    assert npz["timesteps"].tolist() == [0, 256, 512] and npz["results"].shape == (3, 2)
    assert npz["results"].mean(axis=1) == pytest.approx([e["mean_reward"] for e in runs.read_evaluations(run)])
    # PPO's policy has no critic group: its parameters are exported byte for byte
    original_pth = zipfile.ZipFile(finished / run.name / "final" / "model.zip").read("policy.pth")
    assert export.critics_in_half(original_pth) == original_pth
    # the exported model acts as the original, deterministic action for action
    for which in ("best", "final"):
        model, venv = runs.load_run(run, which)
        original, _ = runs.load_run(finished / run.name, which)
        obs = venv.reset()
        for _ in range(20):
            a = model.predict(obs, deterministic=True)[0]
            assert np.array_equal(a, original.predict(obs, deterministic=True)[0])
            obs = venv.step(a)[0]
    # a second export finds nothing new
    assert export.export_finished(finished, into) == []
    # the pretrained agent of a cell in one line: the run whose last evaluation scored highest
    best_seed = max((0, 1), key=lambda s: runs.read_evaluations(into / f"{run.name[:-1]}{s}")[-1]["mean_reward"])
    model, _ = export.load_pretrained("RaibertHopper-v0", "ppo_residual", runs_dir=into)
    assert model.seed == best_seed
    with pytest.raises(FileNotFoundError, match="sac_residual"):
        export.load_pretrained("RaibertHopper-v0", "sac_residual", runs_dir=into)


def test_the_report_renders_strict_json_from_finished_runs(finished, tmp_path):
    out = tmp_path / "report"
    argv = ["--runs", str(finished), "--grid", str(STUDY_GRID), "--output", str(out)]
    assert study_report.main(argv) == 0
    text = (out / "study.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    cells = json.loads(text)["environments"]["RaibertHopper-v0"]
    residual = cells["ppo_residual"]
    assert residual["budget_steps"] == 512 and residual["n_seeds"] == 2 and residual["n_seeds_planned"] == 5
    for key in ("final_iqm", "prob_improvement_vs_expert"):
        assert set(residual[key]) == {"point", "ci_low", "ci_high"}
        assert residual[key]["ci_low"] <= residual[key]["point"] <= residual[key]["ci_high"]
    assert "steps_to_expert" in residual and residual["normalized_score"] is not None
    assert cells["ppo_scratch"]["n_seeds"] == 1
    report = (out / "report.md").read_text()
    assert "2 of 5" in report and "Stack: mujoco" in report and (out / "RaibertHopper-v0_curves.png").is_file()
    # the runs' expert is this checkout's (float32 actions): the residual runs' step 0 is the reference
    assert json.loads(text)["reference_check"] == {"residual_runs": 2, "equal": 2, "max_difference": 0.0}
    assert "step-0 evaluation of 2 of 2 residual runs" in report and "3 of 63 planned runs finished" in report
    assert "Beside this report" not in report  # nothing else in the folder yet
    (out / "probe.md").write_text("# A diagnosis\n\ntext\n", encoding="utf-8")
    assert json.loads(text)["planned"]["RaibertHopper-v0"] == {
        "ppo_scratch": 5,
        "sac_residual": 3,
        "ppo_residual": 5,
        "ppo_bc": 5,
    }
    assert study_report.main(argv) == 0
    assert "- [probe.md](probe.md): A diagnosis" in (out / "report.md").read_text()
    assert json.loads((out / "study.json").read_text())["beside"] == {"probe.md": "A diagnosis"}
    (out / "ablation").mkdir()
    (out / "ablation" / "report.md").write_text("# An ablation\n", encoding="utf-8")
    assert study_report.main(argv) == 0
    assert "- [ablation/report.md](ablation/report.md): An ablation" in (out / "report.md").read_text()


def test_the_training_objective_per_step_is_the_sum_of_the_exported_reward_terms(finished, tmp_path):
    assert export.main([str(finished), "--into", str(tmp_path / "runs")]) == 0
    out = tmp_path / "report"
    assert study_report.main(["--runs", str(tmp_path / "runs"), "--grid", str(STUDY_GRID), "--output", str(out)]) == 0
    terms = json.loads((out / "study.json").read_text())["environments"]["RaibertHopper-v0"]["ppo_residual"]
    terms = terms["reward_terms"]
    # points at 256 and 512 steps of a 512-step budget: the middle and the last third
    assert terms["n_runs"] == 2 and set(terms["reward_per_step"]) == {"middle", "last third"}
    for part, total in terms["reward_per_step"].items():
        assert total == pytest.approx(sum(v for k, v in terms[part].items() if k != "speed_error"))
        assert f"{part}: reward {total:+.3f} = alive" in (out / "report.md").read_text()
    # the speed error is beside the sum, not among its terms
    report = (out / "report.md").read_text()
    assert "speed_error +" not in report and f"; speed error {terms['last third']['speed_error']:.3f} m/s" in report


def test_an_ablation_report_cuts_its_baseline_at_the_ablations_budget(finished, tmp_path):
    """``--baseline``: the ablation's cells, and the main grid's runs of the same id and method
    without the tag cut at the cell's budget; the other main-grid runs left out."""
    grid = tmp_path / "ablation.yml"
    grid.write_text(
        "# Does a short budget do?\ncells:\n"
        "  - {env: RaibertHopper-v0, algo: ppo, variant: scratch, seeds: [0], timesteps: 256, tag: short}\n"
    )
    ablation = tmp_path / "ablation" / "runs"
    tagged = ablation / "RaibertHopper-v0-ppo-scratch-short-seed0"
    shutil.copytree(finished / "RaibertHopper-v0-ppo-scratch-seed0", tagged)
    out = tmp_path / "report"
    argv = ["--runs", str(ablation), str(finished), "--grid", str(grid), "--output", str(out), "--baseline"]
    assert study_report.main(argv) == 0
    result = json.loads((out / "study.json").read_text())
    cells = result["environments"]["RaibertHopper-v0"]
    assert sorted(cells) == ["ppo_scratch", "ppo_scratch[short]"]  # the residual runs are no baseline of it
    evaluations = json.loads((finished / "RaibertHopper-v0-ppo-scratch-seed0" / "evaluations.json").read_text())
    at_budget = next(e["mean_reward"] for e in evaluations if e["num_timesteps"] == 256)
    assert evaluations[-1]["num_timesteps"] == 512 and evaluations[-1]["mean_reward"] != at_budget
    assert cells["ppo_scratch"]["budget_steps"] == 256 and cells["ppo_scratch"]["final_iqm"]["point"] == at_budget
    assert cells["ppo_scratch"]["curve"]["steps"] == [0, 256]
    assert (result["runs_finished"], result["runs_planned"]) == (1, 1)
    assert result["baseline"] == {"RaibertHopper-v0 ppo_scratch": 256}
    report = (out / "report.md").read_text()
    assert report.startswith("# An ablation of the learning study: Does a short budget do?\n")
    assert "the main grid's runs of RaibertHopper-v0 ppo_scratch (its first 256 steps)" in report
    assert result["task_differences"] == {}  # the copy trained on its baseline's task
    assert result["identical_cells"] == []  # the copy evaluates to 512 steps, its baseline is cut at 256
    assert cells["ppo_scratch"]["n_seeds_planned"] == 1  # the baseline's seeds are the ablation's
    config = yaml.safe_load((tagged / "config.yml").read_text())
    config["env_kwargs"] = {**config["env_kwargs"], "stopped_running_time": None}
    (tagged / "config.yml").write_text(yaml.safe_dump(config))
    assert study_report.main(argv) == 0
    changed = {"RaibertHopper-v0 ppo_scratch[short]": {"stopped_running_time": None}}
    result = json.loads((out / "study.json").read_text())
    assert result["task_differences"] == changed
    # each task has its own references: the tagged cell is measured against its expert without the rule
    tasks = {json.dumps(r["env_kwargs"], sort_keys=True): r["seeds"]["0"] for r in result["references"]}
    assert len(tasks) == 2 and json.dumps(config["env_kwargs"], sort_keys=True) in tasks
    own = tasks[json.dumps(config["env_kwargs"], sort_keys=True)]
    assert result["environments"]["RaibertHopper-v0"]["ppo_scratch[short]"]["expert_iqm"] == own["expert"]
    report = (out / "report.md").read_text()
    assert "ppo_scratch[short] trains and is evaluated with `stopped_running_time=null`" in report
    assert study_report.main(["--runs", str(finished), "--output", str(out), "--baseline"]) == 2  # no grid


def test_the_study_videos_are_each_cells_best_and_median_run_and_the_expert(finished, tmp_path, capsys):
    import imageio.v2 as imageio

    from legged_envs.train import study_videos

    out = tmp_path / "report" / "videos"
    argv = ["--runs", str(finished), "--output", str(out), "--seconds", "0.2"]
    assert study_videos.main(argv) == 0
    clips = json.loads((out / "videos.json").read_text())["videos"]
    by = {(c["method"], c["rank"]): c for c in clips}
    assert set(by) == {
        ("ppo_residual", "best"),
        ("ppo_residual", "median"),
        ("ppo_scratch", "best"),
        ("expert", "expert"),
    }
    best, median = by["ppo_residual", "best"], by["ppo_residual", "median"]
    assert best["run"] != median["run"] and best["final_return"] >= median["final_return"]
    seed = int(best["run"][-1])
    assert best["seed"] == seed + 10_000 and by["expert", "expert"]["run"] == best["run"]
    for clip in clips:  # 0.2 s at 15 frames per second of the 100 Hz hopper: a frame every 7 steps
        assert len(imageio.mimread(out / clip["file"])) == 3 and clip["episode_steps"] == 20
    made = {c["file"]: (out / c["file"]).stat().st_mtime_ns for c in clips}
    capsys.readouterr()
    assert study_videos.main(argv) == 0  # nothing changed: nothing rendered again
    assert "rendering" not in capsys.readouterr().out
    assert made == {c["file"]: (out / c["file"]).stat().st_mtime_ns for c in clips}
    grid = ["--runs", str(finished), "--grid", str(STUDY_GRID), "--output", str(out.parent)]
    assert study_report.main(grid) == 0
    report = (out.parent / "report.md").read_text()
    assert f"ppo_residual, best run (final evaluation return {best['final_return']:.0f})" in report
    assert "[RaibertHopper-v0-expert.mp4](videos/RaibertHopper-v0-expert.mp4)" in report
    assert study_videos.main([*argv[:4], "--seconds", "0"]) == 2
    assert "--seconds must be positive" in capsys.readouterr().err


def test_info_logger_means_span_every_rollout_since_the_log_was_last_written():
    """SAC's rollouts are single steps and its log is written every few episodes: the recorded
    reward terms are the means over all the steps since the last write, not the last step's value."""
    from stable_baselines3.common.logger import Logger

    from legged_envs.train.callbacks import InfoLogger

    logger = Logger(folder=None, output_formats=[])
    callback = InfoLogger()
    callback.model = SimpleNamespace(logger=logger)  # BaseCallback.logger is the model's

    def one_step_rollout(tracking: float, speed: float) -> None:
        callback.locals = {"infos": [{"reward_tracking": tracking, "command": [1.0], "tracked_velocity": [speed]}]}
        callback._on_rollout_start()
        callback._on_step()
        callback._on_rollout_end()

    for tracking, speed in ((0.9, 1.0), (0.6, 0.8), (0.3, 0.4)):
        one_step_rollout(tracking, speed)
    assert logger.name_to_value["reward/tracking"] == pytest.approx(0.6)
    assert logger.name_to_value["tracking/speed_error"] == pytest.approx((0.0 + 0.2 + 0.6) / 3)
    logger.dump(step=3)  # written: the next span starts empty
    one_step_rollout(0.1, 0.5)
    assert logger.name_to_value["reward/tracking"] == pytest.approx(0.1)
    assert logger.name_to_value["tracking/speed_error"] == pytest.approx(0.5)


def test_an_exported_sac_model_keeps_its_actor_exact_and_its_critics_in_half(tmp_path):
    import io

    import gymnasium as gym
    import torch as th
    from stable_baselines3 import SAC

    model = SAC("MlpPolicy", gym.make("RaibertHopper-v0"), seed=0, learning_starts=0, buffer_size=64)
    model.learn(64)
    model.save(tmp_path / "model.zip")
    export.strip_optimizer_state(tmp_path / "model.zip", tmp_path / "compact.zip")
    state = th.load(io.BytesIO(zipfile.ZipFile(tmp_path / "compact.zip").read("policy.pth")), weights_only=True)
    assert {v.dtype for k, v in state.items() if k.startswith(("critic.", "critic_target."))} == {th.float16}
    assert {v.dtype for k, v in state.items() if k.startswith("actor.")} == {th.float32}
    assert (tmp_path / "compact.zip").stat().st_size < 0.7 * (tmp_path / "model.zip").stat().st_size
    compact = SAC.load(tmp_path / "compact.zip")
    obs = np.random.default_rng(0).normal(size=(20, *model.observation_space.shape)).astype(np.float32)
    assert np.array_equal(compact.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    actions = th.zeros(20, *model.action_space.shape)
    q, q_compact = model.critic(th.as_tensor(obs), actions), compact.critic(th.as_tensor(obs), actions)
    assert th.allclose(q[0], q_compact[0], rtol=1e-2, atol=1e-3)  # the critics rounded to float16


def test_the_report_orders_the_ids_as_the_grid_file_does():
    from legged_envs.train.study_report import env_rank

    grid_order = ["RaibertHopper-v0", "RabbitRun-v0", "QuadTrot-v0"]
    found = ["QuadTrot-v0", "QuadPace-v0", "RaibertHopper-v0", "AOther-v0", "RabbitRun-v0"]
    ordered = sorted(found, key=lambda env_id: env_rank(env_id, grid_order))
    assert ordered == [*grid_order, "AOther-v0", "QuadPace-v0"]


def test_a_missed_aim_says_its_command_regimes_from_the_benchmark(tmp_path):
    def episode(seed, speed, ret):
        return {"seed": seed, "command": [speed], "return": ret, "survived": ret > 60, "distance": ret / 10}

    episodes = {
        "expert": [episode(s, 0.5 + 0.1 * s, 100.0) for s in range(6)],
        "PPO residual": [episode(s, 0.5 + 0.1 * s, 40.0 if s < 2 else 95.0) for s in range(6)],
    }
    path = tmp_path / "results.json"
    path.write_text(
        json.dumps({"program": "legged-benchmark", "environments": {"RabbitRun-v0": {"episodes": episodes}}})
    )
    regimes = study_diagnosis.benchmark_regimes([path])
    cfg = {"algo": "ppo", "residual": True, "bc_init": False}
    summary = study_diagnosis.attach_regimes({}, [{"cfg": cfg}], regimes["RabbitRun-v0"])
    assert summary["command_regimes"]["cells"][0] == {
        "ratio": 0.4,
        "distance_ratio": None,
        "survived": 0,
        "episodes": 2,
    }
    text = study_diagnosis.regime_clause(summary["command_regimes"])
    assert "0.40 at 0.50-0.67 m/s (0 of 2 survived), 0.95 at 0.67-0.83 m/s (2 of 2 survived, covering 0.95 of" in text
    scratch = study_diagnosis.attach_regimes({}, [{"cfg": {**cfg, "residual": False}}], regimes["RabbitRun-v0"])
    assert "command_regimes" not in scratch  # the benchmark played no scratch run
    path.write_text(json.dumps({"program": "legged-evaluate", "environments": {}}))
    with pytest.raises(
        study_report.UsageError, match="--benchmark: .* is not a results.json written by legged-benchmark"
    ):
        study_diagnosis.benchmark_regimes([path])
