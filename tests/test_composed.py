"""usm_bringup.usm_composed: the graph's node classes, and the CLI's refusals."""
from __future__ import annotations

import subprocess
import sys

import pytest
from rclpy.node import Node

from usm_bringup.graph import NODES
from usm_bringup.usm_composed import main, node_factory


def test_every_graph_node_has_its_class():
    for name in NODES:
        assert issubclass(node_factory(name), Node), name


@pytest.mark.integration
def test_unknown_or_missing_node_names_are_refused_with_code_2(capsys):
    assert main(["usm_composed", "no_such_node", "--ros-args"]) == 2
    assert "no_such_node" in capsys.readouterr().err
    assert main(["usm_composed"]) == 2
    run = subprocess.run([sys.executable, "-m", "usm_bringup.usm_composed", "nope"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "usage" in run.stderr and "Traceback" not in run.stderr
