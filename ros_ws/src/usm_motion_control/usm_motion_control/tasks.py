"""Kinematic tasks for the task-priority inverse kinematics (eqs. 3.1-3.2, 4.10-4.18).

A task is a task variable sigma(eta, q) (eq. 3.1) with a Jacobian
sigma_dot = J_T zeta (eq. 3.2), a desired value sigma_d and a desired rate
sigma_dot_d. Each task class here evaluates, for the current state of a
:class:`~usm_motion_control.kinematics.UsmKinematics`, the numbers the CLIK law
(eq. 3.4, see :mod:`usm_motion_control.srmtp`) needs, as a :class:`TaskTerms`:

    jacobian     J_T restricted to the requested columns of zeta (m x c)
    error        sigma_d - sigma (m,)
    feedforward  sigma_dot_d (m,)
    gain         K (m x m), positive definite

``columns`` are indices into the system velocity zeta = [v_b, w_b, qdot]
(eq. 2.4): 0..5 the body-fixed base twist, 6 + k the rate of canonical joint
k (joint_1 .. joint_n, tail to head). Passing only joint columns gives the
joint-only problem of eq. 4.13; passing 0..5 as well gives the full problem.

All positions are in ``world``.
"""
from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .kinematics import UsmKinematics

_DISTANCE_EPS = 1e-9


@dataclass(frozen=True)
class TaskTerms:
    """The CLIK inputs of one task for one state: J_T, sigma_d - sigma, sigma_dot_d, K."""
    jacobian: np.ndarray
    error: np.ndarray
    feedforward: np.ndarray
    gain: np.ndarray

    @property
    def dimension(self) -> int:
        return int(self.error.shape[0])


class Task(Protocol):
    """Anything with ``terms(kin, columns) -> TaskTerms`` is a task."""

    def terms(self, kin: UsmKinematics, columns: np.ndarray) -> TaskTerms: ...


def gain_matrix(gain: float | np.ndarray, m: int) -> np.ndarray:
    """K as an m x m matrix from a scalar, a diagonal (m,) or a full (m, m) array."""
    g = np.asarray(gain, dtype=float)
    if not np.all(np.isfinite(g)):
        raise ValueError("gain must be finite")
    if g.ndim <= 1 and g.shape in ((), (m,)):
        if np.any(g < 0.0):
            raise ValueError(f"gain must be >= 0, got {g}")
        return np.diag(np.broadcast_to(g, (m,))).astype(float)
    if g.shape != (m, m):
        raise ValueError(f"gain must be a scalar, ({m},) or ({m}, {m}); got shape {g.shape}")
    if np.any(np.linalg.eigvalsh(0.5 * (g + g.T)) < 0.0):
        raise ValueError("gain matrix must be positive semi-definite")
    return g.copy()


_Q_INDEX: weakref.WeakKeyDictionary[UsmKinematics, np.ndarray] = weakref.WeakKeyDictionary()


def joint_positions(kin: UsmKinematics) -> np.ndarray:
    """Joint angles of the last ``kin.update`` in canonical order, rad."""
    idx = _Q_INDEX.get(kin)
    if idx is None:
        idx = np.array([kin.model.joints[kin.model.getJointId(name)].idx_q
                        for name in kin.joint_names], dtype=int)
        _Q_INDEX[kin] = idx
    return kin.configuration()[idx]


class PositionTask:
    """Position of a frame's origin in ``world`` (eqs. 4.10-4.12).

    sigma = p_frame (3,), J_T = J_pos (eq. 4.12; its joint columns are eq. 4.13).
    ``target_velocity`` is sigma_dot_d in ``world`` (zero when omitted).
    """

    def __init__(self, frame: str, target: np.ndarray, gain: float | np.ndarray,
                 target_velocity: np.ndarray | None = None) -> None:
        self.frame = frame
        self.target = _vector(target, 3, "target")
        self.target_velocity = (np.zeros(3) if target_velocity is None
                                else _vector(target_velocity, 3, "target_velocity"))
        self.gain = gain_matrix(gain, 3)

    def sigma(self, kin: UsmKinematics) -> np.ndarray:
        return kin.position(self.frame)

    def terms(self, kin: UsmKinematics, columns: np.ndarray) -> TaskTerms:
        J = kin.position_jacobian(self.frame)[:, columns]
        return TaskTerms(J, self.target - self.sigma(kin), self.target_velocity.copy(), self.gain)


class PositionNormTask:
    """Distance between a frame's origin and a point in ``world`` (eqs. 4.16-4.18).

    sigma_n = ||p_o - p|| (scalar), and differentiating it gives

        sigma_dot_n = -(p_o - p)^T / ||p_o - p|| * p_dot = (p - p_o)^T / ||p - p_o|| J_pos zeta.

    Eqs. 4.17-4.18 of the thesis print the factor (p_o - p)^T without the
    minus sign of the chain rule; with that sign a task with a nonzero desired
    norm would attract the point instead of pushing it away, so the sign here
    is the derived one. When the point coincides with p_o (distance < 1e-9 m)
    the gradient is undefined; the Jacobian row is then zero (sigma = 0, the
    attractive task is met).
    """

    def __init__(self, frame: str, point: np.ndarray, desired_norm: float, gain: float) -> None:
        if not np.isfinite(desired_norm) or desired_norm < 0.0:
            raise ValueError(f"desired_norm must be finite and >= 0, got {desired_norm}")
        self.frame = frame
        self.point = _vector(point, 3, "point")
        self.desired_norm = float(desired_norm)
        self.gain = gain_matrix(gain, 1)

    def sigma(self, kin: UsmKinematics) -> float:
        return float(np.linalg.norm(kin.position(self.frame) - self.point))

    def terms(self, kin: UsmKinematics, columns: np.ndarray) -> TaskTerms:
        d = kin.position(self.frame) - self.point
        distance = float(np.linalg.norm(d))
        if distance < _DISTANCE_EPS:
            J = np.zeros((1, len(columns)))
        else:
            J = (d / distance) @ kin.position_jacobian(self.frame)[:, columns]
            J = J.reshape(1, -1)
        return TaskTerms(J, np.array([self.desired_norm - distance]), np.zeros(1), self.gain)


class JointTask:
    """Angles of named joints: sigma = q[joints], J_T = selection rows of zeta.

    ``targets`` in rad, ``target_velocities`` (optional) in rad/s. When the
    column set does not contain a joint (e.g. it belongs to the other chain)
    its row is zero.
    """

    def __init__(self, joints: Sequence[str], targets: np.ndarray, gain: float | np.ndarray,
                 target_velocities: np.ndarray | None = None) -> None:
        self.joints = list(joints)
        m = len(self.joints)
        if m == 0:
            raise ValueError("a joint task needs at least one joint")
        self.targets = _vector(targets, m, "targets")
        self.target_velocities = (np.zeros(m) if target_velocities is None
                                  else _vector(target_velocities, m, "target_velocities"))
        self.gain = gain_matrix(gain, m)

    def _indices(self, kin: UsmKinematics) -> np.ndarray:
        try:
            return np.array([kin.joint_names.index(name) for name in self.joints])
        except ValueError as exc:
            raise KeyError(f"unknown joint in {self.joints}; known: {kin.joint_names}") from exc

    def sigma(self, kin: UsmKinematics) -> np.ndarray:
        return joint_positions(kin)[self._indices(kin)]

    def terms(self, kin: UsmKinematics, columns: np.ndarray) -> TaskTerms:
        idx = self._indices(kin)
        J = (np.asarray(columns)[None, :] == (6 + idx)[:, None]).astype(float)
        return TaskTerms(J, self.targets - joint_positions(kin)[idx],
                         self.target_velocities.copy(), self.gain)


def _vector(value: np.ndarray, n: int, name: str) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
    return v
