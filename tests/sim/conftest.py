"""Small inline models for the simulator's tests."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.model import POMDP, RewardRules

ROBOT_ACTIONS = ("FP", "NP", "RL", "GO", "MA", "SH", "GU")


def tiger(discount: float = 0.95) -> POMDP:
    """Kaelbling's tiger: listen (85% right) or open a door (+10 / -100), then a new tiger."""
    listen = np.eye(2)
    reset = np.full((2, 2), 0.5)
    hear = np.array([[0.85, 0.15], [0.15, 0.85]])
    rules = RewardRules.from_rows([
        (0, -1, -1, -1, -1.0),
        (1, 0, -1, -1, -100.0), (1, 1, -1, -1, 10.0),
        (2, 0, -1, -1, 10.0), (2, 1, -1, -1, -100.0),
    ])
    return POMDP(("tiger-left", "tiger-right"), ("listen", "open-left", "open-right"),
                 ("tiger-left", "tiger-right"), discount, np.full(2, 0.5),
                 (listen, reset, reset), (hear, reset, reset), rules, "<tiger>")


def random_model(seed: int, S: int = 4, A: int = 2, Z: int = 3, discount: float = 0.8,
                 detailed: bool = True) -> POMDP:
    """A random dense model; with ``detailed`` its rewards also name next states and
    observations, with wildcards and entries that override earlier ones."""
    rng = np.random.default_rng(seed)
    T = tuple(rng.dirichlet(np.ones(S), size=S) for _ in range(A))
    O = tuple(rng.dirichlet(np.ones(Z), size=S) for _ in range(A))
    rows = [(-1, -1, -1, -1, -1.0)]
    rows += [(a, s, -1, -1, float(rng.normal())) for a in range(A) for s in range(S)]
    if detailed:
        rows += [(0, -1, 1, -1, 5.0), (-1, 2, -1, 0, -3.0), (1, 0, 3, 2, 7.0),
                 (0, 1, -1, -1, 2.0)]
    return POMDP(tuple(f"s{i}" for i in range(S)), tuple(f"a{i}" for i in range(A)),
                 tuple(f"z{i}" for i in range(Z)), discount, np.full(S, 1.0 / S), T, O,
                 RewardRules.from_rows(rows), f"<random {seed}>")


def robot_like() -> POMDP:
    """Two states (nominal, blocked) and the robot's action names: FP observes a symptom
    ``EPS`` (90% when blocked, 10% when not); each recovery unblocks with probability 0.5."""
    stay = np.eye(2)
    fix = np.array([[1.0, 0.0], [0.5, 0.5]])
    fp_obs = np.array([[0.9, 0.1], [0.1, 0.9]])
    blind = np.array([[1.0, 0.0], [1.0, 0.0]])
    T = (stay, *(fix,) * 6)
    O = (fp_obs, *(blind,) * 6)
    rules = RewardRules.from_rows([(-1, -1, -1, -1, -1.0), (0, 0, -1, -1, 1.0)])
    return POMDP(("nominal", "blocked"), ROBOT_ACTIONS, ("none", "EPS"), 0.85,
                 np.array([0.5, 0.5]), T, O, rules, "<robot-like>")


@pytest.fixture(scope="session")
def tiger_model() -> POMDP:
    return tiger()


@pytest.fixture(scope="session")
def make_random_model():  # a factory: make_random_model(seed, ...)
    return random_model


@pytest.fixture(scope="session")
def robot_like_model() -> POMDP:
    return robot_like()
