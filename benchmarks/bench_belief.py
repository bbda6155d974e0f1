"""Speed of the exact belief update (eq. 6) and of the decisors on the paper's robot model.

Prints two tables. Beliefs: the single update (goal: median 2 us or less, the Python call
included) and batched updates (goal: 10,000,000 beliefs/s or more at batch 4096 on two cores),
each with its ratio against a plain numpy baseline run in the same process: ``x = b @ T[a] *
O[a][:, z]``, ``x / x.sum()``, one belief at a time; against the previous kernel
(:class:`KroneckerBlas`: one Kronecker split ``kron(F, G)`` of each ``T[a]`` applied as two
numpy/BLAS products per action group, then a compiled observe-and-normalize pass); and against
the passes kernel (the same :class:`~vigia.belief.BeliefUpdater` without its tile kernel: what
batches ran before it), all run turn by turn so that load weighs on all alike. The batch holds
beliefs, actions and observations as they occur: robot episodes run under MLS, half from the
nominal state, half from a random one. A second batch is all FP (the action with 16
observations). The ceiling rows are a bare loop of independent multiply-adds in registers
(numba, the same compiler), on one thread and on two: the machine's measured peak, and the FP
batch's rate at that peak given its multiply-adds per belief. Decisors: ``decide_batch`` on
10,000 beliefs, against the same decisor's ``decide`` one belief at a time. The belief table is
written into ``--doc`` between the ``bench_belief`` markers.

    .venv/bin/python benchmarks/bench_belief.py [--doc docs/decisors.md] [--repeat 15]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
from doctable import write_between

from vigia.belief import BeliefUpdater, kronecker_factors
from vigia.decision import STRATEGIES, make_decisor, solved_decisor
from vigia.formats import load_model
from vigia.model import POMDP
from vigia.sim import Omniscient
from vigia.solvers.mdp import value_iteration

BATCH = 4096
SINGLE_GOAL_US = 2.0
BATCH_GOAL = 10_000_000
BEGIN, END = "<!-- bench_belief: begin -->", "<!-- bench_belief: end -->"
#: Multiply-adds per round of the ceiling loop (16 independent chains of 4 doubles).
CEILING_WIDTH = 64


@numba.njit(cache=True, nogil=True, fastmath={"contract"})
def _fma_chains(rounds, seed):  # pragma: no cover (compiled)
    acc = seed.copy()
    for _ in range(rounds):
        for q in range(CEILING_WIDTH):
            acc[q] = acc[q] * 0.9999999 + 1e-9
    return acc.sum()


@numba.njit(cache=True, nogil=True, parallel=True, fastmath={"contract"})
def _fma_chains_parallel(rounds, seed, threads):  # pragma: no cover (compiled)
    total = 0.0
    for _ in numba.prange(threads):
        total += _fma_chains(rounds, seed)
    return total


def fma_ceiling(threads: int, rounds: int = 2_000_000) -> tuple[float, float]:
    """Multiply-adds of :func:`_fma_chains` on ``threads`` threads per wall second and per
    CPU second of the process: the best of three runs each."""
    seed = np.ones(CEILING_WIDTH)
    _fma_chains_parallel(10, seed, threads)
    wall = cpu = 0.0
    for _ in range(3):
        began, began_cpu = time.perf_counter(), time.process_time()
        _fma_chains_parallel(rounds, seed, threads)
        work = threads * rounds * CEILING_WIDTH
        wall = max(wall, work / (time.perf_counter() - began))
        cpu = max(cpu, work / (time.process_time() - began_cpu))
    return wall, cpu


def multiply_adds(updater: BeliefUpdater, a: int) -> int:
    """Multiply-adds of one belief's update with action ``a`` in the tile kernel: each pass's
    ``S / k`` times its non-zeros, then the observation and its sum (``2 S``)."""
    S = updater.num_states
    passes = updater.tile_plans[a] or []
    return sum(S // len(p.factor) * int(np.count_nonzero(p.factor)) for p in passes) + 2 * S


@numba.njit(cache=True, nogil=True)
def _observe_rows(predicted, columns, column_of, rows, out):  # pragma: no cover (compiled)
    for k in range(predicted.shape[0]):
        column = columns[column_of[k]]
        total = 0.0
        for s in range(predicted.shape[1]):
            total += predicted[k, s] * column[s]
        scale = 1.0 / total
        for s in range(predicted.shape[1]):
            out[rows[k], s] = predicted[k, s] * column[s] * scale


class KroneckerBlas:
    """The previous batch kernel (vigia before the compiled passes), as the baseline: per
    action group, ``beliefs @ kron(F, G)`` as ``(B, m, n) @ G`` then ``F^T @ ...`` (numpy
    matmul), then one compiled pass that observes and normalizes each row."""

    def __init__(self, model: POMDP) -> None:
        self.T = [model.dense_T(a) for a in range(model.num_actions)]
        self.factors = []
        for T in self.T:
            found = kronecker_factors(T)
            if found is not None and 4 * sum(len(f) for f in found) > len(T):
                found = None
            self.factors.append(None if found is None else (np.ascontiguousarray(found[0].T),
                                                            found[1]))
        self.columns = np.ascontiguousarray(
            np.concatenate([model.dense_O(a).T for a in range(model.num_actions)]))
        self.Z = model.num_observations

    def update_batch(self, beliefs: np.ndarray, actions: np.ndarray, observations: np.ndarray
                     ) -> np.ndarray:
        out = np.empty(beliefs.shape)
        order = np.argsort(actions, kind="stable")
        bounds = np.r_[0, np.cumsum(np.bincount(actions, minlength=len(self.T)))]
        for a in np.flatnonzero(np.diff(bounds)):
            rows = order[bounds[a]:bounds[a + 1]]
            chosen = beliefs if rows.size == len(beliefs) else beliefs[rows]
            if self.factors[a] is None:
                predicted = chosen @ self.T[a]
            else:
                Ft, G = self.factors[a]
                m, n = len(Ft), len(G)
                inner = np.matmul(chosen.reshape(-1, m, n), G)
                predicted = np.matmul(Ft, inner).reshape(len(rows), -1)
            _observe_rows(predicted, self.columns, a * self.Z + observations[rows], rows, out)
        return out


def per_call(fn: Callable[[], object], number: int, repeat: int, cpu: list[float] | None = None
             ) -> list[float]:
    """Wall seconds per call, one figure per repetition of ``number`` calls; the process's CPU
    seconds per call (all its threads) appended to ``cpu`` where given."""
    fn()
    found = []
    for _ in range(repeat):
        began, began_cpu = time.perf_counter(), time.process_time()
        for _ in range(number):
            fn()
        found.append((time.perf_counter() - began) / number)
        if cpu is not None:
            cpu.append((time.process_time() - began_cpu) / number)
    return found


def interleaved(fns: dict[str, tuple[Callable[[], object], int]], repeat: int
                ) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Wall and CPU seconds per call of each ``(fn, number)``, the functions taking turns, so
    that a load that comes and goes weighs on all of them alike."""
    found: dict[str, list[float]] = {name: [] for name in fns}
    cpu: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, (fn, number) in fns.items():
            found[name] += per_call(fn, number, 1, cpu[name])
    return found, cpu


def occurring_batch(model: POMDP, size: int, steps: int, seed: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Beliefs, actions and observations after ``steps`` steps of MLS episodes."""
    rng = np.random.default_rng(seed)
    updater, decisor = BeliefUpdater(model), solved_decisor("MLS", model)
    S = model.num_states
    states = np.where(np.arange(size) < size // 2, model.states.index("nominal"),
                      rng.integers(S, size=size))
    beliefs = np.where((np.arange(size) < size // 2)[:, None], np.eye(S)[states],
                       np.full(S, 1.0 / S))
    cum_T = [np.cumsum(model.dense_T(a), axis=1) for a in range(model.num_actions)]
    cum_O = [np.cumsum(model.dense_O(a), axis=1) for a in range(model.num_actions)]

    def draw(cum: np.ndarray, rows: np.ndarray) -> np.ndarray:
        u = rng.random(rows.size)[:, None]
        return np.minimum((cum[rows] < u).sum(axis=1), cum.shape[1] - 1)

    for step in range(steps + 1):
        actions = decisor.decide_batch(beliefs)
        observations = np.empty(size, dtype=np.int64)
        for a in np.unique(actions):
            rows = np.flatnonzero(actions == a)
            states[rows] = draw(cum_T[a], states[rows])
            observations[rows] = draw(cum_O[a], states[rows])
        if step == steps:
            return beliefs, actions, observations
        beliefs = updater.update_batch(beliefs, actions, observations)
    raise AssertionError("unreachable")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--doc", type=Path, default=Path("docs/decisors.md"))
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    model = load_model("robot")
    updater = BeliefUpdater(model)
    passes = BeliefUpdater(model)
    passes._tiles = None  # the passes kernel: how batches ran before the tile kernel
    T = [model.dense_T(a) for a in range(model.num_actions)]
    O = [model.dense_O(a) for a in range(model.num_actions)]

    def baseline(b: np.ndarray, a: int, z: int) -> np.ndarray:
        x = b @ T[a] * O[a][:, z]
        return x / x.sum()

    beliefs, actions, observations = occurring_batch(model, BATCH, steps=20, seed=1)
    fp_only = np.zeros(BATCH, dtype=np.int64)
    fp_obs = np.array([np.random.default_rng(2).choice(model.num_observations, p=O[0][s])
                       for s in np.argmax(beliefs, axis=1)])
    b, a, z = beliefs[0], int(actions[0]), int(observations[0])
    np.testing.assert_allclose(updater.update(b, a, z), baseline(b, a, z), rtol=1e-12)
    old = KroneckerBlas(model)
    for acts, obs in ((actions, observations), (fp_only, fp_obs)):
        exact = np.array([baseline(*row) for row in zip(beliefs, acts, obs, strict=True)])
        for kernel in (updater, passes, old):
            np.testing.assert_allclose(kernel.update_batch(beliefs, acts, obs), exact,
                                       rtol=1e-12, atol=1e-300)

    load_before = os.getloadavg()[0]
    print(f"robot model: {model.num_states} states, {model.num_actions} actions, "
          f"{model.num_observations} observations; {os.cpu_count()} cores, load "
          f"{load_before:.2f}, {numba.get_num_threads()} numba threads, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    mix = {model.actions[i]: int(n) for i, n in enumerate(np.bincount(actions,
                                                                       minlength=7)) if n}
    print(f"occurring batch: actions {mix}, {len(set(zip(actions, observations, strict=True)))} "
          f"(action, observation) pairs; the single update: action {model.actions[a]}")
    print()
    per = {"single": 1, "numpy single": 1, "mix": BATCH, "FP": BATCH, "passes mix": BATCH,
           "passes FP": BATCH, "old mix": BATCH, "old FP": BATCH, "numpy loop": 256}
    times, cpu = interleaved({
        "single": (lambda: updater.update(b, a, z), 2000),
        "numpy single": (lambda: baseline(b, a, z), 2000),
        "mix": (lambda: updater.update_batch(beliefs, actions, observations), 10),
        "FP": (lambda: updater.update_batch(beliefs, fp_only, fp_obs), 10),
        "passes mix": (lambda: passes.update_batch(beliefs, actions, observations), 10),
        "passes FP": (lambda: passes.update_batch(beliefs, fp_only, fp_obs), 10),
        "old mix": (lambda: old.update_batch(beliefs, actions, observations), 10),
        "old FP": (lambda: old.update_batch(beliefs, fp_only, fp_obs), 10),
        "numpy loop": (lambda: [baseline(*row) for row in zip(
            beliefs[:256], actions[:256], observations[:256], strict=True)], 2),
    }, repeat=args.repeat)
    ceiling = {n: fma_ceiling(n) for n in (1, 2)}
    load_after = os.getloadavg()[0]
    median = {k: statistics.median(v) / per[k] for k, v in times.items()}
    best = {k: min(v) / per[k] for k, v in times.items()}
    median_cpu = {k: statistics.median(v) / per[k] for k, v in cpu.items()}
    lines = ["| per belief | wall median | wall best | CPU median | rate (wall median) | "
             "vs numpy | vs passes kernel | vs old kernel | goal |",
             "|---|---|---|---|---|---|---|---|---|"]
    rows = (("single (Python call included)", "single", "numpy single", None, None),
            ("numpy: `b @ T[a] * O[a][:, z]`, normalized", "numpy single", "numpy single",
             None, None),
            ("batch 4096, occurring mix (tile kernel)", "mix", "numpy loop", "passes mix",
             "old mix"),
            ("batch 4096, all FP (tile kernel)", "FP", "numpy loop", "passes FP", "old FP"),
            ("passes kernel (before), occurring mix", "passes mix", "numpy loop", "passes mix",
             "old mix"),
            ("passes kernel (before), all FP", "passes FP", "numpy loop", "passes FP",
             "old FP"),
            ("old kernel (KroneckerBlas), occurring mix", "old mix", "numpy loop",
             "passes mix", "old mix"),
            ("old kernel (KroneckerBlas), all FP", "old FP", "numpy loop", "passes FP",
             "old FP"),
            ("numpy, one belief at a time", "numpy loop", "numpy loop", None, None))
    for label, key, base, before, previous in rows:
        goal = ""
        if key == "single":
            goal = "met" if median[key] * 1e6 <= SINGLE_GOAL_US else "MISSED"
        elif key in ("mix", "FP"):
            goal = "met" if 1 / median[key] >= BATCH_GOAL else "MISSED"
        vs_before = "" if before is None else f"{median[before] / median[key]:.2f}x"
        vs_old = "" if previous is None else f"{median[previous] / median[key]:.2f}x"
        lines.append(f"| {label} | {median[key] * 1e6:.3f} us | {best[key] * 1e6:.3f} us | "
                     f"{median_cpu[key] * 1e6:.3f} us | {1 / median[key]:,.0f}/s | "
                     f"{median[base] / median[key]:.2f}x | {vs_before} | {vs_old} | {goal} |")
    fma = multiply_adds(updater, 0)
    for n, (wall, per_cpu) in ceiling.items():
        lines.append(f"| ceiling: bare multiply-add loop, {n} thread{'s' * (n > 1)} | "
                     f"{wall / 1e9:.1f} G/s | | {per_cpu / 1e9:.1f} G per CPU s | FP at that "
                     f"rate: {wall / fma:,.0f}/s | | | | FP batch: "
                     f"{fma / median_cpu['FP'] / per_cpu:.0%} of it per CPU s |")
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    footer = (f"\n\n`benchmarks/bench_belief.py`, {when}, {args.repeat} interleaved "
              f"repetitions; load average {load_before:.1f} before "
              f"and {load_after:.1f} after on {os.cpu_count()} cores (shared), "
              f"{numba.get_num_threads()} numba threads. Wall: seconds per belief of each "
              "repetition; CPU: the process's CPU seconds (all threads) per belief. FP's update "
              f"is {fma:,} multiply-adds in the tile kernel (its factors one by one, the "
              "observation and its sum).")
    text = "\n".join(lines)
    print(text + footer)
    if args.doc.is_file():
        write_between(args.doc, BEGIN, END, text + footer)
        print(f"table written into {args.doc}")
    print()
    mdp = value_iteration(model)
    many = np.concatenate([beliefs, beliefs, beliefs])[:10_000]
    print(f"{'decide_batch, 10,000 beliefs':34s} {'per call':>12s} {'rate':>14s} "
          f"{'vs decide':>9s}")
    truth = np.argmax(many, axis=1)
    omni = Omniscient(model, mdp)  # the simulator's oracle: true states in, no decide()
    t = statistics.median(per_call(lambda: omni.act_batch(truth), 3, 3))
    one = statistics.median(per_call(lambda: omni.act_batch(truth[5:6]), 200, 3))
    print(f"{'OMNI':34s} {t * 1e3:9.2f} ms {10_000 / t:10,.0f} /s {one * 10_000 / t:8.1f}x")
    for name in STRATEGIES:
        if name == "POLICY":
            continue
        decisor = make_decisor(name, model, mdp=mdp, threshold=0.3 if "-" in name else None)
        t = statistics.median(per_call(lambda d=decisor: d.decide_batch(many), 3, 3))
        one = statistics.median(per_call(lambda d=decisor: d.decide(many[5]), 200, 3))
        print(f"{name:34s} {t * 1e3:9.2f} ms {10_000 / t:10,.0f} /s {one * 10_000 / t:8.1f}x")


if __name__ == "__main__":
    main()
