"""The strip-theory water (usm_sim.strip_theory) against fluid mechanics.

Each test drives the real MuJoCo simulation core and compares it with a
closed form of the model (steady speeds, the yaw damping integral, the
quadratic-drag drift in a current), or with the direction a slender body's
cross-flow force must take. The coefficients are the shipped description's.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_sim_core import SURGE, SWAY, scenario  # the straight robot at 5 m depth

from usm_sim.description import DescriptionError, load_description
from usm_sim.hydrodynamics import HydroParams, effective_masses
from usm_sim.simulation import SimConfig, Simulation
from usm_sim.strip_theory import StripDrag, surge_coefficient, sway_coefficient, yaw_damping_coefficient

YAW = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0])       # the sway tunnels against each other


def closed_form(kind: str) -> float:
    desc = load_description()
    args = (desc.total_length, desc.radius, desc.fluid_density, desc.strip)
    return surge_coefficient(*args) if kind == "surge" else sway_coefficient(*args)


def steady_k(pattern: np.ndarray, force: float, axis: int, seconds: float,
             drag: str = "") -> float:
    """k = F / v^2 of the straight robot after ``seconds`` of constant thrust."""
    sim = Simulation(scenario(), SimConfig(hydro=HydroParams(drag=drag)))
    sim.set_thrust(pattern * force / 2.0)
    sim.run(seconds)
    speed = sim.state().twist[axis]
    return force / speed**2


def test_steady_surge_and_sway_match_the_closed_form_within_3_percent():
    surge = [steady_k(SURGE, f, 0, 45.0) for f in (5.0, 20.0)]
    sway = [steady_k(SWAY, f, 1, 15.0) for f in (10.0, 40.0)]
    print(f"surge k {surge} (model {closed_form('surge'):.2f}), "
          f"sway k {sway} (model {closed_form('sway'):.2f})")
    for k in surge:
        assert k == pytest.approx(closed_form("surge"), rel=0.03)
    for k in sway:
        assert k == pytest.approx(closed_form("sway"), rel=0.03)
    assert 15.0 <= np.mean(sway) / np.mean(surge) <= 30.0
    assert 9.0 <= np.mean(surge) <= 20.0 and 200.0 <= np.mean(sway) <= 400.0


def test_ellipsoid_model_is_kept_selectable_and_is_nearly_isotropic():
    surge = steady_k(SURGE, 10.0, 0, 30.0, drag="ellipsoid")
    sway = steady_k(SWAY, 40.0, 1, 15.0, drag="ellipsoid")
    print(f"ellipsoid: surge k {surge:.1f}, sway k {sway:.1f}")
    assert surge > 8.0 * closed_form("surge")           # the blunt drag of every link
    assert sway / surge < 3.0


def test_yaw_damping_of_the_straight_robot_turning_in_place():
    """A pure couple from the two sway tunnels: the steady yaw rate is where the
    integral of the cross-flow drag, k r^2 with k = 1/2 rho C_D D (a^4 + b^4) / 4,
    equals the couple."""
    desc = load_description()
    column = desc.thruster_matrix_straight() @ (YAW * 10.0)
    np.testing.assert_allclose(column[:5], 0.0, atol=1e-12)         # a pure yaw moment
    moment = column[5]
    ends = desc.link_centres_straight()[[0, -1]] + [-0.5 * desc.link_lengths[0],
                                                     0.5 * desc.link_lengths[-1]]
    k = yaw_damping_coefficient(ends[1], -ends[0], desc.radius, desc.fluid_density, desc.strip)
    sim = Simulation(scenario())
    sim.set_thrust(YAW * 10.0)
    sim.run(20.0)
    state = sim.state()
    rate = state.twist[5]
    print(f"couple {moment:.2f} N m -> yaw rate {rate:.4f} rad/s, closed form "
          f"{math.sqrt(moment / k):.4f} rad/s (k = {k:.1f} N m s^2)")
    assert rate == pytest.approx(math.sqrt(moment / k), rel=0.02)
    assert np.linalg.norm(state.position - [0.0, 0.0, -5.0]) < 0.01   # in place


def _link_velocities(sim: Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """[v, omega] of every link in its own frame, its rotation and position, from
    MuJoCo's mj_objectVelocity (independent of the simulation's sensor block)."""
    m, d = sim.model, sim.data
    mujoco.mj_forward(m, d)
    velocity, rotation, position = [], [], []
    for body in sim.world.link_body_ids:
        out = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, int(body), out, 1)
        velocity.append(np.concatenate([out[3:], out[:3]]))
        rotation.append(d.xmat[body].reshape(3, 3).copy())
        position.append(d.xipos[body].copy())
    return np.array(velocity), np.array(rotation), np.array(position)


def _net_drag(sim: Simulation, velocity_world: np.ndarray) -> np.ndarray:
    """World force of the strip drag on the whole robot translating at ``velocity_world``."""
    sim.data.qvel[:] = 0.0
    sim.data.qvel[:3] = velocity_world
    velocity, rotation, _ = _link_velocities(sim)
    desc = sim.desc
    drag = StripDrag(desc.link_lengths, desc.radius, desc.fluid_density, desc.strip,
                     head=desc.n_links - 1, tail=0)
    local = drag.wrench(velocity)
    return np.einsum("nij,nj->i", rotation, local[:, :3])


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_bent_body_moving_forward_feels_a_force_toward_its_bend(side):
    """The head half yawed to one side acts as a rudder: swimming forward, the
    cross flow on the yawed links pushes the body toward that side."""
    bend = np.zeros(8)
    bend[[5, 7]] = side * 0.4                                  # joints 6 and 8 yaw (z)
    sim = Simulation(scenario(initial={"position": [0.0, 0.0, -5.0], "joints": list(bend)}))
    force = _net_drag(sim, np.array([0.5, 0.0, 0.0]))
    straight = _net_drag(Simulation(scenario()), np.array([0.5, 0.0, 0.0]))
    print(f"bend {side:+.0f}: drag {force}, straight {straight}")
    assert side * force[1] > 1.0                              # N, toward the bend
    assert force[0] < straight[0] < 0.0                       # and more drag than straight
    assert abs(straight[1]) < 1e-9


def test_the_simulation_applies_the_same_strip_wrench_as_the_model():
    """The simulation's sensor block and rotation give the wrench that the model
    computes from MuJoCo's own body velocities."""
    bend = 0.3 * np.sin(np.arange(8))
    sim = Simulation(scenario(initial={"position": [0.0, 0.0, -5.0], "joints": list(bend)}),
                     SimConfig(hydro=HydroParams(cob_height=0.0)))
    sim.data.qvel[:6] = [0.3, -0.1, 0.05, 0.2, -0.1, 0.3]
    sim.data.qvel[6:] = 0.1
    velocity, rotation, _ = _link_velocities(sim)
    desc = sim.desc
    drag = StripDrag(desc.link_lengths, desc.radius, desc.fluid_density, desc.strip,
                     head=desc.n_links - 1, tail=0)
    local = drag.wrench(velocity).reshape(-1, 2, 3)
    expected = np.einsum("nij,nkj->nki", rotation, local).reshape(-1, 6)
    mujoco.mj_step1(sim.model, sim.data)
    order = np.argsort(sim.world.link_body_ids)
    bodies, block = sim.hydro_inputs()
    applied = sim.hydro.apply(sim.data.xmat[bodies], sim.data.sensordata[block].reshape(-1, 6))
    np.testing.assert_allclose(applied, expected[order], atol=1e-10)


def test_zero_thrust_in_a_uniform_current_drifts_up_to_the_current():
    """Quadratic drag toward the current's speed c: m dv/dt = k (c - v)^2, so
    v(t) = c - 1 / (1/c + k t / m) with the transverse effective mass m."""
    c = 0.3
    sim = Simulation(scenario(current=[0.0, c, 0.0]))
    m = effective_masses(sim.desc, HydroParams())[1]
    k = closed_form("sway")
    speeds = []
    for _ in range(8):
        sim.run(5.0)
        speeds.append(sim.data.qvel[1])
    times = 5.0 * np.arange(1, 9)
    model = c - 1.0 / (1.0 / c + k * times / m)
    print(f"drift {np.round(speeds, 4)}, model {np.round(model, 4)}")
    np.testing.assert_allclose(speeds, model, rtol=0.03)
    assert all(np.diff(speeds) > 0.0) and max(speeds) < c
    assert speeds[-1] > 0.95 * c


def test_roll_is_lightly_damped_and_oscillates_with_the_righting_period():
    """A straight cylinder rolling in still water meets only skin friction: the
    righting couple (sum m_i g h) rolls it back with the period
    2 pi sqrt(I_roll / sum m_i g h) and the oscillation decays slowly."""
    sim = Simulation(scenario(initial={"position": [0.0, 0.0, -5.0], "rpy": [0.5, 0.0, 0.0]}))
    rolls = []
    for _ in range(200):
        sim.step()
        rolls.append(Rotation.from_quat(sim.state().quat_xyzw).as_euler("xyz")[0])
    rolls = np.array(rolls)
    desc = sim.desc
    inertia = sum(desc.link_inertia(i)[0] for i in range(desc.n_links))
    stiffness = desc.total_mass * 9.81 * HydroParams().cob_height
    period = 2.0 * math.pi * math.sqrt(inertia / stiffness)
    times = 0.05 * np.arange(1, 201)
    crossings = times[1:][np.diff(np.sign(rolls)) != 0]
    measured = 2.0 * np.mean(np.diff(crossings))
    print(f"roll period {measured:.3f} s, model {period:.3f} s; "
          f"amplitude {np.abs(rolls[:40]).max():.3f} -> {np.abs(rolls[-40:]).max():.3f} rad")
    assert measured == pytest.approx(period, rel=0.05)
    assert np.abs(rolls[-40:]).max() < 0.9 * np.abs(rolls[:40]).max()


def test_hydrodynamics_fields_are_validated_and_merged():
    desc = load_description(overrides={"hydrodynamics": {"drag": "ellipsoid"}})
    assert desc.drag_model == "ellipsoid" and desc.strip == load_description().strip
    for bad, match in (({"drag": "potential"}, "hydrodynamics.drag"),
                       ({"normal_drag": -1.0}, "hydrodynamics.normal_drag"),
                       ({"skin_friction": 0.5}, "hydrodynamics.skin_friction"),
                       ({"stations": 0}, "hydrodynamics.stations"),
                       ({"lift": 1.0}, "hydrodynamics.lift")):
        with pytest.raises(DescriptionError, match=match):
            load_description(overrides={"hydrodynamics": bad})
    with pytest.raises(ValueError, match="hydrodynamics"):
        HydroParams(drag="vortex")
