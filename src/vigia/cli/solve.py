"""``vigia solve``: bound a model's value at its start belief and write the policy's vectors."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from vigia.errors import ConfigError
from vigia.formats import load_model
from vigia.formats.alpha import write_alpha
from vigia.solvers.pointbased import SOLVERS, Bounds, solve

HELP = "solve a model with a point-based solver: bounds on its value and an alpha-vector policy"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", nargs="?", default="robot",
                        help="a .POMDP or factored model file, or 'robot' (default)")
    parser.add_argument("--solver", default="hsvi", choices=sorted(SOLVERS),
                        help="hsvi: heuristic search with both bounds (default); perseus: "
                             "randomized point-based backups over sampled beliefs")
    parser.add_argument("--time-limit", type=float, default=60.0, metavar="SECONDS",
                        help="stop after this many CPU seconds of the process (default 60; as "
                             "SARSOP's --timeout counts)")
    parser.add_argument("--precision", type=float, default=1e-3,
                        help="stop when upper - lower is at most this (default 0.001)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the solver's draws")
    parser.add_argument("-o", "--out", type=Path, metavar="OUT.alpha",
                        help="write the policy's alpha vectors here (pomdp-solve format)")
    parser.add_argument("--json", action="store_true",
                        help="end with a JSON line: lower, upper, seconds, alpha_vectors, ...")


def run(args: argparse.Namespace) -> int:
    if not args.time_limit > 0:
        raise ConfigError(f"--time-limit must be positive, got {args.time_limit}")
    if not args.precision > 0:
        raise ConfigError(f"--precision must be positive, got {args.precision}")
    model = load_model(args.model)
    name = f"{args.solver} {Path(model.source).name}"
    bar = tqdm(total=round(args.time_limit, 1), file=sys.stderr, leave=False, desc=name,
               bar_format="{desc} |{bar}| {n:.1f}/{total} s")

    def show(now: Bounds) -> None:
        bar.n = min(round(now.seconds, 1), bar.total)
        bar.set_description_str(f"{name}: lower {now.lower:.6g} upper {now.upper:.6g} "
                                f"({now.vectors} vectors, {now.points} points)", refresh=False)
        bar.update(0)  # redraws at most every tqdm.mininterval

    try:
        found = solve(model, solver=args.solver, time_limit=args.time_limit,
                      precision=args.precision, rng=np.random.default_rng(args.seed),
                      progress=show)
    finally:
        bar.close()
    if args.out is not None:
        write_alpha(found.alpha, args.out)
    state = "converged" if found.converged else "time limit"
    print(f"{model.source}: {args.solver}, {state} after {found.seconds:.2f} CPU s: value of the "
          f"start belief in [{found.lower:.6g}, {found.upper:.6g}] (gap {found.gap:.3g}), "
          f"{len(found.alpha)} alpha vectors" + (f" written to {args.out}" if args.out else ""))
    if args.json:
        print(json.dumps({
            "model": model.source, "solver": args.solver, "lower": found.lower,
            "upper": found.upper, "gap": found.gap, "seconds": found.seconds,
            "converged": found.converged, "alpha_vectors": len(found.alpha),
            "trials": found.history[-1].trials,
            "out": str(args.out) if args.out is not None else None,
        }))
    return 0
