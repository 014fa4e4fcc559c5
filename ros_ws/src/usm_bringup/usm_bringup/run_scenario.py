"""``usm_run_scenario``: run one scenario end to end, record it, analyse it.

    usm_run_scenario SCENARIO --out DIR [--set NODE.PARAM=VALUE ...] [--realtime] [--composed]

SCENARIO is a YAML file or the name of a shipped scenario. The run
(``docs/architecture.md`` explains the lockstep tick and the start-up gate):

1. validate the scenario; write ``DIR/params/<node>.yaml`` for every node of
   its graph (:mod:`.graph`) from the layers of :mod:`.params`;
2. publish the path or goal latched from the watcher node (:mod:`.watcher`);
3. start the recorder (bag in ``DIR/bag``), the simulator paused, then the
   controllers downstream first, each once the previous one's output has a
   publisher (:mod:`.processes`; with ``--composed`` all in one process,
   ``usm_composed``); every node gets ``use_sim_time:=true``;
4. release the simulator once the recorder has recorded a message of every
   publisher (:mod:`.startup_gate`);
5. watch until a stop condition (:mod:`.stop_conditions`), printing progress;
   freeze the simulator, let the recorder catch up, stop every process
   (SIGINT to its group, SIGKILL after a timeout), also when a node exits
   early or the runner gets SIGINT/SIGTERM;
6. analyse the bag into ``DIR`` (metrics.json, plots/) up to the stop tick,
   so lockstep runs' metrics are identical.

Exit codes: 0 run completed and analysed; 1 a node failed, the run stalled
or the analysis failed; 2 bad arguments or scenario, or a node of the mode
does not exist yet; 130/143 interrupted by SIGINT/SIGTERM.

The environment is isolated like the tests' (:mod:`.environment`).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from usm_msgs_py import contract
from usm_msgs_py.cli_types import seconds
from usm_msgs_py.scenario import Scenario, ScenarioError
from usm_msgs_py.stop_watchdog import arm_stop_watchdog, disarm_stop_watchdog
from usm_msgs_py.usm_recorder import DEFAULT_TOPICS

from .environment import ros_environment
from .errors import RunError, exit_code
from .graph import COMPOSED, FOXGLOVE, NODES, RECORDER, SIM, Graph, graph_of, missing_nodes
from .params import node_parameters, parse_overrides, write_params_file
from .processes import SUPERVISOR_STOP_GRACE, Processes
from .startup_gate import recorder_missing
from .stop_conditions import first_stop
from .watcher import Watcher

PROGRESS_PERIOD = 5.0        # s wall between progress lines
SETTLE_PERIOD = 1.5          # s wall between two looks at the bag: longer than a recorder flush
SETTLE_TIMEOUT = 15.0        # s wall at most for the recorder to catch up once the simulator froze


# -- the run -------------------------------------------------------------------------------------
class _Interrupted(Exception):
    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _scenario_and_graph(args: argparse.Namespace) -> tuple[Scenario, Graph]:
    """The validated scenario and its graph; RunError (code 2) for bad input or a node
    of the mode that is not installed."""
    from usm_sim.scenarios import open_scenario

    from .scenario_checks import check_geometry

    try:
        scenario = open_scenario(args.scenario)
        check_geometry(scenario)
    except ScenarioError as exc:
        raise RunError(f"invalid scenario: {exc}", 2) from None
    if args.foxglove and not args.realtime:
        raise RunError("--foxglove needs --realtime: a viewer of a lockstep run would see it "
                       "flash by", 2)
    graph = graph_of(scenario)
    missing = missing_nodes(graph)
    if missing:
        names = ", ".join(f"{NODES[n].executable} ({NODES[n].module})" for n in missing)
        raise RunError(f"mode {scenario.mode!r} needs node(s) that do not exist yet: {names}", 2)
    return scenario, graph


def _run_parameters(args: argparse.Namespace, scenario: Scenario, graph: Graph,
                    out: Path) -> tuple[dict[str, dict[str, Any]], Path]:
    """Every node's parameters for this run (:mod:`.params`, the bag in ``out/bag`` and
    the simulator paused), and the bag folder; ``out/params`` is created."""
    params = node_parameters(scenario, parse_overrides(args.set), graph.nodes(),
                             extra={RECORDER: {"output": str(out / "bag")}})
    recorder = params[RECORDER]
    bag = Path(recorder["output"]).resolve()
    recorder["output"] = str(bag)
    if bag.exists():
        raise RunError(f"{bag} exists already; choose a fresh --out folder", 2)
    (out / "params").mkdir(parents=True, exist_ok=True)
    if not isinstance(recorder.get("topics", DEFAULT_TOPICS), list):
        raise RunError(f"usm_recorder.topics: must be a list of topics, got "
                       f"{recorder['topics']!r}", 2)
    # The simulator starts paused: it publishes the description and re-publishes the
    # t_0 state, so nothing runs before the controllers are up and the recorder has
    # recorded every node's publishers.
    params[SIM].update(scenario=str(Path(scenario.source).resolve()), paused=True,
                       expected_commands=[contract.THRUST_CMD, contract.JOINT_CMD])
    if args.realtime:
        params[SIM]["mode"] = "realtime"
    return params, bag


def run(args: argparse.Namespace) -> int:
    scenario, graph = _scenario_and_graph(args)
    out = Path(args.out).resolve()
    params, bag = _run_parameters(args, scenario, graph, out)
    files = {name: out / "params" / f"{name}.yaml" for name in graph.nodes()}
    for name, path in files.items():
        write_params_file(path, name, params[name])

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
    arm_stop_watchdog(SUPERVISOR_STOP_GRACE, "run_scenario")
    procs = Processes(env, out)
    watcher = None
    wall_start = time.monotonic()
    try:
        watcher = Watcher(scenario)
        controllers = graph.controllers
        if args.composed:
            order = [RECORDER, SIM, *reversed(controllers)]
            procs.start_node(COMPOSED, [files[n] for n in order],
                             [a for n in order for a in graph.ros_args(n)], nodes=order)
        else:
            procs.start_node(NODES[RECORDER], [files[RECORDER]])
            _wait_for(lambda: watcher.has_subscriber(_latched_topic(scenario), RECORDER),
                      watcher, procs, args.startup_timeout, "the recorder to subscribe")
            procs.start_node(NODES[SIM], [files[SIM]])
        # Downstream first: a node's outputs have their subscriber before it starts.
        for name in reversed(controllers):
            if not args.composed:
                procs.start_node(NODES[name], [files[name]], graph.ros_args(name))
            _wait_for(lambda name=name: watcher.has_publisher(graph.ready_topic(name), name),
                      watcher, procs, args.startup_timeout, f"{name} to come up")
        def missing() -> list[str]:
            return recorder_missing(watcher.recorder, graph.nodes(), _latched_topic(scenario),
                                    graph)

        _wait_for(lambda: not missing(), watcher, procs, args.startup_timeout,
                  lambda: f"the recorder to record a message of every publisher (still "
                          f"missing: {', '.join(missing())})")
        error = watcher.set_sim_parameter("paused", False)
        if error is not None:
            raise RunError(f"could not release the paused simulator: {error}")
        if args.foxglove:
            viewer = procs.start_node(FOXGLOVE, [])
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
        procs.stop_all(last=(RECORDER,))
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


def recorded_counts(bag: Path) -> dict[str, int] | None:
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
        recorded = recorded_counts(bag)
        return None if recorded is None else {t: n for t, n in recorded.items() if t != contract.STATUS}

    deadline = time.monotonic() + timeout
    last = counts()
    while time.monotonic() < deadline:
        time.sleep(SETTLE_PERIOD)
        now = counts()
        if now == last:
            return
        last = now


def _latched_topic(scenario: Scenario) -> str:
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
                               f"simulator; see {procs.log_dir / (SIM + '.log')}")
        else:
            stop = first_stop(scenario, sim, watcher.goal_reached, watcher.path_complete_ns)
            if stop is not None:
                stamp, why = stop
                return why, stamp
            if now - last_advance > args.stall_timeout:
                raise RunError(f"simulated time stuck at {sim / 1e9:.3f} s for "
                               f"{args.stall_timeout:.0f} s wall; see the logs in {procs.log_dir}")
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
    return exit_code(run, build_parser().parse_args(argv), "run_scenario")


if __name__ == "__main__":
    sys.exit(main())
