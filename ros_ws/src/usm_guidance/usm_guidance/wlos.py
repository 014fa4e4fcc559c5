"""3D waypoint line-of-sight (WLOS) guidance, thesis section 4.1.1 (eqs. 4.1-4.6).

The derivations below are the reference; docs/path_following.md summarises them
and describes the node ``wlos_guidance``, its parameters and the results.

Frames: waypoints and the base position are in ``world`` (z up); the base
attitude ``R_b`` maps ``base_link`` (FLU) vectors to ``world``. Rates and
velocities returned here are body-fixed, in ``base_link`` axes (eq. 2.4).

LOS vector (eqs. 4.1-4.2). For the active segment from waypoint ``a`` to
waypoint ``b`` with unit direction ``n``, the shortest vector from the base to
the segment's line is ``d = (a - p) - ((a - p).n) n`` and the LOS vector is
``v = d + Delta n``.

Desired frame (eq. 4.4). The thesis builds ``R_d = R_x(phi) R_z(psi) R_y(theta)``
(passive intrinsic XZY) with ``phi = pi`` because its base frame is z-down when
upright. In our FLU base frame (``usm_msgs_py.frames``), ``R_flu = R_thesis R_x(pi)``
for body axes expressed in a z-up world, so
``R_x(pi) R_z(psi') R_y(theta') R_x(pi) = R_z(-psi') R_y(-theta')``: the roll
factor disappears (phi = 0, upright) and yaw and pitch change sign. Hence

    R_d = R_z(psi) R_y(theta),  psi = atan2(v_y, v_x),  theta = -atan2(v_z, hypot(v_x, v_y)),

whose first column is ``v / |v|`` (positive FLU pitch is nose *down*, so a
climbing LOS vector gives a negative theta). The thesis's example of Fig. 4.5
(phi = pi, psi' = -pi/4, theta' = pi/4) is the LOS direction (1/2, 1/2, 1/sqrt 2),
i.e. psi = pi/4, theta = -pi/4 here.

Attitude error and rate references (eqs. 4.5-4.6). ``R~ = R_b^T R_d`` is the
desired frame seen from the base. The thesis takes the Euler angles of ``R~``
as the roll, pitch and yaw rate references. We take the rotation vector of
``R~`` instead (axis times angle, in ``base_link``): it equals the Euler angles
to first order, has no singularity at 90 degrees of pitch, and points along the
shortest rotation for large errors. ``[p_r, q_r, r_r] = K_att * rotvec(R~)``,
each component clamped to ``max_rate``; ``K_att = 1`` (1/s) reproduces the
thesis's unit scaling. Surge ``u_r`` is constant; ``v_r = w_r = 0`` (eq. 4.6).
With ``max_angular_acceleration`` a > 0 (an extension) the rate references
change by at most a dt per update, so the step of the attitude error at a
waypoint switch becomes a ramp the dynamic controller can follow (its
reference feed-forward dV_ref/dt of eq. 3.7 then stays within a).

Waypoint switching (the thesis does not state a rule). Let ``s = (p - a).n`` be
the along-track coordinate on the active segment of length ``L``. The segment
is left for the next one when ``s >= max(L - R_acc, 0)`` (the along-track
coordinate has passed a switching plane ``R_acc`` before the segment's end,
but never one behind its start, so a segment shorter than ``R_acc`` is not
skipped from afar; ``R_acc = 0`` switches exactly at the end's normal plane),
or when the base is within ``R_acc`` of the segment's end. Several segments
may be left in one update.
The path is complete when ``s >= L`` on the last segment.

End of the path (``end_behaviour``). ``continue``: the guidance keeps following
the extension of the last segment (the thesis's runs ended with the
simulation). ``hold`` (the default): station keeping at the last waypoint
``b`` with the last segment's heading (its horizontal direction h; level, as
an AUV holds station): the velocity reference is ``R_b^T K_hold (b - p)``, its
norm capped at the surge speed, and the rate references turn the base toward
``R_d(h)`` as above (the LOS vector handed to the configuration controller is
``Delta h``: a straight body). A vertical last segment keeps the base's own
heading. A path with no waypoints holds the base where it is, with its heading.

New paths. A path that replaces one mid-run starts on the segment nearest the
base (the first of equally near ones); the first path starts on its first
segment, as in the thesis.

Integral LOS (``integral_gain`` sigma > 0; Caharija et al., "Integral
line-of-sight guidance and control of underactuated marine vehicles", IEEE
TCST 2016, thesis ref. [5]): a current pushes the base off the path while it
heads along it; ILOS steers the LOS vector by an integral of the cross-track
error, so the base heads into the current (crabs) and stays on the path. With
the cross-track vector ``e = -d`` (base off the line, perpendicular to n; its
horizontal and vertical parts alike, the guidance being 3D) and the integral
state ``e_i`` in the same plane:

    v = -(e + sigma e_i) + Delta n,    de_i/dt = Delta e / (Delta^2 + |e + sigma e_i|^2),

the paper's law, whose rate shrinks as the error grows (its anti-windup). On a
segment switch ``e_i`` is projected onto the new segment's normal plane.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from usm_motion_control.rate_limit import rate_limited
from usm_msgs_py.limits import MAX_COORDINATE

MIN_SEGMENT = 1e-3      # m: a segment shorter than this is refused
END_BEHAVIOURS = ("hold", "continue")


class PathError(ValueError):
    """The waypoints cannot form a path (the message says why)."""


def clean_waypoints(waypoints: np.ndarray) -> np.ndarray:
    """Validate waypoints (N x 3, world) as a path; return them as a float array.

    Raises :class:`PathError` naming the reason: a wrong shape, non-finite
    numbers, a coordinate beyond ``limits.MAX_COORDINATE``, a single waypoint, all
    waypoints equal, or a segment shorter than ``MIN_SEGMENT`` (1 mm). An empty array
    is not a path either (the node treats it as "stop here").
    """
    w = np.asarray(waypoints, dtype=float)
    if w.ndim != 2 or w.shape[1] != 3:
        raise PathError(f"waypoints must be an N x 3 array, got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        bad = sorted({int(i) for i in np.argwhere(~np.isfinite(w))[:, 0]})
        raise PathError(f"waypoints {bad} are not finite (NaN or inf)")
    far = np.flatnonzero(np.any(np.abs(w) > MAX_COORDINATE, axis=1))
    if len(far):
        raise PathError(f"waypoint {int(far[0])} {w[far[0]].tolist()} is outside "
                        f"+-{MAX_COORDINATE:g} m")
    if len(w) == 0:
        raise PathError("the path has no waypoints")
    if len(w) == 1:
        raise PathError("a single waypoint is not a path: need at least 2")
    if np.all(np.linalg.norm(w - w[0], axis=1) < MIN_SEGMENT):
        raise PathError(f"all {len(w)} waypoints are equal")
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    short = np.flatnonzero(lengths < MIN_SEGMENT)
    if len(short):
        k = int(short[0])
        raise PathError(f"segment {k} (waypoint {k} to {k + 1}) is {lengths[k]:.3g} m long, "
                        f"shorter than {MIN_SEGMENT * 1e3:g} mm")
    return w


def los_vector(position: np.ndarray, a: np.ndarray, b: np.ndarray,
               look_ahead: float) -> tuple[np.ndarray, np.ndarray, float]:
    """LOS vector of eqs. 4.1-4.2 for the line through ``a`` and ``b`` (world).

    Returns ``(v, d, s)``: the LOS vector ``v = d + Delta n``, the shortest
    vector ``d`` from ``position`` to the line, and the along-track coordinate
    ``s = (position - a).n``.
    """
    n = (b - a) / np.linalg.norm(b - a)
    ap = a - position
    d = ap - (ap @ n) * n                       # eq. 4.1
    return d + look_ahead * n, d, float(-(ap @ n))  # eq. 4.2


def desired_attitude(v: np.ndarray) -> Rotation:
    """Desired frame R_d of eq. 4.4 in FLU: x along ``v`` (world), zero roll.

    ``R_d = R_z(psi) R_y(theta)``, ``psi = atan2(v_y, v_x)``,
    ``theta = -atan2(v_z, hypot(v_x, v_y))`` (see the module docstring).
    """
    psi = np.arctan2(v[1], v[0])
    theta = -np.arctan2(v[2], np.hypot(v[0], v[1]))
    return Rotation.from_euler("ZY", [psi, theta])   # intrinsic: R_z(psi) R_y(theta)


def attitude_error(r_base: Rotation, r_desired: Rotation) -> Rotation:
    """R~ = R_b^T R_d of eq. 4.5 (the desired frame in base_link axes)."""
    return r_base.inv() * r_desired


def rate_references(r_error: Rotation, gain: float, max_rate: float) -> np.ndarray:
    """[p_r, q_r, r_r] in base_link: gain times the rotation vector of R~, clamped."""
    return np.clip(gain * r_error.as_rotvec(), -max_rate, max_rate)


@dataclass(frozen=True)
class WlosParams:
    look_ahead: float = 3.0        # Delta, m (Table 5.1)
    surge_speed: float = 0.5       # u_r, m/s (eq. 4.6)
    attitude_gain: float = 1.0     # K_att, 1/s
    max_rate: float = 0.5          # rad/s, clamp of each rate reference
    acceptance_radius: float = 0.0  # R_acc, m (switching rule)
    end_behaviour: str = "hold"    # at the end of the path: "hold" or "continue"
    hold_gain: float = 0.3         # K_hold, 1/s (station keeping at the last waypoint)
    integral_gain: float = 0.0     # sigma of ILOS; 0 = plain LOS (the thesis)
    max_angular_acceleration: float = 0.0  # rad/s^2, limit on the rate references' change; 0: none

    def __post_init__(self) -> None:
        if self.end_behaviour not in END_BEHAVIOURS:
            raise ValueError(f"end_behaviour: must be one of {list(END_BEHAVIOURS)}, got "
                             f"{self.end_behaviour!r}")


@dataclass(frozen=True)
class WlosOutput:
    cmd_vel: np.ndarray            # [u, v, w, p, q, r] in base_link (eq. 4.6)
    los_world: np.ndarray          # LOS vector v of eq. 4.2 in world
    los_base: np.ndarray           # the same vector in base_link axes
    active_segment: int            # index i of the segment w_i -> w_{i+1}
    cross_track_error: float       # |d|, m
    along_track: float             # s on the active segment, m
    path_complete: bool
    holding: bool = False          # station keeping (end of the path, or an empty path)
    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))   # ILOS e_i, world, m


class WlosGuidance:
    """Waypoint-following state: the path, the active segment, the switching rule,
    the ILOS integral and the station to hold."""

    def __init__(self, params: WlosParams) -> None:
        self.params = params
        self.waypoints: np.ndarray | None = None
        self.segment = 0
        self.complete = False
        self.integral = np.zeros(3)
        self._reselect = False
        self._station: tuple[np.ndarray, np.ndarray] | None = None   # (point, heading)
        self._stop_here = False
        self._last_stamp: float | None = None
        self._last_rates = np.zeros(3)

    def set_path(self, waypoints: np.ndarray) -> None:
        """Replace the path (also mid-run). The first path starts on its first
        segment; a later one on the segment nearest the base at the next update.
        An empty path means "stop": hold where the base is at the next update.
        Raises :class:`PathError` (and keeps the old path) when it is unusable.
        """
        w = np.asarray(waypoints, dtype=float)
        if w.ndim == 2 and w.shape == (0, 3):
            self._stop_here, self._station = True, None
            return
        cleaned = clean_waypoints(w)
        self._reselect = self.waypoints is not None or self._stop_here
        self.waypoints, self.segment, self.complete = cleaned, 0, False
        self.integral = np.zeros(3)
        self._station, self._stop_here = None, False

    @property
    def stopping(self) -> bool:
        """An empty path was given: the base is held where it was."""
        return self._stop_here

    def _nearest_segment(self, position: np.ndarray) -> int:
        w = self.waypoints
        a, ab = w[:-1], np.diff(w, axis=0)
        t = np.clip(np.einsum("ij,ij->i", position - a, ab) / np.einsum("ij,ij->i", ab, ab),
                    0.0, 1.0)
        return int(np.argmin(np.linalg.norm(a + t[:, None] * ab - position, axis=1)))

    def _advance(self, position: np.ndarray) -> None:
        w, r_acc = self.waypoints, self.params.acceptance_radius
        last = len(w) - 2
        while True:
            a, b = w[self.segment], w[self.segment + 1]
            length = float(np.linalg.norm(b - a))
            s = float((position - a) @ (b - a)) / length
            passed = s >= max(length - r_acc, 0.0) or np.linalg.norm(b - position) <= r_acc
            if self.segment < last:
                if not passed:
                    return
                self.segment += 1
                n = (w[self.segment + 1] - w[self.segment])
                n /= np.linalg.norm(n)
                self.integral -= (self.integral @ n) * n      # into the new normal plane
            else:
                self.complete = self.complete or s >= length
                return

    def update(self, position: np.ndarray, r_base: Rotation,
               t: float | None = None) -> WlosOutput | None:
        """Guidance output for the base pose (world) at time ``t`` (s; the ILOS
        integral and the rate limit need it); None when there is no path and no station."""
        dt = 0.0 if t is None or self._last_stamp is None else max(t - self._last_stamp, 0.0)
        self._last_stamp = t
        out = self._update(position, r_base, dt)
        if out is not None:
            rates = rate_limited(out.cmd_vel[3:], self._last_rates,
                                 self.params.max_angular_acceleration, dt)
            out = dataclasses.replace(out, cmd_vel=np.concatenate([out.cmd_vel[:3], rates]))
            self._last_rates = rates.copy()
        return out

    def _update(self, position: np.ndarray, r_base: Rotation, dt: float) -> WlosOutput | None:
        if self._stop_here and self._station is None:
            heading = r_base.apply([1.0, 0.0, 0.0])
            self._station = (position.copy(), heading)
        if self._station is not None:
            return self._hold(position, r_base, *self._station, segment=0, complete=False)
        if self.waypoints is None:
            return None
        if self._reselect:
            self.segment, self._reselect = self._nearest_segment(position), False
        self._advance(position)
        a, b = self.waypoints[self.segment], self.waypoints[self.segment + 1]
        if self.complete and self.params.end_behaviour == "hold":
            return self._hold(position, r_base, b, b - a, self.segment, True)
        v, d, s = los_vector(position, a, b, self.params.look_ahead)
        sigma = self.params.integral_gain
        if sigma > 0.0:
            error = -d + sigma * self.integral
            delta = self.params.look_ahead
            self.integral += dt * delta * (-d) / (delta**2 + error @ error)
            v = v - sigma * self.integral
        r_error = attitude_error(r_base, desired_attitude(v))
        rates = rate_references(r_error, self.params.attitude_gain, self.params.max_rate)
        cmd = np.concatenate([[self.params.surge_speed, 0.0, 0.0], rates])
        return WlosOutput(cmd_vel=cmd, los_world=v, los_base=r_base.inv().apply(v),
                          active_segment=self.segment, cross_track_error=float(np.linalg.norm(d)),
                          along_track=s, path_complete=self.complete,
                          integral=self.integral.copy())

    def _hold(self, position: np.ndarray, r_base: Rotation, point: np.ndarray,
              heading: np.ndarray, segment: int, complete: bool) -> WlosOutput:
        """Station keeping at ``point`` heading along ``heading`` (module docstring)."""
        p = self.params
        level = np.array([heading[0], heading[1], 0.0])
        if np.linalg.norm(level) < 1e-9:                 # vertical: keep the base's heading
            x = r_base.apply([1.0, 0.0, 0.0])
            level = np.array([x[0], x[1], 0.0]) if np.hypot(x[0], x[1]) > 1e-9 else np.eye(3)[0]
        heading = level
        velocity = p.hold_gain * (point - position)
        speed = float(np.linalg.norm(velocity))
        if speed > p.surge_speed > 0.0:
            velocity *= p.surge_speed / speed
        los = p.look_ahead * heading / np.linalg.norm(heading)
        r_error = attitude_error(r_base, desired_attitude(los))
        rates = rate_references(r_error, p.attitude_gain, p.max_rate)
        cmd = np.concatenate([r_base.inv().apply(velocity), rates])
        return WlosOutput(cmd_vel=cmd, los_world=los, los_base=r_base.inv().apply(los),
                          active_segment=segment,
                          cross_track_error=float(np.linalg.norm(point - position)),
                          along_track=0.0, path_complete=complete, holding=True,
                          integral=self.integral.copy())
