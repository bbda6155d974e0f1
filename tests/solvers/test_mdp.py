import itertools

import numpy as np
import pytest

from vigia.errors import VigiaError
from vigia.model import POMDP, RewardRules
from vigia.solvers.mdp import MDPConvergenceWarning, value_iteration


def random_mdp(seed: int, S: int, A: int, discount: float) -> POMDP:
    rng = np.random.default_rng(seed)
    T = tuple(rng.dirichlet(np.full(S, 0.3), size=S) for _ in range(A))
    O = tuple(np.ones((S, 1)) for _ in range(A))
    rules = [(a, s, -1, -1, float(rng.normal())) for a in range(A) for s in range(S)]
    return POMDP(tuple(f"s{i}" for i in range(S)), tuple(f"a{i}" for i in range(A)), ("z",),
                 discount, np.full(S, 1.0 / S), T, O, RewardRules.from_rows(rules))


def policy_values(model: POMDP, policy: np.ndarray) -> np.ndarray:
    """V of a fixed policy by solving (I - g T_pi) V = R_pi."""
    S = model.num_states
    T_pi = np.array([model.dense_T(int(policy[s]))[s] for s in range(S)])
    R_pi = model.R[policy, np.arange(S)]
    return np.linalg.solve(np.eye(S) - model.discount * T_pi, R_pi)


@pytest.mark.parametrize("storage", ["dense", "sparse"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_values_match_the_linear_system_of_the_policy(seed, storage):
    model = random_mdp(seed, 12, 3, 0.95).with_storage(storage)
    sol = value_iteration(model, epsilon=1e-8)
    exact = policy_values(model, sol.policy)
    assert np.max(np.abs(sol.V - exact)) <= sol.error_bound + 1e-12
    assert sol.error_bound <= 1e-8
    # Q is the one-step lookahead of V*: R + g T V*.
    Q = np.array([model.R[a] + model.discount * model.dense_T(a) @ exact
                  for a in range(model.num_actions)])
    np.testing.assert_allclose(sol.Q, Q, atol=model.discount * sol.error_bound + 1e-12)


def test_brute_force_over_every_policy():
    model = random_mdp(7, 4, 3, 0.9)
    sol = value_iteration(model)
    best = max((policy_values(model, np.array(p)) for p in
                itertools.product(range(3), repeat=4)), key=lambda v: v.sum())
    np.testing.assert_allclose(sol.V, best, atol=sol.error_bound + 1e-12)
    assert np.all(policy_values(model, sol.policy) >= best - 1e-6)


def test_stopping_rule_bounds_the_error_at_loose_epsilon():
    model = random_mdp(3, 10, 4, 0.99)
    sol = value_iteration(model, epsilon=1e-2)
    assert sol.error_bound <= 1e-2
    exact = value_iteration(model, epsilon=1e-10).V
    assert np.max(np.abs(sol.V - exact)) <= sol.error_bound


def test_ties_go_to_the_lowest_action():
    model = random_mdp(4, 3, 1, 0.9)
    twin = POMDP(model.states, ("a", "b"), model.observations, 0.9, model.start,
                 model.T * 2, model.O * 2,
                 RewardRules.from_rows([(-1, s, -1, -1, float(model.R[0, s]))
                                        for s in range(3)]))
    assert value_iteration(twin).policy.tolist() == [0, 0, 0]


def test_undiscounted_model_stops_with_a_warning():
    model = random_mdp(5, 4, 2, 1.0)  # rewards recur forever: no fixed point
    with pytest.warns(MDPConvergenceWarning, match="horizon of 50 steps"):
        sol = value_iteration(model, max_iterations=50)
    assert sol.iterations == 50 and sol.error_bound == np.inf


def test_undiscounted_absorbing_model_converges():
    # s0 -> s1 with reward 1, s1 absorbing with reward 0: V = [1, 0].
    T = (np.array([[0.0, 1.0], [0.0, 1.0]]),)
    model = POMDP(("s0", "s1"), ("a",), ("z",), 1.0, np.array([1.0, 0.0]), T,
                  (np.ones((2, 1)),), RewardRules.from_rows([(0, 0, -1, -1, 1.0)]))
    sol = value_iteration(model)
    np.testing.assert_allclose(sol.V, [1.0, 0.0])
    assert sol.error_bound == np.inf and sol.iterations == 2


def test_bad_arguments():
    model = random_mdp(6, 3, 2, 0.999)
    with pytest.raises(VigiaError, match="epsilon must be positive"):
        value_iteration(model, epsilon=0)
    with pytest.raises(VigiaError, match="did not reach epsilon=1e-09 in 3 sweeps"):
        value_iteration(model, epsilon=1e-9, max_iterations=3)


def test_corpus_values_against_the_policy_linear_system(corpus_dir):
    """Every public file: V within its bound of the exact value of the greedy policy (a sparse
    linear solve), Q its one-step lookahead; undiscounted ones satisfy Bellman's equation."""
    import warnings

    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from vigia.formats.cassandra import read_pomdp

    for path in sorted(corpus_dir.glob("*.pomdp")):
        model = read_pomdp(path)
        S, A, g = model.num_states, model.num_actions, model.discount
        P = sp.vstack([sp.csr_array(t) for t in model.T], format="csr")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MDPConvergenceWarning)
            sol = value_iteration(model, epsilon=1e-7)
        lookahead = model.R + g * (P @ sol.V).reshape(A, S)
        if g < 1.0:
            T_pi = P[sol.policy * S + np.arange(S)]
            exact = spla.spsolve(sp.csc_array(sp.eye_array(S) - g * T_pi),
                                 model.R[sol.policy, np.arange(S)])
            # The linear solve is itself exact only to about its condition number 1 / (1-g).
            tolerance = sol.error_bound + 1e-9 + 16e-16 * np.abs(exact).max() / (1.0 - g)
            assert np.max(np.abs(sol.V - exact)) <= tolerance, path.name
            Q = model.R + g * (P @ exact).reshape(A, S)
            np.testing.assert_allclose(sol.Q, Q, atol=tolerance, err_msg=path.name)
        elif not caught:
            np.testing.assert_allclose(lookahead.max(axis=0), sol.V, atol=1e-7,
                                       err_msg=path.name)
        assert np.all(sol.Q[sol.policy, np.arange(S)] >= sol.Q.max(axis=0) - 1e-6), path.name
