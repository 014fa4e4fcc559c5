"""``usm_sweep``: a parameter study, the Cartesian product of node parameters, in parallel.

    usm_sweep SCENARIO --grid NODE.PARAM=V1,V2,... [--grid ...] [--repeat N] --out DIR
              [--workers N] [--ray ADDRESS] [--keep-bags]
    usm_sweep --study STUDY.yaml --out DIR [--workers N] [--ray ADDRESS]

Each run is one ``usm_run_scenario SCENARIO --composed --set ...`` (lockstep, so a
run's metrics depend only on its parameters), in its own ROS domain (the runner
claims a free one), into ``DIR/runs/<id>``. ``--workers N`` runs N at a time on
this machine; ``--ray ADDRESS`` hands each run to a Ray cluster as a task that
starts the same runner on whichever host has a free CPU and returns its
metrics.json (and the bag with ``--keep-bags``); ``--ray local`` starts a Ray
instance on this machine. Ray is imported only then.

A run counts as done when ``DIR/runs/<id>/metrics.json`` exists with the same
parameters (``sweep_params.json``): a sweep started again with the same ``--out``
runs only what is missing, and a failed run is reported, recorded as failed and
does not stop the others. Progress after every run: done, failed, running, ETA.

Output: ``DIR/results.csv`` (run, status, the parameters, then every metric,
per-CAP mappings flattened to ``min_cap_distance.cap_head``), and plots in
``DIR/plots/`` (:mod:`usm_bringup.sweep_plots`). A study file is a YAML
mapping ``{scenario, grid: {NODE.PARAM: [values]}, repeat}``.
"""
from __future__ import annotations

import argparse
import csv
import itertools
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from usm_msgs_py.cli_types import count
from usm_msgs_py.scenario import ScenarioError, parse_yaml
from usm_msgs_py.stop_watchdog import arm_stop_watchdog, disarm_stop_watchdog

from .errors import RunError
from .params import parse_override

RUN_TIMEOUT = 3600.0          # s wall for one run before it is counted as failed
WALL_CLOCK_METRICS = ("wall_time", "real_time_factor")   # differ between identical runs


@dataclass(frozen=True)
class Run:
    """One point of the grid: its id and its ``--set`` overrides (NODE.PARAM -> value)."""
    index: int
    params: dict[str, Any]
    repeat: int = 0

    @property
    def id(self) -> str:
        return f"run_{self.index:03d}"

    def overrides(self) -> list[str]:
        return [f"{key}={json.dumps(value)}" for key, value in self.params.items()]


@dataclass
class Outcome:
    run: Run
    status: str                       # "done", "failed", "skipped" (done before)
    metrics: dict[str, Any] = field(default_factory=dict)
    why: str = ""
    seconds: float = 0.0


def split_values(text: str) -> list[str]:
    """``"1,2,[0.5, 1]"`` -> ``["1", "2", "[0.5, 1]"]``: commas inside brackets stay."""
    items, depth, current = [], 0, ""
    for ch in text:
        depth += 1 if ch in "[{" else -1 if ch in "]}" else 0
        if ch == "," and depth == 0:
            items.append(current.strip())
            current = ""
        else:
            current += ch
    items.append(current.strip())
    return items


def parse_grid(items: list[str]) -> dict[str, list[Any]]:
    """``["NODE.PARAM=V1,V2", ...]`` -> {NODE.PARAM: [values]}; each value checked like
    ``--set`` (RunError, code 2)."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not raw.strip():
            raise RunError(f"--grid {item!r}: expected NODE.PARAM=V1,V2,...", 2)
        if key in grid:
            raise RunError(f"--grid {key}: given twice", 2)
        grid[key] = [_checked_value(key, text, f"--grid {item!r}") for text in split_values(raw)]
    if not grid:
        raise RunError("give at least one --grid NODE.PARAM=V1,V2,...", 2)
    return grid


def _checked_value(key: str, text: str, where: str) -> Any:
    """The value of ``NODE.PARAM=text``, checked as ``--set`` checks it; RunError names ``where``."""
    return parse_override(f"{key}={text}", where)[2]


def grid_runs(grid: dict[str, list[Any]], repeat: int = 1) -> list[Run]:
    """The Cartesian product of the grid, in order (the last key varies fastest),
    each point ``repeat`` times."""
    runs = []
    for values in itertools.product(*grid.values()):
        for r in range(repeat):
            runs.append(Run(len(runs), dict(zip(grid, values)), r))
    return runs


def load_study(path: Path) -> tuple[str, dict[str, list[Any]], int]:
    """(scenario, grid, repeat) of a study file; RunError (code 2) names the field."""
    try:
        data = parse_yaml(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError, ScenarioError) as exc:
        raise RunError(f"{path}: cannot read the study: {exc}", 2) from None
    if not isinstance(data, dict) or set(data) - {"scenario", "grid", "repeat", "description"} \
            or "scenario" not in data or not isinstance(data.get("grid"), dict):
        raise RunError(f"{path}: a study is {{scenario, grid: {{NODE.PARAM: [values]}}, "
                       f"repeat, description}}", 2)
    grid = {}
    for key, values in data["grid"].items():
        if not isinstance(values, list) or not values:
            raise RunError(f"{path}: grid.{key}: must be a non-empty list of values", 2)
        grid[key] = [_checked_value(key, json.dumps(v), f"{path}: grid.{key}") for v in values]
    repeat = data.get("repeat", 1)
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise RunError(f"{path}: repeat: must be a whole number >= 1, got {repeat!r}", 2)
    return str(data["scenario"]), grid, repeat


# -- running ----------------------------------------------------------------------------
def runner_command(scenario: str, run: Run, out: Path) -> list[str]:
    exe = Path(sys.executable).parent / "usm_run_scenario"
    argv = [str(exe), scenario, "--out", str(out), "--composed"]
    for item in run.overrides():
        argv += ["--set", item]
    return argv


def run_locally(scenario: str, run: Run, out: Path) -> Outcome:
    """One run as a subprocess in its own ROS domain (the runner claims one)."""
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    started = time.monotonic()
    log = out.parent / f"{run.id}.log"
    with open(log, "w") as f:
        try:
            proc = subprocess.run(runner_command(scenario, run, out), env=env, stdout=f,
                                  stderr=subprocess.STDOUT, timeout=RUN_TIMEOUT)
            code = proc.returncode
        except subprocess.TimeoutExpired:
            code = None
    seconds = time.monotonic() - started
    metrics_file = out / "metrics.json"
    if code == 0 and metrics_file.is_file():
        return Outcome(run, "done", json.loads(metrics_file.read_text()), seconds=seconds)
    tail = log.read_text(errors="replace").strip().splitlines()[-1:] or [""]
    why = f"timed out after {RUN_TIMEOUT:.0f} s" if code is None else f"exit code {code}"
    return Outcome(run, "failed", why=f"{why}: {tail[0]} (log {log})", seconds=seconds)


def _ray_task(scenario_name: str, scenario_text: str | None, run: Run,
              keep_bag: bool) -> tuple[Outcome, bytes | None]:
    """On a Ray worker: the same runner in a scratch folder; the outcome and the bag
    (a .tar) when asked."""
    with tempfile.TemporaryDirectory(prefix="usm_sweep_") as scratch:
        scratch = Path(scratch)
        scenario = scenario_name
        if scenario_text is not None:           # a file of the driver's: ship its text
            scenario = str(scratch / "scenario.yaml")
            Path(scenario).write_text(scenario_text)
        outcome = run_locally(scenario, run, scratch / run.id)
        bag = None
        if keep_bag and outcome.status == "done":
            bag = Path(shutil.make_archive(str(scratch / "bag"), "tar", scratch / run.id / "bag"))
            bag = bag.read_bytes()
        if outcome.status == "failed":
            log = scratch / f"{run.id}.log"
            outcome.why += "\n" + "\n".join(log.read_text(errors="replace").splitlines()[-15:])
        return outcome, bag


class Sweep:
    """Runs the missing runs of a grid into ``out`` and writes the table."""

    def __init__(self, scenario: str, runs: list[Run], out: Path, workers: int = 1,
                 ray_address: str | None = None, keep_bags: bool = False,
                 progress: Callable[[str], None] = print) -> None:
        self.scenario, self.runs, self.out = scenario, runs, out
        self.workers, self.ray_address, self.keep_bags = workers, ray_address, keep_bags
        self.progress = progress
        self._lock = threading.Lock()

    def _done_before(self, run: Run) -> Outcome | None:
        folder = self.out / "runs" / run.id
        params = folder / "sweep_params.json"
        metrics = folder / "metrics.json"
        if metrics.is_file() and params.is_file() and \
                json.loads(params.read_text()) == {"params": run.params, "repeat": run.repeat}:
            return Outcome(run, "skipped", json.loads(metrics.read_text()))
        return None

    def execute(self) -> list[Outcome]:
        (self.out / "runs").mkdir(parents=True, exist_ok=True)
        outcomes: dict[int, Outcome] = {}
        todo = []
        for run in self.runs:
            done = self._done_before(run)
            if done is not None:
                outcomes[run.index] = done
            else:
                todo.append(run)
        self.progress(f"sweep: {len(self.runs)} runs, {len(outcomes)} done before, "
                      f"{len(todo)} to run with {self.workers} worker(s)"
                      + (f" on Ray ({self.ray_address})" if self.ray_address else ""))
        if todo:
            submit = self._ray_submitter() if self.ray_address else self._local_submitter()
            self._run_all(todo, submit, outcomes)
        ordered = [outcomes[run.index] for run in self.runs]
        write_results(self.out / "results.csv", ordered)
        return ordered

    def _prepare(self, run: Run) -> Path:
        folder = self.out / "runs" / run.id
        if folder.exists():
            shutil.rmtree(folder)              # an unfinished run of an earlier sweep
        return folder

    def _record(self, outcome: Outcome) -> None:
        folder = self.out / "runs" / outcome.run.id
        if outcome.status == "done":
            folder.mkdir(parents=True, exist_ok=True)
            (folder / "metrics.json").write_text(json.dumps(outcome.metrics, indent=2) + "\n")
            (folder / "sweep_params.json").write_text(json.dumps(
                {"params": outcome.run.params, "repeat": outcome.run.repeat}) + "\n")

    def _local_submitter(self):
        pool = ThreadPoolExecutor(max_workers=self.workers)

        def submit(run: Run) -> Future:
            return pool.submit(run_locally, self.scenario, run, self._prepare(run))
        return submit

    def _ray_submitter(self):
        import ray
        if not ray.is_initialized():
            ray.init(address=None if self.ray_address == "local" else self.ray_address,
                     include_dashboard=False, log_to_driver=False)
        task = ray.remote(num_cpus=1)(_ray_task)
        path = Path(self.scenario)
        text = path.read_text() if path.suffix in (".yaml", ".yml") and path.is_file() else None
        pool = ThreadPoolExecutor(max_workers=self.workers)

        def fetch(run: Run) -> Outcome:
            outcome, bag = ray.get(task.remote(self.scenario, text, run, self.keep_bags))
            folder = self._prepare(run)
            if bag is not None:
                folder.mkdir(parents=True)
                archive = folder / "bag.tar"
                archive.write_bytes(bag)
                shutil.unpack_archive(archive, folder / "bag")
                archive.unlink()
            return outcome

        def submit(run: Run) -> Future:
            return pool.submit(fetch, run)
        return submit

    def _run_all(self, todo: list[Run], submit, outcomes: dict[int, Outcome]) -> None:
        started = time.monotonic()
        pending = list(todo)
        running: dict[Future, Run] = {}
        finished = failed = 0
        while pending or running:
            while pending and len(running) < self.workers:
                run = pending.pop(0)
                running[submit(run)] = run
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                run = running.pop(future)
                outcome = future.result()
                outcomes[run.index] = outcome
                self._record(outcome)
                finished += 1
                failed += outcome.status == "failed"
                if outcome.status == "failed":
                    self.progress(f"sweep: {run.id} {run.params} FAILED: {outcome.why}")
                elapsed = time.monotonic() - started
                eta = elapsed / finished * (len(pending) + len(running))   # wall per finished run
                self.progress(f"sweep: {finished}/{len(todo)} done ({failed} failed), "
                              f"{len(running)} running, {len(pending)} waiting; "
                              f"wall {elapsed:.0f} s, ETA {eta:.0f} s")


# -- the table ---------------------------------------------------------------------------
NOT_METRICS = ("bag", "topics", "null_reasons")     # where the run is, what it recorded, why


def flat_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """Scalar metrics, per-CAP mappings flattened (``min_cap_distance.cap_head``); lists,
    the bag's path and the reasons for nulls left out (each run's metrics.json has them)."""
    out = {}
    for key, value in metrics.items():
        if key in NOT_METRICS:
            continue
        if isinstance(value, dict):
            out |= {f"{key}.{k}": v for k, v in value.items() if not isinstance(v, (dict, list))}
        elif isinstance(value, (int, float, str)) or value is None:
            out[key] = value
    return out


def write_results(path: Path, outcomes: list[Outcome]) -> None:
    params = list(dict.fromkeys(k for o in outcomes for k in o.run.params))
    metrics = list(dict.fromkeys(k for o in outcomes for k in flat_metrics(o.metrics)))
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["run", "repeat", "status", *params, *metrics])
        for o in outcomes:
            flat = flat_metrics(o.metrics)
            status = "done" if o.status == "skipped" else o.status
            writer.writerow([o.run.id, o.run.repeat, status,
                             *[json.dumps(o.run.params.get(p)) for p in params],
                             *["" if flat.get(m) is None else flat[m] for m in metrics]])



# -- command line ------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sweep.sh", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", nargs="?", help="scenario YAML file or shipped name")
    p.add_argument("--study", type=Path, help="a study file instead of SCENARIO and --grid")
    p.add_argument("--grid", action="append", default=[], metavar="NODE.PARAM=V1,V2,...")
    p.add_argument("--repeat", type=count, default=None, help="runs per grid point (1)")
    p.add_argument("--out", type=Path, required=True, help="sweep folder (reused to resume)")
    p.add_argument("--workers", type=count, default=1, help="runs at a time (1)")
    p.add_argument("--ray", metavar="ADDRESS", default=None,
                   help="run on a Ray cluster (ADDRESS of its head, or 'local' for one here)")
    p.add_argument("--keep-bags", action="store_true", help="with --ray: bring the bags back")
    p.add_argument("--no-plots", action="store_true", help="the table only")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    arm_stop_watchdog(1.9, "sweep.sh")
    try:
        if args.study is not None:
            if args.scenario or args.grid:
                raise RunError("give --study or SCENARIO with --grid, not both", 2)
            scenario, grid, repeat = load_study(args.study)
            repeat = args.repeat or repeat
        else:
            if not args.scenario:
                raise RunError("give SCENARIO and --grid, or --study FILE", 2)
            scenario, grid, repeat = args.scenario, parse_grid(args.grid), args.repeat or 1
        from usm_sim.scenarios import open_scenario
        try:
            open_scenario(scenario)
        except ScenarioError as exc:
            raise RunError(f"invalid scenario: {exc}", 2) from None
        outcomes = Sweep(scenario, grid_runs(grid, repeat), args.out, args.workers, args.ray,
                         args.keep_bags).execute()
    except RunError as exc:
        print(f"sweep: error: {exc}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        # not stuck: the runners got the Ctrl-C too and stop in about 1.5 s each (their own
        # stop watchdogs bound it); the worker threads that wait for them end with them
        disarm_stop_watchdog()
        print(f"sweep: interrupted; the finished runs are kept in {args.out / 'runs'}: start "
              f"it again with the same --out to run the rest", file=sys.stderr)
        return 130
    failed = [o for o in outcomes if o.status == "failed"]
    print(f"sweep: table {args.out / 'results.csv'} ({len(outcomes)} runs, {len(failed)} failed)")
    if not args.no_plots:
        from .sweep_plots import plot_sweep
        for figure in plot_sweep(args.out / "results.csv", list(grid), args.out / "plots"):
            print(f"sweep: plot {figure}")
    return 1 if failed else 0
