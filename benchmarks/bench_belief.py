"""Speed of the exact belief update (eq. 6) and of the decisors on the paper's robot model.

Prints two tables. Beliefs: the single update (goal: median 2 us or less, the Python call
included) and batched updates (goal: 10,000,000 beliefs/s or more at batch 4096 on two cores),
each with its ratio against a plain numpy baseline run in the same process: ``x = b @ T[a] *
O[a][:, z]``, ``x / x.sum()``, one belief at a time; and against the previous kernel
(:class:`KroneckerBlas`: one Kronecker split ``kron(F, G)`` of each ``T[a]`` applied as two
numpy/BLAS products per action group, then a compiled observe-and-normalize pass), run turn by
turn with the others so that load weighs on all alike. The batch holds beliefs, actions and
observations as they occur: robot episodes run under MLS, half from the nominal state, half from
a random one. A second batch is all FP (the action with 16 observations). Decisors:
``decide_batch`` on 10,000 beliefs, against the same decisor's ``decide`` one belief at a time.

    .venv/bin/python benchmarks/bench_belief.py
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable

import numba
import numpy as np

from vigia.belief import BeliefUpdater, kronecker_factors
from vigia.decision import STRATEGIES, make_decisor, solved_decisor
from vigia.formats import load_model
from vigia.model import POMDP
from vigia.sim import Omniscient
from vigia.solvers.mdp import value_iteration

BATCH = 4096
SINGLE_GOAL_US = 2.0
BATCH_GOAL = 10_000_000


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


def per_call(fn: Callable[[], object], number: int, repeat: int) -> list[float]:
    """Seconds per call, one figure per repetition of ``number`` calls."""
    fn()
    found = []
    for _ in range(repeat):
        began = time.perf_counter()
        for _ in range(number):
            fn()
        found.append((time.perf_counter() - began) / number)
    return found


def interleaved(fns: dict[str, tuple[Callable[[], object], int]], repeat: int
                ) -> dict[str, list[float]]:
    """Seconds per call of each ``(fn, number)``, the functions taking turns, so that a load
    that comes and goes weighs on all of them alike."""
    found: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, (fn, number) in fns.items():
            found[name] += per_call(fn, number, 1)
    return found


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
    model = load_model("robot")
    updater = BeliefUpdater(model)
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
    exact = np.array([baseline(*row) for row in zip(beliefs, actions, observations,
                                                     strict=True)])
    np.testing.assert_allclose(updater.update_batch(beliefs, actions, observations), exact,
                               rtol=1e-12, atol=1e-300)
    old = KroneckerBlas(model)
    np.testing.assert_allclose(old.update_batch(beliefs, actions, observations), exact,
                               rtol=1e-12, atol=1e-300)

    print(f"robot model: {model.num_states} states, {model.num_actions} actions, "
          f"{model.num_observations} observations; {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.2f}, {numba.get_num_threads()} numba threads, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    if os.getloadavg()[0] > (os.cpu_count() or 1) - 0.5:
        print("note: other processes load the machine, so the rates below are lower and "
              "vary; compare the ratios, which are measured turn by turn")
    mix = {model.actions[i]: int(n) for i, n in enumerate(np.bincount(actions,
                                                                       minlength=7)) if n}
    print(f"occurring batch: actions {mix}, {len(set(zip(actions, observations, strict=True)))} "
          "(action, observation) pairs")
    print()
    per = {"single": 1, "numpy single": 1, "mix": BATCH, "FP": BATCH, "old mix": BATCH,
           "old FP": BATCH, "numpy loop": 256}
    times = interleaved({
        "single": (lambda: updater.update(b, a, z), 2000),
        "numpy single": (lambda: baseline(b, a, z), 2000),
        "mix": (lambda: updater.update_batch(beliefs, actions, observations), 10),
        "FP": (lambda: updater.update_batch(beliefs, fp_only, fp_obs), 10),
        "old mix": (lambda: old.update_batch(beliefs, actions, observations), 10),
        "old FP": (lambda: old.update_batch(beliefs, fp_only, fp_obs), 10),
        "numpy loop": (lambda: [baseline(*row) for row in zip(
            beliefs[:256], actions[:256], observations[:256], strict=True)], 2),
    }, repeat=15)
    median = {k: statistics.median(v) / per[k] for k, v in times.items()}
    best = {k: min(v) / per[k] for k, v in times.items()}
    print(f"{'belief update (per belief)':36s} {'median':>10s} {'best':>10s} {'rate':>13s} "
          f"{'vs numpy':>9s} {'vs old':>7s} {'goal':>6s}")
    rows = (("single (Python call included)", "single", "numpy single", None),
            ("numpy: b @ T[a] * O[a][:, z], norm.", "numpy single", "numpy single", None),
            ("batch 4096, occurring mix", "mix", "numpy loop", "old mix"),
            ("batch 4096, all FP", "FP", "numpy loop", "old FP"),
            ("old kernel, occurring mix", "old mix", "numpy loop", "old mix"),
            ("old kernel, all FP", "old FP", "numpy loop", "old FP"),
            ("numpy, one belief at a time", "numpy loop", "numpy loop", None))
    for label, key, base, previous in rows:
        goal = ""
        if key == "single":
            goal = "met" if median[key] * 1e6 <= SINGLE_GOAL_US else "MISSED"
        elif key in ("mix", "FP"):
            goal = "met" if 1 / median[key] >= BATCH_GOAL else "MISSED"
        vs_old = "" if previous is None else f"{median[previous] / median[key]:6.2f}x"
        print(f"{label:36s} {median[key] * 1e6:7.3f} us {best[key] * 1e6:7.3f} us "
              f"{1 / median[key]:10,.0f}/s {median[base] / median[key]:8.2f}x {vs_old:>7s} "
              f"{goal:>6s}")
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
