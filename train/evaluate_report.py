"""The report of ``legged-evaluate``, rendered from its results object only.

:func:`write` turns the results (``results.json``) and the traces next to them
(``traces.npz``) into ``report.md`` and a gait plot per environment; the video files the run
recorded are linked. Where the results hold the paper's controller alone (``"paper"``), its rows
stand beside the expert's with what keeps it from the paper's figures on this model, or why there
are none. Nothing here runs an episode.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from legged_envs.rollout import load_traces
from legged_envs.stack import stack_line
from legged_envs.train import gait_plots, reporting

COLUMNS = (
    "| command | runs | return | survival (s) | fell | speed error RMS (m/s) "
    "| steady-state error (m/s) | pitch RMS (deg) | pitch max (deg) |"
)


def _cells(row: dict[str, Any]) -> str:
    return (
        f"| {row['runs']} | {row['return']:.1f} | {row['survival_time']:.1f} "
        f"| {row['falls']}/{row['runs']} | {row['speed_error_rms']:.3f} "
        f"| {row['steady_state_speed_error']:.3f} "
        f"| {row['pitch_rms_deg']:.2f} | {row['pitch_max_deg']:.2f} |"
    )


def format_table(rows: list[dict[str, Any]], paper: dict[str, Any] | None = None) -> str:
    """The expert's per-command table; with ``paper`` (the results' ``"paper"`` entry, when it has
    rows) the paper's controller alone beside it: a ``controller`` column, the two rows of each
    command together, and a ``note`` column where the paper rows have one (the quadruped's heading)."""
    paper_rows = {r["command"]: r for r in (paper or {}).get("summary", [])}
    if not paper_rows:
        lines = [COLUMNS, "|" + "---|" * 9]
        lines += [f"| {row['command']} " + _cells(row) for row in rows]
        return "\n".join(lines)
    has_note = any("note" in r for r in paper_rows.values())
    header = "| command | controller " + COLUMNS.removeprefix("| command ") + (" note |" if has_note else "")
    lines = [header, "|" + "---|" * (10 + has_note)]
    for row in rows:
        lines.append(f"| {row['command']} | expert " + _cells(row) + (" - |" if has_note else ""))
        if row["command"] in paper_rows:
            other = paper_rows[row["command"]]
            note = f" {other.get('note', '-')} |" if has_note else ""
            lines.append(f"| {row['command']} | paper alone " + _cells(other) + note)
    return "\n".join(lines)


def paper_lines(paper: dict[str, Any] | None) -> list[str]:
    """What the report says about the paper's controller alone, above the table."""
    if paper is None:
        return []
    if paper.get("configuration") is None:
        return [f"Paper's controller alone: no figures ({paper['reason']}).", ""]
    return [
        f"Beside the expert, *paper alone*: {paper['configuration']} "
        "(`legged_envs.train.studies.paper_check`), same commands, "
        f"seeds and length. On this model: {paper['limitation']}.",
        "",
    ]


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
        stack_line(results.get("stack")),
        "",
    ]
    for env_id, env_result in results["environments"].items():
        names = ", ".join(env_result["command_names"])
        paper = env_result.get("paper")
        report += [f"## {env_id}", "", f"Command: {names} (m/s).", "", *paper_lines(paper)]
        report += [format_table(env_result["summary"], paper), ""]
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
