"""The part of every graph below the guidance: the simulator, the dynamic controller
and the thrust allocation (and the recorder with ``record:=true``). Included by
``path_following.launch.py`` and ``collision_avoidance.launch.py``:

    ros2 launch usm_bringup simulation.launch.py [scenario:=NAME] [record:=true bag:=DIR]

The simulator runs on the wall clock without end in the scenario's world
(default ``open_water``). Every node runs on its params file in ``config/``
(the defaults its code declares) with sim time, as under ``usm_run_scenario``
(``tests/test_launch.py`` checks it).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

SIM_TIME = {"use_sim_time": True}
# the simulator zeroes the thrust 0.3 s after a controller's last command (live graph)
LIVE_SIM = {"mode": "realtime", "duration": 0.0, "watchdog_timeout": 0.3}


def generate_launch_description() -> LaunchDescription:
    config = os.path.join(get_package_share_directory("usm_bringup"), "config")
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="open_water",
                              description="world and initial state: a scenario file or name"),
        DeclareLaunchArgument("record", default_value="false",
                              description="also record every topic (usm_recorder)"),
        DeclareLaunchArgument("bag", default_value="",
                              description="bag folder to create (default usm_bag_<date>_<time>)"),
        Node(package="usm_msgs_py", executable="usm_recorder", name="usm_recorder",
             parameters=[os.path.join(config, "usm_recorder.yaml"), SIM_TIME,
                         {"output": LaunchConfiguration("bag")}],
             condition=IfCondition(LaunchConfiguration("record"))),
        Node(package="usm_sim", executable="usm_sim", name="usm_sim",
             parameters=[os.path.join(config, "usm_sim.yaml"), SIM_TIME, LIVE_SIM,
                         {"scenario": LaunchConfiguration("scenario")}]),
        Node(package="usm_motion_control", executable="thrust_allocation",
             name="thrust_allocation",
             parameters=[os.path.join(config, "thrust_allocation.yaml"), SIM_TIME]),
        Node(package="usm_motion_control", executable="dynamic_controller",
             name="dynamic_controller",
             parameters=[os.path.join(config, "dynamic_controller.yaml"), SIM_TIME]),
    ])
