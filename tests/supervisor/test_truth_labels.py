"""An adapter that knows the truth gets it recorded in every step record (the learning labels)."""

from __future__ import annotations

import json

from vigia.supervisor import JsonlTrace, SimulatedClock, Supervisor


def test_an_adapter_reporting_truth_labels_every_step_and_others_do_not(robot, corridor,
                                                                       tmp_path):
    clock, adapter = corridor(blocked=False, until=10.0)
    plain = Supervisor(robot, adapter, clock=clock).run()
    assert all(s.truth is None and "truth" not in s.as_json() for s in plain.steps)

    class Knowing(type(adapter)):
        def truth(self):
            return frozenset({"NNP"}) if self.clock.now() > 5.0 else frozenset()

    clock = SimulatedClock()
    knowing = Knowing(clock, adapter._script, until=10.0)
    path = tmp_path / "t.jsonl"
    result = Supervisor(robot, knowing, clock=clock, sinks=[JsonlTrace(path)]).run()
    steps = [json.loads(line) for line in path.read_text().splitlines()][1:-1]
    assert [s["truth"] for s in steps] == [sorted(s.truth) for s in result.steps]
    assert steps[0]["truth"] == [] and steps[-1]["truth"] == ["NNP"]
