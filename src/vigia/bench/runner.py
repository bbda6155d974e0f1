"""One supervised bench run, end to end: the scenario's world, vigia's supervisor, the scores.

:func:`run_scenario` is what ``vigia run``, ``vigia demo``, the tests and the benchmark call.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from vigia.bench.adapter import BenchAdapter
from vigia.bench.scenario import Scenario
from vigia.bench.world import BenchWorld
from vigia.decision import Decisor
from vigia.model import POMDP
from vigia.model.factored import FactoredModel
from vigia.monitors import build_monitors
from vigia.supervisor import AdapterError, SimulatedClock, Sink, StopReason
from vigia.supervisor.config import SupervisorConfig
from vigia.supervisor.loop import RunResult, Supervisor, recoveries


@dataclass(frozen=True, eq=False)
class BenchRun:
    """A finished run: the supervisor's result and the world it ran in."""

    scenario: Scenario
    seed: int | None
    result: RunResult
    world: BenchWorld

    @property
    def actions(self) -> list[str]:
        """The action of every supervision step, in order."""
        return self.result.actions

    @property
    def recoveries(self) -> list[str]:
        """The recovery actions in order, each run of repeats once (``GO GO NP`` -> GO NP)."""
        return recoveries(self.actions)

    @property
    def reached_goal(self) -> bool:
        return self.world.reached_all

    @property
    def ending(self) -> str:
        return self.world.ending

    @property
    def duration(self) -> float:
        """Simulated seconds from the start to the end of the run."""
        return self.world.time

    def summary(self) -> dict[str, object]:
        return {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "reached_goal": self.reached_goal,
            "ending": self.ending,
            "duration": round(self.duration, 3),
            "actions": self.actions,
            "recoveries": self.recoveries,
            "tasks": [{"place": r.place, "ended": r.ended, "t": round(r.t, 3)}
                      for r in self.world.nav.results],
            "stop_reason": self.result.reason.value,
        }


def run_scenario(scenario: Scenario, model: POMDP | FactoredModel, *, seed: int | None = 0,
                 decisor: Decisor | None = None, sinks: Iterable[Sink] = ()) -> BenchRun:
    """Supervise ``scenario`` with ``model`` and the scenario's monitors and settings; the
    bench failing (an action it does not have, a simulator error) raises :class:`AdapterError`."""
    clock = SimulatedClock()
    adapter = BenchAdapter(scenario, clock)
    supervisor = Supervisor(
        model, adapter, clock=clock,
        config=SupervisorConfig.from_table(scenario.config, scenario.source),
        monitors=build_monitors(scenario.config, scenario.source),
        decisor=decisor, sinks=sinks)
    result = supervisor.run(seed=seed, duration=scenario.time_limit)
    if result.reason is StopReason.ADAPTER_ERROR:  # a run cut short has no ending to score
        raise AdapterError(f"{scenario.source}: {result.message}")
    return BenchRun(scenario, seed, result, adapter.world)
