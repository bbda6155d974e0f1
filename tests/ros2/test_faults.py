"""The live node's faults, against a scripted robot in a thread of this process (its own ROS
context, same domain): a clock that steps back, odometry that goes silent, late samples, a robot
that never comes. Each wait is bounded; each fault has a typed outcome; the trace stays whole."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from vigia.formats import load_model
from vigia.ros import messages as m
from vigia.ros2.config import DEFAULT_QOS, RosConfig, Timeouts
from vigia.ros2.env import TYPES, ros_type, shutdown, start
from vigia.ros2.node import (
    ClockJumpError,
    DecisionPublisher,
    RobotNotFoundError,
    RosAdapter,
    RosClock,
    qos_profile,
)
from vigia.supervisor import JsonlTrace, StopReason, Supervisor, Telemetry, read_trace

#: With the two-process tests, on one xdist worker (``--dist loadgroup``).
pytestmark = pytest.mark.xdist_group("dds")
#: No test here is about a robot gone (test_live's kill test is): 30 s of silence, so that a
#: loaded machine holding the scripted robot's thread does not end a run early.
CONFIG = RosConfig(timeouts=Timeouts(robot=30.0, startup=30.0, settle=0.2))
#: What the scripted robot does at robot time t: the odometry stamp to send (None: none).
Script = Callable[[float], float | None]


@pytest.fixture
def domain(ros_env: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> int:
    for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_DEFAULT_PROFILES_FILE", "ROS_LOG_DIR"):
        monkeypatch.setenv(key, ros_env[key])
    return int(ros_env["ROS_DOMAIN_ID"])


class ScriptedRobot(threading.Thread):
    """Once the supervisor's first decision came (until then time 0): /clock (0.1 s a step,
    ``clock(t)`` of it) and /odom (the stamp ``odom(t)`` says), in lockstep with the supervisor's
    heartbeat (5 s of wall time at most a step), driving straight along x at 0.5 m/s, for
    ``steps`` steps."""

    def __init__(self, domain: int, steps: int, odom: Script,
                 clock: Callable[[float], float] = lambda t: t) -> None:
        super().__init__(daemon=True)
        self.context, self.node = start([], name="scripted_robot", domain_id=domain,
                                        signals=False)
        self.steps, self.odom, self.clock = steps, odom, clock
        self.stop = threading.Event()

    def run(self) -> None:
        clock_pub = self.node.create_publisher(ros_type("rosgraph_msgs/msg/Clock"), "/clock", 10)
        odom_pub = self.node.create_publisher(ros_type("nav_msgs/msg/Odometry"), "/odom", 10)
        cmd_pub = self.node.create_publisher(ros_type("geometry_msgs/msg/Twist"), "/cmd_vel", 10)
        plan = m.plan(0.0, [[0.0, 0.0], [100.0, 0.0]], "map", TYPES)
        plan_pub = self.node.create_publisher(ros_type("nav_msgs/msg/Path"), "/plan", 10)
        decided = threading.Event()
        waits = [0.0]  # the time the supervisor's tick waits for (its heartbeat)
        self.node.create_subscription(ros_type("std_msgs/msg/String"), "/vigia/decision",
                                      lambda msg: decided.set(), 10)
        self.node.create_subscription(
            ros_type("rosgraph_msgs/msg/Clock"), "/vigia/heartbeat",
            lambda msg: waits.__setitem__(0, max(waits[0], m.seconds(msg.clock))),
            qos_profile(DEFAULT_QOS["heartbeat"]))
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self.node)
        deadline = time.monotonic() + 60
        while not decided.is_set() and time.monotonic() < deadline:  # t = 0 until it runs
            odom_pub.publish(m.odometry(Telemetry(0.0, 0, 0, 0, 0, 0, 0, 0), "map", TYPES))
            clock_pub.publish(ros_type("rosgraph_msgs/msg/Clock")(clock=m.stamp(0.0, TYPES)))
            executor.spin_once(timeout_sec=0.05)
        for k in range(1, self.steps):
            if self.stop.is_set():
                return
            t = round(0.1 * k, 6)
            stamp = self.odom(t)
            if stamp is not None:
                sample = Telemetry(stamp, 0.5 * stamp, 0.0, 0.0, 0.5, 0.0, 0.5, 0.0)
                cmd_pub.publish(m.command(sample, TYPES))
                if k % 10 == 0:
                    plan_pub.publish(plan)
                odom_pub.publish(m.odometry(sample, "map", TYPES))
            clock_pub.publish(ros_type("rosgraph_msgs/msg/Clock")(
                clock=m.stamp(self.clock(t), TYPES)))
            deadline = time.monotonic() + 5.0
            while waits[0] < t + 0.1 - 1e-6 and time.monotonic() < deadline \
                    and not self.stop.is_set():  # lockstep, until the test ends
                executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self.stop.set()
        self.join(timeout=10)
        shutdown(self.context, self.node)


@pytest.fixture
def supervise(domain: int, tmp_path: Path) -> Iterator[Callable[..., tuple]]:
    """``supervise(robot, duration)``: the live supervisor on this process's own node against
    ``robot``; the result, the adapter and the trace's records."""
    opened: list[tuple] = []

    def run(robot: ScriptedRobot | None, duration: float, config: RosConfig = CONFIG) -> tuple:
        context, node = start(["--ros-args", "-p", "use_sim_time:=true"], name="vigia",
                              domain_id=domain, signals=False)
        opened.append((context, node, robot))
        clock = RosClock(node, config)
        adapter = RosAdapter(node, clock, config)
        trace = tmp_path / "trace.jsonl"
        supervisor = Supervisor(load_model(None), adapter, clock=clock,
                                sinks=[JsonlTrace(trace), DecisionPublisher(adapter)])
        supervisor.warm_up()  # as vigia supervise --ros does, before the robot waits on it
        if robot is not None:
            robot.start()
        adapter.wait_for_robot()
        result = supervisor.run(duration=duration)
        return result, adapter, read_trace(trace)

    try:
        yield run
    finally:
        for context, node, robot in opened:
            if robot is not None:
                robot.close()
            shutdown(context, node)


def test_a_clock_that_steps_back_stops_the_run_typed(domain: int, supervise) -> None:  # type: ignore[no-untyped-def]
    robot = ScriptedRobot(domain, 150, odom=lambda t: t,
                          clock=lambda t: t if t < 8.0 else t - 5.0)
    result, adapter, records = supervise(robot, duration=30.0)
    assert result.reason is StopReason.ADAPTER_ERROR
    assert isinstance(adapter.failure, ClockJumpError) and "stepped back" in result.message
    assert records[-1]["kind"] == "end" and records[-1]["reason"] == "adapter_error"
    assert len([r for r in records if r["kind"] == "step"]) == len(result.steps) >= 3


def test_silent_odometry_degrades_to_a_predicted_belief_and_late_samples_are_counted(
        domain: int, supervise) -> None:  # type: ignore[no-untyped-def]
    def odom(t: float) -> float | None:
        if 4.0 <= t < 8.5:
            return None  # silent for 4.5 s while the clock runs
        if abs(t - 10.0) < 1e-6:
            return 9.5  # a sample half a second late
        return t

    result, _, records = supervise(ScriptedRobot(domain, 200, odom=odom), duration=12.0)
    assert result.reason is StopReason.TIME_LIMIT, result.message
    predicted = [s for s in result.steps if any("only predicted" in e for e in s.events)]
    assert predicted and all(s.t_start < 8.5 and s.t_end > 4.0 for s in predicted)
    assert any(v.get("out_of_order") for v in result.ignored.values()), result.ignored
    assert records[-1]["kind"] == "end"


def test_a_robot_that_never_comes_is_named(domain: int, supervise) -> None:  # type: ignore[no-untyped-def]
    began = time.monotonic()
    with pytest.raises(RobotNotFoundError, match=r"nothing on /odom and /clock in 1\.5 s"):
        supervise(None, duration=1.0, config=RosConfig(timeouts=Timeouts(startup=1.5)))
    assert time.monotonic() - began < 1.5 + 5.0
