"""Fuzzing in the test suite: every seed reads; under CI (``CI=true``) a bounded run of the
harness and a hypothesis search over every reader, so that a regression fails the build."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vigia.fuzz import NASTY, Target, _peak_rss, fuzz_one, run, targets

CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
#: Seconds of the harness's own mutation loop, and hypothesis examples, in CI (<= 120 s in all).
CI_SECONDS, CI_EXAMPLES = 75.0, 300
#: The budget the fuzz runs under (as ``make fuzz``): small, so that no input takes long or much.
BUDGET = {"VIGIA_MEMORY_BUDGET": str(512 << 20), "VIGIA_TIME_BUDGET": "0.25"}


@pytest.fixture(scope="module")
def fuzzing(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[list[Target], Path]]:
    with pytest.MonkeyPatch.context() as patch:
        for key, value in BUDGET.items():
            patch.setenv(key, value)
        folder = tmp_path_factory.mktemp("fuzz")
        yield targets(folder), folder


def test_every_reader_reads_its_seeds(fuzzing):
    chosen, folder = fuzzing
    assert {t.name for t in chosen} == {"pomdp", "factored", "alpha", "policy", "config",
                                        "scenario", "floor", "script", "trace", "bag"}
    for t in chosen:
        assert t.seeds, t.name
        for seed in t.seeds[:3]:
            outcome, _, where = fuzz_one(t, seed, folder)
            assert outcome == "ok", (t.name, outcome, where)


@pytest.mark.skipif(not CI, reason="the bounded fuzz run is for CI (CI=true)")
def test_a_bounded_fuzz_run_finds_no_defect(monkeypatch):
    for key, value in BUDGET.items():
        monkeypatch.setenv(key, value)
    result = run(seconds=CI_SECONDS, seed=int(os.environ.get("GITHUB_RUN_NUMBER", "0")))
    assert result.inputs > 500
    assert not result.defects, [(n, o, d[:200], w) for n, o, d, w in result.defects[:3]]
    # what the run took above what the worker held before it stays within the budget it ran under
    assert result.peak_rss - result.start_rss < int(BUDGET["VIGIA_MEMORY_BUDGET"])


@pytest.mark.skipif(not CI, reason="the hypothesis search over the readers is for CI (CI=true)")
@settings(max_examples=CI_EXAMPLES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_no_reader_fails_but_with_a_vigia_error(fuzzing, data):
    chosen, folder = fuzzing
    target = data.draw(st.sampled_from(chosen), label="reader")
    seed = bytearray(data.draw(st.sampled_from(target.seeds), label="seed"))
    edits = data.draw(st.lists(st.tuples(st.integers(0, len(seed)), st.integers(0, 16),
                                         st.sampled_from(NASTY) | st.binary(max_size=8)),
                               max_size=4), label="edits")
    for at, width, value in edits:
        seed[at:at + width] = value
    outcome, _, where = fuzz_one(target, bytes(seed), folder)
    assert not outcome.startswith("crash") and outcome != "slow", (target.name, outcome, where)


def test_the_peak_memory_is_the_runs_own():
    """A worker that held a large block before the run: the run's peak leaves it out."""
    block = np.ones(96 << 20)  # 768 MiB, every page touched
    del block
    before = _peak_rss()
    result = run(inputs=20, only=["config"])
    assert before >= 768 << 20
    assert result.peak_rss < before - (512 << 20)
    assert result.start_rss > 0
