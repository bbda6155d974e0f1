"""Expectation-maximization of a factored model's numbers from recorded runs.

:func:`fit` alternates the exact E-step (:func:`~vigia.learn.hmm.forward_backward` on the
compiled model) with the M-step of :class:`~vigia.learn.params.Structure`, whose prior is the
starting model's numbers as pseudo-counts of ``strength`` per distribution. Each iteration cannot
lower the objective, the log-likelihood of the data plus the log prior (``strength = 0``: the
log-likelihood alone); :class:`Fit` keeps both per iteration.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from vigia.errors import VigiaError
from vigia.learn.hmm import Expectations, factor_steps, forward_backward
from vigia.learn.params import Counts, Number, Structure
from vigia.model.factored import FactoredModel, _product

#: Default pseudo-count strength of the prior per distribution (a few steps' worth).
PRIOR_STRENGTH = 10.0
#: EM stops when an iteration raises the objective by less than this per step of data.
TOLERANCE = 1e-7
MAX_ITERATIONS = 200


class LearnError(VigiaError):
    """Data that learning cannot use: a trace of another model, missing fields, an action the
    model lacks, labels that contradict the observations."""


@dataclass(frozen=True, eq=False)
class Runs:
    """Recorded runs in the model's indices, steps concatenated.

    Run ``r`` is steps ``offsets[r]:offsets[r+1]``, starting from the belief ``starts[r]``; step
    ``t`` did ``actions[t]`` and observed ``observations[t]`` (``-1``: nothing usable);
    ``label_of[t]`` is the row of ``masks`` (``(M, S)`` 0/1 over states) its label allows, or -1.
    ``where[t]`` names the step's origin (``FILE:LINE``) for messages.
    """

    actions: np.ndarray
    observations: np.ndarray
    offsets: np.ndarray
    starts: np.ndarray
    label_of: np.ndarray
    masks: np.ndarray
    names: tuple[str, ...]
    where: tuple[str, ...] = field(repr=False)

    @property
    def steps(self) -> int:
        return int(self.actions.size)

    @property
    def labeled(self) -> int:
        return int(np.count_nonzero(self.label_of >= 0))

    def __len__(self) -> int:
        return len(self.names)

    def subset(self, runs: Sequence[int]) -> Runs:
        """The runs ``runs``, in that order."""
        pieces = [np.arange(self.offsets[r], self.offsets[r + 1]) for r in runs]
        idx = np.concatenate(pieces) if pieces else np.zeros(0, dtype=np.int64)
        sizes = [len(p) for p in pieces]
        return Runs(self.actions[idx], self.observations[idx],
                    np.concatenate(([0], np.cumsum(sizes))).astype(np.int64),
                    self.starts[list(runs)], self.label_of[idx], self.masks,
                    tuple(self.names[r] for r in runs), tuple(self.where[i] for i in idx))

    def without_labels(self, runs: Sequence[int]) -> Runs:
        """These runs with the labels of runs ``runs`` dropped (their observations kept)."""
        label_of = self.label_of.copy()
        for r in runs:
            label_of[self.offsets[r]:self.offsets[r + 1]] = -1
        return dataclasses.replace(self, label_of=label_of)

    @staticmethod
    def concatenate(parts: Sequence[Runs]) -> Runs:
        """One set of runs from several (their masks stacked)."""
        offsets, label_of, shift, masks = [np.zeros(1, dtype=np.int64)], [], 0, []
        step = 0
        for p in parts:
            offsets.append(p.offsets[1:] + step)
            step += p.steps
            label_of.append(np.where(p.label_of >= 0, p.label_of + shift, -1))
            shift += len(p.masks)
            masks.append(p.masks)
        S = parts[0].starts.shape[1] if parts else 0
        return Runs(np.concatenate([p.actions for p in parts]).astype(np.int64),
                    np.concatenate([p.observations for p in parts]).astype(np.int64),
                    np.concatenate(offsets), np.concatenate([p.starts for p in parts]),
                    np.concatenate(label_of).astype(np.int64),
                    np.concatenate(masks) if masks else np.zeros((0, S)),
                    tuple(n for p in parts for n in p.names),
                    tuple(w for p in parts for w in p.where))


def dense_tables(model: FactoredModel) -> tuple[np.ndarray, np.ndarray]:
    """The flat ``T`` ``(A, S, S)`` and ``O`` ``(A, S, Z)`` of ``model``, dense, as
    :meth:`~vigia.model.factored.FactoredModel.compile` builds them (without the rewards,
    which learning does not need and which cost most of a compile)."""
    S, n, m = model.num_states, len(model.components), len(model.observation_components)
    T = np.stack([_product([model.component_transitions(a, k) for k in range(n)], S)
                  for a in model.actions])
    O = np.stack([_product([model.component_observations(a, j) for j in range(m)], S)
                  for a in model.actions])
    return T, O


def expectations(model: FactoredModel, runs: Runs,
                 kernel: Callable[..., Expectations] = forward_backward) -> Expectations:
    """The E-step of ``runs`` under ``model``; a step the model makes impossible is a
    :class:`LearnError` naming it."""
    T, O = dense_tables(model)
    with threadpool_limits(limits=1, user_api="blas"):  # small products: threads only spin
        found = kernel(T, O, runs.actions, runs.observations, runs.offsets, runs.starts,
                       runs.label_of, runs.masks, factors=factor_steps(model))
    bad = found.impossible[found.impossible >= 0]
    if bad.size:
        raise LearnError(_impossible(model, runs, int(bad[0]), int(bad.size)))
    return found


def impossible_runs(model: FactoredModel, runs: Runs) -> list[int]:
    """The runs with a step that ``model`` makes impossible (contradicting labels, or a number
    the model fixes at 0); a caller may drop their labels (:meth:`Runs.without_labels`)."""
    T, O = dense_tables(model)
    with threadpool_limits(limits=1, user_api="blas"):
        found = forward_backward(T, O, runs.actions, runs.observations, runs.offsets,
                                 runs.starts, runs.label_of, runs.masks,
                                 factors=factor_steps(model))
    return np.flatnonzero(found.impossible >= 0).tolist()


def _impossible(model: FactoredModel, runs: Runs, step: int, count: int) -> str:
    flat = model.compile()
    a, z = runs.actions[step], runs.observations[step]
    seen = flat.observations[z] if z >= 0 else "nothing"
    more = f" ({count - 1} more runs have such a step)" if count > 1 else ""
    if runs.label_of[step] >= 0:
        allowed = np.flatnonzero(runs.masks[runs.label_of[step]])
        states = " or ".join(flat.states[s] for s in allowed[:4]) + (
            " ..." if allowed.size > 4 else "")
        return (f"{runs.where[step]}: the labels contradict the observations: after "
                f"{flat.actions[a]} the truth is {states}, yet it observed {seen} (or got "
                f"there), which {model.source} makes impossible{more}; check the labels, or "
                "the model's numbers fixed at 0 for this step")
    return (f"{runs.where[step]}: {flat.actions[a]} observing {seen} is impossible under "
            f"{model.source} from every state the run can be in{more}; the model fixes a "
            "number at 0 that this robot does not: edit that rule, then learn")


@dataclass(frozen=True, eq=False)
class Fit:
    """A finished fit: the model, its numbers with their expected counts, and the history."""

    model: FactoredModel
    prior: FactoredModel
    strength: float
    numbers: tuple[Number, ...]
    #: Per iteration (the starting model first): log-likelihood and log prior of the data.
    loglik: tuple[float, ...]
    log_prior: tuple[float, ...]
    steps: int
    converged: bool

    @property
    def undetermined(self) -> list[Number]:
        return [n for n in self.numbers if not n.determined]

    @property
    def objective(self) -> np.ndarray:
        return np.asarray(self.loglik) + np.asarray(self.log_prior)


def fit(prior: FactoredModel, runs: Runs, *, strength: float = PRIOR_STRENGTH,
        iterations: int = MAX_ITERATIONS, tolerance: float = TOLERANCE,
        progress: Callable[[int, float, float], object] | None = None,
        kernel: Callable[..., Expectations] = forward_backward) -> Fit:
    """Fit ``prior``'s free numbers to ``runs`` by EM, from ``prior`` itself.

    Stops after ``iterations`` M-steps or when one raises the objective by less than
    ``tolerance`` per step of data. ``progress(iteration, loglik, objective)`` is called after
    each E-step. Numbers informed by fewer than one expected step are put back to the prior.
    """
    if strength < 0 or not np.isfinite(strength):
        raise LearnError(f"the prior strength must be a finite number >= 0, got {strength}")
    if runs.steps == 0:
        raise LearnError("no steps to learn from: every run given is empty")
    structure = Structure(prior)
    model = prior
    logliks: list[float] = []
    priors: list[float] = []
    converged = False
    counts: Counts | None = None
    for it in range(iterations + 1):
        found = expectations(model, runs, kernel)
        logliks.append(float(found.loglik.sum()))
        priors.append(structure.log_prior(model, prior, strength))
        if progress is not None:
            progress(it, logliks[-1], logliks[-1] + priors[-1])
        counts = structure.counts(model, found.xi, found.gz)
        if it > 0 and (logliks[-1] + priors[-1]) - (logliks[-2] + priors[-2]) \
                < tolerance * runs.steps:
            converged = True
            break
        if it == iterations:
            break
        model = structure.maximize(model, counts, prior, strength)
    assert counts is not None
    fitted = structure.reset_undetermined(model, prior, counts)
    numbers = structure.numbers(fitted, prior, counts)
    return Fit(fitted, prior, strength, tuple(numbers), tuple(logliks), tuple(priors),
               runs.steps, converged)


def loglik(model: FactoredModel, runs: Runs) -> float:
    """The log-likelihood of ``runs`` under ``model`` (a step it makes impossible raises)."""
    return float(expectations(model, runs).loglik.sum())
