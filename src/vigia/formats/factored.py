"""vigia's factored model language: Cassandra's format extended with components (section 4.2).

A factored file declares state and observation *components* instead of flat states and
observations, and states laws per component (``transition:``, ``observation:``) and reward rules
(``reward:``); :func:`parse_factored` reads it into a :class:`~vigia.model.factored.FactoredModel`
and :func:`dump_factored` writes one (built in Python, say) back as text.
``docs/model-language.md`` is the reference; the grammar in short::

    discount: NUMBER                 values: reward | cost
    actions: NAME+                   components: NAME+         component: NAME : VALUE VALUE+
    observation-components: NAME+    observation-component: NAME : VALUE VALUE+
    observable: ACTION : NAME*       start: nominal | uniform | (COMPONENT NUMBER+)+
    transition: COMPONENT : ACTIONS [given LITERAL+] : NUMBER{K*K} | to NUMBER{K} | persist
                                                     | [arise NUMBER] [clear NUMBER]
    observation: COMPONENT : ACTIONS [given LITERAL+] : NUMBER{K} | NUMBER
                                                      | noisy-or leak NUMBER (LITERAL NUMBER)*
    reward: ACTIONS [from LITERAL+] [to LITERAL+] : NUMBER

``ACTIONS`` is ``*`` or action names; a ``LITERAL`` is ``C``, ``!C``, ``C=v``, ``C!=v``,
``nominal`` or ``!nominal``. A plain .POMDP file is no factored file: :func:`is_factored` tells
them apart by content, and ``load_model`` sends plain files to the Cassandra reader.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from itertools import groupby, pairwise
from pathlib import Path

import numpy as np

from vigia.core.io import read_text
from vigia.errors import did_you_mean
from vigia.formats.lexer import Cursor, Token, tokenize
from vigia.model.factored import (
    NOMINAL,
    NONE,
    AnyOf,
    Component,
    FactoredModel,
    Literal,
    NoisyOr,
    ObservationRule,
    RewardRule,
    Test,
    TransitionRule,
    distribution_problem,
)

#: The statement keywords, each followed by ``:``.
KEYWORDS = (
    "discount", "values", "actions", "components", "component", "observation-components",
    "observation-component", "observable", "start", "transition", "observation", "reward",
)
#: Words with a meaning inside statements; no name may be one of them.
RESERVED = (*KEYWORDS, "given", "from", "to", "persist", "arise", "clear", "noisy-or", "leak",
            "nominal", "none", "uniform", "*")
#: Statements only a plain .POMDP file has.
_PLAIN = ("states", "observations", "T", "O", "R")


def is_factored(text: str) -> bool:
    """Whether ``text`` is a factored file: its first ``states:`` / ``components:`` /
    ``component:`` statement is one of the latter two (a plain file must declare ``states:``)."""
    for tok, after in pairwise(tokenize(text)):
        if after.text == ":" and tok.text in ("states", "components", "component"):
            return tok.text != "states"
    return False


def read_factored(path: str | Path) -> FactoredModel:
    """Parse the factored file at ``path``."""
    return parse_factored(read_text(path, what="model"), source=str(path))


def parse_factored(text: str, source: str = "<string>") -> FactoredModel:
    """Parse a factored model; errors are :class:`ParseError` at ``FILE:LINE:COL``."""
    return _Parser(Cursor(tokenize(text), source, text)).parse()


def dump_factored(model: FactoredModel, *, header: Sequence[str] = (),
                  notes: Mapping[tuple[str, int], str] | None = None) -> str:
    """``model`` as factored text that :func:`parse_factored` reads back to the same model.

    Rules keep their order (the last matching one wins); numbers are written in full precision.
    Comments are not kept: a model built in Python gets a file to edit and comment. ``header``
    lines open the file as comments; ``notes[("transition" | "observation", i)]`` is written as
    a comment after rule ``i`` (learning puts each fitted number's expected count there).
    """
    notes = notes or {}

    def noted(line: str, kind: str, i: int) -> str:
        note = notes.get((kind, i))
        return line if not note else line + "\n" + "\n".join(
            f"    # {part}" for part in note.splitlines())

    out = [f"# {model.source}, written by vigia", *(f"# {line}" if line else "#"
                                                     for line in header),
           f"discount: {model.discount!r}",
           "values: reward", f"actions: {' '.join(model.actions)}"]
    for kind, components in (("", model.components),
                             ("observation-", model.observation_components)):
        for binary, run in groupby(components, key=lambda c: c.is_binary):
            if binary:
                out.append(f"{kind}components: {' '.join(c.name for c in run)}")
            else:
                out.extend(f"{kind}component: {c.name} : {' '.join(c.values)}" for c in run)
    out.extend(f"observable: {a} : {' '.join(names)}" for a, names in model.observable.items())
    if isinstance(model.start, str):
        out.append(f"start: {model.start}")
    else:
        out.append("start: " + " ".join(f"{name} {_numbers(p)}" for name, p in
                                        model.start.items()))
    for i, t in enumerate(model.transitions):
        head = _head(t.actions, "given", t.given)
        out.append(noted(f"transition: {t.component} : {head} : {_law(t.table)}",
                         "transition", i))
    binary = {c.name: c.is_binary for c in model.observation_components}
    for i, o in enumerate(model.observations):
        if isinstance(o.law, NoisyOr):
            law = f"noisy-or leak {o.law.leak!r}" + "".join(
                f" {cause} {p!r}" for cause, p in o.law.causes)
        elif binary.get(o.component) and o.law.shape == (2,) and o.law[0] == 1.0 - o.law[1]:
            law = repr(float(o.law[1]))  # P(fires), as hand-written files give it
        else:
            law = _numbers(o.law)
        out.append(noted(f"observation: {o.component} : "
                         f"{_head(o.actions, 'given', o.given)} : {law}", "observation", i))
    for r in model.rewards:
        head = _head(r.actions, "from", r.start) + (
            f" to {' '.join(map(str, r.end))}" if r.end else "")
        out.append(f"reward: {head} : {r.value!r}")
    return "\n".join(out) + "\n"


def _head(actions: tuple[str, ...] | None, word: str, condition: tuple[Test, ...]) -> str:
    names = "*" if actions is None else " ".join(actions)
    return names + (f" {word} {' '.join(map(str, condition))}" if condition else "")


def _law(table: np.ndarray) -> str:
    if table.ndim == 1:
        return f"to {_numbers(table)}"
    if np.array_equal(table, np.eye(len(table))):
        return "persist"
    if table.shape == (2, 2):
        arise, clear = float(table[0, 1]), float(table[1, 0])
        if np.array_equal(table, [[1 - arise, arise], [clear, 1 - clear]]):
            return f"arise {arise!r} clear {clear!r}"
    return _numbers(table)


def _numbers(values: object) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(values, dtype=np.float64).ravel())


class _Parser:
    def __init__(self, cursor: Cursor) -> None:
        self.c = cursor
        self.discount: float | None = None
        self.sign = 1.0
        self.actions: list[str] = []
        self.components: list[Component] = []
        self.observation_components: list[Component] = []
        self.observable: dict[str, tuple[str, ...]] = {}
        self.start: str | dict[str, list[float]] = NOMINAL
        self.transitions: list[TransitionRule] = []
        self.observations: list[ObservationRule] = []
        self.rewards: list[RewardRule] = []

    # -- the statements ----------------------------------------------------------------------

    def parse(self) -> FactoredModel:
        statements: dict[str, Callable[[], None]] = {
            "discount": self.discount_,
            "values": self.values_,
            "actions": lambda: self.actions.extend(self.new_names(self.actions, "action")),
            "components": lambda: self.components.extend(
                Component(n) for n in self.new_names(self.state_names(), "state component")),
            "component": lambda: self.components.append(
                self.multi(self.state_names(), "state component")),
            "observation-components": lambda: self.observation_components.extend(
                Component(n) for n in self.new_names(self.obs_names(), "observation component")),
            "observation-component": lambda: self.observation_components.append(
                self.multi(self.obs_names(), "observation component")),
            "observable": self.observable_,
            "start": self.start_,
            "transition": self.transition_,
            "observation": self.observation_,
            "reward": self.reward_,
        }
        c = self.c
        first = c.peek()
        while not c.at_end():
            token = c.next("a statement")
            handler = statements.get(token.text)
            if handler is None or c.peek() is None or c.peek().text != ":":  # type: ignore[union-attr]
                hint = ("plain .POMDP statements (states:, observations:, T:, O:, R:) do not mix "
                        "with components:" if token.text in _PLAIN else None)
                raise c.error(token, "a statement (" + ", ".join(f"{k}:" for k in KEYWORDS) + ")",
                              hint or did_you_mean(token.text, KEYWORDS).strip(" ()") or None)
            c.expect(":")
            handler()
        if not self.components:
            raise c.error(first, "a 'components:' statement declaring the state components")
        if not self.actions:
            raise c.error(first, "an 'actions:' statement")
        if self.discount is None:
            raise c.error(first, "a 'discount:' statement")
        return FactoredModel(
            components=tuple(self.components),
            observation_components=tuple(self.observation_components),
            actions=tuple(self.actions),
            observable=self.observable,
            transitions=tuple(self.transitions),
            observations=tuple(self.observations),
            rewards=tuple(self.rewards),
            discount=self.discount,
            start=self.start,
            source=c.source,
        )

    def discount_(self) -> None:
        token = self.c.peek()
        value = self.c.number("the discount, a number in [0, 1]")
        if not 0.0 <= value <= 1.0:
            raise self.c.error(token, "a discount in [0, 1]")
        self.discount = value

    def values_(self) -> None:
        token = self.c.next("'reward' or 'cost'")
        if token.text not in ("reward", "cost"):
            raise self.c.error(token, "'reward' or 'cost'")
        self.sign = 1.0 if token.text == "reward" else -1.0

    def observable_(self) -> None:
        action = self.name(self.actions, "an action")
        if action in self.observable:
            raise self.c.error(self.c.peek(-1), f"an action whose observable components are not "
                               f"listed yet ({action} was listed before)")
        self.c.expect(":")
        names = []
        while self.in_statement():
            names.append(self.name(self.obs_names(), "an observation component"))
        self.observable[action] = tuple(names)

    def start_(self) -> None:
        if self.c.accept(NOMINAL) or self.c.accept("uniform"):
            self.start = self.c.peek(-1).text  # type: ignore[union-attr]
            return
        marginals: dict[str, list[float]] = {}
        while True:
            comp = self.component(self.name(self.state_names(),
                                            "'nominal', 'uniform' or a state component"))
            token = self.c.peek()
            count = 1 if comp.is_binary and not self.at_number(1) else len(comp.values)
            p = self.probabilities(count, token, f"the start marginal of {comp.name}")
            if count > 1:
                self.check(p, token)
            marginals[comp.name] = p.tolist()
            if not self.in_statement():
                break
        self.start = marginals

    def transition_(self) -> None:
        comp = self.component(self.name(self.state_names(), "a state component"))
        actions, given = self.rule_head()
        self.c.expect(":")
        K, token = len(comp.values), self.c.peek()
        if self.c.accept("persist"):
            table = np.eye(K)
        elif self.c.accept("to"):
            token = self.c.peek()
            table = self.probabilities(K, token, f"the next value of {comp.name}")
            self.check(table, token)
        elif token is not None and token.text in ("arise", "clear"):
            if not comp.is_binary:
                raise self.c.error(token, f"{K}x{K} numbers or 'to', {comp.name} is multi-valued")
            arise = self.rate("arise", f"P({comp.name} arises)")
            clear = self.rate("clear", f"P({comp.name} clears)")
            table = np.array([[1 - arise, arise], [clear, 1 - clear]])
        else:
            table = self.probabilities(K * K, token, f"the {K}x{K} table of {comp.name}, 'to', "
                                       "'persist'" + (", 'arise' or 'clear'" if K == 2 else ""))
            table = table.reshape(K, K)
            self.check(table, token)
        self.transitions.append(TransitionRule(comp.name, actions, table, given))

    def observation_(self) -> None:
        comp = self.obs_component(self.name(self.obs_names(), "an observation component"))
        head = self.c.peek(1)  # the first action named
        actions, given = self.rule_head()
        for action in actions or ():
            if comp.name not in self.observable.get(action, ()):
                raise self.c.error(head, f"an action that observes {comp.name}",
                                   f"add {comp.name} to 'observable: {action} : ...' first")
        self.c.expect(":")
        token = self.c.peek()
        law: np.ndarray | NoisyOr
        if self.c.accept("noisy-or"):
            if not comp.is_binary:
                raise self.c.error(token, f"{len(comp.values)} numbers; noisy-OR needs a binary "
                                   "component")
            self.c.expect("leak")
            leak = float(self.probabilities(1, self.c.peek(), "the leak probability")[0])
            causes = []
            while self.in_statement():
                literal = self.literal()
                causes.append((literal, float(self.probabilities(1, self.c.peek(),
                                                                 f"P(fire | {literal})")[0])))
            law = NoisyOr(leak, tuple(causes))
        elif comp.is_binary and not self.at_number(1):
            fire = self.probabilities(1, token, f"P({comp.name} fires), 2 numbers or 'noisy-or'")
            law = np.array([1.0 - fire[0], fire[0]])
        else:
            law = self.probabilities(len(comp.values), token,
                                     f"the {len(comp.values)} probabilities of {comp.name}")
            self.check(law, token)
        self.observations.append(ObservationRule(comp.name, actions, law, given))

    def reward_(self) -> None:
        actions = self.actions_list(("from", "to", ":"))
        start = self.condition() if self.c.accept("from") else ()
        end = self.condition() if self.c.accept("to") else ()
        self.c.expect(":")
        value = self.c.number("the reward, a number")
        self.rewards.append(RewardRule(actions, self.sign * value, start, end))

    # -- pieces ------------------------------------------------------------------------------

    def rule_head(self) -> tuple[tuple[str, ...] | None, tuple[Test, ...]]:
        self.c.expect(":")
        actions = self.actions_list(("given", ":"))
        given = self.condition() if self.c.accept("given") else ()
        return actions, given

    def actions_list(self, ends: tuple[str, ...]) -> tuple[str, ...] | None:
        if self.c.accept("*"):
            return None
        names = [self.name(self.actions, "'*' or an action")]
        while (token := self.c.peek()) is not None and token.text not in ends:
            names.append(self.name(self.actions, "an action or " + " or ".join(map(repr, ends))))
        return tuple(names)

    def condition(self) -> tuple[Test, ...]:
        literals = [self.literal()]
        while (token := self.c.peek()) is not None and token.text not in ("to", ":"):
            literals.append(self.literal())
        return tuple(literals)

    def literal(self) -> Test:
        """A literal, or literals joined by ``|`` (any of them)."""
        token = self.c.next("a literal: C, !C, C=v, C!=v, nominal, !nominal, or A|B")
        parts = token.text.split("|")
        if len(parts) == 1:
            return self.one_literal(token, token.text)
        return AnyOf(tuple(self.one_literal(token, part) for part in parts))

    def one_literal(self, token: Token, text: str) -> Literal:
        negated = False
        if "!=" in text:
            name, value = text.split("!=", 1)
            negated = True
        elif "=" in text:
            name, value = text.split("=", 1)
        else:
            negated = text.startswith("!")
            name, value = text.removeprefix("!"), "true"
        if name == NOMINAL and value == "true":
            return Literal(None, negated=negated)
        comp = self.component(self.checked(token, name, self.state_names(),
                                           "a literal on a state component"))
        if value not in comp.values or (value == "true" and not comp.is_binary):
            raise self.c.error(token, f"a value of {comp.name} ({' '.join(comp.values)})",
                               f"write {comp.name}=VALUE" if not comp.is_binary else None)
        return Literal(comp.name, value, negated)

    def new_names(self, taken: list[str], kind: str) -> list[str]:
        names = []
        while self.in_statement():
            token = self.c.next(f"a {kind} name")
            self.check_new(token, taken + names, kind)
            names.append(token.text)
        if not names:
            raise self.c.error(self.c.peek(), f"one or more {kind} names")
        return names

    def multi(self, taken: list[str], kind: str) -> Component:
        token = self.c.next(f"a {kind} name")
        self.check_new(token, taken, kind)
        self.c.expect(":")
        values = []
        while self.in_statement():
            value = self.c.next("a value name")
            if value.text in values or "_" in value.text or value.is_number:
                raise self.c.error(value, f"a new value name without '_' for {token.text}")
            values.append(value.text)
        if len(values) < 2:
            raise self.c.error(self.c.peek(), f"two or more values of {token.text}, the first "
                               "one nominal")
        return Component(token.text, tuple(values))

    def check_new(self, token: Token, taken: list[str], kind: str) -> None:
        if token.text in taken:
            raise self.c.error(token, f"a new {kind} name ({token.text} is declared already)")
        if token.text in RESERVED or "_" in token.text or token.is_number:
            raise self.c.error(token, f"a {kind} name that is no keyword, no number, "
                               f"without '_' (it joins names), not {NOMINAL!r} or {NONE!r}")

    def name(self, choices: list[str], expected: str) -> str:
        token = self.c.next(expected)
        return self.checked(token, token.text, choices, expected)

    def checked(self, token: Token, name: str, choices: list[str], expected: str) -> str:
        if name not in choices:
            shown = ", ".join(choices[:12]) or "none declared yet"
            raise self.c.error(token, f"{expected} ({shown})",
                               did_you_mean(name, choices).strip(" ()") or None)
        return name

    def probabilities(self, count: int, token: Token | None, expected: str) -> np.ndarray:
        values = np.array([self.c.number(expected) for _ in range(count)])
        if values.size and (values.min() < 0 or values.max() > 1):
            raise self.c.error(token, f"{expected}: probabilities in [0, 1]")
        if self.at_number():
            raise self.c.error(self.c.peek(), f"{count} number(s) for {expected}",
                               "too many numbers")
        return values

    def rate(self, word: str, expected: str) -> float:
        """The probability after ``word`` (``arise 0.1``); 0 when ``word`` is not there."""
        if not self.c.accept(word):
            return 0.0
        return float(self.probabilities(1, self.c.peek(), expected)[0])

    def check(self, table: np.ndarray, token: Token | None) -> None:
        problem = distribution_problem(table)
        if problem:
            raise self.c.error(token, "a distribution", problem)

    def at_number(self, ahead: int = 0) -> bool:
        token = self.c.peek(ahead)
        return token is not None and token.is_number

    def in_statement(self) -> bool:
        """Whether the next token still belongs to this statement: it is not a keyword's."""
        after = self.c.peek(1)
        return self.c.peek() is not None and (after is None or after.text != ":")

    def component(self, name: str) -> Component:
        return next(c for c in self.components if c.name == name)

    def obs_component(self, name: str) -> Component:
        return next(c for c in self.observation_components if c.name == name)

    def state_names(self) -> list[str]:
        return [c.name for c in self.components]

    def obs_names(self) -> list[str]:
        return [c.name for c in self.observation_components]
