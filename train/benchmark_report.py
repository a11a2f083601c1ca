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
from legged_envs.train import gait_plots, reporting, stats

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


def run_group(cfg: dict[str, Any]) -> str:
    """The group of a training run, the one label of its bars, curves and videos: algorithm and
    mode (scratch, residual; + BC)."""
    mode = "residual" if cfg["residual"] else "scratch"
    if cfg.get("bc_init"):
        mode += " + BC"
    return f"{cfg['algo'].upper()} {mode}"


def _pairable(episode: dict[str, Any]) -> bool:
    keys = ("seed", "command", "return", "distance", "survived")
    return all(episode.get(key) is not None for key in keys) and len(episode["command"]) > 0


def command_regime_cells(env: dict[str, Any], bins: int = 3) -> tuple[list[str], dict[str, list]]:
    """Each learned policy against the expert by commanded forward speed (the command's first entry):
    the episodes in equal thirds of the range of commands met, each paired with the expert's episode
    of its seed. Returns the thirds' labels and, per group, per third, ``{"ratio", "distance_ratio",
    "survived", "episodes"}`` (the policy's return over the expert's, mean over the episodes; its
    distance over the expert's, mean over the episodes it survived, None if none: a fall's distance
    is no figure; episodes survived; episodes played) or None where the third holds none of its
    episodes. Results whose episodes carry no seed, command or distance (older ones) give none."""
    episodes = env["episodes"]
    expert = {e["seed"]: e for e in episodes.get(EXPERT, []) if _pairable(e) and e["return"] > 0 and e["distance"] > 0}
    speeds = [e["command"][0] for e in expert.values()]
    groups = [g for g in episodes if g != EXPERT and not g.startswith(f"{EXPERT} +")]
    if not groups or len(speeds) < bins or max(speeds) <= min(speeds):
        return [], {}
    edges = np.linspace(min(speeds), max(speeds), bins + 1)
    labels = [f"{lo:.2f}-{hi:.2f}" for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    table = {}
    for group in groups:
        cells: list[list[tuple[float, float, bool]]] = [[] for _ in range(bins)]
        for e in episodes[group]:
            ref = expert.get(e.get("seed"))
            if ref is not None and _pairable(e):
                k = min(int(np.searchsorted(edges, e["command"][0], side="right")) - 1, bins - 1)
                cells[k].append((e["return"] / ref["return"], e["distance"] / ref["distance"], bool(e["survived"])))
        table[group] = [
            {
                "ratio": float(np.mean([r for r, _, _ in c])),
                "distance_ratio": float(np.mean([d for _, d, s in c if s])) if any(s for _, _, s in c) else None,
                "survived": sum(s for _, _, s in c),
                "episodes": len(c),
            }
            if c
            else None
            for c in cells
        ]
    return labels, table


def regime_cell_text(cell: dict[str, Any] | None) -> str:
    """One cell of the command-regime table: return ratio / distance ratio, episodes survived."""
    if cell is None:
        return "–"
    distance = "n/a" if cell["distance_ratio"] is None else f"{cell['distance_ratio']:.2f}"
    return f"{cell['ratio']:.2f} / {distance}, {cell['survived']} of {cell['episodes']}"


def command_regimes(env: dict[str, Any]) -> list[str]:
    """The table of :func:`command_regime_cells`: where a policy loses to the expert, at which speeds."""
    labels, table = command_regime_cells(env)
    if not table:
        return []
    lines = [
        "By commanded forward speed (m/s; the range of commands met cut in thirds): the policy's return over "
        "the expert's on the same episodes (mean over the third's episodes) / its distance over the expert's "
        "(mean over the episodes it survived; n/a if none); episodes survived of those played.",
        "",
        "| policy | " + " | ".join(labels) + " |",
        "|---|" + "---|" * len(labels),
    ]
    lines += [f"| {group} | " + " | ".join(map(regime_cell_text, cells)) + " |" for group, cells in table.items()]
    return [*lines, ""]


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
#: colour of the expert in every figure; the other methods take the default cycle in turn
EXPERT_COLOR = "k"
#: columns of the robustness figure's grid
ROBUSTNESS_COLUMNS = 3


def method_colors(results: dict[str, Any]) -> dict[str, str]:
    """One colour per method (policy group) for every figure of the report: the expert black,
    the others ``C0``, ``C1``, ... in the order they first appear over all environments (their
    tables, robustness sweeps and learning curves)."""
    groups: list[str] = []
    for env in results["environments"].values():
        groups += list(env["summary"])
        for data in (env.get("robustness") or {}).values():
            groups += list(data["success"])
        groups += [run["group"] for run in (env.get("learning_curves") or {"runs": []})["runs"]]
    colors: dict[str, str] = {}
    for group in dict.fromkeys(groups):
        colors[group] = EXPERT_COLOR if group == EXPERT else f"C{sum(g != EXPERT for g in colors)}"
    return colors


def bar_chart(env_id, summaries, path: Path, colors: dict[str, str]) -> None:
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
            ax.bar(i, m, yerr=[[m - lo], [hi - m]], capsize=4, color=colors[group])
        expert = summaries.get(EXPERT, {}).get(key)
        if expert is not None:
            ax.axhline(expert["mean"][0], color=colors.get(EXPERT, EXPERT_COLOR), ls="--", lw=1, label="expert")
        ax.set_xticks(range(len(groups)), [g.replace(" + ", "\n+ ") for g in groups], fontsize=7)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{env_id}: mean over runs, 95% bootstrap intervals")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def episode_counts(env: dict[str, Any]) -> dict[str, int]:
    """Episodes behind each point of a policy's robustness curves: every level of a sweep plays
    the episode seeds of the nominal condition, so as many as the policy's nominal episodes."""
    return {group: len(episodes) for group, episodes in env["episodes"].items()}


def success_interval(rate: float, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a success rate measured on ``n`` episodes."""
    return stats.wilson_interval(round(rate * n), n)


def robustness_figure(env_id, curves, counts: dict[str, int], colors: dict[str, str]):
    """The robustness curves as a grid of panels (:data:`ROBUSTNESS_COLUMNS` a row), one per
    sweep: success rate against level, one line per method, 95 % Wilson intervals as error bars."""
    ncols = min(ROBUSTNESS_COLUMNS, len(curves))
    nrows = -(-len(curves) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.4 * nrows + 0.6), squeeze=False)
    for ax, (sweep, data) in zip(axes.flat, curves.items(), strict=False):
        groups = list(data["success"])
        levels = np.asarray(data["levels"], dtype=float)
        span = float(np.ptp(levels)) or 1.0
        for i, group in enumerate(groups):
            rates = np.asarray(data["success"][group], dtype=float)
            low, high = np.array([success_interval(r, counts[group]) for r in rates]).T
            style = {"color": colors[group], "ls": "--" if group == EXPERT else "-"}
            ax.plot(levels, rates, marker="o", label=f"{group} (n={counts[group]})", **style)
            shift = 0.012 * span * (i - (len(groups) - 1) / 2)  # side by side where they coincide
            yerr = [np.clip(rates - low, 0, None), np.clip(high - rates, 0, None)]
            ax.errorbar(levels + shift, rates, yerr=yerr, fmt="none", ecolor=colors[group], capsize=3, alpha=0.8)
        ax.set_xlabel(f"{sweep} ({data['unit']})")
        ax.set_ylabel("success rate (no fall)")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(curves) :]:
        ax.set_axis_off()
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), fontsize=9, frameon=False)
    fig.suptitle(
        f"{env_id}: robustness. Error bars: 95% Wilson score intervals of each success rate "
        "(n episodes per point, in the legend)"
    )
    fig.tight_layout(rect=(0, 0.5 / (3.4 * nrows + 0.6), 1, 1))
    return fig


def interval_caption(curves, counts: dict[str, int]) -> str:
    """What the robustness figure's error bars are, and the episodes behind each point."""
    groups = dict.fromkeys(group for data in curves.values() for group in data["success"])
    episodes = ", ".join(f"{group} {counts[group]}" for group in groups)
    return f"Error bars: 95% Wilson score intervals of each success rate (episodes per point: {episodes})."


def robustness_plot(env_id, curves, path: Path, counts: dict[str, int], colors: dict[str, str]) -> None:
    fig = robustness_figure(env_id, curves, counts, colors)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def learning_plot(env_id, curves: dict[str, Any], path: Path, colors: dict[str, str]) -> None:
    """Evaluation return against steps and against wall-clock time, one line per run."""
    fig, (ax_steps, ax_time) = plt.subplots(1, 2, figsize=(11, 3.8))
    for run in curves["runs"]:
        color = colors[run["group"]]
        label = run["group"] if run["group"] not in ax_steps.get_legend_handles_labels()[1] else None
        ax_steps.plot(run["steps"], run["returns"], color=color, label=label, alpha=0.8)
        wall = run["wall_minutes"]
        if wall:
            ax_time.plot(wall, run["returns"][: len(wall)], color=color, alpha=0.8)
    for ax in (ax_steps, ax_time):
        ax.axhline(
            curves["expert_return"],
            color=colors.get(EXPERT, EXPERT_COLOR),
            ls="--",
            lw=1,
            label="expert" if ax is ax_steps else None,
        )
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
def produced_in(results: dict[str, Any]) -> str:
    """How long the episodes took, and, for a report merged of pieces, each piece's command."""
    pieces = results.get("pieces", [])
    minutes = f"{results['elapsed_minutes']:.1f} min on this machine"
    if not pieces:
        return f"in {minutes}"
    made = ", ".join(f"`{piece['command']}` ({piece['elapsed_minutes']:.1f} min)" for piece in pieces)
    return f"from {len(pieces)} pieces ({minutes} in all): {made}"


def header(results: dict[str, Any]) -> list[str]:
    settings = results["settings"]
    return [
        "# Benchmark: experts and learned policies",
        "",
        f"Produced by `{results['command']}` {produced_in(results)}. "
        f"Seed blocks (runs per policy): {len(settings['seeds'])}; episodes per run: {settings['episodes']}; "
        f"episode length: {settings['seconds']:g} s; tracking figures exclude the first "
        f"{results['settling_time']:g} s (the settling time). Cells: mean over runs "
        "[95% percentile-bootstrap interval over runs]. Run *r* of every policy plays the same "
        "episode seeds, so every policy meets the same commands and pushes.",
        "",
        stack_line(results.get("stack")),
        "",
    ]


def environment_section(
    env_id: str, env: dict[str, Any], traces: dict, output: Path, colors: dict[str, str]
) -> list[str]:
    summaries = env["summary"]
    task = env.get("env_kwargs") or {}
    task_text = ", ".join(f"`{k}={v!r}`" for k, v in sorted(task.items())) or "the registered task"
    lines = [f"## {env_id}", "", f"Every policy plays the same episodes of {task_text}.", ""]
    lines += [nominal_table(summaries), "", "Interquartile mean:", "", iqm_table(summaries), ""]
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
    lines += command_regimes(env)
    bar_chart(env_id, summaries, output / f"{env_id}_bars.png", colors)
    lines += [f"![bars]({env_id}_bars.png)", ""]
    if env["robustness"]:
        counts = episode_counts(env)
        robustness_plot(env_id, env["robustness"], output / f"{env_id}_robustness.png", counts, colors)
        lines += robustness_section(env["robustness"], env["mass"])
        lines += [f"![robustness]({env_id}_robustness.png)", "", interval_caption(env["robustness"], counts), ""]
    if env["learning_curves"] is not None:
        learning_plot(env_id, env["learning_curves"], output / f"{env_id}_learning.png", colors)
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
    colors = method_colors(results)
    for env_id, env in results["environments"].items():
        lines += environment_section(env_id, env, traces, output, colors)
    return reporting.write_report(output, lines)
