"""The report of ``legged-evaluate``, rendered from its results object only.

:func:`write` turns the results (``results.json``) and the traces next to them
(``traces.npz``) into ``report.md`` and a gait plot per environment; the video files the run
recorded are linked. Nothing here runs an episode.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from legged_envs.rollout import load_traces
from train import gait_plots, reporting


def format_table(rows: list[dict[str, Any]]) -> str:
    header = (
        "| command | runs | return | survival (s) | fell | speed error RMS (m/s) "
        "| steady-state error (m/s) | pitch RMS (deg) | pitch max (deg) |"
    )
    lines = [header, "|" + "---|" * 9]
    for row in rows:
        lines.append(
            f"| {row['command']} | {row['runs']} | {row['return']:.1f} | {row['survival_time']:.1f} "
            f"| {row['falls']}/{row['runs']} | {row['speed_error_rms']:.3f} "
            f"| {row['steady_state_speed_error']:.3f} "
            f"| {row['pitch_rms_deg']:.2f} | {row['pitch_max_deg']:.2f} |"
        )
    return "\n".join(lines)


def write(results: dict[str, Any], output: Path) -> Path:
    """Render ``report.md`` and the gait plots into ``output``; returns the report's path."""
    output = Path(output)
    traces = load_traces(output / results["traces"])
    report = [
        "# Expert controllers",
        "",
        f"Produced by `{results['command']}`. One episode per (seed, command); tracking figures "
        f"exclude the first {results['settling_time']:g} s (the settling time); steady-state error "
        "= |mean error| over the second half of the episode.",
        "",
    ]
    for env_id, env_result in results["environments"].items():
        names = ", ".join(env_result["command_names"])
        report += [f"## {env_id}", "", f"Command: {names} (m/s).", "", format_table(env_result["summary"]), ""]
        module = gait_plots.for_env(env_id)
        if module is not None:
            plot = output / f"{env_id}_gait.png"
            module.plot_gait(traces[env_id], plot)
            report += [f"![gait]({plot.name})", ""]
        if env_result["extra"] is not None:
            trace = traces[reporting.extra_trace_name(env_id)]
            report += [module.report_section(env_result["extra"], trace, output), ""]
        if env_result["video"] is not None:
            report += [f"Video: [{env_result['video']}]({env_result['video']})", ""]
    return reporting.write_report(output, report)
