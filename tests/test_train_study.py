"""The training code the learning study rests on: a residual that starts at exactly zero, the
critic's warm-up, one writer per run directory, and the typed run configuration."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from train_helpers import ALGO_ARGS, TINY, run, train_args, tree
from train_helpers import params as _params

from legged_envs.train import experiment, runs, vecenv
from legged_envs.train import train as tr
from legged_envs.train.config import RunConfig, RunSettings

torch.set_num_threads(1)


# ------------------------------------------------------------------------- the study's code
def _residual_model(algo, *overrides):
    argv = ["--env", "RaibertHopper-v0", "--algo", algo, "--residual", "--n-envs", "1", *TINY, *ALGO_ARGS[algo]]
    config = tr.settings_from_args(tr.build_parser().parse_args([*argv, *overrides])).resolve()
    venv = vecenv.make_venv(config, 1)
    return experiment.build_model(config, venv, "cpu", None), venv


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_a_residual_policy_starts_with_a_deterministic_action_of_exactly_zero(algo):
    rng = np.random.default_rng(0)
    for zero_init in (True, False):
        model, venv = _residual_model(algo, *([] if zero_init else ["residual_zero_init=false"]))
        obs = rng.normal(0, 1, size=(32, *venv.observation_space.shape)).astype(np.float32)
        actions = model.predict(obs, deterministic=True)[0]
        with torch.no_grad():  # the policy's own output, before SB3 rescales or clips it
            raw = model.policy._predict(torch.as_tensor(obs), deterministic=True).numpy()
        if zero_init:
            assert np.all(actions == 0.0) and np.all(raw == 0.0)
        else:
            assert np.abs(actions).min() > 0 and np.abs(raw).min() > 0
        venv.close()


def _critic_parameters(model) -> list:
    if getattr(model, "critic", None) is not None:
        return list(model.critic.parameters())
    return [*model.policy.mlp_extractor.value_net.parameters(), *model.policy.value_net.parameters()]


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_critic_warmup_holds_the_actor_as_it_started_for_its_steps(tmp_path, monkeypatch, algo):
    from legged_envs.train import callbacks

    # PPO: rollouts of 64 steps, boundaries 0, 64, ..., 256; SAC: every step, updates from step 32
    warmup, steps, extra = {"ppo": (192, 320, []), "sac": (64, 96, ["--set", "learning_starts=32"])}[algo]
    seen = {}
    real = callbacks.RunCallback._on_rollout_start

    def record(self):  # after CriticWarmup put the actor back, as a checkpoint here would save it
        real(self)
        seen[self.num_timesteps] = (
            [p.detach().clone() for p in callbacks.actor_parameters(self.model)],
            [p.detach().clone() for p in _critic_parameters(self.model)],
        )

    monkeypatch.setattr(callbacks.RunCallback, "_on_rollout_start", record)
    argv = train_args("RaibertHopper-v0", algo, tmp_path / "run", residual=True, steps=steps)
    assert run([*argv, *extra, "--set", f"critic_warmup_steps={warmup}"]) == 0

    def same(a, b):
        return all(torch.equal(x, y) for x, y in zip(a, b, strict=True))

    actor0, critic0 = seen[0]
    before = [t for t in seen if 0 < t < warmup]
    after = [t for t in seen if t >= warmup]
    assert before and after and max(before) == warmup - {"ppo": 64, "sac": 1}[algo]
    assert all(same(seen[t][0], actor0) for t in before)  # bit for bit: policy, action net, log std / actor, ent coef
    assert not same(seen[max(before)][1], critic0)  # while the value function has learned
    assert all(not same(seen[t][0], actor0) for t in after)  # and the actor moves from step N on
    if algo == "sac":
        assert torch.equal(seen[max(before)][0][-1], actor0[-1]) and not torch.equal(
            seen[max(after)][0][-1], actor0[-1]
        )


def test_a_run_directory_has_one_writer(tmp_path, capsys):
    import signal
    import subprocess
    import sys

    finished, fresh = tmp_path / "finished", tmp_path / "fresh"
    assert run(train_args("RaibertHopper-v0", "ppo", finished, steps=64)) == 0
    code = (
        "import sys, time; from train import runs; "
        "[runs.RunLock(d).acquire() for d in sys.argv[1:]]; print('locked', flush=True); time.sleep(600)"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", code, str(finished), str(fresh)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=Path(__file__).parents[1],
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = {p: (p.stat().st_mtime_ns, p.read_bytes() if p.is_file() else None) for p in tmp_path.rglob("*")}
        capsys.readouterr()
        for argv in (
            train_args("RaibertHopper-v0", "ppo", fresh, steps=64),
            ["--resume", str(finished), "--timesteps", "128"],
        ):
            assert run(argv) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and f"is in use by another writer (pid {holder.pid})" in err[0], err
        after = {p: (p.stat().st_mtime_ns, p.read_bytes() if p.is_file() else None) for p in tmp_path.rglob("*")}
        assert after == before and tree(fresh) == [".lock"]  # nothing written
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=60)
    assert run(["--resume", str(finished), "--timesteps", "128"]) == 0  # at once: the kernel dropped the lock
    assert runs.read_manifest(finished)["num_timesteps"] == 128


# ------------------------------------------------------------------------- the run's config
REPORTS = Path(__file__).resolve().parents[1] / "reports"


def test_a_committed_run_config_reads_back_to_the_same_file():
    """RunConfig serializes to config.yml's mapping, key for key and in its order: every committed
    run's config.yml is written again byte for byte."""
    paths = sorted(REPORTS.rglob("config.yml"))
    assert paths
    for path in paths:
        cfg = runs.read_config(path.parent)
        config = RunConfig.from_dict(cfg)
        assert config.to_dict() == cfg and list(config.to_dict()) == list(cfg)
        assert runs.dump_config(config.to_dict()) == path.read_text(), path


def test_the_python_api_trains_the_run_the_command_line_does(tmp_path):
    cli, api = tmp_path / "cli", tmp_path / "api"
    assert run(train_args("RaibertHopper-v0", "ppo", cli, residual=True, steps=64)) == 0
    settings = RunSettings(
        env="RaibertHopper-v0",
        algo="ppo",
        residual=True,
        residual_scale=0.25,
        overrides=(*ALGO_ARGS["ppo"], TINY[1]),  # positional key=value items, then --set
        n_envs=1,
        timesteps=64,
        eval_freq=0,
        save_freq=64,
    )
    config = settings.resolve()
    assert config == RunConfig.from_dict(runs.read_config(cli))
    assert tr.run(config, api, tr.TrainOptions(command="my own", progress_bar=False)) == 0
    assert (api / "config.yml").read_bytes() == (cli / "config.yml").read_bytes()
    assert (api / "command.txt").read_text() == "my own\n"
    assert _params(api)[1].keys() == _params(cli)[1].keys()
    assert all(torch.equal(a, b) for a, b in zip(_params(api)[1].values(), _params(cli)[1].values(), strict=True))


def test_a_run_config_checks_its_residual_scale():
    config = RunSettings(env="RaibertHopper-v0", algo="ppo", residual=True).resolve()
    assert config.residual_scale == 0.3 and config.hyperparams["residual_scale"] == 0.3
    import dataclasses

    for bad in (-0.1, float("inf"), "0.3"):
        with pytest.raises(tr.UsageError, match="residual scale must be a finite number >= 0"):
            dataclasses.replace(config, residual_scale=bad)
    with pytest.raises(tr.UsageError, match="needs a residual run"):
        dataclasses.replace(config, residual=False)


def test_the_critic_probe_reads_a_held_residual_actor_as_the_expert_and_refuses_other_runs(tmp_path, capsys):
    from legged_envs.train import critic_probe

    held = tmp_path / "held"  # the warm-up outlasts the budget: the actor is the zero residual it started as
    argv = train_args("RaibertHopper-v0", "sac", held, residual=True, steps=96)
    assert run([*argv, "--set", "learning_starts=32", "--set", "critic_warmup_steps=1000"]) == 0
    out = tmp_path / "probe" / "probe.md"
    assert critic_probe.main([str(held), "--steps", "60", "--output", str(out)]) == 0
    (probe,) = json.loads(out.with_suffix(".json").read_text())["runs"]
    assert probe["residual_magnitude"] == [0.0, 0.0] and probe["residual_saturated_share"] == 0.0
    assert len(set(probe["q_along_line"].values())) == 1 and probe["q_actor_above_expert_share"] == 0.0
    assert probe["actor_episode"] == probe["expert_episode"] and probe["states"] == probe["expert_episode"]["length"]
    assert "held" in out.read_text() and probe["std"][0] > 0

    ppo = tmp_path / "ppo"
    assert run(train_args("RaibertHopper-v0", "ppo", ppo, residual=True, steps=64)) == 0
    assert critic_probe.main([str(ppo), "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "SAC or TQC" in err[0]
