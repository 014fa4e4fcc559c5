"""``usm_node_defaults``: the parameters a graph node declares, as a ROS 2 params file.

    usm_node_defaults NODE            # print NODE's params file
    usm_node_defaults --write DIR     # write DIR/<node>.yaml for every graph node

The node is built (not spun) with rclpy in this process and asked for its
parameters, so the file holds exactly the defaults the code declares, with
their current names. ``config/*.yaml`` of this package are written this way
and a test keeps them equal to the code. The simulator is built with
``scenario:=open_water`` (its default, an empty string, names no world): that
is the value its params file gives.
"""
from __future__ import annotations

import argparse
import array
import importlib
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

from .graph import NODES, SIM

# parameters every rclpy node has, not declared by our code
_BUILT_IN = {"use_sim_time", "start_type_description_service"}
SIM_SCENARIO = "open_water"


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (array.array, tuple, list)) else value


def declared_parameters(name: str) -> dict[str, Any]:
    """{parameter: default} that graph node ``name`` declares (KeyError: unknown node)."""
    import rclpy

    spec = NODES[name]
    node_class = getattr(importlib.import_module(spec.module), spec.node_class)
    args = ["--ros-args", "-p", f"scenario:={SIM_SCENARIO}"] if name == SIM else []
    rclpy.init(args=["usm_node_defaults", *args])
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as scratch:
        os.chdir(scratch)              # the recorder creates its default bag folder here
        try:
            node = node_class()
            try:
                params = node.get_parameters_by_prefix("")
                return {key: _plain(p.value) for key, p in sorted(params.items())
                        if key not in _BUILT_IN and p.value is not None and "." not in key}
            finally:
                shutdown = getattr(node, "on_shutdown", None)
                if shutdown is not None:
                    shutdown()
                node.destroy_node()
        finally:
            os.chdir(cwd)
            rclpy.try_shutdown()


def params_file_text(name: str, params: dict[str, Any]) -> str:
    return yaml.safe_dump({name: {"ros__parameters": params}}, sort_keys=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="usm_node_defaults", description=__doc__.split("\n\n")[0])
    p.add_argument("node", nargs="?", choices=sorted(NODES), help="the node to print")
    p.add_argument("--write", metavar="DIR", type=Path,
                   help="write DIR/<node>.yaml for every graph node instead")
    args = p.parse_args(argv)
    if (args.node is None) == (args.write is None):
        p.error("give NODE or --write DIR")
    if args.node is not None:
        sys.stdout.write(params_file_text(args.node, declared_parameters(args.node)))
        return 0
    args.write.mkdir(parents=True, exist_ok=True)
    for name in NODES:
        path = args.write / f"{name}.yaml"
        path.write_text(params_file_text(name, declared_parameters(name)))
        print(f"usm_node_defaults: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
