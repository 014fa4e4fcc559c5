"""USM kinematics, task-priority IK, dynamic control and thrust allocation."""
from setuptools import find_packages, setup

package_name = "usm_motion_control"

setup(
    name=package_name,
    version="0.1.0",
    description="USM kinematics, task-priority IK, dynamic control and thrust allocation.",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    license="Apache-2.0",
    entry_points={
        "usm_recorder.derived": ["tf = usm_motion_control.tf_bag:TfDeriver"],
        "console_scripts": [
            "dynamic_controller = usm_motion_control.dynamic_controller:main",
            "thrust_allocation = usm_motion_control.thrust_allocation:main",
        ],
    },
)
