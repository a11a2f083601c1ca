"""Gait plots and report section for RabbitRun-v0 ([Morris06], Figs. 2 and 3); they draw from a trace only."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from legged_envs.rollout import Trace


def _points(constants: dict, x: float, z: float, pitch: float, joints: np.ndarray) -> dict[str, np.ndarray]:
    """Hip, torso top, knees, feet in the sagittal plane (conventions of assets/rabbit.xml),
    with the link lengths of the env's design constants."""
    hip = np.array([x, z])

    def direction(angle: float) -> np.ndarray:  # unit vector of a link pointing down at angle
        return np.array([-np.sin(angle), -np.cos(angle)])

    top = hip - constants["torso_length"] * direction(pitch)
    out = {"hip": hip, "top": top}
    for leg in (0, 1):
        a_femur = pitch + joints[2 * leg]
        a_tibia = a_femur + joints[2 * leg + 1]
        knee = hip + constants["femur_length"] * direction(a_femur)
        foot = knee + constants["tibia_length"] * direction(a_tibia)
        out[f"knee_{leg + 1}"] = knee
        out[f"foot_{leg + 1}"] = foot
    return out


def plot_gait(trace: Trace, out_path: Path, policy: str = "the expert") -> None:
    """Stick diagram (Fig. 2(a)) and foot heights with flight phases shaded (Fig. 3).

    Uses the pitch and joint angles of the observation, the info entries ``x_position``,
    ``z_position``, ``foot_1_height``, ``foot_2_height`` and the link lengths of the env's
    design constants."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_path = Path(out_path)
    t = trace.time
    pitch = trace.observation("pitch")
    joints = np.stack([trace.observation(name) for name in ("hip_1", "knee_1", "hip_2", "knee_2")], axis=1)
    x = trace["x_position"]
    z = trace["z_position"]
    h1 = trace["foot_1_height"]
    h2 = trace["foot_2_height"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), gridspec_kw={"height_ratios": [1.3, 1]})
    # stick diagram over the last ~2 strides, every 25 ms
    t_end = t[-1]
    sel = np.flatnonzero(t >= max(t[0], t_end - 1.0))
    stride = max(1, int(round(0.025 / trace.dt)))
    for k in sel[::stride]:
        p = _points(trace.constants, x[k], z[k], pitch[k], joints[k])
        ax1.plot(*np.array([p["hip"], p["top"]]).T, color="tab:orange", lw=1.5, alpha=0.8)
        ax1.plot(*np.array([p["hip"], p["knee_1"], p["foot_1"]]).T, color="tab:blue", lw=1, alpha=0.8)
        ax1.plot(*np.array([p["hip"], p["knee_2"], p["foot_2"]]).T, color="tab:green", lw=1, alpha=0.8)
    ax1.axhline(0.0, color="k", lw=1)
    ax1.set_aspect("equal")
    ax1.set_xlabel("x (m)")
    ax1.set_ylabel("z (m)")
    ax1.set_title(f"RABBIT running, {policy}: stick diagram every 25 ms (leg 1 blue, leg 2 green)")
    ax2.plot(t, 100 * h1, color="tab:blue", label="foot 1")
    ax2.plot(t, 100 * h2, color="tab:green", label="foot 2")
    flight = (h1 > 0.002) & (h2 > 0.002)
    ax2.fill_between(
        t, 0, 1, where=flight, transform=ax2.get_xaxis_transform(), color="0.85", label="flight", step="mid"
    )
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("foot height (cm)")
    ax2.legend(loc="upper right")
    ax2.set_title("Foot heights, flight phases shaded (cf. [Morris06] Fig. 3)")
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


def report_section(results: dict, trace: Trace, out_dir: Path) -> str:
    """Markdown: Sec. 4.4 constraints measured on the MuJoCo closed loop + Poincaré results,
    drawn from ``results`` (``legged_envs.train.studies.rabbit.evaluate.report_results``) and the closed-loop
    ``trace``. Writes ``rabbit_gait.png`` and ``rabbit_poincare.png`` into ``out_dir``.

    ``results``: ``speed``; ``closed_loop`` and ``design`` (the Sec. 4.4 quantities of the
    closed loop and of the gait's design model); ``saturated_share``; ``poincare_expert``
    (``zeta_star``, ``rho_slope``, ``restricted_map`` with ``zeta`` and ``zeta_next``);
    ``poincare_hzd`` (``zeta_star``, ``rho_slope``, ``rho_slope_restart``, ``spectral_radius``,
    ``eigenvalue_magnitudes``); ``seconds`` (time the computation took)."""
    from legged_envs.train.studies.rabbit.poincare import plot_restricted_map

    out_dir = Path(out_dir)
    speed, m, design = results["speed"], results["closed_loop"], results["design"]
    plot_gait(trace, out_dir / "rabbit_gait.png")
    rows = [
        ("average speed (m/s)", f"= {speed}", design.get("speed"), m.get("average_speed")),
        ("peak torque (N m)", "< 100", design.get("peak_torque"), m.get("peak_torque")),
        ("peak torque outside 20 ms after landing (N m)", "< 100", None, m.get("peak_torque_outside_impact")),
        ("share of control periods at the torque saturation", "-", None, results["saturated_share"]),
        ("knee range (rad)", "0 .. 1.222", design.get("knee_range"), m.get("knee_range")),
        ("hip range (rad)", "-1.222 .. 0.873", design.get("hip_range"), m.get("hip_range")),
        (
            "min swing-foot height in stance (m)",
            "> 0.07",
            design.get("min_swing_clearance"),
            m.get("min_swing_clearance"),
        ),
        ("required friction |Ft|/Fn", "< 0.7", design.get("max_friction_ratio"), m.get("max_friction_ratio")),
        ("flight fraction", ">= 0.25", design.get("flight_fraction"), m.get("flight_fraction")),
        (
            "landing approach from vertical (deg)",
            "< 45",
            design.get("approach_angle_deg"),
            m.get("max_approach_angle_deg"),
        ),
        ("peak joint speed (rad/s)", "< 5", design.get("peak_joint_speed"), m.get("peak_joint_speed")),
    ]

    def fmt(v):
        if v is None:
            return "-"
        if isinstance(v, list | tuple):
            return " .. ".join(f"{float(a):.3f}" for a in v)
        return f"{float(v):.3f}"

    lines = [
        "## RabbitRun-v0: HZD running ([Morris06])",
        "",
        f"Gait designed for {speed} m/s; closed loop = RabbitRun-v0 (MuJoCo, soft contact) with "
        f"RabbitHZDController, {m.get('strides', 0)} strides after 2 start-up strides, seed 0.",
        "",
        "| quantity | limit (Sec. 4.4) | design model | MuJoCo closed loop |",
        "|---|---|---|---|",
    ]
    lines += [f"| {name} | {lim} | {fmt(dv)} | {fmt(mv)} |" for name, lim, dv, mv in rows]
    lines += [
        "",
        "The same table for every shipped gait over 201 running steps and three seeds, with the "
        "largest pushes recovered: `python -m legged_envs.train.studies.rabbit.evaluate --push-speeds 0.58 1.0` "
        "(about 22 min on 2 shared cores); the Poincaré analysis at every gait: "
        "`python -m legged_envs.train.studies.rabbit.poincare`.",
        "",
        "![gait](rabbit_gait.png)",
        "",
    ]
    # the expert (HZD + stride-to-stride speed regulator): fixed point and restricted map from
    # uninterrupted runs; the paper's controller (paper=True, every addition off): the same plus
    # the central-difference Jacobian of the 9-D return map at the Newton-refined fixed point
    res, res_hzd = results["poincare_expert"], results["poincare_hzd"]
    restricted = {k: np.asarray(v) for k, v in res["restricted_map"].items()}
    plot_restricted_map({**res, "restricted_map": restricted}, out_dir / "rabbit_poincare.png", f"expert, {speed} m/s")
    eig = np.sort(res_hzd["eigenvalue_magnitudes"])[::-1]
    nan = float("nan")
    lines += [
        "### Poincaré map of the simulated closed loop (section: takeoff, theta_s = theta_s^-)",
        "",
        "| | expert (HZD + additions) | paper's controller (paper=True) |",
        "|---|---|---|",
        f"| zeta* = sigma^2/2 ((kg m^2/s)^2) | {res['zeta_star']:.1f} | {res_hzd['zeta_star']:.1f} |",
        f"| slope d rho / d zeta at zeta* (uninterrupted runs) | {res.get('rho_slope', nan):.3f} | "
        f"{res_hzd.get('rho_slope', nan):.3f} |",
        f"| slope from restarts at section points | - | {res_hzd.get('rho_slope_restart', nan):.3f} |",
        f"| spectral radius of the 9-D Jacobian (central differences, restarts) | - | "
        f"{res_hzd['spectral_radius']:.3f} |",
        "",
        "Comparison: [Morris06] reports zeta* = 303 and slope 0.67 at 0.58 m/s (its model); IJRR 2005 "
        "(17 kg torso, rigid impacts) 0.695 at 0.5 m/s ... 0.785 at 1.5 m/s.",
        "Eigenvalue magnitudes (paper's controller): " + ", ".join(f"{v:.3f}" for v in eig[:5]) + ".",
        "",
        "![restricted Poincaré map](rabbit_poincare.png)",
        "",
        f"_(computed in {results['seconds']:.0f} s)_",
    ]
    return "\n".join(lines)
