"""Expert for QuadTrot-v0: the trotting controller of [Raibert86] (Raibert, Chepponis, Brown 1986).

The controller treats each diagonal pair of legs as one *virtual leg* (Sec. IV) and runs the
one-leg algorithms on it (Sec. V), sequenced by the 10-state machine of Table I / Fig. 11:

====  ===============  =========================================  ==========================
state name             entered when (Table I, trigger event)      support / recovery pair
====  ===============  =========================================  ==========================
1     loading A        A touches ground                           A / B
2     compression A    A air springs shortened                    A / B
3     thrust A         A air springs lengthening                  A / B
4     unloading A      A air springs near full length             A / B
5     flight A         A not touching ground                      (A just left) / B lands
6-10  as 1-5 with A and B exchanged
====  ===============  =========================================  ==========================

A = legs 1 and 3 (left front, right rear), B = legs 2 and 4 (left rear, right front).

Control functions (equation numbers of [Raibert86]):

* foot placement, eqs. (3)-(4): ``x_fd = xdot Ts/2 + k_x (xdot - xdot_d)`` (and ``y``), from the
  velocity estimated the paper's way (stance feet fixed, hip kinematics and gyro, held in
  flight) and the measured duration ``Ts`` of the last stance; mapped to both physical feet of
  the recovery pair, eqs. (7)-(8), and turned into hip angles by the leg kinematics, taking the
  measured pitch and roll into account. ``xdot`` is the estimate averaged over the thrust phase
  of the latest support: the velocity the body takes into the flight and the next stance ("the
  control system assumes that the forward running velocity does not change during flight").
  (The average over the whole stance, used before, lags the velocity by half a stance; with
  the recovery legs swinging during that stance the lag made a lightly damped sideways mode:
  a sideways step overshot by 80-120 %.);
* attitude servo about the virtual hip during stance, eqs. (5)-(6): the virtual hip torque is
  shared equally by the two hips of the support pair (eq. (23), ``tau = tau_1 + tau_2``). The
  paper's ``k_f f`` term turns a hydraulic valve signal into a torque servo; here the hip
  actuators are torque sources, so it is implicit;
* leg-length schedule ``L1 < L2 < L3`` (recovery / landing and compression / thrust);
* touchdown synchronization of the landing pair in flight: the leg lengths are servoed so that
  both feet have the same altitude (differential only; ``L2`` sets the mean);
* axial-force equalization during stance, eq. (9): the differential hydraulic length is servoed
  so that both air springs of the pair have the same length (``L2``/``L3`` set the mean);
* actuator servos, eq. (10): hip positions are servoed here (``u = -k_p (w - w_d) - k_v dw/dt``,
  output a torque); the leg lengths by the environment's hydraulic position servo.

Additions to the paper (each documented where it acts; ``paper=True`` turns them all off, see
:data:`PAPER_OFF`):

* a heading servo in stance (``k_p_yaw``, ``k_v_yaw``): equal and opposite sideways hip torques
  on the support pair. The paper controls no yaw, but in simulation a diagonal pair's stance is
  unstable in yaw (growth rate ~8 rad/s): without it the body spins 100 deg/s within 2 s and
  falls within 5-19 s. The servo holds the *heading*, integrated from the yaw rate, at its
  reference, which turns at the commanded yaw rate (zero without ``turning``). The yaw rate
  comes from the rate gyro (observation ``yaw_rate``, with ``turning=True``), else (the 45-entry
  observation of ``QuadTrot-v0`` has no yaw sensor) from the stance kinematics and, in flight,
  the angular momentum: :class:`~baselines.quadruped.heading_estimate.HeadingEstimate`
  (``heading_estimator``, ``heading_settle_fraction``; its module docstring has
  the measured figures; ``reports/quadruped/heading.md``). Over 60 s in each cell of the 25-cell grid the
  heading changes at most 3.95 deg without a gyro, 0.36 deg with it; the servo's damping
  ``k_v_yaw`` is 70 (with 35, chosen on the earlier creeping contacts, the body swung +-7 deg in yaw
  on the gripping ones, gyro or not). (The servo used
  before held the antisymmetric sideways hip angle of the pair at zero: a zero-splay reference
  that is not zero yaw when the legs land splayed, so with a sideways command the body turned
  steadily, -1.5 deg/s at (1.5, 0.5) m/s.);
* turning feed-forward (``turn_feedforward``): the recovery feet land rotated by half the
  stance's commanded turn (the yaw analogue of the neutral point ``xdot Ts/2``), and the
  velocity of eqs. (3)-(4) is expressed in the heading frame of the coming stance (turned by
  the commanded yaw rate times the time from the thrust phase to the middle of the next stance);
* a slow per-step integral of the speed error added to the foot target (``k_i``; 0 recovers
  eqs. (3)-(4)), which removes the steady speed error the paper reports;
* a start-up from standing: the first state is "thrust A" (A extends, B shortens), held at
  least ``start_up_time`` (0.12 s; the bound's 0.2 s, see below), after which the cycle of Table I
  runs;
* time-outs of the loading and compression states (``loading_timeout``,
  ``compression_timeout``) for a sensor event that never comes.

**The pace** (``QuadPace-v0``, ``gait="pace"``: A = left legs 1, 2, B = right legs 4, 3). The same
state machine and eqs. (3)-(10) run on the lateral pairs. A lateral pair supports the body half the
hip spacing (0.12 m) to the side of the COM, so every stance pushes the body's roll toward the
other side; the roll servo of eq. (6) holds it at about +-3.6 deg (its droop; +-5.5 deg at the
gains used before, ``roll_gain_scale`` 1.5), and the lateral force it takes makes the body sway
sideways, one way over a left stance and back over a right one (about +-0.6 m/s, half the range of
the lateral velocity over a stride at (0.5, 0) m/s; +-0.54 at 1.5): the rhythmic roll and the
alternate-step variation of velocity of the Discussion. The gait's additions are keywords whose
default ``None`` takes the gait's value in :data:`GAIT_DEFAULTS` (else the :data:`PAPER_OFF` value,
which is how the trot runs them: off, so ``QuadTrot-v0`` is bit-identical); ``paper=True`` turns
them all off. Measured figures (runs of 10-12 s at the commands (0, +-0.3), (0.5, +-0.3), (1.0,
0.3), (0.25, 0), seeds 0, 1, unless said; "the hard cells": runs of 40 s at (0, +-0.3), (0.25,
+-0.3), (0.5, +-0.3), (0.75, 0.3), (1.0, -0.3), (0.25, 0), stride errors after 20 s; the 60 s
figures, one addition switched off at a time, are in ``reports/quadruped/pace.md``):

* ``start_up_both_pairs`` (pace: on): the start-up thrust of state 3 on all four legs, the recovery
  pair extending with the support pair and holding its hips, so the first flight is a vertical hop.
  Standing on a lateral pair alone, the start-up tips the body toward the other pair and the roll
  servo drives it sideways at 1.2-1.4 m/s before the first flight; without it 3 of 10 runs lasted
  10 s, with it 8 of 10 (both without ``servo_whole_stance``, which later made it less important:
  see the report's ablation);
* ``servo_whole_stance`` (pace: on): the attitude servo, eqs. (5)-(6), also in the loading and
  unloading states while the pair touches the ground (Table I: zero hip torque there). With the
  support to the side, the body rolls fast while the torque is off (-1.4 to -8 deg in the 25 ms
  of loading after the first touchdown); 8 of 10 -> 10 of 10 runs lasted 10 s;
* ``command_slew`` (m/s per s; pace: 0.2): the speed command the controller follows moves toward
  the joystick's at no more than this rate. A step of the lateral command from standing asks the
  pair for one big sideways step on top of the sway, which overshoots to 1.3 m/s and falls within
  2 s at (0, 0.3); with 0.2 m/s^2, 12 of 12 runs of 12 s survived (command (0, -0.3) added); a
  larger speed integral (``k_i`` 0.01-0.015) lost one of those 12;
* ``roll_gain_scale`` (pace: 2.5): the roll servo's output, eq. (6), times this factor (``k_p_roll``
  300 -> 750, ``k_v_roll`` 25 -> 62.5 N m/rad(/s) for the pace; the trot keeps its gains). At low
  forward speed with a sideways command the pace at the trot's gains is marginal: the sway grows to
  -0.75..+0.9 m/s, the forward speed wanders by +-0.3 m/s, strides alternate 0.5 / 0.6 s, and 11 of
  the 12 runs of 60 s at (0-0.25, +-0.3) m/s fell (at 14-43 s); with 450 / 37.5, 9 of those 12 lasted
  60 s, and the rocking is smaller (stride amplitude 7.3 -> 5.5 deg). With 1.5 (the value before),
  on the 60 s grid of the report (seeds 0-2): 1 of 45 runs fell (11 of 45 at the trot's gains), and
  the steady sideways error at +-0.3 m/s was 0.04-0.12 m/s (slower sideways than commanded), the
  forward error at 0.75-1.0 m/s with a sideways command 0.03 m/s. A stiffer servo rocks less and
  tracks better (the hard cells, seed 1, with ``stride_integral`` and ``thrust_velocity``): at 1.5,
  1 of 9 fell and the worst error was 0.123 m/s (roll amplitude 5.5-7.1 deg); 1.75: 0.103; 2.5:
  0.010 (3.5-3.7 deg); seed 2: 3.0: 0.007 (3.0-3.2 deg); 4.0: 1 of 9 fell, the survivors' worst
  0.29 m/s (the damping, 100 N m s/rad acting every 5 ms on about 0.5 kg m^2 of roll inertia, nears
  the discrete-time limit). 2.5 sits between the two ends; with it, the report's 60 s grid (seeds
  0-2): none of 45 runs fell, worst stride error 0.010 m/s, roll amplitude 3.5-3.7 deg;
* ``stride_integral`` (m per m/s and stride; pace: 0.01) -- the speed integral added to the foot
  placement of eqs. (3)-(4) is updated once per whole stride (two steps, from a lift-off of pair A
  to the next) from the stride's mean velocity estimate, the error clipped to :data:`STRIDE_BAND`
  (0.3 m/s), instead of once per step with ``k_i`` (Discussion: the velocities "vary on alternate
  steps, so the control system should accommodate those variations in a systematic way"). The
  sideways velocity of a pace step swings by 0.3 m/s (standard deviation over the steps at
  (0.5, 0.3) m/s), so the per-step error clipped to ``integral_band`` (0.1 m/s) averaged to about
  zero while the stride mean was 0.09 m/s slow: the integral stayed at -0.012 m from 12 to 40 s.
  Measured on the hard cells (seed 0) at ``roll_gain_scale`` 2.0: worst error 0.057 -> 0.041 m/s
  without ``thrust_velocity``, 0.043 -> 0.024 with it (the 0.024 on the same cells of the 60 s
  grid, seeds 0-2, where none of the 45 runs fell and no error reached 0.025 m/s); at 1.5 it lost 2
  of the 9 runs (0.005: 1 of 9); 0.02 was worse than 0.01 (0.060 m/s, seed 1). With the stiffer
  servo it does less: at 2.5 (the default) the hard cells' worst error without it was 0.012 m/s
  (seed 0; with it at most 0.010 on the report's grid), at 3.0 0.007 m/s with or without it (seed
  2; see also the report's ablation);
* ``thrust_velocity`` (pace: on) -- the forward velocity of eq. (3) is the estimate averaged over
  the thrust phase of the latest support, as the sideways one already is (the trot's forward
  velocity is the whole-stance average). The forward speed changes within a pace stance by up to
  0.45 m/s, and the whole-stance average lags the lift-off velocity by half a stance: at (0.25, 0)
  m/s the forward speed ran a slow oscillation of the placement loop, period 3.7 s (about 12
  steps), between -0.5 and +0.8 m/s, stride error -0.04 to -0.08 m/s (-0.052 m/s in the report
  before; at ``roll_gain_scale`` 2.0 -0.057, -0.041 with ``stride_integral``). With it, no
  oscillation: 0.000-0.001 m/s at (0.25, 0) (60 s grid, seeds 0-2, ``roll_gain_scale`` 2.0); at 3.0
  the hard cells' worst error 0.016 -> 0.007 m/s (seed 2); at 2.5 (the default), without it
  (0.25, 0) misses the target again, -0.054 m/s (seed 0), with it at most 0.002 (the report's grid;
  (0.25, 0) is not among the report's ablation commands). (The forward error of 0.03 m/s at
  0.75-1.0 m/s with a sideways command went with the stiffer roll servo: 0.004-0.008 at 2.0.)
* ``roll_rocking`` (rad; pace: 0, off) -- the attitude servo that "lets the rhythmic roll happen":
  the desired roll of eq. (6) follows the rocking, from the roll at touchdown (support side down)
  to its mirror image at lift-off, ``phi_d = phi_td cos(pi t / T_s)``, amplitude clipped to this
  value. Measured worse, so off: 5 of 10 runs lasted 12 s at 0.1 rad, 3 of 10 at 0.2 rad (10 of 10
  with the fixed upright reference); a desired roll with the support side up by 0.05 rad (tried
  first) also lost runs (5 of 10 with ``servo_whole_stance``). The body's roll inertia (about
  0.5 kg m^2 with the legs) is small for the offset support (30 N m mean, 0.12 m x the weight):
  unchecked, the roll rate would reverse by ~10 rad/s per stance, so the servo must take nearly
  all of it, and here less rocking is better (``roll_gain_scale``);
* ``stride_velocity`` (pace: off) -- the "velocity handling that accounts for the alternate-step
  variation": the feedback terms ``k (xdot - xdot_d)`` of eqs. (3)-(4) and the speed integral use
  the mean velocity of the last whole stride (two steps) instead of the last step's; the neutral
  point ``xdot Ts/2`` keeps the last step's, sway included (with the stride mean there too, the
  sway is no longer caught by the placement: 3 of 10 runs lasted 12 s). Measured no better than
  off (11 of 12 runs of 12 s against 12 of 12 with ``command_slew``), so off; the steady error is
  measured over whole strides instead (``evaluate.stride_metrics``).

Placing the pair's feet inward, under the COM, so that the virtual foot of eqs. (3)-(4) is placed
relative to the COM rather than to the virtual hip ("the lines connecting the feet may pass under
the center of mass if the legs are angled inward", Sec. IV), was tried and dropped: it uses 13.5
of the 22 deg sideways hip range and the forward speed then wandered by +-0.5 m/s.

**The bound** (``QuadBound-v0``, ``gait="bound"``: A = front legs 1, 4, B = rear legs 2, 3; the
command is forward speed only). The same state machine and eqs. (3)-(10) run on the front and
rear pairs. "In the bound, the virtual legs do not provide support under the center of mass"
(Sec. IV): the hips sit 0.388 m ahead of and behind the COM, and a foot under the COM would need a
fore-aft sweep of 0.77 rad (0.56 m leg) against the +-0.565 rad hip range, so each stance's axial
leg forces pitch the body (front stance nose up, rear stance nose down; measured about 160-200
N m mean in stance, ``baselines/quadruped/bound_check.py``), more than the hips can cancel without
pushing the body fore and aft by ~1 m/s a step. The additions let the body pitch and keep the
pitching regular ("the control system might be extended to tolerate the pitching motions",
Sec. IV; Discussion: "it does not seem wise to servo the body to a fixed upright posture"). Each
is a keyword with the bound's value in :data:`GAIT_DEFAULTS` (off for the trot and the pace,
off with ``paper=True``); the bound's pitch gains are ``k_p_pitch`` 200, ``k_v_pitch`` 20
(:data:`GAIT_TUNING`; the trot's 300, 30). Measured on 20 s runs at 0.5, 0.7, 0.9, 1.0, 1.2 m/s
(seeds 0-3 unless said; the 60 s figures are in ``reports/quadruped/bound.md``): with the defaults
16 of 20 runs lasted 20 s (mean 17.4 s), the paper's controller alone none (mean 2.6 s). Where a
figure compares 10 runs (seeds 0, 1) the defaults gave 9 of 10 (mean 18.5 s). (These figures were
taken with the start-up hold of 0.12 s, before ``start_up_time`` and ``landing_extension`` below;
with all the defaults of today, 20 of 20 runs last 20 s.):

* ``pitch_rhythm`` (rad/s; bound: 4) -- the attitude servo that lets the rhythmic pitch happen:
  eq. (5) about a reference that takes the pitch rate of each stance from ``s w_b`` to ``-s w_b``
  (``s`` = +1 front pair, -1 rear pair) over the pair's last stance time, the pitch starting and
  ending at ``s w_b T_f / 2``, so the flight after it carries the body to the mirror image and
  the oscillation stays centred on level (``_rhythmic_pitch_servo``). Level reference
  (``pitch_rhythm=0``): 6 of 20 runs lasted 20 s at 3 rad/s, none at 0 (mean 6.0 s); 15 of 20 at
  5 rad/s;
* ``pitch_torque_limit`` (N m; bound: 100) -- the virtual-hip pitch torque of that servo is
  clipped: a stance hip torque pushes the body fore and aft by torque / leg length, and at the
  hips' full 2 x 111 N m the rear stance accelerated the body by 1-1.5 m/s in one step;
  unclipped, 8 of 10 runs (seeds 0, 1) lasted 20 s against 9 of 10, pitch RMS 8.7 against 6.5 deg
  (with ``hip_rate_feedforward`` on, before it was turned off: 2 against 3 of 20, mean 10.1
  against 12.2 s);
* ``stride_velocity`` (bound: on; the pace's keyword, see above) -- the velocity handling for the
  alternate-step variation: the feedback terms of eqs. (3)-(4) and the speed integral use the
  mean of the last whole stride (the front stance slows the body and the rear stance speeds it
  up). Survival the same as without (16 of 20 runs either way), pitch RMS 7.0 against 7.8 deg;
* ``heading_fore_aft`` (bound: on) -- the heading servo with equal and opposite fore-aft hip
  torques of the left and right leg of the support pair, ``-/+ (k_p_yaw e + k_v_yaw de/dt) / 2``:
  both legs of a bound pair sit at the same end of the body, so the trot's equal sideways torques
  would roll the body and push that end sideways; off, 6 of 10 runs (seeds 0, 1) lasted 20 s
  against 9 of 10 (mean 12.3 against 18.5 s);
* ``roll_by_length`` (m/rad; bound: 0.3) -- roll is servoed by the support pair's differential
  leg length on top of eq. (9)'s equalization (left leg shorter when the left side is up, plus 0.1 s
  of roll rate), and the sideways hip torques of eq. (6) are off in stance: for a pair standing
  side by side a sideways torque on both legs is a lateral force at one end of the body, which
  yaws it; no measurable effect on survival with the other defaults (9 of 10 runs of 20 s,
  seeds 0, 1, either way; pitch RMS 6.3 against 6.5 deg), and with ``hip_rate_feedforward`` on the
  runs lasted longer without it (mean 14.3 against 12.2 s): on for the reason given, not for a
  measured gain;
* ``early_exchange`` (bound: on) -- foot placement that tolerates the pitching: when the recovery
  pair lands while the support pair is still in thrust or unloading (the pitched body brings the
  other end down first), the support pair's stance ends there and the exchange of Table I
  proceeds, instead of the landing legs being held short by the recovery servo; 9 of 10 runs of
  20 s either way with the other defaults; with ``hip_rate_feedforward`` on, off: mean 8.4
  against 12.2 s (2 against 3 of 20);
* ``landing_extension`` (m; bound: 0.02) -- hopping height: a pair that lands before it has been
  lengthened for landing is not lengthened under load. Table I lengthens the recovery pair to ``L2``
  only in the flight state ("lengthen B for landing", state 5/10) and keeps it at ``L1`` through the
  other pair's stance; when the pitched body brings it down during that stance, or after a flight of
  5-20 ms, it lands with its hydraulic length still near ``L1`` (0.35-0.40 m), and the schedule of
  Sec. V (``L2`` in loading and compression, ``L3`` in thrust) then lengthens it by up to 0.115 m
  against the loaded air springs: up to 91-121 J of hydraulic work in one stance (touchdown to
  lift-off, ``bound_check``), where a stance takes 3 J (median; the thrust ``L3 - L2``). That is
  what starts a spell of long flights: 0.5 m/s, seed 1, at 14.16 s, the front pair landed at 0.345
  m as the rear pair left, was lengthened under load, compressed its springs to 0.095 of 0.102 m
  and left at 1.1 m/s upward; flights of 0.1-0.4 s, apexes up to 0.8 m
  followed, each exchange landing short again, until one fell at 20.8 s. The one-leg algorithm
  regulates the hopping height by the thrust ([Raibert86] Sec. II, "Hopping Height": "a vertical
  thrust with the leg during each support period to sustain the oscillation and to regulate its
  amplitude"); here the stance's target ``L2`` is at most
  ``touchdown length + landing_extension``, the thrust target ``L3`` at most that plus ``L3 - L2``
  (the normal thrust stroke kept), so a short landing delivers the normal thrust from where it
  landed (``touchdown_length``, the landing pair's mean hydraulic length; Table I / Sec. V leg-length
  schedule, eq. (9)'s equalization unchanged). Measured (``reports/quadruped/bound.md``, landing
  table of ``bound_check``, 60 s runs): without it, 0.5 m/s seeds 0 / 1 / 2, 53 of 234 / 28 of 115 /
  45 of 377 landings more than 0.02 m short of ``L2`` (0.344 m the shortest), stance hydraulic work
  at most 121 / 91 / 11 J, the longest flight 445 / 370 / 365 ms (the first after the start-up, and
  at seeds 0, 1 a spell ending in the fall at 40.5 / 20.8 s), the body up to 0.87 / 0.84 / 0.84 m,
  peak pitch 33-34 deg before the falls; with it, all 15 runs of the grid (0.5-1.2 m/s, seeds 0-2),
  the shortest landing 0.39-0.43 m, the work at most 8.8-9.5 J, the longest flight 70-105 ms, the
  body at most 0.61 m, peak pitch 9.2-9.3 deg (0.5 m/s, seeds 0, 1).
  The value is not critical: the screening set (0.5 m/s seeds 0-5, 0.7 and 1.2 m/s seeds 0-2, 60 s)
  lasted 12 of 12 at 0, 0.01, 0.02, 0.03, 0.05 and 0.08 m (9 of 12 without), worst stride speed error
  0.022, 0.017, 0.016, 0.018, 0.031, 0.032 m/s, pitch amplitude at 0.5 m/s 6.6, 7.8, 8.1-8.2, 8.4,
  8.4-9.7, 8.4-10.7 deg. At 0.02 m the 60 s grid (0.5-1.2 m/s) lasts 15 of 15 at seeds 0-2 and 15 of
  15 at seeds 3-5, worst stride speed error 0.016 m/s both, pitch amplitude 8.1-8.6 deg per stride;
* ``hip_rate_feedforward`` (bound: off) -- the recovery hip servo's damping acts on the rate of the
  error rather than the hip rate, so the foot target, fixed in the heading frame, is tracked as
  the body pitches in flight: measured worse, so off (3 of 20 runs lasted 20 s with it, 16 of 20
  without);
* ``start_up_time`` (s; bound: 0.2, the trot and the pace :data:`START_UP_TIME` 0.12; the paper: 0)
  -- the start-up from standing holds "thrust A" (the front pair extends to ``L3``, the rear pair
  shortens) this long before the cycle of Table I runs. Runs of 60 s at 0.5-1.2 m/s: seeds 0-2,
  13 of 15 lasted 60 s against 12 of 15 at 0.12 s; seeds 3-5, 14 of 15 against 9 of 15; every fall
  in the first 10 s at 0.12 s (2.8-6.2 s, 5 of the 30 runs) is gone. Not a smoother start: the first
  flight is as long as before or longer (0.36 against 0.25 s at 1.2 m/s) and the value is not a
  plateau (0.5 and 1.2 m/s, seeds 0-5, 30 s: 11 of 12 at 0.2 s, 10 at 0.12, 8 at 0.16, 9 at 0.25,
  8 at 0.3, 2 at 0.06). (All before ``landing_extension``; with it, the 0.12 s hold fell in none of
  30 runs of 10 s at 0.5-1.2 m/s, seeds 0-5, against 5 of 30 without it, at 2.8-6.2 s.)

Tried for the falls and dropped (0.5 and 1.2 m/s, seeds 0-5, 30 s, "the hard set", where the
defaults of the time gave 10 of 12): ``command_slew`` (the pace's keyword; 60 s grid, seeds 0-2:
12 of 15 at 0.2 m/s^2, 10 at 0.5, 7 at 1.0, 9 at 2.0; the slewed command starts from standing, so
the bound runs below its 0.5 m/s range for the first seconds; 3 of 12 at 0.1 on the hard set);
``start_up_both_pairs`` 4 of 12; ``pitch_torque_limit`` 80: 7, 130: 9; ``pitch_rhythm`` 3.5: 7,
4.5: 10, 5: 8; ``k_v_pitch`` 30: 2; at 0.5 m/s, seeds 0-5, 60 s (with the 0.2 s hold: 3 of 6):
``k_x`` 0.03: 2, 0.08: 4, ``k_i`` 0.01: 5 (13 of 15 on the grid, falls moved to 0.5 and 0.7 m/s),
``L3`` 0.464 or 0.476: none. Guards of the exchange and the flight, each worse: the early exchange
only on a landing of the recovery pair (not while the pair that just left is still down, which can
cycle Table I through both stances in a few steps): 10 of 12 either way, 11 of 15 on the grid (12
without); a thrust shortened after a long flight (``L3`` less 0.3-1.0 m per s of flight over 60
ms): 1 of 4 runs that fell lasted, as without; the landing legs reaching further in a long flight
(0.3-1.0 m/s over 60 ms): 0 of 12; the flight time in the pitch reference clipped to 60 ms: 6 of
12; the reference's peak capped (0.2-0.25 rad, lowering ``w_b`` after a long flight): 0 of 12.
Cutting the thrust (``L1`` instead of ``L3``) while the stance feet's kinematics measured the body
rising faster than a limit (on the screening set of ``landing_extension``, 9 of 12 without: 8 of 12
at 0.5 m/s, 10 at 0.7, 10 at 0.9, 12 at 1.1 m/s, the last with stride errors up to 0.114 m/s at 0.5
m/s), or while the apex predicted from the altitude and that rate, ``z + v_z^2 / 2g``, exceeded a
limit (0.59-0.60 m in the normal bound, up to 0.80 m in a spell; 0 of 12 at 0.62 m, 1 at 0.65 with
``L1``; 8 at 0.62 and 8 at 0.66 with ``L2``): the energy came from the stance's lengthening to
``L2``, not from the thrust, and a cut thrust also cut the pitch reversal of that stance.

What is left (``reports/quadruped/bound.md``; the 60 s grid at 0.5-1.2 m/s, seeds 0-2 and 3-5: 30
of 30 runs, steady stride speed error at most 0.016 m/s, pitch amplitude 8.1-8.6 deg per stride,
the trot's 0.5-0.9 deg): the bound flies 40-45 ms (median) at a height of 0.57 m, the longest
flight 70-105 ms. Before ``landing_extension`` the first
flight after the start-up was long (0.36-0.37 s at 0.5 and 1.2 m/s, seeds 0-2: the rear pair lands
short as the front pair leaves; with it 0.065-0.075 s), and the falls (0.5 m/s seeds 0, 1 at 40.5,
20.8 s) ended a spell of such flights (0.15-0.45 s, apexes 0.63-0.87 m), in which a lift-off pitch
rate of the usual 1-3 rad/s carried the body past 0.6 rad before the other pair landed, the hips'
range leaving no sweep to catch it. The other additions were measured before ``landing_extension``
and some may no longer be needed: in the report's ablation (20 s, seed 0, 0.5-1.2 m/s) every one of
them but ``heading_fore_aft`` (2 of 5) can now be switched off alone with 5 of 5 runs lasting,
``pitch_rhythm`` and the start-up hold included (before: 0 of 5 and 2 of 5); not yet measured on
the 60 s grid. The hips carry 10-50 N m of the 155-220 N m pitch moment of the legs' axial
forces (mean in stance); the rest is the pitching.

The controller reads only the observation (plus its own memory) and acts at the env's rate.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from baselines.base import Controller
from baselines.quadruped.heading_estimate import HeadingEstimate
from baselines.quadruped.leg_kinematics import Rotation, hip_angles_to_foot, rotation_rows, soles_in_heading_frame

# the numpy forms of the leg kinematics, importable from here as before (the control step uses
# their float forms, baselines.quadruped.leg_kinematics)
from legged_envs.quadruped import foot_vectors_body, hip_angles_for_foot, pitch_roll_rotation  # noqa: F401

#: the keyword values that turn every addition to the paper off (``paper=True``): no heading
#: servo, no turning feed-forward, no speed integral, no start-up hold, no state time-outs, and
#: none of the pace additions (module docstring)
PAPER_OFF = {
    "k_p_yaw": 0.0,
    "k_v_yaw": 0.0,
    "turn_feedforward": False,
    "k_i": 0.0,
    "start_up_time": 0.0,
    "loading_timeout": math.inf,
    "compression_timeout": math.inf,
    "pitch_rhythm": 0.0,
    "pitch_torque_limit": math.inf,
    "hip_rate_feedforward": False,
    "heading_fore_aft": False,
    "roll_by_length": 0.0,
    "early_exchange": False,
    "landing_extension": math.inf,
    "start_up_both_pairs": False,
    "roll_rocking": 0.0,
    "stride_velocity": False,
    "servo_whole_stance": False,
    "command_slew": math.inf,
    "roll_gain_scale": 1.0,
    "stride_integral": 0.0,
    "thrust_velocity": False,
}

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

#: the stride-mean speed error that ``stride_integral`` integrates is clipped to this (m/s): wind-up
#: while speeding up is limited, and a stride mean varies far less than a step's (pace module text)
STRIDE_BAND = 0.3

#: the start-up hold (s) of "thrust A" from standing (module docstring), unless the gait sets its own
START_UP_TIME = 0.12

#: gait-dependent defaults of the gait keywords (a keyword left at ``None`` takes its gait's value
#: here, else its PAPER_OFF value, which leaves the trot as it was); see the module docstring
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


#: gait-dependent values of tuned keywords (not additions: ``paper=True`` keeps them); a keyword
#: left at ``None`` takes its gait's value here, else the trot's (the first entry)
GAIT_TUNING: dict[str, dict[str, float]] = {
    "trot": {"k_p_pitch": 300.0, "k_v_pitch": 30.0},
    "bound": {"k_p_pitch": 200.0, "k_v_pitch": 20.0},
}


class QuadrupedController(Controller):
    """The 10-state trotting controller of [Raibert86] (Table I); see the module docstring.

    ``state`` (1..10) is the current state of Table I (names in the module docstring);
    ``heading`` and ``yaw_rate`` are the on-board estimates, ``heading_reference`` the servo's
    reference. ``paper=True`` sets the keywords of :data:`PAPER_OFF` (the paper's controller).
    """

    def __init__(
        self,
        design_constants: dict[str, Any],
        *,
        paper: bool = False,
        L1: float = 0.345,
        L2: float = 0.46,
        L3: float = 0.468,
        k_x: float = 0.05,
        k_y: float = 0.05,
        k_i: float = 0.005,
        integral_band: float = 0.1,
        max_offset: float = 0.06,
        k_p_pitch: float | None = None,
        k_v_pitch: float | None = None,
        k_p_roll: float = 300.0,
        k_v_roll: float = 25.0,
        k_p_yaw: float = 400.0,
        k_v_yaw: float = 70.0,
        max_heading_error: float = 0.2,
        turn_feedforward: bool = True,
        k_p_hip: float = 300.0,
        k_v_hip: float | None = None,
        compression_threshold: float = 0.004,
        lengthening_rate: float = 0.02,
        full_length_threshold: float = 0.004,
        initial_stance_time: float = 0.18,
        start_up_time: float | None = None,
        loading_timeout: float = 0.05,
        compression_timeout: float = 0.25,
        pitch_rhythm: float | None = None,
        pitch_torque_limit: float | None = None,
        hip_rate_feedforward: bool | None = None,
        heading_fore_aft: bool | None = None,
        roll_by_length: float | None = None,
        early_exchange: bool | None = None,
        landing_extension: float | None = None,
        start_up_both_pairs: bool | None = None,
        roll_rocking: float | None = None,
        stride_velocity: bool | None = None,
        servo_whole_stance: bool | None = None,
        command_slew: float | None = None,
        roll_gain_scale: float | None = None,
        stride_integral: float | None = None,
        thrust_velocity: bool | None = None,
        heading_estimator: str | None = None,
        heading_settle_fraction: float = 0.19,
    ):
        super().__init__(design_constants)
        c = self.constants
        self.paper = bool(paper)
        i = self.obs_index
        self._has_estimate = "forward_velocity_estimate" in i
        self._has_yaw_command = "command_yaw_rate" in i
        #: the four entries (legs 1..4) of each per-leg observation quantity
        self._legs = {q: i.span(f"{q}_1", f"{q}_4") for q in LEG_QUANTITIES}
        #: the gait's pairs (A, B) of 0-based leg indices (``legged_envs.quadruped.GAITS``)
        self.gait = str(c.get("gait", "trot"))
        tuning = GAIT_TUNING.get(self.gait, GAIT_TUNING["trot"])
        k_p_pitch = tuning["k_p_pitch"] if k_p_pitch is None else k_p_pitch
        k_v_pitch = tuning["k_v_pitch"] if k_v_pitch is None else k_v_pitch
        self.pairs = tuple(tuple(int(leg) for leg in pair) for pair in c["pairs"])
        self._hips = np.asarray(c["hip_positions"], dtype=np.float64)
        self._stroke = float(c["spring_stroke"])
        self._w_range = tuple(float(v) for v in c["hydraulic_length_range"])
        self._hx_range = tuple(float(v) for v in c["hip_x_range"])
        self._hy_range = tuple(float(v) for v in c["hip_y_range"])
        self.params = {
            "L1": L1,
            "L2": L2,
            "L3": L3,
            "k_x": k_x,
            "k_y": k_y,
            "k_i": k_i,
            "max_offset": max_offset,
            "integral_band": integral_band,
            "k_p_pitch": k_p_pitch,
            "k_v_pitch": k_v_pitch,
            "k_p_roll": k_p_roll,
            "k_v_roll": k_v_roll,
            "k_p_yaw": k_p_yaw,
            "k_v_yaw": k_v_yaw,
            "max_heading_error": max_heading_error,
            "turn_feedforward": turn_feedforward,
            "k_p_hip": k_p_hip,
            "k_v_hip": k_v_hip,
            "compression_threshold": compression_threshold,
            "lengthening_rate": lengthening_rate,
            "full_length_threshold": full_length_threshold,
            "initial_stance_time": initial_stance_time,
            # the start-up hold: the gait's value in GAIT_DEFAULTS (bound), else START_UP_TIME
            "start_up_time": (
                GAIT_DEFAULTS.get(self.gait, {}).get("start_up_time", START_UP_TIME)
                if start_up_time is None
                else start_up_time
            ),
            "loading_timeout": loading_timeout,
            "compression_timeout": compression_timeout,
        }
        gait_keywords = {
            "start_up_both_pairs": start_up_both_pairs,
            "roll_rocking": roll_rocking,
            "stride_velocity": stride_velocity,
            "servo_whole_stance": servo_whole_stance,
            "command_slew": command_slew,
            "roll_gain_scale": roll_gain_scale,
            "stride_integral": stride_integral,
            "thrust_velocity": thrust_velocity,
        }
        defaults = GAIT_DEFAULTS.get(self.gait, {})
        for name, value in gait_keywords.items():
            self.params[name] = defaults.get(name, PAPER_OFF[name]) if value is None else value
        bound_keywords = {
            "pitch_rhythm": pitch_rhythm,
            "pitch_torque_limit": pitch_torque_limit,
            "hip_rate_feedforward": hip_rate_feedforward,
            "heading_fore_aft": heading_fore_aft,
            "roll_by_length": roll_by_length,
            "early_exchange": early_exchange,
            "landing_extension": landing_extension,
        }
        for name, value in bound_keywords.items():
            self.params[name] = GAIT_DEFAULTS.get(self.gait, {}).get(name, PAPER_OFF[name]) if value is None else value
        if self.paper:
            self.params.update(PAPER_OFF)
        if k_v_hip is None:
            # 12 N m s/rad at the default 200 Hz; the velocity feedback runs at the control
            # rate, so keep k_v dt / I_leg below ~0.7 on the lightest leg (0.083 kg m^2 when
            # retracted): 5-6 at 100 Hz (measured: 12 at 100 Hz destabilizes lateral motion)
            self.params["k_v_hip"] = min(12.0, 0.06 / self.dt)
        if not self.params["command_slew"] > 0:
            raise ValueError(f"command_slew must be > 0 (m/s per s; inf: off), got {self.params['command_slew']}")
        if not 0 < self.params["roll_gain_scale"] < math.inf:
            raise ValueError(f"roll_gain_scale must be finite and > 0, got {self.params['roll_gain_scale']}")
        stride_gain = self.params["stride_integral"]
        if not 0 <= stride_gain < math.inf:
            raise ValueError(f"stride_integral must be finite and >= 0 (m per m/s), got {stride_gain}")
        if not 0 <= self.params["roll_rocking"] < math.inf:
            raise ValueError(f"roll_rocking must be finite and >= 0 (rad), got {self.params['roll_rocking']}")
        if not self.params["landing_extension"] >= 0:
            raise ValueError(f"landing_extension must be >= 0 (m; inf: off), got {self.params['landing_extension']}")
        if not L1 < L2 < L3:
            raise ValueError(f"leg lengths must satisfy L1 < L2 < L3, got {L1}, {L2}, {L3}")
        # the heading estimate (heading_estimate.HeadingEstimate): "settled" without a gyro (the
        # trot's default) or "stance" (the support pair's line in states 2-3: the other gaits')
        if heading_estimator is None:
            heading_estimator = "settled" if self.gait == "trot" else "stance"
        self.heading_estimate = HeadingEstimate(
            c,
            i,
            self._legs,
            self.dt,
            estimator=heading_estimator,
            settle_fraction=heading_settle_fraction,
            max_heading_error=self.params["max_heading_error"],
        )
        self.params["heading_estimator"] = heading_estimator
        self.params["heading_settle_fraction"] = float(heading_settle_fraction)
        self._prepare_step()
        self.reset()

    def _prepare_step(self) -> None:
        """Look up, once, what every control step reads: the observation's positions, the pairs'
        geometry and the derived parameters, as plain ints and floats (``params`` are read here: the
        keywords are fixed at construction)."""
        i, p = self.obs_index, self.params
        self._k_attitude = (i["pitch"], i["roll"], i["pitch_rate"], i["roll_rate"])
        self._k_command = (i["command_forward_speed"], i["command_lateral_speed"])
        self._k_yaw_command = i["command_yaw_rate"] if self._has_yaw_command else None
        self._k_estimate = (
            (i["forward_velocity_estimate"], i["lateral_velocity_estimate"]) if self._has_estimate else None
        )
        self._leg_slices = tuple(self._legs[q] for q in LEG_QUANTITIES)  # act() unpacks them in this order
        hips = self._hips
        self._hip_rows = tuple(tuple(float(v) for v in hip) for hip in hips)
        #: per leg: +1 front, -1 rear; half the sign of its side (+1 left), for heading_fore_aft
        self._front_sign = tuple(float(v) for v in np.sign(hips[:, 0]))
        self._half_side = tuple(0.5 * float(v) for v in np.sign(hips[:, 1]))
        #: per pair (A, B): its mean front sign (the pitch rhythm), the sign of its mean side (roll
        #: rocking), its mean |x_hip| (the heading servo), and +1 / -1 where its first leg is the left /
        #: right one of a pair standing side by side, 0 otherwise (roll_by_length)
        self._pair_front = tuple(float(np.sign(hips[list(pair), 0]).mean()) for pair in self.pairs)
        self._pair_side = tuple(float(np.sign(hips[list(pair), 1].mean())) for pair in self.pairs)
        self._pair_reach = tuple(float(np.abs(hips[list(pair), 0]).mean()) for pair in self.pairs)
        self._pair_left = tuple(
            0.0 if hips[a, 1] == hips[b, 1] else (1.0 if hips[a, 1] > hips[b, 1] else -1.0) for a, b in self.pairs
        )
        #: the support pair's mean hydraulic length in states 1-4 (Sec. V schedule; index: the phase)
        self._schedule = (math.nan, p["L2"], p["L2"], p["L3"], p["L1"])
        self._command_step = p["command_slew"] * self.dt if p["command_slew"] < math.inf else None
        self._rhythmic_pitch = bool(p["pitch_rhythm"] or p["pitch_torque_limit"] < math.inf)
        self._ctrl_mid = [float(v) for v in self.constants["ctrl_mid"]]
        self._ctrl_half = [float(v) for v in self.constants["ctrl_half"]]

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        # Start-up: the machine stands on all four feet; it is launched as if in "thrust A"
        # (A extends to L3 while B shortens), after which the normal cycle takes over.
        self.state = 3
        self._starting = True
        self._time_in_state = 0.0
        self._time = 0.0
        self.stance_time = float(self.params["initial_stance_time"])  # T_s, measured each stance
        self.flight_time = 0.0  # duration of the last flight, measured
        self._touchdown_time = 0.0
        self.touchdown_length = math.inf  # support pair's mean hydraulic length at touchdown
        self._roll = 0.0
        self.touchdown_roll = 0.0  # roll when the support pair landed (rocking servo)
        self._liftoff_time = 0.0
        self.placement_offset = np.zeros(2)  # integral term (addition, see _update_speed_integral)
        self._last_command = (0.0, 0.0)
        self._slewed_command = (0.0, 0.0)  # the command after the slew limit (command_slew)
        self.velocity = np.zeros(2)  # the estimate used in eqs. (3)-(4), see _average_velocity
        self._stance_sum, self._stance_n = 0.0, 0  # forward estimate over the current stance
        self._thrust_sum, self._thrust_n = 0.0, 0  # sideways estimate over the current thrust phase
        self._thrust_forward_sum = 0.0  # forward, the same (thrust_velocity)
        self.step_velocity = np.zeros(2)  # mean velocity over the last step (lift-off to lift-off)
        self.stride_mean_velocity = np.zeros(2)  # mean of the last two steps (a whole stride)
        self._previous_step_velocity: np.ndarray | None = None
        self._vstep_sum = (0.0, 0.0)  # the estimate summed over the current step (a pair of floats)
        self._vstep_n = 0
        self._stride_sum = np.zeros(2)  # estimate summed over the current stride (stride_integral)
        self._stride_n = 0
        self._held_hips = [(0.0, 0.0)] * 4  # per leg, the (hip_x, hip_y) a hold servos to
        self._hold_valid = [False] * 4
        self._est_v = (0.0, 0.0)
        self._prev_feet: np.ndarray | None = None
        self._prev_contact = np.zeros(4, dtype=bool)
        self.heading_estimate.reset()
        #: T_s of each pair's last stance (A, B): the bound's front and rear stances differ
        self.pair_stance_time = [self.stance_time, self.stance_time]
        self._previous_hip_target = [math.nan] * 4  # hip_rate_feedforward

    @property
    def support_pair(self) -> tuple[int, int]:
        return self.pairs[0] if self.state <= 5 else self.pairs[1]

    @property
    def recovery_pair(self) -> tuple[int, int]:
        return self.pairs[1] if self.state <= 5 else self.pairs[0]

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

    # ------------------------------------------------------------- kinematics
    def _hip_targets(self, rot: Rotation, x_f: float, y_f: float, r: float) -> tuple[float, float]:
        """Hip angles that put a foot at (x_f, y_f) from its hip's projection (heading frame) with
        leg length ``r`` (the kinematic transformation of Sec. V), clipped to the joint ranges."""
        hx, hy = hip_angles_to_foot(rot, x_f, y_f, r)
        (hx_low, hx_high), (hy_low, hy_high) = self._hx_range, self._hy_range
        hx = hx_low if hx < hx_low else hx_high if hx > hx_high else hx
        return hx, (hy_low if hy < hy_low else hy_high if hy > hy_high else hy)

    # -------------------------------------------------------------------- act
    def act(self, observation: np.ndarray) -> np.ndarray:
        """One control step: the estimates, Table I's state, then the hip torques and leg lengths of
        the support and the recovery pair, as the normalized action. The step's arithmetic is on
        plain floats (``math``; :mod:`~baselines.quadruped.leg_kinematics`): four legs are too few for
        numpy to pay for its calls."""
        o = self.checked_observation(observation)
        x = o.tolist()
        k_pitch, k_roll, k_pitch_rate, k_roll_rate = self._k_attitude
        attitude = (x[k_pitch], x[k_roll], x[k_pitch_rate], x[k_roll_rate])  # pitch, roll and their rates
        hx, hy, hx_rate, hy_rate, w, r, rs, rs_rate, switches = [x[s] for s in self._leg_slices]
        contact = [v > 0.5 for v in switches]
        cmd, yaw_command = self._command(x)
        rot = rotation_rows(attitude[0], attitude[1])
        feet = soles_in_heading_frame(self._hip_rows, hx, hy, r, rot)  # soles from the COM, heading frame
        v_est = self._velocity_estimate(x, feet, contact)
        self._update_heading(o, feet, contact, yaw_command)

        # ---- Table I: state transitions, triggered by events of the support pair
        self._time += self.dt
        self._time_in_state += self.dt
        self._roll = attitude[1]
        self._advance_state(contact, rs, rs_rate, w)
        j = 0 if self.state <= 5 else 1  # the support pair: pairs[j]; the recovery pair: pairs[1 - j]
        phase = (self.state - 1) % 5 + 1
        a, b = self.pairs[j]
        on_ground = contact[a] or contact[b]  # the support pair touches the ground
        self._average_velocity(phase, on_ground, v_est)

        tau_x, tau_y = [0.0] * 4, [0.0] * 4
        hips = (hx, hy, hx_rate, hy_rate)
        self._support_hips(phase, j, on_ground, attitude, hips, r, yaw_command, tau_x, tau_y)
        self._recovery_hips(phase, j, rot, cmd, yaw_command, hips, tau_x, tau_y)
        w_d = self._leg_lengths(phase, j, contact, attitude, w, r, feet)
        action = self._action(tau_x, tau_y, w_d)
        return action

    def _command(self, x: list[float]) -> tuple[tuple[float, float], float]:
        """The speed command the controller follows (forward, sideways; m/s) and the yaw-rate command."""
        k_forward, k_lateral = self._k_command
        cmd = (x[k_forward], x[k_lateral])
        yaw_command = x[self._k_yaw_command] if self._k_yaw_command is not None else 0.0
        step = self._command_step
        if step is not None:
            # (addition, pace) the speed command the controller follows moves toward the
            # joystick's at no more than command_slew (m/s per s): a step in the command asks a
            # lateral pair for one big sideways step, on top of the sway, which it cannot catch
            s_x, s_y = (float(v) for v in self._slewed_command)
            cmd = (s_x + min(max(cmd[0] - s_x, -step), step), s_y + min(max(cmd[1] - s_y, -step), step))
            self._slewed_command = cmd
        self._last_command = cmd
        return cmd, yaw_command

    def _velocity_estimate(self, x: list[float], feet: list[list[float]], contact: list[bool]) -> tuple[float, float]:
        """The velocity estimate (Sec. V): the observation's, else from the feet fixed in stance (hip
        kinematics and gyro), the mean over the feet down now and one step before; held otherwise."""
        if self._k_estimate is not None:
            return x[self._k_estimate[0]], x[self._k_estimate[1]]
        if self._prev_feet is not None:
            before = self._prev_contact.tolist()
            both = [leg for leg in range(4) if contact[leg] and before[leg]]
            if both:
                prev = self._prev_feet.tolist()
                n = len(both)
                d_x = sum(feet[leg][0] - prev[leg][0] for leg in both) / n
                d_y = sum(feet[leg][1] - prev[leg][1] for leg in both) / n
                self._est_v = (-d_x / self.dt, -d_y / self.dt)
        return self._est_v

    def _update_heading(self, o: np.ndarray, feet: list[list[float]], contact: list[bool], yaw_command: float) -> None:
        """Step the heading estimate (:meth:`HeadingEstimate.update`, on the state before this step's
        transition) and keep this step's soles and foot switches as the last ones (arrays)."""
        feet_now, contact_now = np.array(feet), np.array(contact)
        self.heading_estimate.update(
            o,
            feet_now,
            self._prev_feet,
            contact_now,
            self._prev_contact,
            yaw_command,
            self.stance_time,
            self.support_pair,
            (self.state - 1) % 5 + 1 in (2, 3),
        )
        self._prev_feet = feet_now
        self._prev_contact = contact_now

    def _average_velocity(self, phase: int, on_ground: bool, v_est: tuple[float, float]) -> None:
        """The velocity of eqs. (3)-(4): forward, the estimate averaged over the last stance; sideways,
        averaged over the thrust phase (a running average while it lasts; see the module docstring);
        and the average over the whole step, lift-off to lift-off, flight included (held in flight,
        as the paper assumes): the mean running speed, which the slow integral term regulates."""
        v_x, v_y = v_est
        if phase != 5 and on_ground:
            self._stance_sum += v_x
            self._stance_n += 1
            if phase == 3:
                self._thrust_sum += v_y
                self._thrust_n += 1
                self.velocity[1] = self._thrust_sum / self._thrust_n
                if self.params["thrust_velocity"]:
                    # (addition, pace) the forward velocity of eq. (3) also averaged over the thrust
                    self._thrust_forward_sum += v_x
                    self.velocity[0] = self._thrust_forward_sum / self._thrust_n
        sum_x, sum_y = self._vstep_sum
        self._vstep_sum = (sum_x + v_x, sum_y + v_y)
        self._vstep_n += 1

    # ------------------------------------------------------------ support pair
    def _support_hips(self, phase, j, on_ground, attitude, hips, r, yaw_command, tau_x, tau_y) -> None:
        """The hip torques of the support pair ``pairs[j]`` (into ``tau_x``, ``tau_y``): the attitude
        and heading servos in states 2-3 (and, ``servo_whole_stance``, 1 and 4 on the ground), the
        hold in flight; zero otherwise (Table I)."""
        p = self.params
        # (addition, pace) servo_whole_stance: the attitude servo also in loading and unloading
        # while the pair touches the ground (Table I: zero hip torque); a lateral pair supports
        # the body half the hip spacing to the side, which rolls it fast while the torque is off
        whole = p["servo_whole_stance"] and phase in (1, 4) and on_ground
        if phase in (2, 3) or whole:
            # eqs. (5)-(6): erect the body about the virtual hip; shared by the pair (eq. (23)).
            # hip_x > 0 pitches the body nose down, hip_y > 0 rolls it right side up (negative
            # roll), hence the sign of the roll servo relative to eq. (6).
            pitch, roll, pitch_rate, roll_rate = attitude
            if self._rhythmic_pitch and on_ground:
                # (addition, bound) on the ground only: the start-up thrust keeps eq. (5)
                u_x = self._rhythmic_pitch_servo(pitch, pitch_rate)
            else:
                u_x = -p["k_p_pitch"] * pitch - p["k_v_pitch"] * pitch_rate
            roll_d, roll_rate_d = self._rocking_roll(j) if p["roll_rocking"] else (0.0, 0.0)
            u_y = p["k_p_roll"] * (roll - roll_d) + p["k_v_roll"] * (roll_rate - roll_rate_d)
            if p["roll_gain_scale"] != 1.0:
                u_y *= p["roll_gain_scale"]  # (addition, pace) a stiffer roll servo (module docstring)
            # (addition, bound) roll_by_length: roll by the legs' lengths instead, see _leg_lengths
            half_y = 0.0 if p["roll_by_length"] else 0.5 * u_y
            for leg in self.pairs[j]:
                tau_x[leg] = 0.5 * u_x
                tau_y[leg] = half_y
            self._heading_servo(j, r, yaw_command, tau_x, tau_y)
        elif phase == 5:
            # "don't move hip": hold the angles the legs had when they left the ground
            self._hold(self.pairs[j], hips, tau_x, tau_y)
        # phases 1 and 4: zero hip torque on the support pair

    def _rocking_roll(self, j: int) -> tuple[float, float]:
        """(addition, pace) eq. (6) with a rhythmic desired roll and roll rate instead of a fixed
        upright one (Discussion: "it does not seem wise to servo the body to a fixed upright
        posture during stance"): from the roll at touchdown to its mirror image at lift-off,
        phi_d = phi_td cos(pi t / T_s), so each stance rocks the body as the last one did the other
        way; phi_td is taken only with the support side down and clipped to roll_rocking (rad)."""
        side = self._pair_side[j]
        amplitude = min(max(-side * self.touchdown_roll, 0.0), self.params["roll_rocking"])
        omega = math.pi / max(self.stance_time, self.dt)
        tau = min(self._time - self._touchdown_time, self.stance_time)
        return -side * amplitude * math.cos(omega * tau), side * amplitude * omega * math.sin(omega * tau)

    def _heading_servo(self, j: int, r: list[float], yaw_command: float, tau_x, tau_y) -> None:
        """The heading servo of the support pair ``pairs[j]``, added to its hip torques."""
        # Heading (an addition; the paper controls no yaw): with two feet pinned, the axial
        # leg forces make yaw unstable (a yawed body splays the legs sideways in opposite
        # directions, and the leg forces then push the hips further the same way). Equal and
        # opposite sideways hip torques (no net roll torque) servo the heading error; with the
        # feet pinned, a heading error e splays the pair by the antisymmetric sideways hip
        # angle a = sum_i s_i hy_i / 2 = -g e (s_i = +1 front, -1 rear leg; g = |x_hip| / r),
        # and the gains act on that angle.
        p = self.params
        heading = self.heading_estimate
        a, b = self.pairs[j]
        error = heading.heading - heading.heading_reference
        u_yaw = p["k_p_yaw"] * error + p["k_v_yaw"] * (heading.yaw_rate - yaw_command)
        if p["heading_fore_aft"]:
            # (addition, bound) both legs of a bound pair sit at the same end of the body, so
            # equal sideways torques would roll it (and push that end sideways); equal and
            # opposite fore-aft torques of the left and right leg give the yaw torque instead
            # (a positive hip_x torque pushes its foot's end of the body back)
            tau_x[a] -= self._half_side[a] * u_yaw
            tau_x[b] -= self._half_side[b] * u_yaw
        else:
            g = self._pair_reach[j] / ((r[a] + r[b]) / 2)
            tau_y[a] += self._front_sign[a] * g * u_yaw
            tau_y[b] += self._front_sign[b] * g * u_yaw

    def _rhythmic_pitch_servo(self, pitch: float, pitch_rate: float) -> float:
        """Eq. (5) about a rhythmic reference (addition, bound; ``pitch_rhythm`` = w_b rad/s, 0 gives
        the level reference of eq. (5)), the virtual-hip torque clipped to ``pitch_torque_limit``.

        In the bound each stance reverses the pitch rate: the front pair lands rotating nose down
        and leaves rotating nose up, the rear pair the other way. The reference lets a stance of
        pair sign ``s`` (+1 front, -1 rear) take the rate from ``s w_b`` to ``-s w_b`` linearly over
        the pair's last stance time ``T_s``; its integral gives the pitch reference, which starts
        and ends at ``s w_b T_f / 2`` (``T_f``: last flight), so that the flight that follows takes
        the body to the mirror image and the oscillation is centred on level."""
        p = self.params
        j = 0 if self.state <= 5 else 1
        sign = self._pair_front[j]
        omega = p["pitch_rhythm"]
        t_s = max(self.pair_stance_time[j], self.dt)
        x = min((self._time - self._touchdown_time) / t_s, 1.0)
        rate_d = sign * omega * (1.0 - 2.0 * x)
        pitch_d = sign * omega * (0.5 * self.flight_time + t_s * (x - x * x))
        u = -p["k_p_pitch"] * (pitch - pitch_d) - p["k_v_pitch"] * (pitch_rate - rate_d)
        limit = p["pitch_torque_limit"]
        return min(max(u, -limit), limit)

    # ----------------------------------------------------------- recovery pair
    def _recovery_hips(self, phase, j, rot, cmd, yaw_command, hips, tau_x, tau_y) -> None:
        """The hip torques of the recovery pair ``pairs[1 - j]`` (into ``tau_x``, ``tau_y``): held in
        loading (and in the start-up with ``start_up_both_pairs``), else the foot placement."""
        p = self.params
        recovery = self.pairs[1 - j]
        if phase == 1 or (self._starting and p["start_up_both_pairs"]):
            self._hold(recovery, hips, tau_x, tau_y)  # "don't move hip B"
            return
        # eqs. (3)-(4) and (7)-(8): place both feet of the pair at the virtual-foot target
        x_f, y_f, half_turn = self._foot_target(cmd, yaw_command)
        r_land = p["L2"] + self._stroke
        hx, hy, hx_rate, hy_rate = hips
        k_p, k_v = p["k_p_hip"], p["k_v_hip"]
        for leg in recovery:
            # (addition) each foot lands turned by half the stance's commanded turn about the COM
            hip_x, hip_y, _ = self._hip_rows[leg]
            hx_d, hy_d = self._hip_targets(rot, x_f - half_turn * hip_y, y_f + half_turn * hip_x, r_land)
            # eq. (10): hip position servo
            if p["hip_rate_feedforward"]:
                rate_d = self._hip_target_rate(leg, hx_d)
                tau_x[leg] = -k_p * (hx[leg] - hx_d) - k_v * (hx_rate[leg] - rate_d)
            else:
                tau_x[leg] = -k_p * (hx[leg] - hx_d) - k_v * hx_rate[leg]
            tau_y[leg] = -k_p * (hy[leg] - hy_d) - k_v * hy_rate[leg]
            self._hold_valid[leg] = False

    def _foot_target(self, cmd: tuple[float, float], yaw_command: float) -> tuple[float, float, float]:
        """The virtual foot's target ``(x_f, y_f)`` from the virtual hip (heading frame), eqs. (3)-(4)
        plus the speed integral, and half the stance's commanded turn (rad; turning feed-forward)."""
        p = self.params
        v_x, v_y = self.velocity.tolist()
        turn = yaw_command if p["turn_feedforward"] else 0.0
        if turn:
            # (addition) the velocity in the heading frame of the coming stance
            angle = turn * (0.75 * self.stance_time + self.flight_time)
            ca, sa = math.cos(angle), math.sin(angle)
            v_x, v_y = ca * v_x + sa * v_y, -sa * v_x + ca * v_y
        e_x, e_y = v_x, v_y
        if p["stride_velocity"]:
            # (addition, pace) the feedback terms of eqs. (3)-(4) act on the mean velocity of
            # the last whole stride: the lateral velocity sways from step to step by design
            # ("running velocities ... would normally vary on alternate steps"); the neutral
            # point keeps the last step's velocity, sway included
            e_x, e_y = self.stride_mean_velocity.tolist()
        offset_x, offset_y = self.placement_offset.tolist()
        x_f = v_x * self.stance_time / 2.0 + p["k_x"] * (e_x - cmd[0]) + offset_x
        y_f = v_y * self.stance_time / 2.0 + p["k_y"] * (e_y - cmd[1]) + offset_y
        return x_f, y_f, turn * self.stance_time / 2.0

    def _hip_target_rate(self, leg: int, target: float) -> float:
        """Rate of a recovery leg's fore-aft hip target (addition, bound: ``hip_rate_feedforward``):
        the target is fixed in the heading frame, so in the body frame it turns with the body's
        pitch; the hip servo's damping acts on the error rate, not on the hip rate, and the foot
        keeps up with a pitching body."""
        last = self._previous_hip_target[leg]
        self._previous_hip_target[leg] = target
        return 0.0 if math.isnan(last) else (target - last) / self.dt

    def _hold(self, legs, hips, tau_x, tau_y) -> None:
        """The hold of Table I ("don't move hip"): the hips of ``legs`` servoed (eq. (10)) to the angles
        they had when the hold began, into ``tau_x``, ``tau_y``."""
        hx, hy, hx_rate, hy_rate = hips
        k_p, k_v = self.params["k_p_hip"], self.params["k_v_hip"]
        for leg in legs:
            self._previous_hip_target[leg] = math.nan
            if not self._hold_valid[leg]:
                self._held_hips[leg] = (hx[leg], hy[leg])
                self._hold_valid[leg] = True
            held_x, held_y = self._held_hips[leg]
            tau_x[leg] = -k_p * (hx[leg] - held_x) - k_v * hx_rate[leg]
            tau_y[leg] = -k_p * (hy[leg] - held_y) - k_v * hy_rate[leg]

    # ------------------------------------------------------------- leg lengths
    def _leg_lengths(self, phase, j, contact, attitude, w, r, feet) -> list[float]:
        """The four hydraulic-length set points (m): Table I's schedule, eq. (9)'s equalization in
        stance and the touchdown synchronization in flight."""
        p = self.params
        w_d = [p["L1"]] * 4  # "shorten B" / "keep B short"; in flight the support pair shortens
        a, b = self.pairs[j]
        c, d = self.pairs[1 - j]
        if phase == 5:  # the recovery pair lengthens for landing, in sync
            # touchdown synchronization: equal foot altitudes (differential about L2)
            dz = 0.5 * (feet[c][2] - feet[d][2])
            dw = 0.5 * (w[c] - w[d])
            w_d[c] = p["L2"] + dw + dz
            w_d[d] = p["L2"] - dw - dz
            return w_d
        mean = self._schedule[phase]
        if phase != 4 and p["landing_extension"] < math.inf and not self._starting:
            # (addition, bound) a pair that landed before it was lengthened for landing (Table I
            # state 5) is not lengthened under load: L2 at most landing_extension above its
            # length at touchdown, and the thrust L3 - L2 on top of that (Sec. V schedule; Sec. II
            # hopping height)
            top = self.touchdown_length + p["landing_extension"]
            mean = min(mean, top + (p["L3"] - p["L2"] if phase == 3 else 0.0))
        # eq. (9): servo the differential hydraulic length so both air springs (and so
        # the axial forces) become equal; the schedule sets the mean.
        both = contact[a] and contact[b]
        diff = 0.5 * (r[a] - r[b]) if both else 0.5 * (w[a] - w[b])
        left = self._pair_left[j]
        if p["roll_by_length"] and both and left:
            # (addition, bound) roll servo by the pair's differential leg length (the legs of
            # a bound pair stand side by side): the left leg shortens when the left side is up
            diff -= left * p["roll_by_length"] * (attitude[1] + 0.1 * attitude[3])
        w_d[a] = mean + diff
        w_d[b] = mean - diff
        if self._starting and p["start_up_both_pairs"]:
            # (addition, pace) the start-up thrust on all four legs: standing on a lateral
            # pair alone the body tips sideways before the first flight
            w_d[c] = w_d[d] = mean
        return w_d

    def _action(self, tau_x: list[float], tau_y: list[float], w_d: list[float]) -> np.ndarray:
        """The normalized action (:meth:`Controller.ctrl_to_action` on floats) of the hip torques and
        the hydraulic set points clipped to the hydraulic range (the set point is the extension).
        (The clips are written out: ``min``/``max`` calls cost several times more.)"""
        low, high = self._w_range
        ctrl = []
        for torque_x, torque_y, length in zip(tau_x, tau_y, w_d, strict=True):
            ctrl += (torque_x, torque_y, (low if length < low else high if length > high else length) - low)
        action = [(u - mid) / half for u, mid, half in zip(ctrl, self._ctrl_mid, self._ctrl_half, strict=True)]
        return np.array([-1.0 if a < -1.0 else 1.0 if a > 1.0 else a for a in action])

    # ----------------------------------------------------------------- Table I
    def _enter(self, state: int) -> None:
        self.state = state
        self._time_in_state = 0.0

    def _advance_state(self, contact, rs, rs_rate, w) -> None:
        """Table I's state transitions, triggered by events of the support pair (and, in flight, the
        touchdown of the recovery pair); ``rs``, ``rs_rate`` the air springs' lengths and rates."""
        p = self.params
        j = 0 if self.state <= 5 else 1
        a, b = self.pairs[j]  # the support pair
        c, d = self.pairs[1 - j]  # the recovery pair
        phase = (self.state - 1) % 5 + 1
        offset = 5 * j
        # Safeguard (not in Table I): if a sensor event never comes (e.g. a light, late
        # landing after a sudden command change leaves the springs unloaded), move on after
        # a time-out, so that the attitude servo of states 2-3 is not withheld indefinitely.
        # In a steady trot loading lasts 5-10 ms and compression about 0.1 s.
        if phase == 1:
            compression = ((self._stroke - rs[a]) + (self._stroke - rs[b])) / 2
            if compression > p["compression_threshold"] or self._time_in_state > p["loading_timeout"]:
                self._enter(offset + 2)  # "air springs shortened"
        elif phase == 2:
            if (rs_rate[a] + rs_rate[b]) / 2 > p["lengthening_rate"] or self._time_in_state > p["compression_timeout"]:
                self._enter(offset + 3)  # "air springs lengthening"
                self._thrust_sum, self._thrust_n = 0.0, 0  # a new thrust phase: a new average
                self._thrust_forward_sum = 0.0
        elif phase == 3:
            compression = ((self._stroke - rs[a]) + (self._stroke - rs[b])) / 2
            ready = not self._starting or self._time_in_state > p["start_up_time"]
            # (addition, bound) the recovery pair landing during thrust ends the thrust: a pitched
            # body puts the other pair on the ground before this one has left it
            early = p["early_exchange"] and not self._starting and (contact[c] or contact[d])
            if ready and (compression < p["full_length_threshold"] or early):
                self._starting = False
                self._enter(offset + 4)  # "air springs near full length"
        elif phase == 4:
            if not (contact[a] or contact[b]) or (p["early_exchange"] and (contact[c] or contact[d])):
                self._enter(offset + 5)  # "not touching ground" (or, early_exchange, the other pair down)
                self._end_stance(j)
        elif phase == 5:
            if contact[c] or contact[d]:
                self._enter(6 if self.state == 5 else 1)  # the other pair "touches ground": loading
                self._touchdown_time = self._time
                self.touchdown_length = (w[c] + w[d]) / 2  # the landing pair's (landing_extension)
                self.touchdown_roll = self._roll
                self.flight_time = self._time - self._liftoff_time
                self._hold_valid[a] = self._hold_valid[b] = False

    def _end_stance(self, j: int) -> None:
        """Lift-off of the support pair ``pairs[j]``: record T_s and the forward stance average (eqs.
        (3)-(4)), update the speed integral, start the next step's average."""
        p = self.params
        self._liftoff_time = self._time
        # stance over: record T_s and the forward stance average (eqs. (3)-(4))
        if self._touchdown_time > 0:
            self.stance_time = self._time - self._touchdown_time
            self.pair_stance_time[j] = self.stance_time
        if self._stance_n and not p["thrust_velocity"]:
            self.velocity[0] = self._stance_sum / self._stance_n
        self._stance_sum, self._stance_n = 0.0, 0
        self._update_speed_integral()
        self._vstep_sum = (0.0, 0.0)
        self._vstep_n = 0
        a, b = self.pairs[j]
        self._hold_valid[a] = self._hold_valid[b] = False

    def _update_speed_integral(self) -> None:
        """At a lift-off: the step's mean velocity and the speed integral ``placement_offset``."""
        p = self.params
        # Addition to eqs. (3)-(4) (k_i = 0 recovers the paper): a slow per-stride
        # integral of the speed error shifts the foot target, removing the steady
        # speed error that the paper reports ("rather poor" regulation).
        vstep_sum = np.array(self._vstep_sum)
        self.step_velocity = vstep_sum / max(self._vstep_n, 1)
        command = np.array(self._last_command)
        error = self.step_velocity - command
        if p["stride_velocity"]:
            # (addition, pace) the integral sees the whole-stride mean, not alternate steps
            last = self._previous_step_velocity
            self.stride_mean_velocity = self.step_velocity if last is None else 0.5 * (last + self.step_velocity)
            self._previous_step_velocity = self.step_velocity
            error = self.stride_mean_velocity - command
        # saturate (not gate) the error: limits wind-up while speeding up without
        # biasing the integral when the step speed oscillates about the command
        error = np.clip(error, -p["integral_band"], p["integral_band"])
        gain = p["k_i"]
        if p["stride_integral"]:
            # (addition, pace) the integral of the speed error is updated once per whole
            # stride (two steps, lift-off of pair A to the next) from the stride's mean
            # velocity, with its own gain, instead of per step: [Raibert86] Discussion, the
            # velocities "vary on alternate steps, so the control system should accommodate
            # those variations in a systematic way"; a per-step error of a pace swings by
            # +-0.3 m/s sideways, and clipped to integral_band its mean is biased to zero
            self._stride_sum += vstep_sum
            self._stride_n += self._vstep_n
            gain = 0.0
            if self.state == 5 and self._stride_n:
                error = self._stride_sum / self._stride_n - command
                error = np.clip(error, -STRIDE_BAND, STRIDE_BAND)
                gain = p["stride_integral"]
                self._stride_sum = np.zeros(2)
                self._stride_n = 0
        self.placement_offset = np.clip(self.placement_offset + gain * error, -p["max_offset"], p["max_offset"])
