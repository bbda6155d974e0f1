"""``vigia convert``: write a model as a normalized .POMDP file that pomdp-solve and SARSOP read."""

from __future__ import annotations

import argparse
from pathlib import Path

from vigia.formats import load_model
from vigia.formats.cassandra import write_pomdp

HELP = "write a model (.POMDP, factored, or 'robot') as a normalized .POMDP, names kept"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="IN", help="a .POMDP or factored file, or 'robot'")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="OUT",
                        help="the .POMDP file to write (values: reward, a start vector, T and O "
                             "as matrices or nonzero entries, every number in full precision)")


def run(args: argparse.Namespace) -> int:
    convert(args.input, args.output)
    return 0


def convert(spec: str, out: Path) -> None:
    """Write the model ``spec`` names to ``out`` as a normalized .POMDP, and say what it holds
    (``vigia model export`` too)."""
    model = load_model(spec)
    write_pomdp(model, out)
    print(f"wrote {out}: {model.num_states} states, {model.num_actions} actions, "
          f"{model.num_observations} observations, {len(model.rewards)} reward entries")
