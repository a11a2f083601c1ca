"""legged-sweep: a grid of legged-train runs as Ray tasks.

The Ray tests run in a private network namespace (tests/private_network.py), on loopback only:
the README's recipe for a cluster, step by step (its token, two ``ray start`` nodes), and a real
two-node Ray cluster (``ray.cluster_utils.Cluster``); one CPU per node. The tests of the error
lines start no Ray and run here.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import private_network
import pytest

from legged_envs.train import benchmark, runs, sweep
from legged_envs.train import train as legged_train

#: 2048 steps of tiny PPO, a checkpoint every 512 steps (what a retried run resumes from)
TRAIN = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--timesteps", "2048", "--save-freq", "512"]
TRAIN += ["--eval-freq", "1024", "--eval-episodes", "1", "n_envs=1", "n_steps=256", "batch_size=64", "n_epochs=2"]


def sweep_argv(out: Path, *extra: str) -> list[str]:
    return [*TRAIN, "--scratch", "--seeds", "0", "1", "--output", str(out), *extra]


def one_error_line(capsys, argv: list[str]) -> str:
    assert sweep.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_the_grid_is_every_env_algo_variant_and_seed(tmp_path):
    args = sweep.build_parser().parse_args(
        ["--env", "RaibertHopper-v0", "QuadTrot-v0", "--algo", "ppo", "sac", "--residual", "--bc-init"]
        + ["--seeds", "0", "1", "--timesteps", "100", "--output", str(tmp_path), "gamma=0.9"]
    )
    specs = sweep.grid(args, tmp_path)
    assert len(specs) == 2 * 2 * 2 * 2
    assert specs[0].name == "RaibertHopper-v0-ppo-residual-seed0"
    assert specs[0].run_dir == str(tmp_path / "runs" / specs[0].name)
    assert {s.name.rsplit("-", 2)[1] for s in specs} == {"residual", "bc"}
    assert all(s.config.hyperparams["gamma"] == 0.9 and "--set gamma=0.9" in s.command for s in specs)
    bc = next(s for s in specs if s.name == "QuadTrot-v0-sac-bc-seed1")
    assert (bc.config.env_id, bc.config.algo, bc.config.seed, bc.config.bc_init, bc.config.residual) == (
        "QuadTrot-v0",
        "sac",
        1,
        True,
        False,
    )


def test_a_run_of_the_grid_is_the_run_its_command_line_makes(tmp_path):
    """A spec's config is built without a command line; the command line recorded for it (its
    command.txt) makes the same run."""
    argv = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--residual", "--residual-scale", "0.2", "--seeds", "3"]
    argv += ["--timesteps", "100", "--env-kwargs", "command_resample_interval=2.0", "--n-envs", "2"]
    argv += ["--output", str(tmp_path), "--set", "gamma=0.9", "n_steps=64"]
    (spec,) = sweep.grid(sweep.build_parser().parse_args(argv), tmp_path)
    words = shlex.split(spec.command)
    assert words[0] == "legged-train" and words[-2:] == ["--output", spec.run_dir]
    args = legged_train.build_parser().parse_args(words[1:])
    assert legged_train.settings_from_args(args).resolve() == spec.config
    assert (args.threads, args.progress_bar) == (spec.threads, False)


def test_a_serial_sweep_trains_without_legged_trains_command_line(tmp_path, monkeypatch):
    def refused(*args, **kwargs):
        raise AssertionError("the sweep went through legged-train's command line")

    monkeypatch.setattr(legged_train, "main", refused)
    monkeypatch.setattr(legged_train, "build_parser", refused)
    out = tmp_path / "sweep"
    argv = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--residual", "--timesteps", "64", "--eval-freq", "0"]
    argv += ["--output", str(out), "--serial", "--set", "n_envs=1", "--set", "n_steps=64", "--set", "batch_size=64"]
    assert sweep.main(argv) == 0
    (spec,) = sweep.grid(sweep.build_parser().parse_args(argv), out.resolve())
    run_dir = Path(spec.run_dir)
    assert runs.read_manifest(run_dir)["status"] == "finished"
    assert runs.read_config(run_dir) == spec.config.to_dict()
    assert (run_dir / "command.txt").read_text() == spec.command + "\n"
    assert sweep.main([*argv, "--timesteps", "128"]) == 0  # extended: resumed, without a command line too
    assert runs.read_manifest(run_dir)["num_timesteps"] == 128
    resumed = (run_dir / "command.txt").read_text().splitlines()[1]
    assert resumed == f"legged-train --resume {run_dir} --timesteps 128 --threads 1 --no-progress-bar"


def test_a_missing_ray_says_which_extra_to_install(capsys, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as if it were not installed
    line = one_error_line(capsys, sweep_argv(tmp_path))
    assert "the 'cluster' extra is not installed (missing ray)" in line and "legged_envs[cluster]" in line


@pytest.mark.parametrize("address", ["head", "head:0", "head:99999", "http://head:6379", "a b:6379"])
def test_a_bad_address_gives_one_line(capsys, tmp_path, address):
    line = one_error_line(capsys, sweep_argv(tmp_path, "--address", address))
    assert f"bad Ray address {address!r}" in line and "HOST:PORT" in line


def test_an_unreachable_cluster_gives_one_line(capsys, monkeypatch, tmp_path):
    with socket.socket() as s:  # a loopback port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{port}")  # the address can come from RAY_ADDRESS too
    line = one_error_line(capsys, sweep_argv(tmp_path))
    assert f"cannot reach a Ray cluster at 127.0.0.1:{port}" in line and "ray start --head" in line


def test_bad_hyperparameters_stop_the_sweep_before_anything_runs(capsys, tmp_path):
    line = one_error_line(capsys, sweep_argv(tmp_path / "sweep", "--set", "nonsense=1"))
    assert "unknown hyperparameter 'nonsense'" in line
    assert not (tmp_path / "sweep").exists()


def test_a_serial_sweep_and_a_changed_rerun(capsys, tmp_path):
    out = tmp_path / "sweep"
    argv = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--timesteps", "128", "--eval-freq", "0"]
    argv += ["--output", str(out), "--serial", "--set", "n_envs=1", "--set", "n_steps=64", "--set", "batch_size=64"]
    assert sweep.main(argv) == 0
    manifest = runs.read_manifest(out / "runs" / "RaibertHopper-v0-ppo-scratch-seed0")
    assert (manifest["status"], manifest["attempts"], manifest["ray_node_id"]) == ("finished", 1, None)
    assert manifest["pid"] == os.getpid()  # --serial: in this process, without Ray
    line = one_error_line(capsys, [*argv, "--set", "gamma=0.9"])  # the same directory, another run
    assert "holds a different run (differs in hyperparams)" in line


if not private_network.inside():

    def test_ray_tests_in_a_private_network(tmp_path):
        private_network.run_inside(__file__, tmp_path, timeout=480)

else:
    BIN = Path(sys.executable).parent  # the `ray` and `legged-sweep` of this environment

    def free_port() -> int:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            return s.getsockname()[1]

    def machine(home: Path, mark: str, **env: str) -> dict[str, str]:
        """The environment of a command on one "machine" of the recipe: its own home (its own
        ~/.ray), no token but what it is given, and ``mark`` to find what it started."""
        home.mkdir(parents=True, exist_ok=True)
        base = {k: v for k, v in os.environ.items() if not k.startswith(("RAY_AUTH", "RAY_ADDRESS"))}
        return {**base, "HOME": str(home), "RAY_USAGE_STATS_ENABLED": "0", private_network.MARK: mark, **env}

    def start(command: list[str], env: dict[str, str]) -> subprocess.Popen:
        return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def finish(process: subprocess.Popen, timeout: float = 120) -> tuple[int, str, str]:
        out, err = process.communicate(timeout=timeout)
        return process.returncode, out, err

    def test_the_readme_recipe_with_its_token_places_runs_on_two_nodes(tmp_path):
        """README "On a cluster", literally: the token on the head, `ray start --head`, the token
        copied to the other machines, `ray start --address`, `legged-sweep --address`; a machine
        without the token is refused in one line."""
        mark, port = uuid.uuid4().hex, free_port()
        address = f"127.0.0.1:{port}"
        ray_dir = tempfile.mkdtemp(prefix="legged-ray-", dir="/tmp")  # short: Ray's socket paths
        node = ["--num-cpus=1", "--node-ip-address=127.0.0.1", f"--temp-dir={ray_dir}"]
        head, worker, driver = (machine(tmp_path / name, mark) for name in ("head", "worker", "driver"))
        ray_head = [str(BIN / "ray"), "start", "--head", f"--port={port}", *node, "--include-dashboard=false"]
        try:
            # without a token `ray start --head` stops at once; `ray get-auth-token --generate` makes one
            bare = start(ray_head, machine(tmp_path / "bare", mark))
            generate = start([str(BIN / "ray"), "get-auth-token", "--generate"], head)
            rc, out, err = finish(bare)
            assert rc != 0 and "no authentication token was found" in out + err, out + err
            rc, token, err = finish(generate)
            token_file = tmp_path / "head" / ".ray" / "auth_token"
            assert rc == 0 and token and token_file.read_text() == token, err
            assert token_file.stat().st_mode & 0o077 == 0  # readable by its owner only

            rc, out, err = finish(start(ray_head, head))
            assert rc == 0, out + err
            (tmp_path / "worker" / ".ray").mkdir(mode=0o700)  # the copies: ~/.ray/auth_token, or RAY_AUTH_TOKEN_PATH
            shutil.copy2(token_file, tmp_path / "worker" / ".ray" / "auth_token")
            shutil.copy2(token_file, tmp_path / "driver" / "token")
            joining = start([str(BIN / "ray"), "start", f"--address={address}", *node], worker)

            sweep_dir = tmp_path / "sweep"
            steps = ["--timesteps", "512"]  # TRAIN's runs, shorter: where they run is the point
            sweep_cmd = [str(BIN / "legged-sweep"), *sweep_argv(sweep_dir, *steps, "--address", address)]
            refused = start(sweep_cmd, machine(tmp_path / "no-token", mark))
            rc, stdout, err = finish(refused)
            assert (rc, stdout) == (2, ""), stdout + err
            (line,) = err.strip().splitlines()  # one line, no traceback, no lines of Ray's log
            assert f"cannot connect to the Ray cluster at {address}: no Ray authentication token" in line
            assert "~/.ray/auth_token" in line and "RAY_AUTH_TOKEN_PATH" in line, line
            rc, stdout, err = finish(joining)
            assert rc == 0, stdout + err
            assert not sweep_dir.exists()  # refused before anything was written
            with_token = {**driver, "RAY_AUTH_TOKEN_PATH": str(tmp_path / "driver" / "token")}
            sweeping = start(sweep_cmd, with_token)
            wrong_dir = tmp_path / "wrong"  # meanwhile, a machine with a token that is not the cluster's
            wrong_cmd = [str(BIN / "legged-sweep"), *sweep_argv(wrong_dir, *steps, "--address", address)]
            wrong = start(wrong_cmd, machine(tmp_path / "wrong-token", mark, RAY_AUTH_TOKEN="0" * len(token)))
            rc, stdout, err = finish(wrong)
            assert rc == 2 and f"the Ray cluster at {address} rejected this machine's Ray token" in err, stdout + err
            assert not wrong_dir.exists()
            rc, stdout, err = finish(sweeping, timeout=240)
            assert rc == 0 and "2 trained, 0 already finished, 0 failed" in stdout, stdout + err
            names = [f"RaibertHopper-v0-ppo-scratch-seed{seed}" for seed in (0, 1)]
            manifests = [runs.read_manifest(sweep_dir / "runs" / name) for name in names]
            assert all(m["status"] == "finished" and m["num_timesteps"] == 512 for m in manifests)
            nodes = {m["ray_node_id"] for m in manifests}
            assert len(nodes) == 2 and None not in nodes  # one CPU a node: one run on each
        finally:
            private_network.stop_marked(mark)  # these nodes only: never `ray stop` (every Ray of the machine)
            shutil.rmtree(ray_dir, ignore_errors=True)
        assert not private_network.marked_pids(mark)

    @pytest.fixture(scope="module")
    def cluster():
        from ray.cluster_utils import Cluster

        os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
        c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
        c.add_node(num_cpus=1)
        c.wait_for_nodes()
        yield c
        c.shutdown()

    def cluster_node_ids(cluster) -> list[str]:
        import ray

        ray.init(address=cluster.address)
        try:
            return [node["NodeID"] for node in ray.nodes() if node["Alive"]]
        finally:
            ray.shutdown()

    def monitor_rows(run_dir: Path, kind: str) -> list[list[str]]:
        """(return, length) of every episode in a run's Monitor CSV (the wall time ``t`` left out)."""
        lines = Path(f"{runs.RunFiles(run_dir).monitor_prefix(kind)}0.monitor.csv").read_text().splitlines()
        return [line.split(",")[:2] for line in lines[2:]]

    def kill_after_first_checkpoint(run_dir: Path, driver: subprocess.Popen) -> int:
        """kill -9 the worker training ``run_dir`` once it has a checkpoint and is still running."""
        deadline = time.time() + 180
        while time.time() < deadline and driver.poll() is None:
            manifest = runs.read_manifest(run_dir)
            if manifest.get("status") == "running" and 0 < manifest.get("num_timesteps", 0) < 2048:
                os.kill(manifest["pid"], signal.SIGKILL)
                return manifest["num_timesteps"]
            time.sleep(0.02)
        raise AssertionError(f"{run_dir} never ran past a checkpoint (driver: {driver.poll()})")

    def test_a_sweep_spreads_over_nodes_survives_a_killed_worker_and_reruns_as_skips(cluster, tmp_path):
        out = tmp_path / "sweep"
        command = [sys.executable, "-m", "legged_envs.train.sweep", *sweep_argv(out, "--address", cluster.address)]
        driver = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        victim, other = (out / "runs" / f"RaibertHopper-v0-ppo-scratch-seed{s}" for s in (0, 1))
        killed_at = kill_after_first_checkpoint(victim, driver)
        output, _ = driver.communicate(timeout=300)
        assert driver.returncode == 0, output
        assert "2 trained, 0 already finished, 0 failed" in output

        manifests = {d: runs.read_manifest(d) for d in (victim, other)}
        assert all(m["status"] == "finished" and m["num_timesteps"] == 2048 for m in manifests.values())
        first = {m["placements"][0]["ray_node_id"] for m in manifests.values()}
        assert len(first) == 2 and first == set(cluster_node_ids(cluster))  # one run on each node
        assert all(m["host"] == socket.gethostname() for m in manifests.values())
        assert (manifests[victim]["attempts"], manifests[other]["attempts"]) == (2, 1)
        assert manifests[victim]["placements"][0]["pid"] != manifests[victim]["pid"]  # a new worker
        log = (out / "logs" / f"{victim.name}.log").read_text()
        assert f"--resume {victim}" in log, log  # Ray's retry resumed from the checkpoint
        resumed_from = 2048 - manifests[victim]["summary"]["steps_this_session"]
        assert resumed_from in (512, 1024, 1536) and resumed_from >= killed_at

        # no step lost or counted twice: the same episodes as an uninterrupted run of the same spec
        whole = tmp_path / "whole"
        args = [*TRAIN, "--seed", "0", "--no-progress-bar", "--output", str(whole)]
        assert legged_train.main(args) == 0
        assert monitor_rows(victim, "train") == monitor_rows(whole, "train")
        assert len(monitor_rows(victim, "eval")) == len(monitor_rows(whole, "eval"))
        steps = [e["num_timesteps"] for e in runs.read_evaluations(victim)]
        assert steps == [e["num_timesteps"] for e in runs.read_evaluations(whole)] == [0, 1024, 2048]

        # the same sweep again: both runs finished, nothing trained, nothing counted as an attempt
        again = subprocess.run(command, capture_output=True, text=True, timeout=120)
        assert again.returncode == 0, again.stdout + again.stderr
        assert again.stdout.count("already finished, skipped") == 2
        assert "0 trained, 2 already finished" in again.stdout
        assert runs.read_manifest(victim)["attempts"] == 2

    def without_timing(value):
        """A results object without what measures time (policy ms per step: the machine's load)."""
        if isinstance(value, dict):
            return {k: without_timing(v) for k, v in value.items() if k not in benchmark.TIMING_KEYS}
        if isinstance(value, list):
            return [without_timing(v) for v in value]
        return value

    def test_the_benchmark_on_ray_gives_the_serial_numbers_bit_for_bit(cluster, tmp_path):
        run = tmp_path / "run"  # a learned policy too: its model is shipped to the Ray tasks
        train = ["--env", "RaibertHopper-v0", "--algo", "ppo", "--timesteps", "128", "--eval-freq", "0"]
        train += ["--no-progress-bar", "n_envs=1", "n_steps=64", "batch_size=64", "--output", str(run)]
        assert legged_train.main(train) == 0
        argv = ["--env", "RaibertHopper-v0", "--runs", str(run), "--which", "final", "--seeds", "0", "1"]
        argv += ["--episodes", "1", "--seconds", "6", "--sweeps", "push", "--levels", "push=1.0"]
        argv += ["--video-seconds", "0"]
        assert benchmark.main([*argv, "--output", str(tmp_path / "serial")]) == 0
        assert benchmark.main([*argv, "--output", str(tmp_path / "ray"), "--ray", cluster.address]) == 0
        import ray

        assert len(ray.nodes()) == 2
        ray.shutdown()
        serial, on_ray = (json.loads((tmp_path / d / "results.json").read_text()) for d in ("serial", "ray"))
        for results in (serial, on_ray):
            del results["elapsed_minutes"], results["command"]  # the header names its own --output
        episodes = serial["environments"]["RaibertHopper-v0"]["episodes"]
        assert (len(episodes["expert"]), len(episodes["PPO scratch"])) == (2, 1)  # two seed blocks, one run
        assert without_timing(serial) == without_timing(on_ray)
