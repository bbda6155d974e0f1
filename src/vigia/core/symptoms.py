"""What a monitor reports: a symptom, the firing of one observation component."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Symptom:
    """A monitor's firing: which monitor, when, why in words, and the numbers behind the words."""

    monitor: str
    component: str
    t: float
    why: str
    numbers: dict[str, float] = field(default_factory=dict)

    def as_json(self) -> dict[str, object]:
        return {"monitor": self.monitor, "component": self.component, "t": round(self.t, 4),
                "why": self.why, "numbers": {k: round(v, 4) for k, v in self.numbers.items()}}


__all__ = ["Symptom"]
