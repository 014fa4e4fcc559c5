"""``usm_analyze BAG --out DIR`` and ``usm_compare RUN_A RUN_B``.

``usm_analyze`` reads a rosbag2 bag (no ROS graph needed), writes
``DIR/metrics.json`` (see :mod:`.metrics` for what each key means; null when
the bag's topics do not allow it, the run never got there, or it came out NaN
or infinite; ``null_reasons`` names why for each: the file is strict JSON)
and the PNG plots of :mod:`.plots` into ``DIR/plots``. Any bag gives metrics,
partial ones for a bag with few topics or an empty one; a path that is not a
bag is refused by name (exit code 2).

``usm_compare`` prints a Table 5.2-style comparison of two runs: metric, A, B
and B/A in percent. A run is a run folder (with ``metrics.json``), a
``metrics.json`` file, or a bag (analysed on the fly).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from usm_msgs_py.bag import BagError
from usm_msgs_py.stop_watchdog import arm_stop_watchdog

from .evaluate import METRIC_KEYS, evaluate, null_reasons
from .metrics import CONVERGENCE_BAND, GOAL_TOLERANCE
from .plots import make_plots
from .reader import read_run

# s from Ctrl-C to SIGKILL when the analysis is stuck in C code (usm_msgs_py.stop_watchdog)
CLI_STOP_GRACE = 1.5


def strict_metrics(metrics: dict[str, Any], reasons: dict[str, str] | None = None
                   ) -> dict[str, Any]:
    """``metrics`` with every NaN or infinite number (also inside per-CAP mappings and
    lists) replaced by null, and ``null_reasons``: ``reasons`` (why a metric is None)
    and each such key with its value. metrics.json must be JSON, which has no NaN or
    Infinity."""
    reasons = dict(reasons or {})

    def clean(key: str, value: Any) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            reasons[key] = f"not finite: {value}"
            return None
        if isinstance(value, dict):
            return {k: clean(f"{key}/{k}", v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(f"{key}[{i}]", v) for i, v in enumerate(value)]
        return value

    out = {key: clean(key, value) for key, value in metrics.items()}
    if reasons:
        out["null_reasons"] = reasons
    return out


def analyze(bag: str | Path, out: str | Path, band: float = CONVERGENCE_BAND,
            goal_tolerance: float = GOAL_TOLERANCE, until: float | None = None) -> dict[str, Any]:
    """Analyse ``bag`` into ``out`` (metrics.json, plots/); returns the metrics.

    ``until``: simulated time (s) after which samples are ignored (the runner
    passes the tick that met its stop condition); None analyses everything.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    run = read_run(bag, until)
    ev = evaluate(run, band=band, goal_tolerance=goal_tolerance)
    metrics = dict(ev.metrics)
    metrics["analysed_until"] = until
    metrics["bag"] = str(Path(bag).resolve())
    metrics["topics"] = sorted(run.topics)
    metrics = strict_metrics(metrics, null_reasons(run, ev.metrics))
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=False,
                                                 allow_nan=False) + "\n")
    make_plots(run, ev, out / "plots")
    return metrics


def analyze_main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="analyze.sh", description="Metrics and plots of a recorded run.")
    p.add_argument("bag", help="rosbag2 bag folder (or .mcap file)")
    p.add_argument("--out", required=True, help="folder for metrics.json and plots/")
    p.add_argument("--band", type=float, default=CONVERGENCE_BAND,
                   help=f"convergence band for the path metrics, m (default {CONVERGENCE_BAND})")
    p.add_argument("--goal-tolerance", type=float, default=GOAL_TOLERANCE,
                   help=f"distance counted as at the goal for time_to_goal, m (default {GOAL_TOLERANCE})")
    p.add_argument("--until", type=float, default=None,
                   help="ignore samples after this simulated time, s (default: the whole bag)")
    args = p.parse_args(argv)
    arm_stop_watchdog(CLI_STOP_GRACE, "analyze.sh")
    if not Path(args.bag).exists():
        print(f"analyze: {args.bag}: no such bag", file=sys.stderr)
        return 2
    if args.until is not None and not (math.isfinite(args.until) and args.until >= 0.0):
        print(f"analyze: --until: must be a finite time >= 0 s, got {args.until}", file=sys.stderr)
        return 2
    try:
        metrics = analyze(args.bag, args.out, args.band, args.goal_tolerance, args.until)
    except BagError as exc:
        print(f"analyze: {exc}", file=sys.stderr)
        return 2
    print(json.dumps({k: metrics[k] for k in METRIC_KEYS}, indent=2))
    print(f"analyze: wrote {Path(args.out) / 'metrics.json'} and {Path(args.out) / 'plots'}/")
    return 0


class RunWithoutMetrics(ValueError):
    """A run folder or file that holds no metrics to compare; the message says why."""


def load_metrics(run: str | Path) -> dict[str, Any]:
    """Metrics of a run folder, a metrics.json file or a bag (BagError, RunWithoutMetrics)."""
    path = Path(run)
    if path.is_file() and path.suffix == ".json":
        return _read_metrics(path)
    if (path / "metrics.json").is_file():
        return _read_metrics(path / "metrics.json")
    bag = path / "bag" if (path / "bag").is_dir() else path
    run_data = read_run(bag)
    if len(run_data.odom_t) == 0:
        raise RunWithoutMetrics(f"{run}: its bag has no /usm/odom samples (a run that "
                                f"failed before the simulator was released?)")
    return evaluate(run_data).metrics


def _read_metrics(path: Path) -> dict[str, Any]:
    try:
        metrics = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunWithoutMetrics(f"{path}: not a metrics.json: {exc}") from None
    if not isinstance(metrics, dict):
        raise RunWithoutMetrics(f"{path}: not a metrics.json: not a mapping")
    return metrics


def _rows(a: dict[str, Any], b: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    rows = []
    for key in METRIC_KEYS:
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) or isinstance(vb, dict):
            for sub in sorted(set(va or {}) | set(vb or {})):
                rows.append((f"{key}[{sub}]", (va or {}).get(sub), (vb or {}).get(sub)))
        else:
            rows.append((key, va, vb))
    return rows


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def comparison_table(a: dict[str, Any], b: dict[str, Any], name_a: str = "A",
                     name_b: str = "B") -> str:
    lines = [f"{'metric':36s} {name_a:>12s} {name_b:>12s} {'B/A [%]':>9s}"]
    for key, va, vb in _rows(a, b):
        ratio = "-"
        if isinstance(va, (int, float)) and isinstance(vb, (int, float)) and va != 0 \
                and math.isfinite(va) and math.isfinite(vb):
            ratio = f"{100.0 * vb / va:.1f}"
        lines.append(f"{key:36s} {_fmt(va):>12s} {_fmt(vb):>12s} {ratio:>9s}")
    return "\n".join(lines)


def compare_main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="compare.sh",
                                description="Table 5.2-style comparison of two runs.")
    p.add_argument("run_a", help="run folder, metrics.json or bag")
    p.add_argument("run_b", help="run folder, metrics.json or bag")
    args = p.parse_args(argv)
    arm_stop_watchdog(CLI_STOP_GRACE, "compare.sh")
    for r in (args.run_a, args.run_b):
        if not Path(r).exists():
            print(f"compare: {r}: no such run", file=sys.stderr)
            return 2
    try:
        a, b = load_metrics(args.run_a), load_metrics(args.run_b)
    except (BagError, RunWithoutMetrics) as exc:
        print(f"compare: {exc}", file=sys.stderr)
        return 2
    print(f"A = {args.run_a}\nB = {args.run_b}")
    print(comparison_table(a, b))
    return 0
