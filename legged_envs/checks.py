"""The checks at the door of every environment of the suite: where the packaged files are,
keyword values (finite, positive, named), reward weights, command ranges, actions, a model's
named elements, observation entries by name, and whether a render mode can have a display.

Each check raises one line that names what was wrong and what is expected. :mod:`legged_envs.base`
builds on them; they import nothing from it.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np


def asset_path(file_name: str) -> str:
    """Absolute path of a model file shipped in the package's ``assets`` folder."""
    return str(resources.files("legged_envs.assets").joinpath(file_name))


def resolve_model_path(xml_file: str | None, default_file: str) -> str:
    """Resolve ``xml_file`` (``None``: the packaged default) to an existing file path."""
    path = Path(asset_path(default_file) if xml_file is None else xml_file).expanduser()
    if not path.is_file():
        raise FileNotFoundError(
            f"xml_file {str(path)!r} does not exist; pass the path of an MJCF file "
            f"or leave xml_file=None for the packaged model {default_file!r}"
        )
    return str(path.resolve())


def finite_keyword(name: str, value: Any, *, positive: bool = False, optional: bool = False) -> float | None:
    """``value`` as a float; ``ValueError`` naming the keyword ``name`` unless it is a finite number
    (and > 0 with ``positive``; ``None`` passes through with ``optional``)."""
    if optional and value is None:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number) or (positive and number <= 0.0):
        kind = "a positive finite number" if positive else "a finite number"
        raise ValueError(f"{name} must be {kind}{' or None' if optional else ''}, got {value!r}")
    return number


def weight_keyword(term: str) -> str:
    """The constructor keyword that sets the weight of reward term ``term`` (the suite's naming
    rule: ``energy_cost_weight`` for the energy term, ``<term>_reward_weight`` otherwise)."""
    return "energy_cost_weight" if term == "energy" else f"{term}_reward_weight"


#: MuJoCo object type of each kind of named model element (:attr:`LeggedMujocoEnv.model_elements`)
_ELEMENT_TYPES = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "joint": mujoco.mjtObj.mjOBJ_JOINT,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "sensor": mujoco.mjtObj.mjOBJ_SENSOR,
    "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR,
}


def check_model_elements(
    model: mujoco.MjModel | mujoco.MjSpec, required: Mapping[str, Iterable[str]], path: str, robot: str
) -> None:
    """``ValueError`` naming ``xml_file`` and the first missing elements unless ``model`` (compiled,
    or a spec before its edits) has every named element of ``required`` (kind -> names, kinds as
    in :data:`_ELEMENT_TYPES`)."""

    def has(kind: str, name: str) -> bool:
        if isinstance(model, mujoco.MjSpec):
            return getattr(model, kind)(name) is not None
        return mujoco.mj_name2id(model, _ELEMENT_TYPES[kind], name) != -1

    missing = [f"{kind} {name!r}" for kind, names in required.items() for name in names if not has(kind, name)]
    if missing:
        shown = ", ".join(missing[:4]) + (f" and {len(missing) - 4} more" if len(missing) > 4 else "")
        raise ValueError(
            f"xml_file {path!r} is not a {robot} model: it has no {shown}; pass a model with the robot's "
            f"named elements, or xml_file=None for the packaged one"
        )


def numeric_array(value: Any) -> np.ndarray:
    """``value`` as a float array, or an empty one when it is not numbers (strings and bools
    included: ``"0.5"`` and ``True`` are not speeds)."""
    raw = np.asarray(value, dtype=object)
    if raw.dtype.kind in "USb" or any(isinstance(v, str | bytes | bool | np.bool_) for v in raw.reshape(-1)):
        return np.empty(0)
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return np.empty(0)


def parse_command_range(command_range: Any, names: tuple[str, ...]) -> np.ndarray:
    """Return the command range as an array of shape ``(len(names), 2)`` (low, high)."""
    arr = numeric_array(command_range)
    if arr.shape == (2,) and len(names) == 1:
        arr = arr.reshape(1, 2)
    if arr.shape != (len(names), 2) or not np.isfinite(arr).all() or (arr[:, 0] > arr[:, 1]).any():
        raise ValueError(
            f"command_range must give a finite (low, high) pair with low <= high for each of "
            f"{list(names)}, i.e. shape {(len(names), 2)}; got {command_range!r}"
        )
    return arr


class ObservationIndex(dict):
    """Position of each named entry of an observation laid out as ``names``:
    ``index["pitch"]`` is an int, ``index.span("hip_x_1", "hip_x_4")`` the slice of the entries
    from one name to another, both included. Built from an environment's
    ``observation_names`` (or its ``design_constants["observation_names"]``)."""

    def __init__(self, names: Iterable[str]):
        super().__init__((name, i) for i, name in enumerate(names))

    def __missing__(self, name: str) -> int:
        raise KeyError(f"no observation entry named {name!r}; the entries are {list(self)}")

    def span(self, first: str, last: str) -> slice:
        """The entries from ``first`` to ``last``, both included."""
        start, stop = self[first], self[last] + 1
        if stop <= start:
            raise ValueError(f"observation entry {last!r} comes before {first!r}")
        return slice(start, stop)


def parse_reward_weights(weights: Mapping[str, Any]) -> dict[str, float]:
    """The reward weights as a dict of floats (term name -> weight); ``ValueError`` naming the
    term and its keyword (:func:`weight_keyword`) for a weight that is not a finite number."""
    parsed = {}
    for name, weight in weights.items():
        try:
            value = float(weight)
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):
            raise ValueError(
                f"the weight of reward term {name!r} ({weight_keyword(name)}) must be a finite number, got {weight!r}"
            )
        parsed[name] = value
    return parsed


def validate_normalized_action(
    action: Any, shape: tuple[int, ...], label: str, entry_names: tuple[str, ...] | None = None
) -> np.ndarray:
    """``action`` as a float array clipped to [-1, 1]; ``ValueError`` naming what is wrong for a
    non-numeric value, a wrong shape, or NaN/inf entries (``label`` names it in the message)."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{label} must be a numeric array of shape {shape}; got {action!r}") from exc
    if a.shape != shape:
        per_entry = f" (one entry per actuator: {list(entry_names)})" if entry_names else ""
        raise ValueError(f"{label} has shape {a.shape}, expected {shape}{per_entry}")
    finite = np.isfinite(a)
    if not finite.all():
        bad = np.flatnonzero(~finite.reshape(-1))
        names = f" ({[entry_names[i] for i in bad]})" if entry_names else ""
        raise ValueError(
            f"{label} entries {bad.tolist()}{names} are not finite: {a.reshape(-1)[bad].tolist()}; "
            f"{label}s must be finite numbers in [-1, 1] (values outside are clipped)"
        )
    return np.minimum(np.maximum(a, -1.0), 1.0)


def check_display(render_mode: str | None) -> None:
    """Refuse, in one line that says what to do, a render mode this machine cannot give: a window
    (``"human"``) without a display, and off-screen images with MuJoCo's default GLFW backend
    without a display (GLFW would abort the interpreter, or MuJoCo fail at the first frame)."""
    if render_mode is None or sys.platform != "linux" or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    if render_mode == "human":
        raise RuntimeError(
            "render_mode='human' needs a display and DISPLAY is not set: run on a desktop or under xvfb-run, "
            "or use render_mode='rgb_array' with MUJOCO_GL=egl"
        )
    if os.environ.get("MUJOCO_GL", "glfw").lower() == "glfw":
        raise RuntimeError(
            f"render_mode={render_mode!r} without a display needs off-screen OpenGL: set MUJOCO_GL=egl (or "
            "osmesa) in the environment before Python starts"
        )


#: the rendering keywords every environment forwards to Gymnasium's ``MujocoEnv``
RENDER_KEYWORDS = ("render_mode", "width", "height", "camera_id", "camera_name", "default_camera_config")
