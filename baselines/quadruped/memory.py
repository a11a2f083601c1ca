"""The memory of the virtual-leg controller of [Raibert86]: what it keeps from one step to the next.

:class:`Memory` is everything a :class:`~legged_envs.baselines.quadruped.virtual_leg.QuadrupedController`
remembers within an episode besides its heading estimate: Table I's state and clock, the measured
stance and flight durations (``T_s`` of eqs. (3)-(4)), the velocity of eqs. (3)-(4) and the
averages it is built from, the speed integral, the hips held by Table I's "don't move hip", and
the last soles and foot switches. :meth:`Memory.at_start` is the memory of a reset;
:meth:`Memory.handed_over` the memory a controller of another gait starts from at a change of gait
(``QuadrupedController.take_over``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the memory every gait's controller keeps the same way, handed over at a change of gait
SHARED = (
    "time",
    "stance_time",
    "flight_time",
    "touchdown_time",
    "liftoff_time",
    "velocity",
    "last_command",
    "step_velocity",
    "vstep_sum",
    "vstep_n",
    "est_v",
    "prev_feet",
    "prev_contact",
)


def _zeros() -> np.ndarray:
    return np.zeros(2)


@dataclass(slots=True)
class Memory:
    """The controller's memory within an episode (SI units; velocities forward, sideways)."""

    #: Table I's state (1..10): 1-5 pair A supports, 6-10 pair B; the start-up enters "thrust A"
    state: int = 3
    #: the start-up from standing: on until the first "unloading" is entered
    starting: bool = True
    #: time in the current state and since the start (s)
    time_in_state: float = 0.0
    time: float = 0.0
    #: ``T_s`` of eqs. (3)-(4): the last stance's duration (s), and each pair's last (A, B)
    stance_time: float = math.nan
    pair_stance_time: list[float] = field(default_factory=lambda: [math.nan, math.nan])
    #: the last flight's duration (s)
    flight_time: float = 0.0
    #: when the support pair touched down and when the last pair lifted off (s)
    touchdown_time: float = 0.0
    liftoff_time: float = 0.0
    #: the landing pair's mean hydraulic length at its touchdown (m; ``landing_extension``)
    touchdown_length: float = math.inf
    #: the speed integral's offset of the foot target (m)
    placement_offset: np.ndarray = field(default_factory=_zeros)
    #: the speed command followed at the last step, and the slew-limited one (``command_slew``)
    last_command: tuple[float, float] = (0.0, 0.0)
    slewed_command: tuple[float, float] = (0.0, 0.0)
    #: the velocity of eqs. (3)-(4): forward and sideways averages over the latest support
    velocity: np.ndarray = field(default_factory=_zeros)
    #: the forward estimate summed over the current stance, and its count
    stance_sum: float = 0.0
    stance_n: int = 0
    #: the sideways and forward estimates summed over the current thrust phase, and the count
    thrust_sum: float = 0.0
    thrust_n: int = 0
    thrust_forward_sum: float = 0.0
    #: the mean velocity over the last step (lift-off to lift-off) and over the last two (a stride)
    step_velocity: np.ndarray = field(default_factory=_zeros)
    stride_mean_velocity: np.ndarray = field(default_factory=_zeros)
    previous_step_velocity: np.ndarray | None = None
    #: the estimate summed over the current step (a pair of floats), and its count
    vstep_sum: tuple[float, float] = (0.0, 0.0)
    vstep_n: int = 0
    #: the estimate summed over the current stride (``stride_integral``), and its count
    stride_sum: np.ndarray = field(default_factory=_zeros)
    stride_n: int = 0
    #: per leg: the (hip_x, hip_y) a hold servos to, and whether it is set for the current hold
    held_hips: list[tuple[float, float]] = field(default_factory=lambda: [(0.0, 0.0)] * 4)
    hold_valid: list[bool] = field(default_factory=lambda: [False] * 4)
    #: the last velocity estimate from the stance feet (held while no foot stays down)
    est_v: tuple[float, float] = (0.0, 0.0)
    #: the soles (heading frame, from the COM) and foot switches of the last step
    prev_feet: np.ndarray | None = None
    prev_contact: np.ndarray = field(default_factory=lambda: np.zeros(4, dtype=bool))

    @classmethod
    def at_start(cls, stance_time: float) -> Memory:
        """The memory at a reset: standing, about to start up in "thrust A", ``T_s`` = ``stance_time``."""
        stance_time = float(stance_time)
        return cls(stance_time=stance_time, pair_stance_time=[stance_time, stance_time])

    def handed_over(self, *, state: int, slewing: bool) -> Memory:
        """The memory a controller of another gait starts from when it takes over from this one in
        flight: the :data:`SHARED` memory copied, each pair's ``T_s`` the last stance's, out of the
        start-up, in Table I state ``state`` (a flight state, 5 or 10); the rest as at a reset (the
        speed integral from zero). The slew-limited command starts from this one's when
        ``slewing`` (this gait slews its command), else from the speed being run."""
        shared = {name: _copy(getattr(self, name)) for name in SHARED}
        slewed = self.slewed_command if slewing else self.step_velocity
        return Memory(
            **shared,
            pair_stance_time=[self.stance_time, self.stance_time],
            starting=False,
            slewed_command=tuple(float(v) for v in slewed),
            state=state,
            time_in_state=0.0,
        )


def _copy(value):
    return value.copy() if isinstance(value, np.ndarray) else value
