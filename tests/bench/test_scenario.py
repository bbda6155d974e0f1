"""Scenario files: every embedded one loads; bad ones raise ConfigError naming file and key."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from vigia.bench.scenario import Expectation, load_scenario, scenario_names, scenario_path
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
    ("[robot]\nmax_speed = true\n", "robot.max_speed must be a finite number"),
    ("[robot]\nlidar_beams = 2.5\n", "robot.lidar_beams must be a positive integer"),
    ("[robot]\nacceleration = [1.0]\n", "robot.acceleration must be a list of 2 finite numbers"),
    ("[[faults]]\nkind = 'motr'\nat = 1.0\n", "faults[0].kind must be one of"),
    ("[[faults]]\nkind = 'kidnap'\nat = 1.0\nplace = 'z'\n", "faults[0].place: unknown place"),
    ("[[obstacles]]\nbox = [1, 1, 0, 2]\n", "obstacles[0].box must be [x0, y0, x1, y1]"),
    ("time_limit = -5\n", "time_limit must be a finite number from 0"),
    ("step_time = 0\n", "step_time must be a finite number from 0.001 to 1"),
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


@pytest.mark.parametrize(("body", "where", "message"), [
    ('[[faults]]\nkind = "motor"\nat = 1.0\n\n[[faults]]\nkind = "motr"\nat = 2.0\n', ":9:1:",
     "faults[1].kind must be one of motor, kidnap, jump, heading, wrong-way, appear, disappear, "
     "move, got 'motr' (did you mean 'motor'?)"),
    ("time_limit = inf\n", ":4:14:", "time_limit = inf: expected a finite number"),
    ("[[obstacles]]\nbox = [0, 0, nan, 1]\n", ":5:14:",
     "obstacles[0].box[2] = nan: expected a finite number"),
    ('[[faults]]\nkind = "motor"\n', ":4:1:", "faults[0] needs exactly one trigger of at, near, "
     "after_task, after_recovery, got none"),
    ('[[faults]]\nkind = "motor"\nat = 1\nnear = "b"\n', ":7:1:", "got at, near"),
    ('[[faults]]\nkind = "motor"\nafter_recovery = "NPP"\n', ":6:1:", "(did you mean 'NP'?)"),
    ('[[faults]]\nkind = "kidnap"\nat = 1\npose = [0.5, 1.5]\n', ":7:1:",
     "faults[0].pose [0.5, 1.5] is in a wall"),
    ('[[obstacles]]\nname = "cart"\nbox = [1, 1, 2, 2]\n[[faults]]\nkind = "move"\nat = 1\n'
     'obstacle = "crat"\nby = [1, 0]\n', ":10:1:",
     "unknown obstacle 'crat' (did you mean 'cart'?)"),
    ('[expect]\ntasks = ["reached", "abandoned"]\n', ":5:1:",
     "expect.tasks must give one of reached, abandoned, wrong-place, unfinished for each of the "
     "1 goals"),
    ('[expect]\nactions = ["NP", "SENDHELP"]\n', ":5:1:", "'SENDHELP' is no recovery action"),
    ('[expect]\nno_recovery = true\nfirst = "NP"\n', ":5:1:", "contradicts"),
    ('split = "test"\n', ":4:1:", "split must be one of tuning, evaluation"),
    ("cell = 0\n", ":4:1:", "cell must be a finite number from 0.05 to 5"),
])
def test_errors_name_the_line_of_the_key(tmp_path: Path, body: str, where: str,
                                         message: str) -> None:
    path = _write(tmp_path, body)
    with pytest.raises(ConfigError) as error:
        load_scenario(path)
    assert str(error.value).startswith(path + where), str(error.value)
    assert message in str(error.value)


def test_a_floor_by_path_with_its_cell_size(tmp_path: Path) -> None:
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "ward.map").write_text("#######\n#a...b#\n#######\n")
    path = tmp_path / "s.toml"
    path.write_text('floor = "maps/ward.map"\ncell = 0.3\nstart = "a"\ngoals = ["b"]\n')
    scenario = load_scenario(str(path))
    assert scenario.floor.cell == 0.3 and scenario.floor.place("b") == pytest.approx((1.65, 0.45))
    path.write_text('floor = "maps/attic.map"\nstart = "a"\ngoals = ["b"]\n')
    with pytest.raises(ConfigError, match=r"s\.toml:1:1: floor 'maps/attic.map': there is no"):
        load_scenario(str(path))
    (tmp_path / "maps" / "bad.map").write_text("####\n#a@#\n####\n")
    path.write_text('floor = "maps/bad.map"\nstart = "a"\ngoals = ["a"]\n')
    with pytest.raises(ConfigError, match=r"s\.toml:1:1: floor 'maps/bad.map': .*bad\.map:2:3"):
        load_scenario(str(path))


def test_todays_files_keep_their_meaning(tmp_path: Path) -> None:
    """A file written for the bench before splits, triggers and the new [expect] clauses."""
    path = _write(tmp_path, '[[faults]]\nkind = "heading"\nat = 15.0\nheading = 40\n\n'
                            '[expect]\nends = "reached"\nactions = ["RL"]\n')
    scenario = load_scenario(path)
    assert scenario.split == "tuning"
    (fault,) = scenario.faults
    assert fault.kind == "heading" and fault.at == 15.0 and fault.heading == 40
    assert (fault.dx, fault.dy) == (0.0, 0.0)
    assert scenario.expect == Expectation(ends="reached", actions=("RL",))
    assert load_scenario(_write(tmp_path, "")).expect == Expectation(ends="reached")


def test_expectation_clauses_are_scored_each() -> None:
    expect = Expectation(ends=None, actions=("GO", "NP"), first="GO",
                         tasks=("reached", "abandoned"))
    held = expect.check("GU", ["reached", "abandoned"], ["GO", "MA", "NP", "GU"])
    assert held == {"actions": True, "first": True, "tasks": True}
    held = expect.check("time_limit", ["reached"], ["MA", "GO"])
    assert held == {"actions": False, "first": False, "tasks": False}  # one task unfinished
    assert Expectation(no_recovery=True).check("reached", ["reached"], []) == {
        "ends": True, "no_recovery": True}
    assert Expectation(no_recovery=True).check("reached", ["reached"], ["NP"])["no_recovery"] \
        is False


def test_every_embedded_scenario_states_its_split() -> None:
    names = scenario_names()
    for name in names:
        assert re.search(r'^split = "(tuning|evaluation)"$',
                         scenario_path(name).read_text(), re.M), name
    tuning, evaluation = scenario_names("tuning"), scenario_names("evaluation")
    assert set(STABLE) <= set(tuning) and sorted(tuning + evaluation) == names
    floors = {Path(load_scenario(n).floor.source).name for n in evaluation}
    assert floors == {"office.map", "hospital.map"}
    with pytest.raises(UnknownNameError, match="did you mean 'tuning'"):
        scenario_names("tunning")


def test_the_hospital_floor_has_narrow_doors_and_long_aisles() -> None:
    floor = load_scenario("hospital-nominal").floor
    assert floor.cell == 0.3 and floor.width > 25
    row = floor.walls[-13]  # the wall between the rooms and the main corridor
    gaps = [b - a for a, b in zip(np.flatnonzero(np.diff(np.r_[1, row, 1].astype(int)) == -1),
                                  np.flatnonzero(np.diff(np.r_[1, row, 1].astype(int)) == 1),
                                  strict=True)]
    assert gaps and all(g * floor.cell == pytest.approx(0.9) for g in gaps)
