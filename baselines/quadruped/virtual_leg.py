"""Expert for QuadTrot-v0, QuadPace-v0 and QuadBound-v0: the virtual-leg controller of [Raibert86].

[Raibert86] (Raibert, Chepponis, Brown 1986) treats each pair of legs that strike the ground
together as one *virtual leg* (Sec. IV) and runs the one-leg algorithms on it (Sec. V), sequenced
by the 10-state machine of Table I / Fig. 11. The trot pairs the diagonal legs (A = legs 1 and 3,
left front and right rear; B = legs 2 and 4, left rear and right front), the pace the lateral ones
(A = the left legs 1, 2, B = the right legs 4, 3), the bound the front and rear ones (A = 1, 4, B =
2, 3); the pairs come from the design constants (``legged_envs.quadruped.GAITS``).

:class:`QuadrupedController` is built from

* its parameters, :class:`~legged_envs.baselines.quadruped.params.Parameters` (frozen; the gait's preset, the
  keywords given, ``paper=True`` for the paper's controller: every addition off, :data:`PAPER_OFF`);
* the body, :class:`~legged_envs.baselines.quadruped.body.Body` (the pairs, the hips' geometry, the ranges);
* its memory, :class:`~legged_envs.baselines.quadruped.memory.Memory`, and the heading estimate
  (:class:`~legged_envs.baselines.quadruped.heading_estimate.HeadingEstimate`), handed to the controller of
  another gait at a change of gait by :meth:`QuadrupedController.take_over`;

and one module per control part of [Raibert86], each with the named hooks where the pace's and the
bound's additions act:

* :mod:`~legged_envs.baselines.quadruped.table_one`: the state machine of Table I;
* :mod:`~legged_envs.baselines.quadruped.support_servo`: the support pair's hips, the attitude servo of eqs.
  (5)-(6) and the heading servo;
* :mod:`~legged_envs.baselines.quadruped.foot_placement`: the recovery pair's hips, eqs. (3)-(4), (7)-(8),
  from the velocity estimated the paper's way;
* :mod:`~legged_envs.baselines.quadruped.leg_lengths`: the leg-length schedule ``L1 < L2 < L3``, the
  axial-force equalization of eq. (9) and the touchdown synchronization.

The hips are servoed here (eq. (10), output a torque), the leg lengths by the environment's
hydraulic position servo. The controller reads only the observation (plus its own memory) and acts
at the environment's rate; the step computes on plain floats (``math``,
:mod:`~legged_envs.baselines.quadruped.leg_kinematics`): four legs are too few for numpy to pay for its calls.
The experiments that shaped the additions are in ``reports/quadruped/virtual_leg_history.md``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from legged_envs.baselines.base import Controller
from legged_envs.baselines.quadruped import foot_placement, leg_lengths, support_servo, table_one
from legged_envs.baselines.quadruped.body import Body
from legged_envs.baselines.quadruped.heading_estimate import HeadingEstimate
from legged_envs.baselines.quadruped.leg_kinematics import rotation_rows, soles_in_heading_frame
from legged_envs.baselines.quadruped.memory import Memory
from legged_envs.baselines.quadruped.params import (
    GAIT_DEFAULTS,
    GAIT_TUNING,
    PAPER_OFF,
    START_UP_TIME,
    STRIDE_BAND,
    Parameters,
    resolve,
)

__all__ = [
    "GAIT_DEFAULTS",
    "GAIT_TUNING",
    "LEG_QUANTITIES",
    "PAPER_OFF",
    "START_UP_TIME",
    "STRIDE_BAND",
    "Hooks",
    "QuadrupedController",
]

#: the per-leg observation quantities (entries ``{name}_1`` .. ``{name}_4``, legs 1..4)
LEG_QUANTITIES = (
    "hip_x",
    "hip_y",
    "hip_x_rate",
    "hip_y_rate",
    "hydraulic_length",
    "leg_length",
    "spring_length",
    "spring_length_rate",
    "foot_contact",
)


class Hooks(NamedTuple):
    """The hooks of the four control parts, as the parameters set them."""

    machine: table_one.Hooks
    support: support_servo.Hooks
    placement: foot_placement.Hooks
    lengths: leg_lengths.Hooks

    @classmethod
    def of(cls, p: Parameters) -> Hooks:
        return cls(table_one.hooks(p), support_servo.hooks(p), foot_placement.hooks(p), leg_lengths.hooks(p))


class _Remembered:
    """A read-only attribute of the controller: the field of the same name of its memory."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, ctrl: Any, owner: type | None = None) -> Any:
        return self if ctrl is None else getattr(ctrl.memory, self.name)

    def __set__(self, ctrl: Any, value: Any) -> None:
        raise AttributeError(f"{self.name} is the memory's: set ctrl.memory.{self.name}")


class QuadrupedController(Controller):
    """The 10-state virtual-leg controller of [Raibert86] (Table I; module docstring).

    ``QuadrupedController(design_constants, paper=False, **keywords)``: the keywords are the
    fields of :class:`~legged_envs.baselines.quadruped.params.Parameters` (``None`` or left out: the gait's
    preset); ``paper=True`` sets :data:`PAPER_OFF` over them. ``params`` are the parameters,
    ``body`` the fixed figures, ``memory`` the memory, ``heading_estimate`` the heading estimate.
    ``state`` (1..10) is the current state of Table I; ``heading``, ``yaw_rate`` the on-board
    estimates, ``heading_reference`` the heading servo's reference.
    """

    state = _Remembered()
    stance_time = _Remembered()
    pair_stance_time = _Remembered()
    flight_time = _Remembered()
    touchdown_length = _Remembered()
    velocity = _Remembered()
    step_velocity = _Remembered()
    stride_mean_velocity = _Remembered()
    placement_offset = _Remembered()

    def __init__(self, design_constants: dict[str, Any], *, paper: bool = False, **keywords: Any):
        super().__init__(design_constants)
        c = self.constants
        self.paper = bool(paper)
        #: the gait whose preset the parameters start from (the design constants' pairs are its)
        self.gait = str(c.get("gait", "trot"))
        caller = f"{type(self).__name__}.__init__"
        self.params: Parameters = resolve(self.gait, self.dt, keywords, paper=self.paper, caller=caller)
        self.body = Body.from_constants(c, self.dt)
        #: the gait's pairs (A, B) of 0-based leg indices
        self.pairs = self.body.pairs
        self.hooks = Hooks.of(self.params)
        i = self.obs_index
        #: the four entries (legs 1..4) of each per-leg observation quantity
        self._legs = {q: i.span(f"{q}_1", f"{q}_4") for q in LEG_QUANTITIES}
        self._leg_slices = tuple(self._legs[q] for q in LEG_QUANTITIES)  # act() unpacks them in this order
        self._k_attitude = (i["pitch"], i["roll"], i["pitch_rate"], i["roll_rate"])
        self._k_command = (i["command_forward_speed"], i["command_lateral_speed"])
        self._k_yaw_command = i["command_yaw_rate"] if "command_yaw_rate" in i else None
        has_estimate = "forward_velocity_estimate" in i
        self._k_estimate = (i["forward_velocity_estimate"], i["lateral_velocity_estimate"]) if has_estimate else None
        p = self.params
        self.heading_estimate = HeadingEstimate(
            c,
            i,
            self._legs,
            self.dt,
            estimator=p.heading_estimator,
            settle_fraction=p.heading_settle_fraction,
            max_heading_error=p.max_heading_error,
        )
        self.reset()

    # ------------------------------------------------------------------ memory
    def reset(self) -> None:
        """Standing on all four feet, about to start up as if in "thrust A" (A extends to ``L3``
        while B shortens), after which the cycle of Table I takes over."""
        self.memory = Memory.at_start(self.params.initial_stance_time)
        self.heading_estimate.reset()

    def take_over(self, previous: QuadrupedController, state: int) -> None:
        """Continue ``previous``'s run at a change of gait (``GaitChoiceController``): this gait's
        memory afresh but for what every gait keeps the same way (:meth:`Memory.handed_over`),
        the heading estimate continued, in the flight state ``state`` (5 or 10) of Table I."""
        self.reset()
        slewing = previous.hooks.placement.slew_command is not None
        self.memory = previous.memory.handed_over(state=state, slewing=slewing)
        self.heading_estimate.take_over(previous.heading_estimate)

    @property
    def support_pair(self) -> tuple[int, int]:
        return self.pairs[0] if self.memory.state <= 5 else self.pairs[1]

    @property
    def recovery_pair(self) -> tuple[int, int]:
        return self.pairs[1] if self.memory.state <= 5 else self.pairs[0]

    @property
    def heading(self) -> float:
        """The heading estimate (rad; :class:`HeadingEstimate`)."""
        return self.heading_estimate.heading

    @property
    def yaw_rate(self) -> float:
        """The heading-rate estimate (rad/s)."""
        return self.heading_estimate.yaw_rate

    @property
    def heading_reference(self) -> float:
        """The heading servo's reference (rad): turns at the commanded yaw rate."""
        return self.heading_estimate.heading_reference

    # --------------------------------------------------------------------- act
    def compute_action(self, observation: np.ndarray) -> np.ndarray:
        """One control step: the estimates, Table I's state, then the hip torques and leg lengths of
        the support and the recovery pair, as the normalized action."""
        o = self.checked_observation(observation)
        x = o.tolist()
        p, body, hooks, m = self.params, self.body, self.hooks, self.memory
        k_pitch, k_roll, k_pitch_rate, k_roll_rate = self._k_attitude
        attitude = (x[k_pitch], x[k_roll], x[k_pitch_rate], x[k_roll_rate])  # pitch, roll and their rates
        hx, hy, hx_rate, hy_rate, w, r, rs, rs_rate, switches = [x[s] for s in self._leg_slices]
        contact = [v > 0.5 for v in switches]
        k_forward, k_lateral = self._k_command
        yaw_command = x[self._k_yaw_command] if self._k_yaw_command is not None else 0.0
        cmd = foot_placement.followed_command(p, hooks.placement, m, (x[k_forward], x[k_lateral]), body.dt)
        rot = rotation_rows(attitude[0], attitude[1])
        feet = soles_in_heading_frame(body.hip_rows, hx, hy, r, rot)  # soles from the COM, heading frame
        if self._k_estimate is not None:
            v_est = (x[self._k_estimate[0]], x[self._k_estimate[1]])
        else:
            v_est = foot_placement.velocity_estimate(m, feet, contact, body.dt)
        self._update_heading(o, feet, contact, yaw_command)

        m.time += body.dt
        m.time_in_state += body.dt
        table_one.advance_state(p, body, hooks.machine, hooks.placement, m, contact, rs, rs_rate, w)
        j = 0 if m.state <= 5 else 1  # the support pair: pairs[j]; the recovery pair: pairs[1 - j]
        phase = (m.state - 1) % 5 + 1
        a, b = body.pairs[j]
        on_ground = contact[a] or contact[b]  # the support pair touches the ground
        foot_placement.average_velocity(hooks.placement, m, phase, on_ground, v_est)

        tau_x, tau_y = [0.0] * 4, [0.0] * 4
        hips = (hx, hy, hx_rate, hy_rate)
        support_servo.support_hips(
            p,
            body,
            hooks.support,
            m,
            self.heading_estimate,
            phase,
            j,
            on_ground,
            attitude,
            hips,
            r,
            yaw_command,
            tau_x,
            tau_y,
        )
        foot_placement.recovery_hips(p, body, hooks.placement, m, phase, j, rot, cmd, yaw_command, hips, tau_x, tau_y)
        w_d = leg_lengths.leg_lengths(p, body, hooks.lengths, m, phase, j, contact, attitude, w, r, feet)
        return self._action(tau_x, tau_y, w_d)

    def _update_heading(self, o: np.ndarray, feet: list[list[float]], contact: list[bool], yaw_command: float) -> None:
        """Step the heading estimate (:meth:`HeadingEstimate.update`, on the state before this step's
        transition) and keep this step's soles and foot switches as the last ones (arrays)."""
        m = self.memory
        feet_now, contact_now = np.array(feet), np.array(contact)
        self.heading_estimate.update(
            o,
            feet_now,
            m.prev_feet,
            contact_now,
            m.prev_contact,
            yaw_command,
            m.stance_time,
            self.support_pair,
            (m.state - 1) % 5 + 1 in (2, 3),
        )
        m.prev_feet = feet_now
        m.prev_contact = contact_now

    def _action(self, tau_x: list[float], tau_y: list[float], w_d: list[float]) -> np.ndarray:
        """The normalized action (:meth:`Controller.ctrl_to_action` on floats) of the hip torques and
        the hydraulic set points clipped to the hydraulic range (the set point is the extension).
        (The clips are written out: ``min``/``max`` calls cost several times more.)"""
        low, high = self.body.w_range
        ctrl = []
        for torque_x, torque_y, length in zip(tau_x, tau_y, w_d, strict=True):
            ctrl += (torque_x, torque_y, (low if length < low else high if length > high else length) - low)
        body = self.body
        action = [(u - mid) / half for u, mid, half in zip(ctrl, body.ctrl_mid, body.ctrl_half, strict=True)]
        return np.array([-1.0 if a < -1.0 else 1.0 if a > 1.0 else a for a in action])
