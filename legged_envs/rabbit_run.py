"""RabbitRun-v0: RABBIT, the five-link planar biped, running (seed 003).

The robot model is ``assets/rabbit.xml`` (every physical figure and its source is listed
there). The model keywords of :class:`RabbitRunEnv` (torso mass, reflected rotor inertia,
identified joint friction) edit the model with :class:`mujoco.MjSpec` before compiling;
:func:`build_rabbit_model` is the one place where this happens, so a controller can compile
the same model from the environment's ``design_constants``.
"""

from __future__ import annotations

import json
from typing import Any

import mujoco
import numpy as np

from legged_envs.base import LeggedMujocoEnv, asset_path, check_model_elements, finite_keyword, resolve_model_path
from legged_envs.fileio import atomic_write_json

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
JOINT_NAMES = ("hip_1", "knee_1", "hip_2", "knee_2")
_STATIC_PENETRATION = 4e-5
#: contact force (N) above which a foot's force sensitive resistor reports contact
CONTACT_THRESHOLD = 5.0

#: the launch states' file, next to the model (see :func:`load_launch_states`)
LAUNCH_STATES_FILE = "rabbit_launch_states.json"
#: the coordinates a launch state lists: qpos[2:7] (the stance foot fixes qpos[0:2]) and qvel
LAUNCH_QPOS_NAMES = ("root_pitch", *JOINT_NAMES)
LAUNCH_QVEL_NAMES = ("root_x", "root_z", "root_pitch", *JOINT_NAMES)
#: the named elements the code reads from the model (checked before the model keywords apply)
MODEL_ELEMENTS = {
    "body": ("torso", "tibia_1", "tibia_2"),
    "joint": ("root_x", "root_z", "root_pitch", *JOINT_NAMES),
    "geom": ("torso_geom", "foot_1", "foot_2"),
    "site": ("foot_1", "foot_2"),
    "sensor": ("foot_1_touch", "foot_2_touch"),
    "actuator": ("hip_1",),
}


def build_rabbit_model(
    xml_path: str,
    torso_mass: float = 12.0,
    rotor_inertia: bool = True,
    joint_friction: bool = False,
) -> mujoco.MjModel:
    """Compile RABBIT from ``xml_path`` with the model keywords applied through MjSpec.

    ``torso_mass``: torso mass in kg (12.0 as built [P2]; 17.0 in the IJRR 2005 running paper,
    stored in the XML as ``torso_mass_ijrr2005``); ``rotor_inertia``: keep the 0.83 kg m^2
    reflected rotor inertia (joint armature) or set it to zero; ``joint_friction``: add the
    identified viscous (damping) and static (frictionloss) joint friction stored in the XML.
    """
    if not (np.isfinite(torso_mass) and torso_mass > 0):
        raise ValueError(f"torso_mass must be a positive number of kg, got {torso_mass!r}")
    spec = mujoco.MjSpec.from_file(xml_path)
    check_model_elements(spec, MODEL_ELEMENTS, xml_path, "RABBIT")
    spec.body("torso").mass = float(torso_mass)
    numerics = {n.name: list(n.data) for n in spec.numerics}
    for name in JOINT_NAMES:
        joint = spec.joint(name)
        if not rotor_inertia:
            joint.armature = 0.0
        if joint_friction:
            kind = "hip" if name.startswith("hip") else "knee"
            joint.damping = [float(numerics[f"{kind}_viscous_friction"][0]), 0.0, 0.0]
            joint.frictionloss = float(numerics[f"{kind}_static_friction"][0])
    return spec.compile()


class StanceFoot:
    """RABBIT standing on foot 1: the stance-state helper of the environment and the expert.

    In stance the stance foot is a pivot fixed on the floor (seed 003, Sec. 2), so the base
    (hip) position follows from the posture and the base velocity from the joint rates. This
    is the one place that computes both; it works on whichever copy of RABBIT it is given
    (the environment's ``model``/``data``, or a controller's contact-free copy) and overwrites
    that copy's ``qpos`` and kinematics. Foot 1 is the stance leg: callers that relabel the
    legs (stance coordinates, eq. (6) of seed 003) pass relabeled coordinates.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        self.model = model
        self.data = data
        self.site = model.site("foot_1").id
        self.radius = float(model.geom("foot_1").size[0])
        self._jac = np.zeros((3, model.nv))

    def place(self, qpos: np.ndarray, depth: float = 0.0) -> np.ndarray:
        """``qpos`` with the base (x, z) moved so that foot 1 touches the floor at x = 0, sunk
        ``depth`` m into it (the contact's penetration)."""
        q = np.array(qpos, dtype=np.float64)
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        foot = self.data.site_xpos[self.site]
        q[0] -= foot[0]
        q[1] += self.radius - foot[2] - depth
        return q

    def jacobian(self, qpos: np.ndarray) -> np.ndarray:
        """Jacobian (2 x nv) of foot 1's (x, z) at the posture ``qpos``; its base columns are I."""
        d = self.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        mujoco.mj_jacSite(self.model, d, self._jac, None, self.site)
        return self._jac[[0, 2]]

    def base_velocity(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """``qvel`` with the base velocity (x, z) at which foot 1 stays still at ``qpos``."""
        jac = self.jacobian(qpos)
        qd = np.array(qvel, dtype=np.float64)
        qd[0:2] = -jac[:, 2:] @ qd[2:]  # J qd = 0 with J[:, :2] = I
        return qd

    def state(self, stance_state: np.ndarray, depth: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) from a stance-coordinate state (pitch, q_b, their 5 rates): foot 1 on the
        floor at x = 0 (sunk ``depth`` m) and still."""
        q = np.zeros(7)
        q[2:7] = stance_state[:5]
        q = self.place(q, depth)
        qd = np.zeros(7)
        qd[2:7] = stance_state[5:]
        return q, self.base_velocity(q, qd)


def load_launch_states(path: str | None = None) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """The launch states of ``path`` (default: the packaged ``assets/rabbit_launch_states.json``).

    Returns, per torso mass (kg), the gait speeds (n,) in increasing order and the states
    (n, 12): ``qpos[2:7]`` then ``qvel[0:7]`` (:data:`LAUNCH_QPOS_NAMES`, :data:`LAUNCH_QVEL_NAMES`),
    with the stance foot (leg 1) on the floor at x = 0."""
    path = asset_path(LAUNCH_STATES_FILE) if path is None else path
    with open(path) as f:
        data = json.load(f)
    out = {}
    for family in data["families"]:
        states = sorted(family["states"], key=lambda state: state["speed"])
        if not states or any(len(st["qpos"]) != 5 or len(st["qvel"]) != 7 for st in states):
            raise ValueError(
                f"{path}: torso mass {family['torso_mass']}: expected states with 5 qpos entries "
                f"{LAUNCH_QPOS_NAMES} and 7 qvel entries {LAUNCH_QVEL_NAMES}"
            )
        speeds = np.array([st["speed"] for st in states])
        out[float(family["torso_mass"])] = (speeds, np.array([st["qpos"] + st["qvel"] for st in states]))
    return out


def save_launch_states(
    path: str, states: dict[float, list[tuple[float, np.ndarray, np.ndarray]]], command: str
) -> None:
    """Write the file :func:`load_launch_states` reads (atomically): per torso mass, a list of
    (gait speed, qpos[2:7], qvel) of start-of-stance states; ``command`` is the one that wrote it."""
    doc = {
        "description": (
            "Launch states of RabbitRun-v0: the post-impact state of every shipped running gait (stance on "
            "leg 1, the stance foot on the floor at x = 0), by torso mass (kg) and gait speed (m/s). reset() "
            "interpolates linearly in the command, clipped to the speeds listed, in the table of the nearest "
            "torso mass."
        ),
        "command": command,
        "qpos_names": list(LAUNCH_QPOS_NAMES),
        "qvel_names": list(LAUNCH_QVEL_NAMES),
        "families": [
            {
                "torso_mass": float(mass),
                "states": [
                    {"speed": float(speed), "qpos": [float(v) for v in qpos], "qvel": [float(v) for v in qvel]}
                    for speed, qpos, qvel in sorted(states[mass], key=lambda row: row[0])
                ],
            }
            for mass in sorted(states)
        ],
    }
    atomic_write_json(path, doc, indent=1, sort_keys=False)


class RabbitRunEnv(LeggedMujocoEnv):
    r"""RABBIT running at a commanded average forward speed (seed 003).

    A torso and two legs of femur and tibia (0.4 m each) with point feet, four actuated
    joints (two hips, two knees), held to the sagittal plane by a boom (root joints x, z,
    pitch); the absolute orientation is unactuated. Model: ``assets/rabbit.xml``.

    **Control period.** ``dt = timestep * frame_skip`` = 0.00005 s x 40 = 2 ms (500 Hz). The
    torque is held over the control period. The 0.05 ms physics step resolves the stiff,
    overdamped foot contact (see the XML). Measured on the running closed loop at 1 m/s: the
    landing foot sinks < 1 mm and stops within one control period; 2 ms after touchdown the
    joint velocities are within 0.16 rad/s of the rigid impact map (eq. 5 of seed 003, from
    the mass matrix and the foot Jacobian) for velocity jumps of up to 7 rad/s (the remainder is
    the torque and gravity acting over the 2 ms), and the ground impulse is within 2 % of the
    rigid one.

    **Action** (normalized to [-1, 1], mapped linearly onto each actuator's range; values
    outside [-1, 1] are clipped; NaN, inf or a wrong shape raise ``ValueError``):

    ===== ========= =========================================== =============
    index name      meaning                                     range
    ===== ========= =========================================== =============
    0     hip_1     torque on femur 1 about the hip (+: backwards) -150..150 N m
    1     knee_1    torque on tibia 1 about the knee (+: flexion)  -150..150 N m
    2     hip_2     torque on femur 2 about the hip                -150..150 N m
    3     knee_2    torque on tibia 2 about the knee               -150..150 N m
    ===== ========= =========================================== =============

    **Observation** (float64): the joint encoders, the torso attitude, what the boom's
    encoders measure of the hip (height, forward and vertical velocity), the feet's force
    sensors and the command.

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
    10    hip_height              m, hip above the floor (boom)
    11    hip_forward_velocity    m/s (boom)
    12    hip_vertical_velocity   m/s (boom)
    13    foot_1_contact          1 if foot 1's force sensor reads > 5 N, else 0
    14    foot_2_contact          1 if foot 2's force sensor reads > 5 N, else 0
    15    command_forward_speed   m/s, the commanded average running speed
    ===== ======================= =====================================================

    **Reward** = ``w_tracking tracking + w_alive alive + w_upright upright + w_energy energy``,
    each weighted term also in ``info["reward_<name>"]``; the weights (``reward_weights``) are
    the ``*_reward_weight`` / ``energy_cost_weight`` keywords. ``tracking = exp(-(v_x - v_cmd)^2
    / sigma^2)`` with ``v_x`` the true hip velocity and ``sigma = tracking_sigma``; ``alive = 1``;
    ``upright = -pitch^2``; ``energy = -sum |tau dq|`` (actuator work over the step, J).

    **Termination**: the hip falls below ``min_hip_height`` (``"hip_too_low"``), the torso
    tips past ``max_pitch`` (``"torso_tipped"``), a knee or hip touches the floor
    (``"knee_on_ground"``), or the simulation becomes unstable (``"simulation_unstable"``).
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

    **Info**: ``x_position``, ``z_position``, ``x_velocity`` (true hip position / velocity),
    ``pitch``, ``foot_1_x``, ``foot_1_height``, ``foot_2_x``, ``foot_2_height`` (m, foot
    centre x and height of the foot's lowest point), ``command``, ``actuator_work``, reward terms.

    **Rendering**: the keywords ``render_kwargs`` of :class:`~legged_envs.base.LeggedMujocoEnv`
    (``render_mode``, ``width``, ``height``, ``camera_id``, ``camera_name``,
    ``default_camera_config``); by default the model's ``"side"`` camera follows the robot.
    """

    observation_names = OBSERVATION_NAMES
    command_names = ("forward_speed",)
    model_elements = MODEL_ELEMENTS

    def __init__(
        self,
        xml_file: str | None = None,
        frame_skip: int = 40,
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

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = build_rabbit_model(self.fullpath, **self._model_keywords)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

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
            return self._get_obs()
        noise = self._reset_noise_scale
        qpos, qvel = self.launch_state(float(self._command[0]))
        qpos[3:7] += self.np_random.uniform(-noise, noise, size=4)
        qvel[3:7] += self.np_random.uniform(-noise, noise, size=4)
        # re-place the stance foot after the noise so that it neither floats nor sinks: it rests
        # at the contact's static penetration (~ g tau^2, 0.04 mm)
        self.set_state(self._stance_foot.place(qpos, _STATIC_PENETRATION), qvel)
        return self._get_obs()

    def _get_obs(self) -> np.ndarray:
        # in the order of OBSERVATION_NAMES; qpos = (x, z, pitch, hip_1, knee_1, hip_2, knee_2)
        q = self.data.qpos.tolist()
        v = self.data.qvel.tolist()
        contact = (self.data.sensordata[self._touch_adr] > CONTACT_THRESHOLD).tolist()
        return np.array([*q[2:7], *v[2:7], q[1], v[0], v[1], *contact, self._command[0]], dtype=np.float64)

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
            "pitch": float(d.qpos[2]),
            "foot_1_x": float(feet[0, 0]),
            "foot_1_height": float(feet[0, 2] - r),
            "foot_2_x": float(feet[1, 0]),
            "foot_2_height": float(feet[1, 2] - r),
        }
