"""Speed of the exact belief update (eq. 6) and of the decisors on the paper's robot model.

Prints two tables. Beliefs: the single update (goal: median 2 us or less, the Python call
included) and batched updates (goal: 10,000,000 beliefs/s or more at batch 4096 on two cores) of
the C vector kernel (:mod:`vigia.belief._native`, where built: one belief at a time on whole
machine registers, 8 doubles with AVX-512, 4 with AVX2), each with its ratio against a plain
numpy baseline run in the same process (``x = b @ T[a] * O[a][:, z]``, ``x / x.sum()``, one
belief at a time) and against the current kernel (the numba vector kernel,
:mod:`vigia.belief._vector`, which runs the same tables and was the default before); beside them
the batch on one thread, the tile kernel and ``update_one`` (before the vector kernels), the
passes kernel (before the tile kernel) and the previous :class:`KroneckerBlas` kernel (one
Kronecker split ``kron(F, G)`` of each ``T[a]`` as two numpy/BLAS products per action group,
then a compiled observe-and-normalize pass), all run turn by turn so that load weighs on all
alike. The batch holds beliefs, actions and observations as they occur: robot episodes run under
MLS, half from the nominal state, half from a random one. A second batch is all FP (the action
with 16 observations). The ceiling rows are the machine's measured peaks: bare loops of
independent multiply-adds in registers (as many chains as the registers hold: :data:`CHAINS`),
on one thread and on two, of 4 doubles a vector (an AVX2 register) and of 8 (an AVX-512 one, the
vector kernels' unit; two AVX2 registers), with the FP batch's rate at each given its lane
multiply-adds per belief; and a copy of the batch (its 4 MB read, 4 MB written, as every update
of it must) on one thread and on two, in beliefs per second; they take their turns with the
kernels (measured after them, minutes later, the multiply-add loop once came out at 0.6x its
rate in the runs before and after). Decisors: ``decide_batch`` on 10,000 beliefs, against the
same decisor's ``decide`` one belief at a time. The belief table is written into ``--doc``
between the ``bench_belief`` markers.

    .venv/bin/python benchmarks/bench_belief.py [--doc docs/decisors.md] [--repeat 15]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import llvmlite.binding as llvm
import numba
import numpy as np
from doctable import write_between
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from vigia.belief import BeliefUpdater, kronecker_factors
from vigia.belief.exact import NATIVE_ISA
from vigia.belief.kernel import SPARSE
from vigia.decision import STRATEGIES, make_decisor, solved_decisor
from vigia.formats import load_model
from vigia.model import POMDP
from vigia.sim import Omniscient
from vigia.solvers.mdp import value_iteration

BATCH = 4096
SINGLE_GOAL_US = 2.0
BATCH_GOAL = 10_000_000
BEGIN, END = "<!-- bench_belief: begin -->", "<!-- bench_belief: end -->"
#: Seconds after a function's turn (see :func:`interleaved`), asleep; and after one that calls
#: BLAS, busy: OpenBLAS's threads keep spinning for about 0.1 s after a call (the FP batch after
#: the KroneckerBlas one ran at half speed with a pause of 0.02 s), and a core that slept 0.25 s
#: to let them stop ran the next batch at 0.8x (a batch after 0.25 s asleep: 3.78 M/s, after
#: 0.02 s: 4.69 M/s, both with the warm-up below), so this process waits them out awake.
PAUSE, BLAS_SPIN = 0.02, 0.25
#: Seconds a function runs untimed before its timed calls: a core that slept through a pause
#: runs slowly for a while after it (here a batch after 0.25 s of sleep ran at half the rate of
#: one after 0.02 s, with or without BLAS before it), which must not fall on whichever function
#: comes first after the pause.
WARM = 0.05
#: Whether this CPU has AVX-512 (32 registers of 8 doubles; else AVX2: 16 of 4).
AVX512 = bool(llvm.get_host_cpu_features().get("avx512f", False))
#: Independent chains of the ceiling loops, per vector width: as many as the registers hold
#: beside the loop's two constants (an 8-double vector is two AVX2 registers). With more, the
#: chains spill to memory: 16 chains of 4 and 12 of 8 ran at half the rate of 12 and 6 on an
#: AVX2 CPU (10.1 against 20.7 G/s, 9.8 against 20.0).
CHAINS = {4: 12, 8: 12 if AVX512 else 6}


def _fma_loop(width: int) -> Callable[[int, int], float]:
    """A bare loop on ``threads`` threads, each ``rounds`` rounds of one multiply-add on each
    of ``CHAINS[width]`` vectors of ``width`` doubles, written in LLVM IR so that the chains are
    exactly these registers (numba's plain loop over 64 numbers ran at half this rate on AVX2)."""

    @intrinsic
    def rounds_of(typingctx, rounds):
        sig = types.float64(rounds)

        def codegen(context, builder, sig, args):
            vec = ir.VectorType(ir.DoubleType(), width)
            fn = ir.Function(builder.module, ir.FunctionType(vec, [vec] * 3),
                             f"llvm.fma.v{width}f64")
            chains = [cgutils.alloca_once_value(builder, ir.Constant(vec, [1.0 + i / 64] * width))
                      for i in range(CHAINS[width])]
            m, c = ir.Constant(vec, [0.9999999] * width), ir.Constant(vec, [1e-9] * width)
            with cgutils.for_range(builder, args[0]):
                for chain in chains:
                    builder.store(builder.call(fn, [builder.load(chain), m, c]), chain)
            total = builder.load(chains[0])
            for chain in chains[1:]:
                total = builder.fadd(total, builder.load(chain))
            return builder.extract_element(total, ir.Constant(ir.IntType(32), 0))

        return sig, codegen

    @numba.njit(nogil=True, parallel=True)
    def loop(rounds, threads):  # pragma: no cover (compiled)
        total = 0.0
        for _ in numba.prange(threads):
            total += rounds_of(rounds)
        return total

    return loop


FMA_LOOPS = {width: _fma_loop(width) for width in CHAINS}
#: Rounds of a ceiling loop per call (about a millisecond).
CEILING_ROUNDS = 500_000


@numba.njit(cache=True, nogil=True, parallel=True)
def _copy_rows(src, dst, chunks):  # pragma: no cover (compiled)
    B = src.shape[0]
    for c in numba.prange(chunks):
        for i in range(c * B // chunks, (c + 1) * B // chunks):
            dst[i, :] = src[i, :]


def multiply_adds(updater: BeliefUpdater, a: int) -> int:
    """Lane multiply-adds (or multiplies, adds) of one belief's update with action ``a`` in
    the vector kernel: ``S k`` per factor's pass (zeros included: it runs on whole registers),
    eight per entry of a block-sparse pass, then ``2 S`` in the C kernel (the belief's product
    with the likelihoods, the observation's column) or ``3 S`` in the numba one (the
    observation's column, its sum and the normalization)."""
    S = updater.num_states
    total = (2 if updater._native else 3) * S
    for p in (updater.vector_plans or [[]] * (a + 1))[a]:
        if p.kind == SPARSE:
            total += 8 * int(np.count_nonzero(np.any(p.factor.reshape(S, -1, 8) != 0, axis=2)))
        else:
            total += S * len(p.factor)
    return total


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
    """Wall seconds per call, one figure per repetition of ``number`` calls, after ``fn`` ran
    untimed for :data:`WARM` seconds; the process's CPU seconds per call (all its threads)
    appended to ``cpu`` where given."""
    warm_until = time.perf_counter() + WARM
    fn()
    while time.perf_counter() < warm_until:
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


def interleaved(fns: dict[str, tuple[Callable[[], object], int]], repeat: int,
                blas: frozenset[str] = frozenset()
                ) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Wall and CPU seconds per call of each ``(fn, number)``, the functions taking turns, so
    that a load that comes and goes weighs on all of them alike: after each a pause (after
    those named in ``blas``, :data:`BLAS_SPIN` seconds awake, till the threads it left spinning
    have stopped)."""
    found: dict[str, list[float]] = {name: [] for name in fns}
    cpu: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, (fn, number) in fns.items():
            found[name] += per_call(fn, number, 1, cpu[name])
            if name in blas:
                awake_until = time.perf_counter() + BLAS_SPIN
                while time.perf_counter() < awake_until:
                    pass
            else:
                time.sleep(PAUSE)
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
    updater = BeliefUpdater(model)  # the C kernel where built, else the numba vector kernel
    current = BeliefUpdater(model)
    current._use_kernel("vector")  # the numba vector kernel: the default before the C one
    tile = BeliefUpdater(model)
    tile._use_kernel("tile")  # the tile kernel (batches), update_one (single): before those
    passes = BeliefUpdater(model)
    passes._use_kernel("tile")
    passes._tiles = None  # the passes kernel: batches before the tile kernel
    kernel_name = (f"C kernel, {NATIVE_ISA.upper().replace('AVX512', 'AVX-512')}"
                   if updater._native else "numba vector kernel (no C kernel here)")
    T = [model.dense_T(a) for a in range(model.num_actions)]
    O = [model.dense_O(a) for a in range(model.num_actions)]

    def baseline(b: np.ndarray, a: int, z: int) -> np.ndarray:
        x = b @ T[a] * O[a][:, z]
        return x / x.sum()

    def one_thread(fn: Callable[[], object]) -> Callable[[], object]:
        def run() -> object:
            threads = numba.get_num_threads()
            numba.set_num_threads(1)
            try:
                return fn()
            finally:
                numba.set_num_threads(threads)
        return run

    beliefs, actions, observations = occurring_batch(model, BATCH, steps=20, seed=1)
    fp_only = np.zeros(BATCH, dtype=np.int64)
    fp_obs = np.array([np.random.default_rng(2).choice(model.num_observations, p=O[0][s])
                       for s in np.argmax(beliefs, axis=1)])
    b, a, z = beliefs[0], int(actions[0]), int(observations[0])
    for kernel in (updater, current, tile):
        np.testing.assert_allclose(kernel.update(b, a, z), baseline(b, a, z), rtol=1e-12)
    old = KroneckerBlas(model)
    for acts, obs in ((actions, observations), (fp_only, fp_obs)):
        exact = np.array([baseline(*row) for row in zip(beliefs, acts, obs, strict=True)])
        for kernel in (updater, current, tile, passes, old):
            np.testing.assert_allclose(kernel.update_batch(beliefs, acts, obs), exact,
                                       rtol=1e-12, atol=1e-300)

    load_before = os.getloadavg()[0]
    print(f"robot model: {model.num_states} states, {model.num_actions} actions, "
          f"{model.num_observations} observations; {os.cpu_count()} cores, load "
          f"{load_before:.2f}, {numba.get_num_threads()} numba threads "
          f"({numba.threading_layer()}, OMP_WAIT_POLICY="
          f"{os.environ.get('OMP_WAIT_POLICY', 'unset')}), "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    mix = {model.actions[i]: int(n) for i, n in enumerate(np.bincount(actions,
                                                                       minlength=7)) if n}
    print(f"occurring batch: actions {mix}, {len(set(zip(actions, observations, strict=True)))} "
          f"(action, observation) pairs; the single update: action {model.actions[a]}")
    print()
    batch = {"mix": (actions, observations), "FP": (fp_only, fp_obs)}
    fns: dict[str, tuple[Callable[[], object], int]] = {
        "single": (lambda: updater.update(b, a, z), 2000),
        "current single": (lambda: current.update(b, a, z), 2000),
        "tile single": (lambda: tile.update(b, a, z), 2000),
        "numpy single": (lambda: baseline(b, a, z), 2000),
        "numpy loop": (lambda: [baseline(*row) for row in zip(
            beliefs[:256], actions[:256], observations[:256], strict=True)], 2),
    }
    for name, (acts, obs) in batch.items():
        fns[name] = (lambda acts=acts, obs=obs: updater.update_batch(beliefs, acts, obs), 10)
        fns[f"{name} 1 thread"] = (one_thread(
            lambda acts=acts, obs=obs: updater.update_batch(beliefs, acts, obs)), 10)
        for label, kernel in (("current", current), ("tile", tile), ("passes", passes),
                              ("old", old)):
            fns[f"{label} {name}"] = (
                lambda kernel=kernel, acts=acts, obs=obs: kernel.update_batch(beliefs, acts, obs),
                10)
    copy_out = np.empty_like(beliefs)
    for n in (1, 2):  # the machine's ceilings, in the same turns (their units: see below)
        for width, loop in FMA_LOOPS.items():
            fns[f"fma{width} {n}"] = (lambda loop=loop, n=n: loop(CEILING_ROUNDS, n), 5)
        fns[f"copy {n}"] = ((lambda: _copy_rows(beliefs, copy_out, 16)) if n > 1 else
                            one_thread(lambda: _copy_rows(beliefs, copy_out, 8)), 10)
    for loop in FMA_LOOPS.values():
        loop(10, 1)  # compiled before the turns
    per = {name: 1 if "single" in name or name.startswith("fma") else
           256 if name == "numpy loop" else BATCH for name in fns}
    times, cpu = interleaved(fns, repeat=args.repeat, blas=frozenset(
        name for name in fns if name.split()[0] in ("numpy", "passes", "old")))
    load_after = os.getloadavg()[0]
    median = {k: statistics.median(v) / per[k] for k, v in times.items()}
    best = {k: min(v) / per[k] for k, v in times.items()}
    median_cpu = {k: statistics.median(v) / per[k] for k, v in cpu.items()}
    lines = ["| per belief | wall median | wall best | CPU median | rate (wall median) | "
             "vs numpy | vs current kernel | goal |",
             "|---|---|---|---|---|---|---|---|"]
    rows = [(f"single, {kernel_name} (Python call included)", "single", "numpy single",
             "current single"),
            ("single, numba vector kernel (current)", "current single", "numpy single",
             "current single"),
            ("single, `update_one` (before the vector kernels)", "tile single", "numpy single",
             "current single"),
            ("numpy: `b @ T[a] * O[a][:, z]`, normalized", "numpy single", "numpy single", None)]
    for name, what in (("mix", "occurring mix"), ("FP", "all FP")):
        rows += [(f"batch 4096, {what} ({kernel_name})", name, "numpy loop", f"current {name}"),
                 (f"batch 4096, {what} ({kernel_name}, 1 thread)", f"{name} 1 thread",
                  "numpy loop", f"current {name}"),
                 (f"numba vector kernel (current), {what}", f"current {name}", "numpy loop",
                  f"current {name}"),
                 (f"tile kernel (before the vector kernels), {what}", f"tile {name}",
                  "numpy loop", f"current {name}"),
                 (f"passes kernel (before the tile kernel), {what}", f"passes {name}",
                  "numpy loop", f"current {name}"),
                 (f"old kernel (KroneckerBlas), {what}", f"old {name}", "numpy loop",
                  f"current {name}")]
    rows.append(("numpy, one belief at a time", "numpy loop", "numpy loop", None))
    for label, key, base, previous in rows:
        goal = ""
        if key == "single":
            goal = "met" if median[key] * 1e6 <= SINGLE_GOAL_US else "MISSED"
        elif key in ("mix", "FP"):
            goal = "met" if 1 / median[key] >= BATCH_GOAL else "MISSED"
        vs_current = "" if previous is None else f"{median[previous] / median[key]:.2f}x"
        lines.append(f"| {label} | {median[key] * 1e6:.3f} us | {best[key] * 1e6:.3f} us | "
                     f"{median_cpu[key] * 1e6:.3f} us | {1 / median[key]:,.0f}/s | "
                     f"{median[base] / median[key]:.2f}x | {vs_current} | {goal} |")
    fma = multiply_adds(updater, 0)
    for width in FMA_LOOPS:
        for n in (1, 2):
            work = n * CEILING_ROUNDS * width * CHAINS[width]
            wall, per_cpu = work / median[f"fma{width} {n}"], work / median_cpu[f"fma{width} {n}"]
            lines.append(f"| ceiling: bare multiply-add loop, {width} doubles a vector, {n} "
                         f"thread{'s' * (n > 1)} | {wall / 1e9:.1f} G/s | | "
                         f"{per_cpu / 1e9:.1f} G per CPU s | FP at that rate: {wall / fma:,.0f}/s "
                         f"| | | FP batch: {fma / median_cpu['FP'] / per_cpu:.0%} of it per CPU s"
                         " |")
    for n in (1, 2):
        rate = 1 / median[f"copy {n}"]
        lines.append(f"| ceiling: copying the batch (4 MB read, 4 MB written), {n} "
                     f"thread{'s' * (n > 1)} | {1e6 / rate:.3f} us | | | {rate:,.0f}/s | | | "
                     f"occurring mix: {median['mix'] * rate:.1f}x its time |")
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    footer = (f"\n\n`benchmarks/bench_belief.py`, {when}, {args.repeat} interleaved "
              f"repetitions; load average {load_before:.1f} before "
              f"and {load_after:.1f} after on {os.cpu_count()} cores (shared), "
              f"{numba.get_num_threads()} numba threads. Wall: seconds per belief of each "
              "repetition; CPU: the process's CPU seconds (all threads) per belief. FP's update "
              f"is {fma:,} lane multiply-adds in the {kernel_name} (each factor's pass on whole "
              "registers, zeros included; "
              + ("the belief's product with the likelihoods and the observation's column). "
                 if updater._native else
                 "the observation's column, its sum and the normalization). ")
              + "\"Current kernel\": the numba vector kernel, the default before the C kernel "
              "(it runs the same tables, and runs where the C kernel is not built).")
    if max(load_before, load_after) > 1.5:
        footer += (" The machine was loaded: the absolute figures are this process's share of "
                   "it (the kernel scheduler shares the cores between sessions, whatever their "
                   "nice values), the ratios between rows hold.")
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
