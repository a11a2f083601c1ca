"""The expert of ``RabbitWalkToRun-v0``: HZD walking, one transition step, HZD running ([Morris06] Sec. 5.2).

:class:`RabbitWalkToRunController` runs three controllers of this package one after the other:

1. **walking**: :class:`~baselines.rabbit.walking.RabbitHZDWalkingController` on the walking gait
   (0.8 m/s), from the push at rest on (the env's push brings the robot into the walking orbit's
   basin; the walking controller has no speed regulator: its restricted Poincaré map contracts);
2. **the transition step**: at the first walking impact after the observation ``run_commanded``
   reads 1, the stance that begins is the designed transition
   (:mod:`baselines.rabbit.walk_run_design`: stance constraints from the walking post-impact state
   to the running gait's takeoff state, into the running gait nearest the command of the shipped
   transitions), run by the running controller
   (:class:`~baselines.rabbit.hzd.RabbitHZDController`) with the transition as its gait: the same
   stance law and landing update (eq. 16: a_{s,0}, a_{s,1} matched to the measured post-impact
   state), the takeoff decision theta_s = theta_t^- (Sec. 3.6), then the running gait's flight
   (eq. 17: T_f from the centre of mass at takeoff);
3. **running**: from the landing that ends that flight, the running expert as in
   ``RabbitRun-v0`` (the gait at the command, its speed regulator and gait schedule).

Public state: ``mode`` ("walking", "transition", "running"), ``events`` (time, event) with
"landing" (walking impacts and running landings), "transition" (the impact that began the
transition step), "takeoff"; ``walking`` and ``running`` (the two controllers),
``transition`` (the transition :class:`~baselines.rabbit.gaits.Gait` in use), and
:attr:`stance_knee_error` (|y| of the stance knee's output, the quantity of [Morris06]'s stop).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.base import Controller
from baselines.rabbit.gaits import Gait, load_gaits, model_key
from baselines.rabbit.hzd import RabbitHZDController
from baselines.rabbit.walk_run_design import transitions_path
from baselines.rabbit.walking import RabbitHZDWalkingController


class _RunningFromTransition(RabbitHZDController):
    """The running controller, able to begin with the transition step in place of a running stance."""

    def take_over(self, walking: RabbitHZDWalkingController, transition: Gait) -> None:
        """Continue from the walking controller at its impact (the torque held through it, as the
        walking controller would): the stance that begins after the impact is the transition's."""
        self.reset()
        self.gait = transition
        self.stance_leg = walking.stance_leg
        self.time = walking.time
        self.last_u = walking.last_u.copy()
        self._impact_steps = walking._impact_steps if walking._impact_steps is not None else self.impact_hold_steps
        self.phase = "stance"


class RabbitWalkToRunController(Controller):
    """Walking, the one-step transition, running (module docstring) for ``RabbitWalkToRunEnv``.

    ``walking_kwargs`` and ``running_kwargs`` go to the two controllers (e.g. ``running_kwargs=
    {"paper": True}``); ``transitions``: the transition gaits (default: the shipped ones of the
    model variant, ``baselines/data/rabbit_walk_run_transitions.json``)."""

    def __init__(
        self,
        design_constants: dict[str, Any],
        *,
        transitions: list[Gait] | None = None,
        transition_file: str | None = None,
        walking_kwargs: dict[str, Any] | None = None,
        running_kwargs: dict[str, Any] | None = None,
    ):
        super().__init__(design_constants)
        c = self.constants
        self.walking = RabbitHZDWalkingController(c, **(walking_kwargs or {}))
        self.running = _RunningFromTransition(c, **(running_kwargs or {}))
        self.transitions = transitions or load_gaits(transition_file or transitions_path(), model_key(c))
        ix = self.obs_index
        self._i_run = ix["run_commanded"]
        self._i_command = ix["command_forward_speed"]
        self.reset()

    def reset(self) -> None:
        self.walking.reset()
        self.running.reset()
        self.mode = "walking"
        self.transition: Gait | None = None
        self.events: list[tuple[float, str]] = []
        self.time = 0.0

    @property
    def active(self) -> RabbitHZDController:
        """The controller acting now."""
        return self.walking if self.mode == "walking" else self.running

    @property
    def stance_knee_error(self) -> float:
        """|y| of the stance knee (the output of the current stance constraint, rad); 0 in flight."""
        ctrl = self.active
        return float(abs(ctrl.y[1])) if ctrl.phase == "stance" and not ctrl.impact_in_progress else 0.0

    def act(self, observation: np.ndarray) -> np.ndarray:
        obs = self.checked_observation(observation)
        if self.mode == "walking":
            n = len(self.walking.events)
            action = self.walking.act(obs)
            if len(self.walking.events) > n:
                if obs[self._i_run] > 0.5:
                    speed = float(obs[self._i_command])
                    self.transition = min(self.transitions, key=lambda g: abs(g.speed - speed))
                    self.running.take_over(self.walking, self.transition)
                    self.mode = "transition"
                    self.events.append((self.time, "transition"))
                else:
                    self.events.append((self.time, "landing"))
        else:
            n = len(self.running.events)
            action = self.running.act(obs)
            for _, event in self.running.events[n:]:
                self.events.append((self.time, event))
                if event == "landing":
                    self.mode = "running"
        self.time += self.dt
        return action
