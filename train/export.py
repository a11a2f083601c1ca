"""The compact, committed form of finished run directories (what ``reports/study/runs/`` holds)::

    python -m legged_envs.train.export results/study/runs --into reports/study/runs

A run is exported once it is finished: its ``config.yml``, ``command.txt``, ``manifest.json``,
``evaluations.json``, the Monitor CSVs, the evaluations also as SB3's ``evaluations.npz`` (the
``EvalCallback`` format the RL Zoo's plotting scripts read: ``timesteps``, ``results`` and
``ep_lengths``, one row per evaluation), the suite's own TensorBoard scalars as ``scalars.json``
(each reward term, the tracking error, the endings' shares and the rollout means, as
``{tag: [[step, value], ...]}``: :data:`SCALAR_PREFIXES`), and the ``best/`` and ``final/`` models
with their normalization statistics — no checkpoints, replay buffers, demonstrations or
TensorBoard event files.
The models keep every parameter but not the optimizers' running moments (the Adam state is
emptied: half a SAC model's size), and an off-policy model's critics (``critic.*`` and
``critic_target.*`` of SAC/TQC, two fifths of its parameters) are stored in float16: they load with
:func:`legged_envs.train.runs.load_run` and act exactly as trained (the actor and the normalization are
untouched); training on from them restarts the moments from critics rounded to float16 (relative
error below 1e-3). That keeps the study's runs (the grid of ``train/studies/learning.yml``) within its 40 MB
budget. Absolute paths in the text files become relative to the checkout that ran them, and the machine's
host name and process ids are dropped.
A run already exported (same ``manifest.json``) is skipped, so the command can be rerun at will.

The study's pretrained agents load in one line: :func:`load_pretrained` picks, of the exported
runs of an env id and method, the one with the best final evaluation::

    from legged_envs.train.export import load_pretrained

    model, venv = load_pretrained("RaibertHopper-v0", "ppo_residual")  # reports/study/runs
"""

from __future__ import annotations

import argparse
import io
import json
import re
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np

from legged_envs.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from legged_envs.train import runs
from legged_envs.train.usage import UsageError, report

PROG = "legged_envs.train.export"
#: an absolute path up to the checkout's results/ or train/ folder (what becomes relative)
CHECKOUT_PREFIX = re.compile(r"/[^\s'\"]*?/(?=(results|train|reports)/)")
#: manifest fields that name the machine
MACHINE_FIELDS = ("host", "pid")
#: the TensorBoard tags kept in ``scalars.json`` (the suite's own tags, written by
#: :class:`legged_envs.train.callbacks.InfoLogger`, and SB3's rollout means)
SCALAR_PREFIXES = ("reward/", "tracking/", "termination/", "episodes/", "rollout/")
SCALARS_FILE = "scalars.json"


def relative(text: str) -> str:
    return CHECKOUT_PREFIX.sub("", text)


def without_machine(manifest: dict) -> dict:
    out = {k: v for k, v in manifest.items() if k not in MACHINE_FIELDS}
    if "placements" in out:
        out["placements"] = [{k: v for k, v in p.items() if k not in MACHINE_FIELDS} for p in out["placements"]]
    return out


#: the parameter groups of an off-policy model's ``policy.pth`` stored in float16
HALF_PRECISION_GROUPS = ("critic.", "critic_target.")


def critics_in_half(policy_pth: bytes) -> bytes:
    """``policy.pth`` with the float32 tensors of :data:`HALF_PRECISION_GROUPS` as float16 (PPO's
    state dict has no such group and comes back unchanged, byte for byte)."""
    import torch as th

    state = th.load(io.BytesIO(policy_pth), map_location="cpu", weights_only=True)
    names = [k for k, v in state.items() if k.startswith(HALF_PRECISION_GROUPS) and v.dtype == th.float32]
    if not names:
        return policy_pth
    for name in names:
        state[name] = state[name].half()
    packed = io.BytesIO()
    th.save(state, packed)
    return packed.getvalue()


def strip_optimizer_state(model_zip: Path, dest: Path) -> None:
    """``model_zip`` copied to ``dest`` with each optimizer's ``state`` (Adam's moments) emptied, the
    critics in float16 (:func:`critics_in_half`) and the machine's paths in SB3's ``data`` (the
    TensorBoard folder) made relative to the checkout."""
    import torch as th

    buffer = io.BytesIO()
    with zipfile.ZipFile(model_zip) as src, zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as out:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "policy.pth":
                data = critics_in_half(data)
            elif item.filename.endswith("optimizer.pth"):
                state = th.load(io.BytesIO(data), map_location="cpu", weights_only=True)
                state["state"] = {}
                packed = io.BytesIO()
                th.save(state, packed)
                data = packed.getvalue()
            elif item.filename == "data":
                data = relative(data.decode()).encode()
            out.writestr(item, data)
    atomic_write_bytes(dest, lambda f: f.write(buffer.getvalue()))


def copy_model_dir(src: Path, dest: Path) -> None:
    dest.mkdir(parents=True, exist_ok=True)
    for path in sorted(src.iterdir()):
        if path.name == runs.MODEL_FILE:
            strip_optimizer_state(path, dest / path.name)
        elif path.name in (runs.VECNORMALIZE_FILE, runs.META_FILE):
            shutil.copyfile(path, dest / path.name)


def evaluations_npz(run_dir: Path, dest: Path) -> None:
    """SB3's ``evaluations.npz`` from the evaluation Monitor rows (``eval_episodes`` per evaluation)."""
    import pandas as pd

    evaluations = runs.read_evaluations(run_dir)
    csv = runs.eval_monitor_file(run_dir)
    if not evaluations or csv is None:
        return
    per = int(runs.read_config(run_dir)["eval_episodes"])
    frame = pd.read_csv(csv, skiprows=1)
    n = min(len(evaluations), len(frame) // per)
    results = frame["r"].to_numpy()[: n * per].reshape(n, per)
    lengths = frame["l"].to_numpy()[: n * per].reshape(n, per)
    timesteps = np.array([e["num_timesteps"] for e in evaluations[:n]])
    atomic_write_bytes(dest, lambda f: np.savez(f, timesteps=timesteps, results=results, ep_lengths=lengths))


def tensorboard_scalars(tb_dir: Path) -> dict[str, list[list[float]]]:
    """``{tag: [[step, value], ...]}`` of the :data:`SCALAR_PREFIXES` tags in every event file under
    ``tb_dir`` (a resumed run has one folder per start; their steps continue), steps ascending and
    each step once (a step logged again after a resume keeps its last value)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out: dict[str, dict[int, float]] = {}
    for events in sorted(tb_dir.rglob("events.out.tfevents.*")):
        accumulator = EventAccumulator(str(events), size_guidance={"scalars": 0})
        accumulator.Reload()
        for tag in accumulator.Tags()["scalars"]:
            if tag.startswith(SCALAR_PREFIXES):
                out.setdefault(tag, {}).update({e.step: float(e.value) for e in accumulator.Scalars(tag)})
    return {tag: [[step, value] for step, value in sorted(points.items())] for tag, points in sorted(out.items())}


def export_run(run_dir: Path, dest: Path) -> None:
    files, out = runs.RunFiles(run_dir), runs.RunFiles(dest)
    dest.mkdir(parents=True, exist_ok=True)
    for src, to in ((files.config, out.config), (files.command, out.command)):
        atomic_write_text(to, relative(src.read_text()))
    shutil.copyfile(files.evaluations, out.evaluations)
    for csv in sorted(files.monitor.rglob("*.monitor.csv")):
        target = out.root / csv.relative_to(files.root)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(csv, target)
    evaluations_npz(run_dir, out.root / "evaluations.npz")
    if files.tb.is_dir():
        atomic_write_json(out.root / SCALARS_FILE, tensorboard_scalars(files.tb), indent=None, sort_keys=False)
    best = files.best_dir()
    if best is not None:
        copy_model_dir(best, out.best / best.name)
        shutil.copyfile(files.best_pointer, out.best_pointer)
    copy_model_dir(files.final, out.final)
    manifest = json.loads(relative(files.manifest.read_text()))
    atomic_write_json(out.manifest, without_machine(manifest))  # last: the export's completeness marker


def refresh_exported(into: Path) -> list[str]:
    """Apply the models' compaction again to every run already in ``into`` (in place; an exported
    model is unchanged by it but for what an earlier export left in); returns their names."""
    done = []
    for run_dir in sorted(p for p in into.iterdir() if runs.is_run_dir(p)):
        for model_zip in sorted(run_dir.rglob(runs.MODEL_FILE)):
            strip_optimizer_state(model_zip, model_zip)
        done.append(run_dir.name)
    return done


def export_finished(src: Path, into: Path) -> list[str]:
    """Export every finished run of ``src`` not yet in ``into``; returns their names."""
    done = []
    for run_dir in sorted(p for p in src.iterdir() if runs.is_run_dir(p)):
        cfg = runs.read_config(run_dir)
        if runs.run_state(run_dir, cfg["timesteps"]) != "finished":
            continue
        dest = into / run_dir.name
        want = without_machine(json.loads(relative(runs.RunFiles(run_dir).manifest.read_text())))
        if runs.RunFiles(dest).manifest.is_file() and runs.read_manifest(dest) == json.loads(json.dumps(want)):
            continue
        if dest.exists():
            shutil.rmtree(dest)
        export_run(run_dir, dest)
        done.append(run_dir.name)
    return done


#: where the study's exported runs are committed
STUDY_RUNS = Path(__file__).resolve().parent.parent / "reports" / "study" / "runs"


def load_pretrained(env_id: str, method: str, which: str = "best", runs_dir: str | Path = STUDY_RUNS):
    """``(model, vec_env)`` of the exported run of ``env_id`` and ``method`` (``ppo_scratch``,
    ``ppo_residual``, ``ppo_bc``, ``sac_residual``) whose last evaluation scored highest, as
    :func:`legged_envs.train.runs.load_run` loads it (``which``: ``"best"`` or ``"final"``)."""
    from legged_envs.train.study_report import method_of

    candidates = []
    for run_dir in sorted(Path(runs_dir).iterdir()) if Path(runs_dir).is_dir() else []:
        if not runs.is_run_dir(run_dir):
            continue
        cfg, evaluations = runs.read_config(run_dir), runs.read_evaluations(run_dir)
        if cfg["env_id"] == env_id and method_of(cfg, run_dir.name) == method and evaluations:
            candidates.append((evaluations[-1]["mean_reward"], run_dir))
    if not candidates:
        raise FileNotFoundError(f"no exported run of {env_id} with method {method!r} in {str(runs_dir)!r}")
    return runs.load_run(max(candidates)[1], which)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    p = argparse.ArgumentParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[0])
    p.add_argument("runs", type=Path, nargs="?", help="a folder of run directories (a sweep's <output>/runs)")
    p.add_argument("--into", type=Path, required=True, help="the folder of exported runs")
    p.add_argument("--refresh", action="store_true", help="compact the runs already in --into again, in place")
    args = p.parse_args(argv)
    try:
        if args.refresh:
            names = refresh_exported(args.into)
            print(f"{PROG}: {len(names)} exported runs in {args.into} compacted again")
            return 0
        if args.runs is None or not args.runs.is_dir():
            raise UsageError(f"{str(args.runs)!r} is not a folder of run directories")
        names = export_finished(args.runs, args.into)
    except UsageError as exc:
        return report(PROG, exc)
    print(f"{PROG}: {len(names)} runs exported into {args.into}" + "".join(f"\n  {n}" for n in names))
    return 0


if __name__ == "__main__":
    sys.exit(main())
