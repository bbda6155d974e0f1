"""ROS 2 without ROS: read rosbag2 recordings into telemetry, replay them under the supervisor,
and record supervised runs as rosbag2 (MCAP) for Foxglove and ``ros2 bag``; docs/ros.md."""

from vigia.ros.bag import BagError, Recording, Topics, read_bag
from vigia.ros.recorder import BagRecorder
from vigia.ros.replay import RecordedOutcomes, recorded_setup, replay

__all__ = ["BagError", "BagRecorder", "RecordedOutcomes", "Recording", "Topics", "read_bag",
           "recorded_setup", "replay"]
