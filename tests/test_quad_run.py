"""QuadRun-v0: the gait schedule, the one-hot gait of the observation and the gait-choosing expert.

Short runs only (each test well under 20 s on one core); the 60 s ramp is
``python -m legged_envs.train.studies.quadruped.gait_choice`` (reports/quadruped/gait_choice.md).
"""

from __future__ import annotations

import os
import pickle

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest

import legged_envs  # noqa: F401
from legged_envs import baselines
from legged_envs.baselines.quadruped.gait_choice import CHANGE_SPEED_ERROR, GaitChoiceController
from legged_envs.quadruped import (
    GAIT_NAMES,
    GAITS,
    QUAD_RUN_GAIT_HYSTERESIS,
    QUAD_RUN_GAIT_SCHEDULE,
    QUAD_RUN_TOP_SPEED,
    RUN_GAITS,
    QuadRunEnv,
)
from legged_envs.rollout import run_episode
from legged_envs.train.studies.quadruped.gait_choice import ramp_command

SCHEDULE = (("trot", 0.0), ("pace", 0.5), ("bound", 0.9))


def one_hot(obs: np.ndarray) -> np.ndarray:
    return obs[-len(GAIT_NAMES) :]


def test_observation_names_and_design_constants():
    env = gym.make("QuadRun-v0").unwrapped
    assert env.observation_names[-3:] == ("gait_trot", "gait_pace", "gait_bound")
    assert env.observation_space.shape == (len(env.observation_names),) == (48,)
    c = env.design_constants
    assert c["gait_pairs"] == GAITS and c["gait_names"] == RUN_GAITS
    assert c["gait_schedule"] == QUAD_RUN_GAIT_SCHEDULE
    assert c["gait_hysteresis"] == QUAD_RUN_GAIT_HYSTERESIS
    np.testing.assert_array_equal(env.command_range[1], (0.0, 0.0))  # lateral fixed
    np.testing.assert_array_equal(env.command_range[0], (0.0, QUAD_RUN_TOP_SPEED))
    # another schedule: the top of its last gait's command range and the plain hysteresis
    other = QuadRunEnv(gait_schedule=SCHEDULE)
    assert other.command_range[0, 1] == 1.2 and other.design_constants["gait_hysteresis"] == 0.1
    short = QuadRunEnv(include_velocity_estimate=False)
    assert short.observation_space.shape == (45,) and short.observation_names[-3:] == GAIT_NAMES


def test_schedule_with_hysteresis_sets_the_one_hot_and_info_gait():
    """Up at a from-speed, down below it minus the hysteresis (0.1 m/s), several levels at once."""
    env = QuadRunEnv(gait_schedule=SCHEDULE, command_range=((0.0, 1.5), (0.0, 0.0)))
    obs, info = env.reset(seed=0, options={"command": [0.7, 0.0]})
    assert info["gait"] == "pace" and one_hot(obs).tolist() == [0.0, 1.0, 0.0]
    expected = [
        (0.2, "trot"),
        (0.45, "trot"),
        (0.5, "pace"),
        (0.45, "pace"),  # hysteresis: stays until below 0.4
        (0.39, "trot"),
        (1.0, "bound"),  # two levels up at once
        (0.85, "bound"),
        (0.79, "pace"),
        (0.1, "trot"),  # two levels down at once
        (0.9, "bound"),
    ]
    zero = np.zeros(env.action_space.shape)
    for speed, gait in expected:
        env.set_command([speed, 0.0])
        obs, _, _, _, info = env.step(zero)
        assert info["gait"] == gait, speed
        assert info["gait_index"] == RUN_GAITS.index(gait)
        assert one_hot(obs).tolist() == [float(g == gait) for g in RUN_GAITS]
    twin = pickle.loads(pickle.dumps(env))  # the schedule's memory travels
    env.set_command([0.85, 0.0])
    twin.set_command([0.85, 0.0])
    assert env.step(zero)[4]["gait"] == twin.step(zero)[4]["gait"] == "bound"


@pytest.mark.parametrize(
    "bad",
    [
        (),
        "trot",
        (("trot", 0.0), ("gallop", 1.0)),
        (("trot", 0.2), ("pace", 0.8)),  # does not start from 0
        (("trot", 0.0), ("pace", 0.8), ("bound", 0.7)),  # not increasing
        (("trot", 0.0), ("pace", 0.05)),  # closer than the hysteresis
        (("trot", 0.0), ("trot", 0.8)),
        (("trot", 0.0), ("pace", float("nan"))),
        (("trot",),),
    ],
)
def test_bad_gait_schedule_is_refused_in_one_line_naming_the_keyword(bad):
    with pytest.raises(ValueError, match="gait_schedule") as error:
        gym.make("QuadRun-v0", gait_schedule=bad)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), "wide"])
def test_bad_gait_hysteresis_is_refused_naming_the_keyword(bad):
    with pytest.raises(ValueError, match="gait_hysteresis") as error:
        gym.make("QuadRun-v0", gait_hysteresis=bad)
    assert "\n" not in str(error.value)


def test_expert_is_the_gait_choice_controller_and_runs_and_tracks():
    """Default schedule, 8 s at 1.0 m/s: no fall, the mean forward speed over the last 3 s within
    0.1 m/s of the command (measured: trot, within 0.006 m/s, seeds 0-2, mujoco 4.2.0; the trot's
    command slewed at ``TROT_COMMAND_SLEW``)."""
    env = gym.make("QuadRun-v0", max_episode_steps=1600)
    expert = baselines.make_expert(env)
    assert isinstance(expert, GaitChoiceController)
    trace = run_episode(env, expert, seed=0, options={"command": [1.0, 0.0]})
    assert not trace.terminated and trace.duration == pytest.approx(8.0)
    last = trace.time > 5.0
    assert abs(trace["forward_velocity"][last].mean() - 1.0) < 0.1
    gait = RUN_GAITS[int(trace["gait_index"][-1])]
    assert expert.gait == gait


def test_ramp_command_shape():
    assert ramp_command(0.0, 60.0, 1.5) == 0.0
    assert ramp_command(15.0, 60.0, 1.5) == pytest.approx(0.75)
    assert ramp_command(30.0, 60.0, 1.5) == pytest.approx(1.5)
    assert ramp_command(45.0, 60.0, 1.5) == pytest.approx(0.75)
    assert ramp_command(60.0, 60.0, 1.5) == 0.0


#: the gait change the test runs: to ``CHANGE_GAIT`` at ``CHANGE_SPEED`` m/s and back to the trot
#: below it (a speed where the expert runs that gait: reports/quadruped/cost_of_transport.md)
CHANGE_GAIT, CHANGE_SPEED = "pace", 0.6


def test_expert_changes_gait_at_a_flight_and_back_without_falling():
    """Trot at 0.5 m/s, at 3 s the command 0.6 m/s asks for the pace, at 8 s 0.4 m/s the trot
    again (schedule trot, then the pace from 0.55 m/s). Measured (seeds 0-2, the pace expert with
    roll_gain_scale 2.5, the hand-over flight unsynchronized, mujoco 4.2.0): each change 0.005-0.31 s
    after the command step, at a flight of the gait left (state 5 or 10); largest |roll| in the
    second after the change 5.8-6.0 deg (to the pace) and 4.4-4.5 deg (back to the trot); no fall.
    Bounds asserted: 1.0 s and 25 deg."""
    schedule = (("trot", 0.0), (CHANGE_GAIT, CHANGE_SPEED - 0.05))
    env = gym.make("QuadRun-v0", gait_schedule=schedule, max_episode_steps=2200)
    expert = baselines.make_expert(env)
    dt = env.unwrapped.dt
    steps = ((0.0, 0.5), (3.0, CHANGE_SPEED), (8.0, 0.4))
    states_at_change = []

    def hook(step, obs, action, reward, info, env):
        t = (step + 1) * dt
        env.unwrapped.set_command([[v for t0, v in steps if t >= t0 - 1e-9][-1], 0.0])
        info["controller_gait"] = RUN_GAITS.index(expert.gait)
        if expert.changes and len(states_at_change) < len(expert.changes):
            states_at_change.append(expert.controllers[expert.changes[-1][1]].state)

    trace = run_episode(env, expert, seed=0, options={"command": [0.5, 0.0]}, on_step=hook)
    assert not trace.terminated and trace.duration == pytest.approx(11.0)
    assert [(a, b) for _, a, b in expert.changes] == [("trot", CHANGE_GAIT), (CHANGE_GAIT, "trot")]
    for (t, _, _), t_command in zip(expert.changes, (3.0, 8.0), strict=True):
        assert t_command < t < t_command + 1.0
        after = (trace.time > t) & (trace.time < t + 1.0)
        assert np.degrees(np.abs(trace["roll"][after]).max()) < 25.0
    assert all(s in (5, 10) for s in states_at_change)
    # the controller runs what the observation asks for once the change is made
    asked, run = trace["gait_index"], trace["controller_gait"]
    settled = np.ones(len(trace), dtype=bool)
    for t, _, _ in expert.changes:
        settled &= ~((trace.time > t - 1.0) & (trace.time < t + 0.01))
    np.testing.assert_array_equal(asked[settled], run[settled])


def test_take_over_hands_the_shared_memory_to_the_new_gait():
    """``QuadrupedController.take_over`` (a change of gait): the memory the gaits share is copied
    (``memory.SHARED``; arrays copied, not shared), the new gait is out of its start-up in the flight
    state given, its speed integral from zero, its slew-limited command from the old one's (the trot
    of QuadRun-v0 slews its command), each pair's T_s the last stance's, the heading estimate
    continued; the old controller's memory is left as it was."""
    from legged_envs.baselines.quadruped.memory import SHARED

    env = QuadRunEnv()
    expert = GaitChoiceController(env.design_constants)
    trot, pace = expert.controllers["trot"], expert.controllers["pace"]
    obs, _ = env.reset(seed=0, options={"command": [0.5, 0.0]})
    for _ in range(400):
        obs, *_ = env.step(trot.act(obs))
    assert trot.memory.placement_offset.any() and trot.heading != 0.0
    before = {name: getattr(trot.memory, name) for name in SHARED}
    pace.take_over(trot, state=10)
    new, old = pace.memory, trot.memory
    assert new is not old
    for name in SHARED:
        np.testing.assert_array_equal(getattr(new, name), getattr(old, name))
        if isinstance(getattr(old, name), np.ndarray):
            assert getattr(new, name) is not getattr(old, name)
        assert getattr(old, name) is before[name]
    assert (new.state, new.time_in_state, new.starting) == (10, 0.0, False)
    assert not new.placement_offset.any()
    assert new.pair_stance_time == [old.stance_time, old.stance_time]
    assert new.slewed_command == old.slewed_command != (0.0, 0.0)
    assert (pace.heading, pace.heading_reference) == (trot.heading, trot.heading_reference)


@pytest.mark.parametrize("asked", RUN_GAITS)
def test_gait_reward_term_rewards_the_pairs_asked_for(asked):
    """The trot expert (trot pairs) at 1 m/s for 5 s on a schedule of one gait: the mean unweighted
    gait term after 1 s is 0.99 when the trot is asked for, 0.31 for the pace or the bound
    (measured, seed 0); asserted > 0.9 and < 0.5."""
    from legged_envs.baselines.quadruped.virtual_leg import QuadrupedController

    env = QuadRunEnv(gait_schedule=((asked, 0.0),), gait_reward_weight=1.0)
    trot = QuadrupedController({**env.design_constants, "gait": "trot", "pairs": GAITS["trot"]})
    trace = run_episode(env, trot, seed=0, options={"command": [1.0, 0.0]}, max_steps=1000)
    assert not trace.terminated
    share = trace["reward_gait"][trace.time > 1.0].mean()
    assert share > 0.9 if asked == "trot" else share < 0.5


def test_gait_choice_controller_refuses_bad_keywords_and_other_envs():
    constants = QuadRunEnv().design_constants
    for bad in ("middle", {("bound", "trot"): "side"}):
        with pytest.raises(ValueError, match="landing_leg"):
            GaitChoiceController(constants, landing_leg=bad)
    with pytest.raises(ValueError, match="min_gait_time"):
        GaitChoiceController(constants, min_gait_time=-1.0)
    with pytest.raises(ValueError, match="gait_kwargs"):
        GaitChoiceController(constants, gait_kwargs={"gallop": {}})
    with pytest.raises(ValueError, match="gait_pairs"):
        GaitChoiceController(gym.make("QuadTrot-v0").unwrapped.design_constants)


def test_cheapest_schedule_follows_the_chosen_cost_and_positive_work_is_measured():
    # rows of the cost report: the schedule follows the cheaper gait per speed under either cost
    from legged_envs.train.studies.quadruped.cost_of_transport import cheapest_schedule, measure_one

    def row(gait, speed, cot, positive):
        return {
            "gait": gait,
            "speed": speed,
            "runs": True,
            "cost_of_transport": cot,
            "positive_cost_of_transport": positive,
        }

    rows = [
        row("trot", 0.5, 1.0, 0.6),
        row("pace", 0.5, 1.5, 0.9),
        row("trot", 1.0, 1.2, 0.9),
        row("pace", 1.0, 1.4, 0.7),
    ]
    assert cheapest_schedule(rows)[1] == [("trot", 0.0)]
    assert cheapest_schedule(rows, key="positive_cost_of_transport")[1] == [("trot", 0.0), ("pace", 0.75)]
    # a short trot: the positive work is a part of the |work| the suite's cost of transport counts
    # (measured, 0.5 m/s, 3 s from 1 s, seed 0: 0.48 of it; the bound at 1.0 m/s 0.39)
    run = measure_one("trot", 0.5, 0, 3.0, 1.0)
    share = run["positive_cost_of_transport"] / run["cost_of_transport"]
    assert 0.3 < share < 0.7
    assert (
        run["in_range"] and 0.6 < run["stride_period"] < 0.9
    )  # measured 0.78 s (60 s, legged_envs.train.studies.quadruped.gaits)


def test_cost_of_transport_beyond_a_gaits_range_widens_the_command_and_stops_where_it_stops_running():
    """``--beyond``: a speed above the bound's 1.2 m/s range is commanded (the env's range widened)
    and marked; the sweep above the range stops after two speeds in a row where the gait does not
    run. Measured (3 s runs from 1 s, seed 0): the bound runs at 1.6 m/s (mean 1.59) and 2.2 m/s
    (1.90, inside the 15 % tolerance); at 3.2 m/s it runs 2.44 m/s (missed); at 4.2 m/s it falls at
    1.4 s; 5.2 m/s, after two misses in a row, is not run."""
    import argparse

    from legged_envs.train.studies.quadruped.cost_of_transport import measure_beyond, measure_one, summarize

    run = measure_one("bound", 1.6, 0, 3.0, 1.0)
    assert run["survived"] and not run["in_range"] and abs(run["mean_speed"] - 1.6) < 0.15
    runs = measure_beyond(["bound"], argparse.Namespace(step=1.0, beyond=5.5, seeds=1, seconds=3.0, settle=1.0))
    assert [r["speed"] for r in runs] == [2.2, 3.2, 4.2]
    assert [row["runs"] for row in summarize(runs)] == [True, False, False]
    assert not runs[2]["survived"]


def test_gait_plot_pairs_follow_the_gait_run(tmp_path):
    """The Figs. 13-14 plot of a QuadRun-v0 episode draws each pair of the gait being run. On an 8 s
    ramp 0 -> 0.6 -> 0 m/s with the pace from 0.3 m/s (trot -> pace -> trot), the two legs of the
    plotted pair A are in the same contact state in 99.5 % of the trot's steps and 99.2 % of the
    pace's (measured, mujoco 4.2.0); with the trot's pairing kept through the pace, 12 %. The test
    asks for more than 95 %."""
    from legged_envs.train.gait_plots.quadruped import plot_gait, step_pairs
    from legged_envs.train.studies.quadruped.gait_choice import run_ramp

    trace = run_ramp(8.0, 0.6, 0, env_kwargs={"gait_schedule": (("trot", 0.0), ("pace", 0.3))})
    pairs, gaits = step_pairs(trace)
    assert list(gaits) == ["trot", "pace"]
    contact = np.stack([trace.observation(f"foot_contact_{leg}") for leg in range(1, 5)], axis=1) > 0.5
    rows = np.arange(len(trace))
    together = contact[rows, pairs[:, 0, 0]] == contact[rows, pairs[:, 0, 1]]
    for gait, steps in gaits.items():
        assert np.all(pairs[steps] == np.asarray(GAITS[gait])), gait
        assert together[steps].mean() > 0.95, gait
    plot_gait(trace, tmp_path / "run.png")
    assert (tmp_path / "run.png").stat().st_size > 10_000


def test_default_schedule_trots_then_bounds_at_high_speed_and_back_without_falling():
    """``QuadRun-v0`` as registered, its expert on a 30 s ramp 0 -> 2.6 -> 0 m/s (twice as steep as
    the report's 60 s ramp): the trot, the bound from 2.25 m/s going up, the trot again below
    1.1 m/s going down (the default hysteresis), once the bound has slowed to 1.2 m/s
    (``MAX_LEAVING_SPEED``; on this steep ramp it lags the command). Measured (mujoco 4.2.0, seeds
    0-2): changes at 13.07-13.11 s (command 2.27 m/s, speed 2.15-2.17) and 24.55-24.66 s (command
    0.93-0.94, speed run 1.11-1.20 m/s; the command fell below 1.1 m/s at 23.7 s), no fall, largest
    roll in the second after the change into the bound 0.4-0.6 deg, after the change back 9.8-10.4
    deg (seeds 0-9; mujoco 4.0.1: 10.0-10.3 deg, changes back at 24.23-24.67 s; the fall limit is 34
    deg). With the touchdown synchronization in the hand-over flight (``sync_handover_flight=True``,
    as the expert before, ``--check --unfixed``): 18.6-35.7 deg, 2 or 3 of seeds 0-9 body_tipped at
    24.8-25.7 s, which ones flipping with rounding (4.2.0: seeds 0, 2, 7, then 5, 7 after a 1e-14
    change of the heading estimate; 4.0.1: 17.6-36.1 deg, seeds 3, 5, 9; 19.0-20.8 deg on older
    mujoco, 21.6-28.4 deg when the change did not wait for the speed):
    ``python -m legged_envs.train.studies.quadruped.gait_margins --seeds 10``. Asserted: the two
    changes in that order, the first within 0.5 s of the command crossing 2.25 m/s, the second
    within 2.5 s of its falling below 1.1 m/s, no fall, roll after the change into the bound
    under 5 deg and after the change back under 25 deg."""
    from legged_envs.train.studies.quadruped.gait_choice import ramp_command, run_ramp, summarize_ramp

    trace = run_ramp(30.0, QUAD_RUN_TOP_SPEED, 0)
    summary = summarize_ramp(trace)
    assert summary["survived"]
    changes = summary["changes"]
    assert [(c["from"], c["to"]) for c in changes] == [("trot", "bound"), ("bound", "trot")]
    up = next(t for t in trace.time if ramp_command(t, 30.0, QUAD_RUN_TOP_SPEED) >= 2.25)
    down = next(t for t in trace.time if t > 15.0 and ramp_command(t, 30.0, QUAD_RUN_TOP_SPEED) < 2.25 - 1.15)
    assert up <= changes[0]["time"] < up + 0.5
    assert down <= changes[1]["time"] < down + 2.5
    assert changes[0]["roll_max_deg"] < 5.0 and changes[1]["roll_max_deg"] < 25.0


@pytest.mark.parametrize("seed", [0, 1])
def test_gait_change_waits_for_the_speed_of_the_command(seed):
    """A command that jumps across a switch speed (1.3 -> 2.4 m/s at 3 s, the bound asked for at
    once): the expert trots on up to about the command and changes once its step speed is within
    ``CHANGE_SPEED_ERROR`` (0.3 m/s) of it. Measured (seeds 0-2, mujoco 4.2.0, the trot's command
    slewed at ``TROT_COMMAND_SLEW``): the change at 5.86-5.89 s at a step speed of 2.13 m/s, no fall
    in 10 s; with ``change_speed_error=inf`` it changes at 3.08-3.09 s at 1.24-1.29 m/s. Asserted:
    the change after 4 s at a speed within 0.3 m/s of 2.4, none before, no fall; and a bad
    ``change_speed_error`` is refused in one line."""
    env = gym.make("QuadRun-v0", max_episode_steps=2000)
    expert = baselines.make_expert(env)
    dt = env.unwrapped.dt

    def hook(step, obs, action, reward, info, env):
        env.unwrapped.set_command([1.3 if (step + 1) * dt < 3.0 else 2.4, 0.0])
        info["step_speed"] = float(expert.active.step_velocity[0])

    trace = run_episode(env, expert, seed=seed, options={"command": [1.3, 0.0]}, on_step=hook)
    assert not trace.terminated
    assert [(a, b) for _, a, b in expert.changes] == [("trot", "bound")]
    t_change = expert.changes[0][0]
    assert t_change > 4.0
    assert abs(trace["step_speed"][int(round(t_change / dt))] - 2.4) <= CHANGE_SPEED_ERROR
    with pytest.raises(ValueError, match="change_speed_error") as error:
        GaitChoiceController(env.unwrapped.design_constants, change_speed_error=0.0)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("seed", [7, 16, 19])
def test_resampled_command_drop_and_step_up_does_not_tip_the_trot(seed):
    """``QuadRun-v0`` as registered with ``command_resample_interval=2.0`` (the keyword's sampling,
    seed fixed), 8 s: the seeds whose command drops and steps back up within the first three
    samples, e.g. seed 7: 1.63 -> 0.03 m/s at 2 s -> 1.80 at 4 s. The expert before the trot's command
    slew (``TROT_COMMAND_SLEW``) braked in one or two steps, overshot to a standstill or backwards
    (seed 7: -0.72..-0.79 m/s, 0.5 s mean) and tipped over 1.1-1.8 s after the step up: body_tipped at
    5.45, 6.74, 5.38 s on mujoco 4.2.0 and 4.0.1 alike (seeds 7, 16, 19). Measured with the slew (``python
    -m legged_envs.train.studies.quadruped.gait_margins``: none of seeds 0-19 falls in 30 s on either
    version): no fall, lowest 0.5 s mean speed over 30 s -0.18, 0.00, 0.01 m/s (both versions).
    Asserted: no fall in 8 s, that speed above -0.4 m/s."""
    from legged_envs.train.studies.quadruped.gait_margins import run_resampled, summarize_resampled

    summary = summarize_resampled(run_resampled(seed, seconds=8.0, interval=2.0))
    assert summary["survived"], summary
    assert summary["lowest_speed"] > -0.4
