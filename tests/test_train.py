"""The training command: every algorithm on every env in both modes, run dirs, resume, errors."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from train_helpers import no_eval_run as _no_eval_run
from train_helpers import params as _params
from train_helpers import run, train_args, tree

import legged_envs
from legged_envs.train import checkpoints, experiment, hyperparams, runs, vecenv
from legged_envs.train import train as tr

torch.set_num_threads(1)

ENV_IDS = legged_envs.ENV_IDS


@pytest.fixture
def capture_end(monkeypatch):
    """Record the in-memory model's deterministic actions at the end of training."""
    seen = {}

    def hook(model, venv):
        rng = np.random.default_rng(0)
        vn = vecenv.find_vec_normalize(venv)
        raw = np.asarray(vn.get_original_obs() if vn is not None else venv.reset())
        raw = raw[:1] + rng.normal(0, 0.05, size=(16, raw.shape[1]))
        obs = vn.normalize_obs(raw) if vn is not None else raw
        seen["raw"] = raw
        seen["actions"] = model.predict(obs, deterministic=True)[0]
        seen["num_timesteps"] = model.num_timesteps

    monkeypatch.setattr(experiment, "END_HOOKS", [hook])
    return seen


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3", "tqc"])
@pytest.mark.parametrize("residual", [False, True], ids=["scratch", "residual"])
def test_every_algorithm_trains_in_both_modes_and_reloads_exactly(tmp_path, env_id, algo, residual, capture_end):
    out = tmp_path / "run"
    assert run(train_args(env_id, algo, out, residual=residual)) == 0
    cfg = yaml.safe_load((out / "config.yml").read_text())
    assert cfg["env_id"] == env_id and cfg["algo"] == algo and cfg["residual"] is residual
    assert cfg["residual_scale"] == (0.25 if residual else None)
    assert (out / "command.txt").read_text().startswith("legged-train --env")
    assert (out / "monitor" / "train" / "0.monitor.csv").is_file() and list((out / "tb").glob("run_1/events*"))
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "finished" and manifest["summary"]["num_timesteps"] >= 128
    ckpt = out / "checkpoints" / json.loads((out / "checkpoints" / "latest.json").read_text())["dir"]
    assert (ckpt / "vecnormalize.pkl").is_file()
    assert (ckpt / "replay_buffer.pkl").is_file() == (algo != "ppo")
    # save -> load: the same deterministic actions, with the same normalization and wrappers
    model, venv = runs.load_run(out, "final")
    assert model.num_timesteps == capture_end["num_timesteps"]
    assert venv.training is False and venv.norm_reward is False
    from legged_envs.baselines.residual import ResidualActionWrapper

    assert all(venv.env_is_wrapped(ResidualActionWrapper)) is residual
    actions, _ = model.predict(venv.normalize_obs(capture_end["raw"]), deterministic=True)
    assert np.array_equal(actions, capture_end["actions"])
    if residual:
        assert venv.get_attr("scale") == [0.25]


def test_run_dir_contents_eval_best_and_bc_init(tmp_path):
    out = tmp_path / "run"
    args = train_args("RaibertHopper-v0", "ppo", out, steps=256, n_envs=2)
    args += [
        "--eval-freq",
        "128",
        "--eval-episodes",
        "1",
        "--bc-init",
        "--bc-steps",
        "200",
        "--bc-epochs",
        "3",
    ]
    args += ["--env-kwargs", "max_episode_steps=100", "command_range=[0.2, 0.4]"]
    assert run(args) == 0
    cfg = yaml.safe_load((out / "config.yml").read_text())
    assert cfg["env_kwargs"] == {"max_episode_steps": 100, "command_range": [0.2, 0.4]}
    evaluations = json.loads((out / "evaluations.json").read_text())
    assert [e["num_timesteps"] for e in evaluations] == [0, 128, 256]  # 0: before any update
    assert all(e["mean_ep_length"] <= 100 for e in evaluations)
    best = json.loads((out / "best" / "best.json").read_text())
    assert best["mean_reward"] == max(e["mean_reward"] for e in evaluations)
    assert (out / "best" / best["dir"] / "vecnormalize.pkl").is_file()
    demos = np.load(out / "demonstrations.npz")
    assert demos["observations"].shape[0] == 200
    bc = json.loads((out / "manifest.json").read_text())["summary"]["bc"]
    assert bc["last_epoch_loss"] < bc["first_epoch_loss"]
    # training and evaluation episodes in separate Monitor folders: SB3's load_results reads a folder
    from stable_baselines3.common.monitor import load_results

    train_episodes = load_results(str(out / "monitor" / "train"))
    eval_episodes = load_results(str(out / "monitor" / "eval"))
    assert len(eval_episodes) == len(evaluations) and train_episodes["l"].sum() <= 256
    assert runs.eval_monitor_file(out) == out / "monitor" / "eval" / "0.monitor.csv"
    (out / "monitor" / "eval" / "0.monitor.csv").rename(out / "monitor" / "eval_0.monitor.csv")
    assert runs.eval_monitor_file(out) == out / "monitor" / "eval_0.monitor.csv"  # a run of the old layout
    _, venv = runs.load_run(out, "best")
    assert venv.get_attr("spec")[0].max_episode_steps == 100
    assert np.allclose(venv.get_attr("unwrapped")[0]._command_range, [[0.2, 0.4]])
    with pytest.raises(FileNotFoundError, match="no best model"):
        runs.load_run(_no_eval_run(tmp_path), "best")


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_resume_continues_exactly_like_an_uninterrupted_run(tmp_path, algo):
    # PPO: 2 envs x n_steps 64 = 128 steps per rollout; the split (256) is a rollout boundary.
    # SAC: train_freq 1, every step is a boundary. Checkpoints are taken at rollout starts, and
    # the envs, VecNormalize (incl. running returns), RNGs and replay buffer are restored, so
    # the resumed run is bit-identical to the uninterrupted one.
    steps = {"ppo": (256, 512), "sac": (100, 200)}[algo]
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert run(train_args("RaibertHopper-v0", algo, whole, steps=steps[1], n_envs=2)) == 0
    assert run(train_args("RaibertHopper-v0", algo, part, steps=steps[0], n_envs=2)) == 0
    assert run(["--resume", str(part), "--timesteps", str(steps[1])]) == 0
    n_whole, p_whole = _params(whole)
    n_part, p_part = _params(part)
    assert n_whole == n_part == steps[1]
    assert all(torch.equal(p_whole[k], p_part[k]) for k in p_whole)
    # the step count continued in the same TensorBoard run, and both command lines are kept
    assert [p.name for p in (part / "tb").iterdir()] == ["run_1"]
    assert len((part / "command.txt").read_text().splitlines()) == 2
    # the Monitor files hold the same episodes
    a = (whole / "monitor" / "train" / "0.monitor.csv").read_text().splitlines()[2:]
    b = (part / "monitor" / "train" / "0.monitor.csv").read_text().splitlines()[2:]
    assert [r.split(",")[:2] for r in a] == [r.split(",")[:2] for r in b]


def test_interrupted_checkpoint_write_leaves_the_previous_checkpoint_loadable(tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert run(train_args("RaibertHopper-v0", "ppo", out, steps=64)) == 0
    before = json.loads((out / "checkpoints" / "latest.json").read_text())
    real = checkpoints.atomic_write_bytes

    def dying_write(path, write):
        if Path(path).name == "model.zip" and "step_0000000128" in str(path):

            def half(f):
                write(f)
                f.truncate(f.tell() // 2)
                raise KeyboardInterrupt("killed mid-write")

            return real(path, half)
        return real(path, write)

    monkeypatch.setattr(checkpoints, "atomic_write_bytes", dying_write)
    with pytest.raises(KeyboardInterrupt):
        run(["--resume", str(out), "--timesteps", "128"])
    assert json.loads((out / "checkpoints" / "latest.json").read_text()) == before
    assert not list((out / "checkpoints").rglob(".*.tmp"))  # no temporary file left behind
    model, _ = runs.load_run(out, "latest")
    assert model.num_timesteps == before["num_timesteps"] == 64
    monkeypatch.setattr(checkpoints, "atomic_write_bytes", real)
    assert run(["--resume", str(out), "--timesteps", "128"]) == 0
    assert json.loads((out / "checkpoints" / "latest.json").read_text())["num_timesteps"] == 128


def test_subproc_vec_env_trains(tmp_path):
    out = tmp_path / "run"
    assert run(train_args("RaibertHopper-v0", "ppo", out, steps=128, n_envs=2, extra=["--vec-env", "subproc"])) == 0
    model, _ = runs.load_run(out, "final")
    assert model.num_timesteps == 128


# ------------------------------------------------------------------------------ bad inputs
#: a CUDA device this machine does not have ("cuda" on a CPU-only machine)
CUDA_MISSING = f"cuda:{torch.cuda.device_count()}" if torch.cuda.is_available() else "cuda"


def _bad_yaml(tmp_path):
    f = tmp_path / "bad.yml"
    f.write_text("RaibertHopper-v0: {n_steps: [1, 2\n")
    return ["--hyperparams", str(f)]


BAD = {
    "unknown env": (["--env", "NoSuch-v0", "--algo", "ppo"], "unknown env id 'NoSuch-v0'"),
    "unknown algo": (["--env", "RaibertHopper-v0", "--algo", "dqn"], "unknown algorithm 'dqn'"),
    "unknown key": (["--env", "RaibertHopper-v0", "--algo", "ppo", "n_step=64"], "did you mean 'n_steps'"),
    "bad key=value": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "--set", "n_steps"],
        "expected key=value",
    ),
    "bad value": (["--env", "RaibertHopper-v0", "--algo", "ppo", "--set", "n_steps=[1,"], "not valid YAML"),
    "bad hp value": (["--env", "RaibertHopper-v0", "--algo", "ppo", "learning_rate=lin_x"], "lin_<number>"),
    "bad env kwarg": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "--env-kwargs", "no_such_kwarg=1"],
        "cannot make RaibertHopper-v0",
    ),
    "reserved key": (["--env", "RaibertHopper-v0", "--algo", "ppo", "seed=3"], "use --seed"),
    "scale without residual": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "--residual-scale", "0.2"],
        "--residual-scale needs --residual",
    ),
    "bad residual scale": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "--residual", "--residual-scale", "nan"],
        "residual scale must be a finite number >= 0, got nan",
    ),
    # values SB3 takes unchecked (or checks only once training has begun), refused up front
    "gamma out of range": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "gamma=2.0"],
        "gamma must be a number in (0, 1]",
    ),
    "learning_starts not a number": (
        ["--env", "RaibertHopper-v0", "--algo", "sac", "learning_starts=abc"],
        "learning_starts must be an integer >= 0, got 'abc'",
    ),
    "no eval episodes": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "--eval-episodes", "0"],
        "--eval-episodes must be >= 1 when --eval-freq > 0",
    ),
    "unavailable device": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "--device", CUDA_MISSING],
        f"--device '{CUDA_MISSING}': ",
    ),
    "unknown device": (["--env", "RaibertHopper-v0", "--algo", "ppo", "--device", "foo"], "is not a torch device"),
    "no steps per rollout": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "n_steps=0"],
        "n_steps must be an integer >= 1",
    ),
    "batch larger than the rollout": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "--n-envs", "1", "n_steps=32", "batch_size=64"],
        "batch_size=64 is larger than ppo's rollout, n_steps * n_envs = 32 * 1 = 32",
    ),
    "negative warm-up": (
        ["--env", "RaibertHopper-v0", "--algo", "ppo", "critic_warmup_steps=-1"],
        "critic_warmup_steps must be a number of steps >= 0",
    ),
}


@pytest.mark.parametrize("case", [*BAD, "malformed yaml"])
def test_bad_input_fails_cleanly_and_writes_nothing(tmp_path, capsys, case):
    out = tmp_path / "out"
    if case == "malformed yaml":
        argv, msg = ["--env", "RaibertHopper-v0", "--algo", "ppo", *_bad_yaml(tmp_path)], "malformed YAML"
    else:
        argv, msg = BAD[case]
    assert run([*argv, "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("legged-train: error: ") and msg in err and "Traceback" not in err
    assert len(err.splitlines()) == 1
    assert not out.exists()


def test_output_dir_of_a_different_run_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    assert run(train_args("RaibertHopper-v0", "ppo", out, steps=64)) == 0
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    capsys.readouterr()
    assert run(train_args("RaibertHopper-v0", "ppo", out, steps=64, extra=["gamma=0.9"])) == 2
    assert "holds a different run (differs in hyperparams)" in capsys.readouterr().err
    assert run(train_args("RaibertHopper-v0", "ppo", out, steps=64)) == 2
    assert "already finished" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before
    # the same run killed before its first checkpoint starts over cleanly
    import shutil

    shutil.rmtree(out / "final")
    shutil.rmtree(out / "checkpoints")
    (out / "best").mkdir()
    assert run(train_args("RaibertHopper-v0", "ppo", out, steps=64)) == 0
    assert not (out / "best").exists() and [p.name for p in (out / "tb").iterdir()] == ["run_1"]
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert run(train_args("RaibertHopper-v0", "ppo", other, steps=64)) == 2
    assert "holds no legged-train run" in capsys.readouterr().err
    assert tree(other) == ["notes.txt"]


def test_resume_errors(tmp_path, capsys):
    assert run(["--resume", str(tmp_path / "missing")]) == 2
    assert "not a run directory" in capsys.readouterr().err
    out = tmp_path / "run"
    assert run(train_args("RaibertHopper-v0", "ppo", out, steps=64)) == 0
    capsys.readouterr()
    assert run(["--resume", str(out), "--seed", "3"]) == 2
    assert "only --timesteps" in capsys.readouterr().err
    assert run(["--resume", str(out)]) == 2
    assert "pass --timesteps N > 64" in capsys.readouterr().err
    snapshot = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    for device, msg in (("foo", "is not a torch device"), (CUDA_MISSING, "--device")):
        assert run(["--resume", str(out), "--timesteps", "128", "--device", device]) == 2
        err = capsys.readouterr().err
        assert msg in err and len(err.strip().splitlines()) == 1
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == snapshot
    latest = out / "checkpoints" / json.loads((out / "checkpoints" / "latest.json").read_text())["dir"]
    data = (latest / "model.zip").read_bytes()
    (latest / "model.zip").write_bytes(data[: len(data) // 2])  # corrupt
    snapshot = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    assert run(["--resume", str(out), "--timesteps", "128"]) == 2
    err = capsys.readouterr().err
    assert "is corrupt" in err and len(err.strip().splitlines()) == 1
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == snapshot
    (latest / "model.zip").unlink()
    assert run(["--resume", str(out), "--timesteps", "128"]) == 2
    assert "incomplete (missing model.zip)" in capsys.readouterr().err
    (out / "checkpoints" / "latest.json").unlink()
    assert run(["--resume", str(out), "--timesteps", "128"]) == 2
    assert "no checkpoint" in capsys.readouterr().err


def test_shipped_hyperparams_are_valid_for_every_env_and_mode():
    algos = hyperparams.algorithms()
    for algo, cls in algos.items():
        for env_id in ENV_IDS:
            for residual in (False, True):
                hp, key = hyperparams.hyperparams_entry(
                    hyperparams.default_hyperparams_file(algo), env_id, residual, allow_default=True
                )
                assert key == (f"{env_id}-residual" if residual else env_id) or key.startswith("default")
                hyperparams.validate_hyperparams(hp, algo, cls)
                assert hp["normalize"] is True and "n_envs" in hp and isinstance(hp["policy_kwargs"], str)
                assert ("residual_scale" in hp) is residual
                assert isinstance(hyperparams.eval_policy_kwargs(hp["policy_kwargs"]), dict)


def test_tuned_ppo_entries_cover_every_env_and_mode_and_are_valid():
    """train/hyperparams/ppo-tuned.yml (written by legged-tune) holds an exact entry per robot and mode,
    each valid for PPO and readable with --hyperparams (no fallback to a default entry). The
    quadruped is tuned on its trot; its pace and bound use ppo.yml's entries."""
    path = hyperparams.default_hyperparams_file("ppo").with_name("ppo-tuned.yml")
    cls = hyperparams.algorithms()["ppo"]
    for env_id in ("RaibertHopper-v0", "RabbitRun-v0", "QuadTrot-v0"):
        for residual in (False, True):
            hp, key = hyperparams.hyperparams_entry(path, env_id, residual, allow_default=False)
            assert key == (f"{env_id}-residual" if residual else env_id)
            hyperparams.validate_hyperparams(hp, "ppo", cls)
            assert ("residual_scale" in hp) is residual
            assert isinstance(hyperparams.eval_policy_kwargs(hp["policy_kwargs"]), dict)


def test_console_script_is_declared():
    text = (Path(__file__).parents[1] / "pyproject.toml").read_text()
    assert 'legged-train = "legged_envs.train.train:main"' in text
    assert os.path.isfile(hyperparams.default_hyperparams_file("ppo"))


def test_run_files_are_readable_by_group_and_others_under_umask_022(tmp_path):
    out = tmp_path / "run"
    old = os.umask(0o022)
    try:
        assert run(train_args("RaibertHopper-v0", "ppo", out, steps=64)) == 0
    finally:
        os.umask(old)
    files = [p for p in out.rglob("*") if p.is_file() and "tb" not in p.relative_to(out).parts]
    assert {"config.yml", "manifest.json", "model.zip", "latest.json", "env_state.pkl"} <= {p.name for p in files}
    modes = {str(p.relative_to(out)): oct(p.stat().st_mode & 0o777) for p in files}
    assert modes == dict.fromkeys(modes, "0o644")


def test_run_state_says_what_a_sweep_does_with_a_run(tmp_path):
    out = tmp_path / "run"
    assert runs.run_state(out, 64) == "new"
    argv = [*train_args("RaibertHopper-v0", "ppo", out, steps=64), "--no-progress-bar"]
    assert tr.main(argv, manifest_fields={"host": "here", "attempts": 1}) == 0
    assert runs.run_state(out, 64) == "finished"
    assert runs.run_state(out, 128) == "resumable"  # extend it with --resume --timesteps 128
    argv = ["--resume", str(out), "--timesteps", "128", "--no-progress-bar"]
    assert tr.main(argv, manifest_fields={"attempts": 2}) == 0
    manifest = runs.read_manifest(out)  # the sweep's fields, kept and updated on resume
    assert (manifest["host"], manifest["attempts"], manifest["status"]) == ("here", 2, "finished")
    assert runs.run_state(out, 128) == "finished"
    (out / "checkpoints" / "latest.json").unlink()
    import shutil

    shutil.rmtree(out / "final")
    assert runs.run_state(out, 64) == "new"  # killed before its first checkpoint: legged-train starts it over


def test_a_run_of_the_old_monitor_layout_resumes_in_its_own_files(tmp_path):
    out = tmp_path / "run"
    assert run(train_args("RaibertHopper-v0", "ppo", out, steps=64)) == 0
    (out / "monitor" / "train" / "0.monitor.csv").rename(out / "monitor" / "train_0.monitor.csv")
    (out / "monitor" / "train").rmdir()
    before = (out / "monitor" / "train_0.monitor.csv").read_text()
    assert run(["--resume", str(out), "--timesteps", "256"]) == 0
    after = (out / "monitor" / "train_0.monitor.csv").read_text()
    assert after.startswith(before) and len(after.splitlines()) > len(before.splitlines())
    assert sorted(p.name for p in (out / "monitor").iterdir()) == ["train_0.monitor.csv"]


@pytest.mark.parametrize("command", ["legged_envs.train.train", "legged_envs.train.compare"])
def test_without_the_train_extra_the_command_says_so_in_one_line(command):
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['stable_baselines3'] = None; "  # as if the train extra were not installed
        f"from {command} import main; sys.exit(main(['--env', 'RaibertHopper-v0', '--algo', 'ppo']))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == "" and len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert "needs the 'train' extra" in proc.stderr and "pip install 'legged_envs[train]'" in proc.stderr


def test_help_shows_the_defaults(capsys):
    from legged_envs.train import compare

    with pytest.raises(SystemExit):
        compare.main(["--help"])
    assert "training seeds (a list) (default: [0, 1, 2])" in " ".join(capsys.readouterr().out.split())
    assert run(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "checkpoint every N steps (0: only at the end) (default: 50000)" in text
    # a switch shows no default: --no-progress-bar's default True would read as "no bar by default"
    options = text.rsplit("--no-progress-bar", 1)[1]  # its line in the options, after the usage
    assert options.strip().startswith("no progress bar") and "(default: True)" not in text
