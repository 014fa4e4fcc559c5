"""Topic, frame and QoS names, numpy/message conversions, scenario schema, bag I/O."""
from setuptools import find_packages, setup

package_name = "usm_msgs_py"

setup(
    name=package_name,
    version="0.1.0",
    description="Topic, frame and QoS names, numpy/message conversions, scenario schema, bag I/O.",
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
            "usm_recorder = usm_msgs_py.usm_recorder:main",
            "usm_replay = usm_msgs_py.usm_replay:main",
            "usm_status = usm_msgs_py.status_cli:main",
        ],
    },
)
