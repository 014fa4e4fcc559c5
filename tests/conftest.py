"""Shared test fixtures: an isolated ROS domain per test, node subprocesses,
and a base for in-process probe nodes.

Lanes: a test that starts a process or a DDS participant is ``integration``
(every test taking ``ros_env`` or ``nodes`` is marked so here); the others are
the fast lane (``scripts/test.sh --fast``), where starting a process or
``rclpy.init`` fails the test and says to mark it.

Every test that touches DDS takes ``ros_env``: a ROS_DOMAIN_ID of its own
(held with a file lock, so parallel pytest workers and parallel pytest runs
never share one), discovery on localhost only, and UDP transport (killed
processes then leave no stale shared-memory files behind).
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

# MuJoCo's renderer without a display (tests/test_video.py): must be set before any test
# module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

from usm_bringup.processes import Processes
from usm_msgs_py.ros_domain import claim_domain, isolated_environment

REPO = Path(__file__).resolve().parents[1]
# scripts/test.sh --fast: the property tests run a fifth of their examples
FAST_LANE = os.environ.get("USM_TEST_LANE") == "fast"


def examples(n: int) -> int:
    """Hypothesis examples of a property test: ``n``, a fifth of it in the fast lane."""
    return max(20, n // 5) if FAST_LANE else n

_DDS_FIXTURES = {"ros_env", "nodes"}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if _DDS_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.integration)


@pytest.fixture(autouse=True)
def _fast_lane_starts_nothing(request, monkeypatch):
    """Outside ``integration``: no process, no DDS participant."""
    if request.node.get_closest_marker("integration") is not None:
        return
    import rclpy

    def refuse(*_args, **_kwargs):
        raise AssertionError(f"{request.node.nodeid} starts a process or a DDS participant: "
                             f"mark it @pytest.mark.integration")
    monkeypatch.setattr(subprocess.Popen, "__init__", refuse)
    monkeypatch.setattr(rclpy, "init", refuse)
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


@pytest.fixture(scope="session")
def desc():
    """The shipped robot description (usm_sim/robots/usm.yaml)."""
    from usm_sim.description import load_description
    return load_description()


@pytest.fixture(scope="session")
def urdf(desc) -> str:
    """Its URDF, as the simulator publishes it on /robot_description."""
    from usm_sim.urdf import to_urdf
    return to_urdf(desc)


@pytest.fixture
def kin(urdf):
    """A fresh UsmKinematics of the robot for each test (``update`` changes its state)."""
    from usm_motion_control.kinematics import UsmKinematics
    return UsmKinematics(urdf)


@pytest.fixture
def nodes(ros_env, tmp_path):
    """Start node executables in the test's ROS domain: ``nodes.start("usm_sim", ...)``
    gives the :class:`usm_bringup.processes.Child`; every one is stopped on teardown."""
    manager = Processes(ros_env, tmp_path)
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
