"""How fast the supervisor runs against the time it supervises.

A scripted robot drives a corridor, is held by a blockage and wiggles in front of it, for
``SECONDS`` simulated seconds at vigia's 10 Hz tick. The table gives the wall time of the loop
with nothing to do (no monitors; the baseline), with the five default monitors, with the monitors
and the JSON trace, and with the bag recorder too; then reading the bag back and replaying it.
"x real time" is simulated seconds per wall second: far above 1, a live robot spends almost none
of its tick in vigia.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from vigia.formats.embedded import robot_model
from vigia.monitors import load_monitors
from vigia.ros import BagRecorder, read_bag, replay
from vigia.supervisor import (
    ActionOutcome,
    FakeAdapter,
    JsonlTrace,
    SimulatedClock,
    Supervisor,
    Telemetry,
)

SECONDS = 600.0


def telemetry() -> list[Telemetry]:
    path, goal = np.array([[0.0, 0.0], [200.0, 0.0]]), (200.0, 0.0)
    out = []
    for k in range(round(SECONDS * 10) + 1):
        t = k / 10
        x = min(40.0, 0.3 * t)
        y = 0.3 * math.sin(t) if x >= 40.0 else 0.0
        out.append(Telemetry(t, x, y, 0.0, 0.3, 0.0, 0.3, 0.0, path, goal))
    return out


def timed(model, samples, monitors, sinks):  # type: ignore[no-untyped-def]
    clock = SimulatedClock()
    adapter = FakeAdapter(clock, samples, outcomes={"GO": [(3.0, ActionOutcome())]})
    start = time.perf_counter()
    result = Supervisor(model, adapter, clock=clock, monitors=monitors, sinks=sinks).run()
    return time.perf_counter() - start, result


def main() -> None:
    model = robot_model()
    samples = telemetry()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base, _ = timed(model, samples, [], [])
        rows.append(("loop, no monitors (baseline)", base))
        rows.append(("loop + 5 monitors", timed(model, samples, load_monitors(), [])[0]))
        rows.append(("loop + monitors + JSON trace",
                     timed(model, samples, load_monitors(), [JsonlTrace(Path(tmp, "t.jsonl"))])[0]))
        wall, live = timed(model, samples, load_monitors(), [BagRecorder(Path(tmp, "bag"))])
        rows.append(("loop + monitors + bag recorder (MCAP)", wall))
        start = time.perf_counter()
        recording = read_bag(Path(tmp, "bag"))
        rows.append((f"read the bag ({sum(recording.counts.values())} messages)",
                     time.perf_counter() - start))
        start = time.perf_counter()
        again, _ = replay(recording, model)
        rows.append(("replay the recording", time.perf_counter() - start))
        assert again.actions == live.actions
    print(f"{SECONDS:g} simulated seconds, {len(samples)} samples, {len(live.steps)} steps "
          f"(recoveries: {' '.join(a for a in live.actions if a != 'FP') or 'none'})")
    print(f"{'what':<44} {'wall s':>8} {'x baseline':>11} {'x real time':>12}")
    for name, seconds in rows:
        print(f"{name:<44} {seconds:8.3f} {seconds / base:11.2f} {SECONDS / seconds:12.0f}")


if __name__ == "__main__":
    main()
