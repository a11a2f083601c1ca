"""Closed-loop evaluation of RABBIT's HZD expert on ``RabbitRun-v0`` ([Morris06], Sec. 4.4).

:func:`rollout` plays the expert through the suite's one episode runner
(:func:`legged_envs.rollout.run_episode`); its per-step hook adds the controller's phase,
stance leg, outputs and decisions and the simulator's ground reaction forces to the
:class:`~legged_envs.rollout.Trace`. :func:`stride_metrics` measures the Sec. 4.4 quantities on
it; :func:`evaluate_expert` and :func:`push_recovery` are the runs of
``python -m legged_envs.train.studies.rabbit.evaluate``, whose table is reported in ``reports/rabbit/closed_loop.md``;
:func:`report_results` computes the RabbitRun section of the suite's reports.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from legged_envs.baselines.rabbit.gaits import load_gaits, model_key
from legged_envs.baselines.rabbit.hzd import ADDITIONS, RabbitHZDController
from legged_envs.fileio import atomic_write_json
from legged_envs.rabbit_run import FAMILY_COMMAND_RANGE, STATIC_PENETRATION, RabbitRunEnv
from legged_envs.rollout import Trace, run_episode
from legged_envs.stack import stack_line
from legged_envs.train.studies.rabbit.poincare import analyze

#: the controller's decisions, recorded per step (1.0 in the step whose action followed one)
EVENTS = ("landing", "takeoff")


def rollout(
    env: Any,
    controller: RabbitHZDController,
    max_steps: int,
    command: float | None = None,
    seed: int | None = 0,
    push: tuple[float, float] | None = None,
    max_landings: int | None = None,
    start_state: tuple[np.ndarray, np.ndarray] | None = None,
) -> Trace:
    """Run the expert on ``env`` (a RabbitRunEnv, possibly wrapped) for at most ``max_steps``.

    ``start_state = (qpos, qvel)``: start there instead of the env's launch state (the reset
    option ``state``).

    ``push = (time_s, impulse_Ns)``: a horizontal impulse on the torso, a force held over the
    control period that starts at that time (after the first one). ``max_landings``: stop after
    that many landings (running steps) of the controller. Besides the env's entries the trace's
    ``info`` holds, per step: ``phase`` (1 stance, 0 flight, after the step's action),
    ``stance_leg``, ``y`` (T x 4, the virtual-constraint outputs), ``landing`` and ``takeoff``
    (see :data:`EVENTS`, :func:`controller_events`) and the stance ``grf_1``, ``grf_2`` from
    the simulator (T x 2 per foot: tangential, normal)."""
    base = env.unwrapped
    model, data = base.model, base.data
    torso = model.body("torso").id
    foot_geoms = [model.geom("foot_1").id, model.geom("foot_2").id]
    push_step = None
    if push is not None:
        push_step = int(round(push[0] / base.dt))
        if push_step < 1:
            raise ValueError(f"push time must be at least one control period ({base.dt} s); got {push[0]!r}")
    force6 = np.zeros(6)
    seen = {"events": 0, "landings": 0}

    def on_step(step: int, obs: np.ndarray, action: np.ndarray, reward: float, info: dict, env: Any) -> bool:
        new_events = [kind for _, kind in controller.events[seen["events"] :]]
        seen["events"] = len(controller.events)
        seen["landings"] += new_events.count("landing")
        info["phase"] = 1.0 if controller.phase == "stance" else 0.0
        info["stance_leg"] = float(controller.stance_leg)
        info["y"] = controller.y.copy()
        for kind in EVENTS:
            info[kind] = float(kind in new_events)
        grf = np.zeros((2, 2))
        for c in range(data.ncon):
            con = data.contact[c]
            for leg in (0, 1):
                if foot_geoms[leg] in (con.geom1, con.geom2):
                    mujoco.mj_contactForce(model, data, c, force6)
                    # contact frame: normal first; the plane's normal is +z
                    f_world = con.frame.reshape(3, 3).T @ force6[:3]
                    sign = 1.0 if con.geom2 == foot_geoms[leg] else -1.0
                    grf[leg] += sign * f_world[[0, 2]]
        info["grf_1"], info["grf_2"] = grf[0], grf[1]
        if push_step is not None:  # the force acts during the next step only
            data.xfrc_applied[torso, 0] = push[1] / base.dt if step + 1 == push_step else 0.0
        return max_landings is not None and seen["landings"] >= max_landings

    options = {} if command is None else {"command": command}
    if start_state is not None:
        options["state"] = start_state
    trace = run_episode(env, controller, seed=seed, options=options, max_steps=max_steps, on_step=on_step)
    data.xfrc_applied[torso] = 0.0
    return trace


def controller_events(trace: Trace) -> list[tuple[float, str]]:
    """(time, "landing" or "takeoff") of the controller's decisions in a :func:`rollout` trace;
    the time is that of the observation the decision was made on."""
    times = trace.time - trace.dt
    return [(float(times[k]), kind) for k in range(len(trace)) for kind in EVENTS if trace[kind][k] > 0.5]


def stride_metrics(trace: Trace, skip_strides: int = 2) -> dict[str, Any]:
    """The Sec. 4.4 quantities measured on a closed-loop trace of :func:`rollout`.

    Strides are delimited by the controller's landing events; the first ``skip_strides``
    (start-up from the launch state) are left out. Friction ratio = |F_t| / F_n of the
    simulator's contact force on the stance foot (samples with F_n > 50 N, the impact
    included); swing clearance = lowest swing-foot point during stance, after the impact;
    approach angle = landing-foot velocity direction from vertical in the step before touchdown.
    """
    t = trace.time
    dt = trace.dt
    events = controller_events(trace)
    landings = [tt for tt, ev in events if ev == "landing"]
    takeoffs = [tt for tt, ev in events if ev == "takeoff"]
    if len(landings) < skip_strides + 2:
        return {"strides": 0}
    t0, t1 = landings[skip_strides], landings[-1]
    sel = (t > t0 + 1e-9) & (t <= t1 + 1e-9)
    x = trace["x_position"]
    n_str = len(landings) - 1 - skip_strides
    speed = (np.interp(t1, t, x) - np.interp(t0, t, x)) / (t1 - t0)
    flight_times = []
    for tl in landings[skip_strides + 1 :]:
        prev = [to for to in takeoffs if to < tl]
        if prev:
            flight_times.append(tl - prev[-1])
    stride = (t1 - t0) / n_str
    phase = trace["phase"][sel]
    leg = trace["stance_leg"][sel].astype(int)
    grf = np.stack([trace["grf_1"][sel], trace["grf_2"][sel]], axis=1)  # (T, 2 legs, (t, n))
    idx = np.arange(len(leg))
    g_st = grf[idx, leg]
    loaded = g_st[:, 1] > 50.0
    friction = float(np.max(np.abs(g_st[loaded, 0]) / g_st[loaded, 1])) if loaded.any() else float("nan")
    heights = np.stack([trace["foot_1_height"][sel], trace["foot_2_height"][sel]], axis=1)
    swing_h = heights[idx, 1 - leg]
    in_stance = phase > 0.5
    # the first 20 ms after a landing belong to the impact / leg exchange
    t_sel = t[sel]
    after_impact = np.ones_like(in_stance)
    for tl in landings:
        after_impact &= ~((t_sel > tl) & (t_sel < tl + 0.02))
    stance_after_impact = in_stance & after_impact
    clearance = float(swing_h[stance_after_impact].min()) if stance_after_impact.any() else float("nan")
    approach = []
    xs = np.stack([trace["foot_1_x"], trace["foot_2_x"]], axis=1)
    hs = np.stack([trace["foot_1_height"], trace["foot_2_height"]], axis=1)
    legs_all = trace["stance_leg"].astype(int)
    for tl in landings[skip_strides:]:
        k = int(np.searchsorted(t, tl - 1e-9))  # the sample in which the contact appeared
        if k < 2 or k + 1 >= len(t):
            continue
        lg = legs_all[k + 1]  # relabeled at the next control step
        vx = (xs[k - 1, lg] - xs[k - 2, lg]) / dt
        vz = (hs[k - 1, lg] - hs[k - 2, lg]) / dt
        approach.append(float(np.degrees(np.arctan2(abs(vx), -vz))))
    torque = trace.actuator_force[sel]
    rates = np.stack([trace.observation(f"{n}_rate") for n in ("hip_1", "knee_1", "hip_2", "knee_2")], axis=1)[sel]
    knees = np.stack([trace.observation("knee_1"), trace.observation("knee_2")], axis=1)[sel]
    hips = np.stack([trace.observation("hip_1"), trace.observation("hip_2")], axis=1)[sel]
    return {
        "strides": n_str,
        "average_speed": float(speed),
        "stride_time": float(stride),
        "flight_time": float(np.mean(flight_times)),
        "flight_fraction": float(np.mean(flight_times) / stride),
        "peak_torque": float(np.abs(torque).max()),
        "peak_torque_outside_impact": float(np.abs(torque[after_impact]).max()),
        "torque_p99": float(np.percentile(np.abs(torque), 99)),
        "max_friction_ratio": friction,
        "min_swing_clearance": clearance,
        "max_approach_angle_deg": float(max(approach)) if approach else float("nan"),
        "peak_joint_speed": float(np.abs(rates).max()),
        "knee_range": [float(knees.min()), float(knees.max())],
        "hip_range": [float(hips.min()), float(hips.max())],
        "max_abs_y_end_of_stance": float(
            max(
                np.abs(trace["y"][max(int(np.searchsorted(t, tt - 1e-9)) - 1, 0)]).max()
                for tt in takeoffs
                if t0 < tt < t1
            )
        ),
    }


def stride_speeds(landings: Any, times: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(landing times, average hip speed of each stride between successive landings), from the
    landing times and the hip position ``x`` sampled at ``times``."""
    landings = np.asarray(landings, dtype=float)
    if len(landings) < 2:
        return landings, np.zeros(0)
    x_landing = np.interp(landings, times, x)
    return landings, np.diff(x_landing) / np.diff(landings)


def saturated_fraction(trace: Trace, controller: RabbitHZDController) -> float:
    """Share of the control periods of a :func:`rollout` trace with a joint at the saturation."""
    return float(np.mean(np.abs(trace.actuator_force).max(axis=1) >= controller.torque_saturation - 1e-6))


def family_env(env_kwargs: dict[str, Any] | None = None) -> RabbitRunEnv:
    """A RabbitRunEnv whose command range covers the whole gait family (unless ``env_kwargs`` sets one)."""
    return RabbitRunEnv(**{"command_range": FAMILY_COMMAND_RANGE, **(env_kwargs or {})})


def evaluate_expert(
    speed: float,
    steps: int = 201,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    controller_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run the expert for ``steps`` running steps (landings) at the command ``speed``.

    Returns ``survived``, ``steps`` (landings reached), ``termination_reason``, the
    :func:`stride_metrics` of the run (Sec. 4.4 quantities measured on the MuJoCo closed loop,
    the first two start-up strides left out), ``speed_error`` (average speed minus command) and
    ``torque_saturated_fraction`` (share of control periods with a joint at the saturation).
    With a ``gait_file`` among ``controller_kwargs`` the run starts on the orbit of that file's
    gait nearest ``speed`` (its post-impact state) instead of the env's launch state."""
    env = family_env(env_kwargs)
    ctrl = RabbitHZDController(env.design_constants, **(controller_kwargs or {}))
    gait = min(ctrl.gaits, key=lambda g: abs(g.speed - speed))
    nearest = gait.info["design_metrics"]
    stride_time = nearest["stance_time"] + nearest["flight_time"]
    # a gait file of one's own: start on that gait's orbit (the env launches the shipped gaits)
    own_gaits = (controller_kwargs or {}).get("gait_file") is not None
    start = ctrl.stance_foot.state(gait.x_s_plus, STATIC_PENETRATION) if own_gaits else None
    n_max = int(np.ceil(1.5 * (steps + 3) * stride_time / env.dt))
    trace = rollout(env, ctrl, n_max, command=speed, seed=seed, max_landings=steps + 1, start_state=start)
    env.close()
    n_landings = int(trace["landing"].sum())
    metrics = stride_metrics(trace)
    return {
        "command": float(speed),
        "seed": int(seed),
        "survived": not trace.terminated and n_landings >= steps,
        "steps": n_landings,
        "termination_reason": trace.termination_reason,
        "seconds": trace.duration,
        "speed_error": metrics.get("average_speed", float("nan")) - float(speed),
        "torque_saturated_fraction": saturated_fraction(trace, ctrl),
        **metrics,
    }


def push_recovery(
    speed: float,
    impulse: float,
    seed: int = 0,
    push_time: float = 4.0,
    after: float = 8.0,
    tolerance: float = 0.03,
    env_kwargs: dict[str, Any] | None = None,
    controller_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """A horizontal push of ``impulse`` N s on the torso at ``push_time`` s (one control period).

    ``survived``: no fall within ``after`` s of the push; ``recovered``: the last three strides
    average within ``tolerance`` m/s of the speed of the three strides before the push;
    ``strides_to_recover``: strides after the push until every later stride speed is within
    2 ``tolerance`` of that pre-push speed (NaN if never)."""
    env = family_env(env_kwargs)
    ctrl = RabbitHZDController(env.design_constants, **(controller_kwargs or {}))
    trace = rollout(
        env, ctrl, int(round((push_time + after) / env.dt)), command=speed, seed=seed, push=(push_time, impulse)
    )
    env.close()
    landings = [t for t, kind in controller_events(trace) if kind == "landing"]
    landings, v = stride_speeds(landings, trace.time, trace["x_position"])
    before = v[(landings[1:] <= push_time)][-3:]
    after_push = v[landings[:-1] > push_time]
    v_ref = float(np.mean(before)) if len(before) else float("nan")
    survived = not trace.terminated
    recovered = bool(survived and len(after_push) >= 3 and abs(np.mean(after_push[-3:]) - v_ref) <= tolerance)
    off = np.flatnonzero(np.abs(after_push - v_ref) > 2 * tolerance)
    strides = float(off[-1] + 1) if len(off) else 0.0
    if not recovered or (len(off) and off[-1] >= len(after_push) - 1):
        strides = float("nan")
    return {
        "command": float(speed),
        "impulse": float(impulse),
        "seed": int(seed),
        "survived": survived,
        "recovered": recovered,
        "pre_push_speed": v_ref,
        "strides_to_recover": strides,
        "termination_reason": trace.termination_reason,
    }


def largest_push(
    speed: float,
    direction: float,
    seed: int = 0,
    step: float = 2.5,
    max_impulse: float = 40.0,
    **kwargs: Any,
) -> dict[str, Any]:
    """Largest push (multiples of ``step`` N s, sign ``direction``) the expert recovers from;
    pushes are tried in increasing size until the first one it does not recover from."""
    best: dict[str, Any] | None = None
    tried = []
    impulse = step
    while impulse <= max_impulse + 1e-9:
        r = push_recovery(speed, direction * impulse, seed=seed, **kwargs)
        tried.append(r)
        if not r["recovered"]:
            break
        best = r
        impulse += step
    return {"largest": best, "first_failure": tried[-1] if not tried[-1]["recovered"] else None}


def report_results() -> tuple[dict[str, Any], Trace]:
    """The RabbitRun-v0 section of the suite's reports (``legged-evaluate``; ``legged-benchmark
    --extra``), rendered by ``train/gait_plots/rabbit_run.py``: the expert at 0.58 m/s (the
    gait of [Morris06]; the slowest shipped gait if there is none) for 1500 steps from seed 0, its
    Sec. 4.4 quantities next to the design model's, and the Poincaré analysis
    (:func:`~legged_envs.train.studies.rabbit.poincare.analyze`) of the expert and of the paper's controller
    (``paper=True``: every addition off; with the 9-D Jacobian).

    Returns the JSON-able results (``speed``, ``closed_loop`` (:func:`stride_metrics`),
    ``design`` (the gait's design metrics), ``saturated_share``, ``poincare_expert``
    (``zeta_star``, ``rho_slope``, ``restricted_map``: ``zeta``, ``zeta_next``),
    ``poincare_hzd`` (``zeta_star``, ``rho_slope``, ``rho_slope_restart``, ``spectral_radius``,
    ``eigenvalue_magnitudes``), ``seconds``; NaN for a figure not found) and the run's trace."""
    nan = float("nan")
    t_start = time.perf_counter()
    env = gym.make("RabbitRun-v0")
    constants = env.unwrapped.design_constants
    ctrl = RabbitHZDController(constants)
    speed = 0.58 if any(abs(g.speed - 0.58) < 1e-3 for g in ctrl.gaits) else ctrl.gaits[0].speed
    trace = rollout(env, ctrl, 1500, command=speed, seed=0)
    design = min(ctrl.gaits, key=lambda g: abs(g.speed - speed)).info.get("design_metrics", {})
    expert = analyze(env, RabbitHZDController(constants), speed, with_jacobian=False)
    hzd = analyze(env, RabbitHZDController(constants, paper=True), speed)
    env.close()
    results = {
        "speed": float(speed),
        "closed_loop": stride_metrics(trace),
        "design": design,
        "saturated_share": saturated_fraction(trace, ctrl),
        "poincare_expert": {
            "zeta_star": expert["zeta_star"],
            "rho_slope": expert.get("rho_slope", nan),
            "restricted_map": {k: np.asarray(v).tolist() for k, v in expert["restricted_map"].items()},
        },
        "poincare_hzd": {
            "zeta_star": hzd["zeta_star"],
            "rho_slope": hzd.get("rho_slope", nan),
            "rho_slope_restart": hzd.get("rho_slope_restart", nan),
            "spectral_radius": hzd["spectral_radius"],
            "eigenvalue_magnitudes": np.abs(hzd["eigenvalues"]).tolist(),
        },
        "seconds": time.perf_counter() - t_start,
    }
    return results, trace


def controller_kwargs(paper: bool, with_additions=(), without_additions=()) -> dict[str, Any]:
    """The controller keywords of the paper's controller (``paper``) or of the expert, with the
    named :data:`~legged_envs.baselines.rabbit.hzd.ADDITIONS` on (``with_additions``) or off."""
    kwargs: dict[str, Any] = {"paper": True} if paper else {}
    if with_additions:
        kwargs["with_additions"] = tuple(with_additions)
    if without_additions:
        kwargs["without_additions"] = tuple(without_additions)
    return kwargs


def controller_label(paper: bool, with_additions=(), without_additions=()) -> str:
    """How a table names the controller of :func:`controller_kwargs`."""
    who = "the paper's controller (paper=True)" if paper else "expert"
    if with_additions:
        who += " + " + " + ".join(with_additions)
    if without_additions:
        who += " - " + " - ".join(without_additions)
    return who


def print_runs(speeds: list[float], runs: list[dict[str, Any]]) -> None:
    """Print the Sec. 4.4 table of :func:`main`: one row per command, the worst value over its runs."""
    print(
        "| command (m/s) | runs without fall | steps | speed error (m/s) | step (ms) | flight (ms) | flight fraction "
        "| peak torque (N m) | time saturated | friction | swing clearance (m) | approach (deg) | joint speed (rad/s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for v in speeds:
        rs = [r for r in runs if r["command"] == v]
        ok = [r for r in rs if r.get("strides", 0)]

        def worst(key, fn=max, rs=ok):
            vals = [r[key] for r in rs if np.isfinite(r[key])]
            return fn(vals) if vals else float("nan")

        print(
            f"| {v:.2f} | {sum(r['survived'] for r in rs)}/{len(rs)} | {min(r['steps'] for r in rs)} "
            f"| {worst('speed_error', lambda a: max(a, key=abs)):+.4f} | {1e3 * worst('stride_time', np.mean):.0f} "
            f"| {1e3 * worst('flight_time', np.mean):.0f} | {worst('flight_fraction', min):.3f} "
            f"| {worst('peak_torque'):.1f} | {worst('torque_saturated_fraction'):.4f} "
            f"| {worst('max_friction_ratio'):.3f} | {worst('min_swing_clearance', min):.3f} "
            f"| {worst('max_approach_angle_deg'):.1f} | {worst('peak_joint_speed'):.2f} |"
        )
    print()
    print(
        "limits (Sec. 4.4): |error| <= 0.03, flight >= 0.25, torque < 100, friction < 0.7, clearance > 0.07, "
        "approach < 45, joint speed < 5; worst value over seeds shown (step, flight: mean over seeds)"
    )


def print_pushes(pushes: list[dict[str, Any]]) -> None:
    """Print the table of the largest pushes recovered (:func:`largest_push`)."""
    print(
        "| command (m/s) | direction | largest push recovered (N s) | strides to recover "
        "| next push (N s) | next push: fell or not recovered |"
    )
    print("|---|---|---|---|---|---|")
    for r in pushes:
        best, fail = r["largest"], r["first_failure"]
        print(
            f"| {r['command']:.2f} | {'forward' if r['direction'] > 0 else 'backward'} "
            f"| {abs(best['impulse']) if best else 0:.1f} "
            f"| {best['strides_to_recover'] if best else float('nan'):.0f} "
            f"| {abs(fail['impulse']) if fail else float('nan'):.1f} "
            f"| {('not recovered' if fail['survived'] else 'fell') if fail else '-'} |"
        )


def _evaluate_job(args: tuple) -> dict[str, Any]:
    kind, speed, seed, steps, env_kwargs, ctrl_kwargs = args
    if kind == "run":
        return evaluate_expert(speed, steps=steps, seed=seed, env_kwargs=env_kwargs, controller_kwargs=ctrl_kwargs)
    push = largest_push(speed, kind, seed, env_kwargs=env_kwargs, controller_kwargs=ctrl_kwargs)
    return {"command": speed, "seed": seed, "direction": kind, **push}


def main(argv: list[str] | None = None) -> int:
    """``python -m legged_envs.train.studies.rabbit.evaluate``: the long closed-loop evaluation of the expert
    (200+ running steps per shipped gait and seed, the Sec. 4.4 table, pushes)."""
    ap = argparse.ArgumentParser(description=main.__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", type=float, nargs="*", default=None, help="commands (default: every shipped gait)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--steps", type=int, default=201, help="running steps (landings) per run")
    ap.add_argument("--torso-mass", type=float, default=12.0)
    ap.add_argument(
        "--push-speeds", type=float, nargs="*", default=[], help="commands at which to find the largest pushes (seed 0)"
    )
    ap.add_argument("--paper", action="store_true", help="the paper's controller (paper=True: every addition off)")
    ap.add_argument(
        "--with",
        dest="with_additions",
        nargs="+",
        default=[],
        choices=sorted(ADDITIONS),
        metavar="ADDITION",
        help=f"with --paper: these additions on (with_additions; one of {', '.join(sorted(ADDITIONS))})",
    )
    ap.add_argument(
        "--without",
        dest="without_additions",
        nargs="+",
        default=[],
        choices=sorted(ADDITIONS),
        metavar="ADDITION",
        help="these additions off (without_additions; the expert minus them)",
    )
    ap.add_argument(
        "--gait-file", default=None, help="gaits of one's own (gait_design --out); runs start on their orbits"
    )
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="JSON file for every run's figures")
    args = ap.parse_args(argv)
    print(stack_line())
    if args.steps < 3:
        ap.error(f"--steps must be at least 3 (two start-up strides are left out); got {args.steps}")
    env_kwargs = {"torso_mass": args.torso_mass}
    env = family_env(env_kwargs)
    shipped = sorted({round(g.speed, 3) for g in load_gaits(args.gait_file, model_key(env.design_constants))})
    env.close()
    speeds = args.speeds or shipped
    if args.with_additions and not args.paper:
        ap.error("--with adds to the paper's controller: give --paper too (the expert has every addition on)")
    ctrl_kwargs = controller_kwargs(args.paper, args.with_additions, args.without_additions)
    if args.gait_file is not None:
        ctrl_kwargs["gait_file"] = args.gait_file
    jobs = [("run", v, s, args.steps, env_kwargs, ctrl_kwargs) for v in speeds for s in args.seeds]
    jobs += [(d, v, 0, 0, env_kwargs, ctrl_kwargs) for v in args.push_speeds for d in (1.0, -1.0)]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(_evaluate_job, jobs))
    runs = [r for r in results if "survived" in r]
    who = controller_label(args.paper, args.with_additions, args.without_additions)
    print(f"RabbitRun-v0 {who}, torso {args.torso_mass} kg, {args.steps} running steps per run, seeds {args.seeds}")
    print()
    print_runs(speeds, runs)
    pushes = [r for r in results if "direction" in r]
    if pushes:
        print()
        print_pushes(pushes)
    if args.out is not None:
        atomic_write_json(args.out, results, indent=1, sort_keys=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
