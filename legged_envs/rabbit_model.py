"""RABBIT's model and the state helpers its environment and its expert share ([Morris06] Sec. 2):
the model compiled with its keywords (:func:`build_rabbit_model`, the one place where
:class:`mujoco.MjSpec` edits it), the stance foot as a pivot (:class:`StanceFoot`), the feet's and
the centre of mass's kinematics (:class:`BodyKinematics`) and the launch states' data file
(:func:`load_launch_states`, :func:`save_launch_states`)."""

from __future__ import annotations

import json

import mujoco
import numpy as np

from legged_envs.checks import asset_path, check_model_elements
from legged_envs.fileio import atomic_write_json

#: the actuated joints, in the action's order
JOINT_NAMES = ("hip_1", "knee_1", "hip_2", "knee_2")
#: m, the stance foot's penetration into the floor at rest (~ g tau^2 of the contact)
STATIC_PENETRATION = 4e-5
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

    In stance the stance foot is a pivot fixed on the floor ([Morris06], Sec. 2), so the base
    (hip) position follows from the posture and the base velocity from the joint rates. This
    is the one place that computes both; it works on whichever copy of RABBIT it is given
    (the environment's ``model``/``data``, or a controller's contact-free copy) and overwrites
    that copy's ``qpos`` and kinematics. Foot 1 is the stance leg: callers that relabel the
    legs (stance coordinates, eq. (6) of [Morris06]) pass relabeled coordinates.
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


class BodyKinematics:
    """RABBIT's posture seen from its hip: what the joint encoders and the torso angle give.

    :meth:`update` takes the encoder readings (pitch and the four joints, their rates) and
    computes, on a private copy of the kinematics with the hip at the origin, the lowest point of
    each (round) foot and the centre of mass relative to the hip, and their velocities relative to
    the hip (m, m/s; x forward, z up). The lowest point of a foot is the point that touches the
    floor: a foot rolling without slipping keeps it still, while its centre moves at the foot
    radius times the shank's angular velocity. The on-board estimate of the hip state
    (:class:`RabbitRunEnv`) is built on it; no root-state (hip position or velocity) entry of the
    simulator enters.
    """

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.data = mujoco.MjData(model)
        self._sites = [model.site("foot_1").id, model.site("foot_2").id]
        self._shanks = [model.body("tibia_1").id, model.body("tibia_2").id]
        self._radius = float(model.geom("foot_1").size[0])
        self._torso = model.body("torso").id
        self._jac = np.zeros((3, model.nv))
        self._qd = np.zeros(model.nv)
        #: (x, z) of the lowest point of foot 1 and of foot 2, and of the centre of mass, relative to the hip
        self.feet = np.zeros((2, 2))
        self.com = np.zeros(2)
        #: their (x, z) velocities relative to the hip (the feet's as points of the shanks)
        self.feet_velocity = np.zeros((2, 2))
        self.com_velocity = np.zeros(2)

    def update(self, posture: np.ndarray, rates: np.ndarray) -> None:
        """Kinematics at the encoder readings ``posture`` = (pitch, hip_1, knee_1, hip_2, knee_2)
        and ``rates`` (their time derivatives)."""
        m, d = self.model, self.data
        d.qpos[:2] = 0.0
        d.qpos[2:7] = posture
        self._qd[2:7] = rates
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        for leg in (0, 1):
            point = d.site_xpos[self._sites[leg]] - (0.0, 0.0, self._radius)
            self.feet[leg] = point[[0, 2]]
            mujoco.mj_jac(m, d, self._jac, None, point, self._shanks[leg])
            self.feet_velocity[leg] = self._jac[[0, 2]] @ self._qd
        self.com[:] = d.subtree_com[self._torso][[0, 2]]
        mujoco.mj_jacSubtreeCom(m, d, self._jac, self._torso)
        self.com_velocity[:] = self._jac[[0, 2]] @ self._qd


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
