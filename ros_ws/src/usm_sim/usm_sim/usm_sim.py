"""ROS 2 node ``usm_sim`` (executable ``usm_sim``): the MuJoCo simulator.

A thin adapter over :class:`usm_sim.simulation.Simulation`. The physics runs
in a stepping thread; the executor (``run_node``) serves the command
subscriptions meanwhile, so commands arrive while the stepper waits.

Publishes (names in ``usm_msgs_py.contract``): ``/robot_description`` (URDF,
latched), ``/usm/obstacles`` (MarkerArray, latched), and at every control
tick k, stamped t_k = k * control_period exactly: ``/clock``, then
``/usm/joint_states``, ``/usm/odom`` (pose in world, twist in base_link),
``/usm/thrust`` (applied thrust). ``/usm/status`` (DiagnosticArray) every
``status_period`` of simulated time and while waiting at start-up.
Subscribes ``/usm/thrust_cmd`` and ``/usm/joint_cmd`` (see
:mod:`usm_sim.commands` for what is rejected). A valid command stamped
earlier than the newest one taken on its topic is dropped as late (counted
in ``late_commands``): a duplicate answer to the re-published t_0 state must
not overwrite the t_1 command.

Time (docs/architecture.md, "Time: lockstep and real time"):

* ``lockstep``: after publishing the state t_k the node waits until a command
  stamped t_k has arrived on every command topic that has at least one
  publisher at that moment (re-checked while waiting, so a controller that
  exits does not stall it), for at most ``lockstep_timeout`` wall seconds;
  on a timeout it warns and steps with the last commands. Topics listed in
  ``expected_commands`` are waited for at t_0 without timeout, the t_0 state
  being re-published every 0.5 s wall, so that a run starts only when its
  controllers are up.
* ``realtime``: the node steps on the wall clock times ``real_time_factor``
  with the latest commands.
* ``paused`` (either mode, may be set while running): the node holds at the
  current tick and re-publishes its state every 0.5 s wall and once more on
  release, so nodes and recorders that join late still get it (and lockstep
  controllers answer it again). The runner starts the simulator paused and
  releases it once the recorder has recorded a message of every publisher of
  the graph. ``duration`` may also be set while running; the rest is read at
  start-up.

Safety: a command topic whose last valid command is older than
``watchdog_timeout`` (wall seconds in realtime, simulated seconds in
lockstep), or that has lost all its publishers, gets thrust zero
(thrust_cmd) or joints held (joint_cmd) until a new valid command arrives.
"""
from __future__ import annotations

import os
import threading
import time
from collections import deque
from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from usm_msgs_py import contract as c
from usm_msgs_py.convert import (
    joint_state_to_msg,
    obstacles_to_markers,
    odometry_to_msg,
    status_array,
    time_from_msg,
    time_to_msg,
)
from usm_msgs_py.node_tools import declare, run_node

from .commands import CommandError, CommandMerger
from .hydrodynamics import HydroParams
from .scenarios import open_scenario
from .simulation import NS, SimConfig, Simulation
from .urdf import to_urdf

COMMAND_TOPICS = (c.THRUST_CMD, c.JOINT_CMD)
STARTUP_REPUBLISH = 0.5      # s wall, period of the held state while waiting or paused
RUNTIME_PARAMETERS = ("duration", "paused")
WAIT_SLICE = 0.05            # s wall, how often publisher counts are re-checked while waiting


@dataclass
class _Input:
    """What the stepper knows about one command topic (guarded by the node's lock)."""
    stamps: deque = field(default_factory=lambda: deque(maxlen=32))
    last_stamp_ns: int | None = None
    last_wall: float | None = None
    fresh: bool = False           # a valid command arrived since the stepper last took one
    had_publishers: bool = False
    stale: bool = False           # watchdog has zeroed/held this input


class SimNode(Node):
    def __init__(self) -> None:
        super().__init__(c.SIM_NODE)
        scenario_name = declare(self, "scenario", "",
                                "scenario YAML path or shipped scenario name (required)")
        self.mode = declare(self, "mode", "lockstep", "time mode: lockstep or realtime")
        self.rtf_target = declare(self, "real_time_factor", 1.0,
                                  "realtime mode: simulated seconds per wall second", 0.01, 100.0)
        control_period = declare(self, "control_period", 0.05,
                                 "control tick, s of simulated time", 0.001, 1.0)
        physics_timestep = declare(self, "physics_timestep", 0.002,
                                   "MuJoCo timestep, s; must divide control_period", 0.0001, 0.005)
        self.lockstep_timeout = declare(self, "lockstep_timeout", 2.0,
                                        "lockstep: wall s to wait for commands before holding the "
                                        "last ones", 0.01, 600.0)
        self.watchdog_timeout = declare(self, "watchdog_timeout", 0.5,
                                        "command age (wall s realtime, simulated s lockstep) after "
                                        "which thrust is zeroed and joints held", 0.01, 600.0)
        expected = declare(self, "expected_commands", Parameter.Type.STRING_ARRAY,
                           "command topics to wait for (no timeout) before the first step")
        tau = declare(self, "thruster_time_constant", 0.0,
                      "first-order thruster lag, s (0 = none)", 0.0, 10.0)
        cob = declare(self, "cob_height", 0.01,
                      "centre of buoyancy above each link's centre of mass, m", -0.5, 0.5)
        drag = declare(self, "hydrodynamics", "",
                       "drag model: strip or ellipsoid ('' = the robot description's)")
        self.status_period = declare(self, "status_period", 0.5,
                                     "s of simulated time between /usm/status messages", 0.01, 60.0)
        self.duration = declare(self, "duration", 0.0,
                                "stop stepping at this simulated time, s (0 = never); may be "
                                "set while running, e.g. by the runner to freeze the run",
                                0.0, 1e6)
        self.paused = declare(self, "paused", False,
                              "hold at the current tick, re-publishing the state every 0.5 s "
                              "wall; may be set while running (the runner starts paused)")
        viewer = declare(self, "viewer", False, "open MuJoCo's passive viewer (needs DISPLAY)")

        try:
            if self.mode not in ("lockstep", "realtime"):
                raise ValueError(f"mode: must be 'lockstep' or 'realtime', got {self.mode!r}")
            self.expected = list(expected or [])
            for topic in self.expected:
                if topic not in COMMAND_TOPICS:
                    raise ValueError(f"expected_commands: {topic!r} is not a command topic "
                                     f"{list(COMMAND_TOPICS)}")
            if not scenario_name:
                raise ValueError("scenario: parameter required (a YAML path or a shipped name)")
            self.scenario = open_scenario(scenario_name)
            self.sim = Simulation(self.scenario, SimConfig(
                control_period=control_period, physics_timestep=physics_timestep,
                thruster_time_constant=tau, hydro=HydroParams(cob_height=cob, drag=drag)))
        except ValueError as error:       # ScenarioError and DescriptionError included
            self.get_logger().fatal(str(error))
            raise SystemExit(2) from None
        self._thrust_merge = CommandMerger(self.sim.thruster_names, c.THRUST_CMD)
        self._joint_merge = CommandMerger(self.sim.joint_names, c.JOINT_CMD)

        self._lock = threading.Condition()
        self._inputs = {topic: _Input() for topic in COMMAND_TOPICS}
        self._thrust = np.zeros(len(self.sim.thruster_names))
        self._q_ref = self.sim.joint_reference
        self._qd_ref = np.zeros_like(self._q_ref)
        self._stop = threading.Event()
        self.counters = {"lockstep_waits": 0, "lockstep_timeouts": 0, "watchdog_trips": 0,
                         "rejected_commands": 0, "late_commands": 0}
        self._waiting_for: list[str] = []
        self._status_ticks = max(1, int(round(self.status_period / control_period)))
        self._rtf_mark = (time.monotonic(), 0)
        self.rtf = 0.0
        self._error = ""

        self._pub_clock = self.create_publisher(Clock, c.CLOCK, c.STATE_QOS)
        self._pub_joints = self.create_publisher(JointState, c.JOINT_STATES, c.STATE_QOS)
        self._pub_odom = self.create_publisher(Odometry, c.ODOM, c.STATE_QOS)
        self._pub_thrust = self.create_publisher(JointState, c.THRUST, c.STATE_QOS)
        self._pub_status = self.create_publisher(DiagnosticArray, c.STATUS, c.STATUS_QOS)
        self._pub_description = self.create_publisher(String, c.ROBOT_DESCRIPTION, c.LATCHED_QOS)
        self._pub_obstacles = self.create_publisher(MarkerArray, c.OBSTACLES, c.LATCHED_QOS)
        self._pub_description.publish(String(data=to_urdf(self.sim.desc)))
        self._pub_obstacles.publish(obstacles_to_markers(self.scenario.obstacles))
        self.create_subscription(JointState, c.THRUST_CMD, self._on_thrust, c.COMMAND_QOS)
        self.create_subscription(JointState, c.JOINT_CMD, self._on_joints, c.COMMAND_QOS)

        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._viewer = self._open_viewer() if viewer else None
        self.get_logger().info(
            f"scenario {self.scenario.name!r} ({self.scenario.source}), mode {self.mode}, "
            f"drag model {self.sim.drag_model}, "
            f"control period {control_period} s, physics {physics_timestep} s, "
            f"expected commands {self.expected or 'none'}")
        self._thread = threading.Thread(target=self._run, name="usm_sim_stepper", daemon=True)
        self._thread.start()

    # -- commands (executor thread) ------------------------------------------------------
    def _reject(self, error: CommandError) -> None:
        with self._lock:
            self.counters["rejected_commands"] += 1
        self.get_logger().warning(f"command rejected: {error}", throttle_duration_sec=1.0)

    def _is_late(self, topic: str, stamp_ns: int) -> bool:
        """A command older than the newest one taken on this topic (e.g. a second
        answer to a re-published t_0 state) must not overwrite it (lock held)."""
        last = self._inputs[topic].last_stamp_ns
        if last is not None and stamp_ns < last:
            self.counters["late_commands"] += 1
            return True
        return False

    def _accept(self, topic: str, stamp_ns: int) -> None:
        """Record a valid command's stamp and wake the stepper (lock held)."""
        entry = self._inputs[topic]
        entry.stamps.append(stamp_ns)
        entry.last_stamp_ns = stamp_ns
        entry.last_wall = time.monotonic()
        entry.fresh = True
        self._lock.notify_all()

    def _on_thrust(self, msg: JointState) -> None:
        stamp = time_from_msg(msg.header.stamp)
        with self._lock:
            try:
                thrust = self._thrust_merge.thrust(self._thrust, msg.name, msg.effort)
            except CommandError as exc:
                error = exc
            else:
                if not self._is_late(c.THRUST_CMD, stamp):
                    self._thrust = thrust
                    self._accept(c.THRUST_CMD, stamp)
                return
        self._reject(error)

    def _on_joints(self, msg: JointState) -> None:
        stamp = time_from_msg(msg.header.stamp)
        with self._lock:
            try:
                q_ref, qd_ref = self._joint_merge.joints(
                    self._q_ref, self._qd_ref, msg.name, msg.position, msg.velocity)
            except CommandError as exc:
                error = exc
            else:
                if not self._is_late(c.JOINT_CMD, stamp):
                    self._q_ref, self._qd_ref = q_ref, qd_ref
                    self._accept(c.JOINT_CMD, stamp)
                return
        self._reject(error)

    # -- stepping thread ---------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._publish_state()
            self._startup_wait()
            pace = _Pacer(self.sim.config.control_period / self.rtf_target)
            while not self._stop.is_set():
                if self._finished():
                    self._publish_status(message="finished: duration reached")
                    self._stop.wait(STARTUP_REPUBLISH)
                    continue
                if self.paused:
                    self._hold_paused()
                    pace = _Pacer(self.sim.config.control_period / self.rtf_target)
                    continue
                counts = None
                if self.mode == "lockstep":
                    counts = self._wait_for_commands(self.sim.t_ns, self.lockstep_timeout)
                self._apply_commands(counts)
                # the passive viewer renders from its own thread: step under its lock
                with self._viewer.lock() if self._viewer is not None else nullcontext():
                    self.sim.step()
                if self.mode == "realtime":
                    pace.wait(self._stop)
                self._publish_state()
                if self._viewer is not None and self._viewer.is_running():
                    self._viewer.sync()
        except Exception as error:  # noqa: BLE001 - reported, node stays up for diagnosis
            if self._stop.is_set() or not self.context.ok():
                return                      # shutting down (SIGINT/SIGTERM): not an error
            self._error = f"{type(error).__name__}: {error}"
            self.get_logger().error(f"simulation stopped: {self._error}")
            self._publish_status(message=self._error, level=DiagnosticStatus.ERROR)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Only RUNTIME_PARAMETERS can change while running; the rest is read at start-up."""
        fixed = [p.name for p in params if p.name not in RUNTIME_PARAMETERS]
        if fixed:
            return SetParametersResult(successful=False,
                                       reason=f"{fixed} are read at start-up only")
        with self._lock:
            for p in params:
                if p.name == "duration":
                    self.duration = float(p.value)
                else:
                    self.paused = bool(p.value)
            self._lock.notify_all()
        return SetParametersResult(successful=True)

    def _finished(self) -> bool:
        return self.duration > 0.0 and self.sim.time >= self.duration - 1e-9

    def _startup_wait(self) -> None:
        """Hold at t_0 until every expected topic sent a command stamped t_0."""
        if not self.expected:
            return
        t0 = self.sim.t_ns
        republish = time.monotonic() + STARTUP_REPUBLISH
        while not self._stop.is_set():
            with self._lock:
                missing = [t for t in self.expected if t0 not in self._inputs[t].stamps]
                self._waiting_for = missing
                if not missing:
                    return
                # woken by any command; re-publish only every STARTUP_REPUBLISH s
                self._lock.wait(max(0.0, republish - time.monotonic()))
                missing = [t for t in self.expected if t0 not in self._inputs[t].stamps]
            if missing and time.monotonic() >= republish:
                republish = time.monotonic() + STARTUP_REPUBLISH
                self._publish_state(f"waiting for {missing}")

    def _hold_paused(self) -> None:
        """Re-publish the held state every STARTUP_REPUBLISH s wall until released, and
        once more on release: what joined during the pause (a recorder's subscription,
        say) then has it, and lockstep controllers answer it again from their cache
        before they answer the next tick."""
        while True:
            with self._lock:
                self._lock.wait_for(lambda: not self.paused or self._stop.is_set(),
                                    timeout=STARTUP_REPUBLISH)
                paused = self.paused
            if self._stop.is_set():
                return
            self._publish_state("paused" if paused else "released")
            if not paused:
                return

    def _publisher_counts(self) -> dict[str, int]:
        """Publishers of each command topic (a graph query: asked at most once per
        WAIT_SLICE while waiting, and once per tick otherwise)."""
        return {topic: self.count_publishers(topic) for topic in COMMAND_TOPICS}

    def _wait_for_commands(self, t_ns: int, timeout: float) -> dict[str, int]:
        """Lockstep: wait for commands stamped t_ns on command topics with publishers;
        returns the publisher counts last seen."""
        start = time.monotonic()
        deadline = start + timeout
        counts, counted = self._publisher_counts(), start
        waited = False
        while not self._stop.is_set():
            now = time.monotonic()
            if now - counted >= WAIT_SLICE:
                counts, counted = self._publisher_counts(), now
            live = [t for t in COMMAND_TOPICS if counts[t] > 0]
            with self._lock:
                for topic in live:
                    self._inputs[topic].had_publishers = True
                missing = [t for t in live if t_ns not in self._inputs[t].stamps]
                self._waiting_for = missing
                if not missing:
                    break
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    self.counters["lockstep_timeouts"] += 1
                    self.get_logger().warning(
                        f"lockstep: no command stamped {t_ns / NS:.3f} s on {missing} within "
                        f"{timeout} s; holding the last command", throttle_duration_sec=1.0)
                    break
                waited = True
                self._lock.wait(min(remaining, WAIT_SLICE))
        if waited:
            self.counters["lockstep_waits"] += 1
        return counts

    def _apply_commands(self, publishers: dict[str, int] | None = None) -> None:
        """Hand the latest valid commands to the simulation; watchdog and lost publishers
        (``publishers``: this tick's counts if known, else asked now)."""
        now, t_ns = time.monotonic(), self.sim.t_ns
        if publishers is None:
            publishers = self._publisher_counts()
        with self._lock:
            thrust, q_ref, qd_ref = self._thrust.copy(), self._q_ref.copy(), self._qd_ref.copy()
            stale = {}
            for topic, entry in self._inputs.items():
                entry.had_publishers |= publishers[topic] > 0
                lost = entry.had_publishers and publishers[topic] == 0
                if entry.last_stamp_ns is None:
                    stale[topic] = False        # never commanded: initial state (zero / held)
                    continue
                if self.mode == "realtime":
                    age = now - entry.last_wall
                else:
                    age = (t_ns - entry.last_stamp_ns) / NS
                is_stale = (age > self.watchdog_timeout or lost) and not entry.fresh
                if is_stale and not entry.stale:
                    self.counters["watchdog_trips"] += 1
                    why = "lost its publishers" if lost else f"silent for {age:.2f} s"
                    action = "thrust zeroed" if topic == c.THRUST_CMD else "joints held"
                    self.get_logger().warning(f"watchdog: {topic} {why}; {action}")
                    # forget the stale command, so a later partial command is merged
                    # into zero thrust / the held joints, not into the old values
                    if topic == c.THRUST_CMD:
                        self._thrust[:] = 0.0
                    else:
                        self._q_ref, self._qd_ref = self.sim.joint_reference, np.zeros_like(self._qd_ref)
                entry.stale = is_stale
                stale[topic] = is_stale
            fresh_joints = self._inputs[c.JOINT_CMD].fresh
            for entry in self._inputs.values():
                entry.fresh = False
        self.sim.set_thrust(np.zeros_like(thrust) if stale[c.THRUST_CMD] else thrust)
        if stale[c.JOINT_CMD]:
            self.sim.hold_joints()
        elif fresh_joints:
            self.sim.set_joint_reference(q_ref, qd_ref)

    # -- publishing --------------------------------------------------------------------
    def _publish_state(self, message: str | None = None) -> None:
        """Clock, joint states, odometry and thrust of the current tick; the status too
        every ``status_period`` or when there is a ``message``."""
        s = self.sim.state()
        self._pub_clock.publish(Clock(clock=time_to_msg(s.t_ns)))
        self._pub_joints.publish(joint_state_to_msg(s.t_ns, self.sim.joint_names, s.q, s.qdot))
        self._pub_odom.publish(odometry_to_msg(s.t_ns, s.position, s.quat_xyzw, s.twist))
        self._pub_thrust.publish(joint_state_to_msg(s.t_ns, self.sim.thruster_names,
                                                    effort=s.thrust))
        if message is not None or self.sim.tick % self._status_ticks == 0:
            self._publish_status(message or "")

    def _publish_status(self, message: str = "", level: int | None = None) -> None:
        wall, tick = time.monotonic(), self.sim.tick
        mark_wall, mark_tick = self._rtf_mark
        if tick > mark_tick and wall > mark_wall:
            self.rtf = (tick - mark_tick) * self.sim.config.control_period / (wall - mark_wall)
            self._rtf_mark = (wall, tick)
        state = self.sim.state()
        contacts = state.contacts
        with self._lock:
            counters = dict(self.counters)
            waiting = list(self._waiting_for)
        values = {
            "sim_time": f"{self.sim.time:.6f}", "real_time_factor": f"{self.rtf:.3f}",
            "mode": self.mode, "ticks": str(tick), "steps": str(self.sim.physics_steps),
            "contacts": str(contacts), "contacts_max": str(self.sim.max_contacts),
            "self_contacts": str(state.self_contacts),
            "contact_time": f"{self.sim.contact_time:.3f}",
            "waiting_for": ",".join(waiting), "scenario": self.scenario.name,
            "finished": str(self._finished()).lower(), "paused": str(self.paused).lower(),
            **{k: str(v) for k, v in counters.items()}}
        if level is None:
            level = DiagnosticStatus.WARN if contacts else DiagnosticStatus.OK
        self._pub_status.publish(status_array(c.SIM_NODE, self.sim.t_ns, values,
                                              message or self.mode, level, hardware_id="mujoco"))

    # -- viewer and shutdown --------------------------------------------------------------
    def _open_viewer(self):
        if not os.environ.get("DISPLAY"):
            self.get_logger().warning("viewer requested but no DISPLAY; running headless")
            return None
        import mujoco
        import mujoco.viewer
        viewer = mujoco.viewer.launch_passive(self.sim.model, self.sim.data,
                                              show_left_ui=False, show_right_ui=False)
        with viewer.lock():                  # a camera that follows the base link
            viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            viewer.cam.trackbodyid = int(self.sim.world.link_body_ids[self.sim.desc.base_link])
            viewer.cam.distance, viewer.cam.elevation, viewer.cam.azimuth = 4.0, -25.0, 210.0
        return viewer

    def on_shutdown(self) -> None:
        self._stop.set()
        with self._lock:
            self._lock.notify_all()
        self._thread.join(timeout=5.0)
        if self._viewer is not None:
            self._viewer.close()


class _Pacer:
    """Realtime mode: sleep so that each tick takes ``period`` wall seconds on average;
    after falling more than a second behind it resynchronises instead of racing."""

    def __init__(self, period: float) -> None:
        self.period = period
        self._next = time.monotonic() + period

    def wait(self, stop: threading.Event) -> None:
        delay = self._next - time.monotonic()
        if delay > 0.0:
            stop.wait(delay)
        elif delay < -1.0:
            self._next = time.monotonic()
        self._next += self.period


def main() -> int:
    return run_node(SimNode)
