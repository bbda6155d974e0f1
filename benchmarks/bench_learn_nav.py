"""The fitted robot model on the bench: learned from tuning runs, judged on evaluation runs.

    .venv/bin/python benchmarks/bench_learn_nav.py [--seeds 3] [--jobs 2] [--doc docs/learning.md]
        [--traces DIR] [--model-out src/vigia/data/robot-fitted.pomdp]

1. Every scenario of the tuning split runs under the hand model (seeds 0..N-1); its traces carry
   the bench's ground truth (``truth``, vigia.bench.truth).
2. ``vigia.learn.fit`` fits the hand model to those traces (prior strength 10, labels used);
   ``--model-out`` writes the fitted model (the embedded ``robot-fitted`` is that file, which
   the bench's ``vigia-fitted`` navigator runs on).
3. Every scenario of the evaluation split runs under the hand model and under the fitted model
   with the same seeds (1000..1000+N-1): the same worlds, paired. The table gives per scenario
   the success rate (every task truly reached) and the mean time to goal where both succeeded;
   overall, the discordant pairs with McNemar's exact test and the paired time difference with
   Wilcoxon's signed-rank test. Printed and written into ``--doc`` between the
   ``learn:bench`` markers.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import stats

from vigia.bench.runner import run_scenario
from vigia.bench.scenario import load_scenario, scenario_names
from vigia.formats.factored import parse_factored
from vigia.learn import fit, fitted_text, read_runs
from vigia.learn.em import impossible_runs
from vigia.model.robot import robot_factored
from vigia.supervisor import JsonlTrace

EVALUATION_SEED = 1000


def one(task: tuple[str | None, str, int, str | None]) -> tuple[str, int, bool, float]:
    """Run (model text or None for the hand model, scenario, seed, trace path or None)."""
    text, name, seed, trace = task
    model = (robot_factored() if text is None else parse_factored(text, "fitted.pomdp")).compile()
    sinks = [JsonlTrace(trace)] if trace else []
    run = run_scenario(load_scenario(name), model, seed=seed, sinks=sinks)
    return name, seed, run.reached_goal, run.duration


def split_of(name: str) -> str:
    return load_scenario(name).split


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--doc", default="docs/learning.md", help="'' to write no doc")
    parser.add_argument("--traces", help="keep the tuning runs' traces in this folder (default: "
                        "a temporary one); traces already there are not run again")
    parser.add_argument("--model-out", type=Path, help="write the fitted model here")
    args = parser.parse_args()
    names = scenario_names()
    tuning = [n for n in names if split_of(n) == "tuning"]
    evaluation = [n for n in names if split_of(n) == "evaluation"]
    print(f"tuning: {' '.join(tuning)}\nevaluation: {' '.join(evaluation)}", file=sys.stderr)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as temporary, multiprocessing.Pool(args.jobs) as pool:
        folder = Path(args.traces or temporary)
        folder.mkdir(parents=True, exist_ok=True)
        traces = [str(folder / f"{n}-{s}.jsonl") for n in tuning for s in range(args.seeds)]
        tasks = [(None, n, s, traces[i * args.seeds + s]) for i, n in enumerate(tuning)
                 for s in range(args.seeds)]
        done = {t for t in traces if Path(t).is_file() and '"kind": "end"' in
                Path(t).read_text(encoding="utf-8")}
        list(pool.imap_unordered(one, [t for t in tasks if t[3] not in done]))
        hand = robot_factored()
        runs = read_runs(hand, traces)
        contradicting = impossible_runs(hand, runs)  # the bench's truth against the structure
        runs = runs.without_labels(contradicting)
        result = fit(hand, runs)
        text = fitted_text(result, f"{len(traces)} tuning runs (seeds 0..{args.seeds - 1}) by "
                           "benchmarks/bench_learn_nav.py")
        if args.model_out is not None:
            args.model_out.write_text(text, encoding="utf-8")
        print(f"fitted from {runs.steps} steps ({runs.labeled} labeled) of {len(traces)} runs; "
              f"{len(result.numbers) - len(result.undetermined)} numbers fitted",
              file=sys.stderr)
        seeds = range(EVALUATION_SEED, EVALUATION_SEED + args.seeds)
        both = {}
        for label, model_text in (("hand", None), ("fitted", text)):
            for name, seed, ok, duration in pool.imap_unordered(
                    one, [(model_text, n, s, None) for n in evaluation for s in seeds]):
                both[(label, name, seed)] = (ok, duration)
    wall = time.perf_counter() - t0
    fitted = len(result.numbers) - len(result.undetermined)
    lines = [f"Fitted from {len(traces)} tuning runs ({', '.join(tuning)}; seeds "
             f"0..{args.seeds - 1}; {runs.steps} steps, {runs.labeled} labeled by the bench; "
             f"{len(contradicting)} runs whose labels the model's structure forbids were used "
             "unlabeled) with prior "
             f"strength {result.strength:g}: {fitted} numbers fitted, "
             f"{len(result.undetermined)} undetermined. Evaluation: seeds "
             f"{EVALUATION_SEED}..{EVALUATION_SEED + args.seeds - 1}, the same for both models.",
             "", "| scenario (evaluation) | success hand | success fitted | time to goal hand "
             "| time to goal fitted |", "|---|---:|---:|---:|---:|"]
    discordant = [0, 0]
    differences = []
    for name in evaluation:
        pairs = [(both[("hand", name, s)], both[("fitted", name, s)]) for s in seeds]
        ok_h = [h[0] for h, _ in pairs]
        ok_f = [f[0] for _, f in pairs]
        discordant[0] += sum(h and not f for h, f in zip(ok_h, ok_f, strict=True))
        discordant[1] += sum(f and not h for h, f in zip(ok_h, ok_f, strict=True))
        timed = [(h[1], f[1]) for h, f in pairs if h[0] and f[0]]
        differences += [f - h for h, f in timed]
        th = f"{np.mean([h for h, _ in timed]):.1f} s" if timed else "-"
        tf = f"{np.mean([f for _, f in timed]):.1f} s" if timed else "-"
        lines.append(f"| {name} | {sum(ok_h)}/{len(pairs)} | {sum(ok_f)}/{len(pairs)} | {th} "
                     f"| {tf} |")
    b, c = discordant
    mcnemar = stats.binomtest(b, b + c).pvalue if b + c else 1.0
    nonzero = [d for d in differences if abs(d) > 1e-9]
    wilcoxon = stats.wilcoxon(nonzero).pvalue if len(nonzero) >= 6 else float("nan")
    few = "" if wilcoxon == wilcoxon else ": fewer than 6 pairs differ"
    lines += ["", f"Paired over {len(evaluation) * args.seeds} runs: {b} succeeded only with the "
              f"hand model, {c} only with the fitted one (McNemar exact p = {mcnemar:.3g}); where "
              f"both succeeded ({len(differences)} pairs) the fitted model took "
              f"{np.mean(differences) if differences else float('nan'):+.1f} s on average "
              f"(Wilcoxon p = {wilcoxon:.3g}{few}). "
              f"{wall:.0f} s wall on a shared machine."]
    table = "\n".join(lines)
    print(table)
    if args.doc:
        from bench_learn import write_learn_block

        write_learn_block(Path(args.doc), "bench", table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
