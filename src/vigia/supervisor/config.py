"""The supervisor's settings, from the ``[supervisor]`` table of a TOML config."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType

from vigia.core.config import in_range, read_config
from vigia.errors import ConfigError, did_you_mean

#: Time limits of the recovery actions in seconds (vigia's defaults: a few times what each takes
#: on the bench; SH waits for a person).
DEFAULT_TIMEOUTS: Mapping[str, float] = MappingProxyType(
    {"NP": 10.0, "RL": 30.0, "GO": 30.0, "MA": 15.0, "SH": 120.0, "GU": 10.0})


@dataclass(frozen=True)
class SupervisorConfig:
    """How the loop runs.

    ``tick``: seconds between polls of telemetry and outcomes; ``fp_step``: the length of one
    POMDP step of Follow Path; ``decisor``: the strategy name (see
    :data:`vigia.decision.STRATEGIES`; ``threshold`` for D-/A- strategies); ``action_timeout``:
    the time limit of each recovery action (an action without one gets ``default_timeout``);
    ``top_states``: how many states the trace lists.
    """

    tick: float = 0.1
    fp_step: float = 2.0
    decisor: str = "MLS"
    threshold: float | None = None
    action_timeout: Mapping[str, float] = field(default_factory=lambda: DEFAULT_TIMEOUTS)
    default_timeout: float = 30.0
    top_states: int = 3

    def __post_init__(self) -> None:
        in_range("tick", self.tick)
        in_range("fp_step", self.fp_step)
        in_range("default_timeout", self.default_timeout)
        for action, limit in self.action_timeout.items():
            in_range(f"action_timeout.{action}", limit)
        if self.fp_step < self.tick:
            raise ConfigError(f"fp_step ({self.fp_step} s) must be at least one tick "
                              f"({self.tick} s)")
        if isinstance(self.top_states, bool) or not isinstance(self.top_states, int) \
                or self.top_states < 1:
            raise ConfigError(f"top_states must be a positive integer, got {self.top_states!r}")

    def ticks(self, seconds: float) -> int:
        """How many ticks make ``seconds`` (at least one)."""
        return max(1, math.ceil(seconds / self.tick - 1e-9))

    def timeout(self, action: str) -> float:
        return self.action_timeout.get(action, self.default_timeout)

    def as_json(self) -> dict[str, object]:
        return {f.name: (dict(v) if isinstance(v := getattr(self, f.name), Mapping) else v)
                for f in fields(self)}

    @staticmethod
    def from_table(table: Mapping[str, object], source: str = "<config>") -> SupervisorConfig:
        """The settings of a parsed config's ``[supervisor]`` table (defaults where absent)."""
        section = table.get("supervisor", {})
        if not isinstance(section, Mapping):
            raise ConfigError(f"{source}: 'supervisor' must be a table")
        known = [f.name for f in fields(SupervisorConfig)]
        for key in section:
            if key not in known:
                raise ConfigError(f"{source}: [supervisor]: unknown setting {key!r}"
                                  f"{did_you_mean(key, known)}; known: {', '.join(known)}")
        if not isinstance(section.get("action_timeout", {}), Mapping):
            raise ConfigError(f"{source}: [supervisor].action_timeout must be a table "
                              "{ ACTION = seconds, ... }")
        try:
            return SupervisorConfig(**section)  # type: ignore[arg-type]
        except ConfigError as error:
            raise ConfigError(f"{source}: [supervisor].{error}") from None

    @staticmethod
    def load(path: str | Path | None = None) -> SupervisorConfig:
        """The settings in the config file ``path`` (vigia's default config when ``None``)."""
        return SupervisorConfig.from_table(*read_config(path))
