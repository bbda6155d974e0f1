"""The scripted adapter plays its script on the shared clock."""

from __future__ import annotations

import pytest

from vigia.errors import ConfigError
from vigia.supervisor import ActionOutcome, FakeAdapter, SimulatedClock, Telemetry


def at(t: float) -> Telemetry:
    return Telemetry(t, 0, 0, 0, 0, 0, 0, 0)


def test_a_list_is_delivered_in_order_when_due_duplicates_and_all():
    clock = SimulatedClock()
    samples = [at(0.0), at(0.05), at(0.05), at(0.02), at(0.3)]
    adapter = FakeAdapter(clock, samples)
    assert [s.t for s in adapter.telemetry()] == [0.0]
    clock.sleep_until(0.1)
    assert [s.t for s in adapter.telemetry()] == [0.05, 0.05, 0.02]
    assert not adapter.finished()
    clock.sleep_until(0.3)
    assert [s.t for s in adapter.telemetry()] == [0.3] and adapter.finished()


def test_outcomes_follow_the_script_per_start_and_last_repeats():
    clock = SimulatedClock()
    script = {"GO": [(1.0, ActionOutcome()), (0.5, ActionOutcome(frozenset({"BO"})))]}
    adapter = FakeAdapter(clock, [], outcomes=script, until=10.0)
    adapter.start("GO")
    clock.sleep_until(0.9)
    assert adapter.poll_outcome() is None
    clock.sleep_until(1.0)
    assert adapter.poll_outcome() == ActionOutcome()
    for start in (1.0, 2.0):
        clock.sleep_until(start)
        adapter.start("GO")
        clock.sleep_until(start + 0.5)
        assert adapter.poll_outcome() == ActionOutcome(frozenset({"BO"}))
    adapter.start("MA")
    assert adapter.poll_outcome() == ActionOutcome()  # not scripted: done at once
    assert [a for _, a in adapter.commands] == ["GO", "GO", "GO", "MA"]


def test_a_function_script_sees_time_and_action_and_needs_an_end():
    clock = SimulatedClock()
    seen: list[tuple[float, str]] = []
    adapter = FakeAdapter(clock, lambda t, a: seen.append((t, a)), until=1.0)
    adapter.start("FP")
    clock.sleep_until(0.5)
    assert adapter.telemetry() == [] and seen == [(0.5, "FP")]
    with pytest.raises(ConfigError, match="needs until="):
        FakeAdapter(clock, lambda t, a: None)
