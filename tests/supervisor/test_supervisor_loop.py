"""The loop on the paper's model over a scripted robot: the paper's decisions, and failures."""

from __future__ import annotations

import dataclasses
import io
import json

import pytest

from vigia.belief import BeliefUpdater
from vigia.decision import MostLikelyState
from vigia.errors import ConfigError, ParseError
from vigia.model.joint import (
    component_marginals,
    observable_components,
    observation_components,
    observation_index,
)
from vigia.monitors import Monitor, MotionProgressMonitor, ProgressMonitor, load_monitors
from vigia.solvers.mdp import value_iteration
from vigia.supervisor import (
    ActionOutcome,
    AdapterError,
    FakeAdapter,
    JsonlTrace,
    SimulatedClock,
    StopReason,
    Supervisor,
    SupervisorConfig,
    Telemetry,
    read_trace,
)


def recoveries(actions: list[str]) -> list[str]:
    """The recovery actions in order, each run of repeats once."""
    out: list[str] = []
    for a in actions:
        if a != "FP" and (not out or out[-1] != a):
            out.append(a)
    return out


def test_blocked_corridor_takes_go_then_np_and_says_why(robot, corridor):
    clock, adapter = corridor()
    result = Supervisor(robot, adapter, clock=clock).run(seed=1)
    assert result.reason is StopReason.FINISHED
    assert recoveries(result.actions) == ["GO", "NP"]
    go = result.actions.index("GO")
    before, at_go, at_np = result.steps[go - 1], result.steps[go], result.steps[go + 1]
    assert "EPM" in before.observation and before.next_action == "GO"
    assert any(s.monitor == "EPM" and "progressed" in s.why for s in before.symptoms)
    assert at_go.ended_by == "outcome" and at_go.observation == "none"
    assert at_go.next_action == "NP" and at_go.top_states[0][0] == "NNP"
    assert at_go.marginals["NNP"] > before.marginals["NNP"]  # no opening: the path is blocked
    assert at_np.outcome == {"ALT"} and at_np.next_action == "FP"
    assert result.actions[go + 2:] == ["FP"] * (len(result.actions) - go - 2)
    assert adapter.commands[go] == (pytest.approx(before.t_end), "GO")


def test_clear_corridor_runs_fp_throughout_without_symptoms(robot, corridor):
    clock, adapter = corridor(blocked=False, until=45.0)
    result = Supervisor(robot, adapter, clock=clock).run()
    assert set(result.actions) == {"FP"} and result.duration == pytest.approx(45.0)
    assert all(not s.symptoms and s.observation == "none" for s in result.steps)
    assert all(s.t_end - s.t_start == pytest.approx(2.0) for s in result.steps[:-1])


def test_trace_is_json_lines_flushed_every_step(robot, corridor, tmp_path):
    path = tmp_path / "run" / "trace.jsonl"
    seen: list[int] = []

    class Peek:  # after the trace: the file already holds every step so far
        def begin(self, header): seen.append(len(read_trace(path)))
        def step(self, record): seen.append(len(read_trace(path)))
        def end(self, summary): pass

    clock, adapter = corridor(until=30.0)
    result = Supervisor(robot, adapter, clock=clock, sinks=[JsonlTrace(path), Peek()]).run(seed=3)
    assert seen == list(range(1, len(result.steps) + 2))
    records = read_trace(path)
    assert [r["kind"] for r in records] == ["run"] + ["step"] * len(result.steps) + ["end"]
    header, first, end = records[0], records[1], records[-1]
    assert header["first_action"] == "FP" and header["seed"] == 3 and header["decisor"] == "MLS"
    assert [m["name"] for m in header["monitors"]] == ["EPS", "EPM", "LD", "SD", "NVP", "watchdog"]
    assert set(first) >= {"action", "observation", "symptoms", "top_states", "marginals",
                          "next_action", "reason", "telemetry", "events"}
    assert first["telemetry"]["samples"] == 20 and first["telemetry"]["last"]["x"] == 0.6
    assert end["actions"] == result.actions and end["reason"] == "finished"
    gone = next(r for r in records if r["kind"] == "step" and r["next_action"] == "GO")
    assert gone["symptoms"][0]["why"].startswith("progressed")


def test_a_crash_keeps_every_line_written(robot, corridor, tmp_path):
    path = tmp_path / "trace.jsonl"
    clock, adapter = corridor()

    class Boom:
        def begin(self, header): pass
        def step(self, record):
            if record.index == 3:
                raise KeyboardInterrupt
        def end(self, summary): pass

    with pytest.raises(KeyboardInterrupt):
        Supervisor(robot, adapter, clock=clock, sinks=[JsonlTrace(path), Boom()]).run()
    records = read_trace(path)
    assert [r["kind"] for r in records] == ["run"] + ["step"] * 4 + ["end"]
    assert records[-1]["reason"] == "interrupted"


def test_a_trace_damaged_before_its_last_line_is_a_parse_error(tmp_path):
    path = tmp_path / "trace.jsonl"
    path.write_text('{"kind": "run", "t_start": 0}\n{"kind": "st\n{"kind": "end"}\n')
    with pytest.raises(ParseError, match=r"trace.jsonl:2:10: found '\"st', expected one JSON "
                                         r"object a line"):
        read_trace(path)
    path.write_text('{"kind": "run", "t_start": 0}\n{"kind": "st')  # cut by a crash
    assert read_trace(path) == [{"kind": "run", "t_start": 0}]


class Raising(Monitor):
    kind = "broken"
    default_component = "LD"

    def _reset(self) -> None:
        pass

    def _check(self, sample):  # type: ignore[no-untyped-def]
        if sample.t > 5:
            raise ZeroDivisionError("division by zero")
        return None


def test_a_monitor_that_raises_is_disabled_reported_and_the_loop_goes_on(robot, corridor):
    clock, adapter = corridor()
    monitors = [*load_monitors(), Raising()]
    result = Supervisor(robot, adapter, clock=clock, monitors=monitors).run()
    events = [(s.index, e) for s in result.steps for e in s.events]
    assert events == [(2, "monitor broken raised ZeroDivisionError: division by zero; "
                          "disabled for the rest of the run")]
    assert recoveries(result.actions) == ["GO", "NP"] and result.reason is StopReason.FINISHED


@pytest.mark.parametrize("hook", ["telemetry", "start", "poll_outcome", "finished"])
def test_an_adapter_that_raises_stops_the_run_with_a_typed_reason(robot, corridor, hook):
    clock, adapter = corridor()
    original = getattr(adapter, hook)

    def failing(*args):  # type: ignore[no-untyped-def]
        if clock.now() >= 19.0:
            raise AdapterError("the simulator went away")
        return original(*args)

    setattr(adapter, hook, failing)
    stream = io.StringIO()
    result = Supervisor(robot, adapter, clock=clock, sinks=[JsonlTrace(stream)]).run()
    assert result.reason is StopReason.ADAPTER_ERROR
    assert result.message == f"adapter {hook}() raised AdapterError: the simulator went away"
    end = json.loads(stream.getvalue().splitlines()[-1])
    assert end["kind"] == "end" and end["reason"] == "adapter_error"
    assert 0 < len(result.steps) < 13


def test_a_recovery_without_outcome_times_out_and_is_stopped(robot, corridor):
    stops: list[float] = []
    clock, adapter = corridor(until=100.0, outcomes=lambda action, started, now: None)
    adapter.stop = lambda: stops.append(clock.now())  # type: ignore[method-assign]
    config = SupervisorConfig(action_timeout={"GO": 4.0})
    result = Supervisor(robot, adapter, clock=clock, config=config).run(duration=70.0)
    go = next(s for s in result.steps if s.action == "GO")
    assert go.ended_by == "timeout" and go.t_end - go.t_start == pytest.approx(4.0)
    assert go.outcome_note == "no outcome in 4 s" and stops[0] == pytest.approx(go.t_end)
    nxt = result.steps[go.index + 1]
    assert nxt.action == "NP" and nxt.t_end - nxt.t_start == pytest.approx(30.0)  # default
    assert result.reason is StopReason.TIME_LIMIT and result.steps[-1].ended_by == "time_limit"


def test_an_fp_step_without_telemetry_only_predicts(robot):
    clock = SimulatedClock()
    samples = [Telemetry(t / 10, 0.03 * t, 0, 0, 0.3, 0, 0.3, 0, None, (10.0, 0.0))
               for t in range(20)] + [Telemetry(6.0, 1.8, 0, 0, 0.3, 0, 0.3, 0, None, (10.0, 0.0))]
    result = Supervisor(robot, FakeAdapter(clock, samples), clock=clock).run()
    assert [s.observation for s in result.steps] == ["none", "unobserved", "none"]
    assert result.steps[1].events == (
        "no usable telemetry in this step: the belief is only predicted",)
    updater = BeliefUpdater(robot)
    predicted = updater.predict(updater.update(robot.start, "FP", "none"), "FP")
    assert result.steps[1].marginals == pytest.approx(component_marginals(robot, predicted))


def test_an_impossible_observation_keeps_the_prediction_and_is_reported(robot, corridor):
    clock, adapter = corridor(outcomes={"GO": [(1.0, ActionOutcome(frozenset({"ALT"})))]})
    result = Supervisor(robot, adapter, clock=clock).run(duration=30.0)
    go = next(s for s in result.steps if s.action == "GO")
    assert go.observation == "ALT"
    assert "has probability 0 after action 'GO'" in go.events[0]
    assert "keeping the predicted belief" in go.events[0]


def test_a_sink_that_raises_is_dropped_and_reported(robot, corridor):
    class Full:
        def begin(self, header): pass
        def step(self, record): raise OSError(28, "No space left on device")
        def end(self, summary): pass

    clock, adapter = corridor(blocked=False, until=10.0)
    result = Supervisor(robot, adapter, clock=clock, sinks=[Full()]).run()
    message = "sink Full.step() raised OSError: [Errno 28] No space left on device; dropped"
    assert result.sink_errors[0].startswith(message)
    assert result.steps[1].events[0].startswith(message)


def test_monitors_restart_when_fp_resumes_after_a_recovery(robot, corridor):
    resets: list[float] = []

    class Counting(ProgressMonitor):
        def _reset(self) -> None:
            resets.append(clock.now())
            super()._reset()

    clock, adapter = corridor()
    result = Supervisor(robot, adapter, clock=clock,
                        monitors=[MotionProgressMonitor(), Counting()]).run()
    resumed = [s.t_start for s in result.steps
               if s.action == "FP" and s.index and result.steps[s.index - 1].action != "FP"]
    assert resets[2:] == pytest.approx(resumed) and len(resumed) >= 1


def test_configuration_errors(robot, corridor, tmp_path):
    clock, adapter = corridor()
    with pytest.raises(ConfigError, match=r"monitor EPS reports 'XYZ', which is no observation "
                                          r"component of robot.pomdp \(it has ALT, BO, EPM"):
        Supervisor(robot, adapter, clock=clock, monitors=[ProgressMonitor(component="XYZ")])
    with pytest.raises(ConfigError, match=r"fp_step .* must be at least one tick"):
        SupervisorConfig(tick=1.0, fp_step=0.5)
    with pytest.raises(ConfigError, match=r"action_timeout.GO must be a number above 0"):
        SupervisorConfig(action_timeout={"GO": 0})
    path = tmp_path / "s.toml"
    path.write_text("[supervisor]\nfp_stepp = 3\n")
    with pytest.raises(ConfigError, match=r"s.toml: \[supervisor\]: unknown setting 'fp_stepp' "
                                          r"\(did you mean 'fp_step'\?\)"):
        SupervisorConfig.load(path)
    path.write_text("[supervisor]\ntick = -1\n")
    with pytest.raises(ConfigError, match=r"s.toml: \[supervisor\].tick must be a number above"):
        SupervisorConfig.load(path)
    assert SupervisorConfig.load() == SupervisorConfig()


def test_a_failing_decisor_ends_the_trace_with_the_error_and_raises(robot, corridor):
    class Broken(MostLikelyState):
        def decide(self, belief):  # type: ignore[no-untyped-def]
            if belief[0] < 0.9:
                raise RuntimeError("no policy for this belief")
            return super().decide(belief)

    stream = io.StringIO()
    clock, adapter = corridor()
    decisor = Broken(robot, value_iteration(robot))
    with pytest.raises(RuntimeError, match="no policy"):
        Supervisor(robot, adapter, clock=clock, decisor=decisor, sinks=[JsonlTrace(stream)]).run()
    end = json.loads(stream.getvalue().splitlines()[-1])
    assert end["reason"] == "error"
    assert end["message"] == "the supervisor failed: RuntimeError: no policy for this belief"


def test_ignored_counts_are_per_run(robot):
    samples = [Telemetry(k / 10, 0, 0, 0, 0, 0, 0, 0) for k in range(10)] * 2
    monitors = load_monitors()  # the same monitors for two runs

    def run():  # type: ignore[no-untyped-def]
        clock = SimulatedClock()
        return Supervisor(robot, FakeAdapter(clock, samples), clock=clock,
                          monitors=monitors).run()

    first = run()
    assert first.ignored["EPS"] == {"out_of_order": 9, "duplicate": 1}
    assert run().ignored == first.ignored


def test_the_nominal_action_and_the_monitors_it_runs_come_from_the_model(robot, corridor):
    """No action name is built in: renamed, Follow Path is still the model's nominal (first)
    action with the monitors O lets it observe; where O says FP cannot produce EPM, the EPM
    monitor never runs."""
    clock, adapter = corridor()
    plain = Supervisor(robot, adapter, clock=clock).run(seed=1)
    renamed = dataclasses.replace(robot, actions=("NAV", *robot.actions[1:]))

    class Renaming(FakeAdapter):
        def start(self, action):  # the corridor's script knows FP
            super().start("FP" if action == "NAV" else action)

    clock, adapter = corridor(adapter=Renaming)
    result = Supervisor(renamed, adapter, clock=clock).run(seed=1)
    assert [a.replace("NAV", "FP") for a in result.actions] == plain.actions
    assert [s.observation for s in result.steps] == [s.observation for s in plain.steps]

    fp, O = robot.action_index("FP"), [robot.dense_O(a).copy() for a in range(7)]
    for z in range(robot.num_observations):
        parts = observation_components(robot, z)
        if "EPM" in parts:
            O[fp][:, observation_index(robot, parts - {"EPM"})] += O[fp][:, z]
            O[fp][:, z] = 0.0
    deaf = dataclasses.replace(robot, O=tuple(O))
    assert "EPM" not in observable_components(deaf, fp)
    clock, adapter = corridor()
    result = Supervisor(deaf, adapter, clock=clock).run(seed=1, duration=30.0)
    assert not any(s.monitor == "EPM" for step in result.steps for s in step.symptoms)
    assert any(s.monitor == "EPM" for step in plain.steps for s in step.symptoms)


def test_warming_up_changes_nothing_the_run_does(robot, corridor):
    clock, adapter = corridor()
    cold = Supervisor(robot, adapter, clock=clock).run()
    clock, adapter = corridor()
    warm = Supervisor(robot, adapter, clock=clock)
    warm.warm_up()
    again = warm.run()
    assert again.actions == cold.actions
    assert [s.top_states for s in again.steps] == [s.top_states for s in cold.steps]
