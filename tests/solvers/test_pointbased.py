"""The point-based solver: bounds that bracket known optima, on dense and sparse models."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vigia.errors import ConfigError, ModelError, UnknownNameError
from vigia.formats.alpha import read_alpha, write_alpha
from vigia.formats.cassandra import read_pomdp
from vigia.model.pomdp import POMDP
from vigia.solvers import pointbased
from vigia.solvers.pointbased import solve


def exact_bracket(model: POMDP, horizon: int) -> tuple[float, float]:
    """The optimal value of the start belief, bracketed by exhaustive look-ahead.

    An independent check: the full belief tree to ``horizon`` steps (beliefs that coincide are
    merged), ended by the worst and the best constant ``R / (1 - discount)``; the bracket is
    ``discount**horizon * (max R - min R) / (1 - discount)`` wide.
    """
    T = [model.dense_T(a) for a in range(model.num_actions)]
    O = [model.dense_O(a) for a in range(model.num_actions)]
    R, g = model.R, model.discount
    ends = (R.min() / (1 - g), R.max() / (1 - g))
    memo: dict[tuple[int, bytes], tuple[float, float]] = {}

    def value(b: np.ndarray, h: int) -> tuple[float, float]:
        if h == 0:
            return ends
        key = (h, np.round(b, 10).tobytes())
        if key not in memo:
            best = [-np.inf, -np.inf]
            for a in range(len(T)):
                joint = (b @ T[a])[:, None] * O[a]
                p = joint.sum(axis=0)
                q = [float(R[a] @ b)] * 2
                for z in np.flatnonzero(p > 1e-15):
                    ahead = value(joint[:, z] / p[z], h - 1)
                    q = [q[i] + g * p[z] * ahead[i] for i in range(2)]
                best = [max(best[i], q[i]) for i in range(2)]
            memo[key] = (best[0], best[1])
        return memo[key]

    return value(np.asarray(model.start, dtype=np.float64), horizon)


def test_tiger_reaches_the_published_optimum(corpus_dir) -> None:
    found = solve(read_pomdp(corpus_dir / "tiger.95.pomdp"), time_limit=20)
    assert found.converged and found.gap <= 1e-3
    # SARSOP's converged bounds in index.tsv: 19.3711 .. 19.3721.
    assert found.lower <= 19.3721 and found.upper >= 19.3711
    assert found.lower == pytest.approx(19.371, abs=2e-3)


@pytest.mark.parametrize(("name", "horizon"), [("1d", 60), ("tiger.aaai", 60), ("marking", 100)])
def test_bounds_bracket_the_exact_value(corpus_dir, name, horizon) -> None:
    model = read_pomdp(corpus_dir / f"{name}.pomdp")
    low, high = exact_bracket(model, horizon)
    assert high - low < 1e-4
    found = solve(model, time_limit=20, precision=1e-4)
    assert found.converged
    assert found.lower <= high + 1e-9 and found.upper >= low - 1e-9


@pytest.mark.parametrize("solver", sorted(pointbased.SOLVERS))
def test_bounds_stay_ordered_and_the_lower_bound_only_rises(corpus_dir, solver) -> None:
    model = read_pomdp(corpus_dir / "4x3.95.pomdp")
    found = solve(model, solver=solver, time_limit=1.5, rng=np.random.default_rng(1))
    lows = np.array([b.lower for b in found.history])
    highs = np.array([b.upper for b in found.history])
    assert np.all(lows <= highs)
    assert np.all(np.diff(lows) >= -1e-12) and np.all(np.diff(highs) <= 0)
    # SARSOP's converged bounds: 1.8899 .. 1.8909; ours must bracket that interval's value.
    assert found.lower <= 1.8909 and found.upper >= 1.8899


def test_the_written_vectors_give_exactly_the_reported_lower_bound(corpus_dir, tmp_path) -> None:
    model = read_pomdp(corpus_dir / "cheese.95.pomdp")
    found = solve(model, time_limit=5)
    write_alpha(found.alpha, tmp_path / "cheese.alpha")
    assert read_alpha(tmp_path / "cheese.alpha").value(model.start) == found.lower
    assert found.alpha.value(model.start) == found.lower == found.history[-1].lower


def test_dense_and_sparse_transitions_give_the_same_run(corpus_dir, monkeypatch) -> None:
    model = read_pomdp(corpus_dir / "shuttle.95.pomdp")
    runs = []
    for density in (0.0, 1.1):  # never sparse, always sparse
        monkeypatch.setattr(pointbased, "SPARSE_DENSITY", density)
        assert pointbased.Dynamics(model).sparse == (density > 1)
        runs.append(solve(model.with_storage("sparse" if density > 1 else "dense"),
                          time_limit=10))
    assert runs[0].converged and runs[1].converged
    assert runs[0].lower == pytest.approx(runs[1].lower, abs=1e-9)
    assert runs[0].upper == pytest.approx(runs[1].upper, abs=1e-9)
    assert runs[0].lower == pytest.approx(32.889, abs=1.5e-3)  # SARSOP: 32.889 .. 32.890


def test_perseus_samples_its_beliefs_reproducibly_from_the_seed(corpus_dir) -> None:
    model = read_pomdp(corpus_dir / "hallway.pomdp")
    dyn = pointbased.Dynamics(model)
    sets = [pointbased.sample_beliefs(dyn, model.start, np.random.default_rng(5), 300, np.inf)
            for _ in range(2)]
    assert sets[0].shape == (300, model.num_states)
    assert np.array_equal(sets[0], sets[1])
    assert np.allclose(sets[0].sum(axis=1), 1.0)
    # 3 CPU s: in a fresh process loading the compiled kernels counts too (1 s was flaky)
    found = solve(read_pomdp(corpus_dir / "tiger.95.pomdp"), solver="perseus", time_limit=3,
                  rng=np.random.default_rng(5))
    assert 19.3 < found.lower <= 19.3721 <= found.upper


def test_perseus_without_a_generator_draws_from_seed_0(corpus_dir, monkeypatch) -> None:
    states = []

    def spy(dyn, start, rng, count, deadline):
        states.append(rng.bit_generator.state["state"])
        return real(dyn, start, rng, count, deadline)

    real = pointbased.sample_beliefs
    monkeypatch.setattr(pointbased, "sample_beliefs", spy)
    model = read_pomdp(corpus_dir / "tiger.95.pomdp")
    for _ in range(2):
        solve(model, solver="perseus", time_limit=0.2)
    assert states[0] == states[1] == np.random.default_rng(0).bit_generator.state["state"]


def test_an_undiscounted_model_is_refused_with_a_way_out(corpus_dir) -> None:
    model = dataclasses.replace(read_pomdp(corpus_dir / "tiger.95.pomdp"), discount=1.0)
    with pytest.raises(ModelError, match=r"discount 1 .* give the model a discount below 1"):
        solve(model, time_limit=1)


def test_bad_requests_are_refused(corpus_dir) -> None:
    model = read_pomdp(corpus_dir / "tiger.95.pomdp")
    with pytest.raises(UnknownNameError, match="did you mean 'hsvi'"):
        solve(model, solver="hsv")
    with pytest.raises(ConfigError, match="positive"):
        solve(model, time_limit=0)
    with pytest.raises(ConfigError, match="positive"):
        solve(model, precision=-1)


def test_acting_by_the_vectors_earns_what_the_lower_bound_promises(corpus_dir) -> None:
    from vigia.decision.alpha import AlphaVectorPolicy
    from vigia.sim.events import CommonDraws
    from vigia.sim.simulator import Simulator, Start

    model = read_pomdp(corpus_dir / "hallway.pomdp")
    found = solve(model, time_limit=3)
    returns = Simulator(model, horizon=150).run(
        AlphaVectorPolicy(model, found.alpha), Start("start", model.start, model.start),
        CommonDraws(0, 2000))
    assert returns.mean() + 3 * returns.std() / np.sqrt(len(returns)) >= found.lower


def test_the_time_limit_counts_cpu_seconds_of_the_process(corpus_dir) -> None:
    """A run that sleeps between trials (wall time passing, no CPU) goes on to its CPU limit,
    and stops there within a trial."""
    import time

    model = read_pomdp(corpus_dir / "hallway.pomdp")  # far from converged after 1 s
    naps: list[float] = []
    wall, cpu = time.perf_counter(), time.process_time()
    found = solve(model, time_limit=1.0, progress=lambda now: naps.append(time.sleep(0.01)))
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    assert not found.converged
    assert 1.0 <= found.seconds <= cpu <= 1.0 + 0.5
    assert found.history[-1].seconds == pytest.approx(found.seconds, abs=0.05)
    assert wall >= found.seconds + 0.01 * len(naps) - 0.05  # the naps were not counted


def brute_sawtooth(corner, points, values, belief) -> float:
    """The sawtooth at ``belief`` straight from its formula, over every point."""
    with np.errstate(over="ignore"):  # a denormal weight's ratio is inf: never the least
        drops = [(v - corner @ p) * min(belief[s] / p[s] for s in np.flatnonzero(p))
                 for p, v in zip(points, values, strict=True)]
    return float(corner @ belief + min(0.0, *drops))


def test_the_sawtooth_from_new_points_and_a_cached_bound_is_the_full_one() -> None:
    rng = np.random.default_rng(3)
    corner = rng.uniform(5, 10, size=6)
    upper = pointbased.UpperBound(corner)
    points = rng.dirichlet(np.full(6, 0.3), size=40)
    points[0, 0] = 1e-320  # a denormal weight: its inverse would overflow
    points[0] /= points[0].sum()
    values = points @ corner - rng.uniform(0, 3, size=40)
    queries = rng.dirichlet(np.ones(6), size=8) * rng.uniform(0.1, 1.0, size=(8, 1))
    support = np.array([0, 2, 3, 4, 5])  # state 1 left out: the queries' zero there
    queries[:, 1] = 0.0
    for p, v in zip(points[:25], values[:25], strict=True):
        upper.add(p, v)
    cached = upper.values(queries)
    since = upper.next_id
    for p, v in zip(points[25:], values[25:], strict=True):
        upper.add(p, v)
    full = [brute_sawtooth(corner, points, values, q) for q in queries]
    assert np.allclose(upper.values(queries[:, support], support, since=since, bound=cached),
                       full, rtol=0, atol=1e-12)
    assert np.all(np.isfinite(upper.values(queries)))


def test_lower_bound_ids_survive_compaction() -> None:
    lower = pointbased.LowerBound(np.array([0, 1]), np.array([[0.0, 1.0], [1.0, 0.0]]))
    lower.add(2, np.array([2.0, 2.0]))  # dominates both
    lower.add(0, np.array([3.0, -1.0]))
    lower.compact()
    assert len(lower) == 2 and list(lower.rows(np.array([0, 1, 2, 3]))) == [-1, -1, 0, 1]
    value, ids = lower.values(np.array([[1.0, 0.0], [0.0, 1.0]]), since=3)
    assert list(value) == [3.0, -1.0] and list(ids) == [3, 3]
    value, ids = lower.values(np.array([[0.5, 0.5]]), since=4)
    assert value[0] == -np.inf and ids[0] == -1


def test_cached_successor_bounds_match_a_fresh_evaluation(corpus_dir) -> None:
    """After a run, every node of the kept tree, looked at again, has the successor bounds
    that evaluating its belief from scratch on the final bounds gives."""
    model = read_pomdp(corpus_dir / "hallway.pomdp")
    dyn = pointbased.Dynamics(model)
    mdp = pointbased.value_iteration(model)
    run = pointbased._Backups(dyn, pointbased.blind_lower_bound(dyn, 1.0), pointbased.UpperBound(
        pointbased.informed_upper_bound(dyn, mdp.Q + mdp.error_bound, 1.0)))
    search = pointbased._HsviRun()
    for _ in range(15):
        search(run, model.start, np.random.default_rng(0), np.inf, 0.5)
        run.lower.compact()
    nodes, stack = [], [search.root]
    while stack:
        nodes.append(stack.pop())
        stack.extend(nodes[-1].children.values())
    assert len(nodes) > 50
    for node in nodes[::5]:
        run.look(node)
        fresh = run.expand(node.belief)
        live = node.prob > 0
        assert np.allclose(node.low[live], fresh.low[live], rtol=0, atol=1e-12)
        assert np.allclose(node.high[live], fresh.high[live], rtol=0, atol=1e-12)


def test_a_tree_past_its_memory_budget_is_dropped_and_the_bounds_hold(corpus_dir,
                                                                     monkeypatch) -> None:
    monkeypatch.setattr(pointbased, "TREE_BYTES", 2_000)  # a few nodes
    searches: list = []
    real = pointbased.SOLVERS["hsvi"]
    monkeypatch.setitem(pointbased.SOLVERS, "hsvi", lambda: searches.append(real()) or searches[-1])
    model = read_pomdp(corpus_dir / "1d.pomdp")
    low, high = exact_bracket(model, 60)
    found = solve(model, time_limit=20, precision=1e-4)
    assert searches[0].dropped > 0
    assert found.converged and found.lower <= high + 1e-9 and found.upper >= low - 1e-9
