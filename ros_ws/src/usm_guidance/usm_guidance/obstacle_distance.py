"""Distances from points and link capsules to the obstacles, in closed form.

The collision-avoidance tasks of section 4.2 (eqs. 4.16-4.18) need, for each
collision avoidance point (CAP) p_CAP, the closest point p_o on the surface of
the obstacles and the distance sigma = ||p_CAP - p_o||.  The analysis needs the
whole-body distance: each link is a capsule (its centre-line segment swept by
the body radius) and its distance to the obstacles.

Everything here is in the ``world`` frame (z up).  Obstacles come from
:class:`usm_msgs_py.scenario.Obstacle`: a cylinder's axis is its own z axis
(rotated by ``rpy``, extrinsic x-y-z as in ``usm_msgs_py.convert``), a box has
full edge lengths ``size``, a sphere a radius; a compound obstacle is several
parts and its distance is the minimum over its parts (parts are not merged:
inside one part, the result is that part's depth).

**Points: the signed distance function (SDF) of each primitive, in closed form,**
in the primitive's own frame (q = R^T (p - c)):

* sphere of radius R: sigma = |q| - R, surface point R q / |q|;
* box of half edges h: outside, sigma = |q - clamp(q, -h, h)| and the surface
  point is the clamp; inside, sigma = -min_i (h_i - |q_i|), the point moved to
  the nearest face;
* cylinder of radius R and half length H, with rho = |(q_x, q_y)|:
  d_r = rho - R, d_z = |q_z| - H; outside, sigma = |(max(d_r, 0), max(d_z, 0))|,
  surface point rho clamped to R and q_z to +-H; inside, sigma = max(d_r, d_z),
  the point moved to the mantle or to the nearer end face.

Where the direction is undefined (at a sphere's centre, on a cylinder's axis,
at equal distance to two faces) the surface point is a fixed choice (local +z
for a sphere, local +x for a cylinder, the first face in x, y, z order for a
box); the distance is the same for every choice. sigma > 0 apart, 0 on the
surface, < 0 inside (minus the depth to the nearest surface point).

**Capsules (segment a-b swept by r): sigma = min_t SDF(a + t (b - a)) - r,** t in
[0, 1], per primitive. The SDF of a convex set is a convex function, so along
the segment it has one minimum (or a flat valley): the segment is sampled at 33
points, and the bracket around the best sample, which holds the minimum, is
resampled 7 times at 33 points (a factor 16 narrower each time), to 1e-10 of the
segment length. Apart, this is the exact capsule-obstacle distance; overlapping,
it is the depth of the deepest point of the axis plus r, negative.

Why not FCL: python-fcl's GJK/EPA (0.7) never returns for some queries at a
primitive's centre (a ball at a sphere's centre; a probe at a cylinder's centre
after other queries), and ignores signals while it spins. These closed forms
cost a bounded number of numpy operations, and ``tests/test_obstacle_distance.py``
checks them against analytic answers and throws random points and capsules at
the centre, the surface and deep inside of every shape (hypothesis).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from usm_msgs_py.scenario import Obstacle, Primitive

_SAMPLES = 33         # samples along a capsule's segment per pass
_PASSES = 7           # refining passes: the bracket narrows by (_SAMPLES - 1) / 2 each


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


@dataclass(frozen=True)
class CapsulePair:
    """One capsule against one primitive: ``closest`` (capsule skin to surface, signed),
    the closest point of the capsule's axis (world) and its SDF value (distance + radius)."""
    capsule: int
    closest: ClosestPoint
    axis_point: np.ndarray
    axis_distance: float


@dataclass(frozen=True)
class _Shapes:
    """All primitives of one kind, as arrays: centres (P, 3), rotations (P, 3, 3; columns
    the local axes in world), sizes (P, k: sphere R; box half edges; cylinder R, H) and
    the obstacle each belongs to (P,)."""
    kind: str
    centres: np.ndarray
    rotations: np.ndarray
    sizes: np.ndarray
    obstacle: np.ndarray

    @classmethod
    def of(cls, kind: str, parts: list[tuple[int, Primitive]]) -> _Shapes:
        def size(part: Primitive) -> list[float]:
            if kind == "sphere":
                return [part.radius]
            if kind == "box":
                return [s / 2.0 for s in part.size]
            return [part.radius, part.length / 2.0]
        return cls(kind, np.array([p.position for _, p in parts], float).reshape(-1, 3),
                   Rotation.from_euler("xyz", [p.rpy for _, p in parts]).as_matrix().reshape(-1, 3, 3),
                   np.array([size(p) for _, p in parts], float),
                   np.array([i for i, _ in parts], int))

    def sdf(self, points: np.ndarray, shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances (K, N) of ``points`` (K, N, 3, world) to the shapes of index
        ``shape`` (K,), and the surface points (K, N, 3)."""
        c, rot, size = self.centres[shape], self.rotations[shape], self.sizes[shape]
        q = np.matmul(points - c[:, None, :], rot)                     # local coordinates
        if self.kind == "sphere":
            d, local = _sphere_sdf(q, size[:, None, 0])
        elif self.kind == "box":
            d, local = _box_sdf(q, size[:, None, :])
        else:
            d, local = _cylinder_sdf(q, size[:, None, 0], size[:, None, 1])
        return d, np.matmul(local, rot.transpose(0, 2, 1)) + c[:, None, :]

    def distance(self, points: np.ndarray, shape: np.ndarray) -> np.ndarray:
        """The signed distances of :meth:`sdf` alone (cheaper: no surface points)."""
        c, size = self.centres[shape], self.sizes[shape]
        q = np.matmul(points - c[:, None, :], self.rotations[shape])
        if self.kind == "sphere":
            return np.linalg.norm(q, axis=-1) - size[:, None, 0]
        if self.kind == "box":
            excess = np.abs(q) - size[:, None, :]
            return (np.linalg.norm(np.maximum(excess, 0.0), axis=-1)
                    + np.minimum(excess.max(axis=-1), 0.0))
        d_r = np.hypot(q[..., 0], q[..., 1]) - size[:, None, 0]
        d_z = np.abs(q[..., 2]) - size[:, None, 1]
        return (np.hypot(np.maximum(d_r, 0.0), np.maximum(d_z, 0.0))
                + np.minimum(np.maximum(d_r, d_z), 0.0))


def _sphere_sdf(q: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norm = np.linalg.norm(q, axis=-1)
    unit = np.where(norm[..., None] > 0.0, q / np.where(norm > 0.0, norm, 1.0)[..., None],
                    [0.0, 0.0, 1.0])
    return norm - radius, radius[..., None] * unit


def _box_sdf(q: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    clamped = np.clip(q, -h, h)
    outside = np.linalg.norm(q - clamped, axis=-1)
    gaps = h - np.abs(q)                                    # >= 0 on every axis inside
    face = np.argmin(gaps, axis=-1)[..., None]
    to_face = q.copy()
    h_face = np.take_along_axis(np.broadcast_to(h, q.shape), face, axis=-1)
    np.put_along_axis(to_face, face, np.where(np.take_along_axis(q, face, -1) < 0.0,
                                              -h_face, h_face), axis=-1)
    inside = np.all(gaps >= 0.0, axis=-1)
    d = np.where(inside, -np.take_along_axis(gaps, face, -1)[..., 0], outside)
    return d, np.where(inside[..., None], to_face, clamped)


def _cylinder_sdf(q: np.ndarray, radius: np.ndarray, half: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    rho = np.hypot(q[..., 0], q[..., 1])
    radial = np.where(rho[..., None] > 0.0,
                      q[..., :2] / np.where(rho > 0.0, rho, 1.0)[..., None], [1.0, 0.0])
    d_r, d_z = rho - radius, np.abs(q[..., 2]) - half
    inside = (d_r <= 0.0) & (d_z <= 0.0)
    d = np.where(inside, np.maximum(d_r, d_z),
                 np.hypot(np.maximum(d_r, 0.0), np.maximum(d_z, 0.0)))
    # outside: rho clamped to the radius and z to the ends; inside: the nearer of
    # the mantle (same z) and the end face (same x, y)
    on_mantle = (d_r > 0.0) | (inside & (d_r >= d_z))
    xy = np.where(on_mantle[..., None], radius[..., None] * radial, q[..., :2])
    z = np.where(inside & ~on_mantle, np.where(q[..., 2] < 0.0, -half, half),
                 np.clip(q[..., 2], -half, half))
    return d, np.concatenate([xy, z[..., None]], axis=-1)


class ObstacleSet:
    """The obstacles of a scenario, for distance queries in ``world`` (module docstring)."""

    def __init__(self, obstacles: Sequence[Obstacle]):
        self.obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        parts = [(i, part) for i, obstacle in enumerate(self.obstacles) for part in obstacle.parts]
        for _, part in parts:
            if part.type not in ("sphere", "box", "cylinder"):
                raise ValueError(f"unknown primitive type {part.type!r}")
        self._order = [k for k, _ in sorted(enumerate(parts), key=lambda e: e[1][1].type)]
        self._shapes = [_Shapes.of(kind, [p for p in parts if p[1].type == kind])
                        for kind in ("box", "cylinder", "sphere")
                        if any(p[1].type == kind for p in parts)]

    def __len__(self) -> int:
        return len(self.obstacles)

    def closest_parts(self, point: Sequence[float]) -> list[ClosestPoint]:
        """Closest surface point of every primitive (parts of compounds one by one), in order.

        ``obstacle_index`` names the obstacle each part belongs to.
        """
        p = np.asarray(point, float).reshape(1, 1, 3)
        found = []
        for shapes in self._shapes:
            index = np.arange(len(shapes.obstacle))
            d, surface = shapes.sdf(np.broadcast_to(p, (len(index), 1, 3)), index)
            found += [ClosestPoint(float(d[j, 0]), surface[j, 0], int(shapes.obstacle[j]))
                      for j in index]
        out: list[ClosestPoint] = [NO_OBSTACLE] * len(found)
        for position, k in enumerate(self._order):        # back to the order of the parts
            out[k] = found[position]
        return out

    def closest(self, point: Sequence[float]) -> ClosestPoint:
        """Closest obstacle surface point to ``point`` (world) and the signed distance;
        for a compound obstacle the minimum over its parts."""
        return min(self.closest_parts(point), key=lambda c: c.distance, default=NO_OBSTACLE)

    def capsule_pairs(self, a: np.ndarray, b: np.ndarray,
                      radius: float | np.ndarray) -> list[CapsulePair]:
        """Every (capsule, primitive) pair: capsule k is a[k]-b[k] (M x 3 arrays, world)
        swept by ``radius`` (one, or one per capsule); signed distance, closest surface
        point and the closest point of the capsule's axis (module docstring). Ordered by
        capsule, then by primitive kind (box, cylinder, sphere)."""
        a, b = np.atleast_2d(np.asarray(a, float)), np.atleast_2d(np.asarray(b, float))
        r = np.broadcast_to(np.asarray(radius, float), (len(a),))
        pairs: list[CapsulePair] = []
        for shapes in self._shapes:
            # every (capsule, shape) pair of this kind, searched together
            seg, shape = np.divmod(np.arange(len(a) * len(shapes.obstacle)), len(shapes.obstacle))
            d, surface, t = _segment_minimum(shapes, shape, a[seg], b[seg])
            axis = a[seg] + t[:, None] * (b[seg] - a[seg])
            pairs += [CapsulePair(int(seg[k]), ClosestPoint(float(d[k] - r[seg[k]]), surface[k],
                                                            int(shapes.obstacle[shape[k]])),
                                  axis[k], float(d[k])) for k in range(len(seg))]
        pairs.sort(key=lambda pair: pair.capsule)
        return pairs

    def capsules_closest(self, a: np.ndarray, b: np.ndarray,
                         radius: float | np.ndarray) -> list[ClosestPoint]:
        """For each capsule a[k]-b[k] (M x 3 arrays, world) swept by ``radius`` (one, or
        one per capsule), the closest obstacle point and the signed distance (module
        docstring)."""
        best = [NO_OBSTACLE] * len(np.atleast_2d(a))
        for pair in self.capsule_pairs(a, b, radius):
            if pair.closest.distance < best[pair.capsule].distance:
                best[pair.capsule] = pair.closest
        return best

    def capsule_closest(self, a: Sequence[float], b: Sequence[float],
                        radius: float) -> ClosestPoint:
        """Closest obstacle point to the capsule of segment a-b swept by ``radius`` (world)."""
        return self.capsules_closest(np.asarray(a, float)[None], np.asarray(b, float)[None],
                                     radius)[0]

    def capsule_distance(self, a: Sequence[float], b: Sequence[float], radius: float) -> float:
        """Signed distance (m) from the capsule a-b of ``radius`` to the nearest obstacle.

        Used for the whole-body distance: one capsule per link, from joint to
        joint, with the body radius; inf with no obstacles.
        """
        return self.capsule_closest(a, b, radius).distance


def _segment_minimum(shapes: _Shapes, shape: np.ndarray, a: np.ndarray, b: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """min over t in [0, 1] of the SDF of shape[k] at a[k] + t (b[k] - a[k]), for K pairs at
    once: the minima (K,), their surface points (K, 3) and the minimising t (K,).
    Bracketing search (module docstring)."""
    k, n = len(a), _SAMPLES
    lo, hi = np.zeros(k), np.ones(k)
    rows = np.arange(k)
    grid = np.linspace(0.0, 1.0, n)
    for _ in range(_PASSES + 1):
        t = lo[:, None] + (hi - lo)[:, None] * grid                            # K x n
        d = shapes.distance(a[:, None, :] + t[..., None] * (b - a)[:, None, :], shape)
        best = t[rows, np.argmin(d, axis=1)]
        step = (hi - lo) / (n - 1)
        lo, hi = np.maximum(best - step, 0.0), np.minimum(best + step, 1.0)
    d, surface = shapes.sdf((a + best[:, None] * (b - a))[:, None, :], shape)
    return d[:, 0], surface[:, 0], best
