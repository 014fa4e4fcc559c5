"""Differential kinematics and the thruster configuration matrix of UsmKinematics.

* Every Jacobian matches central finite differences of the forward kinematics,
  perturbing zeta = [v_b, w_b, qdot] (eq. 2.4): the base twist is applied in
  the BODY frame (pinocchio.integrate on the free-flyer configuration), the
  joints additively.
* T(q) (eqs. 3.10-3.12) equals the generalised base force MuJoCo produces for
  unit thrust on each thruster actuator, and has rank 6 when straight.
* M11 (eq. 3.6) equals the base block of MuJoCo's mass matrix.

MuJoCo's free-joint conventions (google-deepmind/mujoco issue #691): the
translational dofs and velocities are in the world frame, the rotational
velocities in the body's local frame, and qfrc_* forces live in the same
(dual) space. So a free-joint generalised force (f, m) is a world-axes force f
and a body-axes torque m about the body origin; with the free joint on the
base link (whose body frame is base_link), the base wrench in base_link axes
is (R^T f, m). Likewise qvel_root = A v_pin with A = diag(R, I), so the mass
matrices relate by M_pin = A^T M_mj A.
"""
from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from usm_motion_control.kinematics import UsmKinematics
from usm_sim.mjcf import to_mjcf
from usm_sim.urdf import to_urdf

FD_STEP = 1e-6
FD_TOL = 1e-6
FORCE_TOL = 1e-9

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def mj_model(desc):
    return mujoco.MjModel.from_xml_string(to_mjcf(desc))


def random_states(kin: UsmKinematics, n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (rng.uniform(-5.0, 5.0, 3), Rotation.random(random_state=rng).as_quat(),
               rng.uniform(kin.lower, kin.upper))


def mujoco_data(model, position, quat_xyzw, joint_names, q) -> mujoco.MjData:
    data = mujoco.MjData(model)
    adr = model.joint("root").qposadr[0]
    x, y, z, w = quat_xyzw
    data.qpos[adr:adr + 7] = [*position, w, x, y, z]
    for name, value in zip(joint_names, q):
        data.qpos[model.joint(name).qposadr[0]] = value
    return data


def perturbed_placement(kin: UsmKinematics, q0: np.ndarray, frame: str, column: int,
                        h: float) -> pin.SE3:
    """World placement of ``frame`` after moving along zeta's ``column`` by h."""
    v = np.zeros(kin.model.nv)
    v[kin._v_cols[column]] = h
    q = pin.integrate(kin.model, q0, v)
    data = kin.model.createData()
    pin.framesForwardKinematics(kin.model, data, q)
    return data.oMf[kin.frame_id(frame)]


def finite_difference_jacobians(kin: UsmKinematics, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """(body-twist Jacobian, world position Jacobian) of ``frame`` by central differences."""
    q0 = kin.configuration()
    data0 = kin.model.createData()
    pin.framesForwardKinematics(kin.model, data0, q0)
    M0 = data0.oMf[kin.frame_id(frame)]
    n = 6 + kin.n_joints
    J_twist, J_pos = np.zeros((6, n)), np.zeros((3, n))
    for k in range(n):
        plus = perturbed_placement(kin, q0, frame, k, FD_STEP)
        minus = perturbed_placement(kin, q0, frame, k, -FD_STEP)
        J_twist[:, k] = (pin.log6(M0.actInv(plus)).vector
                         - pin.log6(M0.actInv(minus)).vector) / (2 * FD_STEP)
        J_pos[:, k] = (plus.translation - minus.translation) / (2 * FD_STEP)
    return J_twist, J_pos


def test_jacobians_match_finite_differences(kin):
    frames = (["base_link", "end_effector", "rear", "link_0", "link_8", "joint_2_frame",
               "joint_7_frame"] + kin.thruster_names + kin.cap_names)
    worst = 0.0
    for position, quat, q in random_states(kin, 4, seed=7):
        kin.update(position, quat, q)
        for frame in frames:
            J_twist, J_pos = finite_difference_jacobians(kin, frame)
            Jg = kin.geometric_jacobian(frame)
            Jp = kin.position_jacobian(frame)
            Jq = kin.position_jacobian_joints(frame)
            assert Jg.shape == (6, 6 + kin.n_joints) and Jq.shape == (3, kin.n_joints)
            errors = [np.abs(Jg - J_twist).max(), np.abs(Jp - J_pos).max(),
                      np.abs(Jq - J_pos[:, 6:]).max()]
            worst = max(worst, *errors)
            assert max(errors) < FD_TOL, (frame, errors)
    print(f"\nJacobians vs central differences: worst error {worst:.2e}")


def test_jacobian_base_columns_are_inverse_adjoint(kin):
    """Eq. 2.20: the base columns of J_g,i are Ad^-1_{T^b_i} (eq. 2.14)."""
    for position, quat, q in random_states(kin, 3, seed=11):
        kin.update(position, quat, q)
        Rb, pb = kin.pose("base_link")
        for frame in ("end_effector", "link_1", "thruster_roll"):
            R, p = kin.pose(frame)
            T_b_i = pin.SE3(Rb.T @ R, Rb.T @ (p - pb))
            np.testing.assert_allclose(kin.geometric_jacobian(frame)[:, :6],
                                       T_b_i.inverse().action, atol=1e-12)


def test_base_link_jacobian_is_identity_on_base_twist(kin):
    """zeta's base part is base_link's own body twist (eq. 2.4)."""
    for position, quat, q in random_states(kin, 2, seed=3):
        kin.update(position, quat, q)
        J = kin.geometric_jacobian("base_link")
        np.testing.assert_allclose(J[:, :6], np.eye(6), atol=1e-12)
        np.testing.assert_allclose(J[:, 6:], 0.0, atol=1e-12)


def test_thruster_matrix_matches_mujoco_actuator_forces(kin, mj_model):
    """Unit thrust on actuator j gives MuJoCo's generalised base force = column j of T(q)."""
    root_dof = mj_model.joint("root").dofadr[0]
    worst = 0.0
    states = [(np.zeros(3), IDENTITY, np.zeros(kin.n_joints))] + list(random_states(kin, 6, seed=5))
    for position, quat, q in states:
        kin.update(position, quat, q)
        T = kin.thruster_matrix()
        R = Rotation.from_quat(quat).as_matrix()
        for j, name in enumerate(kin.thruster_names):
            data = mujoco_data(mj_model, position, quat, kin.joint_names, q)
            data.ctrl[mj_model.actuator(name).id] = 1.0
            mujoco.mj_forward(mj_model, data)
            generalised = data.qfrc_actuator[root_dof:root_dof + 6]
            wrench_base = np.concatenate([R.T @ generalised[:3], generalised[3:]])
            worst = max(worst, float(np.abs(wrench_base - T[:, j]).max()))
            assert np.abs(wrench_base - T[:, j]).max() < FORCE_TOL, (name, wrench_base, T[:, j])
    print(f"\nT(q) vs MuJoCo unit-thrust base forces: worst error {worst:.2e}")


def test_thruster_matrix_is_eq_3_11(kin):
    """B_j = [R^b_tj e_x; p^b_btj x R^b_tj e_x], from the frames' poses."""
    for position, quat, q in random_states(kin, 3, seed=13):
        kin.update(position, quat, q)
        Rb, pb = kin.pose("base_link")
        T = kin.thruster_matrix()
        for j, name in enumerate(kin.thruster_names):
            R, p = kin.pose(name)
            direction = Rb.T @ R[:, 0]
            lever = Rb.T @ (p - pb)
            np.testing.assert_allclose(T[:, j], np.concatenate([direction, np.cross(lever, direction)]),
                                       atol=1e-12)


def test_thruster_matrix_full_rank_when_straight(kin, desc):
    kin.update(np.zeros(3), IDENTITY, np.zeros(kin.n_joints))
    T = kin.thruster_matrix()
    assert T.shape == (6, len(desc.thrusters))
    singular = np.linalg.svd(T, compute_uv=False)
    condition = singular[0] / singular[-1]
    print(f"\nT(q=0): rank {np.linalg.matrix_rank(T)}, singular values "
          f"{np.array2string(singular, precision=3)}, condition number {condition:.2f}")
    assert np.linalg.matrix_rank(T) == 6
    assert np.isfinite(condition)
    np.testing.assert_allclose(kin.max_thrust, [t.max_thrust for t in desc.thrusters])


def test_base_inertia_matches_mujoco_mass_matrix(kin, mj_model, desc):
    root_dof = mj_model.joint("root").dofadr[0]
    hinge_dofs = [mj_model.joint(n).dofadr[0] for n in kin.joint_names]
    for position, quat, q in random_states(kin, 4, seed=17):
        kin.update(position, quat, q)
        data = mujoco_data(mj_model, position, quat, kin.joint_names, q)
        mujoco.mj_forward(mj_model, data)
        M_mj = np.zeros((mj_model.nv, mj_model.nv))
        mujoco.mj_fullM(mj_model, data, M_mj)
        order = list(range(root_dof, root_dof + 6)) + hinge_dofs
        M_mj = M_mj[np.ix_(order, order)]
        A = np.eye(6 + kin.n_joints)
        A[:3, :3] = Rotation.from_quat(quat).as_matrix()
        M_from_mj = A.T @ M_mj @ A
        np.testing.assert_allclose(kin.base_inertia(), M_from_mj[:6, :6], atol=1e-10)
        M_pin = pin.crba(kin.model, kin.data, kin.configuration())[np.ix_(kin._v_cols, kin._v_cols)]
        np.testing.assert_allclose(M_pin, M_from_mj, atol=1e-10)
    np.testing.assert_allclose(kin.base_inertia()[0, 0], desc.total_mass, rtol=1e-12)


@pytest.mark.parametrize("position, quat, q, message", [
    ([0.0, 0.0, np.nan], IDENTITY, np.zeros(8), "finite"),
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], np.zeros(8), "zero norm"),
    ([0.0, 0.0, 0.0], IDENTITY, np.zeros(7), "8 joint angles"),
    ([0.0, 0.0, 0.0], IDENTITY, [0.0] * 7 + [np.inf], "finite"),
    ([0.0, 0.0], IDENTITY, np.zeros(8), "3-vector"),
])
def test_update_rejects_bad_state(kin, position, quat, q, message):
    kin.update(np.ones(3), IDENTITY, np.zeros(8))
    with pytest.raises(ValueError, match=message):
        kin.update(np.asarray(position), np.asarray(quat), np.asarray(q))
    np.testing.assert_allclose(kin.position("base_link"), np.ones(3))   # state kept


def test_unknown_frame_is_a_key_error(kin):
    with pytest.raises(KeyError, match="unknown frame 'nose'"):
        kin.pose("nose")


def test_metadata_from_urdf(kin, desc):
    assert kin.joint_names == [f"joint_{i}" for i in range(1, 9)]
    assert kin.thruster_names == [t.name for t in desc.thrusters]
    assert kin.cap_names == [c.name for c in desc.caps]
    np.testing.assert_allclose(kin.lower, [j.lower for j in desc.joints])
    np.testing.assert_allclose(kin.upper, [j.upper for j in desc.joints])
    np.testing.assert_allclose(kin.velocity_limit, [j.velocity for j in desc.joints])


def test_urdf_with_encoding_declaration(desc):
    """A URDF as robot_state_publisher tools write it (with an encoding) is accepted."""
    urdf = to_urdf(desc).replace('<?xml version="1.0"?>', '<?xml version="1.0" encoding="utf-8"?>')
    assert UsmKinematics(urdf).thruster_names == [t.name for t in desc.thrusters]
