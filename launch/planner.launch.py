"""Launch the planner node alone with its parameter file.

    ros2 launch toas_planner planner.launch.py

For a real drive bridge of your own, or the simulated one started apart.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    """Return the planner node with ``config/toas_planner.yaml``."""
    config = os.path.join(get_package_share_directory("toas_planner"), "config")
    return LaunchDescription([
        Node(package="toas_planner", executable="planner_node", name="toas_planner",
             parameters=[os.path.join(config, "toas_planner.yaml")], output="screen"),
    ])
