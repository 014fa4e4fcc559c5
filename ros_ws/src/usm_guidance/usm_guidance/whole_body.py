"""Whole-body clearance and joint limits as set-based tasks (thesis section 6.2).

The thesis protects only its collision-avoidance points (CAPs); the body
between them can touch. Here every link is a capsule: the axis of its URDF
collision cylinder swept by the cylinder's radius
(:attr:`UsmKinematics.link_cylinders`; the capsule's round ends reach r
beyond the flat ends of the cylinder, so it over-approximates the link and a
capsule that clears an obstacle guarantees the cylinder does).

Moving CAPs. For each link k and each obstacle primitive j within
``influence`` of it, the closest point of the link's axis p_k,j (found by
:meth:`ObstacleSet.capsule_pairs`) is a CAP that moves along the link. Its
task variable is the capsule's signed distance d_k,j = SDF_j(p_k,j) - r_k,
and by the envelope theorem (p_k,j minimises SDF_j along the axis) its rate
is the SDF's gradient at that point times the point's velocity:

    d_dot = n^T J_p(p_k,j) zeta,   n = (p - p_o)/||p - p_o|| apart,
                                     (p_o - p)/||p_o - p|| inside,

with J_p the Jacobian of a point carried by link k
(:meth:`UsmKinematics.point_jacobian`) and p_o the closest surface point.
The task is the inequality d_k,j >= d_min (set-based,
:mod:`usm_motion_control.set_based`).

Joint limits: q_k in [lower_k + margin, upper_k - margin], sigma = q_k, the
row of zeta that is the joint's rate.

Frames: ``world``; zeta = [v_b, w_b, qdot] (eq. 2.4). Pure: no rclpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usm_motion_control.kinematics import UsmKinematics
from usm_motion_control.set_based import SetTask

from .obstacle_distance import ClosestPoint, ObstacleSet

_DIRECTION_EPS = 1e-9


@dataclass(frozen=True)
class LinkClearance:
    """One link against one obstacle primitive at one state."""
    link: str
    closest: ClosestPoint          # skin to surface, signed; the obstacle's surface point
    axis_point: np.ndarray         # the moving CAP: closest point of the link's axis, world
    axis_distance: float           # SDF at the axis point (> 0: the axis is outside)


def body_segments(kin: UsmKinematics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The link capsules in ``world`` at the kinematics' state: axis ends a, b (L x 3), radii (L,)."""
    poses = [kin.pose(c.link) for c in kin.link_cylinders]
    ends = [c.axis_segment() for c in kin.link_cylinders]
    a = np.array([p + R @ e[0] for (R, p), e in zip(poses, ends)]).reshape(-1, 3)
    b = np.array([p + R @ e[1] for (R, p), e in zip(poses, ends)]).reshape(-1, 3)
    return a, b, np.array([c.radius for c in kin.link_cylinders])


def link_clearances(kin: UsmKinematics, obstacles: ObstacleSet,
                    influence: float = math.inf) -> list[LinkClearance]:
    """Every (link, primitive) pair closer than ``influence`` (m, skin to surface)."""
    if not len(obstacles) or not kin.link_cylinders:
        return []
    a, b, radii = body_segments(kin)
    return [LinkClearance(kin.link_cylinders[pair.capsule].link, pair.closest, pair.axis_point,
                          pair.axis_distance)
            for pair in obstacles.capsule_pairs(a, b, radii) if pair.closest.distance < influence]


def body_distance(pairs: list[LinkClearance]) -> float:
    """The smallest signed link-capsule distance among ``pairs`` (inf without any)."""
    return min((c.closest.distance for c in pairs), default=math.inf)


def min_body_distance(kin: UsmKinematics, obstacles: ObstacleSet) -> float:
    """The smallest signed link-capsule distance to any obstacle (inf without obstacles)."""
    return body_distance(link_clearances(kin, obstacles))


def clearance_task(kin: UsmKinematics, c: LinkClearance, d_min: float, gain: float) -> SetTask:
    """d >= d_min for one moving CAP, with d_dot = n^T J_p zeta (module docstring)."""
    away = c.axis_point - c.closest.point_on_obstacle
    norm = float(np.linalg.norm(away))
    if norm < _DIRECTION_EPS:
        row = np.zeros(6 + kin.n_joints)
    else:
        n = away / norm if c.axis_distance > 0.0 else -away / norm
        row = n @ kin.point_jacobian(c.link, c.axis_point)
    return SetTask(row, c.closest.distance, lower=d_min, gain=gain,
                   name=f"{c.link}/obstacle_{c.closest.obstacle_index}")


def joint_limit_tasks(kin: UsmKinematics, q: np.ndarray, margin: float, gain: float
                      ) -> list[SetTask]:
    """q_k in [lower_k + margin, upper_k - margin] for every joint (canonical order)."""
    tasks = []
    for k, name in enumerate(kin.joint_names):
        row = np.zeros(6 + kin.n_joints)
        row[6 + k] = 1.0
        lo, hi = kin.lower[k] + margin, kin.upper[k] - margin
        if lo > hi:
            lo = hi = 0.5 * (kin.lower[k] + kin.upper[k])
        tasks.append(SetTask(row, float(q[k]), lower=lo, upper=hi, gain=gain, name=name))
    return tasks
