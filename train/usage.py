"""How the training commands report bad input: one line, exit code 2, no traceback.

:class:`UsageError` is raised wherever an input is found wrong (a flag, a hyperparameter, a run
directory); the command's ``main`` prints it as ``<prog>: error: <message>`` and returns 2.
:func:`require_train_extra` is the first thing such a ``main`` does, so that a command installed
without the ``train`` extra (SB3, sb3-contrib, torch) says so instead of ending in a traceback.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys

#: the top-level modules of the ``train`` extra of pyproject.toml
TRAIN_EXTRA_MODULES = ("stable_baselines3", "sb3_contrib", "torch")


class UsageError(Exception):
    """A problem with the command line or the inputs: reported as one line, exit code 2."""


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` shows each flag's default, except where there is none to show (None, False,
    empty) and for flags that take no value (``store_true`` / ``store_false`` / ``store_const``:
    the flag's help says what giving it does; ``--no-progress-bar``'s default True is the bar's)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False or action.default in ([], ""):
            return action.help
        if action.nargs == 0:  # a switch: its default is the opposite of what the flag does
            return action.help
        return super()._get_help_string(action)


def report(prog: str, exc: UsageError) -> int:
    """Print ``exc`` as one line on stderr; returns the exit code 2."""
    print(f"{prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
    return 2


def require_train_extra(prog: str) -> None:
    """Raise :class:`UsageError` naming the ``train`` extra if one of its modules is not installed."""
    missing = [name for name in TRAIN_EXTRA_MODULES if importlib.util.find_spec(name) is None]
    if missing:
        raise UsageError(
            f"{prog} needs the 'train' extra (missing {', '.join(missing)}): pip install 'legged_envs[train]'"
        )
