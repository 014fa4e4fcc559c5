"""Performance metrics of a run (thesis sections 5.3.1 and 5.4), from arrays.

Definitions (times t in simulated seconds, integrals by the trapezoidal rule
over the recorded samples):

* ``path_deviation_integral`` = int d(t) dt, d(t) = distance from the base
  origin to the nearest point of the waypoint polyline (Table 5.2, Fig. 5.5a:
  "the smallest distance to the path at each time instant"), m s.
* ``thruster_actuation_integral`` = int sum_j |f_j(t)| dt over the applied
  thrusts of ``/usm/thrust`` (Table 5.2, Fig. 5.5b), N s.
* ``saturation_reversals``: thruster chatter, the number of times one thruster
  goes from >= +35 N to <= -35 N, or back, within 0.5 s (``SATURATION_LEVEL``,
  ``REVERSAL_WINDOW``; the thrusters saturate at 40 N); summed over thrusters.
* ``thrust_total_variation``: sum_j sum_k |f_j(t_k+1) - f_j(t_k)| over the run,
  divided by its duration, N/s: how much the thrust moves, smooth or not.
* ``convergence_time``: first t with d(t) <= ``band`` (default 0.1 m).
* ``max_path_error_after_convergence`` = max d(t) for t >= convergence_time
  (overshoot at the waypoint corners), m.
* ``steady_state_path_error``: mean of d(t) over the samples whose nearest
  point is on the final (straight) segment of the path and that have not
  passed its end (the last waypoint), from the last time d left the band
  there (so from when the base stays within the band on that segment) to the
  end of the run; null when the base never settles within the band on the
  final segment, m.
* ``steady_state_crab_angle``: over the same samples, the mean horizontal
  angle from the final segment's direction to the base's x axis (positive
  counter-clockwise seen from above), rad: how far the base heads into a
  current to stay on the path; null like the error.
* ``final_distance_to_goal``: at the last sample, end-effector to
  ``/usm/goal`` (collision avoidance); without a goal, base to the last
  waypoint. ``time_to_goal``: first t that distance is <= ``goal_tolerance``
  (default 0.2 m), null if never.
* ``min_cap_distance``: per CAP, the minimum over the run of its distance to
  the nearest obstacle surface (sigma of eq. 4.16), m.
* ``min_body_distance``: the minimum over the run and over the links of the
  distance from the link capsule (centre line of the link's collision
  cylinder swept by its radius, from the recorded URDF;
  :func:`usm_guidance.whole_body.min_body_distance`) to the nearest
  obstacle, m; negative is penetration. ``capsule_contacts``: how many times
  that distance went below 0 (``contact_entries``): contacts counted with a
  geometry whose round ends cannot hide a penetration, unlike the
  simulator's flat-ended cylinder geoms (``contacts``).
* ``deadlocks``, ``escapes``: with ``ca_method: whole_body``, the CA
  planner's counts at the end of the run (:mod:`usm_guidance.deadlock`).
* ``sim_time``: simulated time covered by ``/clock``; ``wall_time``: wall
  time of the same span from the bag timestamps, from the last ``/clock``
  carrying the first time (the lockstep simulator repeats t_0 while the
  controllers start; null when the bag was stamped with simulated time);
  ``real_time_factor`` = sim_time / wall_time.

No rclpy import.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

CONVERGENCE_BAND = 0.1       # m
GOAL_TOLERANCE = 0.2         # m


def trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """int y dt by the trapezoidal rule (0 for fewer than two samples)."""
    if len(t) < 2:
        return 0.0
    return float(np.trapezoid(np.asarray(y, dtype=float), np.asarray(t, dtype=float)))


def polyline_distance(points: np.ndarray, waypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each point (K x 3) to the polyline through ``waypoints`` (N x 3).

    Returns (distance (K,), index of the nearest segment (K,)); ties go to
    the earlier segment.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    w = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(w, axis=0), axis=1) > 1e-9])
    w = w[keep]                       # a repeated waypoint is no segment
    a, b = w[:-1], w[1:]                                   # S x 3
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    ap = points[:, None, :] - a[None, :, :]                # K x S x 3
    s = np.clip(np.einsum("ksj,sj->ks", ap, ab) / length2, 0.0, 1.0)
    nearest = a[None] + s[..., None] * ab[None]
    d = np.linalg.norm(points[:, None, :] - nearest, axis=2)
    idx = np.argmin(d, axis=1)
    return d[np.arange(len(points)), idx], idx


@dataclass(frozen=True)
class PathMetrics:
    path_deviation_integral: float
    convergence_time: float | None
    max_path_error_after_convergence: float | None
    steady_state_path_error: float | None
    steady_state_crab_angle: float | None = None


def path_metrics(t: np.ndarray, base: np.ndarray, waypoints: np.ndarray,
                 band: float = CONVERGENCE_BAND,
                 quat_xyzw: np.ndarray | None = None) -> PathMetrics:
    """The path metrics of the module docstring (the crab angle needs ``quat_xyzw``)."""
    d, seg = polyline_distance(base, waypoints)
    integral = trapezoid(d, t)
    inside = np.flatnonzero(d <= band)
    if len(inside) == 0:
        return PathMetrics(integral, None, None, None)
    k0 = inside[0]
    steady = crab = None
    a, b = waypoints[-2], waypoints[-1]
    before_end = (base - a) @ (b - a) <= (b - a) @ (b - a)
    final = np.flatnonzero((seg == len(waypoints) - 2) & before_end)
    if len(final):
        on_final = d[final]
        outside = np.flatnonzero(on_final > band)
        start = 0 if len(outside) == 0 else outside[-1] + 1
        if start < len(final):
            steady = float(np.mean(on_final[start:]))
            if quat_xyzw is not None:
                crab = _crab_angle(quat_xyzw[final[start:]], waypoints[-1] - waypoints[-2])
    return PathMetrics(integral, float(t[k0]), float(np.max(d[k0:])), steady, crab)


def _crab_angle(quat_xyzw: np.ndarray, direction: np.ndarray) -> float:
    """Mean horizontal angle from ``direction`` to the base x axes, rad."""
    x_axes = Rotation.from_quat(quat_xyzw).apply([1.0, 0.0, 0.0])
    angles = np.arctan2(x_axes[:, 1], x_axes[:, 0]) - np.arctan2(direction[1], direction[0])
    return float(np.mean(np.angle(np.exp(1j * angles))))


def actuation_integral(t: np.ndarray, thrust: np.ndarray) -> float:
    """int sum_j |f_j| dt (Table 5.2)."""
    return trapezoid(np.sum(np.abs(thrust), axis=1), t)


SATURATION_LEVEL = 35.0       # N: a thrust at least this large either way is near saturation
REVERSAL_WINDOW = 0.5         # s: from one side to the other within this counts as a reversal


def reversal_times(t: np.ndarray, thrust: np.ndarray, level: float = SATURATION_LEVEL,
                   window: float = REVERSAL_WINDOW) -> list[float]:
    """Times of the saturation reversals of a thrust series (K samples x m thrusters):
    a sample >= +level followed by one <= -level (or the other way round) within
    ``window`` s, with no sample of the first sign in between; one per reversal."""
    out = []
    for f in np.asarray(thrust, float).T:
        side = np.where(f >= level, 1, np.where(f <= -level, -1, 0))
        last_t, last_side = None, 0
        for k in np.flatnonzero(side):
            if last_side and side[k] != last_side and t[k] - last_t <= window:
                out.append(float(t[k]))
            last_t, last_side = t[k], side[k]
    return sorted(out)


def total_variation_rate(t: np.ndarray, thrust: np.ndarray) -> float | None:
    """sum_j sum_k |f_j(t_k+1) - f_j(t_k)| / (t_end - t_start), N/s."""
    if len(t) < 2 or t[-1] <= t[0]:
        return None
    return float(np.abs(np.diff(np.asarray(thrust, float), axis=0)).sum() / (t[-1] - t[0]))


def goal_metrics(t: np.ndarray, distance: np.ndarray,
                 tolerance: float = GOAL_TOLERANCE) -> tuple[float | None, float | None]:
    """(final distance, first time within ``tolerance``) of a distance series."""
    if len(t) == 0:
        return None, None
    within = np.flatnonzero(distance <= tolerance)
    return float(distance[-1]), (float(t[within[0]]) if len(within) else None)


def contact_entries(distance: np.ndarray) -> int:
    """How many times a clearance series goes from >= 0 to < 0 (a first sample < 0 counts)."""
    inside = np.asarray(distance) < 0.0
    return int(np.count_nonzero(inside[1:] & ~inside[:-1]) + (1 if len(inside) and inside[0] else 0))


def real_time(clock: np.ndarray, clock_log: np.ndarray) -> tuple[float | None, float | None, float | None]:
    """(sim_time, wall_time, real_time_factor) from the /clock samples and their bag times."""
    if len(clock) < 2:
        return None, None, None
    sim = float(clock[-1] - clock[0])
    # a bag stamped with simulated time carries no wall-clock information
    if np.allclose(clock_log, clock, rtol=0.0, atol=1e-6):
        return sim, None, None
    # from the last publication of the first time (a lockstep simulator repeats
    # t_0 until the controllers are up): start-up is not part of the run
    start = int(np.flatnonzero(clock == clock[0])[-1])
    wall = float(clock_log[-1] - clock_log[start])
    return sim, wall, (sim / wall if wall > 0 else None)
