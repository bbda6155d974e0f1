"""The bench's speed: CPU seconds per run, and a fingerprint of each run to show the result stays.

    .venv/bin/python benchmarks/bench_speed.py [--seeds 0 1] [--navigators vigia nav2]
        [SCENARIO ...]
    .venv/bin/python benchmarks/bench_speed.py --record before.jsonl [...]
    .venv/bin/python benchmarks/bench_speed.py --compare before.jsonl [SCENARIO ...]

Every (scenario, navigator, seed) runs as the table's runs do (:func:`vigia.bench.runner.
run_scenario` on the embedded robot model), timed with ``time.process_time`` (CPU seconds; one
untimed warm-up run first, so imports and numba's cache loads are in no row). A run's fingerprint
is its JSON outcome (``BenchRun.summary``) and a SHA-256 of every step's true pose, estimate,
telemetry sample and plan (``repr`` of the floats, so one changed bit shows).

By default each run goes twice in this process, with IR-SIM's own step (``Simulation.reference``:
every object stepped, status-checked and contact-checked, the scan through shapely) and with the
bench's, and the table gives both CPU times and whether the fingerprints are identical (exit
status 1 if any differs). That ratio is the simulation's alone; ``--record`` (one JSON line per
run) on a checkout from before a change and ``--compare`` on this one measure every change, in
two processes one after the other (read that ratio with the load, ``uptime``, in mind).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from pathlib import Path

from vigia.bench.runner import run_scenario
from vigia.bench.scenario import load_scenario, scenario_names
from vigia.bench.simulation import Simulation
from vigia.core.telemetry import NUMERIC_FIELDS
from vigia.formats.embedded import robot_model


def fingerprint(run: object) -> dict[str, object]:
    """The run's JSON outcome and a digest of everything it saw, step by step."""
    world = run.world  # type: ignore[attr-defined]
    digest = hashlib.sha256()
    for t, truth, estimate in zip(world.log.t, world.log.truth, world.log.estimate, strict=True):
        digest.update(repr((t, truth.tolist(), estimate.tolist())).encode())
    for step in run.result.steps:  # type: ignore[attr-defined]
        digest.update(repr((step.t_start, step.t_end, step.action, step.command,
                            step.observation, step.next_action)).encode())
        for sample in step.samples:
            digest.update(repr([getattr(sample, n) for n in NUMERIC_FIELDS]).encode())
            if sample.path is not None:
                digest.update(sample.path.tobytes())
    return {**run.summary(), "digest": digest.hexdigest()}  # type: ignore[attr-defined]


def timed(scenario: str, navigator: str, seed: int, model: object, *, reference: bool
          ) -> dict[str, object]:
    """One run (``reference``: IR-SIM's own step, see ``Simulation.reference``): its CPU
    seconds and fingerprint."""
    Simulation.reference = reference
    try:
        loaded = load_scenario(scenario)
        began = time.process_time()
        run = run_scenario(loaded, model, seed=seed, navigator=navigator)  # type: ignore[arg-type]
        cpu = time.process_time() - began
    finally:
        Simulation.reference = False
    return {"scenario": scenario, "navigator": navigator, "seed": seed, "cpu": cpu,
            **fingerprint(run)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--record", type=Path, help="write each run's CPU time and fingerprint")
    mode.add_argument("--compare", type=Path, help="rerun a --record file's runs and compare")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--navigators", nargs="+", default=["vigia", "nav2"])
    parser.add_argument("scenarios", nargs="*", help="default: every embedded scenario")
    args = parser.parse_args()
    recorded: dict[tuple[str, str, int], dict[str, object]] = {}
    names = args.scenarios or scenario_names()
    runs = [(s, n, seed) for s in names for n in args.navigators for seed in args.seeds]
    if args.compare:
        for line in args.compare.read_text(encoding="utf-8").splitlines():
            row = json.loads(line)
            recorded[row["scenario"], row["navigator"], row["seed"]] = row
        runs = [r for r in recorded if not args.scenarios or r[0] in args.scenarios]
    model = robot_model()
    run_scenario(load_scenario("nominal"), model, seed=0)  # warm-up: imports, numba caches
    out = args.record.open("w", encoding="utf-8") if args.record else None
    before = "recorded" if args.compare else "IR-SIM's step"
    print(f"load average before: {os.getloadavg()[0]:.1f}", file=sys.stderr)
    print(f"| scenario | navigator | seed | simulated s | CPU s, {before} | CPU s, now | ratio | "
          "identical |\n|---|---|---|---|---|---|---|---|")
    differ = 0
    total_before = total_now = 0.0
    for scenario, navigator, seed in runs:
        row = timed(scenario, navigator, seed, model, reference=False)
        if out is not None:
            out.write(json.dumps(row) + "\n")
            out.flush()
            print(f"| {scenario} | {navigator} | {seed} | {row['duration']} | - | "
                  f"{row['cpu']:.2f} | - | - |", flush=True)
            continue
        old = recorded.get((scenario, navigator, seed)) or timed(
            scenario, navigator, seed, model, reference=True)
        same = {k: v for k, v in old.items() if k != "cpu"} == {
            k: v for k, v in row.items() if k != "cpu"}
        differ += not same
        cpu_old, cpu = float(old["cpu"]), float(row["cpu"])  # type: ignore[arg-type]
        total_before += cpu_old
        total_now += cpu
        print(f"| {scenario} | {navigator} | {seed} | {row['duration']} | {cpu_old:.2f} | "
              f"{cpu:.2f} | {cpu_old / cpu:.1f}x | {'yes' if same else 'NO'} |", flush=True)
    if out is None:
        print(f"| all | | | | {total_before:.1f} | {total_now:.1f} | "
              f"{total_before / max(total_now, 1e-9):.1f}x | {len(runs) - differ}/{len(runs)} |")
    print(f"load average after: {os.getloadavg()[0]:.1f}", file=sys.stderr)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
