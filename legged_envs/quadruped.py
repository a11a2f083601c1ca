"""The quadruped of Raibert, Chepponis and Brown ([Raibert86], Secs. IV-V): QuadTrot-v0,
QuadPace-v0 and QuadBound-v0 are one robot and one model, run in the three virtual-leg gaits."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from legged_envs.base import LeggedMujocoEnv, finite_keyword, parse_reward_weights, resolve_model_path

#: legs in the paper's numbering (Table I footnote): 1 left front, 2 left rear, 3 right rear,
#: 4 right front; diagonal pair A = legs 1 and 3, pair B = legs 2 and 4 (0-based indices here)
PAIR_A = (0, 2)
PAIR_B = (1, 3)

#: the pairs (A, B) of each virtual-leg gait, 0-based leg indices: "Diagonal legs form pairs in
#: the trot, lateral legs form pairs in the pace, and the front legs and rear legs each form a
#: pair in the bound" ([Raibert86] Sec. IV, Fig. 8). Pace: A = left legs 1, 2, B = right legs
#: 4, 3; bound: A = front legs 1, 4, B = rear legs 2, 3 (front leg first where a pair has one).
GAITS: dict[str, tuple[tuple[int, int], tuple[int, int]]] = {
    "trot": (PAIR_A, PAIR_B),
    "pace": ((0, 1), (3, 2)),
    "bound": ((0, 3), (1, 2)),
}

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


# Leg kinematics (Sec. V), used by the expert. The on-board estimator
# (QuadrupedEnv._update_estimators) evaluates the same two maps in plain floats, foot by foot,
# which for four legs is several times cheaper than small numpy operations.


def pitch_roll_rotation(pitch: float, roll: float) -> np.ndarray:
    """Rotation from the body frame to the heading frame (yaw removed): Ry(pitch) Rx(roll).

    Positive pitch is nose down, positive roll is left side up (rotations about +y, +x)."""
    sp, cp = math.sin(pitch), math.cos(pitch)
    sr, cr = math.sin(roll), math.cos(roll)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


def foot_vectors_body(hip_x: np.ndarray, hip_y: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Vectors from each hip to the point at ``length`` along its leg, in the body frame (4x3).

    ``foot = r (cos hy sin hx, sin hy, -cos hy cos hx)``: hip_x sweeps fore-aft (positive
    forward), hip_y sideways (positive left), the second axis carried by the first."""
    chy = np.cos(hip_y)
    return np.stack((length * chy * np.sin(hip_x), length * np.sin(hip_y), -length * chy * np.cos(hip_x)), axis=1)


def hip_angles_for_foot(rotation: np.ndarray, x_f: float, y_f: float, length: float) -> tuple[float, float]:
    """Hip angles ``(hip_x, hip_y)`` that put the foot at ``(x_f, y_f)`` from the hip's projection
    (heading frame) with leg length ``length``: the inverse of :func:`foot_vectors_body` under
    ``rotation`` (:func:`pitch_roll_rotation`), the kinematic transformation of Sec. V. The
    foot stays at least half the leg length below the hip; angles are not clipped to the joint
    ranges."""
    horiz2 = x_f * x_f + y_f * y_f
    h = math.sqrt(max(length * length - horiz2, 0.25 * length * length))
    d = rotation.T @ np.array([x_f, y_f, -h])  # hip-to-foot vector in the body frame
    return math.atan2(d[0], -d[2]), math.asin(max(-1.0, min(1.0, d[1] / length)))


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
    design (a lateral pair supports it 0.12 m to the side; the expert rocks +-5-6 deg per stride,
    peak |roll| about 7 deg, ``tests/test_quad_pace.py``, ``reports/quadruped/pace.md``), well
    inside ``max_tilt`` = 0.6 rad (34 deg), so rolling is not called a fall; its attitude cost,
    about -0.011 per step (roll RMS 4.3 deg), is small beside the alive bonus.
    In the bound the body pitches by design (the pairs
    stand 0.388 m ahead of and behind the COM: the expert's per-stride pitch amplitude is 8-9 deg,
    peak |pitch| 15-19 deg, ``tests/test_quad_bound.py``), also inside ``max_tilt``, so pitching is
    not called a fall either (attitude cost about -0.02 per step, pitch RMS about 6 deg); the
    bound's falls pass 0.6 rad in a long flight (``reports/quadruped/bound.md``).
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
        self.observation_names = names + TURNING_NAMES if self._turning else names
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
            },
            tracking_sigma=tracking_sigma,
            reset_noise_scale=reset_noise_scale,
            stopped_running_time=stopped_running_time,
            **render_kwargs,
        )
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


# ----------------------------------------------------------------------------- QuadRun-v0
#: the gaits of ``QuadRun-v0`` in the order of its one-hot observation entries
RUN_GAITS = ("trot", "pace", "bound")
#: the default gait schedule of ``QuadRun-v0``: ``(gait, from_speed)`` pairs, the first from 0,
#: the forward-speed command (m/s) from which each gait is asked for, going up. These are the
#: cost-minimising switch speeds measured by ``python -m baselines.quadruped.cost_of_transport
#: --beyond 3.5 --processes 2`` (``reports/quadruped/cost_of_transport.md``: the cheapest *running*
#: gait of the expert at each measured speed, switched halfway between the measured speeds; a
#: gait is only scheduled at speeds where the expert runs it without a fall). Measured
#: (2026-12-18, 25 s runs, seeds 0-1, each gait also above its own command range): the trot is
#: the cheapest from 0.1 to 2.2 m/s (cost of transport 0.98-1.08 from 1 m/s up), the bound from
#: 2.3 to 2.6 m/s (0.93 at 2.3 against the trot's 0.98, 0.87 / 0.87 / 0.79 at 2.4 / 2.5 / 2.6
#: against 0.98 / 1.00 / 0.99), the trot again from 2.7 m/s (the bound's top speed); the pace is
#: never the cheapest. :data:`QUAD_RUN_TOP_SPEED` ends the default command range at 2.6 m/s, so
#: the schedule is the trot, then the bound from 2.25 m/s. Other schedules are the
#: ``gait_schedule`` keyword.
QUAD_RUN_GAIT_SCHEDULE: tuple[tuple[str, float], ...] = (("trot", 0.0), ("bound", 2.25))
#: the top forward command of ``QuadRun-v0`` with the default schedule (m/s): the highest speed
#: at which the bound is the cheapest gait (cost-of-transport sweep above)
QUAD_RUN_TOP_SPEED = 2.6
#: the default hysteresis of the default schedule (m/s): going down, gait ``k`` is left for gait
#: ``k - 1`` when the command falls below its from-speed minus this. 1.15 m/s: the default
#: schedule asks for the trot again at 1.1 m/s going down, the speed at which its expert can
#: leave the bound (it leaves it at 1.2 m/s or less: ``MAX_LEAVING_SPEED`` of
#: ``baselines.quadruped.gait_choice``), so the one-hot gait of the observation is the gait run.
#: With 0.1 m/s the trot is asked for from 2.15 m/s while the bound runs on for 8-10 s (ramps
#: 0 -> 2.6 -> 0 m/s, seeds 0-4, ``reports/quadruped/gait_choice_hysteresis.md``; before the
#: expert waited for 1.2 m/s, 2 of those 5 fell)
QUAD_RUN_GAIT_HYSTERESIS = 1.15
#: the default hysteresis of any other schedule (m/s)
GAIT_HYSTERESIS = 0.1
#: the names of the one-hot gait entries appended to the observation
GAIT_NAMES = tuple(f"gait_{g}" for g in RUN_GAITS)


def parse_gait_schedule(schedule: Any, hysteresis: Any) -> tuple[tuple[tuple[str, float], ...], float]:
    """Check a ``gait_schedule`` (see :class:`QuadRunEnv`) and its ``gait_hysteresis``; return
    them as a tuple of ``(gait, from_speed)`` and a float. Bad values raise a one-line
    ``ValueError`` naming the keyword."""
    h = finite_keyword("gait_hysteresis", hysteresis)
    if h < 0:
        raise ValueError(f"gait_hysteresis must be >= 0 m/s, got {hysteresis!r}")
    try:
        entries = [(str(g), float(s)) for g, s in schedule]
    except (TypeError, ValueError):
        entries = []
    if not entries or any(not math.isfinite(s) for _, s in entries):
        raise ValueError(
            f"gait_schedule must be a non-empty sequence of (gait, from_speed) pairs, speeds finite; got {schedule!r}"
        )
    for g, _ in entries:
        if g not in RUN_GAITS:
            raise ValueError(f"gait_schedule: gait {g!r} is not one of {list(RUN_GAITS)}")
    if entries[0][1] != 0.0:
        raise ValueError(f"gait_schedule must start with a gait from speed 0, got {schedule!r}")
    for (g0, s0), (g1, s1) in zip(entries, entries[1:], strict=False):
        if g1 == g0:
            raise ValueError(f"gait_schedule names {g0!r} twice in a row: {schedule!r}")
        if s1 - h <= s0:
            raise ValueError(
                f"gait_schedule speeds must increase by more than gait_hysteresis ({h:g} m/s); got {schedule!r}"
            )
    return tuple(entries), h


class QuadRunEnv(QuadrupedEnv):
    r"""``QuadRun-v0``: the quadruped of :class:`QuadrupedEnv` commanded in forward speed only, in
    the gait a *gait schedule* asks for at that speed (trot, pace or bound, the virtual-leg gaits
    of [Raibert86] Sec. IV; the paper is "silent on the issue of choosing which gait to use",
    Sec. VI). The default schedule picks the gait of least cost of transport at each speed, as
    measured for the expert (:data:`QUAD_RUN_GAIT_SCHEDULE`): measured, that is the trot up to
    2.25 m/s and the bound above, so ``gymnasium.make("QuadRun-v0")`` trots and changes to the
    bound at 2.25 m/s going up, back to the trot at 1.1 m/s going down (the hysteresis,
    :data:`QUAD_RUN_GAIT_HYSTERESIS`); another schedule is ``gymnasium.make("QuadRun-v0",
    gait_schedule=(("trot", 0.0), ("pace", 0.35), ...), gait_hysteresis=0.05)``.

    **Gait schedule** (``gait_schedule``: ``(gait, from_speed)`` pairs, the first from 0, speeds
    increasing; ``gait_hysteresis``, m/s, default :data:`QUAD_RUN_GAIT_HYSTERESIS` with the
    default schedule, :data:`GAIT_HYSTERESIS` with any other): going up, gait ``k`` is asked for
    once the forward command reaches its from-speed; going down, it is left for gait ``k - 1``
    once the command falls below its from-speed minus the hysteresis. At reset the gait is the one the reset
    command falls in, going up. The active gait is ``info["gait"]`` (its name),
    ``info["gait_index"]`` (its index in :data:`RUN_GAITS`) and a one-hot part of the
    observation; the env asks for the gait, the controller chooses when to change its pairing
    (the expert at the next flight phase). The reward is that of :class:`QuadrupedEnv` plus one
    term, ``gait`` (weight ``gait_reward_weight``): the share of the active gait's two pairs
    whose two foot switches agree this step (both closed or both open), 1 when the legs move in
    the pairs asked for (the trot expert at 1 m/s: 0.99 when the trot is asked for, 0.31 when
    the pace or the bound is).

    **Command**: forward speed and lateral speed (heading frame, m/s); default range forward 0 to
    :data:`QUAD_RUN_TOP_SPEED` (2.6 m/s) with the default schedule, else to the top of the
    schedule's last gait's range in ``GAIT_COMMAND_RANGE`` (1.5 m/s for the trot, 1.2 m/s for the
    bound); lateral fixed at 0.

    **Action**, **termination**, **rendering**: as :class:`QuadrupedEnv`.

    **Observation**: the 45 entries of ``QuadTrot-v0`` (with
    ``include_velocity_estimate=False``: the first 42), then the active gait, one-hot:

    ====== ============================= ===================================================
    index  name                          unit / meaning
    ====== ============================= ===================================================
    0      pitch                         rad, positive nose down (vertical gyro)
    1      roll                          rad, positive left side up
    2      pitch_rate                    rad/s
    3      roll_rate                     rad/s
    4-7    hip_x_1..4                    rad, fore-aft hip angle, positive foot forward
    8-11   hip_y_1..4                    rad, sideways hip angle, positive foot left
    12-15  hip_x_rate_1..4               rad/s
    16-19  hip_y_rate_1..4               rad/s
    20-23  hydraulic_length_1..4         m
    24-27  leg_length_1..4               m
    28-31  spring_length_1..4            m
    32-35  spring_length_rate_1..4       m/s
    36-39  foot_contact_1..4             1 if the foot switch is closed, else 0
    40     command_forward_speed         m/s
    41     command_lateral_speed         m/s
    42     forward_velocity_estimate     m/s (on-board estimate)
    43     lateral_velocity_estimate     m/s (on-board estimate)
    44     altitude_estimate             m (on-board estimate)
    45     gait_trot                     1 if the schedule asks for the trot, else 0
    46     gait_pace                     1 if it asks for the pace, else 0
    47     gait_bound                    1 if it asks for the bound, else 0
    ====== ============================= ===================================================

    **Design constants**: those of :class:`QuadrupedEnv` for the schedule's first gait, plus
    ``gait_pairs`` (the pairs of every gait, :data:`GAITS`), ``gait_names``
    (:data:`RUN_GAITS`), ``gait_schedule`` and ``gait_hysteresis``.
    """

    observation_names = OBSERVATION_NAMES + GAIT_NAMES
    _memory_attrs = (*QuadrupedEnv._memory_attrs, "_gait_index", "_level")

    def __init__(
        self,
        xml_file: str | None = None,
        frame_skip: int = 10,
        command_range: Any = None,
        command_resample_interval: float | None = None,
        include_velocity_estimate: bool = True,
        gait_schedule: Any = None,
        gait_hysteresis: float | None = None,
        tracking_reward_weight: float = 1.0,
        attitude_reward_weight: float = 2.0,
        height_reward_weight: float = 2.0,
        energy_cost_weight: float = 0.002,
        alive_reward_weight: float = 0.5,
        gait_reward_weight: float = 0.5,
        tracking_sigma: float = 0.25,
        nominal_height: float = 0.55,
        max_tilt: float = 0.6,
        min_height: float = 0.3,
        stopped_running_time: float | None = 1.0,
        reset_noise_scale: float = 0.01,
        **render_kwargs: Any,
    ):
        init_kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__", "render_kwargs")}
        if gait_schedule is None:
            gait_schedule = QUAD_RUN_GAIT_SCHEDULE
        # the schedule's form first (its spacing against the hysteresis is checked next): the
        # default schedule brings its own hysteresis and top speed
        default = parse_gait_schedule(gait_schedule, 0.0)[0] == QUAD_RUN_GAIT_SCHEDULE
        if gait_hysteresis is None:
            gait_hysteresis = QUAD_RUN_GAIT_HYSTERESIS if default else GAIT_HYSTERESIS
        schedule, hysteresis = parse_gait_schedule(gait_schedule, gait_hysteresis)
        self._schedule = schedule
        self._schedule_gaits = tuple(RUN_GAITS.index(g) for g, _ in schedule)
        self._schedule_speeds = tuple(s for _, s in schedule)
        self._hysteresis = hysteresis
        self._level = 0  # position in the schedule
        self._gait_index = self._schedule_gaits[0]
        top = QUAD_RUN_TOP_SPEED if default else GAIT_COMMAND_RANGE[schedule[-1][0]][0][1]
        self._tested_range = ((0.0, top), (0.0, 0.0))
        if command_range is None:
            command_range = self._tested_range
        super().__init__(
            xml_file=xml_file,
            frame_skip=frame_skip,
            command_range=command_range,
            command_resample_interval=command_resample_interval,
            include_velocity_estimate=include_velocity_estimate,
            gait=schedule[0][0],
            tracking_reward_weight=tracking_reward_weight,
            attitude_reward_weight=attitude_reward_weight,
            height_reward_weight=height_reward_weight,
            energy_cost_weight=energy_cost_weight,
            alive_reward_weight=alive_reward_weight,
            tracking_sigma=tracking_sigma,
            nominal_height=nominal_height,
            max_tilt=max_tilt,
            min_height=min_height,
            stopped_running_time=stopped_running_time,
            reset_noise_scale=reset_noise_scale,
            **render_kwargs,
        )
        self.observation_names = self.observation_names + GAIT_NAMES
        self.observation_space = type(self.observation_space)(
            -np.inf, np.inf, shape=(len(self.observation_names),), dtype=np.float64
        )
        self._reward_weights = parse_reward_weights({**self._reward_weights, "gait": gait_reward_weight})
        self._pairs = {k: GAITS[g] for k, g in enumerate(RUN_GAITS)}
        self._init_kwargs = {**init_kwargs, **render_kwargs}

    # ------------------------------------------------------------------- gait
    @property
    def gait(self) -> str:
        """The gait the schedule asks for now."""
        return RUN_GAITS[self._gait_index]

    @property
    def gait_schedule(self) -> tuple[tuple[str, float], ...]:
        return self._schedule

    def _schedule_level(self, speed: float, level: int | None) -> int:
        """The schedule entry for forward command ``speed`` from entry ``level`` (None: from
        the bottom, going up): up at a from-speed, down below a from-speed minus the hysteresis."""
        speeds = self._schedule_speeds
        k = 0 if level is None else level
        while k + 1 < len(speeds) and speed >= speeds[k + 1]:
            k += 1
        if level is not None:
            while k > 0 and speed < speeds[k] - self._hysteresis:
                k -= 1
        return k

    def _update_gait(self, level: int | None) -> None:
        self._level = self._schedule_level(float(self._command[0]), level)
        self._gait_index = self._schedule_gaits[self._level]

    def _advance_command(self) -> None:
        super()._advance_command()
        self._update_gait(self._level)

    def reset_model(self) -> np.ndarray:
        self._update_gait(None)
        return super().reset_model()

    def _get_obs(self) -> np.ndarray:
        one_hot = np.zeros(len(RUN_GAITS))
        one_hot[self._gait_index] = 1.0
        return np.concatenate((super()._get_obs(), one_hot))

    def _reward_terms(self, action: np.ndarray, work: np.ndarray) -> dict[str, float]:
        terms = super()._reward_terms(action, work)
        c = self._prev_contact
        terms["gait"] = 0.5 * sum(c[a] == c[b] for a, b in self._pairs[self._gait_index])
        return terms

    def _state_info(self) -> dict[str, Any]:
        info = super()._state_info()
        info["gait"] = self.gait
        info["gait_index"] = self._gait_index
        return info

    def expert_command_range(self) -> Any:
        """0 to the schedule's top speed (the ramps of reports/quadruped/gait_choice.md)."""
        return self._tested_range

    @property
    def design_constants(self) -> dict[str, Any]:
        constants = super().design_constants
        constants["gait_pairs"] = {g: GAITS[g] for g in RUN_GAITS}
        constants["gait_names"] = RUN_GAITS
        constants["gait_schedule"] = self._schedule
        constants["gait_hysteresis"] = self._hysteresis
        return constants
