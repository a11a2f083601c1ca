"""HZD walking controller for RABBIT and its closed loop in ``RabbitRunEnv``.

The walking controller of Westervelt, Grizzle, Koditschek 2003 (IEEE TAC 48(1),
[Morris06] ref. [21]) as RABBIT ran it (Westervelt, Buche, Grizzle 2004, IJRR 23(6), [Morris06]
ref. [19]): one phase, single support, with the Bézier virtual constraints of
:mod:`legged_envs.train.studies.rabbit.walking_design` enforced on q_b in theta_s; when the swing foot touches
the ground the legs are relabeled (eq. 6 of [Morris06]) and the next step begins. [Morris06]
Sec. 5.2: "the walking controller ... induced walking with an average forward walking rate of
0.8 m/s", from which RABBIT changed to running in one step.

:class:`RabbitHZDWalkingController` is :class:`~legged_envs.baselines.rabbit.hzd.RabbitHZDController` in stance
only (the running expert's class is not changed): the same observation reading (joint encoders,
torso angle and rate, foot switches; never the simulator's root state), the same stance law
(input-output linearization on the model copy, high-gain PD, torque saturated at 100 N m) and
the same landing update (eq. 16 with a_{s,1} matched to the measured post-impact velocity, the
torque held for one control period through the soft impact). What walking changes:

* no takeoff: the stance continues until the swing foot's sensor reads contact, taken as the
  impact only in the second part of the step (phase s >= ``landing_phase``; early readings are
  the old stance foot leaving the floor);
* past theta_s^- (the impact comes late) the constraints continue along their end direction,
  ``h(theta) = h(theta^-) + h'(theta^-) (theta - theta^-)``, up to s = 1 + ``overrun`` (the walking
  counterpart of the running controller's ``flight_overrun``), then hold.

No speed regulator: the walking orbit's restricted Poincaré map is a contraction (slope
``delta_zero^2`` = 0.44 in the design model, :func:`~legged_envs.train.studies.rabbit.walking_design.restricted_map`).

:func:`walk` runs it in ``RabbitRunEnv(stopped_running_time=None)`` (walking has no flight) from the
gait's post-impact state, with per-seed noise on the joint angles and rates (a start from
``options["state"]`` has none of the env's own reset noise).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from legged_envs.baselines.rabbit.bezier import bezier_eval
from legged_envs.baselines.rabbit.dynamics import C_THETA, SWAP_U
from legged_envs.baselines.rabbit.gaits import Gait, load_gaits, model_key, walking_gaits_path
from legged_envs.baselines.rabbit.hzd import RabbitHZDController
from legged_envs.rabbit_run import STATIC_PENETRATION, RabbitRunEnv, StanceFoot


class RabbitHZDWalkingController(RabbitHZDController):
    """HZD walking on the stored walking gait (module docstring); public state as the running
    controller's (``phase`` is always "stance"; ``events`` lists the "landing" events)."""

    def __init__(
        self,
        design_constants: dict[str, Any],
        gaits: list[Gait] | None = None,
        *,
        gait_file: str | None = None,
        landing_phase: float = 0.6,
        overrun: float = 0.3,
        **kwargs: Any,
    ):
        c = design_constants
        if gaits is None:
            gaits = load_gaits(gait_file or walking_gaits_path(), model_key(c))
        kwargs.setdefault("speed_gain", 0.0)
        kwargs.setdefault("speed_integral_gain", 0.0)
        super().__init__(design_constants, gaits, **kwargs)
        self.landing_phase = float(landing_phase)
        self.overrun = float(overrun)

    def phase_of(self, q: np.ndarray) -> float:
        """s = (theta_s - theta_s^+) / (theta_s^- - theta_s^+) of the current stance at ``q``."""
        a = self.a_s
        return (float(C_THETA @ q) - a["theta_plus"]) / (a["theta_minus"] - a["theta_plus"])

    def compute_action(self, observation: np.ndarray) -> np.ndarray:
        obs = self.checked_observation(observation)
        contact = obs[self._i_contact] > 0.5
        self._stride_speed_sum += float(obs[self._i_hip_forward_velocity])
        self._stride_samples += 1
        if self.gait is None:  # first call of an episode: stance on the loaded foot
            self.stance_leg = 0 if contact[0] or not contact[1] else 1
            self._pick_gait(float(obs[self._i_command]))
            self._begin_stance(self.relabeled_state(obs)[0])
        swing = 1 - self.stance_leg
        if self._impact_steps is None and contact[swing]:
            if self.phase_of(self.relabeled_state(obs)[0]) >= self.landing_phase:
                self.stance_leg = swing  # impact: relabel (eq. 6); eq. (16) once it is over
                self.events.append((self.time, "landing"))
                self._stride_speed_sum, self._stride_samples = 0.0, 0
                self._impact_steps = 0
        q, qd = self.relabeled_state(obs)
        if self._impact_steps is not None:
            if self._impact_steps < self.impact_hold_steps:
                self._impact_steps += 1
                self.time += self.dt
                return self.ctrl_to_action(self.last_u)
            self._impact_steps = None
            self._begin_stance(q, self.stance_foot.base_velocity(q, qd))
        qd = self.stance_foot.base_velocity(q, qd)
        u = np.clip(self._stance_torque(q, qd), -self.torque_saturation, self.torque_saturation)
        self.time += self.dt
        u_model = u[SWAP_U] if self.stance_leg == 1 else u
        self.last_u = u_model
        return self.ctrl_to_action(u_model)

    def _stance_reference(self, s: float, delta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The running controller's constraint, extended past theta_s^- (a late impact): along
        h'(theta^-) for ``overrun`` of the phase, then held."""
        if s <= 1.0:
            return super()._stance_reference(s, delta)
        a = self.a_s
        _, db1, _ = bezier_eval(a["coeffs"], 1.0)
        hd = a["alpha"][:, -1] + db1 * (min(s, 1.0 + self.overrun) - 1.0)
        dhd = db1 / delta if s < 1.0 + self.overrun else np.zeros(4)
        return hd, dhd, np.zeros(4)


def walking_env(**kwargs: Any) -> RabbitRunEnv:
    """``RabbitRunEnv`` for walking: ``stopped_running_time=None`` (no flight phase to require)."""
    return RabbitRunEnv(**{"stopped_running_time": None, **kwargs})


def start_state(env: RabbitRunEnv, gait: Gait, seed: int | None, noise: float = 0.005) -> tuple[np.ndarray, np.ndarray]:
    """The gait's post-impact state (stance on leg 1, at the contact's static penetration), with
    uniform noise of ``noise`` (the env's ``reset_noise_scale``) on the joint angles and rates drawn
    from ``seed`` (none for ``seed=None``)."""
    rng = np.random.default_rng(seed)
    xs = gait.x_s_plus.copy()
    if seed is not None:
        xs[1:5] += rng.uniform(-noise, noise, 4)
        xs[6:10] += rng.uniform(-noise, noise, 4)
    return StanceFoot(env.model, mujoco.MjData(env.model)).state(xs, STATIC_PENETRATION)


def walk(seed: int | None = 0, duration: float = 60.0, skip: float = 2.0, **ctrl_kwargs: Any) -> dict[str, Any]:
    """Walk for ``duration`` s from the gait's post-impact state (``seed``: the start noise).

    Returns survival (s), whether it fell (and why), the mean speed (hip advance over time after
    the first ``skip`` s), the mean step time and step length (from the landings after ``skip``),
    the peak |torque|, the peak |y| of the knees and hips after the landing transients, and the mean
    forward creep of the stance foot over a stance (m; the soft contact's tangential compliance)."""
    env = walking_env()
    ctrl = RabbitHZDWalkingController(env.design_constants, **ctrl_kwargs)
    gait = ctrl.gaits[0]
    obs, info = env.reset(seed=seed, options={"command": gait.speed, "state": start_state(env, gait, seed)})
    ctrl.reset()
    n = int(round(duration / env.dt))
    t = np.zeros(n + 1)
    x = np.zeros(n + 1)
    x[0] = info["x_position"]
    landing_x, creep, peak_u, peak_y = [], [], 0.0, np.zeros(4)
    reason, k, start_x = None, 0, None
    for k in range(1, n + 1):
        n_events = len(ctrl.events)
        action = ctrl.act(obs)
        if len(ctrl.events) > n_events and start_x is not None:  # the stance foot's creep over the stance
            creep.append(info[f"foot_{2 - ctrl.stance_leg}_x"] - start_x)
        obs, _, terminated, _, info = env.step(action)
        t[k], x[k] = k * env.dt, info["x_position"]
        peak_u = max(peak_u, float(np.abs(ctrl.last_u).max()))
        if len(ctrl.events) > n_events:
            landing_x.append((t[k], info[f"foot_{ctrl.stance_leg + 1}_x"]))
            start_x = info[f"foot_{ctrl.stance_leg + 1}_x"]
        elif t[k] > skip and not ctrl.impact_in_progress:
            peak_y = np.maximum(peak_y, np.abs(ctrl.y))
        if terminated:
            reason = info.get("termination_reason", "terminated")
            break
    env.close()
    t, x = t[: k + 1], x[: k + 1]
    lt = np.array([p for p in landing_x if p[0] > skip]).reshape(-1, 2)
    after = t > skip
    speed = float((x[after][-1] - x[after][0]) / (t[after][-1] - t[after][0])) if after.sum() > 1 else float("nan")
    return {
        "seed": seed,
        "survival": float(t[-1]),
        "fell": reason is not None,
        "reason": reason,
        "mean_speed": speed,
        "steps": len(landing_x),
        "step_time": float(np.diff(lt[:, 0]).mean()) if len(lt) > 1 else float("nan"),
        "step_length": float(np.diff(lt[:, 1]).mean()) if len(lt) > 1 else float("nan"),
        "stance_foot_creep": float(np.mean(creep[1:])) if len(creep) > 1 else float("nan"),
        "peak_torque": peak_u,
        "peak_abs_y": peak_y.tolist(),
        "gait_speed": gait.speed,
    }


def mujoco_restricted_map(scales=(0.9, 1.1), n_steps: int = 6, seed: int | None = None) -> dict[str, Any]:
    """The restricted map measured on the MuJoCo closed loop (a check of the design model's):
    zeta^- = sigma^2 / 2 at the last control period before each detected impact (sigma about the
    stance foot, from the observation and the controller's model copy, the stance foot taken as
    still), on runs launched from the gait's post-impact state with its rates scaled by each of
    ``scales``; the slope is the fit of zeta_{k+1} on zeta_k over all pairs (as
    :func:`legged_envs.train.studies.rabbit.poincare.natural_restricted_map` does for running)."""
    env = walking_env()
    ctrl = RabbitHZDWalkingController(env.design_constants)
    gait = ctrl.gaits[0]
    z0: list[float] = []
    z1: list[float] = []
    for c in scales:
        q, qd = start_state(env, gait, seed)
        obs, _ = env.reset(options={"command": gait.speed, "state": (q, qd * c)})
        ctrl.reset()
        zetas: list[float] = []
        zeta_now = 0.0
        for _ in range(int(n_steps * 0.8 / env.dt)):
            n_events = len(ctrl.events)
            action = ctrl.act(obs)
            if len(ctrl.events) > n_events:
                zetas.append(zeta_now)
                if len(zetas) > n_steps:
                    break
            elif not ctrl.impact_in_progress:
                qs, qds = ctrl.relabeled_state(obs)
                qds = ctrl.stance_foot.base_velocity(qs, qds)
                ctrl.dyn.forward(qs, qds)
                zeta_now = 0.5 * ctrl.dyn.angular_momentum_about(ctrl.dyn.foot_pos(0), qds) ** 2
            obs, _, terminated, _, _ = env.step(action)
            if terminated:
                break
        z0 += zetas[:-1]
        z1 += zetas[1:]
    env.close()
    z, zn = np.array(z0), np.array(z1)
    slope, intercept = np.polyfit(z, zn, 1)
    return {"zeta": z, "zeta_next": zn, "slope": float(slope), "zeta_star": float(-intercept / (slope - 1.0))}


def step_speeds(scale: float, duration: float = 10.0) -> dict[str, Any]:
    """MuJoCo closed loop launched from the gait's post-impact state with its rates scaled by
    ``scale`` (no noise): whether it fell, the time of the first impact and the speed of each step
    (hip advance between impacts over their interval), to see the basin and the convergence."""
    env = walking_env()
    ctrl = RabbitHZDWalkingController(env.design_constants)
    q, qd = start_state(env, ctrl.gaits[0], None)
    obs, info = env.reset(options={"command": ctrl.gaits[0].speed, "state": (q, qd * scale)})
    ctrl.reset()
    landings, terminated = [], False
    for k in range(int(round(duration / env.dt))):
        n_events = len(ctrl.events)
        obs, _, terminated, _, info = env.step(ctrl.act(obs))
        if len(ctrl.events) > n_events:
            landings.append(((k + 1) * env.dt, info["x_position"]))
        if terminated:
            break
    env.close()
    lt = np.array(landings).reshape(-1, 2)
    speeds = np.diff(lt[:, 1]) / np.diff(lt[:, 0]) if len(lt) > 1 else np.zeros(0)
    return {
        "scale": scale,
        "fell": bool(terminated),
        "first_impact": float(lt[0, 0]) if len(lt) else None,
        "speeds": speeds,
    }
