"""Quality of the point-based solvers at equal time, next to SARSOP on the same kind of machine.

For tiger-grid, hallway, hallway2, tag-avoid, RockSample_4_4 and RockSample_5_5: our lower and
upper bounds on the value of the start belief after ``--time-limit`` seconds, and the policy's
simulated discounted reward (``--episodes`` episodes of ``--steps`` steps, mean +- standard
error, seeded), beside SARSOP's figures from the corpus's index.tsv (``pomdpsol --timeout``). A
row counts as "as good" when our lower bound is at least SARSOP's or our simulated reward is at
least SARSOP's minus the two standard errors combined.

    .venv/bin/python benchmarks/bench_solvers.py                 # 60 s each, HSVI2
    .venv/bin/python benchmarks/bench_solvers.py --time-limit 20 --solvers hsvi,perseus
    .venv/bin/python benchmarks/bench_solvers.py --kernel   # the sawtooth: numba vs numpy

``--kernel`` times the upper bound's inner loop, the sawtooth over belief points, compiled with
numba against the same formula in vectorized numpy, on hallway2's successors of sampled beliefs.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from vigia.decision.alpha import AlphaVectorPolicy
from vigia.formats.cassandra import read_pomdp
from vigia.sim.events import CommonDraws
from vigia.sim.simulator import Simulator, Start
from vigia.solvers import pointbased
from vigia.solvers.mdp import value_iteration
from vigia.solvers.pointbased import SOLVERS, solve

CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "pomdp"
MODELS = ("tiger-grid", "hallway", "hallway2", "tag-avoid", "RockSample_4_4", "RockSample_5_5")


def sarsop_figures(corpus: Path) -> dict[str, dict[str, str]]:
    with open(corpus / "index.tsv", newline="") as f:
        return {row["file"].removesuffix(".pomdp"): row
                for row in csv.DictReader(f, delimiter="\t")}


def simulated(model, alpha, episodes: int, steps: int, seed: int) -> tuple[float, float]:
    """Mean and standard error of the policy's discounted reward from the start belief."""
    returns = Simulator(model, horizon=steps).run(
        AlphaVectorPolicy(model, alpha), Start("start", model.start, model.start),
        CommonDraws(seed, episodes))
    return float(returns.mean()), float(returns.std(ddof=1) / math.sqrt(len(returns)))


def parse_sim(text: str) -> tuple[float, float] | None:
    if "±" not in text:
        return None
    mean, se = text.split("±")
    return float(mean), float(se)


def numpy_sawtooth(upper: pointbased.UpperBound, queries: np.ndarray) -> np.ndarray:
    """The sawtooth of :class:`~vigia.solvers.pointbased.UpperBound`, vectorized in numpy."""
    n = upper.nnz
    ratios = np.minimum.reduceat(queries[:, upper._index[:n]] * upper._value_inv[:n],
                                 upper._ptr[:upper.size], axis=1)
    drop = np.minimum(0.0, (upper._coef[:upper.size] * ratios).min(axis=1))
    return queries @ upper.corner + drop


def kernel_table(corpus: Path, seed: int) -> None:
    model = read_pomdp(corpus / "hallway2.pomdp")
    dyn = pointbased.Dynamics(model)
    mdp = value_iteration(model)
    upper = pointbased.UpperBound(pointbased.informed_upper_bound(dyn, mdp.Q + mdp.error_bound,
                                                                  5.0))
    beliefs = pointbased.sample_beliefs(dyn, model.start, np.random.default_rng(seed), 1500,
                                        np.inf)
    run = pointbased._Backups(dyn, pointbased.blind_lower_bound(dyn, 5.0), upper)
    for b in beliefs[:1000]:  # points with backed-up values, as a solver run makes them
        run.backup(run.expand(b))
    queries = []
    for b in beliefs[1000:1100]:
        reach, joint = dyn.successors(b)
        q = np.zeros((joint.shape[0] * joint.shape[1], model.num_states))
        q[:, reach] = joint.reshape(len(q), -1)
        queries.append(q[q.any(axis=1)])
    timings = {}
    for name, fn in (("numba", upper.values), ("numpy", lambda q: numpy_sawtooth(upper, q))):
        fn(queries[0])
        began = time.perf_counter()
        found = [fn(q) for q in queries]
        timings[name] = (time.perf_counter() - began) / len(queries)
        assert all(np.allclose(a, b) for a, b in zip(found, [upper.values(q) for q in queries],
                                                        strict=True))
    print(f"sawtooth on hallway2: {len(upper)} points, {len(queries)} calls of "
          f"{np.mean([len(q) for q in queries]):.0f} successors each")
    for name, seconds in timings.items():
        print(f"  {name}: {seconds * 1e3:8.3f} ms per call  "
              f"(x{timings['numpy'] / seconds:.1f} against numpy)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--solvers", default="hsvi",
                        help=f"comma-separated, of {', '.join(sorted(SOLVERS))}")
    parser.add_argument("--models", default=",".join(MODELS))
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--corpus", type=Path, default=CORPUS)
    parser.add_argument("--kernel", action="store_true", help="time the sawtooth kernel only")
    args = parser.parse_args()
    if args.kernel:
        kernel_table(args.corpus, args.seed)
        return 0
    sarsop = sarsop_figures(args.corpus)
    rows = []
    jobs = [(m, s) for m in args.models.split(",") for s in args.solvers.split(",")]
    began = time.perf_counter()
    for name, solver in tqdm(jobs, desc="models", file=sys.stderr):
        model = read_pomdp(args.corpus / f"{name}.pomdp")
        bar = tqdm(total=round(args.time_limit), desc=f"{solver} {name}", unit="s",
                   file=sys.stderr, leave=False)

        def show(now, bar=bar) -> None:
            bar.n = min(round(now.seconds), bar.total)
            bar.set_postfix_str(f"[{now.lower:.4g}, {now.upper:.4g}]", refresh=False)
            bar.update(0)

        found = solve(model, solver=solver, time_limit=args.time_limit,
                      rng=np.random.default_rng(args.seed), progress=show)
        bar.close()
        mean, se = simulated(model, found.alpha, args.episodes, args.steps, args.seed)
        ref = sarsop[name]
        ref_sim = parse_sim(ref["sarsop_sim_adr"])
        as_good = (found.lower >= float(ref["sarsop_lower"])
                   or (ref_sim is not None
                       and mean >= ref_sim[0] - math.hypot(se, ref_sim[1])))
        rows.append((name, solver, f"{found.seconds:.1f}", f"{found.lower:.4f}",
                     f"{found.upper:.4f}", f"{mean:.3f}±{se:.3f}", str(len(found.alpha)),
                     ref["sarsop_limit"], ref["sarsop_lower"], ref["sarsop_upper"],
                     ref["sarsop_sim_adr"], "yes" if as_good else "no"))
    header = ("model", "solver", "seconds", "lower", "upper", "simulated", "vectors",
              "SARSOP limit", "SARSOP lower", "SARSOP upper", "SARSOP simulated", "as good")
    widths = [max(len(str(r[i])) for r in (header, *rows)) for i in range(len(header))]
    print(f"time limit {args.time_limit:g} s; {args.episodes} episodes x {args.steps} steps, "
          f"seed {args.seed}; {time.perf_counter() - began:.0f} s in all")
    for row in (header, *rows):
        print("  ".join(str(c).rjust(w) for c, w in zip(row, widths, strict=True)))
    for solver in args.solvers.split(","):
        good = sum(r[-1] == "yes" for r in rows if r[1] == solver)
        print(f"{solver}: as good as SARSOP on {good} of "
              f"{sum(r[1] == solver for r in rows)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
