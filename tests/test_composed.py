"""usm_bringup.composed: the graph's node classes, and the CLI's refusals."""
from __future__ import annotations

import subprocess
import sys

from rclpy.node import Node

from usm_bringup.composed import main, node_factory
from usm_bringup.run_scenario import NODES


def test_every_graph_node_has_its_class():
    for name in NODES:
        assert issubclass(node_factory(name), Node), name


def test_unknown_or_missing_node_names_are_refused_with_code_2(capsys):
    assert main(["usm_composed", "no_such_node", "--ros-args"]) == 2
    assert "no_such_node" in capsys.readouterr().err
    assert main(["usm_composed"]) == 2
    run = subprocess.run([sys.executable, "-m", "usm_bringup.composed", "nope"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "usage" in run.stderr and "Traceback" not in run.stderr
