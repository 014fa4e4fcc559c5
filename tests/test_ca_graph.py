"""The collision-avoidance planner over DDS, alone and in the whole node graph in lockstep.

``test_ca_planner_node_*``: the ``ca_planner`` process alone, fed here with
the robot description, obstacles, goals and stamped state like the simulator
and a user would (one output per stamp; zero twist and held joints without a
goal; bad goals rejected, the node keeps running).

The graph tests run every node as its own process through the scenario
runner (simulator, CA planner, dynamic controller, thrust allocation,
recorder) and check the recorded bag.
"""
from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from conftest import VENV_BIN, InProcessProbe
from usm_msgs_py import contract
from usm_msgs_py.convert import (
    header,
    joint_state_ordered,
    joint_state_to_msg,
    obstacles_to_markers,
    odometry_to_msg,
    point_to_msg,
    time_from_msg,
    twist_from_msg,
)
from usm_msgs_py.scenario import Obstacle, Primitive
from usm_sim.description import load_description
from usm_sim.scenarios import scenarios_dir
from usm_sim.urdf import to_urdf

JOINTS = [f"joint_{k}" for k in range(1, 9)]
CYLINDER = Obstacle(parts=(Primitive("cylinder", (6.0, 0.3, 0.0), radius=0.5, length=6.0),))


class _Probe(InProcessProbe):
    """In-process stand-in for the simulator's state and a user's goal; collects the outputs."""

    def __init__(self) -> None:
        super().__init__("ca_probe")
        self.cmd: dict[int, np.ndarray] = {}
        self.joint_cmd: dict[int, JointState] = {}
        self.status: dict[int, tuple[str, dict[str, str]]] = {}
        n = self.node
        self.pub_description = n.create_publisher(String, contract.ROBOT_DESCRIPTION,
                                                  contract.LATCHED_QOS)
        self.pub_obstacles = n.create_publisher(MarkerArray, contract.OBSTACLES, contract.LATCHED_QOS)
        self.pub_goal = n.create_publisher(PointStamped, contract.GOAL, contract.LATCHED_QOS)
        self.pub_odom = n.create_publisher(Odometry, contract.ODOM, contract.STATE_QOS)
        self.pub_joints = n.create_publisher(JointState, contract.JOINT_STATES, contract.STATE_QOS)
        n.create_subscription(
            TwistStamped, contract.CMD_VEL,
            lambda m: self.cmd.__setitem__(time_from_msg(m.header.stamp), twist_from_msg(m.twist)),
            contract.COMMAND_QOS)
        n.create_subscription(
            JointState, contract.JOINT_CMD,
            lambda m: self.joint_cmd.__setitem__(time_from_msg(m.header.stamp), m),
            contract.COMMAND_QOS)
        n.create_subscription(DiagnosticArray, contract.STATUS, self._on_status, contract.STATUS_QOS)

    def _on_status(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == "ca_planner":
                self.status[time_from_msg(msg.header.stamp)] = (
                    st.message, {kv.key: kv.value for kv in st.values})

    def goal(self, point) -> None:
        self.pub_goal.publish(PointStamped(header=header(0, contract.WORLD_FRAME),
                                           point=point_to_msg(point)))
        self.settle(1.0)

    def send_state(self, stamp: int, position, q) -> None:
        self.pub_joints.publish(joint_state_to_msg(stamp, JOINTS, position=q, velocity=np.zeros(8)))
        self.pub_odom.publish(odometry_to_msg(stamp, position, [0.0, 0.0, 0.0, 1.0], np.zeros(6)))

    def answered(self, stamp: int) -> bool:
        return stamp in self.cmd and stamp in self.joint_cmd and stamp in self.status

    def tick(self, stamp: int, position, q) -> tuple[np.ndarray, np.ndarray, str, dict[str, str]]:
        assert self.until_answered(lambda: self.send_state(stamp, position, q),
                                   lambda: self.answered(stamp)), f"no output for stamp {stamp}"
        message, values = self.status[stamp]
        return (self.cmd[stamp], joint_state_ordered(self.joint_cmd[stamp], JOINTS), message, values)


def test_ca_planner_node_outputs_every_tick_and_rejects_bad_goals(nodes):
    proc = nodes.start("ca_planner", "--ros-args", "-p", "status_period:=0.0", "-p", "caps:=[cap_head, cap_base, cap_tail]",
                       "-p", "cap_head.r_o:=1.2", "-p", "max_linear_speed:=0.4",
                       "-p", "wait_for_goal:=true", name="ca")
    probe = _Probe()
    try:
        probe.pub_description.publish(String(data=to_urdf(load_description())))
        assert probe.spin_until(lambda: probe.node.count_publishers(contract.CMD_VEL) > 0
                                and probe.node.count_publishers(contract.JOINT_CMD) > 0)
        assert probe.spin_until(lambda: probe.pub_odom.get_subscription_count() > 0)
        q0 = np.linspace(-0.1, 0.1, 8)
        # startup: the first state is not taken in before the obstacles, nor (wait_for_goal)
        # before a goal was judged; the simulator re-sends it until it is answered
        probe.send_state(1_000_000, [0.0, 0.0, 0.0], q0)
        assert not probe.spin_until(lambda: probe.answered(1_000_000), timeout=1.5)
        probe.pub_obstacles.publish(obstacles_to_markers([CYLINDER]))
        probe.settle(1.0)
        probe.send_state(1_000_000, [0.0, 0.0, 0.0], q0)
        assert not probe.spin_until(lambda: probe.answered(1_000_000), timeout=1.5)
        # a NaN goal is judged (rejected): the robot holds still, every tick answered
        probe.goal([math.nan, 0.0, 0.0])
        twist, q, message, values = probe.tick(1_000_000, [0.0, 0.0, 0.0], q0)
        np.testing.assert_array_equal(twist, np.zeros(6))
        np.testing.assert_allclose(q, q0)
        assert message == "no goal: holding still" and values["distance_to_goal"] == "nan"
        # a valid goal is accepted, the robot moves to it
        probe.goal([12.0, 0.0, 0.0])
        twist, q, message, values = probe.tick(2_000_000, [0.0, 0.0, 0.0], q0)
        assert message == "moving to the goal"
        assert 0.0 < np.linalg.norm(twist[:3]) <= 0.4 + 1e-9 and twist[0] > 0.0
        assert values["r_o/cap_head"] == "1.2" and values["r_o/cap_tail"] == "1"
        assert float(values["distance_to_goal"]) == pytest.approx(10.5, abs=0.05)
        assert values["active_tasks"] == "" and values["goal_reached"] == "false"
        assert set(values) >= {"distance/cap_head", "distance/cap_base", "distance/cap_tail"}
        # NaN goal, goal inside the cylinder, goal 0.9 m from it (< R_o of the head, 1.2):
        # rejected one after the other, the accepted goal is kept
        for bad in ([math.nan, 0.0, 0.0], [6.1, 0.3, 0.5], [6.0, 1.7, 0.0]):
            probe.goal(bad)
        _, _, message, values = probe.tick(3_000_000, [0.0, 0.0, 0.0], q0)
        assert message == "moving to the goal"
        assert values["goal"] == "12.000000,0.000000,0.000000"
        # a stamp already processed is not planned again: the same answer is re-sent (the
        # simulator's start-up re-send), even for a different state under that stamp
        first = probe.cmd.pop(3_000_000)
        probe.pub_odom.publish(odometry_to_msg(3_000_000, [5.0, 5.0, 5.0], [0.0, 0.0, 0.0, 1.0],
                                               np.zeros(6)))
        assert probe.spin_until(lambda: 3_000_000 in probe.cmd)
        np.testing.assert_array_equal(probe.cmd[3_000_000], first)
        # at the goal: zero twist, joints held
        twist, q, message, _ = probe.tick(4_000_000, [10.45, 0.0, 0.0], q0 * 0.0)
        assert message == "goal reached"
        np.testing.assert_array_equal(twist, np.zeros(6))
    finally:
        probe.close()
    assert proc.proc.poll() is None                               # still running
    log = (nodes.log_dir / "ca.log").read_text()
    assert log.count("goal rejected: not finite") == 2
    assert "is inside obstacle 0" in log
    assert "closer than R_o = 1.200 m" in log
    assert log.count("keeping the previous goal") >= 2


# -- the whole graph in lockstep, through the scenario runner ----------------------------------
def run_scenario(env: dict, scenario: str | Path, out: Path, *overrides: str) -> dict:
    args = [str(VENV_BIN / "usm_run_scenario"), str(scenario), "--out", str(out)]
    for item in overrides:
        args += ["--set", item]
    proc = subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads((out / "metrics.json").read_text())


def test_single_obstacle_reaches_goal_without_contacts(ros_env, tmp_path):
    """Fig. 5.10 (b), task set T_b: every node a process, lockstep, recorded and analysed."""
    scenario = scenarios_dir() / "single_obstacle_all_caps.yaml"
    spec = yaml.safe_load(scenario.read_text())
    r_o = spec["params"]["ca_planner"]["r_o"]
    m = run_scenario(ros_env, scenario, tmp_path / "run")
    assert m["time_to_goal"] is not None, m
    assert m["final_distance_to_goal"] <= spec["stop"]["goal_tolerance"] + 0.02
    assert m["contacts"] == 0
    for cap, d in m["min_cap_distance"].items():
        assert d > 0.8 * r_o, f"{cap} came {d:.3f} m from the obstacle (R_o = {r_o})"
    assert m["min_body_distance"] > 0.0
    log = (tmp_path / "run" / "ca_planner.log").read_text()
    assert "goal accepted: [12.0, 0.0, -5.0]" in log


def test_goal_too_close_is_rejected_and_robot_stays_put(ros_env, tmp_path):
    """A goal 0.2 m from the cylinder, closer than R_o = 1 m: the loader takes it (the runner
    refuses one inside an obstacle before start), the CA planner refuses it."""
    from usm_guidance.analysis.reader import read_run
    spec = yaml.safe_load((scenarios_dir() / "single_obstacle_all_caps.yaml").read_text())
    spec.update(name="goal_too_close", duration=4.0, goal=[6.1, 1.0, -5.0])
    spec["stop"] = {"goal_tolerance": 0.2}
    scenario = tmp_path / "goal_too_close.yaml"
    scenario.write_text(yaml.safe_dump(spec))
    m = run_scenario(ros_env, scenario, tmp_path / "run")
    assert m["time_to_goal"] is None and m["contacts"] == 0
    log = (tmp_path / "run" / "ca_planner.log").read_text()
    assert "goal rejected" in log and "closer than R_o" in log and "no goal: holding still" in log
    assert m["final_distance_to_goal"] is None      # no accepted goal: no reference
    run = read_run(tmp_path / "run" / "bag")
    assert run.odom_t[-1] >= 3.5                            # the run went on for its duration
    drift = np.linalg.norm(run.base_position - run.base_position[0], axis=1).max()
    assert drift < 0.02, f"the base moved {drift:.3f} m without a goal"
    assert np.abs(run.joints.values).max() < 1e-3
    status = run.status_of("ca_planner")
    assert status and all(s.values["goal_reached"] == "false" and "goal" not in s.values
                          for s in status)
    # the simulator was released only once the recorder had every publisher: nothing is
    # missing from the start, however slow discovery was
    for node in ("usm_sim", "ca_planner", "dynamic_controller", "thrust_allocation"):
        assert run.status_of(node)[0].t == 0.0, node


def test_survey_with_obstacle_filters_the_path_following_commands(ros_env, tmp_path):
    """Path following among obstacles, every node a process: the runner puts the CA planner
    between the guidance and the dynamic controller (remapped /usm/nominal/* commands); the
    body clears the cylinder on the line and the base is back on the line after it."""
    from usm_guidance.analysis.reader import read_run
    spec = yaml.safe_load((scenarios_dir() / "survey_with_obstacle.yaml").read_text())
    spec.update(name="survey_short", duration=36.0)
    scenario = tmp_path / "survey_short.yaml"
    scenario.write_text(yaml.safe_dump(spec))
    m = run_scenario(ros_env, scenario, tmp_path / "run")
    assert m["contacts"] == 0 and m["capsule_contacts"] == 0
    assert m["min_body_distance"] >= 0.10, m["min_body_distance"]
    run = read_run(tmp_path / "run" / "bag")
    assert run.base_position[-1][0] > 15.0                      # past the cylinder at x = 10
    assert np.hypot(run.base_position[-1][1], run.base_position[-1][2] + 5.0) < 0.1
    actives = [s.values.get("active_tasks", "") for s in run.status_of("ca_planner")]
    assert any("obstacle_0" in a for a in actives)             # the filter had to act
    wlos_log = (tmp_path / "run" / "wlos_guidance.log").read_text()
    assert "wlos_guidance:/usm/cmd_vel:=/usm/nominal/cmd_vel" in wlos_log
