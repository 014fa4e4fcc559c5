"""USM robot description and MuJoCo simulator node."""
from glob import glob

from setuptools import find_packages, setup

package_name = "usm_sim"

setup(
    name=package_name,
    version="0.1.0",
    description="USM robot description and MuJoCo simulator node.",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["robots/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/scenarios", glob("scenarios/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "usm_describe = usm_sim.describe_cli:main",
            "usm_sim = usm_sim.usm_sim:main",
        ],
    },
)
