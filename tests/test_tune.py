"""legged-tune: Ray Tune + Optuna + ASHA over the RL Zoo's search space, writing a Zoo entry.

The search itself runs in a private network namespace (tests/private_network.py) on a local
Ray; the search space and the Zoo file writing are checked here without Ray.
"""

from __future__ import annotations

import sys

import optuna
import private_network
import pytest

from legged_envs.train import hyperparams, runs, tune
from legged_envs.train import train as legged_train

BASE = {"n_envs": 4, "normalize": True, "policy": "MlpPolicy", "n_timesteps": 1000, "gamma": 0.99}
BASE["policy_kwargs"] = "dict(log_std_init=-0.5, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"


@pytest.mark.parametrize("algo", sorted(tune.SPACES))
@pytest.mark.parametrize("residual", [False, True])
def test_a_sampled_entry_is_valid_for_legged_train(algo, residual):
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    space, _ = tune.SPACES[algo]
    for _ in range(5):
        trial = study.ask()
        space(trial, residual=residual)
        entry = tune.tuned_entry(algo, trial.params, BASE, {"n_epochs": 3} if algo == "ppo" else {})
        hyperparams.validate_hyperparams(entry, algo, hyperparams.algorithms()[algo])
        assert ("residual_scale" in entry) == residual
        kwargs = hyperparams.eval_policy_kwargs(entry["policy_kwargs"])  # the Zoo's string form, evaluated
        assert -4 <= kwargs["log_std_init"] <= 1 and kwargs["net_arch"]
        if algo == "ppo":
            assert entry["n_epochs"] == 3  # an override fixes a key
            assert entry["batch_size"] <= entry["n_steps"] * BASE["n_envs"]
            assert kwargs["ortho_init"] is True  # the base entry's other policy keywords stay
            assert 0.97 <= entry["gamma"] < 1 and 0.9 <= entry["gae_lambda"] < 1


def test_an_entry_replaces_its_key_and_keeps_the_others(tmp_path):
    path = tmp_path / "ppo.yml"
    tune.write_entry(path, "A-v0", tune.entry_block("A-v0", {"gamma": 0.9}, ["first"]))
    tune.write_entry(path, "B-v0-residual", tune.entry_block("B-v0-residual", {"gamma": 0.8}, ["second"]))
    tune.write_entry(path, "A-v0", tune.entry_block("A-v0", {"gamma": 0.95}, ["third"]))
    assert hyperparams.hyperparams_entry(path, "A-v0", False, allow_default=False) == ({"gamma": 0.95}, "A-v0")
    assert hyperparams.hyperparams_entry(path, "B-v0", True, allow_default=False)[0] == {"gamma": 0.8}
    text = path.read_text()
    assert "# third" in text and "# second" in text and "# first" not in text


def test_a_missing_optuna_says_which_extra_to_install(capsys, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "optuna", None)  # as if it were not installed
    argv = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--timesteps", "100", "--output", str(tmp_path)]
    assert tune.main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "the 'cluster' extra is not installed (missing optuna)" in line and "legged_envs[cluster]" in line


if not private_network.inside():

    def test_ray_tests_in_a_private_network(tmp_path):
        private_network.run_inside(__file__, tmp_path, timeout=480)

else:

    @pytest.fixture(scope="module")
    def local_ray():
        from legged_envs.train.cluster import connect

        ray = connect(num_cpus=2, dashboard=False)
        yield ray
        ray.shutdown()

    def test_a_tiny_search_writes_a_zoo_entry_that_legged_train_reads(local_ray, tmp_path, capsys):
        out, write = tmp_path / "search", tmp_path / "tuned.yml"
        argv = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--trials", "2", "--timesteps", "512"]
        argv += ["--eval-freq", "256", "--eval-episodes", "1", "--seeds", "0", "--output", str(out)]
        argv += ["--write", str(write), "n_envs=1", "n_steps=128", "n_epochs=1", "batch_size=64"]
        assert tune.main(argv) == 0
        entry, key = hyperparams.hyperparams_entry(write, "RaibertHopper-v0", False, allow_default=False)
        # the search's budget (512) is not the entry's: a run from it takes its own --timesteps
        assert key == "RaibertHopper-v0" and "n_timesteps" not in entry and entry["n_steps"] == 128
        assert {"learning_rate", "ent_coef", "clip_range", "gae_lambda", "max_grad_norm"} <= set(entry)
        assert f"legged-tune {' '.join(argv)}" in write.read_text()  # the command, in a comment

        run_dir = tmp_path / "run"
        train = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--hyperparams", str(write), "--timesteps", "128"]
        assert legged_train.main([*train, "--eval-freq", "0", "--no-progress-bar", "--output", str(run_dir)]) == 0
        cfg = runs.read_config(run_dir)
        assert cfg["hyperparams"] == {**entry, "n_timesteps": 128}

        # the same command again: the search is restored, nothing trains, the same entry
        capsys.readouterr()
        assert tune.main(argv) == 0
        assert "continuing the search" in capsys.readouterr().out
        assert hyperparams.hyperparams_entry(write, "RaibertHopper-v0", False, allow_default=False)[0] == entry
        assert tune.main([*argv, "--trials", "3"]) == 2  # not the same search: refused, in one line
        assert "holds a search with other settings (trials)" in capsys.readouterr().err
