"""Missing, duplicated, out-of-order and NaN telemetry: ignored and counted, never a firing."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vigia.monitors import MONITOR_KINDS, ProgressMonitor
from vigia.supervisor import Telemetry

KINDS = sorted(MONITOR_KINDS)


def stuck_spinning(sample, times, seconds: float = 60.0):  # type: ignore[no-untyped-def]
    """A robot that wiggles and turns in place 1 m short of its goal, its planner finding no
    path from 20 s on: every monitor fires."""
    path, goal = np.array([[3.0, 0.0], [4.0, 0.0]]), (4.0, 0.0)
    return [sample(t, x=3.0, y=0.3 * math.sin(t), theta=math.remainder(1.2 * t, 2 * math.pi),
                   v=0.3, v_cmd=0.3, path=path if t < 20 else np.empty((0, 2)), goal=goal)
            for t in times(seconds)]


@pytest.mark.parametrize("kind", KINDS)
def test_nan_samples_are_ignored_counted_and_never_fire(kind, sample, times, symptoms):
    monitor = MONITOR_KINDS[kind]()
    spoiled = [dataclasses.replace(s, x=math.nan, v=math.nan, theta=math.inf)
               for s in stuck_spinning(sample, times)]
    assert symptoms(monitor, spoiled) == []
    assert monitor.ignored["nan"] == len(spoiled)


@pytest.mark.parametrize("kind", KINDS)
def test_duplicates_and_late_samples_change_nothing(kind, sample, times, symptoms):
    clean = stuck_spinning(sample, times, 45.0)
    noisy = []
    for k, s in enumerate(clean):
        noisy.append(s)
        if k % 3 == 0:
            noisy.append(s)  # the same sample again
        if k % 5 == 4:  # a stale sample from 0.3 s ago, with a pose far away
            noisy.append(dataclasses.replace(clean[k - 3], x=-50.0, y=-50.0))
    reference = [(f.t, f.why) for f in symptoms(MONITOR_KINDS[kind](), clean)]
    assert reference
    monitor = MONITOR_KINDS[kind]()
    assert [(f.t, f.why) for f in symptoms(monitor, noisy)] == reference
    assert monitor.ignored["duplicate"] == len(range(0, len(clean), 3))
    assert monitor.ignored["out_of_order"] == len(range(4, len(clean), 5))


def test_a_field_a_monitor_does_not_read_may_be_nan(sample, times, fires_at):
    no_heading = [sample(t, theta=math.nan) for t in times(11)]
    monitor = ProgressMonitor()
    assert fires_at(monitor, no_heading) == pytest.approx(10.1) and not monitor.ignored


def test_a_hole_in_the_data_restarts_the_windows(sample, times, fires_at):
    before = [sample(t) for t in times(8.0)]
    after = [sample(t) for t in times(8.0, start=9.5)]
    monitor = ProgressMonitor()
    assert fires_at(monitor, before + after) is None  # 8 s + 8 s, never 10 s in one piece
    assert monitor.ignored["gap"] == 1
    assert fires_at(ProgressMonitor(max_gap=2.0), before + after) == pytest.approx(10.1)


@pytest.mark.parametrize("kind", KINDS)
def test_reset_forgets_the_past(kind, sample, times, symptoms):
    monitor = MONITOR_KINDS[kind]()
    run = stuck_spinning(sample, times)
    fired = symptoms(monitor, run)
    monitor.reset()
    assert symptoms(monitor, run) == fired  # the same times again: nothing was remembered


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32),
                    st.sampled_from([0.0, math.nan, -math.inf]))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 100), numbers, numbers, numbers, numbers, numbers,
                          st.booleans()), max_size=40),
       st.sampled_from(KINDS))
def test_arbitrary_telemetry_never_crashes_a_monitor(rows, kind):
    monitor = MONITOR_KINDS[kind]()
    for t, x, y, theta, v, v_cmd, planned in rows:
        path = np.array([[0.0, 0.0], [x, y]]) if planned else None
        fired = monitor.check(Telemetry(t, x, y, theta, v, 0.0, v_cmd, 0.0, path, (5.0, 5.0)))
        if fired is not None:
            assert all(math.isfinite(v) for v in fired.numbers.values()), fired
