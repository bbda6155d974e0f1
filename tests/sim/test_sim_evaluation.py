"""evaluate(): rows, the K sweep, JSON schema and bad arguments."""

from __future__ import annotations

import json

import pytest

from vigia.errors import ConfigError, UnknownNameError
from vigia.sim.evaluation import THRESHOLDS, evaluate
from vigia.solvers.mdp import MDPConvergenceWarning

SOME = ["OMNI", "MLS", "QMDP", "D-QMDP", "A-MLS"]


@pytest.fixture(scope="module")
def tiger_evaluation(tiger_model):
    return evaluate(tiger_model, episodes=300, seed=3, strategies=SOME, sweep_episodes=40,
                    progress=False)


def test_rows_cover_every_strategy_and_start(tiger_evaluation) -> None:
    rows = tiger_evaluation.results
    assert [(r.strategy, r.start) for r in rows] == [
        (s, start) for start in ("nominal", "random") for s in SOME]
    assert all(r.episodes == 300 and r.ci95 > 0 for r in rows if r.strategy != "OMNI")
    for r in rows:
        assert (r.K is not None) == (r.strategy[:2] in ("D-", "A-"))


def test_best_k_is_chosen_on_the_sweep(tiger_evaluation) -> None:
    sweep = tiger_evaluation.sweep
    for start in ("nominal", "random"):
        for name in ("D-QMDP", "A-MLS"):
            tried = [r for r in sweep if (r.strategy, r.start) == (name, start)]
            assert [r.K for r in tried] == list(THRESHOLDS)
            assert all(r.episodes == 40 for r in tried)
            best = max(tried, key=lambda r: r.mean).K
            assert best == tiger_evaluation.row(name, start).K


def test_omni_is_above_the_rest(tiger_evaluation) -> None:
    for start in ("nominal", "random"):
        omni = tiger_evaluation.row("OMNI", start).mean
        assert all(omni >= r.mean for r in tiger_evaluation.results if r.start == start)


def test_json_schema(tiger_evaluation) -> None:
    found = json.loads(json.dumps(tiger_evaluation.to_json()))
    assert {"model", "discount", "seed", "episodes", "horizon", "tail_bound", "results",
            "sweep", "notes", "seconds"} <= set(found)
    for row in found["results"]:
        assert set(row) == {"strategy", "start", "mean", "ci95", "episodes", "K"}
        assert row["start"] in ("nominal", "random")
        assert isinstance(row["mean"], float) and isinstance(row["episodes"], int)
    assert found["notes"] and "left out" in found["notes"][0]


def test_json_of_an_undiscounted_model_is_strict(make_random_model) -> None:
    with pytest.warns(MDPConvergenceWarning):  # the COMDP of discount 1 has no bound either
        found = evaluate(make_random_model(2, discount=1.0), episodes=1, horizon=5,
                         strategies=["MLS"], progress=False)
    text = json.dumps(found.to_json(), allow_nan=False)
    assert json.loads(text)["tail_bound"] is None
    assert json.loads(text)["results"][0]["ci95"] is None  # one episode: no interval


def test_the_table_shows_every_strategy_and_k(tiger_evaluation) -> None:
    table = tiger_evaluation.table()
    lines = table.splitlines()
    assert len(lines) == 2 + len(SOME)
    assert "nominal mean ± 95% CI" in lines[0] and "random mean ± 95% CI" in lines[0]
    k = tiger_evaluation.row("D-QMDP", "random").K
    assert f"{k:g}" in next(line for line in lines if line.startswith("D-QMDP"))


def test_a_seed_reproduces_the_evaluation(tiger_model) -> None:
    runs = [evaluate(tiger_model, episodes=50, seed=8, strategies=["MLS", "D-MLS"],
                     sweep_episodes=20, progress=False) for _ in range(2)]
    assert runs[0].results == runs[1].results


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    ({"strategies": ["QMPD"]}, UnknownNameError, "did you mean 'QMDP'"),
    ({"strategies": ["ROUND-ROBIN"]}, UnknownNameError, "unknown strategy"),
    ({"starts": ["nominel"]}, UnknownNameError, "did you mean 'nominal'"),
    ({"episodes": 0}, ConfigError, "episodes must be at least 1"),
    ({"sweep_episodes": 0}, ConfigError, "sweep episodes"),
    ({"thresholds": ()}, ConfigError, "no entropy threshold K"),
    ({"strategies": []}, ConfigError, "nothing to evaluate"),
    ({"starts": ()}, ConfigError, "nothing to evaluate"),
    ({"thresholds": (1.5,), "strategies": ["D-MLS"]}, ConfigError, r"must lie in \[0, 1\]"),
])
def test_bad_arguments_are_typed_errors(tiger_model, kwargs, error, message) -> None:
    with pytest.raises(error, match=message):
        evaluate(tiger_model, progress=False, **kwargs)
