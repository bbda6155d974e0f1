"""pomdp-solve .alpha files (read and write) and SARSOP .policy files (read)."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.decision.alpha import AlphaVectors
from vigia.errors import ParseError, VigiaError
from vigia.formats.alpha import (
    dump_alpha,
    parse_alpha,
    parse_sarsop_policy,
    read_alpha,
    read_sarsop_policy,
    write_alpha,
)


def test_write_then_read_gives_back_exactly_the_same_numbers(tmp_path) -> None:
    rng = np.random.default_rng(7)
    vectors = rng.normal(size=(6, 5)) * 10.0 ** rng.integers(-300, 300, size=(6, 5))
    vectors[0] = [0.0, -0.0, 1e-310, 2.0 / 3.0, -123456789.123456789]
    alpha = AlphaVectors(rng.integers(0, 4, size=6), vectors)
    write_alpha(alpha, tmp_path / "p.alpha")
    back = read_alpha(tmp_path / "p.alpha")
    assert np.array_equal(back.actions, alpha.actions)
    assert back.vectors.tobytes() == alpha.vectors.tobytes()


def test_the_layout_is_action_line_values_line_blank_line() -> None:
    text = dump_alpha(AlphaVectors(np.array([2, 0]), np.array([[1.5, -2.0], [0.25, 3.0]])))
    assert text == "2\n1.5 -2.0\n\n0\n0.25 3.0\n\n"


def test_pomdp_solve_output_with_loose_spacing_is_read() -> None:
    text = "0\n-81.5975 28.4025 \n\n\n1\n  3.7 3.7\n\n2 \n28.4025 -81.5975\n"
    alpha = parse_alpha(text)
    assert alpha.actions.tolist() == [0, 1, 2]
    assert alpha.vectors[2].tolist() == [28.4025, -81.5975]


@pytest.mark.parametrize(("text", "line", "col", "expected"), [
    ("", 1, 1, "an action index"),
    ("x\n1 2\n", 1, 1, "an action index"),
    ("1 2\n1 2\n", 1, 3, "an action index"),
    ("-1\n1 2\n", 1, 1, "an action index"),
    ("0\n1 two\n", 2, 3, "a number"),
    ("0\n1 2\n\n1\n1 2 3\n", 5, 1, "2 values like the first vector"),
    ("0\n1 2\n\n1\n", 5, 1, "the values of the vector for action 1"),
])
def test_malformed_alpha_files_name_the_place(text, line, col, expected) -> None:
    with pytest.raises(ParseError, match=expected) as caught:
        parse_alpha(text, "bad.alpha")
    assert (caught.value.file, caught.value.line, caught.value.col) == ("bad.alpha", line, col)


POLICY = """<?xml version="1.0" encoding="ISO-8859-1"?>
<Policy version="0.1" type="value" model="tiger.pomdp"
        xsi:noNamespaceSchemaLocation="policyx.xsd">
<AlphaVector vectorLength="3" numObsValue="1" numVectors="{n}">
<Vector action="0" obsValue="0">-81.5975 28.4025 1e-3 </Vector>
<SparseVector action="2" obsValue="0"><Entry>1 3.5</Entry><Entry>2 -4</Entry></SparseVector>
{extra}</AlphaVector>
</Policy>
"""


def test_sarsop_dense_and_sparse_vectors_are_read(tmp_path) -> None:
    (tmp_path / "out.policy").write_text(POLICY.format(n=2, extra=""), encoding="latin-1")
    alpha = read_sarsop_policy(tmp_path / "out.policy")
    assert alpha.actions.tolist() == [0, 2]
    assert alpha.vectors.tolist() == [[-81.5975, 28.4025, 0.001], [0.0, 3.5, -4.0]]


@pytest.mark.parametrize(("text", "line", "expected"), [
    (POLICY.format(n=3, extra=""), 4, "numVectors=3"),
    (POLICY.format(n=3, extra='<Vector action="1" obsValue="0">1 2</Vector>\n'), 7,
     "vectorLength=3 values"),
    (POLICY.format(n=3, extra='<Vector action="1" obsValue="0">1 2 x</Vector>\n'), 7,
     "a number"),
    (POLICY.format(n=3, extra='<Vector obsValue="0">1 2 3</Vector>\n'), 7,
     "non-negative integer action"),
    (POLICY.format(n=3, extra='<SparseVector action="1"><Entry>3 1.0</Entry></SparseVector>\n'),
     7, "an index below vectorLength=3"),
    (POLICY.format(n=3, extra='<SparseVector action="1"><Entry>1</Entry></SparseVector>\n'),
     7, "INDEX VALUE"),
    (POLICY.format(n=2, extra="").replace('numObsValue="1"', 'numObsValue="4"'), 4,
     "numObsValue=1"),
    (POLICY.format(n=2, extra="").replace("</Policy>", ""), 9, "well-formed XML"),
    ('<?xml version="1.0"?>\n<Policy/>\n', 1, "a SARSOP .policy file"),
])
def test_malformed_sarsop_policies_name_the_place(text, line, expected) -> None:
    with pytest.raises(ParseError, match=expected) as caught:
        parse_sarsop_policy(text, "bad.policy")
    assert (caught.value.file, caught.value.line) == ("bad.policy", line)


def test_unreadable_and_unwritable_policy_files_are_vigia_errors(tmp_path) -> None:
    with pytest.raises(VigiaError, match=r"none\.alpha: cannot read the policy: .*vigia solve"):
        read_alpha(tmp_path / "none.alpha")
    with pytest.raises(VigiaError, match=r"none\.policy: cannot read the policy: .*pomdpsol"):
        read_sarsop_policy(tmp_path / "none.policy")
    alpha = AlphaVectors(np.array([0]), np.array([[1.0]]))
    with pytest.raises(VigiaError, match=r"no/p\.alpha: cannot write it"):
        write_alpha(alpha, tmp_path / "no" / "p.alpha")


def test_a_binary_alpha_file_is_a_located_parse_error(tmp_path) -> None:
    (tmp_path / "p.alpha").write_bytes(b"0\n1.5 \xff\xfe\n")
    with pytest.raises(ParseError, match=r"found the byte 0xff \(byte offset 6\), expected "
                                         r"text in UTF-8") as caught:
        read_alpha(tmp_path / "p.alpha")
    assert (caught.value.line, caught.value.col) == (2, 5)
