"""A scripted blocked corridor for the supervisor tests, on the paper's robot model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vigia.formats.embedded import robot_model
from vigia.model import POMDP
from vigia.supervisor import ActionOutcome, FakeAdapter, SimulatedClock, Telemetry

SPEED = 0.3


class BlockedCorridor:
    """A robot that follows a corridor along x towards (10, 0) until a blockage at x = 4 stops
    its progress (its reactive controller wiggles in front of it); after NP it takes a detour
    through y = 3 to (10, 3). With ``blocked=False`` the corridor is clear."""

    def __init__(self, blocked: bool = True) -> None:
        self.blocked = blocked
        self.x = self.y = self.last = 0.0
        self.detour = False

    def __call__(self, t: float, action: str) -> Telemetry:
        dt, self.last = t - self.last, t
        self.detour |= action == "NP" and self.blocked
        goal = (10.0, 3.0) if self.detour else (10.0, 0.0)
        if self.detour:
            path = np.array([[self.x, self.y], [self.x, 3.0], [10.0, 3.0]])
        else:
            path = np.array([[self.x, 0.0], [10.0, 0.0]])
        moving = action == "FP" and math.hypot(goal[0] - self.x, goal[1] - self.y) > 0.05
        y_shown = self.y
        if moving:
            if self.detour and self.y < 3.0:
                self.y = min(3.0, self.y + SPEED * dt)
            elif self.blocked and not self.detour and self.x >= 4.0:
                y_shown = 0.3 * math.sin(t)  # pushing against the blockage
            else:
                self.x = min(10.0, self.x + SPEED * dt)
            y_shown = y_shown if not self.detour else self.y
        at_goal = math.hypot(goal[0] - self.x, goal[1] - self.y) <= 0.05
        return Telemetry(t, self.x, y_shown, 0.0, SPEED if moving else 0.0, 0.0,
                         SPEED if moving else 0.0, 0.0,
                         None if at_goal else path, None if at_goal else goal)


#: GO finds no opening (3 s); NP finds the detour (2 s).
CORRIDOR_OUTCOMES = {"GO": [(3.0, ActionOutcome(note="no opening"))],
                     "NP": [(2.0, ActionOutcome(frozenset({"ALT"}), "detour via y = 3"))]}


@pytest.fixture(scope="session")
def robot() -> POMDP:
    return robot_model()


@pytest.fixture
def corridor():  # type: ignore[no-untyped-def]
    """``make(blocked=True, until=60.0, outcomes=..., adapter=FakeAdapter) -> (clock, adapter)``."""
    def make(blocked: bool = True, until: float = 60.0, outcomes=CORRIDOR_OUTCOMES,  # type: ignore[no-untyped-def]
             adapter=FakeAdapter):
        clock = SimulatedClock()
        return clock, adapter(clock, BlockedCorridor(blocked), outcomes=outcomes, until=until)
    return make
