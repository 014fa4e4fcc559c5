"""Distances from points and link capsules to the obstacles, with python-fcl.

The collision-avoidance tasks of section 4.2 (eqs. 4.16-4.18) need, for each
collision avoidance point (CAP) p_CAP, the closest point p_o on the surface of
the obstacles and the distance sigma = ||p_CAP - p_o||.  The analysis needs the
whole-body distance: each link is a capsule (its centre-line segment swept by
the body radius) and its distance to the obstacles.

Everything here is in the ``world`` frame (z up).  Obstacles come from
:class:`usm_msgs_py.scenario.Obstacle`: a cylinder's axis is its own z axis
(rotated by ``rpy``, extrinsic x-y-z as in ``usm_msgs_py.convert``), a box has
full edge lengths ``size``, a sphere a radius; a compound obstacle is several
parts and its distance is the minimum over its parts.

How fcl is used, and why (python-fcl 0.7, fcl 0.7):

* A point is queried as a tiny sphere of radius :data:`PROBE_RADIUS` and the
  radius is added back.  With a zero-radius sphere fcl's GJK returns wrong
  answers for boxes and cylinder caps (e.g. distance 2.449 instead of 2.0 to a
  2 m cube from 3 m on its face normal, the nearest point reported at a
  corner); with a ball of 1 mm it is exact.  The nearest point on the obstacle
  is the same for a ball as for its centre, so nothing else changes.
* ``DistanceRequest(enable_signed_distance=True, enable_nearest_points=True)``:
  when the shapes are apart fcl returns the distance and the nearest points
  in world coordinates; when they overlap it returns minus the penetration
  depth (EPA) and, as ``nearest_points[0]``, the point of the obstacle's
  surface where the probe must leave it.  For a point inside an obstacle the
  signed distance is therefore minus the distance to the closest surface point
  (checked against analytic answers in tests/test_obstacle_distance.py), and
  ``point_on_obstacle`` is that surface point.  Exactly on the surface the
  distance is 0 (to about 1e-6 m, GJK's tolerance).
* fcl's GJK/EPA has a tolerance: distances are accurate to about 1e-5 m,
  nearest points on flat faces, edges and corners to 1e-4 m, and on curved
  surfaces (sphere, cylinder mantle) to about 1e-3 m tangentially, which
  changes the distance only to second order.
* Spheres are not given to fcl: a query ball centred exactly on a sphere's
  centre makes ``fcl.distance`` spin forever (GJK on two concentric spheres).
  A sphere's distance has a closed form anyway: with q the point of the query
  segment (a point is a segment of length 0) closest to the centre c,
  sigma = |q - c| - R - r and the surface point c + R (q - c) / |q - c|; at
  q = c exactly (no direction) the surface point is taken straight above
  the centre, c + R e_z.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import fcl
import numpy as np
from scipy.spatial.transform import Rotation

from usm_msgs_py.scenario import Obstacle, Primitive

PROBE_RADIUS = 1e-3
"""m, radius of the ball used to query a point (see the module docstring)."""

_REQUEST = dict(enable_nearest_points=True, enable_signed_distance=True)


@dataclass(frozen=True)
class ClosestPoint:
    """The closest obstacle surface point to a query.

    distance: m, signed: > 0 apart, <= 0 touching or inside (minus the depth).
    point_on_obstacle: world position of the closest surface point.
    obstacle_index: index of the obstacle in the :class:`ObstacleSet`.
    With no obstacles: distance inf, point NaN, index -1.
    """
    distance: float
    point_on_obstacle: np.ndarray
    obstacle_index: int


NO_OBSTACLE = ClosestPoint(math.inf, np.full(3, math.nan), -1)


def primitive_object(part: Primitive) -> fcl.CollisionObject:
    """The fcl collision object of one primitive, placed in ``world``."""
    if part.type == "cylinder":
        geometry = fcl.Cylinder(part.radius, part.length)
    elif part.type == "box":
        geometry = fcl.Box(*part.size)
    elif part.type == "sphere":
        geometry = fcl.Sphere(part.radius)
    else:
        raise ValueError(f"unknown primitive type {part.type!r}")
    rotation = Rotation.from_euler("xyz", part.rpy).as_matrix()
    return fcl.CollisionObject(geometry, fcl.Transform(rotation, np.asarray(part.position, float)))


def _capsule_object(a: np.ndarray, b: np.ndarray, radius: float) -> fcl.CollisionObject:
    """Segment a-b swept by ``radius`` (a sphere when a == b); fcl's capsule axis is its z."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    centre = 0.5 * (a + b)
    if length < 1e-9:
        return fcl.CollisionObject(fcl.Sphere(radius), fcl.Transform(centre))
    rotation, _ = Rotation.align_vectors([axis / length], [[0.0, 0.0, 1.0]])
    return fcl.CollisionObject(fcl.Capsule(radius, length),
                               fcl.Transform(rotation.as_matrix(), centre))


def sphere_closest(centre: np.ndarray, radius: float, a: np.ndarray, b: np.ndarray,
                   query_radius: float) -> tuple[float, np.ndarray]:
    """Signed distance and surface point of a sphere to the segment a-b swept by
    ``query_radius`` (closed form; module docstring)."""
    ab = b - a
    length2 = float(ab @ ab)
    t = 0.0 if length2 == 0.0 else min(max(float((centre - a) @ ab) / length2, 0.0), 1.0)
    offset = a + t * ab - centre
    norm = float(np.linalg.norm(offset))
    direction = offset / norm if norm > 0.0 else np.array([0.0, 0.0, 1.0])
    return norm - radius - query_radius, centre + radius * direction


class ObstacleSet:
    """The obstacles of a scenario, for distance queries in ``world``: spheres in
    closed form, the other primitives as fcl objects."""

    def __init__(self, obstacles: Sequence[Obstacle]):
        self.obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        self._parts: list[tuple[int, Primitive, fcl.CollisionObject | None]] = [
            (i, part, None if part.type == "sphere" else primitive_object(part))
            for i, obstacle in enumerate(self.obstacles) for part in obstacle.parts]

    def __len__(self) -> int:
        return len(self.obstacles)

    def _per_part(self, query: fcl.CollisionObject, inflation: float,
                  segment: tuple[np.ndarray, np.ndarray, float]) -> list[ClosestPoint]:
        """Per primitive: fcl against ``query`` (plus ``inflation``), or for a sphere the
        closed form against ``segment`` = (a, b, radius), the same shape."""
        out = []
        for index, part, obj in self._parts:
            if obj is None:
                d, point = sphere_closest(np.asarray(part.position, float), part.radius, *segment)
                out.append(ClosestPoint(float(d), point, index))
                continue
            result = fcl.DistanceResult()
            d = fcl.distance(obj, query, fcl.DistanceRequest(**_REQUEST), result) + inflation
            out.append(ClosestPoint(float(d), np.array(result.nearest_points[0], float), index))
        return out

    def _closest_to(self, query: fcl.CollisionObject, inflation: float,
                    segment: tuple[np.ndarray, np.ndarray, float]) -> ClosestPoint:
        return min(self._per_part(query, inflation, segment), key=lambda c: c.distance,
                   default=NO_OBSTACLE)

    def closest(self, point: Sequence[float]) -> ClosestPoint:
        """Closest obstacle surface point to ``point`` (world) and the signed distance.

        For a compound obstacle the minimum over its parts.  Note that for a
        point inside one part of a compound but outside another the result is
        the (negative) distance to the part containing it: parts are not merged
        into one solid.
        """
        p = np.asarray(point, float)
        probe = fcl.CollisionObject(fcl.Sphere(PROBE_RADIUS), fcl.Transform(p))
        return self._closest_to(probe, PROBE_RADIUS, (p, p, 0.0))

    def closest_parts(self, point: Sequence[float]) -> list[ClosestPoint]:
        """Closest surface point of every primitive (parts of compounds one by one), in order.

        ``obstacle_index`` names the obstacle each part belongs to.
        """
        p = np.asarray(point, float)
        return self._per_part(fcl.CollisionObject(fcl.Sphere(PROBE_RADIUS), fcl.Transform(p)),
                              PROBE_RADIUS, (p, p, 0.0))

    def capsule_closest(self, a: Sequence[float], b: Sequence[float],
                        radius: float) -> ClosestPoint:
        """Closest obstacle point to the capsule of segment a-b swept by ``radius`` (world)."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        return self._closest_to(_capsule_object(a, b, radius), 0.0, (a, b, float(radius)))

    def capsule_distance(self, a: Sequence[float], b: Sequence[float], radius: float) -> float:
        """Signed distance (m) from the capsule a-b of ``radius`` to the nearest obstacle.

        Used for the whole-body distance: one capsule per link, from joint to
        joint, with the body radius; inf with no obstacles.
        """
        return self.capsule_closest(a, b, radius).distance
