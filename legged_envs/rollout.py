"""The one episode loop of the suite, and the one trace it records.

:func:`run_episode` resets an environment and a policy, then steps them until the episode
terminates, is truncated, reaches ``max_steps`` or a per-step hook asks to stop, as SB3's
``evaluate_policy`` is one loop with a callback and dm_control steps in one place. Every
evaluation, benchmark, video and plot of the suite goes through it.

What a :class:`Trace` records (the single rule)
-----------------------------------------------
Row ``k`` describes control step ``k`` (``k = 0 .. T-1``), read after ``env.step``:

* ``time[k] = (k + 1) * dt``, the simulated time at the end of the step;
* ``obs[k]``: the observation returned by the step (the reset observation is ``initial_obs``);
* ``action[k]``: the action the policy returned, applied during the step;
* ``reward[k]``;
* ``info[key][k]`` for every ``info`` entry that is a number or a 1-D numeric array
  (``command``, ``x_velocity``, ``reward_<term>``, ...), stacked to shape ``(T,)`` or
  ``(T, n)``; a key missing at some step reads NaN there. String entries (such as
  ``termination_reason``) are kept once, their last value, in ``text``; anything else
  (dicts, 2-D arrays, None) is not recorded. The hook runs before the step is recorded, so
  numbers it adds to ``info`` are recorded by the same rule;
* ``actuator_force[k]``: the MuJoCo actuator forces after the step (``data.actuator_force``).

Besides the rows: the numeric entries of the reset ``info`` (``initial_info``), the
environment's ``design_constants`` (``constants``, the geometry a plot may draw with), the
model figures after the reset that episode metrics need (``mass``: the robot's total mass,
``gravity``, ``actuator_limits``; all after any perturbation applied at reset), how the
episode ended (``terminated``, ``truncated``, ``stopped`` by the hook), and the wall-clock
time spent inside the policy (``policy_seconds``).

Example::

    import gymnasium as gym
    import legged_envs
    from legged_envs import baselines
    from legged_envs.rollout import run_episode

    env = gym.make("RaibertHopper-v0")
    trace = run_episode(env, legged_envs.baselines.make_expert(env), seed=0, options={"command": 0.8})
    trace["x_velocity"], trace.observation("spring_compression"), trace.policy_ms_per_step
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from legged_envs.fileio import atomic_write_bytes, json_default

__all__ = ["Policy", "StepHook", "Trace", "actuator_limits", "load_traces", "run_episode", "save_traces"]


class Policy(Protocol):
    """What :func:`run_episode` plays: the suite's ``Controller`` interface."""

    def reset(self) -> None: ...

    def act(self, observation: np.ndarray) -> np.ndarray: ...


#: ``on_step(step, obs, action, reward, info, env)``, called after every ``env.step``; a
#: truthy return ends the episode after this step is recorded.
StepHook = Callable[[int, np.ndarray, np.ndarray, float, dict, gym.Env], Any]


def actuator_limits(model) -> np.ndarray:
    """Largest force each actuator can exert: its force range, or for a motor ctrl x gear."""
    return np.where(
        model.actuator_forcelimited.astype(bool),
        np.abs(model.actuator_forcerange).max(axis=1),
        np.abs(model.actuator_ctrlrange).max(axis=1) * np.abs(model.actuator_gear[:, 0]),
    )


def _numeric(value: Any) -> np.ndarray | None:
    """``value`` as a float array if it is a number or a 1-D numeric array, else None."""
    if isinstance(value, str | bytes | dict) or value is None:
        return None
    try:
        array = np.asarray(value)
    except (TypeError, ValueError):  # ragged sequences and the like: not recorded
        return None
    if array.ndim > 1 or array.dtype.kind not in "biuf":
        return None
    return array.astype(np.float64)


@dataclass
class Trace:
    """One episode, recorded by the rule of the module docstring (arrays over control steps)."""

    time: np.ndarray
    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    info: dict[str, np.ndarray]
    actuator_force: np.ndarray
    initial_obs: np.ndarray
    initial_info: dict[str, np.ndarray] = field(default_factory=dict)
    text: dict[str, str] = field(default_factory=dict)
    constants: dict[str, Any] = field(default_factory=dict)
    dt: float = 0.0
    mass: float = float("nan")
    gravity: float = float("nan")
    actuator_limits: np.ndarray = field(default_factory=lambda: np.zeros(0))
    terminated: bool = False
    truncated: bool = False
    stopped: bool = False
    policy_seconds: float = 0.0
    env_id: str | None = None
    seed: int | None = None

    _FIELDS = ("time", "obs", "action", "reward", "actuator_force")

    def __len__(self) -> int:
        return len(self.time)

    def __getitem__(self, key: str) -> np.ndarray:
        """A per-step array: ``time``, ``obs``, ``action``, ``reward``, ``actuator_force`` or an info key."""
        if key in self._FIELDS:
            return getattr(self, key)
        try:
            return self.info[key]
        except KeyError:
            raise KeyError(f"the trace has no per-step entry {key!r}; it has {[*self._FIELDS, *self.info]}") from None

    def __contains__(self, key: str) -> bool:
        return key in self._FIELDS or key in self.info

    def get(self, key: str, default: Any = None) -> Any:
        return self[key] if key in self else default

    def keys(self) -> Iterator[str]:
        yield from (*self._FIELDS, *self.info)

    @property
    def termination_reason(self) -> str | None:
        """Why the episode terminated (the env's ``termination_reason``), None if it did not."""
        if not self.terminated:
            return None
        return self.text.get("termination_reason", "terminated")

    @property
    def duration(self) -> float:
        """Simulated seconds the episode lasted (0 for an empty trace)."""
        return float(self.time[-1]) if len(self.time) else 0.0

    @property
    def policy_ms_per_step(self) -> float:
        return 1e3 * self.policy_seconds / max(1, len(self))

    def observation(self, name: str) -> np.ndarray:
        """The column of ``obs`` named ``name`` in ``constants["observation_names"]``."""
        names = list(self.constants.get("observation_names", ()))
        if name not in names:
            raise KeyError(f"observation {name!r} is not among the environment's observation names {names}")
        return self.obs[:, names.index(name)]

    # -------------------------------------------------------------- files
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Flat name -> array mapping (for ``np.savez``); inverse of :meth:`from_arrays`.

        String-valued design constants (such as a model file's path) are left out."""
        arrays = {name: getattr(self, name) for name in self._FIELDS}
        arrays.update({f"info/{k}": v for k, v in self.info.items()})
        arrays.update({f"initial_info/{k}": v for k, v in self.initial_info.items()})
        arrays["initial_obs"] = self.initial_obs
        arrays["actuator_limits"] = self.actuator_limits
        constants = {k: v for k, v in self.constants.items() if not isinstance(v, str)}
        scalars = {
            "text": self.text,
            "constants": constants,
            **{
                k: getattr(self, k)
                for k in (
                    "dt",
                    "mass",
                    "gravity",
                    "terminated",
                    "truncated",
                    "stopped",
                    "policy_seconds",
                    "env_id",
                    "seed",
                )
            },
        }
        arrays["meta"] = np.array(json.dumps(scalars, default=json_default))
        return arrays

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> Trace:
        meta = json.loads(str(arrays["meta"]))
        return cls(
            **{name: np.asarray(arrays[name]) for name in cls._FIELDS},
            info={k[5:]: np.asarray(v) for k, v in arrays.items() if k.startswith("info/")},
            initial_info={k[13:]: np.asarray(v) for k, v in arrays.items() if k.startswith("initial_info/")},
            initial_obs=np.asarray(arrays["initial_obs"]),
            actuator_limits=np.asarray(arrays["actuator_limits"]),
            **meta,
        )


def save_traces(path: str | Path, traces: Mapping[str, Trace]) -> None:
    """Write named traces to one compressed ``.npz`` file (atomically)."""
    arrays = {}
    for name, trace in traces.items():
        if "::" in name:
            raise ValueError(f"trace name {name!r} must not contain '::'")
        arrays.update({f"{name}::{k}": v for k, v in trace.to_arrays().items()})
    atomic_write_bytes(path, lambda file: np.savez_compressed(file, **arrays))


def load_traces(path: str | Path) -> dict[str, Trace]:
    """The named traces of a file written by :func:`save_traces`."""
    grouped: dict[str, dict[str, np.ndarray]] = {}
    with np.load(path, allow_pickle=False) as data:
        for key in data.files:
            name, _, part = key.partition("::")
            grouped.setdefault(name, {})[part] = data[key]
    return {name: Trace.from_arrays(arrays) for name, arrays in grouped.items()}


def run_episode(
    env: gym.Env,
    policy: Policy | Callable[[np.ndarray], np.ndarray],
    *,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    max_steps: int | None = None,
    on_step: StepHook | None = None,
) -> Trace:
    """Play one episode of ``policy`` on ``env`` and return its :class:`Trace`.

    ``policy``: an object with ``reset()`` and ``act(obs)`` (the suite's ``Controller``), or a
    callable ``obs -> action``. The env is reset with ``seed`` and ``options``, then the policy
    is reset. The episode ends when the env terminates or truncates, after ``max_steps`` steps
    (None: no limit of its own), or when ``on_step`` returns a truthy value.
    """
    if max_steps is not None and max_steps < 1:
        raise ValueError(f"max_steps must be a positive number of steps or None, got {max_steps!r}")
    act = _act_of(policy)
    obs, info = env.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):
        policy.reset()
    trace = _new_trace(env, obs, info, seed)
    data = env.unwrapped.data
    rows: dict[str, list] = {name: [] for name in Trace._FIELDS if name != "time"}
    columns: dict[str, list] = {}
    step = 0
    while max_steps is None or step < max_steps:
        started = time.perf_counter()
        action = act(obs)
        trace.policy_seconds += time.perf_counter() - started
        obs, reward, terminated, truncated, info = env.step(action)
        stop = bool(on_step(step, obs, action, reward, info, env)) if on_step is not None else False
        rows["obs"].append(np.array(obs, dtype=np.float64))
        rows["action"].append(np.array(action, dtype=np.float64))
        rows["reward"].append(float(reward))
        rows["actuator_force"].append(data.actuator_force.copy())
        _record_info(trace, columns, info, step)
        step += 1
        trace.terminated, trace.truncated, trace.stopped = bool(terminated), bool(truncated), stop
        if terminated or truncated or stop:
            break
    for name, values in rows.items():
        setattr(trace, name, np.asarray(values, dtype=np.float64))
    trace.time = trace.dt * np.arange(1, step + 1)
    trace.info = {key: _stack(key, values) for key, values in columns.items()}
    return trace


def _act_of(policy: Policy | Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    if hasattr(policy, "act"):
        return policy.act
    if callable(policy):
        return policy
    raise TypeError(f"policy must have reset() and act(obs) or be a callable obs -> action, got {type(policy)}")


def _new_trace(env: gym.Env, obs: np.ndarray, info: dict[str, Any], seed: int | None) -> Trace:
    """The trace of an episode just reset to ``obs``, ``info``: its constants, no step yet."""
    base = env.unwrapped
    model = base.model
    return Trace(
        time=np.zeros(0),
        obs=np.zeros(0),
        action=np.zeros(0),
        reward=np.zeros(0),
        info={},
        actuator_force=np.zeros(0),
        initial_obs=np.array(obs, dtype=np.float64),
        initial_info={k: a for k, a in ((k, _numeric(v)) for k, v in info.items()) if a is not None},
        constants=dict(getattr(base, "design_constants", {})),
        dt=float(base.dt),
        mass=float(model.body_subtreemass[1]),
        gravity=float(-model.opt.gravity[2]),
        actuator_limits=actuator_limits(model),
        env_id=env.spec.id if env.spec is not None else None,
        seed=seed,
    )


def _record_info(trace: Trace, columns: dict[str, list], info: dict[str, Any], step: int) -> None:
    """Step ``step``'s ``info``: text entries into ``trace.text`` (the last value), numeric ones
    appended to their columns (None where a key is missing at a step)."""
    for key, value in info.items():
        if isinstance(value, str):
            trace.text[key] = value
            continue
        array = _numeric(value)
        if array is not None:
            columns.setdefault(key, [None] * step).append(array)
    for values in columns.values():  # keys missing at this step
        if len(values) == step:
            values.append(None)


def _stack(key: str, values: list[np.ndarray | None]) -> np.ndarray:
    """Rows of one info entry as an array; missing rows read NaN."""
    shapes = {v.shape for v in values if v is not None}
    if len(shapes) != 1:
        raise ValueError(f"info[{key!r}] changed shape during the episode ({sorted(shapes)}); a trace needs one shape")
    (shape,) = shapes
    blank = np.full(shape, np.nan)
    return np.stack([blank if v is None else v for v in values])
