"""usm_bringup.sweep (scripts/sweep.sh): parallel lockstep runs give the table of serial
ones, locally and on a local Ray instance; a sweep resumes; a failed run is reported."""
from __future__ import annotations

import csv
import json
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from conftest import REPO
from usm_bringup.errors import RunError
from usm_bringup.sweep import grid_runs, parse_grid, split_values
from usm_bringup.sweep_plots import pareto_front
from usm_sim.scenarios import scenarios_dir

GRID = ["wlos_guidance.look_ahead=2.0,4.0", "configuration_controller.k_ik=0.3,0.6"]


def test_values_split_at_top_level_commas_only():
    assert split_values("1,2,[0.5, 1],{a: 1}") == ["1", "2", "[0.5, 1]", "{a: 1}"]


def test_grid_is_the_cartesian_product_last_key_fastest():
    grid = parse_grid(GRID)
    assert grid == {"wlos_guidance.look_ahead": [2.0, 4.0], "configuration_controller.k_ik": [0.3, 0.6]}
    runs = grid_runs(grid, repeat=2)
    assert [r.id for r in runs][:2] == ["run_000", "run_001"] and len(runs) == 8
    assert runs[2].params == {"wlos_guidance.look_ahead": 2.0, "configuration_controller.k_ik": 0.6}
    assert runs[1].repeat == 1 and runs[1].params == runs[0].params
    for bad, why in [(["look_ahead=1"], "expected NODE.PARAM"), (["wlos.x=1"], "unknown node"),
                     (["wlos_guidance.x="], "expected"),
                     (["wlos_guidance.x={a: 1}"], "must be a bool")]:
        with pytest.raises(RunError, match=why):
            parse_grid(bad)


def test_pareto_front_keeps_the_undominated_points():
    points = [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0), (2.0, 3.0)]
    assert pareto_front(points) == [0, 1, 4, 3]


def _scenario(tmp_path: Path) -> Path:
    data = yaml.safe_load((scenarios_dir() / "straight_line.yaml").read_text())
    data.update(duration=1.5)
    data.pop("stop", None)
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _sweep(scenario: Path, out: Path, *extra: str, grid=GRID) -> tuple[subprocess.CompletedProcess, float]:
    argv = [str(REPO / "scripts" / "sweep.sh"), str(scenario), "--out", str(out), *extra]
    for g in grid:
        argv += ["--grid", g]
    started = time.monotonic()
    done = subprocess.run(argv, capture_output=True, text=True, timeout=900)
    return done, time.monotonic() - started


def _table(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in ("wall_time", "real_time_factor")}
                for row in csv.DictReader(f)]


@pytest.mark.integration
def test_parallel_and_ray_sweeps_give_the_serial_table_and_a_sweep_resumes(tmp_path):
    scenario = _scenario(tmp_path)
    serial, t1 = _sweep(scenario, tmp_path / "serial", "--workers", "1")
    assert serial.returncode == 0, serial.stdout + serial.stderr
    parallel, t2 = _sweep(scenario, tmp_path / "parallel", "--workers", "2")
    assert parallel.returncode == 0, parallel.stdout + parallel.stderr
    print(f"4-run sweep: 1 worker {t1:.1f} s, 2 workers {t2:.1f} s")
    table = _table(tmp_path / "serial")
    assert len(table) == 4 and all(r["status"] == "done" for r in table)
    assert table == _table(tmp_path / "parallel")                # bit-identical metrics
    assert "ETA" in parallel.stdout and "4/4 done (0 failed)" in parallel.stdout
    assert (tmp_path / "parallel" / "plots" / "pareto.png").is_file()
    assert (tmp_path / "parallel" / "plots" / "heatmap_path_deviation_integral.png").is_file()
    # resume: only the missing run runs again, and the table is the same
    (tmp_path / "parallel" / "runs" / "run_002" / "metrics.json").unlink()
    again, _ = _sweep(scenario, tmp_path / "parallel", "--workers", "2")
    assert again.returncode == 0 and "3 done before, 1 to run" in again.stdout, again.stdout
    assert _table(tmp_path / "parallel") == table
    # the same sweep as Ray tasks on a Ray instance on this machine
    on_ray, _ = _sweep(scenario, tmp_path / "ray", "--workers", "2", "--ray", "local")
    assert on_ray.returncode == 0, on_ray.stdout + on_ray.stderr
    assert _table(tmp_path / "ray") == table


@pytest.mark.integration
def test_a_failed_run_is_reported_and_does_not_stop_the_sweep(tmp_path):
    done, _ = _sweep(_scenario(tmp_path), tmp_path / "s", "--workers", "2",
                     grid=["wlos_guidance.look_ahead=2.0,1000.0"])      # 1000: beyond its range
    assert done.returncode == 1
    assert "run_001 {'wlos_guidance.look_ahead': 1000.0} FAILED" in done.stdout
    rows = _table(tmp_path / "s")
    assert [r["status"] for r in rows] == ["done", "failed"]
    assert json.loads(rows[1]["wlos_guidance.look_ahead"]) == 1000.0


def test_study_files_are_checked(tmp_path):
    from usm_bringup.sweep import load_study
    for study in sorted((REPO / "studies").glob("*.yaml")):
        scenario, grid, repeat = load_study(study)
        assert grid and repeat >= 1 and (scenarios_dir() / f"{scenario}.yaml").is_file()
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario: straight_line\ngrid: {wlos_guidance.look_ahead: []}\n")
    with pytest.raises(RunError, match="non-empty list"):
        load_study(bad)


@pytest.mark.integration
def test_ctrl_c_stops_a_sweep_and_keeps_what_is_done(tmp_path):
    import os
    import signal
    argv = [str(REPO / "scripts" / "sweep.sh"), str(_scenario(tmp_path)), "--out",
            str(tmp_path / "s"), "--workers", "2", "--grid", "wlos_guidance.look_ahead=2.0,3.0,4.0"]
    sweep = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                             start_new_session=True)
    deadline = time.monotonic() + 120
    while not list((tmp_path / "s" / "runs").glob("run_00*/bag")):
        assert time.monotonic() < deadline, "no run started"
        time.sleep(0.2)
    os.killpg(sweep.pid, signal.SIGINT)          # as Ctrl-C in a terminal does
    output, _ = sweep.communicate(timeout=60)
    assert sweep.returncode == 130, output
    assert "start it again with the same --out" in output and "Traceback" not in output
