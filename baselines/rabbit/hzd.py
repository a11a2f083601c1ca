"""HZD running controller for RABBIT ([Morris06], Sec. 3), the expert of ``RabbitRun-v0``.

Equation numbers refer to [Morris06] (Morris, Westervelt, Chevallereau, Buche, Grizzle,
"Achieving Bipedal Running with RABBIT: Six Steps toward Infinity", 2006).

Coordinates, relabeling and theta_s: :mod:`legged_envs.baselines.rabbit.dynamics`.

* **Stance** (Sec. 3.3): virtual constraints ``y = q_b - h_{d,s}[a_s](theta_s(q))`` (eq. 10a) with
  ``theta_s = pitch + hip_st + knee_st / 2``, the absolute angle of the line from the stance foot
  to the hip (femur and tibia are equally long), monotonic over stance. ``h_{d,s}`` is a Bézier
  polynomial in ``s = (theta_s - theta_s^+) / (theta_s^- - theta_s^+)`` whose control points
  alpha_0..alpha_M fix the boundary values of eq. (12): ``h(theta^+) = a_{s,0} = alpha_0``,
  ``h'(theta^+) = a_{s,1} = M (alpha_1 - alpha_0) / Delta``, ``h'(theta^-) = a_{s,M-1} =
  M (alpha_M - alpha_{M-1}) / Delta``, ``h(theta^-) = a_{s,M} = alpha_M``.
  The outputs are zeroed by input-output linearization on the model's dynamics
  (``mj_fullM``/``qfrc_bias`` of the controller's own copy of the MuJoCo model, the stance foot
  held as a holonomic constraint), ``y'' = v`` with a high-gain PD or the finite-time
  controller of Bhat and Bernstein ([Morris06] ref. [1]; the paper's choice, ``stance_control=
  "finite_time"``). Takeoff is the control decision ``theta_s = theta_s^-`` (Sec. 3.6).
* **Flight** (Sec. 3.4): time-scaled virtual constraints (eqs. 10b, 14, 15),
  ``theta_f = t_f / T_f``, with the flight time ``T_f`` estimated at takeoff by eq. (17) from the
  centre of mass height and vertical velocity at takeoff and the design landing height
  ``y_{cm,f}^{-*}``; input-output linearization of the free-flight dynamics, ``y'' = v`` with a
  PD (exponential convergence, as Sec. 3.4 asks).
* **Takeoff update** (eq. 17, Sec. 3.6): ``a_f`` is set at takeoff, every control point at its
  design value (a_{f,0}^*, a_{f,1}^* of eq. (22), ...) and T_f from the measured centre of mass
  state; with ``takeoff_state_update`` (an addition, on in the expert) the first two continue the
  measured joint positions and velocities instead (on the periodic orbit the two coincide).
* **Landing update** (eq. 16, Sec. 3.5): at touchdown of the swing foot the legs are
  relabeled (eq. 6) and ``a_{s,0} = q_b^+``, ``theta_s^+ = theta_s(q^+)`` (the measured
  post-impact configuration), the remaining coefficients at their design values, so that the
  stance constraints hold at the start of stance.

Additions to the paper's controller, documented where they act (``paper=True`` turns every one
off, :data:`PAPER_OFF`: the paper's controller as written; :data:`ADDITIONS` names them). What
each does is measured by ``python -m legged_envs.train.studies.rabbit.attribution`` and ``python -m
legged_envs.train.studies.rabbit.evaluate --without NAME`` (``reports/rabbit/closed_loop.md``, "Each addition"):
at 0.58 m/s (61 steps, seeds 0-2) the paper's controller stops running in 3 of 3 runs, 0.09-0.12
m/s slow, within 30-38 steps; none of the six transition and tracking additions alone holds more
than 1 of 3 runs, all six together hold 2 of 3 (+0.023, +0.062 m/s), and only with the speed
regulator as well (the expert) do 3 of 3 run, within 0.002 m/s. Taken off the expert one at a
time, each of the six leaves 3 of 3 runs within 0.007 m/s, and shows in the Sec. 4.4 columns:
without the impact hold the peak friction ratio reaches 0.85 (limit 0.7) and the joint speed 5.5
rad/s, without the flight overrun the friction ratio 1.0, without the landing velocity update the
time at the saturation doubles (2.1 %), without the saturation the torque peaks at 117 N m; the
takeoff state update and the PD stance law change none of them there. Without the speed
regulator 2 of 3 run.

* the (soft, ~2 ms) impact is sampled after it is over: for ``impact_hold_steps`` control
  periods after touchdown (default 1) the last flight torque is held, then eq. (16) is applied
  to the measured post-impact state;
* ``landing_velocity_update`` (default on): a_{s,1} is matched to the measured post-impact
  velocity as well, so that ydot = 0 at the start of stance (eq. 16 keeps a_{s,1}^*);
* ``flight_overrun`` (default on): past the planned flight time the flight constraints continue
  along the landing direction (off: theta_f stops at 1 and h_{d,f}(1) is held);
* ``takeoff_state_update`` (default on): a_{f,0}, a_{f,1} from the measured takeoff state, so
  that y = ydot = 0 at the start of flight (eq. 17 sets them to a_{f,0}^*, a_{f,1}^*);
* a stride-to-stride speed regulator (``speed_gain``, ``speed_integral_gain``): foot placement,
  the landing hip moved forward in proportion to the last stride's speed excess over the gait's
  speed, plus the sum of the past excesses, kept for each shipped gait. The 0.58 m/s gait is
  neutral on its own design model (restricted Poincaré slope 1.005 with the paper's updates,
  :mod:`legged_envs.train.studies.rabbit.design_poincare`); the paper's controller on MuJoCo has slope 1.105
  there, the expert with the regulator 0.80 (:mod:`legged_envs.train.studies.rabbit.poincare`). The sum removes
  the steady speed error that the proportional term alone left (+0.024 m/s on the 1.0 m/s gait
  of the 12 kg family, measured at the former 0.05 ms step, commit 5a7ea28);
* a gait schedule for speed changes (``gait_window``): the next stride's gait is never more
  than ``gait_window`` m/s slower than the stride just run, so a slow-down passes through the
  gaits in between while the regulator brings the speed down (:meth:`_pick_gait`; measured:
  ``python -m legged_envs.train.studies.rabbit.transitions``);
* ``torque_saturation`` (default 100 N m, the design limit of Sec. 4.4; the actuators take
  150 N m): the commanded torque is clipped there (the expert at 0.58 m/s: 0.9-1.0 % of the
  control periods).

The controller reads only the observation (joint encoders, torso angle and rate, foot contact
switches, command, and the on-board estimate of the hip's forward velocity, for the speed
regulator). Its model copy (compiled from the environment's XML with the same keywords)
supplies the mass matrix, bias forces and kinematics; base velocities are not read: in stance
they follow from the fixed stance foot, in flight they do not enter the joint dynamics
(Galilean invariance).

**Measured** at the 0.2 ms physics step (``python -m legged_envs.train.studies.rabbit.evaluate --seeds 0 1 2 --steps
61``, every shipped gait of the 12 kg family, ``reports/rabbit/closed_loop.md``): no falls (33 of
33 runs); average speed within 0.0058 m/s of the command; flight 27-41 % of the stride; the Sec.
4.4 quantities of the running robot are tabled next to their limits (the landing approach reaches
46.0 deg against 45 deg, joint speeds 5.05 rad/s against 5 rad/s, and 6.9 rad/s on the 1.3-1.5 m/s
gaits designed with that limit relaxed); the 17 kg family (``--torso-mass 17 --seeds 0``): no
falls, within 0.0118 m/s. Changing speed (``python -m legged_envs.train.studies.rabbit.transitions``,
``reports/rabbit/transitions.md``: 48 of 48 runs with the command resampled clean, every step
between two shipped speeds settled) was measured at the former 0.05 ms step and is not rerun.
``paper=True`` and each addition: ``reports/rabbit/closed_loop.md``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from legged_envs.baselines.base import Controller
from legged_envs.baselines.rabbit.bezier import bezier_coefficients, bezier_eval
from legged_envs.baselines.rabbit.dynamics import C_THETA, SWAP_Q, SWAP_U, RabbitDynamics
from legged_envs.baselines.rabbit.gaits import Gait, interpolate_gait, load_gaits, model_key
from legged_envs.rabbit_run import StanceFoot

#: the keyword values of the paper's controller as written (``paper=True``): every addition off
#: (no impact hold, eq. (16) as written, theta_f ending at 1, eq. (17) as written, no speed
#: regulator, the actuators' torque limit, no gait schedule) and the finite-time stance law of Sec. 3.3
PAPER_OFF: dict[str, Any] = {
    "stance_control": "finite_time",
    "impact_hold_steps": 0,
    "landing_velocity_update": False,
    "flight_overrun": False,
    "takeoff_state_update": False,
    "speed_gain": 0.0,
    "speed_integral_gain": 0.0,
    "torque_saturation": None,
    "gait_window": None,
}

#: the additions to [Morris06] by name, each with the keyword values that turn it on (the
#: expert's defaults); ``with_additions`` / ``without_additions`` of the controller and
#: ``python -m legged_envs.train.studies.rabbit.evaluate --paper --with NAME`` / ``--without NAME`` take these names
ADDITIONS: dict[str, dict[str, Any]] = {
    "impact_hold": {"impact_hold_steps": 1},
    "landing_velocity_update": {"landing_velocity_update": True},
    "flight_overrun": {"flight_overrun": True},
    "torque_saturation": {"torque_saturation": 100.0},
    "stance_pd": {"stance_control": "pd"},
    "takeoff_state_update": {"takeoff_state_update": True},
    "speed_regulator": {"speed_gain": 0.15, "speed_integral_gain": 0.01},
    "gait_schedule": {"gait_window": 0.15},
}


def _addition_names(names: Any, keyword: str) -> tuple[str, ...]:
    names = (names,) if isinstance(names, str) else tuple(names or ())
    unknown = [n for n in names if n not in ADDITIONS]
    if unknown:
        raise ValueError(f"{keyword}: unknown addition(s) {unknown}; known: {sorted(ADDITIONS)}")
    return names


def output_feedback(y, dy, eps: float, kind: str = "pd", alpha: float = 0.9) -> np.ndarray:
    """v for y'' = v: high-gain PD (Kp = 1/eps^2, Kd = 2/eps, ``kind="pd"``) or the finite-time
    controller psi_alpha of Bhat and Bernstein ([Morris06] ref. [1], ``kind="finite_time"``), scaled by
    eps as in Westervelt et al."""
    if kind == "pd":
        return -y / eps**2 - 2.0 * dy / eps
    x1, x2 = y, eps * dy
    phi = x1 + np.sign(x2) * np.abs(x2) ** (2 - alpha) / (2 - alpha)
    psi = -np.sign(x2) * np.abs(x2) ** alpha - np.sign(phi) * np.abs(phi) ** (alpha / (2 - alpha))
    return psi / eps**2


class RabbitHZDController(Controller):
    """The HZD running controller of [Morris06] (Sec. 3) for ``RabbitRunEnv``.

    Public state for tests and plots: ``phase`` ("stance" or "flight"), ``stance_leg`` (0 for
    leg 1, 1 for leg 2), ``y`` and ``dy`` (the virtual-constraint output of the last step),
    ``theta`` (theta_s in stance, theta_f in flight), ``theta_minus`` (theta_s^- of the current
    or last stance), ``gait`` (the gait in use), ``events`` (list of (time, event) with event in
    "takeoff", "landing"), ``dyn`` (the model copy) and ``stance_foot`` (the stance-state helper on
    it). :meth:`start_stance` restarts the controller in stance from a given configuration and
    :meth:`relabeled_state` reads an observation in stance coordinates (both for the Poincaré
    analysis, :mod:`legged_envs.train.studies.rabbit.poincare`).

    ``paper=True``: the controller of [Morris06] as written, the values of :data:`PAPER_OFF`
    replacing those of the keywords they name (every addition of the module docstring off).
    ``with_additions``: names of :data:`ADDITIONS` turned on after that (``paper=True,
    with_additions=("impact_hold",)``: the paper's controller plus the impact hold);
    ``without_additions``: names turned off (their :data:`PAPER_OFF` values) after both.
    """

    def __init__(
        self,
        design_constants: dict[str, Any],
        gaits: list[Gait] | None = None,
        *,
        paper: bool = False,
        eps_stance: float = 0.04,
        eps_flight: float = 0.04,
        stance_control: str = "pd",
        finite_time_alpha: float = 0.9,
        gait_file: str | None = None,
        impact_hold_steps: int = 1,
        landing_velocity_update: bool = True,
        flight_overrun: bool = True,
        speed_gain: float = 0.15,
        speed_integral_gain: float = 0.01,
        integral_band: float = 0.05,
        max_speed_bias: float = 0.15,
        torque_saturation: float | None = 100.0,
        gait_window: float | None = 0.15,
        takeoff_state_update: bool = True,
        with_additions: Any = (),
        without_additions: Any = (),
    ):
        super().__init__(design_constants)
        self.paper = bool(paper)
        self.with_additions = _addition_names(with_additions, "with_additions")
        self.without_additions = _addition_names(without_additions, "without_additions")
        additions = {
            "stance_control": stance_control,
            "impact_hold_steps": impact_hold_steps,
            "landing_velocity_update": landing_velocity_update,
            "flight_overrun": flight_overrun,
            "speed_gain": speed_gain,
            "speed_integral_gain": speed_integral_gain,
            "torque_saturation": torque_saturation,
            "gait_window": gait_window,
            "takeoff_state_update": takeoff_state_update,
        }
        additions = self._resolve_additions(additions)
        c = self.constants
        self.dyn = RabbitDynamics(
            c["model_path"], c.get("torso_mass", 12.0), c.get("rotor_inertia", True), c.get("joint_friction", False)
        )
        self.stance_foot = StanceFoot(self.dyn.model, self.dyn.data)
        self.gaits = gaits if gaits is not None else load_gaits(gait_file, model_key(c))
        self._set_gains(additions, eps_stance, eps_flight, finite_time_alpha, integral_band, max_speed_bias)
        self._set_torque_saturation(additions["torque_saturation"])
        ix = self.obs_index
        self._i_posture = ix.span("pitch", "knee_2")
        self._i_rates = ix.span("pitch_rate", "knee_2_rate")
        self._i_hip_height = ix["hip_height"]
        self._i_hip_forward_velocity = ix["hip_forward_velocity"]
        self._i_contact = ix.span("foot_1_contact", "foot_2_contact")
        self._i_command = ix["command_forward_speed"]
        self.reset()

    def _resolve_additions(self, additions: dict[str, Any]) -> dict[str, Any]:
        """The keywords of the additions after ``paper``, ``with_additions`` and
        ``without_additions``, checked."""
        additions = dict(additions)
        if self.paper:  # the paper's values replace those of the keywords
            additions.update(PAPER_OFF)
        for name in self.with_additions:
            additions.update(ADDITIONS[name])
        for name in self.without_additions:
            additions.update({k: PAPER_OFF[k] for k in ADDITIONS[name]})
        stance_control, impact_hold_steps = additions["stance_control"], additions["impact_hold_steps"]
        if stance_control not in ("pd", "finite_time"):
            raise ValueError(f"stance_control must be 'pd' or 'finite_time'; got {stance_control!r}")
        if not (isinstance(impact_hold_steps, int | np.integer) and impact_hold_steps >= 0):
            raise ValueError(
                f"impact_hold_steps must be a whole number of control periods >= 0; got {impact_hold_steps!r}"
            )
        return additions

    def _set_gains(self, additions, eps_stance, eps_flight, finite_time_alpha, integral_band, max_speed_bias) -> None:
        """The output controllers' and the speed servo's gains, and the gait window, checked."""
        gait_window = additions["gait_window"]
        self.eps_stance = float(eps_stance)
        self.eps_flight = float(eps_flight)
        self.stance_control = additions["stance_control"]
        self.alpha_ft = float(finite_time_alpha)
        self.impact_hold_steps = int(additions["impact_hold_steps"])
        self.landing_velocity_update = bool(additions["landing_velocity_update"])
        self.flight_overrun = bool(additions["flight_overrun"])
        self.takeoff_state_update = bool(additions["takeoff_state_update"])
        self.speed_gain = float(additions["speed_gain"])
        self.speed_integral_gain = float(additions["speed_integral_gain"])
        self.integral_band = float(integral_band)
        if not self.speed_integral_gain >= 0.0:
            raise ValueError(f"speed_integral_gain must be >= 0 rad per m/s; got {additions['speed_integral_gain']!r}")
        if not self.integral_band > 0.0:
            raise ValueError(f"integral_band must be a positive number of m/s; got {integral_band!r}")
        self.max_speed_bias = float(max_speed_bias)
        if gait_window is not None and not gait_window > 0:
            raise ValueError(f"gait_window must be a positive number of m/s or None; got {gait_window!r}")
        self.gait_window = None if gait_window is None else float(gait_window)

    def _set_torque_saturation(self, torque_saturation: float | None) -> None:
        self.torque_limit = float(self.constants["torque_limit"])
        # the gaits are designed under 100 N m (Sec. 4.4) while the actuators take 150 N m; the
        # landing transient (soft impact, leg exchange) can ask for more than the design limit
        # for a few milliseconds, so the command is saturated there (None: actuator limit only)
        self.torque_saturation = self.torque_limit if torque_saturation is None else float(torque_saturation)
        if not 0.0 < self.torque_saturation <= self.torque_limit:
            raise ValueError(
                f"torque_saturation must lie in (0, {self.torque_limit}] N m (the actuator limit); "
                f"got {torque_saturation!r}"
            )

    def reset(self) -> None:
        self.phase = "stance"
        self.stance_leg = 0
        self.time = 0.0
        self.gait: Gait | None = None
        self.a_s: dict[str, Any] | None = None
        self.a_f: dict[str, Any] | None = None
        self.y = np.zeros(4)
        self.dy = np.zeros(4)
        self.theta = 0.0
        self.events: list[tuple[float, str]] = []
        self.last_u = np.zeros(4)
        self.t_flight = 0.0
        self._impact_steps: int | None = None
        self.speed_bias = 0.0
        self._gait_speeds = np.array([g.speed for g in self.gaits])
        self.speed_integral = np.zeros(len(self.gaits))  # per shipped gait (rad)
        self._scheduled = False
        self._stride_speed_sum = 0.0
        self._stride_samples = 0

    # ---------------------------------------------------------- observation helpers
    def relabeled_state(self, obs: np.ndarray, stance_leg: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of an observation in relabeled model coordinates (eq. 6): the leg
        ``stance_leg`` (default: the current stance leg; 0 for leg 1) becomes leg 1 of the copy.

        Base x is set to 0 and z to the measured hip height; base velocities are filled in
        by the caller (stance) or set to 0 (flight)."""
        q = np.zeros(7)
        qd = np.zeros(7)
        q[1] = obs[self._i_hip_height]
        q[2:7] = obs[self._i_posture]
        qd[2:7] = obs[self._i_rates]
        if (self.stance_leg if stance_leg is None else stance_leg) == 1:
            q = q[SWAP_Q]
            qd = qd[SWAP_Q]
        return q, qd

    @property
    def impact_in_progress(self) -> bool:
        """Whether the last action held the flight torque through a landing impact."""
        return self._impact_steps is not None

    @property
    def theta_minus(self) -> float:
        """theta_s^- of the current (or the last) stance: the takeoff decision of Sec. 3.6."""
        if self.a_s is None:
            raise RuntimeError("no stance has begun since reset(); call act() or start_stance() first")
        return float(self.a_s["theta_minus"])

    def start_stance(self, q: np.ndarray, gait: Gait, take_off: bool = False) -> None:
        """Forget the episode and begin a stance on leg 1 at the configuration ``q`` (model
        coordinates) with ``gait``: the landing update of eq. (16) from ``q``.

        ``take_off``: make the takeoff decision at the next :meth:`act` (theta_s^- just below
        theta_s(q)): the controller restarted on the Poincaré section at takeoff (Sec. 3.8)."""
        self.reset()
        self.gait = gait
        self._begin_stance(q)
        if take_off:
            self.a_s["theta_minus"] = float(C_THETA @ q) - 1e-9

    # --------------------------------------------------------------- transitions
    def _begin_stance(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Landing update w_f^s, eq. (16): a_{s,0} = q_b^+, theta^+ = theta_s(q^+).

        With ``landing_velocity_update`` (and ``qd`` given) a_{s,1} is also matched to the
        measured post-impact velocity, a_{s,1} = qdot_b^+ / thetadot^+, so that ydot = 0 at
        the start of stance too (eq. 16 keeps a_{s,1} = a_{s,1}^*; on the periodic orbit of
        the rigid model the two coincide)."""
        g = self.gait
        th_plus = float(C_THETA @ q)
        th_minus = g.theta_minus
        if th_minus - th_plus < 0.05:  # degenerate landing far behind: keep a usable stance
            th_plus = th_minus - 0.05
        m = g.alpha_s.shape[1] - 1
        alpha = g.alpha_s.copy()
        alpha[:, 0] = q[3:7]
        a_s1 = g.a_s1
        if qd is not None and self.landing_velocity_update:
            th_dot = float(C_THETA @ qd)
            if th_dot > 0.2:
                a_s1 = qd[3:7] / th_dot
        alpha[:, 1] = alpha[:, 0] + a_s1 * (th_minus - th_plus) / m
        self.a_s = {
            "alpha": alpha,
            "coeffs": bezier_coefficients(alpha),
            "theta_plus": th_plus,
            "theta_minus": th_minus,
        }
        self.phase = "stance"

    def _begin_flight(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Takeoff update w_s^f, eq. (17): T_f from the CoM state at takeoff; a_f at its design
        values (eq. 22), or with ``takeoff_state_update`` a_{f,0}, a_{f,1} continuing the measured
        joint positions and velocities (ydot = 0 at the start of flight)."""
        g = self.gait
        self.dyn.set_position(q)
        foot = self.dyn.foot_pos(0)
        y_cm = self.dyn.com()[1] - foot[1]  # CoM height above the stance foot's centre
        dy_cm = float((self.dyn.com_jac() @ qd)[1])
        grav = self.dyn.gravity
        disc = dy_cm**2 - 2 * grav * (g.y_cm_minus - y_cm)
        t_f = (dy_cm + np.sqrt(max(disc, 0.0))) / grav
        t_f = float(max(t_f, 0.04))
        m = g.alpha_f.shape[1] - 1
        alpha = g.alpha_f.copy()
        if self.takeoff_state_update:
            alpha[:, 0] = q[3:7]
            alpha[:, 1] = q[3:7] + qd[3:7] * t_f / m
        alpha[2, -2:] -= self.speed_bias  # landing hip further forward when running too fast
        self.a_f = {"alpha": alpha, "coeffs": bezier_coefficients(alpha), "T_f": t_f}
        self.t_flight = 0.0
        self.phase = "flight"

    def _stride_speed(self) -> float | None:
        """The last stride's speed: the hip's forward velocity (observation) averaged over it."""
        return self._stride_speed_sum / self._stride_samples if self._stride_samples >= 10 else None

    def _pick_gait(self, command: float) -> None:
        """Gait for the next stride: the shipped family interpolated at the command (the gait
        schedule of the transitions between gaits, an addition to the paper's controller): with
        ``gait_window``, never more than ``gait_window`` m/s below the last stride's speed.

        A gait's stance constraints act from the post-impact state of the stride before; a gait
        much slower than the robot runs asks the torso (unactuated) to turn back further than the
        saturated torque can in one stance, the outputs are not zeroed by takeoff, and the robot
        lands short and falls or stops (measured, ``python -m legged_envs.train.studies.rabbit.transitions``).
        Slowing down therefore passes through the gaits in between, one stride after the other,
        while the speed regulator (:meth:`_stride_speed_update`) brings the speed to each;
        speeding up needs no such schedule (every step up measured converges)."""
        target = float(command)
        v_stride = self._stride_speed()
        if self.gait_window is not None and v_stride is not None:
            target = max(target, v_stride - self.gait_window)
        self._scheduled = target != float(command)
        self.gait = interpolate_gait(self.gaits, target)

    def _gait_weights(self, speed: float) -> np.ndarray:
        """Weights of the shipped gaits in the gait interpolated at ``speed`` (as
        :func:`~legged_envs.baselines.rabbit.gaits.interpolate_gait`: linear between the two nearest, the
        end gait beyond the family)."""
        eye = np.eye(len(self._gait_speeds))
        return np.array([np.interp(speed, self._gait_speeds, row) for row in eye])

    def _stride_speed_update(self) -> None:
        """Stride-to-stride speed correction (an addition to the paper's controller): the
        landing posture of the next flight (the swing hip's final Bézier points, a_{f,M-1},
        a_{f,M}) is moved forward by ``speed_gain`` rad per m/s of the last stride's speed
        excess e over the speed of the gait now in use (hip velocity averaged over the stride),
        plus an integral term, the whole bounded by ``max_speed_bias`` rad: foot placement as
        in Raibert's speed control.

        The integral term removes the steady-state error of the proportional term (each gait's
        MuJoCo orbit runs a little off its design speed; 1.0 m/s, 12 kg: +0.024 m/s on the
        proportional term alone). It is kept for each shipped gait (``speed_integral``, rad)
        and read and updated with the interpolation weights of the gait in use
        (:meth:`_gait_weights`), ``+= speed_integral_gain * e * w`` per stride, so that a gait
        left and taken again keeps its correction. It integrates only at the command's own
        gait (not while the gait schedule holds a slower one) and only for |e| <=
        ``integral_band`` m/s (no wind-up during speed changes), each entry within
        [0, ``max_speed_bias``]: one-sided, it only slows a gait that runs fast (the landing
        hip further forward). Measured on the 17 kg 1.5 m/s gait, which runs 0.008-0.010 m/s
        slow on the proportional term and has the least torque margin of the family: a
        two-sided integral sped it up to -0.004 m/s but raised its share of control periods at
        the torque saturation from 0.29-0.30 to 0.34-0.36 and its peak friction ratio from
        0.60-0.63 to 0.67-0.79 (limit 0.7; seeds 0-2, 61 steps); the slow errors of the family
        are all within 0.010 m/s. The gain: with the proportional term alone the stride-to-stride
        slope of the speed is about 0.78 and without it about 0.99 (measured at the former 0.05 ms
        step, ``git show a15fe94:reports/rabbit/closed_loop.md``, Poincaré; at 0.2 ms, 0.58 m/s:
        0.80 for the expert, 1.105 for the paper's controller, ``reports/rabbit/closed_loop.md``),
        so the speed moves about 1.4 m/s per rad of placement;
        0.01 rad per m/s per stride then puts the two closed-loop poles near 0.89, about
        critically damped (measured: 0.05 sets a growing oscillation of period ~10 strides at
        0.58 m/s, 0.02 a slow wander of +-0.02 m/s at 1.0 m/s). ``speed_integral_gain=0``:
        proportional only."""
        v_stride = self._stride_speed()
        if v_stride is not None:
            error = v_stride - self.gait.speed
            lim = self.max_speed_bias
            w = self._gait_weights(self.gait.speed)
            if self.speed_integral_gain and not self._scheduled and abs(error) <= self.integral_band:
                self.speed_integral = np.clip(self.speed_integral + self.speed_integral_gain * error * w, 0.0, lim)
            self.speed_bias = float(np.clip(self.speed_gain * error + w @ self.speed_integral, -lim, lim))
        self._stride_speed_sum = 0.0
        self._stride_samples = 0

    # ----------------------------------------------------------------------- act
    def compute_action(self, observation: np.ndarray) -> np.ndarray:
        obs = self.checked_observation(observation)
        contact = obs[self._i_contact] > 0.5
        command = float(obs[self._i_command])
        self._stride_speed_sum += float(obs[self._i_hip_forward_velocity])  # the on-board estimate
        self._stride_samples += 1
        if self.gait is None:  # first call of an episode: start in stance on the loaded foot
            self.stance_leg = 0 if contact[0] or not contact[1] else 1
            self._pick_gait(command)
            q, _ = self.relabeled_state(obs)
            self._begin_stance(q)
        if self.phase == "flight":
            swing = 1 - self.stance_leg
            if contact[swing] and self.t_flight > 0.01:
                # landing: relabel (eq. 6); the stance parameters are updated (eq. 16) once the
                # (soft, few-millisecond) impact is over, from the post-impact configuration
                self.stance_leg = swing
                self.events.append((self.time, "landing"))
                self._pick_gait(command)
                self._stride_speed_update()
                self.phase = "stance"
                self._impact_steps = 0
        q, qd = self.relabeled_state(obs)
        if self._impact_steps is not None:
            # impact in progress: the rigid model treats it as instantaneous; hold the last
            # torque for impact_hold_steps control periods, then apply eq. (16)
            if self._impact_steps < self.impact_hold_steps:
                self._impact_steps += 1
                self.time += self.dt
                return self.ctrl_to_action(self.last_u)
            self._impact_steps = None
            self._begin_stance(q, self.stance_foot.base_velocity(q, qd))
        if self.phase == "stance":
            qd = self.stance_foot.base_velocity(q, qd)
            th = float(C_THETA @ q)
            if th >= self.a_s["theta_minus"]:
                self.events.append((self.time, "takeoff"))
                self._begin_flight(q, qd)
        if self.phase == "stance":
            u = self._stance_torque(q, qd)
        else:
            u = self._flight_torque(q, qd)
        self.time += self.dt
        if self.phase == "flight":
            self.t_flight += self.dt
        u = np.clip(u, -self.torque_saturation, self.torque_saturation)
        u_model = u[SWAP_U] if self.stance_leg == 1 else u
        self.last_u = u_model
        return self.ctrl_to_action(u_model)

    def _stance_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The stance law: the output y = q_b - h_d(theta) (eq. 11) driven to zero (eq. 13)
        through the stance dynamics, the constraint at the phase :meth:`_stance_reference` gives."""
        a = self.a_s
        th = float(C_THETA @ q)
        th_dot = float(C_THETA @ qd)
        delta = a["theta_minus"] - a["theta_plus"]
        hd, dhd, ddhd = self._stance_reference((th - a["theta_plus"]) / delta, delta)
        self.y = q[3:7] - hd
        self.dy = qd[3:7] - dhd * th_dot
        self.theta = th
        v = output_feedback(self.y, self.dy, self.eps_stance, self.stance_control, self.alpha_ft)
        _, u, _ = self.dyn.stance_solve(q, qd, v, hd, dhd, ddhd)
        return u

    def _stance_reference(self, s: float, delta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """h_d and its first two derivatives in theta at the stance phase ``s``, held at the ends
        of [0, 1] (``delta``: theta_s^- - theta_s^+)."""
        b, db, ddb = bezier_eval(self.a_s["coeffs"], min(max(s, 0.0), 1.0))
        return b, db / delta, ddb / delta**2

    def _flight_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        a = self.a_f
        t_f = a["T_f"]
        s = self.t_flight / t_f
        if s < 1.0:
            b, db, ddb = bezier_eval(a["coeffs"], s)
            hd, dhd, ddhd = b, db / t_f, ddb / t_f**2
        elif not self.flight_overrun:  # theta_f = t_f / T_f ends at 1 (eq. 15): hold h_{d,f}(1)
            hd, dhd, ddhd = a["alpha"][:, -1], np.zeros(4), np.zeros(4)
        else:
            # past the planned landing (the ground is not there yet): continue along the
            # landing direction at the landing rate h'(1), so that the foot keeps approaching
            # the ground as designed, for at most 0.25 T_f, then hold
            _, db1, _ = bezier_eval(a["coeffs"], 1.0)
            s_ext = min(s, 1.25)
            hd = a["alpha"][:, -1] + db1 * (s_ext - 1.0)
            dhd = db1 / t_f if s < 1.25 else np.zeros(4)
            ddhd = np.zeros(4)
        qd = qd.copy()
        qd[0:2] = 0.0  # base velocity does not enter the joint dynamics
        self.y = q[3:7] - hd
        self.dy = qd[3:7] - dhd
        self.theta = min(s, 1.0)
        v = output_feedback(self.y, self.dy, self.eps_flight)  # exponential in flight (Sec. 3.4)
        _, u = self.dyn.flight_solve(q, qd, ddhd + v)
        return u
