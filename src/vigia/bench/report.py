"""The bench's table: every navigator on every scenario over the same seeds, with the statistics
that say how sure each number is (benchmarks/bench_nav.py prints it and writes docs/bench.md).

Per scenario and navigator: success k/n with a 95% Wilson interval, the median time to goal of
the successful runs, how often each ``[expect]`` clause held, the most common recovery sequence,
and on nominal scenarios (no obstacle, no event) the runs that took a recovery at all (false
alarms). Per navigator pair, on the same seeds: wins and losses in success with McNemar's exact
p, and in time to goal on the seeds both reached, with the exact sign test's p (both are
binomial tests on the discordant pairs, ``scipy.stats.binomtest``). Runs go to joblib workers;
the results are sorted before anything is counted, so any number of workers gives the same table.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from itertools import combinations
from pathlib import Path

from vigia.bench.runner import run_scenario
from vigia.bench.scenario import Scenario, load_scenario
from vigia.decision import make_decisor
from vigia.errors import ConfigError, UnknownNameError
from vigia.extras import require
from vigia.formats.embedded import robot_model
from vigia.solvers.mdp import value_iteration

#: The navigators, in the table's order: vigia with each decisor, vigia (MLS) on the model
#: fitted to the bench robot's tuning runs (the embedded ``robot-fitted``); the baselines.
VIGIA = ("vigia-MLS", "vigia-QMDP", "vigia-POLICY", "vigia-fitted")
BASELINES = ("nav2", "nav2+", "round-robin")
NAVIGATORS = (*VIGIA, *BASELINES)
#: Two times to goal closer than this (s) are a tie in the sign test.
TIME_TIE = 0.5
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Outcome:
    """One run: which navigator, scenario and seed, how it ended and what it took."""

    navigator: str
    scenario: str
    seed: int
    reached: bool
    duration: float
    ending: str
    tasks: tuple[str, ...]
    recoveries: tuple[str, ...]
    expect: tuple[tuple[str, bool], ...]
    cpu: float

    @property
    def as_expected(self) -> bool:
        return all(held for _, held in self.expect)


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a success rate ``k/n`` (95% by default)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def exact_p(wins: int, losses: int) -> float:
    """Two-sided exact binomial p of ``wins`` against ``losses`` under 1:1 (McNemar's exact test
    on discordant pairs; the sign test); 1 when there is no discordant pair."""
    if wins + losses == 0:
        return 1.0
    from scipy.stats import binomtest

    return float(binomtest(wins, wins + losses, 0.5).pvalue)


@cache
def _model(name: str = "robot"):  # type: ignore[no-untyped-def]
    return robot_model(name)


@cache
def _mdp(name: str = "robot"):  # type: ignore[no-untyped-def]
    return value_iteration(_model(name))


def run_one(navigator: str, scenario: str, seed: int, alpha: object = None) -> Outcome:
    """Run ``scenario`` (a name or a .toml path) under ``navigator`` with ``seed``; ``alpha``
    are the alpha vectors vigia-POLICY acts by."""
    if navigator not in NAVIGATORS:
        raise UnknownNameError("navigator", navigator, NAVIGATORS)
    loaded = load_scenario(scenario)
    began = time.process_time()
    if navigator in BASELINES:
        run = run_scenario(loaded, _model(), seed=seed, navigator=navigator)
    else:
        name = navigator.removeprefix("vigia-")
        model, name = ("robot-fitted", "MLS") if name == "fitted" else ("robot", name)
        decisor = make_decisor(name, _model(model), mdp=_mdp(model),
                               alpha=alpha)  # type: ignore[arg-type]
        run = run_scenario(loaded, _model(model), seed=seed, decisor=decisor)
    recoveries, ending, world = tuple(run.recoveries), run.ending, run.world
    tasks = tuple(r.ended for r in world.nav.results)
    held = loaded.expect.check(world.ending, tasks, recoveries)
    return Outcome(navigator, loaded.name, seed, world.reached_all, round(world.time, 3), ending,
                   tasks, recoveries, tuple(held.items()), time.process_time() - began)


def read_outcomes(path: Path) -> list[Outcome]:
    """The outcomes of a ``--results`` file of ``benchmarks/bench_nav.py`` (JSON lines)."""
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        row = json.loads(line)
        out.append(Outcome(**{**row, "tasks": tuple(row["tasks"]),
                              "recoveries": tuple(row["recoveries"]),
                              "expect": tuple((c, h) for c, h in row["expect"])}))
    return out


def run_all(navigators: Sequence[str], scenarios: Sequence[str], seeds: Iterable[int], *,
            workers: int = 1, alpha: object = None,
            progress: Callable[[int, int], None] | None = None,
            sink: Callable[[Outcome], None] | None = None) -> list[Outcome]:
    """Every (navigator, scenario, seed) on ``workers`` joblib processes, sorted by scenario,
    navigator and seed (so the order the workers finish in changes nothing). The runs are
    handed out seed by seed, so a run stopped early has the first seeds of every pair;
    ``progress`` is called with (done, total) and ``sink`` with each outcome as it comes."""
    for navigator in navigators:
        if navigator not in NAVIGATORS:
            raise UnknownNameError("navigator", navigator, NAVIGATORS)
    if workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {workers}")
    tasks = [(n, s, seed) for seed in seeds for s in scenarios for n in navigators]
    if not tasks:
        return []
    joblib = require("bench", "joblib")

    out: list[Outcome] = []
    jobs = joblib.Parallel(n_jobs=workers, return_as="generator_unordered")(
        joblib.delayed(run_one)(n, s, seed, alpha) for n, s, seed in tasks)
    for outcome in jobs:
        out.append(outcome)
        if sink is not None:
            sink(outcome)
        if progress is not None:
            progress(len(out), len(tasks))
    order = {n: i for i, n in enumerate(navigators)}
    return sorted(out, key=lambda o: (o.scenario, order[o.navigator], o.seed))


def is_nominal(scenario: Scenario) -> bool:
    """Nothing in the way and nothing happens: any recovery there is a false alarm."""
    return not scenario.obstacles and not scenario.faults


def _cells(runs: list[Outcome], nominal: bool) -> list[str]:
    k, n = sum(r.reached for r in runs), len(runs)
    low, high = wilson(k, n)
    times = [r.duration for r in runs if r.reached]
    failed = Counter(c for r in runs for c, held in r.expect if not held)
    expected = f"{sum(r.as_expected for r in runs)}/{n}"
    if failed:
        expected += " (" + ", ".join(f"{c} {m}" for c, m in failed.most_common(2)) + ")"
    sequence, count = Counter(_shown(r.recoveries) for r in runs).most_common(1)[0]
    alarms = f"{sum(bool(r.recoveries) for r in runs)}/{n}" if nominal else ""
    return [f"{k}/{n}", f"{low:.2f}-{high:.2f}",
            f"{statistics.median(times):.0f}" if times else "-", expected,
            f"{sequence} ({count})", alarms]


def _shown(recoveries: tuple[str, ...], most: int = 8) -> str:
    """A recovery sequence for the table: ``-`` for none; a long one cut, the rest counted."""
    if len(recoveries) <= most:
        return " ".join(recoveries) or "-"
    return " ".join(recoveries[:most - 2]) + f" ... {recoveries[-1]} ({len(recoveries)} in all)"


def pair(a: list[Outcome], b: list[Outcome]) -> tuple[int, int, int, int]:
    """Runs of two navigators on the same (scenario, seed)s: success wins and losses of ``a``
    over ``b``, and time wins and losses where both reached (ties within TIME_TIE left out)."""
    theirs = {(o.scenario, o.seed): o for o in b}
    won = lost = faster = slower = 0
    for mine in a:
        other = theirs.get((mine.scenario, mine.seed))
        if other is None:
            continue
        won += mine.reached and not other.reached
        lost += other.reached and not mine.reached
        if mine.reached and other.reached:
            faster += mine.duration < other.duration - TIME_TIE
            slower += other.duration < mine.duration - TIME_TIE
    return won, lost, faster, slower


def table(outcomes: Sequence[Outcome], splits: dict[str, str],
          nominal: dict[str, bool]) -> str:
    """The markdown tables of ``outcomes``; ``splits`` gives each scenario's split, ``nominal``
    whether it is nominal. The same outcomes give the same text, whatever order they came in."""
    outcomes = sorted(outcomes, key=lambda o: (o.scenario, o.navigator, o.seed))
    navigators = [n for n in NAVIGATORS if any(o.navigator == n for o in outcomes)]
    scenarios = sorted({o.scenario for o in outcomes}, key=lambda s: (splits[s] != "evaluation", s))
    runs = {(s, n): [o for o in outcomes if o.scenario == s and o.navigator == n]
            for s in scenarios for n in navigators}
    lines = ["| scenario | split | navigator | success | 95% CI | median time to goal (s) | "
             "as expected | most common recoveries | false alarms |",
             "|---|---|---|---|---|---|---|---|---|"]
    for s in scenarios:
        for n in navigators:
            if runs[s, n]:
                lines.append("| " + " | ".join([s, splits[s], n, *_cells(runs[s, n],
                                                                      nominal[s])]) + " |")
    lines += ["", "| split | navigator | nominal runs with a recovery (false alarms) |",
              "|---|---|---|"]
    for split in ("evaluation", "tuning"):
        for n in navigators:
            mine = [o for o in outcomes if o.navigator == n and nominal[o.scenario]
                    and splits[o.scenario] == split]
            if mine:
                lines.append(f"| {split} | {n} | {sum(bool(o.recoveries) for o in mine)}/"
                             f"{len(mine)} |")
    lines += ["", "| split | A | B | success: A wins | A loses | McNemar p | time to goal: A "
              "faster | A slower | sign test p |", "|---|---|---|---|---|---|---|---|---|"]
    for split in ("evaluation", "tuning"):
        if not any(splits[s] == split for s in scenarios):
            continue
        mine = [o for o in outcomes if splits[o.scenario] == split]
        lines += [_pair_row(split, a, b, mine) for a, b in combinations(navigators, 2)]
    focus = [(a, b) for a in ("vigia-MLS", "vigia-fitted") for b in BASELINES
             if a in navigators and b in navigators]
    if focus:
        lines += ["", "| scenario | A | B | success: A wins | A loses | McNemar p | time to goal: "
                  "A faster | A slower | sign test p |", "|---|---|---|---|---|---|---|---|---|"]
        for s in scenarios:
            for a, b in focus:
                lines.append(_pair_row(s, a, b, runs[s, a] + runs[s, b]))
    return "\n".join(lines)


def _pair_row(label: str, a: str, b: str, outcomes: list[Outcome]) -> str:
    won, lost, faster, slower = pair([o for o in outcomes if o.navigator == a],
                                     [o for o in outcomes if o.navigator == b])
    return (f"| {label} | {a} | {b} | {won} | {lost} | {exact_p(won, lost):.3g} | {faster} | "
            f"{slower} | {exact_p(faster, slower):.3g} |")
