"""The two clocks: simulated time jumps, wall time waits."""

from vigia.supervisor import SimulatedClock, WallClock


def test_simulated_time_jumps_forward_only():
    clock = SimulatedClock(5.0)
    clock.sleep_until(7.5)
    assert clock.now() == 7.5
    clock.sleep_until(6.0)
    assert clock.now() == 7.5


def test_wall_time_waits():
    clock = WallClock()
    start = clock.now()
    clock.sleep_until(start + 0.02)
    assert clock.now() - start >= 0.02
    before = clock.now()
    clock.sleep_until(before - 1.0)  # already past: returns at once
    assert clock.now() - before < 0.01
