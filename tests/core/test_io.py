"""The reading boundary: sizes, decoding, nesting, numbers and third-party failures, typed."""

from __future__ import annotations

import pytest

from vigia.core.io import (
    MAX_DEPTH,
    Budget,
    Cost,
    foreign,
    parse_json,
    parse_json_lines,
    parse_toml,
    parse_xml,
    read_bytes,
    read_text,
)
from vigia.errors import ConfigError, MemoryBudgetError, ParseError, ReadError


def test_a_bad_byte_is_located_with_its_offset(tmp_path):
    path = tmp_path / "x.txt"
    path.write_bytes(b"ok\nab\xffc\n")
    with pytest.raises(ParseError, match=r"x.txt:2:3: found the byte 0xff \(byte offset 5\), "
                                         r"expected text in UTF-8"):
        read_text(path, what="thing")


def test_missing_folder_and_oversized_files_are_read_errors(tmp_path):
    with pytest.raises(ReadError, match=r"nope.txt: cannot read the thing: No such file.*; do it"):
        read_bytes(tmp_path / "nope.txt", what="thing", hint="do it")
    with pytest.raises(ReadError, match=r": cannot read the thing: it is a folder"):
        read_bytes(tmp_path, what="thing")
    big = tmp_path / "big.txt"
    big.write_bytes(b"x" * 1000)
    with pytest.raises(MemoryBudgetError, match=r"big.txt: reading the thing would take about "
                                                r"19.5 KiB .*1,000 bytes of text at 20 bytes"):
        read_bytes(big, what="thing", budget=Budget(10_000))


def test_the_budget_states_its_numbers_and_reads_the_environment(monkeypatch):
    with pytest.raises(MemoryBudgetError, match=r"f: 3 widgets would take about 3 KiB and 3 s "
                                                r"of work \(3 widgets at 1024 bytes and 1e\+06 us "
                                                r"each\); the budget is 10 KiB and 2 s"):
        Budget(10_240, 2.0).check("f", "3 widgets", [Cost("widgets", 3, 1024, 1.0)])
    monkeypatch.setenv("VIGIA_MEMORY_BUDGET", "12345")
    monkeypatch.setenv("VIGIA_TIME_BUDGET", "0.5")
    assert Budget.default() == Budget(12345, 0.5)
    monkeypatch.setenv("VIGIA_TIME_BUDGET", "inf")
    with pytest.raises(ConfigError, match=r"VIGIA_TIME_BUDGET='inf': expected a positive number"):
        Budget.default()


def test_the_budget_refuses_a_count_past_a_float_typed():
    """A file may declare 10^400 states: the product with the bytes each overflowed a float
    (an OverflowError from the budget itself, found by the fuzz run); it is refused, typed."""
    huge = 10**400
    with pytest.raises(MemoryBudgetError, match=r"f: many widgets would take about more bytes "
                                                r"than a float counts and inf s of work \(a "
                                                r"401-digit number of widgets at 1024 bytes"):
        Budget(10_240, 2.0).check("f", "many widgets", [Cost("widgets", huge, 1024, 1.0)])
    with pytest.raises(MemoryBudgetError, match=r"a 401-digit number of bytes"):
        Budget(10_240, 2.0).check("f", "many bytes", [Cost("bytes", huge, 1)])


@pytest.mark.parametrize(("text", "message"), [
    ("a = [1,\n x]", r"c.toml:2:2: not valid TOML: Invalid value"),
    ("t = inf", r"c.toml:1:5: t = inf: expected a finite number"),
    ("[box]\nedge = [0, -inf]", r"c.toml:2:12: box.edge\[1\] = -inf: expected a finite number"),
    ("n = " + "9" * 400, r"c.toml:1:5: n = an integer of 400 digits: expected an integer of "
                         r"magnitude at most 9223372036854775807"),
    ("n = 18446744073709551616", r"n = 18446744073709551616: expected an integer"),
    ("a = " + "[" * 100_000, r"c.toml: cannot read the TOML file: it nests too deeply"),
    ("a = " + "[" * 70 + "]" * 70, r"c.toml: nesting deeper than 64 levels at a\[0\]"),
])
def test_toml_is_bounded_and_finite(text, message):
    with pytest.raises((ConfigError, ReadError), match=message):
        parse_toml(text, "c.toml")


@pytest.mark.parametrize(("line", "message"), [
    ("[" * 100_000, r"t.jsonl:3:1: found nesting too deep"),
    ("[" * 70 + "]" * 70, r"t.jsonl:3:1: found nesting deeper than 64"),
    ('{"x": NaN}', r"t.jsonl:3:1: found NaN, expected a finite number"),
    ('{"x": 1e999}', r"t.jsonl:3:1: found x = inf, expected a finite number"),
    ('{"x": ' + "1" * 5000 + "}", r"t.jsonl:3:1: found Exceeds the limit"),
    ('{"x": 18446744073709551616}', r"expected an integer of magnitude at most"),
    ('{"x": tru}', r"t.jsonl:3:7: found 'tru}', expected a JSON value"),
])
def test_json_is_bounded_and_finite(line, message):
    with pytest.raises(ParseError, match=message):
        parse_json(line, "t.jsonl:3")


def test_json_lines_number_their_lines():
    assert list(parse_json_lines('{"a": 1}\n\n[2]\n', "t")) == [(1, {"a": 1}), (3, [2])]


@pytest.mark.parametrize(("data", "message"), [
    (b'<?xml version="1.0" encoding="x-unknown"?><a/>',
     r"p.policy: cannot read the XML file: LookupError: unknown encoding: x-unknown"),
    (b'<!DOCTYPE a [<!ENTITY e "x">]><a>&e;</a>', r"p.policy:1:\d+: found a DOCTYPE declaration"),
    (b"<a>" * 100 + b"</a>" * 100, r"p.policy:1:\d+: found elements nested 65 deep"),
    (b"<a><b></a>", r"p.policy:1:9: found mismatched tag, expected well-formed XML"),
])
def test_xml_refuses_dtds_deep_nesting_and_unknown_encodings(data, message):
    with pytest.raises((ParseError, ReadError), match=message):
        parse_xml(data, "p.policy", lambda *_: None, lambda _: None, lambda _: None)


def test_any_failure_of_a_foreign_parser_names_the_file():
    with pytest.raises(ReadError, match=r"b.mcap: cannot read the bag: OverflowError: too big "
                                        r"\(is it cut\?\)"), foreign("b.mcap", "bag", "is it cut?"):
        raise OverflowError("too big")
    with pytest.raises(ReadError, match=r"asks for more memory than there is"), \
            foreign("b.mcap", "bag"):
        raise MemoryError
    with pytest.raises(ConfigError, match="kept"), foreign("b.mcap", "bag"):
        raise ConfigError("kept")  # vigia's own errors pass through


def test_depth_bound_is_what_vigias_files_need():
    assert MAX_DEPTH >= 8
