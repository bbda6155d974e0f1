"""How much the paper's scripted runs depend on each number of the embedded robot model.

Every number of ``src/vigia/data/robot.pomdp`` is scaled, one at a time, by 0.8 and by 1.25
(probabilities kept at most 1); the model is recompiled and both scripts of section 6.1 are
replayed under MLS over the COMDP policy. A perturbation *keeps* the run when the action sequence
is the script's exactly, *keeps the order* when the recoveries are still the paper's (GO then NP;
MA then NP) at other steps, and *breaks* it otherwise. Perturbations that make a row no
distribution (the numbers of a ``to`` reset) are not counted. Prints a table (``paper %``:
kept or in order), then the numbers that break a run.

    .venv/bin/python benchmarks/bench_model_sensitivity.py
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm

from vigia.decision import solved_decisor
from vigia.errors import VigiaError
from vigia.explain import load_script, replay
from vigia.formats.factored import parse_factored
from vigia.formats.lexer import tokenize
from vigia.model.robot import robot_text

FACTORS = (0.8, 1.25)
SCRIPTS = {"blocked-corridor": ["GO", "NP"], "invisible-obstacle": ["MA", "NP"]}


def verdicts(text: str) -> list[str]:
    """``kept``, ``order`` or ``broken`` for each script on the model ``text``."""
    model = parse_factored(text, "perturbed").compile()
    mls = solved_decisor("MLS", model)
    found = []
    for name, recoveries in SCRIPTS.items():
        script = load_script(name)
        try:
            actions = tuple(s.action for s in replay(script, model, mls))
        except VigiaError:  # the decisor chose an action the script has no answer for
            found.append("broken")
            continue
        if actions == script.expect:
            found.append("kept")
        elif [a for a in actions if a != "FP"] == recoveries:
            found.append("order")
        else:
            found.append("broken")
    return found


def main() -> int:
    text = robot_text()
    lines = text.splitlines()
    numbers = [t for t in tokenize(text) if t.is_number]
    assert verdicts(text) == ["kept"] * len(SCRIPTS), "the shipped model must keep both runs"
    counts = {(f, name): {"kept": 0, "order": 0, "broken": 0} for f in FACTORS for name in SCRIPTS}
    broken: list[str] = []
    began = time.perf_counter()
    trials = [(f, t) for f in FACTORS for t in numbers]
    for factor, token in tqdm(trials, desc="perturbations", file=sys.stderr):
        value = float(token.text)
        new = value * factor
        if 0.0 < value <= 1.0 < new:
            new = 1.0
        line = lines[token.line - 1]
        changed = line[:token.col - 1] + f"{new:.6g}" + line[token.col - 1 + len(token.text):]
        try:
            found = verdicts("\n".join([*lines[:token.line - 1], changed, *lines[token.line:]]))
        except VigiaError:
            continue  # no longer a distribution
        for name, verdict in zip(SCRIPTS, found, strict=True):
            counts[(factor, name)][verdict] += 1
            if verdict == "broken":
                broken.append(f"  x{factor:<4} line {token.line:>3}: "
                              f"{line.split('#')[0].strip()}  ({name})")
    seconds = time.perf_counter() - began
    print(f"{len(numbers)} numbers in robot.pomdp, each scaled by {' and '.join(map(str, FACTORS))}"
          f" ({seconds:.1f} s)\n")
    print(f"{'factor':>6}  {'script':<20}  {'kept':>5}  {'order':>5}  {'broken':>6}  "
          f"{'paper %':>7}")
    for (factor, name), c in counts.items():
        total = sum(c.values())
        print(f"{factor:>6}  {name:<20}  {c['kept']:>5}  {c['order']:>5}  {c['broken']:>6}  "
              f"{100 * (c['kept'] + c['order']) / total:>6.1f}%")
    print("\nnumbers whose change breaks a run:" if broken else "\nno change breaks a run")
    print("\n".join(broken))
    return 0


if __name__ == "__main__":
    sys.exit(main())
