"""How long the default ``vigia evaluate`` takes, and simulated steps per second against pomdp-py.

Run: ``.venv/bin/python benchmarks/bench_evaluate.py [--skip-default] [--pomdp-py-episodes N]``.
Both simulators run the paper's robot model with the MLS strategy from the random start (a
uniformly drawn state, the uniform belief) for the same horizon, each step being: decide, draw
the next state and the observation, add the reward, update the belief exactly. vigia advances
10,000 episodes at once; pomdp-py (the ``bench`` extra) runs its tabular models and
``update_histogram_belief`` one episode at a time, with the expected reward ``R(a, s)`` (its
tabular reward model has no observation argument; the mean is the same). Both mean returns
are printed with 95% intervals, a rough check that the two simulate the same thing.
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import time

import numpy as np

from vigia.decision import make_decisor
from vigia.formats.embedded import robot_model
from vigia.model import POMDP
from vigia.sim.evaluation import evaluate
from vigia.sim.events import CommonDraws
from vigia.sim.simulator import Simulator, standard_starts
from vigia.solvers.mdp import value_iteration


def vigia_steps_per_second(model: POMDP, episodes: int) -> tuple[float, np.ndarray, int]:
    """Steps per second, returns and horizon of vigia's simulator on MLS (after a warm-up)."""
    sim = Simulator(model)
    mls = make_decisor("MLS", model, mdp=value_iteration(model))
    start = standard_starts(model)["random"]
    sim.run(mls, start, CommonDraws(1, 200))
    began = time.perf_counter()
    returns = sim.run(mls, start, CommonDraws(0, episodes))
    return episodes * sim.horizon / (time.perf_counter() - began), returns, sim.horizon


def pomdp_py_steps_per_second(model: POMDP, episodes: int, horizon: int, seed: int
                              ) -> tuple[float, np.ndarray]:
    """Steps per second and returns of pomdp-py simulating ``model`` with MLS."""
    try:
        import pomdp_py
        from pomdp_py.utils.templates import (
            SimpleAction,
            SimpleObservation,
            SimpleState,
            TabularObservationModel,
            TabularRewardModel,
            TabularTransitionModel,
        )
    except ImportError:
        sys.exit("pomdp-py is missing: .venv/bin/pip install -e '.[bench]'")
    S, A = model.num_states, model.num_actions
    states = [SimpleState(n) for n in model.states]
    actions = [SimpleAction(n) for n in model.actions]
    observations = [SimpleObservation(n) for n in model.observations]
    T = TabularTransitionModel({
        (states[s], actions[a], states[t]): float(model.dense_T(a)[s, t])
        for a in range(A) for s in range(S) for t in range(S)})
    O = TabularObservationModel({
        (states[t], actions[a], observations[z]): float(model.dense_O(a)[t, z])
        for a in range(A) for t in range(S) for z in range(model.num_observations)})
    R = TabularRewardModel({(states[s], actions[a]): float(model.R[a, s])
                            for a in range(A) for s in range(S)})
    policy = value_iteration(model).policy
    index = {s: i for i, s in enumerate(states)}
    random.seed(seed)
    returns = []
    began = time.perf_counter()
    for _ in range(episodes):
        state = random.choice(states)
        belief = pomdp_py.Histogram({s: 1.0 / S for s in states})
        total, weight = 0.0, 1.0
        for _ in range(horizon):
            action = actions[policy[index[belief.mpe()]]]
            next_state = T.sample(state, action)
            observation = O.sample(next_state, action)
            total += weight * R.sample(state, action)
            weight *= model.discount
            belief = pomdp_py.update_histogram_belief(belief, action, observation, O, T)
            state = next_state
        returns.append(total)
    return episodes * horizon / (time.perf_counter() - began), np.array(returns)


def _mean(returns: np.ndarray) -> str:
    ci = 1.96 * returns.std(ddof=1) / np.sqrt(returns.size) if returns.size > 1 else np.nan
    return f"mean return {returns.mean():.2f} ± {ci:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-default", action="store_true",
                        help="do not time the default evaluation")
    parser.add_argument("--pomdp-py-episodes", type=int, default=10,
                        help="episodes for pomdp-py (default 10: about a minute)")
    args = parser.parse_args()
    model = robot_model()
    rows: list[tuple[str, str]] = []
    if not args.skip_default:
        load = os.getloadavg()[0]
        began, cpu = time.perf_counter(), time.process_time()
        found = evaluate(model)
        seconds, cpu = time.perf_counter() - began, time.process_time() - cpu
        rows.append(("default `vigia evaluate` (robot, 10,000 episodes x 2 starts x "
                     f"{len({r.strategy for r in found.results})} strategies, K sweep, "
                     "point-based solve)",
                     f"{seconds:.1f} s wall, {cpu:.1f} s CPU (load average {load:.1f} "
                     f"on {os.cpu_count()} cores)"))
    ours, our_returns, horizon = vigia_steps_per_second(model, 10_000)
    theirs, their_returns = pomdp_py_steps_per_second(model, args.pomdp_py_episodes, horizon, 0)
    rows += [
        (f"vigia simulator, MLS, random start, 10,000 episodes x {horizon} steps",
         f"{ours:,.0f} steps/s ({_mean(our_returns)})"),
        (f"pomdp-py 1.3 tabular models, same, {args.pomdp_py_episodes} episodes",
         f"{theirs:,.0f} steps/s ({_mean(their_returns)})"),
        ("speed-up (steps per second, vigia / pomdp-py)", f"{ours / theirs:,.0f} x"),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"{'measure':<{width}}  result")
    print("-" * (width + 40))
    for name, value in rows:
        print(f"{name:<{width}}  {value}")


if __name__ == "__main__":
    main()
