"""The README's results tables, generated from the committed reports' JSON (the facts), so that a
rerun of a report cannot leave a stale copy in the README::

    python -m legged_envs.train.readme_results            # rewrite the tables in README.md
    python -m legged_envs.train.readme_results --check    # exit 1 if README.md's tables differ (the test suite runs it)

Two tables go between the README's ``<!-- results:begin -->`` and ``<!-- results:end -->`` lines:
the experts under nominal conditions, from ``reports/benchmark/results.json`` (each id's return,
survival, speed error and attitude, IQM over the benchmark's runs with its 95 % interval), and the
learning study so far, from ``reports/study/study.json`` (per id and method the seeds finished of
those planned, the final IQM against the expert's, the probability of beating the expert and the
steps to reach it; :mod:`legged_envs.train.study_report` defines each). Each table names the file and the
stack its figures come from. Under the study's table, the study's answer in two sentences, written
from the same figures once every cell of the primary robots has all its seeds
(:mod:`legged_envs.train.study_answer`, which the study's report also prints), and until then a
line saying how many runs have finished.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from legged_envs.fileio import atomic_write_text
from legged_envs.stack import stack_line, stacks_line
from legged_envs.train.study_answer import PRIMARY, answer, primary_complete

__all__ = ["PRIMARY", "answer", "main", "primary_complete", "replaced", "tables"]

PROG = "legged_envs.train.readme_results"
ROOT = Path(__file__).resolve().parent.parent
BEGIN = "<!-- results:begin (python -m legged_envs.train.readme_results writes what follows; do not edit by hand) -->"
END = "<!-- results:end -->"
BENCHMARK = Path("reports/benchmark/results.json")
STUDY = Path("reports/study/study.json")


def _ci(values: list[float] | None, digits: int) -> str:
    if not values:
        return "n/a"
    point, low, high = values
    return f"{point:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def expert_rows(benchmark: dict[str, Any]) -> list[str]:
    """The experts' table: one row per id of the benchmark, its ``expert`` group, nominal conditions."""
    settings = benchmark.get("settings", {})
    stack = stack_line(benchmark["stack"]) if benchmark.get("stack") else "stack not recorded"
    lines = [
        f"Experts, nominal conditions (`{BENCHMARK}`, made by the command in the header of "
        f"`{BENCHMARK.with_name('report.md')}`; {stack}; {settings.get('seconds', '?')} s episodes, "
        "IQM over the seed blocks [95 % interval]):",
        "",
        "| id | return | survived | speed error RMS (m/s) | attitude RMS (deg) | cost of transport |",
        "|---|---|---|---|---|---|",
    ]
    for env_id, env in benchmark["environments"].items():
        s = env["summary"].get("expert")
        if s is None:
            continue
        lines.append(
            f"| `{env_id}` | {_ci(s['return']['iqm'], 0)} | {_ci(s['survived']['iqm'], 2)} | "
            f"{_ci(s['speed_error_rms']['iqm'], 3)} | {_ci(s['attitude_rms_deg']['iqm'], 1)} | "
            f"{_ci(s['cost_of_transport']['iqm'], 2)} |"
        )
    return lines


def _interval(value: dict[str, float] | None, digits: int) -> str:
    if not value:
        return "n/a"
    return _ci([value["point"], value["ci_low"], value["ci_high"]], digits)


def study_rows(study: dict[str, Any]) -> list[str]:
    """The learning study's table: one row per id and method with a finished run."""
    stacks = stacks_line(study["stacks"]) if study.get("stacks") else "no run finished"
    done = study.get("runs_planned") is not None and study.get("runs_finished") == study["runs_planned"]
    lines = [
        f"The learning study{'' if done else ' so far'} (`{STUDY}`; {stacks}; returns on the training task, "
        "final IQM over seeds "
        "[95 % interval]):",
        "",
        "| id | method | budget (steps) | seeds done | final IQM | expert IQM | P(beats expert) | steps to expert |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for env_id, cells in study.get("environments", {}).items():
        for method, c in cells.items():
            planned = c.get("n_seeds_planned") or "?"
            steps = c.get("steps_to_expert")
            lines.append(
                f"| `{env_id}` | {method} | {c['budget_steps']:,} | {c['n_seeds']} of {planned} | "
                f"{_interval(c.get('final_iqm'), 0)} | {c['expert_iqm']:.0f} | "
                f"{_interval(c.get('prob_improvement_vs_expert'), 2)} | "
                f"{'not within budget' if steps is None else f'{steps:,}'} |"
            )
    return lines


def tables(root: Path = ROOT) -> str:
    """The generated block, markers included."""
    benchmark = json.loads((root / BENCHMARK).read_text())
    study = json.loads((root / STUDY).read_text())
    return "\n".join([BEGIN, "", *expert_rows(benchmark), "", *study_rows(study), "", *answer(study), "", END])


def replaced(readme: str, block: str) -> str:
    """``readme`` with the text from its BEGIN line to its END line replaced by ``block``."""
    if readme.count(BEGIN) != 1 or readme.count(END) != 1:
        raise ValueError(f"README.md must hold exactly one {BEGIN!r} line and one {END!r} line")
    head, rest = readme.split(BEGIN)
    return head + block + rest.split(END, 1)[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="exit 1 if README.md's tables differ from the reports")
    p.add_argument("--readme", type=Path, default=ROOT / "README.md", help="the README to write or check")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    readme = args.readme.read_text()
    try:
        new = replaced(readme, tables())
    except (ValueError, FileNotFoundError) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    if args.check:
        if new != readme:
            print(f"{PROG}: {args.readme}'s results tables are stale; run python -m {PROG}", file=sys.stderr)
            return 1
        return 0
    atomic_write_text(args.readme, new)
    print(f"{PROG}: results tables -> {args.readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
