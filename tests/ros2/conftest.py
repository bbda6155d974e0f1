"""Two vigia processes over Fast DDS on localhost: the bench's robot and the live supervisor.

Each test gets a ROS domain of its own (claimed with a lock file, so parallel test processes
never share one), discovery on localhost only and Fast DDS on the loopback interface; every
process started here is killed when the test ends, whatever happened.
"""

from __future__ import annotations

import json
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


@dataclass
class Pair:
    robot: subprocess.Popen[str]
    supervisor: subprocess.Popen[str]
    trace: Path

    def finish(self, timeout: float) -> dict[str, object]:
        """The supervisor's JSON summary once it exits (within ``timeout`` wall seconds)."""
        out, err = self.supervisor.communicate(timeout=timeout)
        if not out.strip():
            if self.robot.poll() is None:
                self.robot.kill()
            robot_err = self.robot.communicate(timeout=30)[1]
            raise AssertionError(f"the supervisor printed nothing; its stderr:\n{err[-3000:]}\n"
                                 f"the robot's:\n{robot_err[-3000:]}")
        return json.loads(out)

    def steps(self) -> int:
        if not self.trace.exists():
            return 0
        return sum('"kind": "step"' in line for line in self.trace.read_text().splitlines())


@pytest.fixture
def start_pair(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Callable[..., Pair]]:
    """``start_pair(scenario)``: the bench's robot (in lockstep, as fast as it goes) and a
    supervisor, started in this test's domain; both are killed when the test ends."""
    started: list[Pair] = []

    def start(scenario: str, *, seed: int = 0) -> Pair:
        trace = tmp_path / "trace.jsonl"
        config = tmp_path / "vigia.toml"  # a busy machine starts the robot slowly
        config.write_text("[ros.timeouts]\nstartup = 180.0\n")
        robot = subprocess.Popen(
            [*VIGIA, "bench", "serve", "--ros", scenario, "--seed", str(seed), "--rate", "0",
             "--lockstep", "--wait", "180", "--json"],
            env=ros_env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        supervisor = subprocess.Popen(
            [*VIGIA, "supervise", "--ros", "--json", "--trace", str(trace), "--config",
             str(config), "--ros-args", "-p", "use_sim_time:=true"],
            env=ros_env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        started.append(Pair(robot, supervisor, trace))
        return started[-1]

    try:
        yield start
    finally:
        for pair in started:
            for proc in (pair.supervisor, pair.robot):
                if proc.poll() is None:
                    proc.kill()
                proc.communicate(timeout=30)
