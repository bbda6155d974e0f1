"""What declared sizes cost, measured, beside what the memory and time budget charges for them.

Each row reads a small file whose declared size is all it costs (``states: N`` and nothing
else, ``T: * uniform`` ...), at two sizes, and takes the difference per item: peak bytes under
tracemalloc (a separate run) and CPU seconds (``time.process_time``, so a shared machine's load
counts less). ``charged`` is the constant the reader states (vigia.formats.cassandra,
vigia.formats.alpha, vigia.explain); ``ratio`` = charged / measured, which should be >= about 1
for memory (the budget must not undercount). Run: ``python benchmarks/bench_budget.py``.
"""

from __future__ import annotations

import contextlib
import time
import tracemalloc
from collections.abc import Callable

from vigia.decision import solved_decisor
from vigia.explain import _STEP, Outcome, Script, replay
from vigia.formats import cassandra
from vigia.formats.alpha import _VALUE, parse_sarsop_policy
from vigia.model.robot import robot_model

PRE = "discount: 0.9\nvalues: reward\n"


def measure(make: Callable[[int], Callable[[], object]], small: int, large: int
            ) -> tuple[float, float]:
    """(bytes, CPU seconds) per item between ``small`` and ``large`` items."""
    def run(n: int) -> tuple[float, float]:
        call = make(n)
        tracemalloc.start()
        with contextlib.suppress(Exception):
            call()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        start = time.process_time()
        with contextlib.suppress(Exception):
            call()
        return peak, time.process_time() - start

    (m0, t0), (m1, t1) = run(small), run(large)
    return (m1 - m0) / (large - small), (t1 - t0) / (large - small)


def model(text: Callable[[int], str]) -> Callable[[int], Callable[[], object]]:
    return lambda n: (lambda: cassandra.parse_pomdp(text(n), memory_budget=1 << 40))


def main() -> None:
    robot = robot_model()
    mls = solved_decisor("MLS", robot)
    rows = [
        ("state name (count)", cassandra._NAME, measure(model(
            lambda n: PRE + f"states: {n}\nactions: 1\nobservations: 1\n"), 50_000, 200_000)),
        ("state (1 action)", tuple(a + b for a, b in zip(cassandra._NAME, cassandra._STATE,
                                                          strict=True)),
         measure(model(lambda n: PRE + f"states: {n}\nactions: 1\nobservations: 1\n"
                       "T: * identity\nO: * uniform\n"), 50_000, 200_000)),
        ("action", tuple(a + b for a, b in zip(cassandra._NAME, cassandra._ACTION,
                                                strict=True)),
         measure(model(lambda n: PRE + f"states: 1\nactions: {n}\nobservations: 1\n"
                       "T: * identity\nO: * uniform\n"), 1_000, 4_000)),
        ("observation", tuple(a + b for a, b in zip(cassandra._NAME, cassandra._OBSERVATION,
                                                     strict=True)),
         measure(model(lambda n: PRE + f"states: 1\nactions: 1\nobservations: {n}\n"
                       "T: * identity\nO: * uniform\n"), 50_000, 200_000)),
        ("T entry (uniform)", cassandra._ENTRY, measure(model(
            lambda n: PRE + f"states: {n}\nactions: 1\nobservations: 1\nT: * uniform\n"
                            "O: * uniform\n"), 300, 1200)),
        (".policy value", _VALUE, measure(lambda n: (lambda: parse_sarsop_policy(
            f'<AlphaVector vectorLength="{n}" numObsValue="1" numVectors="4">'
            + '<SparseVector action="0" obsValue="0"></SparseVector>' * 4
            + "</AlphaVector>")), 100_000, 400_000)),
        ("explain step (robot)", (_STEP[0] + 8 * robot.num_states, _STEP[1]), measure(
            lambda n: (lambda: replay(Script("s", "", n, {"p": {"FP": Outcome("none")}}),
                                      robot, mls)), 100, 400)),
    ]
    print("| item | charged bytes | measured bytes | ratio | charged us | measured us | ratio |")
    print("|---|---|---|---|---|---|---|")
    for name, (cb, cs), (mb, ms) in rows:
        print(f"| {name} | {cb:,.0f} | {mb:,.0f} | {cb / max(mb, 1e-9):.2f} | {cs * 1e6:.3g} | "
              f"{ms * 1e6:.3g} | {cs / max(ms, 1e-12):.2f} |")


if __name__ == "__main__":
    main()
