"""Simulated EtherCAT-style joint-servo drives (pure core, no rclpy).

``cia402``: the CiA 402 drive state machine; ``drive_model``: joint
dynamics at the 1 kHz servo cycle; ``bridge``: nine drives, faults and
diagnostics behind one object the ROS node wraps.
"""
