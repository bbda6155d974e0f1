"""``vigia replay``: a recorded run in, its actions as JSON, trace and figure out; bad input out
as a message and status 2."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from vigia.cli import main
from vigia.formats.embedded import robot_model
from vigia.ros import BagRecorder
from vigia.ros import messages as m
from vigia.supervisor import (
    ActionOutcome,
    FakeAdapter,
    SimulatedClock,
    Supervisor,
    Telemetry,
    read_trace,
)


def blocked(seconds: float = 40.0) -> list[Telemetry]:
    """Driving along x at 0.3 m/s until a blockage at x = 4 holds the robot, wiggling."""
    path, goal = np.array([[0.0, 0.0], [10.0, 0.0]]), (10.0, 0.0)
    out = []
    for k in range(round(seconds * 10) + 1):
        t = k / 10
        x = min(4.0, 0.3 * t)
        out.append(Telemetry(t, x, 0.3 * math.sin(t) if x >= 4.0 else 0.0, 0.0, 0.3, 0.0, 0.3,
                             0.0, path, goal))
    return out


def nav2_bag(path, samples):  # type: ignore[no-untyped-def]
    """A bag as a Nav2 robot records it: odometry, commands, one plan and one goal."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        odom = w.add_connection("/odom", m.ODOMETRY, typestore=m.TYPESTORE)
        cmd = w.add_connection("/cmd_vel", m.TWIST, typestore=m.TYPESTORE)
        plan = w.add_connection("/plan", m.PATH, typestore=m.TYPESTORE)
        goal = w.add_connection("/goal_pose", m.POSE_STAMPED, typestore=m.TYPESTORE)
        s0 = samples[0]
        w.write(plan, 0, m.TYPESTORE.serialize_cdr(m.plan(0.0, s0.path), m.PATH))
        w.write(goal, 0, m.TYPESTORE.serialize_cdr(m.goal(0.0, s0.goal), m.POSE_STAMPED))
        for s in samples:
            ns = m.nanoseconds(s.t)
            w.write(cmd, ns, m.TYPESTORE.serialize_cdr(m.command(s), m.TWIST))
            w.write(odom, ns, m.TYPESTORE.serialize_cdr(m.odometry(s), m.ODOMETRY))
    return path


def replay_json(capsys, *args: str) -> dict:  # type: ignore[no-untyped-def]
    assert main(["replay", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_a_nav2_recording_gives_actions_recommendations_trace_and_figure(tmp_path, capsys):
    bag = nav2_bag(tmp_path / "robot", blocked())
    got = replay_json(capsys, str(bag), "--out", str(tmp_path / "out"))
    assert len(got["actions"]) == got["steps"] == 20 and got["duration"] == 40.0
    assert got["actions"][0] == "FP" and "GO" in got["actions"]
    assert got["recommendations"][0]["action"] == "GO"
    assert got["symptoms"][0]["monitor"] == "EPM" and got["replayed_outcomes"] is False
    assert got["topics"] == {"/odom": 401, "/cmd_vel": 401, "/plan": 1, "/goal_pose": 1}
    trace = read_trace(got["trace"])
    assert [r["action"] for r in trace if r["kind"] == "step"] == got["actions"]
    with open(got["figure"], "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_a_run_recorded_by_vigia_replays_to_its_own_actions(tmp_path, capsys):
    clock = SimulatedClock()
    adapter = FakeAdapter(clock, blocked(), outcomes={
        "GO": [(3.0, ActionOutcome())], "NP": [(2.0, ActionOutcome(frozenset({"ALT"})))]})
    live = Supervisor(robot_model(), adapter, clock=clock,
                      sinks=[BagRecorder(tmp_path / "live")]).run()
    got = replay_json(capsys, str(tmp_path / "live"), "--out", str(tmp_path / "out"))
    assert got["actions"] == live.actions and got["replayed_outcomes"] is True
    assert got["observations"] == [s.observation for s in live.steps]


def test_the_table_names_each_decision(tmp_path, capsys):
    bag = nav2_bag(tmp_path / "robot", blocked(30.0))
    assert main(["replay", str(bag), "--out", str(tmp_path / "out"), "--decisor", "QMDP"]) == 0
    out = capsys.readouterr().out
    assert "  t (s)  action  observed" in out and "EPM" in out
    assert "robot: 301 samples, 30.0 s" in out and "figure " in out


@pytest.mark.parametrize(("args", "message"), [
    (["nothere"], "nothere: no such bag"),
    (["BAG", "--odom", "/odometry"], "no odometry topic '/odometry'"),
    (["BAG", "--config", "CFG"], "unknown monitor kind 'EPZ'"),
    (["BAG", "--decisor", "MSL"], "unknown strategy 'MSL' (did you mean 'MLS'?)"),
])
def test_bad_input_is_a_message_and_status_2(tmp_path, capsys, args, message):
    bag = nav2_bag(tmp_path / "robot", blocked(2.0))
    config = tmp_path / "m.toml"
    config.write_text("[monitors.EPZ]\n")
    args = [{"BAG": str(bag), "CFG": str(config)}.get(a, a) for a in args]
    assert main(["replay", *args, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vigia replay: error: ") and message in err
