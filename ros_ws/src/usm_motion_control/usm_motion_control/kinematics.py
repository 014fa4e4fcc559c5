"""Kinematics of the USM from its URDF, with pinocchio (chapter 2, eqs. 3.10-3.12).

The model is built from the URDF string on ``/robot_description`` with a
free-flyer root at ``base_link``. Its velocity vector is pinocchio's
free-flyer tangent: the body-fixed base twist followed by the joint rates,
which is exactly the system velocity of eq. 2.4,

    zeta = [v_b, w_b, qdot] in R^(6+n),  v_b, w_b in base_link coordinates.

Columns of every Jacobian here follow that order with joints in the canonical
order joint_1 .. joint_n (tail to head), whatever order pinocchio chose.

No rclpy import: this module is used offline (analysis, tests) as well.
"""
from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from .urdf_geometry import LinkCylinder, link_cylinders

_JOINT = re.compile(r"^joint_(\d+)$")


class UsmKinematics:
    """Forward and differential kinematics of one USM.

    Call :meth:`update` with the base pose and joint angles, then query poses
    and Jacobians of any named frame (links ``link_i``, joint frames
    ``joint_i_frame``, ``base_link``, ``end_effector``, ``rear``, thrusters,
    CAPs).

    Attributes: ``joint_names`` (canonical order), ``lower``/``upper`` joint
    limits (rad), ``velocity_limit`` (rad/s), ``thruster_names`` and
    ``max_thrust`` (N, symmetric saturation) in description order,
    ``cap_names``, ``frame_names`` (every named frame), ``link_cylinders``
    (the links' collision cylinders, :mod:`usm_motion_control.urdf_geometry`).
    """

    def __init__(self, urdf: str) -> None:
        self.model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        joints = [(int(m.group(1)), name) for name in self.model.names
                  if (m := _JOINT.match(name))]
        joints.sort()
        self.joint_names: list[str] = [name for _, name in joints]
        self.n_joints = len(self.joint_names)
        # canonical joint k -> pinocchio q / v indices
        ids = [self.model.getJointId(name) for name in self.joint_names]
        self._q_idx = np.array([self.model.joints[j].idx_q for j in ids])
        self._v_cols = np.concatenate(
            [np.arange(6), [self.model.joints[j].idx_v for j in ids]]).astype(int)
        self.lower = self.model.lowerPositionLimit[self._q_idx].copy()
        self.upper = self.model.upperPositionLimit[self._q_idx].copy()
        self.velocity_limit = self.model.velocityLimit[self._v_cols[6:]].copy()
        self.frame_names = [f.name for f in self.model.frames
                            if f.type == pin.FrameType.BODY]
        self._frame_ids = {name: self.model.getFrameId(name, pin.FrameType.BODY)
                           for name in self.frame_names}
        # Thrusters and CAPs, in the order of the description, from the
        # <usm_thruster>/<usm_cap> elements of the URDF (see usm_sim.urdf).
        root = ET.fromstring(urdf.encode())      # bytes: an encoding declaration is allowed
        thrusters = root.findall("usm_thruster")
        self.thruster_names: list[str] = [el.get("frame") for el in thrusters]
        self.max_thrust: np.ndarray = np.array([float(el.get("max_thrust")) for el in thrusters])
        self.cap_names: list[str] = [el.get("frame") for el in root.findall("usm_cap")]
        for name in self.thruster_names + self.cap_names:
            if name not in self._frame_ids:
                raise ValueError(f"URDF names frame {name!r} as a thruster or CAP, but has no such link")
        self.link_cylinders: list[LinkCylinder] = link_cylinders(urdf)
        self._weightless: tuple[pin.Model, pin.Data] | None = None   # base_reaction_wrench's
        self._q = pin.neutral(self.model)
        self.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(self.n_joints))

    # -- state ---------------------------------------------------------------
    def update(self, position: np.ndarray, quat_xyzw: np.ndarray, q: np.ndarray) -> None:
        """Set the base pose in ``world`` and the joint angles (canonical order).

        Computes forward kinematics (eq. 2.6) and the joint Jacobians.
        """
        q = np.asarray(q, dtype=float)
        position = np.asarray(position, dtype=float)
        quat = np.asarray(quat_xyzw, dtype=float)
        if q.shape != (self.n_joints,):
            raise ValueError(f"expected {self.n_joints} joint angles, got shape {q.shape}")
        if position.shape != (3,) or quat.shape != (4,):
            raise ValueError(f"expected a 3-vector and an [x, y, z, w] quaternion, "
                             f"got shapes {position.shape} and {quat.shape}")
        norm = math.sqrt(float(quat.dot(quat)))    # np.linalg.norm's arithmetic, without its dispatch
        if not (np.isfinite(q).all() and np.isfinite(position).all() and math.isfinite(norm)):
            raise ValueError("base pose and joint angles must be finite")
        if norm < 1e-9:
            raise ValueError("the base quaternion has zero norm")
        self._q[:3] = position
        self._q[3:7] = quat / norm
        self._q[self._q_idx] = q
        pin.computeJointJacobians(self.model, self.data, self._q)
        pin.updateFramePlacements(self.model, self.data)

    def configuration(self) -> np.ndarray:
        """The pinocchio configuration vector of the last :meth:`update`."""
        return self._q.copy()

    def frame_id(self, frame: str) -> int:
        """pinocchio id of a named frame (a URDF link); KeyError if unknown."""
        try:
            return self._frame_ids[frame]
        except KeyError:
            raise KeyError(f"unknown frame {frame!r}; known: {self.frame_names}") from None

    # -- forward kinematics ----------------------------------------------------
    def pose(self, frame: str) -> tuple[np.ndarray, np.ndarray]:
        """(R, p) of ``frame`` in ``world``: T^I_frame of eq. 2.6."""
        placement = self.data.oMf[self.frame_id(frame)]
        return placement.rotation.copy(), placement.translation.copy()

    def position(self, frame: str) -> np.ndarray:
        return self.data.oMf[self.frame_id(frame)].translation.copy()

    # -- differential kinematics -------------------------------------------------
    def _jacobian(self, frame: str, ref: pin.ReferenceFrame) -> np.ndarray:
        J = pin.getFrameJacobian(self.model, self.data, self.frame_id(frame), ref)
        return J[:, self._v_cols]

    def geometric_jacobian(self, frame: str) -> np.ndarray:
        """J_g of eqs. 2.20-2.21, 6 x (6+n): V^i_Ii = J_g zeta.

        The body twist [v; w] of ``frame`` (velocity of its origin and its
        angular velocity, both in the frame's own axes) from zeta. Its first
        six columns are Ad^-1_{T^b_i} (eq. 2.14), the rest Ad^-1_{T^b_i} J_i
        (eqs. 2.16-2.19), joints in canonical order.
        """
        return self._jacobian(frame, pin.ReferenceFrame.LOCAL)

    def position_jacobian(self, frame: str) -> np.ndarray:
        """J_pos of eq. 4.12, 3 x (6+n): zeta -> velocity of the frame origin in ``world``.

        The task is the world position of the frame (eq. 4.10), so its rate
        is the linear part of the twist in world axes (eq. 4.11):
        R^I_i J_g(1:3) (eq. 4.12 writes J_g(1:3), leaving the rotation to
        world axes implicit).
        """
        return self._jacobian(frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]

    def point_jacobian(self, frame: str, point: np.ndarray) -> np.ndarray:
        """3 x (6+n): zeta -> world velocity of the world ``point`` carried by ``frame``'s body.

        v_p = v_o + w x (p - p_o): J = J_pos - [p - p_o]_x J_w, with J_pos and the
        angular rows J_w of the frame in world axes (eq. 4.12 at a moving point).
        """
        J = self._jacobian(frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        r = np.asarray(point, dtype=float) - self.data.oMf[self.frame_id(frame)].translation
        return J[:3] - pin.skew(r) @ J[3:]

    def position_jacobian_joints(self, frame: str) -> np.ndarray:
        """The joint-only columns of J_pos, eq. 4.13, 3 x n: world velocity of
        the frame origin from qdot with the base held still."""
        return self.position_jacobian(frame)[:, 6:]

    # -- actuation ------------------------------------------------------------------
    def thruster_matrix(self, thrusters: list[str] | None = None) -> np.ndarray:
        """Thruster configuration matrix T(q) of eqs. 3.10-3.12, 6 x m.

        Column j is B_j(q) = (Ad^-1_{T^b_tj})^T [1, 0_5] (eq. 3.11): the force
        and moment on the base (in base_link axes, about its origin) of a unit
        thrust of thruster j along its frame's x axis,
        [R^b_tj e_x; p^b_btj x R^b_tj e_x]. It is the transpose of the first
        row of the base columns of that thruster's geometric Jacobian
        (eq. 3.10). (The block matrix printed in eq. 3.11 writes R^bT where
        the transpose of Ad^-1 of eq. 2.14 has R; the code uses the
        transpose itself, which is what MuJoCo's actuator forces confirm.)
        ``thrusters`` defaults to :attr:`thruster_names`.
        """
        names = self.thruster_names if thrusters is None else thrusters
        base = self._v_cols[:6]          # the first row of each J_g's base columns, no copy of J_g
        return np.column_stack([pin.getFrameJacobian(self.model, self.data, self.frame_id(n),
                                                     pin.ReferenceFrame.LOCAL)[0, base]
                                for n in names])

    def base_reaction_wrench(self, base_twist: np.ndarray, qdot: np.ndarray,
                             qddot: np.ndarray) -> np.ndarray:
        """The base wrench [force; torque] (base_link, about its origin) that keeps the base
        unaccelerated while the joints move with ``qdot``, ``qddot`` and the base with
        ``base_twist`` (eq. 2.4): the base rows of RNEA(q, [V, qdot], [0, qddot]) of the
        rigid multibody without gravity (neutral buoyancy), i.e. M_12(q) qddot + h_b(q, zeta),
        the coupling and velocity terms that eq. 3.6 leaves out. Rigid body only: the
        water's added mass of the moving links is not in it.
        """
        if self._weightless is None:            # built once, on first use: buoyancy cancels gravity
            model = pin.Model(self.model)
            model.gravity.setZero()
            self._weightless = (model, model.createData())
        model, data = self._weightless
        v, a = np.zeros(model.nv), np.zeros(model.nv)
        v[self._v_cols] = np.concatenate([np.asarray(base_twist, float), np.asarray(qdot, float)])
        a[self._v_cols[6:]] = np.asarray(qddot, float)
        tau = pin.rnea(model, data, self._q, v, a)
        return np.array(tau[:6])

    def base_inertia(self) -> np.ndarray:
        """M11(q) of eq. 3.6: the 6x6 base block of the rigid-body mass matrix.

        In base_link coordinates about the base origin, for base accelerations
        in the body-fixed convention of zeta (eq. 2.4); rigid body only (no
        added mass). Depends on q: the links' mass distribution about the base.
        """
        M = pin.crba(self.model, self.data, self._q)
        return np.array(M[:6, :6])
