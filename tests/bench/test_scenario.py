"""Scenario files: every embedded one loads; bad ones raise ConfigError naming file and key."""

from __future__ import annotations

from pathlib import Path

import pytest

from vigia.bench.scenario import load_scenario, scenario_names
from vigia.errors import ConfigError, UnknownNameError

STABLE = ("nominal", "blocked-corridor", "blocked-no-alternative", "invisible-obstacle", "lost",
          "kidnapped", "wrong-direction", "degraded-motor", "local-minimum")


def test_the_stable_names_exist_and_load() -> None:
    names = scenario_names()
    assert set(STABLE) <= set(names)
    assert sum(n.startswith("nominal") for n in names) >= 3
    for name in names:
        scenario = load_scenario(name)
        assert scenario.goals and scenario.description
        assert "EPS" in scenario.config["monitors"]


def test_unknown_scenario_suggests() -> None:
    with pytest.raises(UnknownNameError, match="did you mean 'blocked-corridor'"):
        load_scenario("blocked-coridor")


def _write(tmp_path: Path, body: str) -> str:
    (tmp_path / "office.map").write_text("#####\n#a.b#\n#####\n")
    path = tmp_path / "s.toml"
    path.write_text('floor = "office"\nstart = "a"\ngoals = ["b"]\n' + body)
    return str(path)


@pytest.mark.parametrize(("body", "message"), [
    ("speed = 3\n", "unknown key 'speed'"),
    ("[robot]\nmax_sped = 1.0\n", "unknown key robot.max_sped (did you mean 'max_speed'?)"),
    ("[robot]\nmax_speed = true\n", "robot.max_speed must be a number"),
    ("[robot]\nlidar_beams = 2.5\n", "robot.lidar_beams must be a positive integer"),
    ("[robot]\nacceleration = [1.0]\n", "robot.acceleration must be a list of 2 numbers"),
    ("[[faults]]\nkind = 'motr'\nat = 1.0\n", "faults[0].kind must be one of"),
    ("[[faults]]\nkind = 'kidnap'\nat = 1.0\nplace = 'z'\n", "faults[0].place: unknown place"),
    ("[[obstacles]]\nbox = [1, 1, 0, 2]\n", "obstacles[0].box must be [x0, y0, x1, y1]"),
    ("time_limit = -5\n", "time_limit must be a number from 0"),
    ("step_time = 0\n", "step_time must be a number from 0.001 to 1"),
    ("[expect]\nends = 'home'\n", "expect.ends must be one of reached, GU"),
    ("[expect]\nactons = ['NP']\n", "unknown key expect.actons (did you mean 'actions'?)"),
    ("[[faults]]\nkind = 'motor'\nat = 1.0\nfacter = 0.5\n",
     "unknown key faults[0].facter (did you mean 'factor'?)"),
    ("[[obstacles]]\nbox = [1, 1, 2, 2]\nvisibel = false\n",
     "unknown key obstacles[0].visibel (did you mean 'visible'?)"),
    ("[monitors.EPS]\nradius = 0.3\n", None),
])
def test_bad_keys_are_named(tmp_path: Path, body: str, message: str | None) -> None:
    path = _write(tmp_path, body)
    if message is None:
        assert load_scenario(path).config["monitors"]["EPS"]["radius"] == 0.3
        return
    with pytest.raises(ConfigError) as error:
        load_scenario(path)
    assert str(error.value).startswith(path) and message in str(error.value)


def test_goals_must_be_place_letters(tmp_path: Path) -> None:
    path = _write(tmp_path, "")
    Path(path).write_text('floor = "office"\nstart = "a"\ngoals = [3]\n')
    with pytest.raises(ConfigError, match=r"goals must be a non-empty list of place letters"):
        load_scenario(path)


def test_bad_toml_names_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text('start = "a"\ngoals = [\n')
    with pytest.raises(ConfigError, match=r"broken.toml:3:1: not valid TOML"):
        load_scenario(str(path))


def test_missing_file_and_floor(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such scenario file"):
        load_scenario(str(tmp_path / "none.toml"))
    path = tmp_path / "s.toml"
    path.write_text('floor = "attic"\nstart = "a"\ngoals = ["b"]\n')
    with pytest.raises(ConfigError, match=r"there is no attic\.map"):
        load_scenario(str(path))
