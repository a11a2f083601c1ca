"""The studies' harness (``legged_envs.train.studies.harness``): a study's results file and report, where they
go by default, and the arguments' check. The studies' own figures are checked by their tests
(``tests/test_quad*.py``, ``tests/test_paper_check.py``) and reports (``reports/``)."""

from __future__ import annotations

import argparse
import json
import math

import pytest

from legged_envs.train.studies import harness


def toy_study(calls: list) -> harness.Study:
    def arguments(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--n", type=int, default=2)

    def run(args: argparse.Namespace, run: harness.Run) -> dict:
        calls.append(run)
        return {"values": [(k, math.nan if k == 0 else float(k)) for k in range(args.n)]}

    def render(results: dict, args: argparse.Namespace, run: harness.Run) -> str:
        rows = [f"| {k} | {v:.1f} |" for k, v in results["values"]]
        return "\n".join(["# toy", run.stack_line() + ".", f"Written by `{run.command}`.", *rows]) + "\n"

    return harness.Study(
        module="toy.study",
        description="a toy",
        output="toy/{n}.md",
        arguments=arguments,
        run=run,
        render=render,
        check=lambda args: None if args.n > 0 else "--n must be > 0",
    )


def test_the_harness_writes_the_results_then_the_report_rendered_from_them(tmp_path, capsys):
    calls: list = []
    out = tmp_path / "sub" / "toy.md"
    assert harness.main(toy_study(calls), ["--n", "3", "--output", str(out)]) == 0
    report = out.read_text()
    assert report == capsys.readouterr().out
    assert "Written by `python -m toy.study --n 3 --output " in report and "| 0 | nan |" in report
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["study"] == "toy.study" and record["command"].startswith("python -m toy.study --n 3")
    assert record["arguments"]["n"] == 3 and record["elapsed_s"] >= 0
    assert record["results"] == {"values": [[0, None], [1, 1.0], [2, 2.0]]}  # strict JSON: NaN as null
    assert {"python", "mujoco", "numpy", "commit"} <= set(record["stack"])
    assert record["stack"]["mujoco"] in report.splitlines()[1]
    assert calls[0].figure(".png") == tmp_path / "sub" / "toy.png"
    header = calls[0].header("toy")
    assert header[:3] == ["# toy", "", report.splitlines()[1]]
    assert header[3] == f"Written by `{record['command']}` ({record['elapsed_s']:.0f} s)."


def test_the_default_output_is_under_results_not_reports(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert harness.main(toy_study([]), ["--n", "1"]) == 0
    assert (tmp_path / "results" / "toy" / "1.md").is_file()
    assert (tmp_path / "results" / "toy" / "1.json").is_file()
    assert not (tmp_path / "reports").exists()


def test_the_arguments_check_refuses_before_anything_runs(tmp_path):
    calls: list = []
    with pytest.raises(SystemExit) as exc:
        harness.main(toy_study(calls), ["--n", "0", "--output", str(tmp_path / "x.md")])
    assert exc.value.code == 2 and calls == [] and not (tmp_path / "x.md").exists()


def test_an_output_that_is_not_a_report_is_refused(tmp_path):
    """``--output x.json`` (or an abbreviated ``--out x.json`` of a tool's former JSON option) would
    have the report written over its own results file."""
    calls: list = []
    with pytest.raises(SystemExit) as exc:
        harness.main(toy_study(calls), ["--out", str(tmp_path / "x.json")])
    assert exc.value.code == 2 and calls == [] and not (tmp_path / "x.json").exists()


def test_map_cases_gives_the_same_in_one_process_or_two():
    assert harness.map_cases(abs, [-1, 2, -3], 1) == harness.map_cases(abs, [-1, 2, -3], 2) == [1, 2, 3]
