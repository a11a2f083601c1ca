"""The learning study's report: do learned policies beat the papers' controllers, and what does
the expert save? Rendered from whatever runs of the grid have finished::

    python -m legged_envs.train.study_report --runs reports/study/runs --grid train/studies/learning.yml \\
        --output reports/study --expert-actions float64 --benchmark reports/benchmark/pieces/*/results.json
    python -m legged_envs.train.study_report --runs reports/study/stall_rule/runs reports/study/runs \\
        --grid train/studies/stall_rule.yml --output reports/study/stall_rule --baseline
    python -m legged_envs.train.study_report --runs results/residual_start/runs --dip --output reports/study

The first writes ``study.json`` (strict JSON: per env id and method ``budget_steps``, ``n_seeds``
finished of ``n_seeds_planned``, ``final_iqm`` and ``prob_improvement_vs_expert`` as
``{"point", "ci_low", "ci_high"}``, ``steps_to_expert``, ``normalized_score``; and the grid's
cells as ``planned``: env id -> method -> seeds planned, finished or not), ``report.md`` and
the learning curves; the second the same for an ablation's grid, against the main grid's runs of
each cell's method cut at the cell's budget (its baseline, :mod:`legged_envs.train.study_ablation`);
the third the early-dip table of residual starts (``residual_start.md``). Where a method misses
the aim, the report says why, measured (:mod:`legged_envs.train.study_diagnosis`); with
``--benchmark``, also by commanded speed, from the benchmark's episodes of the same runs on fixed
commands.

Definitions. A run's score at an evaluation is its mean evaluation return over 5 episodes of the
training task, the same 5 at every evaluation of every run with that seed (episode i seeded with
the run seed + 10000 + i: :mod:`legged_envs.train.evaluation`). The expert's score for a seed is the expert
on those same episodes, and the random policy's likewise (uniform actions): every comparison is
paired, episode for episode. The
final IQM is the interquartile mean over seeds of the last evaluation, with a 95 % percentile
bootstrap interval; the probability of improvement is P(final score of a run > expert score of
a seed) with its bootstrap interval (:mod:`legged_envs.train.stats`, after Agarwal et al. 2021). Steps to
the expert: the first evaluation step > 0 at which the IQM over seeds exceeds the expert's IQM
(a residual run starts equal to it, on the same episodes); the expert's IQM of a method is over
that method's own seeds. The normalized score is (final IQM - random IQM) / (expert IQM - random IQM), as D4RL
normalizes. The references must be the runs' own expert: the study's grid was made before the
experts' actions were rounded to float32 (commit 8dcef5c), so its report plays their float64
actions (``--expert-actions float64``), and it checks that every residual run's step-0 evaluation
(the expert under a residual of exactly zero) equals its reference.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.fileio import atomic_write_json, atomic_write_text
from legged_envs.stack import stacks_line
from legged_envs.train import runs, stats, study_ablation, study_answer, study_diagnosis
from legged_envs.train.export import SCALARS_FILE
from legged_envs.train.usage import UsageError, report

PROG = "legged_envs.train.study_report"
TITLE = "The learning study: learned policies against the papers' controllers"
#: the methods, in the report's order: (algo, variant) -> name
METHODS = {("ppo", "scratch"): "ppo_scratch", ("ppo", "residual"): "ppo_residual", ("ppo", "bc"): "ppo_bc"}
METHODS[("sac", "residual")] = "sac_residual"


def method_of(cfg: dict[str, Any], name: str | None = None) -> str:
    """The run's method (:data:`METHODS`), with ``[tag]`` when its name carries a grid cell's tag
    (``legged-sweep``'s ``{env}-{algo}-{variant}-{tag}-seed{n}``)."""
    variant = "residual" if cfg["residual"] else "bc" if cfg.get("bc_init") else "scratch"
    method = METHODS.get((cfg["algo"], variant), f"{cfg['algo']}_{variant}")
    prefix, suffix = f"{cfg['env_id']}-{cfg['algo'].lower()}-{variant}-", f"-seed{cfg['seed']}"
    if name and name.startswith(prefix) and name.endswith(suffix) and len(name) > len(prefix) + len(suffix):
        return f"{method}[{name[len(prefix) : -len(suffix)]}]"
    return method


def interval(values, statistic=stats.iqm) -> dict[str, float] | None:
    if len(values) == 0:
        return None
    point, low, high = stats.bootstrap_interval(values, statistic=statistic)
    return {"point": point, "ci_low": low, "ci_high": high}


# ------------------------------------------------------------------------------- the runs
def read_run(run_dir: Path) -> dict[str, Any]:
    """A run's config, manifest, evaluations (with the wall-clock second of each, from the
    evaluation Monitor) and the endings of its training episodes."""
    import pandas as pd

    cfg = runs.read_config(run_dir)
    evaluations = runs.read_evaluations(run_dir)
    eval_csv = runs.eval_monitor_file(run_dir)
    if eval_csv is not None and evaluations:
        t = pd.read_csv(eval_csv, skiprows=1)["t"].to_numpy()
        per = cfg["eval_episodes"]
        for k, e in enumerate(evaluations):
            e["wall_seconds"] = float(t[min(len(t) - 1, (k + 1) * per - 1)]) if len(t) else None
    endings = []  # (approximate training step, ending): each of the n_envs envs runs 1/n_envs of the steps
    for csv in sorted((run_dir / "monitor" / "train").glob("*.monitor.csv")):
        frame = pd.read_csv(csv, skiprows=1)
        if "termination_reason" in frame:
            steps = frame["l"].cumsum() * int(cfg["n_envs"])
            endings += list(zip(steps, frame["termination_reason"], strict=True))
    scalars_file = run_dir / SCALARS_FILE
    return {
        "name": run_dir.name,
        "cfg": cfg,
        "scalars": json.loads(scalars_file.read_text()) if scalars_file.is_file() else None,
        "method": method_of(cfg, run_dir.name),
        "manifest": runs.read_manifest(run_dir),
        "finished": runs.run_state(run_dir, cfg["timesteps"]) == "finished",
        "evaluations": evaluations,
        "endings": endings,
    }


def collect_runs(folders: list[Path]) -> list[dict[str, Any]]:
    found = [read_run(d) for folder in folders for d in sorted(folder.iterdir()) if runs.is_run_dir(d)]
    if not found:
        raise UsageError(f"no run directories in {', '.join(map(str, folders))}")
    return found


def planned_cells(grid_file: Path | None) -> dict[tuple[str, str], dict[str, Any]]:
    """(env id, method) -> {"seeds", "timesteps"} of the grid file's cells."""
    if grid_file is None:
        return {}
    from legged_envs.train.hyperparams import load_yaml_file

    cells = {}
    for cell in load_yaml_file(grid_file, "grid file")["cells"]:
        name = METHODS.get((cell["algo"], cell["variant"]), f"{cell['algo']}_{cell['variant']}")
        name += f"[{cell['tag']}]" if cell.get("tag") else ""
        cells[cell["env"], name] = {"seeds": list(cell["seeds"]), "timesteps": int(cell["timesteps"])}
    return cells


# -------------------------------------------------------------------------- the references
def task_key(cfg: dict[str, Any]) -> str:
    """The task a run is evaluated on: its env id and env keywords (an ablation that changes the
    task, e.g. the stall rule, gets its own references; runs of one task share them)."""
    return json.dumps([cfg["env_id"], cfg["env_kwargs"]], sort_keys=True)


def references(found: list[dict[str, Any]], unrounded: bool = False) -> dict[str, dict[int, dict[str, float]]]:
    """:func:`task_key` -> seed -> {"expert", "random"}: their mean returns on that seed's
    evaluation episodes of the task (``unrounded``: the expert's float64 actions, as it acted
    before its actions were float32)."""
    from legged_envs.train.evaluation import reference_returns

    out: dict[str, dict[int, dict[str, float]]] = {}
    for run in found:
        cfg = run["cfg"]
        task, seed = task_key(cfg), int(cfg["seed"])
        if seed in out.setdefault(task, {}):
            continue
        n, kwargs = cfg["eval_episodes"], dict(cfg["env_kwargs"])
        out[task][seed] = {
            kind: float(np.mean(reference_returns(cfg["env_id"], kwargs, seed, n, kind, unrounded=unrounded)))
            for kind in ("expert", "random")
        }
    return out


def expert_of(refs: dict, run: dict[str, Any]) -> float:
    """The expert's reference return on ``run``'s task and evaluation seed."""
    return refs[task_key(run["cfg"])][int(run["cfg"]["seed"])]["expert"]


def references_json(refs: dict) -> list[dict[str, Any]]:
    """The references as ``study.json`` holds them: one entry per task, seeds as strings."""
    out = []
    for task, seeds in refs.items():
        env_id, kwargs = json.loads(task)
        out.append({"env_id": env_id, "env_kwargs": kwargs, "seeds": {str(s): v for s, v in sorted(seeds.items())}})
    return out


def reference_check(found: list[dict[str, Any]], refs: dict) -> dict[str, Any]:
    """Whether the references are the runs' own expert: a residual run's step-0 evaluation is its
    expert with a residual of exactly zero, on the same episodes, so it must equal the reference."""
    differences = [
        abs(r["evaluations"][0]["mean_reward"] - expert_of(refs, r))
        for r in found
        if r["cfg"].get("residual") and r["evaluations"] and r["evaluations"][0]["num_timesteps"] == 0
    ]
    equal = sum(d == 0.0 for d in differences)
    return {"residual_runs": len(differences), "equal": equal, "max_difference": max(differences, default=None)}


def reference_line(result: dict[str, Any]) -> str:
    check, dtype = result["reference_check"], result["expert_actions"]
    if not check["residual_runs"]:
        return f"The expert's references play its {dtype} actions (`--expert-actions {dtype}`)."
    text = (
        f"The expert's references play its {dtype} actions (`--expert-actions {dtype}`). Check: the step-0 "
        f"evaluation of {check['equal']} of {check['residual_runs']} residual runs (the expert under a residual "
        "of exactly zero, on the same episodes) equals its reference exactly"
    )
    if check["equal"] < check["residual_runs"]:
        text += f"; the others differ by up to {check['max_difference']:.3g}: their expert is not the references'"
    return text + "."


# ---------------------------------------------------------------------------- the figures
def curve_matrix(group: list[dict[str, Any]], key: str = "num_timesteps") -> tuple[np.ndarray, np.ndarray]:
    """(x, returns[seed, eval]) over the evaluations every run of ``group`` has."""
    n = min(len(r["evaluations"]) for r in group)
    x = np.array([np.mean([r["evaluations"][k].get(key) or 0.0 for r in group]) for k in range(n)])
    y = np.array([[r["evaluations"][k]["mean_reward"] for k in range(n)] for r in group])
    return x, y


def cell_summary(group: list[dict[str, Any]], refs: dict[int, dict[str, float]], planned: dict | None) -> dict:
    finished = [r for r in group if r["finished"]]
    finals = np.array([r["evaluations"][-1]["mean_reward"] for r in finished])
    seeds = sorted(int(r["cfg"]["seed"]) for r in finished) or sorted(refs)  # paired: the cell's own seeds
    expert = np.array([refs[s]["expert"] for s in seeds])
    random_ = np.array([refs[s]["random"] for s in seeds])
    expert_iqm, random_iqm = float(stats.iqm(expert)), float(stats.iqm(random_))
    summary: dict[str, Any] = {
        "budget_steps": int(group[0]["cfg"]["timesteps"]),
        "n_seeds": len(finished),
        "n_seeds_planned": len(planned["seeds"]) if planned else None,
        "seeds_finished": sorted(int(r["cfg"]["seed"]) for r in finished),
        "expert_iqm": expert_iqm,
        "random_iqm": random_iqm,
        "final_iqm": interval(finals),
        "prob_improvement_vs_expert": None,
        "steps_to_expert": None,
        "normalized_score": None,
    }
    if len(finals):
        p, low, high = stats.probability_of_improvement_interval(finals, expert)
        summary["prob_improvement_vs_expert"] = {"point": p, "ci_low": low, "ci_high": high}
        summary["normalized_score"] = (summary["final_iqm"]["point"] - random_iqm) / (expert_iqm - random_iqm)
        steps, returns = curve_matrix(finished)
        reached = [int(s) for s, r in zip(steps, stats.iqm(returns, axis=0), strict=True) if s > 0 and r > expert_iqm]
        summary["steps_to_expert"] = reached[0] if reached else None
        curve = stats.iqm(returns, axis=0)
        summary["curve"] = {"steps": [int(x) for x in steps], "iqm": [float(y) for y in curve]}
        summary["endings"] = study_diagnosis.ending_shares(finished)
        summary["reward_terms"] = study_diagnosis.term_means(finished)
        summary["cost"] = run_cost(finished)
    return summary


def run_cost(finished: list[dict[str, Any]]) -> dict[str, float]:
    """Training speed of a cell's runs, from their manifests: the median steps per second of one
    worker and the worker-hours in all (each run's steps over its steps per second)."""
    speeds = [(r["manifest"].get("summary") or {}).get("steps_per_second") for r in finished]
    known = [(int(r["cfg"]["timesteps"]), float(v)) for r, v in zip(finished, speeds, strict=True) if v]
    if not known:
        return {"steps_per_second": None, "worker_hours": None}
    return {
        "steps_per_second": float(np.median([v for _, v in known])),
        "worker_hours": sum(n / v for n, v in known) / 3600.0,
    }


def plot_curves(env_id: str, groups: dict[str, list], refs: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    expert = stats.iqm([r["expert"] for r in refs.values()])
    for i, (key, label) in enumerate((("num_timesteps", "environment steps"), ("wall_seconds", "wall-clock s"))):
        ax = axes[i]
        for method, group in groups.items():
            done = [r for r in group if r["evaluations"]]
            if not done:
                continue
            x, y = curve_matrix(done, key)
            (line,) = ax.plot(x, stats.iqm(y, axis=0), label=f"{method} (n={len(done)})")
            ax.fill_between(x, y.min(0), y.max(0), color=line.get_color(), alpha=0.15)
        ax.axhline(expert, color="k", ls="--", label="expert")
        ax.set_xlabel(label)
        ax.set_ylabel("evaluation return (IQM over seeds; band: range)")
    axes[0].legend(fontsize=8)
    fig.suptitle(env_id)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# ----------------------------------------------------------------------------- the report
def fmt(ci: dict[str, float] | None, digits: int = 0) -> str:
    if ci is None:
        return "n/a"
    return f"{ci['point']:.{digits}f} [{ci['ci_low']:.{digits}f}, {ci['ci_high']:.{digits}f}]"


def progress_line(result: dict[str, Any]) -> str:
    """How much of the grid is done, and what it cost."""
    planned, finished = result.get("runs_planned"), result["runs_finished"]
    done = f"**{finished} of {planned} planned runs finished**" if planned else f"**{finished} runs finished**"
    return (
        f"{done}, {result['worker_hours']:.1f} worker-hours of training in all (each run's steps over its "
        "steps per second, from its manifest; the column *steps/s, worker-hours* gives each cell's median "
        "speed of one worker, evaluations included, and its total). The grid runs 2 workers on this "
        "machine's 2 cores, at times beside other jobs; residual SAC makes a gradient step per environment "
        "step, which is why its cells cost the most on a CPU."
    )


def cost_text(cost: dict[str, float] | None) -> str:
    if not cost or cost.get("steps_per_second") is None:
        return "n/a"
    return f"{cost['steps_per_second']:,.0f}, {cost['worker_hours']:.1f}"


def render(result: dict[str, Any], command: str, videos: list[str] = ()) -> list[str]:
    lines = [
        f"# {result.get('title') or TITLE}",
        "",
        f"Produced by `{command}` from the finished runs of the grid. Runs were made on: "
        + stacks_line(result["stacks"]),
        "",
        "Scores are evaluation returns on the training task (the command resampled every 2 s), 5 episodes "
        "per evaluation; see the module docstring of `legged_envs.train.study_report` for every definition. The same "
        "runs on fixed commands and under the robustness sweeps (pushes, mass, friction, noise, strength, "
        "uneven ground), beside the experts on the same seeds: `reports/benchmark/report.md` "
        "(`legged-benchmark --runs reports/study/runs/... --which final`, the command in its header).",
        "",
        progress_line(result),
        "",
        *(
            [*study_answer.answer(result), ""]
            if study_answer.primary_complete(result) and not result.get("baseline")
            else []
        ),
        reference_line(result),
        "",
        *study_ablation.baseline_lines(result),
    ]
    for env_id, cells in result["environments"].items():
        lines += [f"## {env_id}", "", "| method | budget | seeds done | final IQM [95% CI] | expert IQM, same seeds "]
        lines[-1] += "| P(beats expert) [95% CI] | steps to expert | normalized score | steps/s, worker-hours |"
        lines.append("|---|---|---|---|---|---|---|---|---|")
        for method, c in cells.items():
            planned = "?" if c["n_seeds_planned"] is None else c["n_seeds_planned"]
            steps = "not within budget" if c["steps_to_expert"] is None else f"{c['steps_to_expert']:,}"
            norm = "n/a" if c["normalized_score"] is None else f"{c['normalized_score']:.2f}"
            lines.append(
                f"| {method} | {c['budget_steps']:,} | {c['n_seeds']} of {planned} | {fmt(c['final_iqm'])} | "
                f"{c['expert_iqm']:.0f} | "
                f"{fmt(c['prob_improvement_vs_expert'], 2)} | {steps if c['n_seeds'] else 'n/a'} | {norm} | "
                f"{cost_text(c.get('cost'))} |"
            )
        first = next(iter(cells.values()))
        lines += ["", f"Random policy IQM {first['random_iqm']:.0f} (on the first method's seeds).", ""]
        lines += ["How training episodes ended (shares of the episodes in each third of the budget):", ""]
        for method, c in cells.items():
            for part, shares in (c.get("endings") or {}).items():
                text = ", ".join(f"{k} {v:.0%}" for k, v in shares.items()) or "none ended"
                lines.append(f"- {method}, {part}: {text}")
        lines += study_diagnosis.shortfall_lines(cells)
        lines += study_diagnosis.terms_lines(cells)
        lines += ["", f"![curves]({env_id}_curves.png)", ""]
    return lines + list(videos) + (beside_lines(result) if result.get("beside") else [])


def beside_reports(folder: Path) -> dict[str, str]:
    """The other reports in the study's folder (the residual start's dip, the critic probe, ...) and
    its subfolders' reports (the ablations'): relative path -> its title, for the report's last section."""
    found = {}
    for path in sorted([*folder.glob("*.md"), *folder.glob("*/report.md")]):
        lines = path.read_text(encoding="utf-8").splitlines() if path != folder / "report.md" else []
        if lines and lines[0].startswith("# "):
            found[path.relative_to(folder).as_posix()] = lines[0][2:].strip()
    return found


def video_lines(folder: Path) -> list[str]:
    """The clips of ``legged_envs.train.study_videos`` in ``folder/videos`` (its index), per env id."""
    index_file = folder / "videos" / "videos.json"
    if not index_file.is_file():
        return []
    index = json.loads(index_file.read_text(encoding="utf-8"))
    lines = ["## Videos", "", f"Made by `{index['command']}`; {index['stack_line']}.", ""]
    for clip in index["videos"]:
        who = "the expert" if clip["method"] == "expert" else f"{clip['method']}, {clip['rank']} run"
        score = "" if clip["method"] == "expert" else f" (final evaluation return {clip['final_return']:.0f})"
        lines.append(
            f"- {clip['env_id']}, {who}{score}: [{clip['file']}](videos/{clip['file']}), {clip['seconds']:g} s "
            f"of {clip['run']}'s first evaluation episode (seed {clip['seed']}; {clip['ended']})"
        )
    return [*lines, ""]


def beside_lines(result: dict[str, Any]) -> list[str]:
    beside = result.get("beside") or {}
    return ["## Beside this report", "", *(f"- [{name}]({name}): {title}" for name, title in beside.items()), ""]


def nothing_finished(args: argparse.Namespace, planned: dict) -> int:
    """study.json and the report of a grid none of whose runs has finished yet."""
    result = {
        "program": PROG,
        "environments": {},
        "runs_finished": 0,
        "runs_planned": sum(len(c["seeds"]) for c in planned.values()),
        "cells_planned": [{"env": e, "method": m, **c} for (e, m), c in planned.items()],
    }
    args.output.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.output / "study.json", result, indent=1, sort_keys=False)
    lines = [
        f"# {result.get('title') or TITLE}",
        "",
        f"Produced by `{args.command}`. No run of the grid has finished yet: 0 of {result['runs_planned']}.",
        "",
    ]
    atomic_write_text(args.output / "report.md", "\n".join(lines) + "\n")
    print(f"{PROG}: 0 of {result['runs_planned']} runs finished -> {args.output / 'report.md'}")
    return 0


def env_rank(env_id: str, grid_order: list[str]) -> tuple[int, str]:
    """The report's order of the ids: the grid file's, then any other by name."""
    return (grid_order.index(env_id), "") if env_id in grid_order else (len(grid_order), env_id)


def study(args: argparse.Namespace) -> int:
    planned = planned_cells(args.grid)
    if planned and not any(runs.is_run_dir(d) for f in args.runs if f.is_dir() for d in f.iterdir()):
        return nothing_finished(args, planned)
    found = collect_runs(args.runs)
    baseline: dict[tuple[str, str], dict[str, Any]] = {}
    if args.baseline:
        if not planned:
            raise UsageError("--baseline needs --grid, the ablation's grid file")
        found, baseline = study_ablation.ablation_runs(found, planned)
    refs = references(found, unrounded=args.expert_actions == "float64")
    regimes = study_diagnosis.benchmark_regimes(args.benchmark)
    result: dict[str, Any] = {"program": PROG, "environments": {}, "stacks": [], "expert_actions": args.expert_actions}
    if baseline:
        result.update(study_ablation.header(args.grid, baseline, found))
    by_env: dict[str, dict[str, list]] = {}
    for run in found:
        by_env.setdefault(run["cfg"]["env_id"], {}).setdefault(run["method"], []).append(run)
        stack = run["manifest"].get("stack")
        if stack and stack not in result["stacks"]:
            result["stacks"].append(stack)
    args.output.mkdir(parents=True, exist_ok=True)
    grid_order = list(dict.fromkeys(env_id for env_id, _ in [*planned, *baseline]))  # the grid file's order
    for env_id, groups in sorted(by_env.items(), key=lambda item: env_rank(item[0], grid_order)):
        order = sorted(groups, key=lambda m: list(METHODS.values()).index(m) if m in METHODS.values() else 99)
        result["environments"][env_id] = {
            m: study_diagnosis.attach_regimes(
                cell_summary(
                    groups[m],
                    refs[task_key(groups[m][0]["cfg"])],
                    planned.get((env_id, m)) or baseline.get((env_id, m)),
                ),
                groups[m],
                regimes.get(env_id),
            )
            for m in order
        }
        result.setdefault("identical_cells", []).extend(study_ablation.identical_cells(env_id, groups))
        expert_line = refs[task_key(groups[order[0]][0]["cfg"])]  # the first method's task
        plot_curves(env_id, {m: groups[m] for m in order}, expert_line, args.output / f"{env_id}_curves.png")
    result["references"] = references_json(refs)
    result["reference_check"] = reference_check(found, refs)
    result["runs_finished"] = sum(
        c["n_seeds"]
        for env_id, cells in result["environments"].items()
        for method, c in cells.items()
        if not planned or (env_id, method) in planned
    )
    result["runs_planned"] = sum(len(c["seeds"]) for c in planned.values()) if planned else None
    result["planned"] = {}
    for (env_id, method), cell in planned.items():
        result["planned"].setdefault(env_id, {})[method] = len(cell["seeds"])
    costs = [c["cost"]["worker_hours"] for e in result["environments"].values() for c in e.values() if c.get("cost")]
    result["worker_hours"] = float(sum(h for h in costs if h is not None))
    result["beside"] = beside_reports(args.output)
    atomic_write_json(args.output / "study.json", result, indent=1, sort_keys=False)
    text = "\n".join(render(result, args.command, video_lines(args.output))) + "\n"
    atomic_write_text(args.output / "report.md", text)
    print(f"{PROG}: {len(found)} runs -> {args.output / 'report.md'}, {args.output / 'study.json'}")
    return 0


def dip(args: argparse.Namespace) -> int:
    """The early dip of residual starts: return at each evaluation relative to the expert's."""
    found = collect_runs(args.runs)
    refs = references(found, unrounded=args.expert_actions == "float64")
    lines = [
        "# How a residual run starts: the early dip",
        "",
        f"Produced by `{args.command}`. "
        + stacks_line([r["manifest"]["stack"] for r in found if r["manifest"].get("stack")]),
        "",
        "Evaluation return relative to the expert's on the same episodes (every evaluation of a seed plays "
        "the same 5: `legged_envs.train.evaluation`; step 0 is the policy before any update), mean "
        "over seeds [min, max]. "
        "*random-start*: a random last layer, no warm-up, log std -1.0 (the suite's earlier default-residual "
        "entry); *zero-start*: the residual exactly zero at the start, log std -1.5; *zero-warmup*: that and "
        "20k steps of critic warm-up with the policy held (the study's entry).",
        "",
    ]
    groups: dict[tuple[str, str], list] = {}
    for run in found:
        groups.setdefault((run["cfg"]["env_id"], run["name"].rsplit("-seed", 1)[0]), []).append(run)
    steps = sorted({e["num_timesteps"] for r in found for e in r["evaluations"]})
    lines += ["| env | start | " + " | ".join(f"{s // 1000}k" for s in steps) + " |"]
    lines.append("|---|---|" + "---|" * len(steps))
    for (env_id, name), group in sorted(groups.items()):
        cells = []
        for s in steps:
            rel = [
                e["mean_reward"] / expert_of(refs, r)
                for r in group
                for e in r["evaluations"]
                if e["num_timesteps"] == s
            ]
            cells.append(f"{np.mean(rel):.2f} [{min(rel):.2f}, {max(rel):.2f}]" if rel else "–")
        lines.append(f"| {env_id} | {name.split('residual-', 1)[-1]} | " + " | ".join(cells) + " |")
    args.output.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.output / "residual_start.md", "\n".join(lines) + "\n")
    print(f"{PROG}: {len(found)} runs -> {args.output / 'residual_start.md'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    import shlex

    argv = sys.argv[1:] if argv is None else list(argv)
    p = argparse.ArgumentParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=Path, nargs="+", required=True, help="folders of run directories")
    p.add_argument("--grid", type=Path, default=None, help="the grid file (for the planned seeds)")
    p.add_argument(
        "--baseline",
        action="store_true",
        help="the grid is an ablation: runs that are not its cells count only as the baseline of a cell "
        "(same id, the method without the cell's tag), each cut at that cell's budget",
    )
    p.add_argument(
        "--benchmark",
        type=Path,
        nargs="*",
        default=[],
        metavar="RESULTS_JSON",
        help="legged-benchmark results of the same runs (pieces or the merged one): where a method misses the "
        "aim, its return over the expert's by commanded speed on fixed commands is said",
    )
    p.add_argument("--dip", action="store_true", help="the early-dip table of residual starts instead")
    p.add_argument("--output", type=Path, default=Path("results/study/report"), help="report folder")
    p.add_argument(
        "--expert-actions",
        choices=("float32", "float64"),
        default="float32",
        help="the expert's actions in the references: float32 (the shipped experts) or float64 (the experts "
        "before commit 8dcef5c, which the study's grid was made with)",
    )
    args = p.parse_args(argv)
    args.command = f"python -m {PROG} {shlex.join(argv)}"
    try:
        return dip(args) if args.dip else study(args)
    except UsageError as exc:
        return report(PROG, exc)


if __name__ == "__main__":
    sys.exit(main())
