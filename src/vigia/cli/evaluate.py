"""``vigia evaluate``: the paper's Figure 3 on a model, every strategy from two starts."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from vigia.formats import load_model
from vigia.formats.alpha import read_alpha
from vigia.sim.evaluation import (
    DEFAULT_EPISODES,
    POLICY_SECONDS,
    SWEEP_EPISODES,
    evaluate,
)
from vigia.sim.simulator import START_NAMES, TAIL_TOLERANCE

HELP = "compare every decision strategy on a model by simulation (the paper's Figure 3)"
FIGURE = "figure3.png"


def _names(text: str) -> list[str]:
    """A comma-separated list of names, e.g. ``MLS, QMDP``."""
    return [name.strip() for name in text.split(",")]


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", nargs="?", default="robot",
                        help="a .POMDP or factored model file, or 'robot' (default)")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES,
                        help=f"episodes per strategy and start (default {DEFAULT_EPISODES})")
    parser.add_argument("--seed", type=int, default=0, help="seed of all draws (default 0)")
    parser.add_argument("--json", action="store_true",
                        help="print a JSON object (its 'results' are the table's rows)")
    parser.add_argument("-o", "--out", type=Path, default=Path("evaluation"),
                        help=f"folder for {FIGURE} (default ./evaluation)")
    parser.add_argument("--strategies", type=_names,
                        help="comma-separated strategies to run (default all)")
    parser.add_argument("--starts", type=_names,
                        default=list(START_NAMES),
                        help="comma-separated starts: nominal, random (the default: the "
                             "paper's) and model (state and belief from the model's start)")
    parser.add_argument("--sweep-episodes", type=int, default=SWEEP_EPISODES,
                        help="episodes per K tried for D-X and A-X, drawn with other seeds "
                             f"(default {SWEEP_EPISODES})")
    parser.add_argument("--policy-seconds", type=float, default=POLICY_SECONDS,
                        help=f"time to solve the point-based policy (default {POLICY_SECONDS:g})")
    parser.add_argument("--policy", type=Path, metavar="FILE.alpha",
                        help="alpha vectors for POLICY (from vigia solve -o), instead of solving")
    parser.add_argument("--tolerance", type=float, default=TAIL_TOLERANCE,
                        help="bound on the discounted reward beyond the horizon "
                             f"(default {TAIL_TOLERANCE:g})")
    parser.add_argument("--horizon", type=int,
                        help="steps per episode (default: from --tolerance; needed at discount 1)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    policy = None if args.policy is None else read_alpha(args.policy)
    found = evaluate(model, episodes=args.episodes, seed=args.seed, strategies=args.strategies,
                     starts=args.starts,
                     sweep_episodes=args.sweep_episodes, policy_seconds=args.policy_seconds,
                     policy=policy,
                     tolerance=args.tolerance, horizon=args.horizon, progress=not args.quiet)
    from vigia.plots.evaluation import plot_evaluation

    figure = plot_evaluation(found, args.out / FIGURE)
    if args.json:
        print(json.dumps({**found.to_json(), "figure": str(figure)}, indent=2))
        return 0
    print(f"{found.model}: discount {found.discount:g}, {found.episodes:,} episodes of "
          f"{found.horizon} steps (discounted tail < {found.tail_bound:.2g}), seed {found.seed}")
    print(found.table())
    if args.policy is not None:
        print(f"POLICY: the alpha vectors of {args.policy}")
    elif found.policy:
        print(f"POLICY: point-based, solved in {found.policy['seconds']:.1f} s, bounds at the "
              f"start belief [{found.policy['lower']:.4g}, {found.policy['upper']:.4g}]")
    for note in found.notes:
        print(f"note: {note}")
    print(f"figure: {figure}; {found.seconds:.1f} s in all", file=sys.stderr)
    return 0
