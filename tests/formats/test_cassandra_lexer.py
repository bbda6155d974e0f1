"""The tokens both model formats are read from: places, numbers, and the cursor's errors."""

from __future__ import annotations

import pytest

from vigia.errors import ParseError
from vigia.formats.lexer import Cursor, Token, tokenize


def test_tokens_keep_line_and_column_across_line_ends():
    text = "T:a : b # a comment\r\nx\ry\n\tz"
    assert list(tokenize(text)) == [
        Token("T", 1, 1), Token(":", 1, 2), Token("a", 1, 3), Token(":", 1, 5),
        Token("b", 1, 7), Token("x", 2, 1), Token("y", 3, 1), Token("z", 4, 2)]


@pytest.mark.parametrize("text", ["1", "007", "1.", "0.5", "5e-1", "1E+3", "-4", "+0.25"])
def test_numbers(text):
    assert Token(text, 1, 1).is_number


@pytest.mark.parametrize("text", [".5", "1e", "inf", "nan", "0x1", "1.5.2", "--1", "e5", "*"])
def test_not_numbers(text):
    assert not Token(text, 1, 1).is_number


def test_cursor_reads_and_names_the_place_of_what_it_did_not_find():
    text = "discount : 0.9\nstates: .5\n"
    cur = Cursor(tokenize(text), "f.pomdp", text)
    assert cur.expect("discount").line == 1 and cur.accept(":") and not cur.accept(":")
    assert cur.number() == 0.9
    assert cur.peek(1) == Token(":", 2, 7)
    with pytest.raises(ParseError, match=r"f.pomdp:2:1: found 'states', expected 'values'"):
        cur.expect("values")
    cur.next("a name")
    with pytest.raises(ParseError, match=r"(?s)2:9: found '.5', expected a count.*leading zero"):
        cur.number("a count")
    assert cur.at_end()
    with pytest.raises(ParseError, match=r"f.pomdp:3:1: found the end of the file"):
        cur.next("more")
