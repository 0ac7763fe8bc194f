"""Test-only talker/listener pair used to check where DDS traffic goes.

``loopback_probe.py talk N`` publishes std_msgs/String on /toas_probe until
a listener has matched and N messages went out; ``loopback_probe.py listen
N`` exits 0 once it received N messages (1 after a 20 s time-out).
"""

import sys
import time

from toas_planner.runtime.dds_env import apply_loopback_env

apply_loopback_env()

import rclpy  # noqa: E402
from std_msgs.msg import String  # noqa: E402


def main(argv):
    role, count = argv[1], int(argv[2])
    rclpy.init()
    node = rclpy.create_node(f"loopback_probe_{role}")
    received = []
    try:
        if role == "listen":
            node.create_subscription(String, "/toas_probe", received.append, 10)
            deadline = time.monotonic() + 20.0
            while len(received) < count and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.1)
            return 0 if len(received) >= count else 1
        publisher = node.create_publisher(String, "/toas_probe", 10)
        deadline = time.monotonic() + 20.0
        sent = 0
        while sent < 3 * count and time.monotonic() < deadline:
            if publisher.get_subscription_count() > 0:
                publisher.publish(String(data=f"probe {sent}"))
                sent += 1
            time.sleep(0.05)
        return 0
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main(sys.argv))
