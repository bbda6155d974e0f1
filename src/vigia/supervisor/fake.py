"""A scripted adapter: telemetry from a list or a function, outcomes from a script.

It ships with the library so that tests, examples and bag replay drive the real supervisor
without a navigation stack. It records every action it was told to start in :attr:`commands`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

from vigia.core.telemetry import ActionOutcome, Telemetry
from vigia.errors import ConfigError
from vigia.monitors.base import TIME_RESOLUTION
from vigia.supervisor.clock import Clock

#: ``f(t, action)``: the samples at time ``t`` while ``action`` runs (``None`` or a list).
TelemetryScript = Callable[[float, str], Telemetry | Sequence[Telemetry] | None]
#: ``f(action, started, now)``: the outcome of ``action`` started at ``started``, or ``None``.
OutcomeScript = Callable[[str, float, float], ActionOutcome | None]


class FakeAdapter:
    """An :class:`~vigia.supervisor.Adapter` that plays a script on a shared clock.

    ``telemetry`` is either a list of samples, each delivered at the first poll at or after its
    ``t`` (in list order, so a test can feed duplicated or out-of-order samples; one with a nan
    time goes out when its turn comes), or a function
    ``f(t, action)`` called at every poll. ``outcomes`` is either a mapping from an action to
    ``(seconds, outcome)`` pairs, the n-th start of that action getting the n-th pair (the last
    one repeating; an action not listed completes at its first poll with no components), or a
    function ``f(action, started, now)``. The run is over once the clock reaches ``until``
    (by default, with a list, the time of its last sample).
    """

    def __init__(
        self,
        clock: Clock,
        telemetry: Sequence[Telemetry] | TelemetryScript,
        *,
        outcomes: Mapping[str, Sequence[tuple[float, ActionOutcome]]] | OutcomeScript | None = None,
        until: float | None = None,
    ) -> None:
        self.clock = clock
        self._script = telemetry
        self._outcomes = {} if outcomes is None else outcomes
        if until is None:
            if callable(telemetry):
                raise ConfigError("FakeAdapter with a telemetry function needs until=")
            until = max((s.t for s in telemetry), default=clock.now())
        self.until = until
        self.commands: list[tuple[float, str]] = []
        self.reset(None)

    def reset(self, seed: int | None) -> None:
        self._next = 0
        self._starts: dict[str, int] = {}
        self._action: str | None = None
        self._started = self.clock.now()
        self.commands.clear()

    def finished(self) -> bool:
        return self.clock.now() >= self.until

    def telemetry(self) -> list[Telemetry]:
        now = self.clock.now()
        if callable(self._script):
            got = self._script(now, self._action or "")
            if got is None:
                return []
            return [got] if isinstance(got, Telemetry) else list(got)
        out = []
        due = now + TIME_RESOLUTION
        # "not later than due" rather than "<= due": a sample whose time is nan goes out at once
        while self._next < len(self._script) and not self._script[self._next].t > due:
            out.append(self._script[self._next])
            self._next += 1
        return out

    def start(self, action: str) -> None:
        self._action, self._started = action, self.clock.now()
        self._starts[action] = self._starts.get(action, 0) + 1
        self.commands.append((self._started, action))

    def poll_outcome(self) -> ActionOutcome | None:
        action, now = self._action or "", self.clock.now()
        if callable(self._outcomes):
            return self._outcomes(action, self._started, now)
        script = self._outcomes.get(action)
        if not script:
            return ActionOutcome()
        seconds, outcome = script[min(self._starts[action], len(script)) - 1]
        return outcome if now - self._started >= seconds - TIME_RESOLUTION else None

    def stop(self) -> None:
        self._action = None
