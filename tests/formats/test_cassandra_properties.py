"""Property: any valid small model, written and read back, is the same model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vigia.errors import ModelError
from vigia.formats.cassandra import RESERVED, dump_pomdp, parse_pomdp
from vigia.model import POMDP, WILDCARD, RewardRules
from vigia.model.pomdp import differences

#: Names that look like keywords, numbers or wildcards to a careless reader.
TRICKY = ["T0", "Reset", "uniformly", "start-1", "R_", "O-O", "e5", "E1", "inf", "nan",
          "x-1", "identity_", "Discount", "states2", "a--b", "z"]
names = st.lists(
    st.one_of(st.sampled_from(TRICKY),
              st.from_regex(r"[A-Za-z][A-Za-z0-9_\-]{0,5}", fullmatch=True)
              .filter(lambda n: n not in RESERVED)),
    min_size=1, max_size=5, unique=True)


def labels(draw, counted: bool) -> tuple[str, ...]:
    found = draw(names)
    return tuple(str(i) for i in range(len(found))) if counted else tuple(found)


def distribution(rng: np.random.Generator, n: int, zeros: float) -> np.ndarray:
    p = rng.random(n) * (rng.random(n) >= zeros)
    p[rng.integers(n)] += rng.random() + 0.01
    return p / p.sum()


@st.composite
def models(draw) -> tuple[POMDP, str]:
    states, actions, observations = (labels(draw, draw(st.booleans())) for _ in range(3))
    S, A, Z = len(states), len(actions), len(observations)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    zeros = draw(st.sampled_from([0.0, 0.5, 0.9]))
    T = tuple(np.array([distribution(rng, S, zeros) for _ in range(S)]) for _ in range(A))
    O = tuple(np.array([distribution(rng, Z, zeros) for _ in range(S)]) for _ in range(A))
    field = lambda n: st.one_of(st.just(WILDCARD), st.integers(0, n - 1))  # noqa: E731
    value = st.one_of(st.floats(-1e6, 1e6, allow_nan=False), st.sampled_from([0.1, -1e-300, 5e300]))
    rows = draw(st.lists(st.tuples(field(A), field(S), field(S), field(Z), value), max_size=8))
    discount = draw(st.one_of(st.floats(0, 1), st.sampled_from([0.0, 1.0, 0.95])))
    storage = draw(st.sampled_from(["dense", "sparse"]))
    model = POMDP(states, actions, observations, discount, distribution(rng, S, zeros), T, O,
                  RewardRules.from_rows(rows), "random")
    return model.with_storage(storage), storage


@settings(max_examples=60, deadline=None)
@given(models())
def test_written_models_read_back_unchanged(case):
    model, storage = case
    back = parse_pomdp(dump_pomdp(model), "written", storage=storage)
    assert differences(model, back) == []
    np.testing.assert_array_equal(model.R, back.R)


P = st.sampled_from([0.0, 0.25, 0.5, 1.0])


@st.composite
def statements(draw) -> tuple[list[str], np.ndarray]:
    """T statements of every form, and the T they leave (applied in order, the last one wins)."""
    S, A = draw(st.integers(1, 3)), draw(st.integers(1, 2))
    start = np.full(S, 1 / S)
    T = np.zeros((A, S, S))
    lines = []
    pick = lambda n: draw(st.one_of(st.just("*"), st.integers(0, n - 1).map(str)))  # noqa: E731
    at = lambda x: slice(None) if x == "*" else int(x)  # noqa: E731
    for _ in range(draw(st.integers(1, 8))):
        a, form = pick(A), draw(st.sampled_from(["entry", "row", "matrix"]))
        if form == "entry":
            s, s2, p = pick(S), pick(S), draw(P)
            lines.append(f"T: {a} : {s} : {s2} {p}")
            T[at(a), at(s), at(s2)] = p
            continue
        if form == "row":
            s = pick(S)
            kind = draw(st.sampled_from(["uniform", "reset", "numbers"]))
            row = {"uniform": np.full(S, 1 / S), "reset": start,
                   "numbers": np.array([draw(P) for _ in range(S)])}[kind]
            lines.append(f"T: {a} : {s} " + (kind if kind != "numbers" else
                                              " ".join(map(str, row))))
            T[at(a), at(s)] = row
            continue
        kind = draw(st.sampled_from(["uniform", "identity", "numbers"]))
        matrix = {"uniform": np.full((S, S), 1 / S), "identity": np.eye(S),
                  "numbers": np.array([[draw(P) for _ in range(S)] for _ in range(S)])}[kind]
        lines.append(f"T: {a}\n" + (kind if kind != "numbers" else
                                    "\n".join(" ".join(map(str, r)) for r in matrix)))
        T[at(a)] = matrix
    head = f"discount: 0.9\nstates: {S}\nactions: {A}\nobservations: 1\nstart: uniform\n"
    return [head, *lines, "O: * uniform"], T


@settings(max_examples=150, deadline=None)
@given(statements())
def test_the_last_statement_wins_as_in_order(case):
    lines, expected = case
    text = "\n".join(lines) + "\n"
    if np.all(np.abs(expected.sum(axis=2) - 1) <= 1e-9):
        model = parse_pomdp(text)
        np.testing.assert_array_equal(np.array([model.dense_T(a) for a in
                                                range(model.num_actions)]), expected)
    else:
        with pytest.raises(ModelError, match="sums to"):
            parse_pomdp(text)
