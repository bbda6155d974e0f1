"""``vigia demo``: a scene of the paper's end to end, a glass panel across the robot's path.

(It was the blocked corridor; since issue 10 the navigation stack replans round what its lidar
sees by itself, so the supervisor has nothing to do there. The glass its lidar cannot see is
still the supervisor's.)"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "the invisible-obstacle scene of the paper on the bench, decisions printed as they happen"
SCENARIO = "invisible-obstacle"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, help="the run's random seed (default 0)")
    parser.add_argument("--out", type=Path, default=Path("runs/demo"),
                        help="folder for the trace and the figure (default ./runs/demo)")


def run(args: argparse.Namespace) -> int:
    from vigia.bench.scenario import load_scenario
    from vigia.cli.run import DecisionPrinter, supervise

    scenario = load_scenario(SCENARIO)
    print(f"{scenario.name}: {scenario.description}")
    print("the supervisor's decisions (steps of quiet navigation left out):")
    supervise(scenario, seed=args.seed, out=args.out, printer=DecisionPrinter())
    return 0
