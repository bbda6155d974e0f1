"""``vigia learn RUN...``: fit a factored model's numbers to recorded runs (traces, bags)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HELP = "fit the model's numbers to recorded runs (traces and bags) by EM, keeping its structure"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN",
                        help="supervision traces (.jsonl) and rosbag2 recordings")
    parser.add_argument("--model", default="robot",
                        help="the factored model to fit; its numbers are the prior (default: "
                             "the embedded robot model)")
    parser.add_argument("-o", "--output", type=Path,
                        help="write the fitted model here (default: print it, or with --json "
                             "only the numbers)")
    parser.add_argument("--prior-strength", type=float, default=None, metavar="W",
                        help="pseudo-counts of the model's numbers per distribution (default "
                             "10: about ten steps' worth; 0: maximum likelihood)")
    parser.add_argument("--holdout", type=float, default=0.2, metavar="F",
                        help="share of the runs held out to score the fit (every 1/F-th run; "
                             "default 0.2; 0: fit on all)")
    parser.add_argument("--iterations", type=int, default=None,
                        help="at most this many EM iterations (default 200)")
    parser.add_argument("--config", type=Path,
                        help="monitor and supervisor config (TOML) for the bags' replay "
                             "(default: the recorded run's, else vigia's)")
    for flag, default, what in (("--odom", "/odom", "odometry"), ("--cmd-vel", "/cmd_vel",
                                "command"), ("--plan", "/plan", "plan"),
                                ("--goal", "/goal_pose", "goal"),
                                ("--pose", "/amcl_pose", "map-frame pose estimate")):
        parser.add_argument(flag, default=default, help=f"{what} topic in the bags "
                            f"(default {default})")
    parser.add_argument("--time", choices=("header", "log"), default="header",
                        help="time bag samples by header stamps (default) or log times")
    parser.add_argument("--json", action="store_true",
                        help="print a JSON object: the fitted numbers, held-out log-likelihood")


def run(args: argparse.Namespace) -> int:
    from vigia.formats import load_factored, write_text
    from vigia.learn import PRIOR_STRENGTH, LearnError, fit, fitted_text, loglik, read_runs
    from vigia.learn.em import MAX_ITERATIONS

    prior = load_factored(args.model)
    if prior is None:
        raise LearnError(f"{args.model}: a plain .POMDP file has no factored structure to fit; "
                         "give a factored model (docs/model-language.md)")
    if not 0.0 <= args.holdout < 1.0:
        raise LearnError(f"--holdout is a share of the runs in [0, 1), got {args.holdout}")
    strength = PRIOR_STRENGTH if args.prior_strength is None else args.prior_strength
    setup = None
    if args.config is not None:
        from vigia.monitors import build_monitors, read_config
        from vigia.supervisor import SupervisorConfig

        table, source = read_config(args.config)
        setup = (SupervisorConfig.from_table(table, source), build_monitors(table, source))
    from vigia.ros import Topics

    runs = read_runs(prior, args.runs, topics=Topics(args.odom, args.cmd_vel, args.plan,
                                                     args.goal, args.pose),
                     time=args.time, setup=setup)
    every = round(1 / args.holdout) if args.holdout > 0 else 0
    held = [r for r in range(len(runs)) if every and r % every == every - 1]
    train = runs.subset([r for r in range(len(runs)) if r not in held]) if held else runs
    test = runs.subset(held) if held else None

    def progress(iteration: int, ll: float, objective: float) -> None:
        print(f"iteration {iteration:3d}: log-likelihood {ll:.6f} (with the prior "
              f"{objective:.6f})", file=sys.stderr, flush=True)

    print(f"learning from {len(train)} runs, {train.steps} steps ({train.labeled} labeled)"
          + (f"; {len(held)} runs held out" if held else ""), file=sys.stderr)
    result = fit(prior, train, strength=strength, progress=progress,
                 iterations=MAX_ITERATIONS if args.iterations is None else args.iterations)
    text = fitted_text(result, ", ".join(str(p) for p in args.runs))
    if args.output is not None:
        write_text(args.output, text)
    held_out = None
    if test is not None:
        before, after = loglik(prior, test), loglik(result.model, test)
        held_out = {"runs": len(test), "steps": test.steps, "loglik_prior": before,
                    "loglik_fitted": after, "per_step_prior": before / test.steps,
                    "per_step_fitted": after / test.steps}
    if args.json:
        print(json.dumps({
            "model": prior.source, "runs": len(train), "steps": train.steps,
            "labeled_steps": train.labeled, "prior_strength": strength,
            "iterations": len(result.loglik) - 1, "converged": result.converged,
            "loglik": list(result.loglik), "objective": result.objective.tolist(),
            "held_out": held_out, "numbers": [n.as_json() for n in result.numbers],
            "undetermined": [n.name for n in result.undetermined],
            "output": None if args.output is None else str(args.output)}, allow_nan=False))
    else:
        if args.output is None:
            sys.stdout.write(text)
        summary = (f"fitted {len(result.numbers) - len(result.undetermined)} numbers "
                   f"({len(result.undetermined)} undetermined, left at the prior)")
        if held_out is not None:
            summary += (f"; held-out log-likelihood per step {held_out['per_step_prior']:.4f}"
                        f" -> {held_out['per_step_fitted']:.4f}")
        print(summary + (f"; wrote {args.output}" if args.output else ""), file=sys.stderr)
    return 0
