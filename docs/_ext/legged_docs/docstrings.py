"""The env classes' docstrings as page sections: the blocks docutils warns about escaped or
shown literally (the build runs with warnings as errors), and the sections split at the bold
run-in headings."""

from __future__ import annotations

import io
import re
from dataclasses import dataclass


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
