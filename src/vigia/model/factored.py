"""The factored model: named components and per-component laws, compiled exactly to a flat POMDP.

This is the paper's extension of Cassandra's format (section 4.2) as a data structure. The state is
a tuple of *components* (binary, or multi-valued with the first value nominal); an action moves
each component independently of the others given the start state (persistence by default, rules
where an action changes it, conditions where a component depends on others, e.g. reactive problems
on perception problems). Observation *components* are independent given the action and the next
state (eq. 4); one an action cannot observe is absent with probability 1 (eq. 5). Rewards add up
over the rules that match an ``(a, s, s')``. :meth:`FactoredModel.compile` builds the flat
``T``, ``O`` and reward entries exactly; :mod:`vigia.formats.factored` reads and writes the text.

Joint names: a state is the labels of its non-nominal components joined by ``_`` in declaration
order (``nominal`` when there is none), e.g. ``RT_PP``; an observation likewise (``none``). A
binary component's label is its name; a multi-valued one's is ``NAME-VALUE``. Joint indices are
mixed-radix with the first component least significant, so index 0 is ``nominal`` / ``none``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from vigia.errors import MemoryBudgetError, ModelError, UnknownNameError
from vigia.model.pomdp import (
    POMDP,
    ROW_TOLERANCE,
    WILDCARD,
    Parts,
    RewardRules,
    choose_storage,
    default_memory_budget,
)

#: The values of a binary component: absent (nominal) and present.
BINARY = ("false", "true")
#: The joint names of the all-nominal state and of the empty observation.
NOMINAL, NONE = "nominal", "none"
#: The start belief forms besides a product of marginals.
START_FORMS = ("nominal", "uniform")


@dataclass(frozen=True)
class Component:
    """A state or observation component; its first value is the nominal (absent) one."""

    name: str
    values: tuple[str, ...] = BINARY

    @property
    def is_binary(self) -> bool:
        return self.values == BINARY

    def label(self, value: int) -> str | None:
        """The part this component adds to a joint name at ``value``; ``None`` when nominal."""
        if value == 0:
            return None
        return self.name if self.is_binary else f"{self.name}-{self.values[value]}"

    def value_index(self, value: str) -> int:
        try:
            return self.values.index(value)
        except ValueError:
            raise UnknownNameError(f"value of {self.name}", value, self.values) from None


@dataclass(frozen=True)
class Literal:
    """A test on one component: ``C`` (binary ``C`` true), ``!C``, ``C=v``, ``C!=v``.

    ``component=None`` is ``nominal``: every component at its first value (``!nominal`` negated).
    """

    component: str | None
    value: str = "true"
    negated: bool = False

    def __str__(self) -> str:
        bang = "!" if self.negated else ""
        if self.component is None:
            return f"{bang}{NOMINAL}"
        if self.value == "true":
            return f"{bang}{self.component}"
        return f"{self.component}{'!=' if self.negated else '='}{self.value}"


@dataclass(frozen=True)
class AnyOf:
    """A disjunction of literals, written ``NNP|HP|RT``: holds where any of them holds."""

    literals: tuple[Literal, ...]

    def __str__(self) -> str:
        return "|".join(map(str, self.literals))


Test = Literal | AnyOf
Condition = tuple[Test, ...]  # a conjunction; () is always true


@dataclass(frozen=True, eq=False)
class TransitionRule:
    """``P(C' | C, a)`` for ``a`` in ``actions`` (``None``: every action) where ``given`` holds in
    the start state.

    ``table`` is ``(K, K)`` (row: the value before, column: after) or ``(K,)``: the next value's
    distribution whatever the value before (a reset, e.g. the next task after give-up).
    """

    component: str
    actions: tuple[str, ...] | None
    table: np.ndarray
    given: Condition = ()


@dataclass(frozen=True, eq=False)
class NoisyOr:
    """A binary observation component that fires for any of several causes, or by a leak.

    ``P(fire | s') = 1 - (1 - leak) * prod(1 - p for cause, p in causes if cause holds in s')``.
    """

    leak: float
    causes: tuple[tuple[Test, float], ...]


@dataclass(frozen=True, eq=False)
class ObservationRule:
    """``P(Z_j | a, s')`` for ``a`` in ``actions`` (``None``: every action observing ``Z_j``) where
    ``given`` holds in the next state: a ``(K,)`` table or a noisy-OR."""

    component: str
    actions: tuple[str, ...] | None
    law: np.ndarray | NoisyOr
    given: Condition = ()


@dataclass(frozen=True)
class RewardRule:
    """A reward added to every ``(a, s, s')`` with ``a`` in ``actions`` (``None``: every action),
    ``start`` holding in ``s`` and ``end`` in ``s'``."""

    actions: tuple[str, ...] | None
    value: float
    start: Condition = ()
    end: Condition = ()


Start = str | Mapping[str, Sequence[float]]


@dataclass(frozen=True, eq=False)
class FactoredModel:
    """A factored POMDP; validated on construction, compiled exactly by :meth:`compile`.

    Rules of one kind for the same component are tried in order and the last matching one wins
    (as in Cassandra's files); rewards instead add up. ``observable[a]`` lists the observation
    components action ``a`` can observe (Table 4); ``start`` is ``"nominal"``, ``"uniform"`` or
    a mapping of components to marginals (``P(true)`` for a binary one, else one per value;
    components left out are nominal).
    """

    components: tuple[Component, ...]
    observation_components: tuple[Component, ...]
    actions: tuple[str, ...]
    observable: Mapping[str, tuple[str, ...]]
    discount: float
    transitions: tuple[TransitionRule, ...] = ()
    observations: tuple[ObservationRule, ...] = ()
    rewards: tuple[RewardRule, ...] = ()
    start: Start = "nominal"
    source: str = "<factored>"
    _cache: dict[str, object] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        problems = _problems(self)
        if problems:
            raise ModelError(f"{self.source}: invalid factored model:\n  " + "\n  ".join(problems))

    # -- sizes and names ---------------------------------------------------------------------

    @property
    def num_states(self) -> int:
        return math.prod(len(c.values) for c in self.components)  # np.prod overflows at 2^63

    @property
    def num_observations(self) -> int:
        return math.prod(len(c.values) for c in self.observation_components)

    def flat_numbers(self) -> int:
        """How many numbers the flat model's ``T`` and ``O`` hold: ``S*A*S + S*A*Z``."""
        S, A, Z = self.num_states, len(self.actions), self.num_observations
        return S * A * S + S * A * Z

    def stated_numbers(self) -> int:
        """How many numbers the rules state (tables, noisy-OR terms, rewards, start, discount).

        A rule counts its whole table: ``persist`` or ``arise p`` on a binary component counts
        4, so this is an upper bound on the numbers the file writes.
        """
        count = 1  # the discount
        count += sum(r.table.size for r in self.transitions)
        count += sum(
            1 + len(r.law.causes) if isinstance(r.law, NoisyOr) else r.law.size
            for r in self.observations
        )
        count += len(self.rewards)
        if isinstance(self.start, Mapping):
            count += sum(len(v) for v in self.start.values())
        return count

    @cached_property
    def state_values(self) -> np.ndarray:
        """``(S, n)``: the value of each component in each joint state."""
        return _mixed_radix(self.components)

    @cached_property
    def observation_values(self) -> np.ndarray:
        """``(Z, m)``: the value of each observation component in each joint observation."""
        return _mixed_radix(self.observation_components)

    def state_names(self) -> tuple[str, ...]:
        return _joint_names(self.components, self.state_values, NOMINAL)

    def observation_names(self) -> tuple[str, ...]:
        return _joint_names(self.observation_components, self.observation_values, NONE)

    def holds(self, condition: Condition) -> np.ndarray:
        """``(S,)`` bool: the joint states where every test of ``condition`` holds."""
        mask = np.ones(self.num_states, dtype=bool)
        for test in condition:
            if isinstance(test, AnyOf):
                mask &= np.logical_or.reduce([self._literal(lit) for lit in test.literals])
            else:
                mask &= self._literal(test)
        return mask

    def _literal(self, lit: Literal) -> np.ndarray:
        values = self.state_values
        if lit.component is None:
            hit = ~values.any(axis=1)
        else:
            k, comp = self._component(lit.component)
            hit = values[:, k] == comp.value_index(lit.value)
        return ~hit if lit.negated else hit

    def _component(self, name: str) -> tuple[int, Component]:
        for k, comp in enumerate(self.components):
            if comp.name == name:
                return k, comp
        raise UnknownNameError("state component", name, [c.name for c in self.components])

    # -- compilation -------------------------------------------------------------------------

    def component_transitions(self, action: str, k: int) -> np.ndarray:
        """``(S, K)``: ``P(component k' = v | s, action)`` for every start state ``s``."""
        comp, values = self.components[k], self.state_values
        P = np.zeros((self.num_states, len(comp.values)))
        P[np.arange(self.num_states), values[:, k]] = 1.0  # persistence
        for rule in self.transitions:
            if rule.component != comp.name or not _applies(rule.actions, action):
                continue
            rows = self.holds(rule.given)
            P[rows] = rule.table[values[rows, k]] if rule.table.ndim == 2 else rule.table
        return P

    def component_observations(self, action: str, j: int) -> np.ndarray:
        """``(S, K)``: ``P(observation component j = v | action, s')`` for every next state."""
        comp = self.observation_components[j]
        Q = np.full((self.num_states, len(comp.values)), np.nan)
        if comp.name not in self.observable.get(action, ()):
            Q[:] = 0.0
            Q[:, 0] = 1.0  # eq. 5: absent with probability 1
            return Q
        for rule in self.observations:
            if rule.component != comp.name or not _applies(rule.actions, action):
                continue
            rows = self.holds(rule.given)
            if isinstance(rule.law, NoisyOr):
                quiet = np.full(self.num_states, 1.0 - rule.law.leak)
                for cause, p in rule.law.causes:
                    quiet[self.holds((cause,))] *= 1.0 - p
                Q[rows, 1] = 1.0 - quiet[rows]
                Q[rows, 0] = quiet[rows]
            else:
                Q[rows] = rule.law
        unset = np.flatnonzero(np.isnan(Q[:, 0]))
        if unset.size:
            raise ModelError(
                f"{self.source}: {comp.name} is observable under {action} but no observation rule"
                f" covers the next state {self.state_names()[unset[0]]!r} ({unset.size} states);"
                f" add a rule 'observation: {comp.name} : {action} : ...' without a condition"
            )
        return Q

    def reward_table(self, action: str) -> np.ndarray:
        """``(S, S)``: the summed reward of the rules matching ``(action, s, s')``."""
        R = np.zeros((self.num_states, self.num_states))
        for rule in self.rewards:
            if _applies(rule.actions, action):
                R += rule.value * np.outer(self.holds(rule.start), self.holds(rule.end))
        return R

    def start_belief(self) -> np.ndarray:
        S = self.num_states
        if self.start == "uniform":
            return np.full(S, 1.0 / S)
        if self.start == "nominal":
            belief = np.zeros(S)
            belief[0] = 1.0
            return belief
        marginals = []
        for comp in self.components:
            given = self.start.get(comp.name)  # type: ignore[union-attr]
            if given is None:
                given = [1.0] + [0.0] * (len(comp.values) - 1)
            elif comp.is_binary and len(given) == 1:
                given = [1.0 - given[0], given[0]]
            marginals.append(np.asarray(given, dtype=np.float64)[None, :])
        return _product(marginals, 1)[0]

    def compile(self, *, memory_budget: int | None = None) -> POMDP:
        """The flat POMDP, exactly: ``T[a][s,s'] = prod_k P_k``, ``O[a][s',z] = prod_j Q_j``.

        Compiled once and cached. Raises :class:`MemoryBudgetError` before allocating when the
        dense ``T`` and ``O`` would exceed ``memory_budget`` bytes (default: half the memory).
        """
        cached = self._cache.get("pomdp")
        if cached is not None:
            return cached  # type: ignore[return-value]
        n, m = len(self.components), len(self.observation_components)
        S, Z = self.num_states, self.num_observations
        needed = 8 * len(self.actions) * S * (S + Z)
        budget = default_memory_budget() if memory_budget is None else memory_budget
        if needed > budget:
            raise MemoryBudgetError(
                f"{self.source}: {S} joint states x {len(self.actions)} actions x {Z} "
                f"observations need {needed / 2**30:.3g} GiB as dense T and O, over the budget "
                f"of {budget / 2**30:.3g} GiB; merge or drop components")
        T = tuple(
            choose_storage(_product([self.component_transitions(a, k) for k in range(n)], S))
            for a in self.actions
        )
        O = tuple(
            choose_storage(_product([self.component_observations(a, j) for j in range(m)], S))
            for a in self.actions
        )
        model = POMDP(
            states=self.state_names(),
            actions=self.actions,
            observations=self.observation_names(),
            discount=self.discount,
            start=self.start_belief(),
            T=T,
            O=O,
            rewards=_reward_rules([self.reward_table(a) for a in self.actions]),
            source=self.source,
            parts=Parts(_labels(self.components), _joint_parts(self.components,
                                                                 self.state_values),
                        _labels(self.observation_components),
                        _joint_parts(self.observation_components, self.observation_values)),
        )
        self._cache["pomdp"] = model
        return model


def _applies(actions: tuple[str, ...] | None, action: str) -> bool:
    return actions is None or action in actions


def _mixed_radix(components: Sequence[Component]) -> np.ndarray:
    sizes = [len(c.values) for c in components]
    index = np.arange(int(np.prod(sizes)))
    strides = np.cumprod([1, *sizes[:-1]])
    return (index[:, None] // strides[None, :]) % np.asarray(sizes)[None, :]


def _joint_names(
    components: Sequence[Component], values: np.ndarray, empty: str
) -> tuple[str, ...]:
    names = []
    for row in values:
        parts = [c.label(int(v)) for c, v in zip(components, row, strict=True)]
        names.append("_".join(p for p in parts if p) or empty)
    return tuple(names)


def _labels(components: Sequence[Component]) -> tuple[str, ...]:
    """Every non-nominal label of ``components``, in declaration order."""
    return tuple(label for c in components for v in range(1, len(c.values))
                 if (label := c.label(v)) is not None)


def _joint_parts(components: Sequence[Component], values: np.ndarray
                 ) -> tuple[frozenset[str], ...]:
    """The labels true in each joint row of ``values``."""
    return tuple(frozenset(p for c, v in zip(components, row, strict=True)
                           if (p := c.label(int(v))) is not None) for row in values)


def _product(factors: Sequence[np.ndarray], rows: int) -> np.ndarray:
    """Row-wise outer product of ``(rows, K_k)`` factors, the first one least significant."""
    out = np.ones((rows, 1))
    for f in reversed(factors):
        out = (out[:, :, None] * f[:, None, :]).reshape(out.shape[0], -1)
    return out


def _reward_rules(tables: Sequence[np.ndarray]) -> RewardRules:
    """Cassandra entries (last one wins) that give exactly ``tables[a][s, s']``, compactly.

    Per action: the most common value for every state; per start state where its own most common
    value differs, an entry for that state; then an entry for each ``(s, s')`` that differs still.
    """
    rows: list[tuple[int, int, int, int, float]] = []
    for a, R in enumerate(tables):
        values = np.unique(R)  # sorted: ties of the mode go to the smallest value
        counts = np.stack([np.equal(R, v).sum(axis=1) for v in values], axis=1)  # (S, values)
        common = float(values[np.argmax(counts.sum(axis=0))])
        bases = values[np.argmax(counts, axis=1)]
        if common != 0.0:
            rows.append((a, WILDCARD, WILDCARD, WILDCARD, common))
        for s, (row, base) in enumerate(zip(R, bases, strict=True)):
            if base != common:
                rows.append((a, s, WILDCARD, WILDCARD, float(base)))
            for s2 in np.flatnonzero(row != base):
                rows.append((a, s, int(s2), WILDCARD, float(row[s2])))
    return RewardRules.from_rows(rows)


def distribution_problem(p: np.ndarray) -> str | None:
    """What makes ``p`` (one distribution, or rows of them) no distribution; ``None`` if it is."""
    if not np.all(np.isfinite(p)) or p.min() < 0 or p.max() > 1:
        return f"probabilities must lie in [0, 1], found {p.tolist()}"
    if np.any(np.abs(p.sum(axis=-1) - 1.0) > ROW_TOLERANCE):
        return f"each row must sum to 1, found sums {np.round(p.sum(axis=-1), 9).tolist()}"
    return None


def _problems(model: FactoredModel) -> list[str]:
    """Every way ``model`` is malformed, as readable lines."""
    found: list[str] = []
    comps = {c.name: c for c in model.components}
    obs = {c.name: c for c in model.observation_components}
    for kind, group in (("state component", model.components),
                        ("observation component", model.observation_components),
                        ("action", [Component(a) for a in model.actions])):
        names = [c.name for c in group]
        for name in sorted({n for n in names if names.count(n) > 1}):
            found.append(f"{kind} {name!r} is declared twice")
        for c in group:
            if "_" in c.name or c.name in (NOMINAL, NONE):
                found.append(f"{kind} {c.name!r}: names may not contain '_' (it joins names) "
                             f"nor be {NOMINAL!r} or {NONE!r}")
            if len(c.values) < 2 or len(set(c.values)) != len(c.values):
                found.append(f"{kind} {c.name!r} needs two or more distinct values")
    if not model.components or not model.actions:
        found.append("the model declares no state component or no action")
    if not 0.0 <= model.discount <= 1.0:
        found.append(f"discount {model.discount} is outside [0, 1]")

    def check_actions(actions: Sequence[str] | None, where: str) -> None:
        for action in actions or ():
            if action not in model.actions:
                found.append(f"{where}: {UnknownNameError('action', action, model.actions)}")

    def check_condition(condition: Condition, where: str) -> None:
        literals = [lit for test in condition for lit in
                    (test.literals if isinstance(test, AnyOf) else (test,))]
        for lit in literals:
            if lit.component is None:
                continue
            comp = comps.get(lit.component)
            if comp is None:
                unknown = UnknownNameError("state component", lit.component, comps)
                found.append(f"{where}: {unknown}")
            elif lit.value not in comp.values:
                found.append(f"{where}: {lit.component} has no value {lit.value!r} "
                             f"(values: {' '.join(comp.values)})")

    def check_distribution(p: np.ndarray, where: str) -> None:
        problem = distribution_problem(p)
        if problem:
            found.append(f"{where}: {problem}")

    for action, names in model.observable.items():
        check_actions([action], f"observable under {action}")
        for name in names:
            if name not in obs:
                found.append(f"observable under {action}: "
                             f"{UnknownNameError('observation component', name, obs)}")
    def check_rule(rule: TransitionRule | ObservationRule, where: str,
                   declared: dict[str, Component], kind: str) -> Component | None:
        check_actions(rule.actions, where)
        check_condition(rule.given, where)
        comp = declared.get(rule.component)
        if comp is None:
            found.append(f"{where}: {UnknownNameError(kind, rule.component, declared)}")
        return comp

    for i, rule in enumerate(model.transitions, 1):
        where = f"transition rule {i} ({rule.component})"
        comp = check_rule(rule, where, comps, "state component")
        if comp is None:
            continue
        K = len(comp.values)
        if rule.table.shape not in ((K,), (K, K)):
            found.append(f"{where}: needs {K} or {K}x{K} numbers, found shape {rule.table.shape}")
        else:
            check_distribution(rule.table, where)
    for i, rule in enumerate(model.observations, 1):
        where = f"observation rule {i} ({rule.component})"
        comp = check_rule(rule, where, obs, "observation component")
        if comp is None:
            continue
        for action in rule.actions or ():
            if comp.name not in model.observable.get(action, ()):
                found.append(f"{where}: {comp.name} is not observable under {action}; list it "
                             f"in the observable components of {action} or drop the rule")
        if isinstance(rule.law, NoisyOr):
            if not comp.is_binary:
                found.append(f"{where}: noisy-OR needs a binary component")
            check_condition(tuple(c for c, _ in rule.law.causes), where)
            check_distribution(np.array([rule.law.leak, 1 - rule.law.leak]), where)
            for cause, p in rule.law.causes:
                check_distribution(np.array([p, 1 - p]), f"{where}, cause {cause}")
        elif rule.law.shape != (len(comp.values),):
            found.append(f"{where}: needs {len(comp.values)} numbers, found {rule.law.shape}")
        else:
            check_distribution(rule.law, where)
    for i, rule in enumerate(model.rewards, 1):
        where = f"reward rule {i}"
        check_actions(rule.actions, where)
        check_condition(rule.start + rule.end, where)
        if not np.isfinite(rule.value):
            found.append(f"{where}: the value {rule.value} is not finite")
    if isinstance(model.start, str):
        if model.start not in START_FORMS:
            found.append(f"start {model.start!r}: expected {' or '.join(START_FORMS)} or marginals")
    else:
        for name, given in model.start.items():
            comp = comps.get(name)
            if comp is None:
                found.append(f"start: {UnknownNameError('state component', name, comps)}")
                continue
            p = np.asarray(given, dtype=np.float64)
            if comp.is_binary and p.shape == (1,):
                p = np.array([1 - p[0], p[0]])
            if p.shape != (len(comp.values),):
                found.append(f"start: {name} needs {len(comp.values)} numbers, found {p.size}")
            else:
                check_distribution(p, f"start: {name}")
    return found
