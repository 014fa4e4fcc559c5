"""Configuration controller maths (eqs. 4.7-4.15) on the default robot."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usm_guidance.configuration import (
    FRONT_FRAME,
    REAR_FRAME,
    ConfigurationController,
    ConfigurationParams,
    bending_rotation,
    reference_points,
    straight_lengths,
)
from usm_motion_control.kinematics import UsmKinematics

UPRIGHT = np.array([0.0, 0.0, 0.0, 1.0])


def test_bending_rotation_angle_and_axis():
    # LOS 90 deg to the left: k = z, gamma = pi/2, q_t rotates by c_f * pi/2 about z
    q_t = bending_rotation(np.array([0.0, 3.0, 0.0]), 0.3)
    np.testing.assert_allclose(q_t.as_rotvec(), [0.0, 0.0, 0.3 * np.pi / 2], atol=1e-12)
    # LOS 45 deg up: k = e1 x v points along -y, the rotation turns e1 upwards
    q_t = bending_rotation(np.array([1.0, 0.0, 1.0]), 1.0)
    np.testing.assert_allclose(q_t.apply([1.0, 0.0, 0.0]), [np.sqrt(0.5), 0.0, np.sqrt(0.5)],
                               atol=1e-12)
    # c_f = 1 aligns e1 with the LOS vector
    v = np.array([1.0, -2.0, 0.5])
    np.testing.assert_allclose(bending_rotation(v, 1.0).apply([1.0, 0.0, 0.0]),
                               v / np.linalg.norm(v), atol=1e-12)
    # parallel LOS: identity
    assert bending_rotation(np.array([3.0, 0.0, 0.0]), 0.3).magnitude() == 0.0


def test_reference_points_on_the_rotated_axis():
    base = np.array([1.0, 2.0, -3.0])
    r_b = Rotation.from_euler("z", 90, degrees=True)        # base x along world +y
    los = np.array([0.0, 3.0, 0.0])                          # LOS to the base's left = world -x
    front, rear = reference_points(base, r_b, los, 0.3, 1.5, 1.2)
    a = 0.3 * np.pi / 2
    # in base axes: front = 1.5 (cos a, sin a, 0), rear = -1.2 (cos a, -sin a, 0) = (-c, +s)
    np.testing.assert_allclose(r_b.inv().apply(front - base), 1.5 * np.array([np.cos(a), np.sin(a), 0]),
                               atol=1e-12)
    np.testing.assert_allclose(r_b.inv().apply(rear - base),
                               1.2 * np.array([-np.cos(a), np.sin(a), 0]), atol=1e-12)
    # both ends are displaced towards the LOS side (base +y)
    assert r_b.inv().apply(front - base)[1] > 0 and r_b.inv().apply(rear - base)[1] > 0
    # c_f = 0: straight
    front, rear = reference_points(base, r_b, los, 0.0, 1.5, 1.2)
    np.testing.assert_allclose(front, base + [0.0, 1.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(rear, base - [0.0, 1.2, 0.0], atol=1e-12)


def test_straight_lengths_from_urdf(urdf):
    kin = UsmKinematics(urdf)
    front, rear = straight_lengths(kin)
    # default robot: base at the centre of link_4 (0.4 m), 3 x 0.3 m + 0.4 m to each tip
    assert front == pytest.approx(1.5) and rear == pytest.approx(1.5)


def _run(urdf, params, los, steps=400, dt=0.05):
    ctrl = ConfigurationController(UsmKinematics(urdf), params)
    q = np.zeros(8)
    for _ in range(steps):
        q, qdot = ctrl.step(np.zeros(3), UPRIGHT, q, los, dt)
    return ctrl, q, qdot


def test_zero_curve_factor_keeps_straight(urdf):
    _, q, qdot = _run(urdf, ConfigurationParams(curve_factor=0.0), np.array([1.0, 2.0, -1.0]), 20)
    np.testing.assert_allclose(q, 0.0, atol=1e-9)
    np.testing.assert_allclose(qdot, 0.0, atol=1e-9)


def test_disabled_holds_zero(urdf):
    ctrl = ConfigurationController(UsmKinematics(urdf), ConfigurationParams(enabled=False))
    q, qdot = ctrl.step(np.zeros(3), UPRIGHT, np.full(8, 0.3), np.array([0.0, 3.0, 0.0]), 0.05)
    assert np.all(q == 0.0) and np.all(qdot == 0.0)


def test_bends_towards_the_los_and_converges(urdf):
    los = np.array([1.0, 3.0, 0.0])                          # path to the left, in the xy plane
    ctrl, q, qdot = _run(urdf, ConfigurationParams(curve_factor=0.3, k_ik=0.5), los)
    kin = ctrl.kin
    kin.update(np.zeros(3), UPRIGHT, q)
    # L_f = L_r = the straight length, so a point at that distance on the rotated axis
    # is just out of reach of a bent chain: the damped CLIK settles with each tip on
    # the rotated axis (direction within 1 deg), a few percent short of it.
    bend = np.degrees(0.3 * np.arctan2(3.0, 1.0))
    f, r = kin.position(FRONT_FRAME), kin.position(REAR_FRAME)
    assert np.degrees(np.arctan2(f[1], f[0])) == pytest.approx(bend, abs=1.0)
    assert np.degrees(np.arctan2(r[1], -r[0])) == pytest.approx(bend, abs=1.0)
    assert np.linalg.norm(f) == pytest.approx(ctrl.front_length, rel=0.05)
    assert np.linalg.norm(r) == pytest.approx(ctrl.rear_length, rel=0.05)
    assert kin.position(FRONT_FRAME)[1] > 0.1 and kin.position(REAR_FRAME)[1] > 0.1
    # planar turn: the pitch joints (odd: joint_1, 3, 5, 7) stay at zero, yaw joints bend
    np.testing.assert_allclose(q[0::2], 0.0, atol=1e-6)
    assert np.max(np.abs(q[1::2])) > 0.05
    np.testing.assert_allclose(qdot, 0.0, atol=1e-3)
    assert np.all(q >= kin.lower) and np.all(q <= kin.upper)


def test_climbing_los_bends_in_the_vertical_plane(urdf):
    los = np.array([2.0, 0.0, 2.0])
    ctrl, q, _ = _run(urdf, ConfigurationParams(curve_factor=0.3), los, steps=300)
    ctrl.kin.update(np.zeros(3), UPRIGHT, q)
    assert ctrl.kin.position(FRONT_FRAME)[2] > 0.1 and ctrl.kin.position(REAR_FRAME)[2] > 0.1
    np.testing.assert_allclose(q[1::2], 0.0, atol=1e-6)


def test_joint_acceleration_limit_bounds_the_change_of_the_rates(urdf):
    """max_joint_acceleration: qdot_ref changes by at most a dt per tick, from rest, and the
    body still bends to the same shape."""
    los = np.array([1.0, 3.0, 0.0])
    ctrl = ConfigurationController(UsmKinematics(urdf), ConfigurationParams(max_joint_acceleration=0.2))
    q, rates = np.zeros(8), [np.zeros(8)]
    for _ in range(600):
        q, qdot = ctrl.step(np.zeros(3), UPRIGHT, q, los, 0.05)
        rates.append(qdot)
    assert np.max(np.abs(np.diff(rates, axis=0))) <= 0.2 * 0.05 + 1e-12
    _, q_free, _ = _run(urdf, ConfigurationParams(), los)
    np.testing.assert_allclose(q, q_free, atol=1e-3)
