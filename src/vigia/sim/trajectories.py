"""Recorded runs from the simulator: states, actions and observations of many episodes.

What learning is tested on: the world follows ``world`` (the true numbers), the robot's decisor
acts on beliefs kept with ``belief_model`` (the numbers it believes), and with probability
``explore`` a step's action is drawn uniformly instead (so every action is seen). Every draw comes
from the one :class:`numpy.random.Generator` given.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from vigia.belief import BeliefUpdater
from vigia.decision.base import Decisor
from vigia.errors import ConfigError
from vigia.model import POMDP
from vigia.sim.events import RowSampler


@dataclass(frozen=True, eq=False)
class Trajectories:
    """``episodes`` runs of ``steps`` steps: ``states[e, 0]`` is the start, ``states[e, t+1]`` the
    state after ``actions[e, t]``, observed as ``observations[e, t]``."""

    states: np.ndarray  # (E, L + 1)
    actions: np.ndarray  # (E, L)
    observations: np.ndarray  # (E, L)


def sample_trajectories(world: POMDP, decisor: Decisor, episodes: int, steps: int,
                        rng: np.random.Generator, *, belief_model: POMDP | None = None,
                        explore: float = 0.0) -> Trajectories:
    """Simulate ``episodes`` runs of ``steps`` steps from ``world``'s start distribution."""
    if episodes < 1 or steps < 1:
        raise ConfigError(f"need at least one episode and one step, got {episodes} x {steps}")
    if not 0.0 <= explore <= 1.0:
        raise ConfigError(f"explore is a probability, got {explore}")
    believed = belief_model or world
    if (believed.num_states, believed.num_actions, believed.num_observations) != (
            world.num_states, world.num_actions, world.num_observations):
        raise ConfigError(f"{believed.source} and {world.source} differ in their sizes")
    transitions, observations = RowSampler(world.T), RowSampler(world.O)
    updater = BeliefUpdater(believed, on_impossible="predict")
    S, A = world.num_states, world.num_actions
    states = np.empty((episodes, steps + 1), dtype=np.int64)
    actions = np.empty((episodes, steps), dtype=np.int64)
    seen = np.empty((episodes, steps), dtype=np.int64)
    states[:, 0] = np.minimum(np.searchsorted(np.cumsum(world.start), rng.random(episodes),
                                              side="right"), S - 1)
    beliefs = np.broadcast_to(believed.start, (episodes, S)).copy()
    decisor.reset()
    for t in range(steps):
        a = np.asarray(decisor.decide_batch(beliefs), dtype=np.int64)
        wild = rng.random(episodes) < explore
        a[wild] = rng.integers(0, A, int(wild.sum()))
        u = rng.random((episodes, 2))
        states[:, t + 1] = transitions.sample(a * S + states[:, t], u[:, 0])
        seen[:, t] = observations.sample(a * S + states[:, t + 1], u[:, 1])
        actions[:, t] = a
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            beliefs = updater.update_batch(beliefs, a, seen[:, t])
    return Trajectories(states, actions, seen)
