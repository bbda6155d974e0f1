"""The reading boundary: every file vigia reads comes in here, as text or parsed data, or as a
typed error that names the file.

A reader checks what its format means; it does not re-learn how decoding, sizes, nesting and
third-party parsers fail. Here:

- :func:`read_bytes` and :func:`read_text`: the file's size bounded before it is read, UTF-8
  decoded with the line, column and byte offset of a bad byte;
- :func:`parse_toml`, :func:`parse_json` and :func:`parse_xml`: the standard parsers, with
  nesting bounded (:data:`MAX_DEPTH`), numbers finite and within 64 bits, and XML without DTDs
  (no entity expansion);
- :func:`foreign`: the one place a third-party parser runs (rosbags, tomllib, json, expat): any
  exception of it but a :class:`~vigia.errors.VigiaError` becomes a :class:`ReadError` naming the
  file, since their exception types are no contract (rosbags raises ``SerdeError``,
  ``OverflowError`` and ``MemoryError`` on a bad length field);
- :class:`Budget`: the memory and time that what a file *declares* may take, checked before
  allocating, from per-item costs that the readers state (and measured, see each constant).

The budget's defaults are half the machine's memory and :data:`DEFAULT_SECONDS` of work; the
environment variables ``VIGIA_MEMORY_BUDGET`` (bytes) and ``VIGIA_TIME_BUDGET`` (seconds) change
them for a whole process (the fuzz harness runs under a small one).
"""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple, Protocol
from xml.parsers import expat

from vigia.errors import ConfigError, MemoryBudgetError, ParseError, ReadError, VigiaError

__all__ = [
    "DEFAULT_SECONDS", "MAX_DEPTH", "MAX_INT", "Budget", "Cost", "XmlParser", "decode", "foreign",
    "parse_json", "parse_json_lines", "parse_toml", "parse_xml", "read_bytes", "read_text",
]

#: The deepest nesting of arrays, tables or elements a file may have (vigia's own files nest
#: at most 4 deep; Python's parsers recurse and would fail far deeper, at about 1000).
MAX_DEPTH = 64
#: The largest integer magnitude a TOML or JSON file may hold (an int64; beyond it ``float()``
#: and numpy overflow).
MAX_INT = 2**63 - 1
#: Work a file's declared sizes may ask for, by default, in seconds of one core.
DEFAULT_SECONDS = 20.0
#: Bytes of memory a file's text takes while it is read, per byte of the file: the bytes, the
#: decoded str and the reader's tokens or rows (measured on the corpus' largest file,
#: RockSample_7_8.pomdp, 18.9 MB: peak 16.8 bytes a byte under tracemalloc, rounded up).
TEXT_BYTES_PER_BYTE = 20
_TOML_AT = re.compile(r"\s*\(at line (\d+), column (\d+)\)$")


class Cost(NamedTuple):
    """``count`` items of one kind (``"states"``), each taking ``bytes_each`` bytes of memory
    and ``seconds_each`` seconds of work."""

    label: str
    count: int
    bytes_each: float
    seconds_each: float = 0.0


@dataclass(frozen=True)
class Budget:
    """The memory (bytes) and work (seconds) one file's declared sizes may ask for."""

    bytes: int
    seconds: float = DEFAULT_SECONDS

    @staticmethod
    def default(memory: int | None = None) -> Budget:
        """``memory`` bytes (default ``VIGIA_MEMORY_BUDGET``, else half the machine's memory)
        and ``VIGIA_TIME_BUDGET`` seconds (else :data:`DEFAULT_SECONDS`)."""
        if memory is None:
            memory = int(_env_number("VIGIA_MEMORY_BUDGET", _half_memory()))
        return Budget(memory, _env_number("VIGIA_TIME_BUDGET", DEFAULT_SECONDS))

    def check(self, source: str, what: str, costs: Sequence[Cost], hint: str = "") -> None:
        """Raise :class:`MemoryBudgetError` naming ``source`` and the numbers when ``costs``
        together pass the memory or the time budget; call it before allocating."""
        memory = sum(_times(c.count, c.bytes_each) for c in costs)
        seconds = sum(_times(c.count, c.seconds_each) for c in costs)
        if memory <= self.bytes and seconds <= self.seconds:
            return
        shown = "; ".join(_item(c) for c in costs if c.count)
        raise MemoryBudgetError(
            f"{source}: {what} would take about {_size(memory)} and {seconds:.3g} s of work "
            f"({shown}); the budget is {_size(self.bytes)} and {self.seconds:g} s, so it is "
            f"refused before anything is made{'; ' + hint if hint else ''} (if the file is "
            "meant, raise the budget: VIGIA_MEMORY_BUDGET=BYTES, VIGIA_TIME_BUDGET=SECONDS)")


def _times(count: int, each: float) -> float:
    """``count * each``, infinite where ``count`` is past a float (a file may declare 10^400
    states: that product overflowed)."""
    try:
        return float(count * each)
    except OverflowError:
        return math.inf


def _count(n: int) -> str:
    return f"{n:,}" if abs(n) < 10**30 else f"a {len(str(abs(n)))}-digit number of"


def _item(cost: Cost) -> str:
    if cost.bytes_each == 1 and not cost.seconds_each:
        return f"{_count(cost.count)} {cost.label}"
    each = f"{cost.bytes_each:g} bytes"
    if cost.seconds_each:
        each += f" and {cost.seconds_each * 1e6:.3g} us"
    return f"{_count(cost.count)} {cost.label} at {each} each"


def _size(n: float) -> str:
    if not math.isfinite(n):
        return "more bytes than a float counts"
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} bytes"


def _half_memory() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def _env_number(name: str, default: float) -> float:
    text = os.environ.get(name)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise ConfigError(f"environment variable {name}={text!r}: expected a positive number")
    return value


# ----------------------------------------------------------------------------- files


class _Resource(Protocol):
    def read_bytes(self) -> bytes: ...


def read_bytes(path: str | Path | _Resource, *, what: str, budget: Budget | None = None,
               hint: str = "") -> bytes:
    """The bytes of the ``what`` file ``path`` (a path or an ``importlib.resources`` file).

    A file larger than the budget allows for text (:data:`TEXT_BYTES_PER_BYTE` a byte) is
    refused before it is read; a missing or unreadable one is a :class:`ReadError`.
    """
    source = str(path)
    tail = f"; {hint}" if hint else ""
    if isinstance(path, str | Path):
        try:
            size = os.stat(path).st_size
        except OSError as error:
            raise ReadError(f"{source}: cannot read the {what}: "
                            f"{error.strerror or error}{tail}") from None
        (budget or Budget.default()).check(source, f"reading the {what}",
                                           [Cost("bytes of text", size, TEXT_BYTES_PER_BYTE)])
    try:
        return Path(path).read_bytes() if isinstance(path, str | Path) else path.read_bytes()
    except IsADirectoryError:
        raise ReadError(f"{source}: cannot read the {what}: it is a folder{tail}") from None
    except OSError as error:
        raise ReadError(f"{source}: cannot read the {what}: "
                        f"{error.strerror or error}{tail}") from None


def decode(data: bytes, source: str, hint: str | None = None) -> str:
    """``data`` as UTF-8 text; a bad byte is a :class:`ParseError` at its line and column,
    giving its byte offset."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        at = error.start
        line = data.count(b"\n", 0, at) + 1
        col = at - (data.rfind(b"\n", 0, at) + 1) + 1
        raise ParseError(source, line, col, f"the byte 0x{data[at]:02x} (byte offset {at})",
                         "text in UTF-8", hint) from None


def read_text(path: str | Path | _Resource, *, what: str, budget: Budget | None = None,
              hint: str = "", decode_hint: str | None = None) -> str:
    """The UTF-8 text of the ``what`` file ``path``: :func:`read_bytes` (``hint`` says what to
    do when it cannot be read), then :func:`decode` (``decode_hint`` when it is no UTF-8)."""
    return decode(read_bytes(path, what=what, budget=budget, hint=hint), str(path), decode_hint)


@contextmanager
def foreign(source: str, what: str, hint: str = "",
            error_type: type[VigiaError] = ReadError) -> Iterator[None]:
    """Run a third-party parser on ``source``: what it raises, but a VigiaError, becomes an
    ``error_type`` naming the file and the error (the parser's types are no contract)."""
    tail = f" ({hint})" if hint else ""
    try:
        yield
    except VigiaError:
        raise
    except RecursionError:
        raise error_type(f"{source}: cannot read the {what}: it nests too deeply{tail}"
                         ) from None
    except MemoryError:
        raise error_type(f"{source}: cannot read the {what}: a length in it asks for more "
                         f"memory than there is{tail}") from None
    except Exception as error:
        text = str(error)
        text = text if len(text) <= 200 else text[:200] + "..."
        raise error_type(f"{source}: cannot read the {what}: {type(error).__name__}: "
                         f"{text}{tail}") from None


# ----------------------------------------------------------------------------- data


def _problem(value: Any) -> tuple[str, str] | None:
    """Walk parsed data: ``(found, expected)`` for the first item nested past MAX_DEPTH, a float
    that is not finite or an integer past MAX_INT, naming its key; ``None`` when all is well."""
    stack = [(value, "", 0)]
    while stack:
        item, at, level = stack.pop()
        if level > MAX_DEPTH:
            return f"nesting deeper than {MAX_DEPTH} levels at {at}", "flatter data"
        if isinstance(item, dict):
            stack.extend((v, f"{at}.{k}" if at else str(k), level + 1) for k, v in item.items())
        elif isinstance(item, list):
            stack.extend((v, f"{at}[{i}]", level + 1) for i, v in enumerate(item))
        elif isinstance(item, float) and not math.isfinite(item):
            return f"{at or 'the value'} = {item!r}", "a finite number"
        elif isinstance(item, int) and not isinstance(item, bool) and abs(item) > MAX_INT:
            return (f"{at or 'the value'} = {_short_int(item)}",
                    f"an integer of magnitude at most {MAX_INT} (2^63 - 1)")
    return None


def _short_int(value: int) -> str:
    digits = len(str(abs(value)))
    return f"an integer of {digits} digits" if digits > 24 else str(value)


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """The TOML ``text`` of ``source``: a :class:`ConfigError` at ``FILE:LINE:COL`` when it is
    no TOML, nests deeper than :data:`MAX_DEPTH`, or holds inf, nan or an integer past int64."""
    with foreign(source, "TOML file"):
        try:
            table = tomllib.loads(text)
        except tomllib.TOMLDecodeError as error:
            message = str(error)
            found = _TOML_AT.search(message)
            line, col = (found[1], found[2]) if found else (text.count("\n") + 1, 1)
            raise ConfigError(f"{source}:{line}:{col}: not valid TOML: "
                              f"{_TOML_AT.sub('', message)}") from None
    problem = _problem(table)
    if problem is not None:
        raise ConfigError(f"{source}{_where(text, problem[0])}: {problem[0]}: expected "
                          f"{problem[1]}")
    return table


_NON_FINITE = re.compile(r"(?<![\w.\"'])[+-]?(?:inf|nan)(?![\w.])")
_LONG_INT = re.compile(r"(?<![\w.])[+-]?\d[\d_]{18,}(?![\w.])")


def _where(text: str, found: str) -> str:
    """``:LINE:COL`` of the first literal in ``text`` like the one ``found`` names (inf or nan,
    or a long integer), or ``""`` when none is seen (the value is then named by its key)."""
    value = found.rpartition(" = ")[2]
    pattern = _NON_FINITE if value.lstrip("+-") in ("inf", "nan") else _LONG_INT
    for number, line in enumerate(text.splitlines(), 1):
        code = line.split("#", 1)[0]
        hit = pattern.search(code)
        if hit:
            return f":{number}:{hit.start() + 1}"
    return ""


def parse_json(text: str, source: str) -> Any:
    """One JSON value from ``text`` (``source`` says where it is, e.g. ``FILE:LINE``): nesting
    at most :data:`MAX_DEPTH`, no NaN or Infinity, integers within int64; else a
    :class:`ParseError` there."""
    file, _, line_text = source.rpartition(":")
    file, line = (file, int(line_text)) if file and line_text.isdigit() else (source, 1)
    try:
        value = json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as error:
        raise ParseError(file, line, error.colno, repr(text[error.pos:][:20]),
                         "a JSON value") from None
    except _Constant as error:
        raise ParseError(file, line, 1, str(error), "a finite number (JSON has no NaN)") from None
    except RecursionError:
        raise ParseError(file, line, 1, "nesting too deep for the parser",
                         f"at most {MAX_DEPTH} levels of arrays and objects") from None
    except ValueError as error:  # an integer of more digits than int() takes
        raise ParseError(file, line, 1, str(error).split(":")[0], "a JSON value") from None
    problem = _problem(value)
    if problem is not None:
        raise ParseError(file, line, 1, *problem)
    return value


class _Constant(ValueError):
    pass


def _no_constant(name: str) -> Any:
    raise _Constant(name)


def parse_json_lines(text: str, source: str) -> Iterator[tuple[int, Any]]:
    """``(line number, value)`` for each non-empty line of JSON-lines ``text``."""
    for number, line in enumerate(text.splitlines(), 1):
        if line.strip():
            yield number, parse_json(line, f"{source}:{number}")


class XmlParser(Protocol):
    """What a handler may ask the XML parser: where it is."""

    CurrentLineNumber: int
    CurrentColumnNumber: int


def parse_xml(data: bytes, source: str, start: Callable[[str, dict[str, str]], None],
              end: Callable[[str], None], characters: Callable[[str], None],
              on_parser: Callable[[XmlParser], None] | None = None) -> None:
    """Feed the XML ``data`` of ``source`` to the handlers (expat, which knows the line of every
    element; ``on_parser`` receives it to ask). Refused with a :class:`ParseError` there: no
    well-formed XML, a DTD (no entities, so no entity expansion), nesting past
    :data:`MAX_DEPTH`, an unknown encoding."""
    parser = expat.ParserCreate()
    depth = [0]

    def fail(found: str, expected: str) -> ParseError:
        return ParseError(source, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1,
                          found, expected)

    def opened(tag: str, attrs: dict[str, str]) -> None:
        depth[0] += 1
        if depth[0] > MAX_DEPTH:
            raise fail(f"elements nested {depth[0]} deep", f"at most {MAX_DEPTH} levels")
        start(tag, attrs)

    def closed(tag: str) -> None:
        depth[0] -= 1
        end(tag)

    def doctype(*_: object) -> None:
        raise fail("a DOCTYPE declaration", "XML without a DTD")

    parser.StartElementHandler = opened
    parser.EndElementHandler = closed
    parser.CharacterDataHandler = characters
    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = doctype
    if on_parser is not None:
        on_parser(parser)
    with foreign(source, "XML file"):
        try:
            parser.Parse(data, True)
        except expat.ExpatError as error:
            raise ParseError(source, error.lineno, error.offset + 1,
                             expat.ErrorString(error.code), "well-formed XML") from None
