"""``usm_composed``: several nodes of the graph in one process, on one executor.

    usm_composed NODE [NODE ...] --ros-args -p use_sim_time:=true --params-file FILE ...

NODE is a node name of the graph (``usm_sim``, ``usm_recorder``,
``wlos_guidance``, ...). Each node is the same class that its own executable
runs, unchanged: the ROS 2 composition idea. Messages between them still go
through DDS (Fast DDS delivers them inside the process without the network).
Parameters come from params files keyed by node name, exactly as for separate
processes. Nodes are built in the order given and stopped in reverse order.
``usm_run_scenario --composed`` starts the graph this way; the default stays
one process per node, so that nodes can be moved to other hosts.

Exit codes: 0 after SIGINT/SIGTERM; 2 for an unknown node name (or a node's
own refusal of its parameters).
"""
from __future__ import annotations

import importlib
import sys
from collections.abc import Callable

from rclpy.node import Node

from usm_msgs_py.node_tools import run_nodes

from .graph import NODES


def node_factory(name: str) -> Callable[[], Node]:
    """The class of graph node ``name`` (KeyError for an unknown one)."""
    spec = NODES[name]
    return getattr(importlib.import_module(spec.module), spec.node_class)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv if argv is None else argv)
    split = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    names = argv[1:split]
    unknown = [n for n in names if n not in NODES]
    if not names or unknown:
        print(f"usage: usm_composed NODE [NODE ...] --ros-args ...; unknown: {unknown}; "
              f"nodes: {', '.join(NODES)}", file=sys.stderr)
        return 2
    return run_nodes([node_factory(n) for n in names], [argv[0], *argv[split:]])


if __name__ == "__main__":
    sys.exit(main())
