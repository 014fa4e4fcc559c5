"""usm_bringup.live_graph (scripts/graph.sh): the live graph fails safe and stops on Ctrl-C.

Real processes: the realtime simulator and every path-following controller.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

from conftest import REPO, VENV_BIN, InProcessProbe

pytestmark = pytest.mark.integration

ZERO_THRUST_BOUND = 0.5      # s from the last thrust command to zero applied thrust (issue 16)


class ThrustProbe(InProcessProbe):
    """Sends a path; notes the wall time of every thrust command and applied thrust."""

    def __init__(self) -> None:
        super().__init__("live_graph_probe")
        from nav_msgs.msg import Path as PathMsg
        from sensor_msgs.msg import JointState

        from usm_msgs_py import contract, convert
        self.commands: list[float] = []
        self.thrust: list[tuple[float, float]] = []          # (wall time, max |thrust|)
        self.node.create_subscription(JointState, contract.THRUST_CMD,
                                      lambda _: self.commands.append(time.monotonic()),
                                      contract.COMMAND_QOS)
        self.node.create_subscription(
            JointState, contract.THRUST,
            lambda m: self.thrust.append((time.monotonic(), float(np.max(np.abs(m.effort))))),
            contract.STATE_QOS)
        self.path_pub = self.node.create_publisher(PathMsg, contract.PATH, contract.LATCHED_QOS)
        self.path_pub.publish(convert.path_to_msg(0, np.array([[0, 0, -5], [10, 0, -5.0]])))

    def thrusting_since(self, t: float) -> bool:
        return any(when > t and value > 1e-3 for when, value in self.thrust)


class Graph:
    """``usm_graph`` as a subprocess; its output lines collected by a thread."""

    def __init__(self, env: dict[str, str], *args: str) -> None:
        self.proc = subprocess.Popen([str(VENV_BIN / "usm_graph"), *args], env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)
        self.lines: list[str] = []
        threading.Thread(target=lambda: self.lines.extend(self.proc.stdout), daemon=True).start()

    def pid_of(self, node: str, started: str = "started") -> int | None:
        for line in reversed(self.lines):
            m = re.match(rf"graph: {started} {node} \(pid (\d+)\)", line)
            if m:
                return int(m.group(1))
        return None

    def stop(self) -> float:
        """SIGINT; wall time until it exited."""
        start = time.monotonic()
        os.killpg(self.proc.pid, signal.SIGINT)
        self.proc.wait(timeout=30)
        return time.monotonic() - start


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_killed_allocation_zeroes_the_thrust_and_a_respawned_one_resumes(ros_env, tmp_path):
    graph = Graph(ros_env, "path_following", "--respawn", "--logs", str(tmp_path / "logs"))
    probe = ThrustProbe()
    try:
        assert probe.spin_until(lambda: probe.thrusting_since(0.0) and len(probe.commands) > 10,
                                timeout=90), graph.lines
        probe.settle(1.0)
        allocation = graph.pid_of("thrust_allocation")
        os.kill(allocation, signal.SIGKILL)
        killed = time.monotonic()
        assert probe.spin_until(lambda: any(t > killed and v == 0.0 for t, v in probe.thrust),
                                timeout=10)
        last_command = max(t for t in probe.commands if t <= killed + 0.1)
        zero = min(t for t, v in probe.thrust if t > killed and v == 0.0)
        print(f"zero thrust {zero - last_command:.3f} s after the last thrust command")
        assert zero - last_command <= ZERO_THRUST_BOUND
        # the graph says so, restarts the node, and the new one takes control again
        assert probe.spin_until(lambda: graph.pid_of("thrust_allocation", "restarted"), 30)
        assert any("thrust_allocation exited with code -9" in line for line in graph.lines)
        assert probe.spin_until(lambda: probe.thrusting_since(zero), timeout=60), graph.lines
        pids = [graph.pid_of(n) for n in ("usm_sim", "wlos_guidance", "dynamic_controller")]
        assert all(_alive(pid) for pid in pids)          # nothing else was torn down
    finally:
        probe.close()
        elapsed = graph.stop()
    assert graph.proc.returncode == 0, graph.lines
    assert elapsed < 5.0
    assert not any(_alive(pid) for pid in pids + [graph.pid_of("thrust_allocation", "restarted")])


def test_rejected_paths_mid_run_leave_the_bag_and_metrics_whole(ros_env, tmp_path):
    """A recorded live run during which a 1-pose, a NaN, an inf and a repeated path were
    published (and rejected by WLOS); Ctrl-C; the analysis uses the accepted path."""
    import json

    from usm_guidance.analysis.cli import analyze
    from usm_msgs_py import convert
    bag = tmp_path / "bag"
    graph = Graph(ros_env, "path_following", "--record", str(bag), "--logs", str(tmp_path / "l"))
    probe = ThrustProbe()
    try:
        assert probe.spin_until(lambda: probe.thrusting_since(0.0), timeout=90), graph.lines
        watched = subprocess.run([str(REPO / "scripts" / "status.sh"), "wlos_guidance", "--count",
                                  "2", "--timeout", "30"], env=ros_env, capture_output=True,
                                 text=True, timeout=60)
        assert watched.returncode == 0, watched.stderr
        lines = watched.stdout.splitlines()
        assert len(lines) == 2 and all(" wlos_guidance " in line for line in lines)
        assert "active_segment=0" in lines[0]
        for bad in ([[1, 1, -5]], [[0, 0, -5], [np.nan, 0, -5]], [[0, 0, -5], [np.inf, 0, -5]],
                    [[2, 2, -5], [2, 2, -5]]):
            probe.path_pub.publish(convert.path_to_msg(0, np.array(bad, dtype=float)))
            probe.settle(0.5)
        probe.settle(1.0)
    finally:
        probe.close()
        graph.stop()
    assert graph.proc.returncode == 0, graph.lines
    wlos_log = (tmp_path / "l" / "wlos_guidance.log").read_text()
    assert wlos_log.count("rejected path") == 4
    metrics = analyze(bag, tmp_path / "out")
    assert metrics["path_deviation_integral"] is not None and metrics["sim_time"] > 0.0
    json.loads((tmp_path / "out" / "metrics.json").read_text())      # strict JSON


def test_bad_arguments_are_refused_before_anything_starts(ros_env, tmp_path):
    for args, message in [(["sideways"], "invalid choice"),
                          (["path_following", "--scenario", "nosuch"], "not a shipped scenario"),
                          (["path_following", "--set", "nosuch.x=1"], "unknown node")]:
        done = subprocess.run([str(VENV_BIN / "usm_graph"), *args], env=ros_env,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and message in done.stderr, done.stderr
        assert "Traceback" not in done.stderr
    existing = tmp_path / "bag"
    existing.mkdir()
    done = subprocess.run([str(VENV_BIN / "usm_graph"), "path_following", "--record",
                           str(existing)], env=ros_env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "exists already" in done.stderr
