"""Writing the generated files, and the Sphinx side: generation at ``config-inited``, the
Markdown pages' links to ``../reports/`` pointed at the rendered copies, the ``report-figure``
role."""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Any

from .docstrings import DocstringProblem
from .figures import figure_value, residual_table, study_table
from .pages import env_page, overview_table
from .rst import DOCS, ENVS, GENERATED, REPORTS, fmt, report_doc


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


def report_figure_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    """``{report-figure}`PATH#SELECTOR``` (MyST) or ``:report-figure:`PATH#SELECTOR``` (RST): the
    figure :func:`figures.figure_value` reads from a committed report's JSON, formatted as the
    reports print it; a reference that does not resolve is an error of the build."""
    from docutils import nodes

    try:
        value = figure_value(text)
    except KeyError as error:
        message = inliner.reporter.error(f"report-figure: {error.args[0]}", line=lineno)
        return [inliner.problematic(rawtext, rawtext, message)], [message]
    return [nodes.Text(fmt(value))], []


def setup(app) -> dict[str, Any]:
    app.connect("config-inited", _generate_on_config)
    app.add_role("report-figure", report_figure_role)
    # before Sphinx's download collector (priority 500) copies the files as downloads
    app.connect("doctree-read", _report_links_to_pages, priority=100)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
