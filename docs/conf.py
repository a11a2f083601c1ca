"""Sphinx configuration of the documentation site: ``./tasks.sh docs`` builds it into
``docs/_build/html`` with warnings as errors.

The environment pages (``envs/<id>.rst``), the tables read from the committed results and the
rendered copies of ``reports/`` are written at the start of each build by the local extension
the package ``docs/_ext/legged_docs/``; none of them is committed.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

import legged_envs  # noqa: E402

project = "legged_envs"
author = "the legged_envs authors"
copyright = "the legged_envs authors, MIT licence"
version = release = legged_envs.__version__

extensions = ["myst_parser", "legged_docs"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
# the Markdown pages' headings get anchors (``page.md#heading`` links resolve)
myst_heading_anchors = 3

html_theme = "furo"
html_title = f"legged_envs {release}"
html_static_path = ["_static"]
html_css_files = ["legged.css"]
