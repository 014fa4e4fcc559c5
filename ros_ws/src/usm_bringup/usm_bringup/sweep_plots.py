"""The figures of a sweep (``results.csv`` of :mod:`usm_bringup.sweep`), as PNGs.

* ``heatmap_<metric>.png``: with exactly two grid parameters, each chosen metric
  over the grid (the mean of the repeats), its value written in each cell;
* ``pareto.png`` (path-following studies): thruster actuation against path
  deviation, one point per run, the Pareto front (no other run has both less
  deviation and less thrust) joined and its points labelled with their parameters;
* ``ca_tradeoff.png`` (collision-avoidance studies): the closest CAP distance
  against the time to the goal, one labelled point per run.
"""
from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PATH_METRICS = ("path_deviation_integral", "thruster_actuation_integral")
CA_METRICS = ("time_to_goal", "min_cap_distance")


def read_results(path: Path) -> list[dict[str, str]]:
    """The rows of a sweep's ``results.csv`` (written by :mod:`.sweep`), as strings."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point dominates (both coordinates <=, one <),
    in order of the first coordinate."""
    front = [i for i, (x, y) in enumerate(points)
             if not any(a <= x and b <= y and (a < x or b < y) for a, b in points)]
    return sorted(front, key=lambda i: points[i])


def _number(text: str) -> float | None:
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def _label(row: dict[str, str], params: list[str]) -> str:
    return ", ".join(f"{p.split('.', 1)[1]}={json.loads(row[p])}" for p in params)


def plot_sweep(results: Path, params: list[str], out: Path) -> list[Path]:
    """Every figure the table allows (module docstring); the files written."""
    rows = [r for r in read_results(results) if r["status"] == "done"]
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if not rows:
        return written
    columns = set(rows[0])
    path_study = all(m in columns for m in PATH_METRICS) and \
        any(_number(r["path_deviation_integral"]) is not None for r in rows)
    cap_columns = sorted(c for c in columns if c.startswith("min_cap_distance."))
    if len(params) == 2:
        chosen = list(PATH_METRICS) if path_study else ["time_to_goal", "min_closest_cap"]
        for metric in chosen:
            figure = _heatmap(rows, params, metric, cap_columns, out / f"heatmap_{metric}.png")
            if figure is not None:
                written.append(figure)
    if path_study:
        written.append(_pareto(rows, params, out / "pareto.png"))
    elif cap_columns and "time_to_goal" in columns:
        written.append(_ca_tradeoff(rows, params, cap_columns, out / "ca_tradeoff.png"))
    return written


def _value(row: dict[str, str], metric: str, cap_columns: list[str]) -> float | None:
    if metric == "min_closest_cap":
        values = [v for v in (_number(row[c]) for c in cap_columns) if v is not None]
        return min(values) if values else None
    return _number(row.get(metric))


def _heatmap(rows, params, metric, cap_columns, path: Path) -> Path | None:
    xs = list(dict.fromkeys(json.loads(r[params[1]]) for r in rows))
    ys = list(dict.fromkeys(json.loads(r[params[0]]) for r in rows))
    cells: dict[tuple[int, int], list[float]] = defaultdict(list)
    for r in rows:
        v = _value(r, metric, cap_columns)
        if v is not None:
            cells[(ys.index(json.loads(r[params[0]])), xs.index(json.loads(r[params[1]])))].append(v)
    if not cells:
        return None
    grid = np.full((len(ys), len(xs)), np.nan)
    for (i, j), values in cells.items():
        grid[i, j] = np.mean(values)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    image = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
    for (i, j), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.3g}", ha="center", va="center", color="w", fontsize=8)
    ax.set_xticks(range(len(xs)), [str(x) for x in xs])
    ax.set_yticks(range(len(ys)), [str(y) for y in ys])
    ax.set_xlabel(params[1])
    ax.set_ylabel(params[0])
    ax.set_title(metric)
    fig.colorbar(image, ax=ax)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _pareto(rows, params, path: Path) -> Path:
    points = [(_number(r["path_deviation_integral"]), _number(r["thruster_actuation_integral"]))
              for r in rows]
    keep = [i for i, (x, y) in enumerate(points) if x is not None and y is not None]
    pts = [points[i] for i in keep]
    front = [keep[i] for i in pareto_front(pts)]
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.scatter([p[0] for p in pts], [p[1] for p in pts], color="0.6", label="runs")
    ax.plot([points[i][0] for i in front], [points[i][1] for i in front], "o-", color="C3",
            label="Pareto front")
    for i in front:
        ax.annotate(_label(rows[i], params), points[i], fontsize=7, xytext=(4, 4),
                    textcoords="offset points")
    ax.set_xlabel("path deviation [m s]")
    ax.set_ylabel("thruster actuation [N s]")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _ca_tradeoff(rows, params, cap_columns, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 5))
    for r in rows:
        t, d = _number(r["time_to_goal"]), _value(r, "min_closest_cap", cap_columns)
        if t is None or d is None:
            continue
        ax.scatter(t, d, color="C0")
        ax.annotate(_label(r, params), (t, d), fontsize=7, xytext=(4, 4),
                    textcoords="offset points")
    ax.set_xlabel("time to goal [s]")
    ax.set_ylabel("closest CAP-obstacle distance [m]")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
