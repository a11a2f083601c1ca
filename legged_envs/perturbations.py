"""Robustness perturbations and domain randomization for every environment of the suite.

:class:`PerturbationWrapper` sits directly on a suite environment (below any residual or
normalization wrapper) and applies, per episode:

=================== ======================================================================
keyword             effect
=================== ======================================================================
``push_impulse``    horizontal pushes on the body, N s: a force ``impulse / dt`` held for
                    one control period, so the centre-of-mass velocity changes by
                    ``impulse / total_mass``; direction random forward/backward (and
                    sideways for 3-D robots)
``push_count``      pushes per episode, at uniformly random times in ``push_window`` (s)
``mass_scale``      scales the mass and inertia of the main body (the trunk/torso)
``friction_scale``  scales the sliding friction of every contact geom
``sensor_noise``    Gaussian noise (standard deviation, in each entry's own unit) on every
                    observation entry except the command
``actuator_scale``  scales every actuator's strength (motor gain; servo stiffness, damping
                    and force limit)
``terrain_rough…``  ``terrain_roughness``: uneven ground, m (standard deviation of the
                    heights): the model's ``terrain`` height field, which otherwise lies
                    out of reach below the floor, gets smooth random bumps that rise
                    through the floor (hollows stay filled by the floor); flat for the
                    first metre
=================== ======================================================================

Each scale or amount may be a number or a ``(low, high)`` range sampled uniformly at every
reset (domain randomization for training); the sampled values of an episode are in
``info["perturbation"]`` at reset. All randomness comes from the wrapper's own generator,
seeded from ``reset(seed=...)``, so an episode is reproducible and two policies evaluated on
the same seed meet the same pushes.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np


def _as_range(name: str, value: Any, minimum: float) -> tuple[float, float]:
    low, high = (value, value) if np.isscalar(value) else tuple(value)
    low, high = float(low), float(high)
    if not (np.isfinite(low) and np.isfinite(high) and minimum <= low <= high):
        raise ValueError(f"{name} must be a number >= {minimum} or a (low, high) range with low <= high; got {value!r}")
    return low, high


class PerturbationWrapper(gym.Wrapper):
    """Pushes, mass, friction, sensor-noise and actuator-strength changes (see module doc)."""

    def __init__(
        self,
        env: gym.Env,
        push_impulse: float | tuple[float, float] = 0.0,
        push_count: int = 1,
        push_window: tuple[float, float] = (2.0, 8.0),
        mass_scale: float | tuple[float, float] = 1.0,
        friction_scale: float | tuple[float, float] = 1.0,
        sensor_noise: float | tuple[float, float] = 0.0,
        actuator_scale: float | tuple[float, float] = 1.0,
        terrain_roughness: float | tuple[float, float] = 0.0,
    ):
        super().__init__(env)
        base = env.unwrapped
        if not hasattr(base, "command_names"):
            raise TypeError("PerturbationWrapper wraps the suite's environments (LeggedMujocoEnv)")
        self._ranges = {
            "push_impulse": _as_range("push_impulse", push_impulse, 0.0),
            "mass_scale": _as_range("mass_scale", mass_scale, 1e-3),
            "friction_scale": _as_range("friction_scale", friction_scale, 0.0),
            "sensor_noise": _as_range("sensor_noise", sensor_noise, 0.0),
            "actuator_scale": _as_range("actuator_scale", actuator_scale, 0.0),
            "terrain_roughness": _as_range("terrain_roughness", terrain_roughness, 0.0),
        }
        if int(push_count) < 0:
            raise ValueError(f"push_count must be >= 0, got {push_count!r}")
        window = _as_range("push_window", push_window, 0.0)
        self._push_count = int(push_count)
        self._push_window = window
        model = base.model
        self._body_id = 1  # the main body: first child of the world in every suite model
        self._nominal = {
            "body_mass": model.body_mass[self._body_id].copy(),
            "body_inertia": model.body_inertia[self._body_id].copy(),
            "geom_friction": model.geom_friction[:, 0].copy(),
            "gainprm": model.actuator_gainprm[:, 0].copy(),
            "biasprm": model.actuator_biasprm[:, 1:3].copy(),
            "forcerange": model.actuator_forcerange.copy(),
        }
        self._terrain = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "terrain")
        if self._ranges["terrain_roughness"][1] > 0.0 and self._terrain < 0:
            raise ValueError(f"{type(base).__name__}'s model has no 'terrain' height field for terrain_roughness")

        self._planar = model.jnt_type[0] == mujoco.mjtJoint.mjJNT_SLIDE  # planar robots: x only
        names = getattr(base, "observation_names", ())
        if len(names) != base.observation_space.shape[0]:
            raise TypeError(f"{type(base).__name__} does not name its observation entries (observation_names)")
        # the command is not measured: no noise on it
        self._noise_mask = np.array([not name.startswith("command") for name in names])
        self._rng = np.random.default_rng()
        self._episode: dict[str, Any] = {}
        self._push_steps: dict[int, np.ndarray] = {}
        self._step_count = 0

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            # the wrapper's own stream, derived from the episode seed, independent of the policy
            self._rng = np.random.default_rng([seed, 0x5EED])
        values = {name: float(self._rng.uniform(*rng)) for name, rng in self._ranges.items()}
        self._apply_model_changes(values)
        obs, info = self.env.reset(seed=seed, options=options)
        self._episode = values
        self._step_count = 0
        self._push_steps = self._draw_pushes(values["push_impulse"])
        info = dict(info)
        info["perturbation"] = dict(values, push_times=[s * self.env.unwrapped.dt for s in sorted(self._push_steps)])
        return self._noisy(obs), info

    def _apply_model_changes(self, values: dict[str, float]) -> None:
        model, nominal = self.env.unwrapped.model, self._nominal
        model.body_mass[self._body_id] = nominal["body_mass"] * values["mass_scale"]
        model.body_inertia[self._body_id] = nominal["body_inertia"] * values["mass_scale"]
        model.geom_friction[:, 0] = nominal["geom_friction"] * values["friction_scale"]
        model.actuator_gainprm[:, 0] = nominal["gainprm"] * values["actuator_scale"]
        model.actuator_biasprm[:, 1:3] = nominal["biasprm"] * values["actuator_scale"]
        model.actuator_forcerange[:] = nominal["forcerange"] * values["actuator_scale"]
        # body masses changed: recompute the derived constants (subtree masses etc.)
        mujoco.mj_setConst(model, self.env.unwrapped.data)
        if self._terrain >= 0:
            self._set_terrain(values["terrain_roughness"])

    def _set_terrain(self, roughness: float) -> None:
        """Smooth random bumps (a sum of random plane waves) in the terrain height field;
        roughness 0 lowers it all back out of reach below the floor."""
        model = self.env.unwrapped.model
        hfield = model.geom_dataid[self._terrain]
        nrow, ncol = model.hfield_nrow[hfield], model.hfield_ncol[hfield]
        radius_x, radius_y, elevation, _ = model.hfield_size[hfield]
        if roughness <= 0.0:
            model.hfield_data[:] = 0.0
            return
        x = model.geom_pos[self._terrain, 0] + np.linspace(-radius_x, radius_x, ncol)
        y = np.linspace(-radius_y, radius_y, nrow)
        heights = np.zeros((nrow, ncol))
        for _ in range(40):  # bumps of 0.2-0.8 m wavelength in random directions
            k = 2 * np.pi / self._rng.uniform(0.2, 0.8)
            angle, phase = self._rng.uniform(0, 2 * np.pi, size=2)
            heights += np.cos(k * (np.cos(angle) * x[None, :] + np.sin(angle) * y[:, None]) + phase)
        heights *= roughness / heights.std()
        heights *= np.clip(x - 0.5, 0.0, 1.0)[None, :]  # flat where the robot starts
        # the geom sits elevation/2 below the floor, so 0.5 of the range is floor level
        model.hfield_data[:] = np.clip(0.5 + heights / elevation, 0.0, 1.0).ravel()

    def _draw_pushes(self, impulse: float) -> dict[int, np.ndarray]:
        if impulse <= 0.0 or self._push_count == 0:
            return {}
        dt = self.env.unwrapped.dt
        low, high = self._push_window
        steps = self._rng.integers(int(low / dt), max(int(high / dt), int(low / dt) + 1), size=self._push_count)
        pushes = {}
        for step in steps:
            if self._planar:
                direction = np.array([self._rng.choice([-1.0, 1.0]), 0.0, 0.0])
            else:
                angle = self._rng.uniform(0.0, 2.0 * np.pi)
                direction = np.array([np.cos(angle), np.sin(angle), 0.0])
            pushes[int(step)] = impulse * direction
        return pushes

    # ------------------------------------------------------------------- step
    def step(self, action):
        data = self.env.unwrapped.data
        push = self._push_steps.get(self._step_count)
        if push is not None:
            data.xfrc_applied[self._body_id, :3] = push / self.env.unwrapped.dt
        obs, reward, terminated, truncated, info = self.env.step(action)
        if push is not None:
            data.xfrc_applied[self._body_id, :3] = 0.0
            info = dict(info)
            info["push_impulse"] = push.copy()
        self._step_count += 1
        return self._noisy(obs), reward, terminated, truncated, info

    def _noisy(self, obs: np.ndarray) -> np.ndarray:
        sigma = self._episode.get("sensor_noise", 0.0)
        if sigma <= 0.0:
            return obs
        return obs + self._noise_mask * self._rng.normal(0.0, sigma, size=obs.shape)

    @property
    def total_mass(self) -> float:
        """Mass of the robot as currently perturbed (kg)."""
        model = self.env.unwrapped.model
        return float(model.body_subtreemass[self._body_id])
