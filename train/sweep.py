"""legged-sweep: a grid of ``legged-train`` runs as Ray tasks, on this machine or on a Ray cluster.

Examples::

    legged-sweep --env RaibertHopper-v0 QuadTrot-v0 --algo ppo --scratch --residual --seeds 0 1 2 \\
        --timesteps 100000 --output results/sweep
    legged-sweep --address HEAD:6379 --env RabbitRun-v0 --algo ppo sac --residual --seeds 0 1 \\
        --timesteps 300000 --output /shared/sweep --benchmark

The grid is every ``--env`` x ``--algo`` x variant x ``--seeds``; the variants are ``--scratch``
(plain, the default), ``--residual`` (a residual on the expert), ``--bc-init`` (plain, initialized
by behaviour cloning of the expert) and ``--residual-bc`` (both). Hyperparameter overrides
(``key=value``, ``--set``, ``--hyperparams FILE``) apply to every run, as in ``legged-train``
(a list option takes every word after it: put ``key=value`` before list options, or use ``--set``).

Each run is one ``legged-train`` run in ``<output>/runs/<env>-<algo>-<variant>-seed<N>/``, in
exactly its format (so ``load_run``, ``legged-train --resume`` and ``legged-benchmark`` read it),
with its output in ``<output>/logs/<run>.log``: the grid's :class:`RunSpec` carries the run's
:class:`~legged_envs.train.config.RunSettings` (its :class:`~legged_envs.train.config.RunConfig` resolved and checked
once, before anything starts) and the ``legged-train`` command line that stands for it in the
run's ``command.txt``; a task trains it with :func:`legged_envs.train.train.run` (or
:func:`legged_envs.train.train.resume`), no command line in between. Runs are Ray tasks of ``--cpus-per-run``
CPUs (one by default, one torch thread per CPU), started on a local Ray over this machine's cores, or
on the cluster at ``--address`` (or ``RAY_ADDRESS``); ``--serial`` runs them one after another in
this process, without Ray. ``--output`` must be on storage every node reads and writes (a shared
file system): a run's checkpoints are what lets another node take it over.

Faults: a run whose worker process dies (``kill -9``, out of memory) or whose node is removed is
started again by Ray (``--max-retries``, default 3), and the new attempt resumes from the run's
last checkpoint. Rerunning the same command skips finished runs and resumes unfinished ones.
Each run's ``manifest.json`` records where its last attempt ran (``ray_node_id``, ``host``,
``pid``), ``attempts`` (how many over all sweeps) and ``placements`` (where each attempt ran, and
when it started). A line is printed per finished
run; with ``ray[default]`` installed the Ray dashboard shows the tasks too.

``--benchmark`` ends with ``legged-benchmark`` over the runs in ``<output>/benchmark``, its
episodes as Ray tasks as well (the same numbers as one after another).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import socket
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import legged_envs
from legged_envs.train.cluster import RayExecutor, SerialExecutor, connect
from legged_envs.train.config import RunConfig, RunSettings
from legged_envs.train.usage import DefaultsHelpFormatter, UsageError, report, require_train_extra

PROG = "legged-sweep"
#: variant (the run name's part) -> (the legged-sweep flag that selects it, its legged-train flags)
VARIANTS = {
    "scratch": ("scratch", ()),
    "residual": ("residual", ("--residual",)),
    "bc": ("bc_init", ("--bc-init",)),
    "residual-bc": ("residual_bc", ("--residual", "--bc-init")),
}
TRAIN_PROG = "legged-train"


@dataclass(frozen=True)
class RunSpec:
    """One run of the grid: where it lives, what it is (``settings``, resolved as :attr:`config`)
    and ``command``, the ``legged-train`` command line recorded for it (its ``command.txt``, the log)."""

    name: str
    run_dir: str
    log: str
    timesteps: int
    threads: int
    settings: RunSettings
    command: str

    @property
    def config(self) -> RunConfig:
        """The run's config, resolved once (:class:`UsageError` for a bad input); it travels with
        the spec to the Ray task that trains it. (Not a ``functools.cached_property``: Python
        3.11's holds a lock, which cannot be pickled with the class, as ``python -m legged_envs.train.sweep``
        ships it.)"""
        config = self.__dict__.get("_config")
        if config is None:
            config = self.settings.resolve()
            object.__setattr__(self, "_config", config)  # a cache, not a field: frozen all the same
        return config


class RunFailed(Exception):
    """A run ended with an error (reported by name, with its log); the others go on."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Run a grid of legged-train runs as Ray tasks, locally or on a Ray cluster.",
        epilog="Hyperparameter overrides: positional key=value or --set key=value (values parsed as YAML).",
        formatter_class=DefaultsHelpFormatter,
    )
    p.add_argument("overrides", nargs="*", default=[], metavar="key=value", help="hyperparameter overrides")
    p.add_argument("--env", nargs="+", help=f"environment ids ({', '.join(legged_envs.ENV_IDS)})")
    p.add_argument("--algo", nargs="+", help="algorithms (ppo, sac, td3, tqc)")
    p.add_argument(
        "--grid",
        metavar="FILE",
        help="a YAML grid of cells (env, algo, variant, seeds, timesteps, ...), e.g. train/studies/learning.yml, "
        "instead of --env/--algo/variants/--seeds/--timesteps",
    )
    p.add_argument("--scratch", action="store_true", help="variant: plain training (the default variant)")
    p.add_argument("--residual", action="store_true", help="variant: a residual on the expert's action")
    p.add_argument("--bc-init", action="store_true", help="variant: plain, initialized by behaviour cloning")
    p.add_argument("--residual-bc", action="store_true", help="variant: residual, initialized by behaviour cloning")
    p.add_argument("--seeds", type=int, nargs="+", default=[0], help="seeds (a list)")
    p.add_argument("--timesteps", type=int, help="environment steps per run")
    p.add_argument("--env-kwargs", nargs="+", default=[], metavar="key=value", help="environment keywords")
    p.add_argument("--set", action="append", default=[], metavar="key=value", help="hyperparameter override")
    p.add_argument("--hyperparams", metavar="FILE", help="YAML file in the RL Zoo's format")
    p.add_argument("--residual-scale", type=float, default=None, help="residual scale of the residual variants")
    p.add_argument("--n-envs", type=int, default=None, help="environments per run (default: n_envs of the entry)")
    p.add_argument("--eval-freq", type=int, default=10_000, help="evaluate every N steps (0: never)")
    p.add_argument("--eval-episodes", type=int, default=5, help="episodes per evaluation")
    p.add_argument("--save-freq", type=int, default=50_000, help="checkpoint every N steps (what a retry resumes)")
    p.add_argument("--output", required=True, metavar="DIR", help="sweep directory (shared storage on a cluster)")
    p.add_argument("--address", help="Ray cluster address HOST:PORT (none: RAY_ADDRESS, else a local Ray)")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (none: all)")
    p.add_argument("--cpus-per-run", type=int, default=1, help="CPUs (and torch threads) per run")
    p.add_argument("--max-retries", type=int, default=3, help="restarts of a run whose worker or node died")
    p.add_argument("--serial", action="store_true", help="run one after another in this process, without Ray")
    p.add_argument("--benchmark", action="store_true", help="end with legged-benchmark over the runs")
    p.add_argument("--benchmark-args", default="", help="more legged-benchmark arguments, e.g. '--episodes 2'")
    return p


def run_name(env_id: str, algo: str, variant: str, seed: int) -> str:
    """The name of a run of the grid (its directory in ``<output>/runs``)."""
    return f"{env_id}-{algo.lower()}-{variant}-seed{seed}"


def grid(args: argparse.Namespace, output: Path) -> list[RunSpec]:
    """The runs of the command line, in the order env, algo, variant, seed (with ``--grid``: the
    file's cells in their order, each expanded so)."""
    if args.grid is not None:
        return [spec for cell in grid_cells(args) for spec in grid(cell, output)]
    check_grid_args(args)
    variants = [v for v, (flag, _) in VARIANTS.items() if getattr(args, flag)] or ["scratch"]
    hyperparams = None if args.hyperparams is None else str(Path(args.hyperparams).resolve())
    shared = {
        "env_kwargs": tuple(args.env_kwargs),
        "hyperparams": hyperparams,
        "overrides": (*args.overrides, *args.set),
        "n_envs": args.n_envs,
        "timesteps": args.timesteps,
        "eval_freq": args.eval_freq,
        "eval_episodes": args.eval_episodes,
        "save_freq": args.save_freq,
    }
    common = command_flags(args, hyperparams)
    tag = getattr(args, "tag", None)
    runs = []
    for env_id in args.env:
        for algo in args.algo:
            for variant in variants:
                flags = list(VARIANTS[variant][1])
                residual = "--residual" in flags
                if args.residual_scale is not None and residual:
                    flags += ["--residual-scale", str(args.residual_scale)]
                for seed in args.seeds:
                    name = run_name(env_id, algo, f"{variant}-{tag}" if tag else variant, seed)
                    settings = RunSettings(
                        env=env_id,
                        algo=algo,
                        residual=residual,
                        residual_scale=args.residual_scale if residual else None,
                        bc_init="--bc-init" in flags,
                        seed=seed,
                        **shared,
                    )
                    words = ["--env", env_id, "--algo", algo, "--seed", str(seed), *flags, *common]
                    runs.append(run_spec(name, output, settings, words, args.cpus_per_run))
    return runs


def check_grid_args(args: argparse.Namespace) -> None:
    """One line for the first thing wrong with a command line's grid (ids, algorithms, sizes, seeds)."""
    from legged_envs.train.hyperparams import algorithms

    missing = [f"--{name}" for name in ("env", "algo", "timesteps") if getattr(args, name) is None]
    if missing:
        raise UsageError(f"{', '.join(missing)} required (or --grid FILE)")
    for given, known, what in ((args.env, legged_envs.ENV_IDS, "env id"), (args.algo, algorithms(), "algorithm")):
        unknown = [v for v in given if v.lower() not in [k.lower() for k in known]]
        if unknown:
            hint = "; put key=value overrides before list options, or use --set" if "=" in unknown[0] else ""
            raise UsageError(f"unknown {what}(s) {', '.join(unknown)}; available: {', '.join(known)}{hint}")
    for name in ("timesteps", "cpus_per_run"):
        if getattr(args, name) < 1:
            raise UsageError(f"--{name.replace('_', '-')} must be a positive integer, got {getattr(args, name)}")
    if args.max_retries < 0:
        raise UsageError(f"--max-retries must be >= 0, got {args.max_retries}")
    if len(set(args.seeds)) != len(args.seeds):
        raise UsageError(f"--seeds has repeated seeds: {args.seeds}")


def run_spec(name: str, output: Path, settings: RunSettings, words: list[str], threads: int) -> RunSpec:
    """The sweep's run ``name`` under ``output``: its folder, log and ``legged-train`` command."""
    run_dir = str(output / "runs" / name)
    return RunSpec(
        name=name,
        run_dir=run_dir,
        log=str(output / "logs" / f"{name}.log"),
        timesteps=settings.timesteps,
        threads=threads,
        settings=settings,
        command=shlex.join([TRAIN_PROG, *words, "--output", run_dir]),
    )


def command_flags(args: argparse.Namespace, hyperparams: str | None) -> list[str]:
    """The ``legged-train`` flags every run of the grid shares, as its command line has them."""
    common = ["--timesteps", str(args.timesteps), "--eval-freq", str(args.eval_freq)]
    common += ["--eval-episodes", str(args.eval_episodes), "--save-freq", str(args.save_freq)]
    common += ["--threads", str(args.cpus_per_run), "--no-progress-bar"]
    if args.env_kwargs:
        common += ["--env-kwargs", *args.env_kwargs]
    if hyperparams is not None:
        common += ["--hyperparams", hyperparams]
    if args.n_envs is not None:
        common += ["--n-envs", str(args.n_envs)]
    for item in [*args.overrides, *args.set]:
        common += ["--set", item]
    return common


#: what a cell of a ``--grid`` file may set (the legged-sweep options of the same names)
CELL_KEYS = {"env", "algo", "variant", "seeds", "timesteps", "hyperparams", "eval_freq", "eval_episodes", "save_freq"}
CELL_KEYS |= {"set", "env_kwargs", "tag"}  # the cell's own overrides, and a tag in its runs' names for them
#: what the whole file may set for every cell
GRID_KEYS = {"cells", "env_kwargs", "set"}


def key_values(mapping: dict[str, Any] | None) -> list[str]:
    """A grid file's mapping as ``key=value`` options, each value as JSON (read back as YAML)."""
    return [f"{k}={json.dumps(v)}" for k, v in (mapping or {}).items()]


def grid_cells(args: argparse.Namespace) -> list[argparse.Namespace]:
    """The cells of ``args.grid``, each as the arguments of one ``legged-sweep`` command line.

    The file is YAML: ``env_kwargs`` and ``set`` (``key: value`` mappings for every run) and
    ``cells``, a list of mappings with ``env``, ``algo`` and ``variant`` (one each), ``seeds``,
    ``timesteps`` and optionally ``hyperparams`` (a file, relative to the grid file),
    ``eval_freq``, ``eval_episodes``, ``save_freq``, its own ``set`` and ``env_kwargs`` (over the
    file's) and a ``tag`` for its runs' names; the rest comes from the command line. Values are
    passed on as JSON, which the ``key=value`` options read as YAML (``null``: None)."""
    from legged_envs.train.hyperparams import load_yaml_file

    if any(getattr(args, name) for name in ("env", "algo", "timesteps", *(f for f, _ in VARIANTS.values()))):
        raise UsageError("--grid takes the envs, algorithms, variants and budgets from its file: give none of them")
    path = Path(args.grid)
    data = load_yaml_file(path, "grid file")
    if not isinstance(data, dict) or not isinstance(data.get("cells"), list) or set(data) - GRID_KEYS:
        raise UsageError(f"grid file {str(path)!r} must be a mapping of {sorted(GRID_KEYS)} with a list of cells")
    shared = key_values(data.get("set"))
    env_kwargs = [*args.env_kwargs, *key_values(data.get("env_kwargs"))]
    cells = []
    for i, cell in enumerate(data["cells"]):
        if not isinstance(cell, dict) or set(cell) - CELL_KEYS or not {"env", "algo", "variant"} <= set(cell):
            raise UsageError(f"cell {i} of {str(path)!r} must set env, algo, variant (of {sorted(CELL_KEYS)})")
        if cell["variant"] not in VARIANTS:
            raise UsageError(f"cell {i} of {str(path)!r}: unknown variant {cell['variant']!r}; one of {list(VARIANTS)}")
        one = argparse.Namespace(**vars(args))
        one.grid, one.env, one.algo = None, [cell["env"]], [cell["algo"]]
        for flag, _ in VARIANTS.values():
            setattr(one, flag, flag == VARIANTS[cell["variant"]][0])
        one.seeds = list(cell.get("seeds", args.seeds))
        one.timesteps = cell.get("timesteps")
        hyperparams = cell.get("hyperparams")
        one.hyperparams = args.hyperparams if hyperparams is None else str(path.parent / hyperparams)
        for name in ("eval_freq", "eval_episodes", "save_freq"):
            setattr(one, name, cell.get(name, getattr(args, name)))
        own = key_values(cell.get("set"))
        one.set, one.tag = [*shared, *own, *args.set], cell.get("tag")
        one.env_kwargs = [*env_kwargs, *key_values(cell.get("env_kwargs"))]
        cells.append(one)
    return cells


def check_spec(spec: RunSpec) -> None:
    """Every input of the run checked before anything starts (its config resolved); a run already
    in its directory must be this very run (resuming keeps a run's own config, whatever the
    command line says)."""
    from legged_envs.train import runs

    cfg = spec.config.to_dict()
    runs.check_not_in_use(spec.run_dir)
    if runs.is_run_dir(spec.run_dir):
        diff = runs.config_difference(runs.read_config(spec.run_dir), cfg)
        if diff:
            raise UsageError(
                f"{spec.run_dir} holds a different run (differs in {', '.join(diff)}): use another --output"
            )


def where_it_runs() -> dict[str, Any]:
    """The node (Ray's id, None outside Ray), host name and process of the calling worker."""
    node_id = None
    with contextlib.suppress(ImportError):
        import ray

        if ray.is_initialized():
            node_id = ray.get_runtime_context().get_node_id()
    return {"ray_node_id": node_id, "host": socket.gethostname(), "pid": os.getpid()}


def train_run(spec: RunSpec) -> dict[str, Any]:
    """Train one run to ``spec.timesteps`` (a Ray task, or called directly): start it, resume it from
    its last checkpoint, or leave it if finished. Returns its manifest."""
    from legged_envs.train import runs
    from legged_envs.train import train as legged_train

    state = runs.run_state(spec.run_dir, spec.timesteps)
    if state == "finished":
        return runs.read_manifest(spec.run_dir)
    previous = runs.read_manifest(spec.run_dir)
    where = where_it_runs()
    placements = [*previous.get("placements", []), {**where, "started": time.time()}]
    fields = {**where, "attempts": len(placements), "placements": placements}
    if state == "resumable":
        words = ["--resume", spec.run_dir, "--timesteps", str(spec.timesteps)]
        command = shlex.join([TRAIN_PROG, *words, "--threads", str(spec.threads), "--no-progress-bar"])
    else:
        command = spec.command
    options = legged_train.TrainOptions(
        command=command, threads=spec.threads, progress_bar=False, manifest_fields=fields
    )
    Path(spec.log).parent.mkdir(parents=True, exist_ok=True)
    with open(spec.log, "a") as log, contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        where = f"{fields['host']} (node {fields['ray_node_id']}, pid {fields['pid']})"
        print(f"== attempt {fields['attempts']} on {where}")
        print(f"$ {command}", flush=True)
        try:
            if state == "resumable":
                code = legged_train.resume(spec.run_dir, spec.timesteps, options)
            else:
                code = _train_new(spec, options)
        except Exception as exc:
            traceback.print_exc()
            raise RunFailed(f"{spec.name}: {type(exc).__name__}: {exc} (log: {spec.log})") from None
    if code != 0:
        raise RunFailed(f"{spec.name}: legged-train exited with {code} (log: {spec.log})")
    return runs.read_manifest(spec.run_dir)


def _train_new(spec: RunSpec, options) -> int:
    """:func:`legged_envs.train.train.run` of the spec's config, in its directory; a config that does not
    resolve is reported as ``legged-train`` reports it (one line, exit code 2)."""
    from legged_envs.train import train as legged_train

    try:
        require_train_extra(legged_train.PROG)
        config = spec.config
    except UsageError as exc:
        return report(legged_train.PROG, exc)
    return legged_train.run(config, spec.run_dir, options)


def progress_line(done: int, total: int, spec: RunSpec, manifest: dict[str, Any]) -> str:
    summary = manifest.get("summary") or {}
    best = summary.get("best_mean_reward")
    node = manifest.get("ray_node_id")
    return (
        f"{PROG}: [{done}/{total}] {spec.name} finished at {manifest.get('num_timesteps')} steps, "
        f"{summary.get('steps_per_second')} steps/s, best eval {'n/a' if best is None else f'{best:.1f}'}; "
        f"on {manifest.get('host')}{'' if node is None else f' (node {node[:8]})'}, "
        f"attempts {manifest.get('attempts')}"
    )


def run_grid(specs: list[RunSpec], executor) -> tuple[list[RunSpec], list[str]]:
    """Train the runs that are not finished; print a line per finished run. Returns the runs
    trained and the failures' lines."""
    from legged_envs.train import runs

    todo = []
    for spec in specs:
        if runs.run_state(spec.run_dir, spec.timesteps) == "finished":
            print(f"{PROG}: {spec.name} already finished, skipped", flush=True)
        else:
            todo.append(spec)
    failures = []
    for done, (i, manifest, error) in enumerate(executor.unordered(train_run, todo), start=1):
        if error is None:
            print(progress_line(done, len(todo), todo[i], manifest), flush=True)
        else:
            text = str(error) if isinstance(error, RunFailed) else f"{todo[i].name}: {type(error).__name__}: {error}"
            failures.append(" ".join(text.split()))
            print(f"{PROG}: [{done}/{len(todo)}] FAILED {failures[-1]}", flush=True)
    return todo, failures


def run_benchmark(args: argparse.Namespace, specs: list[RunSpec], output: Path) -> int:
    """``legged-benchmark`` over the runs, its episodes as Ray tasks too unless ``--serial``."""
    from legged_envs.train import benchmark

    argv = ["--env", *args.env, "--runs", *(s.run_dir for s in specs), "--output", str(output / "benchmark")]
    argv += [] if args.serial else ["--ray"]  # the Ray this sweep is connected to
    return int(benchmark.main([*argv, *shlex.split(args.benchmark_args)]) or 0)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # argparse has printed its message
        return int(exc.code or 0)
    output = Path(args.output).resolve()
    try:
        require_train_extra(PROG)
        specs = grid(args, output)
        for spec in specs:
            check_spec(spec)
        if args.serial:
            if args.address or args.num_cpus is not None:
                raise UsageError("--serial runs in this process: it takes neither --address nor --num-cpus")
            executor = SerialExecutor()
        else:
            connect(args.address, num_cpus=args.num_cpus)
            executor = RayExecutor(cpus=args.cpus_per_run, max_retries=args.max_retries, fresh_worker=True)
    except UsageError as exc:
        return report(PROG, exc)
    output.mkdir(parents=True, exist_ok=True)
    with open(output / "command.txt", "a") as f:
        f.write(shlex.join([PROG, *argv]) + "\n")
    print(f"{PROG}: {len(specs)} runs ({executor.name}) -> {output / 'runs'}", flush=True)
    t0 = time.time()
    todo, failures = run_grid(specs, executor)
    wall = time.time() - t0
    print(
        f"{PROG}: {len(specs)} runs: {len(todo) - len(failures)} trained, {len(specs) - len(todo)} already "
        f"finished, {len(failures)} failed; {wall:.1f} s wall time",
        flush=True,
    )
    if failures:
        for line in failures:
            print(f"{PROG}: failed: {line}", file=sys.stderr)
        return 1
    if args.benchmark:
        return run_benchmark(args, specs, output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
