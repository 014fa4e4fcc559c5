"""Strip-theory (cross-flow) drag of an articulated slender body, per link.

The model of Kelasidi et al. ("Modeling of underwater snake robots", ICRA
2014) and of Morison's equation for slender members, as geometry-based
simulators (Stonefish, Vortex) apply it: each link is a circular cylinder of
diameter D = 2 r and length L, cut into strips; each strip feels the drag of
the water flowing past it, computed from the velocity of the water relative
to that strip. Frame: the link frame (x along the body, origin at the link's
centre, which is its centre of mass). With the link's velocity relative to
the water (u, v, w) (the current subtracted) and its angular velocity
(p, q, r), the strip at station s in [-L/2, L/2] moves at

    v(s) = (u, v + s r, w - s q)          (rigid link: v + omega x s e_x)

and feels, per unit length,

    f_n(s) = -1/2 rho C_D,n D |v_n(s)| v_n(s)     v_n = (v + s r, w - s q)
    f_t    = -1/2 rho C_f (pi D) |u| u            skin friction along the axis.

Integrated over the link (Gauss-Legendre stations, ``stations`` per link):

    F = (F_t L, int f_n ds),   M_y = -int s f_z ds,   M_z = int s f_y ds,

so the yaw and pitch damping of a turning or bending body emerge from the
integration, with no separate rotational term. Two more terms:

* pressure drag on an end face only where it leads the flow: the head's face
  (at +L/2 of the head link) when u > 0, the tail's face (at -L/2 of the
  tail link) when u < 0, F_x = -1/2 rho C_D,end (pi r^2) |u| u on that link.
  It acts on the axis, so it has no moment. The faces between links are
  covered by the joints and feel nothing.
* roll damping from skin friction on the turning surface (wall speed p r):
  M_x = -1/2 rho C_f (2 pi r) r^2 L |p| p = -pi rho C_f r^3 L |p| p. Small,
  as it is for a real smooth cylinder.

Lift: a yawed cylinder's cross-flow drag already has a component normal to
the flow (the Allen-Perkins viscous term); the potential-flow part is the
Munk moment of the added mass, which MuJoCo applies (see
:mod:`usm_sim.hydrodynamics`). No Kutta or Magnus lift is added: a circular
section has no sharp trailing edge, and the roll rates are small.

For the straight robot this gives closed forms (:func:`surge_coefficient`,
:func:`sway_coefficient`, :func:`yaw_damping_coefficient`) that the tests
check the simulation against. The coefficients and their sources are in the
robot description (``robots/usm9.yaml``) and ``docs/simulator.md``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StripCoefficients:
    """Drag coefficients of the strip model (dimensionless) and the stations per
    link; the values and their sources are in the robot description."""
    normal_drag: float      # C_D,n of a cylinder in cross flow
    skin_friction: float    # C_f on the wetted surface
    end_drag: float         # C_D,end of a leading flat end face
    stations: int           # Gauss-Legendre stations per link


class StripDrag:
    """The strip-theory wrench of every link, vectorised over links and stations.

    ``lengths`` are the link lengths in the order the wrench rows come in;
    ``head`` and ``tail`` are the rows of the links whose outer end faces can
    lead the flow (+x end of ``head``, -x end of ``tail``).

    With h = L/2 and the stations s_k = h xi_k (Gauss-Legendre nodes xi_k,
    weights w_k), every normal velocity is linear in [v, w, h q, h r] with
    constant coefficients, and F = -k_n h sum_k w_k |v_n| v_n,
    M = -k_n h^2 sum_k w_k xi_k |v_n| v_n: two constant matrices and a scale
    per link, so that one step is a handful of array operations.
    """

    def __init__(self, lengths: Sequence[float], radius: float, density: float,
                 coefficients: StripCoefficients, head: int, tail: int) -> None:
        lengths = np.asarray(lengths, dtype=float)
        n, m = len(lengths), coefficients.stations
        xi, weight = np.polynomial.legendre.leggauss(m)
        half = 0.5 * lengths
        # [u, v, w, h p, h q, h r] -> [v + s_k r (k = 1..m), w - s_k q (k = 1..m)]
        self._scale = np.column_stack([np.ones((n, 3)), np.repeat(half[:, None], 3, axis=1)])
        to_normal = np.zeros((6, 2 * m))
        to_normal[1, :m], to_normal[5, :m] = 1.0, xi
        to_normal[2, m:], to_normal[4, m:] = 1.0, -xi
        self._to_normal = to_normal
        # |v_n| v_n at the stations -> [F_y, F_z, M_y, M_z] / (-k_n h, -k_n h, -k_n h^2, -k_n h^2)
        to_wrench = np.zeros((2 * m, 4))
        to_wrench[:m, 0], to_wrench[m:, 1] = weight, weight
        to_wrench[m:, 2], to_wrench[:m, 3] = -weight * xi, weight * xi
        self._to_wrench = to_wrench
        k_n = 0.5 * density * coefficients.normal_drag * 2.0 * radius
        self._wrench_scale = -k_n * np.column_stack([half, half, half**2, half**2])
        self._m = m
        # [F_x, M_x] = -[k_axial, k_roll] |(u, p)| (u, p)
        k_axial = 0.5 * density * coefficients.skin_friction * 2.0 * math.pi * radius * lengths
        k_roll = math.pi * density * coefficients.skin_friction * radius**3 * lengths
        self._axial_scale = -np.column_stack([k_axial, k_roll])
        self._k_end = 0.5 * density * coefficients.end_drag * math.pi * radius**2
        self._head, self._tail = head, tail
        self._out = np.zeros((n, 6))

    def wrench(self, velocity: np.ndarray) -> np.ndarray:
        """Link-frame [F, M] per link, (n, 6), from the link-frame velocity relative
        to the water [u, v, w, p, q, r] per link, (n, 6). The returned array is reused."""
        m, out = self._m, self._out
        normal = np.dot(velocity * self._scale, self._to_normal)           # (n, 2m)
        square = normal * normal
        speed = np.sqrt(square[:, :m] + square[:, m:])
        drag = np.dot((normal.reshape(-1, 2, m) * speed[:, None, :]).reshape(-1, 2 * m),
                      self._to_wrench) * self._wrench_scale
        out[:, 1:3] = drag[:, :2]
        out[:, 4:6] = drag[:, 2:]
        axial = velocity[:, ::3]                                            # (u, p)
        out[:, ::3] = self._axial_scale * np.abs(axial) * axial
        head, tail = float(velocity[self._head, 0]), float(velocity[self._tail, 0])
        if head > 0.0:
            out[self._head, 0] -= self._k_end * head * head
        if tail < 0.0:
            out[self._tail, 0] += self._k_end * tail * tail
        return out


# -- closed forms for the straight robot (used by the tests and the docs) -----------------
def surge_coefficient(total_length: float, radius: float, density: float,
                      c: StripCoefficients) -> float:
    """k in F = k u^2 for the straight robot in surge: skin friction on the whole
    wetted side plus the leading end face, 1/2 rho (C_f pi D L + C_D,end pi r^2)."""
    return 0.5 * density * (c.skin_friction * 2.0 * math.pi * radius * total_length
                            + c.end_drag * math.pi * radius**2)


def sway_coefficient(total_length: float, radius: float, density: float,
                     c: StripCoefficients) -> float:
    """k in F = k v^2 for the straight robot in sway (or heave): 1/2 rho C_D,n D L."""
    return 0.5 * density * c.normal_drag * 2.0 * radius * total_length


def yaw_damping_coefficient(front: float, rear: float, radius: float, density: float,
                            c: StripCoefficients) -> float:
    """k in M = k r^2 for the straight robot turning in place about a point
    ``front`` m behind its head end and ``rear`` m ahead of its tail end:
    int |s r| (s r) s ds = |r| r (front^4 + rear^4) / 4, times 1/2 rho C_D,n D."""
    return 0.5 * density * c.normal_drag * 2.0 * radius * (front**4 + rear**4) / 4.0
