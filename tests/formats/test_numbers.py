"""Model numbers by name: every number of the robot model named once, written back exactly."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.errors import ConfigError, UnknownNameError
from vigia.formats.factored import parse_factored
from vigia.formats.lexer import tokenize
from vigia.formats.numbers import model_numbers, with_numbers
from vigia.model.robot import robot_text


def test_every_number_of_the_robot_model_has_one_name() -> None:
    text = robot_text()
    numbers = model_numbers(text)
    assert len(numbers) == sum(t.is_number for t in tokenize(text))
    assert len({n.name for n in numbers}) == len(numbers)
    by = {n.name: n.value for n in numbers}
    assert by["transition NNP FP arise"] == 0.015
    assert by["transition RT FP given PP clear"] == 0.0
    assert by["observation EPM FP RT"] == 0.7  # a noisy-OR parent on its own line
    assert by["observation EPS FP leak"] == 0.02
    assert (by["transition NNP GU to 1"], by["transition NNP GU to 2"]) == (0.99, 0.01)
    assert by["reward GU from !NNP|!NNA"] == -80.0


def test_writing_the_same_numbers_back_gives_the_same_model() -> None:
    text = robot_text()
    same = with_numbers(text, {n.name: n.value for n in model_numbers(text)})
    a, b = parse_factored(text).compile(), parse_factored(same).compile()
    for x, y in zip(a.T + a.O, b.T + b.O, strict=True):
        np.testing.assert_array_equal(np.asarray(x.todense() if hasattr(x, "todense") else x),
                                      np.asarray(y.todense() if hasattr(y, "todense") else y))


def test_one_changed_number_changes_only_that_number() -> None:
    text = robot_text()
    changed = with_numbers(text, {"observation EPM FP leak": 0.16})
    before = {n.name: n.value for n in model_numbers(text)}
    after = {n.name: n.value for n in model_numbers(changed)}
    assert {k for k in before if before[k] != after[k]} == {"observation EPM FP leak"}
    assert after["observation EPM FP leak"] == 0.16
    assert changed.count("\n") == text.count("\n")  # comments and layout kept


def test_an_unknown_name_says_the_closest() -> None:
    with pytest.raises(UnknownNameError, match="did you mean 'transition NNP FP arise'"):
        with_numbers(robot_text(), {"transition NNP FP arize": 0.1})


def test_a_number_that_is_not_finite_is_refused() -> None:
    with pytest.raises(ConfigError, match="not a finite number"):
        with_numbers(robot_text(), {"transition NNP FP arise": float("inf")})
