"""The ablations' view of the learning study (``study_report --baseline``).

An ablation grid (``train/studies/stall_rule.yml``, ``discount.yml``, ``sac_collapse.yml``) trains
tagged cells, ``method[tag]``, that change one thing against the main grid's method. Its baseline is
the main grid's runs of the untagged method with the cells' seeds (paired), each cut at the cell's
budget: its evaluations, training endings and reward terms up to it. Beside the cells' figures the
report says which env keywords a cell changes (its evaluation returns are on its own task) and which
cells evaluate identically seed by seed (an ablation that changed nothing the runs met).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from legged_envs.train.usage import UsageError


def cut_at(run: dict[str, Any], budget: int) -> dict[str, Any]:
    """``run`` as if its budget were ``budget``: its evaluations, training endings and scalars up to
    it (finished when it has an evaluation at it), for a longer run as an ablation's baseline."""
    evaluations = [e for e in run["evaluations"] if e["num_timesteps"] <= budget]
    scalars = run["scalars"] and {tag: [p for p in points if p[0] <= budget] for tag, points in run["scalars"].items()}
    return {
        **run,
        "cfg": {**run["cfg"], "timesteps": budget},
        "evaluations": evaluations,
        "finished": bool(evaluations) and evaluations[-1]["num_timesteps"] >= budget,
        "endings": [(step, reason) for step, reason in run["endings"] if step <= budget],
        "scalars": scalars,
    }


def ablation_runs(found: list[dict[str, Any]], planned: dict) -> tuple[list[dict[str, Any]], dict[str, int]]:
    """An ablation grid's view of ``found``: the runs of its cells, and as their baseline the runs of
    the same id and method without the cell's tag (the main grid's) with the cells' seeds, each cut
    at the cell's budget; and the baseline cells, (env id, method) -> {"seeds", "timesteps"}."""
    budgets: dict[tuple[str, str], dict[str, Any]] = {}
    for (env_id, name), cell in planned.items():
        if "[" in name:
            base = budgets.setdefault((env_id, name.split("[")[0]), {"seeds": [], "timesteps": 0})
            base["seeds"] = sorted(set(base["seeds"]) | set(cell["seeds"]))
            base["timesteps"] = max(base["timesteps"], cell["timesteps"])
    kept = []
    for run in found:
        key = (run["cfg"]["env_id"], run["method"])
        if key in planned:
            kept.append(run)
        elif key in budgets and int(run["cfg"]["seed"]) in budgets[key]["seeds"]:  # paired: the cells' seeds
            kept.append(cut_at(run, budgets[key]["timesteps"]))
    if not kept:
        raise UsageError("--baseline: none of the runs is a cell of the grid or its baseline")
    return kept, budgets


def identical_cells(env_id: str, groups: dict[str, list[dict[str, Any]]]) -> list[str]:
    """Pairs of cells whose runs evaluate identically, seed by seed, at every evaluation (an ablation
    that changed nothing the runs met), as ``"env_id a = b"``."""

    def evaluations(group: list[dict[str, Any]]) -> dict[int, list]:
        return {
            int(r["cfg"]["seed"]): [(e["num_timesteps"], e["mean_reward"]) for e in r["evaluations"]] for r in group
        }

    names = sorted(groups)
    return [
        f"{env_id} {a} = {b}"
        for i, a in enumerate(names)
        for b in names[i + 1 :]
        if groups[a] and evaluations(groups[a]) == evaluations(groups[b])
    ]


def task_differences(found: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per tagged cell (``"env_id method"``), the env keywords its runs train and are evaluated with
    that differ from its baseline's: an ablation's evaluation returns are on its own task."""
    kwargs = {(r["cfg"]["env_id"], r["method"]): dict(r["cfg"]["env_kwargs"]) for r in found}
    out = {}
    for (env_id, method), own in kwargs.items():
        base = kwargs.get((env_id, method.split("[")[0]))
        if "[" in method and base is not None:
            keys = sorted(set(own) | set(base))
            changed = {k: own.get(k, "default") for k in keys if (k in own, own.get(k)) != (k in base, base.get(k))}
            if changed:
                out[f"{env_id} {method}"] = changed
    return out


def header(grid_file: Path, baseline: dict[tuple[str, str], dict[str, Any]], found: list[dict[str, Any]]) -> dict:
    """The ablation's entries of ``study.json``: its title (the grid file's first line, to its
    question mark), its baseline cells ("env_id method" -> the budget they are cut at) and the
    tasks its cells change."""
    question = grid_file.read_text(encoding="utf-8").splitlines()[0].lstrip("# ").partition("?")
    question = "".join(question[:2]).strip()
    return {
        "title": f"An ablation of the learning study: {question}" if question else None,
        "baseline": {f"{env_id} {method}": cell["timesteps"] for (env_id, method), cell in baseline.items()},
        "task_differences": task_differences(found),
    }


def baseline_lines(result: dict[str, Any]) -> list[str]:
    """The ablation's baseline, said: which cells are the main grid's runs cut at a budget."""
    if not result.get("baseline"):
        return []
    cells = ", ".join(f"{cell} (its first {budget:,} steps)" for cell, budget in result["baseline"].items())
    lines = [
        f"The cells without a tag are the baseline: the main grid's runs of {cells}, their evaluations, "
        "training endings and reward terms up to the ablation's budget (`--baseline`).",
        "",
    ]
    for pair in result.get("identical_cells", []):
        env_id, _, cells = pair.partition(" ")
        a, _, b = cells.partition(" = ")
        lines += [f"{env_id}'s {a} and {b} evaluate identically, seed by seed, at every evaluation.", ""]
    for cell, changed in result.get("task_differences", {}).items():
        said = ", ".join(f"`{k}={json.dumps(v)}`" for k, v in changed.items())
        lines += [
            f"{cell} trains and is evaluated with {said}, which its baseline does not: its evaluation returns "
            "are on that task (the benchmark plays every run on the registered one).",
            "",
        ]
    return lines
