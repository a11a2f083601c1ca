"""The parameters of the virtual-leg controller of [Raibert86]: a frozen dataclass and its presets.

:class:`Parameters` holds every figure the controller reads: the gains and set points of
[Raibert86] Sec. V (eqs. (3)-(10), Table I's triggers and the leg-length schedule ``L1 < L2 <
L3``), the additions the suite's expert makes to the paper, and the heading estimate's settings.
A controller's parameters are fixed when it is built (:func:`resolve`): the preset of its gait
(:data:`PRESETS`: ``trot``, ``pace``, ``bound``), the keywords given, and with ``paper=True`` the
values of :data:`PAPER_OFF` on top (:func:`paper`: the paper's controller, every addition off).

The additions (what each is; where it acts is in the part's module; the measurements that chose
them are in ``reports/quadruped/virtual_leg_history.md``):

* the trot's, on for every gait: the heading servo (``k_p_yaw``, ``k_v_yaw``,
  :mod:`~legged_envs.baselines.quadruped.support_servo`), the turning feed-forward (``turn_feedforward``) and
  the speed integral (``k_i``, ``integral_band``, ``max_offset``) of the foot placement
  (:mod:`~legged_envs.baselines.quadruped.foot_placement`), the start-up hold (``start_up_time``) and the
  state time-outs (``loading_timeout``, ``compression_timeout``) of Table I
  (:mod:`~legged_envs.baselines.quadruped.table_one`);
* the pace's (:data:`GAIT_DEFAULTS` ``["pace"]``): ``start_up_both_pairs``, ``servo_whole_stance``,
  ``command_slew``, ``roll_gain_scale``, ``stride_integral``, ``thrust_velocity`` (and, off by
  default, ``stride_velocity``);
* the bound's (:data:`GAIT_DEFAULTS` ``["bound"]``): ``pitch_rhythm``, ``pitch_torque_limit``,
  ``stride_velocity``, ``heading_fore_aft``, ``roll_by_length``, ``early_exchange``,
  ``landing_extension`` and its own ``start_up_time``; its pitch gains are tuned
  (:data:`GAIT_TUNING`: not additions, ``paper=True`` keeps them).

Each gait addition acts through a named hook of a control part (the part modules' ``Hooks``).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass
from typing import Any

#: the keyword values that turn every addition to the paper off (``paper=True``): no heading
#: servo, no turning feed-forward, no speed integral, no start-up hold, no state time-outs, and
#: none of the pace's and the bound's additions
PAPER_OFF: dict[str, Any] = {
    "k_p_yaw": 0.0,
    "k_v_yaw": 0.0,
    "turn_feedforward": False,
    "k_i": 0.0,
    "start_up_time": 0.0,
    "loading_timeout": math.inf,
    "compression_timeout": math.inf,
    "pitch_rhythm": 0.0,
    "pitch_torque_limit": math.inf,
    "heading_fore_aft": False,
    "roll_by_length": 0.0,
    "early_exchange": False,
    "landing_extension": math.inf,
    "start_up_both_pairs": False,
    "stride_velocity": False,
    "servo_whole_stance": False,
    "command_slew": math.inf,
    "roll_gain_scale": 1.0,
    "stride_integral": 0.0,
    "thrust_velocity": False,
}

#: the start-up hold (s) of "thrust A" from standing, unless the gait sets its own
START_UP_TIME = 0.12

#: the stride-mean speed error that ``stride_integral`` integrates is clipped to this (m/s): it
#: limits the wind-up while speeding up (a stride's mean varies far less than a step's)
STRIDE_BAND = 0.3

#: the additions each gait other than the trot turns on (a keyword left at ``None`` takes its
#: gait's value here, else its :data:`PAPER_OFF` value: the trot runs none of them)
GAIT_DEFAULTS: dict[str, dict[str, Any]] = {
    "bound": {
        "pitch_rhythm": 4.0,
        "pitch_torque_limit": 100.0,
        "stride_velocity": True,
        "heading_fore_aft": True,
        "roll_by_length": 0.3,
        "early_exchange": True,
        "landing_extension": 0.02,
        "start_up_time": 0.2,
    },
    "pace": {
        "start_up_both_pairs": True,
        "servo_whole_stance": True,
        "command_slew": 0.2,
        "roll_gain_scale": 2.5,
        "stride_integral": 0.01,
        "thrust_velocity": True,
    },
}

#: gait-dependent values of tuned keywords (not additions: ``paper=True`` keeps them); a gait not
#: listed takes the trot's
GAIT_TUNING: dict[str, dict[str, float]] = {
    "trot": {"k_p_pitch": 300.0, "k_v_pitch": 30.0},
    "bound": {"k_p_pitch": 200.0, "k_v_pitch": 20.0},
}


@dataclass(frozen=True, slots=True)
class Parameters:
    """The controller's parameters (SI units; a field is also a keyword of
    :class:`~legged_envs.baselines.quadruped.virtual_leg.QuadrupedController`). ``params["name"]`` reads a
    field by name, as ``params.name`` does."""

    #: the leg-length schedule (Sec. V; hydraulic length, m): recovery, landing and compression, thrust
    L1: float = 0.345
    L2: float = 0.46
    L3: float = 0.468
    #: foot placement, eqs. (3)-(4): the gains on the speed error (m per m/s)
    k_x: float = 0.05
    k_y: float = 0.05
    #: the speed integral added to the foot target (addition): gain per step (m per m/s), the
    #: step speed error clipped to ``integral_band`` (m/s), the offset to ``max_offset`` (m)
    k_i: float = 0.005
    integral_band: float = 0.1
    max_offset: float = 0.06
    #: attitude servo, eqs. (5)-(6): pitch and roll gains about the virtual hip (N m/rad, N m s/rad)
    k_p_pitch: float = GAIT_TUNING["trot"]["k_p_pitch"]
    k_v_pitch: float = GAIT_TUNING["trot"]["k_v_pitch"]
    k_p_roll: float = 300.0
    k_v_roll: float = 25.0
    #: heading servo in stance (addition): gains on the heading error (N m/rad, N m s/rad), the
    #: error clipped to ``max_heading_error`` (rad, in the heading estimate)
    k_p_yaw: float = 400.0
    k_v_yaw: float = 70.0
    max_heading_error: float = 0.2
    #: turning feed-forward of the foot placement (addition; with a yaw-rate command)
    turn_feedforward: bool = True
    #: hip position servo, eq. (10) (N m/rad, N m s/rad); ``k_v_hip`` ``None``: ``min(12, 0.06 / dt)``
    k_p_hip: float = 300.0
    k_v_hip: float | None = None
    #: Table I's trigger events: the pair's mean spring compression that ends loading and the one
    #: under which thrust ends (m), the spring lengthening rate that ends compression (m/s)
    compression_threshold: float = 0.004
    lengthening_rate: float = 0.02
    full_length_threshold: float = 0.004
    #: ``T_s`` of eqs. (3)-(4) before the first stance has been measured (s)
    initial_stance_time: float = 0.18
    #: the start-up from standing (addition): "thrust A" held at least this long (s)
    start_up_time: float = START_UP_TIME
    #: Table I safeguards (addition): loading and compression end after this long (s)
    loading_timeout: float = 0.05
    compression_timeout: float = 0.25
    #: the bound: the rhythmic pitch reference of eq. (5) (rad/s) and its torque clip (N m)
    pitch_rhythm: float = 0.0
    pitch_torque_limit: float = math.inf
    #: the bound: the heading servo by fore-aft hip torques
    heading_fore_aft: bool = False
    #: the bound: roll servoed by the support pair's differential leg length (m/rad)
    roll_by_length: float = 0.0
    #: the bound: the recovery pair landing ends the support pair's thrust or unloading
    early_exchange: bool = False
    #: the bound: the lengthening of a pair that landed short is at most this (m)
    landing_extension: float = math.inf
    #: the pace: the start-up thrust on all four legs
    start_up_both_pairs: bool = False
    #: the pace (off) and the bound: eqs. (3)-(4)'s feedback on the whole stride's mean velocity
    stride_velocity: bool = False
    #: the pace: the attitude servo also in loading and unloading while the pair is down
    servo_whole_stance: bool = False
    #: the pace: the speed command followed moves at most this fast (m/s per s)
    command_slew: float = math.inf
    #: the pace: the roll servo's output of eq. (6) times this
    roll_gain_scale: float = 1.0
    #: the pace: the speed integral's gain once per whole stride (m per m/s)
    stride_integral: float = 0.0
    #: the pace: the forward velocity of eq. (3) averaged over the thrust phase
    thrust_velocity: bool = False
    #: the heading estimate (:class:`~legged_envs.baselines.quadruped.heading_estimate.HeadingEstimate`):
    #: "settled" or "stance", and its settling time as a fraction of the stance
    heading_estimator: str = "settled"
    heading_settle_fraction: float = 0.19

    def __post_init__(self) -> None:
        if not self.command_slew > 0:
            raise ValueError(f"command_slew must be > 0 (m/s per s; inf: off), got {self.command_slew}")
        if not 0 < self.roll_gain_scale < math.inf:
            raise ValueError(f"roll_gain_scale must be finite and > 0, got {self.roll_gain_scale}")
        if not 0 <= self.stride_integral < math.inf:
            raise ValueError(f"stride_integral must be finite and >= 0 (m per m/s), got {self.stride_integral}")
        if not self.landing_extension >= 0:
            raise ValueError(f"landing_extension must be >= 0 (m; inf: off), got {self.landing_extension}")
        if not self.L1 < self.L2 < self.L3:
            raise ValueError(f"leg lengths must satisfy L1 < L2 < L3, got {self.L1}, {self.L2}, {self.L3}")

    def __getitem__(self, name: str) -> Any:
        if name not in KEYWORDS:
            raise KeyError(name)
        return getattr(self, name)


#: the keywords a controller takes besides ``paper``: the fields of :class:`Parameters`
KEYWORDS = tuple(f.name for f in dataclasses.fields(Parameters))

#: the trot's parameters (``QuadTrot-v0``): the additions of the trot, none of the other gaits'
TROT = Parameters()
#: the pace's (``QuadPace-v0``): the trot's and :data:`GAIT_DEFAULTS` ``["pace"]``
PACE = dataclasses.replace(TROT, **GAIT_DEFAULTS["pace"], heading_estimator="stance")
#: the bound's (``QuadBound-v0``): the trot's, :data:`GAIT_DEFAULTS` ``["bound"]`` and its pitch gains
BOUND = dataclasses.replace(TROT, **GAIT_DEFAULTS["bound"], **GAIT_TUNING["bound"], heading_estimator="stance")
#: the presets by gait
PRESETS: dict[str, Parameters] = {"trot": TROT, "pace": PACE, "bound": BOUND}


def paper(preset: Parameters = TROT) -> Parameters:
    """The paper's controller on ``preset``'s gait: every addition off (:data:`PAPER_OFF`)."""
    return dataclasses.replace(preset, **PAPER_OFF)


#: the paper's trotting controller ([Raibert86] Sec. V, Table I, eqs. (3)-(10) alone)
PAPER = paper(TROT)


def preset(gait: str) -> Parameters:
    """The preset of ``gait``; a gait without one takes the trot's with the "stance" heading estimate."""
    return PRESETS.get(gait) or dataclasses.replace(TROT, heading_estimator="stance")


def resolve(gait: str, dt: float, keywords: dict[str, Any], *, paper: bool = False, caller: str) -> Parameters:
    """The parameters of a controller of ``gait`` at control period ``dt``: the gait's preset, the
    ``keywords`` given (``None`` keeps the preset's value), with ``paper`` the :data:`PAPER_OFF`
    values over them, and ``k_v_hip`` ``None`` resolved. An unknown keyword is a ``TypeError`` that
    names ``caller`` and the closest keyword."""
    for key in keywords:
        if key not in KEYWORDS:
            known = ["paper", *KEYWORDS]
            close = difflib.get_close_matches(key, known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else f"; its keywords: {', '.join(known)}"
            raise TypeError(f"{caller}() got an unexpected keyword argument {key!r}{hint}")
    base = preset(gait)
    values = {key: value for key, value in keywords.items() if value is not None}
    if paper:
        values.update(PAPER_OFF)
    if values.get("k_v_hip", base.k_v_hip) is None:
        # 12 N m s/rad at the default 200 Hz; the velocity feedback runs at the control rate, so
        # k_v dt / I_leg stays below ~0.7 on the lightest leg (0.083 kg m^2 when retracted):
        # 5-6 at 100 Hz (12 at 100 Hz destabilizes the lateral motion)
        values["k_v_hip"] = min(12.0, 0.06 / dt)
    if "heading_settle_fraction" in values:
        values["heading_settle_fraction"] = float(values["heading_settle_fraction"])
    return dataclasses.replace(base, **values)
