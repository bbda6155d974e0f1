"""Reading rosbag2 recordings in both storages, and every way a bag can be broken."""

from __future__ import annotations

import math
import os
import shutil
import sqlite3

import numpy as np
import pytest

from vigia.ros import BagError, Topics, read_bag
from vigia.ros.messages import ODOMETRY

STORAGES = ["mcap", "sqlite3"]


@pytest.mark.parametrize("storage", STORAGES)
def test_a_nav2_bag_becomes_telemetry(tmp_path, write_bag, corridor_telemetry, storage):
    samples = corridor_telemetry(20.0)
    bag = read_bag(write_bag(tmp_path / "run", samples, storage=storage, blob=True))
    assert len(bag.samples) == len(samples) == 201
    for got, want in zip(bag.samples, samples, strict=True):
        assert (got.x, got.y, got.v, got.v_cmd) == (want.x, want.y, want.v, want.v_cmd)
        assert (got.t, got.theta) == pytest.approx((want.t, want.theta), abs=1e-9)
        np.testing.assert_array_equal(got.path, want.path)
        assert got.goal == want.goal
    assert bag.counts == {"/odom": 201, "/cmd_vel": 201, "/plan": 1, "/goal_pose": 1}
    assert bag.skipped == {"/acme/blob": "acme_msgs/msg/Blob: not a topic vigia reads"}
    assert bag.warnings == () and bag.run is None and bag.steps == ()


def test_stamped_commands_are_read_too(tmp_path, write_bag, corridor_telemetry):
    bag = read_bag(write_bag(tmp_path / "run", corridor_telemetry(2.0), stamped_cmd=True))
    assert [s.v_cmd for s in bag.samples] == [0.3] * 21


def test_a_map_frame_estimate_carries_the_odometry_into_the_map(tmp_path, write_bag,
                                                                corridor_telemetry):
    samples = corridor_telemetry(5.0)
    bag = read_bag(write_bag(tmp_path / "run", samples, map_to_odom=(2.0, -1.0, 0.7)))
    assert bag.warnings == ("4 odometry sample(s) before the first pose estimate on /amcl_pose "
                            "keep the odometry frame",)
    for got, want in zip(bag.samples[4:], samples[4:], strict=True):
        assert (got.x, got.y, got.theta) == pytest.approx((want.x, want.y, want.theta), abs=1e-9)
    assert bag.samples[0].x != pytest.approx(samples[0].x)


def test_odometry_and_plan_in_different_frames_without_estimate_is_said(tmp_path, write_bag,
                                                                       corridor_telemetry):
    folder = write_bag(tmp_path / "run", corridor_telemetry(2.0), map_to_odom=(2.0, -1.0, 0.7),
                       amcl=False)
    assert read_bag(folder).warnings == (
        "the odometry is in frame 'odom' and the plan in 'map', and there is no pose estimate "
        "(/amcl_pose): progress along the plan is measured across frames; pass --pose TOPIC",)


def test_the_bag_file_itself_can_be_named(tmp_path, write_bag, corridor_telemetry):
    folder = write_bag(tmp_path / "run", corridor_telemetry(2.0))
    assert len(read_bag(folder / "run.mcap").samples) == 21


def test_topic_names_are_configurable(tmp_path, write_bag, corridor_telemetry):
    folder = write_bag(tmp_path / "run", corridor_telemetry(2.0), odom="/robot/odom",
                       cmd_vel="/robot/cmd_vel")
    with pytest.raises(BagError, match=r"no odometry topic '/odom' .*odometry is on "
                                       r"/robot/odom: pass --odom TOPIC"):
        read_bag(folder)
    bag = read_bag(folder, topics=Topics(odom="/robot/odom", cmd_vel="/robot/cmd_vel"))
    assert len(bag.samples) == 21 and bag.samples[5].v_cmd == 0.3


def test_without_a_goal_topic_the_goal_is_the_end_of_the_plan(tmp_path, write_bag,
                                                              corridor_telemetry):
    bag = read_bag(write_bag(tmp_path / "run", corridor_telemetry(2.0), goal=None))
    assert bag.warnings[0].startswith("no goal topic '/goal_pose': the goal is taken as the end "
                                      "of the plan")
    assert all(s.goal == (10.0, 0.0) for s in bag.samples)


def test_missing_command_plan_and_goal_are_stated_degradations(tmp_path, write_bag,
                                                               corridor_telemetry):
    folder = write_bag(tmp_path / "run", corridor_telemetry(2.0), cmd_vel=None, plan=None,
                       goal=None)
    bag = read_bag(folder)
    assert [w.split(":")[0] for w in bag.warnings] == [
        "no command topic '/cmd_vel'", "no plan topic '/plan'", "no goal topic '/goal_pose'"]
    assert all(math.isnan(s.v_cmd) and s.path is None and s.goal is None for s in bag.samples)


def test_no_odometry_at_all(tmp_path, write_bag, corridor_telemetry):
    folder = write_bag(tmp_path / "run", corridor_telemetry(1.0), odom="/odometry",
                       odom_type="acme_msgs/msg/Blob")
    with pytest.raises(BagError, match=r"no odometry topic '/odom' \(did you mean '/odometry'\?"
                                       r"\); it holds no nav_msgs/msg/Odometry at all"):
        read_bag(folder)


def test_a_topic_of_the_wrong_type_is_an_error(tmp_path, write_bag, corridor_telemetry):
    folder = write_bag(tmp_path / "run", corridor_telemetry(1.0), odom_type="acme_msgs/msg/Blob")
    with pytest.raises(BagError, match=rf"topic /odom has type acme_msgs/msg/Blob, expected "
                                       rf"{ODOMETRY}"):
        read_bag(folder)


@pytest.mark.parametrize(("storage", "message"), [
    ("mcap", r"run.mcap: the recording was cut before its first whole chunk"),
    ("sqlite3", r"cannot read the bag: ReaderError: .*malformed .*is it truncated")])
def test_a_truncated_bag_is_an_error_that_says_so(tmp_path, write_bag, corridor_telemetry,
                                                  storage, message):
    folder = write_bag(tmp_path / "run", corridor_telemetry(20.0), storage=storage)
    data = next(f for f in folder.iterdir() if f.suffix in (".mcap", ".db3"))
    with open(data, "r+b") as f:
        f.truncate(os.path.getsize(data) // 2)
    with pytest.raises(BagError, match=message):
        read_bag(folder)


def test_missing_metadata_reads_the_one_storage_file_and_says_so(tmp_path, write_bag,
                                                                 corridor_telemetry):
    folder = write_bag(tmp_path / "run", corridor_telemetry(1.0))
    (folder / "metadata.yaml").unlink()
    bag = read_bag(folder)
    assert len(bag.samples) == 11
    assert bag.warnings == ("no metadata.yaml (the recording was not closed): read run.mcap "
                            "alone",)
    (folder / "other.mcap").write_bytes(b"")
    with pytest.raises(BagError, match=r"no metadata.yaml and 2 storage files .*ros2 bag reindex"):
        read_bag(folder)
    with pytest.raises(BagError, match=r"nothere: no such bag"):
        read_bag(tmp_path / "nothere")


def test_a_cut_bag_that_still_opens_lists_what_is_missing(tmp_path, write_bag,
                                                         corridor_telemetry):
    folder = write_bag(tmp_path / "run", corridor_telemetry(5.0), storage="sqlite3")
    copy = shutil.copytree(folder, tmp_path / "cut")
    with sqlite3.connect(copy / "run.db3") as db:
        db.execute("DELETE FROM messages WHERE timestamp > 3000000000")
    bag = read_bag(copy)
    assert len(bag.samples) == 31
    assert bag.warnings == ("fewer messages than the metadata lists (the bag was cut short?): "
                            "/cmd_vel 20 missing, /odom 20 missing",)


def test_a_clock_jumping_back_is_an_error_unless_replayed_by_log_time(tmp_path, write_bag,
                                                                      corridor_telemetry):
    reset = write_bag(tmp_path / "run", corridor_telemetry(10.0),
                      stamp_offset=lambda t: -5.0 if t >= 6.0 else 0.0)
    with pytest.raises(BagError, match=r"the stamps of /odom jump back 4.900 s at log time "
                                       r"6.000 s .*mixes two clocks.*--time log"):
        read_bag(reset)
    by_log = read_bag(reset, time="log")
    assert [s.t for s in by_log.samples] == pytest.approx([k / 10 for k in range(101)])


def test_a_clock_jumping_forward_is_listed_and_small_steps_back_pass(tmp_path, write_bag,
                                                                     corridor_telemetry):
    jumpy = write_bag(tmp_path / "run", corridor_telemetry(10.0),
                      stamp_offset=lambda t: 3.0 if t >= 6.0 else (-0.3 if t == 2.0 else 0.0))
    bag = read_bag(jumpy)
    assert bag.warnings == ("1 forward jump(s) of the clock longer than 1 s (5.900 s -> "
                            "9.000 s): the monitors restart after each",)
    assert bag.samples[20].t == pytest.approx(1.7)  # a late stamp, left for the monitors
