"""What a residual SAC or TQC run's actor and critic make of its expert's own states::

    python -m legged_envs.train.critic_probe reports/study/runs/RaibertHopper-v0-sac-residual-seed* \\
        --output reports/study/sac_probe.md

For each run, the expert's own episode is played first (the run's training env stack from
:func:`legged_envs.train.runs.load_run`, a zero residual: exactly the expert), ``--steps`` steps
from ``--seed``. On those states the probe reads

- the actor: the squashed mean residual ``tanh(mean)`` (0 = the expert, 1 = the residual's full
  scale; mean of its magnitude per action entry, and the share of entries past 0.9) and the
  policy's standard deviation before squashing (``exp(log_std)``);
- the critic (the minimum over its Q networks, as SAC's actor loss uses it) along the line from
  the expert to the actor's residual, ``Q(s, f * tanh(mean))`` for ``f`` in 0, 0.25, 0.5, 0.75, 1,
  and the share of states on which it rates the actor's residual above the expert's action;

then the deterministic actor plays an episode from the same seed, beside the expert's, so the
critic's ranking meets the returns it predicts. A critic that ranks the actor's residual above
the expert's on states where the actor's episode ends far below the expert's has been climbed
where it was not trained. The results are written as ``<output>.json`` (with the stack) and
rendered into ``<output>``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from legged_envs.fileio import atomic_write_json, atomic_write_text
from legged_envs.stack import stack_line
from legged_envs.train import runs
from legged_envs.train.usage import UsageError, report

PROG = "legged_envs.train.critic_probe"
FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)


def play(model, venv, steps: int, seed: int, expert: bool) -> tuple[np.ndarray, float, int]:
    """(raw observations, return, length) of one episode of the expert (zero residual) or the
    run's deterministic actor, at most ``steps`` steps from ``seed``."""
    venv.seed(seed)
    obs, raws, total = venv.reset(), [], 0.0
    for t in range(steps):
        raws.append(venv.get_original_obs()[0].copy())
        if expert:
            action = np.zeros((1, *venv.action_space.shape), np.float32)
        else:
            action = model.predict(obs, deterministic=True)[0]
        obs, reward, done, _ = venv.step(action)
        total += float(venv.get_original_reward()[0])
        if done[0]:
            return np.array(raws), total, t + 1
    return np.array(raws), total, steps


def probe_run(run_dir: Path, which: str, steps: int, seed: int) -> dict:
    """The actor's residual, the critic along the line to it, and both episodes, for one run."""
    import torch

    if not runs.read_config(run_dir).get("residual"):
        raise UsageError(f"{run_dir}: not a residual run (its zero action is not the expert)")
    model, venv = runs.load_run(run_dir, which)
    if not hasattr(model, "critic") or not hasattr(model.actor, "get_action_dist_params"):
        raise UsageError(f"{run_dir}: the probe reads a SAC or TQC model, got {type(model).__name__}")
    raw, expert_return, expert_length = play(model, venv, steps, seed, expert=True)
    _, actor_return, actor_length = play(model, venv, steps, seed, expert=False)
    obs = torch.as_tensor(venv.normalize_obs(raw), dtype=torch.float32)
    with torch.no_grad():
        mean, log_std, _ = model.actor.get_action_dist_params(obs)
        residual = torch.tanh(mean)
        q = [torch.min(torch.cat(model.critic(obs, f * residual), dim=1), dim=1).values for f in FRACTIONS]
    venv.close()
    return {
        "run": run_dir.name,
        "which": which,
        "num_timesteps": int(model.num_timesteps),
        "states": len(raw),
        "residual_magnitude": np.abs(residual.numpy()).mean(axis=0).round(4).tolist(),
        "residual_saturated_share": round(float((residual.abs() > 0.9).float().mean()), 4),
        "std": log_std.exp().mean(dim=0).numpy().round(4).tolist(),
        "q_along_line": {str(f): round(float(v.mean()), 4) for f, v in zip(FRACTIONS, q, strict=True)},
        "q_actor_above_expert_share": round(float((q[-1] > q[0]).float().mean()), 4),
        "expert_episode": {"return": round(expert_return, 2), "length": expert_length},
        "actor_episode": {"return": round(actor_return, 2), "length": actor_length},
    }


def listed(values: list[float]) -> str:
    return ", ".join(f"{v:.2f}" for v in values)


def render(result: dict) -> str:
    lines = [
        "# The residual actor and its critic on the expert's own states",
        "",
        result["stack"] + ".",
        f"Produced by `{result['command']}`; `legged_envs.train.critic_probe`'s docstring defines every column.",
        f"States: the expert's own episode from seed {result['seed']} (at most {result['steps']} steps) in each run's "
        "training env.",
        "",
        "| run | model | abs tanh(mean) per entry | share past 0.9 | std | Q(s, f a), f = 0 .. 1 | "
        "share Q(actor) > Q(expert) | episode return, expert / actor (length) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in result["runs"]:
        q = " / ".join(f"{v:.3f}" for v in r["q_along_line"].values())
        e, a = r["expert_episode"], r["actor_episode"]
        lines.append(
            f"| {r['run']} | {r['which']} ({r['num_timesteps']} steps) | {listed(r['residual_magnitude'])} | "
            f"{r['residual_saturated_share']:.2f} | {listed(r['std'])} | {q} | {r['q_actor_above_expert_share']:.2f} | "
            f"{e['return']:.0f} ({e['length']}) / {a['return']:.0f} ({a['length']}) |"
        )
    return "\n".join(lines) + "\n"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories (residual SAC or TQC)")
    parser.add_argument("--which", default="final", help="the model of each run: final, best or a checkpoint")
    parser.add_argument("--steps", type=int, default=1000, help="steps of each episode")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episodes")
    parser.add_argument("--output", type=Path, default=Path("results/critic_probe.md"), help="the report (.md)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.steps < 1:
            raise UsageError(f"--steps must be >= 1, got {args.steps}")
        missing = [str(r) for r in args.runs if not (r / "config.yml").is_file()]
        if missing:
            raise UsageError(f"not run directories (no config.yml): {', '.join(missing)}")
        found = [probe_run(r, args.which, args.steps, args.seed) for r in sorted(args.runs)]
    except UsageError as exc:
        return report(PROG, exc)
    command = "python -m " + PROG + " " + " ".join(sys.argv[1:] if argv is None else argv)
    result = {"stack": stack_line(), "command": command, "seed": args.seed, "steps": args.steps, "runs": found}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.output.with_suffix(".json"), result)
    atomic_write_text(args.output, render(result))
    print(f"{PROG}: wrote {args.output} and {args.output.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
