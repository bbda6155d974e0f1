"""The boundary between the supervisor and a navigation stack.

An :class:`Adapter` is all the supervisor knows of a robot. The supervisor calls its hooks in this
order: :meth:`~Adapter.reset` once; then each tick :meth:`~Adapter.finished`,
:meth:`~Adapter.telemetry` and, while a recovery action runs, :meth:`~Adapter.poll_outcome`;
:meth:`~Adapter.start` at the start of every POMDP step; :meth:`~Adapter.stop` when a recovery
action times out and once at the end of the run. An adapter signals a failure it cannot recover
from by raising (preferably :class:`AdapterError`); the supervisor then stops with a typed reason,
without calling :meth:`~Adapter.stop`.

An adapter that knows the truth (a simulator) may also offer :meth:`ReportsTruth.truth`; the
supervisor then records it in each step's ``truth``, the labels that ``vigia learn`` uses.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from vigia.core.telemetry import ActionOutcome, Telemetry
from vigia.errors import VigiaError


class AdapterError(VigiaError):
    """A navigation stack that cannot go on (lost connection, simulator failure, ...)."""


class Adapter(Protocol):
    """A navigation stack as the supervisor drives it (actions named as in the paper's Table 2)."""

    def reset(self, seed: int | None) -> None:
        """Called once, before anything else in a run: put the robot at its start; seed any
        randomness with ``seed``."""
        ...

    def finished(self) -> bool:
        """Called at every tick: ``True`` once there is nothing more to do (every task done, the
        recording over); the run then ends."""
        ...

    def telemetry(self) -> Sequence[Telemetry]:
        """Called at every tick: the samples produced since the last call, oldest first (empty
        when there are none)."""
        ...

    def start(self, action: str) -> None:
        """Called at the start of every POMDP step with the action chosen for it.

        ``FP`` means follow (or keep following) the plan to the current goal; it is called again
        for every FP step, and the robot should simply go on. A recovery action (NP, RL, GO, MA,
        SH, GU) runs until :meth:`poll_outcome` reports its outcome or the supervisor calls
        :meth:`stop`.
        """
        ...

    def poll_outcome(self) -> ActionOutcome | None:
        """Called at every tick while a recovery action runs: its outcome once it has completed,
        ``None`` while it still runs. An FP step is never polled: it lasts one supervision
        period."""
        ...

    def stop(self) -> None:
        """Called when a recovery action runs past its time limit (abandon it and hold still),
        and once at the end of the run (not after one of the adapter's hooks raised)."""
        ...


class ReportsTruth(Protocol):
    """An optional capability of an adapter that knows which components are truly active."""

    def truth(self) -> frozenset[str]:
        """Called at the end of every POMDP step: the model's state components truly active
        now (the names of Table 1, e.g. ``{"NNP"}``; empty when nominal)."""
        ...
