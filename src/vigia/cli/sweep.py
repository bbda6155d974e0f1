"""``vigia sweep SPEC``: a grid, random or one-at-a-time sweep of model numbers, on any backend."""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from pathlib import Path

from vigia.errors import UnknownNameError

HELP = "sweep model numbers, monitor settings, decisors and seeds on evaluate or the bench"
TORNADO = "tornado.png"


def shipped_sweeps() -> list[str]:
    """The names of the sweep files that ship with vigia."""
    folder = resources.files("vigia") / "data" / "sweeps"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir()
                  if p.name.endswith(".toml"))


def sweep_path(spec: str) -> Path:
    """The file ``spec`` names: a path, or the name of a shipped sweep."""
    if spec.endswith(".toml") or Path(spec).is_file():
        return Path(spec)
    if spec not in shipped_sweeps():
        raise UnknownNameError("sweep (a shipped name or a .toml file)", spec, shipped_sweeps())
    return Path(str(resources.files("vigia") / "data" / "sweeps" / f"{spec}.toml"))


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", nargs="?",
                        help=f"a sweep file, or a shipped one ({', '.join(shipped_sweeps())})")
    parser.add_argument("--backend", default="local", choices=("local", "ray", "dask"),
                        help="where the runs go: local processes (joblib, default), or a Ray "
                             "or Dask cluster (started on this machine unless --address)")
    parser.add_argument("--address", help="the Ray or Dask cluster to join (e.g. "
                                          "127.0.0.1:6379, tcp://127.0.0.1:8786)")
    parser.add_argument("--workers", type=int, default=1,
                        help="worker processes of the local backend or of a cluster started "
                             "here (default 1)")
    parser.add_argument("-o", "--out", type=Path, default=Path("sweeps"),
                        help=f"folder for {TORNADO} of a one-at-a-time sweep (default ./sweeps)")
    parser.add_argument("--json", action="store_true", help="print a JSON object")
    parser.add_argument("--numbers", action="store_true",
                        help="list the names of the model's numbers (for [params]) and exit")
    parser.add_argument("--model", default="robot",
                        help="with --numbers: the model whose numbers to list (default robot)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from vigia.sweep import read_spec, sweep, tasks_of

    if args.numbers:
        from vigia.formats.numbers import model_numbers
        from vigia.sweep.spec import _model_text

        for n in model_numbers(_model_text(args.model)):
            print(f"{n.value:>10g}  {n.name}")
        return 0
    if args.spec is None:
        from vigia.errors import ConfigError

        raise ConfigError(f"name a sweep file or a shipped sweep ({', '.join(shipped_sweeps())})")
    spec = read_spec(sweep_path(args.spec))
    from tqdm import tqdm

    bar = tqdm(total=len(tasks_of(spec)), unit="run", file=sys.stderr, disable=args.quiet,
               desc=f"sweep on {args.backend}", mininterval=0.5)
    found = sweep(spec, backend=args.backend, address=args.address, workers=args.workers,
                  progress=bar.update)
    bar.close()
    figure = None
    if spec.mode == "one-at-a-time":
        from vigia.plots.sweep import plot_tornado

        figure = plot_tornado(found, args.out / TORNADO)
    if args.json:
        print(json.dumps({**found.to_json(), "figure": None if figure is None else str(figure)},
                         allow_nan=False))
        return 0
    print(f"{spec.source}: {spec.target}, {spec.mode}, {len(found.settings)} settings x "
          f"{len(spec.seeds)} seeds on {args.backend} ({args.workers} workers)")
    print(found.table())
    if figure is not None:
        means = found.means()
        changed = [m for s, m in zip(found.settings, means, strict=True) if s.param]
        same = sum(1 for m in changed if isinstance(m, dict) and isinstance(means[0], dict)
                   and m[found.metric] == means[0][found.metric])
        print(f"\n{found.metric} stays at the model's value under {same} of {len(changed)} "
              "changes")
        print(f"moves {found.metric} most:")
        for b in found.tornado()[:10]:
            print(f"  {b.spread:8.4f}  {b.name}  ({b.low:.4g} at {b.low_value:.3g}, "
                  f"{b.high:.4g} at {b.high_value:.3g})")
        print(f"figure: {figure}", file=sys.stderr)
    return 0
