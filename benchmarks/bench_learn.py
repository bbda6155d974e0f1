"""Learning the robot model: recovery of known numbers, and the speed of the E-step.

    .venv/bin/python benchmarks/bench_learn.py [--seed 0] [--doc docs/learning.md]

Recovery: a "true" robot is the embedded model with every free number's odds scaled by a factor
in [0.5, 2] (seeded). Runs of 100 steps are simulated from it (vigia.sim.trajectories: the true
numbers move the world; the robot supervises with the hand model's MLS, and one step in five
takes a random action so that every action is seen). From the first 100, 1,000, 10,000 and
100,000 steps the hand model is fitted (vigia.learn.fit, prior strength 10), once from the
observations alone (EM) and once with every step's true state (labels). The error is the mean
absolute difference of the log-odds of the fitted and the true numbers, over all free numbers
and over those the data determined (one expected step or more); the hand model's own error is
the starting point. Speed: one E-step over the 100,000 steps, compiled (numba, transitions
component by component) against the same sums in plain numpy (a loop over steps with BLAS
products), and the whole fit's time. Tables are printed and written into ``--doc`` between the
``learn:recovery`` and ``learn:speed`` markers; the figure goes to ``--figure``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
from doctable import write_between

from vigia.decision import solved_decisor
from vigia.learn import fit, from_trajectories
from vigia.learn.em import expectations
from vigia.learn.hmm import forward_backward, forward_backward_reference
from vigia.learn.params import named_numbers, perturbed
from vigia.model.robot import robot_factored
from vigia.sim.trajectories import sample_trajectories

SIZES = (100, 1_000, 10_000, 100_000)
RUN_STEPS = 100


def logit(p: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-12, 1 - 1e-12)
    return np.log(p / (1 - p))


def errors(fitted: dict[str, float], truth: dict[str, float], names: list[str],
           average: str = "mean") -> float:
    if not names:
        return float("nan")
    f = np.array([fitted[n] for n in names])
    t = np.array([truth[n] for n in names])
    return float(getattr(np, average)(np.abs(logit(f) - logit(t))))


def write_learn_block(doc: Path, name: str, text: str) -> None:
    """Write a table between docs/learning.md's ``learn:NAME`` markers."""
    write_between(doc, f"<!-- learn:{name}:begin -->", f"<!-- learn:{name}:end -->", text)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--strength", type=float, default=10.0)
    parser.add_argument("--iterations", type=int, default=100)
    parser.add_argument("--doc", type=Path, default=Path("docs/learning.md"))
    parser.add_argument("--figure", type=Path, default=Path("docs/figures/learning-recovery.png"))
    args = parser.parse_args()

    hand = robot_factored()
    truth = perturbed(hand, np.random.default_rng(args.seed))
    true_numbers, hand_numbers = named_numbers(truth), named_numbers(hand)
    names = list(true_numbers)
    hand_flat = hand.compile()
    largest = max(args.sizes)
    episodes = -(-largest // RUN_STEPS)
    t0 = time.perf_counter()
    data = sample_trajectories(truth.compile(), solved_decisor("MLS", hand_flat), episodes,
                               RUN_STEPS, np.random.default_rng(args.seed + 1),
                               belief_model=hand_flat, explore=0.2)
    print(f"simulated {episodes * RUN_STEPS:,} steps in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr)
    start_error = errors(hand_numbers, true_numbers, names)
    start_median = errors(hand_numbers, true_numbers, names, "median")
    rows = []
    timing: dict[str, float] = {}
    for size in sorted(args.sizes):
        runs_needed = -(-size // RUN_STEPS)
        steps = min(size, RUN_STEPS)
        cut = (data.states[:runs_needed, :steps + 1], data.actions[:runs_needed, :steps],
               data.observations[:runs_needed, :steps])
        row: dict[str, float] = {"steps": runs_needed * steps}
        for labeled in (False, True):
            runs = from_trajectories(hand, *cut, labeled=labeled)
            t0, c0 = time.perf_counter(), time.process_time()
            result = fit(hand, runs, strength=args.strength, iterations=args.iterations,
                         tolerance=1e-6)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            fitted = {n.name: n.value for n in result.numbers}
            determined = [n.name for n in result.numbers if n.determined]
            key = "labels" if labeled else "em"
            row[f"{key}_all"] = errors(fitted, true_numbers, names)
            row[f"{key}_median"] = errors(fitted, true_numbers, names, "median")
            row[f"{key}_determined"] = errors(fitted, true_numbers, determined)
            row[f"{key}_count"] = len(determined)
            row[f"{key}_iterations"] = len(result.loglik) - 1
            print(f"{size:>7,} steps, {key:6s}: error {row[f'{key}_all']:.3f} "
                  f"({len(determined)} determined), {len(result.loglik) - 1} iterations, "
                  f"{wall:.1f} s wall, {cpu:.1f} s CPU", file=sys.stderr)
            if size == largest:
                timing[f"fit_{key}_wall"], timing[f"fit_{key}_cpu"] = wall, cpu
                timing[f"fit_{key}_iterations"] = len(result.loglik) - 1
        rows.append(row)

    lines = [f"Seed {args.seed}; {len(names)} free numbers; prior strength {args.strength:g}; "
             "error = |log-odds(fitted) - log-odds(true)|, its mean over all numbers, its "
             "median, and its mean over the numbers the data determined (n of them). The hand "
             f"model's error: mean {start_error:.3f}, median {start_median:.3f}.", "",
             "| steps | EM: mean | EM: median | EM: determined (n) | labels: mean "
             "| labels: median | labels: determined (n) | EM iterations |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {int(r['steps']):,} | {r['em_all']:.3f} | {r['em_median']:.3f} | "
                     f"{r['em_determined']:.3f} ({int(r['em_count'])}) | "
                     f"{r['labels_all']:.3f} | {r['labels_median']:.3f} | "
                     f"{r['labels_determined']:.3f} ({int(r['labels_count'])}) | "
                     f"{int(r['em_iterations'])} |")
    recovery = "\n".join(lines)
    print(recovery)

    # speed: one E-step over the largest data, compiled against plain numpy, same process
    runs = from_trajectories(hand, data.states[:, :RUN_STEPS + 1], data.actions,
                             data.observations)
    runs = runs.subset(range(min(len(runs), -(-largest // RUN_STEPS))))
    expectations(hand, runs)  # compile / load the kernel first
    measured = {}
    for label, kernel in (("plain numpy forward-backward", forward_backward_reference),
                          ("compiled (numba), dense transitions", _dense),
                          ("compiled (numba), component by component", forward_backward)):
        best = (np.inf, np.inf)
        for _ in range(2):
            t0, c0 = time.perf_counter(), time.process_time()
            expectations(hand, runs, kernel)
            best = min(best, (time.perf_counter() - t0, time.process_time() - c0))
        measured[label] = best
    base = measured["plain numpy forward-backward"]
    load = os.getloadavg()[0]
    speed = [f"One E-step over {runs.steps:,} steps ({len(runs)} runs of {RUN_STEPS}), best of "
             f"2; the machine was shared (load average {load:.1f} on {os.cpu_count()} cores), "
             "so CPU seconds are given too; BLAS single-threaded for both.", "",
             "| E-step | wall s | CPU s | speed-up (CPU) |", "|---|---:|---:|---:|"]
    for label, (wall, cpu) in measured.items():
        speed.append(f"| {label} | {wall:.2f} | {cpu:.2f} | {base[1] / cpu:.1f}x |")
    if timing:
        speed += ["", f"The whole fit of {runs.steps:,} steps: EM from observations "
                      f"{timing['fit_em_iterations']:.0f} iterations in "
                      f"{timing['fit_em_wall']:.0f} s wall ({timing['fit_em_cpu']:.0f} s CPU); "
                      f"with labels {timing['fit_labels_iterations']:.0f} iterations in "
                      f"{timing['fit_labels_wall']:.0f} s wall ({timing['fit_labels_cpu']:.0f} s "
                      "CPU)."]
    speed_text = "\n".join(speed)
    print(speed_text)

    plot(rows, start_error, start_median, args.figure)
    if args.doc:
        write_learn_block(args.doc, "recovery", recovery)
        write_learn_block(args.doc, "speed", speed_text)
    return 0


def _dense(*args: object, factors: object = None) -> object:
    return forward_backward(*args)  # type: ignore[arg-type]


def plot(rows: list[dict[str, float]], start_error: float, start_median: float,
         path: Path) -> None:
    from vigia.extras import require

    matplotlib = require("plot", "matplotlib")
    matplotlib.use("Agg")
    plt = require("plot", "matplotlib.pyplot")

    steps = [r["steps"] for r in rows]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    ax.axhline(start_error, color="0.5", linestyle="-", label="hand model (start): mean")
    ax.axhline(start_median, color="0.5", linestyle="--", label="hand model: median")
    ax.plot(steps, [r["em_all"] for r in rows], "o-", label="EM, observations only: all")
    ax.plot(steps, [r["em_determined"] for r in rows], "o:", label="EM: determined numbers")
    ax.plot(steps, [r["em_median"] for r in rows], "o--", label="EM: median")
    ax.plot(steps, [r["labels_all"] for r in rows], "s-", label="with labels: all")
    ax.plot(steps, [r["labels_median"] for r in rows], "s--", label="with labels: median")
    ax.set_xscale("log")
    ax.set_xlabel("steps of recorded runs")
    ax.set_ylabel("|log-odds error| of the numbers")
    ax.set_title("Recovering a perturbed robot model")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
