"""Small reStructuredText helpers and the site's paths: figures formatted as the reports print
them, headings, ``list-table`` directives, links to the rendered reports, the committed JSON."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parents[2]
REPO = DOCS.parent
REPORTS = REPO / "reports"
#: the folder of the build-time files other than the env pages
GENERATED = "_generated"
#: the folder of the env pages (generated, next to the committed envs/index.rst)
ENVS = "envs"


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
