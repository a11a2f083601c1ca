"""The software stack a figure is made on: the versions of the libraries whose numerics or
algorithms decide it, and the commit of this repository.

Every report, ``results.json`` and run manifest records :func:`stack`, so a figure that moves can
be told a regression from an upgrade; a report re-rendered from its results keeps the recorded
stack. The versions are read from the installed distributions' metadata, so nothing is imported.
"""

from __future__ import annotations

import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

#: the distributions recorded, in the order :func:`stack_line` names them
PACKAGES = ("mujoco", "gymnasium", "numpy", "stable-baselines3", "torch")
#: the folders whose uncommitted edits make a commit not the code that ran ("-dirty")
SOURCE_FOLDERS = ("legged_envs", "baselines", "train", "assets")


def versions() -> dict[str, str | None]:
    """``{distribution: version}`` of :data:`PACKAGES`, None for one not installed."""
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def commit() -> str | None:
    """The checkout's commit, with ``-dirty`` when its source folders have uncommitted edits;
    None outside a git checkout (an installed wheel)."""
    root = Path(__file__).resolve().parent.parent

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True, check=True, timeout=10
        ).stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != root:
            return None
        head = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no", "--", *SOURCE_FOLDERS)
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("-dirty" if dirty else "")


def stack() -> dict[str, Any]:
    """``{"python", <each of PACKAGES>, "commit"}``: what a results file records."""
    return {"python": platform.python_version(), **versions(), "commit": commit()}


def _short(sha: str | None) -> str:
    return sha[:12] + sha[40:] if sha else "unknown"


def _libraries(s: dict[str, Any]) -> str:
    return ", ".join(f"{name} {s[name]}" for name in PACKAGES if s.get(name)) + f", Python {s.get('python')}"


def stack_line(recorded: dict[str, Any] | None = None) -> str:
    """One line naming the stack (``recorded``, else this process's), for a report's header."""
    s = stack() if recorded is None else recorded
    return f"Stack: {_libraries(s)}; commit {_short(s.get('commit'))}"


def stacks_line(recorded: list[dict[str, Any]]) -> str:
    """One line naming several recorded stacks (a report made of runs from several checkouts): the
    stacks that differ only in their commit share one entry, which lists the commits."""
    commits: dict[str, list[str]] = {}
    for s in recorded:
        commits.setdefault(_libraries(s), [])
        if _short(s.get("commit")) not in commits[_libraries(s)]:
            commits[_libraries(s)].append(_short(s.get("commit")))
    if not commits:
        return "no stack recorded"
    return "; ".join(
        f"Stack: {libs}; commit{'s' if len(shas) > 1 else ''} {', '.join(sorted(shas))}"
        for libs, shas in sorted(commits.items())
    )
