"""What the reports of ``legged-evaluate`` and ``legged-benchmark`` share: the command line that
reproduces a report (its "Produced by" header), and the results file a report is rendered from.

A report is computed once into a results object (``results.json``, plus the episode traces its
plots draw from, ``traces.npz``) and rendered from it, so ``--report-from results.json``
re-renders the same report without running an episode, as the RL Zoo's plotting scripts work
from saved files. A benchmark run in pieces (each its own ids, on one stack) becomes one results
object with :func:`merged_results` (``legged-benchmark --merge``).
"""

from __future__ import annotations

import importlib
import json
import shlex
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from legged_envs.fileio import atomic_write_json, atomic_write_text
from legged_envs.rollout import Trace, load_traces, save_traces
from legged_envs.stack import stack, stack_line
from legged_envs.train.usage import UsageError

__all__ = [
    "EXTRA_SECTIONS",
    "RESULTS_FILE",
    "TRACES_FILE",
    "command_line",
    "extra_results",
    "extra_trace_name",
    "merged_results",
    "read_results",
    "word",
    "write_report",
    "write_results",
]

RESULTS_FILE = "results.json"
TRACES_FILE = "traces.npz"
#: per-robot report sections: env id -> "module:function" computing their results, a pair
#: (JSON-able results, the Trace they draw); the env's gait-plot module renders them with
#: ``report_section(results, trace, output)``
EXTRA_SECTIONS = {"RabbitRun-v0": "legged_envs.train.studies.rabbit.evaluate:report_results"}


def extra_results(env_id: str) -> tuple[dict[str, Any], Trace] | None:
    """The results of ``env_id``'s extra report section, None if it has none."""
    if env_id not in EXTRA_SECTIONS:
        return None
    module, _, function = EXTRA_SECTIONS[env_id].partition(":")
    return getattr(importlib.import_module(module), function)()


def extra_trace_name(env_id: str) -> str:
    """Name of the extra section's trace in ``traces.npz``."""
    return f"{env_id}_extra"


def word(value: Any) -> str:
    """One command-line word for an option value; floats as short as round-trips allow."""
    if isinstance(value, float):
        short = f"{value:g}"
        return short if float(short) == value else repr(value)
    return str(value)


def command_line(program: str, options: Iterable[tuple[str, Any]]) -> str:
    """The shell command ``program`` with ``options`` ((flag, value) pairs), quoted to paste.

    A list value gives the flag followed by each item (an empty list: the bare flag, for an
    option of ``nargs="*"``), ``True`` the bare flag, ``False`` or ``None`` nothing."""
    words = [program]
    for flag, value in options:
        if value is None or value is False:
            continue
        words.append(flag)
        if value is True:
            continue
        words += [word(v) for v in value] if isinstance(value, list | tuple) else [word(value)]
    return shlex.join(words)


def write_results(output: Path, results: dict[str, Any]) -> Path:
    """``results.json`` in ``output``, with the stack it was made on (:func:`legged_envs.stack`)
    unless ``results`` records one already."""
    results = {**results, "stack": results.get("stack") or stack()}
    path = Path(output) / RESULTS_FILE
    atomic_write_json(path, results, indent=1, sort_keys=False)
    return path


def add_report_from_option(parser: Any) -> None:
    """The ``--report-from RESULTS_JSON`` option of the report commands."""
    parser.add_argument(
        "--report-from",
        type=Path,
        default=None,
        metavar="RESULTS_JSON",
        help="re-render report.md and plots from a results.json (into its folder) without running "
        "episodes; the other options are then ignored",
    )


def results_for(args: Any, compute: Any, program: str) -> tuple[dict[str, Any], Path]:
    """``(results, output folder)`` of a report command: read from ``args.report_from`` when given,
    else computed by ``compute(args)``, written to ``args.output`` and read back, so that a report is
    always rendered from the saved file, as ``--report-from`` renders it. Raises ``UsageError``."""
    if args.report_from is not None:
        return read_results(args.report_from, program), Path(args.report_from).parent
    path = write_results(args.output, compute(args))
    return read_results(path, program), Path(args.output)


def read_results(path: str | Path, program: str, option: str = "--report-from") -> dict[str, Any]:
    """The results object of ``path`` (given to ``option``), checked to come from ``program`` (else
    :class:`UsageError`)."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{option}: {str(path)!r} does not exist; pass the results.json of a run")
    results = json.loads(path.read_text())
    if not isinstance(results, dict) or results.get("program") != program:
        raise UsageError(f"{option}: {str(path)!r} is not a results.json written by {program}")
    return results


def write_report(output: Path, lines: list[str]) -> Path:
    path = Path(output) / "report.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def merged_results(paths: list[Path], output: Path, program: str) -> dict[str, Any]:
    """One results object of ``program`` from pieces run apart (each its own ids, all of one set of
    settings and one stack, commit included), their traces and videos copied into ``output``; each
    piece's command and time is kept under ``pieces``. Raises ``UsageError``."""
    pieces = [read_results(path, program, "--merge") for path in paths]
    traces: dict[str, Trace] = {}
    environments: dict[str, Any] = {}
    output.mkdir(parents=True, exist_ok=True)
    for path, piece in zip(paths, pieces, strict=True):
        if (piece["settings"], piece["settling_time"]) != (pieces[0]["settings"], pieces[0]["settling_time"]):
            raise UsageError(
                f"--merge: {str(path)!r} has other settings than {str(paths[0])!r}; merge one benchmark's pieces"
            )
        if piece.get("stack") != pieces[0].get("stack"):
            raise UsageError(
                f"--merge: {str(path)!r} was made on another stack than {str(paths[0])!r} "
                f"({stack_line(piece.get('stack'))} against {stack_line(pieces[0].get('stack'))}); "
                "run every piece on one stack and commit"
            )
        repeated = sorted(set(piece["environments"]) & set(environments))
        if repeated:
            raise UsageError(f"--merge: {str(path)!r} repeats {repeated}; each id must come from one piece")
        environments.update(piece["environments"])
        traces.update(load_traces(path.parent / piece["traces"]))
        for env in piece["environments"].values():
            for video in (g["video"] for g in env.get("gaits", []) if g.get("video")):
                if (path.parent / video).resolve() != (output / video).resolve():
                    shutil.copyfile(path.parent / video, output / video)
    save_traces(output / TRACES_FILE, traces)
    return {
        **{k: v for k, v in pieces[0].items() if k not in ("command", "elapsed_minutes")},
        "command": command_line(program, [("--merge", [str(p) for p in paths]), ("--output", str(output))]),
        "pieces": [{k: p.get(k) for k in ("command", "elapsed_minutes")} for p in pieces],
        "environments": environments,
        "elapsed_minutes": sum(p["elapsed_minutes"] for p in pieces),
    }
