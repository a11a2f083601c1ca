"""Gait plots, one module per environment module, named after it (``legged_envs.train.gait_plots.quadruped``
for ``legged_envs.quadruped``). Each defines ``plot_gait(trace, path)``, which only draws from a
:class:`~legged_envs.rollout.Trace` (geometry from the trace's design constants)."""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

import gymnasium as gym

__all__ = ["for_env"]


def for_env(env_id: str) -> ModuleType | None:
    """The gait-plot module of ``env_id``, None if the suite has none for its env module."""
    module_name = gym.spec(env_id).entry_point.split(":")[0].rsplit(".", 1)[-1]
    name = f"{__name__}.{module_name}"
    # find_spec only looks the module up; an error inside it surfaces at import, not hidden
    return importlib.import_module(name) if importlib.util.find_spec(name) is not None else None
