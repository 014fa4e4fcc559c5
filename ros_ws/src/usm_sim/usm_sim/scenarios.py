"""Where the shipped scenarios live, and how a name or path becomes a Scenario."""
from __future__ import annotations

from pathlib import Path

from usm_msgs_py.scenario import Scenario, ScenarioError, load_scenario

from .description import DescriptionError, description_for_scenario


def scenarios_dir() -> Path:
    """``ros_ws/src/usm_sim/scenarios`` in a source or editable install, else
    ``share/usm_sim/scenarios`` of a colcon install."""
    source = Path(__file__).resolve().parents[1] / "scenarios"
    if source.is_dir():
        return source
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory("usm_sim")) / "scenarios"


def shipped_scenarios() -> list[str]:
    return sorted(p.stem for p in scenarios_dir().glob("*.yaml"))


def resolve_scenario(name_or_path: str | Path) -> Path:
    """A path to a YAML file, or the name of a shipped scenario."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if path.is_dir():
            raise ScenarioError(f"{path}: is a folder, not a scenario file")
        if not path.is_file():
            raise ScenarioError(f"{path}: no such scenario file")
        return path
    shipped = scenarios_dir() / f"{name_or_path}.yaml"
    if not shipped.is_file():
        raise ScenarioError(f"{name_or_path!r}: not a file and not a shipped scenario "
                            f"(shipped: {', '.join(shipped_scenarios())})")
    return shipped


def open_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario, its ``robot:`` overrides and ``initial.joints``
    included (against the robot description), so that a bad one is refused before
    any node starts. ScenarioError names the file and the field."""
    scenario = load_scenario(resolve_scenario(name_or_path))
    try:
        description_for_scenario(scenario)
    except DescriptionError as exc:
        raise ScenarioError(f"{scenario.source}: {exc}") from None
    return scenario
