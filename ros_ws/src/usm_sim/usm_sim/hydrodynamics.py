"""Hydrodynamic model of the USM links: buoyancy, drag and added mass.

The thesis simulates the robot in Vortex, whose hydrodynamics are nonlinear
drag and added mass from the robot's geometry (section 5.1); the thesis has
no analytical model of them ("no 3D analytical model available", section
3.3). This is our stand-in, per link, with its numbers in docs/simulator.md.

Every link i is a solid cylinder of radius r and length L_i, displacing
V_i = pi r^2 L_i of water (density rho, that of the description). The forces
on it, all per link and in the link frame (x along the body):

Weight and buoyancy (neutral: B_i = rho V_i g = m_i g).
    Gravity acts on the link mass at the centre of mass (COM); buoyancy acts
    at the centre of buoyancy (COB), ``cob_height`` h (default 1 cm) above
    the COM along the link's z axis. Net force zero, righting couple
    tau_i = (h z_i) x (B_i e_z) in world, which rolls and pitches the robot
    back upright (restoring moment of the straight robot in roll: sum m_i g h
    = 6.7 N m/rad). MuJoCo's fluid models add no buoyancy of their own (only
    drag, lift and the added-mass gyroscopic terms; ``engine_passive.c``), so
    buoyancy is modelled here: MuJoCo's gravity compensation (``gravcomp=1``)
    cancels the weight at the COM and :meth:`HydroForces.apply` adds the
    couple through ``xfrc_applied``.

Drag (``drag`` in the robot description, or the simulator's ``hydrodynamics``
parameter).
    ``strip`` (the default): slender-body strip theory along every link,
    :mod:`usm_sim.strip_theory`, from each link's velocity relative to the
    water (the current subtracted), applied through ``xfrc_applied``. MuJoCo's
    own drag and lift are off (``fluidcoef`` all zero, viscosity zero), so
    nothing is counted twice; MuJoCo's fluid model then contributes only the
    added-mass (Kirchhoff) terms below. For the default robot: surge
    12.5 |u| u N, sway 280 |v| v N.
    ``ellipsoid``: MuJoCo's ellipsoid model on every link geom, with the
    water's density and viscosity and the current as the medium velocity
    (``option/wind``), ``fluidcoef`` = [blunt drag 0.5, slender drag 0.25,
    angular drag 1.5, Kutta lift 1.0, Magnus lift 1.0] (MuJoCo's defaults).
    Each link gets the blunt frontal drag of a free ellipsoid, although in the
    assembled body only the head meets the flow end-on: surge 151 |u| u N,
    sway 349 |v| v N, 12 times too much axial drag. Kept for comparison.

Added mass (strip theory).
    A slender circular cylinder moving sideways carries the water of its own
    volume: transverse added mass m_t,i = C_t rho V_i (C_t = 1, 2D potential
    flow), transverse added moment of inertia I_t,i = C_t rho V_i L_i^2 / 12
    (the same strips about the link centre), no roll added inertia (a circle
    turning about its axis moves no water). Axially only the flat end faces
    of the assembled robot push water: a disc has (8/3) rho r^3, the two
    ends 3.3 kg for the default robot, about 5 % of its displaced mass, so
    m_x,i = C_x rho V_i with C_x = 0.05. For the default robot
    (68.1 kg): transverse total 68.1 kg (effective mass 136.2 kg), axial
    3.4 kg (effective 71.5 kg).

    MuJoCo computes the ellipsoid model's virtual-mass coefficients and
    applies the added-mass gyroscopic (Kirchhoff) terms -w x p and -v x p
    (p = M_A v), but not the acceleration term -M_A dv/dt (google-deepmind/
    mujoco issue #3452). An explicit -M_A a with M_A close to the link mass
    oscillates, so the model is split (M_A = m_t 1 - Delta e_x e_x^T with
    Delta = m_t - m_x):

    * the isotropic part m_t and the rotational I_t are folded into the
      body's mass and inertia (exact: a rigid body responds to them exactly
      like to added mass; gravity compensation removes their weight);
    * the remainder, a *negative* axial mass -Delta, is applied as the
      force +Delta (du/dt) e_x, du/dt being the link's axial acceleration of
      the previous physics step (finite difference of a velocimeter,
      smoothed by a first-order filter that gives the newest sample the
      weight ``acceleration_filter`` = 0.5, against one-step contact spikes). This
      positive feedback converges without oscillating, because M - D stays
      positive definite: the generalised eigenvalues of D x = lambda M x lie
      in [0, 1) (about Delta / (m + m_t) = 0.48 per link); with the filter
      the error shrinks by (1 - 0.5) + 0.5 * 0.48 = 0.74 per step, so after a
      step force the axial acceleration is within 5 % of its model value
      after 10 physics steps (20 ms) and within 1 % after 16;
    * MuJoCo's virtual-mass coefficients are overwritten with the same
      model's remainder (virtual mass (0, 0, -Delta/rho) along the geom's
      z = link x, no virtual inertia), so its gyroscopic terms equal the
      Kirchhoff terms of the full M_A (Munk moment -(m_t - m_x) u v) without
      counting the folded part twice.

All formulas are in the link frame; :class:`HydroForces` works on MuJoCo's
arrays but does not import MuJoCo.

Every force is computed from the state at the start of the physics step
(``mj_step1``, which evaluates positions, velocities and sensors) and applied
in that step (``mj_step2``); the split is bit-identical to ``mj_step``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .description import DRAG_MODELS, RobotDescription
from .strip_theory import StripDrag

GRAVITY = 9.81                      # m/s^2
WATER_VISCOSITY = 0.0009            # Pa s (water at 25 C)
FLUIDCOEF = (0.5, 0.25, 1.5, 1.0, 1.0)   # blunt, slender, angular drag; Kutta, Magnus lift
NO_FLUIDCOEF = (0.0, 0.0, 0.0, 0.0, 0.0)  # strip model: MuJoCo keeps only the added-mass terms


@dataclass(frozen=True)
class HydroParams:
    """Tunable coefficients of the model (see the module docstring)."""
    cob_height: float = 0.01              # m, COB above COM along link z
    added_mass_transverse: float = 1.0    # C_t, fraction of displaced mass
    added_mass_axial: float = 0.05        # C_x, fraction of displaced mass
    viscosity: float = WATER_VISCOSITY    # Pa s
    acceleration_filter: float = 0.5      # weight of the newest du/dt sample, (0, 1]
    drag: str = ""                        # "strip" or "ellipsoid"; "" = the description's

    def __post_init__(self) -> None:
        if self.drag not in ("", *DRAG_MODELS):
            raise ValueError(f"hydrodynamics: must be one of {list(DRAG_MODELS)} (or empty for "
                             f"the robot description's), got {self.drag!r}")
        if not 0.0 <= self.added_mass_axial <= self.added_mass_transverse:
            raise ValueError("added mass: need 0 <= axial <= transverse coefficient, got "
                             f"{self.added_mass_axial} and {self.added_mass_transverse}")
        if not 0.0 < self.acceleration_filter <= 1.0:
            raise ValueError(f"acceleration_filter must be in (0, 1], got {self.acceleration_filter}")
        if not math.isfinite(self.cob_height) or abs(self.cob_height) > 0.5:
            raise ValueError(f"cob_height must be finite and within 0.5 m, got {self.cob_height}")


@dataclass(frozen=True)
class LinkHydro:
    """Hydrodynamic constants of one link (kg, kg m^2, N)."""
    mass: float                  # rigid-body mass m_i = rho V_i
    added_axial: float           # m_x,i
    added_transverse: float      # m_t,i
    added_inertia_transverse: float   # I_t,i about the link centre, pitch and yaw
    buoyancy: float              # B_i = rho V_i g

    @property
    def axial_remainder(self) -> float:
        """Delta_i = m_t,i - m_x,i, the part of M_A applied explicitly."""
        return self.added_transverse - self.added_axial


def drag_model(desc: RobotDescription, params: HydroParams) -> str:
    """The drag model in force: the parameter's if set, else the description's."""
    return params.drag or desc.drag_model


def link_hydro(desc: RobotDescription, params: HydroParams) -> list[LinkHydro]:
    """The constants of every link 0..n (strip theory, module docstring)."""
    out = []
    for i in range(desc.n_links):
        displaced = desc.fluid_density * math.pi * desc.radius**2 * desc.link_lengths[i]
        m_t = params.added_mass_transverse * displaced
        out.append(LinkHydro(
            mass=desc.link_mass(i),
            added_axial=params.added_mass_axial * displaced,
            added_transverse=m_t,
            added_inertia_transverse=m_t * desc.link_lengths[i] ** 2 / 12.0,
            buoyancy=displaced * GRAVITY))
    return out


def effective_masses(desc: RobotDescription, params: HydroParams) -> tuple[float, float]:
    """(axial, transverse) effective mass of the straight robot, rigid + added, kg."""
    links = link_hydro(desc, params)
    rigid = sum(link.mass for link in links)
    return (rigid + sum(link.added_axial for link in links),
            rigid + sum(link.added_transverse for link in links))


class HydroForces:
    """Per-physics-step forces that MuJoCo does not model: strip-theory drag (with
    the ``strip`` model), the buoyancy couple and the explicit axial added-mass
    remainder.

    Call :meth:`apply` in every physics step with the link bodies' rotation
    matrices (``data.xmat`` rows, world <- link, row-major 9) and their
    velocities in the link frame [v, omega] (n, 6) (velocimeter and gyro at
    the COM), both of the current state; it returns world-frame
    [force at COM, torque] rows for ``data.xfrc_applied``. Rows are links in
    the order of ``links``; ``strip`` (or None for no drag here) uses the same
    order, and ``current`` is the water's velocity in world, m/s.
    """

    def __init__(self, links: list[LinkHydro], params: HydroParams, timestep: float,
                 strip: StripDrag | None = None,
                 current: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        couple = np.array([link.buoyancy * params.cob_height for link in links])
        self._couple = np.column_stack([-couple, couple])
        self._delta = np.array([link.axial_remainder for link in links])
        self._alpha = params.acceleration_filter
        self._inv_dt = 1.0 / timestep
        self._strip = strip
        self._current = np.asarray(current, dtype=float)
        self._still = not np.any(self._current)
        self._u_prev = np.zeros(len(links))
        self._accel = np.zeros(len(links))
        self._primed = False
        self._no_drag = np.zeros((len(links), 6))

    def reset(self) -> None:
        """Forget the velocity history (after the state was set from outside)."""
        self._accel[:] = 0.0
        self._primed = False

    def apply(self, xmat: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """World-frame wrench per link, (n, 6) = [force at COM, torque]."""
        u_axial = velocity[:, 0]
        if self._primed:
            self._accel += self._alpha * ((u_axial - self._u_prev) * self._inv_dt - self._accel)
        self._u_prev[:] = u_axial
        self._primed = True
        rot = xmat.reshape(-1, 3, 3)
        if self._strip is None:
            local = self._no_drag
            local[:] = 0.0
        elif self._still:
            local = self._strip.wrench(velocity)
        else:                             # the current in each link frame: R^T c = c R
            relative = velocity.copy()
            relative[:, :3] -= np.matmul(self._current, rot)
            local = self._strip.wrench(relative)
        local[:, 0] += self._delta * self._accel
        # buoyancy couple (h e_z) x (B R^T e_z) = h B (-R_zy, R_zx, 0) in the link frame
        local[:, 3:5] += self._couple * xmat[:, 7:5:-1]
        # world = R local, for force and torque alike: (n, 2, 3) @ R^T
        return np.matmul(local.reshape(-1, 2, 3), rot.transpose(0, 2, 1)).reshape(-1, 6)
