"""``vigia run SCENARIO``: one supervised run on the 2D navigation bench, its trace and figure."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from vigia.errors import MemoryBudgetError, VigiaError
from vigia.model.factored import FactoredModel

if TYPE_CHECKING:
    from vigia.bench.scenario import Scenario
    from vigia.core.alpha import AlphaVectors
    from vigia.model import POMDP
    from vigia.supervisor import StepRecord

HELP = "run a bench scenario under the supervisor; write its trace and figure"


class DecisionPrinter:
    """A sink that prints each supervision step's decision as it is taken."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self._stream = stream

    @property
    def stream(self) -> TextIO:
        return self._stream or sys.stdout

    def begin(self, header: dict[str, object]) -> None:
        print("   t (s)  action  observed        -> next  why", file=self.stream)
        print(f"     0.0  start   -               -> {header['first_action']:<4}  "
              f"{header['reason']}", file=self.stream)

    def step(self, record: StepRecord) -> None:
        if record.action == "FP" and record.next_action == "FP" and record.observation == "none":
            return  # quiet nominal navigation
        note = f" [{record.outcome_note}]" if record.outcome_note else ""
        print(f"  {record.t_end:6.1f}  {record.action:<6}  {record.observation:<15} -> "
              f"{record.next_action:<4}  {record.reason}{note}", file=self.stream, flush=True)

    def end(self, summary: dict[str, object]) -> None:
        pass


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", nargs="?", help="a scenario name (see --list) or a .toml file")
    parser.add_argument("--list", action="store_true", help="list the scenarios and exit")
    parser.add_argument("--seed", type=int, default=0, help="the run's random seed (default 0)")
    parser.add_argument("--json", action="store_true",
                        help="print a JSON object (reached_goal, actions, duration, ...)")
    parser.add_argument("--out", type=Path, default=Path("runs"),
                        help="folder for the trace and the figure (default ./runs)")
    parser.add_argument("--bag", type=Path, metavar="DIR",
                        help="also record the run as a rosbag2 (MCAP) in the new folder DIR")
    parser.add_argument("--navigator", default="vigia",
                        help="who recovers: vigia (default), nav2 (Nav2's default tree), nav2+ "
                             "(the tree with vigia's other recoveries), round-robin")
    parser.add_argument("--decisor", help="vigia's decision strategy (default: the config's, MLS)")
    parser.add_argument("--policy", type=Path, metavar="FILE",
                        help="alpha vectors for --decisor POLICY (from vigia solve -o); without "
                             "it the model is solved here (HSVI, a few seconds)")
    parser.add_argument("--model", help="model file (default: the embedded robot model); a "
                        "factored one the flat path refuses runs on factored beliefs")


def run(args: argparse.Namespace) -> int:
    from vigia.bench.scenario import load_scenario, scenario_names

    if args.list:
        for name in scenario_names():
            scenario = load_scenario(name)
            print(f"{name:<30} {scenario.split:<10} {scenario.description}")
        return 0
    if args.scenario is None:
        raise VigiaError("name a scenario (vigia run --list shows them)")
    scenario = load_scenario(args.scenario)
    summary = supervise(scenario, seed=args.seed, out=args.out, bag=args.bag,
                        decisor=args.decisor, model=args.model, navigator=args.navigator,
                        policy=args.policy, printer=None if args.json else DecisionPrinter())
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    return 0


def supervise(scenario: Scenario, *, seed: int, out: Path, printer: DecisionPrinter | None,
              bag: Path | None = None, decisor: str | None = None, model: str | None = None,
              navigator: str = "vigia", policy: Path | None = None) -> dict[str, object]:
    """Run ``scenario`` under ``navigator``, write its trace and figure into ``out`` (and a bag
    into ``bag``); ``printer`` prints the decisions and the outcome. The run's summary."""
    from vigia.bench.navigators import check_navigator, make_navigator
    from vigia.bench.runner import run_scenario
    from vigia.formats import load_factored, load_model
    from vigia.plots.bench import plot_run
    from vigia.supervisor import JsonlTrace

    check_navigator(navigator, decisor)  # a bad name before any work
    factored = load_factored(model)
    try:
        pomdp: POMDP | FactoredModel = load_model(model)
    except MemoryBudgetError:
        if factored is None:
            raise
        pomdp = factored  # past the flat path: the factored belief (docs/factored.md)
    if isinstance(pomdp, FactoredModel):
        from vigia.belief.factored import FactoredFilter
        from vigia.decision.factored import make_factored_decisor

        chosen = make_factored_decisor(decisor, FactoredFilter(pomdp)) if decisor else None
    elif decisor is not None:
        chosen = make_navigator(navigator, pomdp, decisor=decisor,
                                alpha=_alpha(pomdp, policy) if decisor == "POLICY" else None)
    else:
        chosen = None
    stem = out / f"{scenario.name}-seed{seed}"
    sinks: list[object] = [JsonlTrace(stem.with_suffix(".jsonl"))]
    if bag is not None:
        from vigia.ros import BagRecorder

        sinks.append(BagRecorder(bag))
    if printer is not None:
        sinks.append(printer)
    result = run_scenario(scenario, pomdp, seed=seed, decisor=chosen, navigator=navigator,
                          sinks=sinks)
    figure = plot_run(result, stem.with_suffix(".png"))
    summary = {**result.summary(), "trace": str(stem.with_suffix(".jsonl")),
               "figure": str(figure)}
    if bag is not None:
        summary["bag"] = str(bag)
    if printer is not None:
        tasks = ", ".join(f"{r.place}: {r.ended}" for r in result.world.nav.results)
        print(f"{scenario.name}: {result.ending} after {result.duration:.1f} s "
              f"({tasks or 'no task ended'}); recoveries: {' '.join(result.recoveries) or 'none'}")
        print(f"trace {summary['trace']}, figure {figure}"
              + (f", bag {bag}" if bag is not None else ""))
    return summary


def _alpha(model: POMDP, policy: Path | None) -> AlphaVectors:
    """POLICY's alpha vectors: read from ``policy``, or solved here by HSVI."""
    if policy is not None:
        from vigia.formats.alpha import read_alpha

        return read_alpha(policy)
    from vigia.sim.evaluation import POLICY_SECONDS
    from vigia.solvers import solve

    return solve(model, "hsvi", time_limit=POLICY_SECONDS).alpha
