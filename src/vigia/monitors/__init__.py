"""Monitors: telemetry in, symptoms out.

Six kinds, each reporting an observation component of the robot model (Table 3 of the paper):
EPS (:class:`ProgressMonitor`), EPM (:class:`MotionProgressMonitor`), LD
(:class:`LoopMonitor`), SD (:class:`SpinMonitor`), NVP (:class:`NoPathMonitor`) and the
:class:`Watchdog` (EPS by default).
:func:`load_monitors` builds them by name from a TOML config; docs/monitors.md explains them.
"""

from vigia.monitors._epm import MotionProgressMonitor
from vigia.monitors._loop import LoopMonitor
from vigia.monitors._nopath import NoPathMonitor
from vigia.monitors._spin import SpinMonitor
from vigia.monitors._watchdog import Watchdog
from vigia.monitors.base import Monitor, Symptom
from vigia.monitors.config import MONITOR_KINDS, build_monitors, load_monitors, read_config
from vigia.monitors.eps import ProgressMonitor

__all__ = [
    "MONITOR_KINDS",
    "LoopMonitor",
    "Monitor",
    "MotionProgressMonitor",
    "NoPathMonitor",
    "ProgressMonitor",
    "SpinMonitor",
    "Symptom",
    "Watchdog",
    "build_monitors",
    "load_monitors",
    "read_config",
]
