"""RabbitWalkToRun-v0: [Morris06]'s experiment: pushed from rest into walking, walk to run in one step, run on.

[Morris06] Sec. 5.2: "motion was initiated by an experimenter who pushed the robot forward, into
the basin of attraction of a walking controller that induced walking with an average forward
walking rate of 0.8 m/s. RABBIT then achieved stable walking, followed by a transition to running
in a single step, followed by 6 running steps. After the sixth step, the experiment was terminated
by the control software when the tracking error limit of 0.3 radians was exceeded for the stance
knee angle." :class:`RabbitWalkToRunEnv` is :class:`~legged_envs.rabbit_run.RabbitRunEnv` (the same
model, action, 2 ms control period, on-board hip estimate, reward and falls) with that sequence as
its episode; its reference data (the walking gait's rest posture and the stance constraints of
the walking gait, the transition step and the running gaits, for the knee-error stop) are
``assets/rabbit_walk_run_reference.json``, written from the designed gaits by
``python -m legged_envs.train.studies.rabbit.walk_run_design --write-reference``.
"""

from __future__ import annotations

import inspect
import json
from math import comb
from typing import Any

import mujoco
import numpy as np

from legged_envs.base import asset_path, finite_keyword
from legged_envs.rabbit_run import CONTACT_THRESHOLD, STATIC_PENETRATION, RabbitRunEnv
from legged_envs.rabbit_run import OBSERVATION_NAMES as RUN_OBSERVATION_NAMES

#: the reference data's file, next to the model
REFERENCE_FILE = "rabbit_walk_run_reference.json"
#: the observation: RabbitRun-v0's entries, then the run command
OBSERVATION_NAMES = (*RUN_OBSERVATION_NAMES, "run_commanded")
#: s after the run command within which no flight phase is required (a walking step to reach the
#: change, and the transition's stance before its flight: their durations are those of the designed
#: gaits, ``baselines/data/rabbit_walking_gaits.json`` and ``rabbit_walk_run_transitions.json``)
RUN_ALLOWANCE = 1.5
#: m, the rear foot's height above the floor at reset (rest posture: both feet down, the front one loaded)
REAR_FOOT_HEIGHT = 0.001
#: phase of a stance past which the other foot's touchdown is the next impact (as the walking
#: expert's ``landing_phase``: earlier readings are the foot leaving the floor or a pushed start)
TOUCHDOWN_PHASE = 0.6


def load_reference(path: str | None = None) -> dict[str, Any]:
    """The reference data (module docstring): ``rest`` (qpos[2:7] of the walking gait's
    post-impact posture), ``walking`` and ``transitions`` / ``running`` (lists by speed), each
    stance constraint a dict of ``alpha`` (4 x M+1 Bézier points of q_b in s), ``theta_plus``,
    ``theta_minus`` (and ``speed``)."""
    with open(path or asset_path(REFERENCE_FILE)) as f:
        data = json.load(f)
    for entry in [data["walking"], *data["transitions"], *data["running"]]:
        entry["alpha"] = np.array(entry["alpha"], dtype=float)
    return data


def bezier_point(alpha: np.ndarray, s: float) -> np.ndarray:
    """sum_k alpha_k C(M, k) s^k (1 - s)^(M - k), the Bézier polynomial of eq. (10a) at s in [0, 1]."""
    m = alpha.shape[1] - 1
    weights = np.array([comb(m, k) * s**k * (1.0 - s) ** (m - k) for k in range(m + 1)])
    return alpha @ weights


class RabbitWalkToRunEnv(RabbitRunEnv):
    r"""RABBIT pushed from rest into walking, commanded to run, running on ([Morris06] Sec. 5.2).

    **Episode.** The robot starts at rest (zero velocities) in the walking gait's post-impact
    posture: both feet on the floor, leg 1 in front (the launch state of the walking gait with
    its rates zeroed, uniform noise of ``reset_noise_scale`` on the joint angles, the front foot
    resting on the floor and the rear one 1 mm above it, its knee bent as needed, so that the
    front foot is loaded first; the robot then settles onto both). From ``push_start`` s a horizontal force
    pushes it forward at the hip (where the boom holds the robot), a half sine of
    ``push_duration`` s whose peak is drawn per episode uniformly from ``push_force_range`` N
    (from the seeded generator; the reset option ``push_force`` fixes it): the experimenter's
    push, whose profile the paper does not give (approximate: a force profile chosen here; the
    default range, 300 to 450 N over 0.2 s, 38 to 57 N s, puts the walking expert into its
    walking gait's basin from rest: the seeds of ``reports/rabbit/walk_to_run.md`` and
    ``tests/test_rabbit_walk_run.py``). At ``run_time`` s (reset option
    ``run_time``; None: walk on) the observation ``run_commanded`` turns to 1: the change to
    running is commanded, and the expert takes it at its next walking impact, one transition
    step into the running gait's flight, then runs at the command. A policy may do anything
    else. Registered with 5000 steps (10 s, as ``RabbitRun-v0`` and the benchmark's episodes):
    the push, the walking steps, the transition and the running steps (their counts per seed:
    ``reports/rabbit/walk_to_run.md``);
    ``gymnasium.make("RabbitWalkToRun-v0", max_episode_steps=N)`` runs on.

    **Action**, **reward**, **rendering**: as :class:`~legged_envs.rabbit_run.RabbitRunEnv`.

    **Observation**: the entries of ``RabbitRun-v0`` (0-15, the on-board hip estimate included),
    then the run command:

    ===== ======================= =====================================================
    index name                    unit / meaning
    ===== ======================= =====================================================
    0     pitch                   rad, torso angle from vertical, + leaning forward
    1     hip_1                   rad, femur 1 relative to the torso axis, + backwards
    2     knee_1                  rad, knee 1 flexion (0 = straight)
    3     hip_2                   rad
    4     knee_2                  rad
    5     pitch_rate              rad/s
    6     hip_1_rate              rad/s
    7     knee_1_rate             rad/s
    8     hip_2_rate              rad/s
    9     knee_2_rate             rad/s
    10    hip_height              m, hip above the floor (on-board estimate)
    11    hip_forward_velocity    m/s (on-board estimate)
    12    hip_vertical_velocity   m/s (on-board estimate)
    13    foot_1_contact          1 if foot 1's force sensor reads > 5 N, else 0
    14    foot_2_contact          1 if foot 2's force sensor reads > 5 N, else 0
    15    command_forward_speed   m/s, the commanded running speed
    16    run_commanded           1 from ``run_time`` on (run), else 0 (walk)
    ===== ======================= =====================================================

    **Command**: the running speed after the change, drawn per episode from ``command_range``
    (default 0.58 to 0.8 m/s: the running gaits the expert's transitions run into and between,
    [Morris06]'s 0.58 m/s example gait the slowest), or ``reset(options={"command": v})``.

    **Termination**: the falls of ``RabbitRun-v0``; ``"stopped_running"`` only from
    ``run_time`` + :data:`RUN_ALLOWANCE` s on (walking has no flight phase); and, with
    ``knee_error_limit`` set, the stop of [Morris06] Sec. 5.2 (``"knee_tracking_error"``): the
    stance knee more than ``knee_error_limit`` rad (the paper: 0.3) from the designed stance
    constraint h_{d,s}(theta_s) of the current stance (eq. 10a): the walking gait's, the
    transition step's (the first stance to begin after the run command), then the running
    gait's at the command (every stance after a flight); the stance leg is the loaded foot, a
    touchdown of the other foot past phase 0.6 of the stance an impact. Off by default
    (``None``): the stop measures the distance from the expert's own designed gaits, a safety
    stop of the paper's control software rather than a fall; a policy that walks or runs
    otherwise would be stopped for it. ``info["knee_error"]`` has it on every step (0 in flight).

    **Info**: that of ``RabbitRun-v0`` plus ``push_force`` (N, the force of this step),
    ``run_commanded`` and ``knee_error`` (rad).

    **Keywords**: ``push_force_range``, ``push_duration``, ``push_start``, ``run_time``,
    ``knee_error_limit`` (above) and every keyword of :class:`~legged_envs.rabbit_run.RabbitRunEnv`;
    the reference data exist for the 12 kg torso with rotor inertia and without joint friction
    (the env's default model) only, and other model keywords are refused.
    """

    observation_names = OBSERVATION_NAMES
    _memory_attrs = (
        *RabbitRunEnv._memory_attrs,
        "_push_peak",
        "_run_time",
        "_ref_stance",
        "_ref_leg",
        "_ref_flown",
        "_knee_error",
        "_push_now",
    )

    def __init__(
        self,
        push_force_range: Any = (300.0, 450.0),
        push_duration: float = 0.2,
        push_start: float = 0.1,
        run_time: float | None = 4.0,
        knee_error_limit: float | None = None,
        command_range: Any = (0.58, 0.8),
        **kwargs: Any,
    ):
        init_kwargs = {
            "push_force_range": push_force_range,
            "push_duration": push_duration,
            "push_start": push_start,
            "run_time": run_time,
            "knee_error_limit": knee_error_limit,
            "command_range": command_range,
            **kwargs,
        }
        self._push_range = self._parse_push_range(push_force_range)
        self._push_duration = finite_keyword("push_duration", push_duration, positive=True)
        self._push_start = finite_keyword("push_start", push_start)
        self._default_run_time = finite_keyword("run_time", run_time, optional=True)
        self._knee_error_limit = finite_keyword("knee_error_limit", knee_error_limit, positive=True, optional=True)
        for name, default in (("torso_mass", 12.0), ("rotor_inertia", True), ("joint_friction", False)):
            if name in kwargs and kwargs[name] != default:
                raise ValueError(
                    f"RabbitWalkToRunEnv: {name}={kwargs[name]!r}: its walking gait and transition are designed for "
                    f"the default model only ({name}={default!r})"
                )
        self._reference = load_reference()
        super().__init__(command_range=command_range, **kwargs)
        self.observation_space = type(self.observation_space)(
            -np.inf, np.inf, shape=(len(OBSERVATION_NAMES),), dtype=np.float64
        )
        self._init_kwargs = init_kwargs
        self._torso = self.model.body("torso").id
        self._push_peak = 0.0
        self._push_now = 0.0
        self._run_time = self._default_run_time
        self._start_reference()

    @staticmethod
    def _parse_push_range(value: Any) -> tuple[float, float]:
        try:
            low, high = (float(v) for v in value)
        except (TypeError, ValueError):
            low = high = float("nan")
        if not (np.isfinite(low) and np.isfinite(high) and 0.0 <= low <= high):
            raise ValueError(f"push_force_range must be a (low, high) pair of N with 0 <= low <= high; got {value!r}")
        return low, high

    def expert_command_range(self) -> tuple[float, float]:
        """The running speeds the expert's transitions were tested into (the default range)."""
        return (0.58, 0.8)

    @property
    def push_peak(self) -> float:
        """N, the push's peak force of this episode."""
        return float(self._push_peak)

    @property
    def run_time(self) -> float | None:
        """s, when ``run_commanded`` turns to 1 in this episode (None: never)."""
        return self._run_time

    @property
    def design_constants(self) -> dict[str, Any]:
        return {**super().design_constants, "observation_names": OBSERVATION_NAMES}

    # ------------------------------------------------------------------ reset
    def _reset_option_names(self) -> set[str]:
        return super()._reset_option_names() | {"push_force", "run_time"}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = dict(options or {})
        self._push_option = options.get("push_force")
        if self._push_option is not None:
            self._push_option = finite_keyword("options['push_force']", self._push_option)
        self._run_time = (
            finite_keyword("options['run_time']", options["run_time"], optional=True)
            if "run_time" in options
            else self._default_run_time
        )
        return super().reset(seed=seed, options=options)

    def reset_model(self) -> np.ndarray:
        self._push_peak = (
            float(self.np_random.uniform(*self._push_range)) if self._push_option is None else self._push_option
        )
        self._push_now = 0.0
        self._start_reference()
        if self._start_state is not None:
            return super().reset_model()
        noise = self._reset_noise_scale
        qpos = np.zeros(7)
        qpos[2:7] = self._reference["rest"]
        qpos[3:7] += self.np_random.uniform(-noise, noise, size=4)
        qvel = np.zeros(7)
        qpos = self._stance_foot.place(qpos, STATIC_PENETRATION)
        for _ in range(4):  # the rear foot at REAR_FOOT_HEIGHT (its knee): the front foot loaded first
            self.set_state(qpos, qvel)
            error = self.data.site_xpos[self._foot_site[1], 2] - self._foot_radius - REAR_FOOT_HEIGHT
            qpos[6] -= error / 0.4  # the foot rises about 0.4 m per rad of knee flexion here
        self.set_state(qpos, qvel)
        self._start_estimate(qpos, qvel)
        return self._get_obs()

    # ------------------------------------------------------------------- step
    def step(self, action):
        t = float(self.data.time) - self._push_start
        force = self._push_peak * np.sin(np.pi * t / self._push_duration) if 0.0 <= t < self._push_duration else 0.0
        self._push_now = float(force)
        if force:  # at the hip: the force and its moment about the torso's centre of mass
            mujoco.mj_kinematics(self.model, self.data)  # the frames of this state (a copy's are fresh)
            arm = self.data.xpos[self._torso] - self.data.xipos[self._torso]
            self.data.xfrc_applied[self._torso, :3] = (force, 0.0, 0.0)
            self.data.xfrc_applied[self._torso, 3:] = np.cross(arm, (force, 0.0, 0.0))
        try:
            out = super().step(action)
        finally:
            self.data.xfrc_applied[self._torso] = 0.0
        return out

    def _run_commanded(self) -> bool:
        return self._run_time is not None and float(self.data.time) >= self._run_time - 1e-9

    def _get_obs(self) -> np.ndarray:
        return np.append(super()._get_obs(), float(self._run_commanded()))

    def _stopped_running(self) -> str | None:
        if not self._run_commanded() or float(self.data.time) < self._run_time + RUN_ALLOWANCE:
            self._time_since_running = 0.0
            return None
        return super()._stopped_running()

    # ------------------------------------------------------- knee-error stop
    def _start_reference(self) -> None:
        self._ref_stance = "walking"  # the gait whose stance constraint the current stance follows
        self._ref_leg = 0
        self._ref_flown = False
        self._knee_error = 0.0

    def _constraint(self) -> dict[str, Any]:
        ref = self._reference
        if self._ref_stance == "walking":
            return ref["walking"]
        family = ref["transitions"] if self._ref_stance == "transition" else ref["running"]
        speed = float(self._command[0])
        return min(family, key=lambda entry: abs(entry["speed"] - speed))

    def _update_estimators(self, propagate: bool = True) -> None:
        super()._update_estimators(propagate)
        if propagate:
            self._update_reference()

    def _update_reference(self) -> None:
        """Track the stance leg and the constraint of the current stance (class docstring) and the
        stance knee's distance from it."""
        touch = self.data.sensordata[self._touch_adr] > CONTACT_THRESHOLD
        if not touch.any():
            self._ref_flown = self._ref_flown or self._running_event()
            self._knee_error = 0.0
            return
        other = 1 - self._ref_leg
        if touch[other] and not touch[self._ref_leg] and self._ref_flown:  # landing after a flight
            self._ref_leg, self._ref_flown = other, False
            self._ref_stance = "running"
        elif touch[other] and self._phase() >= TOUCHDOWN_PHASE:  # a walking impact
            self._ref_leg = other
            if self._run_commanded() and self._ref_stance == "walking":
                self._ref_stance = "transition"
            elif self._ref_stance == "transition":
                self._ref_stance = "running"
        if touch[self._ref_leg]:
            c = self._constraint()
            s = float(np.clip(self._phase(), 0.0, 1.0))
            knee = self.data.qpos[4 + 2 * self._ref_leg]
            self._knee_error = float(abs(knee - bezier_point(c["alpha"], s)[1]))

    def _phase(self) -> float:
        """s of the current stance: theta_s = pitch + hip_st + knee_st / 2 on the constraint's range."""
        q = self.data.qpos
        theta = q[2] + q[3 + 2 * self._ref_leg] + 0.5 * q[4 + 2 * self._ref_leg]
        c = self._constraint()
        return (theta - c["theta_plus"]) / (c["theta_minus"] - c["theta_plus"])

    def _fall_reason(self) -> str | None:
        reason = super()._fall_reason()
        if reason is None and self._knee_error_limit is not None and self._knee_error > self._knee_error_limit:
            return "knee_tracking_error"
        return reason

    def _state_info(self) -> dict[str, Any]:
        return {
            **super()._state_info(),
            "push_force": float(getattr(self, "_push_now", 0.0)),
            "run_commanded": float(self._run_commanded()) if hasattr(self, "_run_time") else 0.0,
            "knee_error": float(getattr(self, "_knee_error", 0.0)),
        }


def _keyword_signature() -> inspect.Signature:
    """RabbitWalkToRunEnv's keywords as one signature (its own, then :class:`RabbitRunEnv`'s), for
    ``help()``, the docs and the keyword check."""
    own = inspect.signature(RabbitWalkToRunEnv.__init__).parameters
    parent = inspect.signature(RabbitRunEnv.__init__).parameters
    return inspect.Signature(
        [
            *(p for name, p in own.items() if name != "kwargs"),
            *(p for name, p in parent.items() if name not in ("self", *own)),
        ]
    )


RabbitWalkToRunEnv.__init__.__signature__ = _keyword_signature()  # type: ignore[attr-defined]
