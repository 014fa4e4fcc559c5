"""PNG plots of a run, after the figures of the thesis's chapter 5 (matplotlib, Agg).

* ``trajectory.png``: base trajectory and the path (waypoints marked) in 3D,
  xy and xz (Figs. 5.2, 5.4), obstacles drawn in the xy and xz views;
* ``path_deviation.png``: distance from the base to the path over time (5.3a, 5.5a);
* ``thrust.png``: thrust of each thruster (with the saturation lines) and the
  total sum |f_j| (5.3b-c, 5.5b);
* ``cap_trajectories.png``: CAP trajectories around the obstacles in xy, with
  the R_o circle around cylinders and spheres when R_o is known (5.10-5.13);
* ``cap_distances.png``: CAP-to-obstacle distances with the R_o line and the
  spans where each collision-avoidance task was active (5.12, 5.13).

A plot whose data the bag lacks is not written. Returns the files written.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from usm_msgs_py.scenario import Primitive  # noqa: E402

from .evaluate import Evaluation  # noqa: E402
from .reader import RunData  # noqa: E402


def _footprint(part: Primitive, axes: tuple[int, int], r_o: float = 0.0):
    """The obstacle part's outline projected on the plane of ``axes``, as patches."""
    R = Rotation.from_euler("xyz", part.rpy).as_matrix()
    c = np.asarray(part.position)
    i, j = axes
    if part.type == "sphere":
        return [Circle((c[i], c[j]), part.radius + r_o)]
    if part.type == "box":
        half = np.asarray(part.size) / 2 + r_o
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    else:  # cylinder: sample the two end circles
        ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        rim = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], 1) * (part.radius + r_o)
        ends = [np.array([0, 0, s * part.length / 2]) for s in (-1, 1)]
        corners = np.concatenate([rim + e for e in ends])
    pts = (corners @ R.T + c)[:, [i, j]]
    hull = ConvexHull(pts)
    return [Polygon(pts[hull.vertices], closed=True)]


def draw_obstacles(ax, run: RunData, axes: tuple[int, int], r_o: float | None = None) -> None:
    """The run's obstacles projected on world ``axes`` (and, with ``r_o``, the R_o margin)."""
    for obstacle in run.obstacles or ():
        for part in obstacle.parts:
            for patch in _footprint(part, axes):
                patch.set(facecolor="0.6", edgecolor="0.3", alpha=0.6)
                ax.add_patch(patch)
            if r_o:
                for patch in _footprint(part, axes, r_o):
                    patch.set(fill=False, edgecolor="tab:green", linestyle="--")
                    ax.add_patch(patch)


def _save(fig, path: Path, written: list[Path]) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)


def make_plots(run: RunData, ev: Evaluation, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    t, base, wp = run.odom_t, run.base_position, run.waypoints
    if len(t):
        fig = plt.figure(figsize=(15, 4.8))
        ax3 = fig.add_subplot(1, 3, 1, projection="3d")
        ax3.plot(*base.T, color="tab:blue", label="base")
        if wp is not None:
            ax3.plot(*wp.T, "--", color="tab:red", label="path")
            ax3.scatter(*wp.T, color="tab:red", s=15)
        ax3.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title="3D")
        ax3.legend(loc="upper left")
        for n, (axes, title) in enumerate((((0, 1), "xy-plane"), ((0, 2), "xz-plane"))):
            ax = fig.add_subplot(1, 3, n + 2)
            draw_obstacles(ax, run, axes)
            ax.plot(base[:, axes[0]], base[:, axes[1]], color="tab:blue", label="base")
            if wp is not None:
                ax.plot(wp[:, axes[0]], wp[:, axes[1]], "--o", color="tab:red", ms=3, label="path")
            ax.set(xlabel="xyz"[axes[0]] + " [m]", ylabel="xyz"[axes[1]] + " [m]", title=title)
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(True, alpha=0.3)
        _save(fig, out / "trajectory.png", written)
    if ev.path_distance is not None:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t, ev.path_distance)
        ax.set(xlabel="t [s]", ylabel="distance to path [m]",
               title=f"Path deviation (integral {ev.metrics['path_deviation_integral']:.2f} m s)")
        ax.grid(True, alpha=0.3)
        _save(fig, out / "path_deviation.png", written)
    if run.thrust is not None and len(run.thrust):
        th = run.thrust
        fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for j, name in enumerate(th.names):
            a.plot(th.t, th.values[:, j], label=name, lw=1)
        if ev.reversals:                                  # thruster chatter, marked
            a.plot(ev.reversals, np.zeros(len(ev.reversals)), "kx", ms=5,
                   label=f"saturation reversals ({len(ev.reversals)})")
        a.set(ylabel="thrust [N]", title="Thrust per thruster")
        a.legend(fontsize=7, ncol=2)
        a.grid(True, alpha=0.3)
        b.plot(th.t, np.sum(np.abs(th.values), axis=1), color="k")
        b.set(xlabel="t [s]", ylabel="sum |f| [N]",
              title=f"Total thruster actuation (integral "
                    f"{ev.metrics['thruster_actuation_integral']:.1f} N s)")
        b.grid(True, alpha=0.3)
        _save(fig, out / "thrust.png", written)
    if ev.cap_positions and run.obstacles:
        r_o = ev.r_o.get("all") or (min(ev.r_o.values()) if ev.r_o else None)
        fig, ax = plt.subplots(figsize=(7, 6))
        draw_obstacles(ax, run, (0, 1), r_o)
        for name, p in ev.cap_positions.items():
            line, = ax.plot(p[:, 0], p[:, 1], label=name)
            ax.plot(p[0, 0], p[0, 1], "o", color=line.get_color())
        if run.goal is not None:
            ax.plot(run.goal[0], run.goal[1], "o", color="tab:red", label="goal")
        ax.set(xlabel="x [m]", ylabel="y [m]", title="CAP trajectories"
               + (f" (R_o = {r_o:g} m dashed)" if r_o else ""))
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend()
        ax.grid(True, alpha=0.3)
        _save(fig, out / "cap_trajectories.png", written)
    if ev.cap_distances:
        fig, ax = plt.subplots(figsize=(8, 4))
        colors = {}
        for name, d in ev.cap_distances.items():
            line, = ax.plot(ev.cap_t, d, label=name)
            colors[name] = line.get_color()
        for key, value in ev.r_o.items():
            ax.axhline(value, color=colors.get(key, "tab:green"), linestyle="--",
                       label=f"R_o ({key})" if key != "all" else "R_o")
        for k, (task, spans) in enumerate(ev.active_spans.items()):
            color = next((c for n, c in colors.items() if n in task), f"C{k + 3}")
            for n, (s0, s1) in enumerate(spans):
                ax.axvspan(s0, s1, color=color, alpha=0.12, label=f"{task} active" if n == 0 else None)
        ax.set(xlabel="t [s]", ylabel="distance to obstacle [m]", title="CAP distances")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        _save(fig, out / "cap_distances.png", written)
    return written
