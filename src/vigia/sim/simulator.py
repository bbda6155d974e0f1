"""The event simulator: any POMDP, any decisor, many episodes at once.

Each step of a batch of episodes follows the model itself: the decisor picks actions from the
beliefs (:meth:`Decisor.decide_batch`; an :class:`~vigia.sim.oracle.Oracle` such as OMNI from the
true states), the next states are drawn from ``T``, the observations
from ``O``, the rewards are the model's exact ``R(a, s, s', z)``, and the beliefs are updated
exactly (:meth:`BeliefUpdater.update_batch`). Draws come from :class:`CommonDraws`, so every
decisor meets the same events. Episodes run for a horizon after which the discounted rest can
change a return by less than a stated tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from vigia.belief import BeliefUpdater
from vigia.decision.base import Decisor, ObservingDecisor
from vigia.errors import ConfigError
from vigia.model import POMDP, ROW_TOLERANCE
from vigia.sim.events import BLOCK, CommonDraws, RowSampler
from vigia.sim.oracle import Oracle
from vigia.sim.rewards import StepRewards

#: Default bound on the discounted rest of an episode beyond the horizon.
TAIL_TOLERANCE = 0.01
#: The longest horizon chosen from a tolerance; longer ones must be asked for explicitly.
MAX_HORIZON = 20_000
#: Beliefs held at once (episodes x states); larger batches are run in chunks of blocks.
BELIEF_BUDGET = 1 << 22
#: The paper's two starting situations, the default of an evaluation.
START_NAMES = ("nominal", "random")


@dataclass(frozen=True)
class Start:
    """How episodes begin: the distribution the true state is drawn from, and the belief."""

    name: str
    state: np.ndarray
    belief: np.ndarray


def standard_starts(model: POMDP) -> dict[str, Start]:
    """The paper's two starting situations, and the model's own.

    ``nominal``: the state named ``nominal`` (else the first state), known to the decisor.
    ``random``: a state drawn uniformly, the belief the model's start; where the start leaves
    some state out (so the truth could contradict the belief), the uniform belief instead.
    ``model``: a state drawn from the model's start, which is also the belief (what solvers
    such as SARSOP simulate, to compare with their values of the start belief).
    """
    S = model.num_states
    nominal = np.zeros(S)
    nominal[model.states.index("nominal") if "nominal" in model.states else 0] = 1.0
    uniform = np.full(S, 1.0 / S)
    belief = model.start if np.all(model.start > 0) else uniform
    return {"nominal": Start("nominal", nominal, nominal),
            "random": Start("random", uniform, belief),
            "model": Start("model", model.start, model.start)}


def horizon_for(discount: float, max_abs_reward: float, tolerance: float) -> int:
    """The fewest steps ``H`` with ``discount**H * max|R| / (1 - discount) <= tolerance``."""
    if tolerance <= 0:
        raise ConfigError(f"the tail tolerance must be positive, got {tolerance}")
    if discount >= 1.0:
        raise ConfigError(f"discount {discount} never makes the tail small: give a horizon")
    if max_abs_reward == 0.0 or discount == 0.0:
        return 1
    bound = max_abs_reward / (1.0 - discount)
    if bound <= tolerance:
        return 1
    steps = max(1, math.ceil(math.log(tolerance / bound) / math.log(discount)))
    if steps > MAX_HORIZON:
        raise ConfigError(f"discount {discount} needs {steps:,} steps per episode for a tail "
                          f"below {tolerance:g} (more than {MAX_HORIZON:,}): give a horizon "
                          "(its tail bound is reported) or a larger tolerance")
    return steps


class Simulator:
    """Simulates ``model``; built once per model, then :meth:`run` for each decisor."""

    def __init__(self, model: POMDP, *, tolerance: float = TAIL_TOLERANCE,
                 horizon: int | None = None) -> None:
        self.model = model
        self.rewards = StepRewards(model)
        if horizon is None:
            horizon = horizon_for(model.discount, self.rewards.max_abs, tolerance)
        elif horizon < 1:
            raise ConfigError(f"the horizon must be at least 1 step, got {horizon}")
        self.horizon = horizon
        #: The most the steps beyond the horizon could add to a discounted return.
        self.tail_bound = (math.inf if model.discount >= 1.0 else
                           model.discount**horizon * self.rewards.max_abs
                           / (1.0 - model.discount))
        self.updater = BeliefUpdater(model)
        self._transitions = RowSampler(model.T)
        self._observations = RowSampler(model.O)
        self._chunk_blocks = max(1, BELIEF_BUDGET // (BLOCK * model.num_states))

    def run(self, decisor: Decisor | Oracle, start: Start, draws: CommonDraws,
            progress: Callable[[int], object] | None = None) -> np.ndarray:
        """The discounted return of each of ``draws.episodes`` episodes, shape ``(episodes,)``.

        A decisor that keeps a history must be an :class:`ObservingDecisor` (its memory is kept
        per episode); one that overrides only :meth:`Decisor.observe` is refused.

        ``progress(n)`` is called after each simulated step with the episodes it advanced.
        BLAS runs single-threaded meanwhile: a step's products are many and small, and more
        threads only spin (they cost about twice the CPU time, and more wall time on a busy
        machine).
        """
        self._check_start(start)
        if (not isinstance(decisor, Oracle | ObservingDecisor)
                and type(decisor).observe is not Decisor.observe):
            raise ConfigError(f"decisor {decisor.name} keeps a history through observe(), "
                              "which one object cannot keep for many episodes at once: make "
                              "it an ObservingDecisor (start_batch, observe_batch)")
        blocks = list(range(draws.num_blocks))
        with threadpool_limits(limits=1, user_api="blas"):
            parts = [self._run_chunk(decisor, start, draws, blocks[i:i + self._chunk_blocks],
                                     progress)
                     for i in range(0, len(blocks), self._chunk_blocks)]
        return np.concatenate(parts)

    def _check_start(self, start: Start) -> None:
        """Refuse a start whose state or belief is not a distribution over the model's states
        (the inverse-CDF draw of the first state would silently bend it into one)."""
        S = self.model.num_states
        for what, p in (("state", start.state), ("belief", start.belief)):
            p = np.asarray(p, dtype=np.float64)
            if p.shape != (S,):
                found = f"shape {p.shape}"
            elif not np.all(np.isfinite(p)) or p.min() < 0.0:
                found = "negative or non-finite entries"
            elif abs(p.sum() - 1.0) > ROW_TOLERANCE:
                found = f"entries summing to {p.sum():.9g}"
            else:
                continue
            raise ConfigError(f"start {start.name!r}: its {what} has {found}; it must be a "
                              f"distribution over the {S} states of {self.model.source}")

    def _run_chunk(self, decisor: Decisor | Oracle, start: Start, draws: CommonDraws,
                   blocks: list[int], progress: Callable[[int], object] | None) -> np.ndarray:
        model = self.model
        S, A, Z = model.num_states, model.num_actions, model.num_observations
        stream = draws.uniforms(blocks)
        first = next(stream)
        n = first.size
        state = np.minimum(np.searchsorted(np.cumsum(start.state), first, side="right"), S - 1)
        # Episodes with the same history share one belief: ``beliefs[history[i]]`` is episode
        # i's. Each belief is updated once per step, however many episodes share it.
        beliefs = start.belief[None, :].copy()
        history = np.zeros(n, dtype=np.int64)
        oracle = isinstance(decisor, Oracle)
        blind = oracle or not decisor.reads_belief
        observing = isinstance(decisor, ObservingDecisor)
        if not oracle:
            decisor.reset()
        if observing:
            decisor.start_batch(n)
        returns = np.zeros(n)
        weight = 1.0
        for step in range(self.horizon):
            if oracle:
                action = decisor.act_batch(state)
            elif blind:
                action = decisor.decide_batch(np.broadcast_to(start.belief, (n, S)))
            elif observing:  # its memory is per episode: one belief row per episode
                action = decisor.decide_batch(beliefs[history])
            else:
                action = decisor.decide_batch(beliefs)[history]
            action = np.asarray(action, dtype=np.int64)
            uniforms = next(stream)
            next_state = self._transitions.sample(action * S + state, uniforms[:, 0])
            observation = self._observations.sample(action * S + next_state, uniforms[:, 1])
            returns += weight * self.rewards(action, state, next_state, observation)
            weight *= model.discount
            if step + 1 < self.horizon and not blind:
                keys, history = np.unique((history * A + action) * Z + observation,
                                          return_inverse=True)
                parent, key = np.divmod(keys, A * Z)
                beliefs = self.updater.update_batch(beliefs[parent], *np.divmod(key, Z))
            if observing:
                decisor.observe_batch(action, observation)
            state = next_state
            if progress is not None:
                progress(n)
        return returns
