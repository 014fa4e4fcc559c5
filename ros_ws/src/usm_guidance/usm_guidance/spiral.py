"""Docking spirals after Sans-Muntadas et al. 2017 ([28] of the thesis), section 5.3.3.

[28] builds a docking path from a blend of a Fermat and a logarithmic spiral
centred on the docking station, with two properties: the station always stays
within a bearing angle ``beta_max`` of the vehicle's direction of motion (a
sensor with a limited field of view keeps seeing it), and the path reaches the
station along its axis with zero curvature. This module builds such a blend
(our construction; the paper's exact parametrisation is not reproduced):

Polar coordinates about the station, in the station frame (x = the station's
axis, pointing out of its opening). ``phi >= 0`` is the angle still to turn;
the polar angle is ``alpha = -s phi`` with ``s = +1`` for an approach turning
counter-clockwise and ``-1`` for clockwise, so ``phi = 0`` is the axis. With
``phi_s = tan(beta_max) / 2``:

    rho(phi) = a sqrt(phi)                                  for phi <= phi_s  (Fermat)
    rho(phi) = a sqrt(phi_s) exp((phi - phi_s) / (2 phi_s))  for phi >  phi_s  (logarithmic)

d(ln rho)/d(phi) is continuous at ``phi_s`` (the tangent is continuous), and
the bearing angle beta between the inbound tangent and the line of sight to
the station obeys ``tan beta = rho / |rho'| = 2 phi <= tan beta_max`` on the
Fermat part and ``= tan beta_max`` on the logarithmic part. Fermat's spiral
has an inflection at its centre: the curvature tends to zero and the tangent
to the axis ``phi = 0`` as ``rho -> 0``.

The scale ``a`` is fixed by the start point; the number of extra whole turns
is a free parameter. Waypoints are sampled evenly in radius (section 5.3.3),
from the start point to the station; the 3D variant distributes z uniformly
from the start depth to the station's depth over the waypoints.

``python -m usm_guidance.spiral [--out DIR] [--plot FILE.png]`` writes the three
shipped spiral scenarios (``spiral_docking_a``, ``spiral_docking_b``,
``spiral_docking_3d``) and optionally plots the two planar spirals with their
waypoints (the thesis's Fig. 5.6).
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml


@dataclass(frozen=True)
class DockingSpiral:
    """A planar docking spiral (station frame rotated by ``axis_heading`` in world xy)."""
    station: np.ndarray            # (x, y) of the station in world
    axis_heading: float            # direction of the station's opening, rad (0 = +x)
    a: float                       # Fermat scale, m / sqrt(rad)
    phi_s: float                   # Fermat-to-logarithmic switch, rad
    phi0: float                    # angle to turn from the start
    sense: int                     # +1 counter-clockwise approach, -1 clockwise

    @classmethod
    def through(cls, start_xy, station_xy=(0.0, 0.0), axis_heading: float = 0.0,
                beta_max: float = np.pi / 4, sense: int = 1, turns: int = 0) -> DockingSpiral:
        """The spiral through ``start_xy`` with bearing bound ``beta_max`` and extra ``turns``."""
        if sense not in (1, -1):
            raise ValueError(f"sense must be +1 or -1, got {sense}")
        if not 0.0 < beta_max < np.pi / 2:
            raise ValueError(f"beta_max must be in (0, pi/2), got {beta_max}")
        station = np.asarray(station_xy, dtype=float)
        rel = _rot2(-axis_heading) @ (np.asarray(start_xy, dtype=float) - station)
        alpha0 = np.arctan2(rel[1], rel[0])
        phi0 = float(np.mod(-sense * alpha0, 2 * np.pi) + 2 * np.pi * turns)
        phi_s = float(np.tan(beta_max) / 2.0)
        unit = cls(station, axis_heading, 1.0, phi_s, phi0, sense)
        return cls(station, axis_heading, float(np.linalg.norm(rel) / unit.radius(phi0)),
                   phi_s, phi0, sense)

    def radius(self, phi: np.ndarray | float) -> np.ndarray:
        phi = np.asarray(phi, dtype=float)
        fermat = self.a * np.sqrt(np.minimum(phi, self.phi_s))
        return fermat * np.exp(np.maximum(phi - self.phi_s, 0.0) / (2.0 * self.phi_s))

    def angle_at_radius(self, rho: np.ndarray | float) -> np.ndarray:
        """Inverse of :meth:`radius` (rho is monotonic in phi)."""
        rho = np.asarray(rho, dtype=float)
        rho_s = self.a * np.sqrt(self.phi_s)
        with np.errstate(divide="ignore"):
            log_part = self.phi_s + 2.0 * self.phi_s * np.log(np.maximum(rho, 1e-300) / rho_s)
        return np.where(rho <= rho_s, (rho / self.a) ** 2, log_part)

    def points(self, phi: np.ndarray | float) -> np.ndarray:
        """World xy of the spiral at ``phi`` (N x 2)."""
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        alpha = -self.sense * phi
        rel = self.radius(phi)[:, None] * np.stack([np.cos(alpha), np.sin(alpha)], axis=1)
        return self.station + rel @ _rot2(self.axis_heading).T

    @property
    def start_radius(self) -> float:
        return float(self.radius(self.phi0))

    def waypoints(self, count: int) -> np.ndarray:
        """``count`` points evenly spaced in radius, start first, station last (count x 2)."""
        if count < 2:
            raise ValueError(f"need at least 2 waypoints, got {count}")
        rho = np.linspace(self.start_radius, 0.0, count)
        phi = self.angle_at_radius(rho)
        phi[0] = self.phi0          # exact start point, whatever the rounding of the inverse
        return self.points(phi)


def _rot2(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def waypoints_3d(xy: np.ndarray, z_start: float, z_end: float) -> np.ndarray:
    """Offset planar waypoints in z uniformly from ``z_start`` to ``z_end`` (section 5.3.3)."""
    return np.column_stack([xy, np.linspace(z_start, z_end, len(xy))])


# -- the shipped scenarios -----------------------------------------------------------
WAYPOINT_COUNT = 30
BETA_MAX = np.pi / 4         # both thesis starts have the body at 45 deg to the station bearing
PATH_SPEED = 0.5             # m/s
# Table 5.1 for the guidance; the dynamic controller's gains retuned (docs/path_following.md)
PATH_PARAMS = {"wlos_guidance": {"look_ahead": 3.0, "wait_for_path": True},
               "configuration_controller": {"curve_factor": 0.3, "k_ik": 0.5},
               "dynamic_controller": {"kp": [2.0, 2.0, 2.0, 1.0, 1.0, 1.0],
                                      "ki": [1.5, 1.5, 1.5, 0.6, 0.6, 0.6]}}


def spiral_a() -> DockingSpiral:
    """Start (20, -20), body along +y, turning counter-clockwise into the +x opening."""
    return DockingSpiral.through((20.0, -20.0), beta_max=BETA_MAX, sense=1)


def spiral_b() -> DockingSpiral:
    """Start (-20, 20), heading +x, turning clockwise into the +x opening."""
    return DockingSpiral.through((-20.0, 20.0), beta_max=BETA_MAX, sense=-1)


def _scenario(name: str, description: str, waypoints: np.ndarray, yaw: float,
              duration: float) -> dict:
    return {
        "name": name,
        "description": description,
        "mode": "path_following",
        "duration": duration,
        "initial": {"position": [round(float(v), 4) for v in waypoints[0]],
                    "rpy": [0.0, 0.0, round(float(yaw), 6)]},
        "path": {"speed": PATH_SPEED,
                 "waypoints": [[round(float(v), 4) for v in w] for w in waypoints]},
        "params": PATH_PARAMS,
        "stop": {"path_complete": True},
    }


def _path_length(waypoints: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1)))


def spiral_scenarios() -> dict[str, dict]:
    """The three docking scenarios of section 5.3.3 as scenario dictionaries."""
    wa = waypoints_3d(spiral_a().waypoints(WAYPOINT_COUNT), 0.0, 0.0)
    wb = waypoints_3d(spiral_b().waypoints(WAYPOINT_COUNT), 0.0, 0.0)
    w3 = waypoints_3d(spiral_b().waypoints(WAYPOINT_COUNT), -170.0, -180.0)
    out = {}
    for name, w, yaw, text in (
            ("spiral_docking_a", wa, np.pi / 2,
             "Planar docking spiral (thesis Fig. 5.7a): start (20, -20) with the body along +y; "
             "station at the origin, opening along +x."),
            ("spiral_docking_b", wb, 0.0,
             "Planar docking spiral (thesis Fig. 5.7b): start (-20, 20) heading +x; station at "
             "the origin, opening along +x."),
            ("spiral_docking_3d", w3, 0.0,
             "3D docking spiral (thesis Fig. 5.8): spiral b with z uniform from -170 to -180; "
             "station at (0, 0, -180).")):
        # time to travel the path at the path speed, plus convergence margin
        duration = float(np.ceil((_path_length(w) / PATH_SPEED) * 1.1 + 20.0))
        out[name] = _scenario(name, text + " Generated by `python -m usm_guidance.spiral`.",
                              w, yaw, duration)
    return out


def plot_spirals(path: Path) -> None:
    """Fig. 5.6: the planned planar spirals and their waypoints, station at the origin."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    for ax, (label, spiral) in zip(axes, (("a: start (20, -20)", spiral_a()),
                                          ("b: start (-20, 20)", spiral_b()))):
        curve = spiral.points(np.linspace(spiral.phi0, 0.0, 2000))
        w = spiral.waypoints(WAYPOINT_COUNT)
        ax.plot(curve[:, 0], curve[:, 1], color="tab:orange", label="spiral")
        ax.plot(w[:, 0], w[:, 1], "o", color="tab:blue", ms=4, label="waypoints")
        ax.plot([0.0, 3.0], [0.0, 0.0], color="k", lw=3, label="station axis (opening along +x)")
        ax.set(title=f"spiral {label}", xlabel="x [m]", ylabel="y [m]", aspect="equal")
        ax.grid(alpha=0.3)
        ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=None,
                        help="directory for the scenario files (default: the shipped scenarios/)")
    parser.add_argument("--plot", type=Path, default=None,
                        help="also plot the planar spirals and their waypoints to this PNG")
    args = parser.parse_args(argv)
    out = args.out
    if out is None:
        from usm_sim.scenarios import scenarios_dir  # only the generator touches usm_sim
        out = scenarios_dir()
    out.mkdir(parents=True, exist_ok=True)
    for name, scenario in spiral_scenarios().items():
        path = out / f"{name}.yaml"
        path.write_text("# Generated by `python -m usm_guidance.spiral`; edit the generator.\n"
                        + yaml.safe_dump(scenario, sort_keys=False, width=100,
                                                       default_flow_style=None))
        print(f"wrote {path} ({len(scenario['path']['waypoints'])} waypoints, "
              f"{scenario['duration']:.0f} s)")
    if args.plot is not None:
        plot_spirals(args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
