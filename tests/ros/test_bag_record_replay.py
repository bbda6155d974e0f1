"""A supervised run recorded as a bag, what the bag shows, and its replay repeating the run."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from rosbags.rosbag2 import Reader

from vigia.formats.embedded import robot_model
from vigia.monitors import LoopMonitor, MotionProgressMonitor
from vigia.ros import BagError, BagRecorder, Recording, read_bag, recorded_setup, replay
from vigia.ros.messages import TYPESTORE
from vigia.supervisor import (
    ActionOutcome,
    FakeAdapter,
    JsonlTrace,
    SimulatedClock,
    Supervisor,
    SupervisorConfig,
)

#: GO finds no opening; NP finds a route; the scripted robot stays blocked regardless.
OUTCOMES = {"GO": [(3.0, ActionOutcome(note="no opening"))],
            "NP": [(2.0, ActionOutcome(frozenset({"ALT"}), "a route via the next corridor"))]}


@pytest.fixture(scope="module")
def robot():  # type: ignore[no-untyped-def]
    return robot_model()


def supervised(robot, samples, sinks=(), start=0.0):  # type: ignore[no-untyped-def]
    clock = SimulatedClock(start)
    adapter = FakeAdapter(clock, samples, outcomes=OUTCOMES)
    return Supervisor(robot, adapter, clock=clock, sinks=sinks).run()


def what_happened(result):  # type: ignore[no-untyped-def]
    return [(s.action, s.ended_by, sorted(s.outcome), s.observation, s.next_action, s.reason,
             [(y.monitor, round(y.t, 6), y.why) for y in s.symptoms], round(s.t_start, 6),
             round(s.t_end, 6)) for s in result.steps]


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_recorded_run_replays_to_the_same_symptoms_and_decisions(tmp_path, robot,
                                                                   corridor_telemetry, storage):
    live = supervised(robot, corridor_telemetry(40.0),
                      [BagRecorder(tmp_path / "run", storage=storage)])
    assert {"GO", "NP"} <= set(live.actions)
    again, adapter = replay(read_bag(tmp_path / "run"), robot)
    assert what_happened(again) == what_happened(live)
    assert [a for _, a in adapter.commands] == [s.action for s in live.steps]


def test_the_bag_shows_symptoms_belief_and_decisions_in_standard_types(tmp_path, robot,
                                                                       corridor_telemetry):
    live = supervised(robot, corridor_telemetry(30.0), [BagRecorder(tmp_path / "run")])
    with Reader(tmp_path / "run") as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        got: dict[str, list] = {}
        for c, _, raw in reader.messages():
            got.setdefault(c.topic, []).append(TYPESTORE.deserialize_cdr(raw, c.msgtype))
    assert types["/vigia/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert types["/vigia/belief/NNP"] == "std_msgs/msg/Float64"
    assert types["/vigia/action"] == types["/vigia/step"] == "std_msgs/msg/String"
    assert len(got["/odom"]) == sum(len(s.samples) for s in live.steps) == 301
    assert len(got["/vigia/diagnostics"]) == len(live.steps)
    for step, diag, nnp, action in zip(live.steps, got["/vigia/diagnostics"],
                                       got["/vigia/belief/NNP"], got["/vigia/action"],
                                       strict=True):
        status = {s.name: s for s in diag.status}
        warned = {n.removeprefix("vigia/monitor/") for n, s in status.items() if s.level == 1}
        assert warned == {y.monitor for y in step.symptoms}
        for y in step.symptoms:
            assert status[f"vigia/monitor/{y.monitor}"].message == y.why
        assert nnp.data == pytest.approx(step.marginals["NNP"])
        assert action.data == f"{step.next_action}: {step.reason}"
        assert status["vigia/decision"].message == action.data
    end = json.loads(got["/vigia/end"][0].data)
    assert end["actions"] == live.actions and end["unstamped_samples"] == 0


def test_the_recorder_refuses_to_overwrite_and_counts_unstampable_samples(tmp_path, robot,
                                                                          corridor_telemetry):
    (tmp_path / "old").mkdir()
    with pytest.raises(BagError, match="old exists already: a bag is written into a new folder"):
        BagRecorder(tmp_path / "old")
    with pytest.raises(BagError, match="unknown bag storage 'zip'"):
        BagRecorder(tmp_path / "new", storage="zip")  # type: ignore[arg-type]
    samples = corridor_telemetry(4.0)
    samples[10] = dataclasses.replace(samples[10], t=math.nan)
    supervised(robot, samples, [BagRecorder(tmp_path / "run")])
    bag = read_bag(tmp_path / "run")
    assert len(bag.samples) == 40 and bag.end is not None and bag.end["unstamped_samples"] == 1


def test_a_foreign_bag_replays_with_recommendations_only(tmp_path, robot, write_bag,
                                                         corridor_telemetry):
    bag = read_bag(write_bag(tmp_path / "nav2", corridor_telemetry(40.0)))
    trace = tmp_path / "trace.jsonl"
    result, _ = replay(bag, robot, sinks=[JsonlTrace(trace)])
    assert "GO" in result.actions
    go = next(s for s in result.steps if s.action == "GO")
    assert go.ended_by == "outcome" and go.t_end - go.t_start == pytest.approx(2.0)
    assert go.outcome_note == "recommended only: the recording cannot tell what GO would have " \
                              "found"
    assert result.duration == pytest.approx(40.0)
    assert [r["kind"] for r in map(json.loads, trace.read_text().splitlines())][-1] == "end"


def test_the_replay_uses_the_recorded_settings_and_monitors(tmp_path, robot, corridor_telemetry):
    clock = SimulatedClock()
    adapter = FakeAdapter(clock, corridor_telemetry(40.0), outcomes=OUTCOMES)
    config = SupervisorConfig(fp_step=3.0, decisor="QMDP", action_timeout={"GO": 2.0})
    monitors = [MotionProgressMonitor(window=3.0, ratio=0.5), LoopMonitor(name="loop")]
    live = Supervisor(robot, adapter, clock=clock, config=config, monitors=monitors,
                      sinks=[BagRecorder(tmp_path / "run")]).run()
    recording = read_bag(tmp_path / "run")
    again_config, again_monitors = recorded_setup(recording)
    assert again_config == config
    assert [(m.name, m.settings()) for m in again_monitors] == [
        (m.name, m.settings()) for m in monitors]
    again, _ = replay(recording, robot)
    assert what_happened(again) == what_happened(live)


@pytest.mark.parametrize(("header", "missing"), [
    ({"config": {}, "monitors": []}, "KeyError: 'decisor'"),
    ({"config": {}, "decisor": "MLS", "monitors": [{"kind": "EPS"}]}, "KeyError: 'name'"),
    ({"config": [], "decisor": "MLS", "monitors": []}, "TypeError"),
])
def test_a_run_header_vigia_did_not_write_is_a_bag_error(tmp_path, header, missing):
    recording = Recording(tmp_path / "run", (), {}, {}, (), run=header)
    with pytest.raises(BagError, match=rf"run:/vigia/run: not the run header vigia records "
                                       rf"\({missing}.*--config"):
        recorded_setup(recording)


def test_a_run_on_a_clock_far_from_zero_replays_exactly(tmp_path, robot, corridor_telemetry):
    start = 86_400.123_456_7  # a day into a wall clock, at no round time
    samples = [dataclasses.replace(s, t=start + s.t) for s in corridor_telemetry(40.0)]
    live = supervised(robot, samples, [BagRecorder(tmp_path / "run")], start=start)
    assert {"GO", "NP"} <= set(live.actions)
    again, _ = replay(read_bag(tmp_path / "run"), robot)
    assert what_happened(again) == what_happened(live)
