"""Learning from bags: a recorded run gives the same steps and labels as its trace; a foreign
bag is read as FP throughout."""

from __future__ import annotations

import numpy as np

from vigia.learn.data import read_runs
from vigia.model.robot import robot_factored
from vigia.ros import BagRecorder
from vigia.supervisor import ActionOutcome, FakeAdapter, JsonlTrace, SimulatedClock, Supervisor

OUTCOMES = {"GO": [(3.0, ActionOutcome(note="no opening"))],
            "NP": [(2.0, ActionOutcome(frozenset({"ALT"}), "a route via the next corridor"))]}


class Knowing(FakeAdapter):
    """The scripted corridor, which knows its path is blocked after 4 s."""

    def truth(self) -> frozenset[str]:
        return frozenset({"NNP"}) if self.clock.now() > 4.0 else frozenset()


def test_a_recorded_bag_learns_as_its_trace_and_a_foreign_one_as_fp(tmp_path,
                                                                  corridor_telemetry,
                                                                  write_bag):
    model = robot_factored()
    clock = SimulatedClock()
    adapter = Knowing(clock, corridor_telemetry(40.0), outcomes=OUTCOMES)
    sinks = [BagRecorder(tmp_path / "run"), JsonlTrace(tmp_path / "run.jsonl")]
    live = Supervisor(model.compile(), adapter, clock=clock, sinks=sinks).run()
    assert {"GO", "NP"} <= set(live.actions)
    from_bag = read_runs(model, [tmp_path / "run"])
    from_trace = read_runs(model, [tmp_path / "run.jsonl"])
    for field in ("actions", "observations", "label_of", "masks"):
        np.testing.assert_array_equal(getattr(from_bag, field), getattr(from_trace, field))
    assert from_bag.labeled == len(live.steps)

    foreign = read_runs(model, [write_bag(tmp_path / "foreign", corridor_telemetry(30.0))])
    assert set(foreign.actions.tolist()) == {0} and foreign.labeled == 0  # FP only
    assert (foreign.observations > 0).any()  # the monitors fired in front of the blockage
