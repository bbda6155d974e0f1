"""The paper's comparison (its Figure 3) on any model: every strategy, two starts, 95% CIs.

:func:`evaluate` solves the COMDP once and the point-based policy once, sweeps the entropy
threshold ``K`` of each dual-mode strategy on a small separate set of episodes (other seeds)
and picks the best ``K`` per strategy and start, then simulates every strategy on the same
full set of episodes (common random numbers) from each start.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from tqdm import tqdm

from vigia.core.alpha import AlphaVectors
from vigia.decision import STRATEGIES, make_decisor
from vigia.decision.base import Decisor
from vigia.errors import ConfigError, UnknownNameError
from vigia.model import POMDP
from vigia.sim.baselines import robot_baselines
from vigia.sim.events import CommonDraws
from vigia.sim.oracle import Omniscient, Oracle
from vigia.sim.simulator import START_NAMES, TAIL_TOLERANCE, Simulator, standard_starts
from vigia.solvers.mdp import value_iteration
from vigia.solvers.pointbased import Bounds, solve

#: The normalized entropy thresholds K tried for each dual-mode strategy.
THRESHOLDS = (0.1, 0.3, 0.5, 0.7, 0.9)
DEFAULT_EPISODES = 10_000
SWEEP_EPISODES = 300
POLICY_SECONDS = 5.0
#: ``CommonDraws`` streams: the full set and the threshold sweep never share a seed.
_FULL, _SWEEP, _SOLVER = 0, 1, 2
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Row:
    """One strategy from one start: mean discounted reward and its 95% confidence half-width."""

    strategy: str
    start: str
    mean: float
    ci95: float | None
    episodes: int
    #: The entropy threshold K used (dual-mode strategies only).
    K: float | None = None

    @staticmethod
    def of(strategy: str, start: str, returns: np.ndarray, K: float | None = None) -> Row:
        n = returns.size
        ci = Z95 * float(returns.std(ddof=1)) / math.sqrt(n) if n > 1 else None
        return Row(strategy, start, float(returns.mean()), ci, n, K)


@dataclass(frozen=True)
class Evaluation:
    """Everything :func:`evaluate` found, with what is needed to reproduce it."""

    model: str
    discount: float
    seed: int
    episodes: int
    horizon: int
    tail_bound: float
    results: list[Row]
    sweep: list[Row]
    notes: list[str] = field(default_factory=list)
    #: How POLICY was solved here (time limit, seconds, bounds at the start); empty when given.
    policy: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0

    def to_json(self) -> dict[str, object]:
        """A plain dict for ``json.dumps``; an unbounded tail (discount 1) is ``None``."""
        found = asdict(self)
        if math.isinf(self.tail_bound):
            found["tail_bound"] = None
        return found

    def row(self, strategy: str, start: str) -> Row:
        for r in self.results:
            if (r.strategy, r.start) == (strategy, start):
                return r
        raise UnknownNameError("result", f"{strategy}/{start}",
                               [f"{r.strategy}/{r.start}" for r in self.results])

    def table(self) -> str:
        """The results as a fixed-width table: one line per strategy, one column per start."""
        starts = list(dict.fromkeys(r.start for r in self.results))
        strategies = list(dict.fromkeys(r.strategy for r in self.results))
        by = {(r.strategy, r.start): r for r in self.results}
        width = max(len(s) for s in strategies)
        head = f"{'strategy':<{width}}" + "".join(f"  {s + ' mean ± 95% CI':>26}  {'K':>4}"
                                                    for s in starts)
        lines = [head, "-" * len(head)]
        for name in strategies:
            cells = []
            for start in starts:
                r = by[(name, start)]
                ci = "n/a" if r.ci95 is None else f"{r.ci95:.3f}"
                k = "" if r.K is None else f"{r.K:g}"
                cells.append(f"  {f'{r.mean:.3f} ± {ci}':>26}  {k:>4}")
            lines.append(f"{name:<{width}}" + "".join(cells))
        return "\n".join(lines)


def _check_names(kind: str, names: Sequence[str], known: Sequence[str]) -> None:
    for name in names:
        if name not in known:
            raise UnknownNameError(kind, name, known)


def evaluate(
    model: POMDP,
    *,
    episodes: int = DEFAULT_EPISODES,
    seed: int = 0,
    strategies: Sequence[str] | None = None,
    starts: Sequence[str] = START_NAMES,
    thresholds: Sequence[float] = THRESHOLDS,
    sweep_episodes: int = SWEEP_EPISODES,
    policy_seconds: float = POLICY_SECONDS,
    policy: AlphaVectors | None = None,
    tolerance: float = TAIL_TOLERANCE,
    horizon: int | None = None,
    progress: bool = True,
) -> Evaluation:
    """Simulate every strategy (or those named) from each start on ``episodes`` episodes.

    Strategies: the oracle ``OMNI``, the decisors of :data:`vigia.decision.STRATEGIES`
    (``POLICY`` acts by the alpha vectors ``policy``, or where none are given by the point-based
    policy solved here for ``policy_seconds``) and, on the robot model, the baselines
    ``NOMINAL`` (always FP) and ``ROUND-ROBIN`` (Nav2-style recoveries).
    """
    began = time.perf_counter()
    if sweep_episodes < 1:
        raise ConfigError(f"sweep episodes must be at least 1, got {sweep_episodes}")
    full = CommonDraws(seed, episodes, stream=_FULL)
    sweep = CommonDraws(seed, sweep_episodes, stream=_SWEEP)
    all_starts = standard_starts(model)
    _check_names("start", starts, list(all_starts))
    baselines, notes = robot_baselines(model)
    known = [Omniscient.name, *STRATEGIES, *(b.name for b in baselines)]
    chosen = list(known if strategies is None else strategies)
    _check_names("strategy", chosen, known)
    if not chosen or not starts:
        raise ConfigError("nothing to evaluate: give at least one strategy and one start")
    simulator = Simulator(model, tolerance=tolerance, horizon=horizon)
    mdp = value_iteration(model)
    dual = [name for name in chosen if name[:2] in ("D-", "A-")]
    if dual and not thresholds:
        raise ConfigError(f"no entropy threshold K to sweep for {', '.join(dual)}: give at "
                          "least one, in [0, 1]")
    steps = simulator.horizon * (episodes * len(chosen)
                                 + sweep_episodes * len(dual) * len(thresholds)) * len(starts)
    bar = tqdm(total=steps, unit="step", unit_scale=True, file=sys.stderr, disable=not progress,
               desc="evaluate", mininterval=0.5)
    solved: dict[str, float] = {}
    fixed: dict[str, Decisor | Oracle] = {b.name: b for b in baselines}
    for name in chosen:
        if name == Omniscient.name:
            fixed[name] = Omniscient(model, mdp)
        elif name == "POLICY":
            if policy is None:
                policy, solved = _solve_policy(model, policy_seconds, seed, bar)
            fixed[name] = make_decisor(name, model, mdp=mdp, alpha=policy)
        elif name not in dual and name not in fixed:
            fixed[name] = make_decisor(name, model, mdp=mdp)

    def decisor(name: str, K: float | None) -> Decisor | Oracle:
        return fixed[name] if K is None else make_decisor(name, model, mdp=mdp, threshold=K)

    results: list[Row] = []
    swept: list[Row] = []
    for start_name in starts:
        start = all_starts[start_name]
        for name in chosen:
            K = None
            if name in dual:
                tries = []
                for k in thresholds:
                    bar.set_description(f"sweep {name} K={k:g} {start_name}", refresh=False)
                    returns = simulator.run(decisor(name, k), start, sweep, bar.update)
                    tries.append(Row.of(name, start_name, returns, k))
                swept.extend(tries)
                K = max(tries, key=lambda r: r.mean).K
            bar.set_description(f"{name} {start_name}", refresh=False)
            returns = simulator.run(decisor(name, K), start, full, bar.update)
            results.append(Row.of(name, start_name, returns, K))
    bar.close()
    if "random" in starts and not np.all(model.start > 0):
        notes.append("start 'random': the model's start belief leaves states out, so the "
                     "belief is uniform (as the state is drawn)")
    return Evaluation(model.source, model.discount, seed, episodes, simulator.horizon,
                      simulator.tail_bound, results, swept, notes, solved,
                      time.perf_counter() - began)


def _solve_policy(model: POMDP, seconds: float, seed: int, bar: tqdm
                  ) -> tuple[AlphaVectors, dict[str, float]]:
    """Solve the point-based policy once; its bounds at the model's start belief."""
    bar.set_description(f"solving the point-based policy ({seconds:g} s)")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_SOLVER,)))

    def show(now: Bounds) -> None:
        bar.set_postfix_str(f"bounds [{now.lower:.4g}, {now.upper:.4g}]")

    found = solve(model, time_limit=seconds, rng=rng, progress=show)
    bar.set_postfix_str("")
    return found.alpha, {"time_limit": seconds, "seconds": float(found.seconds),
                         "lower": float(found.lower), "upper": float(found.upper)}
