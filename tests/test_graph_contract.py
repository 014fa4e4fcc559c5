"""The whole node graph against ``contract.PUBLISHED_BY``: every node publishes
exactly the topics the table gives it (the runner waits on that table before
it releases the simulator, so a missing row would let first messages go
unrecorded)."""
from __future__ import annotations

import pytest

from conftest import InProcessProbe
from usm_msgs_py import contract

pytestmark = pytest.mark.integration

EXECUTABLES = {
    contract.SIM_NODE: ["usm_sim", "-p", "scenario:=single_obstacle_all_caps",
                        "-p", "paused:=true"],
    contract.WLOS_NODE: ["wlos_guidance"],
    contract.CONFIGURATION_NODE: ["configuration_controller"],
    contract.CA_PLANNER_NODE: ["ca_planner"],
    contract.DYNAMIC_CONTROLLER_NODE: ["dynamic_controller"],
    contract.THRUST_ALLOCATION_NODE: ["thrust_allocation"],
    contract.RECORDER_NODE: ["usm_recorder"],
}
INFRASTRUCTURE = {"/rosout", "/parameter_events"}     # every rclpy node has these


def test_every_node_publishes_the_topics_of_its_contract_row(nodes, tmp_path):
    assert set(EXECUTABLES) == set(contract.PUBLISHED_BY) == set(contract.NODE_NAMES)
    for name, (executable, *params) in EXECUTABLES.items():
        extra = ["-p", f"output:={tmp_path / 'bag'}"] if name == contract.RECORDER_NODE else []
        nodes.start(executable, "--ros-args", *params, *extra)
    probe = InProcessProbe("graph_contract_probe")
    try:
        def published() -> dict[str, set[str]]:
            names = {n for n, _ in probe.node.get_node_names_and_namespaces()}
            return {name: {t for t, _ in probe.node.get_publisher_names_and_types_by_node(name, "/")}
                    - INFRASTRUCTURE for name in EXECUTABLES if name in names}

        expected = {name: set(topics) for name, topics in contract.PUBLISHED_BY.items()}
        # the controllers create their outputs once /robot_description arrived
        probe.spin_until(lambda: published() == expected, timeout=60.0)
        assert published() == expected
    finally:
        probe.close()
