"""rclpy-free rosbag2 support: the MCAP bag reader and ROS message definitions."""
