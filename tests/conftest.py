"""Shared test fixtures: an isolated ROS domain per test, node subprocesses,
and a base for in-process probe nodes.

Every test that touches DDS takes ``ros_env``: a ROS_DOMAIN_ID of its own
(held with a file lock, so parallel pytest workers and parallel pytest runs
never share one), discovery on localhost only, and UDP transport (killed
processes then leave no stale shared-memory files behind).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

# MuJoCo's renderer without a display (tests/test_video.py): must be set before any test
# module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

from usm_msgs_py.ros_domain import claim_domain, isolated_environment

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent


@pytest.fixture
def ros_env(monkeypatch):
    """Environment for an isolated ROS graph; also applied to this process."""
    try:
        domain, lock = claim_domain(1, 100)
    except RuntimeError as exc:
        pytest.fail(str(exc))
    monkeypatch.delenv("ROS_LOCALHOST_ONLY", raising=False)
    env = isolated_environment(dict(os.environ), domain)
    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_BUILTIN_TRANSPORTS",
                "PYTHONUNBUFFERED"):
        monkeypatch.setenv(key, env[key])
    try:
        yield dict(os.environ)
    finally:
        lock.close()


class NodeProcesses:
    """Start console-script nodes as subprocesses; stop them all on teardown."""

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        self.env, self.log_dir = env, log_dir
        self.procs: list[subprocess.Popen] = []

    def start(self, executable: str, *args: str, log_name: str | None = None) -> subprocess.Popen:
        log = open(self.log_dir / f"{log_name or executable}.log", "w")
        proc = subprocess.Popen([str(VENV_BIN / executable), *args], env=self.env,
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(proc)
        return proc

    def stop(self, proc: subprocess.Popen, timeout: float = 10.0) -> int:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        return proc.returncode

    def stop_all(self) -> None:
        for proc in reversed(self.procs):
            self.stop(proc)


@pytest.fixture
def nodes(ros_env, tmp_path):
    """Start node executables in the test's ROS domain: ``nodes.start("usm_sim", ...)``."""
    manager = NodeProcesses(ros_env, tmp_path)
    try:
        yield manager
    finally:
        manager.stop_all()


class InProcessProbe:
    """An rclpy node of the test's own, in its own context and executor.

    Subclasses add the publishers and subscriptions of what they stand in for.
    """

    def __init__(self, name: str) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def spin_until(self, condition, timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while not condition() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        return condition()

    def until_answered(self, send, answered, timeout: float = 20.0, resend: float = 1.0) -> bool:
        """``send()`` the inputs of a tick, and again every ``resend`` s until ``answered()``,
        as the simulator re-sends t_0: an answer is lost while the node's publisher has not
        matched this node's subscription (DDS matches each side on its own), and a
        lockstep node answers a repeated stamp again, from its cache."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            send()
            if self.spin_until(answered, timeout=min(resend, deadline - time.monotonic())):
                return True
        return answered()

    def settle(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)
