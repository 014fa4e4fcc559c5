"""USM path following, collision avoidance and run analysis."""
from setuptools import find_packages, setup

package_name = "usm_guidance"

setup(
    name=package_name,
    version="0.1.0",
    description="USM path following, collision avoidance and run analysis.",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "wlos_guidance = usm_guidance.wlos_guidance:main",
            "configuration_controller = usm_guidance.configuration_controller:main",
            "ca_planner = usm_guidance.ca_planner:main",
            "usm_foxglove = usm_guidance.usm_foxglove:main",
            "usm_send_path = usm_guidance.send_cli:send_path_main",
            "usm_send_goal = usm_guidance.send_cli:send_goal_main",
            "usm_analyze = usm_guidance.analysis.cli:analyze_main",
            "usm_compare = usm_guidance.analysis.cli:compare_main",
            "usm_render = usm_guidance.analysis.video:main",
        ],
    },
)
