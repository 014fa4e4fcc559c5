"""Dynamic controller (eqs. 3.6-3.7) and the added-mass estimate, without ROS."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import InProcessProbe
from usm_motion_control.added_mass import AddedMassModel
from usm_motion_control.dynamic_control import BodyVelocityController, VelocityGains
from usm_motion_control.kinematics import UsmKinematics
from usm_sim.description import default_description_path, load_description

DT_NS = 50_000_000          # 20 Hz control tick
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def test_signs_and_inertia_of_eq_3_6_3_7():
    M = np.diag([70.0, 140.0, 140.0, 0.25, 100.0, 100.0])
    c = BodyVelocityController(VelocityGains(kp=np.full(6, 2.0), ki=np.full(6, 1.0)))
    out = c.update(0, np.array([0.5, 0, 0, 0, 0, 0.1]), np.zeros(6), M)
    # first tick: no time step, so only K_P (V_ref - V): positive error -> positive wrench
    np.testing.assert_allclose(out.acceleration, [1.0, 0, 0, 0, 0, 0.2])
    np.testing.assert_allclose(out.wrench, M @ out.acceleration)
    out = c.update(DT_NS, np.array([0.5, 0, 0, 0, 0, 0.1]), np.array([0.6, 0, 0, 0, 0, 0]), M)
    # second tick: the integral of V_ref - V over 50 ms; reference constant -> no feedforward
    np.testing.assert_allclose(out.integral, [-0.005, 0, 0, 0, 0, 0.005])
    np.testing.assert_allclose(out.acceleration, 2.0 * out.error + 1.0 * out.integral)


def test_reference_derivative_is_clipped_and_optional():
    M = np.eye(6)
    gains = VelocityGains(kp=np.zeros(6), ki=np.zeros(6), accel_limit=np.full(6, 0.4))
    c = BodyVelocityController(gains)
    c.update(0, np.zeros(6), np.zeros(6), M)
    out = c.update(DT_NS, np.array([0.01, 0.5, 0, 0, 0, 0]), np.zeros(6), M)
    np.testing.assert_allclose(out.acceleration[:2], [0.2, 0.4])     # 0.01/0.05 and clipped
    c = BodyVelocityController(VelocityGains(kp=np.zeros(6), ki=np.zeros(6),
                                             reference_feedforward=False))
    c.update(0, np.zeros(6), np.zeros(6), M)
    assert np.all(c.update(DT_NS, np.full(6, 0.5), np.zeros(6), M).acceleration == 0.0)


def test_integral_is_clamped_and_held_when_saturated():
    M = np.eye(6)
    c = BodyVelocityController(VelocityGains(kp=np.ones(6), ki=np.ones(6),
                                             integral_limit=np.full(6, 0.1)))
    for k in range(200):
        out = c.update(k * DT_NS, np.full(6, 1.0), np.zeros(6), M)
    np.testing.assert_allclose(out.integral, 0.1)
    c = BodyVelocityController(VelocityGains(kp=np.ones(6), ki=np.ones(6)))
    for k in range(200):
        out = c.update(k * DT_NS, np.full(6, 1.0), np.zeros(6), M, wrench_limit=np.full(6, 0.5))
    assert np.all(out.integral == 0.0)   # the wrench (K_P e = 1) is beyond the limit from the start


def test_gap_and_repeated_stamp_do_not_integrate():
    c = BodyVelocityController()
    c.update(0, np.ones(6), np.zeros(6), np.eye(6))
    out = c.update(0, np.ones(6), np.zeros(6), np.eye(6))
    assert np.all(out.integral == 0.0)
    out = c.update(5_000_000_000, np.ones(6), np.zeros(6), np.eye(6))
    assert np.all(out.integral == 0.0)


def surge_step(gains: VelocityGains, seconds: float = 15.0) -> np.ndarray:
    """Surge response of a 1-DOF plant with the simulator's surge drag, 151 |u| u N."""
    M, drag, dt = 71.5, 151.0, 0.002
    c = BodyVelocityController(gains)
    u, history = 0.0, []
    ref = np.array([0.5, 0, 0, 0, 0, 0])
    per_tick = int(round(DT_NS * 1e-9 / dt))
    for k in range(int(seconds / (DT_NS * 1e-9))):
        tau = c.update(k * DT_NS, ref, np.array([u, 0, 0, 0, 0, 0]), M * np.eye(6)).wrench[0]
        tau = np.clip(tau, -80.0, 80.0)         # two surge thrusters
        for _ in range(per_tick):
            u += dt * (tau - drag * abs(u) * u) / M
        history.append(u)
    return np.array(history)


def test_defaults_settle_a_surge_step_where_table_5_1_leaves_an_offset():
    u = surge_step(VelocityGains())
    t = np.arange(1, len(u) + 1) * DT_NS * 1e-9
    outside = np.nonzero(np.abs(u - 0.5) > 0.05)[0]
    assert t[outside[-1]] < 10.0                 # within 10 % well before 15 s
    thesis = surge_step(VelocityGains(kp=np.array([0.5, 0.5, 0.5, 0.13, 0.12, 0.12]),
                                      ki=np.array([0.0, 0.0, 0.0, 0.13, 0.13, 0.13])), 40.0)
    # no translational integral: 0.5 * 71.5 (0.5 - u) = 151 u^2 -> u = 0.245 (51 % short)
    assert thesis[-1] == pytest.approx(0.245, abs=0.005)


def test_added_mass_of_the_straight_robot(urdf):
    kin = UsmKinematics(urdf)
    kin.update(np.array([1.0, 2.0, -3.0]), IDENTITY, np.zeros(8))
    model = AddedMassModel(urdf)
    desc = load_description(default_description_path())
    lengths = np.array(desc.link_lengths)
    V = np.pi * desc.radius ** 2 * lengths
    rho = 1000.0
    M = model.matrix(kin)
    assert M[0, 0] == pytest.approx(0.05 * rho * V.sum())
    assert M[1, 1] == pytest.approx(rho * V.sum()) and M[2, 2] == pytest.approx(rho * V.sum())
    assert M[3, 3] == pytest.approx(0.0, abs=1e-12)
    x = np.array([kin.position(f"link_{i}")[0] - 1.0 for i in range(9)])
    assert M[5, 5] == pytest.approx(np.sum(rho * V * (lengths ** 2 / 12 + x ** 2)))
    np.testing.assert_allclose(M, M.T, atol=1e-9)


def test_added_mass_depends_on_the_configuration(urdf):
    kin, model = UsmKinematics(urdf), AddedMassModel(urdf)
    kin.update(np.zeros(3), IDENTITY, np.array([0.0, 0.8, 0.0, 0.8, 0.0, -0.8, 0.0, -0.8]))
    M = model.matrix(kin)
    assert np.all(np.linalg.eigvalsh(M) > -1e-9)
    assert M[0, 0] > 0.05 * 1000.0 * np.pi * 0.085 ** 2 * 3.0 * 1.5   # bent: sideways strips surge
    assert abs(M[0, 5]) > 1e-3 or abs(M[0, 1]) > 1e-3                  # coupling appears


# -- the dynamic_controller node over DDS -----------------------------------------------------------
def test_dynamic_controller_node(nodes, urdf):
    import time

    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import TwistStamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from usm_msgs_py import contract
    from usm_msgs_py.convert import (
        joint_state_to_msg,
        odometry_to_msg,
        time_from_msg,
        twist_stamped_to_msg,
        wrench_from_msg,
    )

    nodes.start("dynamic_controller", "--ros-args", "-p", "status_period:=0.0", "-p", "kp:=[1.0, 1.0, 1.0, 0.5, 0.5, 0.5]",
                "-p", "ki:=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]")
    probe = InProcessProbe("dynamic_probe")
    node, executor = probe.node, probe.executor
    wrench: dict[int, np.ndarray] = {}
    stamps: list[int] = []
    pub_description = node.create_publisher(String, contract.ROBOT_DESCRIPTION, contract.LATCHED_QOS)
    pub_description.publish(String(data=urdf))
    pub_cmd = node.create_publisher(TwistStamped, contract.CMD_VEL, contract.COMMAND_QOS)
    pub_odom = node.create_publisher(Odometry, contract.ODOM, contract.STATE_QOS)
    pub_joints = node.create_publisher(JointState, contract.JOINT_STATES, contract.STATE_QOS)
    node.create_subscription(
        WrenchStamped, contract.WRENCH_CMD,
        lambda m: (stamps.append(time_from_msg(m.header.stamp)),
                   wrench.__setitem__(time_from_msg(m.header.stamp), wrench_from_msg(m.wrench))),
        contract.COMMAND_QOS)
    statuses: list[tuple[int, bytes, str]] = []       # (stamp, level, message): every answer has one
    node.create_subscription(
        DiagnosticArray, contract.STATUS,
        lambda m: statuses.extend((time_from_msg(m.header.stamp), s.level, s.message)
                                  for s in m.status if s.name == "dynamic_controller"),
        contract.STATUS_QOS)

    def spin_until(condition, timeout=20.0):
        deadline = time.monotonic() + timeout
        while not condition() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return condition()

    kin, model = UsmKinematics(urdf), AddedMassModel(urdf)
    q = np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.2, 0.1, -0.4])
    quat = np.array([0.0, 0.0, np.sin(0.2), np.cos(0.2)])
    kin.update(np.zeros(3), quat, q)
    M = kin.base_inertia() + model.matrix(kin)
    try:
        assert spin_until(lambda: all(p.get_subscription_count() > 0 for p in (pub_cmd, pub_odom, pub_joints)))
        spin_until(lambda: False, timeout=1.0)

        def tick(stamp, v_ref, v, order=("odom", "joints", "cmd")):
            msgs = {"odom": (pub_odom, odometry_to_msg(stamp, np.zeros(3), quat, v)),
                    "joints": (pub_joints, joint_state_to_msg(stamp, kin.joint_names, q)),
                    "cmd": (pub_cmd, twist_stamped_to_msg(stamp, v_ref))}
            for key in order:
                pub, msg = msgs[key]
                pub.publish(msg)

        v_ref = np.array([0.5, 0.0, 0.1, 0.0, 0.0, 0.2])
        v = np.array([0.1, 0.05, 0.0, 0.0, 0.02, 0.0])
        tick(50_000_000, v_ref, v)
        assert spin_until(lambda: 50_000_000 in wrench)
        # first tick: tau = M (K_P (V_ref - V)) with the parameters given above
        expected = M @ (np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.5]) * (v_ref - v))
        np.testing.assert_allclose(wrench[50_000_000], expected, rtol=1e-9, atol=1e-9)
        # the inputs may arrive in any order: the stamp set decides
        tick(100_000_000, v_ref, v, order=("cmd", "joints", "odom"))
        assert spin_until(lambda: 100_000_000 in wrench)
        # NaN odometry: ignored, the last wrench held with the tick's stamp
        tick(150_000_000, v_ref, np.array([np.nan, 0, 0, 0, 0, 0]))
        assert spin_until(lambda: 150_000_000 in wrench)
        np.testing.assert_allclose(wrench[150_000_000], wrench[100_000_000])
        # each stamp is computed once: a repeated stamp (the simulator re-publishes
        # t_0 at start-up) gets the same answer again, not a new computation
        tick(200_000_000, v_ref, v)
        assert spin_until(lambda: 200_000_000 in wrench)
        first = wrench[200_000_000].copy()
        tick(200_000_000, np.zeros(6), np.zeros(6))
        assert spin_until(lambda: len(stamps) == 5)
        np.testing.assert_allclose(wrench[200_000_000], first)
        tick(250_000_000, v_ref, v)
        assert spin_until(lambda: 250_000_000 in wrench)
        assert stamps == [50_000_000, 100_000_000, 150_000_000, 200_000_000, 200_000_000,
                          250_000_000]
        # the status is part of each answer: WARN while holding, re-sent with a repeated stamp
        assert spin_until(lambda: len(statuses) == len(stamps))
        assert [s[0] for s in statuses] == stamps
        assert statuses[2][1] == DiagnosticStatus.WARN and "holding the last wrench" in statuses[2][2]
        assert statuses[3] == statuses[4] and statuses[3][1] == DiagnosticStatus.OK
    finally:
        probe.close()


def test_joint_reaction_is_the_coupling_block_of_the_mass_matrix(urdf):
    """At rest, base_reaction_wrench(0, 0, qddot) = M_12(q) qddot (the base rows of the
    joint columns of the rigid-body mass matrix); the controller adds it to M a_b."""
    import pinocchio as pin
    kin = UsmKinematics(urdf)
    rng = np.random.default_rng(4)
    kin.update(np.zeros(3), IDENTITY, rng.uniform(-0.5, 0.5, kin.n_joints))
    M = pin.crba(kin.model, kin.data, kin.configuration())
    M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(kin._v_cols, kin._v_cols)]
    qddot = rng.normal(size=kin.n_joints)
    np.testing.assert_allclose(kin.base_reaction_wrench(np.zeros(6), np.zeros(kin.n_joints), qddot),
                               M[:6, 6:] @ qddot, atol=1e-9)
    ff = np.array([1.0, -2.0, 0.5, 0.1, 0.0, -0.3])
    c = BodyVelocityController()
    out = c.update(0, np.zeros(6), np.zeros(6), np.eye(6), feedforward=ff)
    np.testing.assert_allclose(out.wrench, ff)
