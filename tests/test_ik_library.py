"""Task-priority IK library: CLIK (eq. 3.4), SRMTP (eq. 3.5), tasks (eqs. 4.10-4.18), chains."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usm_motion_control import chains, srmtp
from usm_motion_control.kinematics import UsmKinematics
from usm_motion_control.tasks import JointTask, PositionNormTask, PositionTask

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
ALL = np.arange(14)


class State:
    """Base pose + joints, integrated with a body twist and joint rates (eq. 2.4)."""

    def __init__(self, kin: UsmKinematics, q: np.ndarray, position=(0.0, 0.0, 0.0),
                 rotation: Rotation | None = None) -> None:
        self.kin, self.q = kin, np.array(q, dtype=float)
        self.p = np.array(position, dtype=float)
        self.R = rotation or Rotation.identity()
        self.apply()

    def apply(self) -> None:
        self.kin.update(self.p, self.R.as_quat(), self.q)

    def step(self, zeta: np.ndarray, dt: float) -> None:
        self.p = self.p + self.R.apply(zeta[:3]) * dt
        self.R = self.R * Rotation.from_rotvec(zeta[3:6] * dt)
        self.q = self.q + zeta[6:] * dt
        self.apply()


def full(kin, z_cols, cols):
    z = np.zeros(6 + kin.n_joints)
    z[cols] = z_cols
    return z


@pytest.mark.parametrize("gain,with_base", [(0.5, True), (2.0, True), (1.0, False)])
def test_position_task_converges_exponentially_at_its_gain(kin, gain, with_base):
    state = State(kin, np.full(8, 0.15), rotation=Rotation.from_euler("z", 0.3))
    start = kin.position("end_effector")
    target = start + np.array([-0.10, 0.15, 0.12])
    task = PositionTask("end_effector", target, gain)
    cols = ALL if with_base else chains.front_columns(kin, with_base=False)
    dt, T = 0.002, 2.0
    errors = []
    for _ in range(int(round(T / dt))):
        errors.append(target - kin.position("end_effector"))
        state.step(full(kin, srmtp.solve([task.terms(kin, cols)], len(cols)), cols), dt)
    errors = np.array(errors)
    norms = np.linalg.norm(errors, axis=1)
    t = np.arange(len(norms)) * dt
    # log ||e|| is a straight line of slope -gain: e(t) = e0 exp(-K t)
    slope = np.polyfit(t, np.log(norms), 1)[0]
    assert slope == pytest.approx(-gain, rel=0.02)
    assert norms[-1] == pytest.approx(norms[0] * np.exp(-gain * T), rel=0.03)
    # and the error keeps its direction (decoupled, straight-line convergence)
    cos = errors[-1] @ errors[0] / (norms[-1] * norms[0])
    assert cos > 0.999


def test_conflicting_tasks_first_exact_second_in_null_space(kin):
    State(kin, np.array([0.2, -0.3, 0.25, 0.1, 0.3, -0.2, 0.25, 0.15]))
    cols = chains.front_columns(kin, with_base=False)       # joint-only: 4 DOF, 3 + 4 task rows
    ee = kin.position("end_effector")
    t1 = PositionTask("end_effector", ee + [0.05, 0.10, -0.05], 1.0).terms(kin, cols)
    t2 = JointTask(["joint_5", "joint_6", "joint_7", "joint_8"], np.zeros(4), 1.0).terms(kin, cols)
    zeta = srmtp.solve([t1, t2], len(cols))
    r1, r2 = srmtp.clik_rate(t1), srmtp.clik_rate(t2)
    assert np.min(np.linalg.svd(t1.jacobian, compute_uv=False)) > srmtp.EPSILON  # no damping
    np.testing.assert_allclose(t1.jacobian @ zeta, r1, atol=1e-9)            # first met exactly
    N1 = srmtp.null_space_projector([t1.jacobian], len(cols))
    assert np.max(np.abs(t1.jacobian @ N1)) < 1e-12                          # J1 N1 = 0
    # the second task acts only through N1: zeta = J1^+ r1 + N1 J2^+ r2
    secondary = zeta - srmtp.damped_pinv(t1.jacobian) @ r1
    np.testing.assert_allclose(secondary, N1 @ srmtp.damped_pinv(t2.jacobian) @ r2, atol=1e-12)
    np.testing.assert_allclose(N1 @ secondary, secondary, atol=1e-12)
    assert np.linalg.norm(t2.jacobian @ zeta - r2) > 0.05                    # and it is not met
    # alone, the second task would have been met: the conflict is real
    alone = srmtp.solve([t2], len(cols))
    np.testing.assert_allclose(t2.jacobian @ alone, r2, atol=1e-9)


def test_three_tasks_projection_through_stacked_jacobians(kin):
    State(kin, np.full(8, 0.2))
    t1 = PositionTask("end_effector", kin.position("end_effector") + [0.1, 0.0, 0.0], 1.0).terms(kin, ALL)
    t2 = PositionTask("rear", kin.position("rear") + [0.0, 0.1, 0.0], 1.0).terms(kin, ALL)
    t3 = JointTask(kin.joint_names, np.zeros(8), 1.0).terms(kin, ALL)
    zeta = srmtp.solve([t1, t2, t3], 14)
    N12 = srmtp.null_space_projector([t1.jacobian, t2.jacobian], 14)
    stacked = np.vstack([t1.jacobian, t2.jacobian])
    assert np.max(np.abs(stacked @ N12)) < 1e-12
    np.testing.assert_allclose(t1.jacobian @ zeta, srmtp.clik_rate(t1), atol=1e-9)
    third = N12 @ srmtp.damped_pinv(t3.jacobian) @ srmtp.clik_rate(t3)
    assert np.max(np.abs(stacked @ third)) < 1e-12    # the third task leaves 1 and 2 alone
    assert np.linalg.norm(third) > 1e-3


def test_max_gain_is_the_supremum_of_the_filter():
    for eps, lam in ((0.05, 0.05), (0.05, 0.01), (0.1, 0.06)):
        s = np.linspace(1e-6, 2 * eps, 200001)
        lam2 = np.where(s < eps, lam ** 2 * (1 - (s / eps) ** 2), 0.0)
        assert np.max(s / (s ** 2 + lam2)) == pytest.approx(srmtp.max_gain(eps, lam), rel=1e-6)


def test_damped_pinv_is_exact_away_from_singularities_and_bounded_near(kin):
    J = np.random.default_rng(1).normal(size=(3, 8))
    np.testing.assert_allclose(srmtp.damped_pinv(J), np.linalg.pinv(J), atol=1e-12)
    U, _, Vt = np.linalg.svd(J, full_matrices=False)
    for s_min in (1e-2, 1e-4, 1e-8, 0.0):
        Js = U @ np.diag([1.0, 0.5, s_min]) @ Vt
        gain = np.linalg.norm(srmtp.damped_pinv(Js), 2)
        small = srmtp.damped_pinv(Js) @ U[:, 2]        # the filtered singular direction
        assert np.linalg.norm(small) == pytest.approx(s_min / srmtp.EPSILON ** 2, abs=1e-9)
        assert gain <= srmtp.max_gain() + 1e-9


def test_near_singular_configuration_velocities_stay_bounded(kin):
    # straight body, end-effector target on the body axis beyond reach: the
    # joint-only Jacobian has no axial row (singular); slightly bent: nearly singular
    cols = chains.front_columns(kin, with_base=False)
    for bend in (0.0, 1e-3, 1e-2):
        state = State(kin, np.full(8, bend))
        task = PositionTask("end_effector", [3.0, 0.0, 0.0], 1.0)
        for _ in range(500):
            t = task.terms(kin, cols)
            qdot = srmtp.solve([t], len(cols))
            bound = np.linalg.norm(srmtp.clik_rate(t)) * srmtp.max_gain()
            assert np.all(np.isfinite(qdot)) and np.linalg.norm(qdot) <= bound + 1e-9
            state.step(full(kin, qdot, cols), 0.01)


def test_undamped_pinv_blows_up_where_damped_is_bounded(kin):
    State(kin, np.full(8, 1e-4))
    cols = chains.front_columns(kin, with_base=False)
    t = PositionTask("end_effector", [3.0, 0.0, 0.0], 1.0).terms(kin, cols)
    r = srmtp.clik_rate(t)
    damped = np.linalg.norm(srmtp.solve([t], len(cols)))
    undamped = np.linalg.norm(np.linalg.pinv(t.jacobian) @ r)
    assert damped <= np.linalg.norm(r) * srmtp.max_gain()
    assert undamped > 20 * damped


def test_position_norm_task_jacobian_and_sign(kin):
    State(kin, np.full(8, 0.1))
    p_o = kin.position("cap_head") + np.array([0.3, 0.2, -0.1])
    task = PositionNormTask("cap_head", p_o, desired_norm=0.8, gain=1.0)
    terms = task.terms(kin, ALL)
    # finite-difference check of eq. 4.18 (with the derived sign)
    rng = np.random.default_rng(0)
    zeta = rng.normal(size=14) * 0.1
    state = State(kin, np.full(8, 0.1))
    s0 = task.sigma(kin)
    state.step(zeta, 1e-6)
    assert (task.sigma(kin) - s0) / 1e-6 == pytest.approx(float((terms.jacobian @ zeta)[0]), rel=1e-4)
    # too close (sigma < desired) -> the solution moves the point away from p_o
    state = State(kin, np.full(8, 0.1))
    assert terms.error[0] > 0
    z = srmtp.solve([terms], 14)
    state.step(z, 1e-3)
    assert task.sigma(kin) > s0


def test_joint_task_tracks_targets(kin):
    state = State(kin, np.full(8, 0.3))
    task = JointTask(["joint_2", "joint_7"], [0.0, -0.2], 2.0)
    for _ in range(300):
        state.step(full(kin, srmtp.solve([task.terms(kin, chains.front_columns(kin, True))], 10),
                        chains.front_columns(kin, True)), 0.01)
    # joint_2 is a rear joint: not in the front columns, so it does not move
    assert state.q[1] == pytest.approx(0.3)
    assert state.q[6] == pytest.approx(-0.2, abs=0.01)


def test_chains(kin):
    np.testing.assert_array_equal(chains.front_columns(kin, False), 6 + np.arange(4, 8))
    np.testing.assert_array_equal(chains.rear_columns(kin, False), 6 + np.arange(0, 4))
    np.testing.assert_array_equal(chains.front_columns(kin, True)[:6], np.arange(6))
    for frame in ("base_link", "cap_base", "thruster_roll", "joint_5_frame", "link_8", "end_effector"):
        assert chains.chain_of_frame(kin, frame) == "front"
    for frame in ("joint_4_frame", "link_3", "cap_tail", "rear", "thruster_surge_left"):
        assert chains.chain_of_frame(kin, frame) == "rear"


def test_split_equals_full_problem_where_they_coincide(kin):
    State(kin, np.array([0.2, -0.3, 0.25, 0.1, 0.3, -0.2, 0.25, 0.15]))
    ee = PositionTask("end_effector", kin.position("end_effector") + [0.1, 0.1, 0.0], 0.7)
    rear = PositionTask("rear", kin.position("rear") + [0.0, -0.1, 0.1], 0.5)
    # joint-only (eqs. 4.14-4.15): the two chains' Jacobians have disjoint columns
    joints = np.arange(6, 14)
    split = chains.solve_split(kin, [ee], [rear], with_base=False)
    whole = srmtp.solve([ee.terms(kin, joints), rear.terms(kin, joints)], 8)
    np.testing.assert_allclose(split[6:], whole, atol=1e-12)
    assert np.all(split[:6] == 0.0)
    # with the base: a rear joint-space task does not see the base, so the split
    # equals the full problem [front task, rear task] over all of zeta
    rear_joints = JointTask(["joint_1", "joint_3"], [0.0, 0.0], 1.0)
    split = chains.solve_split(kin, [ee], [rear_joints], with_base=True)
    whole = srmtp.solve([ee.terms(kin, ALL), rear_joints.terms(kin, ALL)], 14)
    np.testing.assert_allclose(split, whole, atol=1e-12)


def test_split_rear_task_accounts_for_base_motion(kin):
    State(kin, np.array([0.2, -0.3, 0.25, 0.1, 0.3, -0.2, 0.25, 0.15]))
    ee = PositionTask("end_effector", kin.position("end_effector") + [0.3, 0.0, 0.0], 1.0)
    rear = PositionTask("rear", kin.position("rear") + [0.0, 0.05, 0.0], 1.0)
    zeta = chains.solve_split(kin, [ee], [rear], with_base=True)
    # the front task moves the base; the rear joints compensate so that the rear
    # point still moves exactly as its CLIK law asks (4 rear joints, 3 rows)
    for task in (ee, rear):
        t = task.terms(kin, ALL)
        np.testing.assert_allclose(t.jacobian @ zeta, srmtp.clik_rate(t), atol=1e-9)
    assert np.linalg.norm(zeta[:6]) > 0.05
    # a given base twist is compensated in the joint-only problem as well
    twist = np.array([0.3, 0.0, 0.05, 0.0, 0.0, 0.1])
    zeta = chains.solve_split(kin, [ee], [rear], with_base=False, base_twist=twist)
    np.testing.assert_allclose(zeta[:6], twist)
    for task in (ee, rear):
        t = task.terms(kin, ALL)
        np.testing.assert_allclose(t.jacobian @ zeta, srmtp.clik_rate(t), atol=1e-9)


def test_bad_task_arguments_are_rejected():
    with pytest.raises(ValueError):
        PositionTask("end_effector", [0.0, np.nan, 0.0], 1.0)
    with pytest.raises(ValueError):
        PositionTask("end_effector", [0.0, 0.0], 1.0)
    with pytest.raises(ValueError):
        PositionNormTask("cap_head", [0.0, 0.0, 0.0], -1.0, 1.0)
    with pytest.raises(ValueError):
        JointTask(["joint_1"], [0.0], [1.0, 2.0])
