"""Ray, the engine for work beyond one process: connecting (a local Ray, or a cluster by address)
and executors that map a function over items, one after another here or as Ray tasks.

Ray is the ``cluster`` extra (``pip install 'legged_envs[cluster]'``) and is imported only
through :func:`import_ray`, so that every command that can use it says which extra is missing
instead of ending in a traceback. An address is checked before Ray sees it: a malformed one and
one where nothing listens each give one line (Ray itself retries an unreachable address for
minutes). So is Ray's authentication token: Ray 2.61 and later authenticate every cluster with
one shared token, and a machine with none (no ``RAY_AUTH_TOKEN``, ``RAY_AUTH_TOKEN_PATH`` or
``~/.ray/auth_token``) gets one line saying where to put the head's token, as does one whose
token the cluster rejects. Ray's usage statistics stay off unless ``RAY_USAGE_STATS_ENABLED``
says otherwise: the suite sends nothing anywhere but to the cluster it is given.

Both executors yield ``(index, result, error)`` as items finish (:meth:`~SerialExecutor.unordered`)
or the results in order (:meth:`~SerialExecutor.map`, which raises the first error); a Ray task whose worker dies
(``kill -9``, its node removed) is run again up to ``max_retries`` times, a task that raises is
not (its error is the answer).
"""

from __future__ import annotations

import importlib.util
import os
import re
import socket
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from legged_envs.train.usage import UsageError

CLUSTER_EXTRA = "pip install 'legged_envs[cluster]'"
#: seconds to wait for a TCP connection to a cluster's head before calling it unreachable
CONNECT_TIMEOUT = 5.0
#: what to do when this machine lacks the cluster's token (Ray's token authentication, 2.52 and later)
TOKEN_FIX = (
    "copy the head's token (`ray get-auth-token` on the head) to ~/.ray/auth_token on this machine, "
    "or point RAY_AUTH_TOKEN_PATH at a copy (RAY_AUTH_MODE=disabled only if the cluster was started so)"
)
_HOST_PORT = re.compile(r"^(?P<host>[A-Za-z0-9_.\-]+|\[[0-9A-Fa-f:]+\]):(?P<port>[0-9]{1,5})$")


def require_cluster_extra(*modules: str) -> None:
    """:class:`UsageError` naming the ``cluster`` extra if one of ``modules`` is not installed."""
    missing = [name for name in modules if importlib.util.find_spec(name) is None]
    if missing:
        raise UsageError(f"the 'cluster' extra is not installed (missing {', '.join(missing)}): {CLUSTER_EXTRA}")


def import_ray():
    """The ``ray`` module, or :class:`UsageError` naming the extra that installs it."""
    require_cluster_extra("ray")
    import ray

    return ray


def parse_address(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of ``HOST:PORT`` or ``ray://HOST:PORT``; None for ``auto`` (a cluster started
    on this machine with ``ray start``). Anything else is a :class:`UsageError`."""
    text = address.strip()
    if text == "auto":
        return None
    match = _HOST_PORT.match(text.removeprefix("ray://"))
    port = int(match["port"]) if match else 0
    if not match or not 1 <= port <= 65535:
        raise UsageError(
            f"bad Ray address {address!r}: expected HOST:PORT (the port of `ray start --head`, 6379 by default), "
            "ray://HOST:PORT (Ray client) or auto"
        )
    return match["host"].strip("[]"), port


def check_reachable(address: str, host: str, port: int) -> None:
    """One TCP connection to the head: :class:`UsageError` if nothing answers."""
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise UsageError(
            f"cannot reach a Ray cluster at {address}: {reason}; start one with `ray start --head` "
            "on the head machine, or check the address"
        ) from None


def check_auth_token(ray, address: str) -> None:
    """:class:`UsageError` if this machine's Ray authenticates with a token (``RAY_AUTH_MODE=token``,
    the default from Ray 2.61) but has none: neither ``RAY_AUTH_TOKEN``, nor a readable
    ``RAY_AUTH_TOKEN_PATH``, nor ``~/.ray/auth_token``. Checked before connecting, which Ray
    would only refuse after lines of its own log."""
    try:  # the loader that `ray start` and ray.init use (not a public API: a Ray without it is not checked)
        from ray._raylet import AuthenticationMode, AuthenticationTokenLoader, get_authentication_mode
    except ImportError:  # a Ray before token authentication
        return
    if get_authentication_mode() != AuthenticationMode.TOKEN:
        return
    try:
        if AuthenticationTokenLoader.instance().has_token(ignore_auth_mode=True):
            return
        missing = "no Ray authentication token on this machine (RAY_AUTH_TOKEN, RAY_AUTH_TOKEN_PATH, ~/.ray/auth_token)"
    except ray.exceptions.AuthenticationError:  # RAY_AUTH_TOKEN_PATH names a missing or empty file
        missing = f"RAY_AUTH_TOKEN_PATH={os.environ.get('RAY_AUTH_TOKEN_PATH')} cannot be read or is empty"
    raise UsageError(f"cannot connect to the Ray cluster at {address}: {missing}; {TOKEN_FIX}")


def connect(address: str | None = None, *, num_cpus: int | None = None, dashboard: bool | None = None):
    """Start Ray: the cluster at ``address`` (or ``RAY_ADDRESS``), else a new local Ray on this
    machine's cores (``num_cpus`` of them if given). Returns the ``ray`` module."""
    address = address or os.environ.get("RAY_ADDRESS") or None
    if address is not None:
        where = parse_address(address)
        if num_cpus is not None:
            raise UsageError("--num-cpus is for a local Ray; a cluster's nodes declare their CPUs in `ray start`")
        if where is not None:
            check_reachable(address, *where)
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray = import_ray()
    if ray.is_initialized():
        return ray
    if address is None:
        ray.init(address="local", num_cpus=num_cpus, include_dashboard=dashboard)
        return ray
    check_auth_token(ray, address)
    try:
        ray.init(address=address)
    except ray.exceptions.AuthenticationError:  # a token, but not the cluster's
        raise UsageError(f"the Ray cluster at {address} rejected this machine's Ray token; {TOKEN_FIX}") from None
    except (ConnectionError, RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UsageError(f"cannot connect to the Ray cluster at {address}: {first}") from None
    return ray


def executor(ray_address: str | None):
    """The executor of a ``--ray [ADDRESS]`` option: :class:`SerialExecutor` when it is absent (None),
    else :class:`RayExecutor` on the Ray that :func:`connect` starts for ``ADDRESS`` ("" : RAY_ADDRESS
    or a local Ray)."""
    if ray_address is None:
        return SerialExecutor()
    connect(ray_address or None)
    return RayExecutor()


class SerialExecutor:
    """Items one after another in this process (no Ray)."""

    name = "serial"

    def unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[int, Any, Exception | None]]:
        for i, item in enumerate(items):
            try:
                yield i, fn(item), None
            except Exception as exc:  # the item's failure is its answer; the others go on
                yield i, None, exc

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        return (fn(item) for item in items)


class RayExecutor:
    """Items as Ray tasks, ``cpus`` CPUs each, on the Ray that :func:`connect` started.

    ``fresh_worker``: each task in a worker process of its own (``max_calls=1``), so that a run
    leaves no state behind for the next one. ``max_retries``: how often a task whose worker or
    node died is started again.
    """

    name = "ray"

    def __init__(self, *, cpus: float = 1, max_retries: int = 3, fresh_worker: bool = False):
        self.ray = import_ray()
        self.options = {"num_cpus": cpus, "max_retries": max_retries, "retry_exceptions": False}
        if fresh_worker:
            self.options["max_calls"] = 1

    def _submit(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> list:
        remote = self.ray.remote(**self.options)(fn)
        return [remote.remote(item) for item in items]

    def unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[int, Any, Exception | None]]:
        refs = self._submit(fn, items)
        index = {ref: i for i, ref in enumerate(refs)}
        pending = list(refs)
        while pending:
            (done,), pending = self.ray.wait(pending, num_returns=1)
            try:
                yield index[done], self.ray.get(done), None
            except self.ray.exceptions.RayError as exc:
                yield index[done], None, task_error(exc)

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        refs = self._submit(fn, items)  # all submitted now, read in order
        return (self.ray.get(ref) for ref in refs)


def task_error(exc: Exception) -> Exception:
    """The exception a task raised (Ray wraps it), or Ray's own error (worker or node lost)."""
    cause = getattr(exc, "cause", None)
    return cause if isinstance(cause, Exception) else exc
