"""Every public .POMDP file reads with its index's sizes, is consistent, and round-trips exactly."""

from __future__ import annotations

import csv
import os
import re
from pathlib import Path

import numpy as np
import pytest

from vigia.formats.cassandra import dump_pomdp, parse_pomdp, read_pomdp
from vigia.model import POMDP, check_consistency
from vigia.model.pomdp import differences

INDEX = Path(os.environ.get("VIGIA_SHARED", Path(__file__).resolve().parents[3] / "shared"),
             "pomdp", "index.tsv")
ROWS = list(csv.DictReader(INDEX.open(), delimiter="\t")) if INDEX.is_file() else [None]
#: Files this small are also read with every line through the token parser (no fast path).
ONE_LINE_LIMIT = 100_000


def assert_same_model(a: POMDP, b: POMDP) -> None:
    assert differences(a, b) == []
    np.testing.assert_array_equal(a.R, b.R)


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r["file"] if r else "corpus")
def test_corpus_file(corpus_dir, row):
    path = corpus_dir / row["file"]
    model = read_pomdp(path)
    sizes = (model.num_states, model.num_actions, model.num_observations)
    assert sizes == (int(row["states"]), int(row["actions"]), int(row["observations"]))
    assert model.discount == pytest.approx(float(row["discount"]), abs=5e-4)  # index: 3 places
    check_consistency(model)
    assert_same_model(model, parse_pomdp(dump_pomdp(model), "written"))
    text = path.read_text()
    if row["values"] == "cost":
        as_reward = parse_pomdp(re.sub(r"values\s*:\s*cost", "values: reward", text))
        np.testing.assert_array_equal(as_reward.rewards.value, -model.rewards.value)
    if len(text) < ONE_LINE_LIMIT:
        one_line = re.sub(r"#[^\n]*", "", text).replace("\r", " ").replace("\n", " ")
        assert_same_model(model, parse_pomdp(one_line, "one line"))
