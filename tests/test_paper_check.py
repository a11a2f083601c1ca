"""The papers' controllers alone: the one registry of paper configurations
(``legged_envs.train.studies.paper_configurations``, re-exported by the study ``legged_envs.train.studies.paper_check``)
and their rows beside the experts' in the report of ``legged-evaluate``.

Short runs only; the 60 s figures are in ``reports/paper_check.md`` (``python -m
legged_envs.train.studies.paper_check``).
Measured for the tolerances (6 s, seeds 0-2, command 0.8 m/s): the hopper's paper configuration hops
through, its steady-state speed error 0.33 m/s (0.326-0.329, the 0.003 s foot contact; the speed
still rising to about half the command). The quadruped's paper configuration (3 s, 1 m/s, seeds
0-2): |heading| passes 10 deg after 1.2-1.7 s, peak yaw rate 306-353 deg/s.
"""

from __future__ import annotations

import json

import pytest

import legged_envs
from legged_envs.train import evaluate, evaluate_report
from legged_envs.train.studies import paper_check


def test_every_environment_has_a_paper_configuration_or_says_why_not():
    assert set(paper_check.PAPER_CHECKS) == set(paper_check.PAPER_CONFIGURATIONS)
    assert {"RaibertHopper-v0", "QuadTrot-v0", "RabbitRun-v0"} <= set(paper_check.PAPER_CONFIGURATIONS)
    for env_id in legged_envs.ENV_IDS:
        assert (env_id in paper_check.PAPER_CONFIGURATIONS) != (env_id in paper_check.NO_PAPER_FIGURES), env_id
    for env_id in ("QuadPace-v0", "QuadBound-v0"):
        assert "only the trot" in paper_check.NO_PAPER_FIGURES[env_id]
    for config in paper_check.PAPER_CONFIGURATIONS.values():
        assert config.controller_kwargs["paper"] is True and config.limitation
    # the paper's machines are the env modules' PAPER_ENV_KWARGS
    from legged_envs.raibert_hopper import PAPER_ENV_KWARGS

    hopper = paper_check.PAPER_CONFIGURATIONS["RaibertHopper-v0"].env_kwargs
    assert all(hopper[key] == value for key, value in PAPER_ENV_KWARGS.items())


def test_robot_rows_use_the_registered_paper_configuration(monkeypatch):
    jobs = []

    def fake_run(job):
        jobs.append(job)
        return {"survived": True, "survival_time": job[4], "termination_reason": None, "tracked": [0.5]}

    monkeypatch.setattr(paper_check, "run", fake_run)
    rows = paper_check.rabbit_rows(3.0, [0, 1], 1)
    config = paper_check.PAPER_CONFIGURATIONS["RabbitRun-v0"]
    assert [r["configuration"] for r in rows] == ["expert"] * 3 + [config.label] * 3
    assert all(job[0] == "RabbitRun-v0" and job[4] == 3.0 for job in jobs) and len(jobs) == 12
    assert sum(job[2] == {"paper": True} for job in jobs) == 6
    rows = paper_check.hopper_rows(3.0, [0], 1)
    hopper = paper_check.PAPER_CONFIGURATIONS["RaibertHopper-v0"]
    assert any(r["configuration"] == hopper.label for r in rows)
    assert all(r["survived"] == r["runs"] == 1 and r["speed"] == [0.5] for r in rows)


def test_paper_figures_run_the_paper_configuration_or_give_the_reason():
    none = paper_check.paper_figures("QuadPace-v0", [[0.5, 0.0]], 6.0, [0])
    assert none["configuration"] is None and none["episodes"] == [] and "trot" in none["reason"]
    hopper = paper_check.paper_figures("RaibertHopper-v0", [[0.8]], 6.0, [0])
    assert hopper["configuration"] == paper_check.PAPER_CONFIGURATIONS["RaibertHopper-v0"].label
    (episode,) = hopper["episodes"]
    assert episode["command"] == [0.8] and episode["seed"] == 0
    assert episode["metrics"]["survived"]
    # eq. (2) alone: far from the command (measured 0.326-0.329 m/s of steady error, 6 s, seeds 0-2)
    assert 0.25 < episode["metrics"]["steady_state_speed_error"] < 0.55


def test_quadruped_paper_figures_carry_the_heading_measurement():
    figures = paper_check.paper_figures("QuadTrot-v0", [[1.0, 0.0]], 3.0, [0])
    (episode,) = figures["episodes"]
    # no yaw control: |heading| passes 10 deg within 2 s, yaw rates of hundreds of deg/s (measured: see above)
    assert episode["heading_10deg_s"] is not None and episode["heading_10deg_s"] < 2.5
    assert episode["peak_yaw_rate_deg_s"] > 200.0
    assert paper_check.heading_note([episode]).startswith("|heading| > 10 deg after")


def _row(command, error):
    return {
        "command": command,
        "runs": 1,
        "falls": 0,
        "return": 1.0,
        "survival_time": 6.0,
        "speed_error_rms": error,
        "steady_state_speed_error": error,
        "pitch_rms_deg": 0.0,
        "pitch_max_deg": 0.0,
    }


def test_report_table_puts_the_paper_rows_beside_the_experts():
    expert = [_row("0.00", 0.01), _row("1.00", 0.02)]
    plain = evaluate_report.format_table(expert)
    assert "controller" not in plain and len(plain.splitlines()) == 4
    assert evaluate_report.format_table(expert, {"configuration": None, "summary": []}) == plain
    paper = {"configuration": "paper", "limitation": "it spins", "summary": [dict(_row("1.00", 0.5), note="spun")]}
    lines = evaluate_report.format_table(expert, paper).splitlines()
    assert lines[0].startswith("| command | controller |") and lines[0].endswith("| note |")
    assert [line.split("|")[2].strip() for line in lines[2:]] == ["expert", "expert", "paper alone"]
    assert lines[-1].startswith("| 1.00 | paper alone |") and "| 0.500 |" in lines[-1] and "spun" in lines[-1]
    assert "it spins" in evaluate_report.paper_lines(paper)[0]
    assert "only the trot" in evaluate_report.paper_lines({"configuration": None, "reason": "only the trot"})[0]
    assert evaluate_report.paper_lines(None) == []


@pytest.mark.parametrize("no_paper", [False, True])
def test_legged_evaluate_report_shows_the_paper_rows(tmp_path, no_paper):
    output = tmp_path / "experts"
    argv = ["--env", "RaibertHopper-v0", "QuadPace-v0", "--seeds", "0", "--commands", "1", "--seconds", "6"]
    argv += ["--video-seconds", "0", "--output", str(output)] + (["--no-paper"] if no_paper else [])
    assert evaluate.main(argv) == 0
    report = (output / "report.md").read_text()
    results = json.loads((output / "results.json").read_text())
    hopper, pace = (results["environments"][e]["paper"] for e in ("RaibertHopper-v0", "QuadPace-v0"))
    if no_paper:
        assert hopper is None and pace is None and "paper alone" not in report and "--no-paper" in report
        return
    assert "| 0.50 | paper alone |" in report and "neutral point" in report
    assert hopper["summary"][0]["runs"] == 1 and hopper["summary"][0]["falls"] == 0
    assert pace["configuration"] is None and "ran only the trot" in report
    (output / "report.md").unlink()
    assert evaluate.main(["--report-from", str(output / "results.json")]) == 0
    assert (output / "report.md").read_text() == report
