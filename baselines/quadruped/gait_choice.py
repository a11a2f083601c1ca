"""Expert for QuadRun-v0: the virtual-leg controller of [Raibert86] that changes its gait while running.

[Raibert86] ran the trot, the pace and the bound with one algorithm and different pairings of
the legs (Sec. IV), and was "silent on the issue of choosing which gait to use" (Sec. VI).
``QuadRun-v0`` asks for the gait of least cost of transport at the commanded speed (its gait
schedule, measured by ``python -m legged_envs.train.studies.quadruped.cost_of_transport``), and says which in the
observation (one-hot ``gait_trot``, ``gait_pace``, ``gait_bound``). :class:`GaitChoiceController`
holds one :class:`~legged_envs.baselines.quadruped.virtual_leg.QuadrupedController` per gait (each built with
that gait's pairs, so with that gait's own defaults) and runs the one of the *active* gait.

**Changing gait** (an addition; the paper changes no gait while running). Going from one pairing
to another shifts two legs by half a cycle against the other two (trot -> bound: the right legs;
trot -> pace: the rear legs), so at any moment each new pair holds one leg that is ready to land
and one that is not. The change is made at a flight phase of the active gait (state 5 or 10 of
Table I): on its first step the new gait's controller takes over in its own flight state, its
landing pair the one that holds the leg of the old recovery pair that is ``landing_leg``
("front": the front one; "rear": the rear one), with the memory the two share handed over
(clock, stance and flight durations, the velocity of eqs. (3)-(4), the heading estimate and its
reference, the last feet: :meth:`QuadrupedController.take_over
<legged_envs.baselines.quadruped.virtual_leg.QuadrupedController.take_over>`,
:data:`legged_envs.baselines.quadruped.memory.SHARED`); the rest of the new gait's memory starts afresh, as at
a reset (the speed integral ``placement_offset`` from zero), except that a slew-limited command
(the pace's ``command_slew``) starts from the old gait's slewed command, or the speed being run. In that flight the
new recovery pair's placement servo (eqs. (3)-(4), (7)-(8), (10)) swings its not-ready leg
forward; the leg that was ready and is now in the support pair is shortened and held, as Table I
does in flight. In that flight the landing pair is lengthened for landing to ``L2`` without the
touchdown synchronization (Table I state 5/10, "lengthen B for landing"; the paper's
synchronization servos the pair's differential length so both feet reach the same altitude):
the not-ready leg has just left the ground and cannot catch up in one flight, so the
synchronization only held the ready leg short and the flight went on (``sync_handover_flight``,
:data:`SYNC_HANDOVER_FLIGHT`). Over the first stance of that landing pair its late leg follows
its partner until it touches down (hips servoed to the partner's angles, the partner's hydraulic set point:
``_guide_late_leg``); Table I would give it the attitude torques in the air and keep its length
difference, and it flailed and did not land. In the bound the change waits for the flight whose
landing pair holds a leg of the side :data:`LANDING_LEG` names. A change is made only after
``min_gait_time`` seconds in a gait (the env's hysteresis already spaces the requests in speed),
and only while the speed run is within ``change_speed_error`` (:data:`CHANGE_SPEED_ERROR`) of the
command and, out of the bound, at most 1.2 m/s (:data:`MAX_LEAVING_SPEED`): until then the old
gait runs on, and the observation asks for the new one.

**Speed command of the trot** (an addition): the trot's controller in ``QuadRun-v0`` follows the
forward command through a slew limit of :data:`TROT_COMMAND_SLEW` m/s per s (the pace's
``command_slew`` mechanism, :data:`RUN_GAIT_KWARGS`; ``QuadTrot-v0``'s expert keeps its own
defaults, no slew). [Raibert86] Fig. 14: "When the joystick specified a desired forward
velocity, the machine accelerated forward"; eqs. (3)-(4) place the foot ``k_x (xdot - xdot_d)``
beyond the neutral point, and a command step of 1-2 m/s asks one step for all of it.

``gait`` is the active gait, ``requested_gait`` the one the observation asks for, ``state`` the
active controller's state of Table I, ``changes`` the list of ``(time, from, to)`` made.

The ramp report is :mod:`legged_envs.train.studies.quadruped.gait_choice`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from legged_envs.baselines.base import Controller
from legged_envs.baselines.quadruped.virtual_leg import QuadrupedController

#: the side (``landing_leg``) of the old landing pair's leg whose new pair lands first, per change
#: ``(from, to)``; "front" for any change not listed. Leaving the bound, the flight after the
#: front stance (rear pair landing) is used: it rolled the body less in the second after bound ->
#: trot than "front" did, and into the bound "rear" fell (body_tipped) where "front" did not
#: (measured on an earlier bound expert in commit 55bdc88; the figures: this comment at cb2eb3e).
LANDING_LEG: dict[tuple[str, str], str] = {("bound", "trot"): "rear", ("bound", "pace"): "rear"}


#: a change of gait waits until the speed run (the forward velocity over the last step, the
#: estimate of eqs. (3)-(4)) is within this of the forward command (m/s). A command that jumps
#: across a switch speed (``command_resample_interval``) otherwise asks for the new gait at the
#: old speed, and the new gait falls (``tests/test_quad_run.py``); with this, the old gait first
#: runs up (or down) to about the command. On the ramps of
#: ``legged_envs.train.studies.quadruped.gait_choice`` it never delays a change (the command and
#: speed at each change: reports/quadruped/gait_change_margins.md).
CHANGE_SPEED_ERROR = 0.3
#: the highest speed run (m/s, as above) at which a change out of a gait is made, per gait left:
#: out of the bound at most 1.2 m/s. Without this wait, bound -> trot changes at higher speeds fell
#: on the ramps of ``reports/quadruped/gait_choice_hysteresis.md`` and with resampled commands
#: (measured in commit 968c3ca; the figures: this comment at cb2eb3e); the hysteresis runs of that
#: report (``python -m legged_envs.train.studies.quadruped.gait_choice``) measure it as it is.
MAX_LEAVING_SPEED: dict[str, float] = {"bound": 1.2}


#: the trot's forward speed command in ``QuadRun-v0`` moves toward the observation's at no more than
#: this (m/s per s; the ``command_slew`` keyword of ``QuadrupedController``, which the pace uses at
#: 0.2): without a slew, eqs. (3)-(4) brake a fast trot commanded to a low speed in one or two
#: steps, the step speed overshoots into reverse and the flights grow, and the command stepping
#: back up then tips the body. The falls with this value, and with 0.5, are measured in
#: reports/quadruped/gait_change_margins.md (``python -m
#: legged_envs.train.studies.quadruped.gait_margins --seeds 10``; ``--trot-slew`` and ``--unfixed``
#: for other values; those of 1.0 and none: this comment at commit cb2eb3e).
#: ``--trot-slew`` sets the value.
TROT_COMMAND_SLEW = 0.3

#: keywords of each gait's ``QuadrupedController`` in ``QuadRun-v0`` on top of that gait's own
#: defaults (``gait_kwargs`` and the other keywords of :class:`GaitChoiceController` override them)
RUN_GAIT_KWARGS: dict[str, dict[str, Any]] = {"trot": {"command_slew": TROT_COMMAND_SLEW}}

#: whether the hand-over flight of a gait change synchronizes the landing pair's touchdown (the
#: paper's synchronization in flight; module docstring). False: both legs lengthened to ``L2``.
#: With it the ready rear leg was held short while the late front leg lengthened, the flight went
#: on and the body pitched nose up before one rear foot landed alone, and the roll after bound ->
#: trot was larger, with falls (``python -m legged_envs.train.studies.quadruped.gait_margins
#: --seeds 10 --unfixed`` against the same without ``--unfixed``; measured in commit 547bec0, the
#: figures: this comment at cb2eb3e; the expert as it is: reports/quadruped/gait_change_margins.md).
SYNC_HANDOVER_FLIGHT = False


class GaitChoiceController(Controller):
    """The expert of ``QuadRun-v0``: one virtual-leg controller per gait, changing gait at a
    flight phase when the observation's one-hot gait asks for another (module docstring).

    ``gait_kwargs`` maps a gait name to the keywords of its ``QuadrupedController`` (default:
    each gait's own defaults and :data:`RUN_GAIT_KWARGS`); ``controller_kwargs`` go to every gait's
    controller. ``sync_handover_flight`` (default :data:`SYNC_HANDOVER_FLIGHT`): the touchdown
    synchronization in the hand-over flight of a change (module docstring).
    """

    def __init__(
        self,
        design_constants: dict[str, Any],
        *,
        landing_leg: str | dict[tuple[str, str], str] | None = None,
        min_gait_time: float = 0.5,
        change_speed_error: float = CHANGE_SPEED_ERROR,
        sync_handover_flight: bool = SYNC_HANDOVER_FLIGHT,
        gait_kwargs: dict[str, dict[str, Any]] | None = None,
        **controller_kwargs: Any,
    ):
        super().__init__(design_constants)
        c = self.constants
        if "gait_pairs" not in c:
            raise ValueError("GaitChoiceController needs design constants with 'gait_pairs' (QuadRunEnv)")
        if landing_leg is None:
            landing_leg = dict(LANDING_LEG)
        choices = landing_leg.values() if isinstance(landing_leg, dict) else [landing_leg]
        if not all(c in ("front", "rear") for c in choices):
            raise ValueError(f"landing_leg must be 'front' or 'rear' (or a dict of them), got {landing_leg!r}")
        if not (isinstance(min_gait_time, int | float) and np.isfinite(min_gait_time) and min_gait_time >= 0):
            raise ValueError(f"min_gait_time must be a finite number of seconds >= 0, got {min_gait_time!r}")
        if not (isinstance(change_speed_error, int | float) and change_speed_error > 0):
            raise ValueError(f"change_speed_error must be a speed > 0 m/s (inf: off), got {change_speed_error!r}")
        self.landing_leg = landing_leg
        self.min_gait_time = float(min_gait_time)
        self.change_speed_error = float(change_speed_error)
        self.sync_handover_flight = bool(sync_handover_flight)
        self.gait_names = tuple(c["gait_names"])
        self._one_hot = [self.obs_index[f"gait_{g}"] for g in self.gait_names]
        gait_kwargs = dict(gait_kwargs or {})
        unknown = set(gait_kwargs) - set(self.gait_names)
        if unknown:
            raise ValueError(f"gait_kwargs: unknown gait(s) {sorted(unknown)}; gaits are {list(self.gait_names)}")
        self.controllers = {
            g: QuadrupedController(
                {**c, "gait": g, "pairs": c["gait_pairs"][g]},
                **{**RUN_GAIT_KWARGS.get(g, {}), **controller_kwargs, **gait_kwargs.get(g, {})},
            )
            for g in self.gait_names
        }
        self._front = np.asarray(c["hip_positions"])[:, 0] > 0
        self.reset()

    def reset(self) -> None:
        for ctrl in self.controllers.values():
            ctrl.reset()
        self.gait: str | None = None
        self.requested_gait: str | None = None
        self._time_in_gait = 0.0
        self._time = 0.0
        self.changes: list[tuple[float, str, str]] = []
        self._late_leg: tuple[int, int] | None = None
        self._late_stance_seen = False
        self._handover_flight = False

    @property
    def active(self) -> QuadrupedController:
        return self.controllers[self.gait]

    @property
    def state(self) -> int:
        return self.active.state if self.gait is not None else 3

    def _requested(self, o: np.ndarray) -> str:
        return self.gait_names[int(np.argmax(o[self._one_hot]))]

    def _change_gait(self, new_gait: str) -> None:
        """Hand over from the active controller (in its flight state) to ``new_gait``'s, in its
        own flight state (see the module docstring)."""
        old, new = self.active, self.controllers[new_gait]
        front = self._landing_side(new_gait) == "front"
        ready = [leg for leg in old.recovery_pair if self._front[leg] == front]
        leg = ready[0] if ready else old.recovery_pair[0]
        lands_a = leg in new.pairs[0]
        # in the flight of the pair that does not land next; the new gait's own memory afresh (not
        # from an earlier stint in it) but for what the gaits share
        new.take_over(old, state=10 if lands_a else 5)
        # the landing pair's leg that has just left the ground (not ready to land), and its partner
        landing = new.pairs[0] if lands_a else new.pairs[1]
        late = [x for x in landing if x not in old.recovery_pair]
        self._late_leg = (late[0], landing[1] if landing[0] == late[0] else landing[0]) if late else None
        self._late_stance_seen = False
        self._handover_flight = True
        self.changes.append((self._time, self.gait, new_gait))
        self.gait = new_gait
        self._time_in_gait = 0.0

    def _landing_ready(self) -> bool:
        """Whether the pair about to land holds a ``landing_leg`` leg (front or rear): in the bound
        that is one flight in two (after the rear stance for "front")."""
        front = self._landing_side(self.requested_gait) == "front"
        return any(self._front[leg] == front for leg in self.active.recovery_pair)

    def _near_command(self, o: np.ndarray) -> bool:
        """Whether the speed run is within ``change_speed_error`` of the forward command, and at
        most the :data:`MAX_LEAVING_SPEED` of the gait left."""
        command = o[self.obs_index["command_forward_speed"]]
        speed = float(self.active.step_velocity[0])
        return abs(speed - command) <= self.change_speed_error and speed <= MAX_LEAVING_SPEED.get(self.gait, np.inf)

    def _landing_side(self, new_gait: str) -> str:
        if isinstance(self.landing_leg, dict):
            return self.landing_leg.get((self.gait, new_gait), "front")
        return self.landing_leg

    def compute_action(self, observation: np.ndarray) -> np.ndarray:
        o = self.checked_observation(observation)
        self.requested_gait = self._requested(o)
        if self.gait is None:
            self.gait = self.requested_gait
        elif (
            self.requested_gait != self.gait
            and self._time_in_gait >= self.min_gait_time
            and self.active.state in (5, 10)
            and self.active.memory.time_in_state == 0.0
            and self._landing_ready()
            and self._near_command(o)
        ):
            self._change_gait(self.requested_gait)
        self._time += self.dt
        self._time_in_gait += self.dt
        action = self.active.compute_action(o)
        if self._handover_flight:
            if self.active.state in (5, 10):
                if not self.sync_handover_flight:
                    action = self._lengthen_for_landing(action)
            else:  # the landing pair is down: the hand-over flight is over
                self._handover_flight = False
        if self._late_leg is not None:
            action = self._guide_late_leg(o, action)
        return action

    def _lengthen_for_landing(self, action: np.ndarray) -> np.ndarray:
        """The hand-over flight: both legs of the landing pair at ``L2`` (Table I state 5/10,
        "lengthen B for landing"), without the touchdown synchronization's differential length:
        the leg that has just left the ground cannot reach the ready leg's altitude in one flight,
        and the synchronization would hold the ready leg short (module docstring)."""
        ctrl = self.active
        out = np.array(action, dtype=np.float64)
        mid, half = self.constants["ctrl_mid"], self.constants["ctrl_half"]
        low, high = ctrl.body.w_range
        extension = ctrl.params.L2 - low  # the hydraulic set point is the extension
        extension = min(max(extension, 0.0), high - low)
        for leg in ctrl.recovery_pair:
            k = 3 * leg + 2
            out[k] = np.clip((extension - mid[k]) / half[k], -1.0, 1.0)
        return out

    def _guide_late_leg(self, o: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Over the first stance of the new gait's landing pair, the pair's late leg (the one that
        left the ground at the change) follows its partner until it touches down: its hips are
        servoed to the partner's angles and its hydraulic set point is the partner's. (Table I
        gives a support leg in the air the attitude torques and keeps its leg-length difference,
        eq. (9) with one foot down, so it flails and never lands.)"""
        ctrl = self.active
        leg, partner = self._late_leg
        phase = (ctrl.state - 1) % 5 + 1
        in_stance = phase in (1, 2, 3, 4) and leg in ctrl.support_pair
        if in_stance:
            self._late_stance_seen = True
        elif self._late_stance_seen:  # that stance is over
            self._late_leg = None
            return action
        contact = o[ctrl._legs["foot_contact"]] > 0.5
        if not in_stance or contact[leg]:
            if in_stance and contact[leg]:
                self._late_leg = None
            return action
        p = ctrl.params
        hx, hy = o[ctrl._legs["hip_x"]], o[ctrl._legs["hip_y"]]
        hx_rate, hy_rate = o[ctrl._legs["hip_x_rate"]], o[ctrl._legs["hip_y_rate"]]
        out = np.array(action, dtype=np.float64)
        mid, half = self.constants["ctrl_mid"], self.constants["ctrl_half"]
        torque_x = -p.k_p_hip * (hx[leg] - hx[partner]) - p.k_v_hip * hx_rate[leg]
        torque_y = -p.k_p_hip * (hy[leg] - hy[partner]) - p.k_v_hip * hy_rate[leg]
        for k, value in ((3 * leg, torque_x), (3 * leg + 1, torque_y)):
            out[k] = np.clip((value - mid[k]) / half[k], -1.0, 1.0)
        out[3 * leg + 2] = out[3 * partner + 2]
        return out
