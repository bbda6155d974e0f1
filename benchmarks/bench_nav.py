"""The navigation bench: vigia's supervisor against a Nav2-style navigator, on every scenario.

    .venv/bin/python benchmarks/bench_nav.py [--seeds 20] [--jobs 2] [--doc docs/bench.md]

Each scenario runs with seeds 0..N-1 under vigia (the embedded model, MLS, the scenario's
monitors) and under Nav2's default tree (navigator nav2) on the same bench and seeds. The
table gives the success rate (every task truly reached), the mean time to goal of the successful
runs (simulated seconds), how often vigia's run ended as the scenario expects (``[expect]``) and
the most common sequence of recoveries. It is printed and written into ``--doc`` between the
``bench:begin`` and ``bench:end`` markers.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from collections import Counter
from pathlib import Path

from tqdm import tqdm

from vigia.bench.runner import run_scenario
from vigia.bench.scenario import load_scenario, scenario_names
from vigia.model.robot import robot_model

BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"


def one(task: tuple[str, str, int]) -> tuple[str, str, int, bool, float, str, bool, float]:
    """Run one (navigator, scenario, seed); what the table needs, and the CPU seconds."""
    navigator, name, seed = task
    scenario = load_scenario(name)
    start = time.process_time()
    run = run_scenario(scenario, robot_model(), seed=seed, navigator=navigator)
    recoveries = run.recoveries
    expected = navigator == "vigia" and _as_expected(scenario, run.ending, recoveries)
    return (navigator, name, seed, run.reached_goal, run.duration, " ".join(recoveries) or "-",
            expected, time.process_time() - start)


def _as_expected(scenario, ending: str, recoveries: list[str]) -> bool:  # type: ignore[no-untyped-def]
    """The run ended as ``[expect]`` says and took its actions in that order."""
    taken = iter(recoveries)
    return ending == scenario.expect.ends and all(a in taken for a in scenario.expect.actions)


def table(results: list[tuple]) -> str:
    rows = ["| scenario | vigia success | vigia time to goal (s) | as expected | vigia recoveries "
            "(most common) | Nav2 success | Nav2 time to goal (s) | Nav2 recoveries "
            "(most common) |", "|---|---|---|---|---|---|---|---|"]
    for name in sorted({r[1] for r in results}):
        cells = [name]
        for navigator in ("vigia", "nav2"):
            mine = [r for r in results if r[0] == navigator and r[1] == name]
            reached = [r[4] for r in mine if r[3]]
            cells.append(f"{len(reached)}/{len(mine)}")
            cells.append(f"{sum(reached) / len(reached):.0f}" if reached else "-")
            if navigator == "vigia":
                cells.append(f"{sum(r[6] for r in mine)}/{len(mine)}")
            sequence, count = Counter(r[5] for r in mine).most_common(1)[0]
            cells.append(f"{sequence} ({count})")
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--doc", type=Path, default=Path("docs/bench.md"))
    parser.add_argument("scenarios", nargs="*", help="default: all")
    args = parser.parse_args()
    names = args.scenarios or scenario_names()
    tasks = [(nav, name, seed) for name in names for seed in range(args.seeds)
             for nav in ("vigia", "nav2")]
    wall = time.perf_counter()
    with multiprocessing.Pool(args.jobs) as pool:
        results = list(tqdm(pool.imap_unordered(one, tasks), total=len(tasks), file=sys.stderr,
                            desc="bench runs"))
    wall = time.perf_counter() - wall
    cpu = sum(r[7] for r in results)
    text = table(results)
    footer = (f"\n\n{args.seeds} seeds per scenario and navigator, {len(results)} runs; "
              f"{cpu:.0f} s of CPU, {wall:.0f} s wall clock with {args.jobs} processes.")
    print(text + footer)
    if args.doc.is_file():
        doc = args.doc.read_text(encoding="utf-8")
        if BEGIN in doc and END in doc:
            head, rest = doc.split(BEGIN, 1)
            args.doc.write_text(f"{head}{BEGIN}\n{text}{footer}\n{END}{rest.split(END, 1)[1]}",
                                encoding="utf-8")
            print(f"table written into {args.doc}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
