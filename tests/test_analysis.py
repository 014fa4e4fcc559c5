"""Analysis on synthetic bags with known answers.

The bags are written with rosbags' own rosbag2 writer (MCAP storage, version
9) and its typestore serialisation, i.e. by another tool than our recorder,
so these tests also show that the analysis reads any rosbag2 MCAP bag.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from usm_guidance.analysis.cli import analyze, comparison_table, load_metrics
from usm_guidance.analysis.metrics import polyline_distance
from usm_msgs_py import contract
from usm_sim.description import load_description
from usm_sim.urdf import to_urdf

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
DT = 0.01          # s between samples
NS = 1_000_000_000


def _time(t: float):
    ns = int(round(t * NS))
    return T["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS)


def _header(t: float, frame: str = "world"):
    return T["std_msgs/msg/Header"](stamp=_time(t), frame_id=frame)


def _point(p):
    return T["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _pose(p, q=(0.0, 0.0, 0.0, 1.0)):
    return T["geometry_msgs/msg/Pose"](
        position=_point(p),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))


def _odom(t, p):
    cov = np.zeros(36)
    v3 = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return T["nav_msgs/msg/Odometry"](
        header=_header(t), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(p), covariance=cov),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=v3, angular=v3), covariance=cov))


def _joint_state(t, names, position=(), effort=()):
    return T["sensor_msgs/msg/JointState"](
        header=_header(t, ""), name=list(names), position=np.array(position, dtype=float),
        velocity=np.zeros(0), effort=np.array(effort, dtype=float))


def _path(waypoints):
    return T["nav_msgs/msg/Path"](header=_header(0.0),
                                  poses=[T["geometry_msgs/msg/PoseStamped"](header=_header(0.0),
                                                                            pose=_pose(w))
                                         for w in waypoints])


def _sphere_markers(center, radius):
    m = T["visualization_msgs/msg/Marker"]
    marker = m(header=_header(0.0), ns="obstacle_0", id=0, type=m.SPHERE, action=m.ADD,
               pose=_pose(center),
               scale=T["geometry_msgs/msg/Vector3"](x=2 * radius, y=2 * radius, z=2 * radius),
               color=T["std_msgs/msg/ColorRGBA"](r=0.5, g=0.5, b=0.5, a=1.0),
               lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
               frame_locked=False, points=[], colors=[], texture_resource="",
               texture=T["sensor_msgs/msg/CompressedImage"](header=_header(0.0), format="",
                                                           data=np.zeros(0, dtype=np.uint8)),
               uv_coordinates=[], text="", mesh_resource="",
               mesh_file=T["visualization_msgs/msg/MeshFile"](filename="",
                                                               data=np.zeros(0, dtype=np.uint8)),
               mesh_use_embedded_materials=False)
    return T["visualization_msgs/msg/MarkerArray"](markers=[marker])


def _status(t, name, values):
    kv = T["diagnostic_msgs/msg/KeyValue"]
    st = T["diagnostic_msgs/msg/DiagnosticStatus"](level=b"\x00"[0], name=name, message="",
                                                   hardware_id="",
                                                   values=[kv(key=k, value=v) for k, v in values.items()])
    return T["diagnostic_msgs/msg/DiagnosticArray"](header=_header(t), status=[st])


class SyntheticBag:
    """Write messages (rosbags dataclasses) to a rosbag2 MCAP bag with rosbags' writer."""

    def __init__(self, path: Path) -> None:
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections = {}

    def write(self, topic: str, t_log: float, msg) -> None:
        msgtype = contract.TOPICS[topic][0]
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=TS)
        self.writer.write(self.connections[topic], int(round(t_log * NS)),
                          TS.serialize_cdr(msg, msgtype))

    def close(self) -> None:
        self.writer.close()


def straight_run(path: Path, offset: float = 0.1, duration: float = 10.0,
                 thrust: tuple[float, ...] = (), wall_factor: float = 1.0,
                 with_clock: bool = True) -> None:
    """Base moving along x at 0.5 m/s, ``offset`` m beside the x-axis path."""
    bag = SyntheticBag(path)
    bag.write(contract.PATH, 0.0, _path([(0, 0, 0), (20, 0, 0)]))
    names = [f"thruster_{j}" for j in range(len(thrust))]
    for k in range(int(round(duration / DT)) + 1):
        t = k * DT
        wall = 1000.0 + t * wall_factor
        if with_clock:
            bag.write(contract.CLOCK, wall, T["rosgraph_msgs/msg/Clock"](clock=_time(t)))
        bag.write(contract.ODOM, wall, _odom(t, (0.5 * t, offset, 0.0)))
        if thrust:
            bag.write(contract.THRUST, wall, _joint_state(t, names, effort=thrust))
    bag.close()


def test_polyline_distance_nearest_segment():
    wp = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0]], dtype=float)
    d, seg = polyline_distance(np.array([[5, 1, 0], [11, 5, 0], [12, -1, 0]]), wp)
    np.testing.assert_allclose(d, [1.0, 1.0, math.hypot(2, 1)])
    assert list(seg) == [0, 1, 0]


def test_offset_path_gives_known_deviation_integral(tmp_path):
    straight_run(tmp_path / "bag", offset=0.1, duration=10.0)
    m = analyze(tmp_path / "bag", tmp_path / "out")
    assert m["path_deviation_integral"] == pytest.approx(1.0, rel=0.01)
    # 0.1 m off is exactly on the band: converged from the start, steady error 0.1
    assert m["convergence_time"] == pytest.approx(0.0)
    assert m["steady_state_path_error"] == pytest.approx(0.1)
    assert m["max_path_error_after_convergence"] == pytest.approx(0.1)
    assert m["sim_time"] == pytest.approx(10.0)
    assert m["wall_time"] == pytest.approx(10.0)
    assert m["real_time_factor"] == pytest.approx(1.0)
    # what the bag cannot tell is null, not a made-up number
    for key in ("thruster_actuation_integral", "min_cap_distance", "min_body_distance",
                "contacts"):
        assert m[key] is None
    assert json.loads((tmp_path / "out" / "metrics.json").read_text()) == json.loads(json.dumps(m))
    assert (tmp_path / "out" / "plots" / "trajectory.png").stat().st_size > 0
    assert (tmp_path / "out" / "plots" / "path_deviation.png").stat().st_size > 0


def test_constant_thrust_gives_known_actuation_integral(tmp_path):
    # |f| summed over thrusters: 10 + 5 + 2.5 = 17.5 N for 4 s -> 70 N s
    straight_run(tmp_path / "bag", duration=4.0, thrust=(10.0, -5.0, 2.5), wall_factor=0.5)
    m = analyze(tmp_path / "bag", tmp_path / "out")
    assert m["thruster_actuation_integral"] == pytest.approx(70.0, rel=1e-9)
    assert m["real_time_factor"] == pytest.approx(2.0)
    assert (tmp_path / "out" / "plots" / "thrust.png").exists()



def test_until_cuts_every_timed_sample_after_the_stop_tick(tmp_path):
    """The runner analyses up to the tick that met its stop condition."""
    straight_run(tmp_path / "bag", duration=4.0, thrust=(10.0, -5.0, 2.5))
    m = analyze(tmp_path / "bag", tmp_path / "out", until=2.5)
    assert m["analysed_until"] == 2.5
    assert m["thruster_actuation_integral"] == pytest.approx(17.5 * 2.5, rel=1e-9)
    assert m["path_deviation_integral"] == pytest.approx(0.25, rel=1e-9)
    assert m["sim_time"] == pytest.approx(2.5)
    assert m["final_distance_to_goal"] == pytest.approx(math.hypot(20.0 - 1.25, 0.1))
    whole = analyze(tmp_path / "bag", tmp_path / "whole")
    assert whole["analysed_until"] is None and whole["sim_time"] == pytest.approx(4.0)


def test_a_republished_first_state_counts_once(tmp_path):
    """The simulator repeats the t_0 state until the controllers answer it, a
    start-up-dependent number of times; the metrics do not see how often."""
    metrics = []
    for repeats in (1, 14):
        bag = SyntheticBag(tmp_path / f"bag{repeats}")
        bag.write(contract.PATH, 0.0, _path([(0, 0, 0), (20, 0, 0)]))
        names = ["thruster_0", "thruster_1"]
        for k in range(1001):                # numpy's pairwise sums group by count
            t = k * DT
            for _ in range(repeats if k == 0 else 1):
                bag.write(contract.ODOM, 1000.0 + t, _odom(t, (0.5 * t, 0.1 + 0.3 * math.sin(t), 0.0)))
                bag.write(contract.THRUST, 1000.0 + t,
                          _joint_state(t, names, effort=(3.0 * math.cos(7 * t), 1.0 / 3.0)))
        bag.close()
        m = analyze(tmp_path / f"bag{repeats}", tmp_path / f"out{repeats}")
        metrics.append({k: m[k] for k in ("path_deviation_integral", "thruster_actuation_integral")})
    assert metrics[0] == metrics[1]

def test_converging_run_steady_state_and_overshoot(tmp_path):
    """Lateral error decays 1 m -> 0.02 m; the metric definitions give exact values."""
    bag = SyntheticBag(tmp_path / "bag")
    bag.write(contract.PATH, 0.0, _path([(0, 0, 0), (10, 0, 0), (10, 30, 0)]))
    ts = np.arange(0.0, 40.0 + DT / 2, DT)
    for t in ts:
        if t < 20.0:                       # first segment, error 1 m -> 0 linearly, then 0.02
            p = (0.5 * t, max(1.0 - t / 5.0, 0.02), 0.0)
        else:                               # final segment, 0.3 m off then settles to 0.05
            p = (10.0 + (0.3 if t < 25.0 else 0.05), (t - 20.0) * 0.75, 0.0)
        bag.write(contract.ODOM, t, _odom(t, p))
    bag.close()
    m = analyze(tmp_path / "bag", tmp_path / "out")
    assert m["convergence_time"] == pytest.approx(4.5, abs=DT)
    assert m["max_path_error_after_convergence"] == pytest.approx(0.3)
    assert m["steady_state_path_error"] == pytest.approx(0.05)
    assert m["final_distance_to_goal"] == pytest.approx(math.hypot(0.05, 30 - 15.0))
    assert m["goal_reference"] == "base_to_last_waypoint"


def test_cap_and_body_distances_from_recorded_description(tmp_path):
    """Straight robot (all joints 0) at the origin; a sphere of radius 0.5 ahead on the x axis.

    The head CAP is at the head tip x = +1.5 m (the default robot is 3 m long
    with base_link in the middle, x forward); a sphere centred at x = 3.0 is
    1.0 m from it, and the whole body (capsules of radius 0.085) is
    1.0 - 0.085 m away at its closest.
    """
    desc = load_description()
    urdf = to_urdf(desc)
    from usm_motion_control.kinematics import UsmKinematics
    kin = UsmKinematics(urdf)
    head = kin.position("cap_head")
    centre = head + np.array([1.5, 0.0, 0.0])
    bag = SyntheticBag(tmp_path / "bag")
    bag.write(contract.ROBOT_DESCRIPTION, 0.0, T["std_msgs/msg/String"](data=urdf))
    bag.write(contract.OBSTACLES, 0.0, _sphere_markers(centre, 0.5))
    bag.write(contract.GOAL, 0.0, T["geometry_msgs/msg/PointStamped"](header=_header(0.0),
                                                                        point=_point(head + [0.3, 0, 0])))
    names = kin.joint_names
    for k in range(50):
        t = k * DT
        bag.write(contract.ODOM, t, _odom(t, (0.0, 0.0, 0.0)))
        bag.write(contract.JOINT_STATES, t, _joint_state(t, names, position=np.zeros(len(names))))
        bag.write(contract.STATUS, t, _status(t, "ca_planner", {
            "active_tasks": "ca_cap_head" if k >= 20 else "", "R_o": "1.2"}))
        bag.write(contract.STATUS, t, _status(t, "usm_sim", {"contacts": "0"}))
    bag.close()
    m = analyze(tmp_path / "bag", tmp_path / "out")
    assert m["min_cap_distance"]["cap_head"] == pytest.approx(1.0, abs=1e-4)
    tail = kin.position("cap_tail")
    assert m["min_cap_distance"]["cap_tail"] == pytest.approx(
        np.linalg.norm(centre - tail) - 0.5, abs=1e-4)
    # the head link's cylinder ends at the head tip: its capsule is 1.0 - radius away
    assert m["min_body_distance"] == pytest.approx(1.0 - desc.radius, abs=1e-4)
    assert m["final_distance_to_goal"] == pytest.approx(0.3, abs=1e-9)
    assert m["time_to_goal"] is None           # 0.3 m > 0.2 m tolerance
    assert m["contacts"] == 0
    plots = tmp_path / "out" / "plots"
    assert (plots / "cap_trajectories.png").exists() and (plots / "cap_distances.png").exists()


def test_bag_without_wall_clock_stamps_has_no_wall_time(tmp_path):
    """A bag stamped with simulated time (ros2 bag record --use-sim-time) has no wall time."""
    bag = SyntheticBag(tmp_path / "bag")
    for k in range(11):
        t = k * 0.1
        bag.write(contract.CLOCK, t, T["rosgraph_msgs/msg/Clock"](clock=_time(t)))
    bag.close()
    m = analyze(tmp_path / "bag", tmp_path / "out")
    assert m["sim_time"] == pytest.approx(1.0)
    assert m["wall_time"] is None and m["real_time_factor"] is None
    assert m["path_deviation_integral"] is None


def test_compare_table_ratios(tmp_path):
    straight_run(tmp_path / "a", offset=0.1, duration=10.0, thrust=(10.0,))
    straight_run(tmp_path / "b", offset=0.08, duration=10.0, thrust=(8.5,))
    analyze(tmp_path / "a", tmp_path / "run_a")
    table = comparison_table(load_metrics(tmp_path / "run_a"), load_metrics(tmp_path / "b"))
    rows = {line.split()[0]: line.split() for line in table.splitlines()[1:]}
    assert rows["path_deviation_integral"][3] == "80.0"
    assert rows["thruster_actuation_integral"][3] == "85.0"


def test_crab_angle_is_the_mean_heading_off_the_final_segment():
    from scipy.spatial.transform import Rotation

    from usm_guidance.analysis.metrics import path_metrics
    t = np.arange(0.0, 20.0, 0.05)
    base = np.column_stack([0.5 * t, np.full_like(t, 0.02), np.zeros_like(t)])
    quat = Rotation.from_euler("z", np.full((len(t), 1), -0.3)).as_quat()     # heading right
    pm = path_metrics(t, base, np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]]), quat_xyzw=quat)
    assert pm.steady_state_path_error == pytest.approx(0.02)
    assert pm.steady_state_crab_angle == pytest.approx(-0.3)
    assert path_metrics(t, base, np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]])).steady_state_crab_angle is None


def test_metrics_json_is_strict_json_with_reasons_for_nulls():
    import json

    from usm_guidance.analysis.cli import strict_metrics
    clean = strict_metrics({"final_distance_to_goal": float("nan"), "sim_time": 4.0,
                            "min_cap_distance": {"cap_head": float("inf"), "cap_tail": 0.3},
                            "topics": ["/clock"]})
    text = json.dumps(clean, allow_nan=False)                 # raises on NaN / Infinity
    back = json.loads(text)
    assert back["final_distance_to_goal"] is None and back["sim_time"] == 4.0
    assert back["min_cap_distance"] == {"cap_head": None, "cap_tail": 0.3}
    assert back["null_reasons"] == {"final_distance_to_goal": "not finite: nan",
                                    "min_cap_distance/cap_head": "not finite: inf"}
    assert "null_reasons" not in strict_metrics({"sim_time": 1.0})


def _point_stamped(p):
    return T["geometry_msgs/msg/PointStamped"](header=_header(0.0), point=_point(p))


def test_rejected_paths_and_goals_never_become_the_reference(tmp_path):
    """Empty, 1-pose, NaN, inf and repeated paths (all rejected by WLOS) and a NaN goal
    sent after a valid one leave the valid ones in effect (issue 16, case 3)."""
    bag = SyntheticBag(tmp_path / "bag")
    bag.write(contract.PATH, 0.0, _path([(0, 0, 0), (20, 0, 0)]))
    bag.write(contract.GOAL, 0.0, _point_stamped((20, 0, 0)))
    for k, bad in enumerate([[], [(1, 1, 1)], [(0, 0, 0), (math.nan, 0, 0)],
                             [(0, 0, 0), (math.inf, 0, 0)], [(2, 2, 2), (2, 2, 2)]]):
        bag.write(contract.PATH, 0.1 + k, _path(bad))
    bag.write(contract.GOAL, 6.0, _point_stamped((math.nan, 0, 0)))
    for k in range(11):
        bag.write(contract.ODOM, 1000.0 + k, _odom(k * DT, (0.5 * k * DT, 0.1, 0.0)))
    bag.close()
    metrics = analyze(tmp_path / "bag", tmp_path / "out")
    assert metrics["path_deviation_integral"] == pytest.approx(0.1 * 10 * DT)
    from usm_guidance.analysis.reader import read_run
    assert read_run(tmp_path / "bag").goal.tolist() == [20, 0, 0]
    assert metrics["null_reasons"]["final_distance_to_goal"] == "no /robot_description"
    json.loads((tmp_path / "out" / "metrics.json").read_text())


def test_active_path_wins_over_what_was_sent(tmp_path):
    bag = SyntheticBag(tmp_path / "bag")
    bag.write(contract.PATH, 0.0, _path([(0, 5, 0), (20, 5, 0)]))           # sent, never accepted
    bag.write(contract.PATH_ACTIVE, 0.0, _path([(0, 0, 0), (20, 0, 0)]))    # what WLOS follows
    bag.write(contract.PATH_ACTIVE, 0.5, _path([]))                          # then: stop and hold
    bag.close()
    from usm_guidance.analysis.reader import read_run
    assert read_run(tmp_path / "bag").waypoints.tolist() == [[0, 0, 0], [20, 0, 0]]


def test_empty_bag_gives_null_metrics_with_reasons(tmp_path):
    SyntheticBag(tmp_path / "bag").close()
    metrics = analyze(tmp_path / "bag", tmp_path / "out")
    assert all(metrics[k] is None for k in ("path_deviation_integral", "sim_time"))
    assert metrics["null_reasons"]["path_deviation_integral"] == "no /usm/odom samples"
    assert metrics["null_reasons"]["wall_time"] == "no /clock"


def test_reasons_name_the_missing_input_or_an_unreached_state(tmp_path):
    straight_run(tmp_path / "bag", offset=0.5, duration=2.0)   # never inside the 0.1 m band
    metrics = analyze(tmp_path / "bag", tmp_path / "out")
    reasons = metrics["null_reasons"]
    assert reasons["convergence_time"] == "not reached in this run"
    assert reasons["thruster_actuation_integral"] == "no /usm/thrust samples"
    assert reasons["min_cap_distance"] == "no /robot_description"


@pytest.mark.integration
@pytest.mark.parametrize("make", ["folder", "garbage", "missing"])
def test_not_a_bag_is_refused_by_name(tmp_path, capsys, make):
    from usm_guidance.analysis.cli import analyze_main, compare_main
    target = tmp_path / "x"
    if make == "folder":
        target.mkdir()
        (target / "notes.txt").write_text("hello")
    elif make == "garbage":
        target = tmp_path / "x.mcap"
        target.write_bytes(bytes(range(256)) * 4)
    assert analyze_main([str(target), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert str(target) in err and ("not a readable rosbag2 bag" in err or "no such bag" in err)
    straight_run(tmp_path / "good")
    assert compare_main([str(tmp_path / "good"), str(target)]) == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.integration
def test_compare_refuses_a_run_that_failed_before_it_started(tmp_path, capsys):
    from usm_guidance.analysis.cli import compare_main
    straight_run(tmp_path / "good")
    failed = tmp_path / "failed"
    failed.mkdir()
    SyntheticBag(failed / "bag").close()           # the recorder ran, the simulator never did
    assert compare_main([str(tmp_path / "good"), str(failed)]) == 2
    assert "no /usm/odom samples" in capsys.readouterr().err


def test_saturation_reversals_and_total_variation():
    from usm_guidance.analysis.metrics import reversal_times, total_variation_rate
    t = np.arange(0.0, 3.0, 0.1)
    f = np.zeros((len(t), 2))
    f[5, 0], f[8, 0] = 38.0, -40.0          # +35 to -35 within 0.3 s: one reversal
    f[9, 0] = -36.0                         # still on the same side: no new one
    f[20, 0], f[27, 0] = 40.0, -40.0        # 0.7 s apart: too slow, not chatter
    f[12, 1], f[13, 1], f[14, 1] = -39.0, 39.0, -39.0     # two quick reversals
    assert reversal_times(t, f) == pytest.approx([0.8, 1.3, 1.4])
    assert total_variation_rate(t, f) == pytest.approx(np.abs(np.diff(f, axis=0)).sum() / 2.9)
    assert total_variation_rate(t[:1], f[:1]) is None
