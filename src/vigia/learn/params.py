"""The numbers of a factored model that learning fits, and where each one acts.

Learning keeps a model's structure: its components, actions, rules, conditions and every number
fixed at 0 or 1 (a ``persist``, ``clear 0``, a component an action cannot observe). It fits the
rest: each transition rule's rows (``arise`` / ``clear`` of a binary component, the ``to``
distribution of a reset, a row of a full table), each observation table (BO, ALT) and each
noisy-OR's leak and causes. :class:`Structure` maps the flat model's states back to the rule that
governs each component under each action, which is what turns the expected counts of
forward-backward into counts per number (:meth:`Structure.counts`), and the counts into a new
model (:meth:`Structure.maximize`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from vigia.model.factored import FactoredModel, NoisyOr, ObservationRule, TransitionRule

#: A number with fewer expected observations than this is undetermined: it stays at the prior.
DETERMINED = 1.0


@dataclass(frozen=True)
class Number:
    """One fitted number: its place in the model, its value and how much data informed it.

    ``events`` is the expected count of the outcome the number is the probability of (steps in
    which the component arose, the monitor fired because of this cause, ...); ``trials`` the
    expected count of steps in which it could have happened.
    """

    #: As :mod:`vigia.formats.numbers` names it in the file: ``transition NNP FP arise``.
    name: str
    #: The word for it within its rule: ``arise``, ``leak``, a cause, ``fires``, ``to 2``.
    part: str
    kind: str  # "transition" | "observation"
    rule: int  # index into the model's transitions or observations
    prior: float
    value: float
    events: float
    trials: float

    @property
    def determined(self) -> bool:
        return bool(_determined(self.trials))

    def as_json(self) -> dict[str, object]:
        return {"name": self.name, "prior": self.prior, "value": self.value,
                "events": round(self.events, 6), "trials": round(self.trials, 6),
                "determined": self.determined}


@dataclass
class Counts:
    """Expected counts per rule: a table's entries, a noisy-OR's (events, trials) per term."""

    transitions: list[np.ndarray]
    tables: list[np.ndarray | None]  # observation table rules (None for noisy-OR rules)
    noisy: list[np.ndarray | None]  # (1 + causes, 2): leak then causes; (events, trials)


def _free(p: np.ndarray) -> bool:
    """A distribution with room to move: two or more entries neither 0 nor fixed."""
    return int(np.count_nonzero(p)) >= 2


def _head(kind: str, rule: TransitionRule | ObservationRule) -> str:
    """A rule's statement head as :mod:`vigia.formats.numbers` names it (``transition RT FP
    given PP``), so that a fitted number and a swept one share their name."""
    names = "*" if rule.actions is None else " ".join(rule.actions)
    given = f" given {' '.join(map(str, rule.given))}" if rule.given else ""
    return f"{kind} {rule.component} {names}{given}"


class Structure:
    """The fixed structure of ``model``: which rule governs what, under which action."""

    def __init__(self, model: FactoredModel) -> None:
        self.model = model
        S, A = model.num_states, len(model.actions)
        values = model.state_values
        obs_values = model.observation_values
        n, m = len(model.components), len(model.observation_components)
        #: trule[a, k, s]: the transition rule moving component k from s under action a (-1:
        #: persistence); orule[a, j, s']: the observation rule of component j (-1: unobservable).
        self.trule = np.full((A, n, S), -1, dtype=np.int64)
        self.orule = np.full((A, m, S), -1, dtype=np.int64)
        for a, action in enumerate(model.actions):
            for i, rule in enumerate(model.transitions):
                if rule.actions is None or action in rule.actions:
                    k = model._component(rule.component)[0]
                    self.trule[a, k, model.holds(rule.given)] = i
            observable = model.observable.get(action, ())
            for i, rule in enumerate(model.observations):
                if rule.component in observable and (rule.actions is None
                                                     or action in rule.actions):
                    j = [c.name for c in model.observation_components].index(rule.component)
                    self.orule[a, j, model.holds(rule.given)] = i
        self.component_of = [model._component(r.component)[0] for r in model.transitions]
        obs_names = [c.name for c in model.observation_components]
        self.obs_component_of = [obs_names.index(r.component) for r in model.observations]
        #: One-hot (S, K) of each state component's value; (Z, K) of each observation's.
        self.state_onehot = [np.eye(len(c.values))[values[:, k]]
                             for k, c in enumerate(model.components)]
        self.obs_onehot = [np.eye(len(c.values))[obs_values[:, j]]
                           for j, c in enumerate(model.observation_components)]
        self.values = values
        #: (S,) bool per noisy-OR rule and cause: where the cause holds.
        self.cause_mask: dict[int, np.ndarray] = {
            i: np.array([model.holds((cause,)) for cause, _ in r.law.causes]).reshape(-1, S)
            for i, r in enumerate(model.observations) if isinstance(r.law, NoisyOr)}

    # -- E-step: expected counts per rule ----------------------------------------------------

    def counts(self, model: FactoredModel, xi: np.ndarray, gz: np.ndarray) -> Counts:
        """Counts per rule of ``model`` (this structure's, with current numbers) from the
        expected transitions ``xi[a, s, s']`` and the expected (next state, observation)
        ``gz[a, s', z]`` summed over the data."""
        transitions = [np.zeros_like(r.table) for r in model.transitions]
        tables: list[np.ndarray | None] = [None if isinstance(r.law, NoisyOr)
                                           else np.zeros_like(r.law) for r in model.observations]
        noisy: list[np.ndarray | None] = [np.zeros((1 + len(r.law.causes), 2))
                                          if isinstance(r.law, NoisyOr) else None
                                          for r in model.observations]
        for a in range(len(model.actions)):
            for k, onehot in enumerate(self.state_onehot):
                rules = self.trule[a, k]
                if not np.any(rules >= 0):
                    continue
                moved = xi[a] @ onehot  # (S, K): P(s, next value of k)
                for i in np.unique(rules[rules >= 0]):
                    rows = rules == i
                    table = transitions[i]
                    if table.ndim == 1:
                        table += moved[rows].sum(axis=0)
                    else:
                        np.add.at(table, self.values[rows, k], moved[rows])
            for j, onehot in enumerate(self.obs_onehot):
                rules = self.orule[a, j]
                if not np.any(rules >= 0):
                    continue
                seen = gz[a] @ onehot  # (S, K): P(s', value of z_j)
                for i in np.unique(rules[rules >= 0]):
                    rows = rules == i
                    law = model.observations[i].law
                    if isinstance(law, NoisyOr):
                        self._noisy_counts(noisy[i], law, self.cause_mask[i], rows, seen)
                    else:
                        tables[i] += seen[rows].sum(axis=0)  # type: ignore[operator]
        return Counts(transitions, tables, noisy)

    @staticmethod
    def _noisy_counts(out: np.ndarray | None, law: NoisyOr, causes: np.ndarray, rows: np.ndarray,
                      seen: np.ndarray) -> None:
        """Noisy-OR's E-step: a firing is credited to the leak and each active cause ``c`` with
        ``P(c fired | fired) = p_c / P(fired)``; a silence tells each active term it did not."""
        assert out is not None
        p = np.array([c for _, c in law.causes])
        active = causes[:, rows]  # (C, R)
        quiet = (1.0 - law.leak) * np.prod(np.where(active, 1.0 - p[:, None], 1.0), axis=0)
        fire = 1.0 - quiet
        quiet_n, fired_n = seen[rows, 0], seen[rows, 1]
        credit = np.divide(fired_n, fire, out=np.zeros_like(fire), where=fire > 0)
        out[0] += (law.leak * credit.sum(), (quiet_n + fired_n).sum())
        out[1:, 0] += p * (active @ credit)
        out[1:, 1] += active @ (quiet_n + fired_n)

    # -- M-step: the most probable numbers given the counts and the prior ---------------------

    def maximize(self, model: FactoredModel, counts: Counts, prior: FactoredModel,
                 strength: float) -> FactoredModel:
        """The numbers maximizing the expected log-likelihood plus the log prior, where the
        prior's numbers are Dirichlet / Beta pseudo-counts of total ``strength`` per
        distribution (its mode is ``(counts + strength * prior) / (total + strength)``)."""
        transitions = []
        for rule, old, c in zip(prior.transitions, model.transitions, counts.transitions,
                                strict=True):
            table = _map_rows(rule.table, c, strength, old.table)
            transitions.append(dataclasses.replace(old, table=table))
        observations = []
        for i, (rule, old) in enumerate(zip(prior.observations, model.observations,
                                            strict=True)):
            law: np.ndarray | NoisyOr
            if isinstance(rule.law, NoisyOr):
                c = counts.noisy[i]
                assert c is not None and isinstance(old.law, NoisyOr)
                p0 = np.array([rule.law.leak, *[p for _, p in rule.law.causes]])
                now = np.array([old.law.leak, *[p for _, p in old.law.causes]])
                new = np.array([_map_rows(np.array([1 - q, q]), np.array([t - e, e]), strength,
                                          np.array([1 - v, v]))[1]
                                for q, (e, t), v in zip(p0, c, now, strict=True)])
                law = NoisyOr(float(new[0]), tuple(
                    (cause, float(q)) for (cause, _), q in zip(rule.law.causes, new[1:],
                                                               strict=True)))
            else:
                table = counts.tables[i]
                assert table is not None and isinstance(old.law, np.ndarray)
                law = _map_rows(rule.law, table, strength, old.law)
            observations.append(dataclasses.replace(old, law=law))
        return dataclasses.replace(model, transitions=tuple(transitions),
                                   observations=tuple(observations), _cache={})

    def log_prior(self, model: FactoredModel, prior: FactoredModel, strength: float) -> float:
        """``log p(numbers)`` up to a constant: ``sum strength * prior * log(number)``."""
        total = 0.0
        for rule, now in zip(prior.transitions, model.transitions, strict=True):
            total += _log_dirichlet(rule.table, now.table, strength)
        for rule, now in zip(prior.observations, model.observations, strict=True):
            if isinstance(rule.law, NoisyOr):
                assert isinstance(now.law, NoisyOr)
                for q, v in zip([rule.law.leak, *[p for _, p in rule.law.causes]],
                                [now.law.leak, *[p for _, p in now.law.causes]], strict=True):
                    total += _log_dirichlet(np.array([1 - q, q]), np.array([1 - v, v]),
                                            strength)
            else:
                total += _log_dirichlet(rule.law, now.law, strength)  # type: ignore[arg-type]
        return total

    # -- the numbers, named -------------------------------------------------------------------

    def numbers(self, model: FactoredModel, prior: FactoredModel, counts: Counts) -> list[Number]:
        """Every free number of ``model`` with its prior and expected counts, in file order."""
        out: list[Number] = []
        for i, (rule, p0, c) in enumerate(zip(model.transitions, prior.transitions,
                                              counts.transitions, strict=True)):
            head = _head("transition", rule)
            comp = model.components[self.component_of[i]]
            rows = [(None, p0.table, rule.table, c)] if rule.table.ndim == 1 else \
                [(v, p0.table[v], rule.table[v], c[v]) for v in range(len(rule.table))]
            for v, prow, row, crow in rows:
                if not _free(prow):
                    continue
                total = float(crow.sum())
                for w in range(len(row)):
                    if prow[w] == 0 or (comp.is_binary and w == (0 if v is None else v)):
                        continue  # a structural zero; a binary row's other entry is 1 - this
                    if comp.is_binary and v is not None:
                        part = "arise" if v == 0 else "clear"
                    elif v is None:
                        part = f"to {w + 1}"
                    else:
                        part = str(v * len(row) + w + 1)
                    out.append(Number(f"{head} {part}", part, "transition", i,
                                      float(prow[w]), float(row[w]), float(crow[w]), total))
        for i, (rule, p0) in enumerate(zip(model.observations, prior.observations, strict=True)):
            head = _head("observation", rule)
            if isinstance(rule.law, NoisyOr):
                assert isinstance(p0.law, NoisyOr)
                c = counts.noisy[i]
                assert c is not None
                terms = [("leak", p0.law.leak, rule.law.leak),
                         *[(str(cause), q, v) for (cause, q), (_, v) in
                           zip(p0.law.causes, rule.law.causes, strict=True)]]
                for (part, q, v), (e, t) in zip(terms, c, strict=True):
                    if 0.0 < q < 1.0:
                        out.append(Number(f"{head} {part}", part, "observation", i,
                                          float(q), float(v), float(e), float(t)))
            else:
                c = counts.tables[i]
                assert c is not None and isinstance(p0.law, np.ndarray)
                if not _free(p0.law):
                    continue
                comp = model.observation_components[self.obs_component_of[i]]
                fired = range(1, len(rule.law)) if comp.is_binary else range(len(rule.law))
                for w in fired:
                    if p0.law[w] > 0:
                        part = "" if comp.is_binary else str(w + 1)
                        out.append(Number(f"{head} {part}".rstrip(), part or "fires",
                                          "observation", i,
                                          float(p0.law[w]), float(rule.law[w]),  # type: ignore[index]
                                          float(c[w]), float(c.sum())))
        return out

    def reset_undetermined(self, model: FactoredModel, prior: FactoredModel,
                           counts: Counts) -> FactoredModel:
        """``model`` with every distribution that fewer than :data:`DETERMINED` expected
        steps informed put back to the prior's numbers."""
        def pick(p0: np.ndarray, now: np.ndarray, trials: np.ndarray) -> np.ndarray:
            return np.where(_determined(trials)[..., None], now, p0) if now.ndim == 2 else \
                (now if _determined(float(trials)) else p0)

        transitions = tuple(
            dataclasses.replace(r, table=pick(p.table, r.table, c.sum(axis=-1)))
            for r, p, c in zip(model.transitions, prior.transitions, counts.transitions,
                               strict=True))
        observations = []
        for i, (r, p) in enumerate(zip(model.observations, prior.observations, strict=True)):
            if isinstance(r.law, NoisyOr):
                assert isinstance(p.law, NoisyOr)
                c = counts.noisy[i]
                assert c is not None
                keep = _determined(c[:, 1])
                leak = r.law.leak if keep[0] else p.law.leak
                causes = tuple((cause, v if k else q) for (cause, v), (_, q), k in
                               zip(r.law.causes, p.law.causes, keep[1:], strict=True))
                observations.append(dataclasses.replace(r, law=NoisyOr(leak, causes)))
            else:
                c = counts.tables[i]
                assert c is not None
                observations.append(dataclasses.replace(
                    r, law=pick(p.law, r.law, np.array(c.sum()))))  # type: ignore[arg-type]
        return dataclasses.replace(model, transitions=transitions,
                                   observations=tuple(observations), _cache={})


def _determined(trials: float | np.ndarray) -> np.ndarray | bool:
    return np.asarray(trials) >= DETERMINED * (1 - 1e-9)


def _map_rows(prior: np.ndarray, counts: np.ndarray, strength: float,
              current: np.ndarray) -> np.ndarray:
    """Row-wise Dirichlet mode: ``(counts + strength * prior) / (total + strength)``; a row
    with neither counts nor prior weight keeps ``current``; structural zeros stay 0."""
    counts = np.where(prior > 0, counts, 0.0)
    weight = counts + strength * prior
    total = weight.sum(axis=-1, keepdims=True)
    out = np.divide(weight, total, out=np.array(current, dtype=np.float64), where=total > 0)
    out /= out.sum(axis=-1, keepdims=True)
    if out.shape[-1] == 2:  # binary: one number per row, the other exactly 1 minus it
        rows = out.reshape(-1, 2)
        for r, row in enumerate(rows):
            keep = 1 - r % 2 if out.ndim == 2 else 1  # arise (row 0), clear (row 1); P(true)
            row[1 - keep] = 1.0 - row[keep]
    return out


def _log_dirichlet(prior: np.ndarray, value: np.ndarray, strength: float) -> float:
    positive = prior > 0
    return float(strength * np.sum(prior[positive] * np.log(np.maximum(value[positive],
                                                                       1e-300))))


def named_numbers(model: FactoredModel) -> dict[str, float]:
    """Every free number of ``model`` by name (as :meth:`Structure.numbers` names them)."""
    A, S, Z = len(model.actions), model.num_states, model.num_observations
    structure = Structure(model)
    counts = structure.counts(model, np.zeros((A, S, S)), np.zeros((A, S, Z)))
    return {n.name: n.value for n in structure.numbers(model, model, counts)}


def perturbed(model: FactoredModel, rng: np.random.Generator, low: float = 0.5,
              high: float = 2.0) -> FactoredModel:
    """``model`` with the odds ``p / (1 - p)`` of every free number scaled by a factor drawn
    log-uniformly from ``[low, high]`` (so numbers near 1 stay probabilities); what learning's
    recovery is tested against. A binary row keeps its other entry at 1 minus the number."""
    def scale(p: float) -> float:
        f = float(np.exp(rng.uniform(np.log(low), np.log(high))))
        return f * p / (1.0 - p + f * p) if 0.0 < p < 1.0 else p

    def scale_row(row: np.ndarray, keep: int) -> np.ndarray:
        if not _free(row):
            return row
        out = row.copy()
        out[keep] = scale(float(row[keep]))
        out[1 - keep] = 1.0 - out[keep]
        return out

    transitions = []
    for r in model.transitions:
        table = r.table
        if table.shape == (2, 2):
            table = np.array([scale_row(table[0], 1), scale_row(table[1], 0)])
        elif table.shape == (2,):
            table = scale_row(table, 1)
        transitions.append(dataclasses.replace(r, table=table))
    observations = []
    for r in model.observations:
        law: np.ndarray | NoisyOr
        if isinstance(r.law, NoisyOr):
            law = NoisyOr(scale(r.law.leak), tuple((c, scale(p)) for c, p in r.law.causes))
        else:
            law = scale_row(r.law, 1) if r.law.shape == (2,) else r.law
        observations.append(dataclasses.replace(r, law=law))
    return dataclasses.replace(model, transitions=tuple(transitions),
                               observations=tuple(observations),
                               source=f"{model.source} perturbed", _cache={})
