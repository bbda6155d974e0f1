"""Cassandra's .POMDP format on small inline files: each form of the grammar and each error."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from vigia.errors import MemoryBudgetError, ModelError, ParseError, VigiaError
from vigia.formats.cassandra import dump_pomdp, parse_pomdp, read_pomdp, write_pomdp
from vigia.model import WILDCARD as W
from vigia.model.pomdp import differences

HEAD = "discount: 0.9\nvalues: reward\nstates: s1 s2\nactions: a b\nobservations: z1 z2\n"
REST = "T: * identity\nO: * uniform\n"


def parse(body: str, head: str = HEAD, **kwargs) -> object:
    return parse_pomdp(head + body, "x.pomdp", **kwargs)


def dense(model, kind: str, a: int) -> np.ndarray:
    m = getattr(model, kind)[a]
    return m.toarray() if sp.issparse(m) else m


def fails(text: str, where: str, *parts: str, error: type[VigiaError] = ParseError) -> str:
    with pytest.raises(error) as info:
        parse_pomdp(text, "x.pomdp")
    message = str(info.value)
    assert message.startswith(f"x.pomdp:{where}"), message
    for part in parts:
        assert part in message, message
    return message


# --------------------------------------------------------------------------- the preamble


def test_preamble_in_any_order_with_counts():
    m = parse_pomdp("actions: 2\nobservations: 1\nstates: 3\nvalues: reward\ndiscount: 0.95\n"
                    "T: * identity\nO: * uniform\n")
    assert (m.states, m.actions, m.observations) == (("0", "1", "2"), ("0", "1"), ("0",))
    assert m.discount == 0.95
    np.testing.assert_array_equal(m.start, np.full(3, 1 / 3))  # no start: uniform
    np.testing.assert_array_equal(dense(m, "T", 1), np.eye(3))


def test_names_over_several_lines_and_tabs():
    m = parse_pomdp("discount: 1\nstates:\n\tup-1\n\tdown_2\nactions: go\r\nobservations: "
                    "o\n" + REST)
    assert m.states == ("up-1", "down_2") and m.actions == ("go",) and m.discount == 1.0


def test_values_cost_negates_rewards():
    m = parse(REST + "R: a : * : * : * 4\n", head=HEAD.replace("reward", "cost"))
    assert m.rewards.rows() == [(0, W, W, W, -4.0)]
    np.testing.assert_array_equal(m.R, [[-4.0, -4.0], [0.0, 0.0]])


@pytest.mark.parametrize(
    ("start", "belief"),
    [
        ("start: 0.25 0.75", [0.25, 0.75]),
        ("start: uniform", [0.5, 0.5]),
        ("start: s2", [0.0, 1.0]),
        ("start include: s2", [0.0, 1.0]),
        ("start include: 0 s2", [0.5, 0.5]),
        ("start include: *", [0.5, 0.5]),
        ("start exclude: s1", [0.0, 1.0]),
        ("start: 1 0", [1.0, 0.0]),
        ("start: 1. 0e0", [1.0, 0.0]),
    ],
)
def test_start_forms(start, belief):
    m = parse(start + "\n" + REST)
    np.testing.assert_array_equal(m.start, belief)


def test_start_within_tolerance_is_renormalized_and_exact_sums_kept():
    m = parse("start: 0.5 0.500008\n" + REST)
    assert m.start.sum() == pytest.approx(1.0, abs=1e-15)
    assert m.start[0] / m.start[1] == pytest.approx(0.5 / 0.500008, rel=1e-15)
    kept = parse("start: 0.1 0.9000000000001\n" + REST)
    assert kept.start[1] == 0.9000000000001


# --------------------------------------------------------------------------- T, O and R


def test_transition_forms_and_last_entry_wins():
    body = (
        "T: a\n0.5 0.5\n0.1 0.9\n"        # a whole matrix
        "T: a : s1 : s1 0.2\n"            # one entry overrides it ...
        "T: a : s1 : 1 0.8\n"             # ... by index where names exist
        "T: b : s2 uniform\n"             # a row, uniform
        "T: b : s1\n1 0\n"                # a row, numbers on the next line
        "O: * uniform\n"
    )
    m = parse(body)
    np.testing.assert_array_equal(dense(m, "T", 0), [[0.2, 0.8], [0.1, 0.9]])
    np.testing.assert_array_equal(dense(m, "T", 1), [[1.0, 0.0], [0.5, 0.5]])


def test_whole_matrix_clears_earlier_entries():
    m = parse("T: a : s1 : s2 1\nT: a : s2 : s1 1\nT: a identity\nT: b : * : * 0.5\n"
              "O: * uniform\n")
    np.testing.assert_array_equal(dense(m, "T", 0), np.eye(2))
    m = parse("T: a : s1 : s2 0.7\nT: a : * : * 0\nT: a identity\nT: b identity\n"
              "O: * uniform\n")
    np.testing.assert_array_equal(dense(m, "T", 0), np.eye(2))


def test_wildcards_in_every_position():
    m = parse("T: * : * : s2 1\nO: * : * : z1 0.3\nO: * : * : z2 0.7\nO: a : s2 : * 0.5\n")
    for a in (0, 1):
        np.testing.assert_array_equal(dense(m, "T", a), [[0, 1], [0, 1]])
    np.testing.assert_array_equal(dense(m, "O", 0), [[0.3, 0.7], [0.5, 0.5]])
    np.testing.assert_array_equal(dense(m, "O", 1), [[0.3, 0.7], [0.3, 0.7]])
    with pytest.raises(ModelError, match="O of action 'a': the row of next state 's1' sums"):
        parse("T: * identity\nO: * : * : z1 0.3\n")


def test_reset_row_is_the_start_belief():
    m = parse("start: 0.25 0.75\nT: * identity\nT: a : s2 reset\nO: * uniform\n")
    np.testing.assert_array_equal(dense(m, "T", 0), [[1.0, 0.0], [0.25, 0.75]])


def test_observation_forms():
    m = parse("T: * identity\nO: a\n1 0\n0 1\nO: b : s1\n0.25 0.75\nO: b : s2 : z2 1\n"
              "O: b : s2 : z1 0\n")
    np.testing.assert_array_equal(dense(m, "O", 0), np.eye(2))
    np.testing.assert_array_equal(dense(m, "O", 1), [[0.25, 0.75], [0.0, 1.0]])


def test_reward_forms_keep_order_and_wildcards():
    body = REST + (
        "R: * : * : * : * -1\n"
        "R: a : s1 : s2 : z1 10\n"
        "R: a : s2 : *\n3 - 4\n"          # a row over observations, a sign apart
        "R: b : s1\n1 2\n3 4\n"           # a matrix over (next state, observation)
    )
    m = parse(body)
    assert m.rewards.rows() == [
        (W, W, W, W, -1.0), (0, 0, 1, 0, 10.0), (0, 1, W, 0, 3.0), (0, 1, W, 1, -4.0),
        (1, 0, 0, 0, 1.0), (1, 0, 0, 1, 2.0), (1, 0, 1, 0, 3.0), (1, 0, 1, 1, 4.0),
    ]
    # identity T, uniform O: R(a, s) averages over observations of s' = s
    np.testing.assert_allclose(m.R, [[-1.0, -0.5], [1.5, -1.0]])


def test_layout_comments_crlf_cr_and_several_statements_per_line():
    text = ("# a comment\r\ndiscount: 0.9 # trailing\rvalues: reward\r\nstates: s1 s2\n"
            "actions: a b\nobservations: z1 z2\nT:a identity T:b identity\n"
            "O: * uniform R: a : * : * : * 5e-1 R: a : s1 : * : * 1.\n")
    m = parse_pomdp(text)
    assert m.rewards.rows() == [(0, W, W, W, 0.5), (0, 0, W, W, 1.0)]
    np.testing.assert_array_equal(dense(m, "T", 1), np.eye(2))


def test_rows_on_one_line_or_running_on():
    m = parse("T: a : s1 0.25 0.75\nT: a : s2 0.5\n0.5\nT: b : 1 1 0\nT: b : s1 uniform\n"
              "O: a : s1 1 0\nO: a : s2 0 1\nO: b uniform\n")
    np.testing.assert_array_equal(dense(m, "T", 0), [[0.25, 0.75], [0.5, 0.5]])
    np.testing.assert_array_equal(dense(m, "T", 1), [[0.5, 0.5], [1.0, 0.0]])
    np.testing.assert_array_equal(dense(m, "O", 0), np.eye(2))
    fails(HEAD + "T: a : s3 0.5 0.5\n", "6:8:", "unknown state 's3'")
    fails(HEAD + "T: a : s1 0.5 0.5\n0.1\n", "7:1:", "found '0.1'")


def test_only_line_ends_start_lines():
    # a form feed or vertical tab is space inside a line (as for pomdp-solve), not a line end
    fails("discount: 0.9\fvalues: reward\vstates: 2\r\nactions: x y\nobservations: 1 1\n",
          "3:17:", "found '1', expected a preamble line")


def test_one_line_and_line_per_entry_read_the_same():
    lines = HEAD + "T: * : * : s1 1\nT: a : s2 : s1 0\nT: a : s2 : s2 1\nO: * uniform\n"
    m1, m2 = parse_pomdp(lines), parse_pomdp(lines.replace("\n", " "))
    for a in range(2):
        np.testing.assert_array_equal(dense(m1, "T", a), dense(m2, "T", a))
    np.testing.assert_array_equal(dense(m1, "T", 0), [[1, 0], [0, 1]])


def test_rows_within_tolerance_are_renormalized():
    m = parse("T: a : s1 0.3333 0.6667\nT: a : s2 0.5 0.500004\nT: b identity\n"
              "O: * uniform\n")
    T = dense(m, "T", 0)
    np.testing.assert_array_equal(T[0], [0.3333, 0.6667])  # exactly 1: kept as written
    assert T[1].sum() == pytest.approx(1.0, abs=1e-15) and T[1, 0] < 0.5


def test_storage_choice():
    assert not parse(REST).is_sparse
    assert parse(REST, storage="sparse").is_sparse
    big = "discount: 0.9\nstates: 2100\nactions: 1\nobservations: 1\nT: 0 identity\nO: 0 uniform\n"
    auto = parse_pomdp(big)
    assert sp.issparse(auto.T[0]) and auto.T[0].nnz == 2100
    assert isinstance(auto.O[0], np.ndarray)  # 2100 x 1 is small: dense


def test_memory_budget_refuses_before_allocating():
    text = "discount: 0.9\nstates: 200000\nactions: 4\nobservations: 3\n"
    with pytest.raises(MemoryBudgetError) as info:
        parse_pomdp(text, "big.pomdp", storage="dense")
    message = str(info.value)
    for part in ("big.pomdp", "200000 states, 4 actions and 3 observations",
                 "1,280,027,200,000 bytes of T, O and R", "dense", "budget"):
        assert part in message, message
    with pytest.raises(MemoryBudgetError, match=r"x.pomdp: 10000000000000 states would "
                                                r"take about .* GiB"):
        parse_pomdp("discount: 0.9\nstates: 10000000000000\n", "x.pomdp")  # before naming them
    with pytest.raises(MemoryBudgetError, match=r"a 400-digit number of states"):
        # found by the fuzz run: the budget's own product overflowed a float
        parse_pomdp("discount: 0.99999\nvalues: cost\nstates: " + "9" * 400 + "\n", "x.pomdp")
    with pytest.raises(MemoryBudgetError, match=r"expanding the T entries to 4,000,000 numbers"):
        parse_pomdp("discount: 0.9\nstates: 2000\nactions: 1\nobservations: 1\n"
                    "T: 0 : * : * 0.5\n", memory_budget=10**8)


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("text", "where", "parts"),
    [
        (HEAD + "T: a : s1 : s2 .5\n", "6:16:", ("found '.5'", "hint: write a leading zero")),
        ("discount: 0.9\nstates: s1 reset\n", "2:12:", ("'reset' is a reserved word",)),
        (HEAD + REST + "T: a : s3 : s1 1.0\n", "8:8:", ("unknown state 's3'", "declared: s1")),
        (HEAD + REST + "R: aa : * : * : * 1\n", "8:4:", ("unknown action 'aa'",
                                                        "did you mean 'a'?")),
        (HEAD + "T: a\n0.5 0.5\n0.5\nT: b identity\n", "9:1:",
         ("found 'T'", "probability 4 of 4 for 'T : a'")),
        (HEAD + "T: a : s1 0.5 0.5 0.1\n", "6:19:", ("found '0.1'", "takes 2 numbers")),
        (HEAD + "T: a : s1 : s1 -0.5\n", "6:16:", ("probabilities are not negative",)),
        (HEAD + "R: a : s1 : s1 : z1 - -4\n", "6:23:", ("found '-4'",)),
        (HEAD + "R: a : s1 : s1 : z1 x\n", "6:21:", ("found 'x'", "a number for")),
        (HEAD + REST + "T: a : 2 : 0 1.0\n", "8:8:", ("a state index from 0 to 1",)),
        (HEAD + REST + "discount: 0.5\n", "8:1:", ("the preamble comes before",)),
        (HEAD + REST + "Q: a : s1 : s1 1\n", "8:1:", ("found 'Q'", "expected T:, O: or R:")),
        (HEAD + "T a : s1 : s1 1\n", "6:3:", ("expected ':' after 'T'",)),
        (HEAD + "T: a : T : s1 1\n", "6:8:", ("'T' is a reserved word",)),
        ("discount: 0.9\nstates: a O b\nactions: 2\n", "2:11:",
         ("found 'O', expected the 'actions:' line", "'O' is a reserved word")),
        (HEAD + "T: a : 0.5 : s1 1\n", "6:8:", ("found '0.5', expected a state (a name,",)),
        (HEAD + "R: a s1 : * : * 1\n", "6:6:", ("found 's1', expected ':'",)),
        (HEAD + "states: 3\n", "6:1:", ("one 'states' line", "already given at line 3")),
        ("states: 2\nactions: 1\nobservations: 1\nT: * identity\n", "4:1:",
         ("the 'discount:' line of the preamble",)),
        ("", "1:1:", ("found the end of the file",)),
        ("discount: 0.9\nstates: s1 s2\nactoins: a\n", "3:8:", ("did you mean 'actions'?",)),
        ("discount: 0.9\nstaets: 2\n", "2:1:", ("did you mean 'states'?",)),
        ("discount: 1.5\n", "1:11:", ("a discount from 0 to 1",)),
        ("values: rewards\n", "1:9:", ("'reward' or 'cost'",)),
        ("discount: 0.9\nstates: 1a b\n", "2:9:", ("a name starts with a letter",)),
        ("discount: 0.9\nstates: a a\n", "2:11:", ("'a' is already declared at line 2",)),
        ("discount: 0.9\nstates: 0\n", "2:9:", ("a positive number of states",)),
        ("discount: 0.9\nstates: s.1\n", "2:9:", ("a name is a letter",)),
        ("discount: 0.9\nstates:\nactions: 2\n", "3:1:", ("a number of states or their names",)),
        ("start: uniform\nstates: 2\n", "1:1:", ("'states:' before 'start'",)),
        (HEAD + "start: 0.5 0.4\n" + REST, "6:1:", ("summing to 1", "sum to 0.9")),
        (HEAD + "start: 0.5\n", "7:1:", ("the end of the file, expected probability 2 of 2",)),
        (HEAD + "start: 0.5\n" + REST, "7:1:", ("found 'T', expected probability 2 of 2",)),
        (HEAD + "start exclude: s1 s2\n", "6:7:", ("leaves no state",)),
        (HEAD + "start include:\n" + REST, "7:1:", ("found 'T', expected a list of states",)),
        (HEAD + "start = uniform\n", "6:7:", ("':', 'include' or 'exclude'",)),
        (HEAD + "start: s3\n", "6:8:", ("unknown state 's3'",)),
        (HEAD + "T: a : s1\nT: a : s2 : s2 1.0\n0.5 0.5\n", "7:1:", ("found 'T'",)),
        (HEAD + REST + "T: a : s1\nT: a : s2 : s2 1.0\n", "9:1:", ("found 'T'",)),
        (HEAD + "T: * identity\nO: a : s1 reset\n", "7:11:", ("'reset' is for rows of T",)),
        (HEAD + "T: a : s1 identity\n", "6:11:", ("'identity' is for whole T matrices",)),
        (HEAD + "T: * identity\nO: a identity\n", "7:6:", ("'identity' is for T matrices",)),
        (HEAD + "T: * reset\n", "6:6:", ("'reset' is for rows of T",)),
    ],
)
def test_parse_errors_name_the_place(text, where, parts):
    fails(text, where, *parts)


def test_row_errors_name_action_row_sum_and_line():
    fails(HEAD + "T: a : s1 0.5 0.4\nT: a : s2 uniform\nT: b identity\nO: * uniform\n", "",
          "T of action 'a': the row of state 's1' sums to 0.9, last set at line 6",
          "within 1e-05", error=ModelError)
    fails(HEAD + "T: a : s1 0.5 0.5\nT: b identity\nO: * uniform\n", "",
          "the row of state 's2' sums to 0, never set", error=ModelError)
    fails(HEAD + "T: * uniform\nO: * : * : z1 1.2\nO: * : * : z2 0\n", "",
          "O of action 'a': the row of next state 's1' sums to 1.2", "(1 more rows too)",
          error=ModelError)


def test_read_errors(tmp_path):
    with pytest.raises(VigiaError, match=r"missing\.pomdp: cannot read the model: No such file"):
        read_pomdp(tmp_path / "missing.pomdp")
    binary = tmp_path / "binary.pomdp"
    binary.write_bytes(HEAD.encode() + b"\xff\xfe")
    with pytest.raises(ParseError, match=r"binary.pomdp:6:1: found the byte 0xff"):
        read_pomdp(binary)


# --------------------------------------------------------------------------- writing


def test_dump_normalizes_and_reads_back():
    m = parse("start include: s2\nT: a : s1 : s1 1\nT: a : s2 : s1 1\nT: b identity\n"
              "O: * uniform\nR: * : s1 : * : * 2\n", head=HEAD.replace("reward", "cost"))
    text = dump_pomdp(m)
    assert "values: reward\n" in text and "states: s1 s2\n" in text
    assert "start: 0.0 1.0\n" in text and "R: * : s1 : * : * -2.0\n" in text
    back = parse_pomdp(text)
    assert back.rewards.same_as(m.rewards)
    odd = type(m)(m.states, m.actions, m.observations, m.discount, m.start, m.T, m.O,
                  m.rewards, "a\nT: b identity")  # a source with a line end stays a comment
    assert differences(parse_pomdp(dump_pomdp(odd)), m) == []
    np.testing.assert_array_equal(dense(back, "T", 0), dense(m, "T", 0))


def test_dump_writes_counts_and_sparse_entries(tmp_path):
    big = "discount: 0.5\nstates: 2100\nactions: 1\nobservations: 1\nT: 0 identity\n" \
          "O: 0 uniform\n"
    m = parse_pomdp(big)
    text = dump_pomdp(m)
    assert "states: 2100\n" in text and "T: 0 : 7 : 7 1.0\n" in text
    assert text.count("\nT: ") == 2100
    path = tmp_path / "out.pomdp"
    write_pomdp(m, path)
    again = read_pomdp(path)
    assert (again.T[0] != m.T[0]).nnz == 0


def test_dump_refuses_names_the_format_cannot_hold(tmp_path):
    m = parse(REST)
    bad = type(m)(("s 1", "s2"), m.actions, m.observations, m.discount, m.start, m.T, m.O,
                  m.rewards, "bad")
    with pytest.raises(ModelError, match=r"the state name 's 1' cannot be written"):
        dump_pomdp(bad)
    unsound = type(m)(m.states, m.actions, m.observations, 1.5, m.start, m.T, m.O, m.rewards,
                      "unsound")
    with pytest.raises(ModelError, match=r"unsound: inconsistent model:\n  discount 1.5"):
        dump_pomdp(unsound)
    with pytest.raises(VigiaError, match="cannot write it"):
        write_pomdp(m, tmp_path / "no" / "such" / "dir.pomdp")
