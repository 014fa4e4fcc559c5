"""usm_bringup.startup_gate: the simulator is released only once the recorder has
recorded a message of every started node's publishers."""
from __future__ import annotations

from usm_bringup.graph import CONTROLLERS, RECORDER, SIM, Graph
from usm_bringup.startup_gate import RecorderReport, recorder_missing
from usm_msgs_py import contract

GRAPH = Graph(CONTROLLERS["collision_avoidance"])
STARTED = [RECORDER, SIM, *GRAPH.controllers]


def missing(messages, status_from):
    return recorder_missing(RecorderReport(messages, status_from), STARTED, contract.GOAL, GRAPH)


def test_release_waits_for_a_recorded_message_of_every_publisher():
    recorded = {t: 3 for t in contract.TOPICS}
    everyone = frozenset(STARTED)
    assert missing(recorded, everyone) == []
    assert recorder_missing(None, STARTED, contract.GOAL, GRAPH) == ["the recorder's status"]
    assert missing(recorded | {contract.JOINT_CMD: 0}, everyone) == ["a message on /usm/joint_cmd"]
    assert missing(recorded | {contract.GOAL: 0}, everyone) == ["a message on /usm/goal"]
    assert missing(recorded, everyone - {"ca_planner"}) == ["a status of ca_planner"]
    # topics the recorder does not record are not waited for; nor are other nodes' topics
    assert missing({contract.ODOM: 1, contract.CLOCK: 1}, frozenset()) == []
    assert missing(recorded | {contract.LOS: 0}, everyone) == []
    # published only on acceptance: never waited for
    assert missing(recorded | {contract.GOAL_ACTIVE: 0}, everyone) == []


def test_remapped_publishers_are_waited_for_on_their_new_topics():
    graph = Graph(("wlos_guidance", "configuration_controller"), {
        "wlos_guidance": dict(contract.GUIDANCE_REMAPS),
        "configuration_controller": dict(contract.GUIDANCE_REMAPS)})
    started = [RECORDER, SIM, *graph.controllers]
    recorded = {t: 1 for t in contract.TOPICS} | {contract.NOMINAL_CMD_VEL: 0,
                                                  contract.NOMINAL_JOINT_CMD: 1}
    report = RecorderReport(recorded, frozenset(started))
    assert recorder_missing(report, started, contract.PATH, graph) == [
        f"a message on {contract.NOMINAL_CMD_VEL}"]


def test_report_parses_the_recorder_status_values():
    values = {"messages//usm/odom": "4", "publishers//usm/odom": "1", "status_from": "a,b",
              "messages": "9", "bag": "/x"}
    assert RecorderReport.from_values(values) == RecorderReport({contract.ODOM: 4},
                                                                frozenset({"a", "b"}))
    assert RecorderReport.from_values({}).status_from == frozenset()
