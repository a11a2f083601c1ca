"""The learning study's answer in two sentences, from ``study.json``'s figures: does residual PPO
beat the paper's controller within its budget on each primary robot, does scratch PPO at 1M, and
what the expert saves (steps to reach the expert, residual against scratch). Written only once
every planned cell of the primary robots (:data:`PRIMARY`) has all its seeds; the README
(:mod:`legged_envs.train.readme_results`) and the study's report (:mod:`legged_envs.train.study_report`)
both print it.
"""

from __future__ import annotations

from typing import Any

from legged_envs.train.study_diagnosis import AIM_PROBABILITY

__all__ = ["AIM_LOW", "AIM_POINT", "PRIMARY", "answer", "primary_complete"]

#: the study's primary robots (its issue: the grid's other ids are secondary, residual PPO only)
PRIMARY = ("RaibertHopper-v0", "QuadTrot-v0", "RabbitRun-v0")
#: the aim's test of "beats the expert": P(beats expert) at least 0.9, its interval above 0.5
AIM_POINT, AIM_LOW = AIM_PROBABILITY, 0.5


def primary_complete(study: dict[str, Any]) -> bool:
    """Whether every planned cell of the primary robots has finished all its seeds."""
    cells = study.get("environments", {})
    planned = {env_id: study.get("planned", {}).get(env_id) for env_id in PRIMARY}
    return all(planned.values()) and all(
        cells.get(env_id, {}).get(method, {}).get("n_seeds", 0) >= n
        for env_id, methods in planned.items()
        for method, n in methods.items()
    )


def _beats(cell: dict[str, Any]) -> bool:
    p = cell["prob_improvement_vs_expert"]
    return p["point"] >= AIM_POINT and p["ci_low"] > AIM_LOW


def _versus(env_id: str, cell: dict[str, Any]) -> str:
    p = cell["prob_improvement_vs_expert"]
    return (
        f"`{env_id}` {cell['final_iqm']['point']:.0f} against {cell['expert_iqm']:.0f}, "
        f"P(beats expert) {p['point']:.2f} [{p['ci_low']:.2f}, {p['ci_high']:.2f}]"
    )


def _saves(env_id: str, residual: dict[str, Any], scratch: dict[str, Any]) -> str:
    def reach(cell: dict[str, Any]) -> str:
        steps = cell["steps_to_expert"]
        return f"not within {cell['budget_steps']:,}" if steps is None else f"{steps:,}"

    return (
        f"`{env_id}` {reach(residual)} against {reach(scratch)} steps, normalized score "
        f"{residual['normalized_score']:.2f} at {residual['budget_steps']:,} against "
        f"{scratch['normalized_score']:.2f} at {scratch['budget_steps']:,}"
    )


def answer(study: dict[str, Any]) -> list[str]:
    """The study's answer in two sentences from ``study``'s figures, or the line saying it is pending."""
    if not primary_complete(study):
        return [
            f"The answer is stated here once the primary robots' cells are complete: "
            f"{study.get('runs_finished', 0)} of {study.get('runs_planned') or '?'} runs of the grid have finished."
        ]
    cells = study["environments"]
    residual = {env_id: cells[env_id]["ppo_residual"] for env_id in PRIMARY}
    scratch = {env_id: cells[env_id]["ppo_scratch"] for env_id in PRIMARY}
    beaten = [env_id for env_id in PRIMARY if _beats(residual[env_id])]
    return [
        f"**The answer.** Residual PPO beats the paper's controller within "
        f"{residual[PRIMARY[0]]['budget_steps']:,} steps on {len(beaten)} of {len(PRIMARY)} primary robots "
        f"(final IQM against the expert's: {'; '.join(_versus(e, residual[e]) for e in PRIMARY)}), and scratch PPO "
        f"at {scratch[PRIMARY[0]]['budget_steps']:,} on {sum(_beats(scratch[e]) for e in PRIMARY)} "
        f"({'; '.join(_versus(e, scratch[e]) for e in PRIMARY)}). "
        f"What the expert saves, residual against scratch PPO, steps to reach the expert: "
        f"{'; '.join(_saves(e, residual[e], scratch[e]) for e in PRIMARY)}."
    ]
