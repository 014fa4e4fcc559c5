"""Whole node graph in lockstep: simulated seconds per wall-clock second.

Runs ``waypoint_navigation`` through the scenario runner for a bounded
simulated time, the recorder on, in both modes: every node its own process
(simulator, WLOS guidance, configuration controller, dynamic controller,
thrust allocation, recorder), and ``--composed`` (all of them in one process
on one executor). Reports the real-time factor the analysis derives from the
run, and the wall time of the whole run including start-up and shutdown;
and, for one process per node, each process's CPU time per control tick
(``cpu_ms_per_tick_<node>``, from the runner's ``cpu.json``).
"""
from __future__ import annotations

import json
import pathlib
import re
import subprocess
import sys
import tempfile
import time

import yaml

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from run import Figure  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]
SIM_SECONDS = 40.0


def measure() -> list[Figure]:
    separate_rtf, separate_wall, cpu = _run()
    composed_rtf, composed_wall, _ = _run("--composed")
    unit = f"s (for {SIM_SECONDS:g} s simulated, with start-up)"
    ticks = max(cpu["ticks"], 1)
    return [Figure("graph_real_time_factor", separate_rtf, "sim_s/wall_s"),
            Figure("graph_run_wall_time", separate_wall, unit),
            Figure("graph_composed_real_time_factor", composed_rtf, "sim_s/wall_s"),
            Figure("graph_composed_run_wall_time", composed_wall, unit),
            *(Figure(f"cpu_ms_per_tick_{name}", 1e3 * seconds / ticks, "ms")
              for name, seconds in cpu["cpu_seconds"].items())]


def _run(*extra: str) -> tuple[float, float, dict]:
    from usm_sim.scenarios import resolve_scenario
    scenario = yaml.safe_load(resolve_scenario("waypoint_navigation").read_text())
    scenario.update(name="waypoint_navigation_bench", duration=SIM_SECONDS)
    scenario.pop("stop", None)
    with tempfile.TemporaryDirectory(prefix="bench_graph_") as tmp:
        tmp = pathlib.Path(tmp)
        path = tmp / "scenario.yaml"
        path.write_text(yaml.safe_dump(scenario))
        start = time.monotonic()
        proc = subprocess.run([str(REPO / "scripts" / "run_scenario.sh"), str(path),
                               "--out", str(tmp / "run"), *extra], capture_output=True, text=True)
        wall = time.monotonic() - start
        if proc.returncode != 0:
            raise RuntimeError(f"run_scenario failed ({proc.returncode}):\n{proc.stdout[-2000:]}"
                               f"\n{proc.stderr[-2000:]}")
        metrics = json.loads((tmp / "run" / "metrics.json").read_text())
        cpu = json.loads((tmp / "run" / "cpu.json").read_text())
    rtf = metrics.get("real_time_factor")
    if rtf is None:   # bag stamped with simulated time: the runner's last progress line
        rates = re.findall(r"real-time factor\s+([0-9.]+)", proc.stdout)
        rtf = float(rates[-1]) if rates else metrics["sim_time"] / wall
    return float(rtf), wall, cpu
