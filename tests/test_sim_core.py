"""The simulation core (usm_sim.simulation / world / hydrodynamics) without ROS.

Real MuJoCo physics throughout; the node-level tests are in test_usm_sim.py.
"""
from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usm_msgs_py.scenario import scenario_from_dict
from usm_sim.commands import CommandError, CommandMerger
from usm_sim.hydrodynamics import HydroParams, effective_masses, link_hydro
from usm_sim.simulation import SimConfig, Simulation
from usm_sim.world import build_world

SURGE = np.array([1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])      # the two tail pods
SWAY = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0])       # rear and front sway tunnels


def scenario(**fields):
    data = {"name": "core_test", "mode": "path_following", "duration": 60.0,
            "path": {"waypoints": [[0.0, 0.0, -5.0], [10.0, 0.0, -5.0]]},
            "initial": {"position": [0.0, 0.0, -5.0]}}
    data.update(fields)
    return scenario_from_dict(data)


def com_velocity(sim: Simulation) -> np.ndarray:
    """Velocity of the centre of the MuJoCo masses (rigid + folded added mass), world."""
    mujoco.mj_forward(sim.model, sim.data)
    mujoco.mj_subtreeVel(sim.model, sim.data)
    root = sim.world.link_body_ids[sim.desc.base_link]
    return sim.data.subtree_linvel[root].copy()


def test_added_mass_step_force_transverse_and_axial():
    """A step force on the straight idle robot: the initial acceleration of its
    centre of mass is F / (m + m_A) of the documented model (within 15 %), and
    the axial direction is lighter than the transverse one."""
    desc_sim = Simulation(scenario())
    m_axial, m_transverse = effective_masses(desc_sim.desc, HydroParams())
    rigid = desc_sim.desc.total_mass
    assert m_transverse == pytest.approx(2.0 * rigid)            # strip theory, C_t = 1
    assert m_axial == pytest.approx(1.05 * rigid)
    force = 40.0                                                  # N, sum over two thrusters
    measured = {}
    for name, pattern, axis, model_mass in (("transverse", SWAY, 1, m_transverse),
                                            ("axial", SURGE, 0, m_axial)):
        sim = Simulation(scenario())
        sim.set_thrust(pattern * force / 2.0)
        sim.run(0.1)
        accel = com_velocity(sim)[axis] / 0.1
        measured[name] = accel
        expected = force / model_mass
        print(f"{name}: a = {accel:.4f} m/s^2, model F/(m+m_A) = {expected:.4f} m/s^2 "
              f"(m+m_A = {model_mass:.1f} kg, rigid {rigid:.1f} kg)")
        assert accel == pytest.approx(expected, rel=0.15)
    assert measured["transverse"] < 0.6 * force / rigid           # the added mass is felt
    assert measured["axial"] > 1.5 * measured["transverse"]


def test_added_mass_folded_into_bodies_and_remainder_in_virtual_mass():
    sim = Simulation(scenario())
    links = link_hydro(sim.desc, HydroParams())
    for i, body in enumerate(sim.world.link_body_ids):
        assert sim.model.body_mass[body] == pytest.approx(links[i].mass + links[i].added_transverse)
        assert sim.model.body_gravcomp[body] == 1.0
        geom = sim.model.body_geomadr[body]
        assert sim.model.geom_fluid[geom, 0] == 1.0                           # ellipsoid model on
        np.testing.assert_allclose(sim.model.geom_fluid[geom, 6:9] * sim.desc.fluid_density,
                                   [0.0, 0.0, -links[i].axial_remainder])
        np.testing.assert_allclose(sim.model.geom_fluid[geom, 9:12], 0.0)


def test_mujoco_adds_no_buoyancy_of_its_own():
    """At rest, the fluid model contributes nothing: buoyancy is only ours."""
    world = build_world(Simulation(scenario()).desc)
    data = mujoco.MjData(world.model)
    mujoco.mj_forward(world.model, data)
    gravity_comp = np.zeros(world.model.nv)
    for body in world.link_body_ids:
        mass = world.model.body_mass[body]
        mujoco.mj_applyFT(world.model, data, np.array([0.0, 0.0, 9.81 * mass]), np.zeros(3),
                          data.xipos[body], body, gravity_comp)
    np.testing.assert_allclose(data.qfrc_passive, gravity_comp, atol=1e-9)


def test_zero_thrust_holds_still_and_buoyancy_rights_roll():
    """Still water holds the idle robot in place; rolled, the buoyancy couple
    rights it (quickly in the ellipsoid model's angular drag; in the strip
    model roll is lightly damped, see test_strip_theory)."""
    sim = Simulation(scenario())
    sim.run(20.0)
    state = sim.state()
    assert np.linalg.norm(state.position - [0.0, 0.0, -5.0]) < 0.01
    rolled = Simulation(scenario(initial={"position": [0.0, 0.0, -5.0], "rpy": [0.5, 0.0, 0.0]}),
                        SimConfig(hydro=HydroParams(drag="ellipsoid")))
    rolled.run(8.0)
    roll, pitch, _ = Rotation.from_quat(rolled.state().quat_xyzw).as_euler("xyz")
    assert abs(roll) < 0.05 and abs(pitch) < 0.02


def test_body_fixed_twist_and_surge_speed_rises_with_thrust():
    """Yawed 90 deg, surge thrust moves the robot along world y, while the odometry
    twist (body-fixed) shows it as surge."""
    speeds = []
    for thrust in (10.0, 20.0, 40.0):
        sim = Simulation(scenario(initial={"position": [0.0, 0.0, -5.0],
                                           "rpy": [0.0, 0.0, np.pi / 2]}))
        sim.set_thrust(SURGE * thrust / 2.0)
        sim.run(20.0)
        before = sim.state().twist[0]
        sim.run(1.0)
        state = sim.state()
        assert state.twist[0] == pytest.approx(before, rel=0.01)            # steady
        np.testing.assert_allclose(state.twist[1:], 0.0, atol=1e-6)
        world_velocity = sim.data.qvel[:3]
        assert world_velocity[1] == pytest.approx(state.twist[0], rel=1e-6)
        assert abs(world_velocity[0]) < 1e-6
        speeds.append(state.twist[0])
        print(f"surge thrust {thrust:5.1f} N -> steady surge speed {state.twist[0]:.3f} m/s")
    assert speeds[0] < speeds[1] < speeds[2]


def test_joint_step_followed_within_0_3_s():
    for joint in (0, 3, 4, 7):                   # end and middle joints, pitch and yaw
        sim = Simulation(scenario())
        q = np.zeros(8)
        q[joint] = 0.2
        sim.set_joint_reference(q)
        errors = []
        for _ in range(20):
            sim.step()
            if sim.time >= 0.3 - 1e-9:
                errors.append(abs(sim.state().q[joint] - 0.2))
        assert max(errors) < 0.02, (joint, errors)


def test_joint_reference_respects_velocity_limit():
    sim = Simulation(scenario())
    q = np.zeros(8)
    q[0] = 1.0
    sim.set_joint_reference(q)
    rates = []
    for _ in range(20):
        sim.step()
        rates.append(abs(sim.state().qdot[0]))
    assert max(rates) < 1.5 * 1.1                                            # limit 1.5 rad/s
    assert sim.joint_reference[0] == pytest.approx(1.0)


def test_thruster_lag_and_saturation():
    sim = Simulation(scenario(), SimConfig(thruster_time_constant=0.2))
    sim.set_thrust(np.array([100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))        # saturates at 40 N
    sim.run(0.2)
    assert sim.state().thrust[0] == pytest.approx(40.0 * (1.0 - np.exp(-1.0)), rel=0.05)
    sim.run(2.0)
    assert sim.state().thrust[0] == pytest.approx(40.0, rel=1e-3)
    instant = Simulation(scenario())
    instant.set_thrust(np.array([-100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    instant.step()
    assert instant.state().thrust[0] == pytest.approx(-40.0)


def test_contact_with_obstacle_is_counted():
    sim = Simulation(scenario(obstacles=[{"type": "box", "position": [2.2, 0.0, -5.0],
                                          "size": [0.4, 2.0, 2.0]}]))
    sim.set_thrust(SURGE * 20.0)
    sim.run(6.0)
    assert sim.max_contacts > 0 and sim.contact_time > 0.0
    assert sim.state().position[0] < 2.2 - 0.2 - 1.5 + 0.05     # head stopped at the face


def test_self_collision_only_when_curled_into_a_ring():
    """Non-adjacent links never touch over random configurations within the
    joint limits; curled to the limits head meets tail, and that contact is
    counted as a self contact, not as an obstacle contact."""
    sim = Simulation(scenario())
    model = sim.model
    data = mujoco.MjData(model)
    geoms = [model.body_geomadr[b] for b in sim.world.link_body_ids]
    lower = np.array([j.lower for j in sim.desc.joints])
    upper = np.array([j.upper for j in sim.desc.joints])
    closest = np.inf
    fromto = np.zeros(6)
    for q in np.random.default_rng(3).uniform(lower, upper, size=(2000, 8)):
        data.qpos[sim.world.joint_qpos_adr] = q
        mujoco.mj_kinematics(model, data)
        for a, b in itertools.combinations(range(len(geoms)), 2):
            if b - a >= 2:
                closest = min(closest, mujoco.mj_geomDistance(model, data, geoms[a], geoms[b],
                                                              1.0, fromto))
    print(f"closest approach of non-adjacent links over random configurations: {closest:.3f} m")
    assert closest > 0.0
    curled = Simulation(scenario(initial={"position": [0.0, 0.0, -5.0], "joints": list(lower)}))
    state = curled.state()
    assert state.self_contacts > 0 and state.contacts == 0


def test_current_carries_idle_robot():
    sim = Simulation(scenario(current=[0.0, 0.2, 0.0]))
    sim.run(20.0)
    state = sim.state()
    assert sim.data.qvel[1] > 0.15
    assert state.position[1] > 2.0 and abs(state.position[0]) < 1e-3


def test_deterministic_core():
    def run() -> np.ndarray:
        sim = Simulation(scenario())
        rng = np.random.default_rng(7)
        out = []
        for _ in range(40):
            sim.set_thrust(rng.uniform(-40.0, 40.0, 7))
            sim.set_joint_reference(rng.uniform(-0.5, 0.5, 8), rng.uniform(-0.2, 0.2, 8))
            sim.step()
            out.append(np.concatenate([sim.state().position, sim.state().quat_xyzw]))
        return np.array(out)
    np.testing.assert_array_equal(run(), run())


def test_config_and_command_validation():
    with pytest.raises(ValueError, match="integer multiple"):
        SimConfig(control_period=0.05, physics_timestep=0.003)
    merger = CommandMerger(["a", "b"], "/usm/thrust_cmd")
    np.testing.assert_array_equal(merger.thrust(np.zeros(2), ["b"], [3.0]), [0.0, 3.0])
    for names, values, match in ((["c"], [1.0], "unknown"), (["a", "a"], [1.0, 2.0], "repeated"),
                                 (["a"], [1.0, 2.0], "1 names but 2"),
                                 (["a"], [float("nan")], "non-finite"), ([], [], "no names")):
        with pytest.raises(CommandError, match=match):
            merger.thrust(np.zeros(2), names, values)
    q, qd = merger.joints(np.zeros(2), np.zeros(2), ["a"], [0.1], [])
    np.testing.assert_array_equal(q, [0.1, 0.0])
    with pytest.raises(CommandError, match="velocity"):
        merger.joints(np.zeros(2), np.zeros(2), ["a"], [0.1], [float("inf")])


def test_joint_reference_limits_and_hold():
    """The reference generator: velocity and acceleration limits, no overshoot,
    holding (watchdog) decelerates within the acceleration limit."""
    from usm_sim.joint_reference import JointReference
    dt, a_max, v_max = 0.002, 10.0, 1.5
    ref = JointReference(lower=[-1.0], upper=[1.0], v_max=[v_max], a_max=[a_max],
                         feedforward=[0.1], period=0.05, dt=dt, q0=[0.0])
    ref.command(np.array([0.8]), np.array([0.0]))
    positions, rates = [], []
    for _ in range(600):
        ref.step()
        positions.append(ref.position[0])
        rates.append(ref.rate[0])
    rates = np.array(rates)
    assert np.abs(rates).max() <= v_max + 1e-12
    assert np.abs(np.diff(rates)).max() <= a_max * dt + 1e-12
    assert max(positions) <= 0.8 + 1e-4 and positions[-1] == pytest.approx(0.8, abs=1e-9)
    assert ref.setpoint[0] == pytest.approx(0.8)                  # settled: no feedforward
    ref.command(np.array([-0.9]), np.array([-1.0]))               # moving, then the watchdog
    for _ in range(100):
        ref.step()
    moving = ref.rate[0]
    ref.hold()
    rates = [moving]
    for _ in range(200):
        ref.step()
        rates.append(ref.rate[0])
    assert moving < -1.0
    assert np.abs(np.diff(rates)).max() <= a_max * dt + 1e-12 and abs(rates[-1]) < 1e-9
    ref.command(np.array([5.0]), np.array([0.0]))                 # beyond the limit: clipped
    for _ in range(1000):
        ref.step()
    assert ref.position[0] == pytest.approx(1.0)


def test_munk_moment_of_the_full_added_mass():
    """Translating with sideslip, the straight robot feels the destabilising Munk
    moment -(m_t - m_x) u v of the full added-mass model (summed over links),
    from MuJoCo's gyroscopic terms with our virtual-mass coefficients."""
    sim = Simulation(scenario())
    u, v = 0.5, 0.05
    sim.data.qvel[:] = 0.0
    sim.data.qvel[0:3] = [u, v, 0.0]              # identity orientation: world = body axes
    mujoco.mj_forward(sim.model, sim.data)
    delta = sum(link.axial_remainder for link in sim.world.links)
    assert sim.data.qfrc_passive[5] == pytest.approx(-delta * u * v, rel=1e-9)


def test_every_shipped_scenario_builds_and_steps():
    from usm_sim.scenarios import open_scenario, shipped_scenarios
    names = shipped_scenarios()
    assert names
    for name in names:
        scenario = open_scenario(name)
        sim = Simulation(scenario)
        n_parts = sum(len(o.parts) for o in scenario.obstacles)
        assert sim.model.ngeom == sim.desc.n_links + n_parts, name
        start = sim.state()
        np.testing.assert_allclose(start.position, scenario.initial.position, err_msg=name)
        sim.step()
        assert np.all(np.isfinite(sim.state().twist)), name
        assert start.contacts == 0, f"{name}: the robot starts inside an obstacle"


def test_divergence_is_reported_not_reset_to_the_default_pose():
    """MuJoCo's auto-reset would put a diverged robot back at the model's default pose
    and carry on; the simulation must raise instead."""
    sim = Simulation(scenario(), SimConfig())
    sim.run(0.1)
    sim.data.qvel[:3] = 1e12
    with pytest.raises(FloatingPointError, match="diverged"):
        sim.step()
