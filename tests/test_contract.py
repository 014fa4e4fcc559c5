"""usm_msgs_py.contract: the topic table is consistent, importable and matches docs/architecture.md."""
from __future__ import annotations

import importlib
import re
from pathlib import Path

from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from usm_msgs_py import contract

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"   # its "Topics" section


def _message_class(type_name: str):
    package, kind, name = type_name.split("/")
    assert kind == "msg"
    return getattr(importlib.import_module(f"{package}.msg"), name)


def test_every_topic_type_imports_and_qos_is_reliable():
    for topic, (type_name, qos) in contract.TOPICS.items():
        assert topic.startswith("/")
        _message_class(type_name)
        assert qos.reliability == ReliabilityPolicy.RELIABLE, topic


def test_latched_topics_are_transient_local():
    latched = {t for t, (_, qos) in contract.TOPICS.items()
               if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL}
    assert latched == {contract.ROBOT_DESCRIPTION, contract.OBSTACLES, contract.PATH, contract.GOAL,
                       contract.PATH_ACTIVE, contract.GOAL_ACTIVE}


def test_topic_constants_are_all_in_the_table():
    constants = {v for k, v in vars(contract).items()
                 if k.isupper() and isinstance(v, str) and v.startswith("/")}
    assert constants == set(contract.TOPICS) | set(contract.DERIVED_TOPICS)


def test_readme_topic_table_matches_contract():
    text = DOC.read_text()
    section = text[text.index("<!-- section: topics -->"):text.index("<!-- end section: topics -->")]
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `(/[^`]+)` \| ([^|]+)\|", section, re.M)}
    assert set(rows) == set(contract.TOPICS)
    for topic, (type_name, qos) in contract.TOPICS.items():
        package, _, name = type_name.split("/")
        assert rows[topic].startswith(f"{package}/{name}"), (topic, rows[topic])
        latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert ("transient-local" in rows[topic]) == latched, topic


def test_node_names_are_distinct():
    assert len(set(contract.NODE_NAMES)) == len(contract.NODE_NAMES) == 7
