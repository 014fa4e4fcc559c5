"""Run every benchmark module ``benchmarks/bench_*.py`` and print its figures.

Each module defines ``measure() -> list[Figure]``. One figure per line is
printed as ``name value unit``; ``--json FILE`` also writes
``{name: {"value": v, "unit": u}}``. ``--only NAME`` runs one module
(``--only sim`` runs ``bench_sim.py``).
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Figure:
    name: str
    value: float
    unit: str


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench.sh", description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument("--only", action="append", default=[],
                        help="run only bench_<ONLY>.py (repeatable)")
    args = parser.parse_args(argv)
    modules = sorted(HERE.glob("bench_*.py"))
    names = [m.stem.removeprefix("bench_") for m in modules]
    unknown = [name for name in args.only if name not in names]
    if unknown:
        parser.error(f"--only: no benchmark {', '.join(unknown)} (benchmarks: {', '.join(names)})")
    if args.only:
        modules = [m for m in modules if m.stem.removeprefix("bench_") in args.only]
    figures: dict[str, dict[str, float | str]] = {}
    for path in modules:
        print(f"# {path.stem}", file=sys.stderr, flush=True)
        for fig in _load(path).measure():
            print(f"{fig.name} {fig.value:.6g} {fig.unit}", flush=True)
            figures[fig.name] = {"value": fig.value, "unit": fig.unit}
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"# wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
