"""Body-velocity dynamic controller of the USM base (eqs. 3.6-3.7).

    tau_c = M(q) a_b                                                   (eq. 3.6)
    a_b   = dV_ref/dt + K_P (V_ref - V) + K_I int_0^t (V_ref - V) dt    (eq. 3.7)

V = [v_b; w_b] is the base twist in ``base_link`` (body-fixed, relative to the
ground: odometry), V_ref the reference (``/usm/cmd_vel``), tau_c the wrench
on the base in ``base_link`` about its origin, [force; torque].

Signs: eq. 3.7 reads a_b = V_dot_ref - K_P V~ - K_I int V~, which stabilises
only with V~ = V - V_ref (actual minus reference); written with the tracking
error V_ref - V, as here, both gain terms carry a plus sign.

The thesis's nonlinear term n(R, q, zeta) (Coriolis, drag, restoring forces)
is not modelled (the thesis drops it at low speed, section 3.3); the integral
term takes up the steady drag. An optional feed-forward wrench (an extension)
adds the joints' rigid-body reaction on the base, M_12(q) qddot + h_b
(``UsmKinematics.base_reaction_wrench``). M(q) = M11(q) (rigid body, from pinocchio) +
M_A(q) (added mass, :mod:`usm_motion_control.added_mass`) when enabled.

Gains, interpreted against Table 5.1: the thesis lists K_P and a "derivative
gain" K_D = diag(0, 0, 0, 0.13, 0.13, 0.13) for a controller whose eq. 3.7 has
K_P and K_I. On a velocity loop the integral of the velocity error is the
position error, so Table 5.1's K_D is the K_I of eq. 3.7 (proportional on
velocity = derivative on position, integral on velocity = proportional on
position). See docs/motion_control.md, "Dynamic controller", for the retuned defaults.

Anti-windup: the integral state (units m and rad: the integral of a velocity
error is a displacement) is clamped per axis to +-integral_limit, and it is
not integrated further in the direction that grows it while the commanded
wrench on that axis is beyond the thrusters' capacity on that axis
(conditional integration; the node passes sum_j |T_ij(q)| u_max,j).

The derivative of the reference is a backward difference of consecutive
references divided by their stamp difference, clipped to +-accel_limit per
axis so that a step reference does not command an impulse.

Pure numpy, no rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _six(values, name: str) -> np.ndarray:
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.shape == (1,):
        v = np.full(6, v[0])
    if v.shape != (6,) or not np.all(np.isfinite(v)) or np.any(v < 0):
        raise ValueError(f"{name} must be 6 finite non-negative numbers, got {values!r}")
    return v


@dataclass(frozen=True)
class VelocityGains:
    """Gains of eq. 3.7 (diagonals), per axis [u, v, w, p, q, r]."""
    kp: np.ndarray = field(default_factory=lambda: np.array([2.0, 2.0, 2.0, 1.0, 1.0, 1.0]))
    ki: np.ndarray = field(default_factory=lambda: np.array([1.5, 1.5, 1.5, 0.6, 0.6, 0.6]))
    reference_feedforward: bool = True
    accel_limit: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0]))
    # M K_I * 1.0 exceeds what the thrusters give in translation and pitch/yaw (surge: 71.5 * 1.5
    # = 107 N > 80 N; yaw: 102 * 0.6 = 61 N m of 76), so the clamp does not cut a reachable steady
    # state there; the thruster-capacity check does the anti-windup
    integral_limit: np.ndarray = field(default_factory=lambda: np.ones(6))
    max_dt: float = 1.0

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "accel_limit", "integral_limit"):
            object.__setattr__(self, name, _six(getattr(self, name), name))
        if not self.max_dt > 0.0:
            raise ValueError(f"max_dt must be > 0, got {self.max_dt}")


@dataclass(frozen=True)
class ControlOutput:
    wrench: np.ndarray           # tau_c, [force; torque] in base_link, N and N m
    acceleration: np.ndarray     # a_b of eq. 3.7
    integral: np.ndarray         # int (V_ref - V) dt after this step, m and rad
    error: np.ndarray            # V_ref - V


class BodyVelocityController:
    """Eqs. 3.6-3.7 for a sequence of stamped (V_ref, V, M) samples.

    Call :meth:`update` once per control tick with the tick's stamp; the first
    call (or one after a gap longer than ``max_dt``) has no time step, so it
    neither integrates nor differentiates the reference.
    """

    def __init__(self, gains: VelocityGains | None = None) -> None:
        self.gains = gains or VelocityGains()
        self.reset()

    def reset(self) -> None:
        self.integral = np.zeros(6)
        self._last_stamp: int | None = None
        self._last_ref: np.ndarray | None = None

    def update(self, stamp_ns: int, v_ref: np.ndarray, v: np.ndarray, M: np.ndarray,
               wrench_limit: np.ndarray | None = None,
               feedforward: np.ndarray | None = None) -> ControlOutput:
        """One tick. ``wrench_limit`` (6,): per-axis wrench the thrusters can give
        (e.g. sum_j |T_ij| u_max,j); beyond it the integral is held (anti-windup).
        ``feedforward`` (6,): a wrench added to M a_b (the joints' reaction on the
        base, :meth:`UsmKinematics.base_reaction_wrench`)."""
        v_ref, v, M = (np.asarray(x, dtype=float) for x in (v_ref, v, M))
        ff = np.zeros(6) if feedforward is None else np.asarray(feedforward, dtype=float)
        limit = np.full(6, np.inf) if wrench_limit is None else np.asarray(wrench_limit, dtype=float)
        if v_ref.shape != (6,) or v.shape != (6,) or M.shape != (6, 6):
            raise ValueError("expected V_ref (6,), V (6,) and M (6, 6)")
        if not (np.all(np.isfinite(v_ref)) and np.all(np.isfinite(v)) and np.all(np.isfinite(M))
                and ff.shape == (6,) and np.all(np.isfinite(ff))):
            raise ValueError("non-finite controller input")
        g = self.gains
        dt = None
        if self._last_stamp is not None:
            dt = (stamp_ns - self._last_stamp) * 1e-9
            if not 0.0 < dt <= g.max_dt:
                dt = None
        error = v_ref - v
        ref_rate = np.zeros(6)
        if dt is not None and g.reference_feedforward and self._last_ref is not None:
            ref_rate = np.clip((v_ref - self._last_ref) / dt, -g.accel_limit, g.accel_limit)
        integral = self.integral
        if dt is not None:
            candidate = np.clip(integral + error * dt, -g.integral_limit, g.integral_limit)
            # conditional integration: hold an axis whose wrench is saturated and
            # whose integral would grow further in the saturating direction
            tau_prev = M @ (ref_rate + g.kp * error + g.ki * integral) + ff
            blocked = (np.abs(tau_prev) > limit) & (np.sign(error) == np.sign(tau_prev))
            integral = np.where(blocked, integral, candidate)
        a_b = ref_rate + g.kp * error + g.ki * integral
        tau = M @ a_b + ff
        self.integral = integral
        self._last_stamp, self._last_ref = int(stamp_ns), v_ref.copy()
        return ControlOutput(tau, a_b, integral.copy(), error)
