"""The launch files of usm_bringup start the runner's nodes on the runner's params files.

``launch`` is not installable from PyPI, so the launch files are read as Python
source: every ``Node(...)`` they declare, with its package, executable, name and
first params file, must be a node of the runner's graph for that mode, from the
package that holds it, on ``config/<node>.yaml``, with sim time.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from usm_bringup.graph import CONTROLLERS, NODES, Graph
from usm_bringup.params import config_dir

LAUNCH = Path(__file__).resolve().parents[1] / "ros_ws" / "src" / "usm_bringup" / "launch"


def _constant(node: ast.AST) -> str:
    assert isinstance(node, ast.Constant), ast.dump(node)
    return node.value


def launched_nodes(path: Path) -> dict[str, tuple[str, str, str, bool]]:
    """name -> (package, executable, params file, sim time) of each Node(...) in
    ``path`` and in the launch files it includes."""
    tree = ast.parse(path.read_text())
    found: dict[str, tuple[str, str, str, bool]] = {}
    for call in ast.walk(tree):
        if not isinstance(call, ast.Call):
            continue
        if isinstance(call.func, ast.Name) and call.func.id == "Node":
            kw = {k.arg: k.value for k in call.keywords}
            params = kw["parameters"]
            assert isinstance(params, ast.List)
            first = params.elts[0]              # os.path.join(<config>, "<node>.yaml")
            assert isinstance(first, ast.Call) and first.func.attr == "join"
            sim_time = any(isinstance(e, ast.Name) and e.id == "SIM_TIME" for e in params.elts)
            found[_constant(kw["name"])] = (_constant(kw["package"]), _constant(kw["executable"]),
                                            _constant(first.args[-1]), sim_time)
        elif (isinstance(call.func, ast.Attribute) and call.func.attr == "join"
              and call.args and isinstance(call.args[-1], ast.Constant)
              and str(call.args[-1].value).endswith(".launch.py")):
            found |= launched_nodes(path.parent / call.args[-1].value)
    assert "SIM_TIME = {\"use_sim_time\": True}" in path.read_text()
    return found


@pytest.mark.parametrize("mode", sorted(CONTROLLERS))
def test_launch_file_starts_the_runners_nodes_on_its_params_files(mode):
    nodes = launched_nodes(LAUNCH / f"{mode}.launch.py")
    assert set(nodes) == set(Graph(CONTROLLERS[mode]).nodes())
    for name, (package, executable, params_file, sim_time) in nodes.items():
        assert (package, executable) == (NODES[name].package, NODES[name].executable), name
        assert params_file == f"{name}.yaml" and (config_dir() / params_file).is_file(), name
        assert sim_time, name


def test_setup_installs_the_launch_and_config_files():
    setup = (LAUNCH.parent / "setup.py").read_text()
    assert 'glob("launch/*.launch.py")' in setup and 'glob("config/*.yaml")' in setup
    assert {p.stem for p in config_dir().glob("*.yaml")} == set(NODES)
