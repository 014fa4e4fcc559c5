"""Thrust allocation (eqs. 3.10-3.13) and the bounded allocator that goes beyond it."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from conftest import InProcessProbe
from usm_motion_control.allocation import ACHIEVABLE_TOL, box_allocation, damped_pinv_allocation
from usm_sim.description import default_description_path, load_description
from usm_sim.urdf import to_urdf


def thruster_matrix(kin, q):
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.asarray(q, dtype=float))
    return kin.thruster_matrix()


CONFIGS = [np.zeros(8), np.full(8, 0.3), np.array([0.5, -0.4, 0.2, 0.6, -0.5, 0.3, -0.2, 0.4])]


@pytest.mark.parametrize("q", CONFIGS)
def test_unsaturated_allocation_reproduces_the_wrench(kin, q):
    T, u_max = thruster_matrix(kin, q), kin.max_thrust
    rng = np.random.default_rng(3)
    for _ in range(50):
        tau = T @ rng.uniform(-15.0, 15.0, size=T.shape[1])
        a = box_allocation(T, tau, u_max)
        np.testing.assert_allclose(T @ a.thrust, tau, atol=1e-6)
        assert a.achievable and not a.saturated.any()
        np.testing.assert_allclose(a.thrust, np.linalg.pinv(T) @ tau, atol=1e-9)   # minimum norm


@pytest.mark.parametrize("q", CONFIGS)
def test_saturation_is_redistributed_when_the_wrench_is_achievable(kin, q):
    T, u_max = thruster_matrix(kin, q), kin.max_thrust
    rng = np.random.default_rng(4)
    redistributed = 0
    for _ in range(100):
        u_true = rng.uniform(-1.0, 1.0, size=T.shape[1]) * u_max
        tau = T @ u_true                           # achievable by construction
        a = box_allocation(T, tau, u_max)
        assert np.all(np.abs(a.thrust) <= u_max + 1e-12)
        np.testing.assert_allclose(T @ a.thrust, tau, atol=1e-6)
        assert a.achievable
        if np.any(np.abs(np.linalg.pinv(T) @ tau) > u_max):
            redistributed += 1
            # the thesis's allocator (eq. 3.13 + saturation) misses the same wrench
            thesis = damped_pinv_allocation(T, tau, u_max)
            assert np.linalg.norm(thesis.residual) > 100 * ACHIEVABLE_TOL
    assert redistributed >= 5                      # the case was really exercised


@pytest.mark.parametrize("q", CONFIGS)
def test_unachievable_wrench_stays_within_limits_and_is_least_squares(kin, q):
    T, u_max = thruster_matrix(kin, q), kin.max_thrust
    rng = np.random.default_rng(5)
    for _ in range(30):
        tau = rng.normal(size=6) * np.array([200, 200, 200, 20, 150, 150])
        a = box_allocation(T, tau, u_max)
        assert np.all(np.abs(a.thrust) <= u_max + 1e-12)
        best = lsq_linear(T, tau, bounds=(-u_max, u_max), method="bvls")
        optimum = np.linalg.norm(T @ best.x - tau)
        assert np.linalg.norm(a.residual) <= optimum * (1 + 1e-4) + 1e-6
        if optimum > 1e-3:
            assert not a.achievable and a.saturated.any()


def test_damped_pinv_allocation_is_eq_3_13_with_saturation(kin):
    T, u_max = thruster_matrix(kin, CONFIGS[1]), kin.max_thrust
    tau = np.array([20.0, -5.0, 3.0, 0.2, 1.0, -2.0])
    lam = 0.05
    expected = T.T @ np.linalg.inv(T @ T.T + lam ** 2 * np.eye(6)) @ tau
    np.testing.assert_allclose(damped_pinv_allocation(T, tau, u_max, lam).thrust, expected, atol=1e-12)
    big = damped_pinv_allocation(T, 50 * tau, u_max, lam)
    assert np.all(np.abs(big.thrust) <= u_max) and big.saturated.any()


def test_bad_allocation_input_is_rejected(kin):
    T, u_max = thruster_matrix(kin, CONFIGS[0]), kin.max_thrust
    with pytest.raises(ValueError):
        box_allocation(T, np.array([np.nan, 0, 0, 0, 0, 0]), u_max)
    with pytest.raises(ValueError):
        box_allocation(T, np.zeros(5), u_max)
    with pytest.raises(ValueError):
        box_allocation(T, np.zeros(6), u_max[:-1])


# -- the thrust_allocation node over DDS ----------------------------------------------------------
class _Probe(InProcessProbe):
    """Publishes the allocation node's inputs, collects /usm/thrust_cmd and its status."""

    def __init__(self, urdf: str) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String

        from usm_msgs_py import contract
        from usm_msgs_py.convert import time_from_msg

        super().__init__("allocation_probe")
        self.thrust: dict[int, tuple[list[str], np.ndarray]] = {}
        self.status: dict[int, dict[str, str]] = {}
        self.pub_description = self.node.create_publisher(String, contract.ROBOT_DESCRIPTION,
                                                          contract.LATCHED_QOS)
        self.pub_description.publish(String(data=urdf))
        self.pub_wrench = self.node.create_publisher(WrenchStamped, contract.WRENCH_CMD,
                                                     contract.COMMAND_QOS)
        self.pub_joints = self.node.create_publisher(JointState, contract.JOINT_STATES,
                                                     contract.STATE_QOS)
        self.node.create_subscription(
            JointState, contract.THRUST_CMD,
            lambda m: self.thrust.__setitem__(time_from_msg(m.header.stamp),
                                              (list(m.name), np.array(m.effort))),
            contract.COMMAND_QOS)

        def on_status(msg):
            for st in msg.status:
                if st.name == contract.THRUST_ALLOCATION_NODE:
                    self.status[time_from_msg(msg.header.stamp)] = {kv.key: kv.value for kv in st.values}
        self.node.create_subscription(DiagnosticArray, contract.STATUS, on_status, contract.STATUS_QOS)



def test_thrust_allocation_node(nodes, kin):
    from usm_msgs_py.convert import joint_state_to_msg, wrench_stamped_to_msg
    urdf = to_urdf(load_description(default_description_path()))
    nodes.start("thrust_allocation")
    probe = _Probe(urdf)
    try:
        assert probe.spin_until(lambda: probe.pub_wrench.get_subscription_count() > 0
                                and probe.pub_joints.get_subscription_count() > 0)
        q = CONFIGS[2]
        T = thruster_matrix(kin, q)
        probe.spin_until(lambda: False, timeout=1.0)        # let the latched description arrive

        def tick(stamp, tau, joints=True):
            probe.pub_wrench.publish(wrench_stamped_to_msg(stamp, tau))
            if joints:
                # reversed name order: the node must map by name
                probe.pub_joints.publish(joint_state_to_msg(stamp, kin.joint_names[::-1], q[::-1]))

        tau = np.array([25.0, -10.0, 8.0, 0.3, 4.0, -6.0])
        tick(1_000, tau)
        assert probe.spin_until(lambda: 1_000 in probe.thrust and 1_000 in probe.status)
        names, u = probe.thrust[1_000]
        assert names == kin.thruster_names
        np.testing.assert_allclose(T @ u, tau, atol=1e-6)
        assert probe.status[1_000]["achievable"] == "true"

        big = np.array([150.0, 90.0, -90.0, 3.0, 30.0, 40.0])
        tick(2_000, big)
        assert probe.spin_until(lambda: 2_000 in probe.thrust and 2_000 in probe.status)
        u_sat = probe.thrust[2_000][1]
        assert np.all(np.abs(u_sat) <= kin.max_thrust + 1e-9) and np.any(np.abs(u_sat) >= 40.0 - 1e-9)
        assert probe.status[2_000]["achievable"] == "false"
        assert probe.status[2_000]["saturated"] != ""

        # a wrench alone does not trigger an output: the tick waits for its joint state
        tick(3_000, tau, joints=False)
        assert not probe.spin_until(lambda: 3_000 in probe.thrust, timeout=1.0)
        probe.pub_joints.publish(joint_state_to_msg(3_000, kin.joint_names, q))
        assert probe.spin_until(lambda: 3_000 in probe.thrust)

        # NaN wrench: ignored, the last good thrust is held with the new stamp
        tick(4_000, np.array([np.nan, 0, 0, 0, 0, 0]))
        assert probe.spin_until(lambda: 4_000 in probe.thrust)
        np.testing.assert_allclose(probe.thrust[4_000][1], probe.thrust[3_000][1])
        # wrong joint names: ignored the same way; the node keeps running
        probe.pub_wrench.publish(wrench_stamped_to_msg(5_000, tau))
        probe.pub_joints.publish(joint_state_to_msg(5_000, ["a", "b"], [0.0, 0.0]))
        assert probe.spin_until(lambda: 5_000 in probe.thrust)
        np.testing.assert_allclose(probe.thrust[5_000][1], probe.thrust[3_000][1])
        tick(6_000, tau)
        assert probe.spin_until(lambda: 6_000 in probe.thrust)
        np.testing.assert_allclose(T @ probe.thrust[6_000][1], tau, atol=1e-6)
    finally:
        probe.close()
