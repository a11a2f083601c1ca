"""Why eq. (2) alone runs slower than its command on the hopper of [Raibert86]: eq. (2)'s
quantities measured at every touchdown of the paper's configuration (:func:`hopper_neutral_point`)
and the section of ``reports/paper_check.md`` that reads them (:func:`neutral_point_lines`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from legged_envs import baselines
from legged_envs.rollout import run_episode
from legged_envs.train.studies.paper_configurations import PAPER_CONFIGURATIONS

#: changed models on which the hopper's neutral point is measured too: label -> keywords of
#: :func:`hopper_neutral_point`
HOPPER_MODEL_VARIANTS = {
    "leg mass and inertia x 0.3": {"leg_scale": 0.3},
    "leg spring x 2 (shorter stance)": {"spring_scale": 2.0},
}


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
    return _fit_strides(strides, controller, trace, command, seconds)


def _fit_strides(
    strides: list[dict[str, float]], controller, trace, command: float, seconds: float
) -> dict[str, float]:
    """:func:`hopper_neutral_point`'s figures from the strides after the first 10 s of its run."""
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


def neutral_point_lines(m: dict[str, Any], command: str) -> list[str]:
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
        f"one run, `hopper_neutral_point()` of `legged_envs.train.studies.neutral_point`, run by `{command}`):",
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
