"""RabbitRun-v0: RABBIT, the five-link planar biped, running ([Morris06]).

The robot model is ``assets/rabbit.xml`` (every physical figure and its source is listed
there). The model keywords of :class:`RabbitRunEnv` (torso mass, reflected rotor inertia,
identified joint friction) edit the model with :class:`mujoco.MjSpec` before compiling;
:func:`build_rabbit_model` is the one place where this happens, so a controller can compile
the same model from the environment's ``design_constants``.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from legged_envs.base import LeggedMujocoEnv, finite_keyword, resolve_model_path
from legged_envs.rabbit_model import (  # noqa: F401  (re-exported: the expert and reports import them from here)
    JOINT_NAMES,
    LAUNCH_QPOS_NAMES,
    LAUNCH_QVEL_NAMES,
    LAUNCH_STATES_FILE,
    MODEL_ELEMENTS,
    STATIC_PENETRATION,
    BodyKinematics,
    StanceFoot,
    build_rabbit_model,
    load_launch_states,
    save_launch_states,
)

#: names of the observation entries, in order (see the class docstring for units)
OBSERVATION_NAMES = (
    "pitch",
    "hip_1",
    "knee_1",
    "hip_2",
    "knee_2",
    "pitch_rate",
    "hip_1_rate",
    "knee_1_rate",
    "hip_2_rate",
    "knee_2_rate",
    "hip_height",
    "hip_forward_velocity",
    "hip_vertical_velocity",
    "foot_1_contact",
    "foot_2_contact",
    "command_forward_speed",
)
#: s, the control period: ``frame_skip`` defaults to ``CONTROL_PERIOD / timestep``
CONTROL_PERIOD = 0.002
#: contact force (N) above which a foot's force sensitive resistor reports contact
CONTACT_THRESHOLD = 5.0
#: the model keywords of [Morris06]'s machine: none, the packaged model is RABBIT as built (12 kg
#: torso; not modelled: the shock absorbers of the running experiments, which lengthened the shanks
#: by about 5 cm, Sec. 5.1); the paper's controller is ``RabbitHZDController(..., paper=True)``
PAPER_ENV_KWARGS: dict[str, Any] = {}
#: the commands the expert's gait family covers (m/s, 12 and 17 kg torso): ``command_range`` for it
FAMILY_COMMAND_RANGE = (0.5, 1.5)
#: s without a flight phase after which an episode ends as ``"stopped_running"``: two step periods
#: of the slowest shipped gait (the 0.5 m/s gaits of ``baselines/data/rabbit_gaits.json``, 12 and
#: 17 kg)
STOPPED_RUNNING_TIME = 1.2
#: s for which neither foot sensor may read contact before it counts as a flight phase: the stiff
#: contact chatters in stance, and in the expert's runs its no-contact readings in stance are much
#: shorter than this and its flights much longer (measured in commit 0ab999f; the figures: this
#: comment at cb2eb3e)
MIN_FLIGHT_TIME = 0.02


class RabbitRunEnv(LeggedMujocoEnv):
    r"""RABBIT running at a commanded average forward speed ([Morris06]).

    A torso and two legs of femur and tibia (0.4 m each) with point feet, four actuated
    joints (two hips, two knees), held to the sagittal plane by a boom (root joints x, z,
    pitch); the absolute orientation is unactuated. Model: ``assets/rabbit.xml``.

    **Control period.** ``dt = timestep * frame_skip`` = 0.0002 s x 10 = 2 ms (500 Hz). The
    torque is held over the control period. The ``timestep`` keyword changes the physics step
    (``frame_skip`` then defaults to ``0.002 / timestep``, the 500 Hz control kept). 0.2 ms is the
    largest step that keeps the expert's outcomes as at smaller steps (its speed error, friction
    ratio, landing against the rigid impact map of [Morris06] eq. 5, stance-foot creep and
    speed steps), at more steps per second, measured with
    ``python -m legged_envs.train.studies.rabbit.timestep_check`` (the figures: the comment on
    ``<option>`` in ``assets/rabbit.xml``). The paper controller's Poincare figures move with the
    step, so a report that gives them names the step. The foot's contact is tuned to come close
    to the rigid, non-bouncing landing the paper assumes (its comment in the XML).

    **Action** (normalized to [-1, 1], mapped linearly onto each actuator's range; values
    outside [-1, 1] are clipped; NaN, inf or a wrong shape raise ``ValueError``):

    ===== ========= ============================================== =============
    index name      meaning                                        range
    ===== ========= ============================================== =============
    0     hip_1     torque on femur 1 about the hip (+: backwards) -150..150 N m
    1     knee_1    torque on tibia 1 about the knee (+: flexion)  -150..150 N m
    2     hip_2     torque on femur 2 about the hip                -150..150 N m
    3     knee_2    torque on tibia 2 about the knee               -150..150 N m
    ===== ========= ============================================== =============

    **Observation** (float64): what RABBIT measured: the joint encoders, the torso angle and
    rate (the encoder between the boom and the torso), the feet's force sensors, the command,
    and the on-board estimate of the hip state (below). No entry is read from the simulator's
    root state (the hip's position and velocity, ``qpos[0:2]``, ``qvel[0:2]``).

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
    15    command_forward_speed   m/s, the commanded average running speed
    ===== ======================= =====================================================

    *Estimate of the hip state.* "When RABBIT is in flight, there is no accurate way to determine
    hip height ... During the stance phase, this problem is not an issue since the lower foot may
    always be assumed to be on the floor" ([Morris06] Sec. 5.3). In stance (a foot sensor reads
    contact) the loaded foot is assumed still on the floor: the hip sits where the leg's
    kinematics (encoders, :class:`BodyKinematics`) put it above that foot's lowest point and moves
    at minus that point's velocity relative to the hip. In flight the centre of mass flies
    ballistically from its last stance estimate (the stance kinematics at takeoff: eq. (7)), its
    horizontal velocity constant and its vertical one falling at g, and the hip is the centre of
    mass less its offset given by the encoders. Its error against the simulator's hip, in stance
    (the control period of the landing impact aside) and in flight, is bounded by
    ``tests/test_rabbit_run.py::test_onboard_hip_estimate_follows_the_hip``; the figures of a wider
    measurement (three speeds, both torso masses) are in this docstring at commit cb2eb3e. The
    estimate is memory of the environment (``deepcopy`` and pickle keep it).

    **Reward** = ``w_tracking tracking + w_alive alive + w_upright upright + w_energy energy``,
    each weighted term also in ``info["reward_<name>"]``; the weights (``reward_weights``) are
    the ``*_reward_weight`` / ``energy_cost_weight`` keywords. ``tracking = exp(-(v_x - v_cmd)^2
    / sigma^2)`` with ``v_x`` the true hip velocity and ``sigma = tracking_sigma``; ``alive = 1``;
    ``upright = -pitch^2``; ``energy = -sum |tau dq|`` (actuator work over the step, J).

    **Termination**: the hip falls below ``min_hip_height`` (``"hip_too_low"``), the torso
    tips past ``max_pitch`` (``"torso_tipped"``), a knee or hip touches the floor
    (``"knee_on_ground"``), the robot stops running (``"stopped_running"``: no flight phase,
    i.e. no foot sensor reading contact for :data:`MIN_FLIGHT_TIME`, for ``stopped_running_time``
    s, default :data:`STOPPED_RUNNING_TIME` = two step periods of the slowest gait; ``None``
    switches it off; standing is not running, and the alive reward never pays for it), or the
    simulation becomes unstable (``"simulation_unstable"``).
    Truncation: ``max_episode_steps`` (5000 steps = 10 s via ``gymnasium.make``).

    **Command**: the average running speed, drawn per episode uniformly from ``command_range``
    (default 0.5 to 1.0 m/s, the range the shipped training runs and the benchmark use), or
    set with ``reset(options={"command": v})``. The expert's gaits cover 0.5 to 1.5 m/s for the
    12 kg and the 17 kg torso: pass ``command_range=(0.5, 1.5)`` for the whole family.

    **Reset**: the robot starts at the beginning of a stance phase on leg 1 in the
    post-impact state of the shipped running gaits interpolated at the command (the launch
    states, ``assets/rabbit_launch_states.json``: :meth:`launch_state`), plus uniform noise of
    ``reset_noise_scale`` on the joint angles and rates, the stance foot resting on the floor.
    ``reset(options={"state": (qpos, qvel)})`` starts the episode from that simulator state
    instead (7 and 7 numbers, no noise): the restarts of the Poincaré analysis.

    **Info** (the simulator's truth, for rewards, metrics and tests; never observed): ``x_position``,
    ``z_position``, ``x_velocity``, ``z_velocity`` (hip position / velocity),
    ``pitch``, ``foot_1_x``, ``foot_1_height``, ``foot_2_x``, ``foot_2_height`` (m, foot
    centre x and height of the foot's lowest point), ``command``, ``actuator_work``, reward terms.

    **Rendering**: the keywords ``render_kwargs`` of :class:`~legged_envs.base.LeggedMujocoEnv`
    (``render_mode``, ``width``, ``height``, ``camera_id``, ``camera_name``,
    ``default_camera_config``); by default the model's ``"side"`` camera follows the robot.
    """

    observation_names = OBSERVATION_NAMES
    command_names = ("forward_speed",)
    model_elements = MODEL_ELEMENTS
    _memory_attrs = ("_estimate", "_com_estimate", "_time_in_flight")

    def __init__(
        self,
        xml_file: str | None = None,
        frame_skip: int | None = None,
        timestep: float | None = None,
        torso_mass: float = 12.0,
        rotor_inertia: bool = True,
        joint_friction: bool = False,
        command_range: Any = (0.5, 1.0),
        command_resample_interval: float | None = None,
        tracking_reward_weight: float = 1.0,
        alive_reward_weight: float = 0.5,
        upright_reward_weight: float = 1.0,
        energy_cost_weight: float = 0.01,
        tracking_sigma: float = 0.25,
        max_pitch: float = 0.8,
        min_hip_height: float = 0.5,
        reset_noise_scale: float = 0.005,
        stopped_running_time: float | None = STOPPED_RUNNING_TIME,
        **render_kwargs: Any,
    ):
        self._store_init_kwargs(locals())
        self._max_pitch = finite_keyword("max_pitch", max_pitch, positive=True)
        self._min_hip_height = finite_keyword("min_hip_height", min_hip_height)
        self._model_keywords = {
            "torso_mass": finite_keyword("torso_mass", torso_mass, positive=True),
            "rotor_inertia": bool(rotor_inertia),
            "joint_friction": bool(joint_friction),
        }
        self._model_path = resolve_model_path(xml_file, "rabbit.xml")
        self._timestep = finite_keyword("timestep", timestep, positive=True, optional=True)
        if frame_skip is None:  # the 2 ms control period at the physics step in use
            step = self._timestep or mujoco.MjModel.from_xml_path(self._model_path).opt.timestep
            frame_skip = max(1, round(CONTROL_PERIOD / step))
        super().__init__(
            model_path=self._model_path,
            frame_skip=frame_skip,
            observation_size=len(OBSERVATION_NAMES),
            command_range=command_range,
            command_resample_interval=command_resample_interval,
            reward_weights={
                "tracking": tracking_reward_weight,
                "alive": alive_reward_weight,
                "upright": upright_reward_weight,
                "energy": energy_cost_weight,
            },
            tracking_sigma=tracking_sigma,
            reset_noise_scale=reset_noise_scale,
            stopped_running_time=stopped_running_time,
            **render_kwargs,
        )
        m = self.model
        self._touch_adr = np.array([m.sensor("foot_1_touch").adr[0], m.sensor("foot_2_touch").adr[0]])
        self._foot_site = np.array([m.site("foot_1").id, m.site("foot_2").id])
        self._knee_body = np.array([m.body("tibia_1").id, m.body("tibia_2").id])
        self._foot_radius = float(m.geom("foot_1").size[0])
        launch = load_launch_states()
        self._launch_speeds, self._launch_table = launch[min(launch, key=lambda mass: abs(mass - torso_mass))]
        self._stance_foot = StanceFoot(m, self.data)
        self._start_state: Any = None
        self._kinematics = BodyKinematics(m)
        self._gravity = float(-m.opt.gravity[2])
        self._estimate = np.zeros(3)  # hip height, forward and vertical velocity (on board)
        self._com_estimate = np.zeros(3)  # centre of mass height, forward and vertical velocity
        self._time_in_flight = 0.0  # s for which neither foot sensor has read contact

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = build_rabbit_model(self.fullpath, **self._model_keywords)
        if self._timestep is not None:
            model.opt.timestep = self._timestep
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def expert_command_range(self) -> tuple[float, float]:
        """The speeds the expert's gait family covers (:data:`FAMILY_COMMAND_RANGE`)."""
        return FAMILY_COMMAND_RANGE

    # ------------------------------------------------------------------ model
    @property
    def design_constants(self) -> dict[str, Any]:
        """Fixed figures a controller may be designed with (from the model and keywords)."""
        m = self.model
        return {
            "dt": self.dt,
            "timestep": float(m.opt.timestep),
            "frame_skip": int(self.frame_skip),
            "gravity": float(-m.opt.gravity[2]),
            "model_path": self._model_path,
            **self._model_keywords,
            "total_mass": float(m.body_subtreemass[m.body("torso").id]),
            "femur_length": float(-m.body("tibia_1").pos[2]),
            "tibia_length": float(-m.site("foot_1").pos[2]),
            "torso_length": float(2.0 * m.geom("torso_geom").size[1]),
            "foot_radius": self._foot_radius,
            "torque_limit": float(m.actuator("hip_1").ctrlrange[1]),
            "contact_threshold": CONTACT_THRESHOLD,
            "observation_names": OBSERVATION_NAMES,
            "ctrl_mid": self._ctrl_mid.copy(),
            "ctrl_half": self._ctrl_half.copy(),
        }

    def launch_state(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Start-of-stance state (qpos, qvel) for a command ``speed``: the launch states of the
        nearest torso mass interpolated linearly in the speed (clipped to their range), the
        stance foot (leg 1) on the floor at x = 0."""
        speeds, table = self._launch_speeds, self._launch_table
        s = float(np.clip(speed, speeds[0], speeds[-1]))
        row = np.array([np.interp(s, speeds, table[:, j]) for j in range(table.shape[1])])
        qpos = np.zeros(7)
        qpos[2:7] = row[:5]
        return self._stance_foot.place(qpos), row[5:].copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._start_state = None if options is None else options.get("state")
        return super().reset(seed=seed, options=options)

    def _reset_option_names(self) -> set[str]:
        return super()._reset_option_names() | {"state"}

    def _parse_state_option(self, value: Any) -> tuple[np.ndarray, np.ndarray]:
        try:
            qpos, qvel = (np.asarray(part, dtype=np.float64) for part in value)
        except (TypeError, ValueError):
            qpos = qvel = np.zeros(0)
        nq, nv = self.model.nq, self.model.nv
        if qpos.shape != (nq,) or qvel.shape != (nv,) or not (np.isfinite(qpos).all() and np.isfinite(qvel).all()):
            raise ValueError(f"options['state'] must be (qpos, qvel) of {nq} and {nv} finite numbers; got {value!r}")
        return qpos, qvel

    def reset_model(self) -> np.ndarray:
        if self._start_state is not None:
            qpos, qvel = self._parse_state_option(self._start_state)
            self._start_state = None
            self.set_state(qpos, qvel)
            self._start_estimate(qpos, qvel)
            return self._get_obs()
        noise = self._reset_noise_scale
        qpos, qvel = self.launch_state(float(self._command[0]))
        qpos[3:7] += self.np_random.uniform(-noise, noise, size=4)
        qvel[3:7] += self.np_random.uniform(-noise, noise, size=4)
        # re-place the stance foot after the noise so that it neither floats nor sinks: it rests
        # at the contact's static penetration (~ g tau^2, 0.04 mm)
        qpos = self._stance_foot.place(qpos, STATIC_PENETRATION)
        self.set_state(qpos, qvel)
        self._start_estimate(qpos, qvel)
        return self._get_obs()

    # ------------------------------------------------------ on-board estimate
    def _start_estimate(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """The estimate at reset: from the stance kinematics when a foot is loaded; a state
        given in flight (``options["state"]``) starts the ballistic estimate from that state, as an
        operator launching the robot would know it."""
        self._time_in_flight = 0.0
        if not self._feet_loaded():
            self._kinematics.update(qpos[2:7], qvel[2:7])
            self._com_estimate[:] = (qpos[1] + self._kinematics.com[1], *(qvel[0:2] + self._kinematics.com_velocity))
        self._update_estimators(propagate=False)

    def _update_estimators(self, propagate: bool = True) -> None:
        """The hip state from the encoders, the foot sensors and ballistic flight (class docstring).

        Stance (a foot sensor reads contact): the loaded foot stands still on the floor, so the hip
        is where the leg kinematics put it above that foot and moves at minus the foot's velocity
        relative to the hip. Flight: the centre of mass flies ballistically from its last stance
        estimate (horizontal velocity constant, vertical velocity decreasing at g), and the hip is
        the centre of mass minus its offset from the hip given by the encoders."""
        d = self.data
        kin = self._kinematics
        kin.update(d.qpos[2:7], d.qvel[2:7])  # the encoders: torso angle, joints, their rates
        touch = d.sensordata[self._touch_adr]
        est, com = self._estimate, self._com_estimate
        if touch.max() > CONTACT_THRESHOLD:
            self._time_in_flight = 0.0
            leg = int(touch[1] > touch[0])  # the loaded foot
            est[0] = -kin.feet[leg, 1]
            est[1:] = -kin.feet_velocity[leg]
            com[0] = est[0] + kin.com[1]
            com[1:] = est[1:] + kin.com_velocity
            return
        if propagate:
            self._time_in_flight += self.dt
            dt, g = self.dt, self._gravity
            com[0] += com[2] * dt - 0.5 * g * dt * dt
            com[2] -= g * dt
        est[0] = com[0] - kin.com[1]
        est[1:] = com[1:] - kin.com_velocity

    def _feet_loaded(self) -> bool:
        return bool(self.data.sensordata[self._touch_adr].max() > CONTACT_THRESHOLD)

    def _running_event(self) -> bool:
        """A flight phase: neither foot sensor has read contact for :data:`MIN_FLIGHT_TIME`."""
        return self._time_in_flight >= MIN_FLIGHT_TIME - 1e-9

    def _get_obs(self) -> np.ndarray:
        # in the order of OBSERVATION_NAMES: encoders (qpos/qvel[2:7] = pitch and the four joints),
        # the on-board hip estimate, the foot sensors, the command; never qpos/qvel[0:2] (the hip)
        q = self.data.qpos[2:7].tolist()
        v = self.data.qvel[2:7].tolist()
        contact = (self.data.sensordata[self._touch_adr] > CONTACT_THRESHOLD).tolist()
        return np.array([*q, *v, *self._estimate.tolist(), *contact, self._command[0]], dtype=np.float64)

    # ----------------------------------------------------------------- reward
    def _tracked_velocity(self) -> list[float]:
        return [float(self.data.qvel[0])]

    def _reward_terms(self, action: np.ndarray, work: np.ndarray) -> dict[str, float]:
        pitch = float(self.data.qpos[2])
        return {
            "tracking": self._tracking_term(),
            "alive": 1.0,
            "upright": -pitch * pitch,
            "energy": -float(work.sum()),
        }

    def _fall_reason(self) -> str | None:
        if self.data.qpos[1] < self._min_hip_height:
            return "hip_too_low"
        if abs(self.data.qpos[2]) > self._max_pitch:
            return "torso_tipped"
        if (self.data.xpos[self._knee_body, 2] < 0.02).any():
            return "knee_on_ground"
        return None

    def _state_info(self) -> dict[str, Any]:
        d = self.data
        feet = d.site_xpos[self._foot_site]
        r = self._foot_radius
        return {
            "x_position": float(d.qpos[0]),
            "z_position": float(d.qpos[1]),
            "x_velocity": float(d.qvel[0]),
            "z_velocity": float(d.qvel[1]),
            "pitch": float(d.qpos[2]),
            "foot_1_x": float(feet[0, 0]),
            "foot_1_height": float(feet[0, 2] - r),
            "foot_2_x": float(feet[1, 0]),
            "foot_2_height": float(feet[1, 2] - r),
        }
