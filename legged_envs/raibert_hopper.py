"""RaibertHopper-v0: Raibert's planar one-leg hopper ([Raibert86], Sec. II)."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from legged_envs.base import LeggedMujocoEnv, finite_keyword, resolve_model_path

#: names of the observation entries, in order (see the class docstring for units)
OBSERVATION_NAMES = (
    "pitch",
    "pitch_rate",
    "hip_angle",
    "hip_rate",
    "thrust_position",
    "thrust_velocity",
    "spring_compression",
    "spring_compression_rate",
    "leg_length",
    "leg_length_rate",
    "foot_contact",
    "height_estimate",
    "forward_velocity_estimate",
    "vertical_velocity_estimate",
    "com_offset",
    "command_forward_speed",
)

#: the model keywords of the paper's machine: [Raibert86] Sec. II, "the body has its center of
#: mass located at the hip" (the packaged model follows the simulation parameter set [P3], with
#: the body's centre of mass 0.4 m above the hip). ``RaibertHopperEnv(**PAPER_ENV_KWARGS)``;
#: the paper's controller is ``RaibertHopperController(..., paper=True)``.
PAPER_ENV_KWARGS = {"body_com_height": 0.0}


class RaibertHopperEnv(LeggedMujocoEnv):
    r"""Raibert's planar one-leg hopper, commanded to run at a desired forward speed.

    A 10 kg body and a 1 kg telescoping leg joined by a hip hinge, held to the sagittal plane
    (model: ``assets/raibert_hopper.xml``, where every physical figure and its source is
    listed). The leg's axial spring (1000 N/m) acts in series with a hydraulic thrust actuator,
    so hopping is a resonant bounce that the thrust sustains.

    **Control period.** ``dt = timestep * frame_skip`` = 0.0005 s x 20 = 0.01 s (100 Hz).

    **Action** (normalized to [-1, 1], mapped linearly onto each actuator's range; values
    outside [-1, 1] are clipped; NaN, inf or a wrong shape raise ``ValueError``):

    ===== ============== ========================================= ============
    index name           meaning                                   range
    ===== ============== ========================================= ============
    0     hip_torque     torque on the leg about the hip            -150..150 N m
    1     leg_thrust     set point of the hydraulic thrust servo    -0.1..0.2 m
    ===== ============== ========================================= ============

    **Observation** (float64): only what the machine measured or estimated on board. The
    estimates (11-14) come from the joint sensors and the model's geometry: leg kinematics
    during stance (foot assumed fixed), ballistic propagation in flight (the centre of mass
    keeps its horizontal velocity), as on the machine; they never read the simulator's root
    state. The centre-of-mass velocity adds to the hip velocity the rate of change of
    ``com_offset`` over the last control period.

    ===== =========================== =====================================================
    index name                        unit / meaning
    ===== =========================== =====================================================
    0     pitch                       rad, body inclination, positive nose down (gyro)
    1     pitch_rate                  rad/s
    2     hip_angle                   rad, leg relative to body, positive foot backwards
    3     hip_rate                    rad/s
    4     thrust_position             m, hydraulic actuator extension
    5     thrust_velocity             m/s
    6     spring_compression          m, 0 = unloaded
    7     spring_compression_rate     m/s
    8     leg_length                  m, hip to foot centre
    9     leg_length_rate             m/s
    10    foot_contact                1 if the foot switch is closed, else 0
    11    height_estimate             m, hip above the ground
    12    forward_velocity_estimate   m/s, of the centre of mass (held through flight)
    13    vertical_velocity_estimate  m/s, of the hip
    14    com_offset                  m, centre of mass ahead of the hip (from kinematics)
    15    command_forward_speed       m/s, the commanded forward speed
    ===== =========================== =====================================================

    **Reward** = ``w_tracking tracking + w_alive alive + w_upright upright + w_energy energy``,
    each weighted term also in ``info["reward_<name>"]``; the weights (``reward_weights``) are
    the ``*_reward_weight`` / ``energy_cost_weight`` keywords. ``tracking = exp(-(v_x - v_cmd)^2
    / sigma^2)`` with ``v_x`` the true hip velocity (``info["tracked_velocity"]``) and
    ``sigma = tracking_sigma`` (0.25 m/s);
    ``alive = 1``; ``upright = -pitch^2``; ``energy = -sum |F dl|`` (actuator work over the
    step, J).

    **Termination**: the body tips past ``max_pitch`` (``"body_tipped"``) or the hip falls
    below ``min_hip_height`` (``"body_too_low"``), the foot stays on the ground (no flight phase)
    for more than ``stopped_running_time`` seconds (``"stopped_running"``: standing is not
    hopping; the expert's longest contact is measured in ``tests/test_raibert_hopper.py``;
    ``None`` switches the check off), or the simulation becomes unstable
    (``"simulation_unstable"``); the reason is in ``info["termination_reason"]``.
    Truncation: ``max_episode_steps`` (1000 steps = 10 s by default, via ``gymnasium.make``).

    **Info**: ``x_position``, ``x_velocity`` (true hip position / velocity, m, m/s), ``z_position``,
    ``pitch``, ``command``, ``tracked_velocity`` (``[x_velocity]``: what the command asks for),
    ``actuator_work`` and the reward terms.

    **Model keywords**: ``body_com_height`` (m, the body's centre of mass above the hip; ``None``
    keeps the model file's 0.4 m of [P3]). :data:`PAPER_ENV_KWARGS` sets it to 0, the machine of
    [Raibert86] Sec. II; the body's drawn capsule moves with it.

    **Rendering**: the keywords ``render_kwargs`` of :class:`~legged_envs.base.LeggedMujocoEnv`
    (``render_mode``, ``width``, ``height``, ``camera_id``, ``camera_name``,
    ``default_camera_config``); by default the model's ``"side"`` camera follows the robot.
    """

    observation_names = OBSERVATION_NAMES
    command_names = ("forward_speed",)
    model_elements = {
        "body": ("body", "leg"),
        "joint": ("root_x", "root_z", "root_pitch", "hip", "leg_thrust", "leg_spring"),
        "geom": ("foot", "body_geom"),
        "sensor": ("foot_touch",),
        "actuator": ("hip_torque", "leg_thrust"),
    }
    _memory_attrs = ("_estimate", "_com_offset")

    def __init__(
        self,
        xml_file: str | None = None,
        frame_skip: int = 20,
        command_range: Any = (0.0, 1.0),
        command_resample_interval: float | None = None,
        tracking_reward_weight: float = 1.0,
        alive_reward_weight: float = 0.5,
        upright_reward_weight: float = 1.0,
        energy_cost_weight: float = 0.01,
        tracking_sigma: float = 0.25,
        max_pitch: float = 0.8,
        min_hip_height: float = 0.45,
        stopped_running_time: float | None = 1.0,
        body_com_height: float | None = None,
        reset_noise_scale: float = 0.01,
        **render_kwargs: Any,
    ):
        self._store_init_kwargs(locals())
        self._max_pitch = finite_keyword("max_pitch", max_pitch, positive=True)
        self._min_hip_height = finite_keyword("min_hip_height", min_hip_height)
        self._body_com_height = finite_keyword("body_com_height", body_com_height, optional=True)
        super().__init__(
            model_path=resolve_model_path(xml_file, "raibert_hopper.xml"),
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
        self._foot_radius = float(m.geom("foot").size[0])
        self._rest_length = float(-m.geom("foot").pos[2])
        self._touch_adr = int(m.sensor("foot_touch").adr[0])
        self._gravity = float(-m.opt.gravity[2])
        self._body_id = m.body("body").id
        self._estimate = [0.0, 0.0, 0.0]  # hip height, COM forward velocity, hip vertical velocity
        self._com_offset = 0.0

    # ------------------------------------------------------------------ model
    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model, data = super()._initialize_simulation()
        if self._body_com_height is not None:  # the model keyword: move the body's centre of mass
            body, capsule = model.body("body").id, model.geom("body_geom").id
            model.geom_pos[capsule, 2] += self._body_com_height - model.body_ipos[body, 2]
            model.body_ipos[body, 2] = self._body_com_height
            mujoco.mj_setConst(model, data)
        return model, data

    def expert_command_range(self) -> tuple[float, float]:
        """0-1.0 m/s: the range of the expert's long runs (docs/experts.md)."""
        return (0.0, 1.0)

    @property
    def design_constants(self) -> dict[str, Any]:
        """Fixed figures a controller may be designed with (from the model and keywords)."""
        m = self.model
        return {
            "dt": self.dt,
            "gravity": self._gravity,
            "total_mass": float(m.body_subtreemass[m.body("body").id]),
            "rest_leg_length": self._rest_length,
            "foot_radius": self._foot_radius,
            "spring_stiffness": float(m.jnt_stiffness[m.joint("leg_spring").id]),
            "hip_torque_limit": float(m.actuator("hip_torque").ctrlrange[1]),
            "thrust_range": tuple(float(v) for v in m.actuator("leg_thrust").ctrlrange),
            "hip_range": tuple(float(v) for v in m.jnt_range[m.joint("hip").id]),
            "observation_names": OBSERVATION_NAMES,
            "ctrl_mid": self._ctrl_mid.copy(),
            "ctrl_half": self._ctrl_half.copy(),
        }

    def reset_model(self) -> np.ndarray:
        noise = self._reset_noise_scale
        qpos = self.init_qpos.copy()
        qvel = self.init_qvel.copy()
        # Standing at rest: foot on the ground with the spring at its static compression.
        static_compression = (
            float(self.model.body_subtreemass[1])
            * self._gravity
            / float(self.model.jnt_stiffness[self.model.joint("leg_spring").id])
        )
        qpos[5] = static_compression
        # 2 mm of contact penetration so the foot switch reads closed from the first step
        qpos[1] = self._rest_length - static_compression + self._foot_radius - 0.002
        qpos[2] += self.np_random.uniform(-noise, noise)
        qpos[3] += self.np_random.uniform(-noise, noise)
        qvel[:] += self.np_random.uniform(-noise, noise, size=qvel.shape)
        self.set_state(qpos, qvel)
        self._com_offset = self._measure_com_offset()
        self._update_estimators(force_stance=True)  # it starts standing on its foot
        return self._get_obs()

    # ------------------------------------------------------------ estimation
    def _update_estimators(self, force_stance: bool = False) -> None:
        """On-board estimate of hip height and velocity from leg kinematics (foot fixed in
        stance) and ballistic flight, as the machines of [Raibert86] did."""
        # plain floats: this runs every step, and numpy scalars are slow
        _, _, pitch, hip, thrust, spring = self.data.qpos.tolist()
        _, _, pitch_rate, hip_rate, thrust_rate, spring_rate = self.data.qvel.tolist()
        in_contact = force_stance or self.data.sensordata[self._touch_adr] > 1.0
        leg_length = self._rest_length + thrust - spring
        leg_rate = thrust_rate - spring_rate
        beta = pitch + hip  # absolute leg angle from vertical, foot backwards positive
        beta_rate = pitch_rate + hip_rate
        com_offset = self._measure_com_offset()
        com_offset_rate = (com_offset - self._com_offset) / self.dt
        self._com_offset = com_offset
        estimate = self._estimate
        if in_contact:
            s, c = math.sin(beta), math.cos(beta)
            estimate[0] = leg_length * c + self._foot_radius
            # the foot rolls on the ground: its centre moves by foot_radius * beta_rate
            estimate[1] = leg_rate * s + (leg_length * c + self._foot_radius) * beta_rate + com_offset_rate
            estimate[2] = leg_rate * c - leg_length * s * beta_rate
        else:
            dt = self.dt
            estimate[0] += estimate[2] * dt - 0.5 * self._gravity * dt * dt
            estimate[2] -= self._gravity * dt

    def _measure_com_offset(self) -> float:
        """Horizontal position of the centre of mass relative to the hip: a function of the
        measured joint angles and the model's mass distribution only."""
        return self.data.subtree_com[self._body_id, 0].item() - self.data.xpos[self._body_id, 0].item()

    def _get_obs(self) -> np.ndarray:
        _, _, pitch, hip, thrust, spring = self.data.qpos.tolist()
        _, _, pitch_rate, hip_rate, thrust_rate, spring_rate = self.data.qvel.tolist()
        contact = 1.0 if self.data.sensordata[self._touch_adr] > 1.0 else 0.0
        height, forward_velocity, vertical_velocity = self._estimate
        return np.array(
            [
                pitch,
                pitch_rate,
                hip,
                hip_rate,
                thrust,
                thrust_rate,
                spring,
                spring_rate,
                self._rest_length + thrust - spring,
                thrust_rate - spring_rate,
                contact,
                height,
                forward_velocity,
                vertical_velocity,
                self._com_offset,
                self._command[0],
            ]
        )

    # ----------------------------------------------------------------- reward
    def _tracked_velocity(self) -> list[float]:
        return [self.data.qvel[0].item()]

    def _running_event(self) -> bool:
        return self.data.sensordata[self._touch_adr] <= 1.0  # the foot switch is open: flight

    def _reward_terms(self, action: np.ndarray, work: np.ndarray) -> dict[str, float]:
        pitch = self.data.qpos[2].item()
        return {
            "tracking": self._tracking_term(),
            "alive": 1.0,
            "upright": -pitch * pitch,
            "energy": -work.sum().item(),
        }

    def _fall_reason(self) -> str | None:
        _, z, pitch = self.data.qpos[:3].tolist()
        if abs(pitch) > self._max_pitch:
            return "body_tipped"
        if z < self._min_hip_height:
            return "body_too_low"
        return None

    def _state_info(self) -> dict[str, Any]:
        x, z, pitch = self.data.qpos[:3].tolist()
        return {"x_position": x, "z_position": z, "x_velocity": self.data.qvel[0].item(), "pitch": pitch}
