"""vigia.testing: every registered monitor, decisor and solver, every bundled model and adapter
passes its check, and each check catches a deliberately broken one."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vigia.bench import BenchAdapter, load_scenario
from vigia.core.alpha import AlphaVectors
from vigia.core.decision import Decision
from vigia.decision import DECISORS, STRATEGIES, make_decisor
from vigia.formats import load_model
from vigia.formats.embedded import generated_model, robot_model
from vigia.monitors import MONITOR_KINDS, Monitor
from vigia.monitors.base import parameter
from vigia.sim import robot_baselines
from vigia.solvers import SOLVERS, value_iteration
from vigia.supervisor import ActionOutcome, FakeAdapter, SimulatedClock, Telemetry
from vigia.testing import (
    CheckFailed,
    check_adapter,
    check_decisor,
    check_model,
    check_monitor,
    check_solver,
)


@pytest.fixture(scope="module")
def robot():
    return robot_model()


@pytest.fixture(scope="module")
def mdp(robot):
    return value_iteration(robot)


def test_every_bundled_model_passes(robot, corpus_dir):
    check_model(robot)
    check_model(generated_model(8).compile())
    check_model(load_model(corpus_dir / "tiger.95.pomdp"))


def test_check_model_catches_a_deaf_action_and_repeated_names(robot):
    O = list(robot.O)
    O[1] = np.zeros_like(robot.dense_O(1))
    with pytest.raises(CheckFailed, match=r"O\[NP\] row 'nominal' sums to 0"):
        check_model(dataclasses.replace(robot, O=tuple(O)))
    with pytest.raises(CheckFailed, match="action names repeat"):
        check_model(dataclasses.replace(robot, actions=("FP", "FP", *robot.actions[2:])))


#: A known defect, kept visible (strict: the test fails once it is fixed). EPM sums progress
#: step by step along each sample's plan from the earlier sample's position; a plan published
#: from the robot's own pose at every sample (the checker's nominal telemetry) starts ahead of
#: that position, so each step projects onto the plan's start and counts no progress. The bench
#: replans at 1 Hz, where it loses one step a second. Extending the plan back past the earlier
#: position fixes the check, but then (tuning split, seed 0) invisible-obstacle sends for help
#: until the time limit and wrong-direction sends for help: a robot pressed against an obstacle
#: shows EPS without EPM, which the model reads as a motor fault (its NNP predicts the EPM of a
#: robot wandering before a blockage, which a Nav2 controller does not do). The fix waits for
#: that revision of the model (issue 10 item 6).
KNOWN_DEFECTS = {"EPM": "EPM counts no progress when the plan starts at the robot's pose "
                        "at every sample (issue 10: the fix needs the model to stop reading a "
                        "robot stalled at an obstacle as a motor fault)"}


@pytest.mark.parametrize("kind", [
    pytest.param(k, marks=pytest.mark.xfail(strict=True, raises=CheckFailed,
                                             reason=KNOWN_DEFECTS[k]))
    if k in KNOWN_DEFECTS else k for k in MONITOR_KINDS])
def test_every_registered_monitor_passes(kind):
    check_monitor(MONITOR_KINDS[kind])


@dataclasses.dataclass(eq=False, kw_only=True)
class Jumpy(Monitor):
    """Broken on purpose: fires at the first sample it sees, and never forgets it has."""

    kind = "jumpy"
    default_component = "EPS"
    limit: float = parameter(1.0)

    def _reset(self) -> None:
        pass

    def _check(self, sample: Telemetry):  # type: ignore[no-untyped-def]
        if not getattr(self, "_fired", False):
            self._fired = True
            return self.symptom(sample, "first sample")
        return None


def test_check_monitor_catches_a_broken_one():
    with pytest.raises(CheckFailed, match="fires on nominal telemetry") as error:
        check_monitor(Jumpy)
    assert any("after reset()" in p for p in error.value.problems)


def decisors(robot, mdp):
    alpha = AlphaVectors(np.arange(robot.num_actions), mdp.Q)  # QMDP's vectors
    made = [make_decisor(name, robot, mdp=mdp, alpha=alpha,
                         threshold=0.3 if name[:2] in ("D-", "A-") else None)
            for name in DECISORS]
    return made + robot_baselines(robot)[0]


def test_every_registered_decisor_and_baseline_passes(robot, mdp):
    found = decisors(robot, mdp)
    assert {d.name for d in found} >= {*STRATEGIES, "NOMINAL", "ROUND-ROBIN"}
    for decisor in found:
        check_decisor(decisor, robot, beliefs=32)


def test_check_decisor_catches_a_batch_that_disagrees(robot, mdp):
    class Sloppy(type(make_decisor("MLS", robot, mdp=mdp))):  # type: ignore[misc]
        def decide_batch(self, beliefs):  # type: ignore[no-untyped-def]
            return np.zeros(len(beliefs), dtype=np.int64)

    with pytest.raises(CheckFailed, match="decide_batch\\(\\) disagrees with decide"):
        check_decisor(Sloppy(robot, mdp), robot)

    class Nameless(Sloppy):
        def decide(self, belief):  # type: ignore[no-untyped-def]
            return Decision(99, "?", "")

    with pytest.raises(CheckFailed, match="chose action 99"):
        check_decisor(Nameless(robot, mdp), robot)


def nominal(t: float, action: str) -> Telemetry:
    x = min(0.3 * t, 10.0)
    return Telemetry(t, x, 0.0, 0.0, 0.3, 0.0, 0.3, 0.0, np.array([[x, 0.0], [10.0, 0.0]]),
                     (10.0, 0.0))


def test_the_bundled_adapters_pass(robot):
    clock = SimulatedClock()
    check_adapter(FakeAdapter(clock, nominal, until=40.0), robot, clock, seconds=20.0)
    clock = SimulatedClock()
    result = check_adapter(BenchAdapter(load_scenario("blocked-corridor"), clock), robot, clock,
                           seconds=8.0)
    assert "FP" in result.actions


def test_check_adapter_catches_time_going_back_and_foreign_outcomes(robot):
    class Backwards(FakeAdapter):
        def telemetry(self):  # type: ignore[no-untyped-def]
            return [dataclasses.replace(s, t=100.0 - s.t) for s in super().telemetry()]

    clock = SimulatedClock()
    with pytest.raises(CheckFailed, match="went back in time"):
        check_adapter(Backwards(clock, nominal, until=40.0), robot, clock, seconds=10.0)
    clock = SimulatedClock()
    outcomes = {"FP": [(0.0, ActionOutcome(frozenset({"WHEELS"})))]}

    def blocked(t: float, action: str) -> Telemetry:
        return Telemetry(t, 1.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0,
                         np.array([[1.0, 0.0], [10.0, 0.0]]), (10.0, 0.0))

    adapter = FakeAdapter(clock, blocked, outcomes={a: outcomes["FP"] for a in robot.actions},
                          until=80.0)
    with pytest.raises(CheckFailed, match=r"reported \['WHEELS'\]"):
        check_adapter(adapter, robot, clock, seconds=60.0)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_every_registered_solver_passes(corpus_dir, name):
    tiger = load_model(corpus_dir / "tiger.95.pomdp")
    options = {} if name == "comdp" else {"time_limit": 1.0}
    check_solver(SOLVERS[name], tiger, **options)


def test_check_solver_catches_a_policy_that_is_not_greedy(corpus_dir):
    tiger = load_model(corpus_dir / "tiger.95.pomdp")

    def contrary(model):  # type: ignore[no-untyped-def]
        found = value_iteration(model)
        return dataclasses.replace(found, policy=np.argmin(found.Q, axis=0))

    with pytest.raises(CheckFailed, match="not greedy in Q"):
        check_solver(contrary, tiger)
