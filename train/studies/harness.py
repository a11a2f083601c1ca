"""The one harness of the studies: a study's episodes -> ``results.json`` -> ``report.md``.

A study is a module that declares a :class:`Study` (its command-line questions, a ``run`` that
measures and returns JSON-able results, a ``render`` that writes the report from them) and ends
with ``raise SystemExit(harness.main(STUDY))``. The harness owns everything around it, the same
for every study:

* the command line: the study's own arguments plus ``--output`` (the report, ``.md``; default
  ``results/<Study.output>``, never the committed ``reports/``: pass ``--output reports/...`` to
  replace a committed copy), and the command that heads the report (:func:`command_line`);
* the results file beside the report (``<output>.json``: the study, the command, its arguments,
  the wall-clock time, the stack of :func:`legged_envs.stack.stack` and the study's results;
  strict JSON, NaN as null), and figures beside it (:meth:`Run.figure`);
* the report, rendered from the results after a JSON round trip (tuples become lists, keys
  strings; NaN stays NaN), so that it shows only what the results file holds, and printed;
* the episodes' fan-out over worker processes (:func:`map_cases`).

The studies import no learning library (``tests/test_layers.py``): they run with the ``reports``
extra only.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from multiprocessing import Pool
from pathlib import Path
from typing import Any

from legged_envs.fileio import atomic_write_json, atomic_write_text, json_default
from legged_envs.stack import stack, stack_line

__all__ = ["RESULTS", "Run", "Study", "command_line", "main", "map_cases"]

#: where the reports go by default (the committed copies are under reports/)
RESULTS = Path("results")


@dataclass
class Run:
    """One run of a study: what its ``run`` and ``render`` are given besides the arguments."""

    #: the command that made the report (``python -m <module> <arguments>``)
    command: str
    #: the report's path (``.md``); the results file and the figures sit beside it
    output: Path
    #: the stack the results were measured on (:func:`legged_envs.stack.stack`)
    stack: dict[str, Any] = field(default_factory=stack)
    #: wall-clock seconds of the study's ``run`` (set after it)
    elapsed: float = 0.0

    @property
    def results_path(self) -> Path:
        return self.output.with_suffix(".json")

    def figure(self, suffix: str = ".png") -> Path:
        """A figure's path beside the report: ``<output stem><suffix>``."""
        return self.output.with_name(self.output.stem + suffix)

    def stack_line(self) -> str:
        """The report header's stack line, of the stack the results were measured on."""
        return stack_line(self.stack)

    def header(self, title: str) -> list[str]:
        """A report's first lines: its title, the stack line and the command that wrote it."""
        return [f"# {title}", "", self.stack_line() + ".", f"Written by `{self.command}` ({self.elapsed:.0f} s)."]


@dataclass(frozen=True)
class Study:
    """A study's declaration: its questions (arguments), measurement and report."""

    #: the module run as ``python -m <module>``
    module: str
    #: the first line of ``--help``
    description: str
    #: the default report under :data:`RESULTS`; ``{name}`` fields are filled from the arguments
    output: str
    #: adds the study's own arguments to the parser
    arguments: Callable[[argparse.ArgumentParser], None]
    #: the measurement: (arguments, run) -> JSON-able results
    run: Callable[[argparse.Namespace, Run], dict[str, Any]]
    #: the report: (results after the JSON round trip, arguments, run) -> markdown
    render: Callable[[dict[str, Any], argparse.Namespace, Run], str]
    #: the arguments' check: an error message, or None when they are valid
    check: Callable[[argparse.Namespace], str | None] = lambda args: None


def command_line(module: str, argv: list[str] | None) -> str:
    """``python -m <module> <argv>`` (``argv`` None: this process's arguments), shell-quoted."""
    return shlex.join(["python", "-m", module, *(argv if argv is not None else sys.argv[1:])])


def build_parser(study: Study) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=f"python -m {study.module}", description=study.description)
    study.arguments(parser)
    parser.add_argument(
        "--output",
        type=Path,
        default=None,
        help=f"the report (.md; the results .json and figures beside it); default {RESULTS / study.output}",
    )
    return parser


def json_round_trip(results: Any) -> Any:
    """``results`` as a reader of the results file sees them (NaN kept, not written as null)."""
    return json.loads(json.dumps(results, default=json_default))


def main(study: Study, argv: list[str] | None = None) -> int:
    """Parse the arguments, run the study, write ``<output>.json`` and ``<output>`` (the report), print it."""
    parser = build_parser(study)
    args = parser.parse_args(argv)
    if args.output is not None and args.output.suffix != ".md":  # the results file is <output>.json
        parser.error(f"--output must name the report, a .md file (the results .json goes beside it); got {args.output}")
    error = study.check(args)
    if error:
        parser.error(error)
    if args.output is None:
        args.output = RESULTS / study.output.format(**vars(args))
    run = Run(command=command_line(study.module, argv), output=args.output)
    start = time.perf_counter()
    results = study.run(args, run)
    run.elapsed = time.perf_counter() - start
    record = {
        "study": study.module,
        "command": run.command,
        "arguments": vars(args),
        "elapsed_s": run.elapsed,
        "stack": run.stack,
        "results": results,
    }
    atomic_write_json(run.results_path, record)
    text = study.render(json_round_trip(results), args, run)
    atomic_write_text(run.output, text)
    print(text, end="" if text.endswith("\n") else "\n")
    return 0


def map_cases(function: Callable[[Any], Any], cases: Iterable[Any], processes: int = 1) -> list[Any]:
    """``[function(case) for case in cases]``, over ``processes`` worker processes when more than one
    (``function`` and the cases must pickle: a module-level function of plain arguments)."""
    cases = list(cases)
    if processes <= 1:
        return [function(case) for case in cases]
    with Pool(processes) as pool:
        return pool.map(function, cases)
