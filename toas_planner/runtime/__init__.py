"""Run-time support without ROS: loopback DDS environment, processes, periodic streaming."""
