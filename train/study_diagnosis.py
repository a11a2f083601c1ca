"""Why a method of the learning study misses its aim, as the study report says it: measured, not
guessed.

Per cell: how its training episodes ended and its training rollouts' reward terms (and their sum,
the objective per step) in each third of the budget, from the runs' Monitor files and exported
TensorBoard scalars; and, from ``legged-benchmark`` results of the same runs, its return and
distance over the expert's by commanded speed on fixed commands. Per method that misses the aim
(P(beats expert) < :data:`AIM_PROBABILITY`), one line: its IQM curve's peak and where it fell below
the expert, how its episodes ended, what training did to its own objective, and at which speeds it
loses. :mod:`legged_envs.train.study_report` renders these lines into its report.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.train import benchmark_report

#: the thirds of a run's budget in which training is summarized, as fractions of it
THIRDS = {"first third": (0, 1 / 3), "middle": (1 / 3, 2 / 3), "last third": (2 / 3, 1.01)}
#: the aim of the study: a method beats its expert when P(beats expert) reaches this
AIM_PROBABILITY = 0.9
#: the one ``tracking/`` scalar (the callbacks' |tracked - commanded| speed): beside the reward terms, not in their sum
SPEED_ERROR = "speed_error"


def ending_shares(group: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """How training episodes ended, as shares, in the first, middle and last thirds of the budget."""
    budget = group[0]["cfg"]["timesteps"]
    out = {}
    for part, (lo, hi) in THIRDS.items():
        reasons = Counter(reason for r in group for step, reason in r["endings"] if lo * budget <= step < hi * budget)
        total = sum(reasons.values())
        out[part] = {k: v / total for k, v in sorted(reasons.items())} if total else {}
    return out


def term_means(group: list[dict[str, Any]]) -> dict[str, Any]:
    """The training rollouts' reward terms per step and speed error (``reward/*``,
    ``tracking/speed_error`` of the exported scalars) in each third of the budget: the mean over
    a run's logged points in that third, then over the runs that have scalars (``n_runs``); and
    under ``reward_per_step`` the sum of the reward terms' means in each third (the training
    objective per step: whether training raised it)."""
    budget = group[0]["cfg"]["timesteps"]
    have = [r["scalars"] for r in group if r.get("scalars")]
    out: dict[str, Any] = {"n_runs": len(have), "reward_per_step": {}}
    for part, (lo, hi) in THIRDS.items():
        means: dict[str, list[float]] = {}
        rewards = set()
        for scalars in have:
            for tag, points in scalars.items():
                if not tag.startswith(("reward/", "tracking/")):
                    continue
                inside = [value for step, value in points if lo * budget <= step < hi * budget]
                if inside:
                    means.setdefault(tag.split("/", 1)[1], []).append(float(np.mean(inside)))
                    rewards |= {tag.split("/", 1)[1]} if tag.startswith("reward/") else set()
        out[part] = {name: float(np.mean(values)) for name, values in sorted(means.items())}
        if rewards:  # summed in one order (a set's varies by process): the same figure bit for bit
            out["reward_per_step"][part] = float(sum(out[part][name] for name in sorted(rewards)))
    return out


def benchmark_regimes(paths: list[Path]) -> dict[str, dict[str, Any]]:
    """env id -> {"source", "speeds", "groups"}: the command-regime cells of the ``legged-benchmark``
    results in ``paths`` (:func:`legged_envs.train.benchmark_report.command_regime_cells`; pieces
    of one benchmark, or the merged one). Raises ``UsageError``."""
    from legged_envs.train.reporting import read_results

    found = {}
    for path in paths:
        for env_id, env in read_results(path, "legged-benchmark", "--benchmark")["environments"].items():
            speeds, groups = benchmark_report.command_regime_cells(env)
            if groups:
                found[env_id] = {"source": path.as_posix(), "speeds": speeds, "groups": groups}
    return found


def attach_regimes(summary: dict[str, Any], group: list[dict[str, Any]], regimes: dict[str, Any] | None) -> dict:
    """``summary`` with its method's command-regime cells from the benchmark, where it has them."""
    cells = (regimes or {}).get("groups", {}).get(benchmark_report.run_group(group[0]["cfg"]))
    if cells is not None:
        summary["command_regimes"] = {"source": regimes["source"], "speeds": regimes["speeds"], "cells": cells}
    return summary


def curve_text(c: dict[str, Any]) -> str:
    """The shortfall's clause on the IQM curve: the peak and its step, the first evaluation after
    the peak below the expert's IQM, the final IQM."""
    steps, iqm, expert = c["curve"]["steps"], c["curve"]["iqm"], c["expert_iqm"]
    peak = int(np.argmax(iqm))
    below = next((k for k in range(peak, len(iqm)) if iqm[k] < expert), None)
    text = f"peak IQM {iqm[peak]:.0f} at {steps[peak]:,} steps ({iqm[peak] / expert:.2f} of the expert's {expert:.0f})"
    if iqm[peak] < expert:
        text += "; never at the expert"
    elif below is not None:
        text += f"; below the expert from {steps[below]:,} steps on ({iqm[below]:.0f})"
    return text + f"; final {iqm[-1]:.0f} ({iqm[-1] / expert:.2f})"


def training_text(c: dict[str, Any]) -> str:
    """The shortfall's clauses on training: the most common ending and the reward per step of the
    training rollouts, in the first and the last third."""
    text = ""
    endings = c.get("endings") or {}
    if endings.get("first third") and endings.get("last third"):
        first, last = endings["first third"], endings["last third"]
        a, b = max(first, key=first.get), max(last, key=last.get)
        text += (
            f"; training episodes ended mostly by {a} ({first[a]:.0%}) in the first third "
            f"and by {b} ({last[b]:.0%}) in the last"
        )
    objective = (c.get("reward_terms") or {}).get("reward_per_step", {})
    if "first third" in objective and "last third" in objective:
        first, last = objective["first third"], objective["last third"]
        text += (
            f"; the training rollouts' reward per step went from {first:+.3f} in the first third to "
            f"{last:+.3f} in the last ({'up' if last > first else 'down'})"
        )
    return text


def regime_clause(regimes: dict[str, Any] | None) -> str:
    """The shortfall's clause on command regimes (the benchmark's fixed commands), or nothing."""
    if not regimes:
        return ""

    def third(speeds: str, cell: dict[str, Any]) -> str:
        covered = cell["distance_ratio"]
        covered = "" if covered is None else f", covering {covered:.2f} of the expert's distance"
        return f"{cell['ratio']:.2f} at {speeds} m/s ({cell['survived']} of {cell['episodes']} survived{covered})"

    said = ", ".join(third(s, c) for s, c in zip(regimes["speeds"], regimes["cells"], strict=True) if c is not None)
    return f"; on fixed commands (`{regimes['source']}`), its return over the expert's {said}"


def shortfall_lines(cells: dict[str, Any]) -> list[str]:
    """Where each method that misses the aim (P(beats expert) < :data:`AIM_PROBABILITY`) falls
    short: its IQM curve, how its training episodes ended and what its training reward did, and
    (with ``--benchmark``) at which commanded speeds it loses to the expert on fixed commands."""
    lines = []
    for method, c in cells.items():
        p = c.get("prob_improvement_vs_expert")
        if not p or not c.get("curve") or p["point"] >= AIM_PROBABILITY:
            continue
        text = curve_text(c) + training_text(c) + regime_clause(c.get("command_regimes"))
        lines.append(f"- {method}: P(beats expert) {p['point']:.2f}, short of {AIM_PROBABILITY}: {text}.")
    return ["", "Where the aim (P(beats expert) >= 0.9) is missed:", "", *lines] if lines else []


def terms_lines(cells: dict[str, Any]) -> list[str]:
    """The reward-term lines of an env id's cells (those whose runs carry exported scalars)."""
    lines = []
    for method, c in cells.items():
        terms = c.get("reward_terms") or {}
        for part in THIRDS if terms.get("n_runs") else ():
            means = dict(terms[part])
            speed_error = means.pop(SPEED_ERROR, None)
            text = ", ".join(f"{k} {v:+.3f}" for k, v in means.items()) or "nothing logged"
            if part in terms.get("reward_per_step", {}):
                text = f"reward {terms['reward_per_step'][part]:+.3f} = {text}"
            text += "" if speed_error is None else f"; speed error {speed_error:.3f} m/s"
            lines.append(f"- {method} ({terms['n_runs']} of {c['n_seeds']} runs), {part}: {text}")
    if not lines:
        return []
    head = (
        "Reward per step (the sum of its terms, then each term) and the speed error (m/s) of the training "
        "rollouts, from the runs' TensorBoard"
    )
    note = (
        " scalars (`scalars.json`; runs exported before it existed have none; an off-policy run made before "
        "commit 4edf771 logged each point as one step's values, not the mean over the steps since the last point):"
    )
    return ["", head + note, "", *lines]
