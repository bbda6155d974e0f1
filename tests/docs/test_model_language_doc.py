"""docs/model-language.md: every example block parses, compiles and says what the page says."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from vigia.decision import solved_decisor
from vigia.errors import ParseError
from vigia.explain import parse_script, replay
from vigia.formats.embedded import robot_factored, robot_model
from vigia.formats.factored import parse_factored
from vigia.model.pomdp import consistency_problems
from vigia.model.robot import robot_text

DOC = Path(__file__).resolve().parents[2] / "docs" / "model-language.md"
BLOCK = re.compile(r"^```([^\n]*)\n(.*?)^```$", re.S | re.M)


def _blocks(kind: str) -> list[str]:
    return [body for info, body in BLOCK.findall(DOC.read_text()) if info.strip() == kind]


def _code(line: str) -> str:
    return line.split("#", 1)[0].strip()


def test_the_page_has_examples_of_every_kind():
    assert len(_blocks("pomdp robot")) >= 6
    assert _blocks("pomdp") and _blocks("pomdp error") and _blocks("toml")


def test_robot_excerpts_are_the_embedded_file_verbatim_and_parse_together():
    shipped = set(robot_text().splitlines())
    excerpts = _blocks("pomdp robot")
    for block in excerpts:
        for line in block.splitlines():
            assert not line.strip() or line in shipped, f"not in robot.pomdp: {line!r}"
    # The excerpts, in order, are a model of their own: the preamble declares what rules use.
    model = parse_factored("".join(excerpts), "<doc>").compile()
    assert model.states == robot_model().states
    assert model.observations == robot_model().observations
    assert consistency_problems(model) == []


def test_robot_excerpt_rules_mean_what_they_mean_in_the_file():
    excerpt_rules = {_code(line) for block in _blocks("pomdp robot")
                     for line in block.splitlines() if _code(line)}
    file_rules = {_code(line) for line in robot_text().splitlines() if _code(line)}
    assert excerpt_rules <= file_rules
    assert robot_factored().stated_numbers() == 173  # the number the page quotes


@pytest.mark.parametrize("block", _blocks("pomdp"))
def test_standalone_examples_compile_to_consistent_models(block):
    model = parse_factored(block, "<doc>").compile()
    assert consistency_problems(model) == []


def test_error_examples_give_the_messages_shown():
    errors = _blocks("pomdp error")
    texts = [b for info, b in BLOCK.findall(DOC.read_text()) if info.strip() == "text"]
    assert len(texts) == len(errors)
    for block, shown in zip(errors, texts, strict=True):
        with pytest.raises(ParseError) as info:
            parse_factored(block, "<doc>")
        assert str(info.value) == shown.rstrip("\n")


def test_the_script_example_runs_as_it_expects():
    (block,) = _blocks("toml")
    script = parse_script(block, "<doc>")
    model = robot_model()
    actions = tuple(s.action for s in replay(script, model, solved_decisor(script.decisor, model)))
    assert actions == script.expect
