"""Time-optimal asymmetric S-curve (TOAS) trajectory planning for a 9-DOF arm.

The core library (everything here except :mod:`toas_planner.ros`) never
imports rclpy, so it can be used and tested without a ROS installation.
"""

__version__ = "0.1.0"
