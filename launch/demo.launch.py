"""Launch the servo bridge and the planner with their parameter files (the demo's system).

    ros2 launch toas_planner demo.launch.py            # bridge + planner
    ros2 launch toas_planner demo.launch.py live:=true  # + the Foxglove live view

Then enable the drives (``ros2 service call /servo_bridge/enable
std_srvs/srv/Trigger``) and call ``/toas_planner/plan`` with ``execute``.
Both nodes keep DDS on the loopback interface themselves (set
``TOAS_KEEP_DDS_ENV=1`` to keep your own DDS set-up).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return the bridge, the planner and (with ``live:=true``) the live view."""
    config = os.path.join(get_package_share_directory("toas_planner"), "config")
    return LaunchDescription([
        DeclareLaunchArgument("live", default_value="false",
                              description="also start the Foxglove live view (toas_live)"),
        DeclareLaunchArgument("live_port", default_value="8765",
                              description="port of the live view on 127.0.0.1"),
        Node(package="toas_planner", executable="servo_bridge", name="servo_bridge",
             parameters=[os.path.join(config, "servo_bridge.yaml")], output="screen"),
        Node(package="toas_planner", executable="planner_node", name="toas_planner",
             parameters=[os.path.join(config, "toas_planner.yaml")], output="screen"),
        Node(package="toas_planner", executable="live_view", name="toas_live",
             parameters=[{"port": LaunchConfiguration("live_port")}], output="screen",
             condition=IfCondition(LaunchConfiguration("live"))),
    ])
