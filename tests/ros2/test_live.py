"""vigia over Fast DDS: ``vigia bench serve --ros`` and ``vigia supervise --ros`` as two processes.

The robot runs in lockstep with the supervisor's ticks (``--lockstep``, a bench-only mode: it
never steps past the time the supervisor waits for, and waits up to 30 wall seconds a step for
it), as fast as both can, and the supervisor steps on the robot's ``/clock``: a loaded machine
slows the run but does not change it, so the comparison with the in-process run of the same
scenario and seed is about the interfaces. What still differs, and the bounds the tests hold it
to (all in robot seconds):

- Move Away and Go Opening are the node's own velocity commands (the bench's behaviors in the
  in-process run): they start with the decision, the node sees their end at the tick it happens
  (the bench a tick later), and Go Opening steers by pure pursuit instead of the bench's squeeze;
- New Path over ROS is a keepout mask, half a second for the costmap to take it and the goal sent
  again (in process: the bench's two seconds of planning), and it marks only the disc;
- message timing: a sample's messages travel on different topics, so one can cross a tick on
  its way (the tick waits at most ``timeouts.settle`` for the odometry of its instant), which can
  move a symptom into the next Follow Path step.

So: the goal is reached, the recoveries are the same in the same order, each recovery's first
start is within ``START_BOUND`` (one Follow Path step and a tick, rounded up) of the in-process
one, and the task ends within ``END_BOUND`` (New Path's 1.5 s, one Follow Path step, a tick for
each recovery's end, rounded up). Measured (seed 0): invisible-obstacle GO at 48.0 s both, NP at
60.0 s (60.1 s in process), reached at 130.4 s (131.3 s); blocked-corridor no recovery, reached
at 98.1 s both.
"""

from __future__ import annotations

import os
import signal
import time

import pytest

from vigia.bench import load_scenario, run_scenario
from vigia.formats import load_model
from vigia.monitors import build_monitors
from vigia.supervisor import read_trace

#: One xdist worker runs the DDS tests one after another (``--dist loadgroup``): two lockstep
#: pairs side by side would only slow each other on a 2-core machine.
pytestmark = pytest.mark.xdist_group("dds")
START_BOUND = 2.5  # s of robot time
END_BOUND = 5.0  # s of robot time
#: The scenario runs' supervisor finds the robot gone after this many wall seconds without a
#: message: a loaded machine may hold the robot's process for seconds (in lockstep it is
#: silent while it waits for the supervisor, never longer than one step of its own).
PATIENT = 30.0
#: Wall seconds a whole scenario run may take (about 60 s on a quiet 2-core machine).
RUN_LIMIT = 600.0
#: The supervisor ends this soon (wall seconds) after the robot is killed: its ``timeouts.robot``
#: (3 s of wall time without a message), the tick that notices, the trace's end and the node's
#: shutdown, on a loaded machine.
KILL_BOUND = 12.0


def first_starts(steps: list[dict[str, object]]) -> dict[str, float]:
    starts: dict[str, float] = {}
    for s in steps:
        starts.setdefault(str(s["action"]), float(s["t_start"]))  # type: ignore[arg-type]
    starts.pop("FP", None)
    return starts


@pytest.mark.parametrize("name", ["blocked-corridor", "invisible-obstacle"])
def test_over_dds_the_robot_gets_the_in_process_recoveries(name: str, start_pair) -> None:  # type: ignore[no-untyped-def]
    pair = start_pair(name, robot_timeout=PATIENT)
    scenario = load_scenario(name)
    local = run_scenario(scenario, load_model(None), seed=0)  # while the pair starts
    summary = pair.finish(timeout=RUN_LIMIT)
    report = pair.robot_report()
    assert summary["stop_reason"] == "finished", summary["message"]
    assert summary["error"] is None
    assert summary["reached_goal"] and report["reached_goal"] and local.reached_goal
    assert summary["recoveries"] == local.recoveries  # (the scenario's [expect] is the bench's)
    [task] = summary["tasks"]
    assert task == report["tasks"][0] and task["ended"] == "reached"  # type: ignore[index]
    [local_task] = local.summary()["tasks"]  # type: ignore[misc]
    records = read_trace(pair.trace)
    assert records[0]["kind"] == "run" and records[-1]["kind"] == "end"
    assert [m["name"] for m in records[0]["monitors"]] == [  # type: ignore[index, union-attr]
        m.name for m in build_monitors(scenario.config, scenario.source)]  # the scenario's
    steps = [r for r in records if r["kind"] == "step"]
    assert [s["action"] for s in steps] == summary["actions"]
    over_dds = first_starts(steps)
    in_process = first_starts([{"action": s.action, "t_start": s.t_start}
                               for s in local.result.steps])
    assert over_dds.keys() == in_process.keys()
    for action, t in in_process.items():
        assert abs(over_dds[action] - t) <= START_BOUND, (action, over_dds[action], t)
    assert abs(float(task["t"]) - float(local_task["t"])) <= END_BOUND, (task, local_task)  # type: ignore[index]
    # the supervisor stopped at the end: no clock ran on past it
    assert abs(float(summary["duration"]) - float(report["duration"])) <= 0.5  # type: ignore[arg-type]


def test_a_killed_robot_ends_the_run_with_a_typed_reason_and_a_whole_trace(start_pair) -> None:  # type: ignore[no-untyped-def]
    pair = start_pair("blocked-corridor")
    deadline = time.monotonic() + 240  # wall: startup on a loaded machine
    while pair.steps() < 5:
        assert time.monotonic() < deadline and pair.supervisor.poll() is None, "no five steps"
        time.sleep(0.2)
    os.killpg(pair.robot.pid, signal.SIGKILL)
    killed = time.monotonic()
    summary = pair.finish(timeout=60)
    took = time.monotonic() - killed
    assert took <= KILL_BOUND, took
    assert summary["stop_reason"] == "adapter_error"
    assert summary["error"] == "RobotGoneError" and "no message from the robot" in str(
        summary["message"])
    records = read_trace(pair.trace)
    assert records[0]["kind"] == "run" and records[-1]["kind"] == "end"
    assert records[-1]["reason"] == "adapter_error"
    steps = [r for r in records if r["kind"] == "step"]
    assert len(steps) >= 5 and [s["action"] for s in steps] == summary["actions"]
    assert [s["index"] for s in steps] == list(range(len(steps)))
    assert pair.supervisor.returncode == 1
