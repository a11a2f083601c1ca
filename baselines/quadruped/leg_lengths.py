"""The legs' hydraulic lengths of [Raibert86]: the schedule of Sec. V, eq. (9) and touchdown sync.

The schedule ``L1 < L2 < L3`` (Sec. V, Table I): a recovering leg is shortened to ``L1`` ("shorten
B", "keep B short"), and so is the support pair in unloading and flight; a leg preparing for
landing or compressing under the body's load is set to ``L2``, and during thrust to ``L3``. In
stance the differential length of the support pair is servoed so that both air springs take the
same length, and so the same axial force (eq. (9), ``w_i,d = w_i + (r_s,i - r_s,j) / 2``; the
schedule sets the mean). In flight the landing pair's lengths are servoed so that both feet have
the same altitude (touchdown synchronization: the differential only, ``L2`` sets the mean). The
set points go to the environment's hydraulic position servo (eq. (10)).

Hooks (:class:`Hooks`): ``landing_extension``, ``roll_by_length`` (the bound),
``start_up_both_pairs`` (the pace).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from legged_envs.baselines.quadruped.body import Body
from legged_envs.baselines.quadruped.memory import Memory
from legged_envs.baselines.quadruped.params import Parameters


# ----------------------------------------------------------------------------------- hooks
def capped_lengthening(p: Parameters, m: Memory, phase: int, mean: float) -> float:
    """The bound's ``landing_extension`` (hopping height, Sec. II: the thrust "sustains the
    oscillation and regulates its amplitude"): a pair that landed before it was lengthened for
    landing (Table I lengthens the recovery pair to ``L2`` only in flight) is not lengthened under
    load. In loading and compression its mean length is at most its length at touchdown plus
    ``landing_extension``, in thrust that plus the thrust ``L3 - L2``; unloading and the start-up
    keep the schedule."""
    if phase != 4 and not m.starting:
        top = m.touchdown_length + p.landing_extension
        mean = min(mean, top + (p.L3 - p.L2 if phase == 3 else 0.0))
    return mean


def roll_by_length(p: Parameters, diff: float, left: float, attitude: tuple[float, float, float, float]) -> float:
    """The bound's ``roll_by_length``: roll servoed by the support pair's differential length on top
    of eq. (9) (the legs of a bound pair stand side by side; ``left`` +1 / -1 where the pair's first
    leg is the left / right one): the left leg shortens when the left side is up (roll plus 0.1 s of
    roll rate, ``roll_by_length`` m/rad). Only with both feet down."""
    return diff - left * p.roll_by_length * (attitude[1] + 0.1 * attitude[3])


def start_up_on_all_legs(m: Memory, w_d: list[float], recovery: tuple[int, int], mean: float) -> None:
    """The pace's ``start_up_both_pairs``: through the start-up the recovery pair extends with the
    support pair (to the schedule's mean) instead of shortening, so the first flight is a vertical
    hop; standing on a lateral pair alone the body would tip sideways before the first flight."""
    if m.starting:
        c, d = recovery
        w_d[c] = w_d[d] = mean


class Hooks(NamedTuple):
    """The named hooks of the leg-length schedule (``None``: the paper's schedule)."""

    #: the bound: ``(p, m, phase, mean) -> mean`` in stance (:func:`capped_lengthening`)
    landing_extension: Callable[[Parameters, Memory, int, float], float] | None
    #: the bound: ``(p, diff, left, attitude) -> diff`` with both feet down (:func:`roll_by_length`)
    roll_by_length: Callable[..., float] | None
    #: the pace: ``(m, w_d, recovery, mean)`` in stance (:func:`start_up_on_all_legs`)
    start_up_both_pairs: Callable[..., None] | None


def hooks(p: Parameters) -> Hooks:
    """The hooks that ``p`` turns on."""
    return Hooks(
        landing_extension=capped_lengthening if p.landing_extension < math.inf else None,
        roll_by_length=roll_by_length if p.roll_by_length else None,
        start_up_both_pairs=start_up_on_all_legs if p.start_up_both_pairs else None,
    )


# ---------------------------------------------------------------------------- the lengths
def leg_lengths(
    p: Parameters,
    body: Body,
    hooks: Hooks,
    m: Memory,
    phase: int,
    j: int,
    contact: list[bool],
    attitude: tuple[float, float, float, float],
    w: list[float],
    r: list[float],
    feet: list[list[float]],
) -> list[float]:
    """The four hydraulic-length set points (m; legs 0..3) with ``pairs[j]`` supporting in
    ``phase`` (1..5) of Table I: ``w`` the hydraulic and ``r`` the leg lengths, ``feet`` the soles
    from the COM (heading frame)."""
    w_d = [p.L1] * 4  # "shorten B" / "keep B short"; in flight the support pair shortens
    a, b = body.pairs[j]
    c, d = body.pairs[1 - j]
    if phase == 5:  # "lengthen B for landing", both feet at the same altitude
        dz = 0.5 * (feet[c][2] - feet[d][2])
        dw = 0.5 * (w[c] - w[d])
        w_d[c] = p.L2 + dw + dz
        w_d[d] = p.L2 - dw - dz
        return w_d
    mean = p.L3 if phase == 3 else p.L1 if phase == 4 else p.L2  # loading and compression: L2
    if hooks.landing_extension is not None:
        mean = hooks.landing_extension(p, m, phase, mean)
    # eq. (9): with both feet down the differential of the leg lengths r = w + r_s about the mean
    # makes the air springs equal; with one, the hydraulic lengths keep their difference
    both = contact[a] and contact[b]
    diff = 0.5 * (r[a] - r[b]) if both else 0.5 * (w[a] - w[b])
    left = body.pair_left[j]
    if hooks.roll_by_length is not None and both and left:
        diff = hooks.roll_by_length(p, diff, left, attitude)
    w_d[a] = mean + diff
    w_d[b] = mean - diff
    if hooks.start_up_both_pairs is not None:
        hooks.start_up_both_pairs(m, w_d, (c, d), mean)
    return w_d
