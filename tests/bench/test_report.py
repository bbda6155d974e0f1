"""The bench's table: Wilson intervals, exact pair tests, and the same table for any workers."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from vigia.bench.report import Outcome, exact_p, pair, run_all, table, wilson
from vigia.errors import ConfigError, UnknownNameError

STRIP = "#########\n#.......#\n#.a...b.#\n#.......#\n#########\n"


def _outcome(navigator: str, seed: int, reached: bool, duration: float = 10.0,
             scenario: str = "s", recoveries: tuple[str, ...] = ()) -> Outcome:
    return Outcome(navigator, scenario, seed, reached, duration, "reached" if reached else "GU",
                   ("reached",) if reached else ("abandoned",), recoveries,
                   (("ends", reached),), 0.0)


def test_wilson_interval_known_values() -> None:
    assert wilson(0, 30) == pytest.approx((0.0, 0.1135), abs=1e-4)
    assert wilson(30, 30) == pytest.approx((0.8865, 1.0), abs=1e-4)
    assert wilson(15, 30) == pytest.approx((0.3315, 0.6685), abs=1e-4)
    assert wilson(0, 0) == (0.0, 1.0)


def test_exact_p_is_mcnemars_exact_test() -> None:
    assert exact_p(8, 0) == pytest.approx(2 / 2**8)
    assert exact_p(0, 0) == 1.0
    assert exact_p(5, 5) == 1.0
    assert exact_p(1, 9) == pytest.approx(exact_p(9, 1)) == pytest.approx(0.021484375)


def test_pairs_count_on_the_same_seeds_and_time_on_both_reached() -> None:
    a = [_outcome("A", 0, True, 10), _outcome("A", 1, True, 10), _outcome("A", 2, False),
         _outcome("A", 3, True, 20), _outcome("A", 4, True, 10.2)]
    b = [_outcome("B", 0, False), _outcome("B", 1, True, 15), _outcome("B", 2, True),
         _outcome("B", 3, True, 12), _outcome("B", 4, True, 10)]  # seed 4: a tie
    assert pair(a, b) == (1, 1, 1, 1)


def test_the_table_does_not_depend_on_the_order_of_outcomes() -> None:
    outcomes = [_outcome(n, s, (s + len(n)) % 3 > 0, 10 + s, scenario=c,
                         recoveries=("NP",) if s % 2 else ())
                for n in ("vigia-MLS", "nav2") for s in range(6) for c in ("x", "y")]
    splits, nominal = {"x": "evaluation", "y": "tuning"}, {"x": False, "y": True}
    text = table(outcomes, splits, nominal)
    assert table(outcomes[::-1], splits, nominal) == text
    assert "| x | evaluation | vigia-MLS |" in text and "| tuning | nav2 | 3/6 |" in text
    assert text.index("| x |") < text.index("| y |")  # the evaluation split first


def test_any_number_of_workers_gives_the_same_table(tmp_path: Path) -> None:
    (tmp_path / "strip.map").write_text(STRIP)
    path = tmp_path / "clear.toml"
    path.write_text('split = "evaluation"\nfloor = "strip.map"\ncell = 1.0\nstart = "a"\n'
                    'goals = ["b"]\ntime_limit = 30\n')
    seen: list[tuple[int, int]] = []
    one = run_all(["vigia-MLS", "nav2"], [str(path)], range(2), workers=1,
                  progress=lambda done, total: seen.append((done, total)))
    kept: list[Outcome] = []
    two = run_all(["vigia-MLS", "nav2"], [str(path)], range(2), workers=2, sink=kept.append)
    assert sorted(kept, key=lambda o: (o.seed, o.navigator)) == sorted(
        two, key=lambda o: (o.seed, o.navigator))
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert [(o.navigator, o.seed) for o in one] == [  # sorted, though handed out seed by seed
        ("vigia-MLS", 0), ("vigia-MLS", 1), ("nav2", 0), ("nav2", 1)]
    assert [dataclasses.replace(o, cpu=0.0) for o in one] == [
        dataclasses.replace(o, cpu=0.0) for o in two]
    assert table(one, {"clear": "evaluation"}, {"clear": True}) == table(
        two, {"clear": "evaluation"}, {"clear": True})
    assert all(o.reached and not o.recoveries and o.as_expected for o in one)


def test_bad_navigators_and_workers_are_refused() -> None:
    with pytest.raises(UnknownNameError, match="did you mean 'nav2'"):
        run_all(["nav3"], ["nominal"], range(1))
    with pytest.raises(ConfigError, match="--workers must be at least 1"):
        run_all(["nav2"], ["nominal"], range(1), workers=0)


def test_vigia_fitted_runs_mls_on_the_fitted_model(tmp_path: Path) -> None:
    (tmp_path / "strip.map").write_text(STRIP)
    path = tmp_path / "clear.toml"
    path.write_text('split = "tuning"\nfloor = "strip.map"\ncell = 1.0\nstart = "a"\n'
                    'goals = ["b"]\ntime_limit = 30\n')
    [outcome] = run_all(["vigia-fitted"], [str(path)], range(1))
    assert outcome.navigator == "vigia-fitted"
    assert outcome.reached and not outcome.recoveries and outcome.as_expected
