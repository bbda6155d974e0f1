import numpy as np
import pytest
from scipy.special import xlogy

from vigia.belief import BeliefUpdater
from vigia.decision import STRATEGIES, DualMode, make_decisor, solved_decisor
from vigia.errors import ConfigError, UnknownNameError, VigiaError
from vigia.model import POMDP, RewardRules
from vigia.solvers.mdp import value_iteration

LISTEN, OPEN_LEFT, OPEN_RIGHT = 0, 1, 2


def tiger() -> POMDP:
    """tiger.95 of Cassandra's collection, written out."""
    uniform = np.full((2, 2), 0.5)
    T = (np.eye(2), uniform, uniform)
    O = (np.array([[0.85, 0.15], [0.15, 0.85]]), uniform, uniform)
    rules = [(0, -1, -1, -1, -1.0), (1, 0, -1, -1, -100.0), (1, 1, -1, -1, 10.0),
             (2, 0, -1, -1, 10.0), (2, 1, -1, -1, -100.0)]
    return POMDP(("tiger-left", "tiger-right"), ("listen", "open-left", "open-right"),
                 ("tiger-left", "tiger-right"), 0.95, np.array([0.5, 0.5]), T, O,
                 RewardRules.from_rows(rules), source="tiger.95")


def random_model(seed: int, S: int = 8, A: int = 4, Z: int = 3) -> POMDP:
    rng = np.random.default_rng(seed)
    T = tuple(rng.dirichlet(np.full(S, 0.3), size=S) for _ in range(A))
    O = tuple(rng.dirichlet(np.full(Z, 0.5), size=S) for _ in range(A))
    rules = [(a, s, -1, -1, float(rng.normal())) for a in range(A) for s in range(S)]
    return POMDP(tuple(f"s{i}" for i in range(S)), tuple(f"a{i}" for i in range(A)),
                 tuple(f"z{i}" for i in range(Z)), 0.9, np.full(S, 1.0 / S), T, O,
                 RewardRules.from_rows(rules))


def test_comdp_strategies_on_hand_made_beliefs():
    model = tiger()
    mdp = value_iteration(model)
    assert mdp.policy.tolist() == [OPEN_RIGHT, OPEN_LEFT]
    mls = make_decisor("MLS", model, mdp=mdp)
    assert mls.decide(np.array([0.4, 0.6])).action == OPEN_LEFT
    d = mls.decide(np.array([0.5, 0.5]))  # tie: the lowest state
    assert (d.action, d.numbers["state"], d.decisor) == (OPEN_RIGHT, "tiger-left", "MLS")
    av = make_decisor("AV", model, mdp=mdp).decide(np.array([0.3, 0.7]))
    assert av.action == OPEN_LEFT
    assert av.numbers["votes"] == pytest.approx({"listen": 0, "open-left": 0.7,
                                                 "open-right": 0.3})
    q = make_decisor("QMDP", model, mdp=mdp).decide(np.array([0.5, 0.5]))
    assert q.action == LISTEN
    # V* = 10 / (1 - 0.95) = 200 in both states; Q(listen) = -1 + 0.95 * 200.
    assert q.numbers["q"]["listen"] == pytest.approx(189.0, abs=1e-5)
    assert q.numbers["q"]["open-left"] == pytest.approx(0.5 * 90 + 0.5 * 200, abs=1e-5)
    assert "highest q 189" in q.reason


def test_omni_is_no_decisor_and_make_decisor_never_solves():
    model = tiger()
    with pytest.raises(ConfigError, match="only a simulator knows"):
        make_decisor("OMNI", model)
    with pytest.raises(ConfigError, match=r"solve it first .*solve\(model, 'comdp'\)"):
        make_decisor("MLS", model)
    assert "OMNI" not in STRATEGIES


def test_dual_mode_switches_at_the_threshold():
    model = tiger()
    d_mls = solved_decisor("D-MLS", model, threshold=0.5)
    uncertain = d_mls.decide(np.array([0.5, 0.5]))
    # Opening resets the tiger (entropy 1); listening leaves H(0.85) / log 2 = 0.61.
    h85 = -(0.85 * np.log(0.85) + 0.15 * np.log(0.15)) / np.log(2)
    assert uncertain.action == LISTEN and uncertain.numbers["entropy"] == pytest.approx(1.0)
    assert uncertain.numbers["expected_entropy"] == pytest.approx(
        {"listen": h85, "open-left": 1.0, "open-right": 1.0})
    sure = d_mls.decide(np.array([0.99, 0.01]))
    assert sure.action == OPEN_RIGHT and "<= K=0.5: most likely state" in sure.reason
    assert solved_decisor("D-MLS", model, threshold=1.0).decide(np.array([0.5, 0.5])).action \
        == OPEN_RIGHT
    # Action entropy at the uniform belief: votes (0, 1/2, 1/2), so log 2 / log 3.
    a_mls = solved_decisor("A-MLS", model, threshold=0.6)
    assert a_mls.entropy(np.array([0.5, 0.5])) == pytest.approx(np.log(2) / np.log(3))
    assert a_mls.decide(np.array([0.5, 0.5])).action == LISTEN
    assert solved_decisor("A-MLS", model, threshold=0.7).decide(np.array([0.5, 0.5])).action \
        == OPEN_RIGHT


@pytest.mark.parametrize("storage", ["dense", "sparse"])
@pytest.mark.parametrize("entropy_of", ["state", "action"])
def test_expected_entropy_against_explicit_posteriors(entropy_of, storage):
    model = random_model(1).with_storage(storage)
    mdp = value_iteration(model)
    decisor = make_decisor(("D-" if entropy_of == "state" else "A-") + "QMDP", model,
                           mdp=mdp, threshold=0.0)
    assert isinstance(decisor, DualMode)
    updater = BeliefUpdater(model)
    votes = np.eye(model.num_actions)[mdp.policy]
    n = model.num_states if entropy_of == "state" else model.num_actions
    rng = np.random.default_rng(2)
    beliefs = rng.dirichlet(np.ones(model.num_states), size=5)
    for b, got in zip(beliefs, decisor.expected_entropy(beliefs), strict=True):
        for a in range(model.num_actions):
            p = updater.observation_probabilities(b, a)
            want = 0.0
            for z in range(model.num_observations):
                post = updater.update(b, a, z)
                dist = post if entropy_of == "state" else post @ votes
                want += p[z] * -xlogy(dist, dist).sum() / np.log(n)
            assert got[a] == pytest.approx(want, rel=1e-10)


@pytest.mark.parametrize("name", [s for s in STRATEGIES if s != "POLICY"])
def test_batch_equals_single(name):
    model = random_model(3)
    rng = np.random.default_rng(4)
    beliefs = rng.dirichlet(np.full(model.num_states, 0.3), size=200)
    beliefs[:3] = np.full(model.num_states, 1.0 / model.num_states)  # ties
    threshold = 0.6 if "-" in name else None
    decisor = solved_decisor(name, model, threshold=threshold)
    batch = decisor.decide_batch(beliefs)
    single = [decisor.decide(b).action for b in beliefs]
    assert batch.tolist() == single
    assert decisor.name == name


def simulate(model: POMDP, name: str, episodes: int, steps: int, seed: int) -> float:
    """Mean discounted reward of ``name`` from the start belief (a short batched simulation)."""
    rng = np.random.default_rng(seed)
    decisor = solved_decisor(name, model)
    updater = BeliefUpdater(model)
    S, Z = model.num_states, model.num_observations
    states = rng.choice(S, size=episodes, p=model.start)
    beliefs = np.tile(model.start, (episodes, 1))
    total = np.zeros(episodes)
    for t in range(steps):
        actions = decisor.decide_batch(beliefs)
        total += model.discount ** t * model.R[actions, states]
        nxt = np.array([rng.choice(S, p=model.dense_T(a)[s])
                        for a, s in zip(actions, states, strict=True)])
        obs = np.array([rng.choice(Z, p=model.dense_O(a)[s])
                        for a, s in zip(actions, nxt, strict=True)])
        beliefs = updater.update_batch(beliefs, actions, obs)
        states = nxt
    return float(total.mean())


def test_mls_loses_badly_on_tiger_where_qmdp_does_not():
    model = tiger()
    mls = simulate(model, "MLS", 200, 60, seed=5)
    qmdp = simulate(model, "QMDP", 200, 60, seed=5)
    assert mls < -600  # it never listens: each step opens a door at random
    assert qmdp > 5


def test_make_decisor_errors():
    model = tiger()
    with pytest.raises(UnknownNameError, match="did you mean 'D-MLS'"):
        solved_decisor("D_MLS", model)
    with pytest.raises(ConfigError, match="D-AV needs an entropy threshold"):
        solved_decisor("D-AV", model)
    with pytest.raises(ConfigError, match=r"must lie in \[0, 1\].*not 1.5"):
        solved_decisor("A-QMDP", model, threshold=1.5)
    with pytest.raises(ConfigError, match="MLS takes no entropy threshold"):
        solved_decisor("MLS", model, threshold=0.3)
    with pytest.raises(ConfigError, match="vigia solve"):
        solved_decisor("POLICY", model)


def test_only_dual_modes_take_a_threshold():
    for name in ("QMDP", "POLICY"):
        with pytest.raises(ConfigError, match=f"{name} takes no entropy threshold"):
            solved_decisor(name, tiger(), threshold=0.5)


def test_policy_acts_by_its_alpha_vectors():
    from vigia.decision.alpha import AlphaVectors

    # Two vectors: open-right pays where the tiger is left, open-left where it is right.
    alpha = AlphaVectors(np.array([OPEN_RIGHT, OPEN_LEFT]), np.array([[10.0, -100.0],
                                                                     [-100.0, 10.0]]))
    policy = solved_decisor("POLICY", tiger(), alpha=alpha)
    assert policy.name == "POLICY"
    assert policy.decide(np.array([0.9, 0.1])).action == OPEN_RIGHT
    assert policy.decide_batch(np.array([[0.9, 0.1], [0.2, 0.8]])).tolist() == [2, 1]


@pytest.mark.parametrize("name", ["MLS", "AV", "QMDP", "D-MLS", "A-AV"])
def test_beliefs_of_the_wrong_shape_are_refused(name):
    decisor = solved_decisor(name, tiger(), threshold=0.5 if "-" in name else None)
    with pytest.raises(VigiaError, match=r"shape \(3,\), expected \(S,\) with S=2"):
        decisor.decide(np.ones(3) / 3)
    with pytest.raises(VigiaError, match=r"shape \(2,\), expected \(B, S\)"):
        decisor.decide_batch(np.array([0.5, 0.5]))
