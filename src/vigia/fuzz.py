"""Fuzzing every reader of vigia: a mutated file ends in a result or a VigiaError, fast and small.

Each :class:`Target` is one reader as the command line reaches it (a path in, its checks on top of
:mod:`vigia.core.io`). Seeds are the public .POMDP corpus (``$VIGIA_SHARED/pomdp``, the files up
to 20 kB), vigia's bundled files (the robot model, the monitor config, scenarios, the floor,
explain scripts) and files made here by vigia's own writers (a policy, a SARSOP policy, a trace
and a bag of a short supervised run). A mutation flips, inserts, deletes, repeats or splices
bytes, or puts in a value from :data:`NASTY` (huge counts, 1e309, nan, 2^64, deep nesting, a
bad UTF-8 byte, ...).

An outcome is ``ok``, the name of the :class:`VigiaError` raised, or a defect: ``crash:TYPE``
(another exception), ``slow`` (over :data:`SLOW` seconds; an input is stopped after
:data:`STOP`), and the process's peak memory is reported (the budget the run uses is set by
``VIGIA_MEMORY_BUDGET`` and ``VIGIA_TIME_BUDGET``; ``make fuzz`` sets them small). Drivers: this
module's own loop (``python -m vigia.fuzz --inputs N``, the CI test, ``make fuzz``), a hypothesis
test (``tests/test_fuzz.py``) and atheris when it is installed (``--atheris``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import signal
import sys
import tempfile
import time
import traceback
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from vigia.errors import VigiaError

#: CPU seconds over which an input counts as slow; after :data:`STOP` it is interrupted.
SLOW, STOP = 5.0, 20.0
#: Values that broke readers before, or that readers must refuse: spliced in as text.
NASTY = (
    b"20000000", b"3000000000", b"18446744073709551616", b"10000000000000000000", b"1e309",
    b"-1e309", b"1.797e308", b"1e11", b"inf", b"-inf", b"nan", b"NaN", b"Infinity", b"-1",
    b"1.7", b"0", b"*", b"uniform", b"identity", b"reset", b"\xff", b"\xc3", b"\x00",
    b"[" * 2000, b"{" * 2000, b"[[" * 600, b"a." * 300, b"9" * 400, b"\"\"\"", b"'", b"\n",
    b"<?xml version=\"1.0\" encoding=\"x-unknown\"?>", b"<!DOCTYPE a [<!ENTITY e \"x\">]>",
    b"&e;", b"</Vector>", b"<Entry>", b"#", b":", b"=", b"\r", b"T: * uniform\n",
    b"O: * uniform\n", b"steps = 20000000\n", b"states: 20000000\n", b"actions: 10000000\n",
)


@dataclass
class Target:
    """One reader: the file suffix it takes and a function reading a path."""

    name: str
    suffix: str
    read: Callable[[Path], object]
    seeds: list[bytes] = field(default_factory=list)


def _bundled(*parts: str) -> bytes:
    return (resources.files("vigia").joinpath("data", *parts)).read_bytes()


def _corpus(limit: int = 20_000) -> list[bytes]:
    folder = Path(os.environ.get("VIGIA_SHARED", "../shared")) / "pomdp"
    if not folder.is_dir():
        return []
    return [p.read_bytes() for p in sorted(folder.glob("*.pomdp")) if p.stat().st_size <= limit]


_DECISORS: dict[str, object] = {}


def _script(path: Path) -> object:
    from vigia.decision import solved_decisor
    from vigia.explain import load_script, replay
    from vigia.model.robot import robot_model

    model = robot_model()
    script = load_script(path)
    if script.decisor not in _DECISORS:  # solving the COMDP once per strategy
        _DECISORS[script.decisor] = solved_decisor(script.decisor, model)
    return replay(script, model, _DECISORS[script.decisor])  # type: ignore[arg-type]


def _scenario(path: Path) -> object:
    from vigia.bench.scenario import load_scenario

    floor = path.parent / "office.map"
    if not floor.exists():
        floor.write_bytes(_bundled("scenarios", "office.map"))
    return load_scenario(str(path))


def _config(path: Path) -> object:
    from vigia.monitors import build_monitors, read_config
    from vigia.supervisor import SupervisorConfig

    table, source = read_config(path)
    return SupervisorConfig.from_table(table, source), build_monitors(table, source)


def _bag(path: Path) -> object:
    from vigia.ros import read_bag

    return read_bag(path)


def run_seeds(folder: Path) -> tuple[bytes, bytes]:
    """A trace and an MCAP bag of a short supervised run (the robot model, a scripted robot)."""
    from vigia.model.robot import robot_model
    from vigia.ros import BagRecorder
    from vigia.supervisor import (
        ActionOutcome,
        FakeAdapter,
        JsonlTrace,
        SimulatedClock,
        Supervisor,
        Telemetry,
    )

    path_xy = np.array([[0.0, 0.0], [10.0, 0.0]])
    samples = [Telemetry(k / 10, min(2.0, 0.03 * k), 0.0, 0.0, 0.3, 0.0, 0.3, 0.0, path_xy,
                         (10.0, 0.0)) for k in range(81)]
    clock = SimulatedClock(0.0)
    adapter = FakeAdapter(clock, samples, outcomes={"GO": [(2.0, ActionOutcome(note="none"))]})
    trace, bag = folder / "seed.jsonl", folder / "seed-bag"
    Supervisor(robot_model(), adapter, clock=clock,
               sinks=[JsonlTrace(trace), BagRecorder(bag)]).run()
    return trace.read_bytes(), (bag / "seed-bag.mcap").read_bytes()


def targets(folder: Path) -> list[Target]:
    """Every reader, with its seeds (``folder`` holds the files made for seeds)."""
    from vigia.bench.floor import read_floor
    from vigia.formats.alpha import dump_alpha, read_alpha, read_sarsop_policy
    from vigia.formats.cassandra import read_pomdp
    from vigia.formats.factored import read_factored
    from vigia.model.robot import ROBOT_SOURCE
    from vigia.supervisor import read_trace

    rng = np.random.default_rng(0)
    from vigia.decision.alpha import AlphaVectors

    alpha = dump_alpha(AlphaVectors(np.array([0, 1, 2]), rng.normal(size=(3, 4)))).encode()
    policy = (b'<?xml version="1.0"?>\n<Policy version="0.1" type="value" model="m.pomdp">\n'
              b'<AlphaVector vectorLength="3" numObsValue="1" numVectors="2">\n'
              b'<Vector action="0" obsValue="0">1.5 -2 3e1 </Vector>\n'
              b'<SparseVector action="1" obsValue="0"><Entry>0 1.25</Entry><Entry>2 -4'
              b'</Entry></SparseVector>\n</AlphaVector>\n</Policy>\n')
    trace, bag = run_seeds(folder)
    scripts = [_bundled("scripts", n) for n in ("blocked-corridor.toml",
                                                "invisible-obstacle.toml")]
    scenarios = [_bundled("scenarios", n) for n in ("blocked-corridor.toml", "kidnapped.toml",
                                                    "degraded-motor.toml")]
    robot = _bundled(ROBOT_SOURCE)
    return [
        Target("pomdp", ".pomdp", read_pomdp, _corpus()),
        Target("factored", ".pomdp", read_factored, [robot]),
        Target("alpha", ".alpha", read_alpha, [alpha]),
        Target("policy", ".policy", read_sarsop_policy, [policy]),
        Target("config", ".toml", _config, [_bundled("monitors.toml")]),
        Target("scenario", ".toml", _scenario, scenarios),
        Target("floor", ".map", read_floor, [_bundled("scenarios", "office.map")]),
        Target("script", ".toml", _script, scripts),
        Target("trace", ".jsonl", read_trace, [trace]),
        Target("bag", ".mcap", _bag, [bag]),
    ]


# ----------------------------------------------------------------------------- mutations


def mutate(data: bytes, rng: np.random.Generator, others: list[bytes]) -> bytes:
    """``data`` changed by one to four random edits (see the module's docstring)."""
    out = bytearray(data)
    for _ in range(int(rng.integers(1, 5))):
        kind = int(rng.integers(0, 8))
        at = int(rng.integers(0, len(out) + 1))
        if kind == 0 and out:  # flip a bit
            i = min(at, len(out) - 1)
            out[i] ^= 1 << int(rng.integers(0, 8))
        elif kind == 1:  # insert a nasty value
            out[at:at] = NASTY[int(rng.integers(0, len(NASTY)))]
        elif kind == 2 and out:  # replace a token-sized run by a nasty value
            end = min(len(out), at + int(rng.integers(1, 12)))
            out[at:end] = NASTY[int(rng.integers(0, len(NASTY)))]
        elif kind == 3 and out:  # delete a run
            del out[at:at + int(rng.integers(1, 64))]
        elif kind == 4 and out:  # repeat a run
            end = min(len(out), at + int(rng.integers(1, 64)))
            out[at:at] = bytes(out[at:end]) * int(rng.integers(2, 50))
        elif kind == 5 and others:  # splice in a piece of another seed
            other = others[int(rng.integers(0, len(others)))]
            lo = int(rng.integers(0, len(other) + 1))
            out[at:at] = other[lo:lo + int(rng.integers(1, 200))]
        elif kind == 6 and out:  # cut the file short (a crash)
            del out[at:]
        elif kind == 7 and len(out) >= 8:  # overwrite 8 bytes with a large little-endian int
            i = min(at, len(out) - 8)
            out[i:i + 8] = int(rng.integers(0, 2**63)).to_bytes(8, "little")
    return bytes(out)


# ----------------------------------------------------------------------------- running


class _Stopped(BaseException):
    """Raised in an input that ran past :data:`STOP` seconds."""


def _alarm(*_: object) -> None:
    raise _Stopped


@dataclass
class Result:
    """Counts per reader and outcome, the slowest input, the defects (with their inputs)."""

    counts: dict[str, Counter[str]] = field(default_factory=dict)
    slowest: dict[str, float] = field(default_factory=dict)
    defects: list[tuple[str, str, bytes, str]] = field(default_factory=list)
    #: Peak resident memory during the run, and resident memory at its start (bytes): their
    #: difference is what the run itself took, whatever the process held before.
    peak_rss: int = 0
    start_rss: int = 0
    seconds: float = 0.0

    @property
    def inputs(self) -> int:
        return sum(sum(c.values()) for c in self.counts.values())

    def table(self) -> str:
        """A markdown table: inputs, outcomes and the slowest input per reader."""
        kinds = sorted({k for c in self.counts.values() for k in c})
        rows = ["| reader | inputs | " + " | ".join(kinds) + " | slowest (CPU s) |",
                "|---" * (len(kinds) + 3) + "|"]
        for name, c in self.counts.items():
            rows.append(f"| {name} | {sum(c.values()):,} | "
                        + " | ".join(f"{c[k]:,}" for k in kinds)
                        + f" | {self.slowest.get(name, 0.0):.2f} |")
        return "\n".join(rows)


def fuzz_one(target: Target, data: bytes, folder: Path) -> tuple[str, float, str]:
    """Read ``data`` with ``target``: the outcome, the CPU seconds it took (on a shared machine
    wall time measures the others' load), a traceback if any."""
    path = folder / f"input{target.suffix}"
    path.write_bytes(data)
    previous = signal.signal(signal.SIGPROF, _alarm)
    signal.setitimer(signal.ITIMER_PROF, STOP)
    start = time.process_time()
    try:
        target.read(path)
        outcome, where = "ok", ""
    except VigiaError as error:
        outcome, where = type(error).__name__, ""
    except _Stopped:
        outcome, where = "slow", ""
    except Exception as error:  # a defect, recorded
        outcome, where = f"crash:{type(error).__name__}", traceback.format_exc(limit=-4)
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, previous)
    seconds = time.process_time() - start
    if seconds > SLOW and outcome != "slow":
        outcome = "slow"
    return outcome, seconds, where


def run(inputs: int | None = None, seconds: float | None = None, seed: int = 0,
        only: list[str] | None = None, log: Callable[[str], None] | None = None,
        keep: Path | None = None) -> Result:
    """Fuzz every reader (or those named in ``only``), each for an equal share of the time (a
    cheap reader gets more inputs), until ``inputs`` inputs or ``seconds`` have passed; the
    inputs are reproducible from ``seed``, their order follows the measured times. A defect's
    input and traceback are written into ``keep`` as soon as it is found."""
    rng = np.random.default_rng(seed)
    result = Result()
    result.start_rss = _reset_peak_rss()
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="vigia-fuzz-") as tmp:
        folder = Path(tmp)
        chosen = [t for t in targets(folder) if only is None or t.name in only]
        pool = [s for t in chosen for s in t.seeds]
        for t in chosen:
            result.counts[t.name] = Counter()
            work = folder / t.name
            work.mkdir()
            for s in t.seeds:  # every seed must read
                outcome, took, where = fuzz_one(t, s, work)
                if outcome != "ok":
                    result.defects.append((t.name, f"seed:{outcome}", s, where))
        n = 0
        spent = dict.fromkeys((t.name for t in chosen), 0.0)
        while ((inputs is None or n < inputs)
               and (seconds is None or time.perf_counter() - start < seconds)):
            t = min(chosen, key=lambda c: spent[c.name])  # each reader gets equal time
            base = t.seeds[int(rng.integers(0, len(t.seeds)))]
            data = mutate(base, rng, pool)
            outcome, took, where = fuzz_one(t, data, folder / t.name)
            spent[t.name] += took
            result.counts[t.name][outcome] += 1
            result.slowest[t.name] = max(result.slowest.get(t.name, 0.0), took)
            if outcome.startswith("crash") or outcome == "slow":
                result.defects.append((t.name, outcome, data, where))
                if keep is not None:
                    keep.mkdir(parents=True, exist_ok=True)
                    stem = keep / f"{len(result.defects):04d}-{t.name}-{outcome.replace(':', '-')}"
                    stem.write_bytes(data)
                    stem.with_suffix(".txt").write_text(f"{took:.3f} CPU s\n{where}")
            n += 1
            if log is not None and n % 1000 == 0:
                log(f"{n:,} inputs, {time.perf_counter() - start:.0f} s, "
                    f"{len(result.defects)} defects, peak {_peak_rss() / 2**20:.0f} MiB")
    result.peak_rss = _peak_rss()
    result.seconds = time.perf_counter() - start
    return result


def _reset_peak_rss() -> int:
    """Start the peak resident memory afresh, so that the run's peak is its own and not that of
    whatever ran before it in the process (a test worker), and return the resident memory now,
    bytes; Linux only (``clear_refs`` 5, ``VmRSS``), else the peak counts from the process's
    start and 0 is returned."""
    with contextlib.suppress(OSError):
        Path("/proc/self/clear_refs").write_text("5", encoding="ascii")
        for line in Path("/proc/self/status").read_text(encoding="ascii").splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


def _peak_rss() -> int:
    """The process's peak resident memory since :func:`_reset_peak_rss`, bytes (Linux reports
    KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _atheris(only: list[str] | None) -> None:  # pragma: no cover - needs atheris
    import atheris

    tmp = Path(tempfile.mkdtemp(prefix="vigia-atheris-"))
    chosen = [t for t in targets(tmp) if only is None or t.name in only]

    def one(data: bytes) -> None:
        fdp = atheris.FuzzedDataProvider(data)
        t = chosen[fdp.ConsumeIntInRange(0, len(chosen) - 1)]
        body = fdp.ConsumeBytes(fdp.remaining_bytes())
        seed = t.seeds[len(body) % len(t.seeds)]
        outcome, _, where = fuzz_one(t, body if len(body) > 16 else seed + body, tmp)
        if outcome.startswith("crash") or outcome == "slow":
            raise RuntimeError(f"{t.name}: {outcome}\n{where}")

    atheris.Setup([sys.argv[0], *[a for a in sys.argv[1:] if a.startswith("-atheris_")]], one)
    atheris.Fuzz()


_BEGIN, _END = "<!-- fuzz table: python -m vigia.fuzz --merge ... --doc -->", "<!-- end -->"


def merge(reports: list[dict[str, Any]]) -> dict[str, Any]:
    """Reports of runs in parallel as one: counts and inputs added, the worst times and peaks."""
    counts: dict[str, Counter[str]] = {}
    for r in reports:
        for name, c in r["counts"].items():
            counts.setdefault(name, Counter()).update(c)
    return {
        "runs": len(reports), "inputs": sum(r["inputs"] for r in reports),
        "seconds": max(r["seconds"] for r in reports),
        "peak_rss_mib": max(r["peak_rss_mib"] for r in reports),
        "defects": sum(r["defects"] for r in reports),
        "slowest": {k: max(r["slowest"].get(k, 0.0) for r in reports) for k in counts},
        "counts": {k: dict(v) for k, v in counts.items()},
        "memory_budget": reports[0].get("memory_budget"),
        "time_budget": reports[0].get("time_budget"),
    }


def report_table(report: dict[str, Any]) -> str:
    """A report as a markdown table and a line of totals."""
    result = Result({k: Counter(v) for k, v in report["counts"].items()}, report["slowest"])
    return (f"{result.table()}\n\n{report['inputs']:,} inputs in {report.get('runs', 1)} "
            f"run(s) of at most {report['seconds']:.0f} s; the largest process peaked at "
            f"{report['peak_rss_mib']} MiB resident; {report['defects']} defects; budget "
            f"VIGIA_MEMORY_BUDGET={report['memory_budget']}, "
            f"VIGIA_TIME_BUDGET={report['time_budget']}.")


def write_doc(path: Path, report: dict[str, Any]) -> None:
    """Put the report's table into ``path`` between the markers."""
    text = path.read_text(encoding="utf-8")
    head, _, rest = text.partition(_BEGIN)
    _, _, tail = rest.partition(_END)
    path.write_text(f"{head}{_BEGIN}\n{report_table(report)}\n{_END}{tail}", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vigia.fuzz", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--inputs", type=int, help="stop after this many inputs")
    parser.add_argument("--seconds", type=float, help="stop after this many seconds")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", nargs="*", help="reader names (default: all)")
    parser.add_argument("--report", type=Path, help="write the counts as JSON here")
    parser.add_argument("--defects", type=Path, help="write each defect's input into this folder")
    parser.add_argument("--atheris", action="store_true", help="run under atheris instead")
    parser.add_argument("--merge", nargs="+", type=Path, metavar="REPORT",
                        help="add up these --report files (runs in parallel) instead of fuzzing")
    parser.add_argument("--doc", type=Path, help="write the table into this markdown file, "
                        f"between {_BEGIN!r} and {_END!r}")
    args = parser.parse_args(argv)
    if args.merge:
        report = merge([json.loads(p.read_text()) for p in args.merge])
        print(report_table(report))
        if args.doc is not None:
            write_doc(args.doc, report)
        return 1 if report["defects"] else 0
    if args.atheris:
        _atheris(args.only)
        return 0
    if args.inputs is None and args.seconds is None:
        args.seconds = 60.0
    result = run(args.inputs, args.seconds, args.seed, args.only,
                 log=lambda line: print(line, file=sys.stderr, flush=True), keep=args.defects)
    print(result.table())
    print(f"\n{result.inputs:,} inputs in {result.seconds:.0f} s; peak memory "
          f"{result.peak_rss / 2**20:.0f} MiB; {len(result.defects)} defects")
    for name, outcome, data, where in result.defects[:20]:
        print(f"- {name}: {outcome}: {data[:80]!r}\n{where}")
    report = {
            "inputs": result.inputs, "seconds": round(result.seconds, 1),
            "peak_rss_mib": round(result.peak_rss / 2**20), "defects": len(result.defects),
            "slowest": {k: round(v, 3) for k, v in result.slowest.items()},
            "counts": {k: dict(v) for k, v in result.counts.items()},
            "memory_budget": os.environ.get("VIGIA_MEMORY_BUDGET"),
            "time_budget": os.environ.get("VIGIA_TIME_BUDGET")}
    if args.report is not None:
        args.report.write_text(json.dumps(report, indent=1))
    if args.doc is not None:
        write_doc(args.doc, report)
    return 1 if result.defects else 0


if __name__ == "__main__":
    sys.exit(main())
