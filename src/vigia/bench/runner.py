"""One supervised bench run, end to end: the scenario's world, a navigator, the scores.

:func:`run_scenario` is what ``vigia run``, ``vigia demo``, the tests and the benchmark call; every
navigator (vigia and the baselines of :mod:`vigia.bench.navigators`) runs through it, in the same
Supervisor loop on the same adapter.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from vigia.bench.adapter import BenchAdapter
from vigia.bench.navigators import make_navigator
from vigia.bench.scenario import Scenario
from vigia.bench.world import BenchWorld
from vigia.decision import Decisor
from vigia.errors import ConfigError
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
    navigator: str = "vigia"

    @property
    def actions(self) -> list[str]:
        """What ran in every supervision step, in order: the model's action, or the stack
        behavior a baseline ran in its place (Nav2's ``spin``, ``clear``, ...)."""
        return [s.command or s.action for s in self.result.steps]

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
            "navigator": self.navigator,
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
                 decisor: Decisor | None = None, navigator: str = "vigia",
                 sinks: Iterable[Sink] = ()) -> BenchRun:
    """Run ``scenario`` under ``navigator`` (see :data:`~vigia.bench.navigators.NAVIGATORS`;
    ``vigia`` with ``decisor``, default the config's) with ``model`` and the scenario's monitors
    and settings; the bench failing (an action it does not have, a simulator error) raises
    :class:`AdapterError`."""
    clock = SimulatedClock()
    adapter = BenchAdapter(scenario, clock)
    if navigator != "vigia" or decisor is not None:
        if decisor is not None and navigator != "vigia":
            raise ConfigError(f"a decisor is vigia's; the {navigator} navigator has its own")
        decisor = decisor or make_navigator(navigator, model, stack=adapter)
    supervisor = Supervisor(
        model, adapter, clock=clock,
        config=SupervisorConfig.from_table(scenario.config, scenario.source),
        monitors=build_monitors(scenario.config, scenario.source),
        decisor=decisor, sinks=sinks)
    result = supervisor.run(seed=seed, duration=scenario.time_limit)
    if result.reason is StopReason.ADAPTER_ERROR:  # a run cut short has no ending to score
        raise AdapterError(f"{scenario.source}: {result.message}")
    return BenchRun(scenario, seed, result, adapter.world, navigator)
