"""legged-tune: hyperparameter search for ``legged-train`` on Ray Tune, Optuna proposing (TPE) and
ASHA stopping poor trials early; writes the best entry in the RL Zoo's format.

Example (resumable: the same command again continues an interrupted search)::

    legged-tune --env RaibertHopper-v0 --algo ppo --residual --trials 12 --timesteps 30000 \\
        --seeds 0 1 --output results/tune/RaibertHopper-v0-ppo-residual \\
        --write train/hyperparams/ppo-tuned.yml

Search space: the RL Zoo's samplers (``rl_zoo3/hyperparams_opt.py``: PPO's batch size, rollout
length, 1 - gamma and 1 - GAE lambda on log scales, learning rate, entropy coefficient, clip
range, epochs, gradient clipping, network size and activation; SAC's likewise), with the initial
log standard deviation of the policy (the exploration noise) and, for residual runs, the
residual scale. The sampled values go over the shipped entry for the run (``train/hyperparams``,
or ``--hyperparams FILE``), and ``key=value`` overrides go over them (they fix a key; put them
before list options such as ``--seeds``).

Objective: the mean over ``--seeds`` of the evaluation return (``--eval-episodes``
deterministic episodes) after ``--timesteps`` steps. A trial trains its seeds in steps of
``--eval-freq``, each step a ``legged-train`` run resumed from its checkpoint, and reports the
mean after each step, so that ASHA compares trials at equal step counts (``num_timesteps``) and,
from ``--grace`` steps on, stops all but the best ``1/--reduction`` of the trials at each rung
(a trial reports the steps it has done: PPO ends on a whole rollout, at or just past a step).
The shipped entry is trained the same way on the same seeds (the baseline); with
``--confirm-seeds`` the best entry and the shipped one are trained again on those seeds (as a
``legged-sweep``), an estimate of the gain free of the search's choice of the best.

Output in ``--output``: ``search/`` (Ray Tune's experiment, what a rerun restores), ``trials/
<trial id>/`` (each trial's entry and runs, in ``legged-train``'s format), ``default/`` (the
baseline's runs), ``confirm/`` and ``tune.json`` (every trial, the best, the baseline). The best
entry is written to ``--write FILE`` (default ``<output>/<algo>.yml``) under the key
``legged-train`` reads (``<env id>`` or ``<env id>-residual``), after a comment with the command
and the objective, replacing an entry of that key and keeping the others. A scratch entry is read
by ``rl_zoo3 train --conf-file FILE`` as well; residual entries are this suite's.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import re
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import legged_envs
from legged_envs.fileio import atomic_write_json, atomic_write_text
from legged_envs.train.cluster import RayExecutor, connect, require_cluster_extra
from legged_envs.train.usage import DefaultsHelpFormatter, UsageError, report, require_train_extra

PROG = "legged-tune"
METRIC, TIME_ATTR = "mean_reward", "num_timesteps"
#: activation choices -> torch.nn class names
ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU"}


# ------------------------------------------------------------------------- search spaces
def sample_ppo(trial, residual: bool) -> None:
    """PPO's space, after ``sample_ppo_params`` of the RL Zoo (define-by-run: Optuna's trial API)."""
    trial.suggest_categorical("batch_size", [32, 64, 128, 256, 512])
    trial.suggest_categorical("n_steps", [32, 64, 128, 256, 512, 1024, 2048])
    trial.suggest_float("one_minus_gamma", 0.0001, 0.03, log=True)
    trial.suggest_float("one_minus_gae_lambda", 0.0001, 0.1, log=True)
    trial.suggest_float("learning_rate", 1e-5, 0.002, log=True)
    trial.suggest_float("ent_coef", 1e-8, 0.1, log=True)
    trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3, 0.4])
    trial.suggest_categorical("n_epochs", [1, 5, 10, 20])
    trial.suggest_float("max_grad_norm", 0.3, 2.0)
    trial.suggest_categorical("net_arch", ["tiny", "small", "medium"])
    trial.suggest_categorical("activation_fn", list(ACTIVATIONS))
    trial.suggest_float("log_std_init", -3.0, 0.0)
    if residual:
        trial.suggest_categorical("residual_scale", [0.1, 0.2, 0.3, 0.5])


def sample_sac(trial, residual: bool) -> None:
    """SAC's space, after ``sample_sac_params`` of the RL Zoo (gradient steps = train frequency)."""
    trial.suggest_categorical("gamma", [0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9999])
    trial.suggest_float("learning_rate", 1e-5, 0.01, log=True)
    trial.suggest_categorical("batch_size", [64, 128, 256, 512, 1024])
    trial.suggest_categorical("buffer_size", [10_000, 100_000, 1_000_000])
    trial.suggest_categorical("learning_starts", [0, 1000, 5000, 10000])
    trial.suggest_categorical("train_freq", [1, 4, 8, 16, 32, 64])
    trial.suggest_categorical("tau", [0.001, 0.005, 0.01, 0.02, 0.05, 0.08])
    trial.suggest_float("log_std_init", -4.0, 1.0)
    trial.suggest_categorical("net_arch", ["small", "medium", "big"])
    if residual:
        trial.suggest_categorical("residual_scale", [0.1, 0.2, 0.3, 0.5])


def ppo_entry(params: dict[str, Any], base: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(hyperparameters, policy keywords)`` of PPO's sampled values, as the Zoo's ``convert_ppo_params``."""
    n_steps = int(params["n_steps"])
    hp = {
        "n_steps": n_steps,
        # a minibatch larger than the rollout would be cut by SB3 with a warning
        "batch_size": min(int(params["batch_size"]), n_steps * int(base.get("n_envs", 1))),
        "gamma": 1.0 - params["one_minus_gamma"],
        "gae_lambda": 1.0 - params["one_minus_gae_lambda"],
        **{k: params[k] for k in ("learning_rate", "ent_coef", "clip_range", "n_epochs", "max_grad_norm")},
    }
    from torch import nn

    net = {"tiny": [64], "small": [64, 64], "medium": [256, 256]}[params["net_arch"]]
    policy = {"log_std_init": params["log_std_init"], "net_arch": {"pi": net, "vf": list(net)}}
    policy["activation_fn"] = getattr(nn, ACTIVATIONS[params["activation_fn"]])
    return hp, policy


def sac_entry(params: dict[str, Any], base: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(hyperparameters, policy keywords)`` of SAC's sampled values."""
    keys = ("gamma", "learning_rate", "batch_size", "buffer_size", "learning_starts", "train_freq", "tau")
    hp = {k: params[k] for k in keys}
    hp["gradient_steps"] = params["train_freq"]
    net = {"small": [64, 64], "medium": [256, 256], "big": [400, 300]}[params["net_arch"]]
    return hp, {"log_std_init": params["log_std_init"], "net_arch": net}


#: algo -> (define-by-run space, converter of its values)
SPACES = {"ppo": (sample_ppo, ppo_entry), "sac": (sample_sac, sac_entry)}


def zoo_text(value: Any) -> str:
    """Python source of a policy-keywords value in the Zoo's notation (``dict(...)``, ``nn.ReLU``)."""
    if isinstance(value, dict):
        return "dict(" + ", ".join(f"{k}={zoo_text(v)}" for k, v in value.items()) + ")"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(zoo_text(v) for v in value) + "]"
    if isinstance(value, type):
        return f"nn.{value.__name__}"
    return repr(readable(value))


def tuned_entry(algo: str, params: dict[str, Any], base: dict[str, Any], overrides: dict[str, Any]) -> dict:
    """The entry a trial trains with: ``base``, then the sampled ``params``, then ``overrides``."""
    from legged_envs.train.hyperparams import eval_policy_kwargs

    hp, policy = SPACES[algo][1](params, base)
    entry = {**base, **hp}
    if "residual_scale" in params:
        entry["residual_scale"] = params["residual_scale"]
    entry["policy_kwargs"] = zoo_text({**eval_policy_kwargs(base.get("policy_kwargs")), **policy})
    entry.update(overrides)
    return {k: readable(v) for k, v in entry.items()}


def readable(value: Any) -> Any:
    """A sampled number as written briefly: floats to 5 significant digits (what the trial trains with)."""
    if isinstance(value, np.generic):
        value = value.item()
    return float(f"{value:.5g}") if isinstance(value, float) else value


# ------------------------------------------------------------------------- Zoo files
def entry_block(key: str, entry: dict[str, Any], comments: list[str]) -> str:
    """The Zoo block of a tuned entry, without the search's step budget (``n_timesteps``): a
    run trained from the entry takes its own ``--timesteps``; the budget is in the comments."""
    entry = {k: v for k, v in entry.items() if k != "n_timesteps"}
    lines = [f"# {c}" for c in comments]
    return "\n".join(lines) + "\n" + yaml.safe_dump({key: entry}, sort_keys=False, width=120)


def write_entry(path: Path, key: str, block: str) -> None:
    """Put ``block`` (comments + ``key: {...}``) into the Zoo file ``path``, replacing the block of ``key``.

    The file is a sequence of blocks separated by blank lines, as this function writes them."""
    blocks = path.read_text().strip().split("\n\n") if path.is_file() else []
    key_line = re.compile(rf"^{re.escape(key)}:", re.MULTILINE)
    kept = [b for b in blocks if b.strip() and not key_line.search(b)]
    text = "\n\n".join([*kept, block.strip()]) + "\n"
    yaml.safe_load(text)  # still one valid YAML mapping
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)


# ------------------------------------------------------------------------- one trial
@dataclass(frozen=True)
class Setup:
    """What every trial of a search shares."""

    env_id: str
    algo: str
    residual: bool
    seeds: tuple[int, ...]
    timesteps: int
    eval_freq: int
    eval_episodes: int
    threads: int
    output: str
    base: dict[str, Any] = field(hash=False)
    overrides: dict[str, Any] = field(hash=False)

    @property
    def key(self) -> str:
        return f"{self.env_id}-residual" if self.residual else self.env_id

    def budget_steps(self) -> list[int]:
        """The step counts a trial reports at: every ``eval_freq`` and the budget."""
        steps = list(range(self.eval_freq, self.timesteps, self.eval_freq))
        return [*steps, self.timesteps]


def train_seeds(setup: Setup, entry: dict[str, Any], directory: Path, on_step=None) -> dict[str, Any]:
    """Train ``entry`` on every seed, a budget step at a time (resuming what is already there);
    ``on_step(num_timesteps, mean_reward)`` after each. Returns the last step's per-seed returns."""
    from legged_envs.train import runs
    from legged_envs.train.config import RunSettings
    from legged_envs.train.sweep import TRAIN_PROG, RunSpec, train_run

    directory.mkdir(parents=True, exist_ok=True)
    hp_file = directory / "hyperparams.yml"
    if not hp_file.is_file():
        write_entry(hp_file, setup.key, entry_block(setup.key, entry, ["the entry of this trial"]))
    flags = ["--env", setup.env_id, "--algo", setup.algo, "--hyperparams", str(hp_file)]
    flags += ["--eval-freq", str(setup.eval_freq), "--eval-episodes", str(setup.eval_episodes)]
    flags += ["--save-freq", "0", "--threads", str(setup.threads), "--no-progress-bar"]
    flags += ["--residual"] if setup.residual else []
    settings = RunSettings(
        env=setup.env_id,
        algo=setup.algo,
        residual=setup.residual,
        hyperparams=str(hp_file),
        eval_freq=setup.eval_freq,
        eval_episodes=setup.eval_episodes,
        save_freq=0,
    )
    returns: dict[str, float] = {}
    for steps in setup.budget_steps():
        done = 0
        for seed in setup.seeds:
            run_dir = directory / f"seed{seed}"
            words = [*flags, "--seed", str(seed), "--timesteps", str(steps), "--output", str(run_dir)]
            spec = RunSpec(
                name=f"seed{seed}",
                run_dir=str(run_dir),
                log=str(directory / f"seed{seed}.log"),
                timesteps=steps,
                threads=setup.threads,
                settings=dataclasses.replace(settings, seed=seed, timesteps=steps),
                command=shlex.join([TRAIN_PROG, *words]),
            )
            done = train_run(spec)["num_timesteps"]
            returns[str(seed)] = float(runs.read_evaluations(run_dir)[-1]["mean_reward"])
        if on_step is not None:  # at the steps done: PPO ends on a whole rollout, at or past `steps`
            on_step(done, float(np.mean(list(returns.values()))))
    return {"per_seed": returns, "mean": float(np.mean(list(returns.values())))}


def trial(config: dict[str, Any], setup: Setup) -> None:
    """A Ray Tune trial: the sampled ``config`` over the base entry, reported at each budget step."""
    from ray import tune

    entry = tuned_entry(setup.algo, config, setup.base, setup.overrides)
    directory = Path(setup.output) / "trials" / tune.get_context().get_trial_id()
    train_seeds(setup, entry, directory, lambda steps, mean: tune.report({TIME_ATTR: steps, METRIC: mean}))


def trial_dirname(t) -> str:
    """Ray Tune's folder of trial ``t``: its id (its runs are in ``trials/<id>``)."""
    return f"trial_{t.trial_id}"


def baseline(setup: Setup) -> dict[str, Any]:
    """The base entry (with the overrides) trained like a trial: what the search must beat."""
    return train_seeds(setup, {**setup.base, **setup.overrides}, Path(setup.output) / "default")


# ------------------------------------------------------------------------- the search
def check_same_search(setup: Setup, args: argparse.Namespace) -> None:
    """Record the settings of a new search in ``<output>/settings.json``; refuse to continue a
    search there with other settings (its trials, runs and scheduler would not match)."""
    from dataclasses import asdict

    settings = {**asdict(setup), "seeds": list(setup.seeds), "trials": args.trials, "grace": args.grace}
    settings.update(reduction=args.reduction, search_seed=args.search_seed, cpus_per_trial=args.cpus_per_trial)
    path = Path(setup.output) / "settings.json"
    if path.is_file():
        old = json.loads(path.read_text())
        diff = sorted(k for k in set(old) | set(settings) if old.get(k) != settings.get(k))
        if diff:
            raise UsageError(
                f"{setup.output} holds a search with other settings ({', '.join(diff)}): use another --output"
            )
        return
    atomic_write_json(path, settings)


def search(setup: Setup, args: argparse.Namespace):
    """Run (or continue) the search; returns Ray Tune's results."""
    import optuna
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.optuna import OptunaSearch

    space = SPACES[setup.algo][0]
    trainable = tune.with_resources(tune.with_parameters(trial, setup=setup), {"cpu": args.cpus_per_trial})
    path = Path(setup.output) / "search"
    if tune.Tuner.can_restore(str(path)):
        print(f"{PROG}: continuing the search in {path}", flush=True)
        tuner = tune.Tuner.restore(str(path), trainable, resume_unfinished=True, restart_errored=True)
        return tuner.fit()
    sampler = optuna.samplers.TPESampler(n_startup_trials=max(2, args.trials // 3), seed=args.search_seed)
    searcher = OptunaSearch(
        space=functools.partial(space, residual=setup.residual),
        metric=METRIC,
        mode="max",
        sampler=sampler,
        seed=args.search_seed,
    )
    scheduler = ASHAScheduler(
        time_attr=TIME_ATTR,
        max_t=setup.timesteps,
        grace_period=args.grace or setup.eval_freq,
        reduction_factor=args.reduction,
    )
    tuner = tune.Tuner(
        trainable,
        tune_config=tune.TuneConfig(
            metric=METRIC,
            mode="max",
            search_alg=searcher,
            scheduler=scheduler,
            num_samples=args.trials,
            trial_dirname_creator=trial_dirname,
        ),
        run_config=tune.RunConfig(
            name="search",
            storage_path=str(path.parent),
            failure_config=tune.FailureConfig(max_failures=3),
            verbose=1,
        ),
    )
    return tuner.fit()


def summarize(results, setup: Setup) -> dict[str, Any]:
    """Every trial (id, status, steps reached, objective, values) and the best that reached the budget."""
    trials = []
    for r in results:
        metrics = r.metrics or {}
        trials.append(
            {
                "trial_id": metrics.get("trial_id"),
                "num_timesteps": metrics.get(TIME_ATTR),
                "mean_reward": metrics.get(METRIC),
                "error": None if r.error is None else str(r.error).strip().splitlines()[0],
                "params": r.config,
            }
        )
    complete = [t for t in trials if t["error"] is None and (t["num_timesteps"] or 0) >= setup.timesteps]
    if not complete:
        raise UsageError(f"no trial reached {setup.timesteps} steps; see {Path(setup.output) / 'search'}")
    return {"trials": trials, "best": max(complete, key=lambda t: t["mean_reward"])}


def confirm(args, setup: Setup, tuned_file: Path) -> dict[str, Any]:
    """The shipped and the tuned entry trained again on ``--confirm-seeds``: one ``legged-sweep``
    grid for each, run together."""
    from legged_envs.train import runs, sweep

    grids = {}
    for label, extra in (("default", []), ("tuned", ["--hyperparams", str(tuned_file)])):
        out = Path(setup.output) / "confirm" / label
        argv = [*args.overrides, "--env", setup.env_id, "--algo", setup.algo, *extra]
        argv += ["--residual" if setup.residual else "--scratch", "--timesteps", str(setup.timesteps)]
        argv += ["--eval-freq", str(setup.eval_freq), "--eval-episodes", str(setup.eval_episodes)]
        argv += ["--output", str(out), "--seeds", *map(str, args.confirm_seeds)]
        grids[label] = sweep.grid(sweep.build_parser().parse_args(argv), out)
    specs = [spec for grid in grids.values() for spec in grid]
    _, failures = sweep.run_grid(specs, RayExecutor(cpus=args.cpus_per_trial, fresh_worker=True))
    if failures:
        raise UsageError(f"confirmation runs failed: {failures[0]}")
    result = {}
    for label, grid in grids.items():
        finals = {s.name: float(runs.read_evaluations(s.run_dir)[-1]["mean_reward"]) for s in grid}
        result[label] = {"per_seed": finals, "mean": float(np.mean(list(finals.values())))}
    return result


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Hyperparameter search for legged-train on Ray Tune (Optuna's TPE proposes, ASHA stops poor "
        "trials early); writes the best entry in the RL Zoo's format.",
        formatter_class=DefaultsHelpFormatter,
    )
    p.add_argument("overrides", nargs="*", default=[], metavar="key=value", help="fixed hyperparameters")
    p.add_argument("--env", required=True, help=f"environment id ({', '.join(legged_envs.ENV_IDS)})")
    p.add_argument("--algo", required=True, choices=sorted(SPACES), help="algorithm (its search space)")
    p.add_argument("--residual", action="store_true", help="tune the residual runs (key <env id>-residual)")
    p.add_argument("--hyperparams", metavar="FILE", help="base entries (default: the shipped file of --algo)")
    p.add_argument("--trials", type=int, default=12, help="trials Optuna proposes")
    p.add_argument("--timesteps", type=int, required=True, help="the budget of every seed of a trial")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="seeds every trial trains (a list)")
    p.add_argument("--eval-freq", type=int, default=10_000, help="steps between reports (and evaluations)")
    p.add_argument("--eval-episodes", type=int, default=5, help="episodes per evaluation")
    p.add_argument("--grace", type=int, default=None, help="steps before ASHA stops a trial (default: eval-freq)")
    p.add_argument("--reduction", type=float, default=2.0, help="ASHA's reduction factor")
    p.add_argument("--search-seed", type=int, default=0, help="seed of Optuna's sampler")
    p.add_argument("--confirm-seeds", type=int, nargs="*", default=[], help="seeds to train best and default on")
    p.add_argument("--output", required=True, metavar="DIR", help="search directory (shared storage on a cluster)")
    p.add_argument("--write", metavar="FILE", help="Zoo file to put the best entry in (default: <output>/<algo>.yml)")
    p.add_argument("--address", help="Ray cluster address HOST:PORT (none: RAY_ADDRESS, else a local Ray)")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (none: all)")
    p.add_argument("--cpus-per-trial", type=int, default=1, help="CPUs (and torch threads) per trial")
    return p


def make_setup(args: argparse.Namespace) -> Setup:
    from legged_envs.train.hyperparams import default_hyperparams_file, hyperparams_entry, parse_key_value

    if args.env not in legged_envs.ENV_IDS:
        raise UsageError(f"unknown env id {args.env!r}; available: {', '.join(legged_envs.ENV_IDS)}")
    for name in ("trials", "timesteps", "eval_freq", "eval_episodes", "cpus_per_trial"):
        if getattr(args, name) < 1:
            raise UsageError(f"--{name.replace('_', '-')} must be a positive integer, got {getattr(args, name)}")
    if args.eval_freq > args.timesteps:
        raise UsageError(f"--eval-freq ({args.eval_freq}) must not exceed --timesteps ({args.timesteps})")
    if args.reduction <= 1:
        raise UsageError(f"--reduction must exceed 1, got {args.reduction}")
    path = Path(args.hyperparams) if args.hyperparams else default_hyperparams_file(args.algo)
    base, _ = hyperparams_entry(path, args.env, args.residual, allow_default=True)
    return Setup(
        env_id=args.env,
        algo=args.algo,
        residual=args.residual,
        seeds=tuple(args.seeds),
        timesteps=args.timesteps,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        threads=args.cpus_per_trial,
        output=str(Path(args.output).resolve()),
        base={**base, "n_timesteps": args.timesteps},
        overrides=dict(parse_key_value(item, "override") for item in args.overrides),
    )


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    command = shlex.join([PROG, *argv])
    try:
        require_train_extra(PROG)
        require_cluster_extra("ray", "optuna", "pyarrow")  # pyarrow: what ray[tune] adds to Ray
        setup = make_setup(args)
        check_same_search(setup, args)
        connect(args.address, num_cpus=args.num_cpus)
        t0 = time.time()
        summary = summarize(search(setup, args), setup)
        print(f"{PROG}: training the shipped entry on seeds {list(setup.seeds)} (the baseline)", flush=True)
        (default,) = RayExecutor(cpus=args.cpus_per_trial, fresh_worker=True).map(baseline, [setup])
        best = summary["best"]
        entry = tuned_entry(setup.algo, best["params"], setup.base, setup.overrides)
        write = Path(args.write) if args.write else Path(setup.output) / f"{setup.algo}.yml"
        comments = [
            f"{setup.key}: {command}",
            f"objective (mean evaluation return after {setup.timesteps} steps, seeds {list(setup.seeds)}, "
            f"episodes {setup.eval_episodes}): {best['mean_reward']:.2f}; the shipped entry: {default['mean']:.2f} "
            f"(best of {len(summary['trials'])} trials)",
        ]
        write_entry(write, setup.key, entry_block(setup.key, entry, comments))
        confirmed = confirm(args, setup, write) if args.confirm_seeds else None
    except UsageError as exc:
        return report(PROG, exc)
    record = {
        "command": command,
        "key": setup.key,
        "objective": {"tuned": best["mean_reward"], "default": default["mean"]},
        "default": default,
        "confirm": confirmed,
        "entry": entry,
        "written_to": str(write),
        "wall_seconds": round(time.time() - t0, 1),
        **summary,
    }
    atomic_write_json(Path(setup.output) / "tune.json", record)
    print(
        f"{PROG}: best of {len(summary['trials'])} trials: {best['mean_reward']:.2f} against the shipped entry's "
        f"{default['mean']:.2f} (mean evaluation return after {setup.timesteps} steps) -> {write} [{setup.key}]"
    )
    if confirmed:
        print(
            f"{PROG}: on seeds {args.confirm_seeds}: tuned {confirmed['tuned']['mean']:.2f}, "
            f"shipped {confirmed['default']['mean']:.2f}"
        )
    print(f"{PROG}: {record['wall_seconds']} s wall time; every trial in {Path(setup.output) / 'tune.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
