"""``usm_run_scenario``: run one scenario end to end, record it, analyse it.

    usm_run_scenario SCENARIO --out DIR [--set NODE.PARAM=VALUE ...] [--realtime] [--composed]

SCENARIO is a YAML file or the name of a shipped scenario. What happens
(the LOCKSTEP PROTOCOL of the architecture notes):

1. The scenario is validated; one parameter file per node is written to
   ``DIR/params/<node>.yaml`` (``{node: {ros__parameters: ...}}``) from the
   scenario's ``params`` merged with the ``--set`` overrides (values are
   parsed as YAML scalars: ``--set wlos_guidance.look_ahead=2.5``).
2. The runner's own node publishes the path (``/usm/path``) or the goal
   (``/usm/goal``) latched, so every node that starts later receives it.
3. It starts, each as its own process in its own session with its log in
   ``DIR/<node>.log``: the recorder (bag in ``DIR/bag``); the simulator,
   paused, with ``expected_commands = [/usm/thrust_cmd, /usm/joint_cmd]`` (it
   re-publishes the t_0 state every 0.5 s and does not step); then the
   controllers of the scenario's mode, downstream first (thrust allocation,
   dynamic controller, ...), each after the previous one's output publisher
   is on the graph. A path-following scenario with obstacles adds the CA
   planner as the whole-body filter between the guidance and the dynamic
   controller (:func:`graph_of`: the WLOS and configuration nodes' commands
   are remapped to ``/usm/nominal/...``). When the recorder's
   status shows that it has recorded a message of every publisher of the
   started nodes (``contract.PUBLISHED_BY``; a status from each node, and
   on every other topic, which has one such publisher, a message) and the
   path or goal, the runner releases the simulator (``paused := false``).
   While paused, every node answers each re-published t_0 state, so this
   comes within a re-publish of the last match, and no node's first
   messages are lost to discovery however slow the machine: a DDS writer and
   reader match separately, and only a message received proves both did.
   Every node gets ``use_sim_time:=true``. With ``--composed`` every node runs
   in one process instead (``usm_composed``, one executor; the same node
   classes, messages still over DDS), started recorder and simulator first.
4. It watches ``/clock``, ``/usm/status``, odometry and joint states until
   the scenario's duration (simulated seconds) or a stop condition
   (``stop.goal_tolerance``: end-effector within this distance of the goal,
   computed from ``/robot_description`` with UsmKinematics;
   ``stop.path_complete``: WLOS reports ``path_complete = true``), printing
   progress (simulated time, real-time factor) every few seconds. It keeps
   the stamp of the tick that met the condition (the duration itself, the
   WLOS status's stamp, or the stamp of the odometry and joint states the
   distance was computed from).
5. It stops every process (SIGINT to its process group, SIGKILL after a
   timeout), also when a node exits early (the run fails and names the node
   and its log) or when the runner gets SIGINT/SIGTERM. Children also get
   SIGTERM from the kernel if the runner itself dies (``PR_SET_PDEATHSIG``).
6. It analyses the bag into ``DIR`` (metrics.json, plots/) up to that tick:
   the simulator runs a few ticks more before it is frozen, and how many
   depends on the wall clock, so cutting there keeps lockstep runs' metrics
   identical.

Exit codes: 0 run completed and analysed; 1 a node failed, the run stalled
or the analysis failed; 2 bad arguments or scenario, or a node of the mode
does not exist yet; 130/143 interrupted by SIGINT/SIGTERM.

The environment is isolated like the tests': ``ROS_DOMAIN_ID`` is inherited
when set, otherwise the runner locks a free one (101..200, the same lock
files as the test fixtures); discovery is limited to localhost.
"""
from __future__ import annotations

import argparse
import ctypes
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, TextIO

import numpy as np
import yaml

from usm_msgs_py.cli_types import seconds
from usm_msgs_py.contract import GUIDANCE_REMAPS, ON_ACCEPTANCE, PUBLISHED_BY, STATUS
from usm_msgs_py.lockstep import StampMatcher
from usm_msgs_py.usm_recorder import DEFAULT_TOPICS, recording_qos
from usm_msgs_py.ros_domain import claim_domain, isolated_environment
from usm_msgs_py.scenario import Scenario, ScenarioError, parse_yaml, validate_params
from usm_msgs_py.stop_watchdog import arm_stop_watchdog, disarm_stop_watchdog

SIM = "usm_sim"
RECORDER = "usm_recorder"


@dataclass(frozen=True)
class NodeSpec:
    """A node of the graph: its ROS node name, console script, module and class."""
    name: str
    executable: str
    module: str
    node_class: str


NODES = {
    SIM: NodeSpec(SIM, "usm_sim", "usm_sim.usm_sim", "SimNode"),
    RECORDER: NodeSpec(RECORDER, "usm_recorder", "usm_msgs_py.usm_recorder", "RecorderNode"),
    "wlos_guidance": NodeSpec("wlos_guidance", "wlos_guidance", "usm_guidance.wlos_guidance", "WlosNode"),
    "configuration_controller": NodeSpec("configuration_controller", "configuration_controller",
                                         "usm_guidance.configuration_controller",
                                         "ConfigurationControllerNode"),
    "ca_planner": NodeSpec("ca_planner", "ca_planner", "usm_guidance.ca_planner",
                           "CaPlannerNode"),
    "dynamic_controller": NodeSpec("dynamic_controller", "dynamic_controller",
                                   "usm_motion_control.dynamic_controller",
                                   "DynamicControllerNode"),
    "thrust_allocation": NodeSpec("thrust_allocation", "thrust_allocation",
                                  "usm_motion_control.thrust_allocation",
                                  "ThrustAllocationNode"),
}
COMPOSED = NodeSpec("usm_composed", "usm_composed", "usm_bringup.composed", "")
FOXGLOVE = NodeSpec("usm_foxglove", "usm_foxglove", "usm_guidance.usm_foxglove", "FoxgloveNode")
CONTROLLERS = {
    "path_following": ["wlos_guidance", "configuration_controller", "dynamic_controller",
                       "thrust_allocation"],
    "collision_avoidance": ["ca_planner", "dynamic_controller", "thrust_allocation"],
}

# Path following among obstacles (a path_following scenario with obstacles): the CA
# planner sits between the guidance and the dynamic controller as the whole-body
# filter (``follow_guidance``); the WLOS and configuration nodes' commands are remapped
# to contract.GUIDANCE_REMAPS' topics, which the filter takes as its lowest tasks.
FILTERED_PATH_FOLLOWING = ["wlos_guidance", "configuration_controller", "ca_planner",
                           "dynamic_controller", "thrust_allocation"]
FILTER_REMAPS = {"wlos_guidance": GUIDANCE_REMAPS, "configuration_controller": GUIDANCE_REMAPS}


@dataclass(frozen=True)
class Graph:
    """The controllers a scenario runs (in data-flow order) and their topic remaps."""
    controllers: list[str]
    remaps: dict[str, dict[str, str]]

    def ros_args(self, node: str) -> list[str]:
        """``-r node:from:=to`` for each remap of ``node`` (node-scoped: composed-safe)."""
        return [a for old, new in self.remaps.get(node, {}).items()
                for a in ("-r", f"{node}:{old}:={new}")]

    def topic(self, node: str, topic: str) -> str:
        return self.remaps.get(node, {}).get(topic, topic)

    def published_by(self, node: str) -> tuple[str, ...]:
        return tuple(self.topic(node, t) for t in PUBLISHED_BY[node])


def graph_of(scenario: Scenario) -> Graph:
    """The scenario mode's controllers; path following among obstacles adds the filter."""
    if scenario.mode == "path_following" and scenario.obstacles:
        return Graph(FILTERED_PATH_FOLLOWING, FILTER_REMAPS)
    return Graph(CONTROLLERS[scenario.mode], {})


# the output topic whose publisher shows that a controller is up (model built)
OUTPUTS = {"wlos_guidance": "/usm/cmd_vel", "configuration_controller": "/usm/joint_cmd",
           "ca_planner": "/usm/cmd_vel", "dynamic_controller": "/usm/wrench_cmd",
           "thrust_allocation": "/usm/thrust_cmd"}
PROGRESS_PERIOD = 5.0        # s wall between progress lines
SETTLE_PERIOD = 1.5          # s wall between two looks at the bag: longer than a recorder flush
SETTLE_TIMEOUT = 15.0        # s wall at most for the recorder to catch up once the simulator froze
STOP_TIMEOUT = 10.0          # s wall a node gets to exit after SIGINT before SIGKILL
# s from a stop signal to SIGKILL of a runner stuck in C code, e.g. in the analysis
# (usm_msgs_py.stop_watchdog); one that is not stops its nodes in two parallel stages,
# in about 1.3 s on the 2-core reference machine.
RUNNER_STOP_GRACE = 1.9
_PR_SET_PDEATHSIG = 1


class RunError(Exception):
    """The run cannot go on; ``code`` is the exit code."""

    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code


# -- parameters -------------------------------------------------------------------
def parse_override(item: str, where: str) -> tuple[str, str, Any]:
    """``"node.param=value"`` -> (node, param, value): the value a YAML scalar or list,
    checked by the rules of a scenario's ``params:``; RunError (code 2) starts with ``where``."""
    key, sep, raw = item.partition("=")
    node, dot, param = key.partition(".")
    if not sep or not dot or not node or not param:
        raise RunError(f"{where}: expected NODE.PARAM=VALUE", 2)
    if node not in NODES:
        raise RunError(f"{where}: unknown node {node!r} (nodes: {', '.join(NODES)})", 2)
    if not raw.strip():
        raise RunError(f"{where}: empty value (quote a string: {key}='\"\"')", 2)
    try:
        value = parse_yaml(raw)
        validate_params({node: {param: value}}, "--set")
    except yaml.YAMLError as exc:
        raise RunError(f"{where}: not a YAML value: {exc}", 2) from None
    except ScenarioError as exc:          # "--set.NODE.PARAM: why": keep the why
        raise RunError(f"{where}: {str(exc).split(': ', 1)[1]}", 2) from None
    return node, param, value


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    """``["node.param=value", ...]`` -> {node: {param: value}} (:func:`parse_override`)."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        node, param, value = parse_override(item, f"--set {item!r}")
        out.setdefault(node, {})[param] = value
    return out


def node_parameters(scenario: Scenario, overrides: dict[str, dict[str, Any]],
                    nodes: list[str]) -> dict[str, dict[str, Any]]:
    """Parameters of each node: runner defaults < scenario ``params`` < ``--set``.

    The runner's defaults: WLOS's surge speed is the path's speed; WLOS
    ``wait_for_path`` and CA planner ``wait_for_goal`` are true, so the
    first state is answered only once the latched path / goal is in and a
    lockstep run starts from the same instant every time (a node that does
    not declare the parameter ignores it); in a path-following scenario the
    CA planner is the guidance's filter (``follow_guidance``).
    """
    unknown = sorted(set(scenario.params) - set(NODES))
    if unknown:
        raise RunError(f"{scenario.source}: params: unknown node(s) {unknown} "
                       f"(nodes: {', '.join(NODES)})", 2)
    out: dict[str, dict[str, Any]] = {}
    for name in nodes:
        params: dict[str, Any] = {}
        if name == "wlos_guidance":
            params["wait_for_path"] = True
            if scenario.path is not None:
                params["surge_speed"] = float(scenario.path.speed)
        if name == "ca_planner":
            if scenario.mode == "path_following":
                params["follow_guidance"] = True
            else:
                params["wait_for_goal"] = True
        params.update(scenario.params.get(name, {}))
        params.update(overrides.get(name, {}))
        out[name] = params
    return out


def write_params_file(path: Path, node: str, params: dict[str, Any]) -> None:
    path.write_text(yaml.safe_dump({node: {"ros__parameters": params}}, sort_keys=True))


# -- environment --------------------------------------------------------------------
def ros_environment() -> tuple[dict[str, str], TextIO | None]:
    """The children's environment, and the lock held on the chosen domain (if any).

    An inherited ROS_DOMAIN_ID is kept; otherwise a free one in 101..200 is
    claimed (tests use 1..100).
    """
    if "ROS_DOMAIN_ID" in os.environ:
        return isolated_environment(dict(os.environ)), None
    try:
        domain, lock = claim_domain(101, 200)
    except RuntimeError as exc:
        raise RunError(str(exc), 2) from None
    return isolated_environment(dict(os.environ), domain), lock


_LIBC = ctypes.CDLL(None, use_errno=True)     # loaded before any fork


def _die_with_parent() -> None:
    """preexec_fn: the kernel sends SIGTERM to the child when the runner dies."""
    _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)


# -- processes ---------------------------------------------------------------------------
@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    log: Path

    def tail(self, lines: int = 15) -> str:
        try:
            text = self.log.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join("    " + line for line in text[-lines:])


@dataclass
class Processes:
    env: dict[str, str]
    out: Path
    children: list[Child] = field(default_factory=list)

    def start(self, spec: NodeSpec, params_files: list[Path], nodes: list[str] = (),
              ros_args: list[str] = ()) -> Child:
        """Start ``spec``'s executable (with ``nodes`` as its arguments: the composed
        one) with sim time, ``params_files`` and further ``ros_args`` (remaps)."""
        exe = Path(sys.executable).parent / spec.executable
        if not exe.exists():
            raise RunError(f"{spec.executable}: console script not found in {exe.parent} "
                           f"(run scripts/setup.sh)", 2)
        log_path = self.out / f"{spec.name}.log"
        argv = [str(exe), *nodes, "--ros-args", "-p", "use_sim_time:=true"]
        for params_file in params_files:
            argv += ["--params-file", str(params_file)]
        argv += list(ros_args)
        with open(log_path, "w") as log:
            log.write("$ " + " ".join(argv) + "\n")
            log.flush()
            proc = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, start_new_session=True,
                                    preexec_fn=_die_with_parent)
        child = Child(spec.name, proc, log_path)
        self.children.append(child)
        return child

    def cpu_seconds(self) -> dict[str, float]:
        """CPU time (user + system) each running child has used so far, s."""
        out = {}
        for child in self.children:
            try:
                fields = Path(f"/proc/{child.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            out[child.name] = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        return out

    def exited(self) -> Child | None:
        return next((c for c in self.children if c.proc.poll() is not None), None)

    def stop_together(self, children: list[Child], timeout: float = STOP_TIMEOUT) -> None:
        """SIGINT to every one of ``children`` at once, then wait; SIGKILL after ``timeout`` s
        (a node's own stop watchdog normally ends it within ``NODE_STOP_GRACE``)."""
        for child in children:
            if child.proc.poll() is None:
                _signal_group(child.proc.pid, signal.SIGINT)
        deadline = time.monotonic() + timeout
        for child in children:
            try:
                child.proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                print(f"run_scenario: {child.name} did not stop within {timeout:.0f} s "
                      f"of SIGINT; killing it", file=sys.stderr)
                _signal_group(child.proc.pid, signal.SIGKILL)
                child.proc.wait()
            # whatever the node left in its group (it should be nothing)
            _signal_group(child.proc.pid, signal.SIGKILL)

    def stop_all(self) -> None:
        """The simulator and the controllers together, then the recorder, so that it
        records whatever they sent last."""
        self.stop_together([c for c in self.children if c.name != RECORDER])
        self.stop_together([c for c in self.children if c.name == RECORDER])


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        pass


# -- the runner's ROS node ----------------------------------------------------------------
class Watcher:
    """The runner's own node: publishes the path or goal latched, watches the run."""

    def __init__(self, scenario: Scenario) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped
        from nav_msgs.msg import Odometry, Path as PathMsg
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor
        from rclpy.signals import SignalHandlerOptions
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String

        from usm_msgs_py import contract, convert

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("usm_run_scenario", context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.scenario = scenario
        self.sim_time_ns: int | None = None
        # stamps (ns) of the first tick that met each stop condition
        self.path_complete_ns: int | None = None
        self.goal_reached: tuple[int, float] | None = None     # (stamp, distance)
        self.recorder: RecorderReport | None = None      # the recorder's latest status
        self._kinematics = None
        self._state = StampMatcher(["odom", "joints"], trigger="odom")
        self._convert = convert
        node = self.node
        if scenario.path is not None:
            self.path_pub = node.create_publisher(PathMsg, contract.PATH, contract.LATCHED_QOS)
            self.path_pub.publish(convert.path_to_msg(0, np.array(scenario.path.waypoints)))
        if scenario.goal is not None:
            self.goal_pub = node.create_publisher(PointStamped, contract.GOAL, contract.LATCHED_QOS)
            self.goal_pub.publish(PointStamped(header=convert.header(0, contract.WORLD_FRAME),
                                               point=convert.point_to_msg(scenario.goal)))
        # The stop tick must not depend on how far this node lags behind the
        # simulator: a deep queue, like the recorder's, so no status or state is lost.
        every = recording_qos()
        node.create_subscription(Clock, contract.CLOCK, self._on_clock, contract.STATE_QOS)
        node.create_subscription(DiagnosticArray, contract.STATUS, self._on_status, every)
        if scenario.stop.goal_tolerance is not None and scenario.goal is not None:
            node.create_subscription(String, contract.ROBOT_DESCRIPTION, self._on_description,
                                     contract.LATCHED_QOS)
            node.create_subscription(JointState, contract.JOINT_STATES, self._on_joints, every)
            node.create_subscription(Odometry, contract.ODOM, self._on_odom, every)

    def spin(self, seconds: float) -> None:
        """Handle what arrives during ``seconds`` of wall time (the events executor
        handles one event per ``spin_once``)."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0.0:
            self.executor.spin_once(timeout_sec=left)

    def has_publisher(self, topic: str, node_name: str) -> bool:
        return any(i.node_name == node_name
                   for i in self.node.get_publishers_info_by_topic(topic))

    def has_subscriber(self, topic: str, node_name: str) -> bool:
        return any(i.node_name == node_name
                   for i in self.node.get_subscriptions_info_by_topic(topic))

    def set_sim_parameter(self, name: str, value: Any, timeout: float = 5.0) -> str | None:
        """Set a run-time parameter of the simulator; None on success, else why not."""
        from usm_msgs_py.contract import SIM_NODE
        from usm_msgs_py.node_tools import set_remote_parameter
        return set_remote_parameter(self.node, SIM_NODE, name, value, timeout, self.executor)

    def freeze_simulation(self) -> str | None:
        """Stop the simulator stepping where it is (its ``duration`` := the current time).

        The simulator stays up, so everything it published reaches the
        recorder before any node is stopped. None on success, else why not.
        """
        return self.set_sim_parameter("duration", max(self.sim_time_ns or 0, 1) / 1e9)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)

    # -- callbacks ---------------------------------------------------------------------
    def _on_clock(self, msg: Any) -> None:
        self.sim_time_ns = self._convert.time_from_msg(msg.clock)

    def _on_status(self, msg: Any) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name == RECORDER:
                self.recorder = RecorderReport.from_values(values)
            elif (status.name == "wlos_guidance" and self.path_complete_ns is None
                  and values.get("path_complete", "").strip().lower() == "true"):
                self.path_complete_ns = self._convert.time_from_msg(msg.header.stamp)

    def _on_description(self, msg: Any) -> None:
        from usm_motion_control.kinematics import UsmKinematics
        try:
            self._kinematics = UsmKinematics(msg.data)
        except Exception as exc:  # noqa: BLE001 - a bad URDF only disables this stop rule
            self.node.get_logger().warning(f"cannot build kinematics from the description: {exc}")

    def _on_joints(self, msg: Any) -> None:
        self._on_state("joints", msg)

    def _on_odom(self, msg: Any) -> None:
        self._on_state("odom", msg)

    def _on_state(self, name: str, msg: Any) -> None:
        """End-effector distance to the goal from the odometry and joint states of one tick."""
        released = self._state.add(name, self._convert.time_from_msg(msg.header.stamp), msg)
        kin = self._kinematics
        if released is None or kin is None or self.goal_reached is not None:
            return
        stamp, msgs = released
        joints = dict(zip(msgs["joints"].name, msgs["joints"].position))
        if any(n not in joints for n in kin.joint_names):
            return
        position, quat, _ = self._convert.odometry_from_msg(msgs["odom"])
        q = np.array([joints[n] for n in kin.joint_names])
        if not self._convert.finite(position, quat, q):
            return
        kin.update(position, quat, q)
        distance = float(np.linalg.norm(kin.position("end_effector") - np.asarray(self.scenario.goal)))
        if distance <= self.scenario.stop.goal_tolerance:
            self.goal_reached = (stamp, distance)


# -- the run -------------------------------------------------------------------------------------
class _Interrupted(Exception):
    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def check_nodes_exist(mode: str, graph: Graph) -> list[str]:
    """Node names ``graph`` needs; RunError (code 2) naming the first missing one."""
    needed = [RECORDER, *graph.controllers, SIM]
    missing = [n for n in needed if importlib.util.find_spec(NODES[n].module) is None]
    if missing:
        names = ", ".join(f"{NODES[n].executable} ({NODES[n].module})" for n in missing)
        raise RunError(f"mode {mode!r} needs node(s) that do not exist yet: {names}", 2)
    return needed


def run(args: argparse.Namespace) -> int:
    from usm_sim.scenarios import open_scenario

    from .scenario_checks import check_geometry

    try:
        scenario = open_scenario(args.scenario)
        check_geometry(scenario)
    except ScenarioError as exc:
        raise RunError(f"invalid scenario: {exc}", 2) from None
    scenario_path = Path(scenario.source).resolve()
    if args.foxglove and not args.realtime:
        raise RunError("--foxglove needs --realtime: a viewer of a lockstep run would see it "
                       "flash by", 2)
    graph = graph_of(scenario)
    needed = check_nodes_exist(scenario.mode, graph)
    overrides = parse_overrides(args.set)
    params = node_parameters(scenario, overrides, needed)

    out = Path(args.out).resolve()
    recorder = params.setdefault(RECORDER, {})
    bag = Path(recorder.setdefault("output", str(out / "bag"))).resolve()
    recorder["output"] = str(bag)
    if bag.exists():
        raise RunError(f"{bag} exists already; choose a fresh --out folder", 2)
    (out / "params").mkdir(parents=True, exist_ok=True)
    patterns = recorder.get("topics", DEFAULT_TOPICS)
    if not isinstance(patterns, list):
        raise RunError(f"usm_recorder.topics: must be a list of topics, got {patterns!r}", 2)
    # The simulator starts paused: it publishes the description and re-publishes the
    # t_0 state, so nothing runs before the controllers are up and the recorder has
    # recorded every node's publishers.
    params[SIM].update(scenario=str(scenario_path), paused=True,
                       expected_commands=["/usm/thrust_cmd", "/usm/joint_cmd"])
    if args.realtime:
        params[SIM]["mode"] = "realtime"
    files = {name: out / "params" / f"{name}.yaml" for name in needed}
    for name in needed:
        write_params_file(files[name], name, params[name])

    env, lock = ros_environment()
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                                           "FASTDDS_BUILTIN_TRANSPORTS")})
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    print(f"run_scenario: {scenario.name} ({scenario.mode}, {scenario.duration:g} s simulated) "
          f"-> {out}  [ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}]", flush=True)

    def interrupt(signum: int, _frame: Any) -> None:
        # This handler runs, so the runner is not stuck: its clean-up below is bounded by
        # the nodes' own stop watchdogs and needs no watchdog of its own.
        disarm_stop_watchdog()
        raise _Interrupted(signum)

    previous = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    arm_stop_watchdog(RUNNER_STOP_GRACE, "run_scenario")
    procs = Processes(env, out)
    watcher = None
    wall_start = time.monotonic()
    try:
        watcher = Watcher(scenario)
        controllers = graph.controllers
        if args.composed:
            order = [RECORDER, SIM, *reversed(controllers)]
            procs.start(COMPOSED, [files[n] for n in order], order,
                        [a for n in order for a in graph.ros_args(n)])
        else:
            procs.start(NODES[RECORDER], [files[RECORDER]])
            _wait_for(lambda: watcher.has_subscriber(_latched_topic(scenario), RECORDER),
                      watcher, procs, args.startup_timeout, "the recorder to subscribe")
            procs.start(NODES[SIM], [files[SIM]])
        # Downstream first: a node's outputs have their subscriber before it starts.
        for name in reversed(controllers):
            if not args.composed:
                procs.start(NODES[name], [files[name]], ros_args=graph.ros_args(name))
            _wait_for(lambda: watcher.has_publisher(graph.topic(name, OUTPUTS[name]), name),
                      watcher, procs, args.startup_timeout, f"{name} to come up")
        started = [RECORDER, SIM, *controllers]

        def missing() -> list[str]:
            return recorder_missing(watcher.recorder, started, _latched_topic(scenario), graph)

        _wait_for(lambda: not missing(), watcher, procs, args.startup_timeout,
                  lambda: f"the recorder to record a message of every publisher (still "
                          f"missing: {', '.join(missing())})")
        error = watcher.set_sim_parameter("paused", False)
        if error is not None:
            raise RunError(f"could not release the paused simulator: {error}")
        if args.foxglove:
            viewer = procs.start(FOXGLOVE, [])
            print(f"run_scenario: Foxglove viewer started (log {viewer.log}); in Foxglove: Open "
                  f"connection, Foxglove WebSocket, ws://127.0.0.1:8765", flush=True)
        cpu_at_release = procs.cpu_seconds()
        print(f"run_scenario: graph up, every publisher recorded; simulator released "
              f"(wall {time.monotonic() - wall_start:.1f} s)", flush=True)
        reason, stop_ns = _watch(scenario, watcher, procs, args)
        wall = time.monotonic() - wall_start
        print(f"run_scenario: stopped: {reason} (wall {wall:.1f} s); stopping nodes", flush=True)
        error = watcher.freeze_simulation()
        if error is not None:
            print(f"run_scenario: could not freeze the simulator ({error}); the bag may miss "
                  f"its last ticks", file=sys.stderr, flush=True)
        _wait_recorder_settled(bag)
        cpu = procs.cpu_seconds()
        _report_cpu({n: cpu[n] - cpu_at_release.get(n, 0.0) for n in cpu}, watcher.sim_time_ns,
                    float(params[SIM].get("control_period", 0.05)), out)
    except _Interrupted as exc:
        print(f"run_scenario: {exc} received; stopping every node", file=sys.stderr, flush=True)
        return 128 + exc.signum
    finally:
        # Cleanup is bounded (STOP_TIMEOUT per node, then SIGKILL): a second
        # Ctrl-C must not cut it short and leave nodes behind.
        for sig in previous:
            signal.signal(sig, lambda *_: print("run_scenario: still stopping the nodes",
                                                file=sys.stderr, flush=True))
        procs.stop_all()
        if watcher is not None:
            watcher.close()
        if lock is not None:
            lock.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)

    if args.no_analysis:
        print(f"run_scenario: bag: {bag}")
        return 0
    from usm_guidance.analysis.cli import analyze
    try:
        metrics = analyze(bag, out, until=stop_ns / 1e9)
    except Exception as exc:  # noqa: BLE001 - report any analysis failure with the bag kept
        raise RunError(f"the run completed but its analysis failed: {exc!r}; "
                       f"bag kept in {bag}") from exc
    print(f"run_scenario: bag: {bag}\nrun_scenario: metrics: {out / 'metrics.json'}\n"
          f"run_scenario: plots: {out / 'plots'}")
    for key in ("path_deviation_integral", "thruster_actuation_integral",
                "final_distance_to_goal", "sim_time", "analysed_until", "real_time_factor"):
        print(f"  {key}: {metrics.get(key)}")
    return 0


def _report_cpu(cpu: dict[str, float], sim_time_ns: int | None, control_period: float,
                out: Path) -> None:
    """Print each process's CPU time per control tick, from the simulator's release
    to its freeze (start-up left out), and write the totals to ``out/cpu.json``."""
    ticks = round((sim_time_ns or 0) / 1e9 / control_period)
    (out / "cpu.json").write_text(json.dumps({"ticks": ticks, "cpu_seconds": cpu}, indent=2) + "\n")
    per_tick = ", ".join(f"{name} {1e3 * s / max(ticks, 1):.2f}" for name, s in cpu.items())
    print(f"run_scenario: CPU per tick [ms]: {per_tick} ({ticks} ticks)", flush=True)


def _recorded_counts(bag: Path) -> dict[str, int] | None:
    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return {t["topic_metadata"]["name"]: t["message_count"]
                for t in info.get("topics_with_message_count") or []}
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None


def _wait_recorder_settled(bag: Path, timeout: float = SETTLE_TIMEOUT) -> None:
    """Until the recorder's counts (refreshed on every flush) stop growing, or ``timeout``.

    /usm/status is left out: a frozen simulator still reports that it is finished.
    """
    def counts() -> dict[str, int] | None:
        recorded = _recorded_counts(bag)
        return None if recorded is None else {t: n for t, n in recorded.items() if t != STATUS}

    deadline = time.monotonic() + timeout
    last = counts()
    while time.monotonic() < deadline:
        time.sleep(SETTLE_PERIOD)
        now = counts()
        if now == last:
            return
        last = now


@dataclass(frozen=True)
class RecorderReport:
    """What the recorder's status says it has recorded (see usm_msgs_py.usm_recorder)."""
    messages: dict[str, int]            # recorded topic -> messages recorded
    status_from: frozenset[str]         # nodes whose /usm/status was recorded

    @classmethod
    def from_values(cls, values: dict[str, str]) -> RecorderReport:
        messages = {key.removeprefix("messages/"): int(value) for key, value in values.items()
                    if key.startswith("messages/") and value.isdigit()}
        names = values.get("status_from", "")
        return cls(messages, frozenset(names.split(",")) if names else frozenset())


def recorder_missing(report: RecorderReport | None, started: list[str],
                     latched: str, graph: Graph | None = None) -> list[str]:
    """What the recorder has not recorded yet of the ``started`` nodes' publishers
    (their PUBLISHED_BY rows, where recorded): on /usm/status a status naming each
    node, on every other topic (which has one started publisher: tested) a
    message, except ``contract.ON_ACCEPTANCE``; and the runner's own ``latched``
    path or goal. ``graph`` remaps the rows (default: none). Empty: all there."""
    if report is None:
        return ["the recorder's status"]
    missing = []
    rows = {name: (graph.published_by(name) if graph else PUBLISHED_BY[name]) for name in started}
    published = {t for name in started for t in rows[name]} - set(ON_ACCEPTANCE)
    for topic in sorted(published | {latched}):
        if topic not in report.messages:
            continue                                    # not recorded
        if topic == STATUS:
            silent = [n for n in started if STATUS in rows[n]
                      and n not in report.status_from]
            missing += [f"a status of {n}" for n in silent]
        elif report.messages[topic] == 0:
            missing.append(f"a message on {topic}")
    return missing


def _latched_topic(scenario: Scenario) -> str:
    from usm_msgs_py import contract
    return contract.PATH if scenario.path is not None else contract.GOAL


def _check_children(procs: Processes) -> None:
    child = procs.exited()
    if child is not None:
        raise RunError(f"node {child.name} exited early with code {child.proc.returncode}; "
                       f"see its log {child.log}:\n{child.tail()}")


def _wait_for(condition: Any, watcher: Watcher, procs: Processes, timeout: float,
              what: str | Callable[[], str]) -> None:
    """Spin until ``condition()``; RunError after ``timeout`` s naming ``what`` (a
    callable is asked then, to say what is still missing)."""
    deadline = time.monotonic() + timeout
    while not condition():
        _check_children(procs)
        if time.monotonic() > deadline:
            raise RunError(f"timed out after {timeout:.0f} s waiting for "
                           f"{what() if callable(what) else what}")
        watcher.spin(0.05)


def _watch(scenario: Scenario, watcher: Watcher, procs: Processes,
           args: argparse.Namespace) -> tuple[str, int]:
    """Spin until a stop condition; returns why the run stopped and the stamp
    (ns) of the tick that met it."""
    duration_ns = int(round(scenario.duration * 1e9))
    start = time.monotonic()
    last_progress, progress_sim = start, 0.0
    last_advance, last_sim = start, None
    while True:
        watcher.spin(0.05)
        _check_children(procs)
        now = time.monotonic()
        sim = watcher.sim_time_ns
        if sim != last_sim:
            last_advance, last_sim = now, sim
        if sim is None:
            if now - start > args.startup_timeout:
                raise RunError(f"no /clock within {args.startup_timeout:.0f} s of starting the "
                               f"simulator; see {procs.out / (SIM + '.log')}")
        else:
            met: list[tuple[int, str]] = []         # (stamp, why); the earliest tick wins
            if watcher.goal_reached is not None:
                stamp, distance = watcher.goal_reached
                met.append((stamp, f"end-effector within {scenario.stop.goal_tolerance:g} m of "
                                   f"the goal ({distance:.3f} m) at t = {stamp / 1e9:.2f} s"))
            if scenario.stop.path_complete and watcher.path_complete_ns is not None:
                stamp = watcher.path_complete_ns
                met.append((stamp, f"path complete at t = {stamp / 1e9:.2f} s"))
            if sim >= duration_ns:
                met.append((duration_ns, f"duration {scenario.duration:g} s reached"))
            if met:
                stamp, why = min(met)
                return why, stamp
            if now - last_advance > args.stall_timeout:
                raise RunError(f"simulated time stuck at {sim / 1e9:.3f} s for "
                               f"{args.stall_timeout:.0f} s wall; see the logs in {procs.out}")
        if now - last_progress >= PROGRESS_PERIOD:
            t = 0.0 if sim is None else sim / 1e9
            wall = now - start
            recent = (t - progress_sim) / (now - last_progress)
            last_progress, progress_sim = now, t
            print(f"run_scenario: t_sim {t:8.2f} s / {scenario.duration:g} s   wall {wall:7.1f} s"
                  f"   real-time factor {recent:5.2f} (last {PROGRESS_PERIOD:g} s), "
                  f"{t / wall:5.2f} overall", flush=True)



def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="run_scenario.sh", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", help="scenario YAML file or name of a shipped scenario")
    p.add_argument("--out", required=True, help="output folder (logs, params, bag, metrics, plots)")
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="override a node parameter (repeatable), e.g. wlos_guidance.look_ahead=2.5")
    p.add_argument("--realtime", action="store_true",
                   help="simulator steps on the wall clock instead of lockstep")
    p.add_argument("--composed", action="store_true",
                   help="every node in one process on one executor (usm_composed) instead of "
                        "one process per node")
    p.add_argument("--foxglove", action="store_true",
                   help="with --realtime: also serve the live scene to Foxglove (usm_foxglove, "
                        "ws://127.0.0.1:8765)")
    p.add_argument("--no-analysis", action="store_true", help="record only; skip the analysis")
    p.add_argument("--startup-timeout", type=seconds, default=60.0,
                   help="s wall for the graph to come up (default 60)")
    p.add_argument("--stall-timeout", type=seconds, default=60.0,
                   help="s wall without simulated-time progress before giving up (default 60)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except RunError as exc:
        print(f"run_scenario: error: {exc}", file=sys.stderr, flush=True)
        return exc.code


if __name__ == "__main__":
    sys.exit(main())
