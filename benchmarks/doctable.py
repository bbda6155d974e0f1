"""A benchmark's table written into its doc page, between the page's two markers."""

from __future__ import annotations

from pathlib import Path


def write_between(doc: Path, begin: str, end: str, text: str) -> None:
    """Put ``text`` between the markers ``begin`` and ``end`` of ``doc``; a page without both
    is an error naming them (a table the docs show must not silently go unwritten)."""
    page = doc.read_text(encoding="utf-8")
    if begin not in page or end not in page:
        raise SystemExit(f"{doc}: no {begin} ... {end} markers to write the table between")
    head, rest = page.split(begin, 1)
    body = text.rstrip("\n")
    doc.write_text(f"{head}{begin}\n{body}\n{end}{rest.split(end, 1)[1]}", encoding="utf-8")
