"""Thrust allocation: thruster forces u from the commanded base wrench (eqs. 3.8-3.13).

T(q) (6 x m, eqs. 3.10-3.12) maps thruster forces to the wrench on the base
in ``base_link``: tau = T(q) u. Two allocators:

``damped_pinv_allocation`` (the thesis, eq. 3.13):
    u = T^T (T T^T + lambda^2 I)^-1 tau_c, then each u_j clipped to
    [-u_max,j, u_max,j]. Minimises ||T u - tau||^2 + lambda^2 ||u||^2 without
    limits; clipping afterwards changes the wrench in every direction.

``box_allocation`` (beyond the thesis, the default):
    1. the exact minimum-norm solution u0 = T^+ tau; if it is within the
       limits it is the answer (T u = tau to rounding). For T of full row
       rank T^+ = T^T (T T^T)^-1, solved as one 6 x 6 system; should that
       leave a residual (T near rank deficiency, where the normal equations
       square the condition number), a rank-revealing SVD gives u0 instead;
    2. otherwise the bounded least-squares problem
           min ||T u - tau||^2 + mu^2 ||u||^2  s.t.  -u_max <= u <= u_max
       solved exactly by scipy's BVLS active-set method, with a tiny mu
       (1e-3: it only selects the smallest-norm minimiser); saturated thrusters
       stay at their limit and the others take over what they can;
    3. a polish step removes the residual left by mu: the free thrusters
       (strictly inside their limits) absorb r = tau - T u by their minimum-norm
       correction, scaled back if it would push one past its limit.
    The result reports the residual wrench tau - T u: zero (to 1e-9) when tau
    is achievable within the limits, the least-squares remainder when not.

Pure numpy/scipy, no rclpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

DEFAULT_LAMBDA = 0.01
SELECTION_MU = 1e-3
ACHIEVABLE_TOL = 1e-6
_SVD_TOL = 1e-9


@dataclass(frozen=True)
class Allocation:
    thrust: np.ndarray           # u, N, one per thruster (column of T)
    residual: np.ndarray         # tau - T u, [N; N m]
    saturated: np.ndarray        # bool per thruster: at its limit
    achievable: bool             # ||residual|| <= ACHIEVABLE_TOL * max(1, ||tau||)


def _check(T: np.ndarray, tau: np.ndarray, u_max: np.ndarray) -> tuple[np.ndarray, ...]:
    T, tau, u_max = (np.asarray(x, dtype=float) for x in (T, tau, u_max))
    if T.ndim != 2 or T.shape[0] != 6 or tau.shape != (6,) or u_max.shape != (T.shape[1],):
        raise ValueError(f"expected T (6, m), tau (6,), u_max (m,); got {T.shape}, {tau.shape}, "
                         f"{u_max.shape}")
    if not (np.isfinite(T).all() and np.isfinite(tau).all() and np.isfinite(u_max).all()):
        raise ValueError("non-finite allocation input")
    if (u_max <= 0).any():
        raise ValueError("thrust limits must be > 0")
    return T, tau, u_max


def _norm(x: np.ndarray) -> float:
    """||x|| of a vector: the same dot product and root as np.linalg.norm, without its
    dispatch (a few us per call on the reference machine, several per tick)."""
    return math.sqrt(float(x.dot(x)))


def _result(T: np.ndarray, tau: np.ndarray, u: np.ndarray, u_max: np.ndarray,
            residual: np.ndarray | None = None) -> Allocation:
    """The allocation ``u`` with its residual tau - T u (``residual`` if known)."""
    if residual is None:
        residual = tau - T @ u
    achievable = _norm(residual) <= ACHIEVABLE_TOL * max(1.0, _norm(tau))
    return Allocation(u, residual, np.abs(u) >= u_max * (1.0 - 1e-9), achievable)


def damped_pinv_allocation(T: np.ndarray, tau: np.ndarray, u_max: np.ndarray,
                           lam: float = DEFAULT_LAMBDA) -> Allocation:
    """Eq. 3.13: u = T^T (T T^T + lambda^2 I)^-1 tau, then saturation."""
    T, tau, u_max = _check(T, tau, u_max)
    u = T.T @ np.linalg.solve(T @ T.T + lam ** 2 * np.eye(6), tau)
    return _result(T, tau, np.clip(u, -u_max, u_max), u_max)


def _minimum_norm(T: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """u0 = T^+ tau, and tau - T u0 when the normal equations gave it (exact), else the
    SVD's u0 and None."""
    try:
        u0 = T.T @ np.linalg.solve(T @ T.T, tau)
        residual = tau - T @ u0
        if _norm(residual) <= ACHIEVABLE_TOL * 1e-3 * max(1.0, _norm(tau)):
            return u0, residual
    except np.linalg.LinAlgError:
        pass
    U, s, Vt = np.linalg.svd(T, full_matrices=False)
    keep = s > _SVD_TOL * max(1.0, s[0])
    return Vt[keep].T @ ((U[:, keep].T @ tau) / s[keep]), None


def box_allocation(T: np.ndarray, tau: np.ndarray, u_max: np.ndarray) -> Allocation:
    """Limits-respecting allocation with redistribution (module docstring)."""
    T, tau, u_max = _check(T, tau, u_max)
    u0, residual = _minimum_norm(T, tau)
    if (np.abs(u0) <= u_max).all():
        return _result(T, tau, u0, u_max, residual)
    m = T.shape[1]
    A = np.vstack([T, SELECTION_MU * np.eye(m)])
    b = np.concatenate([tau, np.zeros(m)])
    u = lsq_linear(A, b, bounds=(-u_max, u_max), method="bvls").x
    u = np.clip(u, -u_max, u_max)
    free = np.abs(u) < u_max * (1.0 - 1e-9)
    if np.any(free):
        r = tau - T @ u
        du = np.linalg.lstsq(T[:, free], r, rcond=None)[0]
        # largest step in [0, 1] that keeps every free thruster within its limit
        limit = np.where(du > 0, u_max[free], -u_max[free])
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(du != 0, (limit - u[free]) / du, np.inf)
        step = min(1.0, float(np.min(room)))
        candidate = u.copy()
        candidate[free] += step * du
        if _norm(tau - T @ candidate) <= _norm(r):
            u = candidate
    return _result(T, tau, u, u_max)
