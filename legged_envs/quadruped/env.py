"""The quadruped of Raibert, Chepponis and Brown ([Raibert86], Secs. IV-V): QuadTrot-v0,
QuadPace-v0 and QuadBound-v0 are one robot and one model, run in the three virtual-leg gaits
(:class:`QuadrupedEnv`); QuadRun-v0 extends it (:mod:`legged_envs.quadruped.run`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from legged_envs.base import LeggedMujocoEnv, finite_keyword, resolve_model_path
from legged_envs.quadruped.kinematics import GAITS

_BASE_NAMES = (
    "pitch",
    "roll",
    "pitch_rate",
    "roll_rate",
    *(f"hip_x_{i}" for i in range(1, 5)),
    *(f"hip_y_{i}" for i in range(1, 5)),
    *(f"hip_x_rate_{i}" for i in range(1, 5)),
    *(f"hip_y_rate_{i}" for i in range(1, 5)),
    *(f"hydraulic_length_{i}" for i in range(1, 5)),
    *(f"leg_length_{i}" for i in range(1, 5)),
    *(f"spring_length_{i}" for i in range(1, 5)),
    *(f"spring_length_rate_{i}" for i in range(1, 5)),
    *(f"foot_contact_{i}" for i in range(1, 5)),
    "command_forward_speed",
    "command_lateral_speed",
)
_ESTIMATE_NAMES = ("forward_velocity_estimate", "lateral_velocity_estimate", "altitude_estimate")

#: names of the observation entries, in order, with the on-board estimate (the default)
OBSERVATION_NAMES = _BASE_NAMES + _ESTIMATE_NAMES
#: names of the observation entries without the estimate (``include_velocity_estimate=False``)
OBSERVATION_NAMES_NO_ESTIMATE = _BASE_NAMES
#: entries that ``turning=True`` appends to either layout: the rate gyro and the yaw-rate command
TURNING_NAMES = ("yaw_rate", "command_yaw_rate")

#: the command's components and their default range, without and with ``turning=True``
COMMAND_NAMES = ("forward_speed", "lateral_speed")
TURNING_COMMAND_NAMES = (*COMMAND_NAMES, "yaw_rate")
DEFAULT_COMMAND_RANGE = ((0.0, 1.5), (-0.5, 0.5))
#: the default command range of each gait (forward, lateral; m/s): the bound is commanded in
#: forward speed only (its lateral command is fixed at zero)
GAIT_COMMAND_RANGE = {
    "trot": DEFAULT_COMMAND_RANGE,
    "pace": ((0.0, 1.0), (-0.3, 0.3)),
    "bound": ((0.5, 1.2), (0.0, 0.0)),
}
DEFAULT_YAW_RATE_RANGE = (-0.5, 0.5)

#: the model keywords of the paper's machine: the packaged model is already the machine of
#: [Raibert86] Table II (see the XML), so there are none; the paper's controller is
#: ``QuadrupedController(..., paper=True)``.
PAPER_ENV_KWARGS: dict[str, Any] = {}

#: contact threshold of the foot switches, N (a closed switch reads the normal force)
TOUCH_THRESHOLD = 1.0


class QuadrupedEnv(LeggedMujocoEnv):
    r"""The trotting quadruped of [Raibert86], commanded with a
    two-axis joystick to run at a desired forward and lateral speed (and, with ``turning=True``,
    a third axis: the yaw rate).

    A 25.2 kg body and four 1.40 kg telescoping legs with two-axis hips (model:
    ``assets/quadruped.xml``, where every figure of Table II and its source is listed). Each leg
    has a hydraulic length actuator (a position servo, eq. (10)) in series with an air spring
    that stiffens as it compresses (cubic fit to the gas law, 2100 N/m at full extension).
    Legs are numbered as the paper: 1 left front, 2 left rear, 3 right rear, 4 right front;
    trotting pairs A = (1, 3), B = (2, 4).

    **Control period.** ``dt = timestep * frame_skip`` = 0.0005 s x 10 = 0.005 s (200 Hz).
    (``frame_skip=20`` gives 100 Hz; the expert then lowers its hip velocity gain by itself.)

    **Model approximations** (details in the XML): the air spring is a cubic fit (within 5.5 %)
    to an adiabatic gas law whose bore and gas column are chosen so that it has Table II's
    2100 N/m at full extension; the split of the sprung leg mass between housing and rod, the
    leg's inertia distribution (0.14 kg m^2 about the hip met at mid-stroke), foot size and
    friction, joint and servo damping and the hydraulic servo gains are chosen, not measured;
    the hydraulic actuators are ideal force-limited position servos (no valve or oil dynamics);
    the hip actuators are ideal torque sources; yaw inertia 1.855 kg m^2 (English column).

    **Action** (12, normalized to [-1, 1], mapped linearly onto each actuator's range; values
    outside are clipped; NaN, inf or a wrong shape raise ``ValueError``). For leg ``i`` = 1..4
    the entries ``3(i-1) + k`` are:

    ===== ================ ======================================================= ==============
    k     name             meaning                                                 range
    ===== ================ ======================================================= ==============
    0     hip_x_i          torque sweeping the leg fore-aft (positive: foot fwd)    -111..111 N m
    1     hip_y_i          torque sweeping the leg sideways (positive: foot left)   -77.6..77.6 N m
    2     hydraulic_i      set point of the hydraulic length servo (extension)      0..0.229 m
    ===== ================ ======================================================= ==============

    **Observation** (float64): what the machine measured (Fig. 9 caption: pitch and roll, hip
    actuator positions and velocities, hydraulic and overall leg lengths, air-spring state, foot
    switches) plus the command, and by default (``include_velocity_estimate=True``) the on-board
    estimate. No privileged simulator state: no yaw, no position, no true velocity.

    ====== ============================= ===================================================
    index  name                          unit / meaning
    ====== ============================= ===================================================
    0      pitch                         rad, positive nose down (vertical gyro)
    1      roll                          rad, positive left side up
    2      pitch_rate                    rad/s, body angular velocity about its y axis (gyro)
    3      roll_rate                     rad/s, body angular velocity about its x axis (gyro)
    4-7    hip_x_1..4                    rad, fore-aft hip angle, positive foot forward
    8-11   hip_y_1..4                    rad, sideways hip angle, positive foot left
    12-15  hip_x_rate_1..4               rad/s
    16-19  hip_y_rate_1..4               rad/s
    20-23  hydraulic_length_1..4         m, w_l = 0.337..0.566 (eq. (9))
    24-27  leg_length_1..4               m, r = w_l + r_s, hip to the bottom of the foot
    28-31  spring_length_1..4            m, air-spring length r_s, 0.102 = fully extended
    32-35  spring_length_rate_1..4       m/s (the machine differentiated the spring pressure)
    36-39  foot_contact_1..4             1 if the foot switch is closed, else 0
    40     command_forward_speed         m/s, joystick x_d (heading frame)
    41     command_lateral_speed         m/s, joystick y_d, positive left
    42     forward_velocity_estimate     m/s  } on-board estimate, only with
    43     lateral_velocity_estimate     m/s  } include_velocity_estimate=True
    44     altitude_estimate             m    } (body COM above the floor)
    ====== ============================= ===================================================

    *Estimate* ([Raibert86], Sec. V): "with the assumption that the feet do not move with respect
    to the ground during stance ... Gyroscope and hip angle measurements are used together with
    kinematics"; "the forward running velocity does not change during flight". Each step, the
    feet that touch the ground now and touched it one step before give the body velocity as
    minus the change of their position relative to the body, expressed in the heading frame
    (leg kinematics rotated by the measured pitch and roll), averaged over those feet. In flight
    the horizontal estimate is held and the altitude follows a ballistic path.

    *Heading frame.* The machine measured no yaw angle, so neither does the observation.
    Commands, estimates and the tracking reward live in the *heading frame* (horizontal axes
    turned with the body's yaw): the joystick steers relative to where the body points, as an
    operator's would; ``info["yaw"]`` reports the heading (diagnostic only).

    **Turning** (``turning=True``): the command gets a third component, ``yaw_rate`` (rad/s,
    positive turning left: the rate of change of the heading, default range
    ``DEFAULT_YAW_RATE_RANGE`` = +-0.5 rad/s), and two entries are appended to the observation:

    ====== ============================= ===================================================
    index  name                          unit / meaning
    ====== ============================= ===================================================
    last-1 yaw_rate                      rad/s, body angular velocity about its z axis (rate gyro)
    last   command_yaw_rate              rad/s, the commanded heading rate
    ====== ============================= ===================================================

    ``gymnasium.make("QuadTrot-v0")`` keeps the two-axis command and the 45-entry observation;
    the keyword changes the spaces the way Gymnasium's v5 environments do with theirs (e.g.
    Ant-v5's ``include_cfrc_ext_in_observation``), so ``gymnasium.make("QuadTrot-v0",
    turning=True)`` is the turning task.

    **Reward** = the sum of the terms below times their weights (``reward_weights``: the
    ``*_reward_weight`` / ``energy_cost_weight`` keywords), each weighted term in
    ``info["reward_<name>"]``: ``tracking = exp(-|v - v_cmd|^2 / sigma^2)`` with ``v`` the
    tracked velocity ``info["tracked_velocity"]`` (the true body velocity in the heading frame,
    forward and lateral, then with ``turning=True`` the heading rate) and ``sigma =
    tracking_sigma``; ``attitude = -(pitch^2 +
    roll^2)``; ``height = -(z - z_nominal)^2`` with ``z`` the body's COM height; ``energy = -sum
    |F dl|`` (actuator work over the step, J); ``alive = 1``.

    **Termination**: ``"body_tipped"`` (``|pitch|`` or ``|roll|`` > ``max_tilt``), ``"body_too_low"`` (COM
    below ``min_height``), ``"stopped_running"`` (no flight phase, all four feet off the ground,
    for more than ``stopped_running_time`` seconds: standing or walking is not trotting; the
    expert's figures are in ``tests/test_quadruped.py``; ``None`` switches the check off),
    ``"simulation_unstable"``; reason in ``info["termination_reason"]``.
    The thresholds and reward terms are the same for every gait. In the pace the body rolls by
    design (a lateral pair supports it 0.12 m to the side; the expert's roll per stride is
    measured in ``reports/quadruped/pace.md``, ``python -m legged_envs.train.studies.quadruped.gaits
    --gait pace``), well inside ``max_tilt`` = 0.6 rad (34 deg), so rolling is not called a fall,
    and its attitude cost is small beside the alive bonus. In the bound the body pitches by
    design (the pairs stand 0.388 m ahead of and behind the COM; the expert's pitch per stride:
    ``reports/quadruped/bound.md``, ``--gait bound``), also inside ``max_tilt``, so pitching is
    not called a fall either; the bound's falls pass 0.6 rad in a long flight (same report).
    Truncation: ``max_episode_steps`` (2000 steps = 10 s via ``gymnasium.make``).

    **Info**: ``x_position``, ``y_position`` (world, m), ``z_position`` (m), ``x_velocity``,
    ``y_velocity`` (true body velocity, world frame, m/s), ``forward_velocity``,
    ``lateral_velocity`` (true body velocity in the heading frame, m/s), ``yaw_rate`` (true
    heading rate, rad/s), ``tracked_velocity`` (what the command asks for: forward, lateral and,
    with ``turning=True``, yaw rate), ``pitch``, ``roll``, ``yaw`` (rad),
    ``foot_force`` (4 normal foot forces, N), ``spring_force`` (4 axial air-spring forces, N),
    ``command``, ``actuator_work`` and the reward terms.

    **Rendering**: the keywords ``render_kwargs`` of :class:`~legged_envs.base.LeggedMujocoEnv`
    (``render_mode``, ``width``, ``height``, ``camera_id``, ``camera_name``,
    ``default_camera_config``); by default the model's ``"side"`` camera follows the robot.
    """

    observation_names = OBSERVATION_NAMES
    command_names = COMMAND_NAMES
    model_elements = {
        "body": ("body", *(f"{part}_{i}" for part in ("housing", "rod", "lower") for i in range(1, 5))),
        "joint": tuple(f"{joint}_{i}" for i in range(1, 5) for joint in ("hip_x", "hip_y", "hydraulic", "spring")),
        "geom": tuple(f"foot_{i}" for i in range(1, 5)),
        "sensor": tuple(f"foot_touch_{i}" for i in range(1, 5)),
        "actuator": tuple(f"{joint}_{i}" for i in range(1, 5) for joint in ("hip_x", "hip_y", "hydraulic")),
    }
    _memory_attrs = ("_estimate", "_prev_feet", "_prev_contact", "_attitude", "_heading_v", "_q_list", "_yaw_rate")

    def __init__(
        self,
        xml_file: str | None = None,
        frame_skip: int = 10,
        command_range: Any = None,
        command_resample_interval: float | None = None,
        include_velocity_estimate: bool = True,
        turning: bool = False,
        gait: str = "trot",
        tracking_reward_weight: float = 1.0,
        attitude_reward_weight: float = 2.0,
        height_reward_weight: float = 2.0,
        energy_cost_weight: float = 0.002,
        alive_reward_weight: float = 0.5,
        tracking_sigma: float = 0.25,
        nominal_height: float = 0.55,
        max_tilt: float = 0.6,
        min_height: float = 0.3,
        stopped_running_time: float | None = 1.0,
        reset_noise_scale: float = 0.01,
        **render_kwargs: Any,
    ):
        self._store_init_kwargs(locals())
        if gait not in GAITS:
            raise ValueError(f"gait must be one of {sorted(GAITS)}, got {gait!r}")
        self._gait = gait
        self._include_estimate = bool(include_velocity_estimate)
        self._turning = bool(turning)
        self._nominal_height = finite_keyword("nominal_height", nominal_height)
        self._max_tilt = finite_keyword("max_tilt", max_tilt, positive=True)
        self._min_height = finite_keyword("min_height", min_height)
        #: this instance's layout and command (the class attributes are the defaults)
        names = OBSERVATION_NAMES if self._include_estimate else OBSERVATION_NAMES_NO_ESTIMATE
        names = names + TURNING_NAMES if self._turning else names
        self.observation_names = names + self._extra_observation_names()
        self.command_names = TURNING_COMMAND_NAMES if self._turning else COMMAND_NAMES
        if command_range is None:
            base_range = GAIT_COMMAND_RANGE[gait]
            command_range = (*base_range, DEFAULT_YAW_RATE_RANGE) if self._turning else base_range
        super().__init__(
            model_path=resolve_model_path(xml_file, "quadruped.xml"),
            frame_skip=frame_skip,
            observation_size=len(self.observation_names),
            command_range=command_range,
            command_resample_interval=command_resample_interval,
            reward_weights={
                "tracking": tracking_reward_weight,
                "attitude": attitude_reward_weight,
                "height": height_reward_weight,
                "energy": energy_cost_weight,
                "alive": alive_reward_weight,
                **self._extra_reward_weights(),
            },
            tracking_sigma=tracking_sigma,
            reset_noise_scale=reset_noise_scale,
            stopped_running_time=stopped_running_time,
            **render_kwargs,
        )
        self._index_model()

    def _index_model(self) -> None:
        """The model's joint, sensor and body indices and the views into the simulator state that
        the estimators and the observation read; the estimators' memory at rest."""
        m = self.model
        self._gravity = float(-m.opt.gravity[2])
        jq = lambda name: int(m.jnt_qposadr[m.joint(name).id])  # noqa: E731
        jv = lambda name: int(m.jnt_dofadr[m.joint(name).id])  # noqa: E731
        legs = range(1, 5)
        self._q_hx = np.array([jq(f"hip_x_{i}") for i in legs])
        self._q_hy = np.array([jq(f"hip_y_{i}") for i in legs])
        self._q_hyd = np.array([jq(f"hydraulic_{i}") for i in legs])
        self._q_spr = np.array([jq(f"spring_{i}") for i in legs])
        self._v_hx = np.array([jv(f"hip_x_{i}") for i in legs])
        self._v_hy = np.array([jv(f"hip_y_{i}") for i in legs])
        self._v_hyd = np.array([jv(f"hydraulic_{i}") for i in legs])
        self._v_spr = np.array([jv(f"spring_{i}") for i in legs])
        # contiguous index blocks: qpos = [root 7 | (hx, hy, hyd, spr) x 4]
        self._qsel = np.concatenate((self._q_hx, self._q_hy, self._q_hyd, self._q_spr))
        self._vsel = np.concatenate((self._v_hx, self._v_hy, self._v_hyd, self._v_spr))
        self._touch_adr = np.array([int(m.sensor(f"foot_touch_{i}").adr[0]) for i in legs])
        self._hips = np.array([m.body(f"housing_{i}").pos for i in legs])
        self._foot_radius = float(m.geom("foot_1").size[0])
        # leg length r = base + hydraulic - spring, hydraulic length w_l = w_min + hydraulic
        foot_z = float(m.body("lower_1").pos[2] + m.body("rod_1").pos[2] + m.geom("foot_1").pos[2])
        self._leg_base = -foot_z + self._foot_radius  # 0.439 m
        self._spring_stroke = float(m.jnt_range[m.joint("spring_1").id][1])
        self._hydraulic_min = self._leg_base - self._spring_stroke  # 0.337 m
        # views into the simulator state, laid out as [root | (hip_x, hip_y, hydraulic, spring) x 4]
        if (
            not (np.diff(self._qsel.reshape(4, 4).T.ravel()) == 1).all()
            or not (np.diff(self._vsel.reshape(4, 4).T.ravel()) == 1).all()
        ):
            raise ValueError("quadruped model: each leg's joints must be hip_x, hip_y, hydraulic, spring in order")
        self._touch = self.data.sensordata[self._touch_adr[0] : self._touch_adr[0] + 4]
        if not (np.diff(self._touch_adr) == 1).all():
            raise ValueError("quadruped model: the four foot touch sensors must be consecutive")
        self._leg_q_flat = self.data.qpos[self._q_hx[0] : self._q_hx[0] + 16]
        self._hips_list = self._hips.tolist()
        self._leg_v_flat = self.data.qvel[self._v_hx[0] : self._v_hx[0] + 16]
        self._q_list = self._leg_q_flat.tolist()
        self._attitude = (0.0, 0.0, 0.0)
        self._heading_v = (0.0, 0.0)
        self._yaw_rate = 0.0
        self._qvel_xy = self.data.qvel[0:2]
        self._spring_dofs = slice(int(self._v_spr[0]), int(self._v_spr[-1]) + 1, 4)
        self._estimate = np.zeros(4)  # forward, lateral, vertical velocity; altitude
        self._prev_feet = [(0.0, 0.0, 0.0)] * 4
        self._prev_contact = [False] * 4

    # ----------------------------------------------------- hooks of a task
    def _extra_observation_names(self) -> tuple[str, ...]:
        """Entries a task built on this robot appends to the observation (its ``_get_obs`` appends
        their values); none here."""
        return ()

    def _extra_reward_weights(self) -> dict[str, float]:
        """Reward terms a task adds, by weight (its ``_reward_terms`` adds their values); none here."""
        return {}

    def expert_command_range(self) -> Any:
        """The gait's default range (:data:`GAIT_COMMAND_RANGE`, the yaw rate's with ``turning``):
        the commands of the expert's long runs (reports/quadruped)."""
        base = GAIT_COMMAND_RANGE[self._gait]
        return (*base, DEFAULT_YAW_RATE_RANGE) if self._turning else base

    # ------------------------------------------------------------------ model
    @property
    def design_constants(self) -> dict[str, Any]:
        """Fixed figures a controller may be designed with (from the model and keywords)."""
        m = self.model
        sid = m.joint("spring_1").id
        return {
            "dt": self.dt,
            "gravity": self._gravity,
            "total_mass": float(m.body_subtreemass[m.body("body").id]),
            "body_inertia": tuple(float(v) for v in m.body_inertia[m.body("body").id]),
            "hip_positions": self._hips.copy(),
            "foot_radius": self._foot_radius,
            "hydraulic_length_range": (
                self._hydraulic_min,
                self._hydraulic_min + float(m.jnt_range[m.joint("hydraulic_1").id][1]),
            ),
            "spring_stroke": self._spring_stroke,
            "spring_coefficients": (
                float(m.jnt_stiffness[sid]),
                *(float(v) for v in m.jnt_stiffnesspoly[sid][:2]),
            ),
            "spring_ref": float(m.qpos_spring[m.jnt_qposadr[sid]]),
            "hip_x_range": tuple(float(v) for v in m.jnt_range[m.joint("hip_x_1").id]),
            "hip_y_range": tuple(float(v) for v in m.jnt_range[m.joint("hip_y_1").id]),
            "hip_x_torque_limit": float(m.actuator("hip_x_1").ctrlrange[1]),
            "hip_y_torque_limit": float(m.actuator("hip_y_1").ctrlrange[1]),
            "leg_thrust_limit": float(m.actuator("hydraulic_1").forcerange[1]),
            "include_velocity_estimate": self._include_estimate,
            "turning": self._turning,
            "gait": self._gait,
            "pairs": GAITS[self._gait],
            "observation_names": self.observation_names,
            "ctrl_mid": self._ctrl_mid.copy(),
            "ctrl_half": self._ctrl_half.copy(),
        }

    def reset_model(self) -> np.ndarray:
        noise = self._reset_noise_scale
        qpos = self.init_qpos.copy()
        qvel = self.init_qvel.copy()
        # Standing on four vertical legs, hydraulics at 0.14 m extension (w_l = 0.477 m), air
        # springs fully extended (75 N per leg is below the 130 N preload): hip height 0.616 m.
        qpos[self._q_hyd] = 0.14
        qpos[self._q_spr] = 0.0
        qpos[2] = self._leg_base + 0.14 - 0.0005
        qpos[self._q_hx] += self.np_random.uniform(-noise, noise, size=4)
        qpos[self._q_hy] += self.np_random.uniform(-noise, noise, size=4)
        qvel[:] += self.np_random.uniform(-noise, noise, size=qvel.shape)
        self.set_state(qpos, qvel)
        self._estimate[:] = 0.0
        self._estimate[3] = qpos[2]
        self._prev_contact = [False] * 4
        self._update_estimators()
        return self._get_obs()

    # ------------------------------------------------------------- kinematics
    def _update_attitude(self) -> None:
        """Pitch, roll (ZYX Euler, as a vertical gyro reads them), yaw and the heading rate
        ``d yaw / dt = (w_y sin roll + w_z cos roll) / cos pitch`` (body rates w) from the root state;
        computed once per step and shared by the observation, reward, info and termination."""
        w, x, y, z = self.data.qpos[3:7]
        s = -2.0 * (x * z - w * y)
        pitch = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
        roll = math.atan2(2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))
        yaw = math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
        self._attitude = (pitch, roll, yaw)
        vx, vy = self._qvel_xy.tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        self._heading_v = (c * vx + s * vy, -s * vx + c * vy)
        _, rate_y, rate_z = self.data.qvel[3:6].tolist()
        self._yaw_rate = (rate_y * math.sin(roll) + rate_z * math.cos(roll)) / math.cos(pitch)

    def _update_estimators(self) -> None:
        """On-board velocity and altitude estimate from stance-leg kinematics (see class doc).

        Plain Python floats: for four legs this is several times cheaper than small numpy ops."""
        self._update_attitude()
        pitch, roll, _ = self._attitude
        sp, cp = math.sin(pitch), math.cos(pitch)
        sr, cr = math.sin(roll), math.cos(roll)
        q = self._q_list = self._leg_q_flat.tolist()  # (hip_x, hip_y, hydraulic, spring) x 4
        touch = self._touch.tolist()
        base = self._leg_base
        hips = self._hips_list
        prev, prev_contact = self._prev_feet, self._prev_contact
        feet = []
        contact = []
        sx = sy = sz = 0.0
        n_both = 0
        hz = 0.0
        n_contact = 0
        for i in range(4):
            hx, hy, hyd, spr = q[4 * i : 4 * i + 4]
            r = base + hyd - spr
            chy = math.cos(hy)
            # hip-to-sole vector in the body frame (the point of the foot on the leg axis, which a
            # rolling foot keeps fixed to first order; the foot centre would move by R dtheta/dt),
            # plus the hip position
            bx = r * chy * math.sin(hx) + hips[i][0]
            by = r * math.sin(hy) + hips[i][1]
            bz = -r * chy * math.cos(hx) + hips[i][2]
            # body frame -> heading frame: Ry(pitch) Rx(roll)
            y1 = cr * by - sr * bz
            z1 = sr * by + cr * bz
            px = cp * bx + sp * z1
            pz = -sp * bx + cp * z1
            feet.append((px, y1, pz))
            c = touch[i] > TOUCH_THRESHOLD
            contact.append(c)
            if c:
                n_contact += 1
                hz += pz
                if prev_contact[i]:
                    n_both += 1
                    ox, oy, oz = prev[i]
                    sx += ox - px
                    sy += oy - y1
                    sz += oz - pz
        est = self._estimate
        dt = self.dt
        if n_both:
            k = 1.0 / (n_both * dt)
            est[0] = sx * k
            est[1] = sy * k
            est[2] = sz * k
        if n_contact:
            est[3] = -hz / n_contact
        else:  # flight: horizontal velocity held, ballistic vertical motion
            est[3] += est[2] * dt - 0.5 * self._gravity * dt * dt
            est[2] -= self._gravity * dt
        self._prev_feet = feet
        self._prev_contact = contact

    def _get_obs(self) -> np.ndarray:
        # uses the attitude, joint list and contacts cached by _update_estimators this step
        pitch, roll, _ = self._attitude
        q = self._q_list
        v = self._leg_v_flat.tolist()
        w = self.data.qvel
        hmin, stroke = self._hydraulic_min, self._spring_stroke
        hyd = [hmin + q[4 * i + 2] for i in range(4)]
        spring = [stroke - q[4 * i + 3] for i in range(4)]
        values = [
            pitch,
            roll,
            float(w[4]),
            float(w[3]),
            *q[0::4],
            *q[1::4],
            *v[0::4],
            *v[1::4],
            *hyd,
            *(hyd[i] + spring[i] for i in range(4)),
            *spring,
            *(-x for x in v[3::4]),
            *(1.0 if c else 0.0 for c in self._prev_contact),
            *self._command[:2].tolist(),
        ]
        if self._include_estimate:
            e = self._estimate
            values += (float(e[0]), float(e[1]), float(e[3]))
        if self._turning:
            values += (float(w[5]), float(self._command[2]))
        return np.array(values)

    # ----------------------------------------------------------------- reward
    def _tracked_velocity(self) -> list[float]:
        return [*self._heading_v, self._yaw_rate] if self._turning else list(self._heading_v)

    def _running_event(self) -> bool:
        return not any(self._prev_contact)  # flight: no foot switch closed (updated this step)

    def _reward_terms(self, action: np.ndarray, work: np.ndarray) -> dict[str, float]:
        pitch, roll, _ = self._attitude
        dz = float(self.data.qpos[2]) - self._nominal_height
        return {
            "tracking": self._tracking_term(),
            "attitude": -(pitch * pitch + roll * roll),
            "height": -dz * dz,
            "energy": -float(work.sum()),
            "alive": 1.0,
        }

    def _fall_reason(self) -> str | None:
        pitch, roll, _ = self._attitude
        if abs(pitch) > self._max_tilt or abs(roll) > self._max_tilt:
            return "body_tipped"
        if self.data.qpos[2] < self._min_height:
            return "body_too_low"
        return None

    def _state_info(self) -> dict[str, Any]:
        x, y, z = self.data.qpos[0:3].tolist()
        vx, vy = self._qvel_xy.tolist()
        pitch, roll, yaw = self._attitude
        forward, lateral = self._heading_v
        return {
            "x_position": x,
            "y_position": y,
            "z_position": z,
            "x_velocity": vx,
            "y_velocity": vy,
            "forward_velocity": forward,
            "lateral_velocity": lateral,
            "yaw_rate": self._yaw_rate,
            "pitch": pitch,
            "roll": roll,
            "yaw": yaw,
            "foot_force": self._touch.copy(),
            "spring_force": -self.data.qfrc_spring[self._spring_dofs],
        }
