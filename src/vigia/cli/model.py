"""``vigia model``: show a model's structure, or export it as a plain .POMDP file."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from vigia.cli.convert import convert
from vigia.formats import load_factored, load_model
from vigia.model import POMDP
from vigia.model.factored import Component, FactoredModel

HELP = "show a model (components, actions, observability, numbers) or export it as a .POMDP"

#: The most a factored file should state, as a fraction of the flat T and O numbers.
STATED_TARGET = 0.03


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="model_command", metavar="{show,export,generate}",
                                required=True)
    show = sub.add_parser("show", help="the components, actions, observability, the numbers the "
                          "file states against the flat count, and the COMDP policy")
    export = sub.add_parser("export", help="write the compiled model as a plain .POMDP file "
                            "(joint names as in docs/model-language.md)")
    generate = sub.add_parser("generate", help="write the generated robot model with N "
                              "components (the paper's 7 and N-7 added exceptions, each with a "
                              "monitor) in the factored language")
    generate.add_argument("components", type=int, metavar="N", help="7 or more (the family: "
                          "7 10 14 18 22 32 64)")
    generate.add_argument("-o", "--out", type=Path, metavar="FILE",
                          help="the file to write (default: print it)")
    for p in (show, export):
        p.add_argument("model", nargs="?", default="robot",
                       help="a factored or .POMDP model file, or 'robot' (default)")
    export.add_argument("-o", "--out", type=Path, required=True, metavar="FILE",
                        help="the .POMDP file to write")


def run(args: argparse.Namespace) -> int:
    if args.model_command == "export":
        convert(args.model, args.out)
        return 0
    if args.model_command == "generate":
        from vigia.model.generated import generated_text

        text = generated_text(args.components)
        if args.out is None:
            print(text, end="")
        else:
            args.out.write_text(text, encoding="utf-8")
        return 0
    factored = load_factored(args.model)
    model = load_model(args.model) if factored is None else factored.compile()
    print("\n".join(describe(model, factored)))
    return 0


def describe(model: POMDP, factored: FactoredModel | None) -> list[str]:
    """The lines of ``vigia model show``."""
    from vigia.solvers.mdp import value_iteration

    S, A, Z = model.num_states, model.num_actions, model.num_observations
    flat = S * A * S + S * A * Z
    lines = [f"model {model.source} ({'factored' if factored else 'plain .POMDP'}): "
             f"{S} states x {A} actions x {Z} observations, discount {model.discount:g}"]
    lines.append(f"  actions: {' '.join(model.actions)}")
    if factored is not None:
        lines.append(f"  state components: {_components(factored.components)}")
        lines.append(f"  observation components: "
                     f"{_components(factored.observation_components)}")
        lines.append("  observability (a component an action cannot observe is absent):")
        width = max(map(len, model.actions))
        for action in model.actions:
            seen = factored.observable.get(action, ())
            lines.append(f"    {action:<{width}}  {' '.join(seen) if seen else '-'}")
        start = factored.start if isinstance(factored.start, str) else "product of marginals"
        lines.append(f"  rules: {len(factored.transitions)} transition, "
                     f"{len(factored.observations)} observation, {len(factored.rewards)} reward;"
                     f" start {start}")
        stated = factored.stated_numbers()
        verdict = "under" if stated < STATED_TARGET * flat else "NOT under"
        lines.append(f"  numbers: {stated} stated against {flat} in the flat T and O "
                     f"({S}x{A}x{S} + {S}x{A}x{Z}): {stated / flat:.3%}, {verdict} "
                     f"{STATED_TARGET:.0%}")
    else:
        lines.append(f"  numbers: {flat} in T and O ({S}x{A}x{S} + {S}x{A}x{Z})")
    policy = value_iteration(model).policy
    shown = [s for s in range(S) if len(model.states[s].split("_")) == 1][:16]
    lines.append("  COMDP policy: " + ", ".join(
        f"{model.states[s]} {model.actions[policy[s]]}" for s in shown)
        + (" ..." if len(shown) < S else ""))
    return lines


def _components(components: Sequence[Component]) -> str:
    return " ".join(c.name if c.is_binary else f"{c.name}({'|'.join(c.values)})"
                    for c in components)
