"""Raibert's three-part controller for the planar one-leg hopper ([Raibert86], Sec. II).

The three parts, sequenced by a phase machine driven by the foot switch and the spring:

* **Hopping height** - the thrust actuator extends the leg during the second half of stance
  (after the spring stops compressing) to put back the energy lost in each hop; the extension
  is adapted once per hop from the measured apex height.
* **Body attitude** - during stance a hip-torque servo moves the body towards the desired
  inclination, eq. (1): ``tau = -k_p (phi - phi_d) - k_v dphi`` (sign: hip torque acts on the
  leg, its reaction on the body).
* **Forward speed** - during flight the foot is placed ahead of the hip by
  ``x_f = dx T_s / 2 + k_x (dx - dx_d)``, eq. (2), where ``dx T_s / 2`` is the neutral point
  (half the CG-print, with the measured duration of the last stance ``T_s``).

Three refinements, named here because they go beyond the paper's equations. ``paper=True``
is the paper's controller, eqs. (1)-(2) alone, for the paper's machine
(``RaibertHopperEnv(**PAPER_ENV_KWARGS)``, body centre of mass at the hip): it turns the three
refinements off and sets the gains of eqs. (1)-(2) chosen for that machine (:data:`PAPER`).

* The desired body inclination during stance leans with the leg,
  ``phi_d = phi_0 + c (phi + theta_hip)`` (``leg_angle_pitch_share = c``, 0.2). The leg is
  heavy here (1 kg, 1 kg m^2), so swinging it forward in flight pitches the body by reaction;
  leaning the body target with the leg anticipates that and keeps the attitude servo of
  eq. (1) from pushing the speed around. Raibert's simulations used the same device
  (body servoed towards half the leg angle).
* The neutral point is scaled, ``x_n = 0.85 dx T_s / 2`` (``neutral_point_scale``): in this
  model the centre of mass slows during stance, so the CG-print is shorter than ``dx T_s``
  and the neutral point it needs is a fraction of ``dx T_s / 2`` (measured below). The scale
  alone does not remove the steady speed error, and with the speed integral it changes the
  speed little; it shortens the error the integral has to make up.
* A slow integral of the error of the stride-average speed is added to the foot
  displacement of eq. (2). The paper itself notes that eq. (2) alone leaves a steady speed
  error ("known limitations of the velocity control algorithm"); the integral removes it.
  (The speeds with and without each: the rows "expert without ..." and "expert with
  neutral-point scale 1.0" of reports/paper_check.md, ``python -m
  legged_envs.train.studies.paper_check``; its stride column against [Raibert86] Fig. 5.)

On the paper's machine, eqs. (1)-(2) alone hop at every command and run at about half the
commanded speed (the rows "paper (eqs. 1-2), paper's machine" of reports/paper_check.md). Why
is measured in that report's section "Why eq. (2) alone runs at about half the command"
(``legged_envs.train.studies.neutral_point.hopper_neutral_point``): eq. (2)'s ``T_s`` and speed
estimate are right, but the neutral point this model needs is a fraction of ``dx T_s / 2`` (the
centre of mass slows in stance and passes over the foot before mid-stance), and the hip servo
lands the foot beyond eq. (2)'s target; eq. (2) settles where ``k_x (dx_d - dx)`` makes up for
both, and a ``k_x`` that closes the gap makes the stride unstable. That is what
``neutral_point_scale`` and the speed integral of the expert are for.
"""

from __future__ import annotations

import numpy as np

from legged_envs.baselines.base import Controller

FLIGHT, COMPRESSION, THRUST = "flight", "compression", "thrust"

#: the keyword values of ``paper=True``: the three refinements off, and the gains of eqs. (1)-(2)
#: for the paper's machine, whose body (centre of mass at the hip) does not topple about the hip:
#: a softer, well-damped attitude servo and a larger placement gain (the paper gives no values;
#: how these hop, and the expert's gains on that machine falling, is measured in
#: reports/paper_check.md, ``python -m legged_envs.train.studies.paper_check``)
PAPER = {
    "leg_angle_pitch_share": 0.0,
    "neutral_point_scale": 1.0,
    "speed_integral_gain": 0.0,
    "attitude_kp": 150.0,
    "attitude_kv": 80.0,
    "placement_gain": 0.08,
}


class RaibertHopperController(Controller):
    """Three-part hopping controller; acts on the observation of ``RaibertHopper-v0``.

    Memory: the phase, the duration of the last stance ``T_s``, the apex height of the
    last flight, the thrust extension adapted for hop height, and the speed-error integral.
    ``paper=True`` sets the keywords of :data:`PAPER` (the paper's controller), overriding them.
    """

    def __init__(
        self,
        design_constants,
        paper: bool = False,
        desired_apex_height: float = 1.20,
        desired_pitch: float = 0.0,
        attitude_kp: float = 200.0,
        attitude_kv: float = 20.0,
        leg_angle_pitch_share: float = 0.2,
        placement_gain: float = 0.05,
        neutral_point_scale: float = 0.85,
        speed_integral_gain: float = 0.02,
        hip_kp: float = 300.0,
        hip_kv: float = 25.0,
        initial_thrust: float = 0.12,
        height_gain: float = 1.0,
        height_integral_gain: float = 0.1,
        min_stance_time: float = 0.08,
    ):
        super().__init__(design_constants)
        c = self.constants
        self.paper = bool(paper)
        gains = {
            "attitude_kp": attitude_kp,
            "attitude_kv": attitude_kv,
            "leg_angle_pitch_share": leg_angle_pitch_share,
            "placement_gain": placement_gain,
            "neutral_point_scale": neutral_point_scale,
            "speed_integral_gain": speed_integral_gain,
        }
        if self.paper:
            gains.update(PAPER)
        self.desired_apex_height = float(desired_apex_height)
        self.desired_pitch = float(desired_pitch)
        self.attitude_kp, self.attitude_kv = float(gains["attitude_kp"]), float(gains["attitude_kv"])
        self.leg_angle_pitch_share = float(gains["leg_angle_pitch_share"])
        self.placement_gain = float(gains["placement_gain"])
        self.neutral_point_scale = float(gains["neutral_point_scale"])
        self.speed_integral_gain = float(gains["speed_integral_gain"])
        self.hip_kp, self.hip_kv = float(hip_kp), float(hip_kv)
        self.initial_thrust = float(initial_thrust)
        self.height_gain = float(height_gain)
        self.height_integral_gain = float(height_integral_gain)
        self.min_stance_time = float(min_stance_time)
        self._thrust_low, self._thrust_high = c["thrust_range"]
        self._hip_low, self._hip_high = c["hip_range"]
        # first guess of the stance time: half a period of the body bouncing on the spring
        self._stance_time_guess = float(np.pi * np.sqrt(c["total_mass"] / c["spring_stiffness"]))
        self.reset()

    def reset(self) -> None:
        # the robot starts standing: begin with a thrust so that it hops from rest
        self.phase = THRUST
        self.stance_time = self._stance_time_guess
        self._stance_clock = 0.0
        self._apex_height = None
        self._thrust = self.initial_thrust
        self._thrust_integral = self.initial_thrust
        self._speed_integral = 0.0
        self._stance_mean_speed = None
        self._spring_was_compressing = False
        self._flight_clock = 0.0
        self._flight_speed = 0.0
        self._speed_sum, self._stance_samples = 0.0, 0

    def compute_action(self, observation: np.ndarray) -> np.ndarray:
        o = self.checked_observation(observation)
        i = self.obs_index
        contact = o[i["foot_contact"]] > 0.5
        self._advance_phase(o, contact)

        pitch, pitch_rate = o[i["pitch"]], o[i["pitch_rate"]]
        hip, hip_rate = o[i["hip_angle"]], o[i["hip_rate"]]
        if self.phase == FLIGHT:
            # eq. (2): foot displacement ahead of the hip, from the neutral point dx*T_s/2
            # the centre of mass keeps its take-off velocity through flight (held estimate)
            speed, command = o[i["forward_velocity_estimate"]], o[i["command_forward_speed"]]
            # foot relative to the centre of mass (eq. 2), then to the hip
            foot_x = o[i["com_offset"]] + (
                self.neutral_point_scale * speed * self.stance_time / 2.0
                + self.placement_gain * (speed - command)
                + self._speed_integral
            )
            leg_length = o[i["leg_length"]]
            leg_angle = -np.arcsin(np.clip(foot_x / leg_length, -0.9, 0.9))  # foot forward: < 0
            hip_target = np.clip(leg_angle - pitch, self._hip_low, self._hip_high)
            # servo the leg's absolute angle: hip rate target cancels the body's rotation
            torque = -self.hip_kp * (hip - hip_target) - self.hip_kv * (hip_rate + pitch_rate)
            # shorten the leg while rising for swing clearance, lengthen it for landing
            thrust = self._thrust_low if o[i["vertical_velocity_estimate"]] > 0.0 else 0.0
            self._apex_height = max(self._apex_height or -np.inf, o[i["height_estimate"]])
        else:
            # eq. (1): attitude servo through the hip; the body feels the reaction -tau
            pitch_target = self.desired_pitch + self.leg_angle_pitch_share * (pitch + hip)
            torque = self.attitude_kp * (pitch - pitch_target) + self.attitude_kv * pitch_rate
            thrust = self._thrust if self.phase == THRUST else 0.0
        ctrl = np.array([torque, np.clip(thrust, self._thrust_low, self._thrust_high)])
        return self.ctrl_to_action(ctrl)

    def _advance_phase(self, o: np.ndarray, contact: bool) -> None:
        i = self.obs_index
        if self.phase == FLIGHT:
            if contact:  # touchdown: one stride done
                self.phase = COMPRESSION
                self._spring_was_compressing = False
                self._update_speed_integral(o)
                self._stance_clock = 0.0
                self._speed_sum, self._stance_samples = 0.0, 0
                self._adapt_thrust()
        else:
            self._stance_clock += self.dt
            # a contact shorter than min_stance_time is the foot chattering at touchdown
            if not contact and self._stance_clock >= self.min_stance_time:  # lift-off
                self.phase = FLIGHT
                self.stance_time = self._stance_clock
                self._stance_mean_speed = self._speed_sum / self._stance_samples
                self._flight_clock = 0.0
                self._apex_height = None
            else:
                self._speed_sum += o[i["forward_velocity_estimate"]]
                self._stance_samples += 1
        if self.phase == FLIGHT:
            self._flight_clock += self.dt
            self._flight_speed = o[i["forward_velocity_estimate"]]
        if self.phase == COMPRESSION:
            rate = o[i["spring_compression_rate"]]
            self._spring_was_compressing |= rate > 0.0
            if self._spring_was_compressing and rate < 0.0:
                self.phase = THRUST  # bottom of stance: the spring starts to lengthen

    def _update_speed_integral(self, o: np.ndarray) -> None:
        """Integrate the error of the stride-average speed (stance mean and flight speed,
        weighted by their durations): the mean progress that the command asks for."""
        i = self.obs_index
        if self._stance_mean_speed is None:
            return
        stride = self.stance_time + self._flight_clock
        mean_speed = (self._stance_mean_speed * self.stance_time + self._flight_speed * self._flight_clock) / stride
        error = mean_speed - o[i["command_forward_speed"]]
        self._speed_integral = float(np.clip(self._speed_integral + self.speed_integral_gain * error, -0.15, 0.15))

    def _adapt_thrust(self) -> None:
        """Hopping height: adjust the stance thrust from the last apex height (once per hop)."""
        if self._apex_height is None:
            return
        error = self.desired_apex_height - self._apex_height
        self._thrust_integral = float(
            np.clip(self._thrust_integral + self.height_integral_gain * error, 0.0, self._thrust_high)
        )
        self._thrust = float(np.clip(self._thrust_integral + self.height_gain * error, 0.0, self._thrust_high))
