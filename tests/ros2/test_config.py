"""The live node's [ros] settings: Nav2's names by default, bad keys refused by name."""

from __future__ import annotations

from pathlib import Path

import pytest

from vigia.errors import ConfigError
from vigia.ros2.config import RosConfig


def test_defaults_are_nav2s_names() -> None:
    config = RosConfig.load(None)
    assert config.topics.odom == "/odom" and config.topics.goal == "/goal_pose"
    assert config.topics.status == "/navigate_to_pose/_action/status"
    assert config.services.cancel == "/navigate_to_pose/_action/cancel_goal"
    assert config.services.reinitialize == "/reinitialize_global_localization"
    assert config.qos["status"].durability == "transient_local"


def test_a_file_sets_names_qos_and_limits(tmp_path: Path) -> None:
    path = tmp_path / "robot.toml"
    path.write_text('[ros]\nnode = "vigia_x"\n[ros.topics]\nodom = "/robot/odom"\n'
                    '[ros.qos.odom]\nreliability = "reliable"\ndepth = 5\n'
                    "[ros.timeouts]\nrobot = 2\n[ros.actions]\ninitial_pose_spread = [1, 0.5]\n")
    config = RosConfig.load(path)
    assert config.node == "vigia_x" and config.topics.odom == "/robot/odom"
    assert config.qos["odom"].reliability == "reliable" and config.qos["odom"].depth == 5
    assert config.qos["scan"].reliability == "best_effort"  # the others keep their defaults
    assert config.timeouts.robot == 2.0 and config.actions.initial_pose_spread == (1.0, 0.5)


@pytest.mark.parametrize(("text", "message"), [
    ('[ros.topics]\nodm = "/x"\n', "unknown key 'odm' (did you mean 'odom'?)"),
    ("[ros.timeouts]\nrobbot = 1\n", "did you mean 'robot'?"),
    ("[ros.qos.skan]\ndepth = 1\n", "did you mean 'scan'?"),
    ('[ros.qos.scan]\nreliability = "sometimes"\n', "reliability must be reliable or"),
    ("[ros.qos.scan]\ndepth = 0\n", "depth must be a positive integer"),
    ('[ros.timeouts]\nrobot = "soon"\n', "[ros].timeouts.robot must be a number >= 0"),
    ('[ros.actions]\nrelocalize = "pray"\n', "relocalize must be reinitialize or initial_pose"),
    ("[ros.actions]\ninitial_pose_spread = [1]\n", "a list of 2 numbers"),
    ('[rox]\nnode = "x"\n', "unknown section [rox] (did you mean 'ros'?)"),
])
def test_bad_settings_are_refused_by_name(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        RosConfig.load(path)
    assert message in str(error.value) and str(path) in str(error.value)
