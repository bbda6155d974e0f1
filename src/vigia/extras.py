"""Optional dependencies, by the extra of ``pyproject.toml`` that installs them.

The supervisor needs only numpy, scipy, numba and threadpoolctl. The bench (IR-SIM and the
shapely it steps with, PyYAML; joblib for the benchmark's workers), bag replay and recording
(rosbags) and figures (matplotlib) come with the extras ``bench``, ``ros`` and ``plot``; a
module that needs one imports it through :func:`require`, so a missing one is a
:class:`MissingExtraError` (a :class:`~vigia.errors.VigiaError`: the command line prints it and
exits with status 2) that says what to install, not an ``ImportError`` traceback.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from vigia.errors import VigiaError, did_you_mean

#: Each extra and the top-level modules it provides (what :func:`require` may be asked for).
EXTRAS: dict[str, tuple[str, ...]] = {
    "bench": ("irsim", "shapely", "yaml", "joblib"),
    "ros": ("rosbags",),
    "plot": ("matplotlib",),
    "sweep": ("joblib", "ray", "dask"),
    "ros2": ("rclpy", "nav_msgs", "geometry_msgs", "sensor_msgs", "std_msgs", "std_srvs",
             "action_msgs", "diagnostic_msgs", "rosgraph_msgs", "builtin_interfaces"),
}


class MissingExtraError(VigiaError, ImportError):
    """A module of an optional extra that is not installed."""

    def __init__(self, extra: str, module: str) -> None:
        self.extra, self.module = extra, module
        super().__init__(f"{module} is not installed; it comes with vigia's {extra!r} extra: "
                         f"pip install 'vigia[{extra}]' (or 'vigia[all]')")


def require(extra: str, module: str) -> ModuleType:
    """Import ``module`` (a dotted name) of the optional ``extra``; a :class:`MissingExtraError`
    naming the extra to install when its package is absent."""
    if extra not in EXTRAS:
        raise VigiaError(f"unknown extra {extra!r}{did_you_mean(extra, EXTRAS)}; "
                         f"known: {', '.join(EXTRAS)}")
    top = module.partition(".")[0]
    if top not in EXTRAS[extra]:
        raise VigiaError(f"{module} is not a module of the {extra!r} extra "
                         f"({', '.join(EXTRAS[extra])})")
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as error:
        if error.name is not None and error.name.partition(".")[0] == top:
            raise MissingExtraError(extra, module) from None
        raise  # the package is there but broken: its own error says more


__all__ = ["EXTRAS", "MissingExtraError", "require"]
