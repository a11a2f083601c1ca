"""Gait plot for RaibertHopper-v0, in the manner of [Raibert86], Figs. 13-14 (draws from a trace only)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from legged_envs.rollout import Trace


def plot_gait(trace: Trace, out_path: Path, policy: str = "the expert (three-part controller)") -> None:
    """Forward speed against command, hip height, pitch and spring compression over time."""
    t = trace.time
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    axes[0].plot(t, trace["x_velocity"], label="actual (simulator)")
    axes[0].plot(t, trace.observation("forward_velocity_estimate"), lw=0.8, alpha=0.7, label="on-board estimate")
    axes[0].plot(t, trace["command"].reshape(len(t), -1)[:, 0], "k--", label="desired")
    axes[0].set_ylabel("forward speed (m/s)")
    axes[0].legend(loc="lower right", fontsize=8)
    axes[1].plot(t, trace["z_position"])
    axes[1].set_ylabel("hip height (m)")
    axes[2].plot(t, np.degrees(trace["pitch"]))
    axes[2].axhline(5.0, color="grey", ls=":", lw=0.8)
    axes[2].axhline(-5.0, color="grey", ls=":", lw=0.8)
    axes[2].set_ylabel("pitch (deg)\n+ nose down")
    axes[3].plot(t, 100.0 * trace.observation("spring_compression"))
    axes[3].set_ylabel("spring\ncompression (cm)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"RaibertHopper-v0, {policy}")
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
