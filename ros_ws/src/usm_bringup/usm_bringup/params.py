"""Each node's parameters for a run, in layers, and its params file.

Layers, later ones win: the node's params file in ``config/`` (the defaults its
code declares, :mod:`.node_defaults`) < the runner's defaults for a lockstep
run < the scenario's ``params`` < ``--set NODE.PARAM=VALUE``. The launch files
start every node on the same ``config/`` files.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from usm_msgs_py import contract as c
from usm_msgs_py.scenario import Scenario, ScenarioError, parse_yaml, validate_params

from .errors import RunError
from .graph import NODES

PACKAGE = "usm_bringup"


def config_dir() -> Path:
    """``config/`` of this package: in the source tree (editable install), else in its
    install share (``colcon build``), found through the ament index."""
    source = Path(__file__).resolve().parents[1] / "config"
    if source.is_dir():
        return source
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(PACKAGE)) / "config"


def config_parameters(node: str) -> dict[str, Any]:
    """The parameters of ``config/<node>.yaml`` (``{node: {ros__parameters: ...}}``)."""
    path = config_dir() / f"{node}.yaml"
    try:
        return dict(yaml.safe_load(path.read_text())[node]["ros__parameters"])
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise RunError(f"{path}: not a params file of node {node}: {exc}", 2) from None


def parse_override(item: str, where: str) -> tuple[str, str, Any]:
    """``"node.param=value"`` -> (node, param, value): the value a YAML scalar or list,
    checked by the rules of a scenario's ``params:``; RunError (code 2) starts with ``where``."""
    key, sep, raw = item.partition("=")
    node, dot, param = key.partition(".")
    if not sep or not dot or not node or not param:
        raise RunError(f"{where}: expected NODE.PARAM=VALUE", 2)
    if node not in NODES:
        raise RunError(f"{where}: unknown node {node!r} (nodes: {', '.join(NODES)})", 2)
    if not raw.strip():
        raise RunError(f"{where}: empty value (quote a string: {key}='\"\"')", 2)
    try:
        value = parse_yaml(raw)
        validate_params({node: {param: value}}, "--set")
    except yaml.YAMLError as exc:
        raise RunError(f"{where}: not a YAML value: {exc}", 2) from None
    except ScenarioError as exc:          # "--set.NODE.PARAM: why": keep the why
        raise RunError(f"{where}: {str(exc).split(': ', 1)[1]}", 2) from None
    return node, param, value


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    """``["node.param=value", ...]`` -> {node: {param: value}} (:func:`parse_override`)."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        node, param, value = parse_override(item, f"--set {item!r}")
        out.setdefault(node, {})[param] = value
    return out


def runner_defaults(scenario: Scenario, node: str) -> dict[str, Any]:
    """What a lockstep run changes of ``node``'s defaults.

    WLOS's surge speed is the path's speed; WLOS ``wait_for_path`` and CA
    planner ``wait_for_goal`` are true, so the first state is answered only
    once the latched path / goal is in and a lockstep run starts from the same
    instant every time; in a path-following scenario the CA planner is the
    guidance's filter (``follow_guidance``).
    """
    if node == c.WLOS_NODE:
        params: dict[str, Any] = {"wait_for_path": True}
        if scenario.path is not None:
            params["surge_speed"] = float(scenario.path.speed)
        return params
    if node == c.CA_PLANNER_NODE:
        return {"follow_guidance": True} if scenario.mode == "path_following" \
            else {"wait_for_goal": True}
    return {}


def node_parameters(scenario: Scenario, overrides: dict[str, dict[str, Any]],
                    nodes: list[str] | tuple[str, ...],
                    extra: dict[str, dict[str, Any]] | None = None) -> dict[str, dict[str, Any]]:
    """Every node's parameters: ``config/`` < runner defaults (and ``extra``) <
    scenario ``params`` < ``overrides``."""
    unknown = sorted(set(scenario.params) - set(NODES))
    if unknown:
        raise RunError(f"{scenario.source}: params: unknown node(s) {unknown} "
                       f"(nodes: {', '.join(NODES)})", 2)
    out: dict[str, dict[str, Any]] = {}
    for name in nodes:
        params = config_parameters(name)
        params.update(runner_defaults(scenario, name))
        params.update((extra or {}).get(name, {}))
        params.update(scenario.params.get(name, {}))
        params.update(overrides.get(name, {}))
        out[name] = params
    return out


def write_params_file(path: Path, node: str, params: dict[str, Any]) -> None:
    path.write_text(yaml.safe_dump({node: {"ros__parameters": params}}, sort_keys=True))


def ros_arguments(params_files: list[Path], ros_args: list[str] = ()) -> list[str]:
    """``--ros-args`` of a graph node: sim time, its params files, further ``ros_args``."""
    argv = ["--ros-args", "-p", "use_sim_time:=true"]
    for params_file in params_files:
        argv += ["--params-file", str(params_file)]
    return argv + list(ros_args)
