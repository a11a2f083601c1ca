"""Two benchmark results of the same episodes, compared episode by episode: did a change (a
library version, an expert's rounding, a refactor) change what the policies do?

    python -m legged_envs.train.benchmark_compare results/a/results.json results/b/results.json \\
        --output reports/benchmark/compare.md

Both files come from ``legged-benchmark`` with the same ``--seeds``, ``--episodes``, ``--seconds``
and sweeps (refused otherwise). For every env id and policy the two share, each episode of the
nominal condition and of every sweep level is matched by its seed and run: the report counts the
episodes whose outcome (survived or fell) is the same, those whose return is bit-identical, the
median and largest return difference relative to the first file's, and lists every episode whose
outcome differs, with each side's time to the fall and its ending.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np

from legged_envs.fileio import atomic_write_json, atomic_write_text
from legged_envs.stack import stack_line
from legged_envs.train.usage import UsageError, report

PROG = "legged_envs.train.benchmark_compare"


def read_results(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise UsageError(f"{str(path)!r} is not a file; expected a results.json of legged-benchmark")
    data = json.loads(path.read_text(encoding="utf-8"))
    if "environments" not in data or "settings" not in data:
        raise UsageError(f"{str(path)!r} is not a results.json of legged-benchmark (no environments or settings)")
    return data


def conditions(env: dict[str, Any], policy: str, sweeps: dict[str, list]) -> dict[str, list[dict[str, Any]]]:
    """Condition name ("nominal", "push=0.5", ...) -> the policy's episodes in it (``sweeps``: the
    results' ``settings["sweeps"]``, name -> [keyword, levels, unit])."""
    found = {"nominal": env["episodes"].get(policy, [])}
    for sweep, by_policy in (env.get("sweeps_raw") or {}).items():
        for level, episodes in zip(sweeps[sweep][1], by_policy.get(policy, []), strict=False):
            found[f"{sweep}={float(level):g}"] = episodes
    return found


def compare_policy(a: dict[str, Any], b: dict[str, Any], policy: str, sweeps: dict[str, list]) -> dict[str, Any]:
    """Episode-by-episode comparison of one policy in one env id (``a``, ``b``: its two entries)."""
    same_outcome = identical = total = 0
    relative, differing = [], []
    for name, episodes_a in conditions(a, policy, sweeps).items():
        by_key = {(e["seed"], e["run"]): e for e in conditions(b, policy, sweeps).get(name, [])}
        for ea in episodes_a:
            eb = by_key.get((ea["seed"], ea["run"]))
            if eb is None:
                continue
            total += 1
            identical += ea["return"] == eb["return"]
            relative.append(abs(eb["return"] - ea["return"]) / max(abs(ea["return"]), 1e-9))
            if ea["survived"] == eb["survived"]:
                same_outcome += 1
            else:
                differing.append({"condition": name, "seed": ea["seed"], "a": ea, "b": eb})
    return {
        "episodes": total,
        "same_outcome": same_outcome,
        "identical_return": identical,
        "median_relative_difference": float(np.median(relative)) if relative else None,
        "max_relative_difference": float(np.max(relative)) if relative else None,
        "differing": differing,
    }


def compare(a: dict[str, Any], b: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """env id -> policy -> :func:`compare_policy`, over the env ids and policies both files have."""
    keys = ("seeds", "episodes", "seconds", "sweeps")
    if [a["settings"].get(k) for k in keys] != [b["settings"].get(k) for k in keys]:
        raise UsageError("the two results played different episodes (their seeds, episodes, seconds or sweeps differ)")
    out: dict[str, dict[str, Any]] = {}
    for env_id in [e for e in a["environments"] if e in b["environments"]]:
        ea, eb = a["environments"][env_id], b["environments"][env_id]
        for policy in [p for p in ea["episodes"] if p in eb["episodes"]]:
            out.setdefault(env_id, {})[policy] = compare_policy(ea, eb, policy, a["settings"]["sweeps"])
    if not out:
        raise UsageError("the two results have no env id and policy in common")
    return out


def ending(e: dict[str, Any]) -> str:
    return "survived" if e["survived"] else f"fell at {e['survival_time']:.2f} s ({e.get('termination_reason')})"


def render(a: dict[str, Any], b: dict[str, Any], result: dict[str, dict[str, Any]], command: str) -> list[str]:
    lines = [
        "# Benchmark episodes compared, episode by episode",
        "",
        f"Produced by `{command}`.",
        "",
        f"- A: `{a.get('command')}`; {stack_line(a['stack']) if a.get('stack') else 'stack not recorded'}",
        f"- B: `{b.get('command')}`; {stack_line(b['stack']) if b.get('stack') else 'stack not recorded'}",
        "",
        "Each episode of the nominal condition and of every sweep level, matched by seed and run. "
        "*Relative return difference*: |B - A| / |A|. Each results file renders its own report: "
        "`legged-benchmark --report-from FILE`.",
        "",
        "| env | policy | episodes | same outcome | identical return | median relative return difference | largest |",
        "|---|---|---|---|---|---|---|",
    ]
    for env_id, policies in result.items():
        for policy, c in policies.items():
            median, largest = c["median_relative_difference"], c["max_relative_difference"]
            lines.append(
                f"| {env_id} | {policy} | {c['episodes']} | {c['same_outcome']} | {c['identical_return']} | "
                f"{'n/a' if median is None else f'{median:.2%}'} | {'n/a' if largest is None else f'{largest:.2%}'} |"
            )
    differing = [(env_id, p, d) for env_id, ps in result.items() for p, c in ps.items() for d in c["differing"]]
    lines += ["", f"Episodes whose outcome differs: {len(differing)}.", ""]
    lines += [
        f"- {e}, {p}, {d['condition']}, seed {d['seed']}: A {ending(d['a'])}; B {ending(d['b'])}"
        for e, p, d in differing
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    p = argparse.ArgumentParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[0])
    p.add_argument("a", type=Path, help="the first results.json (the reference)")
    p.add_argument("b", type=Path, help="the second results.json")
    p.add_argument("--output", type=Path, required=True, help="the report (.md); its results JSON beside it")
    args = p.parse_args(argv)
    command = f"python -m {PROG} {shlex.join(argv)}"
    try:
        a, b = read_results(args.a), read_results(args.b)
        result = compare(a, b)
    except UsageError as exc:
        return report(PROG, exc)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.output, "\n".join(render(a, b, result, command)) + "\n")
    summary = {"command": command, "a": str(args.a), "b": str(args.b), "environments": result}
    atomic_write_json(args.output.with_suffix(".json"), summary, indent=1, sort_keys=False)
    n = sum(c["episodes"] for ps in result.values() for c in ps.values())
    same = sum(c["same_outcome"] for ps in result.values() for c in ps.values())
    print(f"{PROG}: {same} of {n} episodes with the same outcome -> {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
