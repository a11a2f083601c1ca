"""The expert of ``RabbitWalkToRun-v0``: HZD walking, one transition step, HZD running ([Morris06] Sec. 5.2).

:class:`RabbitWalkToRunController` runs three controllers of this package one after the other:

1. **walking**: :class:`~legged_envs.baselines.rabbit.walking.RabbitHZDWalkingController` on the walking gait
   (0.8 m/s), from the push at rest on (the env's push brings the robot into the walking orbit's
   basin; the walking controller has no speed regulator: its restricted Poincaré map contracts);
2. **the transition step**: at the first walking impact after the observation ``run_commanded``
   reads 1, the stance that begins is the designed transition
   (:mod:`legged_envs.train.studies.rabbit.walk_run_design`: stance constraints from the walking post-impact state
   to the running gait's takeoff state, into the running gait nearest the command of the shipped
   transitions), run by the running controller
   (:class:`~legged_envs.baselines.rabbit.hzd.RabbitHZDController`) with the transition as its gait: the same
   stance law and landing update (eq. 16: a_{s,0}, a_{s,1} matched to the measured post-impact
   state), the takeoff decision theta_s = theta_t^- (Sec. 3.6), then the running gait's flight
   (eq. 17: T_f from the centre of mass at takeoff);
3. **running**: from the landing that ends that flight, the running expert as in
   ``RabbitRun-v0`` (the gait at the command, its speed regulator and gait schedule).

Public state: ``mode`` ("walking", "transition", "running"), ``events`` (time, event) with
"landing" (walking impacts and running landings), "transition" (the impact that began the
transition step), "takeoff"; ``walking`` and ``running`` (the two controllers),
``transition`` (the transition :class:`~legged_envs.baselines.rabbit.gaits.Gait` in use), and
:attr:`stance_knee_error` (|y| of the stance knee's output, the quantity of [Morris06]'s stop).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from legged_envs.baselines.base import Controller
from legged_envs.baselines.rabbit.gaits import Gait, load_gaits, model_key, transitions_path
from legged_envs.baselines.rabbit.hzd import RabbitHZDController
from legged_envs.baselines.rabbit.walking import RabbitHZDWalkingController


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

    def compute_action(self, observation: np.ndarray) -> np.ndarray:
        obs = self.checked_observation(observation)
        if self.mode == "walking":
            n = len(self.walking.events)
            action = self.walking.compute_action(obs)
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
            action = self.running.compute_action(obs)
            for _, event in self.running.events[n:]:
                self.events.append((self.time, event))
                if event == "landing":
                    self.mode = "running"
        self.time += self.dt
        return action


def walk_to_run(
    seed: int | None = 0,
    running_steps: int = 200,
    env_kwargs: dict[str, Any] | None = None,
    options: dict[str, Any] | None = None,
    max_seconds: float | None = None,
    **ctrl_kwargs: Any,
) -> dict[str, Any]:
    """One episode of ``RabbitWalkToRun-v0`` (its env class, without the registered time limit) with its
    expert, from ``reset(seed)``, until
    ``running_steps`` running steps after the transition step, a termination, or ``max_seconds``
    (default: the run time plus 2 s plus 0.6 s per running step).

    A running step: landing to landing after the landing that ends the transition step's flight.
    Returns the push (N), the walking impacts before the change and the mean walking speed (the
    hip's advance between the second and the last walking impact over their interval), the time
    of the change (the impact that began the transition), the transition step's stance and
    flight times, the running steps held, their mean step time, flight time (control periods with
    neither foot sensor reading contact), step length (landing foot to landing foot) and speed
    (hip advance over the running steps' time), the largest stance-knee output |y| of the
    controller and the env's ``knee_error`` after the change, and whether (why) it ended."""
    from legged_envs.rabbit_walk_run import RabbitWalkToRunEnv

    env = base = RabbitWalkToRunEnv(**(env_kwargs or {}))  # no time limit: the episode ends here
    ctrl = RabbitWalkToRunController(base.design_constants, **ctrl_kwargs)
    obs, info = env.reset(seed=seed, options=options)
    ctrl.reset()
    run_time = base.run_time if base.run_time is not None else 0.0
    limit = max_seconds if max_seconds is not None else run_time + 2.0 + 0.6 * running_steps
    rec: dict[str, list] = {"walk": [], "transition": [], "takeoff": [], "landing": []}
    flight_steps, flights, knee_y, knee_env, reason, k = 0, [], 0.0, 0.0, None, 0
    for k in range(1, int(round(limit / base.dt)) + 1):
        n = len(ctrl.events)
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
        t = k * base.dt
        for _, event in ctrl.events[n:]:
            leg = ctrl.active.stance_leg
            entry = (t, info["x_position"], info[f"foot_{leg + 1}_x"])
            rec["walk" if event == "landing" and ctrl.mode == "walking" else event].append(entry)
            if event == "landing" and ctrl.mode == "running":
                flights.append(flight_steps * base.dt)
                flight_steps = 0
        if ctrl.mode != "walking":
            flight_steps += int(obs[13] < 0.5 and obs[14] < 0.5)
            knee_y = max(knee_y, ctrl.stance_knee_error)
            knee_env = max(knee_env, info["knee_error"])
        if terminated or truncated:
            reason = info.get("termination_reason", "truncated")
            break
        if len(rec["landing"]) > running_steps:
            break
    env.close()
    return _summary(seed, base, rec, flights, knee_y, knee_env, reason, k * base.dt)


def _summary(seed, base, rec, flights, knee_y, knee_env, reason, duration) -> dict[str, Any]:
    """The figures of :func:`walk_to_run` from its records ((time, hip x, stance-foot x) per event)."""
    walk, lands = np.array(rec["walk"]).reshape(-1, 3), np.array(rec["landing"]).reshape(-1, 3)
    tr = rec["transition"][0] if rec["transition"] else None
    takeoff = rec["takeoff"][0] if rec["takeoff"] else None
    run = lands  # the first landing ends the transition step; running steps follow it
    steps = max(len(run) - 1, 0)
    return {
        "seed": seed,
        "command": float(base.command[0]),
        "push_peak": float(base.push_peak),
        "walking_impacts": len(walk),
        "walking_speed": float((walk[-1, 1] - walk[1, 1]) / (walk[-1, 0] - walk[1, 0])) if len(walk) > 2 else np.nan,
        "change_time": tr[0] if tr else np.nan,
        "transition_stance_time": takeoff[0] - tr[0] if tr and takeoff else np.nan,
        "transition_flight_time": run[0, 0] - takeoff[0] if tr and takeoff and len(run) else np.nan,
        "running_steps": steps,
        "step_time": float(np.diff(run[:, 0]).mean()) if steps else np.nan,
        "flight_time": float(np.mean(flights[1:])) if len(flights) > 1 else np.nan,
        "step_length": float(np.diff(run[:, 2]).mean()) if steps else np.nan,
        "running_speed": float((run[-1, 1] - run[0, 1]) / (run[-1, 0] - run[0, 0])) if steps else np.nan,
        "peak_knee_output": knee_y,
        "peak_knee_error_env": knee_env,
        "ended": reason,
        "duration": duration,
    }
