"""``vigia supervise --ros``: the supervisor as a ROS 2 node beside a robot running Nav2."""

from __future__ import annotations

import argparse
import json

from vigia.errors import VigiaError

HELP = "supervise a live ROS 2 robot running Nav2 (needs vigia[ros2]); docs/ros.md"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--ros", action="store_true", required=True,
                        help="over ROS 2 (the robot's topics, services and clock)")
    parser.add_argument("--config", help="a vigia config: [monitors], [supervisor] and the "
                        "[ros] names, QoS and time limits (default: vigia's, Nav2's names)")
    parser.add_argument("--model", help="model file (default: the embedded robot model)")
    parser.add_argument("--decisor", help="decision strategy (default: the config's, MLS)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="stop after S seconds of robot time (default: until stopped, or "
                        "until every task ended where the robot reports its tasks)")
    parser.add_argument("--trace", metavar="FILE",
                        help="the JSON-lines trace (default runs/live-DATE-TIME.jsonl)")
    parser.add_argument("--figure", metavar="PNG", help="draw the run (path, symptoms, "
                        "recoveries, belief) into PNG at the end")
    parser.add_argument("--json", action="store_true",
                        help="at the end print a JSON object (reached_goal, actions, "
                        "recoveries, tasks, stop_reason, ...)")
    parser.epilog = ("ROS arguments go last: --ros-args -r /odom:=/robot/odom "
                     "-p use_sim_time:=true")


def run(args: argparse.Namespace) -> int:
    from vigia.cli.run import DecisionPrinter
    from vigia.ros2.node import supervise_live

    if args.duration is not None and not args.duration > 0:
        raise VigiaError(f"--duration must be a positive number of seconds, got {args.duration}")
    summary = supervise_live(ros_args=getattr(args, "ros_args", []), config_path=args.config,
                             model=args.model, decisor=args.decisor, duration=args.duration,
                             trace=args.trace, figure=args.figure,
                             printer=None if args.json else DecisionPrinter())
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(f"stopped: {summary['stop_reason']} ({summary['message']}); recoveries: "
              f"{' '.join(summary['recoveries']) or 'none'}; trace {summary['trace']}")  # type: ignore[arg-type]
    return 0 if summary["stop_reason"] in ("finished", "time_limit") else 1
