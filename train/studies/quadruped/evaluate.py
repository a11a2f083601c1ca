"""Long runs of the quadruped expert at a fixed command, with the gait's metrics.

Whole-stride metrics (:func:`stride_metrics`, for any gait): a *stride* is two steps, from a
lift-off of pair A (both feet of A off the ground after one of them touched it) to the next. In
the pace and the bound the velocity varies on alternate steps by design ([Raibert86],
Discussion), so the steady speed error is the mean over whole strides, where that variation
averages out, and the body's oscillation is measured per stride: ``amplitude`` = the mean over
strides of (max - min) / 2, beside the RMS over the same strides.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from legged_envs.baselines.quadruped.virtual_leg import QuadrupedController
from legged_envs.metrics import heading_departure
from legged_envs.quadruped import QuadrupedEnv
from legged_envs.rollout import run_episode


def evaluate_expert(
    command: tuple[float, ...] = (1.0, 0.0),
    seconds: float = 60.0,
    seed: int = 0,
    settle: float = 20.0,
    env_kwargs: dict[str, Any] | None = None,
    controller_kwargs: dict[str, Any] | None = None,
    record: bool = False,
) -> dict[str, Any]:
    """Run the expert on ``QuadrupedEnv`` for ``seconds`` at a fixed command; return metrics.

    ``command`` has two components, or three with ``env_kwargs={"turning": True}``.
    Metrics (over ``t >= settle`` unless noted): ``survived`` (no termination), ``t_end``,
    ``speed_error`` (mean tracked velocity minus the command, one entry per command component:
    heading-frame x and y in m/s, then the yaw rate in rad/s with turning), ``yaw_drift_deg``
    (heading at the end minus at the reset, whole run), ``heading_10deg_s`` and
    ``peak_yaw_rate_deg_s`` (whole run, :func:`~legged_envs.metrics.heading_departure`),
    ``pitch_rms_deg``, ``roll_rms_deg``,
    ``touchdown_spread_ms`` / ``liftoff_spread_ms`` (mean time between the two feet of a pair
    touching down / lifting off), ``axial_force_difference`` (mean |F_i - F_j| of the air-spring
    forces of the pair in stance, N) and ``axial_force_mean`` (their mean, N), and the whole-stride
    metrics of :func:`stride_metrics` (over the strides from ``settle``). With ``record`` the
    episode's
    :class:`~legged_envs.rollout.Trace` (for ``plot_gait``; the controller's state per step is
    its info entry ``controller_state``) is returned under ``"trace"``.
    """
    env = QuadrupedEnv(**(env_kwargs or {}))
    ctrl = QuadrupedController(env.design_constants, **(controller_kwargs or {}))

    def record_state(step, obs, action, reward, info, env) -> None:
        info["controller_state"] = ctrl.state

    trace = run_episode(
        env,
        ctrl,
        seed=seed,
        options={"command": list(command)},
        max_steps=round(seconds / env.dt),
        on_step=record_state,
    )
    env.close()
    dt = env.dt
    t = trace.time
    sel = t >= settle
    if not sel.any():
        sel = t >= 0
    out: dict[str, Any] = {
        "command": tuple(float(v) for v in command),
        "seed": seed,
        "survived": not trace.terminated,
        "termination_reason": trace.termination_reason,
        "t_end": trace.duration,
        "speed_error": tuple(float(e) for e in (trace["tracked_velocity"][sel] - np.asarray(command)).mean(axis=0)),
        "yaw_drift_deg": float(
            np.degrees(np.unwrap(np.r_[trace.initial_info["yaw"], trace["yaw"]])[-1] - trace.initial_info["yaw"])
        ),
        "pitch_rms_deg": float(np.degrees(np.sqrt(np.mean(trace["pitch"][sel] ** 2)))),
        "roll_rms_deg": float(np.degrees(np.sqrt(np.mean(trace["roll"][sel] ** 2)))),
        **heading_departure(trace),
    }
    td, lo, fdiff, fmean = [], [], [], []
    c = np.stack([trace.observation(f"foot_contact_{leg}") for leg in range(1, 5)], axis=1) > 0.5
    forces = trace["spring_force"]
    for a, b in ctrl.pairs:
        for edge, store in ((1, td), (-1, lo)):
            ea = np.flatnonzero(np.diff(c[:, a].astype(int)) == edge)
            eb = np.flatnonzero(np.diff(c[:, b].astype(int)) == edge)
            for ia in ea:
                if t[ia] < settle or eb.size == 0:
                    continue
                j = eb[np.argmin(np.abs(eb - ia))]
                if abs(j - ia) * dt < 0.1:
                    store.append(abs(j - ia) * dt)
        both = c[:, a] & c[:, b] & sel
        if both.any():
            fdiff.append(np.abs(forces[both, a] - forces[both, b]).mean())
            fmean.append(0.5 * (forces[both, a] + forces[both, b]).mean())
    out["touchdown_spread_ms"] = float(1000 * np.mean(td)) if td else float("nan")
    out["liftoff_spread_ms"] = float(1000 * np.mean(lo)) if lo else float("nan")
    out["axial_force_difference"] = float(np.mean(fdiff)) if fdiff else float("nan")
    out["axial_force_mean"] = float(np.mean(fmean)) if fmean else float("nan")
    out["states_visited"] = sorted({int(s) for s in trace["controller_state"]})
    out.update(stride_metrics(trace, ctrl.pairs, command, settle))
    if record:
        out["trace"] = trace
    return out


def stride_boundaries(trace, pairs) -> np.ndarray:
    """Row indices of the lift-offs of pair A (``pairs[0]``): the first row with neither foot of A
    on the ground after a row with one of them on it. Consecutive entries bound whole strides."""
    a = list(pairs[0])
    c = np.stack([trace.observation(f"foot_contact_{leg + 1}") for leg in a], axis=1) > 0.5
    on = c.any(axis=1)
    return np.flatnonzero(on[:-1] & ~on[1:]) + 1


def stride_metrics(trace, pairs, command, settle: float = 0.0) -> dict[str, Any]:
    """Whole-stride metrics of a quadruped trace over the strides that start at ``t >= settle``
    (see the module docstring): ``strides`` (count), ``stride_period`` (s, mean),
    ``stride_speed_error`` (per command component, the mean over strides of the stride's mean
    tracked velocity minus the command), ``stride_speed_error_max`` (per component, the largest
    |stride mean - command| of any single stride), ``roll_amplitude_deg`` /
    ``pitch_amplitude_deg`` (mean over strides of (max - min) / 2) and ``roll_stride_rms_deg`` /
    ``pitch_stride_rms_deg`` (RMS over the same strides). NaN where no whole stride is there."""
    t = trace.time
    edges = stride_boundaries(trace, pairs)
    edges = edges[t[edges] >= settle]
    n = max(len(edges) - 1, 0)
    nan = float("nan")
    dims = len(np.atleast_1d(command))
    out: dict[str, Any] = {"strides": n}
    if n == 0:
        out.update(
            stride_period=nan,
            stride_speed_error=(nan,) * dims,
            stride_speed_error_max=(nan,) * dims,
            roll_amplitude_deg=nan,
            pitch_amplitude_deg=nan,
            roll_stride_rms_deg=nan,
            pitch_stride_rms_deg=nan,
        )
        return out
    v = trace["tracked_velocity"].reshape(len(t), -1)
    roll, pitch = np.degrees(trace["roll"]), np.degrees(trace["pitch"])
    means, amp_r, amp_p = [], [], []
    for i0, i1 in zip(edges[:-1], edges[1:], strict=True):
        means.append(v[i0:i1].mean(axis=0))
        amp_r.append(0.5 * np.ptp(roll[i0:i1]))
        amp_p.append(0.5 * np.ptp(pitch[i0:i1]))
    err = np.asarray(means) - np.asarray(command, dtype=np.float64)
    window = slice(edges[0], edges[-1])
    out.update(
        stride_period=float(np.mean(np.diff(t[edges]))),
        stride_speed_error=tuple(float(e) for e in err.mean(axis=0)),
        stride_speed_error_max=tuple(float(e) for e in np.abs(err).max(axis=0)),
        roll_amplitude_deg=float(np.mean(amp_r)),
        pitch_amplitude_deg=float(np.mean(amp_p)),
        roll_stride_rms_deg=float(np.sqrt(np.mean(roll[window] ** 2))),
        pitch_stride_rms_deg=float(np.sqrt(np.mean(pitch[window] ** 2))),
    )
    return out
