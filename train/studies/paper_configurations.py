"""The papers' configurations: each paper's controller on the paper's machine, and the one
episode of it that :mod:`~legged_envs.train.studies.paper_check` and ``legged-evaluate`` run.

:data:`PAPER_CONFIGURATIONS` (env id -> the paper's machine and controller keywords, and what keeps
it from the paper's figures on this model) and :data:`NO_PAPER_FIGURES` (the environments the papers
did not run) are the one definition every report uses. :func:`paper_figures` runs the paper
configuration at given commands for the report of ``legged-evaluate`` (its rows beside the
expert's); :func:`run` is one episode of any configuration.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import legged_envs  # noqa: F401  (registers the environments)
from legged_envs import baselines
from legged_envs.metrics import episode_metrics, heading_departure
from legged_envs.quadruped import PAPER_ENV_KWARGS as QUAD_PAPER_ENV_KWARGS
from legged_envs.rabbit_run import PAPER_ENV_KWARGS as RABBIT_PAPER_ENV_KWARGS
from legged_envs.raibert_hopper import PAPER_ENV_KWARGS as HOPPER_PAPER_ENV_KWARGS
from legged_envs.rollout import Trace, run_episode

#: the hopper rows' command range: wide enough for the paper controller's 1.6 m/s command
HOPPER_COMMAND_RANGE = (0.0, 2.0)


@dataclass(frozen=True)
class PaperConfiguration:
    """A paper's controller on the paper's machine: env and controller keywords, and what keeps
    it from the paper's figures on this model (with the measurement and where it is reported)."""

    label: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    controller_kwargs: dict[str, Any] = field(default_factory=lambda: {"paper": True})
    limitation: str = ""


#: env id -> the paper's configuration (the one definition every report uses)
PAPER_CONFIGURATIONS = {
    "RaibertHopper-v0": PaperConfiguration(
        "paper (eqs. 1-2), paper's machine",
        {"command_range": HOPPER_COMMAND_RANGE, **HOPPER_PAPER_ENV_KWARGS},
        limitation=(
            "eq. (2)'s neutral point dx Ts/2 is larger than the one this model needs (the centre of mass "
            "slows through stance and passes over the foot before mid-stance), so eq. (2) settles where "
            "k_x (dx_d - dx) makes up the difference, at about half the command; k_x large enough to close "
            "the gap destabilizes the stride (measured in reports/paper_check.md, "
            "python -m legged_envs.train.studies.paper_check)"
        ),
    ),
    "QuadTrot-v0": PaperConfiguration(
        "paper (Table I, eqs. 3-10)",
        dict(QUAD_PAPER_ENV_KWARGS),
        limitation=(
            "the paper controls no yaw, and a diagonal pair's stance is unstable in yaw here: the body "
            "spins up within seconds (the heading column of reports/paper_check.md), the "
            "trot turns on the spot and the heading-frame speed means nothing; runs may tip over"
        ),
    ),
    "RabbitRun-v0": PaperConfiguration(
        "paper ([Morris06] Sec. 3, every addition off)",
        dict(RABBIT_PAPER_ENV_KWARGS),
        limitation=(
            "the paper has no speed regulator: the speed is set by the gait's orbit, not by the command "
            "(reports/paper_check.md); at 0.58 m/s the gait's restricted return map is about neutral on its "
            "design model and a little unstable in MuJoCo, and the paper's controller stops running there "
            "(reports/rabbit/morris06.md, reports/rabbit/closed_loop.md)"
        ),
    ),
}

#: env id -> why it has no paper figures
NO_PAPER_FIGURES = {
    "QuadPace-v0": "[Raibert86] ran only the trot (Sec. V); the pace has no paper figures",
    "QuadBound-v0": "[Raibert86] ran only the trot (Sec. V); the bound has no paper figures",
    "QuadRun-v0": "[Raibert86] ran only the trot (Sec. V); the choice of gait by speed has no paper figures",
    "RabbitWalkToRun-v0": "[Morris06] Sec. 5.2 gives the experiment's figures but not its walking and "
    "transition controllers, which are designed here; reports/rabbit/walk_to_run.md sets the run beside them",
}


def run(job: tuple[str, dict[str, Any], dict[str, Any], list[float], float, int]) -> dict[str, Any]:
    """One episode: (env id, env keywords, controller keywords, command, seconds, seed) ->
    survival, tracked velocity over the second half, the heading figures (QuadTrot) and the
    episode metrics of :mod:`legged_envs.metrics`."""
    env_id, env_kwargs, controller_kwargs, command, seconds, seed = job
    env = gym.make(env_id, **env_kwargs).unwrapped
    trace = run_episode(
        env,
        baselines.make_expert(env, **controller_kwargs),
        seed=seed,
        options={"command": command},
        max_steps=round(seconds / env.dt),
    )
    env.close()
    half = trace.time > trace.time[-1] / 2.0
    out = {
        "survived": not trace.terminated,
        "survival_time": trace.duration,
        "termination_reason": trace.termination_reason,
        "tracked": trace["tracked_velocity"][half].mean(axis=0).tolist(),
        "metrics": episode_metrics(trace),
    }
    if "yaw" in trace:
        out.update(heading_departure(trace))
    if "foot_contact" in env.observation_names:  # the hopper: the stride over the second half
        out["stride_m"] = hopper_stride(trace, half)
    return out


def hopper_stride(trace: Trace, part: np.ndarray) -> float | None:
    """The mean stride (m: the hip's advance from touchdown to touchdown) over ``part`` of a
    hopper run, as [Raibert86] Fig. 5 draws them; None with fewer than two touchdowns."""
    contact = trace.observation("foot_contact")[part] > 0.5
    touchdowns = np.flatnonzero(contact[1:] & ~contact[:-1]) + 1
    if touchdowns.size < 2:
        return None
    x = trace["x_position"][part]
    return float((x[touchdowns[-1]] - x[touchdowns[0]]) / (touchdowns.size - 1))


def heading_note(runs: list[dict[str, Any]]) -> str:
    """The quadruped runs' heading figures in words: when |heading| first passed 10 deg, the peak yaw rate."""
    times = [f"{t:.1f}" for t in sorted(r["heading_10deg_s"] for r in runs if r["heading_10deg_s"] is not None)]
    span = "-".join(dict.fromkeys([times[0], times[-1]])) if times else ""
    return (f"|heading| > 10 deg after {span} s; " if times else "heading held; ") + (
        f"peak |yaw rate| {max(r['peak_yaw_rate_deg_s'] for r in runs):.0f} deg/s"
    )


def paper_figures(env_id: str, commands: list[list[float]], seconds: float, seeds: list[int]) -> dict[str, Any]:
    """The paper's configuration of ``env_id`` alone, one episode per (command, seed), in one
    process: the rows that ``legged-evaluate`` shows beside the expert's. Returns ``configuration``
    (its label, None where the paper ran no such robot or gait), ``limitation`` or ``reason`` (why it
    cannot give the paper's figures on this model / why there are none) and ``episodes`` (each with
    ``command``, ``seed``, ``metrics`` of :func:`legged_envs.metrics.episode_metrics` and, for the
    quadruped, the heading figures ``heading_10deg_s`` and ``peak_yaw_rate_deg_s``, which
    :func:`heading_note` puts in words)."""
    config = PAPER_CONFIGURATIONS.get(env_id)
    if config is None:
        reason = NO_PAPER_FIGURES.get(env_id, f"no paper configuration for {env_id}")
        return {"configuration": None, "reason": reason, "episodes": []}
    episodes = []
    for command in commands:
        for seed in seeds:
            job = (env_id, config.env_kwargs, config.controller_kwargs, [float(c) for c in command], seconds, seed)
            result = run(job)
            episode = {"command": job[3], "seed": seed, "metrics": result["metrics"]}
            for key in ("heading_10deg_s", "peak_yaw_rate_deg_s"):
                if key in result:
                    episode[key] = result[key]
            episodes.append(episode)
    return {"configuration": config.label, "limitation": config.limitation, "episodes": episodes}
