"""Shared machinery for the suite's MuJoCo environments.

Every environment of the suite derives from :class:`LeggedMujocoEnv`, which adds to
Gymnasium's :class:`~gymnasium.envs.mujoco.MujocoEnv`:

* normalized actions in ``[-1, 1]`` mapped linearly onto each actuator's ``ctrlrange``,
  with clear errors for malformed actions (wrong shape, NaN, inf) and clipping of
  out-of-range values;
* a *command* (desired speed) sampled per episode from a configurable range, optionally
  resampled mid-episode, fixed with ``reset(options={"command": value})`` and changed
  mid-episode with :meth:`~LeggedMujocoEnv.set_command` (a value outside ``command_range``
  raises ``ValueError``: widen ``command_range`` to allow it);
* the *tracked velocity*: the velocity the command asks for, in the command's own frame and
  order (``info["tracked_velocity"]``, one entry per command component; e.g. the heading-frame
  velocity of the quadruped). The speed-tracking reward and every report compare the command
  with it and nothing else;
* reward terms computed unweighted by each robot and multiplied in one place by
  :attr:`~LeggedMujocoEnv.reward_weights` (term name -> weight, built from the constructor
  keywords, like the ``reward_config.scales`` of MuJoCo Playground's joystick tasks); the
  weighted terms appear one by one in ``info`` (``reward_<name>``) and add up exactly to the
  reward. The speed-tracking term of every robot is the one kernel
  :meth:`~LeggedMujocoEnv._tracking_term`, ``exp(-|v - v_cmd|^2 / sigma^2)`` with ``v`` the
  tracked velocity;
* fall termination with ``info["termination_reason"]``, and a simulation that becomes
  unstable ends the episode (reason ``"simulation_unstable"``) instead of raising or
  returning NaN;
* *standing still is not running*: with ``stopped_running_time`` set, an episode in which the
  robot shows no sign of running (each robot defines the sign, :meth:`~LeggedMujocoEnv._running_event`,
  e.g. a flight phase) for longer than that many seconds ends with the reason
  ``"stopped_running"``, as a fall does, so that the alive reward never pays for standing;
* keywords checked at the door, with one-line messages naming the keyword: finite reward
  weights and thresholds (:func:`finite_keyword`), positive widths, and a model file that has
  the robot's named elements (:attr:`~LeggedMujocoEnv.model_elements`);
* pickling and ``copy.deepcopy`` that keep the full simulator state (``mjSTATE_INTEGRATION``),
  the random generator and the environment's own memory (estimators, command, timers);
* the rendering keywords of Gymnasium's ``MujocoEnv`` (``render_mode``, ``width``, ``height``,
  ``camera_id``, ``camera_name``, ``default_camera_config``), which every robot's constructor
  takes as ``**render_kwargs`` and forwards here, as Gymnasium's v5 environments forward
  ``**kwargs``. Without a camera keyword the frames come from the model's camera
  ``"side"`` (:data:`TRACKING_CAMERA`), which follows the robot (``mode="trackcom"`` on its root
  body); ``default_camera_config`` configures Gymnasium's free camera, which stays put;
* ``design_constants``: the fixed figures a controller may be designed with (control
  period, actuator limits, geometry, the observation's ``observation_names``), computed from
  the model and the constructor keywords, never from the live state;
* :class:`ObservationIndex`: the one way the package reads an observation, by entry name.
"""

from __future__ import annotations

import copy
import difflib
import inspect
import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
from gymnasium import logger, spaces
from gymnasium.envs.mujoco import MujocoEnv

from legged_envs.checks import (  # noqa: F401  (re-exported: the environments import them from here)
    RENDER_KEYWORDS,
    ObservationIndex,
    asset_path,
    check_display,
    check_model_elements,
    finite_keyword,
    numeric_array,
    parse_command_range,
    parse_reward_weights,
    resolve_model_path,
    validate_normalized_action,
    weight_keyword,
)

DEFAULT_SIZE = 480
#: the model camera that frames come from by default: it follows the robot (mode "trackcom")
TRACKING_CAMERA = "side"
_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


class LeggedMujocoEnv(MujocoEnv):
    """Base class; see the module docstring. Subclasses define the robot."""

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"]}

    #: names of the observation entries, in order (the command's start with "command")
    observation_names: tuple[str, ...] = ()
    #: names of the command components, e.g. ``("forward_speed",)``
    command_names: tuple[str, ...] = ()
    #: named elements the robot's code reads from its model (kind -> names; kinds "body", "joint",
    #: "geom", "site", "sensor", "actuator"): a model file without them is refused at construction
    model_elements: Mapping[str, tuple[str, ...]] = {}
    #: attributes holding the environment's own memory, saved by pickle/deepcopy
    _memory_attrs: tuple[str, ...] = ()

    def __init__(
        self,
        *,
        model_path: str,
        frame_skip: int,
        observation_size: int,
        command_range: Any,
        command_resample_interval: float | None,
        reward_weights: Mapping[str, float],
        tracking_sigma: float,
        reset_noise_scale: float,
        stopped_running_time: float | None = None,
        render_mode: str | None = None,
        width: int = DEFAULT_SIZE,
        height: int = DEFAULT_SIZE,
        camera_id: int | None = None,
        camera_name: str | None = None,
        default_camera_config: dict[str, Any] | None = None,
    ):
        if not (isinstance(frame_skip, int | np.integer) and frame_skip >= 1):
            raise ValueError(f"frame_skip must be a positive integer, got {frame_skip!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported; use one of {self.metadata['render_modes']} or None"
            )
        check_display(render_mode)
        self._set_task(
            command_range,
            command_resample_interval,
            reward_weights,
            tracking_sigma,
            reset_noise_scale,
            stopped_running_time,
        )
        if camera_id is None and camera_name is None and default_camera_config is None:
            camera_name = TRACKING_CAMERA
        observation_space = spaces.Box(-np.inf, np.inf, shape=(observation_size,), dtype=np.float64)
        MujocoEnv.__init__(
            self,
            model_path,
            int(frame_skip),
            observation_space=observation_space,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_id=camera_id,
            camera_name=camera_name,
            default_camera_config=default_camera_config,
        )
        self.metadata = {**type(self).metadata, "render_fps": int(np.round(1.0 / self.dt))}
        if render_mode is not None and camera_name is not None and self.mujoco_renderer.camera_id == -1:
            cameras = [self.model.camera(i).name for i in range(self.model.ncam)]
            raise ValueError(
                f"camera_name {camera_name!r} is not a camera of the model (its cameras: {cameras}); "
                f"name one of them, or pass camera_id or default_camera_config"
            )
        self._read_model()
        self._instabilities_seen = 0
        self._command = self._command_range.mean(axis=1)
        self._time_since_command = 0.0
        self._time_since_running = 0.0
        self._last_obs: np.ndarray | None = None

    def _set_task(
        self,
        command_range: Any,
        command_resample_interval: float | None,
        reward_weights: Mapping[str, float],
        tracking_sigma: float,
        reset_noise_scale: float,
        stopped_running_time: float | None,
    ) -> None:
        """The task's keywords, checked (one ``ValueError`` line each) and stored."""
        if finite_keyword("reset_noise_scale", reset_noise_scale) < 0:
            raise ValueError(f"reset_noise_scale must be >= 0, got {reset_noise_scale!r}")
        self._reward_weights = parse_reward_weights(reward_weights)
        self._tracking_sigma = finite_keyword("tracking_sigma", tracking_sigma, positive=True)
        self._command_range = parse_command_range(command_range, self.command_names)
        self._warn_beyond_the_experts_range()
        self._command_resample_interval = command_resample_interval
        if command_resample_interval is not None and not (
            isinstance(command_resample_interval, int | float | np.number)
            and not isinstance(command_resample_interval, bool | np.bool_)
            and command_resample_interval > 0
        ):
            raise ValueError(
                "command_resample_interval must be a positive number of seconds or None, "
                f"got {command_resample_interval!r}"
            )
        self._reset_noise_scale = float(reset_noise_scale)
        self._stopped_running_time = finite_keyword(
            "stopped_running_time", stopped_running_time, positive=True, optional=True
        )

    def _read_model(self) -> None:
        """What the steps read from the model and data: the actuators' control ranges, names, joints
        and gears, MuJoCo's bad-state warnings, and the buffer the state is saved into."""
        low, high = self.model.actuator_ctrlrange.T.copy()
        self._ctrl_mid = (high + low) / 2.0
        self._ctrl_half = (high - low) / 2.0
        self._actuator_names = tuple(
            mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(self.model.nu)
        )
        if not (self.model.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT).all():
            raise ValueError("the suite's models drive joints directly (joint transmissions only)")
        self._actuator_qposadr = self.model.jnt_qposadr[self.model.actuator_trnid[:, 0]]
        self._actuator_gear = self.model.actuator_gear[:, 0].copy()
        self._bad_state_warnings = [
            self.data.warning[kind]
            for kind in (
                mujoco.mjtWarning.mjWARN_BADQPOS,
                mujoco.mjtWarning.mjWARN_BADQVEL,
                mujoco.mjtWarning.mjWARN_BADQACC,
            )
        ]
        self._state_buffer = np.empty(mujoco.mj_stateSize(self.model, _STATE_SPEC))

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model, data = super()._initialize_simulation()
        check_model_elements(model, self.model_elements, self.fullpath, type(self).__name__)
        return model, data

    # ----------------------------------------------------------------- spaces
    def _set_action_space(self):
        nu = self.model.nu
        self.action_space = spaces.Box(-1.0, 1.0, shape=(nu,), dtype=np.float32)
        return self.action_space

    def _validate_action(self, action: Any) -> np.ndarray:
        return validate_normalized_action(action, self.action_space.shape, "action", self._actuator_names)

    # ----------------------------------------------------------------- reward
    @property
    def reward_weights(self) -> dict[str, float]:
        """Weight of each reward term (copy), keyed by term name: ``info["reward_<name>"]`` is
        ``reward_weights[name]`` times the unweighted term, and the reward is their sum."""
        return dict(self._reward_weights)

    def _tracking_term(self) -> float:
        """The speed-tracking kernel of every robot, ``exp(-|v - v_cmd|^2 / sigma^2)`` with ``v`` the
        tracked velocity (:meth:`_tracked_velocity`) and ``v_cmd`` the command (1 at zero error,
        1/e at ``tracking_sigma``)."""
        squared_error = 0.0
        for v, v_cmd in zip(self._tracked_velocity(), self._command.tolist(), strict=True):
            error = v - v_cmd
            squared_error += error * error
        return math.exp(-squared_error / self._tracking_sigma**2)

    # ---------------------------------------------------------------- command
    @property
    def command(self) -> np.ndarray:
        """The current command (copy), in the units of ``command_names``."""
        return self._command.copy()

    @property
    def command_range(self) -> np.ndarray:
        """(low, high) of each command component, shape ``(len(command_names), 2)``."""
        return self._command_range.copy()

    def set_command(self, value: Any) -> None:
        """Change the command now, mid-episode, as a joystick does (checked as the reset option
        ``command``; it then stays fixed: no resampling until the next reset without a command)."""
        self._command = self._parse_command_option(value)
        self._command_fixed = True
        self._time_since_command = 0.0

    def _sample_command(self) -> np.ndarray:
        low, high = self._command_range.T
        return self.np_random.uniform(low, high)

    def _parse_command_option(self, value: Any) -> np.ndarray:
        arr = numeric_array(value).reshape(-1)
        if arr.shape != (len(self.command_names),) or not np.isfinite(arr).all():
            raise ValueError(
                f"options['command'] must be {len(self.command_names)} finite number(s) "
                f"{list(self.command_names)}; got {value!r}"
            )
        low, high = self._command_range.T
        if ((arr < low) | (arr > high)).any():
            raise ValueError(
                f"options['command'] {arr.tolist()} is outside command_range {self._command_range.tolist()} "
                f"({list(self.command_names)}); pass a wider command_range to the constructor to allow it"
            )
        return arr

    # ------------------------------------------------------------------- reset
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = {} if options is None else dict(options)
        unknown = set(options) - self._reset_option_names()
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {sorted(unknown)}; supported: {sorted(self._reset_option_names())}"
            )
        # seed first so that the command and the noise come from the seeded generator
        super(MujocoEnv, self).reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        self._instabilities_seen = 0
        if "command" in options:
            self._command = self._parse_command_option(options["command"])
            self._command_fixed = True
        else:
            self._command = self._sample_command()
            self._command_fixed = False
        self._time_since_command = 0.0
        self._time_since_running = 0.0
        obs = self.reset_model()
        self._last_obs = obs
        if self.render_mode == "human":
            self.render()
        return obs, self._reset_info()

    def _reset_option_names(self) -> set[str]:
        return {"command"}

    def _reset_info(self) -> dict[str, Any]:
        """A step's info with the step-only entries at their neutral value (no actuator work, every
        weighted reward term 0.0): reset's and step's infos have the same keys, types and shapes, as
        Minari's ``DataCollector(record_infos=True)`` requires. Only the step that ends an episode adds
        ``termination_reason`` (and ``instability``); reset, like every other step, has neither."""
        info = self._state_info()
        info["command"] = self._command.copy()
        info["tracked_velocity"] = np.array(self._tracked_velocity())
        info["actuator_work"] = 0.0
        info.update({f"reward_{name}": 0.0 for name in self._reward_weights})
        return info

    # -------------------------------------------------------------------- step
    def step(self, action):
        a = self._validate_action(action)
        data = self.data
        data.ctrl[:] = self._ctrl_mid + self._ctrl_half * a
        length_before = data.qpos[self._actuator_qposadr]
        mujoco.mj_step(self.model, data, nstep=self.frame_skip)

        if self._instability_count() > self._instabilities_seen:
            return self._unstable_step()

        self._advance_command()
        self._update_estimators()
        obs = self._get_obs()
        work = np.abs(data.actuator_force * self._actuator_gear * (data.qpos[self._actuator_qposadr] - length_before))
        terms = self._reward_terms(a, work)
        weights = self._reward_weights
        info = self._state_info()
        info["command"] = self._command.copy()
        info["tracked_velocity"] = np.array(self._tracked_velocity())
        info["actuator_work"] = float(work.sum())
        reward = 0.0
        for name, value in terms.items():
            weighted = weights[name] * value
            info["reward_" + name] = weighted
            reward += weighted
        reason = self._fall_reason() or self._stopped_running()
        if reason is not None:
            info["termination_reason"] = reason
        self._last_obs = obs
        if self.render_mode == "human":
            self.render()
        return obs, reward, reason is not None, False, info

    def _stopped_running(self) -> str | None:
        """``"stopped_running"`` once the robot has shown no running event (:meth:`_running_event`)
        for more than ``stopped_running_time`` seconds (never when that keyword is None)."""
        if self._stopped_running_time is None:
            return None
        if self._running_event():
            self._time_since_running = 0.0
            return None
        self._time_since_running += self.dt
        return "stopped_running" if self._time_since_running > self._stopped_running_time + 1e-9 else None

    def _instability_count(self) -> int:
        return sum(w.number for w in self._bad_state_warnings)

    def _unstable_step(self):
        """MuJoCo found NaN, inf or a huge value in qpos, qvel or qacc, warned and reset the
        state: end the episode with the last good
        observation and no reward, instead of propagating NaN or a teleported state."""
        self._instabilities_seen = self._instability_count()
        warnings = self.data.warning
        kinds = [
            name
            for name, kind in (("qpos", "mjWARN_BADQPOS"), ("qvel", "mjWARN_BADQVEL"), ("qacc", "mjWARN_BADQACC"))
            if warnings[getattr(mujoco.mjtWarning, kind)].number
        ]
        info = self._state_info()
        info["command"] = self._command.copy()
        info["tracked_velocity"] = np.array(self._tracked_velocity())
        info["actuator_work"] = 0.0
        info.update({f"reward_{k}": 0.0 for k in self._reward_weights})
        info["termination_reason"] = "simulation_unstable"
        info["instability"] = "bad " + "/".join(kinds) if kinds else "state reset by MuJoCo"
        return self._last_obs.copy(), 0.0, True, False, info

    def _advance_command(self) -> None:
        self._time_since_command += self.dt
        interval = self._command_resample_interval
        if interval is not None and not self._command_fixed and self._time_since_command >= interval - 1e-9:
            self._command = self._sample_command()
            self._time_since_command = 0.0

    # ------------------------------------------------- to be defined by robots
    def _update_estimators(self) -> None:
        """Update on-board estimators after the physics step (default: none)."""

    def reset_model(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _get_obs(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _reward_terms(self, action: np.ndarray, work: np.ndarray) -> dict[str, float]:
        """The unweighted reward terms of this step, keyed as :attr:`reward_weights`."""
        raise NotImplementedError  # pragma: no cover - abstract

    def _fall_reason(self) -> str | None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _tracked_velocity(self) -> list[float]:  # pragma: no cover - abstract
        """The velocity the command asks for, in the command's frame: one float per command
        component, in the order of :attr:`command_names`."""
        raise NotImplementedError

    def _running_event(self) -> bool:  # pragma: no cover - abstract
        """Whether this step shows that the robot runs (e.g. no foot on the ground: a flight
        phase); only called with ``stopped_running_time`` set."""
        raise NotImplementedError

    def _state_info(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def design_constants(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    def expert_command_range(self) -> Any:
        """The command range the suite's expert of this environment was tested over (the reports
        of its long runs), or None; a wider ``command_range`` is warned about."""
        return None

    def _warn_beyond_the_experts_range(self) -> None:
        tested = self.expert_command_range()
        if tested is None:
            return
        tested = parse_command_range(tested, self.command_names)
        given = self._command_range
        if ((given[:, 0] < tested[:, 0] - 1e-9) | (given[:, 1] > tested[:, 1] + 1e-9)).any():
            logger.warn(
                f"{type(self).__name__}: command_range {given.tolist()} goes beyond {tested.tolist()}, the range "
                "its expert was tested over; outside it the expert may fall"
            )

    # ------------------------------------------------------- pickle and copy
    def _store_init_kwargs(self, local_vars: dict[str, Any]) -> None:
        """Keep the constructor's keywords (``locals()`` at its start; ``render_kwargs`` flattened)
        so that unpickling builds the same environment."""
        kwargs = {k: v for k, v in local_vars.items() if k not in ("self", "__class__", "render_kwargs")}
        render_kwargs = local_vars.get("render_kwargs", {})
        for key in render_kwargs:
            if key not in RENDER_KEYWORDS:
                parameters = inspect.signature(type(self).__init__).parameters.items()
                named = [k for k, p in parameters if k != "self" and p.kind is not p.VAR_KEYWORD]
                known = [*dict.fromkeys([*named, *kwargs]), *RENDER_KEYWORDS]
                close = difflib.get_close_matches(key, known, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else f"; its keywords: {', '.join(known)}"
                raise TypeError(f"{type(self).__name__} got an unexpected keyword {key!r}{hint}")
        self._init_kwargs = {**kwargs, **render_kwargs}

    def __getstate__(self) -> dict[str, Any]:
        mujoco.mj_getState(self.model, self.data, self._state_buffer, _STATE_SPEC)
        memory_attrs = (
            "_command",
            "_command_fixed",
            "_time_since_command",
            "_time_since_running",
            "_last_obs",
            "_instabilities_seen",
        )
        return {
            "init_kwargs": self._init_kwargs,
            "physics": self._state_buffer.copy(),
            "warning_counts": [w.number for w in self.data.warning],
            "np_random": copy.deepcopy(self._np_random),
            "np_random_seed": self._np_random_seed,
            "memory": {k: copy.deepcopy(getattr(self, k, None)) for k in memory_attrs + self._memory_attrs},
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        type(self).__init__(self, **state["init_kwargs"])
        mujoco.mj_setState(self.model, self.data, state["physics"], _STATE_SPEC)
        for warning, count in zip(self.data.warning, state["warning_counts"], strict=True):
            warning.number = count
        mujoco.mj_forward(self.model, self.data)
        self._np_random = state["np_random"]
        self._np_random_seed = state["np_random_seed"]
        for key, value in state["memory"].items():
            setattr(self, key, value)
