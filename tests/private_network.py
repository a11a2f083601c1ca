"""Tests that start Ray run inside a private network namespace, where loopback is the only interface.

Outside one, Ray binds the machine's external interface even when asked for 127.0.0.1; inside
``unshare --net`` (as root; otherwise ``unshare --user --map-root-user --net``, where the kernel
allows unprivileged user namespaces) with ``lo`` brought up, everything stays on 127.0.0.1 and
nothing can leave the machine. A test module that starts Ray defines its Ray tests only when
:func:`inside` is true, and otherwise :func:`run_inside` as a test: it runs the module again
with pytest inside a new namespace and fails, with the inner run's output, unless every test
there passed (none skipped). Where no namespace can be made, that test fails and says why: the
Ray tests are never skipped silently.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

FLAG = "LEGGED_ENVS_PRIVATE_NETWORK"
#: set to a test's own value in the environment of the processes it starts, so that it can stop them
MARK = "LEGGED_ENVS_TEST_PROCESSES"


def inside() -> bool:
    return os.environ.get(FLAG) == "1"


def namespace_prefix() -> list[str]:
    """The command that runs the rest of a command line in a new network namespace with ``lo`` up."""
    missing = [tool for tool in ("unshare", "ip") if shutil.which(tool) is None]
    if missing:
        raise AssertionError(
            f"the Ray tests need a private network namespace, but {' and '.join(missing)} not found: "
            "install util-linux (unshare) and iproute2 (ip)"
        )
    unshare = ["unshare", "--net"] if os.geteuid() == 0 else ["unshare", "--user", "--map-root-user", "--net"]
    probe = subprocess.run([*unshare, "ip", "link", "set", "lo", "up"], capture_output=True, text=True)
    if probe.returncode != 0:
        raise AssertionError(
            f"the Ray tests need a private network namespace, and `{' '.join(unshare)}` failed "
            f"({probe.stderr.strip() or probe.returncode}): run them as root, or where unprivileged user "
            "namespaces are allowed"
        )
    return [*unshare, "bash", "-c", 'ip link set lo up && exec "$@"', "bash"]


def run_inside(test_file: str, tmp_path: Path, timeout: float) -> None:
    """Run the tests of ``test_file`` with pytest in a new network namespace; all must pass."""
    report = tmp_path / "inner.xml"
    command = [*namespace_prefix(), sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"]
    command += ["-n", "0", f"--junitxml={report}", f"--basetemp={tmp_path / 'inner'}", test_file]
    env = {**os.environ, FLAG: "1"}
    done = subprocess.run(
        command, env=env, cwd=Path(test_file).parents[1], capture_output=True, text=True, timeout=timeout
    )
    output = (done.stdout + done.stderr)[-6000:]
    assert done.returncode == 0, f"the tests inside the private network failed:\n{output}"
    suite = ET.parse(report).getroot()
    suite = suite if suite.tag == "testsuite" else suite.find("testsuite")
    ran, skipped = int(suite.get("tests")), int(suite.get("skipped"))
    assert ran > 0 and skipped == 0, f"inside the private network {ran} tests ran, {skipped} skipped:\n{output}"


def marked_pids(mark: str) -> list[int]:
    """Every process (but this one) whose environment has ``MARK=mark``: what a test started,
    and whatever those started (Ray's daemons, its workers), which inherit the environment."""
    needle = f"{MARK}={mark}".encode()
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            environ = (entry / "environ").read_bytes().split(b"\0")
        except OSError:  # gone, or not ours to read
            continue
        if needle in environ:
            pids.append(int(entry.name))
    return pids


def stop_marked(mark: str, grace: float = 5.0) -> None:
    """SIGTERM the processes of :func:`marked_pids`, SIGKILL what is left after ``grace`` seconds.

    This is how a test stops the Ray it started with ``ray start``: never ``ray stop``, which stops
    every Ray process of the machine (a network namespace does not hide processes) — other Rays
    included."""
    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 2.0)):
        pids = marked_pids(mark)
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.time() + wait
        while pids and time.time() < deadline:
            time.sleep(0.1)
            pids = marked_pids(mark)
        if not pids:
            return
