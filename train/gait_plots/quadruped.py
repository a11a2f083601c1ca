"""Gait plots for the quadruped (QuadTrot-v0, QuadPace-v0, QuadBound-v0), after Figs. 13-14 of
[Raibert86].

Fig. 13: air-spring compression of the two pairs of the gait (and the equalization of axial forces
within a pair), body altitude. Fig. 14: desired and actual forward speed, pitch and roll.
"""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from legged_envs.rollout import Trace


def plot_gait(trace: Trace, out_path: pathlib.Path) -> None:
    """Draw Figs. 13-14 of [Raibert86] from a QuadTrot-v0 trace and save it to ``out_path``.

    Uses the spring lengths and foot contacts of the observation, the info entries
    ``command``, ``forward_velocity``, ``lateral_velocity``, ``z_position`` (true body height),
    ``pitch``, ``roll``, and the air-spring stroke of the env's design constants.
    """
    out_path = pathlib.Path(out_path)
    t = trace.time
    spring = np.stack([trace.observation(f"spring_length_{leg}") for leg in range(1, 5)], axis=1)
    compression = 100.0 * (trace.constants["spring_stroke"] - spring)  # cm
    contact = np.stack([trace.observation(f"foot_contact_{leg}") for leg in range(1, 5)], axis=1) > 0.5
    altitude = trace["z_position"]
    speed = trace["forward_velocity"]
    command = trace["command"].reshape(len(t), -1)

    fig, axes = plt.subplots(6, 1, figsize=(9, 11), sharex=True)
    pairs = trace.constants["pairs"]
    labels = [f"{name} (legs {pair[0] + 1}, {pair[1] + 1})" for name, pair in zip("AB", pairs, strict=True)]
    for ax, pair, name in zip(axes[:2], pairs, labels, strict=True):
        for leg, style in zip(pair, ("-", "--"), strict=True):
            ax.plot(t, compression[:, leg], style, lw=1.2, label=f"leg {leg + 1}")
        stance = contact[:, pair[0]] | contact[:, pair[1]]
        ax.fill_between(t, 0, 1, where=stance, transform=ax.get_xaxis_transform(), color="0.9", lw=0)
        ax.set_ylabel("spring\ncompression (cm)")
        ax.set_title(f"(a/b) air-spring compression, pair {name}; shaded: stance", fontsize=9, loc="left")
        ax.legend(loc="upper right", fontsize=8)
    axes[2].plot(t, altitude, color="k", lw=1.2)
    axes[2].set_ylabel("body altitude\nz (m)")
    axes[2].set_title("(c) altitude of the body above the floor", fontsize=9, loc="left")
    axes[3].plot(t, speed, color="C0", lw=1.2, label="actual $\\dot{x}$")
    axes[3].plot(t, command[:, 0], "--", color="k", lw=1.0, label="desired $\\dot{x}_d$")
    if command.shape[1] > 1 and np.any(command[:, 1] != 0):
        axes[3].plot(t, trace["lateral_velocity"], color="C1", lw=1.0, label="actual $\\dot{y}$")
        axes[3].plot(t, command[:, 1], ":", color="C1", lw=1.0, label="desired $\\dot{y}_d$")
    axes[3].set_ylabel("speed (m/s)")
    axes[3].set_title("forward running speed (Fig. 14)", fontsize=9, loc="left")
    axes[3].legend(loc="lower right", fontsize=8)
    axes[4].plot(t, np.degrees(trace["pitch"]), color="C2", lw=1.2)
    axes[4].set_ylabel("pitch (deg)\n+ nose down")
    axes[5].plot(t, np.degrees(trace["roll"]), color="C3", lw=1.2)
    axes[5].set_ylabel("roll (deg)\n+ left up")
    axes[5].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, lw=0.3)
    gait = {"trot": "trotting", "pace": "pacing", "bound": "bounding"}.get(trace.constants.get("gait"), "running")
    fig.suptitle(f"the quadruped {gait} (cf. [Raibert86], Figs. 13-14)")
    fig.tight_layout()
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
