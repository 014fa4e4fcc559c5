"""Path following, live, on a full ROS 2 Jazzy install (``colcon build``, sourced):

    ros2 launch usm_bringup path_following.launch.py [scenario:=NAME] [record:=true bag:=DIR]

``simulation.launch.py`` plus WLOS guidance and the configuration controller,
each on its params file in ``config/`` with sim time: the nodes and params
files ``usm_run_scenario`` starts for a path-following scenario
(``tests/test_launch.py`` checks it). The guidance waits for a path on
``/usm/path`` (``scripts/send_path.sh 0,0,-5 10,0,-5``).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch_ros.actions import Node

SIM_TIME = {"use_sim_time": True}


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("usm_bringup")
    config = os.path.join(share, "config")
    return LaunchDescription([
        IncludeLaunchDescription(PythonLaunchDescriptionSource(
            os.path.join(share, "launch", "simulation.launch.py"))),
        Node(package="usm_guidance", executable="configuration_controller",
             name="configuration_controller",
             parameters=[os.path.join(config, "configuration_controller.yaml"), SIM_TIME]),
        Node(package="usm_guidance", executable="wlos_guidance", name="wlos_guidance",
             parameters=[os.path.join(config, "wlos_guidance.yaml"), SIM_TIME]),
    ])
