"""Configuration controller, thesis section 4.1.2 (eqs. 4.7-4.15).

The controller bends the body towards the path: the front and the rear of the
USM are both turned towards the LOS vector (Figs. 4.7-4.8), so that both ends
act as rudders and the body meets the flow at a smaller angle of attack.

Reference points (eqs. 4.7-4.9). With ``e1 = [1, 0, 0]`` the base x axis and
``v`` the LOS vector, both in ``base_link`` axes:

    k = e1 x v,   k_bar = k / |k|,   gamma = angle(e1, v),
    q_t = rotation by c_f * gamma about k_bar,
    p_f,d = p_b + R_b q_t (L_f e1),      p_r,d = p_b + R_b q_t^-1 (-L_r e1)   (world).

``c_f = 0`` gives the straight configuration; ``c_f = 1`` would align the
front with the LOS vector. ``L_f`` and ``L_r`` default to the distances from
``base_link`` to ``end_effector`` and to ``rear`` in the straight configuration.

Joint-only CLIK (eqs. 4.13-4.15). Two position tasks, front (``end_effector``)
and rear (``rear``), each solved with the joint columns of its own chain only
(the base twist is left to the WLOS guidance): ``solve_split`` of
:mod:`usm_motion_control.chains` with ``with_base=False`` and gain ``K_IK``.

Integration. The joint velocity references are clamped to the joints' velocity
limits and integrated, ``q_ref <- clip(q_ref + qdot dt, lower, upper)``. The
task kinematics are evaluated at ``q_ref`` (the commanded configuration, which
the joint servos track with a small delay, as the thesis assumes) and at the
measured base pose: the loop of eqs. 4.14-4.15 is then closed on the integrated
reference, so a lagging or saturated servo cannot wind the integrator up. The
measured joints initialise ``q_ref`` on the first tick.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from usm_motion_control.chains import solve_split
from usm_motion_control.joint_integration import integrate_joint_reference
from usm_motion_control.kinematics import UsmKinematics
from usm_motion_control.rate_limit import rate_limited
from usm_motion_control.tasks import PositionTask

FRONT_FRAME = "end_effector"
REAR_FRAME = "rear"
_E1 = np.array([1.0, 0.0, 0.0])


def bending_rotation(los_base: np.ndarray, curve_factor: float) -> Rotation:
    """q_t of eqs. 4.7-4.9: rotation by ``c_f * gamma`` about ``e1 x v`` (base_link).

    Identity when ``v`` is (anti)parallel to ``e1`` (the axis is undefined;
    anti-parallel LOS vectors are left to the guidance to turn the base).
    """
    k = np.cross(_E1, los_base)                                    # eq. 4.7
    norm = float(np.linalg.norm(k))
    if norm < 1e-9 * max(1.0, float(np.linalg.norm(los_base))):
        return Rotation.identity()
    gamma = float(np.arctan2(norm, los_base @ _E1))
    return Rotation.from_rotvec(curve_factor * gamma * k / norm)   # eqs. 4.8-4.9


def reference_points(base_position: np.ndarray, r_base: Rotation, los_base: np.ndarray,
                     curve_factor: float, front_length: float,
                     rear_length: float) -> tuple[np.ndarray, np.ndarray]:
    """(p_f,d, p_r,d) in world: ``L_f e1`` rotated by q_t, ``-L_r e1`` by q_t^-1."""
    q_t = bending_rotation(los_base, curve_factor)
    front = base_position + r_base.apply(q_t.apply(front_length * _E1))
    rear = base_position + r_base.apply(q_t.inv().apply(-rear_length * _E1))
    return front, rear


def straight_lengths(kin: UsmKinematics) -> tuple[float, float]:
    """(L_f, L_r): base_link to end_effector and to rear with all joints at zero."""
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    return (float(np.linalg.norm(kin.position(FRONT_FRAME))),
            float(np.linalg.norm(kin.position(REAR_FRAME))))


@dataclass(frozen=True)
class ConfigurationParams:
    curve_factor: float = 0.3      # c_f (Table 5.1)
    k_ik: float = 0.5              # K_IK = k_ik * I_3 for both tasks (Table 5.1)
    front_length: float = 0.0      # L_f, m; <= 0: straight-configuration distance from the URDF
    rear_length: float = 0.0       # L_r, m; <= 0: likewise
    enabled: bool = True           # False: joints held at zero ("CC disabled")
    max_joint_acceleration: float = 0.0  # rad/s^2, limit on the change of qdot_ref; <= 0: none


class ConfigurationController:
    """Joint position and velocity references from the LOS vector (eqs. 4.7-4.15)."""

    def __init__(self, kin: UsmKinematics, params: ConfigurationParams) -> None:
        self.kin, self.params = kin, params
        auto_front, auto_rear = straight_lengths(kin)
        self.front_length = params.front_length if params.front_length > 0.0 else auto_front
        self.rear_length = params.rear_length if params.rear_length > 0.0 else auto_rear
        self.q_ref: np.ndarray | None = None
        self.qdot_ref = np.zeros(kin.n_joints)

    def step(self, base_position: np.ndarray, quat_xyzw: np.ndarray, q_measured: np.ndarray,
             los_base: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance the references by ``dt`` (s); return ``(q_ref, qdot_ref)``, canonical order."""
        n = self.kin.n_joints
        if not self.params.enabled:
            self.q_ref = np.zeros(n)
            return self.q_ref.copy(), np.zeros(n)
        if self.q_ref is None:
            self.q_ref = np.clip(np.asarray(q_measured, dtype=float), self.kin.lower, self.kin.upper)
        r_base = Rotation.from_quat(quat_xyzw)
        front, rear = reference_points(base_position, r_base, los_base, self.params.curve_factor,
                                       self.front_length, self.rear_length)
        self.kin.update(base_position, quat_xyzw, self.q_ref)
        gain = self.params.k_ik
        zeta = solve_split(self.kin, [PositionTask(FRONT_FRAME, front, gain)],
                           [PositionTask(REAR_FRAME, rear, gain)], with_base=False)
        qdot = np.clip(np.asarray(zeta[6:], dtype=float), -self.kin.velocity_limit,
                       self.kin.velocity_limit)
        qdot = rate_limited(qdot, self.qdot_ref, self.params.max_joint_acceleration, dt)
        self.q_ref, qdot = integrate_joint_reference(self.q_ref, qdot, dt, self.kin.lower,
                                                     self.kin.upper)
        self.qdot_ref = qdot
        return self.q_ref.copy(), qdot
