"""The report of ``legged-benchmark``, rendered from its results object only.

:func:`write` turns the results (``results.json``) and the traces next to them
(``traces.npz``) into ``report.md``, the bar charts, robustness curves, learning curves and
gait plots; the videos the run recorded are linked. Nothing here runs an episode.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from legged_envs.rollout import load_traces
from legged_envs.stack import stack_line
from train import gait_plots, reporting, stats

EXPERT = "expert"
#: the episode metrics of the tables: (key of legged_envs.metrics, label, unit)
METRICS = (
    ("return", "return", ""),
    ("survived", "survival rate", ""),
    ("survival_time", "time to fall or end", "s"),
    ("speed_error_rms", "speed error RMS", "m/s"),
    ("steady_state_speed_error", "steady-state speed error", "m/s"),
    ("distance", "distance", "m"),
    ("attitude_rms_deg", "attitude RMS", "deg"),
    ("cost_of_transport", "cost of transport", ""),
    ("peak_effort", "peak actuator effort / limit", ""),
)


# ---------------------------------------------------------------- tables
def fmt(entry, digits=3) -> str:
    if entry is None:
        return "n/a"
    m, lo, hi = entry["mean"]
    return f"{m:.{digits}g} [{lo:.{digits}g}, {hi:.{digits}g}]"


def nominal_table(summaries: dict[str, dict]) -> str:
    keys = [k for k, _, _ in METRICS]
    header = "| policy | runs | " + " | ".join(f"{name}{f' ({u})' if u else ''}" for _, name, u in METRICS) + " |"
    lines = [header, "|" + "---|" * (len(keys) + 2)]
    for group, summary in summaries.items():
        runs = max((v["runs"] for v in summary.values() if v), default=0)
        lines.append(f"| {group} | {runs} | " + " | ".join(fmt(summary[k]) for k in keys) + " |")
    return "\n".join(lines)


def iqm_table(summaries: dict[str, dict]) -> str:
    lines = ["| policy | return IQM [95% CI] | speed error RMS IQM [95% CI] |", "|---|---|---|"]
    for group, summary in summaries.items():
        cells = []
        for key in ("return", "speed_error_rms"):
            entry = summary[key]
            cells.append("n/a" if entry is None else "{:.3g} [{:.3g}, {:.3g}]".format(*entry["iqm"]))
        lines.append(f"| {group} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def robustness_section(curves: dict[str, dict], mass: float) -> list[str]:
    lines = ["Robustness (success rate = share of episodes without a fall):", ""]
    for sweep, data in curves.items():
        header = f"| {sweep} ({data['unit']}) | " + " | ".join(f"{lv:g}" for lv in data["levels"]) + " |"
        lines += [header, "|" + "---|" * (len(data["levels"]) + 1)]
        lines += [f"| {g} | " + " | ".join(f"{r:.2f}" for r in rates) + " |" for g, rates in data["success"].items()]
        if data["keyword"] == "push_impulse":
            lines.append("")
            for g, rates in data["success"].items():
                level = stats.half_failure_level(data["levels"], rates)
                if rates[0] <= 0.5 and data["levels"][0] == 0:
                    lines.append(f"- {g}: falls unpushed (half the episodes or more fall with no push)")
                elif np.isfinite(level):
                    lines.append(f"- {g}: half the episodes fall at a push of {level * mass:.1f} N s ({level:.2f} m/s)")
                else:
                    lines.append(f"- {g}: more than half the episodes survive every push tried")
        lines.append("")
    return lines


# ---------------------------------------------------------------- plots
def bar_chart(env_id, summaries, path: Path) -> None:
    keys = [
        ("return", "return"),
        ("speed_error_rms", "speed error RMS (m/s)"),
        ("cost_of_transport", "cost of transport"),
    ]
    fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 3.6))
    groups = list(summaries)
    for ax, (key, label) in zip(axes, keys, strict=True):
        for i, group in enumerate(groups):
            entry = summaries[group][key]
            if entry is None:
                continue
            m, lo, hi = entry["mean"]
            ax.bar(i, m, yerr=[[m - lo], [hi - m]], capsize=4, color=f"C{i}")
        expert = summaries.get(EXPERT, {}).get(key)
        if expert is not None:
            ax.axhline(expert["mean"][0], color="k", ls="--", lw=1, label="expert")
        ax.set_xticks(range(len(groups)), [g.replace(" + ", "\n+ ") for g in groups], fontsize=7)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{env_id}: mean over runs, 95% bootstrap intervals")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def robustness_plot(env_id, curves, path: Path) -> None:
    fig, axes = plt.subplots(1, len(curves), figsize=(3.6 * len(curves), 3.4), squeeze=False)
    for ax, (sweep, data) in zip(axes[0], curves.items(), strict=True):
        for i, (group, rates) in enumerate(data["success"].items()):
            ls = "--" if group == EXPERT else "-"
            ax.plot(data["levels"], rates, marker="o", ls=ls, color="k" if group == EXPERT else f"C{i}", label=group)
        ax.set_xlabel(f"{sweep} ({data['unit']})")
        ax.set_ylabel("success rate (no fall)")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{env_id}: robustness")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def learning_plot(env_id, curves: dict[str, Any], path: Path) -> None:
    """Evaluation return against steps and against wall-clock time, one line per run."""
    fig, (ax_steps, ax_time) = plt.subplots(1, 2, figsize=(11, 3.8))
    colors: dict[str, str] = {}
    for run in curves["runs"]:
        color = colors.setdefault(run["group"], f"C{len(colors)}")
        label = run["group"] if run["group"] not in ax_steps.get_legend_handles_labels()[1] else None
        ax_steps.plot(run["steps"], run["returns"], color=color, label=label, alpha=0.8)
        wall = run["wall_minutes"]
        if wall:
            ax_time.plot(wall, run["returns"][: len(wall)], color=color, alpha=0.8)
    for ax in (ax_steps, ax_time):
        ax.axhline(curves["expert_return"], color="k", ls="--", lw=1, label="expert" if ax is ax_steps else None)
        ax.set_ylabel("evaluation return")
        ax.grid(alpha=0.3)
    ax_steps.set_xlabel("environment steps")
    ax_time.set_xlabel("wall-clock time (min)")
    ax_steps.legend(fontsize=8)
    fig.suptitle(f"{env_id}: learning curves (each line one training seed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------- report
def header(results: dict[str, Any]) -> list[str]:
    settings = results["settings"]
    return [
        "# Benchmark: experts and learned policies",
        "",
        f"Produced by `{results['command']}` in {results['elapsed_minutes']:.1f} min on this machine. "
        f"Seed blocks (runs per policy): {len(settings['seeds'])}; episodes per run: {settings['episodes']}; "
        f"episode length: {settings['seconds']:g} s; tracking figures exclude the first "
        f"{results['settling_time']:g} s (the settling time). Cells: mean over runs "
        "[95% percentile-bootstrap interval over runs]. Run *r* of every policy plays the same "
        "episode seeds, so every policy meets the same commands and pushes.",
        "",
        stack_line(results.get("stack")),
        "",
    ]


def environment_section(env_id: str, env: dict[str, Any], traces: dict, output: Path) -> list[str]:
    summaries = env["summary"]
    lines = [f"## {env_id}", "", nominal_table(summaries), "", "Interquartile mean:", "", iqm_table(summaries), ""]
    lines += [
        "Zero-residual sanity row equals the expert episode for episode: "
        + ("**yes**" if env["zero_residual_equals_expert"] else "**NO**"),
        "",
    ]
    improvement = env["probability_of_improvement_over_expert"]
    if improvement:
        lines += ["Probability that a run of the policy beats a run of the expert on return:", ""]
        lines += [f"- {g}: {p:.2f} [{lo:.2f}, {hi:.2f}]" for g, (p, lo, hi) in improvement.items()]
        lines.append("")
    bar_chart(env_id, summaries, output / f"{env_id}_bars.png")
    lines += [f"![bars]({env_id}_bars.png)", ""]
    if env["robustness"]:
        robustness_plot(env_id, env["robustness"], output / f"{env_id}_robustness.png")
        lines += robustness_section(env["robustness"], env["mass"])
        lines += [f"![robustness]({env_id}_robustness.png)", ""]
    if env["learning_curves"] is not None:
        learning_plot(env_id, env["learning_curves"], output / f"{env_id}_learning.png")
        lines += [f"![learning curves]({env_id}_learning.png)", ""]
    module = gait_plots.for_env(env_id)
    for gait in env["gaits"]:
        if module is not None:
            module.plot_gait(traces[gait["trace"]], output / f"{gait['name']}_gait.png", policy=gait["group"])
            lines += [f"Gait of {gait['group']}: ![gait]({gait['name']}_gait.png)", ""]
        if gait["video"] is not None:
            lines += [f"Video of {gait['group']}: [{gait['video']}]({gait['video']})", ""]
    if env.get("extra") is not None:
        trace = traces[reporting.extra_trace_name(env_id)]
        lines += [module.report_section(env["extra"], trace, output), ""]
    return lines


def write(results: dict[str, Any], output: Path) -> Path:
    """Render ``report.md`` and its plots into ``output``; returns the report's path."""
    output = Path(output)
    traces = load_traces(output / results["traces"])
    lines = header(results)
    for env_id, env in results["environments"].items():
        lines += environment_section(env_id, env, traces, output)
    return reporting.write_report(output, lines)
