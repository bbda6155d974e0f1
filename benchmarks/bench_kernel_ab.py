"""The C belief kernel of the working tree against a git revision's, in one process, turn by turn.

On a shared virtual machine whose speed swings by 1.5x from one minute to the next, two runs of
``bench_belief.py`` cannot tell a 10% change of the kernel: this bench builds both kernels here
(``src/vigia/belief/_native.c`` and its header, the revision's from git and the working tree's,
each with setup.py's compiler flags), loads both into this process and times them on the same
tables and batches, alternating every few calls, so that the machine's swings fall on both
alike. Both run the working tree's table (:func:`vigia.belief.kernel.pack_vector`), which the
revision's kernel must read (true where the table keeps its layout: its pass rows and tables are
found by offsets, the columns first); both are first held equal to the updater's batch at rtol
1e-12. Prints a table of wall medians (and the best turn) per batch, thread count and the
single update, with the speed-up as the median of each turn's ratio, written into ``--doc``
where given, between the ``bench_kernel_ab`` markers (docs/decisors.md has the table of the
last kernel change against the revision before it).

    .venv/bin/python benchmarks/bench_kernel_ab.py [--base HEAD] [--repeat 60]
        [--doc docs/decisors.md]

It needs what building the C kernel needs (gcc, Python's and numpy's headers) and a git checkout.
"""

from __future__ import annotations

import argparse
import importlib.machinery
import importlib.util
import os
import statistics
import subprocess
import sysconfig
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
from bench_belief import BATCH, occurring_batch
from doctable import write_between

from vigia.belief import BeliefUpdater
from vigia.formats import load_model

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("src/vigia/belief/_native.c", "src/vigia/belief/_native_kernel.h")
#: setup.py's flags for the extension, and those of a shared object.
FLAGS = ["-O3", "-std=gnu11", "-fopenmp", "-ffp-contract=fast", "-Wno-psabi", "-shared",
         "-fPIC"]
#: Batches a turn of one function runs before the next takes its turn.
NUMBER = 5
BEGIN, END = "<!-- bench_kernel_ab: begin -->", "<!-- bench_kernel_ab: end -->"


def run(command: list[str]) -> str:
    """``command``'s output, or SystemExit with its error (this bench's only failures: no git
    checkout or revision, no compiler, a revision whose kernel does not build)."""
    try:
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    except OSError as error:
        raise SystemExit(f"bench_kernel_ab: cannot run {command[0]}: {error}") from None
    if done.returncode:
        raise SystemExit(f"bench_kernel_ab: {' '.join(command[:3])} ... failed:\n{done.stderr}")
    return done.stdout


def build(tag: str, revision: str | None, into: Path) -> ModuleType:
    """The kernel of ``revision`` (None: the working tree) compiled in ``into``/``tag`` and
    loaded as the module ``ab_<tag>._native``."""
    folder = into / tag
    folder.mkdir()
    for source in SOURCES:
        text = ((ROOT / source).read_text(encoding="utf-8") if revision is None else
                run(["git", "show", f"{revision}:{source}"]))
        (folder / Path(source).name).write_text(text, encoding="utf-8")
    target = folder / f"_native{sysconfig.get_config_var('EXT_SUFFIX')}"
    run(["gcc", *FLAGS, f"-I{sysconfig.get_paths()['include']}", f"-I{np.get_include()}",
         str(folder / "_native.c"), "-o", str(target)])
    name = f"ab_{tag}._native"
    spec = importlib.util.spec_from_file_location(
        name, target, loader=importlib.machinery.ExtensionFileLoader(name, str(target)))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def turns(pairs: dict[str, tuple[Callable[[], object], Callable[[], object]]], repeat: int
          ) -> dict[str, tuple[list[float], list[float]]]:
    """Wall seconds per call of each pair's two functions (base, working tree), :data:`NUMBER`
    calls a turn after one untimed, ``repeat`` turns each: the pairs take turns, and within a
    pair the two swap their order every turn (measured with the same kernel on both sides, the
    one that ran second came out up to 1.07x faster on the batches and 1.15x on the single
    update, its data warm from the first)."""
    found: dict[str, tuple[list[float], list[float]]] = {name: ([], []) for name in pairs}
    for r in range(repeat):
        for name, fns in pairs.items():
            for side in ((0, 1) if r % 2 == 0 else (1, 0)):
                fns[side]()
                began = time.perf_counter()
                for _ in range(NUMBER):
                    fns[side]()
                found[name][side].append((time.perf_counter() - began) / NUMBER)
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="HEAD", help="the git revision to compare against")
    parser.add_argument("--repeat", type=int, default=60)
    parser.add_argument("--doc", type=Path, default=None,
                        help="the page to write the table into (none by default: a table of "
                             "the working tree against HEAD, as `make bench` runs it, is no "
                             "record of a change)")
    args = parser.parse_args()
    model = load_model("robot")
    updater = BeliefUpdater(model)
    ints, floats = updater._packed_vector
    beliefs, actions, observations = occurring_batch(model, BATCH, steps=20, seed=1)
    O = model.dense_O(0)
    fp_obs = np.array([np.random.default_rng(2).choice(model.num_observations, p=O[s])
                       for s in np.argmax(beliefs, axis=1)])
    batches = {"occurring mix": (actions, observations),
               "all FP": (np.zeros(BATCH, dtype=np.int64), fp_obs)}
    with tempfile.TemporaryDirectory() as tmp:  # the modules stay loaded after
        kernels = {"base": build("base", args.base, Path(tmp)),
                   "work": build("work", None, Path(tmp))}
    if kernels["base"].ISA != kernels["work"].ISA:
        raise SystemExit(f"the kernels run different instruction sets: base "
                         f"{kernels['base'].ISA}, working tree {kernels['work'].ISA}")
    out, status = np.empty_like(beliefs), np.empty(BATCH, dtype=np.int64)
    for tag, kernel in kernels.items():
        for what, (acts, obs) in batches.items():
            kernel.update_batch(beliefs, acts, obs, ints, floats, out, status, 2)
            np.testing.assert_allclose(out, updater.update_batch(beliefs, acts, obs), rtol=1e-12,
                                       atol=1e-300, err_msg=f"{tag} kernel, {what}")
    b, a, z = beliefs[0], int(actions[0]), int(observations[0])

    def batch(kernel: ModuleType, acts: np.ndarray, obs: np.ndarray, threads: int
              ) -> Callable[[], object]:
        return lambda: kernel.update_batch(beliefs, acts, obs, ints, floats, out, status,
                                           threads)

    def singles(kernel: ModuleType) -> Callable[[], object]:
        return lambda: [kernel.posterior(b, a, z, ints, floats) for _ in range(200)]

    pairs = {f"{what} {threads}": (batch(kernels["base"], acts, obs, threads),
                                   batch(kernels["work"], acts, obs, threads))
             for what, (acts, obs) in batches.items() for threads in (1, 2)}
    pairs["single"] = (singles(kernels["base"]), singles(kernels["work"]))
    load_before = os.getloadavg()[0]
    times = turns(pairs, args.repeat)
    load_after = os.getloadavg()[0]
    lines = ["| per belief | base: median | working tree: median | speed-up: median of the "
             "turns' (quartiles) | base: best | working tree: best |",
             "|---|---|---|---|---|---|"]
    cases = [(f"batch {BATCH}, {what}, {n} thread{'s' * (n > 1)}", f"{what} {n}", BATCH)
             for what in batches for n in (1, 2)] + [("single update (`posterior`)", "single",
                                                      200)]
    for label, key, per in cases:
        base_t, work_t = times[key]
        mb, mw = statistics.median(base_t) / per, statistics.median(work_t) / per
        # Each turn's ratio: its two sides ran back to back, in the same stretch of the machine
        # (the medians of the sides alone jump where half the turns fell in a slow stretch).
        q1, q2, q3 = statistics.quantiles([x / y for x, y in zip(base_t, work_t, strict=True)],
                                          n=4)
        lines.append(f"| {label} | {mb * 1e9:.1f} ns | {mw * 1e9:.1f} ns | {q2:.2f}x ({q1:.2f} "
                     f"to {q3:.2f}) | {min(base_t) / per * 1e9:.1f} ns | "
                     f"{min(work_t) / per * 1e9:.1f} ns |")
    revision = run(["git", "rev-parse", "--short", args.base]).strip()
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    footer = (f"\n\n`benchmarks/bench_kernel_ab.py --base {revision}`, {when}: the C "
              f"kernel ({kernels['work'].ISA.upper()}) of {revision} and of the working tree, "
              f"both built with setup.py's flags, {args.repeat} turns of {NUMBER} calls each, "
              f"alternating; load average {load_before:.1f} before and {load_after:.1f} after "
              f"on {os.cpu_count()} cores (shared). Wall time per belief.")
    text = "\n".join(lines)
    print(text + footer)
    if args.doc is not None:
        write_between(args.doc, BEGIN, END, text + footer)
        print(f"table written into {args.doc}")


if __name__ == "__main__":
    main()
