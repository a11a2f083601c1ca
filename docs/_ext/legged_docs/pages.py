"""The environment pages (``envs/<id>.rst``) and the overview of the ids, from the registry, an
instance of each id, its class's docstring and the committed results."""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass

import numpy as np

from .docstrings import DocstringProblem, clean_docstring, drop_run_in, first_paragraph, split_sections
from .figures import benchmark_section, cost_of_transport_section, gait_choice_section, strip_section, study_section
from .rst import ENVS, fmt, heading, list_table, literal, report_link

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


def env_page(env_id: str, problems: list[DocstringProblem] | None = None) -> str:
    """The reStructuredText of ``env_id``'s page; docstring problems are appended to ``problems``."""
    problems = [] if problems is None else problems
    facts = env_facts(env_id)
    doc, found = clean_docstring(inspect.getdoc(facts.cls) or "", qualname(facts.cls))
    problems += found
    intro, sections = split_sections(doc)
    lines = [".. This page is generated by docs/_ext/legged_docs/ at build time; edit that, not this.", ""]
    lines += _head_lines(facts, intro)
    for title, body in sections:
        lines += heading(title, "-")
        lines += [drop_run_in("\n".join(body).strip()), ""]
    lines += _observation_names_section(facts)
    lines += _keywords_section(facts)
    lines += _expert_section(facts, problems)
    lines += _figures_section(env_id)
    lines += _reports_section(env_id)
    lines += _version_section()
    return "\n".join(lines)


def _head_lines(facts: EnvFacts, intro: list[str]) -> list[str]:
    """The title, the docstring's lead, the image strip, the summary table, the description."""
    env_id = facts.env_id
    lead, *description = "\n".join(intro).strip().split("\n\n", 1)
    lines = heading(env_id, "=")
    lines += [lead, ""]
    if facts.registered_kwargs:
        lines += [
            f"``{env_id}`` is ``{facts.cls.__name__}`` registered with ``{kwargs_text(facts.registered_kwargs)}``; "
            "the docstring on this page is the class's, for every id it is registered as.",
            "",
        ]
    lines += strip_section(env_id)
    lines += list_table(_summary_rows(facts), header=False, widths="25 75")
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
    return lines


def _summary_rows(facts: EnvFacts) -> list[list[str]]:
    """The summary table's rows, in the manner of Gymnasium's environment pages."""
    steps = facts.max_episode_steps
    return [
        ["Action space", literal(facts.action_space)],
        ["Observation space", literal(facts.observation_space)],
        ["Import", f'``import legged_envs; gymnasium.make("{facts.env_id}")``'],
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


def _observation_names_section(facts: EnvFacts) -> list[str]:
    lines = heading("Observation names", "-")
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
    return lines


def _keywords_section(facts: EnvFacts) -> list[str]:
    """The constructor's keywords, their defaults and the values the id registers."""
    from legged_envs.base import RENDER_KEYWORDS

    lines = heading("Constructor keywords", "-")
    lines += [
        f'``gymnasium.make("{facts.env_id}", **kwargs)`` passes them to ``{qualname(facts.cls)}``; the defaults are '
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
    return lines + list_table(rows)


def _expert_section(facts: EnvFacts, problems: list[DocstringProblem]) -> list[str]:
    """The expert's class, the first paragraph of its docstring and how to run it."""
    expert_doc, found = clean_docstring(first_paragraph(inspect.getdoc(facts.expert) or ""), qualname(facts.expert))
    problems += found
    return [
        *heading("Expert", "-"),
        f"``{qualname(facts.expert)}``: {expert_doc.strip()}",
        "",
        ".. code-block:: python",
        "",
        "   import gymnasium as gym",
        "   import legged_envs  # registers the ids",
        "   from legged_envs import baselines",
        "",
        f'   env = gym.make("{facts.env_id}")',
        "   expert = baselines.make_expert(env)  # built from env.unwrapped.design_constants",
        "   obs, info = env.reset(seed=0)",
        "   expert.reset()",
        "   obs, reward, terminated, truncated, info = env.step(expert.act(obs))",
        "",
        "What the expert adds to its paper, and each addition's measurement: :doc:`/experts`.",
        "",
    ]


def _figures_section(env_id: str) -> list[str]:
    """The expert's figures, every one read from a committed JSON file."""
    lines = heading("The expert's figures", "-")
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
    return lines


def _reports_section(env_id: str) -> list[str]:
    lines = heading("Reports", "-")
    about = list(REPORTS_ABOUT.get(env_id, []))
    about.append(("benchmark/report.md", "experts and learned policies on the same seeds, with robustness sweeps"))
    if study_section(env_id):
        about.append(("study/report.md", "the learning study: learned policies against the experts"))
        about.append(("study/residual_start.md", "how a residual run starts: the early dip"))
    for path, what in about:
        lines.append(f"* {report_link(path)}: {what}")
    lines.append("")
    return lines


def _version_section() -> list[str]:
    return [
        *heading("Version history", "-"),
        f"* v0: initial release (``legged_envs`` {_version()}).",
        "",
        "As in Gymnasium, the version suffix changes whenever a change could change results: the "
        "dynamics (the model or the simulation), the reward, the observation, the termination or "
        "the action's mapping get a new version (``-v1``), and this list says what changed.",
        "",
    ]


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
