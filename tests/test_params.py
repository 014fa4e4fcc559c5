"""usm_bringup.params: the layers of a node's parameters and its params file."""
from __future__ import annotations

import pytest
import yaml

from usm_bringup import params as p
from usm_bringup.errors import RunError
from usm_bringup.graph import NODES
from usm_sim.scenarios import open_scenario


def test_set_overrides_parse_yaml_scalars_and_merge_over_scenario(tmp_path):
    over = p.parse_overrides(["wlos_guidance.look_ahead=2.5", "usm_recorder.topics=[/clock, /usm/odom]",
                              "configuration_controller.enabled=false",
                              "usm_sim.control_period=0.1"])
    assert over == {"wlos_guidance": {"look_ahead": 2.5},
                    "usm_recorder": {"topics": ["/clock", "/usm/odom"]},
                    "configuration_controller": {"enabled": False},
                    "usm_sim": {"control_period": 0.1}}
    scenario = open_scenario("straight_line")
    params = p.node_parameters(scenario, over, ["wlos_guidance", "usm_sim"])
    assert params["wlos_guidance"]["surge_speed"] == scenario.path.speed
    assert params["wlos_guidance"]["look_ahead"] == 2.5
    assert params["usm_sim"]["control_period"] == 0.1
    f = tmp_path / "p.yaml"
    p.write_params_file(f, "wlos_guidance", params["wlos_guidance"])
    assert yaml.safe_load(f.read_text()) == {"wlos_guidance": {"ros__parameters": params["wlos_guidance"]}}
    for bad in (["nodot=1"], ["wlos_guidance.x"], ["no_such_node.x=1"]):
        with pytest.raises(RunError) as exc:
            p.parse_overrides(bad)
        assert exc.value.code == 2


def test_layers_config_then_runner_then_scenario_then_set():
    """config/ < runner defaults (and extra) < scenario params < --set."""
    scenario = open_scenario("survey_with_obstacle")
    config = p.config_parameters("ca_planner")
    assert config["follow_guidance"] is False           # the node's own default
    params = p.node_parameters(scenario, {}, ["ca_planner"])
    assert params["ca_planner"] == {**config, **scenario.params.get("ca_planner", {}),
                                    "follow_guidance": True}
    wp = open_scenario("waypoint_navigation")
    layered = p.node_parameters(wp, {"wlos_guidance": {"wait_for_path": False}}, ["wlos_guidance"],
                                extra={"wlos_guidance": {"look_ahead": 99.0, "hold_gain": 0.7}})
    assert layered["wlos_guidance"]["look_ahead"] == wp.params["wlos_guidance"]["look_ahead"]
    assert layered["wlos_guidance"]["hold_gain"] == 0.7
    assert layered["wlos_guidance"]["wait_for_path"] is False
    assert layered["wlos_guidance"]["surge_speed"] == wp.path.speed


def test_every_graph_node_has_a_params_file_in_config():
    for name in NODES:
        assert p.config_parameters(name), name
    with pytest.raises(RunError, match="not a params file"):
        p.config_parameters("no_such_node")


def test_ros_arguments_give_sim_time_params_files_and_remaps(tmp_path):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    assert p.ros_arguments([a, b], ["-r", "x:=y"]) == [
        "--ros-args", "-p", "use_sim_time:=true", "--params-file", str(a),
        "--params-file", str(b), "-r", "x:=y"]
