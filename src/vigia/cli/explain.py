"""``vigia explain``: replay a scripted run and show, step by step, what the supervisor believed
and why it acted so. Exit status 1 when the script's expected actions were not reproduced."""

from __future__ import annotations

import argparse
import json
import textwrap

from vigia.decision import STRATEGIES, solved_decisor
from vigia.explain import ScriptRun, load_script, replay, shipped_scripts
from vigia.formats import load_model

HELP = "replay a scripted run (blocked-corridor, invisible-obstacle, or a file) and explain it"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("script", help=f"a shipped script ({', '.join(shipped_scripts())}) or "
                        "the path of a script file (docs/model-language.md, 'Scripted runs')")
    parser.add_argument("--model", default="robot",
                        help="a factored or .POMDP model file, or 'robot' (default)")
    parser.add_argument("--decisor", choices=[s for s in STRATEGIES if s != "POLICY"],
                        help="the strategy that picks each action (default: the script's, "
                             "MLS for the shipped ones, as in the paper)")
    parser.add_argument("--threshold", type=float, metavar="K",
                        help="the entropy threshold of the D-X and A-X strategies, in [0, 1]")
    parser.add_argument("--json", action="store_true",
                        help="print a JSON list, one object per step (action, observation, "
                             "reason, top_states, marginals)")


def run(args: argparse.Namespace) -> int:
    script = load_script(args.script)
    model = load_model(args.model)
    decisor = solved_decisor(args.decisor or script.decisor, model, threshold=args.threshold)
    steps = replay(script, model, decisor)
    actions = steps.actions
    if args.json:
        print(json.dumps(steps.as_json(), indent=1))
    else:
        print(textwrap.fill(script.description, 96, initial_indent=f"{script.name}: ",
                            subsequent_indent="  ", break_on_hyphens=False))
        print(f"decisor {decisor.name} on {model.source}\n")
        print("\n".join(table(steps)))
        print(f"\nactions: {' '.join(actions)}")
    if script.expect is None or decisor.name != script.decisor:
        return 0
    if actions == script.expect:
        if not args.json:
            print("as the script expects")
        return 0
    print(f"the script expects {' '.join(script.expect)} under {script.decisor}: the run differs")
    return 1


def table(steps: ScriptRun) -> list[str]:
    """The step table: action, observation, the most likely states, each marginal, and why."""
    components = list(steps[0].marginals) if steps else []
    head = (f"{'step':>4}  {'action':<6}  {'observation':<12}  {'most likely states':<34}  "
            + "  ".join(f"{c:>5}" for c in components))
    lines = ["each step: the action chosen from the belief so far (why), the observation that "
             "came back, and the belief after it (most likely states, each component's "
             "marginal)", "", head, "-" * len(head)]
    for s, reason in zip(steps, steps.reasons(), strict=True):
        top = ", ".join(f"{name} {p:.2f}" for name, p in s.top_states)
        lines.append(f"{s.index:>4}  {s.action:<6}  {s.observation:<12}  {top:<34}  "
                     + "  ".join(f"{s.marginals[c]:>5.2f}" for c in components))
        lines.append(f"{'':>4}  why: {reason}")
    return lines
