"""The office floor: an ASCII occupancy map with named places, read once per scenario.

A floor file is a rectangle of characters, the first line the north wall: ``#`` is wall, ``.`` is
floor, a lowercase letter is floor with a place of that name (a start or a goal in scenarios). Each
character is a square ``cell`` metres wide; x grows east, y grows north, the origin is the
south-west corner. The border must be wall, so the robot cannot leave the map.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vigia.core.io import read_text
from vigia.errors import ParseError, UnknownNameError

WALL, FREE = "#", "."


@dataclass(frozen=True, eq=False)
class Floor:
    """Walls on a grid (``walls[row, col]``, row 0 the south edge) and named places in metres."""

    walls: np.ndarray
    cell: float
    places: dict[str, tuple[float, float]]
    source: str

    @property
    def width(self) -> float:
        return self.walls.shape[1] * self.cell

    @property
    def height(self) -> float:
        return self.walls.shape[0] * self.cell

    def place(self, name: str) -> tuple[float, float]:
        """The centre of the cell marked ``name``; an unknown name gets did-you-mean."""
        try:
            return self.places[name]
        except KeyError:
            raise UnknownNameError(f"place on {self.source}", name, sorted(self.places)) from None

    def is_wall(self, x: float, y: float) -> bool:
        col, row = int(x // self.cell), int(y // self.cell)
        rows, cols = self.walls.shape
        return not (0 <= row < rows and 0 <= col < cols) or bool(self.walls[row, col])

    def wall_boxes(self) -> list[tuple[float, float, float, float]]:
        """The walls as few axis-aligned boxes ``(x0, y0, x1, y1)``: runs of a row, merged down."""
        runs: dict[tuple[int, int], int] = {}  # (col0, col1) -> first row of an open box
        boxes: list[tuple[int, int, int, int]] = []
        rows = self.walls.shape[0]
        for row in range(rows + 1):
            here = set(_runs(self.walls[row])) if row < rows else set()
            for span in list(runs):
                if span not in here:
                    boxes.append((span[0], runs.pop(span), span[1], row))
            for span in here:
                runs.setdefault(span, row)
        c = self.cell
        return [(c0 * c, r0 * c, c1 * c, r1 * c) for c0, r0, c1, r1 in sorted(boxes)]


def _runs(row: np.ndarray) -> list[tuple[int, int]]:
    """Half-open column spans ``(start, stop)`` of consecutive True cells."""
    padded = np.concatenate(([False], row, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def parse_floor(text: str, source: str = "<string>", *, cell: float = 0.5) -> Floor:
    """A :class:`Floor` from the text of a floor file; bad input raises :class:`ParseError`."""
    lines = [line.rstrip("\n") for line in text.splitlines()]
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise ParseError(source, 1, 1, "an empty file", "rows of '#', '.' and place letters")
    width = len(lines[0])
    places: dict[str, tuple[float, float]] = {}
    walls = np.zeros((len(lines), width), dtype=bool)
    for number, line in enumerate(lines, start=1):
        if len(line) != width:
            raise ParseError(source, number, min(len(line), width) + 1,
                             f"a row of {len(line)} characters", f"{width} like the first row")
        row = len(lines) - number  # the first line is the north edge
        for col, char in enumerate(line):
            border = number in (1, len(lines)) or col in (0, width - 1)
            if char == WALL:
                walls[row, col] = True
            elif border:
                raise ParseError(source, number, col + 1, repr(char), "'#' on the border",
                                 "close the floor with walls so the robot cannot leave the map")
            elif char.islower() and char.isalpha():
                if char in places:
                    raise ParseError(source, number, col + 1, f"a second place {char!r}",
                                     "each place letter once")
                places[char] = ((col + 0.5) * cell, (row + 0.5) * cell)
            elif char != FREE:
                raise ParseError(source, number, col + 1, repr(char),
                                 "'#' (wall), '.' (floor) or a lowercase place letter")
    return Floor(walls, cell, places, source)


def read_floor(path: Path, *, cell: float = 0.5) -> Floor:
    return parse_floor(read_text(path, what="floor"), str(path), cell=cell)
