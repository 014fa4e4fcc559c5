"""The bad-input catalogue: every kind of bad input the suite tries, with its outcome.

Each case is tried against the real code that meets it (the scenario loader with
the robot description, the runner's pre-start checks, the guidance's path and
goal validators, the obstacle-marker reader, ``--set``, the analysis, the
scripts) and must give its named refusal: the message names the field and, for
a number, the bound. The table "Bad input" of ``docs/running.md`` is generated from
this file and checked against it; regenerate it with ``.venv/bin/python tests/test_bad_input.py``.
"""
from __future__ import annotations

import copy
import math
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "ros_ws" / "src" / "usm_sim" / "scenarios"
PF = yaml.safe_load((SCENARIOS / "straight_line.yaml").read_text())
CA = yaml.safe_load((SCENARIOS / "single_obstacle_head_only.yaml").read_text())
DELETE = object()


@dataclass(frozen=True)
class Case:
    family: str          # where the input goes in
    what: str            # the bad input, as a user would describe it
    expected: str        # the refusal (a part of the message), or the outcome


def _edit(base: dict, edits: dict[str, Any]) -> dict:
    """``base`` with ``edits`` applied: keys like ``path.waypoints[1]``, DELETE removes."""
    d = copy.deepcopy(base)
    for key, value in edits.items():
        parts = [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", key)]
        target = d
        for part in parts[:-1]:
            target = target.setdefault(part, {}) if isinstance(part, str) else target[part]
        if value is DELETE:
            del target[parts[-1]]
        else:
            target[parts[-1]] = value
    return d


# -- scenario files: (what, base, edits, expected) ---------------------------------------
SCENARIO_EDITS: list[tuple[str, dict, dict[str, Any], str]] = [
    ("no name", PF, {"name": DELETE}, "name: missing"),
    ("empty name", PF, {"name": " "}, "name: must be a non-empty string"),
    ("unknown top-level field", PF, {"speed": 1}, "speed: unknown field"),
    ("unknown mode", PF, {"mode": "swim"}, "mode: must be one of"),
    ("no duration", PF, {"duration": DELETE}, "duration: missing"),
    ("negative duration", PF, {"duration": -1}, "duration: must be > 0"),
    ("duration as text", PF, {"duration": "long"}, "duration: must be a number"),
    ("duration true", PF, {"duration": True}, "duration: must be a number"),
    ("duration NaN", PF, {"duration": math.nan}, "duration: must be finite"),
    ("duration inf", PF, {"duration": math.inf}, "duration: must be finite"),
    ("duration 1e308", PF, {"duration": 1e308}, "duration: outside +-100000 s"),
    ("duration an integer beyond any float", PF, {"duration": 10 ** 400},
     "duration: must be finite"),
    ("path_following without path", PF, {"path": DELETE}, "path: required when mode is"),
    ("collision_avoidance without goal", CA, {"goal": DELETE}, "goal: required when mode is"),
    ("path not a mapping", PF, {"path": [1, 2]}, "path: must be a mapping"),
    ("waypoints not a list", PF, {"path.waypoints": "a to b"}, "path.waypoints: must be a list"),
    ("a single waypoint", PF, {"path.waypoints": [[0, 0, -5]]}, "need at least 2 waypoints"),
    ("no waypoints", PF, {"path.waypoints": []}, "need at least 2 waypoints"),
    ("repeated waypoint", PF, {"path.waypoints[1]": [0.0, 0.0, -5.0]},
     "path.waypoints[1]: repeats the previous waypoint"),
    ("waypoint with 2 numbers", PF, {"path.waypoints[1]": [1, 2]},
     "path.waypoints[1]: must be a list of 3 numbers"),
    ("waypoint with text", PF, {"path.waypoints[1][0]": "far"},
     "path.waypoints[1][0]: must be a number"),
    ("waypoint NaN", PF, {"path.waypoints[1][1]": math.nan}, "path.waypoints[1][1]: must be finite"),
    ("waypoint at x = 1e300", PF, {"path.waypoints[1][0]": 1e300},
     "path.waypoints[1][0]: outside +-10000 m"),
    ("waypoint at z = -2e4", PF, {"path.waypoints[0][2]": -2e4},
     "path.waypoints[0][2]: outside +-10000 m"),
    ("path speed 0", PF, {"path.speed": 0}, "path.speed: must be > 0"),
    ("path speed 50 m/s", PF, {"path.speed": 50}, "path.speed: outside +-5 m/s"),
    ("path unknown field", PF, {"path.closed": True}, "path.closed: unknown field"),
    ("goal with 2 numbers", CA, {"goal": [1, 2]}, "goal: must be a list of 3 numbers"),
    ("goal NaN", CA, {"goal[0]": math.nan}, "goal[0]: must be finite"),
    ("goal at 1e300", CA, {"goal[0]": 1e300}, "goal[0]: outside +-10000 m"),
    ("initial position 1e200", PF, {"initial.position[0]": 1e200},
     "initial.position[0]: outside +-10000 m"),
    ("initial rpy 100 rad", PF, {"initial.rpy[2]": 100.0}, "initial.rpy[2]: outside +-6.28319 rad"),
    ("initial unknown field", PF, {"initial.velocity": [0, 0, 0]}, "initial.velocity: unknown field"),
    ("initial joints not a list", PF, {"initial.joints": 0.0}, "initial.joints: must be a list"),
    ("initial joints: 3 angles for 8 joints", PF, {"initial.joints": [0.0, 0.0, 0.0]},
     "initial.joints: the robot has 8 joints, got 3 angles"),
    ("initial joint outside its limits", PF, {"initial.joints[2]": 2.0},
     "initial.joints[2]: 2.0 is outside the limits of joint_3"),
    ("initial joint 1e9 rad", PF, {"initial.joints[0]": 1e9}, "initial.joints[0]: outside"),
    ("current of 10 m/s", PF, {"current": [10.0, 0.0, 0.0]}, "current[0]: outside +-5 m/s"),
    ("current of 4 m/s on two axes (5.7 m/s)", PF, {"current": [4.0, 4.0, 0.0]},
     "current: speed outside +-5 m/s"),
    ("current with 2 numbers", PF, {"current": [0.1, 0.1]}, "current: must be a list of 3"),
    ("obstacles not a list", CA, {"obstacles": {"type": "sphere"}}, "obstacles: must be a list"),
    ("obstacle without type", CA, {"obstacles[0].type": DELETE}, "obstacles[0].type: missing"),
    ("obstacle of unknown type", CA, {"obstacles[0].type": "cone"},
     "obstacles[0].type: must be one of"),
    ("cylinder without radius", CA, {"obstacles[0].radius": DELETE}, "obstacles[0].radius: missing"),
    ("cylinder radius -1", CA, {"obstacles[0].radius": -1.0}, "obstacles[0].radius: must be > 0"),
    ("cylinder 1e6 m long", CA, {"obstacles[0].length": 1e6},
     "obstacles[0].length: outside +-1000 m"),
    ("obstacle at 1e300", CA, {"obstacles[0].position[1]": 1e300},
     "obstacles[0].position[1]: outside +-10000 m"),
    ("obstacle with unknown field", CA, {"obstacles[0].colour": "red"},
     "obstacles[0].colour: unknown field"),
    ("box with a zero edge", CA, {"obstacles[0]": {"type": "box", "position": [6, 2, -5],
                                                   "size": [1, 0, 1]}},
     "obstacles[0].size[1]: must be > 0"),
    ("sphere with rpy", CA, {"obstacles[0]": {"type": "sphere", "position": [6, 2, -5],
                                              "radius": 1, "rpy": [0, 0, 1]}},
     "obstacles[0].rpy: unknown field"),
    ("compound without parts", CA, {"obstacles[0]": {"type": "compound", "parts": []}},
     "obstacles[0].parts: must be a non-empty list"),
    ("compound part of unknown type", CA, {"obstacles[0]": {"type": "compound", "parts": [
        {"type": "torus", "position": [0, 0, 0]}]}}, "obstacles[0].parts[0].type: must be one of"),
    ("params of an unknown node", PF, {"params": {"wlos": {"look_ahead": 2}}},
     "params.wlos: unknown node"),
    ("params not a mapping", PF, {"params": {"wlos_guidance": 3}},
     "params.wlos_guidance: must be a mapping"),
    ("parameter value a mapping", PF, {"params": {"wlos_guidance": {"look_ahead": {"a": 1}}}},
     "params.wlos_guidance.look_ahead: must be a bool, int, float, string"),
    ("parameter list of mixed types", PF, {"params": {"ca_planner": {"caps": ["cap_head", 1]}}},
     "params.ca_planner.caps: a list must hold one type"),
    ("parameter NaN", PF, {"params": {"wlos_guidance": {"look_ahead": math.nan}}},
     "params.wlos_guidance.look_ahead: must be finite"),
    ("stop with unknown field", PF, {"stop.when": "done"}, "stop.when: unknown field"),
    ("stop.path_complete not a bool", PF, {"stop.path_complete": "yes"},
     "stop.path_complete: must be true or false"),
    ("goal tolerance without a goal", PF, {"stop.goal_tolerance": 0.2},
     "stop.goal_tolerance: needs a goal"),
    ("path_complete without a path", CA, {"stop.path_complete": True},
     "stop.path_complete: needs a path"),
    ("robot override unknown field", PF, {"robot": {"colour": "yellow"}},
     "robot.colour: unknown field"),
    ("robot radius -0.1", PF, {"robot": {"radius": -0.1}}, "robot.radius: must be > 0"),
    ("robot radius 1e200", PF, {"robot": {"radius": 1e200}}, "robot.radius: outside +-5 m"),
    ("robot fluid density 1e6", PF, {"robot": {"fluid_density": 1e6}},
     "robot.fluid_density: outside +-2000 kg/m^3"),
    ("robot with one link", PF, {"robot": {"link_lengths": [0.2]}},
     "robot.link_lengths: must be a list of at least 2"),
    ("robot drag model unknown", PF, {"robot": {"hydrodynamics": {"drag": "magic"}}},
     "robot.hydrodynamics.drag: must be one of"),
    ("robot normal drag 50", PF, {"robot": {"hydrodynamics": {"normal_drag": 50}}},
     "robot.hydrodynamics.normal_drag: outside +-10"),
    ("robot stations 0", PF, {"robot": {"hydrodynamics": {"stations": 0}}},
     "robot.hydrodynamics.stations: must be an integer in [1, 16]"),
    ("goal inside an obstacle", CA, {"goal": [6.0, 0.3, -5.0]},
     "goal: [6.0, 0.3, -5.0] is inside obstacles[0]"),
    ("goal at a sphere's centre", CA, {"goal": [6.0, 2.0, -5.0], "obstacles[0]": {
        "type": "sphere", "position": [6.0, 2.0, -5.0], "radius": 1.0}},
     "goal: [6.0, 2.0, -5.0] is inside obstacles[0] (1.000 m deep)"),
    ("start inside a sphere, at its centre", CA, {"obstacles[0]": {
        "type": "sphere", "position": [0.0, 0.0, -5.0], "radius": 1.0}},
     "initial.position: [0.0, 0.0, -5.0] is inside obstacles[0] (1.000 m deep)"),
]

# -- scenario files that are not valid YAML mappings: (what, bytes, expected) ---------------
SCENARIO_FILES: list[tuple[str, bytes, str]] = [
    ("a binary file", bytes(range(256)), "not a text (UTF-8) file"),
    ("not YAML", b"name: [unclosed\n", "not valid YAML"),
    ("a list, not a mapping", b"- 1\n- 2\n", "scenario: must be a mapping"),
    ("an empty file", b"", "scenario: must be a mapping"),
    ("a key given twice", b"name: a\nname: b\n", "name: given twice (line 2)"),
    ("a list as a key", b"? [a, b]\n: 1\n", "a key must be a plain value"),
]


def _check_scenario(data: Any, tmp_path: Path) -> str:
    """The refusal of the loader + robot + pre-start geometry checks, or '' if accepted."""
    from usm_bringup.scenario_checks import check_geometry
    from usm_msgs_py.scenario import ScenarioError
    from usm_sim.scenarios import open_scenario
    path = tmp_path / "case.yaml"
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(yaml.safe_dump(data))
    try:
        check_geometry(open_scenario(path))
    except ScenarioError as exc:
        return str(exc)
    return ""


@pytest.mark.parametrize("what,base,edits,expected", SCENARIO_EDITS,
                         ids=[c[0] for c in SCENARIO_EDITS])
def test_scenario_field_is_refused_by_name(what, base, edits, expected, tmp_path):
    assert expected in _check_scenario(_edit(base, edits), tmp_path)


@pytest.mark.parametrize("what,data,expected", SCENARIO_FILES, ids=[c[0] for c in SCENARIO_FILES])
def test_scenario_file_is_refused_by_name(what, data, expected, tmp_path):
    assert expected in _check_scenario(data, tmp_path)


def test_numbers_without_a_dot_are_numbers(tmp_path):
    """YAML 1.1 reads 1e308 as a string; scenarios read YAML 1.2 numbers."""
    text = (SCENARIOS / "straight_line.yaml").read_text().replace("duration: 60.0",
                                                                   "duration: 6e1")
    assert _check_scenario(text.encode(), tmp_path) == ""
    huge = text.replace("duration: 6e1", "duration: 1e308").encode()
    assert "duration: outside +-100000 s, got 1e+308" in _check_scenario(huge, tmp_path)


# -- what the runner refuses before any node starts ----------------------------------------
RUNNER: list[tuple[str, list[str], str]] = [
    ("a folder as the scenario", ["{tmp}", "--out", "{tmp}/o"], "is a folder, not a scenario file"),
    ("an unknown scenario name", ["nosuch", "--out", "{tmp}/o"], "not a shipped scenario"),
    ("a binary scenario file", ["{tmp}/bin.yaml", "--out", "{tmp}/o"], "not a text (UTF-8) file"),
    ("--set without a dot", ["straight_line", "--out", "{tmp}/o", "--set", "x=1"],
     "expected NODE.PARAM=VALUE"),
    ("--set of an unknown node", ["straight_line", "--out", "{tmp}/o", "--set", "wlos.x=1"],
     "unknown node 'wlos'"),
    ("--set with an empty value", ["straight_line", "--out", "{tmp}/o", "--set",
                                   "wlos_guidance.look_ahead="], "empty value"),
    ("--set with a mapping value", ["straight_line", "--out", "{tmp}/o", "--set",
                                    "wlos_guidance.look_ahead={a: 1}"], "must be a bool, int"),
    ("--set with NaN", ["straight_line", "--out", "{tmp}/o", "--set",
                        "wlos_guidance.look_ahead=.nan"], "must be finite"),
    ("--set with broken YAML", ["straight_line", "--out", "{tmp}/o", "--set",
                                "wlos_guidance.look_ahead=[1"], "not a YAML value"),
    ("--stall-timeout -1", ["straight_line", "--out", "{tmp}/o", "--stall-timeout", "-1"],
     "--stall-timeout: must be a finite time > 0 s"),
    ("--startup-timeout text", ["straight_line", "--out", "{tmp}/o", "--startup-timeout", "x"],
     "--startup-timeout: must be a time in s"),
    ("an --out that holds a bag", ["straight_line", "--out", "{tmp}/used"], "exists already"),
    ("no --out", ["straight_line"], "required: --out"),
    ("an unknown option", ["straight_line", "--out", "{tmp}/o", "--fast"],
     "unrecognized arguments: --fast"),
]


@pytest.mark.parametrize("what,argv,expected", RUNNER, ids=[c[0] for c in RUNNER])
def test_runner_refuses_before_starting_anything(what, argv, expected, tmp_path, capsys):
    from usm_bringup import run_scenario
    (tmp_path / "bin.yaml").write_bytes(bytes(range(256)))
    (tmp_path / "used" / "bag").mkdir(parents=True)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        code = run_scenario.main(argv)
    except SystemExit as exc:                    # argparse
        code = exc.code
    assert code == 2
    assert expected in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


AUDIT = ["goal at a sphere's centre", "start inside a sphere, at its centre",
         "waypoint at x = 1e300", "initial position 1e200"]


@pytest.mark.parametrize("what", AUDIT)
def test_audit_scenarios_are_refused_by_the_runner_before_anything_starts(what, tmp_path,
                                                                          capsys):
    """The audit's cases (issue 16), as scenario files given to run_scenario.sh."""
    from usm_bringup import run_scenario
    _, base, edits, expected = next(c for c in SCENARIO_EDITS if c[0] == what)
    path = tmp_path / "audit.yaml"
    path.write_text(yaml.safe_dump(_edit(base, edits)))
    assert run_scenario.main([str(path), "--out", str(tmp_path / "o")]) == 2
    assert expected in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# -- messages: paths to WLOS, goals to the CA planner, obstacle markers ------------------
PATHS: list[tuple[str, list, str]] = [
    ("a path of one pose", [[0, 0, 0]], "a single waypoint is not a path"),
    ("a path with NaN", [[0, 0, 0], [math.nan, 0, 0]], "waypoints [1] are not finite"),
    ("a path with inf", [[0, 0, 0], [0, math.inf, 0]], "waypoints [1] are not finite"),
    ("a path at x = 1e300", [[0, 0, 0], [1e300, 0, 0]], "waypoint 1 [1e+300, 0.0, 0.0] is outside"),
    ("a path of equal poses", [[1, 1, 1]] * 3, "all 3 waypoints are equal"),
    ("a path with a 0.5 mm segment", [[0, 0, 0], [1, 0, 0], [1.0005, 0, 0]],
     "segment 1 (waypoint 1 to 2) is 0.0005 m long"),
]


@pytest.mark.parametrize("what,waypoints,expected", PATHS, ids=[c[0] for c in PATHS])
def test_path_message_is_refused_by_name(what, waypoints, expected):
    from usm_guidance.wlos import PathError, clean_waypoints
    with pytest.raises(PathError, match=re.escape(expected)):
        clean_waypoints(np.array(waypoints, dtype=float))


GOALS: list[tuple[str, list, str]] = [
    ("a goal with NaN", [math.nan, 0, -5], "goal must be 3 finite numbers"),
    ("a goal with inf", [0, -math.inf, -5], "goal must be 3 finite numbers"),
    ("a goal at 1e300", [1e300, 0, -5], "is outside +-10000 m"),
    ("a goal inside an obstacle", [6, 0, -5], "is inside obstacle 0"),
    ("a goal at a sphere's centre", [6, 3, -5], "is inside obstacle 1 (1.000 m deep)"),
    ("a goal closer than R_o to an obstacle", [6, 0.9, -5], "closer than R_o = 1.000 m"),
]


@pytest.fixture(scope="module")
def planner():
    from usm_guidance.collision_avoidance import CaParams, CaPlanner, CapParams
    from usm_guidance.obstacle_distance import ObstacleSet
    from usm_motion_control.kinematics import UsmKinematics
    from usm_msgs_py.scenario import Obstacle, Primitive
    from usm_sim.description import load_description
    from usm_sim.urdf import to_urdf
    obstacles = ObstacleSet([Obstacle((Primitive("cylinder", (6, 0, -5), radius=0.5, length=6),)),
                             Obstacle((Primitive("sphere", (6, 3, -5), radius=1.0),))])
    kin = UsmKinematics(to_urdf(load_description()))
    return CaPlanner(kin, CaParams(caps=(CapParams("cap_head", 1.0, 1.0),), goal_clearance=1.0),
                     obstacles)


@pytest.mark.parametrize("what,goal,expected", GOALS, ids=[c[0] for c in GOALS])
def test_goal_message_is_refused_by_name(what, goal, expected, planner):
    from usm_guidance.collision_avoidance import GoalRejected
    with pytest.raises(GoalRejected, match=re.escape(expected)):
        planner.set_goal(np.array(goal, dtype=float))


def _marker(**change) -> Any:
    from visualization_msgs.msg import Marker, MarkerArray
    m = Marker(ns="o0", id=0, type=Marker.SPHERE, action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = 1.0
    for key, value in change.items():
        obj, attr = m, key.split(".")
        for a in attr[:-1]:
            obj = getattr(obj, a)
        setattr(obj, attr[-1], value)
    return MarkerArray(markers=[m])


MARKERS: list[tuple[str, dict, str]] = [
    ("an obstacle marker of type TEXT", {"type": 9}, "unsupported type 9"),
    ("an obstacle marker with NaN", {"pose.position.x": math.nan}, "non-finite pose or scale"),
    ("an obstacle marker of scale 0", {"scale.x": 0.0}, "scale must be > 0"),
    ("an obstacle marker with a zero quaternion", {"pose.orientation.w": 0.0},
     "the quaternion non-zero"),
    ("an obstacle marker at 1e300", {"pose.position.y": 1e300}, "position beyond +-10000 m"),
]


@pytest.mark.parametrize("what,change,expected", MARKERS, ids=[c[0] for c in MARKERS])
def test_obstacle_marker_is_refused_by_name(what, change, expected):
    from usm_msgs_py.convert import obstacles_from_markers
    with pytest.raises(ValueError, match=re.escape(expected)):
        obstacles_from_markers(_marker(**change))


# -- commands to the simulator: (what, kind, names, values, velocities, expected) ----------
COMMANDS: list[tuple[str, str, list[str], list[float], list[float], str]] = [
    ("a thrust command of 1e300 N", "thrust", ["t0"], [1e300], [], "effort outside +-10000 N"),
    ("a thrust command with NaN", "thrust", ["t0"], [math.nan], [], "non-finite effort"),
    ("a thrust command naming an unknown thruster", "thrust", ["t9"], [1.0], [], "unknown names"),
    ("a thrust command naming a thruster twice", "thrust", ["t0", "t0"], [1.0, 1.0], [],
     "repeated names"),
    ("a thrust command with 2 values for 1 name", "thrust", ["t0"], [1.0, 2.0], [],
     "1 names but 2 effort values"),
    ("a thrust command with no names", "thrust", [], [], [], "no names"),
    ("a joint command of 100 rad", "joints", ["j0"], [100.0], [], "position outside +-6.28319 rad"),
    ("a joint command at 1000 rad/s", "joints", ["j0"], [0.1], [1000.0],
     "velocity outside +-10 rad/s"),
    ("a joint command with inf", "joints", ["j0"], [math.inf], [], "non-finite position"),
]


@pytest.mark.parametrize("what,kind,names,values,velocities,expected", COMMANDS,
                         ids=[c[0] for c in COMMANDS])
def test_simulator_command_is_refused_by_name(what, kind, names, values, velocities, expected):
    from usm_sim.commands import CommandError, CommandMerger
    merger = CommandMerger(["t0", "t1"] if kind == "thrust" else ["j0", "j1"], "/usm/cmd")
    with pytest.raises(CommandError, match=re.escape(expected)):
        if kind == "thrust":
            merger.thrust(np.zeros(2), names, values)
        else:
            merger.joints(np.zeros(2), np.zeros(2), names, values, velocities)


# -- the scripts: (what, script, args, expected in the output) ----------------------------
SCRIPTS: list[tuple[str, str, list[str], str]] = [
    ("send_goal.sh without arguments", "send_goal.sh", [], "required: x, y, z"),
    ("send_goal.sh with two numbers", "send_goal.sh", ["1", "2"], "required: z"),
    ("send_goal.sh with text", "send_goal.sh", ["a", "b", "c"], "invalid float value"),
    ("send_goal.sh at 1e300", "send_goal.sh", ["1e300", "0", "0"], "within +-10000 m"),
    ("send_goal.sh --timeout 0", "send_goal.sh", ["1", "2", "3", "--timeout", "0"],
     "must be a finite time > 0 s"),
    ("send_path.sh without arguments", "send_path.sh", [], "give waypoints or --stop"),
    ("send_path.sh with one waypoint", "send_path.sh", ["0,0,0"], "need at least 2 waypoints"),
    ("send_path.sh with a 2-number waypoint", "send_path.sh", ["0,0", "1,0,0"],
     "expected 3 numbers x,y,z"),
    ("send_path.sh with a missing file", "send_path.sh", ["/nonexistent/path.yaml"],
     "cannot read"),
    ("send_path.sh --subscribers 0", "send_path.sh", ["--stop", "--subscribers", "0"],
     "must be >= 1"),
    ("send_path.sh --speed -1", "send_path.sh", ["0,0,0", "1,0,0", "--speed", "-1"],
     "--speed must be > 0"),
    ("analyze.sh without arguments", "analyze.sh", [], "required: bag, --out"),
    ("analyze.sh on a missing bag", "analyze.sh", ["/nonexistent", "--out", "/tmp/x"],
     "no such bag"),
    ("analyze.sh on a folder that is not a bag", "analyze.sh", ["{tmp}", "--out", "{tmp}/o"],
     "not a readable rosbag2 bag"),
    ("analyze.sh --until -1", "analyze.sh", ["{tmp}", "--out", "{tmp}/o", "--until", "-1"],
     "--until: must be a finite time >= 0 s"),
    ("compare.sh with one run", "compare.sh", ["{tmp}"], "required: run_b"),
    ("compare.sh with a run that failed to start", "compare.sh", ["{tmp}/failed", "{tmp}/failed"],
     "no /usm/odom samples"),
    ("compare.sh with a broken metrics.json", "compare.sh", ["{tmp}/broken.json", "{tmp}/broken.json"],
     "not a metrics.json"),
    ("bench.sh --only nosuch", "bench.sh", ["--only", "nosuch"], "no benchmark nosuch"),
    ("describe.sh without an output", "describe.sh", [], "give --mjcf, --urdf and/or --table"),
    ("describe.sh into a missing folder", "describe.sh", ["--urdf", "/nonexistent/dir/u.urdf"],
     "cannot write"),
    ("record.sh without a bag folder", "record.sh", [], "usage: scripts/record.sh BAG_DIR"),
    ("replay.sh without a bag", "replay.sh", [], "required: bag"),
    ("run_scenario.sh without arguments", "run_scenario.sh", [], "required: scenario, --out"),
    ("graph.sh with an unknown mode", "graph.sh", ["sideways"], "invalid choice: 'sideways'"),
    ("graph.sh with an unknown scenario", "graph.sh", ["path_following", "--scenario", "nosuch"],
     "not a shipped scenario"),
    ("sim.sh with an unknown option", "sim.sh", ["--fast"], "unknown option --fast"),
    ("status.sh --count -1", "status.sh", ["--count", "-1"], "must be >= 0"),
    ("sweep.sh without a grid", "sweep.sh", ["straight_line", "--out", "{tmp}/sw"],
     "give at least one --grid"),
    ("sweep.sh with a grid value that is a mapping", "sweep.sh",
     ["straight_line", "--out", "{tmp}/sw", "--grid", "wlos_guidance.look_ahead=1,{a: 1}"],
     "must be a bool, int, float, string"),
    ("sweep.sh --workers 0", "sweep.sh", ["straight_line", "--out", "{tmp}/sw", "--workers", "0"],
     "must be >= 1"),
    ("sweep.sh with a missing study file", "sweep.sh", ["--study", "{tmp}/no.yaml", "--out",
                                                       "{tmp}/sw"], "cannot read the study"),
    ("render.sh with an unknown camera", "render.sh", ["{tmp}", "--out", "{tmp}/v.mp4",
                                                     "--camera", "drone"], "invalid choice"),
    ("reproduce.sh with an unknown argument", "reproduce.sh", ["--fast"], "unknown argument --fast"),
    ("reproduce_ca.sh with an unknown argument", "reproduce_ca.sh", ["--fast"],
     "unknown argument --fast"),
    ("demo.sh with an unknown option", "demo.sh", ["--fast"], "unrecognized arguments: --fast"),
]


@pytest.mark.parametrize("what,script,args,expected", SCRIPTS, ids=[c[0] for c in SCRIPTS])
def test_script_refuses_with_usage_and_code_2(what, script, args, expected, tmp_path, ros_env):
    from test_analysis import SyntheticBag
    (tmp_path / "failed").mkdir()
    SyntheticBag(tmp_path / "failed" / "bag").close()
    (tmp_path / "broken.json").write_text("{not json")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    done = subprocess.run([str(REPO / "scripts" / script), *argv], env=ros_env,
                          capture_output=True, text=True, timeout=120)
    output = done.stdout + done.stderr
    assert done.returncode == 2, output
    assert expected in output
    assert "Traceback" not in output


# -- bags given to the analysis: (what, expected outcome) -------------------------------
BAGS = [
    ("an empty bag", "metrics, every one null with its reason (no /usm/odom samples)"),
    ("a bag with rejected paths and a NaN goal after valid ones", "metrics of the valid ones"),
    ("a bag of a killed recorder", "partial metrics up to its last flush"),
    ("a garbage .mcap file", "refused, exit code 2: not a readable rosbag2 bag"),
]


def test_killed_recorder_bag_gives_partial_metrics(tmp_path):
    """A recorder killed with SIGKILL leaves its bag valid up to the last flush
    (usm_msgs_py.bag): here a writer that flushes and is never closed."""
    from test_analysis import TS, _odom, _path

    from usm_guidance.analysis.cli import analyze
    from usm_msgs_py.bag import BagWriter
    types = {"/usm/path": "nav_msgs/msg/Path", "/usm/odom": "nav_msgs/msg/Odometry"}
    writer = BagWriter(tmp_path / "bag")
    for topic, msgtype in types.items():
        writer.add_topic(topic, msgtype)
    messages = [("/usm/path", _path([(0, 0, 0), (20, 0, 0)]))] + [
        ("/usm/odom", _odom(0.05 * k, (0.025 * k, 0.1, 0.0))) for k in range(21)]
    for k, (topic, msg) in enumerate(messages):
        writer.write(topic, 1000 + k, TS.serialize_cdr(msg, types[topic]))
    writer.flush()                                   # the recorder flushes every second
    writer.write("/usm/odom", 5000, TS.serialize_cdr(_odom(2.0, (1.0, 0.1, 0.0)), types["/usm/odom"]))
    # ... and is killed here: no close()
    metrics = analyze(tmp_path / "bag", tmp_path / "out")
    assert metrics["path_deviation_integral"] == pytest.approx(0.1 * 20 * 0.05)
    assert metrics["sim_time"] == pytest.approx(1.0)


# -- the docs table (docs/running.md, "Bad input") ---------------------------------------
def catalogue() -> list[Case]:
    cases = [Case("scenario file", what, expected) for what, _, _, expected in SCENARIO_EDITS]
    cases += [Case("scenario file", what, expected) for what, _, expected in SCENARIO_FILES]
    cases += [Case("run_scenario.sh", what, expected) for what, _, expected in RUNNER]
    cases += [Case("/usm/path to WLOS", what, expected) for what, _, expected in PATHS]
    cases += [Case("/usm/goal to the CA planner", what, expected) for what, _, expected in GOALS]
    cases += [Case("/usm/obstacles", what, expected) for what, _, expected in MARKERS]
    cases += [Case("commands to usm_sim", what, expected) for what, *_, expected in COMMANDS]
    cases += [Case("scripts", what, expected) for what, _, _, expected in SCRIPTS]
    cases += [Case("analyze.sh", what, expected) for what, expected in BAGS]
    return cases


def readme_table() -> str:
    rows = ["| # | where | bad input | outcome (part of the message) |", "|---|---|---|---|"]
    for i, case in enumerate(catalogue(), 1):
        outcome = case.expected.replace("|", "\\|")
        rows.append(f"| {i} | {case.family} | {case.what} | `{outcome}` |")
    return "\n".join(rows) + "\n"


BEGIN, END = "<!-- bad-input-table:begin -->\n", "<!-- bad-input-table:end -->"


DOC = REPO / "docs" / "running.md"


def test_readme_table_is_this_catalogue():
    doc = DOC.read_text()
    assert BEGIN in doc and END in doc, f"{DOC.name} lacks the bad-input table markers"
    table = doc.split(BEGIN, 1)[1].split(END, 1)[0]
    assert table == readme_table(), "regenerate: .venv/bin/python tests/test_bad_input.py"
    assert len(catalogue()) >= 100


if __name__ == "__main__":
    path = DOC
    text = path.read_text()
    head, rest = text.split(BEGIN, 1)
    path.write_text(head + BEGIN + readme_table() + END + rest.split(END, 1)[1])
    print(f"{path}: {len(catalogue())} bad-input kinds", file=sys.stderr)
