"""The navigation bench: every navigator on every scenario, the same seeds, the table in the docs.

    .venv/bin/python benchmarks/bench_nav.py [--seeds 30] [--from 0] [--workers 2]
        [--split evaluation] [--navigators vigia-MLS nav2 ...] [--results runs/bench-nav.jsonl]
        [--doc docs/bench.md] [SCENARIO ...]

Each scenario runs with seeds K..N-1 (``--from K``, default 0) under each navigator
(vigia.bench.report.NAVIGATORS) on ``--workers`` joblib processes, a progress bar on stderr. The
table (vigia.bench.report.table: success with a 95% Wilson interval, median time to goal,
``[expect]`` clauses, recoveries, false alarms on nominal runs, wins and losses per navigator pair
with exact p) is printed and written into ``--doc`` between the ``bench:begin`` and ``bench:end``
markers. Every run's outcome is also written to ``--results`` (JSON lines) as it ends, the runs
handed out seed by seed; ``--merge FILE ...`` builds the table from such files (and this run's;
``--seeds 0`` runs nothing), so a table can be put together from runs made at different times or
cut short. vigia-POLICY acts by alpha vectors solved once here (``--policy-seconds``) or read
(``--policy``), the same for every worker.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from doctable import write_between
from tqdm import tqdm

from vigia.bench.report import NAVIGATORS, Outcome, is_nominal, read_outcomes, run_all, table
from vigia.bench.scenario import SPLITS, load_scenario, scenario_names

BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30, help="seeds up to N-1 (default 30)")
    parser.add_argument("--from", dest="first", type=int, default=0, metavar="K",
                        help="the first seed (default 0): runs to add to --merge files")
    parser.add_argument("--workers", type=int, default=2, help="joblib worker processes")
    parser.add_argument("--navigators", nargs="+", default=list(NAVIGATORS), metavar="NAV")
    parser.add_argument("--split", choices=SPLITS, help="only this split's scenarios")
    parser.add_argument("--policy", type=Path, help="alpha vectors for vigia-POLICY")
    parser.add_argument("--policy-seconds", type=float, default=30.0,
                        help="time to solve vigia-POLICY's alpha vectors (default 30)")
    parser.add_argument("--results", type=Path, default=Path("runs/bench-nav.jsonl"))
    parser.add_argument("--merge", type=Path, nargs="*", default=[],
                        help="earlier --results files to put into the table")
    parser.add_argument("--doc", type=Path, default=Path("docs/bench.md"))
    parser.add_argument("--no-doc", action="store_true", help="print only")
    parser.add_argument("scenarios", nargs="*", help="default: all (of --split)")
    args = parser.parse_args()
    if args.first < 0:
        parser.error(f"--from is the first seed, 0 or more; got {args.first}")
    names = args.scenarios or scenario_names(args.split)
    alpha = None
    if "vigia-POLICY" in args.navigators and args.seeds > args.first:
        alpha = _policy(args.policy, args.policy_seconds)
    wall = time.perf_counter()
    seeds = range(args.first, args.seeds)
    bar = tqdm(total=len(names) * len(seeds) * len(args.navigators), desc="bench runs",
               file=sys.stderr)

    def progress(done: int, total: int) -> None:
        bar.update(done - bar.n)

    args.results.parent.mkdir(parents=True, exist_ok=True)
    with args.results.open("w", encoding="utf-8") as results:  # each run as it ends

        def keep(outcome: Outcome) -> None:
            results.write(json.dumps(dataclasses.asdict(outcome)) + "\n")
            results.flush()

        outcomes = run_all(args.navigators, names, seeds, workers=args.workers,
                           alpha=alpha, progress=progress, sink=keep)
    bar.close()
    wall = time.perf_counter() - wall
    merged = {(o.navigator, o.scenario, o.seed): o
              for path in args.merge for o in read_outcomes(path)}
    merged.update({(o.navigator, o.scenario, o.seed): o for o in outcomes})
    every = list(merged.values())
    scenarios = {o.scenario: load_scenario(o.scenario) for o in every}
    text = table(every, {n: s.split for n, s in scenarios.items()},
                 {n: is_nominal(s) for n, s in scenarios.items()})
    counts = sorted({len({o.seed for o in every if o.scenario == s and o.navigator == n})
                    for s in scenarios for n in {o.navigator for o in every}} - {0})
    footer = (f"\n\nSeeds per scenario and navigator: {', '.join(map(str, counts))}; "
              f"{len(every)} runs, {sum(o.cpu for o in every):.0f} s of CPU"
              + (f"; this invocation {len(outcomes)} runs in {wall:.0f} s wall clock on "
                 f"{args.workers} workers." if outcomes else "."))
    print(text + footer)
    if not args.no_doc and args.doc.is_file():
        write_between(args.doc, BEGIN, END, text + footer)
        print(f"table written into {args.doc}", file=sys.stderr)
    return 0


def _policy(path: Path | None, seconds: float) -> object:
    """vigia-POLICY's alpha vectors: read from ``path``, or solved once for ``seconds``."""
    from vigia.formats.embedded import robot_model

    if path is not None:
        from vigia.formats.alpha import read_alpha

        return read_alpha(path)
    from vigia.solvers.pointbased import solve

    print(f"solving vigia-POLICY's alpha vectors ({seconds:g} s)", file=sys.stderr)
    return solve(robot_model(), time_limit=seconds).alpha


if __name__ == "__main__":
    sys.exit(main())
