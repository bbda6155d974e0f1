"""A bench run recorded as a bag and replayed gives the live run's symptoms and decisions."""

from __future__ import annotations

import dataclasses

from vigia.bench.runner import run_scenario
from vigia.bench.scenario import load_scenario
from vigia.formats.embedded import robot_model
from vigia.ros import BagRecorder, read_bag, replay


def test_a_degraded_motor_run_replays_from_its_bag(tmp_path):
    model = robot_model()
    # the first 60 s hold the fault and the call for help, and keep the test short (the
    # blocked corridor, used before issue 10, is now the stack's own business: no recovery)
    scenario = dataclasses.replace(load_scenario("degraded-motor"), time_limit=60.0)
    live = run_scenario(scenario, model, seed=0, sinks=[BagRecorder(tmp_path / "bench")]).result
    assert [a for a in dict.fromkeys(live.actions) if a != "FP"] == ["SH"]
    again, _ = replay(read_bag(tmp_path / "bench"), model)
    fields = ("action", "ended_by", "outcome", "observation", "next_action", "reason")
    assert [[getattr(s, f) for f in fields] for s in again.steps] == \
        [[getattr(s, f) for f in fields] for s in live.steps]
    assert [[(y.monitor, round(y.t, 6), y.why) for y in s.symptoms] for s in again.steps] == \
        [[(y.monitor, round(y.t, 6), y.why) for y in s.symptoms] for s in live.steps]
