"""Inference past the flat model: flat, exact factored and projected (Boyen-Koller) beliefs.

    .venv/bin/python benchmarks/bench_factored.py [--steps 60] [--doc docs/factored.md]
        [--figure docs/figures/factored.png]

For each model of the generated family (vigia.model.generated, n = 7 ... 64 components) one run
of ``--steps`` supervision steps: the true state moves by the model's local laws (a simulator
that never builds the joint), actions are MLS's on the projected belief, observations are drawn
given the true state. The flat updater (while the model compiles), the exact factored filter
(while the joint has at most 2^20 states, past the automatic limit of 2^16) and the projected
one follow the same actions and observations. Times are CPU seconds per call (median over the
run; ``time.process_time``); memory is what the inference keeps (the flat T and O, or the
belief and the local tables) and the peak one update allocates (tracemalloc). The error is the
largest difference of a component's marginal, projected against exact (max over the run and
mean). A second table times the supervisor's step (update, decision, the record's marginals and
top states) on the bench at n = 32, wall and CPU, against the flat robot model's step (n = 7) in
the same process. Both tables are printed and written into
``--doc`` between the ``factored:begin`` / ``factored:end`` markers; the figure plots the first.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from doctable import write_between

from vigia.belief import BeliefUpdater
from vigia.belief.engine import engine_for
from vigia.belief.factored import FactoredFilter, LocalLaws, flat_observation
from vigia.decision import make_decisor
from vigia.decision.factored import make_factored_decisor
from vigia.errors import MemoryBudgetError
from vigia.model import POMDP
from vigia.model.factored import FactoredModel
from vigia.model.generated import FAMILY, generated_model
from vigia.model.robot import robot_model
from vigia.solvers import value_iteration

BEGIN, END = "<!-- factored:begin -->", "<!-- factored:end -->"
#: The benchmark keeps the exact joint this far (the automatic choice stops at EXACT_LIMIT).
EXACT_BENCH = 1 << 20


def simulate(laws: LocalLaws, rng: np.random.Generator, state: list[int], a: int
             ) -> tuple[list[int], tuple[int, ...]]:
    """The next true state and its observation, one component at a time."""
    nxt = []
    for factor in laws.transitions[a]:
        p = factor.table[tuple(state[k] for k in factor.scope)]
        nxt.append(int(rng.choice(p.size, p=p)))
    obs = []
    for factor in laws.observations[a]:
        if factor is None:
            obs.append(0)
        else:
            p = factor.table[tuple(nxt[k] for k in factor.scope)]
            obs.append(int(rng.choice(p.size, p=p)))
    return nxt, tuple(obs)


def _timed(fn, *args):  # type: ignore[no-untyped-def]
    start = time.process_time()
    out = fn(*args)
    return out, time.process_time() - start


def _peak(fn, *args) -> int:  # type: ignore[no-untyped-def]
    tracemalloc.start()
    fn(*args)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def _nbytes(obj: object) -> int:
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if hasattr(obj, "data") and hasattr(obj, "indices"):  # CSR
        return obj.data.nbytes + obj.indices.nbytes + obj.indptr.nbytes  # type: ignore[attr-defined]
    if hasattr(obj, "tables"):
        return sum(t.nbytes for t in obj.tables)  # type: ignore[attr-defined]
    return 0


def measure(n: int, steps: int, seed: int) -> dict[str, object]:
    model = generated_model(n)
    laws = LocalLaws(model)
    laws_bytes = sum(f.table.nbytes for per in laws.transitions for f in per) + sum(
        f.table.nbytes for per in laws.observations for f in per if f is not None)
    row: dict[str, object] = {"n": n, "states": model.num_states}
    engines: dict[str, dict[str, object]] = {}
    try:
        flat = model.compile()
        updater = BeliefUpdater(flat)
        engines["flat"] = {"belief": flat.start.copy(), "update": updater.update,
                           "decide": make_decisor("MLS", flat, mdp=value_iteration(flat)),
                           "keeps": sum(_nbytes(m) for m in (*flat.T, *flat.O)), "flat": flat}
    except MemoryBudgetError as error:
        row["flat_refused"] = str(error).split(" need ")[1].split(" as dense")[0]
    filters = {"projected": FactoredFilter(model, method="projected")}
    if model.num_states <= EXACT_BENCH:
        filters["exact"] = FactoredFilter(model, method="exact")
    for name, f in filters.items():
        engines[name] = {"belief": f.start(), "update": f.update,
                         "decide": make_factored_decisor("MLS", f), "keeps": laws_bytes}
    rng = np.random.default_rng(seed)
    state = [0] * n
    action = 0
    times: dict[str, dict[str, list[float]]] = {k: {"update": [], "decide": []}
                                                for k in engines}
    errors: list[float] = []
    projected = filters["projected"]
    for _ in range(steps):
        state, obs = simulate(laws, rng, state, action)
        for name, e in engines.items():
            z = flat_observation(model, obs) if name == "flat" else obs
            e["belief"], dt = _timed(e["update"], e["belief"], action, z)
            times[name]["update"].append(dt)
            decision, dt = _timed(e["decide"].decide, e["belief"])  # type: ignore[attr-defined]
            times[name]["decide"].append(dt)
            if name == "projected":
                next_action = decision.action
        if "exact" in engines:
            want = filters["exact"].marginals(engines["exact"]["belief"])  # type: ignore[arg-type]
            got = projected.marginals(engines["projected"]["belief"])  # type: ignore[arg-type]
            errors.append(max(abs(got[k] - want[k]) for k in want))
        done, action = action, next_action
    for name, e in engines.items():
        z = flat_observation(model, obs) if name == "flat" else obs
        peak = _peak(e["update"], e["belief"], done, z)
        row[name] = {"update": statistics.median(times[name]["update"]),
                     "decide": statistics.median(times[name]["decide"]),
                     "memory": int(e["keeps"]) + _nbytes(e["belief"]), "peak": peak}  # type: ignore[arg-type]
    if errors:
        row["error"] = (max(errors), float(np.mean(errors)))
    row["clusters"] = len(projected.clusters)
    return row


def supervisor_steps(model: POMDP | FactoredModel, scenario: str, seed: int
                     ) -> dict[str, object]:
    """The bench run of ``scenario`` supervised with ``model``, then its steps again through
    the supervisor's step function with a fresh engine and decisor: the CPU and wall time of
    each (the belief update, the decision, the record's marginals and top states; the monitors
    run per tick, apart)."""
    from vigia.bench.runner import run_scenario
    from vigia.bench.scenario import load_scenario
    from vigia.supervisor.step import step

    run = run_scenario(load_scenario(scenario), model, seed=seed)
    engine = engine_for(model)
    if isinstance(engine, FactoredFilter):
        decisor = make_factored_decisor("MLS", engine)
    else:
        decisor = make_decisor("MLS", model, mdp=value_iteration(model))  # type: ignore[arg-type]
    belief = engine.start()
    cpu, wall = [], []
    for record in run.result.steps:
        fired = () if record.observation == "none" else record.observation.split("_")
        z = None if record.observation == "unobserved" else engine.observation(fired)
        a = model.actions.index(record.action)
        c0, w0 = time.process_time(), time.perf_counter()
        done = step(engine, decisor, belief, a, z)  # type: ignore[arg-type]
        engine.marginals(done.belief)
        engine.top(done.belief, 3)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        assert model.actions[done.decision.action] == record.next_action
        belief = done.belief
    return {"steps": len(run.result.steps), "ending": run.ending,
            "recoveries": " ".join(run.recoveries) or "-", "cpu": np.array(cpu),
            "wall": np.array(wall), "belief": engine.describe()}


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.3g}"


def _mib(count: int) -> str:
    return f"{count / 2**20:.3g}"


def table(rows: list[dict[str, object]]) -> str:
    out = ["| n | joint states | flat update (ms) | exact update (ms) | projected update (ms) | "
           "flat decide (ms) | exact decide (ms) | projected decide (ms) | flat memory (MiB) | "
           "exact memory (MiB) | projected memory (MiB) | projected/exact error max (mean) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = [str(r["n"]), f"{r['states']:.3g}"]
        for what in ("update", "decide"):
            for name in ("flat", "exact", "projected"):
                e = r.get(name)
                if e is None:
                    cells.append("refused" if name == "flat" else "-")
                else:
                    cells.append(_ms(e[what]))  # type: ignore[index]
        for name in ("flat", "exact", "projected"):
            e = r.get(name)
            if e is None:
                cells.append(f"refused ({r['flat_refused']})" if name == "flat" else "-")
            else:
                cells.append(f"{_mib(e['memory'])} (peak {_mib(e['peak'])})")  # type: ignore[index]
        err = r.get("error")
        cells.append(f"{err[0]:.2g} ({err[1]:.2g})" if err else "-")  # type: ignore[index]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def figure(rows: list[dict[str, object]], path: Path) -> None:
    from vigia.extras import require

    require("plot", "matplotlib").use("Agg")
    plt = require("plot", "matplotlib.pyplot")

    fig, axes = plt.subplots(1, 4, figsize=(17, 4.2))
    for name, style in (("flat", "s-"), ("exact", "o-"), ("projected", "^-")):
        have = [r for r in rows if r.get(name)]
        ns = [r["n"] for r in have]
        for ax, what, scale in ((axes[0], "update", 1e3), (axes[1], "decide", 1e3),
                                (axes[2], "memory", 2.0**-20)):
            ax.plot(ns, [r[name][what] * scale for r in have], style, label=name)  # type: ignore[index]
    with_error = [r for r in rows if r.get("error")]
    axes[3].plot([r["n"] for r in with_error], [r["error"][0] for r in with_error], "^-",
                 label="max")  # type: ignore[index]
    axes[3].plot([r["n"] for r in with_error], [r["error"][1] for r in with_error], "v--",
                 label="mean")  # type: ignore[index]
    titles = ("belief update (CPU ms)", "MLS decision (CPU ms)", "memory kept (MiB)",
              "projected vs exact: marginal error")
    for ax, title in zip(axes, titles, strict=True):
        ax.set_yscale("log")
        ax.set_xlabel("components n")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("vigia: flat, exact factored and projected (Boyen-Koller) inference on the "
                 "generated robot family")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sizes", type=int, nargs="*", default=list(FAMILY))
    parser.add_argument("--doc", type=Path, default=Path("docs/factored.md"))
    parser.add_argument("--figure", type=Path, default=Path("docs/figures/factored.png"))
    args = parser.parse_args()
    rows = []
    for n in args.sizes:
        print(f"n = {n} ...", file=sys.stderr)
        rows.append(measure(n, args.steps, args.seed))
    text = table(rows)
    sup = supervisor_steps(generated_model(32), "blocked-corridor", args.seed)
    base = supervisor_steps(robot_model(), "blocked-corridor", args.seed)
    text += ("\n\n| supervisor step, bench `blocked-corridor` | median | 95th percentile | max | "
             "median / flat robot's |\n|---|---|---|---|---|\n")
    for label, times in (("n = 32 projected, CPU (ms)", sup["cpu"]),
                         ("n = 32 projected, wall (ms)", sup["wall"]),
                         ("n = 7 flat (baseline), CPU (ms)", base["cpu"]),
                         ("n = 7 flat (baseline), wall (ms)", base["wall"])):
        ref = base["cpu"] if "CPU" in label else base["wall"]
        text += (f"| {label} | {_ms(np.median(times))} | {_ms(np.percentile(times, 95))} | "
                 f"{_ms(times.max())} | {np.median(times) / np.median(ref):.3g} |\n")
    text = text.rstrip("\n")
    load = os.getloadavg()
    footer = (f"\n\n{args.steps} steps per model, seed {args.seed}; the supervisor's run: "
              f"{sup['steps']} steps, recoveries {sup['recoveries']}, ending {sup['ending']}; "
              f"{sup['belief']}. Times are "
              f"CPU medians on a shared machine (load average {load[0]:.1f} over "
              f"{os.cpu_count()} cores), memory as kept (the flat T and O, or the belief and "
              "the local tables) with the peak of one update.")
    print(text + footer)
    figure(rows, args.figure)
    print(f"figure written to {args.figure}", file=sys.stderr)
    if args.doc.is_file():
        write_between(args.doc, BEGIN, END, text + footer)
        print(f"table written into {args.doc}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
