"""scripts/run_scenario.sh: parameters, missing nodes, and no process left behind
after SIGINT or a node crash (with the real simulator and controllers)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import InProcessProbe
from usm_bringup import run_scenario
from usm_bringup.graph import NodeSpec
from usm_bringup.run_scenario import recorded_counts
from usm_sim.scenarios import scenarios_dir

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts" / "run_scenario.sh"

pytestmark = pytest.mark.timeout(240)


def short_scenario(tmp_path: Path, name: str = "straight_line", duration: float = 2.0) -> Path:
    data = yaml.safe_load((scenarios_dir() / f"{name}.yaml").read_text())
    data["duration"] = duration
    data.pop("stop", None)
    path = tmp_path / f"{name}_short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def processes_mentioning(text: str) -> list[str]:
    """Command lines of live processes that mention ``text`` (the run's folder)."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = next((line for line in (proc / "status").read_text().splitlines()
                          if line.startswith("State:")), "")
        except OSError:
            continue
        if text in cmdline and "zombie" not in state:
            found.append(f"{proc.name}: {cmdline}")
    return found


def start_runner(env, scenario: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([str(SCRIPT), str(scenario), "--out", str(out), *extra], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def test_bad_scenario_and_missing_node_fail_clearly(tmp_path, capsys, monkeypatch):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nmode: path_following\nduration: -1\n")
    assert run_scenario.main([str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "duration: must be > 0" in capsys.readouterr().err
    # a mode whose node module does not exist (yet) names it and starts nothing
    spec = run_scenario.NODES["ca_planner"]
    monkeypatch.setitem(run_scenario.NODES, "ca_planner",
                        NodeSpec(spec.name, "usm_not_written_yet", spec.node_class,
                                 spec.publishes, spec.ready_topic))
    assert run_scenario.main(["single_obstacle_head_only", "--out", str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err
    assert "ca_planner (usm_not_written_yet.ca_planner)" in err and "do not exist yet" in err
    assert not (tmp_path / "o2").exists()


def test_sigint_stops_every_node(ros_env, tmp_path):
    out = tmp_path / "run"
    runner = start_runner(ros_env, short_scenario(tmp_path, duration=600.0), out)
    try:
        wait_for(lambda: (out / "usm_sim.log").exists() and len(processes_mentioning(str(out))) >= 6,
                 90, "the graph to start")
        assert (out / "params" / "usm_sim.yaml").exists()
        time.sleep(2.0)
        runner.send_signal(signal.SIGINT)
        output, _ = runner.communicate(timeout=90)
    finally:
        if runner.poll() is None:
            runner.kill()
    assert runner.returncode == 130, output
    assert "SIGINT received" in output
    assert processes_mentioning(str(out)) == []
    # the recorder was stopped cleanly: its bag is finalised
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] > 0


def test_node_crash_stops_the_run_and_names_the_node(ros_env, tmp_path):
    out = tmp_path / "run"
    runner = start_runner(ros_env, short_scenario(tmp_path, duration=600.0), out)
    try:
        def victim() -> int | None:
            for line in processes_mentioning(str(out / "params" / "dynamic_controller.yaml")):
                return int(line.split(":")[0])
            return None
        wait_for(lambda: victim() is not None and (out / "usm_sim.log").exists(), 90,
                 "the dynamic controller to start")
        time.sleep(1.0)
        os.kill(victim(), signal.SIGKILL)
        output, _ = runner.communicate(timeout=90)
    finally:
        if runner.poll() is None:
            runner.kill()
    assert runner.returncode == 1, output
    assert "node dynamic_controller exited early" in output
    assert str(out / "dynamic_controller.log") in output
    assert processes_mentioning(str(out)) == []


def test_full_path_following_run_completes_and_is_analysed(ros_env, tmp_path):
    out = tmp_path / "run"
    runner = start_runner(ros_env, short_scenario(tmp_path, duration=2.0), out)
    output, _ = runner.communicate(timeout=200)
    assert runner.returncode == 0, output
    assert "duration 2 s reached" in output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["sim_time"] >= 2.0 - 0.06
    assert metrics["path_deviation_integral"] is not None
    assert metrics["thruster_actuation_integral"] is not None
    assert (out / "plots" / "trajectory.png").exists()
    assert processes_mentioning(str(out)) == []
    _check_recorded_tf(out / "bag")


def _check_recorded_tf(bag: Path) -> None:
    """The recorder wrote /tf: one transform per frame per state, whose composed head tip
    matches the kinematics of the recorded state with that stamp (issue 14)."""
    from test_tf_bag import end_effector_from_tf

    from usm_guidance.analysis.reader import read_run
    from usm_motion_control.kinematics import UsmKinematics
    from usm_msgs_py.bag import read_bag
    run = read_run(bag)
    kin = UsmKinematics(run.urdf)
    tfs = [m.msg for m in read_bag(bag, {"/tf"})]
    stamps = {t.transforms[0].header.stamp.sec * 10**9 + t.transforms[0].header.stamp.nanosec
              for t in tfs}
    assert len(stamps) == len(run.odom_t)                 # every state has its /tf
    assert all(len(t.transforms) == len(kin.frame_names) for t in tfs)
    last = tfs[-1]
    k = int(np.argmin(np.abs(run.odom_t - (last.transforms[0].header.stamp.sec
                                           + last.transforms[0].header.stamp.nanosec * 1e-9))))
    joints = dict(zip(run.joints.names, run.joints.values[np.searchsorted(run.joints.t, run.odom_t[k])]))
    kin.update(run.base_position[k], run.base_quat[k], [joints[n] for n in kin.joint_names])
    R, p = end_effector_from_tf(last)
    np.testing.assert_allclose(p, kin.position("end_effector"), atol=1e-9)
    assert len([m for m in read_bag(bag, {"/usm/thrust_markers"})]) > 0


def short_ca_scenario(tmp_path: Path) -> Path:
    data = yaml.safe_load((scenarios_dir() / "single_obstacle_head_only.yaml").read_text())
    data["goal"] = [3.0, 0.0, -5.0]           # the head tip starts at x = 1.5 m
    data["duration"] = 60.0
    scenario = tmp_path / "ca_short.yaml"
    scenario.write_text(yaml.safe_dump(data))
    return scenario


def test_collision_avoidance_run_stops_at_the_goal_tolerance(ros_env, tmp_path):
    scenario = short_ca_scenario(tmp_path)
    out = tmp_path / "run"
    runner = start_runner(ros_env, scenario, out)
    output, _ = runner.communicate(timeout=200)
    assert runner.returncode == 0, output
    assert "end-effector within 0.2 m of the goal" in output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["final_distance_to_goal"] <= 0.2
    assert metrics["time_to_goal"] is not None and metrics["time_to_goal"] < 60.0
    assert set(metrics["min_cap_distance"]) == {"cap_head", "cap_base", "cap_tail"}
    assert metrics["min_body_distance"] > 0.0 and metrics["contacts"] == 0
    assert (out / "plots" / "cap_distances.png").exists()
    assert processes_mentioning(str(out)) == []



def test_two_lockstep_runs_give_identical_metrics(ros_env, tmp_path):
    """The simulator makes a wall-clock-dependent number of ticks before it is frozen;
    the analysis stops at the tick that met the condition, so the metrics agree exactly."""
    scenario = short_ca_scenario(tmp_path)
    runs = []
    for name in ("a", "b"):
        runner = start_runner(ros_env, scenario, tmp_path / name)
        output, _ = runner.communicate(timeout=200)
        assert runner.returncode == 0, output
        metrics = json.loads((tmp_path / name / "metrics.json").read_text())
        for wall_clock_key in ("bag", "wall_time", "real_time_factor"):
            metrics.pop(wall_clock_key)
        runs.append(metrics)
    assert runs[0]["analysed_until"] is not None
    assert runs[0]["sim_time"] == pytest.approx(runs[0]["analysed_until"], abs=1e-9)
    assert runs[0] == runs[1]


def _metrics_without_wall_clock(out: Path) -> dict:
    metrics = json.loads((out / "metrics.json").read_text())
    for wall_clock_key in ("bag", "wall_time", "real_time_factor"):
        metrics.pop(wall_clock_key)
    return metrics


def test_composed_and_separate_processes_give_identical_metrics(ros_env, tmp_path):
    """--composed runs every node in one process (usm_composed); the lockstep run
    and its metrics are the same as with one process per node."""
    scenario = short_scenario(tmp_path, name="waypoint_navigation", duration=4.0)
    runs = {}
    for mode, extra in (("separate", ()), ("composed", ("--composed",))):
        runner = start_runner(ros_env, scenario, tmp_path / mode, *extra)
        output, _ = runner.communicate(timeout=200)
        assert runner.returncode == 0, output
        runs[mode] = _metrics_without_wall_clock(tmp_path / mode)
        assert processes_mentioning(str(tmp_path / mode)) == []
    assert (tmp_path / "composed" / "usm_composed.log").exists()
    assert not (tmp_path / "composed" / "usm_sim.log").exists()
    assert runs["separate"]["thruster_actuation_integral"] > 0.0
    assert runs["separate"] == runs["composed"]


# -- send_path / send_goal ------------------------------------------------------------------
def test_parse_waypoints_inline_and_file(tmp_path):
    from usm_guidance.send_cli import parse_waypoints
    from usm_msgs_py.scenario import ScenarioError
    wp, speed = parse_waypoints(["0,0,-5", "10,0,-5", "10,10,-5"])
    assert wp.tolist() == [[0, 0, -5], [10, 0, -5], [10, 10, -5]] and speed is None
    f = tmp_path / "p.yaml"
    f.write_text("waypoints: [[0, 0, 0], [1, 2, 3]]\nspeed: 0.3\n")
    wp, speed = parse_waypoints([str(f)])
    assert wp.tolist() == [[0, 0, 0], [1, 2, 3]] and speed == 0.3
    for bad in (["1,2"], ["0,0,0"], ["a,b,c", "1,1,1"], ["0,0,0", "0,0,0"]):
        with pytest.raises(ScenarioError):
            parse_waypoints(bad)


def _script(name: str, *args: str, env) -> subprocess.CompletedProcess:
    return subprocess.run([str(REPO / "scripts" / name), *args], env=env, capture_output=True,
                          text=True, timeout=60)


def test_send_path_and_goal_reach_a_subscriber_and_set_the_speed(ros_env, nodes):
    from geometry_msgs.msg import PointStamped
    from nav_msgs.msg import Path as PathMsg
    from rcl_interfaces.srv import GetParameters

    from usm_msgs_py import contract

    probe = InProcessProbe("send_listener")
    node, executor = probe.node, probe.executor
    got = {"path": [], "goal": [], "active": []}
    node.create_subscription(PathMsg, contract.PATH, got["path"].append, contract.LATCHED_QOS)
    node.create_subscription(PointStamped, contract.GOAL, got["goal"].append, contract.LATCHED_QOS)
    node.create_subscription(PathMsg, contract.PATH_ACTIVE, got["active"].append,
                             contract.LATCHED_QOS)
    nodes.start("wlos_guidance", "--ros-args", "-p", "use_sim_time:=true")
    try:
        # two subscribers: WLOS and this test's listener
        result = _script("send_path.sh", "0,0,-5", "10,0,-5", "10,10,-5", "--speed", "0.3",
                         "--subscribers", "2", env=ros_env)
        assert result.returncode == 0, result.stdout + result.stderr
        assert ("sent 3 waypoints [0.0, 0.0, -5.0] ... [10.0, 10.0, -5.0] on /usm/path "
                "to 2 subscribers") in result.stdout
        assert "surge_speed 0.3 m/s: set" in result.stdout
        result = _script("send_goal.sh", "6", "0.5", "-5", env=ros_env)
        assert result.returncode == 0, result.stdout + result.stderr
        assert "sent [6.0, 0.5, -5.0] on /usm/goal to 1 subscriber" in result.stdout
        deadline = time.monotonic() + 20
        while (not got["path"] or not got["goal"] or not got["active"]) \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        for msg in (got["path"][-1], got["active"][-1]):     # sent, and accepted by WLOS
            assert [(p.pose.position.x, p.pose.position.y) for p in msg.poses] == \
                [(0, 0), (10, 0), (10, 10)]
        assert (got["goal"][-1].point.x, got["goal"][-1].point.z) == (6.0, -5.0)
        client = node.create_client(GetParameters, "/wlos_guidance/get_parameters")
        assert client.wait_for_service(timeout_sec=20)
        future = client.call_async(GetParameters.Request(names=["surge_speed"]))
        executor.spin_until_future_complete(future, timeout_sec=20)
        assert future.result().values[0].double_value == 0.3
    finally:
        probe.close()


def test_send_goal_without_subscriber_times_out(ros_env):
    result = _script("send_goal.sh", "1", "2", "3", "--timeout", "1", env=ros_env)
    assert result.returncode == 1
    assert "to 0 subscribers; 1 wanted within 1 s" in result.stdout


def test_send_path_stop_sends_an_empty_path_and_needs_waypoints_or_stop(ros_env, nodes):
    from nav_msgs.msg import Path as PathMsg

    from usm_guidance.send_cli import send_path_main
    from usm_msgs_py import contract
    assert send_path_main([]) == 2                              # neither waypoints nor --stop
    assert send_path_main(["--stop", "0,0,0", "1,0,0"]) == 2    # both
    probe = InProcessProbe("stop_probe")
    node, executor = probe.node, probe.executor
    got = []
    node.create_subscription(PathMsg, contract.PATH, got.append, contract.LATCHED_QOS)
    sender = subprocess.Popen([str(REPO / "scripts" / "send_path.sh"), "--stop"], env=ros_env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60.0
        while not got and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        output, _ = sender.communicate(timeout=60)
    finally:
        probe.close()
    assert sender.returncode == 0, output
    assert got and len(got[0].poses) == 0
    assert "sent an empty path (stop and hold) on /usm/path to 1 subscriber" in output


def test_bag_holds_the_path_in_effect_after_the_sender_left(ros_env, nodes, tmp_path):
    """A sender's transient-local sample leaves with it; the recorder still records the
    path WLOS accepted, on /usm/path_active, and the analysis reads that one."""
    from usm_guidance.analysis.reader import read_run
    from usm_msgs_py.bag import read_bag
    nodes.start("wlos_guidance", "--ros-args", "-p", "use_sim_time:=true")
    result = _script("send_path.sh", "0,0,-5", "10,0,-5", env=ros_env)
    assert result.returncode == 0, result.stdout + result.stderr
    bag = tmp_path / "bag"
    rec = nodes.start("usm_recorder", "--ros-args", "-p", f"output:={bag}",
                      "-p", "discovery_period:=0.1")
    bad = _script("send_path.sh", "0,0,-5", "0,0,-5", env=ros_env)   # refused by the sender
    assert bad.returncode == 2 and "repeats the previous waypoint" in bad.stderr
    deadline = time.monotonic() + 30
    while recorded_counts(bag) is None or \
            not recorded_counts(bag).get("/usm/path_active"):
        assert time.monotonic() < deadline, "the recorder recorded no /usm/path_active"
        time.sleep(0.2)
    assert nodes.stop(rec) == 0
    active = [m for m in read_bag(bag, {"/usm/path_active"})]
    assert len(active) == 1 and len(active[0].msg.poses) == 2
    assert read_run(bag).waypoints.tolist() == [[0, 0, -5], [10, 0, -5]]
