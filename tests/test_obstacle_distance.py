"""Closest points and distances from python-fcl against analytic answers (section 4.2)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import examples
from usm_guidance.obstacle_distance import ObstacleSet
from usm_msgs_py.scenario import Obstacle, Primitive

DIST_TOL = 1e-5       # fcl GJK/EPA tolerance
POINT_TOL = 1e-4     # flat faces, edges, corners
CURVED_TOL = 3e-3    # sphere and cylinder mantle: GJK's tangential error (second order in distance)


def single(part: Primitive) -> ObstacleSet:
    return ObstacleSet([Obstacle(parts=(part,))])


SPHERE = Primitive("sphere", (1.0, 2.0, -3.0), radius=0.5)
CYLINDER = Primitive("cylinder", (2.0, 0.0, -1.0), radius=0.5, length=4.0)   # z from -3 to 1
BOX = Primitive("box", (0.0, 0.0, 0.0), size=(2.0, 4.0, 6.0))                 # half 1, 2, 3


@pytest.mark.parametrize("point, distance, surface", [
    # sphere: radial direction
    ((1.0, 2.0, -1.0), 1.5, (1.0, 2.0, -2.5)),
    ((4.0, 6.0, -3.0), 4.5, (1.3, 2.4, -3.0)),
    ((1.2, 2.0, -3.0), -0.3, (1.5, 2.0, -3.0)),
])
def test_sphere(point, distance, surface):
    c = single(SPHERE).closest(point)
    assert c.distance == pytest.approx(distance, abs=DIST_TOL)
    np.testing.assert_allclose(c.point_on_obstacle, surface, atol=CURVED_TOL)
    assert c.obstacle_index == 0


@pytest.mark.integration
def test_a_query_at_a_sphere_centre_returns():
    """fcl's GJK spins forever on concentric spheres; spheres are closed forms here.
    Run in a child process, so that a regression fails this test instead of hanging
    the suite."""
    import subprocess
    import sys
    code = ("from usm_guidance.obstacle_distance import ObstacleSet\n"
            "from usm_msgs_py.scenario import Obstacle, Primitive\n"
            "s = ObstacleSet([Obstacle(parts=(Primitive('sphere', (1.0, 2.0, -3.0), radius=1.0),))])\n"
            "c = s.closest((1.0, 2.0, -3.0))\n"
            "k = s.capsule_closest((0.0, 2.0, -3.0), (2.0, 2.0, -3.0), 0.085)\n"
            "print(c.distance, *c.point_on_obstacle, k.distance)\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    d, x, y, z, capsule = map(float, run.stdout.split())
    assert d == -1.0 and (x, y, z) == (1.0, 2.0, -2.0)         # straight above the centre
    assert capsule == pytest.approx(-1.085)


def test_sphere_closed_form_against_brute_force_for_points_and_capsules():
    """Random points and capsules, centres and surfaces included: the distance is the
    minimum over densely sampled points of the segment, minus the radii."""
    rng = np.random.default_rng(3)
    obstacles = single(SPHERE)
    centre, radius = np.array(SPHERE.position), SPHERE.radius
    cases = [(centre, centre), (centre + [0.5, 0.0, 0.0], centre + [0.5, 0.0, 0.0]),
             (centre - [1.0, 0.0, 0.0], centre + [1.0, 0.0, 0.0])]
    cases += [(centre + rng.normal(size=3), centre + rng.normal(size=3)) for _ in range(200)]
    for a, b in cases:
        samples = a + np.linspace(0.0, 1.0, 20001)[:, None] * (b - a)
        nearest = np.min(np.linalg.norm(samples - centre, axis=1))
        c = obstacles.capsule_closest(a, b, 0.085)
        assert c.distance == pytest.approx(nearest - radius - 0.085, abs=1e-6)
        assert np.linalg.norm(c.point_on_obstacle - centre) == pytest.approx(radius)
        p = obstacles.closest(a)
        assert p.distance == pytest.approx(np.linalg.norm(a - centre) - radius, abs=1e-12)


@pytest.mark.parametrize("point, distance, surface", [
    ((5.0, 0.0, 0.0), 2.5, (2.5, 0.0, 0.0)),              # side
    ((2.0, -3.0, -2.0), 2.5, (2.0, -0.5, -2.0)),          # side, other direction
    ((2.1, 0.2, 3.0), 2.0, (2.1, 0.2, 1.0)),              # top cap
    ((2.0, 0.0, -4.5), 1.5, (2.0, 0.0, -3.0)),            # bottom cap
    ((5.5, 0.0, 5.0), 5.0, (2.5, 0.0, 1.0)),              # rim: sqrt(3^2 + 4^2)
    ((2.3, 0.0, -1.0), -0.2, (2.5, 0.0, -1.0)),           # inside, nearer the side
    ((2.0, 0.1, 0.8), -0.2, (2.0, 0.1, 1.0)),             # inside, nearer the cap
])
def test_cylinder(point, distance, surface):
    c = single(CYLINDER).closest(point)
    assert c.distance == pytest.approx(distance, abs=DIST_TOL)
    np.testing.assert_allclose(c.point_on_obstacle, surface, atol=CURVED_TOL)


@pytest.mark.parametrize("point, distance, surface", [
    ((3.0, 0.5, 1.0), 2.0, (1.0, 0.5, 1.0)),               # face
    ((0.0, -2.5, 0.0), 0.5, (0.0, -2.0, 0.0)),             # face
    ((4.0, 6.0, 0.5), 5.0, (1.0, 2.0, 0.5)),               # edge: sqrt(3^2 + 4^2)
    ((2.0, 4.0, 5.0), 3.0, (1.0, 2.0, 3.0)),               # corner: sqrt(1 + 4 + 4)
    ((0.7, 0.0, 0.0), -0.3, (1.0, 0.0, 0.0)),              # inside, nearest face x
    ((0.0, 0.0, -2.9), -0.1, (0.0, 0.0, -3.0)),            # inside, nearest face -z
])
def test_box(point, distance, surface):
    c = single(BOX).closest(point)
    assert c.distance == pytest.approx(distance, abs=DIST_TOL)
    np.testing.assert_allclose(c.point_on_obstacle, surface, atol=POINT_TOL)


def test_rotated_horizontal_cylinder():
    """A cylinder lying along world y (rotated about x by pi/2), as in the cluttered course."""
    cyl = Primitive("cylinder", (0.0, 0.0, 2.0), rpy=(math.pi / 2, 0.0, 0.0), radius=0.5, length=6.0)
    s = single(cyl)
    c = s.closest((0.0, 1.0, 0.0))                 # below the axis
    assert c.distance == pytest.approx(1.5, abs=DIST_TOL)
    np.testing.assert_allclose(c.point_on_obstacle, (0.0, 1.0, 1.5), atol=CURVED_TOL)
    c = s.closest((0.0, 5.0, 2.0))                 # beyond the end cap at y = 3
    assert c.distance == pytest.approx(2.0, abs=DIST_TOL)
    np.testing.assert_allclose(c.point_on_obstacle, (0.0, 3.0, 2.0), atol=POINT_TOL)


def test_rotated_box_corner():
    rot = Rotation.from_euler("xyz", (0.3, -0.2, 0.9))
    box = Primitive("box", (1.0, -2.0, 0.5), rpy=(0.3, -0.2, 0.9), size=(2.0, 1.0, 0.5))
    corner_local = np.array([1.0, 0.5, 0.25])
    direction = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)   # outward from the corner's octant
    point = np.array(box.position) + rot.apply(corner_local + 0.7 * direction)
    c = single(box).closest(point)
    assert c.distance == pytest.approx(0.7, abs=DIST_TOL)
    np.testing.assert_allclose(c.point_on_obstacle, np.array(box.position) + rot.apply(corner_local),
                               atol=POINT_TOL)


def test_compound_is_min_over_parts_and_indexes_obstacles():
    compound = Obstacle(parts=(
        Primitive("box", (0.0, 0.0, 0.0), size=(1.0, 1.0, 1.0)),
        Primitive("cylinder", (3.0, 0.0, 0.0), radius=0.5, length=2.0),
    ), compound=True)
    far_sphere = Obstacle(parts=(Primitive("sphere", (0.0, 10.0, 0.0), radius=1.0),))
    s = ObstacleSet([far_sphere, compound])
    c = s.closest((4.5, 0.0, 0.0))                 # nearest the cylinder part: 1.0
    assert c.obstacle_index == 1
    assert c.distance == pytest.approx(1.0, abs=DIST_TOL)
    np.testing.assert_allclose(c.point_on_obstacle, (3.5, 0.0, 0.0), atol=CURVED_TOL)
    c = s.closest((-2.0, 0.0, 0.0))                # nearest the box part: 1.5
    assert c.obstacle_index == 1
    assert c.distance == pytest.approx(1.5, abs=DIST_TOL)
    parts = s.closest_parts((-2.0, 0.0, 0.0))      # every primitive, in order
    assert [p.obstacle_index for p in parts] == [0, 1, 1]
    assert [round(p.distance, 4) for p in parts] == [round(math.hypot(2.0, 10.0) - 1.0, 4), 1.5, 4.5]
    c = s.closest((0.0, 8.0, 0.0))                 # nearest the sphere
    assert c.obstacle_index == 0
    assert c.distance == pytest.approx(1.0, abs=DIST_TOL)


def test_capsule_distance():
    s = single(BOX)
    # vertical segment above the top face, radius 0.1: 2 - 0.1
    assert s.capsule_distance((0.0, 0.0, 5.0), (0.0, 0.0, 6.0), 0.1) == pytest.approx(1.9, abs=1e-4)
    # horizontal segment beside the x face, parallel to it
    assert s.capsule_distance((1.5, -1.0, 0.0), (1.5, 1.0, 0.0), 0.085) == pytest.approx(0.415, abs=1e-4)
    # segment pointing at the face: its nearer end counts
    assert s.capsule_distance((4.0, 0.0, 0.0), (2.0, 0.0, 0.0), 0.2) == pytest.approx(0.8, abs=1e-4)
    # a degenerate segment is a ball
    assert s.capsule_distance((3.0, 0.0, 0.0), (3.0, 0.0, 0.0), 0.5) == pytest.approx(1.5, abs=1e-4)
    # through the box: signed, minus (the depth of the deepest axis point + r): the
    # centre is 1 m from the x faces
    assert s.capsule_distance((-3.0, 0.0, 0.0), (3.0, 0.0, 0.0), 0.1) == pytest.approx(-1.1, abs=1e-9)
    # several capsules at once, each with its own radius, give the same answers
    many = s.capsules_closest(np.array([[0.0, 0.0, 5.0], [4.0, 0.0, 0.0]]),
                              np.array([[0.0, 0.0, 6.0], [2.0, 0.0, 0.0]]), np.array([0.1, 0.2]))
    assert [c.distance for c in many] == pytest.approx([1.9, 0.8], abs=1e-9)


def test_no_obstacles():
    s = ObstacleSet([])
    assert len(s) == 0
    c = s.closest((0.0, 0.0, 0.0))
    assert math.isinf(c.distance) and c.obstacle_index == -1
    assert math.isinf(s.capsule_distance((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.1))


# -- property-based: every query shape against every obstacle shape (issue 16) --------------
import faulthandler  # noqa: E402

from hypothesis import HealthCheck, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

QUERY_BOUND = 2.0     # s: a query that has not returned by then kills the test process


def point_signed_distance(part: Primitive, p: np.ndarray) -> float:
    """Reference signed distance of a point to a primitive, in closed form in its frame."""
    c = np.asarray(part.position, float)
    if part.type == "sphere":
        return float(np.linalg.norm(p - c)) - part.radius
    local = Rotation.from_euler("xyz", part.rpy).inv().apply(p - c)
    if part.type == "box":
        q = np.abs(local) - np.asarray(part.size) / 2.0
        return float(np.linalg.norm(np.maximum(q, 0.0)) + min(max(q.max(), -np.inf), 0.0))
    radial = math.hypot(local[0], local[1]) - part.radius
    axial = abs(local[2]) - part.length / 2.0
    outside = math.hypot(max(radial, 0.0), max(axial, 0.0))
    return outside + min(max(radial, axial), 0.0)


def _special_points(part: Primitive, rng_unit: np.ndarray) -> list[np.ndarray]:
    """The centre, a point on the surface and one deep inside, for ``part``."""
    c = np.asarray(part.position, float)
    rot = Rotation.from_euler("xyz", part.rpy)
    if part.type == "sphere":
        return [c, c + part.radius * rng_unit, c + 0.5 * part.radius * rng_unit]
    if part.type == "box":
        half = np.asarray(part.size) / 2.0
        face = half * np.sign(rng_unit + 1e-12) * (np.abs(rng_unit) == np.abs(rng_unit).max())
        face = np.where(face == 0.0, half * rng_unit * 0.5, face)
        return [c, c + rot.apply(face), c + rot.apply(0.5 * half * rng_unit)]
    mantle = np.array([part.radius, 0.0, 0.25 * part.length * rng_unit[2]])
    return [c, c + rot.apply(mantle), c + rot.apply(0.3 * mantle)]


primitives = st.one_of(
    st.builds(lambda p, r: Primitive("sphere", p, radius=r),
              st.tuples(*[st.floats(-3, 3)] * 3), st.floats(0.05, 2.0)),
    st.builds(lambda p, rpy, s: Primitive("box", p, rpy, size=s),
              st.tuples(*[st.floats(-3, 3)] * 3), st.tuples(*[st.floats(-3.2, 3.2)] * 3),
              st.tuples(*[st.floats(0.05, 3.0)] * 3)),
    st.builds(lambda p, rpy, r, h: Primitive("cylinder", p, rpy, radius=r, length=h),
              st.tuples(*[st.floats(-3, 3)] * 3), st.tuples(*[st.floats(-3.2, 3.2)] * 3),
              st.floats(0.05, 2.0), st.floats(0.1, 4.0)))
obstacles = st.one_of(st.builds(lambda p: Obstacle(parts=(p,)), primitives),
                      st.builds(lambda ps: Obstacle(parts=tuple(ps), compound=True),
                                st.lists(primitives, min_size=2, max_size=3)))
units = st.tuples(*[st.floats(-1, 1)] * 3).map(np.array).filter(
    lambda u: np.linalg.norm(u) > 0.1).map(lambda u: u / np.linalg.norm(u))


def _query_point(obstacle: Obstacle, unit: np.ndarray, which: int, free: tuple) -> np.ndarray:
    specials = [p for part in obstacle.parts for p in _special_points(part, unit)]
    return np.array(free, float) if which >= len(specials) else specials[which]


def _bounded(query):
    """``query()`` with the process killed if it has not returned within QUERY_BOUND s
    (faulthandler's watchdog is a C thread: it works while fcl holds the GIL)."""
    faulthandler.dump_traceback_later(QUERY_BOUND, exit=True)
    try:
        return query()
    finally:
        faulthandler.cancel_dump_traceback_later()


PROPERTY = settings(max_examples=examples(300), deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])


@PROPERTY
@given(obstacles, units, st.integers(0, 12), st.tuples(*[st.floats(-6, 6)] * 3))
def test_point_distance_always_returns_and_agrees_with_closed_form(obstacle, unit, which, free):
    p = _query_point(obstacle, unit, which, free)
    c = _bounded(lambda: ObstacleSet([obstacle]).closest(p))
    reference = [point_signed_distance(part, p) for part in obstacle.parts]
    assert math.isfinite(c.distance) and np.all(np.isfinite(c.point_on_obstacle))
    inside = [d for d in reference if d <= 0.0]
    # a compound is the minimum over its parts (module docstring): inside a part,
    # that part's depth; parts are not merged
    assert c.distance == pytest.approx(min(reference), abs=CURVED_TOL)
    assert (c.distance <= DIST_TOL) == bool(inside) or abs(min(reference)) < CURVED_TOL


@PROPERTY
@given(obstacles, units, st.integers(0, 12), st.integers(0, 12),
       st.tuples(*[st.floats(-6, 6)] * 3), st.floats(0.01, 0.3))
def test_capsule_distance_always_returns_and_agrees_with_sampling(obstacle, unit, i, j, free,
                                                                   radius):
    a = _query_point(obstacle, unit, i, free)
    b = _query_point(obstacle, -unit, j, tuple(-x for x in free))
    d = _bounded(lambda: ObstacleSet([obstacle]).capsule_distance(a, b, radius))
    assert math.isfinite(d)
    samples = np.linspace(0.0, 1.0, 401)[:, None] * (b - a) + a
    reference = min(point_signed_distance(part, s) for part in obstacle.parts for s in samples)
    step = float(np.linalg.norm(b - a)) / 400
    if reference - radius > CURVED_TOL + step:          # apart: the distance itself
        assert d == pytest.approx(reference - radius, abs=CURVED_TOL + step)
    elif reference - radius < -(CURVED_TOL + step):     # overlapping: negative
        assert d < 0.0


def _fcl_object(part: Primitive):
    import fcl
    geometry = {"sphere": lambda: fcl.Sphere(part.radius), "box": lambda: fcl.Box(*part.size),
                "cylinder": lambda: fcl.Cylinder(part.radius, part.length)}[part.type]()
    rotation = Rotation.from_euler("xyz", part.rpy).as_matrix()
    return fcl.CollisionObject(geometry, fcl.Transform(rotation, np.asarray(part.position, float)))


@settings(max_examples=examples(200), deadline=None, derandomize=True)
@given(primitives, st.tuples(*[st.floats(-6, 6)] * 3), st.tuples(*[st.floats(-6, 6)] * 3),
       st.floats(0.01, 0.3))
def test_closed_forms_agree_with_fcl_where_the_shapes_are_apart(part, p, q, radius):
    """python-fcl as the outside reference, on separated shapes only: there it runs GJK,
    which terminates; its EPA (penetration) is what hangs at a centre."""
    import fcl
    p, q = np.array(p), np.array(q)
    capsule = ObstacleSet([Obstacle(parts=(part,))]).capsule_distance(p, q, radius)
    assume(capsule > 0.2)
    axis = q - p
    length = float(np.linalg.norm(axis))
    assume(length > 1e-3)
    turn, _ = Rotation.align_vectors([axis / length], [[0.0, 0.0, 1.0]])
    query = fcl.CollisionObject(fcl.Capsule(radius, length),
                                fcl.Transform(turn.as_matrix(), 0.5 * (p + q)))
    reference = _bounded(lambda: fcl.distance(_fcl_object(part), query, fcl.DistanceRequest(),
                                              fcl.DistanceResult()))
    assert capsule == pytest.approx(reference, abs=CURVED_TOL)
