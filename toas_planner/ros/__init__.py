"""ROS 2 layer of toas_planner: nodes, message conversion, bag writing and reading.

Importing this package does not import rclpy; the modules that need it
(nodes, :mod:`toas_planner.ros.bag_writer`, :mod:`toas_planner.ros.topic_echo`)
apply the loopback-only DDS environment before they import it.
"""
