"""The simulation core: one scenario's world stepped one control period at a time.

No ROS here. :class:`Simulation` loads the robot (with the scenario's
overrides), builds the world (:mod:`usm_sim.world`), sets the initial state
from ``scenario.initial`` and then alternates ``set_thrust`` /
``set_joint_reference`` with :meth:`Simulation.step`, which advances exactly
one control period (an integer number of physics steps), so that time is
t_k = k * control_period_ns in integer nanoseconds.

Joints (section 4.1.2 assumes joints that follow their references): the
servos are MuJoCo position actuators (kv term implicit) whose gains are set
per joint from the joint's inertia I_j with the other joints locked, at the
straight configuration and including the added mass (0.65 kg m^2 at the
ends to 6.1 kg m^2 in the middle of the default robot): kp = I_j w^2,
kv = 2 I_j w with w = 50 rad/s (critically damped; the fastest mode, with
the base free, stays below 0.3 / physics_timestep, so explicit Euler on the
kp term is stable). Their set-points come from
:class:`usm_sim.joint_reference.JointReference`: the commanded trajectory,
limited to the joint's velocity limit and to an acceleration
a_j = 0.7 tau_max / I_j (what the servo torque limit can deliver, 11.5
rad/s^2 in the middle), with velocity feedforward. A 0.2 rad step is followed
within 0.3 s.

State read back (frames of ``usm_msgs_py.contract``): base pose in ``world``
(the free joint of the base link, which sits at ``base_link``), base twist
[v_b, w_b] in ``base_link``, the first six entries of zeta (eq. 2.4)
(MuJoCo's free-joint qvel holds the linear velocity in world axes and the
angular one in body axes; v_b = R^T v),
joint positions and velocities in canonical order, the thrust the actuators
applied (after saturation and lag), and the robot-obstacle and self
contact counts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from usm_msgs_py.scenario import Scenario

from .description import RobotDescription, description_for_scenario
from .hydrodynamics import HydroForces, HydroParams, drag_model
from .joint_reference import JointReference
from .strip_theory import StripDrag
from .world import World, build_world

NS = 1_000_000_000
SERVO_BANDWIDTH = 50.0        # rad/s, w of the joint servos
SERVO_TORQUE_MARGIN = 0.7     # fraction of the torque limit the reference may demand


@dataclass(frozen=True)
class SimConfig:
    control_period: float = 0.05           # s
    physics_timestep: float = 0.002        # s
    thruster_time_constant: float = 0.0    # s, 0 = no lag
    hydro: HydroParams = HydroParams()

    def __post_init__(self) -> None:
        if not 0.0 < self.physics_timestep <= 0.005:
            raise ValueError(f"physics_timestep must be in (0, 0.005] s, got {self.physics_timestep}")
        ratio = self.control_period / self.physics_timestep
        if self.control_period <= 0.0 or abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(f"control_period ({self.control_period} s) must be a positive integer "
                             f"multiple of physics_timestep ({self.physics_timestep} s)")
        if not 0.0 <= self.thruster_time_constant <= 10.0:
            raise ValueError(f"thruster_time_constant must be in [0, 10] s, got "
                             f"{self.thruster_time_constant}")

    @property
    def substeps(self) -> int:
        return int(round(self.control_period / self.physics_timestep))

    @property
    def control_period_ns(self) -> int:
        return int(round(self.control_period * NS))


@dataclass(frozen=True)
class SimState:
    """The state at time ``t_ns`` (frames in the module docstring)."""
    t_ns: int
    position: np.ndarray        # base_link in world, m
    quat_xyzw: np.ndarray       # base_link orientation in world
    twist: np.ndarray           # [v_b, w_b] in base_link, m/s and rad/s
    q: np.ndarray               # joint angles, rad
    qdot: np.ndarray            # joint rates, rad/s
    thrust: np.ndarray          # applied thrust per thruster, N
    contacts: int               # active robot-obstacle contacts
    self_contacts: int          # active contacts between (non-adjacent) robot links


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """A slice selecting ``indices`` if they are an arithmetic progression, else the indices."""
    if len(indices) > 1:
        step = int(indices[1] - indices[0])
        if step > 0 and np.array_equal(indices, indices[0] + step * np.arange(len(indices))):
            return slice(int(indices[0]), int(indices[-1]) + 1, step)
    return indices


class Simulation:
    """MuJoCo simulation of one scenario, stepped per control period."""

    def __init__(self, scenario: Scenario, config: SimConfig = SimConfig()) -> None:
        self.scenario, self.config = scenario, config
        self.desc: RobotDescription = description_for_scenario(scenario)
        self.world: World = build_world(self.desc, scenario.obstacles, scenario.current,
                                        config.physics_timestep, config.hydro,
                                        config.thruster_time_constant)
        self.model = self.world.model
        # MuJoCo would silently reset a diverged state to the model's default
        # pose; keep the bad numbers instead, so step() reports the divergence.
        self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
        self.data = mujoco.MjData(self.model)
        w = self.world
        # the per-step hydrodynamic forces work in body-id order, so that MuJoCo's
        # arrays are read and written through slices (views) instead of copies
        order = np.argsort(w.link_body_ids)
        self.drag_model = drag_model(self.desc, config.hydro)
        strip = None
        if self.drag_model == "strip":
            rows = list(order)
            strip = StripDrag([self.desc.link_lengths[i] for i in order], self.desc.radius,
                              self.desc.fluid_density, self.desc.strip,
                              head=rows.index(self.desc.n_links - 1), tail=rows.index(0))
        self.hydro = HydroForces([w.links[i] for i in order], config.hydro,
                                 config.physics_timestep, strip, scenario.current)
        self._bodies = _as_slice(w.link_body_ids[order])
        adr = w.velocity_adr[order]
        if not np.array_equal(adr, adr[0] + 6 * np.arange(len(adr))):
            raise RuntimeError("the links' velocimeter and gyro sensors must form one block")
        self._velocity = slice(int(adr[0]), int(adr[0]) + 6 * len(adr))
        self._qadr, self._dadr = w.joint_qpos_adr, w.joint_dof_adr
        self._servo, self._thr = w.servo_ids, w.thruster_ids
        self._lower = np.array([j.lower for j in self.desc.joints])
        self._upper = np.array([j.upper for j in self.desc.joints])
        self._vmax = np.array([j.velocity for j in self.desc.joints])
        inertia = self._locked_joint_inertia()
        kp = inertia * SERVO_BANDWIDTH**2
        kv = 2.0 * inertia * SERVO_BANDWIDTH
        self.model.actuator_gainprm[self._servo, 0] = kp
        self.model.actuator_biasprm[self._servo, 1] = -kp
        self.model.actuator_biasprm[self._servo, 2] = -kv
        self._feedforward = kv / kp
        self._amax = SERVO_TORQUE_MARGIN * np.array([j.effort for j in self.desc.joints]) / inertia
        self.servo_inertia = inertia
        self._dt = config.physics_timestep
        self._max_thrust = np.array([t.max_thrust for t in self.desc.thrusters])
        self.reset()

    def _locked_joint_inertia(self) -> np.ndarray:
        """Inertia of each joint with the others locked and the base free, at
        q = 0: 1 / (M_s^-1)_jj of the mass matrix restricted to the base and joint j."""
        data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, data)
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, data, full)
        base = list(range(self.world.root_dof_adr, self.world.root_dof_adr + 6))
        out = []
        for dof in self._dadr:
            idx = base + [int(dof)]
            out.append(1.0 / np.linalg.inv(full[np.ix_(idx, idx)])[-1, -1])
        return np.array(out)

    # -- time and state ------------------------------------------------------------
    @property
    def joint_names(self) -> list[str]:
        return self.desc.joint_names

    @property
    def thruster_names(self) -> list[str]:
        return self.desc.thruster_names

    @property
    def t_ns(self) -> int:
        """Current time, integer ns: k * control_period_ns."""
        return self.tick * self.config.control_period_ns

    @property
    def time(self) -> float:
        return self.t_ns / NS

    def reset(self) -> None:
        """Initial state of the scenario: base pose, joint angles, at rest."""
        init = self.scenario.initial
        # count and limits checked by description_for_scenario
        q0 = (np.zeros(self.desc.n_joints) if init.joints is None
              else np.asarray(init.joints, dtype=float))
        d, a = self.data, self.world.root_qpos_adr
        mujoco.mj_resetData(self.model, d)
        x, y, z, w = Rotation.from_euler("xyz", init.rpy).as_quat()
        d.qpos[a:a + 3] = init.position
        d.qpos[a + 3:a + 7] = [w, x, y, z]
        d.qpos[self._qadr] = q0
        self.tick = 0
        self.physics_steps = 0
        self.contact_time = 0.0       # s of simulated time with robot-obstacle contact
        self.max_contacts = 0
        self._thrust_cmd = np.zeros(len(self._thr))
        self.reference = JointReference(self._lower, self._upper, self._vmax, self._amax,
                                        self._feedforward, self.config.control_period,
                                        self._dt, q0)
        d.ctrl[self._servo] = q0
        mujoco.mj_forward(self.model, d)
        self._count_contacts()
        self.hydro.reset()

    def state(self) -> SimState:
        d, a, v = self.data, self.world.root_qpos_adr, self.world.root_dof_adr
        w, x, y, z = d.qpos[a + 3:a + 7]
        quat = np.array([x, y, z, w])
        rot = Rotation.from_quat(quat).as_matrix()
        twist = np.concatenate([rot.T @ d.qvel[v:v + 3], d.qvel[v + 3:v + 6]])
        return SimState(t_ns=self.t_ns, position=d.qpos[a:a + 3].copy(), quat_xyzw=quat,
                        twist=twist, q=d.qpos[self._qadr].copy(), qdot=d.qvel[self._dadr].copy(),
                        thrust=d.actuator_force[self._thr].copy(), contacts=self._contacts,
                        self_contacts=self._self_contacts)

    def _count_contacts(self) -> None:
        """Split the active contacts into robot-obstacle and robot-robot ones
        (obstacles are geoms of the world body)."""
        ncon = self.data.ncon
        if ncon == 0:
            self._contacts = self._self_contacts = 0
            return
        bodies = self.model.geom_bodyid[self.data.contact.geom[:ncon]]
        obstacle = int(np.count_nonzero((bodies == 0).any(axis=1)))
        self._contacts, self._self_contacts = obstacle, ncon - obstacle

    # -- commands --------------------------------------------------------------------
    def set_thrust(self, thrust: np.ndarray) -> None:
        """Thrust per thruster (description order), N; saturated at +-max_thrust."""
        thrust = np.asarray(thrust, dtype=float)
        if thrust.shape != self._thrust_cmd.shape or not np.all(np.isfinite(thrust)):
            raise ValueError(f"thrust: need {len(self._thr)} finite values, got {thrust!r}")
        self._thrust_cmd = np.clip(thrust, -self._max_thrust, self._max_thrust)

    def set_joint_reference(self, q: np.ndarray, qdot: np.ndarray | None = None) -> None:
        """Joint references from now on: position (clipped to the limits) and,
        optionally, velocity (held for at most one control period)."""
        q = np.asarray(q, dtype=float)
        qdot = np.zeros_like(q) if qdot is None else np.asarray(qdot, dtype=float)
        n = self.desc.n_joints
        if q.shape != (n,) or qdot.shape != (n,) or not (np.all(np.isfinite(q))
                                                         and np.all(np.isfinite(qdot))):
            raise ValueError(f"joint reference: need {n} finite positions (and velocities)")
        self.reference.command(q, qdot)

    def hold_joints(self) -> None:
        """Stop the joints where their reference is now (watchdog)."""
        self.reference.hold()

    @property
    def thrust_command(self) -> np.ndarray:
        return self._thrust_cmd.copy()

    @property
    def joint_reference(self) -> np.ndarray:
        return self.reference.position.copy()

    def hydro_inputs(self) -> tuple[slice | np.ndarray, slice]:
        """What :meth:`step` hands :meth:`HydroForces.apply`: the link bodies' rows of
        ``data.xmat`` and the sensordata slice of their [v, omega] block."""
        return self._bodies, self._velocity

    # -- stepping --------------------------------------------------------------------
    def step(self) -> None:
        """Advance one control period."""
        m, d, dt = self.model, self.data, self._dt
        d.ctrl[self._thr] = self._thrust_cmd
        bodies, velocity, servo, reference = self._bodies, self._velocity, self._servo, self.reference
        n = len(self.world.links)
        for _ in range(self.config.substeps):
            d.ctrl[servo] = reference.step()
            mujoco.mj_step1(m, d)          # positions, velocities, sensors of this state
            d.xfrc_applied[bodies] = self.hydro.apply(d.xmat[bodies],
                                                      d.sensordata[velocity].reshape(n, 6))
            mujoco.mj_step2(m, d)          # forces, accelerations, integration
            if d.ncon:
                self._count_contacts()
                if self._contacts:
                    self.contact_time += dt
                    self.max_contacts = max(self.max_contacts, self._contacts)
            else:
                self._contacts = self._self_contacts = 0
        self.physics_steps += self.config.substeps
        self.tick += 1
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise FloatingPointError(f"simulation diverged at t = {self.time:.3f} s")

    def run(self, duration: float) -> None:
        """Step for ``duration`` seconds of simulated time with the current commands."""
        for _ in range(int(math.ceil(duration / self.config.control_period - 1e-9))):
            self.step()
