"""The documentation site's generated pages (docs/_ext/legged_docs/), without building the site:
a page per registered id, with its summary, observation names, keywords and version history, and
the committed image strip it shows. ``./tasks.sh docs`` builds the site itself."""

import importlib.util
import inspect
import json
import re
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import legged_envs

DOCS = Path(__file__).resolve().parents[1] / "docs"


def load_generator():
    """The package ``docs/_ext/legged_docs`` as Sphinx loads it (``docs/conf.py`` puts ``_ext`` first
    on the path)."""
    spec = importlib.util.spec_from_file_location(
        "legged_docs",
        DOCS / "_ext" / "legged_docs" / "__init__.py",
        submodule_search_locations=[str(DOCS / "_ext" / "legged_docs")],
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses and the package's modules look it up
    spec.loader.exec_module(module)
    return module


legged_docs = load_generator()


@pytest.mark.parametrize("env_id", legged_envs.ENV_IDS)
def test_a_page_per_id_with_its_tables(env_id):
    problems = []
    page = legged_docs.env_page(env_id, problems)
    env = gym.make(env_id)
    try:
        base = env.unwrapped
        assert page.splitlines()[2:4] == [env_id, "=" * len(env_id)]
        assert f'gymnasium.make("{env_id}")' in page
        assert f"``{env.observation_space!r}``" in page
        assert f"``{env.action_space!r}``" in page
        # the docstring's sections (its bold run-in headings), the generated ones
        doc, _ = legged_docs.clean_docstring(inspect.getdoc(type(base)), env_id)
        titles = [title for title, _ in legged_docs.split_sections(doc)[1]]
        assert "Observation" in titles
        for title in [*titles, "Observation names", "Constructor keywords", "Expert", "Version history"]:
            assert f"\n{title}\n{'-' * len(title)}\n" in page, title
        for index, name in enumerate(base.observation_names):
            assert f"   * ``{index}`` ``{name}``" in page
        for name in base.command_names:
            assert f"``{name}``: " in page
        for name in list(inspect.signature(type(base).__init__).parameters)[1:]:
            assert f"``{name}``" in page or f"``**{name}``" in page
        assert "/images/" + env_id + ".png" in page
        assert "reports/benchmark/report.md" in page
    finally:
        env.close()
    assert all(problem.shown_as for problem in problems)


@pytest.mark.parametrize("env_id", legged_envs.ENV_IDS)
def test_every_id_has_its_committed_image_strip(env_id):
    png = DOCS / "images" / f"{env_id}.png"
    record = json.loads((DOCS / "images" / f"{env_id}.json").read_text())
    assert png.stat().st_size < 150_000
    assert record["env_id"] == env_id
    assert len(record["command"]) == len(record["command_names"])


def test_overview_links_every_page():
    table = legged_docs.overview_table()
    for env_id in legged_envs.ENV_IDS:
        assert f":doc:`{env_id} </envs/{env_id}>`" in table
        assert f"   /envs/{env_id}" in table


def test_docstring_blocks_docutils_warns_about_are_escaped_or_literal():
    pytest.importorskip("docutils")
    doc = "\n".join(
        [
            "Title line.",
            "",
            "Falls when |pitch| > ``max_tilt`` (``|x|`` stays).",
            "",
            "===== =====",
            "a     b",
            "===== =====",
            "0     too long for its column here",
            "1     x",
            "===== =====",
            "",
            "**Reward**: fine.",
        ]
    )
    # the table's first column overflows: "Text in column margin"
    doc = doc.replace("0     too long", "0toolongforcolumn too long")
    text, problems = legged_docs.clean_docstring(doc, "example")
    assert sorted(p.shown_as for p in problems) == ["as a literal block", "with its | escaped"]
    assert r"\|pitch\|" in text and "``|x|``" in text
    assert ".. code:: text\n\n   =====" in text
    assert legged_docs.docutils_problems(text) == []
    intro, sections = legged_docs.split_sections(text)
    assert [title for title, _ in sections] == ["Reward"]
    assert legged_docs.drop_run_in("**Reward**: fine.") == "Fine."
    assert legged_docs.drop_run_in("**Action** (normalized)") == "**Action** (normalized)"


def test_report_table_headers_split_by_bars_are_escaped_in_the_copy():
    text = "| a | worst |e| here | b |\n|---|---|---|\n| 1 | 2 | 3 |\n\n| fine | `|x|` |\n|---|---|\n"
    repaired, problems = legged_docs.repair_tables(text, "r.md")
    assert repaired.splitlines()[0] == r"| a | worst \|e\| here | b |"
    assert repaired.splitlines()[4:] == text.splitlines()[4:]
    assert len(problems) == 1 and problems[0].startswith("r.md:1:")


def test_the_readme_results_tables_are_the_reports_json():
    """README.md's results tables are generated from the committed reports' JSON: a report rerun
    without ``python -m legged_envs.train.readme_results`` fails here instead of leaving a stale copy."""
    from legged_envs.train import readme_results

    assert readme_results.main(["--check"]) == 0


def test_the_readme_results_block_is_found_only_between_its_two_markers(tmp_path):
    from legged_envs.train import readme_results

    text = f"head\n{readme_results.BEGIN}\nold\n{readme_results.END}\ntail\n"
    assert readme_results.replaced(text, "NEW") == "head\nNEW\ntail\n"
    stale = tmp_path / "README.md"
    stale.write_text(text)
    assert readme_results.main(["--check", "--readme", str(stale)]) == 1  # "old" is not the tables
    with pytest.raises(ValueError, match="exactly one"):
        readme_results.replaced("no markers", "NEW")


def _cell(final: float, expert: float, p: tuple[float, float, float], steps: int | None, budget: int, seeds: int):
    return {
        "budget_steps": budget,
        "n_seeds": seeds,
        "n_seeds_planned": 5,
        "final_iqm": {"point": final, "ci_low": final - 50, "ci_high": final + 50},
        "expert_iqm": expert,
        "prob_improvement_vs_expert": dict(zip(("point", "ci_low", "ci_high"), p, strict=True)),
        "steps_to_expert": steps,
        "normalized_score": final / expert,
    }


def test_the_readme_states_the_studys_answer_only_once_the_primary_cells_are_complete():
    """Two sentences from study.json's figures when every primary cell has its seeds; a line saying
    how far the grid is before, even when all the primary cells that have runs are complete."""
    from legged_envs.train import readme_results

    hopper, trot, rabbit = readme_results.PRIMARY
    study = {
        "runs_finished": 30,
        "runs_planned": 33,
        "planned": {env_id: {"ppo_scratch": 5, "ppo_residual": 5} for env_id in readme_results.PRIMARY},
        "environments": {
            hopper: {
                "ppo_scratch": _cell(1307, 968, (1.0, 1.0, 1.0), 380_000, 1_000_000, 5),
                "ppo_residual": _cell(1103, 968, (1.0, 1.0, 1.0), 50_000, 300_000, 5),
            },
            trot: {
                "ppo_scratch": _cell(1004, 1723, (0.0, 0.0, 0.0), None, 1_000_000, 5),
                "ppo_residual": _cell(1800, 1723, (0.92, 0.6, 1.0), 120_000, 300_000, 5),
            },
            rabbit: {
                "ppo_scratch": _cell(635, 5046, (0.0, 0.0, 0.0), None, 1_000_000, 5),
                "ppo_residual": _cell(4242, 5046, (0.88, 0.6, 1.0), None, 300_000, 5),  # 0.88 < 0.9: missed
            },
        },
    }
    (text,) = readme_results.answer(study)
    assert text.count(". ") == 1 and text.endswith(".")  # two sentences
    assert "on 2 of 3 primary robots" in text and "scratch PPO at 1,000,000 on 1 " in text
    assert f"`{rabbit}` 4242 against 5046, P(beats expert) 0.88 [0.60, 1.00]" in text
    assert f"`{hopper}` 50,000 against 380,000 steps, normalized score 1.14 at 300,000" in text
    assert f"`{trot}` 120,000 against not within 1,000,000 steps" in text
    study["planned"][trot]["ppo_bc"] = 5  # a primary cell with no finished run yet
    assert readme_results.answer(study) == [
        "The answer is stated here once the primary robots' cells are complete: 30 of 33 runs of the grid have "
        "finished."
    ]
    del study["planned"]  # a study.json from before the grid's cells were recorded
    assert not readme_results.primary_complete(study)


def test_a_report_made_on_several_checkouts_names_each_stack_once_with_its_commits():
    from legged_envs.stack import stacks_line

    base = {"python": "3.11.7", "mujoco": "4.2.0", "numpy": "2.4.6"}
    line = stacks_line([{**base, "commit": "b" * 40}, {**base, "commit": "a" * 40}, {**base, "commit": "b" * 40}])
    assert line == f"Stack: mujoco 4.2.0, numpy 2.4.6, Python 3.11.7; commits {'a' * 12}, {'b' * 12}"
    other = stacks_line([{**base, "commit": "a" * 40}, {**base, "mujoco": "4.0.1", "commit": "a" * 40}])
    assert other.count("Stack:") == 2 and "mujoco 4.0.1" in other and "commits" not in other
    assert stacks_line([]) == "no stack recorded"


#: a ``report-figure`` role in a Markdown (MyST) or reStructuredText page
FIGURE_ROLE = re.compile(r"(?:\{report-figure\}|:report-figure:)`([^`]+)`")


def quoted_figures() -> list[tuple[str, str]]:
    return [
        (page.relative_to(DOCS).as_posix(), reference)
        for page in sorted([*DOCS.glob("*.md"), *DOCS.glob("*.rst")])
        for reference in FIGURE_ROLE.findall(page.read_text())
    ]


def test_every_figure_the_pages_quote_is_in_a_committed_report():
    """The pages' prose quotes measured figures only through the ``report-figure`` role, which reads
    them from the committed reports' JSON: a rerun that renames or drops a quoted value fails here
    (and the build, with warnings as errors), instead of leaving a stale copy."""
    figures = quoted_figures()
    assert figures, "no page quotes a report-figure"
    missing = []
    for page, reference in figures:
        try:
            legged_docs.figure_value(reference)
        except KeyError as error:
            missing.append(f"{page}: {error.args[0]}")
    assert missing == []


def test_a_figure_reference_that_does_not_resolve_is_refused():
    value = legged_docs.figure_value("quadruped/cost_of_transport.json#rows[gait=trot,speed=1.0].speed")
    assert value == 1.0
    for reference in (
        "quadruped/no_such_report.json#rows",
        "quadruped/cost_of_transport.json#no_such_key",
        "quadruped/cost_of_transport.json#rows[gait=trot,speed=99].speed",  # no row
        "quadruped/cost_of_transport.json#rows[gait=trot].speed",  # many rows
        "quadruped/cost_of_transport.json#rows",  # not one figure
    ):
        with pytest.raises(KeyError, match="quadruped/"):
            legged_docs.figure_value(reference)


def test_the_study_report_and_the_readme_state_the_same_answer_from_study_json():
    """Both print ``study_answer.answer`` of the committed ``study.json``: a report rendered before
    the last runs, or a README left stale, differs."""
    from legged_envs.train import study_answer

    study = json.loads((DOCS.parent / "reports" / "study" / "study.json").read_text())
    lines = study_answer.answer(study)
    assert lines and lines[0] in (DOCS.parent / "README.md").read_text()
    if study_answer.primary_complete(study):
        assert lines[0].startswith("**The answer.**")
        assert lines[0] in (DOCS.parent / "reports" / "study" / "report.md").read_text()
