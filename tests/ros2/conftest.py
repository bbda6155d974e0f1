"""Two vigia processes over Fast DDS on localhost: the bench's robot and the live supervisor.

Each test gets a ROS domain of its own (claimed with a lock file, so parallel test processes
never share one), discovery on localhost only and Fast DDS on the loopback interface; every
process started here is killed when the test ends, whatever happened.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from vigia.ros2.env import claim_domain, localhost_environment

VIGIA = [sys.executable, "-m", "vigia.cli"]


@pytest.fixture
def ros_env(tmp_path: Path) -> Iterator[dict[str, str]]:
    domain, lock = claim_domain()
    try:
        yield localhost_environment(domain, folder=tmp_path / "dds")
    finally:
        lock.close()


#: Wall seconds a process of the pair may take to start (imports, middleware, discovery) on a
#: loaded machine; the robot holds its clock at 0 that long for the supervisor's first decision.
STARTUP = 120.0


@dataclass
class Pair:
    robot: subprocess.Popen[str]
    supervisor: subprocess.Popen[str]
    trace: Path

    def finish(self, timeout: float) -> dict[str, object]:
        """The supervisor's JSON summary once it exits (within ``timeout`` wall seconds)."""
        try:
            out, err = self.supervisor.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            kill(self.supervisor)
            out, err = self.supervisor.communicate(timeout=30)
            raise AssertionError(f"the supervisor did not end in {timeout:g} s; its stderr:\n"
                                 f"{err[-3000:]}\nthe robot's:\n{self.robot_stderr()}") from None
        if not out.strip():
            raise AssertionError(f"the supervisor printed nothing; its stderr:\n{err[-3000:]}\n"
                                 f"the robot's:\n{self.robot_stderr()}")
        return json.loads(out)

    def robot_report(self, timeout: float = 30.0) -> dict[str, object]:
        """The robot's final task report (``--json``), once it exits."""
        out, err = self.robot.communicate(timeout=timeout)
        assert out.strip(), f"the robot printed nothing; its stderr:\n{err[-3000:]}"
        return json.loads(out)

    def robot_stderr(self) -> str:
        kill(self.robot)
        return self.robot.communicate(timeout=30)[1][-3000:]

    def steps(self) -> int:
        if not self.trace.exists():
            return 0
        return sum('"kind": "step"' in line for line in self.trace.read_text().splitlines())


def kill(proc: subprocess.Popen[str]) -> None:
    """SIGKILL to ``proc``'s process group (it was started in a session of its own, so this
    reaches whatever it started too)."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):  # it ended just now
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.fixture
def start_pair(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Callable[..., Pair]]:
    """``start_pair(scenario, robot_timeout=S)``: the bench's robot (in lockstep, as fast as it
    goes) and a supervisor (on its /clock, the robot gone after ``robot_timeout`` wall seconds
    without a message), each in a process group of its own in this test's domain; both groups
    are killed when the test ends, whatever happened."""
    started: list[Pair] = []

    def start(scenario: str, *, seed: int = 0, robot_timeout: float = 3.0) -> Pair:
        trace = tmp_path / "trace.jsonl"
        config = tmp_path / "vigia.toml"
        config.write_text(f"[ros.timeouts]\nstartup = {STARTUP}\nrobot = {robot_timeout}\n")
        common = dict(env=ros_env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                      start_new_session=True)
        robot = subprocess.Popen(
            [*VIGIA, "bench", "serve", "--ros", scenario, "--seed", str(seed), "--rate", "0",
             "--lockstep", "--wait", str(STARTUP), "--json"], **common)  # type: ignore[call-overload]
        supervisor = subprocess.Popen(
            [*VIGIA, "supervise", "--ros", "--json", "--trace", str(trace), "--config",
             str(config), "--ros-args", "-p", "use_sim_time:=true"], **common)  # type: ignore[call-overload]
        started.append(Pair(robot, supervisor, trace))
        return started[-1]

    try:
        yield start
    finally:
        for pair in started:
            for proc in (pair.supervisor, pair.robot):
                kill(proc)
                proc.communicate(timeout=30)
