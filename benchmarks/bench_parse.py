"""Speed and memory of the .POMDP reader and writer on the largest public files.

For each file: the baseline (read the bytes, decode, split into whitespace tokens: the least any
reader must do), then ``read_pomdp`` (best of three, wall and CPU seconds, and its ratio to the
baseline measured in the same process), ``vigia check``'s work (read and consistency check), the
peak of traced memory while reading (tracemalloc, a separate run), ``dump_pomdp``, and reading
the written text back ("reread"). The goal:
the whole ``vigia check RockSample_7_8.pomdp`` command (19 MB, 12,545 states) under 3 s; SARSOP
takes 7.1 s to load the file.
The machine's two cores are shared: the CPU seconds are the steadier number.

    .venv/bin/python benchmarks/bench_parse.py
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

from vigia.formats.cassandra import dump_pomdp, parse_pomdp, read_pomdp
from vigia.model import consistency_problems

CORPUS = Path(os.environ.get("VIGIA_SHARED", Path(__file__).resolve().parents[2] / "shared"),
              "pomdp")
FILES = ("RockSample_7_8.pomdp", "tag-avoid.pomdp", "aloha.30.pomdp", "RockSample_5_5.pomdp",
         "hallway2.pomdp")
GOAL_FILE, GOAL_SECONDS = "RockSample_7_8.pomdp", 3.0


def timed(job: Callable[[], object], repeat: int = 3) -> tuple[float, float]:
    """Best wall and best CPU seconds of ``repeat`` runs of ``job``."""
    walls, cpus = [], []
    for _ in range(repeat):
        wall, cpu = time.perf_counter(), time.process_time()
        job()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return min(walls), min(cpus)


def baseline(path: Path) -> int:
    return len(path.read_bytes().decode("utf-8").split())


def check(path: Path) -> list[str]:
    return consistency_problems(read_pomdp(path))


def peak_megabytes(path: Path) -> float:
    tracemalloc.start()
    read_pomdp(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 1e6


def main() -> None:
    header = (f"{'file':22s} {'MB':>6s} {'states':>7s} {'base s':>7s} {'read s':>7s} "
              f"{'ratio':>6s} {'read cpu':>8s} {'check s':>7s} {'peak MB':>8s} {'dump s':>7s} "
              f"{'reread s':>8s}")
    print(header)
    print("-" * len(header))
    for name in FILES:
        path = CORPUS / name
        base, _ = timed(lambda: baseline(path))  # noqa: B023 (called at once)
        read, read_cpu = timed(lambda: read_pomdp(path))  # noqa: B023
        checked, _ = timed(lambda: check(path))  # noqa: B023
        model = read_pomdp(path)
        dump, _ = timed(lambda: dump_pomdp(model), repeat=1)  # noqa: B023
        text = dump_pomdp(model)
        reread, _ = timed(lambda: parse_pomdp(text), repeat=1)  # noqa: B023
        print(f"{name:22s} {path.stat().st_size / 1e6:6.2f} {model.num_states:7d} {base:7.3f} "
              f"{read:7.3f} {read / base:6.2f} {read_cpu:8.3f} {checked:7.3f} "
              f"{peak_megabytes(path):8.1f} {dump:7.3f} {reread:8.3f}")
    command = [str(Path(sys.executable).with_name("vigia")), "check", str(CORPUS / GOAL_FILE)]
    walls = []
    for _ in range(3):
        wall = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        walls.append(time.perf_counter() - wall)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (children.ru_utime + children.ru_stime) / 3
    verdict = "met" if min(walls) < GOAL_SECONDS else "MISSED"
    print(f"goal: `vigia check {GOAL_FILE}` (the whole command, Python's start and vigia's "
          f"imports included): best {min(walls):.2f} s wall, {cpu:.2f} s CPU on average "
          f"(target < {GOAL_SECONDS:g} s): {verdict}")


if __name__ == "__main__":
    main()
