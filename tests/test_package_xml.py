"""Each package's package.xml declares what its code imports (rosdep keys), and nothing
it does not: so ``rosdep install`` and ``colcon build`` on a full ROS 2 install work."""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "ros_ws" / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file())
# Python module -> rosdep key, for what is not a ROS package of the same name. Keys ending
# in -pip are rosdep's pip keys: packages that Debian does not ship.
ROSDEP_KEYS = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib", "PIL": "python3-pil", "av": "python3-av",
    "pinocchio": "pinocchio", "mujoco": "python3-mujoco-pip", "mcap": "python3-mcap-pip",
    "rosbags": "python3-rosbags-pip", "foxglove": "python3-foxglove-sdk-pip",
    "ray": "python3-ray-pip",
}


def imported_modules(package: str) -> set[str]:
    """Top-level modules imported anywhere in the package's code and launch files
    (also inside functions), without the standard library and itself."""
    root = SRC / package
    files = [*(root / package).rglob("*.py"), *(root / "launch").glob("*.py")]
    found: set[str] = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return {m for m in found if m not in sys.stdlib_module_names and m != package}


def declared(package: str) -> set[str]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    assert root.findtext("name") == package
    return {e.text for tag in ("depend", "exec_depend") for e in root.iter(tag)}


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_declares_exactly_what_the_package_imports(package):
    needed = {ROSDEP_KEYS.get(m, m) for m in imported_modules(package)}
    have = declared(package)
    assert not needed - have, f"{package}/package.xml misses {sorted(needed - have)}"
    assert not have - needed, f"{package}/package.xml declares unused {sorted(have - needed)}"


def test_the_mapping_names_only_modules_that_some_package_imports():
    everything = set().union(*(imported_modules(p) for p in PACKAGES))
    assert set(ROSDEP_KEYS) <= everything, set(ROSDEP_KEYS) - everything
