"""The 2D navigation bench on IR-SIM: an office floor, a Nav2-faithful navigation stack, a robot
that gets into the paper's situations, and a navigator (vigia, or a baseline) that gets it out.

:func:`load_scenario` reads a scenario (:func:`scenario_names` lists the embedded ones);
:func:`run_scenario` runs one under a navigator (:data:`NAVIGATORS`) and returns a
:class:`BenchRun`; :class:`BenchAdapter` is the bench as a :class:`vigia.supervisor.Adapter`.
docs/bench.md describes the bench, its stack and its scenarios.
"""

from vigia.bench.adapter import BenchAdapter
from vigia.bench.navigators import NAVIGATORS, make_navigator
from vigia.bench.runner import BenchRun, run_scenario
from vigia.bench.scenario import Scenario, load_scenario, scenario_names
from vigia.bench.world import BenchWorld

__all__ = [
    "NAVIGATORS",
    "BenchAdapter",
    "BenchRun",
    "BenchWorld",
    "Scenario",
    "load_scenario",
    "make_navigator",
    "run_scenario",
    "scenario_names",
]
