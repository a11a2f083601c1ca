"""Kill and resume: a ``legged-train`` killed with SIGKILL at any moment and resumed with
``--resume`` ends exactly as the uninterrupted run (training and evaluation Monitor rows,
evaluations.json, the best model, the final model); a corrupt latest checkpoint falls back to
the newest intact one.

The moments are hit with the test-only hook ``LEGGED_TRAIN_TEST_KILL_AT=<moment>:<steps>``
(:func:`legged_envs.train.runs.kill_point`): the process SIGKILLs itself there, as ``kill -9`` would.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import torch

from legged_envs.train import runs
from legged_envs.train import train as tr

torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("legged-train")
COMMAND = [str(SCRIPT)] if SCRIPT.is_file() else [sys.executable, "-m", "legged_envs.train.train"]
TINY = ["--set", "policy_kwargs=dict(net_arch=[8])", "--env-kwargs", "max_episode_steps=50"]
COMMON = ["--env", "RaibertHopper-v0", "--eval-episodes", "2", "--no-progress-bar", *TINY]
#: PPO: 2 dummy envs x n_steps 64 = 128 steps a rollout; a checkpoint and an evaluation every rollout
PPO = [*COMMON, "--algo", "ppo", "--n-envs", "2", "--timesteps", "512", "--save-freq", "128", "--eval-freq", "128"]
PPO += ["n_steps=64", "batch_size=64", "n_epochs=2"]
#: SAC: every step is a rollout; the replay buffer is part of the checkpoint
SAC = [*COMMON, "--algo", "sac", "--n-envs", "1", "--timesteps", "200", "--save-freq", "50", "--eval-freq", "50"]
SAC += ["learning_starts=50", "buffer_size=1000", "batch_size=32"]


def legged_train(argv, kill_at=None):
    env = {k: v for k, v in os.environ.items() if k != runs.KILL_ENV}
    env.setdefault("MUJOCO_GL", "egl")
    if kill_at is not None:
        env[runs.KILL_ENV] = kill_at
    return subprocess.run([*COMMAND, *argv], env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)


def monitor_rows(path: Path) -> list[list[str]]:
    """r, l and termination_reason of every row of a Monitor CSV (t is wall time)."""
    lines = path.read_text().splitlines()
    header = lines[1].split(",")
    columns = [header.index(k) for k in ("r", "l", "termination_reason")]
    return [[row.split(",")[i] for i in columns] for row in lines[2:]]


def parameters(model_zip: Path) -> dict[str, bytes]:
    """The policy's tensors in a model.zip, as bytes (equal bytes: bit-identical)."""
    with zipfile.ZipFile(model_zip) as z, z.open("policy.pth") as f:
        import io

        state = torch.load(io.BytesIO(f.read()), map_location="cpu", weights_only=True)
    return {k: v.numpy().tobytes() for k, v in state.items()}


def outcome(run: Path) -> dict:
    files = runs.RunFiles(run)
    best = files.best_record()
    return {
        "train": {p.name: monitor_rows(p) for p in sorted((run / "monitor" / "train").glob("*.monitor.csv"))},
        "eval": monitor_rows(run / "monitor" / "eval" / "0.monitor.csv"),
        "evaluations": [
            {k: e[k] for k in ("num_timesteps", "mean_reward", "std_reward", "mean_ep_length")}
            for e in runs.read_evaluations(run)
        ],
        "best": best,
        "best_dirs": sorted(p.name for p in files.best.glob("step_*")),
        "best_parameters": parameters(files.best_dir() / "model.zip"),
        "final_parameters": parameters(files.final_model),
        "status": runs.read_manifest(run)["status"],
    }


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The outcome of each algorithm's run trained in one go (made on first use)."""
    root, made = tmp_path_factory.mktemp("uninterrupted"), {}

    def get(algo):
        if algo not in made:
            out = root / algo
            proc = legged_train([*{"ppo": PPO, "sac": SAC}[algo], "--output", str(out)])
            assert proc.returncode == 0, proc.stderr
            made[algo] = outcome(out)
        return made[algo]

    return get


KILLS = [
    ("ppo", "step:300"),  # (a) while training, between the checkpoints at 256 and 384
    ("ppo", "eval:384"),  # (b) inside the evaluation at 384, after its first episode
    ("ppo", "checkpoint-write:384"),  # (c) model.zip of the checkpoint at 384 written, not yet replaced
    ("ppo", "eval:0"),  # before the first checkpoint: --resume starts the run over
    ("sac", "eval:150"),  # (b) with a replay buffer
]


@pytest.mark.parametrize(("algo", "kill_at"), KILLS, ids=[f"{a}-{k}" for a, k in KILLS])
def test_a_run_killed_at_any_moment_resumes_exactly(tmp_path, uninterrupted, algo, kill_at):
    out = tmp_path / "run"
    proc = legged_train([*{"ppo": PPO, "sac": SAC}[algo], "--output", str(out)], kill_at=kill_at)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    files = runs.RunFiles(out)
    assert not files.final.exists() and runs.read_manifest(out)["status"] == "running"
    moment, at = kill_at.split(":")
    at = int(at)
    if at == 0:
        assert not files.latest.exists()
    else:
        latest = files.latest_checkpoint()
        assert runs.checkpoint_steps(latest) < at  # it resumes from before the kill
        if moment == "checkpoint-write":
            partial = files.checkpoints / f"step_{at:010d}"
            assert list(partial.glob(".model.zip.*.tmp")) and not (partial / "meta.json").exists()
        if moment == "eval":  # the killed evaluation logged an episode past the checkpoint
            sizes = json.loads((latest / "meta.json").read_text())["log_sizes"]
            eval_log = out / "monitor" / "eval" / "0.monitor.csv"
            assert eval_log.stat().st_size > sizes["monitor/eval/0.monitor.csv"]
    resumed = legged_train(["--resume", str(out)])
    assert resumed.returncode == 0, resumed.stderr
    if at == 0:
        assert "starting it over" in resumed.stdout
    got, want = outcome(out), uninterrupted(algo)
    for key in want:  # one key at a time, for a readable failure
        assert got[key] == want[key], key
    assert not list(files.checkpoints.rglob(".*.tmp"))  # the partial checkpoint was written anew


# ------------------------------------------------------------------- corrupt checkpoints
SMALL = ["--env", "RaibertHopper-v0", "--n-envs", "1", "--eval-freq", "64", "--eval-episodes", "1", *TINY]
SMALL_PPO = [*SMALL, "--algo", "ppo", "--save-freq", "64", "n_steps=64", "batch_size=64", "n_epochs=1"]
SMALL_SAC = [*SMALL, "--algo", "sac", "--save-freq", "50", "learning_starts=30", "buffer_size=500", "batch_size=16"]


def run(argv):
    return tr.main([*argv, "--no-progress-bar"])


@pytest.fixture(scope="module")
def ppo_runs(tmp_path_factory):
    """A PPO run finished at 192 steps (checkpoints at 64, 128, 192) and one trained to 256 in one go."""
    root = tmp_path_factory.mktemp("ppo")
    assert run([*SMALL_PPO, "--timesteps", "192", "--output", str(root / "short")]) == 0
    assert run([*SMALL_PPO, "--timesteps", "256", "--output", str(root / "whole")]) == 0
    return root / "short", outcome(root / "whole")


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _garble_policy(path: Path) -> None:
    """A model.zip whose archive is sound but whose policy.pth is not a torch file."""
    with zipfile.ZipFile(path) as z:
        members = {info.filename: z.read(info.filename) for info in z.infolist()}
    members["policy.pth"] = b"not a torch file" * 64
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)


def _garble(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[: min(len(data), 64)] = b"\x13" * min(len(data), 64)
    path.write_bytes(bytes(data))


CORRUPTIONS = {
    "model.zip truncated": ("model.zip", _truncate, "model.zip"),
    "policy.pth garbled": ("model.zip", _garble_policy, "policy.pth in model.zip is not a readable torch file"),
    "env_state.pkl garbled": ("env_state.pkl", _garble, "env_state.pkl: "),
    "meta.json truncated": ("meta.json", _truncate, "meta.json: JSONDecodeError"),
}


@pytest.mark.parametrize("case", CORRUPTIONS)
def test_a_corrupt_latest_checkpoint_falls_back_to_the_newest_intact_one(tmp_path, capsys, ppo_runs, case):
    short, whole = ppo_runs
    out = tmp_path / "run"
    shutil.copytree(short, out)
    name, corrupt, reason = CORRUPTIONS[case]
    latest = out / "checkpoints" / "step_0000000192"
    corrupt(latest / name)
    capsys.readouterr()
    assert run(["--resume", str(out), "--timesteps", "256"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # one line, naming both checkpoints
    assert err[0].startswith(f"legged-train: checkpoint {latest} is corrupt (") and reason in err[0]
    assert err[0].endswith("; resuming from step_0000000128")
    assert "weights_only" not in err[0] and "Traceback" not in err[0]
    assert (out / "checkpoints" / "corrupt" / "step_0000000192" / name).is_file()  # kept aside
    assert json.loads((out / "checkpoints" / "latest.json").read_text())["num_timesteps"] == 256
    got = outcome(out)
    for key in whole:  # and the run went on exactly as the uninterrupted one
        assert got[key] == whole[key], key


def test_a_corrupt_pointer_falls_back_to_the_newest_intact_checkpoint(tmp_path, capsys, ppo_runs):
    short, whole = ppo_runs
    out = tmp_path / "run"
    shutil.copytree(short, out)
    (out / "checkpoints" / "latest.json").write_text('{"dir": ')
    capsys.readouterr()
    assert run(["--resume", str(out), "--timesteps", "256"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "latest.json is corrupt (JSONDecodeError" in err[0], err
    assert err[0].endswith("; resuming from step_0000000192")
    assert outcome(out)["final_parameters"] == whole["final_parameters"]


def test_no_intact_checkpoint_is_one_line_and_changes_nothing(tmp_path, capsys, ppo_runs):
    short, _ = ppo_runs
    out = tmp_path / "run"
    shutil.copytree(short, out)
    for ckpt in (out / "checkpoints").glob("step_*"):
        _truncate(ckpt / "model.zip")
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    capsys.readouterr()
    assert run(["--resume", str(out), "--timesteps", "256"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"legged-train: error: cannot resume '{out}': checkpoint "), err
    assert "none of the 2 older ones is intact" in err[0]
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before


def test_an_off_policy_run_keeps_a_fallback_replay_buffer(tmp_path, capsys):
    short, whole = tmp_path / "short", tmp_path / "whole"
    assert run([*SMALL_SAC, "--timesteps", "150", "--output", str(short)]) == 0
    assert run([*SMALL_SAC, "--timesteps", "200", "--output", str(whole)]) == 0
    # the two newest checkpoints keep their replay buffer (the latest and its fallback), older ones not
    buffers = {p.name: (p / "replay_buffer.pkl").is_file() for p in (short / "checkpoints").glob("step_*")}
    assert buffers == {"step_0000000050": False, "step_0000000100": True, "step_0000000150": True}
    latest = short / "checkpoints" / "step_0000000150"
    _truncate(latest / "replay_buffer.pkl")
    capsys.readouterr()
    assert run(["--resume", str(short), "--timesteps", "200"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"legged-train: checkpoint {latest} is corrupt (replay_buffer.pkl is truncated); resuming from step_0000000100"
    ]
    got, want = outcome(short), outcome(whole)
    for key in want:
        assert got[key] == want[key], key
