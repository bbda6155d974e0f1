import warnings

import numpy as np
import pytest

from vigia.belief import BeliefUpdater, ImpossibleObservationWarning, exact
from vigia.errors import ImpossibleObservationError, UnknownNameError, VigiaError
from vigia.model import POMDP, RewardRules


def random_model(seed: int, S: int = 6, A: int = 3, Z: int = 4) -> POMDP:
    """A random POMDP with many zeros, so that impossible observations occur."""
    rng = np.random.default_rng(seed)

    def rows(n: int, m: int) -> np.ndarray:
        x = rng.random((n, m)) * (rng.random((n, m)) < 0.5)
        x[np.arange(n), rng.integers(0, m, n)] += 0.1
        return x / x.sum(axis=1, keepdims=True)

    T = tuple(rows(S, S) for _ in range(A))
    O = tuple(rows(S, Z) for _ in range(A))
    return POMDP(tuple(f"s{i}" for i in range(S)), tuple(f"a{i}" for i in range(A)),
                 tuple(f"z{i}" for i in range(Z)), 0.9, np.full(S, 1.0 / S), T, O,
                 RewardRules.from_rows([]), source="random.pomdp")


def eq6(model: POMDP, b: np.ndarray, a: int, z: int) -> np.ndarray:
    """The paper's eq. 6 written out with loops."""
    S = model.num_states
    T, O = model.dense_T(a), model.dense_O(a)
    num = np.array([O[s2, z] * sum(T[s, s2] * b[s] for s in range(S)) for s2 in range(S)])
    den = sum(O[s2, z] * T[s, s2] * b[s] for s in range(S) for s2 in range(S))
    return num / den


@pytest.mark.parametrize("storage", ["dense", "sparse"])
def test_update_matches_eq6_and_batch_matches_single(storage):
    model = random_model(0).with_storage(storage)
    updater = BeliefUpdater(model)
    rng = np.random.default_rng(1)
    beliefs, actions, observations, expected = [], [], [], []
    while len(beliefs) < 60:
        b = rng.dirichlet(np.ones(model.num_states))
        a = int(rng.integers(model.num_actions))
        z = int(rng.integers(model.num_observations))
        if updater.observation_probabilities(b, a)[z] == 0:
            continue
        single = updater.update(b, a, z)
        np.testing.assert_allclose(single, eq6(model, b, a, z), rtol=1e-12)
        beliefs.append(b)
        actions.append(a)
        observations.append(z)
        expected.append(single)
    batch = updater.update_batch(np.array(beliefs), np.array(actions), np.array(observations))
    np.testing.assert_allclose(batch, np.array(expected), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("storage", ["dense", "sparse"])
def test_predict_and_observation_probabilities(storage):
    model = random_model(2).with_storage(storage)
    updater = BeliefUpdater(model)
    b = np.random.default_rng(3).dirichlet(np.ones(model.num_states))
    for a in range(model.num_actions):
        predicted = b @ model.dense_T(a)
        np.testing.assert_allclose(updater.predict(b, a), predicted)
        np.testing.assert_allclose(updater.predict_batch(b[None], a)[0], predicted)
        out = np.empty((1, model.num_states))
        assert updater.predict_batch(b[None], a, out) is out
        np.testing.assert_allclose(out[0], predicted)
        p = updater.observation_probabilities(b, a)
        np.testing.assert_allclose(p, predicted @ model.dense_O(a))
        assert p.shape == (model.num_observations,)
        assert p.sum() == pytest.approx(1.0)


def test_names_are_accepted_and_checked():
    model = random_model(4)
    updater = BeliefUpdater(model)
    b = model.start
    z = int(np.argmax(updater.observation_probabilities(b, 1)))
    np.testing.assert_array_equal(updater.update(b, "a1", f"z{z}"), updater.update(b, 1, z))
    with pytest.raises(UnknownNameError, match="did you mean 'a1'"):
        updater.update(b, "a_1", 0)
    with pytest.raises(VigiaError, match=r"action index 7 is outside 0\.\.2"):
        updater.update(b, 7, 0)
    with pytest.raises(VigiaError, match="observation index -1"):
        updater.update(b, 0, -1)
    with pytest.raises(VigiaError, match=r"shape \(5,\), expected \(S,\) with S=6"):
        updater.update(b[:5], 0, 0)
    with pytest.raises(VigiaError, match="3 beliefs need 3 actions"):
        updater.update_batch(np.tile(b, (3, 1)), np.zeros(2), np.zeros(3))
    with pytest.raises(VigiaError, match=r"actions must lie in 0\.\.2"):
        updater.update_batch(np.tile(b, (2, 1)), np.array([0, 3]), np.zeros(2))


def test_non_finite_belief_is_an_error():
    model = random_model(5)
    updater = BeliefUpdater(model)
    bad = np.full(model.num_states, np.nan)
    with pytest.raises(VigiaError, match="non-finite"):
        updater.update(bad, 0, 0)
    dense = BeliefUpdater(impossible_case()[0])  # a1 has no zeros: the sum is inf, not NaN
    with pytest.raises(VigiaError, match="non-finite"):
        dense.update(np.array([np.inf, 0.0]), 1, 0)
    with pytest.raises(VigiaError, match="belief 1 of the batch has non-finite"):
        updater.update_batch(np.vstack([model.start, bad]), np.zeros(2), np.zeros(2))


def impossible_case():
    """Two states; z1 never follows a0 in state s0, and a0 keeps s0 in s0."""
    T = (np.eye(2), np.full((2, 2), 0.5))
    O = (np.array([[1.0, 0.0], [0.5, 0.5]]), np.full((2, 2), 0.5))
    model = POMDP(("s0", "s1"), ("a0", "a1"), ("z0", "z1"), 0.9, np.array([1.0, 0.0]), T, O,
                  RewardRules.from_rows([]), source="tiny.pomdp")
    return model, np.array([1.0, 0.0])


@pytest.mark.parametrize("storage", ["dense", "sparse"])
def test_impossible_observation_raises_naming_everything(storage):
    model, b = impossible_case()
    updater = BeliefUpdater(model.with_storage(storage))
    with pytest.raises(ImpossibleObservationError,
                       match=r"tiny.pomdp: observation 'z1' has probability 0 after action "
                             r"'a0' from the belief \[s0 1\].*on_impossible='predict'"):
        updater.update(b, 0, 1)
    with pytest.raises(ImpossibleObservationError, match=r"'z1'.*from belief 1 of the batch"):
        updater.update_batch(np.array([[0.5, 0.5], b]), np.array([0, 0]), np.array([1, 1]))


@pytest.mark.parametrize("storage", ["dense", "sparse"])
def test_impossible_observation_can_keep_the_prediction(storage):
    model, b = impossible_case()
    updater = BeliefUpdater(model.with_storage(storage), on_impossible="predict")
    with pytest.warns(ImpossibleObservationWarning, match="keeping the predicted belief"):
        np.testing.assert_array_equal(updater.update(b, 0, 1), [1.0, 0.0])
    with pytest.warns(ImpossibleObservationWarning):
        out = updater.update_batch(np.array([[0.5, 0.5], b]), np.array([0, 0]),
                                   np.array([1, 1]))
    np.testing.assert_allclose(out, [[0.0, 1.0], [1.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        updater.update(np.array([0.5, 0.5]), 0, 1)


def test_bad_on_impossible_is_refused():
    with pytest.raises(VigiaError, match="'raise' or 'predict'"):
        BeliefUpdater(impossible_case()[0], on_impossible="ignore")  # type: ignore[arg-type]



def test_kronecker_factors_are_found_exactly():
    from vigia.belief.exact import kronecker_factors

    rng = np.random.default_rng(8)
    F, G = rng.dirichlet(np.ones(4), size=4), rng.dirichlet(np.ones(8), size=8)
    found = kronecker_factors(np.kron(F, G))
    assert found is not None
    np.testing.assert_allclose(np.kron(*found), np.kron(F, G), atol=1e-15)
    assert found[0].shape == (4, 4)
    assert kronecker_factors(rng.dirichlet(np.ones(32), size=32)) is None
    assert kronecker_factors(np.eye(7)) is None  # a prime size has no factors


def test_kronecker_batches_equal_plain_products():
    """A model whose transitions are Kronecker products updates as the plain product does."""
    rng = np.random.default_rng(9)
    S, Z = 64, 3
    T = tuple(np.kron(rng.dirichlet(np.ones(8), 8), rng.dirichlet(np.ones(8), 8))
              for _ in range(2))
    O = tuple(rng.dirichlet(np.ones(Z), size=S) for _ in range(2))
    model = POMDP(tuple(f"s{i}" for i in range(S)), ("a0", "a1"), ("z0", "z1", "z2"), 0.9,
                  np.full(S, 1.0 / S), T, O, RewardRules.from_rows([]))
    updater = BeliefUpdater(model)
    assert all(passes for passes in updater.plans)
    beliefs = rng.dirichlet(np.ones(S), size=50)
    actions, obs = rng.integers(2, size=50), rng.integers(Z, size=50)
    expected = np.array([eq6(model, b, a, z) for b, a, z in zip(beliefs, actions, obs,
                                                                 strict=True)])
    np.testing.assert_allclose(updater.update_batch(beliefs, actions, obs), expected,
                               rtol=1e-12)
    np.testing.assert_allclose(updater.predict_batch(beliefs, 1), beliefs @ T[1], rtol=1e-12)
    for b, a, z, want in zip(beliefs[:5], actions, obs, expected, strict=False):
        np.testing.assert_allclose(updater.update(b, int(a), int(z)), want, rtol=1e-12)
        np.testing.assert_allclose(updater.predict(b, int(a)), b @ T[a], rtol=1e-12)


def test_kronecker_chains_split_into_the_smallest_factors():
    from vigia.belief.kernel import kronecker_chain

    rng = np.random.default_rng(10)
    factors = [rng.dirichlet(np.ones(n), size=n) for n in (2, 4, 2)]
    T = np.kron(np.kron(factors[0], np.eye(3)), np.kron(factors[1], factors[2]))
    chain = kronecker_chain(T)
    assert [len(f) for f in chain] == [2, 3, 4, 2]
    assert np.array_equal(chain[1], np.eye(3))  # an identity comes out exactly: no pass
    product = chain[0]
    for f in chain[1:]:
        product = np.kron(product, f)
    np.testing.assert_allclose(product, T, atol=1e-15)


def test_the_robot_models_kernel_equals_plain_numpy_eq6():
    """Every action's passes (FP's 2 x 4 x 4 x 2 x 2, NP's sparse one), single and batched,
    against ``b @ T[a] * O[a][:, z]`` normalized, on beliefs spread over the simplex."""
    from vigia.formats import load_model

    model = load_model("robot")
    updater = BeliefUpdater(model)
    assert all(passes is not None for passes in updater.plans)
    rng = np.random.default_rng(11)
    B = 700
    beliefs = rng.dirichlet(np.full(model.num_states, 0.3), size=B)
    actions = rng.integers(model.num_actions, size=B)
    observations = np.empty(B, dtype=np.int64)
    expected = np.empty_like(beliefs)
    for i, (b, a) in enumerate(zip(beliefs, actions, strict=True)):
        joint = (b @ model.dense_T(a))[:, None] * model.dense_O(a)
        observations[i] = rng.choice(model.num_observations, p=joint.sum(axis=0))
        x = joint[:, observations[i]]
        expected[i] = x / x.sum()
    np.testing.assert_allclose(updater.update_batch(beliefs, actions, observations), expected,
                               rtol=1e-12, atol=1e-300)
    for i in range(0, B, 7):
        np.testing.assert_allclose(updater.update(beliefs[i], int(actions[i]),
                                                  int(observations[i])), expected[i],
                                   rtol=1e-12, atol=1e-300)
    for a in range(model.num_actions):
        np.testing.assert_allclose(updater.predict_batch(beliefs[:50], a),
                                   beliefs[:50] @ model.dense_T(a), rtol=1e-12, atol=1e-300)


def test_the_lane_helpers_are_the_generators_output():
    from pathlib import Path

    from vigia.belief import _lanes

    text = Path(_lanes.__file__).read_text(encoding="utf-8")
    assert text.split(_lanes.BEGIN, 1)[1].split(_lanes.END, 1)[0] == _lanes.lanes_source(
        _lanes.TILE)


#: The kernels of a model with the vector kernel's tables: the C one where it is built.
KERNELS = [pytest.param("native", marks=pytest.mark.skipif(
    not exact.NATIVE, reason="the C kernel is not built here (see the test that says why)")),
    "vector", "tile"]


@pytest.mark.parametrize("kernel", KERNELS)
def test_the_batch_kernels_keep_partial_tiles_and_impossible_rows_apart(kernel):
    """A small batch (the serial kernels) whose (action, observation) groups fill partial
    tiles, with one impossible observation: every other row equals plain numpy eq. 6, the
    impossible one raises naming its row, or keeps its prediction; in the C and numba vector
    kernels and in the tile kernel before them."""
    from vigia.formats import load_model

    model = load_model("robot")
    updater = BeliefUpdater(model)
    updater._use_kernel(kernel)
    assert updater._tiles is not None  # every action factors or is sparse: the tile kernel
    rng = np.random.default_rng(12)
    B = 37
    beliefs = rng.dirichlet(np.full(model.num_states, 0.5), size=B)
    actions = rng.integers(model.num_actions, size=B)
    observations = np.empty(B, dtype=np.int64)
    for i, (b, a) in enumerate(zip(beliefs, actions, strict=True)):
        p = (b @ model.dense_T(a)) @ model.dense_O(a)
        observations[i] = rng.choice(model.num_observations, p=p / p.sum())
    # Row 5: an observation of probability 0 after its action, from a point belief.
    a5 = 1
    predicted = np.eye(model.num_states)[0] @ model.dense_T(a5)
    z5 = int(np.flatnonzero(predicted @ model.dense_O(a5) == 0)[0])
    beliefs[5], actions[5], observations[5] = np.eye(model.num_states)[0], a5, z5
    with pytest.raises(ImpossibleObservationError, match="from belief 5 of the batch"):
        updater.update_batch(beliefs, actions, observations)
    keeping = BeliefUpdater(model, on_impossible="predict")
    keeping._use_kernel(kernel)
    with pytest.warns(ImpossibleObservationWarning):
        out = keeping.update_batch(beliefs, actions, observations)
    np.testing.assert_allclose(out[5], predicted, rtol=1e-12, atol=1e-300)
    for i in (i for i in range(B) if i != 5):
        x = beliefs[i] @ model.dense_T(actions[i]) * model.dense_O(actions[i])[:, observations[i]]
        np.testing.assert_allclose(out[i], x / x.sum(), rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("kernel", KERNELS)
def test_the_batch_kernels_refuse_what_is_no_distribution_naming_the_row(kernel):
    from vigia.formats import load_model

    model = load_model("robot")
    updater = BeliefUpdater(model)
    updater._use_kernel(kernel)
    from vigia.belief.kernel import AXIS, SPARSE

    beliefs = np.tile(model.start, (40, 1))
    observations = np.zeros(40, dtype=np.int64)
    # FP (the C kernel checks as its first pass reads), NP (a block-sparse pass) and RL (one
    # pass): the C kernel checks the last two in a loop of their own.
    kinds = [[p.kind for p in ps] for ps in updater.vector_plans[:3]]
    assert kinds == [[AXIS] * 5, [SPARSE], [AXIS]]
    for a in (0, 1, 2):
        actions = np.full(40, a, dtype=np.int64)
        for row, value, message in ((3, 0.5, "belief 3 of the batch sums to 1.5"),
                                    (21, np.nan, "belief 21 of the batch has non-finite entries"),
                                    (39, -0.25, "belief 39 of the batch has a negative entry")):
            bad = beliefs.copy()
            bad[row, -1] += value
            if value < 0:
                bad[row, 0] -= value  # still sums to 1
            with pytest.raises(VigiaError, match=message):
                updater.update_batch(bad, actions, observations)


@pytest.mark.parametrize("kernel", KERNELS)
def test_the_batch_kernels_refuse_an_index_out_of_range_naming_the_ranges(kernel):
    """An action or observation outside the model in any row of a batch is a typed error that
    names both ranges, on every batch kernel, before a bad belief in another row is worded."""
    from vigia.formats import load_model

    model = load_model("robot")
    updater = BeliefUpdater(model)
    updater._use_kernel(kernel)
    A, Z = model.num_actions, model.num_observations
    beliefs = np.tile(model.start, (70, 1))
    message = rf"actions must lie in 0\.\.{A - 1} and observations in 0\.\.{Z - 1}"
    for row, action, observation in ((5, A, 0), (69, 0, Z), (0, -1, 0), (33, 0, -1)):
        actions, observations = np.zeros(70, dtype=np.int64), np.zeros(70, dtype=np.int64)
        actions[row], observations[row] = action, observation
        bad = beliefs.copy()
        bad[(row + 1) % 70, 0] += 0.5  # no distribution: the index error comes first
        with pytest.raises(VigiaError, match=message):
            updater.update_batch(bad, actions, observations)


def _kron(rng: np.random.Generator, *sizes: int) -> np.ndarray:
    """The Kronecker product of random stochastic factors of these sizes, outer first."""
    out = np.ones((1, 1))
    for n in sizes:
        out = np.kron(out, rng.dirichlet(np.full(n, 0.7), size=n))
    return out


def _model_of(T: tuple[np.ndarray, ...], Z: int, rng: np.random.Generator, source: str
              ) -> POMDP:
    """A model of these transitions, one action each, with random observations of ``Z``."""
    S = len(T[0])
    O = tuple(rng.dirichlet(np.ones(Z), size=S) for _ in T)
    return POMDP(tuple(f"s{i}" for i in range(S)), tuple(f"a{i}" for i in range(len(T))),
                 tuple(f"z{i}" for i in range(Z)), 0.9, np.full(S, 1.0 / S), T, O,
                 RewardRules.from_rows([]), source=source)


def _assert_updates_as_plain_numpy(updater: BeliefUpdater, rng: np.random.Generator) -> None:
    """600 random beliefs, actions and observations through ``update_batch`` (at least
    PARALLEL_GROUP rows: the parallel kernel; its first 40 rows the serial one) and every 15th
    through ``update``, against plain numpy ``b @ T[a] * O[a][:, z]`` normalized, an independent
    oracle, at rtol 1e-12."""
    model, B = updater.model, 600
    beliefs = rng.dirichlet(np.full(model.num_states, 0.4), size=B)
    actions = rng.integers(model.num_actions, size=B)
    observations = rng.integers(model.num_observations, size=B)
    T = [model.dense_T(a) for a in range(model.num_actions)]
    O = [model.dense_O(a) for a in range(model.num_actions)]
    expected = np.array([b @ T[a] * O[a][:, z] for b, a, z in zip(beliefs, actions, observations,
                                                                   strict=True)])
    expected /= expected.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(updater.update_batch(beliefs, actions, observations), expected,
                               rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(updater.update_batch(beliefs[:40], actions[:40],
                                                    observations[:40]), expected[:40],
                               rtol=1e-12, atol=1e-300)
    for i in range(0, B, 15):
        np.testing.assert_allclose(updater.update(beliefs[i], int(actions[i]),
                                                  int(observations[i])), expected[i],
                                   rtol=1e-12, atol=1e-300)


def _vector_model() -> POMDP:
    """96 states whose actions take every kind of pass of the vector kernel: mix passes (factors
    of 2, 3 and 4 states along strides of 8 and more), xor passes (8 states along strides 1 and
    2, 2 along 1), block-sparse ones (a factor of 3 along stride 1, of 32 along 3, and a dense
    transition without factors), and none (the identity)."""
    rng = np.random.default_rng(21)
    S = 96
    sparse = np.zeros((S, S))  # no factors, 3 non-zeros a row
    for row in sparse:
        row[rng.choice(S, 3, replace=False)] = rng.dirichlet(np.ones(3))
    return _model_of((_kron(rng, 2, 3, 8, 2), _kron(rng, 4, 3, 8), _kron(rng, 32, 3), sparse,
                      np.eye(S)), 5, rng, "vector.pomdp")


@pytest.mark.parametrize("kernel", KERNELS[:2])
def test_the_vector_kernel_takes_every_kind_of_pass_as_plain_numpy_eq6(kernel):
    """Every pass shape of the vector kernels (C and numba), single and batched (parallel and
    serial), against plain numpy ``b @ T[a] * O[a][:, z]`` normalized, an independent oracle,
    at rtol 1e-12."""
    from vigia.belief.kernel import AXIS, SPARSE

    model = _vector_model()
    updater = BeliefUpdater(model)
    updater._use_kernel(kernel)
    assert updater._vector is not None
    shapes = [[(p.kind, len(p.factor), p.inner) for p in ps] for ps in updater.vector_plans]
    assert shapes == [[(AXIS, 2, 48), (AXIS, 3, 16), (AXIS, 8, 2), (AXIS, 2, 1)],
                      [(AXIS, 4, 24), (AXIS, 3, 8), (AXIS, 8, 1)],
                      [(SPARSE, 96, 1), (SPARSE, 96, 1)], [(SPARSE, 96, 1)], []]
    _assert_updates_as_plain_numpy(updater, np.random.default_rng(22))


@pytest.mark.parametrize("kernel", KERNELS[:2])
def test_actions_of_several_xor_passes_in_a_row_update_as_plain_numpy_eq6(kernel):
    """Two or three xor passes in a row, of several shapes, after a mix pass, after a
    block-sparse one or alone (where the C kernel checks the belief in a loop of its own), and
    a xor pass after a mix pass, single and batched, against plain numpy eq. 6 at rtol 1e-12."""
    from vigia.belief.kernel import AXIS

    rng = np.random.default_rng(25)
    T = (_kron(rng, 2, 8, 2, 2), _kron(rng, 4, 4, 4), _kron(rng, 8, 4, 2), _kron(rng, 8, 2, 4),
         _kron(rng, 8, 8), _kron(rng, 16, 2, 2), np.kron(np.eye(16), _kron(rng, 2, 2)))
    model = _model_of(T, 5, rng, "xor.pomdp")
    updater = BeliefUpdater(model)
    updater._use_kernel(kernel)
    shapes = [[(p.kind == AXIS, len(p.factor), p.inner) for p in ps]
              for ps in updater.vector_plans]
    assert shapes == [[(True, 2, 32), (True, 8, 4), (True, 2, 2), (True, 2, 1)],
                      [(True, 4, 16), (True, 4, 4), (True, 4, 1)],
                      [(True, 8, 8), (True, 4, 2), (True, 2, 1)],
                      [(True, 8, 8), (True, 2, 4), (True, 4, 1)],
                      [(True, 8, 8), (True, 8, 1)],
                      [(False, 64, 1), (True, 2, 2), (True, 2, 1)],  # after a block-sparse pass
                      [(True, 2, 2), (True, 2, 1)]]  # xor passes alone
    _assert_updates_as_plain_numpy(updater, rng)


@pytest.mark.parametrize("kernel", KERNELS[:2])
def test_a_model_of_24_states_updates_as_plain_numpy_eq6(kernel):
    """24 states, a multiple of 8 but not of 16 (two AVX-512 registers): the C kernel's check
    in a loop of its own (an action of one pass, the identity) read past the belief there on
    AVX-512 (into the next row of a batch: found building its 8-double code for AVX2)."""
    rng = np.random.default_rng(27)
    model = _model_of((_kron(rng, 3, 8), np.kron(np.eye(3), _kron(rng, 8)), np.eye(24)), 4, rng,
                      "24.pomdp")
    updater = BeliefUpdater(model)
    updater._use_kernel(kernel)
    assert [len(ps) for ps in updater.vector_plans] == [2, 1, 0]
    _assert_updates_as_plain_numpy(updater, rng)


@pytest.mark.parametrize("storage", ["dense", "sparse"])
@pytest.mark.parametrize("kernel", KERNELS)
def test_an_observation_too_unlikely_for_the_kernels_takes_the_careful_way(kernel, storage):
    """An observation of probability 1e-310 (below MIN_NORMALIZER: the reciprocal the kernels
    multiply by overflows, and the posterior came out infinite on every kernel) is updated by
    plain numpy dividing, single and batched, as numpy's eq. 6; one of probability 0 is still
    impossible."""
    rng = np.random.default_rng(26)
    S = 8
    T = np.kron(np.kron(*(rng.dirichlet(np.ones(2), size=2) for _ in range(2))),
                rng.dirichlet(np.ones(2), size=2))
    O = np.zeros((S, 3))
    O[:, 0] = 1e-310 * rng.uniform(0.5, 2.0, S)
    O[:, 2] = 1.0 - O[:, 0]  # z1 impossible from every state
    model = POMDP(tuple(f"s{i}" for i in range(S)), ("a",), ("z0", "z1", "z2"), 0.9,
                  np.full(S, 1.0 / S), (T,), (O,), RewardRules.from_rows([]),
                  source="tiny.pomdp").with_storage(storage)
    updater = BeliefUpdater(model)
    updater._use_kernel(kernel)
    beliefs = rng.dirichlet(np.ones(S), size=5)
    expected = beliefs @ T * O[:, 0]
    expected /= expected.sum(axis=1, keepdims=True)
    assert np.all(np.isfinite(expected))
    np.testing.assert_allclose(updater.update_batch(beliefs, np.zeros(5, dtype=np.int64),
                                                    np.zeros(5, dtype=np.int64)), expected,
                               rtol=1e-12)
    for b, x in zip(beliefs, expected, strict=True):
        np.testing.assert_allclose(updater.update(b, 0, 0), x, rtol=1e-12)
    with pytest.raises(ImpossibleObservationError, match="'z1' has probability 0"):
        updater.update(beliefs[0], 0, 1)
    with pytest.raises(ImpossibleObservationError, match="'z1' has probability 0 after action "
                                                         "'a' from belief 1 of the batch"):
        updater.update_batch(beliefs[:2], np.zeros(2, dtype=np.int64), np.array([0, 1]))


def test_a_dense_transition_without_factors_keeps_the_blas_kernels():
    """Where one action's transition is dense and does not factor, BLAS products beat the
    vector kernel's per-belief block-sparse pass: the model runs on the kernels before it."""
    model = random_model(24, S=16)
    updater = BeliefUpdater(model)
    assert updater.vector_plans is None and updater._vector is None
    b = np.full(16, 1.0 / 16)
    np.testing.assert_allclose(updater.update(b, 0, 1), eq6(model, b, 0, 1), rtol=1e-12)


@pytest.mark.parametrize("kernel", KERNELS[:2])
def test_the_single_updates_fast_path_refuses_what_it_cannot_take(kernel):
    """What the compiled entry point must not take goes the checked way: a strided view (the
    same numbers), a read-only array, a belief of the wrong length or no distribution, indices
    out of range or past int64."""
    model = _vector_model()
    updater = BeliefUpdater(model)
    updater._use_kernel(kernel)
    rng = np.random.default_rng(23)
    b = rng.dirichlet(np.ones(model.num_states))
    want = updater.update(b, 1, 2)
    strided = np.repeat(b, 2)[::2]
    assert strided.strides != b.strides
    np.testing.assert_array_equal(updater.update(strided, 1, 2), want)
    frozen = b.copy()
    frozen.flags.writeable = False
    np.testing.assert_array_equal(updater.update(frozen, 1, 2), want)
    with pytest.raises(VigiaError, match="shape"):
        updater.update(b[:-1], 1, 2)
    with pytest.raises(VigiaError, match="sums to 2"):
        updater.update(2 * b, 1, 2)
    with pytest.raises(VigiaError, match="action index 7 is outside"):
        updater.update(b, 7, 2)
    with pytest.raises(VigiaError, match="observation index 5 is outside"):
        updater.update(b, 1, 5)
    with pytest.raises(VigiaError, match="action must be integer indices"):
        updater.update(b, 2**70, 2)  # no OverflowError from the entry point's conversion


def test_a_kernels_parallel_and_serial_compilations_keep_apart_in_the_cache():
    """numba keys its cache by a function's name and signature, not its options: the serial
    twins carry their own names, so neither loads the other's machine code."""
    from vigia.belief import kernel

    for parallel, serial in ((kernel.vector_batch, kernel.vector_batch_serial),
                             (kernel.update_tiles, kernel.update_tiles_serial),
                             (kernel.update_group, kernel.update_group_serial)):
        assert parallel.targetoptions.get("parallel") and not serial.targetoptions.get(
            "parallel")
        assert serial.py_func.__qualname__ == parallel.py_func.__qualname__ + "_serial"
        assert serial.py_func.__code__.co_code == parallel.py_func.__code__.co_code


def test_the_c_kernel_is_built_where_a_compiler_and_avx2_or_avx512_are():
    """The C kernel is an optional extension (an install without a C compiler still works): on
    a Linux machine with a compiler and a CPU with FMA and AVX2 or AVX-512, as CI's, it must
    have been built and must run the widest of the two, so that no test of it is skipped
    unnoticed."""
    import shutil
    from pathlib import Path

    cpuinfo = Path("/proc/cpuinfo")
    if not cpuinfo.is_file() or shutil.which("cc") is None:
        pytest.skip("not a Linux machine with a C compiler")
    flags = cpuinfo.read_text().split()
    if "fma" not in flags or not {"avx2", "avx512f"} & set(flags):
        pytest.skip("the CPU lacks FMA, or both AVX2 and AVX-512F")
    assert exact.NATIVE, "vigia.belief._native was not built: reinstall (pip install -e .)"
    from vigia.belief import _native

    widest = "avx512" if "avx512f" in flags else "avx2"
    assert widest == _native.ISA
    assert BeliefUpdater(_robot())._native


def _robot() -> POMDP:
    from vigia.formats import load_model

    return load_model("robot")


@pytest.mark.skipif(not exact.NATIVE, reason="the C kernel is not built here")
def test_the_c_kernel_names_the_argument_of_the_wrong_type_or_shape():
    from vigia.belief import _native

    updater = BeliefUpdater(_robot())
    ints, floats = updater._packed_vector
    b, out = np.full(128, 1.0 / 128), np.empty(128)
    with pytest.raises(TypeError, match="ints must be a C-contiguous 1-dimensional array of "
                                        "uint64"):
        _native.update_one(b, 0, 0, ints.astype(np.int64), floats, out)
    with pytest.raises(TypeError, match="out must be a numpy array, not list"):
        _native.update_one(b, 0, 0, ints, floats, [0.0] * 128)
    with pytest.raises(TypeError, match="out must be a C-contiguous, writable"):
        frozen = out.copy()
        frozen.flags.writeable = False
        _native.update_one(b, 0, 0, ints, floats, frozen)
    with pytest.raises(ValueError, match="out must have 128 numbers"):
        _native.update_one(b, 0, 0, ints, floats, out[:64])
    with pytest.raises(TypeError, match="takes 6 arguments"):
        _native.update_one(b, 0, 0, ints, floats)
    with pytest.raises(TypeError, match="takes 5 arguments"):
        _native.posterior(b, 0, 0, ints)
    with pytest.raises(TypeError, match="floats must be a C-contiguous 1-dimensional array of "
                                        "float64"):
        _native.posterior(b, 0, 0, ints, floats[::2])
    with pytest.raises(TypeError, match="takes 8 arguments"):
        _native.update_batch(b, 0, 0)
    # A belief it cannot read is no error here: -2, for the updater's checks to word.
    assert _native.update_one(b[::2], 0, 0, ints, floats, out) == -2.0
    assert _native.update_one(b, 7, 0, ints, floats, out) == -4.0
    beliefs, status = np.tile(b, (4, 1)), np.empty(4, dtype=np.int64)
    zeros = np.zeros(4, dtype=np.int64)
    with pytest.raises(ValueError, match=r"beliefs and out must be \(4, 128\)"):
        _native.update_batch(beliefs, zeros[:3], zeros, ints, floats, np.empty((4, 128)),
                             status, 2)
    _native.update_batch(beliefs, zeros, zeros, ints, floats, outs := np.empty((4, 128)),
                         status, 2)
    np.testing.assert_array_equal(status, 0)
    np.testing.assert_allclose(outs[0], updater.update(b, 0, 0), rtol=1e-12)


@pytest.mark.skipif(not exact.NATIVE, reason="the C kernel is not built here")
def test_the_c_posterior_returns_none_for_what_takes_the_checked_way():
    """``_native.posterior`` (the single update's fast path) gives the posterior, or None for
    anything the updater's checks must word: never a wrong answer, never its own error."""
    from vigia.belief import _native

    model = _robot()
    updater = BeliefUpdater(model)
    ints, floats = updater._packed_vector
    b = np.random.default_rng(31).dirichlet(np.ones(128))
    got = _native.posterior(b, 0, 3, ints, floats)
    np.testing.assert_allclose(got, eq6(model, b, 0, 3), rtol=1e-12)
    point = np.eye(128)[0]
    impossible = int(np.flatnonzero((point @ model.dense_T(1)) @ model.dense_O(1) == 0)[0])
    for args in ((b.tolist(), 0, 3), (b[::2], 0, 3), (b[:64], 0, 3), (b.astype(np.float32), 0, 3),
                 (2 * b, 0, 3), (b, True, 3), (b, 0, 3.0), (b, 2**70, 3), (b, -1, 3),
                 (b, 7, 3), (b, 0, model.num_observations), (point, 1, impossible)):
        assert _native.posterior(*args, ints, floats) is None, args


def test_without_the_c_kernel_the_numba_vector_kernel_runs(monkeypatch):
    monkeypatch.setattr(exact, "NATIVE", False)
    model = _robot()
    updater = BeliefUpdater(model)
    assert updater._vector is not None and not updater._native
    b = np.random.default_rng(32).dirichlet(np.ones(128))
    np.testing.assert_allclose(updater.update(b, 0, 3), eq6(model, b, 0, 3), rtol=1e-12)
    with pytest.raises(VigiaError, match="the C belief kernel is not available here"):
        updater._use_kernel("native")


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="no fork() here")
@pytest.mark.parametrize("kernel", KERNELS[:1])
def test_a_forked_child_updates_batches_after_the_parent_ran_threads(kernel, tmp_path):
    """GNU OpenMP's threads do not survive fork(): a child of a process that ran a parallel
    batch hung in its first one (multiprocessing forks by default on Linux). The child runs
    its batches on one thread and gets the parent's numbers; the wait for it is bounded."""
    import os
    import time

    model = _robot()
    updater = BeliefUpdater(model)
    updater._use_kernel(kernel)
    beliefs = np.random.default_rng(33).dirichlet(np.ones(128), size=1024)
    fp = np.zeros(1024, dtype=np.int64)
    want = updater.update_batch(beliefs, fp, fp)  # on the parent's threads
    result = tmp_path / "child.npy"
    pid = os.fork()
    if pid == 0:  # pragma: no cover (the child)
        try:
            np.save(result, updater.update_batch(beliefs, fp, fp))
        finally:
            os._exit(0)
    deadline, exited = time.monotonic() + 60, False
    while not exited and time.monotonic() < deadline:
        exited = os.waitpid(pid, os.WNOHANG)[0] != 0
        time.sleep(0.02)
    if not exited:
        os.kill(pid, 9)
        os.waitpid(pid, 0)
    assert exited, "the forked child hung in its batch"
    np.testing.assert_array_equal(np.load(result), want)


@pytest.mark.skipif(not exact.NATIVE, reason="the C kernel is not built here")
def test_the_c_kernel_reads_the_table_with_the_python_sides_constants():
    from vigia.belief import _native, _vector, kernel

    assert (_native.LANES, _native.HEADER, _native.FIELDS, _native.BELIEF_TOLERANCE) == (
        kernel.VECTOR_LANES, kernel.HEADER, kernel.VECTOR_FIELDS, kernel.BELIEF_TOLERANCE)
    assert (_native.BLOCK_SPARSE, _native.STACK_STATES, _native.MIN_NORMALIZER) == (
        _vector.BLOCK_SPARSE, _vector.STACK_STATES, _vector.MIN_NORMALIZER)
    # Every pass the packer writes has code here (an unknown key would pass its belief on).
    packed = {16 * k + inner for k, inner in _vector.XOR_SHAPES} | {
        16 * k + _vector.LANES for k in _vector.MIX_SIZES} | {_vector.BLOCK_SPARSE}
    assert sorted(_native.keys()) == sorted(packed)
