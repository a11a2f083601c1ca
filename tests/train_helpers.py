"""Shared helpers of the training tests: the tiny networks and algorithm settings, and running
``legged-train`` in-process."""

from __future__ import annotations

from pathlib import Path

from legged_envs.train import runs
from legged_envs.train import train as tr

TINY = ["--set", "policy_kwargs=dict(net_arch=[8])"]
ALGO_ARGS = {
    "ppo": ["n_steps=64", "batch_size=64", "n_epochs=1"],
    "sac": ["learning_starts=60", "buffer_size=1000", "batch_size=32"],
    "td3": ["learning_starts=60", "buffer_size=1000", "batch_size=32"],
    "tqc": [
        "learning_starts=60",
        "buffer_size=1000",
        "batch_size=32",
        "policy_kwargs=dict(net_arch=[8], n_critics=2)",
    ],
}


def run(argv):
    return tr.main([*argv, "--no-progress-bar"])


def tree(path: Path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*")) if path.exists() else []


def train_args(env_id, algo, out, *, residual=False, steps=128, n_envs=1, extra=()):
    args = ["--env", env_id, "--algo", algo, "--timesteps", str(steps), "--n-envs", str(n_envs)]
    args += ["--output", str(out), "--eval-freq", "0", "--save-freq", str(steps), *TINY, *ALGO_ARGS[algo]]
    if residual:
        args += ["--residual", "--residual-scale", "0.25"]
    return [*args, *extra]


def no_eval_run(tmp_path):
    out = tmp_path / "noeval"
    assert run(train_args("RaibertHopper-v0", "ppo", out, steps=64)) == 0
    return out


def params(run_dir):
    model, _ = runs.load_run(run_dir, "final")
    return model.num_timesteps, {k: v.clone() for k, v in model.policy.state_dict().items()}
