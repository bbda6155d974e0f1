"""The factored syntax: every form of statement, the errors at FILE:LINE:COL, and routing."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vigia.errors import ModelError, ParseError, VigiaError
from vigia.formats import load_factored, load_model
from vigia.formats.embedded import robot_factored
from vigia.formats.factored import dump_factored, is_factored, parse_factored, read_factored
from vigia.model.factored import (
    AnyOf,
    Component,
    FactoredModel,
    Literal,
    NoisyOr,
    ObservationRule,
    RewardRule,
    TransitionRule,
)

EVERY_FORM = """
# every statement form once
discount: 0.9
values: cost
actions: go fix
actions: wait
components: A C
component: B : lo mid hi
observation-components: X W
observation-component: Y : p q r
observable: go : X Y
observable: fix : W X
start: A 0.3 B 0.2 0.5 0.3

transition: A : go : arise 0.1 clear 0.2
transition: A : go given B=hi !C : persist
transition: B : * : 0.5 0.5 0 0 0.5 0.5 0 0 1
transition: B : fix wait given B!=lo : to 1 0 0
transition: C : fix : 0.9 0.1 0.3 0.7
transition: C : wait given !nominal : clear 1

observation: X : * : noisy-or leak 0.05 A 0.7 B=hi 0.4
observation: Y : go : 0.2 0.3 0.5
observation: Y : go given C : 0.6 0.2 0.2
observation: W : fix : 0.7
observation: W : fix given nominal : 0.9 0.1

reward: go : 1
reward: * from nominal to A : -2
reward: fix wait to !nominal : 0.5
reward: * from A|B=hi : 3
"""


def _by_hand() -> FactoredModel:
    return FactoredModel(
        components=(Component("A"), Component("C"), Component("B", ("lo", "mid", "hi"))),
        observation_components=(Component("X"), Component("W"), Component("Y", ("p", "q", "r"))),
        actions=("go", "fix", "wait"),
        observable={"go": ("X", "Y"), "fix": ("W", "X")},
        transitions=(
            TransitionRule("A", ("go",), np.array([[0.9, 0.1], [0.2, 0.8]])),
            TransitionRule("A", ("go",), np.eye(2),
                           (Literal("B", "hi"), Literal("C", negated=True))),
            TransitionRule("B", None, np.array([[0.5, 0.5, 0], [0, 0.5, 0.5], [0, 0, 1]])),
            TransitionRule("B", ("fix", "wait"), np.array([1.0, 0, 0]),
                           (Literal("B", "lo", negated=True),)),
            TransitionRule("C", ("fix",), np.array([[0.9, 0.1], [0.3, 0.7]])),
            TransitionRule("C", ("wait",), np.array([[1.0, 0], [1, 0]]),
                           (Literal(None, negated=True),)),
        ),
        observations=(
            ObservationRule("X", None, NoisyOr(0.05, ((Literal("A"), 0.7),
                                                      (Literal("B", "hi"), 0.4)))),
            ObservationRule("Y", ("go",), np.array([0.2, 0.3, 0.5])),
            ObservationRule("Y", ("go",), np.array([0.6, 0.2, 0.2]), (Literal("C"),)),
            ObservationRule("W", ("fix",), np.array([0.3, 0.7])),
            ObservationRule("W", ("fix",), np.array([0.9, 0.1]), (Literal(None),)),
        ),
        rewards=(RewardRule(("go",), -1.0), RewardRule(None, 2.0, (Literal(None),),
                                                       (Literal("A"),)),
                 RewardRule(("fix", "wait"), -0.5, (), (Literal(None, negated=True),)),
                 RewardRule(None, -3.0, (AnyOf((Literal("A"), Literal("B", "hi"))),))),
        discount=0.9,
        start={"A": [0.3], "B": [0.2, 0.5, 0.3]},
    )


def test_every_form_parses_to_the_model_built_by_hand():
    parsed = parse_factored(EVERY_FORM, "every.pomdp").compile()
    expected = _by_hand().compile()
    assert parsed.states == expected.states and parsed.observations == expected.observations
    assert parsed.source == "every.pomdp" and parsed.discount == 0.9
    np.testing.assert_allclose(parsed.start, expected.start)
    for a in range(3):
        np.testing.assert_allclose(parsed.dense_T(a), expected.dense_T(a))
        np.testing.assert_allclose(parsed.dense_O(a), expected.dense_O(a))
    np.testing.assert_allclose(parsed.R, expected.R)
    assert parsed.rewards.same_as(expected.rewards)


def test_start_forms():
    head = "discount: 1\nactions: a\ncomponents: A B\n"
    assert parse_factored(head).start == "nominal"
    assert parse_factored(head + "start: uniform").start == "uniform"
    assert parse_factored(head + "start: nominal").start == "nominal"
    assert parse_factored(head + "start: B 0.9 0.1").start == {"B": [0.9, 0.1]}


def test_factored_files_are_told_from_plain_ones_by_content():
    assert is_factored(EVERY_FORM)
    assert is_factored("# components: here\ncomponent: B : x y\n")
    assert not is_factored("discount: 0.9\nstates: components other\nT: a : components : "
                           "other 1.0\n")
    assert not is_factored("")


def test_plain_files_go_to_the_cassandra_reader(tmp_path):
    plain = tmp_path / "tiny.pomdp"
    plain.write_text("discount: 0.5\nvalues: reward\nstates: s0 s1\nactions: a\n"
                     "observations: o\nT: a\nidentity\nO: a\nuniform\nR: a : * : * : * 1\n")
    assert load_factored(plain) is None
    model = load_model(plain)
    assert model.states == ("s0", "s1") and model.discount == 0.5
    factored = tmp_path / "tiny.POMDP"
    factored.write_text(EVERY_FORM)
    assert load_model(factored).num_states == 12


def test_unreadable_files_are_a_clear_error(tmp_path):
    with pytest.raises(VigiaError, match=r"nowhere\.pomdp: cannot read the model"):
        load_model(tmp_path / "nowhere.pomdp")
    with pytest.raises(VigiaError, match=r"nowhere\.pomdp: cannot read the model"):
        read_factored(tmp_path / "nowhere.pomdp")


def test_read_factored_names_the_file(tmp_path):
    path = tmp_path / "m.pomdp"
    path.write_text("discount: 1\nactions: a\ncomponents: A\ntransition: A : a : arise 2\n")
    with pytest.raises(ParseError) as info:
        read_factored(path)
    assert str(info.value).startswith(f"{path}:4:27: found '2', expected P(A arises): "
                                      "probabilities in [0, 1]")


HEAD = ("discount: 1 actions: go fix\ncomponents: A B\ncomponent: M : x y z\n"
        "observation-components: X\nobservable: go : X\n")


@pytest.mark.parametrize(("text", "where", "message"), [
    ("transitoin: A : go : persist", "6:1", "did you mean 'transition'"),
    ("T: go : A : A 1", "6:1", "plain .POMDP statements"),
    ("transition: Q : go : persist", "6:13", "expected a state component (A, B, M)"),
    ("transition: AA : go : persist", "6:13", "did you mean 'A'"),
    ("transition: A : run : persist", "6:17", "expected '*' or an action (go, fix)"),
    ("transition: A : go : 0.5 0.6 0 1", "6:22", "each row must sum to 1"),
    ("transition: A : go : arise 1.5", "6:28", "P(A arises): probabilities in [0, 1]"),
    ("transition: A : go : clear x", "6:28", "expected P(A clears)"),
    ("transition: A : go : to 1.2 -0.2", "6:25", "probabilities in [0, 1]"),
    ("transition: A : go : to 0.5 0.6", "6:25", "each row must sum to 1"),
    ("start: M 0.5 0.6 0", "6:10", "each row must sum to 1"),
    ("start: A 1.5", "6:10", "probabilities in [0, 1]"),
    ("transition: A : go : to 1 0 0", "6:29", "too many numbers"),
    ("transition: A : go : arise .5", "6:28", "write a leading zero"),
    ("transition: M : go : arise 0.5", "6:22", "M is multi-valued"),
    ("transition: M : go : 1 0 0", "7:1", "the end of the file"),
    ("transition: A : go given M=w : persist", "6:26", "a value of M (x y z)"),
    ("transition: A : go given M : persist", "6:26", "write M=VALUE"),
    ("transition: A : go given Z : persist", "6:26", "a literal on a state component"),
    ("transition: A : go given A|Z : persist", "6:26", "a literal on a state component"),
    ("observation: X : fix : 0.5", "6:18", "an action that observes X"),
    ("observation: Q : go : 0.5", "6:14", "an observation component (X)"),
    ("observation: X : go : 0.5 0.5 0.5", "6:31", "too many numbers"),
    ("observation: X : go : noisy-or 0.1", "6:32", "expected 'leak'"),
    ("observation: X : go : noisy-or leak 0.1 A 1.1", "6:43", "probabilities in [0, 1]"),
    ("observation: X : go : noisy-or leak 0.1 Q 0.1", "6:41", "a literal on a state"),
    ("components: B", "6:13", "a new state component name (B is declared already)"),
    ("components: C_D", "6:13", "without '_'"),
    ("components: given", "6:13", "no keyword"),
    ("components:", "7:1", "one or more state component names"),
    ("component: N : x", "7:1", "two or more values of N"),
    ("component: N : x x", "6:18", "a new value name"),
    ("observable: go : X", "6:13", "go was listed before"),
    ("observable: fly : X", "6:13", "an action (go, fix)"),
    ("discount: 1.5", "6:11", "a discount in [0, 1]"),
    ("discount: high", "6:11", "the discount, a number in [0, 1]"),
    ("values: money", "6:9", "'reward' or 'cost'"),
    ("reward: go from A : x", "6:21", "the reward, a number"),
    ("reward: go to : 1", "6:15", "a literal"),
    ("start: A 0.5 0.5 0.5", "6:18", "too many numbers"),
    ("start: somewhere", "6:8", "'nominal', 'uniform' or a state component"),
])
def test_errors_point_at_file_line_col_and_say_what_was_expected(text, where, message):
    with pytest.raises(ParseError) as info:
        parse_factored(HEAD + text + "\n", "m.pomdp")
    assert str(info.value).startswith(f"m.pomdp:{where}: found "), str(info.value)
    assert message in str(info.value)


@pytest.mark.parametrize(("text", "message"), [
    ("discount: 0.5", "a 'components:' statement"),
    ("components: A", "an 'actions:' statement"),
    ("components: A actions: a", "a 'discount:' statement"),
])
def test_a_model_needs_components_and_actions(text, message):
    with pytest.raises(ParseError, match=message):
        parse_factored(text)


def test_an_uncovered_observable_component_is_a_model_error():
    model = parse_factored(HEAD + "observation: X : go given A : 0.5\n", "m.pomdp")
    with pytest.raises(ModelError, match=r"m\.pomdp: X is observable under go but no observation"
                                         r" rule covers the next state 'nominal'"):
        model.compile()


def _same_compiled(a: FactoredModel, b: FactoredModel) -> None:
    x, y = a.compile(), b.compile()
    assert (x.states, x.actions, x.observations, x.discount) == (
        y.states, y.actions, y.observations, y.discount)
    np.testing.assert_array_equal(x.start, y.start)
    for k in range(x.num_actions):
        np.testing.assert_array_equal(x.dense_T(k), y.dense_T(k))
        np.testing.assert_array_equal(x.dense_O(k), y.dense_O(k))
    assert x.rewards.same_as(y.rewards)


def test_dump_reads_back_to_the_same_model():
    for model in (robot_factored(), _by_hand(), parse_factored(EVERY_FORM)):
        text = dump_factored(model)
        _same_compiled(parse_factored(text), model)
        assert dump_factored(parse_factored(text, model.source)) == text
    robot = dump_factored(robot_factored())
    assert "components: NNP HP RT PP WD LST NNA\n" in robot
    assert "transition: NNP : FP : arise 0.015 clear 0.05\n" in robot
    assert "transition: NNP : NP given NNA : persist\n" in robot
    assert "transition: NNP : GU : to 0.99 0.01\n" in robot
    assert "reward: * from NNP|HP|RT|PP|WD|LST to !NNP !HP !RT !PP !WD !LST : 20.0\n" in robot
    assert "component: B : lo mid hi\n" in dump_factored(_by_hand())


WORDS = ["discount", "actions", "components", "component", "observation-components",
         "observable", "start", "transition", "observation", "reward", "given", "from", "to",
         "persist", "arise", "clear", "noisy-or", "leak", "nominal", "!nominal", "uniform", "*",
         "go", "fix", "A", "B", "!A", "M=x", "A|B", "X", ":", ":", ":", "0.5", "1", "0", "2",
         "-1", ".5", "x", "y", "values", "cost", "\n"]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(WORDS), max_size=40))
def test_any_text_gives_a_model_or_a_typed_error(words):
    text = HEAD + " ".join(words)
    with contextlib.suppress(VigiaError):  # a typed error is fine; anything else fails
        parse_factored(text, "fuzz.pomdp").compile()
