"""The 2D navigation bench on IR-SIM: an office floor, a robot that gets into the paper's
situations, and the supervisor (or a Nav2-style baseline) that gets it out.

:func:`load_scenario` reads a scenario (:func:`scenario_names` lists the embedded ones);
:func:`run_scenario` supervises one with a model and returns a :class:`BenchRun`;
:class:`BenchAdapter` is the bench as a :class:`vigia.supervisor.Adapter`; :func:`run_nav2` runs
the baseline. docs/bench.md describes the bench and its scenarios.
"""

from vigia.bench.adapter import BenchAdapter
from vigia.bench.runner import BenchRun, run_scenario
from vigia.bench.scenario import Scenario, load_scenario, scenario_names
from vigia.bench.world import BenchWorld

__all__ = [
    "BenchAdapter",
    "BenchRun",
    "BenchWorld",
    "Scenario",
    "load_scenario",
    "run_scenario",
    "scenario_names",
]
