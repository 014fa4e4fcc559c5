"""The MuJoCo world of a scenario: the robot in open water among static obstacles.

Built on :func:`usm_sim.mjcf.robot_worldbody` and :func:`usm_sim.mjcf.robot_actuators`
(the robot's bodies, joints, sites, thrusters and joint servos), this adds:

* ``option``: the physics timestep, the ``implicitfast`` integrator (the
  fluid forces are velocity dependent), gravity, the water's density (that
  of the robot description, 1000 kg/m^3), its viscosity (zero with the
  strip drag model, whose drag is applied by the simulation), and the water
  current as the medium velocity (``wind``, world frame, m/s);
* on every link: MuJoCo's ellipsoid fluid model (its drag and lift
  coefficients zero with the strip model, so that only its added-mass terms
  act), the folded added mass and inertia and gravity compensation
  (buoyancy), a site at the COM with a velocimeter and a gyro, one after the
  other in body order, so that sensordata holds [v, omega] of every link in
  the link frame as one (n, 6) block (see :mod:`usm_sim.hydrodynamics`);
* thrusters (force u_thr,j along the thruster frame's x axis,
  tau_tj = [1, 0_5]^T u_thr,j as in eq. 3.9) with an optional first-order
  lag: with ``thruster_time_constant`` T > 0 each thruster motor becomes a
  ``general`` actuator with ``dyntype="filterexact"`` (dF/dt = (u - F)/T,
  integrated exactly, so any T > 0 is stable); saturation stays the
  ``ctrlrange`` (+-max_thrust);
* obstacles of the scenario as static world geoms (a cylinder's axis is its
  frame's z, as in the scenario schema); no floor: open water.

Contacts: robot geoms collide with obstacle geoms and with each other
(robot contype 1 / conaffinity 1, obstacles contype 2 / conaffinity 1, so
obstacles never collide among themselves). Adjacent links overlap by
construction at their shared joint end; MuJoCo excludes parent-child pairs,
so only non-adjacent links can self-collide. Within the joint limits of the
default robot (+-60 deg) they touch only when the robot curls into a ring,
head against tail (all joints at one limit; never in 2000 random
configurations, ``tests/test_sim_core.py``); that contact is real, so it is
kept, and counted apart from robot-obstacle contacts.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from usm_msgs_py.scenario import Obstacle, Primitive

from .description import RobotDescription, link_name
from .hydrodynamics import FLUIDCOEF, GRAVITY, NO_FLUIDCOEF, HydroParams, LinkHydro, drag_model, link_hydro
from .mjcf import robot_actuators, robot_worldbody
from .xml_numbers import fmt, quat_wxyz

DEFAULT_HYDRO = HydroParams()          # frozen: one shared default

ROBOT_CONTYPE, ROBOT_CONAFFINITY = 1, 1
OBSTACLE_CONTYPE, OBSTACLE_CONAFFINITY = 2, 1


def com_site_name(i: int) -> str:
    """Site at the COM of link i, carrying its velocimeter and gyro."""
    return f"{link_name(i)}_com"


def velocimeter_name(i: int) -> str:
    return f"{link_name(i)}_velocity"


def gyro_name(i: int) -> str:
    return f"{link_name(i)}_angular_velocity"


def obstacle_geom_name(k: int, j: int) -> str:
    """Geom of part j of obstacle k."""
    return f"obstacle_{k}_{j}"


def _primitive_geom(parent: ET.Element, name: str, part: Primitive) -> None:
    if part.type == "cylinder":
        kind, size = "cylinder", [part.radius, 0.5 * part.length]
    elif part.type == "box":
        kind, size = "box", 0.5 * np.asarray(part.size)
    elif part.type == "sphere":
        kind, size = "sphere", [part.radius]
    else:
        raise ValueError(f"{name}: unknown primitive type {part.type!r}")
    ET.SubElement(parent, "geom", name=name, type=kind, size=fmt(size), pos=fmt(part.position),
                  quat=quat_wxyz(part.rpy), contype=str(OBSTACLE_CONTYPE),
                  conaffinity=str(OBSTACLE_CONAFFINITY), group="2", rgba="0.5 0.5 0.6 0.8")


def _water_links(desc: RobotDescription, worldbody: ET.Element, sensor: ET.Element,
                 links: list[LinkHydro], fluidcoef: tuple[float, ...]) -> None:
    """Fold the added mass into each link, add buoyancy, the fluid model, a velocimeter
    and a gyro (in body order, so that sensordata holds one (n, 6) block in body order)."""
    index = {link_name(i): i for i in range(desc.n_links)}
    for body in worldbody.iter("body"):
        i = index[body.get("name")]
        hydro = links[i]
        body.set("gravcomp", "1")
        inertial = body.find("inertial")
        ixx, iyy, izz = desc.link_inertia(i)
        inertial.set("mass", repr(hydro.mass + hydro.added_transverse))
        inertial.set("diaginertia", fmt([ixx, iyy + hydro.added_inertia_transverse,
                                          izz + hydro.added_inertia_transverse]))
        geom = body.find("geom")
        geom.set("fluidshape", "ellipsoid")
        geom.set("fluidcoef", fmt(fluidcoef))
        geom.set("contype", str(ROBOT_CONTYPE))
        geom.set("conaffinity", str(ROBOT_CONAFFINITY))
        ET.SubElement(body, "site", name=com_site_name(i), pos="0 0 0", size="0.005")
        ET.SubElement(sensor, "velocimeter", name=velocimeter_name(i), site=com_site_name(i))
        ET.SubElement(sensor, "gyro", name=gyro_name(i), site=com_site_name(i))


def _lagged_thrusters(actuator: ET.Element, time_constant: float) -> None:
    for motor in list(actuator.findall("motor")):
        motor.tag = "general"
        motor.set("dyntype", "filterexact")
        motor.set("dynprm", repr(time_constant))
        motor.set("gainprm", "1")


def world_mjcf(desc: RobotDescription, obstacles: Sequence[Obstacle] = (),
               current: Sequence[float] = (0.0, 0.0, 0.0), timestep: float = 0.002,
               hydro: HydroParams = DEFAULT_HYDRO, thruster_time_constant: float = 0.0) -> str:
    """The complete MJCF of the simulation (see the module docstring)."""
    links = link_hydro(desc, hydro)
    strip = drag_model(desc, hydro) == "strip"
    root = ET.Element("mujoco", model="usm_world")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep=repr(float(timestep)), integrator="implicitfast",
                  gravity=fmt([0.0, 0.0, -GRAVITY]), density=repr(desc.fluid_density),
                  viscosity=repr(0.0 if strip else hydro.viscosity), wind=fmt(current))
    ET.SubElement(root, "visual").append(ET.Element("global", offwidth="1280", offheight="720"))
    worldbody = ET.SubElement(root, "worldbody")
    ET.SubElement(worldbody, "light", pos="0 0 10", dir="0 0 -1", directional="true")
    robot_worldbody(desc, worldbody)
    for k, obstacle in enumerate(obstacles):
        for j, part in enumerate(obstacle.parts):
            _primitive_geom(worldbody, obstacle_geom_name(k, j), part)
    sensor = ET.SubElement(root, "sensor")
    _water_links(desc, worldbody, sensor, links, NO_FLUIDCOEF if strip else FLUIDCOEF)
    actuator = ET.SubElement(root, "actuator")
    robot_actuators(desc, actuator)
    if thruster_time_constant > 0.0:
        _lagged_thrusters(actuator, thruster_time_constant)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


@dataclass
class World:
    """A compiled world with the indices the simulation needs."""
    model: mujoco.MjModel
    links: list[LinkHydro]
    link_body_ids: np.ndarray       # body id of link i, (n_links,)
    velocity_adr: np.ndarray        # sensordata index of link i's [v, omega] block, (n_links,)
    thruster_ids: np.ndarray        # actuator ids in description order
    servo_ids: np.ndarray           # actuator ids of joint_1..joint_n servos
    joint_qpos_adr: np.ndarray
    joint_dof_adr: np.ndarray
    root_qpos_adr: int
    root_dof_adr: int


def build_world(desc: RobotDescription, obstacles: Sequence[Obstacle] = (),
                current: Sequence[float] = (0.0, 0.0, 0.0), timestep: float = 0.002,
                hydro: HydroParams = DEFAULT_HYDRO, thruster_time_constant: float = 0.0) -> World:
    """Compile :func:`world_mjcf` and set MuJoCo's virtual-mass coefficients to
    the added-mass remainder of :mod:`usm_sim.hydrodynamics`."""
    model = mujoco.MjModel.from_xml_string(
        world_mjcf(desc, obstacles, current, timestep, hydro, thruster_time_constant))
    links = link_hydro(desc, hydro)
    body_ids = np.array([model.body(link_name(i)).id for i in range(desc.n_links)])
    for i, body in enumerate(body_ids):
        geom = model.body_geomadr[body]
        # geom_fluid = [interaction, 5 coefficients, virtual mass (3), virtual inertia (3)],
        # in the geom frame whose z is the link's x axis; divided by the density.
        model.geom_fluid[geom, 6:9] = [0.0, 0.0, -links[i].axial_remainder / desc.fluid_density]
        model.geom_fluid[geom, 9:12] = 0.0
    velo = np.array([model.sensor_adr[model.sensor(velocimeter_name(i)).id]
                     for i in range(desc.n_links)])
    root = model.joint("root")
    return World(
        model=model, links=links, link_body_ids=body_ids, velocity_adr=velo,
        thruster_ids=np.array([model.actuator(t.name).id for t in desc.thrusters], dtype=int),
        servo_ids=np.array([model.actuator(f"{j}_servo").id for j in desc.joint_names], dtype=int),
        joint_qpos_adr=np.array([model.joint(j).qposadr[0] for j in desc.joint_names], dtype=int),
        joint_dof_adr=np.array([model.joint(j).dofadr[0] for j in desc.joint_names], dtype=int),
        root_qpos_adr=int(root.qposadr[0]), root_dof_adr=int(root.dofadr[0]))
