"""``QuadRun-v0``: the quadruped of :mod:`legged_envs.quadruped.env` in the gait a schedule asks
for at the commanded speed; the default schedule is data (``assets/quadruped_gait_schedule.json``)."""

from __future__ import annotations

import inspect
import json
import math
from typing import Any

import numpy as np

from legged_envs.base import asset_path, finite_keyword
from legged_envs.quadruped.env import GAIT_COMMAND_RANGE, OBSERVATION_NAMES, QuadrupedEnv
from legged_envs.quadruped.kinematics import GAITS

#: the gaits of ``QuadRun-v0`` in the order of its one-hot observation entries
RUN_GAITS = ("trot", "pace", "bound")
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


#: the data file of the default schedule, next to the model: the schedule, top speed and
#: hysteresis measured with the expert, each with the command and report that measured it
GAIT_SCHEDULE_FILE = "quadruped_gait_schedule.json"


def load_default_schedule(path: str | None = None) -> tuple[tuple[tuple[str, float], ...], float, float]:
    """The default schedule of ``QuadRun-v0`` from ``path`` (default: the packaged
    ``assets/quadruped_gait_schedule.json``): ``(schedule, top_speed, hysteresis)``."""
    with open(asset_path(GAIT_SCHEDULE_FILE) if path is None else path) as f:
        data = json.load(f)
    schedule, hysteresis = parse_gait_schedule(data["schedule"], data["hysteresis"])
    return schedule, finite_keyword("top_speed", data["top_speed"], positive=True), hysteresis


#: the default schedule (``(gait, from_speed)`` pairs, m/s), the top forward command with it and
#: its hysteresis (m/s), as the data file has them (their provenance is there)
QUAD_RUN_GAIT_SCHEDULE, QUAD_RUN_TOP_SPEED, QUAD_RUN_GAIT_HYSTERESIS = load_default_schedule()


class QuadRunEnv(QuadrupedEnv):
    r"""``QuadRun-v0``: the quadruped of :class:`QuadrupedEnv` commanded in forward speed only, in
    the gait a *gait schedule* asks for at that speed (trot, pace or bound, the virtual-leg gaits
    of [Raibert86] Sec. IV; the paper is "silent on the issue of choosing which gait to use",
    Sec. VI). The default schedule picks the gait of least cost of transport at each speed, as
    measured for the expert (:data:`QUAD_RUN_GAIT_SCHEDULE`, :data:`QUAD_RUN_GAIT_HYSTERESIS` and
    :data:`QUAD_RUN_TOP_SPEED`, read from ``assets/quadruped_gait_schedule.json``, which names the
    command and report that measured each), so ``gymnasium.make("QuadRun-v0")`` changes gait at
    the switch speeds of that file, going down at each less the hysteresis; another schedule is
    ``gymnasium.make("QuadRun-v0", gait_schedule=(("trot", 0.0), ("pace", 0.35), ...),
    gait_hysteresis=0.05)``.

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
    the pairs asked for (the trot expert's term when the trot is asked for and when another gait
    is: ``tests/test_quad_run.py::test_gait_reward_term_rewards_the_pairs_asked_for``).

    **Command**: forward speed and lateral speed (heading frame, m/s); default range forward 0 to
    :data:`QUAD_RUN_TOP_SPEED` (the data file's) with the default schedule, else to the top of the
    schedule's last gait's range in ``GAIT_COMMAND_RANGE`` (1.5 m/s for the trot, 1.2 m/s for the
    bound); lateral fixed at 0.

    **Action**, **termination**, **rendering**: as :class:`QuadrupedEnv`.

    **Observation**: the entries of ``QuadTrot-v0`` (:class:`QuadrupedEnv`: 0-44, or 0-41 with
    ``include_velocity_estimate=False``), then the active gait, one-hot (:data:`GAIT_NAMES`):

    ====== ============================= ===================================================
    index  name                          unit / meaning
    ====== ============================= ===================================================
    45     gait_trot                     1 if the schedule asks for the trot, else 0
    46     gait_pace                     1 if it asks for the pace, else 0
    47     gait_bound                    1 if it asks for the bound, else 0
    ====== ============================= ===================================================

    **Keywords**: ``gait_schedule``, ``gait_hysteresis``, ``gait_reward_weight`` and
    ``command_range`` (above), and every keyword of :class:`QuadrupedEnv` but ``gait`` and
    ``turning`` (the schedule chooses the gait; the command has no yaw rate).

    **Design constants**: those of :class:`QuadrupedEnv` for the schedule's first gait, plus
    ``gait_pairs`` (the pairs of every gait, :data:`GAITS`), ``gait_names``
    (:data:`RUN_GAITS`), ``gait_schedule`` and ``gait_hysteresis``.
    """

    observation_names = OBSERVATION_NAMES + GAIT_NAMES
    _memory_attrs = (*QuadrupedEnv._memory_attrs, "_gait_index", "_level")

    def __init__(
        self,
        gait_schedule: Any = None,
        gait_hysteresis: float | None = None,
        gait_reward_weight: float = 0.5,
        command_range: Any = None,
        **kwargs: Any,
    ):
        for key in ("gait", "turning"):
            if key in kwargs:
                raise TypeError(
                    f"QuadRunEnv got an unexpected keyword {key!r}: its gait_schedule chooses the gait, and "
                    "its command is forward and lateral speed"
                )
        init_kwargs = {
            "gait_schedule": gait_schedule,
            "gait_hysteresis": gait_hysteresis,
            "gait_reward_weight": gait_reward_weight,
            "command_range": command_range,
            **kwargs,
        }
        self._setup_schedule(gait_schedule, gait_hysteresis)
        self._gait_weight = gait_reward_weight
        super().__init__(
            command_range=self._tested_range if command_range is None else command_range,
            gait=self._schedule[0][0],
            **kwargs,
        )
        self._pairs = {k: GAITS[g] for k, g in enumerate(RUN_GAITS)}
        self._init_kwargs = init_kwargs

    def _setup_schedule(self, gait_schedule: Any, gait_hysteresis: Any) -> None:
        """The schedule, its hysteresis and tested command range: the default schedule brings its
        own hysteresis and top speed (its form is checked first, its spacing against the
        hysteresis next)."""
        if gait_schedule is None:
            gait_schedule = QUAD_RUN_GAIT_SCHEDULE
        default = parse_gait_schedule(gait_schedule, 0.0)[0] == QUAD_RUN_GAIT_SCHEDULE
        if gait_hysteresis is None:
            gait_hysteresis = QUAD_RUN_GAIT_HYSTERESIS if default else GAIT_HYSTERESIS
        self._schedule, self._hysteresis = parse_gait_schedule(gait_schedule, gait_hysteresis)
        self._schedule_gaits = tuple(RUN_GAITS.index(g) for g, _ in self._schedule)
        self._schedule_speeds = tuple(s for _, s in self._schedule)
        self._level = 0  # position in the schedule
        self._gait_index = self._schedule_gaits[0]
        top = QUAD_RUN_TOP_SPEED if default else GAIT_COMMAND_RANGE[self._schedule[-1][0]][0][1]
        self._tested_range = ((0.0, top), (0.0, 0.0))

    def _extra_observation_names(self) -> tuple[str, ...]:
        return GAIT_NAMES

    def _extra_reward_weights(self) -> dict[str, float]:
        return {"gait": self._gait_weight}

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


def _keyword_signature() -> inspect.Signature:
    """QuadRunEnv's keywords as one signature (its own, then :class:`QuadrupedEnv`'s but ``gait``
    and ``turning``), for ``help()``, the docs and the keyword check."""
    own = inspect.signature(QuadRunEnv.__init__).parameters
    parent = inspect.signature(QuadrupedEnv.__init__).parameters
    return inspect.Signature(
        [
            *(p for name, p in own.items() if name != "kwargs"),
            *(p for name, p in parent.items() if name not in ("self", "gait", "turning", *own)),
        ]
    )


QuadRunEnv.__init__.__signature__ = _keyword_signature()
