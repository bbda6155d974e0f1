"""Quality of the point-based solvers at equal CPU time, next to SARSOP on the same machine.

Default: every corpus file of 200 states and more (RockSample_4_4, RockSample_5_5,
RockSample_7_8, tag-avoid). HSVI2 runs ``--time-limit`` CPU seconds (60) per file and its lower
bound on the start belief's value is read at 30 s and at the end from the run's history; beside
it SARSOP's lower bound after 30 s and 60 s: run here, in the same session, where ``--sarsop``
names a built ``pomdpsol`` (its ``--timeout`` counts CPU seconds too), else the 60 s figures of
the corpus's ``sarsop-60s.tsv`` (measured on this machine) and no 30 s figure. ``--doc`` writes
the table into docs/solvers.md between its markers. Files outside the corpus are added by path
with ``--extra`` (docs/solvers.md's field rows: Cassandra's cit and fourth, not shipped here).

    .venv/bin/python benchmarks/bench_solvers.py --sarsop /path/to/pomdpsol --doc docs/solvers.md \
        --extra /tmp/field/cit.POMDP,/tmp/field/fourth.POMDP
    .venv/bin/python benchmarks/bench_solvers.py --simulate --models tiger-grid,hallway
    .venv/bin/python benchmarks/bench_solvers.py --kernel   # the sawtooth: numba vs numpy

``--simulate`` prints the older table instead: bounds after ``--time-limit`` seconds and the
policy's simulated discounted reward (``--episodes`` x ``--steps``, seeded) beside the figures
of the corpus's index.tsv. ``--kernel`` times the upper bound's inner loop, the sawtooth over
belief points, compiled with numba against the same formula in vectorized numpy, on
hallway2's successors of sampled beliefs.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from doctable import write_between
from tqdm import tqdm

from vigia.decision.alpha import AlphaVectorPolicy
from vigia.formats.cassandra import read_pomdp
from vigia.sim.events import CommonDraws
from vigia.sim.simulator import Simulator, Start
from vigia.solvers import pointbased
from vigia.solvers.mdp import value_iteration
from vigia.solvers.pointbased import SOLVERS, PointBasedResult, solve

CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "pomdp"
SIMULATED = ("tiger-grid", "hallway", "hallway2", "tag-avoid", "RockSample_4_4", "RockSample_5_5")
#: The corpus files of at least this many states are the default.
LARGE = 200
#: Where --doc writes its table.
BEGIN, END = "<!-- bench_solvers: begin -->", "<!-- bench_solvers: end -->"


def large_models(corpus: Path) -> list[str]:
    with open(corpus / "index.tsv", newline="") as f:
        return sorted(row["file"].removesuffix(".pomdp")
                      for row in csv.DictReader(f, delimiter="\t") if int(row["states"]) >= LARGE)


def model_path(name: str, corpus: Path) -> Path:
    path = Path(name)
    return path if path.suffix.lower() == ".pomdp" else corpus / f"{name}.pomdp"


def sarsop_60s(corpus: Path) -> dict[str, float]:
    """SARSOP's lower bounds after 60 s on this machine (sarsop-60s.tsv), and where it had
    converged sooner, its converged bound (index.tsv): a bound that holds at any later time."""
    with open(corpus / "index.tsv", newline="") as f:
        found = {row["file"].removesuffix(".pomdp"): float(row["sarsop_lower"])
                 for row in csv.DictReader(f, delimiter="\t")
                 if row["sarsop_limit"].startswith("converged")}
    with open(corpus / "sarsop-60s.tsv", newline="") as f:
        found |= {row["file"].removesuffix(".pomdp"): float(row["sarsop_lower"])
                  for row in csv.DictReader(f, delimiter="\t")}
    return found


def run_sarsop(pomdpsol: Path, path: Path, limit: float) -> tuple[float, float]:
    """SARSOP's lower bound at the start belief after ``limit`` CPU seconds (``--timeout``), and
    the CPU seconds its process used (its own summary table's last row gives the bound)."""
    with tempfile.TemporaryDirectory() as tmp:
        began = os.times()
        done = subprocess.run([str(pomdpsol), str(path), "--timeout", f"{limit:g}", "-o",
                               str(Path(tmp) / "out.policy")], capture_output=True, text=True,
                              timeout=20 * limit + 600, check=False)
        ended = os.times()
    rows = re.findall(r"^\s*([\d.]+)\s+(\d+)\s+(\d+)\s+(-?[\d.e+-]+)\s+(-?[\d.e+-]+)",
                      done.stdout, flags=re.M)
    if not rows:
        raise RuntimeError(f"pomdpsol printed no bounds for {path}: {done.stdout[-500:]}"
                           f"{done.stderr[-500:]}")
    cpu = (ended.children_user - began.children_user) + (ended.children_system
                                                          - began.children_system)
    return float(rows[-1][3]), cpu


def lower_at(found: PointBasedResult, seconds: float) -> float:
    """The lower bound at ``seconds`` CPU seconds of the run (the last one reported by then)."""
    return max((b.lower for b in found.history if b.seconds <= seconds), default=-math.inf)


def compare_table(args: argparse.Namespace) -> list[str]:
    names = args.models.split(",") if args.models else large_models(args.corpus)
    names += [name for name in args.extra.split(",") if name]
    reference = sarsop_60s(args.corpus)
    checkpoints = (args.time_limit / 2, args.time_limit)
    # Every run's figures go to --cache as they come, so that a table can be finished later.
    done = json.loads(args.cache.read_text()) if args.cache and args.cache.exists() else {}
    loads = done.setdefault("loads", [])  # the load average after each run, for the table
    for name in tqdm(names, desc="HSVI2", file=sys.stderr):
        path = model_path(name, args.corpus)
        key = f"hsvi {path.stem} {args.time_limit:g}"
        if key not in done:
            model = read_pomdp(path)
            found = solve(model, time_limit=args.time_limit)
            done[key] = {"lower": [lower_at(found, t) for t in checkpoints],
                         "upper": found.upper, "states": model.num_states,
                         "observations": model.num_observations}
            loads.append(os.getloadavg()[0])
            if args.cache:
                args.cache.write_text(json.dumps(done, indent=1))
    for name in tqdm(names if args.sarsop else (), desc="SARSOP", file=sys.stderr):
        path = model_path(name, args.corpus)
        for t in checkpoints:
            key = f"sarsop {path.stem} {t:g}"
            if key not in done:
                done[key] = run_sarsop(args.sarsop, path, t)[0]
                loads.append(os.getloadavg()[0])
                if args.cache:
                    args.cache.write_text(json.dumps(done, indent=1))
    header = ("model", "states", "obs", *(f"HSVI2 {t:g} s" for t in checkpoints),
              *(f"SARSOP {t:g} s" for t in checkpoints), "ahead at", "HSVI2 upper")
    rows = []
    for name in names:
        stem = model_path(name, args.corpus).stem
        ours = done[f"hsvi {stem} {args.time_limit:g}"]
        theirs = [done.get(f"sarsop {stem} {t:g}", math.nan) for t in checkpoints]
        if math.isnan(theirs[1]) and args.time_limit == 60:
            theirs[1] = reference.get(stem, math.nan)
        ahead = [f"{t:g} s" for t, a, b in zip(checkpoints, ours["lower"], theirs, strict=True)
                 if a >= b - 5e-5]
        rows.append((stem, str(ours["states"]), str(ours["observations"]),
                     *(f"{v:.4f}" for v in ours["lower"]),
                     *("-" if math.isnan(v) else f"{v:.4f}" for v in theirs),
                     ", ".join(ahead) or "no", f"{ours['upper']:.4f}"))
    ran = {t for t in checkpoints for name in names
           if f"sarsop {model_path(name, args.corpus).stem} {t:g}" in done}
    source = "; ".join(
        f"SARSOP's {t:g} s: " + ("pomdpsol --timeout run here, this session" if t in ran
                                 else "sarsop-60s.tsv (this machine; converged ones: index.tsv)"
                                 if t == 60 else "not run (no --sarsop)")
        for t in checkpoints)
    lines = [f"CPU-second limits; HSVI2's lower bound at {checkpoints[0]:g} s read from its "
             f"{checkpoints[1]:g} s run; {source}; load average {min(loads, default=0):.1f} "
             f"to {max(loads, default=0):.1f} after the runs, on {os.cpu_count()} cores", "",
             "| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    lines.append("")
    lines.append("Ahead: HSVI2's lower bound at least SARSOP's at that CPU time (to the printed "
                 "digits).")
    return lines


def write_doc(doc: Path, lines: list[str]) -> None:
    write_between(doc, BEGIN, END, "\n".join(lines))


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


def simulate_table(args: argparse.Namespace) -> int:
    sarsop = sarsop_figures(args.corpus)
    rows = []
    models = args.models.split(",") if args.models else SIMULATED
    jobs = [(m, s) for m in models for s in args.solvers.split(",")]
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



def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit", type=float, default=60.0, help="CPU seconds per run")
    parser.add_argument("--solvers", default="hsvi",
                        help=f"--simulate: comma-separated, of {', '.join(sorted(SOLVERS))}")
    parser.add_argument("--models", default="",
                        help="comma-separated corpus names or .pomdp paths (default: every "
                             f"corpus file of {LARGE} states or more)")
    parser.add_argument("--extra", default="",
                        help="comma-separated .pomdp paths to add to the table (files not in "
                             "the corpus)")
    parser.add_argument("--sarsop", type=Path, help="a built pomdpsol to run beside")
    parser.add_argument("--doc", type=Path, help="write the table into this markdown file")
    parser.add_argument("--cache", type=Path,
                        help="a JSON file that keeps each run's figures (reused when there)")
    parser.add_argument("--simulate", action="store_true",
                        help="the older table: bounds and simulated reward vs index.tsv")
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--corpus", type=Path, default=CORPUS)
    parser.add_argument("--kernel", action="store_true", help="time the sawtooth kernel only")
    args = parser.parse_args()
    if args.kernel:
        kernel_table(args.corpus, args.seed)
        return 0
    if args.simulate:
        return simulate_table(args)
    began = time.perf_counter()
    lines = compare_table(args)
    print("\n".join(lines))
    print(f"({time.perf_counter() - began:.0f} s wall in all)")
    if args.doc is not None:
        write_doc(args.doc, lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
