"""usm_bringup.reproduce (scripts/reproduce.sh, reproduce_ca.sh): the thesis's numbers, the
tables built from made-up metrics, and the runs a command line plans; no run is started."""
from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import pytest

from conftest import REPO
from usm_bringup import reproduce
from usm_bringup.reproduce import (
    CA_SCENARIOS,
    CA_THESIS,
    ILOS_OVERRIDES,
    TABLE_5_1_GAINS,
    TABLE_5_2,
    THESIS_STEADY_STATE,
    ca_row,
    ca_table,
    cc_table,
    currents_table,
    goal_stop,
    parse_args,
    percent,
    plan,
    write_ca_table,
    write_cc_table,
    write_currents_table,
)

RUNNER = str(Path(sys.executable).parent / "usm_run_scenario")
RENDER = str(Path(sys.executable).parent / "usm_render")
CC_HEADER = ("| metric | CC disabled | CC active | active/disabled [%] | thesis: disabled, active, % |\n"
             "|---|---|---|---|---|\n")
CURRENTS_HEADER = ("| scenario | guidance | path deviation [m s] | thruster actuation [N s] | "
                   "steady-state error [m] | crab angle [deg] |\n|---|---|---|---|---|---|\n")
CA_HEADER = ("| scenario | goal reached (t [s]) | dist. to goal at the stop [m] | min dist. head / "
             "base / tail [m] | whole-body min [m] | contacts | thesis |\n|---|---|---|---|---|---|---|\n")
STOP = ("run_scenario: stopped: end-effector within 0.2 m of the goal (0.198 m) at t = 34.75 s "
        "(wall 9.1 s); stopping nodes\n")


# -- the thesis's numbers, as the shell scripts printed and passed them ---------------------

def test_table_5_2_is_the_thesis_s():
    assert {k: (v.disabled, v.active) for k, v in TABLE_5_2.items()} == {
        "path_deviation_integral": (162.3, 130.6), "thruster_actuation_integral": (2811.7, 2403.9)}
    assert THESIS_STEADY_STATE == "< 0.01"


def test_table_5_1_gains_and_ilos_overrides_are_the_scripts():
    assert TABLE_5_1_GAINS.overrides() == ["dynamic_controller.kp=[0.5, 0.5, 0.5, 0.13, 0.12, 0.12]",
                                           "dynamic_controller.ki=[0.0, 0.0, 0.0, 0.13, 0.13, 0.13]"]
    assert ILOS_OVERRIDES == ("wlos_guidance.integral_gain=0.25",
                              "dynamic_controller.kp=[2.0, 0.0, 2.0, 1.0, 1.0, 1.0]",
                              "dynamic_controller.ki=[1.5, 0.0, 1.5, 0.6, 0.6, 0.6]")


def test_section_5_4_statements_and_scenarios_are_the_scripts():
    assert CA_SCENARIOS == ("single_obstacle_head_only", "single_obstacle_all_caps", "gain_low",
                            "gain_high", "arbitrary_obstacle", "cluttered")
    assert CA_THESIS == {
        "single_obstacle_head_only": "goal reached, no collision; rear much closer than R_o = 1",
        "single_obstacle_all_caps": "goal reached, no collision; all CAPs keep about R_o = 1",
        "gain_low": "closest end-effector distance 0.99 m (R_o = 2)",
        "gain_high": "closest end-effector distance 1.54 m (R_o = 2)",
        "arbitrary_obstacle": "goal reached; all CAPs keep R_o = 1",
        "cluttered": "goal reached, no collision; some CAPs fairly close (R_o = 0.5)",
    }


def test_thesis_ratios():
    assert percent(130.6, 162.3) == pytest.approx(80.468, abs=1e-3)
    assert percent(2403.9, 2811.7) == pytest.approx(85.496, abs=1e-3)
    assert percent(2500.0, 2000.0) == 125.0


# -- tables from made-up metrics ---------------------------------------------------------

DISABLED = {"path_deviation_integral": 100.0, "thruster_actuation_integral": 2000.0,
            "steady_state_path_error": 0.01234, "sim_time": 260.44}
ENABLED = {"path_deviation_integral": 80.0, "thruster_actuation_integral": 2500.0,
           "steady_state_path_error": None, "sim_time": 258.66}
CC_EXPECTED = CC_HEADER + (
    "| Path deviation [m s] | 100.0 | 80.0 | 80.0 | 162.3, 130.6, 80.5 |\n"
    "| Thruster actuation [N s] | 2000.0 | 2500.0 | 125.0 | 2811.7, 2403.9, 85.5 |\n"
    "| Steady-state path error after the last turn [m] | 0.0123 | never settled | | < 0.01 |\n"
    "| Simulated time [s] | 260.4 | 258.7 | | |")


def test_cc_table():
    assert cc_table(DISABLED, ENABLED) == CC_EXPECTED


CURRENTS = {
    ("straight_line_current", "los"): {"path_deviation_integral": 1.24, "thruster_actuation_integral": 4563.6,
                                       "steady_state_path_error": 0.00294, "steady_state_crab_angle": -0.002},
    ("straight_line_current", "ilos"): {"path_deviation_integral": 30.2, "thruster_actuation_integral": 888.4,
                                        "steady_state_path_error": 0.021, "steady_state_crab_angle": -math.pi / 6},
    ("waypoint_navigation_current", "los"): {"path_deviation_integral": 81.6, "thruster_actuation_integral": 3212.0,
                                             "steady_state_path_error": 0.0103, "steady_state_crab_angle": 0.1},
    ("waypoint_navigation_current", "ilos"): {"path_deviation_integral": 149.8,
                                              "thruster_actuation_integral": 2139.6,
                                              "steady_state_path_error": None},
}
CURRENTS_EXPECTED = CURRENTS_HEADER + (
    "| straight_line_current | LOS (DC integral sways) | 1.2 | 4564 | 0.0029 | -0.1 |\n"
    "| straight_line_current | ILOS (sway free) | 30.2 | 888 | 0.0210 | -30.0 |\n"
    "| waypoint_navigation_current | LOS (DC integral sways) | 81.6 | 3212 | 0.0103 | 5.7 |\n"
    "| waypoint_navigation_current | ILOS (sway free) | 149.8 | 2140 | never settled | never settled |")


def test_currents_table_in_degrees_and_never_settled_when_null_or_absent():
    assert currents_table(CURRENTS) == CURRENTS_EXPECTED


def test_goal_stop_is_the_runner_s_goal_line_only():
    assert goal_stop("progress\n" + STOP) == (0.198, 34.75)
    assert goal_stop("run_scenario: stopped: duration 120 s reached (wall 30.0 s)") is None
    assert goal_stop("") is None


CA_METRICS = {"time_to_goal": 67.6, "final_distance_to_goal": 0.1916,
              "min_cap_distance": {"cap_head": 0.8658, "cap_base": 0.9435, "cap_tail": 0.876},
              "min_body_distance": 0.6697, "contacts": 0}


def test_ca_row_takes_the_live_stop_over_the_analysis():
    assert ca_row("gain_low", CA_METRICS, STOP) == (
        "| gain_low | yes (34.8) | 0.20 | 0.87 / 0.94 / 0.88 | 0.67 | 0 "
        "| closest end-effector distance 0.99 m (R_o = 2) |")
    assert ca_row("gain_low", CA_METRICS, "") == (
        "| gain_low | yes (67.6) | 0.19 | 0.87 / 0.94 / 0.88 | 0.67 | 0 "
        "| closest end-effector distance 0.99 m (R_o = 2) |")


def test_ca_row_of_missing_values_a_failed_run_and_an_unknown_scenario():
    assert ca_row("mine", {"final_distance_to_goal": 3.0, "min_cap_distance": None}, "") == (
        "| mine | no (-) | 3.00 | - / - / - | - | - |  |")
    assert ca_row("cluttered", None, STOP) == (
        "| cluttered | run failed | | | | | goal reached, no collision; some CAPs fairly close (R_o = 0.5) |")


def test_ca_table():
    assert ca_table(["| a |", "| b |"]) == CA_HEADER + "| a |\n| b |"


# -- the same tables from run folders -------------------------------------------------------

def _metrics(folder: Path, metrics: dict) -> None:
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps(metrics))


def test_tables_from_folders_are_written_to_table_md(tmp_path):
    _metrics(tmp_path / "tuned" / "cc_disabled", DISABLED)
    _metrics(tmp_path / "tuned" / "cc_enabled", ENABLED)
    assert write_cc_table(tmp_path / "tuned") == CC_EXPECTED
    assert (tmp_path / "tuned" / "table.md").read_text() == CC_EXPECTED + "\n"

    for (name, law), metrics in CURRENTS.items():
        _metrics(tmp_path / "currents" / name / law, metrics)
    assert write_currents_table(tmp_path / "currents") == CURRENTS_EXPECTED
    assert (tmp_path / "currents" / "table.md").read_text() == CURRENTS_EXPECTED + "\n"

    _metrics(tmp_path / "ca" / "gain_low", CA_METRICS)
    (tmp_path / "ca" / "gain_low" / "run_scenario.txt").write_text(STOP)
    (tmp_path / "ca" / "gain_high").mkdir()
    table = write_ca_table(tmp_path / "ca", ["gain_low", "gain_high"])
    assert table == CA_HEADER + "\n".join([ca_row("gain_low", CA_METRICS, STOP),
                                           ca_row("gain_high", None, "")])
    assert "| gain_low | yes (34.8) |" in table and "| gain_high | run failed |" in table
    assert (tmp_path / "ca" / "table.md").read_text() == table + "\n"


# -- command line -> runs, folders, commands ------------------------------------------------

def _commands(argv: list[str]) -> dict[str, list[list[str]]]:
    return {str(folder): [run.command() for run in runs] for folder, runs in plan(parse_args(argv)).items()}


def test_runner_and_renderer_are_the_console_scripts_beside_python():
    run = reproduce.Run("", "x", Path("o"))
    assert run.command()[0] == RUNNER and run.render_command()[0] == RENDER


def test_path_following_both_gain_sets_table_5_1_first():
    table_5_1 = ["--set", "dynamic_controller.kp=[0.5, 0.5, 0.5, 0.13, 0.12, 0.12]",
                 "--set", "dynamic_controller.ki=[0.0, 0.0, 0.0, 0.13, 0.13, 0.13]"]
    extra = ["--set", "usm_sim.hydrodynamics=ellipsoid", "--set", "a.b=1"]
    assert _commands(["path_following", "--out", "/o", "--set", "usm_sim.hydrodynamics=ellipsoid",
                      "--set", "a.b=1"]) == {
        "/o/table_5_1": [
            [RUNNER, "waypoint_navigation", "--out", "/o/table_5_1/cc_disabled",
             "--set", "configuration_controller.enabled=false", *table_5_1, *extra],
            [RUNNER, "waypoint_navigation", "--out", "/o/table_5_1/cc_enabled",
             "--set", "configuration_controller.enabled=true", *table_5_1, *extra]],
        "/o/tuned": [
            [RUNNER, "waypoint_navigation", "--out", "/o/tuned/cc_disabled",
             "--set", "configuration_controller.enabled=false", *extra],
            [RUNNER, "waypoint_navigation", "--out", "/o/tuned/cc_enabled",
             "--set", "configuration_controller.enabled=true", *extra]],
    }


def test_path_following_one_gain_set_and_scenario():
    runs = plan(parse_args(["path_following", "--out", "o", "--gains", "tuned",
                            "--scenario", "my.yaml"]))
    assert list(runs) == [Path("o/tuned")]
    disabled, enabled = runs[Path("o/tuned")]
    assert disabled.announce == "my.yaml, gains tuned, configuration controller disabled -> o/tuned/cc_disabled"
    assert enabled.command() == [RUNNER, "my.yaml", "--out", "o/tuned/cc_enabled",
                                 "--set", "configuration_controller.enabled=true"]
    assert enabled.render_command("--speed", "8") == [
        RENDER, "o/tuned/cc_enabled", "--out", "o/tuned/cc_enabled/video.mp4", "--speed", "8"]


def test_path_following_currents():
    ilos = ["--set", "wlos_guidance.integral_gain=0.25",
            "--set", "dynamic_controller.kp=[2.0, 0.0, 2.0, 1.0, 1.0, 1.0]",
            "--set", "dynamic_controller.ki=[1.5, 0.0, 1.5, 0.6, 0.6, 0.6]"]
    out = "/o/currents"
    assert _commands(["path_following", "--currents", "--out", "/o", "--set", "x.y=2"]) == {out: [
        [RUNNER, "straight_line_current", "--out", f"{out}/straight_line_current/los", "--set", "x.y=2"],
        [RUNNER, "straight_line_current", "--out", f"{out}/straight_line_current/ilos", *ilos,
         "--set", "x.y=2"],
        [RUNNER, "waypoint_navigation_current", "--out", f"{out}/waypoint_navigation_current/los",
         "--set", "x.y=2"],
        [RUNNER, "waypoint_navigation_current", "--out", f"{out}/waypoint_navigation_current/ilos",
         *ilos, "--set", "x.y=2"]]}


def test_collision_avoidance_all_six_or_only_some():
    assert _commands(["collision_avoidance", "--out", "/o"]) == {
        "/o": [[RUNNER, name, "--out", f"/o/{name}"] for name in CA_SCENARIOS]}
    args = parse_args(["collision_avoidance", "--out", "/o", "--only", "gain_low,gain_high",
                       "--set", "ca_planner.max_linear_speed=0.3", "--render"])
    assert args.only == ["gain_low", "gain_high"] and args.render
    (run, _), = plan(args).values()
    assert run.announce == "gain_low -> /o/gain_low"
    assert run.command() == [RUNNER, "gain_low", "--out", "/o/gain_low",
                             "--set", "ca_planner.max_linear_speed=0.3"]


@pytest.mark.parametrize("command,kind", [("path_following", "reproduce"),
                                          ("collision_avoidance", "reproduce_ca")])
def test_default_out_is_a_timestamped_folder_of_the_checkout(command, kind):
    out = parse_args([command]).out
    assert out.parent == REPO / "runs" / kind
    assert re.fullmatch(r"\d{8}-\d{6}", out.name)


@pytest.mark.parametrize("argv,expected", [
    (["path_following", "--fast"], "unknown argument --fast (see --help)"),
    (["collision_avoidance", "--currents"], "unknown argument --currents"),
    (["path_following", "--gains", "fast"], "argument --gains: invalid choice: 'fast'"),
    (["path_following", "--out"], "argument --out: expected one argument"),
    (["collision_avoidance", "--only", ","], "argument --only: give at least one scenario name"),
    (["collision_avoidance", "--set"], "argument --set: expected one argument"),
    ([], "required: command"),
])
def test_bad_arguments_exit_with_code_2_naming_the_option(argv, expected, capsys):
    with pytest.raises(SystemExit) as exit_:
        parse_args(argv)
    assert exit_.value.code == 2
    assert expected in capsys.readouterr().err
