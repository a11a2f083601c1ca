"""Table I of [Raibert86]: the finite state sequence that runs the two virtual legs.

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

The transitions are triggered by events of the support pair (in flight, by the touchdown of the
recovery pair). :func:`advance_state` steps the machine; at the support pair's lift-off it records
the stance's duration ``T_s`` (eqs. (3)-(4)) and closes the step's averages
(:func:`~legged_envs.baselines.quadruped.foot_placement.end_of_step`).

Additions, on every gait: the start-up from standing enters "thrust A" (A extends, B shortens) and
holds it at least ``start_up_time``; loading and compression end after ``loading_timeout`` and
``compression_timeout`` if their sensor event never comes (each longer than the state lasts in a
steady trot: measured in commit 454c45d; the figures: this docstring at cb2eb3e). Hook
(:class:`Hooks`): ``early_exchange`` (the bound).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

from legged_envs.baselines.quadruped import foot_placement
from legged_envs.baselines.quadruped.body import Body
from legged_envs.baselines.quadruped.memory import Memory
from legged_envs.baselines.quadruped.params import Parameters


def recovery_pair_down(contact: list[bool], c: int, d: int) -> bool:
    """The bound's ``early_exchange``: the recovery pair (legs ``c``, ``d``) touching the ground ends
    the support pair's thrust or unloading, and the exchange of Table I proceeds. A pitched body
    puts the other end's pair on the ground before this one has left it ("the control system might
    be extended to tolerate the pitching motions", Sec. IV)."""
    return contact[c] or contact[d]


class Hooks(NamedTuple):
    """The named hooks of Table I (``None``: the paper's machine)."""

    #: the bound: ``(contact, c, d) -> bool``, the recovery pair is down (:func:`recovery_pair_down`)
    early_exchange: Callable[[list[bool], int, int], bool] | None


def hooks(p: Parameters) -> Hooks:
    """The hooks that ``p`` turns on."""
    return Hooks(early_exchange=recovery_pair_down if p.early_exchange else None)


def enter(m: Memory, state: int) -> None:
    m.state = state
    m.time_in_state = 0.0


def advance_state(
    p: Parameters,
    body: Body,
    hooks: Hooks,
    placement: foot_placement.Hooks,
    m: Memory,
    contact: list[bool],
    rs: list[float],
    rs_rate: list[float],
    w: list[float],
) -> None:
    """One step of Table I: the transition the support pair's events trigger, if any (``contact``
    the foot switches, ``rs``, ``rs_rate`` the air springs' lengths and rates, ``w`` the hydraulic
    lengths, legs 0..3)."""
    j = 0 if m.state <= 5 else 1
    a, b = body.pairs[j]  # the support pair
    c, d = body.pairs[1 - j]  # the recovery pair
    phase = (m.state - 1) % 5 + 1
    offset = 5 * j
    exchange = hooks.early_exchange
    if phase == 1:
        compression = ((body.stroke - rs[a]) + (body.stroke - rs[b])) / 2
        if compression > p.compression_threshold or m.time_in_state > p.loading_timeout:
            enter(m, offset + 2)  # "air springs shortened"
    elif phase == 2:
        if (rs_rate[a] + rs_rate[b]) / 2 > p.lengthening_rate or m.time_in_state > p.compression_timeout:
            enter(m, offset + 3)  # "air springs lengthening"
            foot_placement.start_thrust(m)
    elif phase == 3:
        compression = ((body.stroke - rs[a]) + (body.stroke - rs[b])) / 2
        ready = not m.starting or m.time_in_state > p.start_up_time
        early = exchange is not None and not m.starting and exchange(contact, c, d)
        if ready and (compression < p.full_length_threshold or early):
            m.starting = False
            enter(m, offset + 4)  # "air springs near full length"
    elif phase == 4:
        if not (contact[a] or contact[b]) or (exchange is not None and exchange(contact, c, d)):
            enter(m, offset + 5)  # "not touching ground" (or, early_exchange, the other pair down)
            end_stance(p, placement, m, body.pairs[j], j)
    elif phase == 5:
        if contact[c] or contact[d]:
            enter(m, 6 if m.state == 5 else 1)  # the other pair "touches ground": loading
            m.touchdown_time = m.time
            m.touchdown_length = (w[c] + w[d]) / 2
            m.flight_time = m.time - m.liftoff_time
            m.hold_valid[a] = m.hold_valid[b] = False


def end_stance(p: Parameters, placement: foot_placement.Hooks, m: Memory, pair: tuple[int, int], j: int) -> None:
    """The lift-off of the support pair ``pair`` (``pairs[j]``): record ``T_s`` (not at the end of
    the start-up, which began with no touchdown: ``T_s`` stays ``initial_stance_time``), close the
    step's velocity averages and the speed integral, and release the pair's hips from their hold."""
    m.liftoff_time = m.time
    if m.touchdown_time > 0:
        m.stance_time = m.time - m.touchdown_time
        m.pair_stance_time[j] = m.stance_time
    foot_placement.end_of_step(p, placement, m)
    a, b = pair
    m.hold_valid[a] = m.hold_valid[b] = False
