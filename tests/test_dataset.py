"""legged-dataset: tiny Minari datasets of the expert, written and loaded back."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

minari = pytest.importorskip("minari")
pytest.importorskip("jax")  # Minari's DataCollector buffers the steps with jax.tree_util

from legged_envs.train import dataset  # noqa: E402

ENV_ID = "RaibertHopper-v0"
STEPS = 50


def make(out, policy="expert", *extra):
    argv = ["--env", ENV_ID, "--policy", policy, "--episodes", "2", "--max-steps", str(STEPS)]
    return dataset.main([*argv, "--ref-episodes", "2", "--output", str(out), *extra])


def load(out, dataset_id, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(out))
    return minari.load_dataset(dataset_id)


def arrays(data):
    """Every array of every episode, keyed ``<episode>/<field>``."""
    out = {}
    for ep in data.iterate_episodes():
        for field in ("observations", "actions", "rewards", "terminations", "truncations"):
            out[f"{ep.id}/{field}"] = getattr(ep, field)
        out.update({f"{ep.id}/infos/{k}": v for k, v in ep.infos.items()})
    return out


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """An expert and a noisy-expert dataset in one folder, and the expert's again in another."""
    root = tmp_path_factory.mktemp("datasets")
    assert make(root / "a") == 0
    assert make(root / "a", "expert-noisy", "--force") == 0
    assert make(root / "b") == 0
    return root


def test_the_datasets_load_with_their_episodes_scores_and_env(made, monkeypatch):
    for name in ("expert", "expert-noisy"):
        data = load(made / "a", f"legged/{ENV_ID}/{name}-v0", monkeypatch)
        assert data.total_episodes == 2
        for ep in data.iterate_episodes():
            n = len(ep.actions)
            assert n == STEPS and ep.observations.shape == (n + 1, *data.observation_space.shape)
            assert ep.truncations[-1] and not ep.terminations.any()
            assert all(data.action_space.contains(a) for a in ep.actions)
            assert ep.actions.dtype == data.action_space.dtype
            assert all(len(v) == n + 1 for v in ep.infos.values())
            assert set(ep.infos["termination_reason"]) == {b""}
            np.testing.assert_array_equal(ep.infos["reward_tracking"][0], 0.0)
        meta = data.storage.metadata
        assert meta["ref_max_score"] > meta["ref_min_score"]
        assert meta["num_episodes_average_score"] == 2
        assert "Stack: mujoco" in meta["description"] and "seeds 0..1" in meta["description"]
        assert meta["legged_envs"]["episode_seeds"] == [0, 1]
        assert [m["seed"] for m in data.storage.get_episode_metadata([0, 1])] == [0, 1]
        env = data.recover_environment()
        assert env.spec.id == ENV_ID and env.spec.max_episode_steps == STEPS
        assert data.recover_environment(eval_env=True).spec.id == ENV_ID
        returns = np.array([ep.rewards.sum() for ep in data.iterate_episodes()])
        assert np.isfinite(minari.get_normalized_score(data, returns)).all()


def test_the_same_command_writes_the_same_arrays_and_noise_changes_the_actions(made, monkeypatch):
    expert_a = arrays(load(made / "a", f"legged/{ENV_ID}/expert-v0", monkeypatch))
    expert_b = arrays(load(made / "b", f"legged/{ENV_ID}/expert-v0", monkeypatch))
    noisy = arrays(load(made / "a", f"legged/{ENV_ID}/expert-noisy-v0", monkeypatch))
    assert expert_a.keys() == expert_b.keys() == noisy.keys()
    for key in expert_a:
        np.testing.assert_array_equal(expert_a[key], expert_b[key], err_msg=key)
    # the episodes start alike (same seeds) and the noise sets the actions apart
    np.testing.assert_array_equal(expert_a["0/observations"][0], noisy["0/observations"][0])
    assert not np.array_equal(expert_a["0/actions"], noisy["0/actions"])


BAD = {
    "unknown id": (["--env", "Nope-v0", "--policy", "expert", "--episodes", "1"], "unknown environment id 'Nope-v0'"),
    "no episodes": (["--env", ENV_ID, "--policy", "expert", "--episodes", "0"], "--episodes must be >= 1"),
    "not a number": (["--env", ENV_ID, "--policy", "expert", "--episodes", "x"], "invalid int value: 'x'"),
    "not a run": (["--env", ENV_ID, "--policy", "nowhere", "--episodes", "1"], "nor a legged-train run directory"),
}


@pytest.mark.parametrize("case", [*BAD, "non-empty output"])
def test_bad_input_fails_in_one_line_and_writes_nothing(tmp_path, capsys, case):
    out = tmp_path / "out"
    if case == "non-empty output":
        out.mkdir()
        (out / "notes.txt").write_text("mine")
        argv, msg = ["--env", ENV_ID, "--policy", "expert", "--episodes", "1"], "is not empty; pass --force"
    else:
        argv, msg = BAD[case]
    assert dataset.main([*argv, "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("legged-dataset: error: ") and msg in err, err
    assert len(err.splitlines()) == 1
    if case == "non-empty output":
        assert [p.name for p in out.iterdir()] == ["notes.txt"]
    else:
        assert not out.exists()


def test_a_run_of_another_env_is_refused(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yml").write_text(
        "env_id: QuadTrot-v0\nalgo: ppo\nresidual: false\nresidual_scale: 0.3\nenv_kwargs: {}\n"
        "hyperparams: {}\nseed: 0\nn_envs: 1\n"
    )
    argv = ["--env", ENV_ID, "--policy", str(run), "--episodes", "1", "--output", str(tmp_path / "out")]
    assert dataset.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "is a run of QuadTrot-v0, not of --env RaibertHopper-v0" in err and len(err.splitlines()) == 1
