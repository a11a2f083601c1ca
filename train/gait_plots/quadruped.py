"""Gait plots for the quadruped (QuadTrot-v0, QuadPace-v0, QuadBound-v0, QuadRun-v0), after Figs. 13-14 of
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


def step_pairs(trace: Trace) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The leg pairs of the gait run at each step, ``(steps, 2, 2)`` (0-based legs), and the gaits
    run, each with its boolean step mask, in the order first run. One gait: the env's ``pairs``.
    ``QuadRun-v0`` (``gait_pairs`` in the constants): the gait the controller ran where the trace
    recorded it (``controller_gait``, the gait-choice report), else the one the env asked for
    (``gait_index``)."""
    c = trace.constants
    steps = len(trace.time)
    key = "controller_gait" if "controller_gait" in trace else "gait_index"
    if "gait_pairs" not in c or key not in trace:
        return np.broadcast_to(np.asarray(c["pairs"]), (steps, 2, 2)), {c.get("gait", "trot"): np.ones(steps, bool)}
    names = list(c["gait_names"])
    index = trace[key].astype(int)
    pairs = np.asarray([c["gait_pairs"][names[i]] for i in index]).reshape(steps, 2, 2)
    order = dict.fromkeys(names[i] for i in index)
    return pairs, {g: index == names.index(g) for g in order}


def plot_gait(trace: Trace, out_path: pathlib.Path, policy: str = "the expert") -> None:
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
    pairs, gaits = step_pairs(trace)  # (steps, pair A/B, two legs), the gaits run
    rows = np.arange(len(t))
    for k, (ax, name) in enumerate(zip(axes[:2], "AB", strict=True)):
        legs = pairs[:, k]
        if len(gaits) == 1:
            title, names = f"pair {name} (legs {legs[0, 0] + 1}, {legs[0, 1] + 1})", [f"leg {i + 1}" for i in legs[0]]
        else:  # QuadRun-v0: the pair of the gait being run at each step
            which = ", ".join(
                f"{g} {legs[np.argmax(gi)][0] + 1}, {legs[np.argmax(gi)][1] + 1}" for g, gi in gaits.items()
            )
            title, names = f"pair {name} of the gait run (legs: {which})", ["its first leg", "its second leg"]
        for j, style in enumerate(("-", "--")):
            ax.plot(t, compression[rows, legs[:, j]], style, lw=1.2, label=names[j])
        stance = contact[rows, legs[:, 0]] | contact[rows, legs[:, 1]]
        ax.fill_between(t, 0, 1, where=stance, transform=ax.get_xaxis_transform(), color="0.9", lw=0)
        ax.set_ylabel("spring\ncompression (cm)")
        ax.set_title(f"(a/b) air-spring compression, {title}; shaded: stance", fontsize=9, loc="left")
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
    words = {"trot": "trotting", "pace": "pacing", "bound": "bounding"}
    gait = words[next(iter(gaits))] if len(gaits) == 1 else f"running ({', '.join(gaits)})"
    fig.suptitle(f"the quadruped {gait}, {policy} (cf. [Raibert86], Figs. 13-14)")
    fig.tight_layout()
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
