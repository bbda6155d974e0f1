"""The sweep on every backend and worker count: wall time, speed-up, and the same table.

Runs the shipped ``sensitivity`` sweep (every number of the robot model scaled by 0.8 and 1.25,
one at a time, both scripted runs of the paper replayed; the table says how many runs) on local
processes (joblib), a Dask cluster and a Ray cluster started on this machine, with 1 and 2
workers. The speed-up is against the local backend with one worker (in-process, no pickling),
measured in the same run; the cluster rows include starting and stopping the cluster. Every row
must give the same table as the first. Prints a table and writes it into docs/sweep.md.

    .venv/bin/python benchmarks/bench_sweep.py [--workers 1,2] [--no-doc]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from doctable import write_between

from vigia.cli.sweep import sweep_path
from vigia.sweep import read_spec, sweep, tasks_of

DOC = Path(__file__).resolve().parents[1] / "docs" / "sweep.md"
BEGIN, END = "<!-- bench_sweep: begin -->", "<!-- bench_sweep: end -->"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--backends", default="local,dask,ray")
    parser.add_argument("--no-doc", action="store_true")
    args = parser.parse_args()
    spec = read_spec(sweep_path("sensitivity"))
    runs = len(tasks_of(spec))
    rows, reference, base = [], None, None
    for backend in args.backends.split(","):
        for workers in map(int, args.workers.split(",")):
            began = time.perf_counter()
            found = sweep(spec, backend=backend, workers=workers)
            seconds = time.perf_counter() - began
            table = found.table()
            reference = reference or table
            base = base or seconds
            rows.append((backend, workers, seconds, base / seconds, table == reference))
            print(f"{backend} x{workers}: {seconds:.1f} s", file=sys.stderr, flush=True)
    load = os.getloadavg()[0]
    lines = [f"`vigia sweep sensitivity`: {runs} runs; {os.cpu_count()} cores, load average "
             f"{load:.1f} when it ended (wall seconds, cluster start and stop included)", "",
             "| backend | workers | wall s | speed-up | same table |", "|---|---:|---:|---:|---|"]
    lines += [f"| {b} | {w} | {s:.1f} | {x:.2f} | {'yes' if same else 'NO'} |"
              for b, w, s, x, same in rows]
    text = "\n".join(lines)
    print(text)
    if not args.no_doc and DOC.is_file():
        write_between(DOC, BEGIN, END, text)
    return 0 if all(r[4] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
