"""``vigia replay BAG``: the monitors and the supervisor over a recorded ROS 2 run, offline."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

if TYPE_CHECKING:
    from vigia.supervisor import StepRecord

HELP = "supervise a rosbag2 recording offline: where the monitors fire, what vigia would do"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="a rosbag2 folder (MCAP or sqlite3), or its file")
    parser.add_argument("--json", action="store_true",
                        help="print a JSON object (actions, recommendations, symptoms, ...)")
    parser.add_argument("--out", type=Path, default=Path("runs"),
                        help="folder for the trace and the figure (default ./runs)")
    parser.add_argument("--odom", default="/odom", help="odometry topic (default /odom)")
    parser.add_argument("--cmd-vel", default="/cmd_vel", help="command topic (default /cmd_vel)")
    parser.add_argument("--plan", default="/plan", help="plan topic (default /plan)")
    parser.add_argument("--goal", default="/goal_pose", help="goal topic (default /goal_pose)")
    parser.add_argument("--pose", default="/amcl_pose",
                        help="map-frame pose estimate topic, used where present (default "
                             "/amcl_pose)")
    parser.add_argument("--time", choices=("header", "log"), default="header",
                        help="time samples by their header stamps (default) or the bag's log "
                             "times")
    parser.add_argument("--config", type=Path,
                        help="monitor and supervisor config (TOML; default: the recorded "
                             "run's when vigia recorded the bag, else vigia's)")
    parser.add_argument("--decisor", help="decision strategy (default: the config's, MLS)")
    parser.add_argument("--model", help="model file (default: the embedded robot model)")


class Progress:
    """A sink that shows the replay's progress through the recording on stderr (on a terminal)."""

    def __init__(self, seconds: float) -> None:
        self.bar = tqdm(total=round(seconds, 1), unit="s", desc="replaying", disable=None,
                        leave=False)
        self.t0 = 0.0

    def begin(self, header: dict[str, object]) -> None:
        self.t0 = float(header["t_start"])  # type: ignore[arg-type]

    def step(self, record: StepRecord) -> None:
        self.bar.n = round(record.t_end - self.t0, 1)
        self.bar.refresh()

    def end(self, summary: dict[str, object]) -> None:
        self.bar.close()


def run(args: argparse.Namespace) -> int:
    from vigia.cli.run import DecisionPrinter
    from vigia.formats import load_model
    from vigia.monitors import build_monitors, read_config
    from vigia.plots.replay import plot_replay
    from vigia.ros import Topics, read_bag, recorded_setup, replay
    from vigia.supervisor import FOLLOW_PATH, JsonlTrace, StopReason, SupervisorConfig

    recording = read_bag(args.bag, topics=Topics(args.odom, args.cmd_vel, args.plan, args.goal,
                                                    args.pose),
                         time=args.time)
    if args.config is None:
        config, monitors = recorded_setup(recording)
    else:
        table, source = read_config(args.config)
        config, monitors = SupervisorConfig.from_table(table, source), build_monitors(table, source)
    if args.decisor:
        config = dataclasses.replace(config, decisor=args.decisor)
    name = args.bag.name.removesuffix(".mcap").removesuffix(".db3")
    stem = args.out / f"replay-{name}"
    times = [s.t for s in recording.samples]
    sinks: list[object] = [JsonlTrace(stem.with_suffix(".jsonl")),
                           Progress(max(times) - min(times))]
    if not args.json:
        for warning in recording.warnings:
            print(f"warning: {warning}")
        sinks.append(DecisionPrinter(sys.stdout))
    result, adapter = replay(recording, load_model(args.model), config=config,
                             monitors=monitors, sinks=sinks)  # type: ignore[arg-type]
    figure = plot_replay(result, stem.with_suffix(".png"), f"{name}: {len(result.steps)} steps, "
                                                           f"{result.duration:.0f} s")
    summary = {
        "bag": str(args.bag),
        "actions": result.actions,
        "recommendations": [{"t": round(t, 4), "action": a} for t, a in adapter.commands
                            if a != FOLLOW_PATH],
        "symptoms": [y.as_json() for s in result.steps for y in s.symptoms],
        "observations": [s.observation for s in result.steps],
        "steps": len(result.steps),
        "duration": round(result.duration, 4),
        "stop": result.reason.value,
        "replayed_outcomes": recording.run is not None,
        "samples": len(recording.samples),
        "ignored_samples": result.ignored,
        "topics": recording.counts,
        "skipped_topics": recording.skipped,
        "warnings": list(recording.warnings),
        "trace": str(stem.with_suffix(".jsonl")),
        "figure": str(figure),
    }
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        recs = " ".join(r["action"] for r in summary["recommendations"]) or "none"  # type: ignore[index, union-attr]
        print(f"{name}: {len(recording.samples)} samples, {result.duration:.1f} s, "
              f"{len(summary['symptoms'])} symptoms; recommended: {recs}")  # type: ignore[arg-type]
        print(f"trace {summary['trace']}, figure {figure}")
    return 1 if result.reason is StopReason.ADAPTER_ERROR else 0
