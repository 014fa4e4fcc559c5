"""Collision avoidance, live, on a full ROS 2 Jazzy install (``colcon build``, sourced):

    ros2 launch usm_bringup collision_avoidance.launch.py [scenario:=NAME] [record:=true bag:=DIR]

``simulation.launch.py`` plus the CA planner, on its params file in ``config/``
with sim time: the nodes and params files ``usm_run_scenario`` starts for a
collision-avoidance scenario (``tests/test_launch.py`` checks it). Choose a
world with obstacles (``scenario:=cluttered``); the planner waits for an
end-effector goal on ``/usm/goal`` (``scripts/send_goal.sh 3 1 -5``).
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
    return LaunchDescription([
        IncludeLaunchDescription(PythonLaunchDescriptionSource(
            os.path.join(share, "launch", "simulation.launch.py"))),
        Node(package="usm_guidance", executable="ca_planner", name="ca_planner",
             parameters=[os.path.join(share, "config", "ca_planner.yaml"), SIM_TIME]),
    ])
