"""The live node's cost: decision latency over DDS and CPU at 10 Hz telemetry.

    .venv/bin/python benchmarks/bench_ros.py [--seconds 60] [--doc docs/ros.md]

A scripted robot in this process publishes what a Nav2 robot does at 10 Hz on ROS time (odometry,
command, scan; the plan once a second) while driving a straight corridor; ``vigia supervise --ros``
runs beside it as its own process (steps of 0.5 s, to collect more decisions). Latency is the
time from the end of a supervision step (its ``t`` in the decision, ROS time) to the decision's
arrival on ``/vigia/decision`` here: the tick's hooks, the belief update, the decision, the
publication and DDS. CPU is the supervise process's user+system time over the run, as a share of
one core. The baseline, in the same run: a bare rclpy node (its own process) subscribed to the
same four topics that echoes a ping, giving rclpy's own CPU for the same traffic and the DDS
round trip (half of it one way). Every process is on localhost, in a domain of its own.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
from doctable import write_between

from vigia.ros import messages as m
from vigia.ros2.env import TYPES, claim_domain, localhost_environment, ros_type, shutdown, start
from vigia.supervisor import Telemetry

BEGIN, END = "<!-- bench_ros:begin -->", "<!-- bench_ros:end -->"

BARE = textwrap.dedent("""
    import time, rclpy
    from rclpy.executors import ExternalShutdownException
    from nav_msgs.msg import Odometry, Path
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node("bare")
    for kind, topic in ((Odometry, "/odom"), (Twist, "/cmd_vel"), (Path, "/plan"),
                        (LaserScan, "/scan")):
        node.create_subscription(kind, topic, lambda msg: None, 50)
    pong = node.create_publisher(String, "/bench/pong", 10)
    node.create_subscription(String, "/bench/ping", pong.publish, 10)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
""")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--doc", type=Path, help="write the table into this file's markers")
    args = parser.parse_args()
    load_start = os.getloadavg()[0]
    domain, lock = claim_domain()
    folder = Path(tempfile.mkdtemp(prefix="bench-ros-"))
    env = localhost_environment(domain, folder=folder)
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                                           "FASTDDS_DEFAULT_PROFILES_FILE", "ROS_LOG_DIR")})
    config = folder / "vigia.toml"
    config.write_text("[supervisor]\nfp_step = 0.5\n")
    supervise = subprocess.Popen(
        [sys.executable, "-m", "vigia.cli", "supervise", "--ros", "--json", "--config",
         str(config), "--duration", str(args.seconds), "--trace", str(folder / "trace.jsonl")],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    bare = subprocess.Popen([sys.executable, "-c", BARE], env=env)
    context, node = start([], name="bench_robot", domain_id=domain, signals=False)
    latencies: list[float] = []
    pings: list[float] = []
    window: dict[str, float] = {}
    try:
        pub = {name: node.create_publisher(ros_type(kind), topic, 10) for name, kind, topic in (
            ("odom", "nav_msgs/msg/Odometry", "/odom"), ("cmd", "geometry_msgs/msg/Twist",
                                                         "/cmd_vel"),
            ("plan", "nav_msgs/msg/Path", "/plan"), ("scan", "sensor_msgs/msg/LaserScan",
                                                     "/scan"),
            ("ping", "std_msgs/msg/String", "/bench/ping"))}

        def on_decision(msg: object) -> None:
            got = time.time()
            decision = json.loads(msg.data)  # type: ignore[attr-defined]
            if decision["step"] >= 0:
                latencies.append(got - float(decision["t"]))
                if "cpu0" not in window:
                    window.update(cpu0=cpu_seconds(supervise.pid), bare0=cpu_seconds(bare.pid),
                                  wall0=time.monotonic())
                window.update(cpu1=cpu_seconds(supervise.pid), bare1=cpu_seconds(bare.pid),
                              wall1=time.monotonic())

        node.create_subscription(ros_type("std_msgs/msg/String"), "/vigia/decision",
                                 on_decision, 50)
        node.create_subscription(ros_type("std_msgs/msg/String"), "/bench/pong",
                                 lambda msg: pings.append(time.time() - float(msg.data)), 10)
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        scan = ros_type("sensor_msgs/msg/LaserScan")(
            angle_min=-2.356, angle_max=2.356, angle_increment=4.712 / 54, range_max=4.0,
            ranges=[3.0] * 55)
        path = np.column_stack([np.linspace(0.0, 60.0, 121), np.zeros(121)])
        start_wall, k = time.monotonic(), 0
        while supervise.poll() is None and time.monotonic() - start_wall < args.seconds + 120:
            t = time.time()
            x = 0.3 * k / 10
            sample = Telemetry(t, x, 0.0, 0.0, 0.3, 0.0, 0.3, 0.0)
            pub["cmd"].publish(m.twist(0.3, 0.0, TYPES))
            if k % 10 == 0:
                pub["plan"].publish(m.plan(t, path, "map", TYPES))
                pub["ping"].publish(m.string(repr(time.time()), TYPES))
            pub["odom"].publish(m.odometry(sample, "map", TYPES))
            scan.header = m.header(t, "base_link", TYPES)
            pub["scan"].publish(scan)
            k += 1
            due = start_wall + k / 10
            while (left := due - time.monotonic()) > 0:
                executor.spin_once(timeout_sec=left)
        _out, err = supervise.communicate(timeout=60)
    finally:
        for proc in (supervise, bare):
            if proc.poll() is None:
                proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        shutdown(context, node)
        lock.close()
    if not latencies or "wall1" not in window:
        raise SystemExit(f"no decisions came; supervise said:\n{err[-2000:]}")
    wall = window["wall1"] - window["wall0"]
    cpu = (window["cpu1"] - window["cpu0"]) / wall
    base_cpu = (window["bare1"] - window["bare0"]) / wall
    ms = sorted(1e3 * x for x in latencies)
    one_way = statistics.median(pings) / 2 * 1e3 if pings else float("nan")
    p99 = ms[min(len(ms) - 1, round(0.99 * (len(ms) - 1)))]
    load = os.getloadavg()[0]
    n_cpu = os.cpu_count()
    rows = [
        ("step end -> /vigia/decision, median", f"{statistics.median(ms):.2f} ms",
         f"{statistics.median(ms) / one_way:.1f}x"),
        ("step end -> /vigia/decision, p99", f"{p99:.2f} ms", f"{p99 / one_way:.1f}x"),
        ("baseline: DDS one way (bare rclpy echo)", f"{one_way:.2f} ms", "1.0x"),
        ("supervise node CPU at 10 Hz telemetry", f"{100 * cpu:.1f} % of a core",
         f"{cpu / base_cpu:.1f}x" if base_cpu > 0 else "-"),
        ("baseline: bare rclpy node, same topics", f"{100 * base_cpu:.1f} % of a core", "1.0x"),
    ]
    text = (f"{len(ms)} decisions over {wall:.0f} s of wall time; 1-minute load average "
            f"{load_start:.1f} at the start and {load:.1f} at the end on {n_cpu} cores (a shared "
            "machine). Latencies are wall time (both ends read the same system clock); CPU is "
            "the process's user and system time over that wall time.\n\n"
            "| measure | value | vs baseline |\n| --- | --- | --- |\n"
            + "".join(f"| {a} | {b} | {c} |\n" for a, b, c in rows))
    print(text)
    if args.doc is not None:
        write_between(args.doc, BEGIN, END, text)


if __name__ == "__main__":
    main()
