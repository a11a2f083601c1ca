"""RABBIT's designed running gaits ([Morris06], Sec. 4) and the file that stores them.

A gait is the set of design values ``*`` of Sec. 4: the stance and flight Bézier control
points, the takeoff and landing angles, the landing CoM height and the post-impact state.
The shipped gaits live in ``baselines/data/rabbit_gaits.json``, one *family* per model
variant (:func:`model_key`: torso mass, reflected rotor inertia, joint friction), each gait
with the command and the settings of ``python -m legged_envs.train.studies.rabbit.gait_design`` that produced it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.fileio import atomic_write_json

GAITS_FILE = "rabbit_gaits.json"
WALKING_GAITS_FILE = "rabbit_walking_gaits.json"
TRANSITIONS_FILE = "rabbit_walk_run_transitions.json"


@dataclass
class Gait:
    """One designed periodic running gait (the design values ``*`` of Sec. 4)."""

    speed: float
    alpha_s: np.ndarray  # (4, Ms+1) stance Bézier control points, stance coordinates
    theta_plus: float
    theta_minus: float
    alpha_f: np.ndarray  # (4, Mf+1) flight Bézier control points (takeoff leg labels)
    y_cm_minus: float  # y_{cm,f}^{-*}: CoM height at landing on the orbit
    x_s_plus: np.ndarray  # (10,) post-impact state (pitch, q_b, rates), stance coordinates
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def a_s1(self) -> np.ndarray:
        """d h_{d,s} / d theta at theta^+ (a_{s,1}^* of eq. 12)."""
        m = self.alpha_s.shape[1] - 1
        return m * (self.alpha_s[:, 1] - self.alpha_s[:, 0]) / (self.theta_minus - self.theta_plus)

    def to_dict(self) -> dict[str, Any]:
        return {
            "speed": self.speed,
            "alpha_s": self.alpha_s.tolist(),
            "theta_plus": self.theta_plus,
            "theta_minus": self.theta_minus,
            "alpha_f": self.alpha_f.tolist(),
            "y_cm_minus": self.y_cm_minus,
            "x_s_plus": self.x_s_plus.tolist(),
            "info": self.info,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Gait:
        return cls(
            speed=float(d["speed"]),
            alpha_s=np.array(d["alpha_s"], dtype=float),
            theta_plus=float(d["theta_plus"]),
            theta_minus=float(d["theta_minus"]),
            alpha_f=np.array(d["alpha_f"], dtype=float),
            y_cm_minus=float(d["y_cm_minus"]),
            x_s_plus=np.array(d["x_s_plus"], dtype=float),
            info=dict(d.get("info", {})),
        )


def gaits_path() -> Path:
    """The shipped gaits file."""
    return Path(str(resources.files("legged_envs.baselines").joinpath("data", GAITS_FILE)))


def walking_gaits_path() -> Path:
    """The shipped walking gaits file (``baselines/data/rabbit_walking_gaits.json``, written by
    :mod:`legged_envs.train.studies.rabbit.walking_design`), here so that the walking controller needs no SciPy."""
    return Path(str(resources.files("legged_envs.baselines").joinpath("data", WALKING_GAITS_FILE)))


def transitions_path() -> Path:
    """The shipped walk-to-run transitions file (``baselines/data/rabbit_walk_run_transitions.json``,
    written by :mod:`legged_envs.train.studies.rabbit.walk_run_design`)."""
    return Path(str(resources.files("legged_envs.baselines").joinpath("data", TRANSITIONS_FILE)))


def load_gaits(path: str | Path | None = None, model_key: str | None = None) -> list[Gait]:
    """The shipped gait family (sorted by speed) for the model variant ``model_key``."""
    with open(gaits_path() if path is None else path) as f:
        data = json.load(f)
    families = data["families"]
    key = model_key if model_key is not None else data["default_family"]
    if key not in families:
        raise ValueError(f"no gait family for model variant {key!r}; shipped: {sorted(families)}")
    gaits = [Gait.from_dict(g) for g in families[key]["gaits"]]
    return sorted(gaits, key=lambda g: g.speed)


def store_gait(path: str | Path, model_key: str, gait: Gait) -> None:
    """Add ``gait`` to the family ``model_key`` of the gaits file ``path`` (created if missing;
    a gait designed for the same target speed, ``info["target_speed"]``, is replaced); the
    file is rewritten atomically."""
    path = Path(path)
    data = json.loads(path.read_text()) if path.exists() else {"default_family": model_key, "families": {}}
    family = data["families"].setdefault(model_key, {"gaits": []})
    by_speed = {round(g["info"]["target_speed"], 3): g for g in family["gaits"]}
    by_speed[round(gait.info["target_speed"], 3)] = gait.to_dict()
    family["gaits"] = [by_speed[k] for k in sorted(by_speed)]
    atomic_write_json(path, data, indent=1, sort_keys=False)


def model_key(constants: dict[str, Any]) -> str:
    """Name of the gait family for a model variant (torso mass, rotor inertia, friction)."""
    return (
        f"torso{constants.get('torso_mass', 12.0):g}"
        f"_rotor{int(bool(constants.get('rotor_inertia', True)))}"
        f"_friction{int(bool(constants.get('joint_friction', False)))}"
    )


def interpolate_gait(gaits: list[Gait], speed: float) -> Gait:
    """Linear interpolation of the design parameters between the two nearest gaits."""
    speeds = np.array([g.speed for g in gaits])
    if speed <= speeds[0] or len(gaits) == 1:
        return gaits[0]
    if speed >= speeds[-1]:
        return gaits[-1]
    i = int(np.searchsorted(speeds, speed)) - 1
    g0, g1 = gaits[i], gaits[i + 1]
    w = (speed - g0.speed) / (g1.speed - g0.speed)

    def mix(a, b):
        return (1 - w) * np.asarray(a) + w * np.asarray(b)

    return Gait(
        speed=float(speed),
        alpha_s=mix(g0.alpha_s, g1.alpha_s),
        theta_plus=float(mix(g0.theta_plus, g1.theta_plus)),
        theta_minus=float(mix(g0.theta_minus, g1.theta_minus)),
        alpha_f=mix(g0.alpha_f, g1.alpha_f),
        y_cm_minus=float(mix(g0.y_cm_minus, g1.y_cm_minus)),
        x_s_plus=mix(g0.x_s_plus, g1.x_s_plus),
    )
