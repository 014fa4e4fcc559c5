"""Whole-body clearance tasks (usm_guidance.whole_body): moving CAPs on the link capsules.

* The moving CAP's row n^T J_p zeta equals the finite-difference rate of the
  true capsule distance (the envelope theorem), outside and inside an obstacle.
* The point Jacobian of UsmKinematics matches finite differences of a point
  carried by a link.
* Only pairs within ``influence`` get a task; joint-limit tasks bound q.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usm_guidance.obstacle_distance import ObstacleSet
from usm_guidance.whole_body import (
    body_segments,
    clearance_task,
    joint_limit_tasks,
    link_clearances,
    min_body_distance,
)
from usm_msgs_py.scenario import Obstacle, Primitive


def _moved(position, rot, q, zeta, eps):
    return (position + rot.apply(zeta[:3]) * eps, rot * Rotation.from_rotvec(zeta[3:6] * eps),
            q + zeta[6:] * eps)


def test_point_jacobian_matches_finite_differences(kin):
    rng = np.random.default_rng(2)
    position, rot = np.array([0.2, -0.1, 0.3]), Rotation.from_euler("xyz", (0.2, -0.1, 0.4))
    q = rng.uniform(-0.5, 0.5, kin.n_joints)
    kin.update(position, rot.as_quat(), q)
    R, p = kin.pose("link_5")
    offset = np.array([0.1, 0.03, -0.02])                  # in link_5's axes
    J = kin.point_jacobian("link_5", p + R @ offset)
    eps = 1e-6
    for _ in range(3):
        zeta = rng.normal(size=6 + kin.n_joints)
        ends = []
        for sign in (1, -1):
            pp, rr, qq = _moved(position, rot, q, zeta, sign * eps)
            kin.update(pp, rr.as_quat(), qq)
            R2, p2 = kin.pose("link_5")
            ends.append(p2 + R2 @ offset)
        np.testing.assert_allclose(J @ zeta, (ends[0] - ends[1]) / (2 * eps), atol=1e-6)


@pytest.mark.parametrize("centre", [(0.0, 0.45, -0.05),     # apart: 0.45 m beside link_4
                                    (0.0, 0.12, 0.0)])      # overlapping the body
def test_moving_cap_rate_is_the_capsule_distance_rate(kin, centre):
    rng = np.random.default_rng(5)
    position, rot = np.zeros(3), Rotation.from_euler("xyz", (0.05, 0.1, -0.2))
    q = rng.uniform(-0.3, 0.3, kin.n_joints)
    kin.update(position, rot.as_quat(), q)
    _, mid = kin.pose("link_4")
    obstacles = ObstacleSet([Obstacle(parts=(Primitive("sphere", tuple(mid + centre), radius=0.2),))])
    pairs = [c for c in link_clearances(kin, obstacles, influence=5.0) if c.link == "link_4"]
    assert len(pairs) == 1
    task = clearance_task(kin, pairs[0], d_min=0.15, gain=1.0)
    assert (task.value < 0.0) == (centre[1] < 0.3)

    def link_distance(state) -> float:
        pp, rr, qq = state
        kin.update(pp, rr.as_quat(), qq)
        a, b, radii = body_segments(kin)
        k = [c.link for c in kin.link_cylinders].index("link_4")
        return obstacles.capsule_distance(a[k], b[k], radii[k])

    eps = 1e-6
    for _ in range(4):
        zeta = rng.normal(size=6 + kin.n_joints)
        fd = (link_distance(_moved(position, rot, q, zeta, eps))
              - link_distance(_moved(position, rot, q, zeta, -eps))) / (2 * eps)
        assert np.ravel(task.jacobian) @ zeta == pytest.approx(fd, abs=1e-4 * np.linalg.norm(zeta))


def test_only_pairs_within_influence_get_a_task(kin):
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    near = Primitive("cylinder", (0.0, 0.6, 0.0), radius=0.2, length=1.0)
    far = Primitive("sphere", (0.0, -8.0, 0.0), radius=0.5)
    obstacles = ObstacleSet([Obstacle(parts=(near,)), Obstacle(parts=(far,))])
    pairs = link_clearances(kin, obstacles, influence=1.0)
    assert pairs and {c.closest.obstacle_index for c in pairs} == {0}
    assert min(c.closest.distance for c in pairs) == pytest.approx(
        min_body_distance(kin, obstacles))
    assert min_body_distance(kin, ObstacleSet([])) == float("inf")


def test_joint_limit_tasks_bound_every_joint(kin):
    q = np.linspace(-1.0, 1.0, kin.n_joints)
    tasks = joint_limit_tasks(kin, q, margin=0.05, gain=2.0)
    assert [t.name for t in tasks] == kin.joint_names
    for k, t in enumerate(tasks):
        assert np.ravel(t.jacobian)[6 + k] == 1.0 and np.count_nonzero(t.jacobian) == 1
        assert t.lower == pytest.approx(kin.lower[k] + 0.05)
        assert t.upper == pytest.approx(kin.upper[k] - 0.05)
        assert t.allowed_rates() == pytest.approx((2.0 * (t.lower - q[k]), 2.0 * (t.upper - q[k])))
