"""The controller interface shared by every expert of the suite."""

from __future__ import annotations

import abc
from typing import Any

import numpy as np

from legged_envs.base import ObservationIndex


class Controller(abc.ABC):
    """An expert policy: acts from the observation alone plus its own memory.

    A controller is built from the environment's ``design_constants`` (control period,
    actuator limits, geometry: fixed figures, never the live simulator state) and is stepped
    once per environment step at the environment's control rate. It reads the observation by
    entry name, through :attr:`obs_index` (from ``design_constants["observation_names"]``).
    """

    def __init__(self, design_constants: dict[str, Any]):
        self.constants = dict(design_constants)
        self.dt = float(self.constants["dt"])
        #: position of each named observation entry (``obs_index["pitch"]``, ``obs_index.span(a, b)``)
        self.obs_index = ObservationIndex(self.constants["observation_names"])

    def checked_observation(self, observation: Any) -> np.ndarray:
        """``observation`` as a float64 array, or ``ValueError`` (one line) if its shape is not the
        environment's or an entry is not finite; ``act`` calls it before it remembers anything, so
        a bad observation leaves the controller's memory as it was."""
        o = np.asarray(observation, dtype=np.float64)
        names = self.constants["observation_names"]
        if o.shape != (len(names),):
            raise ValueError(
                f"{type(self).__name__}.act: observation has shape {o.shape}, expected ({len(names)},) "
                "(the environment's observation_names)"
            )
        finite = np.isfinite(o)
        if not finite.all():
            bad = [names[k] for k in np.flatnonzero(~finite)]
            raise ValueError(
                f"{type(self).__name__}.act: observation entries {bad} are not finite; expected finite "
                "values (nothing of this step was remembered)"
            )
        return o

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget everything remembered from the previous episode."""

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The normalized action in [-1, 1] for this observation, as ``float32`` (the action space's
        dtype, so ``env.action_space.contains(expert.act(obs))`` holds): :meth:`compute_action`'s
        action rounded once, at the end (a controller built of others composes their
        :meth:`compute_action`, not their ``act``)."""
        return self.compute_action(observation).astype(np.float32)

    @abc.abstractmethod
    def compute_action(self, observation: np.ndarray) -> np.ndarray:
        """One control step: the normalized action in [-1, 1] as the controller computes it
        (float64), with its memory advanced."""

    def ctrl_to_action(self, ctrl: np.ndarray) -> np.ndarray:
        """Actuator units (ctrlrange) to a clipped normalized action."""
        mid, half = self.constants["ctrl_mid"], self.constants["ctrl_half"]
        return np.clip((np.asarray(ctrl, dtype=np.float64) - mid) / half, -1.0, 1.0)
