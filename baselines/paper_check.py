"""The papers' controllers alone, on the papers' machines, beside the experts.

``python -m baselines.paper_check`` writes ``results/paper_check.md`` (the committed copy is
``reports/paper_check.md``: ``--output`` it to replace that; the command that made it
heads the file; a few minutes on two cores). For each robot it runs fixed-command episodes of
``--seconds`` (default per robot, :data:`DEFAULT_SECONDS`) for each seed of ``--seeds`` in these
configurations:

* the expert on the packaged model (the suite's default);
* the paper's controller (``paper=True``: every addition off) on the paper's machine (the env
  module's ``PAPER_ENV_KWARGS``);
* the paper's controller on the packaged model, and further rows that show why a paper
  controller needs its machine or cannot run on its model.

Each row gives the runs that survived, the mean survival time, and the mean tracked velocity
(``info["tracked_velocity"]``, the command's frame) over the second half of the surviving runs.
The robots' rows come from :data:`PAPER_CHECKS` (env id -> ``"module:function"``, each function
``(seconds, seeds, processes) -> list[dict]``). The hopper's section adds the measurement of why
eq. (2) alone runs slower than its command (:func:`hopper_neutral_point`).

This module is the one owner of the papers' configurations: :data:`PAPER_CONFIGURATIONS` (env id
-> the paper's machine and controller keywords, and what keeps it from the paper's figures on
this model) and :data:`NO_PAPER_FIGURES` (the environments the papers did not run).
:func:`paper_figures` runs the paper configuration at given commands for the report of
``legged-evaluate`` (its rows beside the expert's).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from dataclasses import dataclass, field
from importlib import import_module
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import baselines
import legged_envs  # noqa: F401  (registers the environments)
from baselines.raibert_hopper import PAPER
from legged_envs.fileio import atomic_write_text
from legged_envs.metrics import episode_metrics, heading_departure
from legged_envs.quadruped import PAPER_ENV_KWARGS as QUAD_PAPER_ENV_KWARGS
from legged_envs.rabbit_run import PAPER_ENV_KWARGS as RABBIT_PAPER_ENV_KWARGS
from legged_envs.raibert_hopper import PAPER_ENV_KWARGS as HOPPER_PAPER_ENV_KWARGS
from legged_envs.rollout import Trace, run_episode
from legged_envs.stack import stack_line

#: env id -> "module:function" giving that robot's rows
PAPER_CHECKS = {
    "RaibertHopper-v0": "baselines.paper_check:hopper_rows",
    "QuadTrot-v0": "baselines.paper_check:quad_rows",
    "RabbitRun-v0": "baselines.paper_check:rabbit_rows",
}

#: default length (s) of each robot's runs: the hopper's aim is 60 s of hopping; the quadruped's
#: paper controller spins up in yaw within 2 s; RABBIT's 20 s are about 50 running steps
DEFAULT_SECONDS = {"RaibertHopper-v0": 60.0, "QuadTrot-v0": 20.0, "RabbitRun-v0": 20.0}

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
            "eq. (2)'s neutral point dx Ts/2 is 1.32 times the one this model needs (measured x_n = 0.76 dx Ts/2: "
            "the centre of mass slows through stance and passes over the foot before mid-stance), so eq. (2) "
            "settles where k_x (dx_d - dx) makes up the difference, at about half the command; k_x large enough "
            "to close the gap destabilizes the stride (reports/paper_check.md)"
        ),
    ),
    "QuadTrot-v0": PaperConfiguration(
        "paper (Table I, eqs. 3-10)",
        dict(QUAD_PAPER_ENV_KWARGS),
        limitation=(
            "the paper controls no yaw, and a diagonal pair's stance is unstable in yaw here: the body "
            "spins up within seconds to hundreds of deg/s (the heading column of reports/paper_check.md), the "
            "trot turns on the spot and the heading-frame speed means nothing; runs may tip over"
        ),
    ),
    "RabbitRun-v0": PaperConfiguration(
        "paper ([Morris06] Sec. 3, every addition off)",
        dict(RABBIT_PAPER_ENV_KWARGS),
        limitation=(
            "the paper has no speed regulator: the speed is set by the gait's orbit, not by the command "
            "(reports/paper_check.md), and its 9-D return map at 0.58 m/s has an eigenvalue above 1, slowly "
            "unstable (reports/rabbit/closed_loop.md)"
        ),
    ),
}

#: changed models on which the hopper's neutral point is measured too: label -> keywords of
#: :func:`hopper_neutral_point`
HOPPER_MODEL_VARIANTS = {
    "leg mass and inertia x 0.3": {"leg_scale": 0.3},
    "leg spring x 2 (shorter stance)": {"spring_scale": 2.0},
}

#: env id -> why it has no paper figures
NO_PAPER_FIGURES = {
    "QuadPace-v0": "[Raibert86] ran only the trot (Sec. V); the pace has no paper figures",
    "QuadBound-v0": "[Raibert86] ran only the trot (Sec. V); the bound has no paper figures",
    "QuadRun-v0": "[Raibert86] ran only the trot (Sec. V); the choice of gait by speed has no paper figures",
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


def _map(jobs: list[tuple], processes: int) -> list[dict[str, Any]]:
    if processes <= 1:
        return [run(job) for job in jobs]
    with Pool(processes) as pool:
        return pool.map(run, jobs)


def heading_note(runs: list[dict[str, Any]]) -> str:
    """The quadruped runs' heading figures in words: when |heading| first passed 10 deg, the peak yaw rate."""
    times = [f"{t:.1f}" for t in sorted(r["heading_10deg_s"] for r in runs if r["heading_10deg_s"] is not None)]
    span = "-".join(dict.fromkeys([times[0], times[-1]])) if times else ""
    return (f"|heading| > 10 deg after {span} s; " if times else "heading held; ") + (
        f"peak |yaw rate| {max(r['peak_yaw_rate_deg_s'] for r in runs):.0f} deg/s"
    )


def _rows(
    env_id: str,
    configurations: list[tuple[str, dict[str, Any], dict[str, Any], list[list[float]]]],
    seconds: float,
    seeds: list[int],
    processes: int,
) -> list[dict[str, Any]]:
    jobs = [
        (env_id, env_kwargs, controller_kwargs, command, seconds, seed)
        for _, env_kwargs, controller_kwargs, commands in configurations
        for command in commands
        for seed in seeds
    ]
    results = iter(_map(jobs, processes))
    rows = []
    for label, _, _, commands in configurations:
        for command in commands:
            runs = [next(results) for _ in seeds]
            alive = [r for r in runs if r["survived"]]
            row = {
                "configuration": label,
                "command": command,
                "runs": len(runs),
                "survived": len(alive),
                "mean_survival_s": float(np.mean([r["survival_time"] for r in runs])),
                "speed": np.mean([r["tracked"] for r in alive], axis=0).tolist() if alive else None,
                "falls": sorted({r["termination_reason"] for r in runs if not r["survived"]}),
            }
            if "heading_10deg_s" in runs[0]:
                row["note"] = heading_note(runs)
            strides = [r["stride_m"] for r in alive if r.get("stride_m") is not None]
            if strides:
                row["stride_m"] = float(np.mean(strides))
            rows.append(row)
    return rows


def hopper_rows(seconds: float, seeds: list[int], processes: int) -> list[dict[str, Any]]:
    """RaibertHopper-v0: the expert; eqs. (1)-(2) alone (``paper=True``: the paper machine's gains)
    on the paper's machine (body centre of mass at the hip) and on the packaged model (0.4 m above
    the hip); the refinements off with the expert's gains; the expert on the paper's machine (its
    refinements were tuned on the packaged model); eqs. (1)-(2) with larger placement gains (what
    closing eq. (2)'s steady error would take)."""
    config = PAPER_CONFIGURATIONS["RaibertHopper-v0"]
    packaged = {"command_range": HOPPER_COMMAND_RANGE}
    machine = config.env_kwargs
    paper = config.controller_kwargs
    refinements_off = {"leg_angle_pitch_share": 0.0, "neutral_point_scale": 1.0, "speed_integral_gain": 0.0}
    paper_gains = dict(PAPER)  # paper=True's values, with the placement gain free to change
    return _rows(
        "RaibertHopper-v0",
        [
            ("expert, packaged model", packaged, {}, [[0.0], [0.5], [0.8], [1.0]]),
            ("expert without its speed integral", packaged, {"speed_integral_gain": 0.0}, [[0.5], [0.8], [1.0]]),
            ("expert with neutral-point scale 1.0", packaged, {"neutral_point_scale": 1.0}, [[0.5], [0.8], [1.0]]),
            ("expert without either", packaged, {"speed_integral_gain": 0.0, "neutral_point_scale": 1.0}, [[0.8]]),
            (config.label, machine, paper, [[0.0], [0.5], [0.8], [1.0], [1.6]]),
            ("paper (eqs. 1-2), packaged model", packaged, paper, [[0.0], [0.8]]),
            ("eqs. 1-2 with the expert's gains, paper's machine", machine, refinements_off, [[0.0], [0.8]]),
            ("eqs. 1-2 with the expert's gains, packaged model", packaged, refinements_off, [[0.0], [0.8]]),
            ("expert, paper's machine", machine, {}, [[0.0], [0.8]]),
            ("paper, hopping height without its proportional gain", machine, {**paper, "height_gain": 0.0}, [[0.8]]),
            ("eqs. 1-2 with k_x 0.12, paper's machine", machine, {**paper_gains, "placement_gain": 0.12}, [[0.8]]),
            ("eqs. 1-2 with k_x 0.16, paper's machine", machine, {**paper_gains, "placement_gain": 0.16}, [[0.8]]),
        ],
        seconds,
        seeds,
        processes,
    )


#: the trot's additions to [Raibert86] (QuadTrot-v0's expert), by the keywords that make each
TROT_ADDITIONS = {
    "heading servo": ("k_p_yaw", "k_v_yaw"),
    "start-up hold": ("start_up_time",),
    "state time-outs": ("loading_timeout", "compression_timeout"),
    "speed integral": ("k_i",),
    "turning feed-forward": ("turn_feedforward",),
}


def trot_addition_configurations(env_kwargs: dict[str, Any]) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """Each addition of :data:`TROT_ADDITIONS` measured alone: the paper's controller plus the
    heading servo (without it the body spins), that plus each other addition, and the expert
    less each addition (the keywords at their :data:`~baselines.quadruped.virtual_leg.PAPER_OFF`
    values)."""
    from baselines.quadruped import QuadrupedController
    from baselines.quadruped.virtual_leg import PAPER_OFF
    from legged_envs.quadruped import QuadrupedEnv

    expert = QuadrupedController(QuadrupedEnv().design_constants).params

    def on(*names: str) -> dict[str, Any]:
        return {k: expert[k] for name in names for k in TROT_ADDITIONS[name]}

    off = {k: PAPER_OFF[k] for keys in TROT_ADDITIONS.values() for k in keys}
    rows = [("paper + heading servo", env_kwargs, {**PAPER_OFF, **on("heading servo")})]
    rows += [
        (f"paper + heading servo + {name}", env_kwargs, {**PAPER_OFF, **on("heading servo", name)})
        for name in TROT_ADDITIONS
        if name != "heading servo"
    ]
    rows += [(f"expert without its {name}", {}, {k: off[k] for k in keys}) for name, keys in TROT_ADDITIONS.items()]
    return rows


def quad_rows(seconds: float, seeds: list[int], processes: int) -> list[dict[str, Any]]:
    """QuadTrot-v0: the expert; the paper's controller (no heading servo, no speed integral, no
    start-up hold, no time-outs); each addition alone (:func:`trot_addition_configurations`) at
    0.5, 1.0 and 1.5 m/s."""
    commands = [[0.0, 0.0], [1.0, 0.0], [1.5, 0.5]]
    config = PAPER_CONFIGURATIONS["QuadTrot-v0"]
    alone = [[0.5, 0.0], [1.0, 0.0], [1.5, 0.0]]
    return _rows(
        "QuadTrot-v0",
        [
            ("expert", {}, {}, commands),
            (config.label, config.env_kwargs, config.controller_kwargs, commands),
            *[(label, env, ctrl, alone) for label, env, ctrl in trot_addition_configurations(config.env_kwargs)],
        ],
        seconds,
        seeds,
        processes,
    )


def rabbit_rows(seconds: float, seeds: list[int], processes: int) -> list[dict[str, Any]]:
    """RabbitRun-v0: the expert and the paper's controller (``paper=True``: every addition of
    :mod:`baselines.rabbit.hzd` off) on RABBIT as built (``PAPER_ENV_KWARGS`` is empty), at the
    ends and the middle of the default command range."""
    config = PAPER_CONFIGURATIONS["RabbitRun-v0"]
    commands = [[0.5], [0.75], [1.0]]
    return _rows(
        "RabbitRun-v0",
        [
            ("expert", {}, {}, commands),
            (config.label, config.env_kwargs, config.controller_kwargs, commands),
        ],
        seconds,
        seeds,
        processes,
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


def hopper_neutral_point(
    seconds: float = 60.0, seed: int = 0, command: float = 0.8, leg_scale: float = 1.0, spring_scale: float = 1.0
) -> dict[str, float]:
    """Why eq. (2) alone runs slower than its command on the paper's machine: the quantities of
    eq. (2) measured at every touchdown of one run of the paper's configuration (strides after
    the first 10 s), against the simulator's. ``leg_scale`` scales the leg's mass and inertia,
    ``spring_scale`` the leg spring's stiffness (a model unlike the paper's machine's, to see what
    moves the neutral point).

    * ``Ts_controller`` / ``Ts_true``: the ``T_s`` eq. (2) uses (the last stance's duration) and the
      stance that follows (s); ``speed_estimate`` / ``speed_true``: the held flight-speed estimate and
      the true centre-of-mass speed before touchdown (m/s);
    * ``xf_com`` / ``xf_hip``: the foot ahead of the centre of mass / of the hip at touchdown (m);
      ``target_hip`` / ``placed_hip``: eq. (2)'s foot target ahead of the hip and where the hip servo
      had put the foot, in the last control period before touchdown (m);
      ``neutral_eq2``: eq. (2)'s neutral point ``dx T_s / 2`` (m);
    * ``sensitivity`` (1/s) and ``alpha``: the least-squares fit of the stance's speed change
      ``dv = -sensitivity (x_f - alpha dx T_s / 2)``; ``alpha`` is the neutral point this model
      needs as a fraction of eq. (2)'s (1 if eq. (2)'s neutral point were right), ``r2`` the fit's;
    * ``cg_print_ratio``: the distance the centre of mass travels in stance over ``dx T_s`` (the
      paper's CG-print assumes the speed does not change in stance: 1);
    * ``pitch_touchdown_deg``: the body's pitch at touchdown (the leg sweep's reaction in flight);
    * ``placement_error``: ``placed_hip - target_hip`` (m);
    * ``speed_ratio_predicted``: eq. (2)'s steady flight speed over the command, from its steady state
      ``k_x (dx_d - dx) = (1 - alpha) dx T_s / 2 + placement_error``; ``speed_ratio_flight``: the
      measured one (the held estimate before touchdown), ``speed_ratio``: the run's mean tracked
      velocity over its second half, over the command (lower: the body slows in stance);
    * ``placement_gain_limit``: the largest ``k_x`` for which the fit's stride map ``e' = e (1 -
      sensitivity (k_x + (1 - alpha) T_s / 2))`` is stable (its steady speed ratio is still
      ``k_x / (k_x + (1 - alpha) T_s / 2)`` below 1);
    * ``speed_sd``: the stride-to-stride spread of the touchdown speed (m/s)."""
    config = PAPER_CONFIGURATIONS["RaibertHopper-v0"]
    env = gym.make("RaibertHopper-v0", **config.env_kwargs).unwrapped
    model, data = env.model, env.data
    if leg_scale != 1.0 or spring_scale != 1.0:
        leg = model.body("leg").id
        model.body_mass[leg] *= leg_scale
        model.body_inertia[leg] *= leg_scale
        model.jnt_stiffness[model.joint("leg_spring").id] *= spring_scale
        mujoco.mj_setConst(model, data)
    controller = baselines.make_expert(env, **config.controller_kwargs)
    foot, names = model.geom("foot").id, env.observation_names
    contact_index, speed_index = names.index("foot_contact"), names.index("forward_velocity_estimate")
    offset_index, command_index = names.index("com_offset"), names.index("command_forward_speed")
    strides: list[dict[str, float]] = []
    state: dict[str, Any] = {"contact": True, "stance": None}

    def on_step(step, obs, action, reward, info, env_):
        mujoco.mj_subtreeVel(model, data)  # fills data.subtree_linvel only
        speed, com_x = data.subtree_linvel[1, 0].item(), data.subtree_com[1, 0].item()
        contact = obs[contact_index] > 0.5
        if contact and not state["contact"] and state["stance"] is None:  # touchdown in this step
            state["stance"] = {
                "time": (step + 1) * env.dt,
                "speed_true": state["speed"],
                "speed_estimate": state["estimate"],
                "Ts_controller": state["Ts"],
                "xf_com": data.geom_xpos[foot, 0].item() - com_x,
                "xf_hip": data.geom_xpos[foot, 0].item() - data.qpos[0].item(),
                "target_hip": state["target"],
                "placed_hip": state["foot"],
                "pitch": data.qpos[2].item(),
                "com_x": state["com_x"],
                "steps": 0,
            }
        stance = state["stance"]
        if stance is not None:
            # the controller's stance clock: a foot switch that opens sooner than min_stance_time
            # after touchdown is the foot chattering on landing, not a lift-off
            if contact or stance["steps"] * env.dt < controller.min_stance_time - 1e-9:
                stance["steps"] += 1
            else:  # lift-off in this step
                stance.update(Ts_true=stance["steps"] * env.dt, speed_after=speed, travel=com_x - stance["com_x"])
                strides.append(stance)
                state["stance"] = None
        state.update(contact=contact, speed=speed, com_x=com_x, estimate=obs[speed_index].item())
        state["Ts"] = controller.stance_time
        if not contact:  # eq. (2)'s foot target ahead of the hip, as the controller computes it, and the foot
            estimate, command_now = obs[speed_index].item(), obs[command_index].item()
            state["target"] = obs[offset_index].item() + (
                controller.neutral_point_scale * estimate * controller.stance_time / 2.0
                + controller.placement_gain * (estimate - command_now)
                + controller._speed_integral
            )
            state["foot"] = data.geom_xpos[foot, 0].item() - data.qpos[0].item()

    trace = run_episode(
        env, controller, seed=seed, options={"command": [command]}, max_steps=round(seconds / env.dt), on_step=on_step
    )
    env.close()
    steady = [s for s in strides if s["time"] > 10.0]
    if len(steady) < 5:
        raise ValueError(f"seconds: {seconds} s gives {len(steady)} strides after 10 s; pass at least 15 s")
    a = {key: np.array([s[key] for s in steady]) for key in steady[0]}
    neutral = a["speed_estimate"] * a["Ts_controller"] / 2.0
    fit = np.c_[a["xf_com"], neutral]
    dv = a["speed_after"] - a["speed_true"]
    (c_xf, c_neutral), *_ = np.linalg.lstsq(fit, dv, rcond=None)
    alpha = float(c_neutral / -c_xf)
    k_x, half_ts = controller.placement_gain, float(a["Ts_controller"].mean()) / 2.0
    half = trace.time > trace.time[-1] / 2.0
    return {
        "command": command,
        "strides": len(steady),
        "Ts_controller": float(a["Ts_controller"].mean()),
        "Ts_true": float(a["Ts_true"].mean()),
        "speed_estimate": float(a["speed_estimate"].mean()),
        "speed_true": float(a["speed_true"].mean()),
        "xf_com": float(a["xf_com"].mean()),
        "xf_hip": float(a["xf_hip"].mean()),
        "target_hip": float(a["target_hip"].mean()),
        "placed_hip": float(a["placed_hip"].mean()),
        "neutral_eq2": float(neutral.mean()),
        "sensitivity": float(-c_xf),
        "alpha": alpha,
        "r2": float(1.0 - np.var(dv - fit @ np.array([c_xf, c_neutral])) / np.var(dv)),
        "cg_print_ratio": float(a["travel"].sum() / (a["speed_true"] * a["Ts_true"]).sum()),
        "pitch_touchdown_deg": float(np.degrees(a["pitch"].mean())),
        "placement_gain": k_x,
        # the steady state of eq. (2): k_x (dx_d - dx) = (1 - alpha) dx T_s / 2 + placement error
        "placement_error": float((a["placed_hip"] - a["target_hip"]).mean()),
        "speed_ratio_predicted": float(
            (k_x - (a["placed_hip"] - a["target_hip"]).mean() / command) / (k_x + (1.0 - alpha) * half_ts)
        ),
        "speed_ratio_flight": float(a["speed_estimate"].mean() / command),
        # the stride's speed error is multiplied by 1 - sensitivity (k_x + (1 - alpha) T_s / 2): stable below
        "placement_gain_limit": float(2.0 / -c_xf - (1.0 - alpha) * half_ts),
        "speed_ratio": float(trace["tracked_velocity"][half, 0].mean() / command),
        "speed_sd": float(a["speed_true"].std()),
        "failed": bool(trace.terminated),
    }


def _fmt(values: list[float] | None) -> str:
    return "-" if values is None else ", ".join(f"{v:+.3f}" for v in values)


def _neutral_point_lines(m: dict[str, Any], command: str) -> list[str]:
    """The hopper's measurement of :func:`hopper_neutral_point`, as a table and its reading
    (``m["variants"]``: the same measurement on changed models, label -> figures)."""
    variants = m.get("variants", {})
    rows = [
        (
            "T_s that eq. (2) uses (last stance) / the stance that follows",
            f"{m['Ts_controller']:.3f} / {m['Ts_true']:.3f} s",
        ),
        (
            "speed dx that eq. (2) uses (held estimate) / true, before touchdown",
            f"{m['speed_estimate']:.3f} / {m['speed_true']:.3f} m/s",
        ),
        ("foot ahead of the centre of mass / of the hip at touchdown", f"{m['xf_com']:.4f} / {m['xf_hip']:.4f} m"),
        (
            "foot ahead of the hip before touchdown: eq. (2)'s target / where the hip servo put it",
            f"{m['target_hip']:.4f} / {m['placed_hip']:.4f} m",
        ),
        ("eq. (2)'s neutral point dx T_s / 2", f"{m['neutral_eq2']:.4f} m"),
        ("neutral point needed / dx T_s / 2 (alpha, fit of the stance's dv)", f"{m['alpha']:.3f} (r^2 {m['r2']:.2f})"),
        ("CG-print / (dx T_s) (1 if the speed did not change in stance)", f"{m['cg_print_ratio']:.3f}"),
        ("stance's dv per m of foot displacement (sensitivity)", f"{m['sensitivity']:.1f} 1/s"),
        ("body pitch at touchdown (leg sweep's reaction in flight)", f"{m['pitch_touchdown_deg']:.2f} deg"),
        ("spread of the touchdown speed, stride to stride", f"{m['speed_sd']:.3f} m/s"),
        (
            f"flight speed / command at k_x {m['placement_gain']:g}: eq. (2)'s steady state / measured",
            f"{m['speed_ratio_predicted']:.2f} / {m['speed_ratio_flight']:.2f}",
        ),
        ("mean tracked velocity / command (the body slows in stance)", f"{m['speed_ratio']:.2f}"),
        ("largest stable k_x of the fit's stride map", f"{m['placement_gain_limit']:.3f}"),
    ]
    limit = m["placement_gain_limit"]
    gap = (1.0 - m["alpha"]) * m["Ts_controller"] / 2.0
    error_mm, gap_mm = 1000.0 * m["placement_error"], 1000.0 * gap * m["speed_estimate"]
    at_limit = (limit - m["placement_error"] / m["command"]) / (limit + gap)
    return [
        "### Why eq. (2) alone runs at about half the command",
        "",
        f"Measured on the paper's configuration, command {m['command']:g} m/s ({m['strides']} strides after 10 s of",
        f"one run, `hopper_neutral_point()` of `baselines.paper_check`, run by `{command}`):",
        "",
        "| quantity | measured |",
        "|---|---|",
        *[f"| {name} | {value} |" for name, value in rows],
        "",
        "Eq. (2)'s quantities are measured right: its T_s is the stance's duration, its speed estimate is",
        "within 2 % of the true speed, and on the paper's machine the foot's place relative to the hip and",
        "to the centre of mass differ by 3 mm. Two things put the foot too far forward. The smaller: the",
        f"hip servo leaves it e = {error_mm:.1f} mm beyond eq. (2)'s target at touchdown. The larger: the",
        "neutral point dx T_s / 2 itself, the centre of a CG-print travelled at constant speed with the foot",
        "under the centre of mass half way through a symmetric stance (Fig. 2). Here the foot must land at",
        f"{m['alpha']:.2f} of it: the centre of mass slows in stance (it travels {m['cg_print_ratio']:.2f} dx T_s) and",
        "passes over the foot before mid-stance (the thrust lengthens the second half; the 3 cm foot rolls",
        f"forward): (1 - alpha) T_s / 2 = {gap:.3f} s, {gap_mm:.0f} mm at this speed. Eq. (2) settles where",
        f"k_x (dx_d - dx) makes up for both, k_x (dx_d - dx) = {gap:.3f} s dx + e, which predicts the measured",
        f"flight speed. Closing the gap needs k_x far above the largest stable one ({limit:.2f}; even there",
        f"dx / dx_d would be {at_limit:.2f}): the table's rows with k_x 0.12 and 0.16 swing from hop to hop and",
        "fall. A lighter leg or a stiffer spring (shorter stance) move alpha little (same measurement, same",
        "run length and seed):",
        *[f"- {label}: alpha {v['alpha']:.3f}, stance {v['Ts_true']:.3f} s" for label, v in variants.items()],
        "",
        "The paper gives no k_x, no spring and no stance time for its machine (only the centre of mass at",
        "the hip, and a leg much lighter in rotation than the body, which 1 against 10 kg m^2 is), so",
        "nothing in it moves the neutral point: on this model eqs. (1)-(2) alone cannot run at the",
        "commanded 0.8 m/s; they run at it when commanded about 1.6 m/s. The expert scales the neutral",
        "point (`neutral_point_scale` 0.85) and adds a speed integral, both additions. The stride-to-stride",
        "spread of the speed comes with the hopping-height servo (no part of eqs. 1-2); without its",
        "proportional gain (row 'hopping height without its proportional gain') the mean speed stays low.",
        "",
    ]


def render(
    tables: dict[str, list[dict[str, Any]]],
    command: str,
    elapsed: float,
    neutral_point: dict[str, Any] | None = None,
) -> str:
    lines = [
        "# The papers' controllers alone, beside the experts",
        "",
        stack_line() + ".",
        f"Written by `{command}` ({elapsed:.0f} s). Speeds: the mean tracked velocity (the command's",
        "frame; QuadTrot: heading-frame forward, sideways) over the second half of the surviving runs.",
        "Run lengths: " + ", ".join(f"{env_id} {r[0]['seconds']:g} s" for env_id, r in tables.items() if r) + ".",
        "QuadPace-v0, QuadBound-v0 and QuadRun-v0 have no paper figures: [Raibert86] ran only the trot (Sec. V).",
    ]
    notes = {
        "RaibertHopper-v0": [
            "The paper's machine has the body's centre of mass at the hip ([Raibert86] Sec. II); the packaged",
            "model follows the simulation parameter set, with it 0.4 m above the hip. The paper gives no gain",
            "values: `paper=True` uses a softer, well-damped attitude servo (k_p 150, k_v 80) and k_x 0.08",
            "(baselines.raibert_hopper.PAPER); with the expert's gains (k_p 200, k_v 20, k_x 0.05) the speed",
            "swings from hop to hop. Eq. (2) alone hops for 60 s at every command but leaves a steady speed",
            "error: about half the command, and about the 0.8 m/s of [Raibert86] Fig. 5 when commanded",
            "1.6 m/s. Why: the measurement after the table. The rows 'expert without ...' take the expert's",
            "speed integral and its neutral-point scale (0.85) away, one at a time and together; the stride",
            "column is the hip's advance per hop ([Raibert86] Fig. 5 draws strides of about 0.5 m at",
            "about 0.8 m/s).",
        ],
        "QuadTrot-v0": [
            "The paper controls no yaw. On this model a diagonal pair's stance is unstable in yaw: the two",
            "pinned feet and the axial leg forces turn a small yaw into a larger one. Without a heading servo",
            "the body spins up within a second or two (column 'heading') to hundreds of deg/s: the trot",
            "becomes a spin on the spot, the heading-frame speeds mean nothing, and some runs tip over.",
            "The paper's controller therefore cannot run on this model without the expert's heading servo;",
            "the rows 'paper + heading servo ...' add the expert's other additions to it one at a time, and",
            "the rows 'expert without its ...' take each away from the expert, at 0.5, 1.0 and 1.5 m/s.",
        ],
        "RabbitRun-v0": [
            "RABBIT as built is the paper's machine (`legged_envs.rabbit_run.PAPER_ENV_KWARGS` is empty); the",
            "paper's controller is `RabbitHZDController(paper=True)`, every addition of `baselines.rabbit.hzd`",
            "off (`PAPER_OFF`), on the same gaits. Without the expert's stride-to-stride speed regulator its",
            "speed is set by the gait's orbit and its slow return map, not by the command (longer runs and",
            "the return map: `reports/rabbit/closed_loop.md`).",
        ],
    }
    for env_id, rows in tables.items():
        lines += ["", f"## {env_id}", "", *notes.get(env_id, []), ""]
        has_note = any("note" in r for r in rows)
        has_stride = any("stride_m" in r for r in rows)
        header = "| configuration | command | survived | mean survival (s) | speed | falls |"
        header += (" heading |" if has_note else "") + (" stride (m) |" if has_stride else "")
        lines += [header, "|---" * (6 + has_note + has_stride) + "|"]
        for r in rows:
            cells = [
                r["configuration"],
                _fmt(r["command"]),
                f"{r['survived']}/{r['runs']}",
                f"{r['mean_survival_s']:.1f}",
                _fmt(r["speed"]),
                ", ".join(r["falls"]) or "-",
            ]
            if has_note:
                cells.append(r.get("note", "-"))
            if has_stride:
                cells.append(f"{r['stride_m']:.3f}" if "stride_m" in r else "-")
            lines.append("| " + " | ".join(cells) + " |")
        if env_id == "RaibertHopper-v0" and neutral_point is not None:
            lines += ["", *_neutral_point_lines(neutral_point, command)]
    return "\n".join(lines).rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.paper_check", description=__doc__.split("\n")[0])
    parser.add_argument(
        "--seconds", type=float, default=None, help="length of each run (s); default per robot: DEFAULT_SECONDS"
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="seeds of each configuration")
    parser.add_argument("--envs", nargs="+", default=list(PAPER_CHECKS), choices=list(PAPER_CHECKS))
    parser.add_argument("--processes", type=int, default=2, help="worker processes")
    parser.add_argument("--output", type=Path, default=Path("results/paper_check.md"))
    args = parser.parse_args(argv)
    if not ((args.seconds is None or args.seconds >= 15.0) and args.processes >= 1):
        parser.error("--seconds must be >= 15 (the hopper's measurement skips the first 10 s) and --processes >= 1")
    start = time.perf_counter()
    tables, neutral_point = {}, None
    for env_id in args.envs:
        seconds = args.seconds or DEFAULT_SECONDS[env_id]
        module_name, function = PAPER_CHECKS[env_id].split(":")
        rows = getattr(import_module(module_name), function)(seconds, args.seeds, args.processes)
        tables[env_id] = [dict(r, seconds=seconds) for r in rows]
        if env_id == "RaibertHopper-v0":
            neutral_point = hopper_neutral_point(seconds, seed=args.seeds[0])
            neutral_point["variants"] = {
                f"{label} ({seconds:g} s, seed {args.seeds[0]})": hopper_neutral_point(
                    seconds, seed=args.seeds[0], **scales
                )
                for label, scales in HOPPER_MODEL_VARIANTS.items()
            }
    command = shlex.join(["python", "-m", "baselines.paper_check", *(argv if argv is not None else sys.argv[1:])])
    text = render(tables, command, time.perf_counter() - start, neutral_point)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.output, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
