"""``usm_graph MODE``: the live node graph, for sending paths or goals by hand.

    usm_graph path_following|collision_avoidance [--scenario S] [--record BAG_DIR]
              [--set NODE.PARAM=VALUE ...] [--respawn] [--foxglove]

Starts the simulator in realtime (wall clock, ``duration`` 0: no end) and
every controller of MODE, each as its own process with ``use_sim_time`` and
the parameters of the scenario (default ``open_water``: an empty world, the
robot straight at 5 m depth), plus the recorder with ``--record`` and the Foxglove viewer ``usm_foxglove``
with ``--foxglove``. Unlike
``usm_run_scenario`` it sends no path or goal: the controllers wait for them
on ``/usm/path`` and ``/usm/goal`` (``scripts/send_path.sh``,
``scripts/send_goal.sh``), and the robot holds still meanwhile.

Fail-safe, not fail-stop: a node that exits is reported with its exit code
and log; the others keep running and the simulator's watchdog zeroes the
thrust (or holds the joints) once the node's commands are
``LIVE_WATCHDOG_TIMEOUT`` s old. ``--respawn`` starts such a node again (as
``respawn=True`` does in a ROS 2 launch file); it resumes control with the
next state. Only the simulator's exit ends the graph. Ctrl-C stops every node
(exit code 0); the bag is closed.

The domain is the inherited ``ROS_DOMAIN_ID`` (0 when unset), discovery
on localhost, so the scripts in another terminal of the same shell setup
find the graph.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from usm_msgs_py.ros_domain import isolated_environment
from usm_msgs_py.scenario import ScenarioError
from usm_msgs_py.stop_watchdog import arm_stop_watchdog, disarm_stop_watchdog

from .errors import RunError, exit_code
from .graph import CONTROLLERS, FOXGLOVE, NODES, RECORDER, SIM, NodeSpec
from .params import node_parameters, parse_overrides, write_params_file
from .processes import SUPERVISOR_STOP_GRACE, Processes
from .scenario_checks import check_geometry

DEFAULT_SCENARIO = "open_water"
# s of wall time without a valid command before the simulator zeroes the thrust: 6 control
# ticks, so that the thrust is zero within 0.5 s of a controller's last command.
LIVE_WATCHDOG_TIMEOUT = 0.3
RESPAWN_DELAY = 1.0          # s before a node that exited is started again (--respawn)
SUPERVISE_PERIOD = 0.1       # s between two looks at the processes


class _Stop(Exception):
    """SIGINT or SIGTERM: stop the graph."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="graph.sh", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mode", choices=sorted(CONTROLLERS), help="which controllers to start")
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help=f"world, initial state and parameters (YAML or shipped name; default "
                        f"{DEFAULT_SCENARIO}); its path or goal is not sent")
    p.add_argument("--record", metavar="BAG_DIR", default=None,
                   help="also record every topic into this (new) bag folder")
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="override a node parameter (repeatable)")
    p.add_argument("--foxglove", action="store_true",
                   help="also serve the live scene to Foxglove (usm_foxglove, ws://127.0.0.1:8765)")
    p.add_argument("--respawn", action="store_true",
                   help="start a node that exited again after 1 s")
    p.add_argument("--logs", default=None,
                   help="folder for the nodes' logs and params files (default: a new temp folder)")
    return p


def graph_parameters(args: argparse.Namespace) -> tuple[list[str], dict[str, dict[str, Any]]]:
    """The nodes to start (upstream last) and their parameters; RunError (code 2) on bad input."""
    from usm_sim.scenarios import open_scenario
    try:
        scenario = open_scenario(args.scenario)
        check_geometry(scenario)
    except ScenarioError as exc:
        raise RunError(f"invalid scenario: {exc}", 2) from None
    nodes = ([RECORDER] if args.record else []) + [SIM, *reversed(CONTROLLERS[args.mode])]
    # the simulator fails safe quickly, unless the scenario or --set say otherwise
    params = node_parameters(scenario, parse_overrides(args.set), nodes,
                             extra={SIM: {"watchdog_timeout": LIVE_WATCHDOG_TIMEOUT}})
    # Live: nothing waits for a path or goal before answering the state; the simulator
    # runs on the wall clock without end.
    params.get("wlos_guidance", {})["wait_for_path"] = False
    params.get("ca_planner", {})["wait_for_goal"] = False
    params[SIM].update(scenario=str(Path(scenario.source).resolve()), mode="realtime",
                       duration=0.0)
    if args.record:
        bag = Path(args.record).resolve()
        if bag.exists():
            raise RunError(f"--record {bag}: exists already; choose a new folder", 2)
        params[RECORDER]["output"] = str(bag)
    return nodes, params


def run(args: argparse.Namespace) -> int:
    nodes, params = graph_parameters(args)
    logs = Path(args.logs or tempfile.mkdtemp(prefix="usm_graph_")).resolve()
    (logs / "params").mkdir(parents=True, exist_ok=True)
    files = {name: logs / "params" / f"{name}.yaml" for name in nodes}
    for name in nodes:
        write_params_file(files[name], name, params[name])
    launched = {name: (NODES[name], [files[name]]) for name in nodes}
    if args.foxglove:
        launched[FOXGLOVE.name] = (FOXGLOVE, [])
    env = isolated_environment(dict(os.environ), int(os.environ.get("ROS_DOMAIN_ID", "0")))

    def stop(signum: int, _frame: Any) -> None:
        disarm_stop_watchdog()            # not stuck: the nodes' stop is bounded
        raise _Stop(signal.Signals(signum).name)

    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    arm_stop_watchdog(SUPERVISOR_STOP_GRACE, "graph")
    procs = Processes(env, logs)
    try:
        for name, (spec, params_files) in launched.items():
            child = procs.start_node(spec, params_files)
            print(f"graph: started {name} (pid {child.proc.pid})", flush=True)
        if args.foxglove:
            print("graph: in Foxglove: Open connection, Foxglove WebSocket, ws://127.0.0.1:8765",
                  flush=True)
        print(f"graph: {args.mode} up on ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} (localhost); "
              f"logs in {logs}" + (f"; recording {params[RECORDER]['output']}" if args.record
                                   else ""), flush=True)
        print("graph: send " + ("a path: scripts/send_path.sh 0,0,-5 10,0,-5"
                                if args.mode == "path_following" else
                                "a goal: scripts/send_goal.sh 3 1 -5")
              + "; Ctrl-C stops the graph", flush=True)
        return _supervise(procs, launched, args.respawn)
    except _Stop as exc:
        print(f"graph: {exc} received; stopping every node", flush=True)
        return 0
    finally:
        for sig in previous:
            signal.signal(sig, lambda *_: print("graph: still stopping the nodes", flush=True))
        procs.stop_all(last=(RECORDER,))
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _supervise(procs: Processes, launched: dict[str, tuple[NodeSpec, list[Path]]],
               respawn: bool) -> int:
    """Report nodes that exit, start them again with ``respawn``; return when the
    simulator exits (exit code 1)."""
    restart_at: dict[str, float] = {}
    while True:
        time.sleep(SUPERVISE_PERIOD)
        child = procs.exited()
        if child is not None:
            procs.children.remove(child)
            print(f"graph: {child.name} exited with code {child.proc.returncode}; see "
                  f"{child.log}:\n{child.tail(5)}", file=sys.stderr, flush=True)
            if child.name == SIM:
                print("graph: the simulator is gone; stopping", file=sys.stderr, flush=True)
                return 1
            if respawn:
                restart_at[child.name] = time.monotonic() + RESPAWN_DELAY
            else:
                print(f"graph: running without {child.name}; the simulator's watchdog holds "
                      f"the robot", file=sys.stderr, flush=True)
        for name, when in list(restart_at.items()):
            if time.monotonic() >= when:
                del restart_at[name]
                child = procs.start_node(*launched[name])
                print(f"graph: restarted {name} (pid {child.proc.pid})", flush=True)


def main(argv: list[str] | None = None) -> int:
    return exit_code(run, build_parser().parse_args(argv), "graph")
