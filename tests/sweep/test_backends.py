"""Every backend gives the same table for the same sweep and seeds: joblib, Ray, Dask.

The Ray and Dask tests start real clusters bound to localhost (Ray's head node by its command
line, Dask's LocalCluster) and join them by address, as a user joins one; each stops its own
cluster and no other.
"""

from __future__ import annotations

import importlib.util
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from vigia.sweep import SweepError, parse_spec, sweep

SPEC = {"target": "scripts", "mode": "one-at-a-time",
        "params": {"transition NNP FP arise": {"scale": [0.5, 2.0]},
                   "observation EPM FP leak": {"scale": [0.5, 2.0]}}}


@pytest.fixture(scope="module")
def expected() -> str:
    return sweep(parse_spec(SPEC)).table()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_for_port(port: int, process: subprocess.Popen, seconds: float) -> None:
    """Until something listens on 127.0.0.1:``port``; the process's error if it ended first."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise AssertionError(f"ray start ended with {process.returncode}: "
                                 f"{process.stderr.read().decode()[-2000:]}")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.5)
    raise AssertionError(f"nothing listened on 127.0.0.1:{port} within {seconds:g} s")


def test_local_workers_give_the_same_table(expected: str) -> None:
    found = sweep(parse_spec(SPEC), backend="local", workers=2)
    assert found.table() == expected
    assert found.workers == 2


def test_dask_cluster_by_address_gives_the_same_table(expected: str) -> None:
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        found = sweep(parse_spec(SPEC), backend="dask", address=cluster.scheduler_address)
    assert found.table() == expected


def test_dask_starts_a_local_cluster_of_its_own(expected: str) -> None:
    pytest.importorskip("dask.distributed")
    assert sweep(parse_spec(SPEC), backend="dask", workers=2).table() == expected


def test_ray_head_node_by_address_gives_the_same_table(
        expected: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    if importlib.util.find_spec("ray") is None:
        pytest.skip("ray is not installed")
    ray_cli = shutil.which("ray", path=str(Path(sys.executable).parent))
    assert ray_cli is not None, "the ray package installs its command next to python"
    token = tmp_path / "auth_token"  # Ray's token authentication, with a token of the test's
    token.write_text(secrets.token_hex(32))
    for name, value in {"RAY_AUTH_TOKEN_PATH": str(token), "RAY_USAGE_STATS_ENABLED": "0",
                        "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}.items():  # loopback only
        monkeypatch.setenv(name, value)
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # Ray's socket paths must stay short
    # --block keeps the head in this process group, so the test stops its own cluster only
    head = subprocess.Popen([ray_cli, "start", "--head", "--block", "--node-ip-address=127.0.0.1",
                             f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
                             "--disable-usage-stats", f"--temp-dir={temp}"],
                            env=dict(os.environ), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        _wait_for_port(port, head, seconds=180)
        found = sweep(parse_spec(SPEC), backend="ray", address=f"127.0.0.1:{port}",
                      task_timeout=120)
    finally:
        os.killpg(head.pid, signal.SIGTERM)
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
            head.wait(timeout=30)
        shutil.rmtree(temp, ignore_errors=True)
    assert found.table() == expected


def test_an_unreachable_cluster_is_a_sweep_error() -> None:
    pytest.importorskip("dask.distributed")
    with pytest.raises(SweepError, match="cannot start or join the Dask cluster"):
        sweep(parse_spec(SPEC), backend="dask", address=f"tcp://127.0.0.1:{_free_port()}")
