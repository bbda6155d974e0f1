"""``vigia bench serve --ros SCENARIO``: the bench's simulated robot as a ROS 2 robot with Nav2."""

from __future__ import annotations

import argparse
import json

from vigia.errors import VigiaError

HELP = "the bench's robot for other programs: vigia bench serve --ros SCENARIO"


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bench_command", metavar="SUBCOMMAND", required=True)
    serve = sub.add_parser("serve", help="serve a bench scenario as a ROS 2 robot with a Nav2 "
                           "stand-in (needs vigia[ros2] and vigia[bench])",
                           description="The scenario's robot behind Nav2's topics and services, "
                           "its simulated time on /clock (docs/ros.md).",
                           epilog="ROS arguments go last: --ros-args -r /odom:=/robot/odom")
    serve.add_argument("scenario", help="a scenario name (vigia run --list) or a .toml file")
    serve.add_argument("--ros", action="store_true", required=True, help="over ROS 2")
    serve.add_argument("--seed", type=int, default=0, help="the run's random seed (default 0)")
    serve.add_argument("--rate", type=float, default=1.0,
                       help="simulated seconds per wall second (default 1: real time; 0: as "
                       "fast as it can)")
    serve.add_argument("--lockstep", action="store_true",
                       help="a bench-only mode (a real Nav2 robot does not wait): never step "
                       "past the time the supervisor's tick waits for (its heartbeat), so a "
                       "loaded machine slows the run without changing it")
    serve.add_argument("--lockstep-timeout", type=float, default=30.0, metavar="S",
                       help="in lockstep, wait at most S wall seconds a step for the heartbeat; "
                       "after three such silences the supervisor is gone and the robot runs on "
                       "alone (default 30)")
    serve.add_argument("--wait", type=float, default=0.0, metavar="S",
                       help="hold the clock at 0 until the supervisor's first decision, at most "
                       "S wall seconds (default 0: start at once)")
    serve.add_argument("--linger", type=float, default=2.0, metavar="S",
                       help="after the end keep the clock going S wall seconds (default 2)")
    serve.add_argument("--config", help="a vigia config whose [ros] tables name the topics")
    serve.add_argument("--json", action="store_true", help="print the final task report")


def run(args: argparse.Namespace) -> int:
    from vigia.bench.scenario import load_scenario
    from vigia.monitors.config import read_config
    from vigia.ros2.config import RosConfig
    from vigia.ros2.env import shutdown, start
    from vigia.ros2.robot import BenchRobot

    for name in ("rate", "wait", "linger", "lockstep_timeout"):
        if not getattr(args, name) >= 0:
            raise VigiaError(f"--{name.replace('_', '-')} must be a number >= 0, got "
                             f"{getattr(args, name)}")
    scenario = load_scenario(args.scenario)
    config = RosConfig.from_table(*read_config(args.config))
    context, node = start(getattr(args, "ros_args", []), name="bench_robot")
    try:
        robot = BenchRobot(scenario, args.seed, node, config, rate=args.rate,
                           lockstep=args.lockstep, lockstep_timeout=args.lockstep_timeout)
        report = robot.serve(wait=args.wait, linger=args.linger)
    except KeyboardInterrupt:
        return 130
    finally:
        shutdown(context, node)
    if args.json:
        print(json.dumps(report, allow_nan=False))
    else:
        print(f"{scenario.name}: {report['ending']} after {report['duration']} s")
    return 0
