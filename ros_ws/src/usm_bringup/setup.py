"""Bring the USM node graph up: the graph as data, the scenario runner, launch and params files."""
from glob import glob

from setuptools import find_packages, setup

package_name = "usm_bringup"

setup(
    name=package_name,
    version="0.1.0",
    description="Bring the USM node graph up: the graph as data, the scenario runner, "
                "launch and params files.",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "usm_run_scenario = usm_bringup.run_scenario:main",
            "usm_composed = usm_bringup.usm_composed:main",
            "usm_graph = usm_bringup.live_graph:main",
            "usm_sweep = usm_bringup.sweep:main",
            "usm_node_defaults = usm_bringup.node_defaults:main",
            "usm_reproduce = usm_bringup.reproduce:main",
        ],
    },
)
