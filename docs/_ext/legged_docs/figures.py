"""The expert's figures on the env pages and the tables the hand-written pages include, read
from the committed JSON results under ``reports/``; and single figures that the Markdown pages
quote with the ``report-figure`` role."""

from __future__ import annotations

import re
from typing import Any

from .rst import DOCS, ENVS, REPORTS, fmt, fmt_ci, heading, list_table, literal, read_json, report_link

#: gait of each quadruped id with a fixed gait (its rows in cost_of_transport.json)
GAIT_OF = {"QuadTrot-v0": "trot", "QuadPace-v0": "pace", "QuadBound-v0": "bound"}
#: the benchmark's policies shown on the env pages, and their names there
BENCHMARK_POLICIES = {"expert": "expert", "PPO residual": "PPO residual (20k steps)", "PPO scratch": "PPO from scratch"}
#: the benchmark's metrics shown, with their headings
BENCHMARK_METRICS = {
    "return": "return",
    "survived": "survival rate",
    "speed_error_rms": "speed error RMS (m/s)",
    "steady_state_speed_error": "steady-state speed error (m/s)",
    "attitude_rms_deg": "attitude RMS (deg)",
    "cost_of_transport": "cost of transport",
}


def summary_mean(summary: dict, policy: str, metric: str) -> list[float] | None:
    """``[mean, low, high]`` of ``metric`` in a benchmark summary; None where the benchmark has
    none (a policy that never ran past the settling time has no tracking figures)."""
    return ((summary.get(policy) or {}).get(metric) or {}).get("mean")


def benchmark_section(env_id: str) -> list[str]:
    results = read_json(REPORTS / "benchmark" / "results.json")
    env = (results or {}).get("environments", {}).get(env_id)
    if env is None:
        return ["The committed benchmark (``reports/benchmark/results.json``) has no rows for this id.", ""]
    settings = results["settings"]
    summary = env["summary"]
    lines = [
        f"From ``reports/benchmark/results.json`` ({report_link('benchmark/report.md')}): "
        f"{len(settings['seeds'])} seed blocks x {settings['episodes']} episode(s) of {fmt(settings['seconds'])} s, "
        f"tracking figures after the {fmt(results['settling_time'])} s settling time; "
        "mean over runs [95 % bootstrap interval].",
        "",
    ]
    improvement = env.get("probability_of_improvement_over_expert", {})
    policies = [key for key in BENCHMARK_POLICIES if key in summary]
    rows = [["", *(BENCHMARK_POLICIES[key] for key in policies)]]
    rows.append(["runs", *(fmt(summary[key]["return"]["runs"]) for key in policies)])
    for metric, name in BENCHMARK_METRICS.items():
        rows.append([name, *(fmt_ci(summary_mean(summary, key, metric)) for key in policies)])
    rows.append(
        [
            "P(beats the expert on return)",
            *("" if key == "expert" else fmt_ci(improvement.get(key)) for key in policies),
        ]
    )
    lines += list_table(rows)
    if "zero_residual_equals_expert" in env:
        same = "equals" if env["zero_residual_equals_expert"] else "does **not** equal"
        lines += [f"The expert with a zero residual {same} the expert episode for episode.", ""]
    robustness = env.get("robustness", {})
    if robustness:
        lines += ["The expert's survival rate under the benchmark's perturbations (one row per sweep):", ""]
        rows = [["perturbation", "keyword", "levels", "expert survives"]]
        for sweep, data in robustness.items():
            rows.append(
                [
                    sweep,
                    literal(data["keyword"]),
                    ", ".join(fmt(level) for level in data["levels"]) + f" ({data['unit']})",
                    ", ".join(fmt(share) for share in data["success"]["expert"]),
                ]
            )
        lines += list_table(rows)
    return lines


def cost_of_transport_section(env_id: str) -> list[str]:
    gait = GAIT_OF.get(env_id)
    data = read_json(REPORTS / "quadruped" / "cost_of_transport.json")
    if gait is None or data is None:
        return []
    data = data.get("results", data)  # the studies' harness nests a study's results under "results"
    rows = [row for row in data["rows"] if row["gait"] == gait]
    in_range = [row for row in rows if row["in_range"]]
    running = [row for row in rows if row["runs"]]
    if not rows:
        return []
    cheapest = min(running, key=lambda row: row["cost_of_transport"]) if running else None
    lines = [
        f"From ``reports/quadruped/cost_of_transport.json`` ({report_link('quadruped/cost_of_transport.md')}, "
        f"``{data['command']}``): the {gait} at fixed forward commands, "
        f"{rows[0]['seeds']} seeds each.",
        "",
    ]
    table = [["", "value"]]
    table.append(
        [
            "commands in the id's range",
            f"{len(in_range)} ({fmt(in_range[0]['speed'])} to {fmt(in_range[-1]['speed'])} m/s)"
            if in_range
            else "none",
        ]
    )
    table.append(
        [
            "falls in the range",
            f"{sum(row['falls'] for row in in_range)} of {sum(row['seeds'] for row in in_range)} runs",
        ]
    )
    table.append(["commands where it runs, in the range", f"{sum(row['runs'] for row in in_range)} of {len(in_range)}"])
    if in_range:
        table.append(
            [
                "cost of transport in the range",
                f"{fmt(in_range[0]['cost_of_transport'])} at {fmt(in_range[0]['speed'])} m/s to "
                f"{fmt(in_range[-1]['cost_of_transport'])} at {fmt(in_range[-1]['speed'])} m/s",
            ]
        )
    if running:
        table.append(
            ["top command where it runs (beyond the range too)", f"{fmt(max(row['speed'] for row in running))} m/s"]
        )
    if cheapest:
        table.append(
            [
                "lowest cost of transport where it runs",
                f"{fmt(cheapest['cost_of_transport'])} at {fmt(cheapest['speed'])} m/s "
                f"(mean speed {fmt(cheapest['mean_speed'])} m/s)",
            ]
        )
    return lines + list_table(table)


def gait_choice_section(env_id: str) -> list[str]:
    if env_id != "QuadRun-v0":
        return []
    data = read_json(REPORTS / "quadruped" / "gait_choice.json")
    if data is None:
        return []
    data = data.get("results", data)
    section = next((s for s in data["sections"] if s.get("default")), None)
    if section is None:
        return []
    runs = section["runs"]
    schedule = ", ".join(f"{gait} from {fmt(speed)} m/s" for gait, speed in section["schedule"])
    lines = [
        f"From ``reports/quadruped/gait_choice.json`` ({report_link('quadruped/gait_choice.md')}): the default "
        f"schedule ({schedule}; hysteresis {fmt(section['hysteresis'])} m/s) on a forward-speed ramp "
        f"0 to {fmt(section['top'])} m/s and back, {len(runs)} seeds.",
        "",
    ]
    rows = [
        [
            "seed",
            "fell",
            "length (s)",
            "gait changes (time: from -> to at command)",
            "speed error RMS (m/s)",
            "cost of transport",
        ]
    ]
    for run in runs:
        changes = "; ".join(
            f"{change['time']:.1f} s: {change['from']} -> {change['to']} at {fmt(change['command'])} m/s"
            for change in run["changes"]
        )
        rows.append(
            [
                fmt(run["seed"]),
                fmt(not run["survived"]),
                fmt(run["t_end"]),
                changes or "none",
                fmt(run["speed_error_rms"]),
                fmt(run["cost_of_transport"]),
            ]
        )
    lines += list_table(rows)
    singles = section.get("singles", {})
    if singles:
        rows = [["gait alone on the same ramp", "runs without a fall", "mean cost of transport"]]
        for gait, gait_runs in singles.items():
            rows.append(
                [
                    gait,
                    f"{sum(run['survived'] for run in gait_runs)} of {len(gait_runs)}",
                    fmt(sum(run["cost_of_transport"] for run in gait_runs) / len(gait_runs)),
                ]
            )
        lines += list_table(rows)
    return lines


def study_rows(env_id: str, study: dict) -> list[list[str]]:
    rows = []
    for method, cell in study["environments"].get(env_id, {}).items():
        final = cell.get("final_iqm") or {}
        prob = cell.get("prob_improvement_vs_expert") or {}
        rows.append(
            [
                method,
                fmt(cell["budget_steps"]),
                f"{cell['n_seeds']} of {cell['n_seeds_planned']}",
                fmt_ci([final.get("point"), final.get("ci_low"), final.get("ci_high")]),
                fmt_ci([prob.get("point"), prob.get("ci_low"), prob.get("ci_high")]),
                fmt(cell.get("steps_to_expert")),
                fmt(cell.get("normalized_score")),
                fmt(cell.get("expert_iqm")),
            ]
        )
    return rows


STUDY_HEADER = [
    "method",
    "budget (steps)",
    "seeds done",
    "final IQM [95 % CI]",
    "P(beats expert) [95 % CI]",
    "steps to expert",
    "normalized score",
    "expert IQM",
]


def study_section(env_id: str) -> list[str]:
    study = read_json(REPORTS / "study" / "study.json")
    if not study or env_id not in study.get("environments", {}):
        return []
    return [
        f"From ``reports/study/study.json`` ({report_link('study/report.md')}; the study is in progress: "
        "the table has the runs finished so far), evaluation returns on the joystick task:",
        "",
        *list_table([STUDY_HEADER, *study_rows(env_id, study)]),
    ]


def strip_section(env_id: str) -> list[str]:
    """The image strip and its caption, from ``docs/images/<id>.json``."""
    record = read_json(DOCS / "images" / f"{env_id}.json")
    if record is None:
        return [f".. warning:: No image strip: run ``MUJOCO_GL=egl python docs/make_images.py {env_id}``.", ""]
    command = ", ".join(
        f"{name} {fmt(value)}" for name, value in zip(record["command_names"], record["command"], strict=True)
    )
    times = ", ".join(fmt(t) for t in record["times_s"])
    return [
        f".. figure:: /images/{env_id}.png",
        f"   :alt: {env_id}: the expert running, frames at {times} s",
        "   :width: 100%",
        "",
        f"   The expert (``{record['expert']}``) from ``reset(seed={record['seed']})`` (command: {command}), "
        f"frames at {times} s. Made by ``{record['produced_by']} {env_id}``; {record['stack']}.",
        "",
    ]


def residual_table() -> str:
    """Residual PPO against its expert on every id, from the benchmark's results."""
    results = read_json(REPORTS / "benchmark" / "results.json")
    if results is None:
        return "The committed benchmark (``reports/benchmark/results.json``) is missing.\n"
    rows = [
        [
            "id",
            "expert return",
            "expert + zero residual",
            "PPO residual return",
            "P(residual beats expert)",
            "PPO from scratch return",
            "scratch survival rate",
        ]
    ]
    for env_id, env in results["environments"].items():
        summary = env["summary"]
        improvement = env.get("probability_of_improvement_over_expert", {})

        def cell(policy: str, metric: str = "return", summary=summary) -> str:
            return fmt_ci(summary_mean(summary, policy, metric))

        rows.append(
            [
                f":doc:`{env_id} </{ENVS}/{env_id}>`",
                cell("expert"),
                "equals the expert" if env.get("zero_residual_equals_expert") else "differs",
                cell("PPO residual"),
                fmt_ci(improvement.get("PPO residual")),
                cell("PPO scratch"),
                cell("PPO scratch", "survived"),
            ]
        )
    settings = results["settings"]
    lines = [
        f"From ``reports/benchmark/results.json`` ({report_link('benchmark/report.md')}): "
        f"{len(settings['seeds'])} seed blocks x {settings['episodes']} episode(s) of {fmt(settings['seconds'])} s; "
        "mean over runs [95 % bootstrap interval].",
        "",
        *list_table(rows),
    ]
    return "\n".join(lines)


def study_table() -> str:
    """The learning study's finished cells, from ``reports/study/study.json``."""
    study = read_json(REPORTS / "study" / "study.json")
    if study is None:
        return "The study's results (``reports/study/study.json``) are missing.\n"
    lines = []
    for env_id in study.get("environments", {}):
        lines += heading(env_id, "~")
        lines += list_table([STUDY_HEADER, *study_rows(env_id, study)])
        lines += [f"The id's page: :doc:`/{ENVS}/{env_id}`.", ""]
    if not lines:
        lines = ["No cell of the study has finished runs yet.", ""]
    stacks = study.get("stacks", [])
    if stacks:
        lines += ["Stacks the runs were made on:", ""]
        lines += [f"* {', '.join(f'{k} {v}' for k, v in stack.items())}" for stack in stacks]
        lines.append("")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# single figures quoted in the pages' prose

_TOKEN = re.compile(r"\[([^\]]*)\]|([^.\[\]]+)")


def _matches(value: Any, wanted: str) -> bool:
    """Whether a JSON field equals a selector's text (numbers compared as numbers; a list of one
    value, as the commands are stored, as that value)."""
    if isinstance(value, list) and len(value) == 1:
        value = value[0]
    if isinstance(value, bool):
        return wanted.lower() == str(value).lower()
    if isinstance(value, int | float):
        try:
            return float(wanted) == float(value)
        except ValueError:
            return False
    return str(value) == wanted


def _select(data: Any, selector: str, reference: str) -> Any:
    """``data[i]`` for ``[i]``, or the one element of the list ``data`` whose fields match every
    ``key=value`` of ``[key=value,...]`` (a value may hold commas, not ``,key=``)."""
    if not isinstance(data, list):
        raise KeyError(f"{reference}: [{selector}] applied to a {type(data).__name__}, not a list")
    if selector.lstrip("-").isdigit():
        return data[int(selector)]
    pairs = [part.split("=", 1) for part in re.split(r",(?=[\w-]+=)", selector)]
    if any(len(pair) != 2 for pair in pairs):
        raise KeyError(f"{reference}: [{selector}] is neither an index nor key=value pairs")
    found = [
        item
        for item in data
        if isinstance(item, dict) and all(key in item and _matches(item[key], value) for key, value in pairs)
    ]
    if len(found) != 1:
        raise KeyError(f"{reference}: [{selector}] matches {len(found)} elements, not one")
    return found[0]


def figure_value(reference: str) -> Any:
    """The figure a page quotes as ``report-figure``: ``PATH#SELECTOR``, ``PATH`` a JSON file under
    ``reports/`` and ``SELECTOR`` dot-separated keys, ``[i]`` indices and ``[key=value,...]``
    filters that pick the one matching element of a list, e.g.
    ``quadruped/cost_of_transport.json#rows[gait=trot,speed=1.0].cost_of_transport``. Raises
    KeyError, naming the reference, where the file or the value is missing or is not one figure."""
    path, _, selector = reference.strip().partition("#")
    data = read_json(REPORTS / path)
    if data is None:
        raise KeyError(f"{reference}: no file reports/{path}")
    for index, key in _TOKEN.findall(selector):
        if key:
            if not isinstance(data, dict) or key not in data:
                raise KeyError(f"{reference}: no key {key!r}")
            data = data[key]
        else:
            data = _select(data, index, reference)
    if isinstance(data, dict | list) or data is None:
        raise KeyError(f"{reference}: not a single figure ({type(data).__name__})")
    return data
