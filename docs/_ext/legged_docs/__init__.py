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

from .docstrings import (
    DocstringProblem,
    clean_docstring,
    docutils_problems,
    drop_run_in,
    first_paragraph,
    split_sections,
)
from .extension import copy_reports, generate, repair_tables, setup, write_if_changed
from .figures import figure_value, residual_table, study_table
from .pages import EnvFacts, env_facts, env_page, overview_table
from .rst import fmt, fmt_ci

__all__ = [
    "DocstringProblem",
    "EnvFacts",
    "clean_docstring",
    "copy_reports",
    "docutils_problems",
    "drop_run_in",
    "env_facts",
    "env_page",
    "figure_value",
    "first_paragraph",
    "fmt",
    "fmt_ci",
    "generate",
    "overview_table",
    "repair_tables",
    "residual_table",
    "setup",
    "split_sections",
    "study_table",
    "write_if_changed",
]
