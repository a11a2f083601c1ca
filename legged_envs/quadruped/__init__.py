"""The quadruped of [Raibert86] (Secs. IV-V): one robot and one model (``assets/quadruped.xml``).

* :mod:`~legged_envs.quadruped.kinematics`: the gaits' leg pairs and the leg kinematics, shared
  by the environment's on-board estimate and the expert;
* :mod:`~legged_envs.quadruped.env`: :class:`QuadrupedEnv`, the trot, pace and bound
  (``QuadTrot-v0``, ``QuadPace-v0``, ``QuadBound-v0``);
* :mod:`~legged_envs.quadruped.run`: :class:`QuadRunEnv`, ``QuadRun-v0``, the gait a schedule
  asks for at the commanded speed (the default schedule is the data file
  ``assets/quadruped_gait_schedule.json``).
"""

from legged_envs.quadruped.env import (
    COMMAND_NAMES,
    DEFAULT_COMMAND_RANGE,
    DEFAULT_YAW_RATE_RANGE,
    GAIT_COMMAND_RANGE,
    OBSERVATION_NAMES,
    OBSERVATION_NAMES_NO_ESTIMATE,
    PAPER_ENV_KWARGS,
    TOUCH_THRESHOLD,
    TURNING_COMMAND_NAMES,
    TURNING_NAMES,
    QuadrupedEnv,
)
from legged_envs.quadruped.kinematics import (
    GAITS,
    PAIR_A,
    PAIR_B,
    foot_vectors_body,
    hip_angles_for_foot,
    pitch_roll_rotation,
)
from legged_envs.quadruped.run import (
    GAIT_HYSTERESIS,
    GAIT_NAMES,
    QUAD_RUN_GAIT_HYSTERESIS,
    QUAD_RUN_GAIT_SCHEDULE,
    QUAD_RUN_TOP_SPEED,
    RUN_GAITS,
    QuadRunEnv,
    load_default_schedule,
    parse_gait_schedule,
)

__all__ = [
    "COMMAND_NAMES",
    "DEFAULT_COMMAND_RANGE",
    "DEFAULT_YAW_RATE_RANGE",
    "GAITS",
    "GAIT_COMMAND_RANGE",
    "GAIT_HYSTERESIS",
    "GAIT_NAMES",
    "OBSERVATION_NAMES",
    "OBSERVATION_NAMES_NO_ESTIMATE",
    "PAIR_A",
    "PAIR_B",
    "PAPER_ENV_KWARGS",
    "QUAD_RUN_GAIT_HYSTERESIS",
    "QUAD_RUN_GAIT_SCHEDULE",
    "QUAD_RUN_TOP_SPEED",
    "RUN_GAITS",
    "TOUCH_THRESHOLD",
    "TURNING_COMMAND_NAMES",
    "TURNING_NAMES",
    "QuadRunEnv",
    "QuadrupedEnv",
    "foot_vectors_body",
    "hip_angles_for_foot",
    "load_default_schedule",
    "parse_gait_schedule",
    "pitch_roll_rotation",
]
