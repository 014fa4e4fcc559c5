"""The IK collision-avoidance planner (section 4.2.1): CA task Jacobian, priorities, split, limits.

The closed-loop test integrates the planner's references with perfect
tracking (kinematics only, no dynamics): it checks the algorithm, the node
graph test (tests/test_ca_graph.py) checks it with the simulated dynamics.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usm_guidance.collision_avoidance import (
    CaParams,
    CaPlanner,
    CapParams,
    GoalRejected,
    ObstacleClearanceTask,
    WholeBodyParams,
    speed_scale,
)
from usm_guidance.obstacle_distance import ObstacleSet
from usm_motion_control.srmtp import clik_rate
from usm_msgs_py.scenario import Obstacle, Primitive

CAPS = ("cap_head", "cap_base", "cap_tail")
CYLINDER = Obstacle(parts=(Primitive("cylinder", (6.0, 0.3, 0.0), radius=0.5, length=6.0),))


def caps(r_o=1.0, k_ca=1.0, names=CAPS):
    return tuple(CapParams(n, r_o, k_ca) for n in names)


def perturbed(position, rot: Rotation, q, zeta, eps):
    """State after moving with the system velocity zeta (body-fixed base twist, eq. 2.4) for eps s."""
    return (position + rot.apply(zeta[:3]) * eps, rot * Rotation.from_rotvec(zeta[3:6] * eps),
            q + zeta[6:] * eps)


@pytest.mark.parametrize("cap, point", [       # point: CAP relative to the box centre
    ("cap_head", (1.0, 0.2, 0.3)),        # CAP outside: distance about 1 m
    ("cap_tail", (-1.0, -0.4, 0.1)),
    ("cap_base", (0.2, 0.9, -0.6)),      # near an edge of the box
    ("cap_head", (0.45, 0.0, 0.0)),       # CAP inside the box: signed distance < 0
])
def test_ca_task_jacobian_matches_finite_differences(kin, cap, point):
    """J_CA zeta (eq. 4.18) equals the rate of the true obstacle distance along zeta."""
    rng = np.random.default_rng(7)
    box = Obstacle(parts=(Primitive("box", (2.2, 0.0, 0.0), rpy=(0.1, 0.2, 0.3),
                                    size=(1.0, 1.2, 0.8)),))
    obstacles = ObstacleSet([box])
    position = np.array([0.3, -0.1, 0.2])
    rot = Rotation.from_euler("xyz", (0.1, -0.2, 0.15))
    q = rng.uniform(-0.4, 0.4, kin.n_joints)
    # place the CAP at the requested offset from the box centre by moving the base
    kin.update(position, rot.as_quat(), q)
    position = position + (np.array(point) + [2.2, 0.0, 0.0]) - kin.position(cap)
    kin.update(position, rot.as_quat(), q)
    closest = obstacles.closest(kin.position(cap))
    task = ObstacleClearanceTask(cap, closest, r_o=1.0, gain=1.0)
    J = task.terms(kin, np.arange(6 + kin.n_joints)).jacobian[0]

    def distance(state) -> float:
        p, r, qq = state
        kin.update(p, r.as_quat(), qq)
        return obstacles.closest(kin.position(cap)).distance

    eps = 1e-5
    for _ in range(5):
        zeta = rng.normal(size=6 + kin.n_joints)
        fd = (distance(perturbed(position, rot, q, zeta, eps))
              - distance(perturbed(position, rot, q, zeta, -eps))) / (2 * eps)
        assert J @ zeta == pytest.approx(fd, abs=2e-3 * np.linalg.norm(zeta))
    assert (closest.distance < 0.0) == (point == (0.45, 0.0, 0.0))


def test_ca_task_error_pushes_out_when_inside(kin):
    """Inside: error R_o - d > R_o and the Jacobian row is the outward normal through J_pos."""
    obstacles = ObstacleSet([Obstacle(parts=(Primitive("sphere", (1.5, 0.0, 0.0), radius=0.3),))])
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    head = kin.position("cap_head")                         # (1.5, 0, 0): at the centre
    kin.update(np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    closest = obstacles.closest(kin.position("cap_head"))  # 0.1 m past the centre
    assert closest.distance == pytest.approx(-0.2, abs=1e-5)
    terms = ObstacleClearanceTask("cap_head", closest, 1.0, 1.0).terms(kin, np.arange(14))
    assert terms.error[0] == pytest.approx(1.2, abs=1e-5)
    # surging forward (+x) moves the head out of the sphere: clearance rate +1 per m/s
    assert terms.jacobian[0, 0] == pytest.approx(1.0, abs=1e-3)
    assert head[0] == pytest.approx(1.5)


def test_no_goal_holds_still(kin):
    planner = CaPlanner(kin, CaParams(caps=caps()), ObstacleSet([CYLINDER]))
    q0 = np.linspace(-0.2, 0.2, kin.n_joints)
    cmd = planner.step(np.zeros(3), [0, 0, 0, 1], q0, 0.05)
    np.testing.assert_array_equal(cmd.twist, np.zeros(6))
    np.testing.assert_allclose(cmd.q_ref, q0)
    np.testing.assert_array_equal(cmd.qdot_ref, np.zeros(kin.n_joints))
    assert math.isnan(cmd.distance_to_goal) and not cmd.goal_reached
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), q0)
    radial = kin.position("cap_head")[:2] - [6.0, 0.3]           # cylinder axis, radius 0.5
    assert cmd.caps["cap_head"].distance == pytest.approx(np.linalg.norm(radial) - 0.5, abs=1e-4)


def test_free_goal_straight_ahead_is_a_capped_surge(kin):
    planner = CaPlanner(kin, CaParams(caps=caps(), max_linear_speed=0.5), ObstacleSet([]))
    planner.set_goal(np.array([11.5, 0.0, 0.0]))
    cmd = planner.step(np.zeros(3), [0, 0, 0, 1], np.zeros(kin.n_joints), 0.05)
    np.testing.assert_allclose(cmd.twist, [0.5, 0, 0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(cmd.qdot_ref, 0.0, atol=1e-9)
    assert cmd.distance_to_goal == pytest.approx(10.0)
    assert cmd.active_tasks == []


def test_near_goal_rate_is_k_dir_times_distance(kin):
    planner = CaPlanner(kin, CaParams(caps=caps(), k_dir=0.8), ObstacleSet([]))
    planner.set_goal(np.array([1.5, 0.0, 0.5]))              # 0.5 m above the end-effector
    cmd = planner.step(np.zeros(3), [0, 0, 0, 1], np.zeros(kin.n_joints), 0.05)
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    zeta = np.concatenate([cmd.twist, cmd.qdot_ref])
    v_ee = kin.position_jacobian("end_effector") @ zeta
    np.testing.assert_allclose(v_ee, [0.0, 0.0, 0.8 * 0.5], atol=1e-6)


def test_goal_reached_stops(kin):
    planner = CaPlanner(kin, CaParams(caps=caps(), goal_tolerance=0.2), ObstacleSet([]))
    planner.set_goal(np.array([1.6, 0.1, 0.0]))
    cmd = planner.step(np.zeros(3), [0, 0, 0, 1], np.zeros(kin.n_joints), 0.05)
    assert cmd.goal_reached
    np.testing.assert_array_equal(cmd.twist, np.zeros(6))


@pytest.mark.parametrize("goal, why", [
    ((6.0, 0.3, 0.0), "inside"),
    ((6.2, 0.5, 2.0), "inside"),
    ((6.0, 1.5, 0.0), "closer than"),        # 0.7 m from the surface < R_o = 1
    ((math.nan, 0.0, 0.0), "finite"),
    ((math.inf, 0.0, 0.0), "finite"),
])
def test_bad_goals_are_rejected_and_the_old_goal_kept(kin, goal, why):
    planner = CaPlanner(kin, CaParams(caps=caps(), goal_clearance=1.0), ObstacleSet([CYLINDER]))
    planner.set_goal(np.array([11.0, 0.0, 0.0]))
    with pytest.raises(GoalRejected, match=why):
        planner.set_goal(np.array(goal))
    np.testing.assert_array_equal(planner.goal, [11.0, 0.0, 0.0])


def test_new_obstacles_drop_a_goal_now_inside_one(kin):
    planner = CaPlanner(kin, CaParams(caps=caps()), ObstacleSet([]))
    planner.set_goal(np.array([6.0, 0.3, 0.0]))
    with pytest.raises(GoalRejected, match="inside"):
        planner.set_obstacles(ObstacleSet([CYLINDER]))
    assert planner.goal is None


def test_ca_task_has_priority_over_the_directional_task(kin):
    """With the head CAP 0.8 m from a wall ahead and the goal behind it, the head's clearance
    rate is exactly K_CA (R_o - sigma) scaled by s: the directional task cannot override it."""
    wall = Obstacle(parts=(Primitive("box", (2.8, 0.0, 0.0), size=(1.0, 6.0, 6.0)),))  # face x=2.3
    params = CaParams(caps=caps(), k_dir=1.0, max_linear_speed=0.5)
    planner = CaPlanner(kin, params, ObstacleSet([wall]))
    planner.set_goal(np.array([5.0, 0.0, 0.0]))
    cmd = planner.step(np.zeros(3), [0, 0, 0, 1], np.zeros(kin.n_joints), 0.05)
    assert cmd.active_tasks == ["cap_head"]
    head = cmd.caps["cap_head"]
    assert head.distance == pytest.approx(0.8, abs=1e-5)
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    task = ObstacleClearanceTask("cap_head", ObstacleSet([wall]).closest(head.position), 1.0, 1.0)
    terms = task.terms(kin, np.arange(14))
    zeta = np.concatenate([cmd.twist, cmd.qdot_ref])
    assert terms.jacobian[0] @ zeta == pytest.approx(cmd.speed_scale * clik_rate(terms)[0], abs=1e-6)
    assert clik_rate(terms)[0] == pytest.approx(0.2, abs=1e-5)


def test_rear_cap_is_solved_with_rear_joints_only(kin):
    """Only the tail near an obstacle: its CA task moves rear joints, the front problem
    (directional task only) sets the base twist, the front joints do not move."""
    post = Obstacle(parts=(Primitive("cylinder", (-1.5, 0.9, 0.0), radius=0.3, length=4.0),))
    planner = CaPlanner(kin, CaParams(caps=caps(), max_linear_speed=0.5), ObstacleSet([post]))
    planner.set_goal(np.array([11.5, 0.0, 0.0]))
    cmd = planner.step(np.zeros(3), [0, 0, 0, 1], np.zeros(kin.n_joints), 0.05)
    assert cmd.active_tasks == ["cap_tail"]
    np.testing.assert_allclose(cmd.twist, [0.5, 0, 0, 0, 0, 0], atol=1e-9)   # front problem alone
    rear = np.abs(cmd.qdot_ref[:4])            # joint_1..4: between the tail and the base
    front = np.abs(cmd.qdot_ref[4:])
    assert np.max(rear) > 1e-3 and np.max(front) < 1e-12


def test_speed_scale():
    limits = np.full(8, 1.5)
    assert speed_scale(np.r_[0.3, 0, 0, 0, 0, 0.2, np.zeros(8)], 0.5, 0.5, limits) == 1.0
    assert speed_scale(np.r_[0.0, 1.0, 0, 0, 0, 0, np.zeros(8)], 0.5, 0.5, limits) == 0.5
    assert speed_scale(np.r_[np.zeros(6), 3.0, np.zeros(7)], 0.5, 0.5, limits) == 0.5
    assert speed_scale(np.r_[0.4, 0, 0.3, 0, 1.0, 0, np.zeros(8)], 0.5, 0.25, limits) == 0.25


def test_joint_references_clamped_to_limits(kin):
    planner = CaPlanner(kin, CaParams(caps=caps()), ObstacleSet([]))
    planner.set_goal(np.array([0.0, 3.0, 0.0]))                # far to the left: bend hard
    q = kin.upper.copy()
    q[::2] = 0.0
    for _ in range(50):
        cmd = planner.step(np.zeros(3), [0, 0, 0, 1], q, 0.1)
        assert np.all(cmd.q_ref <= kin.upper + 1e-12) and np.all(cmd.q_ref >= kin.lower - 1e-12)
        assert np.all(np.abs(cmd.qdot_ref) <= kin.velocity_limit + 1e-9)


def tracked(planner, start, duration, dt=0.05):
    """The planner's commands, (t, cmd), with the references tracked perfectly from the base
    at ``start`` (world, level, joints straight); stops after the goal is reached."""
    position, rot, q = np.array(start, float), Rotation.identity(), np.zeros(planner.kin.n_joints)
    for k in range(int(duration / dt)):
        cmd = planner.step(position, rot.as_quat(), q, dt)
        yield k * dt, cmd
        if cmd.goal_reached:
            return
        position, rot, q = (position + rot.apply(cmd.twist[:3]) * dt,
                            rot * Rotation.from_rotvec(cmd.twist[3:] * dt), cmd.q_ref)


def run_kinematic(kin, obstacles, goal, params, duration=80.0, dt=0.05):
    """Integrate the references with perfect tracking; return (reached, t, min distance per CAP)."""
    planner = CaPlanner(kin, params, ObstacleSet(obstacles))
    planner.set_goal(np.array(goal, float))
    closest = {c.name: math.inf for c in params.caps}
    for t, cmd in tracked(planner, np.zeros(3), duration, dt):
        for name, state in cmd.caps.items():
            closest[name] = min(closest[name], state.distance)
        if cmd.goal_reached:
            return True, t, closest
    return False, duration, closest


def test_closed_loop_kinematic_single_obstacle(kin):
    """T_b, R_o = 1, gains 1: every CAP keeps (to the integration step) R_o and the goal is reached."""
    reached, t, closest = run_kinematic(kin, [CYLINDER], (11.0, 0.0, 0.0),
                                        CaParams(caps=caps(1.0, 1.0)))
    assert reached and t < 40.0
    for name, d in closest.items():
        assert d > 0.95, name


def test_per_part_tasks_push_a_cap_out_of_a_concave_corner(kin):
    """Head 0.6 m from two walls meeting at a right angle (x = 2.1 and y = 0.6): the thesis's
    single CA task sees one wall; with ca_per_part both are active and both clearances grow."""
    walls = Obstacle(parts=(Primitive("box", (2.6, 0.0, 0.0), size=(1.0, 6.0, 6.0)),
                            Primitive("box", (0.0, 1.1, 0.0), size=(6.0, 1.0, 6.0))), compound=True)
    obstacles = ObstacleSet([walls])
    params = CaParams(caps=caps(r_o=1.0, k_ca=1.0, names=("cap_head",)), ca_per_part=True)
    planner = CaPlanner(kin, params, obstacles)
    planner.set_goal(np.array([1.5, -5.0, 0.0]))
    cmd = planner.step(np.zeros(3), [0, 0, 0, 1], np.zeros(kin.n_joints), 0.05)
    assert cmd.active_tasks == ["cap_head"]
    parts = obstacles.closest_parts(cmd.caps["cap_head"].position)
    assert [round(c.distance, 4) for c in parts] == [0.6, 0.6]
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    zeta = np.concatenate([cmd.twist, cmd.qdot_ref])
    for c in parts:
        J = ObstacleClearanceTask("cap_head", c, 1.0, 1.0).terms(kin, np.arange(14)).jacobian[0]
        assert J @ zeta == pytest.approx(cmd.speed_scale * 0.4, abs=1e-6)   # K_CA (R_o - 0.6)


def run_whole_body(kin, scenario_name, duration, dt=0.05):
    """A shipped scenario with ca_method whole_body and perfect tracking: (reached, t,
    smallest link clearance, last command)."""
    from usm_sim.scenarios import open_scenario
    scenario = open_scenario(scenario_name)
    planner = CaPlanner(kin, CaParams(method="whole_body"), ObstacleSet(scenario.obstacles))
    planner.set_goal(np.array(scenario.goal, float))
    body = math.inf
    for t, cmd in tracked(planner, scenario.initial.position, duration, dt):
        body = min(body, cmd.body_distance)
        if cmd.goal_reached:
            return True, t, body, cmd
    return False, duration, body, cmd


def test_whole_body_passes_between_the_beams_of_the_cage(kin):
    reached, t, body, cmd = run_whole_body(kin, "cage", 60.0)
    assert reached and t < 40.0
    assert body >= 0.15 - 0.01                  # d_min, to the integration step
    assert cmd.deadlocks == 0


def test_whole_body_escapes_the_trap(kin):
    reached, t, body, cmd = run_whole_body(kin, "trap", 200.0)
    assert reached
    assert cmd.deadlocks >= 1 and cmd.escapes >= 1
    assert body > 0.1


def test_unknown_ca_method_is_named():
    with pytest.raises(ValueError, match="ca_method must be one of caps, whole_body"):
        CaParams(method="everything")


def test_follow_passes_the_guidance_through_far_from_obstacles(kin):
    """Path following among obstacles: with no set task threatened the filter returns the
    guidance's twist and its joint references; a step of the guidance's twist is ramped at
    follow_acceleration."""
    far = ObstacleSet([Obstacle(parts=(Primitive("sphere", (30.0, 0.0, 0.0), radius=0.5),))])
    planner = CaPlanner(kin, CaParams(method="whole_body"), far)
    twist = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.1])
    q_nominal = np.zeros(kin.n_joints)
    first = planner.follow(np.zeros(3), [0, 0, 0, 1], q_nominal, twist, q_nominal,
                           np.zeros(kin.n_joints), 0.05).twist
    np.testing.assert_allclose(first, twist, atol=1e-9)                        # passed through
    twists = [planner.follow(np.zeros(3), [0, 0, 0, 1], q_nominal, -twist, q_nominal,
                             np.zeros(kin.n_joints), 0.05).twist for _ in range(60)]
    assert np.max(np.abs(np.diff([first, *twists], axis=0))) <= 0.5 * 0.05 + 1e-12   # a ramp
    np.testing.assert_allclose(twists[-1], -twist, atol=1e-9)                  # then through
    cmd = planner.follow(np.zeros(3), [0, 0, 0, 1], q_nominal, twist, q_nominal,
                         np.zeros(kin.n_joints), 0.05)
    assert cmd.frozen == () and cmd.body_distance > 25.0
    np.testing.assert_allclose(cmd.q_ref, q_nominal, atol=1e-12)


def test_follow_gives_way_to_an_obstacle_ahead(kin):
    """A wall 0.3 m ahead of the head: the guidance's surge would close in faster than the
    clearance allows, so the filter freezes a clearance task and the approach rate of the
    closest link stays within K (d - d_min)."""
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    head_x = max(kin.position(f)[0] for f in kin.frame_names)
    wall = ObstacleSet([Obstacle(parts=(Primitive("box", (head_x + 0.3 + 0.5, 0.0, 0.0),
                                                  size=(1.0, 4.0, 4.0)),))])
    params = CaParams(method="whole_body", whole_body=WholeBodyParams(follow_acceleration=0.0))
    planner = CaPlanner(kin, params, wall)
    cmd = planner.follow(np.zeros(3), [0, 0, 0, 1], np.zeros(kin.n_joints),
                         np.array([0.5, 0, 0, 0, 0, 0]), np.zeros(kin.n_joints),
                         np.zeros(kin.n_joints), 0.05)
    assert any(name.startswith("link_") for name in cmd.frozen)
    assert cmd.twist[0] < 0.5
