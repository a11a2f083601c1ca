"""The generated parts of the documentation site, and the Sphinx extension that writes them.

At the start of every build (``config-inited``), :func:`generate` writes

* ``docs/envs/<id>.rst``: a page per registered id (``legged_envs.ENV_IDS``), in the manner of
  Gymnasium's environment pages: a summary table (spaces, import line, command and its default
  range, control period, episode length), the env class's docstring split into sections at its
  bold run-in headings, the observation names, the constructor keywords and their defaults, the
  expert, the expert's headline figures read from the committed JSON results under
  ``reports/``, links to the reports about the id, and a version history;
* ``docs/_generated/*.rst``: the tables the hand-written pages include (the overview of the ids,
  the residual-learning figures, the learning study's figures), from the same JSON files;
* ``docs/_generated/reports/``: a copy of the committed reports (``reports/**/*.md`` with their
  figures and videos, without the runs), so that each renders as a page of the site.

Nothing here is committed output: ``.gitignore`` lists all three. No figure is typed by hand:
every number on these pages is read from ``reports/**/*.json``, ``docs/images/<id>.json`` or the
environments themselves.

The env docstrings are reStructuredText. A block of a docstring that docutils warns about (the
build runs with warnings as errors) is shown escaped or as a literal block instead, and the
problem is listed in ``docs/_generated/docstring_problems.txt`` so that it can be fixed at the
source; likewise a report's table header that an unescaped ``|x|`` splits is escaped in the
rendered copy and listed in ``docs/_generated/report_problems.txt``. Links written in the
Markdown pages as ``../reports/<path>.md`` (the form that works on
a repository browser) are pointed at the rendered copies.
"""

from __future__ import annotations

import inspect
import io
import json
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

DOCS = Path(__file__).resolve().parents[1]
REPO = DOCS.parent
REPORTS = REPO / "reports"
#: the folder of the build-time files other than the env pages
GENERATED = "_generated"
#: the folder of the env pages (generated, next to the committed envs/index.rst)
ENVS = "envs"

#: the reports about each id, beyond the benchmark's (every id) and the learning study's (the ids
#: in ``reports/study/study.json``): path under reports/ and what it measures
REPORTS_ABOUT = {
    "RaibertHopper-v0": [
        ("paper_check.md", "the paper's controller alone (eqs. (1)-(2) of [Raibert86]), beside the expert"),
    ],
    "QuadTrot-v0": [
        ("quadruped/heading.md", "heading hold, turning and sideways steps over the command grid"),
        ("quadruped/cost_of_transport.md", "cost of transport against speed, trot, pace and bound"),
        ("paper_check.md", "the paper's controller alone, beside the expert"),
    ],
    "QuadPace-v0": [
        ("quadruped/pace.md", "the expert over its command grid"),
        ("quadruped/cost_of_transport.md", "cost of transport against speed, trot, pace and bound"),
    ],
    "QuadBound-v0": [
        ("quadruped/bound.md", "the expert over its command grid, and what made the bound fall"),
        ("quadruped/cost_of_transport.md", "cost of transport against speed, trot, pace and bound"),
    ],
    "QuadRun-v0": [
        ("quadruped/gait_choice.md", "gait choice by cost of transport on a speed ramp"),
        ("quadruped/gait_choice_hysteresis.md", "the same ramp with the plain 0.1 m/s hysteresis"),
        ("quadruped/gait_change_margins.md", "the margins of its gait and speed changes"),
        ("quadruped/cost_of_transport.md", "the measurement its default gait schedule follows"),
    ],
    "RabbitRun-v0": [
        ("rabbit/closed_loop.md", "the HZD expert on the MuJoCo closed loop, and the paper's controller beside it"),
        ("rabbit/transitions.md", "changing speed while running"),
        ("rabbit/morris06.md", "RABBIT against [Morris06]"),
        ("paper_check.md", "the paper's controller alone, beside the expert"),
    ],
    "RabbitWalkToRun-v0": [
        ("rabbit/walk_to_run.md", "[Morris06]'s experiment: pushed into walking, walk to run in one step, run on"),
        ("rabbit/walking.md", "the walking gait and its expert"),
    ],
}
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


# --------------------------------------------------------------------------------------------
# small RST helpers


def fmt(value: Any) -> str:
    """A figure as the reports print it: 3 significant digits, whole numbers from 100 up."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value:,}"
    if abs(value) >= 100:
        return f"{value:.0f}"
    return f"{value:.3g}"


def fmt_ci(triple: list[float] | None) -> str:
    """``[point, low, high]`` as ``point [low, high]``."""
    if triple is None or triple[0] is None:
        return "n/a"
    return f"{fmt(triple[0])} [{fmt(triple[1])}, {fmt(triple[2])}]"


def heading(title: str, char: str) -> list[str]:
    return [title, char * len(title), ""]


def list_table(rows: list[list[str]], header: bool = True, widths: str | None = None) -> list[str]:
    """A ``list-table`` directive; ``rows[0]`` is the header when ``header``."""
    lines = [".. list-table::"]
    if header:
        lines.append("   :header-rows: 1")
    if widths:
        lines.append(f"   :widths: {widths}")
    lines.append("")
    for row in rows:
        for i, cell in enumerate(row):
            lead = "   * - " if i == 0 else "     - "
            cell_lines = str(cell).splitlines() or [""]
            lines.append(lead + cell_lines[0])
            lines.extend("       " + line for line in cell_lines[1:])
    return [*lines, ""]


def literal(text: Any) -> str:
    """``text`` as an inline literal."""
    return f"``{text}``"


def report_doc(path: str) -> str:
    """The docname of the rendered copy of ``reports/<path>``."""
    return f"/{GENERATED}/reports/{Path(path).with_suffix('').as_posix()}"


def report_link(path: str) -> str:
    """A link to the rendered copy of ``reports/<path>`` (a warning in the build if it is missing)."""
    return f":doc:`reports/{path} <{report_doc(path)}>`"


def read_json(path: Path) -> Any | None:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        return None


# --------------------------------------------------------------------------------------------
# docstrings


@dataclass
class DocstringProblem:
    """A block of a docstring that docutils warned about, and what the page shows instead."""

    where: str
    line: int
    message: str
    shown_as: str

    def __str__(self) -> str:
        return f"{self.where}, docstring line {self.line}: {self.message} (shown {self.shown_as})"


_ROLE = re.compile(r":(?:[\w.+-]+:)?[\w.+-]+:(?=`)")
_MESSAGE = re.compile(r"^<string>:(\d*): \((\w+)/(\d)\) (.*)$")
_LITERAL = re.compile(r"(``.*?``)")


def docutils_problems(text: str) -> list[tuple[int, str]]:
    """(line, message) of every docutils warning or error about ``text`` (1-based lines; 0: no
    line). Sphinx's roles (``:class:`X```) are read as plain interpreted text, which Sphinx
    resolves without a warning; without docutils installed, nothing is checked."""
    try:
        import docutils.core
    except ImportError:
        return []
    stream = io.StringIO()
    docutils.core.publish_doctree(
        _ROLE.sub("", text),
        settings_overrides={"warning_stream": stream, "report_level": 2, "halt_level": 5, "input_encoding": "unicode"},
    )
    problems = []
    for line in stream.getvalue().splitlines():
        match = _MESSAGE.match(line)
        if match:
            problems.append((int(match[1] or 0), f"{match[2]}: {match[4]}"))
    return problems


def _block_around(lines: list[str], line: int) -> tuple[int, int]:
    """Index range [start, end) of the blank-line-separated block holding 1-based ``line``."""
    i = min(max(line - 1, 0), len(lines) - 1)
    start, end = i, i + 1
    while start > 0 and lines[start - 1].strip():
        start -= 1
    while end < len(lines) and lines[end].strip():
        end += 1
    return start, end


def _escape_bars(line: str) -> str:
    """``|`` escaped outside inline literals (``|x|`` would be a substitution reference)."""
    return "".join(part if part.startswith("``") else part.replace("|", r"\|") for part in _LITERAL.split(line))


def clean_docstring(text: str, where: str) -> tuple[str, list[DocstringProblem]]:
    """``text`` with every block docutils warns about escaped (substitution references) or
    shown as a literal block (anything else), and the problems found."""
    problems: list[DocstringProblem] = []
    for _ in range(20):
        found = docutils_problems(text)
        if not found:
            return text, problems
        line, message = found[0]
        lines = text.splitlines()
        if line == 0:
            problems.append(DocstringProblem(where, 0, message, "as a literal block, whole"))
            return ".. code:: text\n\n" + "\n".join("   " + s for s in lines) + "\n", problems
        start, end = _block_around(lines, line)
        block = lines[start:end]
        if "substitution" in message and any("|" in s for s in block):
            replacement = [_escape_bars(s) for s in block]
            shown = "with its | escaped"
        else:
            replacement = [".. code:: text", ""] + ["   " + s for s in block]
            shown = "as a literal block"
        problems.append(DocstringProblem(where, line, message.splitlines()[0], shown))
        text = "\n".join(lines[:start] + replacement + lines[end:]) + "\n"
    raise RuntimeError(f"{where}: docutils still warns after 20 fixes: {docutils_problems(text)}")


_RUN_IN = re.compile(r"^((?:\*\*[^*]+\*\*(?:,\s*|\s+and\s+)?)+)")


def split_sections(text: str) -> tuple[list[str], list[tuple[str, list[str]]]]:
    """The docstring's leading paragraphs, and its sections: each top-level paragraph that
    starts with bold text (``**Action** (normalized ...``) starts a section titled by it."""
    intro: list[str] = []
    sections: list[tuple[str, list[str]]] = []
    previous_blank = True
    for line in text.splitlines():
        match = _RUN_IN.match(line) if previous_blank else None
        if match:
            title = re.sub(r"\*\*", "", match[1]).strip().rstrip(".:,").strip()
            sections.append((title[:1].upper() + title[1:], []))
        (sections[-1][1] if sections else intro).append(line)
        previous_blank = not line.strip()
    return intro, sections


def drop_run_in(text: str) -> str:
    """A section's text without its bold run-in heading where that is a label (``**Info**: ...``,
    ``**Control period.** ...``), the heading above now saying it; kept where it reads as part of
    the sentence (``**Action** (normalized ...``)."""
    match = re.match(r"^(?:\*\*[^*]+\*\*(?:,\s*|\s+and\s+)?)*\*\*[^*]+(?:\.\*\*|\*\*:)\s+", text)
    if not match:
        return text
    rest = text[match.end() :]
    return rest[:1].upper() + rest[1:]


def first_paragraph(text: str) -> str:
    return text.strip().split("\n\n")[0]


# --------------------------------------------------------------------------------------------
# the facts of an id


@dataclass
class EnvFacts:
    env_id: str
    cls: type
    entry_point: str
    registered_kwargs: dict
    max_episode_steps: int | None
    action_space: str
    observation_space: str
    observation_names: tuple[str, ...]
    command_names: tuple[str, ...]
    command_range: list[list[float]]
    dt: float
    timestep: float
    frame_skip: int
    render_fps: int | None
    signature: inspect.Signature
    expert: type


def env_facts(env_id: str) -> EnvFacts:
    """Everything the page states about ``env_id``, from the registry and an instance."""
    import gymnasium as gym

    import legged_envs  # noqa: F401  (registers the ids)
    from legged_envs import baselines

    spec = gym.spec(env_id)
    env = gym.make(env_id)
    try:
        base = env.unwrapped
        return EnvFacts(
            env_id=env_id,
            cls=type(base),
            entry_point=str(spec.entry_point),
            registered_kwargs=dict(spec.kwargs),
            max_episode_steps=spec.max_episode_steps,
            action_space=repr(env.action_space),
            observation_space=repr(env.observation_space),
            observation_names=tuple(base.observation_names),
            command_names=tuple(base.command_names),
            command_range=[[float(v) for v in row] for row in base.command_range],
            dt=float(base.dt),
            timestep=float(base.model.opt.timestep),
            frame_skip=int(base.frame_skip),
            render_fps=base.metadata.get("render_fps"),
            signature=inspect.signature(type(base).__init__),
            expert=baselines.expert_class_for(type(base).__name__),
        )
    finally:
        env.close()


def qualname(obj: type) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def command_text(facts: EnvFacts) -> str:
    return "; ".join(
        f"{literal(name)}: {fmt(low)} to {fmt(high)}" if low != high else f"{literal(name)}: fixed at {fmt(low)}"
        for name, (low, high) in zip(facts.command_names, facts.command_range, strict=True)
    )


def seconds(value: float) -> str:
    """A time step in plain decimals (0.00005, not 5e-05)."""
    return np.format_float_positional(value, trim="-")


def kwargs_text(kwargs: dict) -> str:
    return ", ".join(f"{key}={value!r}" for key, value in kwargs.items())


# --------------------------------------------------------------------------------------------
# figures from the committed JSON results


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


# --------------------------------------------------------------------------------------------
# pages


def env_page(env_id: str, problems: list[DocstringProblem] | None = None) -> str:
    """The reStructuredText of ``env_id``'s page; docstring problems are appended to ``problems``."""
    from legged_envs.base import RENDER_KEYWORDS

    problems = [] if problems is None else problems
    facts = env_facts(env_id)
    doc, found = clean_docstring(inspect.getdoc(facts.cls) or "", qualname(facts.cls))
    problems += found
    intro, sections = split_sections(doc)
    lead, *description = "\n".join(intro).strip().split("\n\n", 1)
    steps = facts.max_episode_steps
    lines = [".. This page is generated by docs/_ext/legged_docs.py at build time; edit that, not this.", ""]
    lines += heading(env_id, "=")
    lines += [lead, ""]
    if facts.registered_kwargs:
        lines += [
            f"``{env_id}`` is ``{facts.cls.__name__}`` registered with ``{kwargs_text(facts.registered_kwargs)}``; "
            "the docstring on this page is the class's, for every id it is registered as.",
            "",
        ]
    lines += strip_section(env_id)
    summary = [
        ["Action space", literal(facts.action_space)],
        ["Observation space", literal(facts.observation_space)],
        ["Import", f'``import legged_envs; gymnasium.make("{env_id}")``'],
        [
            "Class",
            literal(qualname(facts.cls))
            + (f" with {literal(kwargs_text(facts.registered_kwargs))}" if facts.registered_kwargs else ""),
        ],
        ["Command (default range)", command_text(facts)],
        [
            "Control period",
            f"dt = {seconds(facts.timestep)} s x {facts.frame_skip} = {seconds(facts.dt)} s ({fmt(1 / facts.dt)} Hz)",
        ],
        ["Max episode steps", f"{steps} ({fmt(steps * facts.dt)} s)" if steps else "none"],
        [
            "Render modes",
            "``human``, ``rgb_array``, ``depth_array``" + (f" at {facts.render_fps} fps" if facts.render_fps else ""),
        ],
        ["Expert", f"``{qualname(facts.expert)}`` (``legged_envs.baselines.make_expert(env)``)"],
    ]
    lines += list_table(summary, header=False, widths="25 75")
    if description:
        lines += heading("Description", "-")
        lines += [description[0].strip(), ""]
    parent = _page_of_parent(facts.cls)
    if parent:
        lines += [
            f"``{facts.cls.__name__}`` extends ``{facts.cls.__mro__[1].__name__}``: what the docstring "
            f"below gives as that class's is on :doc:`{parent} </{ENVS}/{parent}>`'s page.",
            "",
        ]
    for title, body in sections:
        lines += heading(title, "-")
        lines += [drop_run_in("\n".join(body).strip()), ""]

    lines += heading("Observation names", "-")
    lines += [
        f"``env.unwrapped.observation_names``, in order ({len(facts.observation_names)} entries; "
        "``legged_envs.base.ObservationIndex`` gives each entry's position by name):",
        "",
        ".. hlist::",
        "   :columns: 3",
        "",
    ]
    lines += [f"   * ``{i}`` ``{name}``" for i, name in enumerate(facts.observation_names)]
    lines.append("")

    lines += heading("Constructor keywords", "-")
    lines += [
        f'``gymnasium.make("{env_id}", **kwargs)`` passes them to ``{qualname(facts.cls)}``; the defaults are '
        "the class's (``inspect.signature``)"
        + (", and this id registers the last column's values" if facts.registered_kwargs else "")
        + ".",
        "",
    ]
    rows = [["keyword", "default"] + (["this id"] if facts.registered_kwargs else [])]
    for name, parameter in list(facts.signature.parameters.items())[1:]:
        if parameter.kind is parameter.VAR_KEYWORD:
            row = [
                f"``**{name}``",
                "the rendering keywords of Gymnasium's ``MujocoEnv`` ("
                + ", ".join(literal(key) for key in RENDER_KEYWORDS)
                + ")",
            ]
        else:
            default = "(required)" if parameter.default is parameter.empty else literal(repr(parameter.default))
            row = [literal(name), default]
        if facts.registered_kwargs:
            row.append(literal(repr(facts.registered_kwargs[name])) if name in facts.registered_kwargs else "")
        rows.append(row)
    lines += list_table(rows)

    lines += heading("Expert", "-")
    expert_doc, found = clean_docstring(first_paragraph(inspect.getdoc(facts.expert) or ""), qualname(facts.expert))
    problems += found
    lines += [
        f"``{qualname(facts.expert)}``: {expert_doc.strip()}",
        "",
        ".. code-block:: python",
        "",
        "   import gymnasium as gym",
        "   import legged_envs  # noqa: F401  (registers the ids)",
        "   import baselines",
        "",
        f'   env = gym.make("{env_id}")',
        "   expert = legged_envs.baselines.make_expert(env)  # built from env.unwrapped.design_constants",
        "   obs, info = env.reset(seed=0)",
        "   expert.reset()",
        "   obs, reward, terminated, truncated, info = env.step(expert.act(obs))",
        "",
        "What the expert adds to its paper, and each addition's measurement: :doc:`/experts`.",
        "",
    ]

    lines += heading("The expert's figures", "-")
    lines += ["Every figure below is read at build time from a committed JSON file under ``reports/``.", ""]
    lines += heading("Benchmark", "~")
    lines += benchmark_section(env_id)
    for title, section in (
        ("Cost of transport", cost_of_transport_section(env_id)),
        ("Gait choice on a speed ramp", gait_choice_section(env_id)),
        ("Learning study", study_section(env_id)),
    ):
        if section:
            lines += heading(title, "~")
            lines += section

    lines += heading("Reports", "-")
    about = list(REPORTS_ABOUT.get(env_id, []))
    about.append(("benchmark/report.md", "experts and learned policies on the same seeds, with robustness sweeps"))
    if study_section(env_id):
        about.append(("study/report.md", "the learning study: learned policies against the experts"))
        about.append(("study/residual_start.md", "how a residual run starts: the early dip"))
    for path, what in about:
        lines.append(f"* {report_link(path)}: {what}")
    lines.append("")

    lines += heading("Version history", "-")
    lines += [
        f"* v0: initial release (``legged_envs`` {_version()}).",
        "",
        "As in Gymnasium, the version suffix changes whenever a change could change results: the "
        "dynamics (the model or the simulation), the reward, the observation, the termination or "
        "the action's mapping get a new version (``-v1``), and this list says what changed.",
        "",
    ]
    return "\n".join(lines)


def _page_of_parent(cls: type) -> str | None:
    """The first id registered with the direct base class of ``cls`` and no keywords, if any."""
    import gymnasium as gym

    import legged_envs

    base = cls.__mro__[1]
    for env_id in legged_envs.ENV_IDS:
        spec = gym.spec(env_id)
        if spec.entry_point == f"{base.__module__}:{base.__qualname__}" and not spec.kwargs:
            return env_id
    return None


def _version() -> str:
    import legged_envs

    return legged_envs.__version__


def overview_table() -> str:
    """The table of every id for ``envs/index.rst``, and the toctree of their pages."""
    import legged_envs

    rows = [["id", "action / observation size", "command (default range)", "control rate, episode", "expert"]]
    for env_id in legged_envs.ENV_IDS:
        facts = env_facts(env_id)
        rows.append(
            [
                f":doc:`{env_id} </{ENVS}/{env_id}>`",
                f"{_shape(facts.action_space)} / {_shape(facts.observation_space)}",
                command_text(facts),
                f"{fmt(1 / facts.dt)} Hz, {fmt(facts.max_episode_steps * facts.dt)} s",
                literal(facts.expert.__name__),
            ]
        )
    lines = list_table(rows)
    lines += [".. toctree::", "   :hidden:", ""] + [f"   /{ENVS}/{env_id}" for env_id in legged_envs.ENV_IDS] + [""]
    return "\n".join(lines)


def _shape(space_repr: str) -> str:
    match = re.search(r"\((\d+),\)", space_repr)
    return match[1] if match else space_repr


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
# writing


def write_if_changed(path: Path, text: str) -> None:
    """Write ``text`` unless ``path`` already holds it (Sphinx rereads only changed sources)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


_DELIMITER_ROW = re.compile(r"^\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*$")
_BARRED_WORD = re.compile(r"(?<=\s)\|(\w+)\|(?=\s)")


def _cells(row: str) -> int:
    """Cells of a Markdown table row: its unescaped ``|`` outside code spans, less the outer two."""
    bare = re.sub(r"`[^`]*`", "", row).replace(r"\|", "")
    return bare.strip().strip("|").count("|") + 1


def repair_tables(text: str, where: str) -> tuple[str, list[str]]:
    """``text`` with the header rows that ``|x|`` (an absolute value written with bars) splits
    into more cells than their delimiter row has escaped, so that the table renders; and the
    problems found."""
    lines = text.splitlines(keepends=True)
    problems = []
    for i in range(1, len(lines)):
        if not _DELIMITER_ROW.match(lines[i].strip()) or _cells(lines[i - 1]) == _cells(lines[i]):
            continue
        repaired = _BARRED_WORD.sub(r"\\|\1\\|", lines[i - 1])
        if _cells(repaired) == _cells(lines[i]):
            problems.append(
                f"{where}:{i}: a table header's cells split by an unescaped |x| "
                f"({_cells(lines[i - 1])} cells against {_cells(lines[i])} columns; escaped in the rendered copy)"
            )
            lines[i - 1] = repaired
    return "".join(lines), problems


def copy_reports(target: Path) -> tuple[list[Path], list[str]]:
    """Mirror ``reports/`` (Markdown, figures, videos; no run directories) into ``target``;
    return the files and the Markdown problems worked around in the copies."""
    wanted = {".md", ".png", ".mp4"}
    copied, problems = [], []
    for source in sorted(REPORTS.rglob("*")):
        relative = source.relative_to(REPORTS)
        if not source.is_file() or source.suffix not in wanted or "runs" in relative.parts[:-1]:
            continue
        destination = target / relative
        if source.suffix == ".md":
            text, found = repair_tables(source.read_text(), f"reports/{relative.as_posix()}")
            problems += found
            write_if_changed(destination, text)
        elif not destination.exists() or destination.stat().st_mtime < source.stat().st_mtime:
            destination.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, destination)
        copied.append(relative)
    keep = set(copied)
    for stale in [p for p in target.rglob("*") if p.is_file() and p.relative_to(target) not in keep]:
        stale.unlink()
    return copied, problems


def generate(docs: Path = DOCS) -> tuple[list[DocstringProblem], list[str]]:
    """Write every generated file of the site under ``docs``; return the problems worked around
    in the docstrings and in the reports' Markdown."""
    import legged_envs

    problems: list[DocstringProblem] = []
    for env_id in legged_envs.ENV_IDS:
        write_if_changed(docs / ENVS / f"{env_id}.rst", env_page(env_id, problems))
    generated = docs / GENERATED
    write_if_changed(generated / "envs_overview.rst", overview_table())
    write_if_changed(generated / "residual_table.rst", residual_table())
    write_if_changed(generated / "study_table.rst", study_table())
    _, report_problems = copy_reports(generated / "reports")
    write_if_changed(
        generated / "docstring_problems.txt",
        "".join(f"{problem}\n" for problem in dict.fromkeys(str(p) for p in problems)),
    )
    write_if_changed(generated / "report_problems.txt", "".join(f"{problem}\n" for problem in report_problems))
    return problems, report_problems


# --------------------------------------------------------------------------------------------
# the Sphinx extension


def _generate_on_config(app, config) -> None:
    from sphinx.util import logging

    logger = logging.getLogger(__name__)
    problems, report_problems = generate(Path(app.srcdir))
    for problem in dict.fromkeys(str(p) for p in problems):
        logger.info("legged_docs: docstring problem worked around: %s", problem)
    for problem in report_problems:
        logger.info("legged_docs: report problem worked around: %s", problem)


def _report_links_to_pages(app, doctree) -> None:
    """Point Markdown links to ``../reports/<path>.md`` (the form a repository browser follows)
    at the rendered copies under ``_generated/reports``. MyST makes such a link to a file outside
    the source folder a document reference to the file's path (without ``.md``), or a download
    link; both become references to the copy."""
    from docutils import nodes
    from sphinx import addnodes

    env = app.env
    for node in list(doctree.findall(addnodes.pending_xref)):
        if node.get("reftype") != "myst" or node.get("refdomain") != "doc":
            continue
        target = Path(node["reftarget"] + ".md")
        if target.is_absolute() and target.resolve().is_relative_to(REPORTS):
            node["reftarget"] = report_doc(str(target.resolve().relative_to(REPORTS)))[1:]
    for node in list(doctree.findall(addnodes.download_reference)):
        _, path = env.relfn2path(node["reftarget"], env.docname)
        path = Path(path).resolve()
        if path.suffix != ".md" or not path.is_relative_to(REPORTS):
            continue
        xref = addnodes.pending_xref(
            "",
            refdomain="doc",
            reftarget=report_doc(str(path.relative_to(REPORTS)))[1:],
            reftargetid=None,
            refdoc=env.docname,
            reftype="myst",
            refexplicit=node.get("refexplicit", True),
        )
        for child in node.children:
            if isinstance(child, nodes.Element):
                child["classes"] = [c for c in child["classes"] if c != "download"]
        xref.extend(node.children)
        node.replace_self(xref)


def setup(app) -> dict[str, Any]:
    app.connect("config-inited", _generate_on_config)
    # before Sphinx's download collector (priority 500) copies the files as downloads
    app.connect("doctree-read", _report_links_to_pages, priority=100)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
