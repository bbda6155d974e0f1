"""The floor map: parsing, places, wall boxes, and the errors of bad files."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.bench.floor import parse_floor, read_floor
from vigia.bench.scenario import scenario_path
from vigia.errors import ParseError, UnknownNameError

SMALL = "#####\n#a..#\n#.#b#\n#####\n"


def test_parse_places_and_orientation() -> None:
    floor = parse_floor(SMALL, cell=1.0)
    assert floor.walls.shape == (4, 5)
    assert floor.place("a") == (1.5, 2.5)  # first text line is the north edge
    assert floor.place("b") == (3.5, 1.5)
    assert floor.is_wall(2.5, 1.5) and not floor.is_wall(1.5, 1.5) and floor.is_wall(-1, 1)


def test_wall_boxes_cover_exactly_the_walls() -> None:
    floor = read_floor(scenario_path("nominal").parent / "office.map")
    covered = np.zeros_like(floor.walls)
    for x0, y0, x1, y1 in floor.wall_boxes():
        c = floor.cell
        covered[round(y0 / c):round(y1 / c), round(x0 / c):round(x1 / c)] |= True
    assert np.array_equal(covered, floor.walls)
    assert len(floor.wall_boxes()) < floor.walls.sum() / 10


@pytest.mark.parametrize(("text", "where", "what"), [
    ("####\n#.#\n####\n", ":2:4:", "a row of 3 characters"),
    ("####\n#.@#\n####\n", ":2:3:", "'@'"),
    ("####\n..a#\n####\n", ":2:1:", "'#' on the border"),
    ("#####\n#a.a#\n#####\n", ":2:4:", "a second place 'a'"),
    ("\n\n", ":1:1:", "an empty file"),
])
def test_bad_floors_name_the_place(text: str, where: str, what: str) -> None:
    with pytest.raises(ParseError) as error:
        parse_floor(text, "f.map")
    assert f"f.map{where}" in str(error.value) and what in str(error.value)


def test_unknown_place_lists_the_known() -> None:
    with pytest.raises(UnknownNameError, match=r"unknown place .* 'q'; known: a, b"):
        parse_floor(SMALL).place("q")
