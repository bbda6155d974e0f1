"""``vigia check``: read model files and report sizes, discount, sparsity and consistency.

One line per file (with ``--json``, one JSON object per line, keys stable for scripts). A file that
does not read or is inconsistent: its error on stderr, the other files still checked, exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from vigia.errors import VigiaError
from vigia.formats import load_model
from vigia.model import POMDP, consistency_problems
from vigia.model.pomdp import nonzeros

HELP = "read .POMDP (or factored) files: sizes, discount, sparsity, storage, consistency"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE",
                        help="model files to check ('robot': the embedded robot model)")
    parser.add_argument("--json", action="store_true",
                        help="one JSON object per file per line: file, states, actions, "
                             "observations, discount, storage, T_density, O_density, "
                             "reward_entries, consistent, problems, seconds")


def run(args: argparse.Namespace) -> int:
    status = 0
    for name in args.files:
        started = time.perf_counter()
        try:
            model = load_model(name)
        except VigiaError as error:
            print(f"vigia check: error: {error}", file=sys.stderr)
            status = 2
            continue
        problems = consistency_problems(model)
        report = summary(model, name, problems, time.perf_counter() - started)
        print(json.dumps(report) if args.json else describe(report), flush=True)
        if problems:
            print(f"vigia check: error: {name}: inconsistent model:\n  " + "\n  ".join(problems),
                  file=sys.stderr)
            status = 2
    return status


def summary(model: POMDP, name: str, problems: list[str], seconds: float) -> dict[str, Any]:
    """The facts ``vigia check`` reports about one model."""
    S, A, Z = model.num_states, model.num_actions, model.num_observations
    return {
        "file": name, "states": S, "actions": A, "observations": Z,
        "discount": model.discount,
        "storage": "sparse" if model.is_sparse else "dense",
        "T_density": sum(map(nonzeros, model.T)) / (A * S * S),
        "O_density": sum(map(nonzeros, model.O)) / (A * S * Z),
        "reward_entries": len(model.rewards),
        "consistent": not problems, "problems": problems,
        "seconds": round(seconds, 3),
    }


def describe(report: dict[str, Any]) -> str:
    """The one line of text ``vigia check`` prints for ``report``."""
    return (f"{report['file']}: {report['states']} states, {report['actions']} actions, "
            f"{report['observations']} observations, discount {report['discount']:g}, "
            f"{report['storage']}, T {100 * report['T_density']:.3g}% nonzero, "
            f"O {100 * report['O_density']:.3g}% nonzero, {report['reward_entries']} reward "
            f"entries, {'consistent' if report['consistent'] else 'INCONSISTENT'} "
            f"({report['seconds']:.2f} s)")
