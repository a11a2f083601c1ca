"""``legged-train --resume``: where a run goes on from (:func:`check_resume`, reading only) and
making its directory ready for it (:func:`prepare_resume`, the run's lock held).

The checkpoint is the newest intact one at or before ``latest.json``'s; the newer ones found
corrupt or incomplete are skipped with one warning line and moved to ``checkpoints/corrupt/``. A
run killed before its first checkpoint starts over.
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from legged_envs.fileio import atomic_write_json, atomic_write_text, fsync_dir
from legged_envs.stack import stack
from legged_envs.train.checkpoints import checkpoint_problem
from legged_envs.train.run_files import (
    CORRUPT_DIR,
    META_FILE,
    RunFiles,
    checkpoint_steps,
    dump_config,
    read_config,
    read_json,
    read_manifest,
    short_message,
    start_run,
)
from legged_envs.train.usage import UsageError


@dataclass
class ResumePoint:
    """Where ``--resume`` goes on from: the config to train to, the checkpoint (None: the run was
    killed before its first one and starts over) and its steps, and the newer checkpoints found
    corrupt, skipped (``(dir, problem)``, newest first)."""

    cfg: dict[str, Any]
    ckpt: Path | None
    steps: int
    skipped: list[tuple[Path, str]] = field(default_factory=list)

    def warning(self, prog: str) -> str | None:
        """The one line that says which checkpoints were skipped, or None."""
        if not self.skipped or self.ckpt is None:
            return None
        (newest, problem), *others = self.skipped
        also = f" (and {len(others)} more: {', '.join(p.name for p, _ in others)})" if others else ""
        what = "checkpoint pointer" if newest.name == "latest.json" else "checkpoint"
        return f"{prog}: {what} {newest} is {problem}{also}; resuming from {self.ckpt.name}"


def check_resume(run_dir: Path, timesteps: int | None) -> ResumePoint:
    """Where ``run_dir`` can continue from (to ``timesteps`` if given), else :class:`UsageError`;
    reads only.

    The checkpoint is the newest intact one at or before ``latest.json``'s (each newer one that
    is corrupt or incomplete is skipped, and named in :meth:`ResumePoint.warning`); if none is
    intact, :class:`UsageError`. A run that is not finished and has no checkpoint (killed before
    its first) starts over.
    """
    cfg = read_config(run_dir)
    files = RunFiles(run_dir)
    if timesteps is not None:
        if timesteps < 1:
            raise UsageError(f"timesteps must be a positive integer, got {timesteps}")
        cfg["timesteps"] = int(timesteps)
        cfg["hyperparams"]["n_timesteps"] = int(timesteps)
    found = sorted(
        (n, d) for d in files.checkpoints.glob("step_*") if d.is_dir() and (n := checkpoint_steps(d)) is not None
    )
    skipped: list[tuple[Path, str]] = []
    if not files.latest.is_file():
        if not files.final.is_dir() and read_manifest(run_dir).get("status") != "finished":
            return ResumePoint(cfg, None, 0)  # killed before its first checkpoint: start over
        raise UsageError(f"run {str(run_dir)!r} has no checkpoint to resume from")
    try:
        pointer = read_json(files.latest)
        latest = files.checkpoints / pointer["dir"]
        limit = checkpoint_steps(latest)
        if limit is None:
            raise ValueError(f"not a checkpoint name: {pointer['dir']!r}")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        # a pointer is written atomically: this is damage, not an interrupted write; every
        # checkpoint directory is a candidate (one that is not complete fails its check)
        skipped.append((files.latest, f"corrupt ({short_message(exc)})"))
        candidates = [d for _, d in reversed(found)]
    else:
        candidates = [latest] + [d for n, d in reversed(found) if n < limit]
    for ckpt in candidates:
        problem = checkpoint_problem(ckpt, cfg)
        if problem is None:
            break
        skipped.append((ckpt, problem))
    else:
        if not skipped:
            raise UsageError(f"run {str(run_dir)!r} has no checkpoint to resume from")
        (newest, problem), *others = skipped
        older = ", ".join(f"{p.name} {why}" for p, why in others[:3]) + (", ..." if len(others) > 3 else "")
        older = f"; none of the {len(others)} older ones is intact: {older}" if others else ", and it has no older one"
        raise UsageError(f"cannot resume {str(run_dir)!r}: checkpoint {newest} is {problem}{older}")
    ckpt_steps = int(read_json(ckpt / META_FILE)["num_timesteps"])
    if cfg["timesteps"] <= ckpt_steps and files.final.is_dir():
        raise UsageError(
            f"run {str(run_dir)!r} is finished at {ckpt_steps} steps; pass --timesteps N > {ckpt_steps} to extend it"
        )
    return ResumePoint(cfg, ckpt, ckpt_steps, skipped)


def prepare_resume(
    run_dir: Path, point: ResumePoint, command: str, manifest_fields: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Make ``run_dir`` ready to go on from ``point`` (of :func:`check_resume`, with the run's lock
    held): the skipped checkpoints moved to ``checkpoints/corrupt/`` and ``latest.json`` pointed at
    the chosen one, the command and ``manifest_fields`` recorded; a run without a checkpoint is
    started over (:func:`start_run`). Returns the config."""
    files = RunFiles(run_dir)
    previous = files.command.read_text() if files.command.is_file() else ""
    if point.ckpt is None:
        start_run(run_dir, point.cfg, previous + command, manifest_fields)
        return point.cfg
    for path, _ in point.skipped:
        if path.is_dir():
            target = files.checkpoints / CORRUPT_DIR / path.name
            if target.exists():
                shutil.rmtree(target)
            target.parent.mkdir(exist_ok=True)
            os.replace(path, target)
    if point.skipped:
        atomic_write_json(files.latest, {"dir": point.ckpt.name, "num_timesteps": point.steps})
        fsync_dir(files.checkpoints)
    if files.final.is_dir():
        shutil.rmtree(files.final)  # being extended: the final model will be rewritten
    atomic_write_text(files.config, dump_config(point.cfg))
    atomic_write_text(files.command, previous + command + "\n")
    manifest = read_manifest(run_dir)
    sessions = [*manifest.get("resumed", []), {"time": time.time(), "from_steps": point.steps, "stack": stack()}]
    files.update_manifest(resumed=sessions, latest_checkpoint=point.ckpt.name, **(manifest_fields or {}))
    return point.cfg
