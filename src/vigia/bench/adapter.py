"""The bench as a navigation stack for the supervisor: :class:`~vigia.supervisor.Adapter` on IR-SIM.

It shares a :class:`~vigia.supervisor.SimulatedClock` with the supervisor and, at every hook,
brings the world up to the clock's time in fixed simulation steps; so a supervised bench run is
the same loop as a live robot, minus the waiting.
"""

from __future__ import annotations

import numpy as np

from vigia.bench.scenario import Scenario
from vigia.bench.truth import GroundTruth
from vigia.bench.world import BenchWorld
from vigia.core.telemetry import StackReport
from vigia.errors import VigiaError
from vigia.supervisor import ActionOutcome, AdapterError, SimulatedClock, Telemetry


class BenchAdapter:
    """Runs ``scenario`` for the supervisor; :attr:`world` is the run's world after ``reset``."""

    def __init__(self, scenario: Scenario, clock: SimulatedClock) -> None:
        self.scenario, self.clock = scenario, clock
        self._world: BenchWorld | None = None
        self._truth: GroundTruth | None = None
        self._t0 = clock.now()

    @property
    def world(self) -> BenchWorld:
        if self._world is None:
            raise AdapterError("the bench adapter was used before reset()")
        return self._world

    def _catch_up(self) -> BenchWorld:
        world = self.world
        world.advance_to(self.clock.now() - self._t0)
        return world

    def reset(self, seed: int | None) -> None:
        self._world = BenchWorld(self.scenario, np.random.default_rng(seed))
        self._t0 = self.clock.now()

    def finished(self) -> bool:
        return self._catch_up().finished

    def telemetry(self) -> list[Telemetry]:
        return self._catch_up().take_samples()

    def start(self, action: str) -> None:
        try:
            self._catch_up().start(action)
        except VigiaError as error:
            raise AdapterError(f"{self.scenario.name}: {error}") from None

    def poll_outcome(self) -> ActionOutcome | None:
        behavior = self._catch_up().behavior
        return None if behavior is None else behavior.outcome

    def stack_report(self) -> StackReport:
        """The task the stack is on and its typed failures since the last call (for navigators
        that read Nav2's error codes)."""
        nav = self._catch_up().nav
        return StackReport(nav.index, tuple((f.server, f.code) for f in nav.take_failures()))

    def stop(self) -> None:
        if self._world is not None:
            self._world.stop()

    def truth(self) -> frozenset[str]:
        """The components truly active now (:mod:`vigia.bench.truth`), for labeled traces."""
        if self._truth is None or self._truth.world is not self.world:
            self._truth = GroundTruth(self.world)
        return self._truth.components()
