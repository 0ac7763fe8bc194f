"""The servo_bridge node as a separate process, driven over ROS from the test."""

import time

import numpy as np
import pytest
import yaml
from ros_testing import REPO_ROOT, call_service, spin_until

NODE = "toas_planner.ros.servo_bridge_node"
PARAMS = REPO_ROOT / "config" / "servo_bridge.yaml"
SERVICES = ("/servo_bridge/enable", "/servo_bridge/disable", "/servo_bridge/reset_fault")
TOPICS = ("/joint_states", "/diagnostics")
NAMES = [f"joint{i + 1}" for i in range(9)]


def home():
    params = yaml.safe_load(PARAMS.read_text())["servo_bridge"]["ros__parameters"]
    return np.array(params["initial_position_rad"])


def test_config_home_is_the_robot_home_configuration():
    from toas_planner.robot import HOME_CONFIGURATION

    np.testing.assert_array_equal(home(), HOME_CONFIGURATION)


class Probe:
    """Test-side subscriber, command publisher and service clients."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger

        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self.node = node
        self.states = []
        self.diagnostics = None
        node.create_subscription(JointState, "/joint_states", self.states.append, qos)
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self.pub = node.create_publisher(JointState, "/joint_commands", qos)
        self.clients = {name: node.create_client(Trigger, f"/servo_bridge/{name}")
                        for name in ("enable", "disable", "reset_fault")}
        self._trigger = Trigger
        self._joint_state = JointState

    def _on_diag(self, msg):
        self.diagnostics = msg

    def call(self, name):
        return call_service(self.node, self.clients[name], self._trigger.Request(), timeout=15)

    def position(self):
        return np.array(self.states[-1].position)

    def drive_values(self):
        """Return {joint: {key: value}} of the latest diagnostics."""
        return {s.hardware_id.split("/", 1)[1]: {kv.key: kv.value for kv in s.values}
                for s in self.diagnostics.status}

    def wait_diag(self, predicate, timeout=10.0):
        return spin_until(self.node, lambda: self.diagnostics is not None
                          and predicate(self.drive_values()), timeout)

    def send(self, q, v, names=NAMES):
        msg = self._joint_state()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.name = list(names)
        msg.position = [float(x) for x in q]
        msg.velocity = [float(x) for x in v]
        self.pub.publish(msg)

    def stream_ramp(self, q_start, velocity, duration_s):
        """Publish a ramp at 200 Hz from a timer while spinning; return the last command."""
        t0 = time.monotonic()
        last = {}

        def tick():
            t = time.monotonic() - t0 + 0.005
            q = q_start + velocity * t
            self.send(q, velocity)
            last["q"] = q

        timer = self.node.create_timer(0.005, tick)
        try:
            spin_until(self.node, lambda: time.monotonic() - t0 > duration_s, duration_s + 5)
        finally:
            self.node.destroy_timer(timer)
        return last["q"]


def all_in(state):
    return lambda drives: all(d["state"] == state for d in drives.values())


@pytest.fixture
def bridge(launch_node, ros_node):
    launch_node(NODE, "--ros-args", "--params-file", str(PARAMS),
                wait_services=SERVICES, wait_topics=TOPICS)
    probe = Probe(ros_node)
    assert spin_until(ros_node, lambda: len(probe.states) > 0 and probe.diagnostics, 15)
    for client in probe.clients.values():
        assert client.wait_for_service(timeout_sec=15)
    return probe


def test_enable_stream_watchdog_fault_hold_and_reset(bridge):
    q_home = home()
    assert list(bridge.states[-1].name) == NAMES
    np.testing.assert_allclose(bridge.position(), q_home, atol=1e-12)
    assert bridge.wait_diag(all_in("Switch On Disabled"))

    response = bridge.call("enable")
    assert response.success, response.message
    assert bridge.wait_diag(all_in("Operation Enabled"))
    statuswords = [int(d["statusword"], 16) for d in bridge.drive_values().values()]
    assert all(w & 0x6F == 0x27 for w in statuswords)

    # Stream a 0.05 rad/s ramp on every joint for 1.5 s: the joints follow.
    velocity = np.full(9, 0.05)
    q_last = bridge.stream_ramp(q_home, velocity, 1.5)
    spin_until(bridge.node, lambda: False, 0.02)
    moved = bridge.position() - q_home
    assert np.all(moved > 0.06), moved
    # Behind the last command by the interpolation delay and the DDS latency.
    assert np.max(np.abs(bridge.position() - q_last)) < 0.05 * 0.05
    assert float(bridge.drive_values()["joint1"]["max_following_error_rad"]) < 0.01

    # Stop sending mid-motion: the watchdog faults every drive, which then holds.
    assert bridge.wait_diag(all_in("Fault"), timeout=5)
    drives = bridge.drive_values()
    assert all(d["last_fault"] == "command watchdog" for d in drives.values())
    assert all(int(d["statusword"], 16) & 0x4F == 0x08 for d in drives.values())
    assert all(s.level == s.ERROR for s in bridge.diagnostics.status)
    n_before = len(bridge.states)
    spin_until(bridge.node, lambda: False, 0.1)
    held = bridge.position()
    spin_until(bridge.node, lambda: False, 0.5)
    assert len(bridge.states) > n_before + 50  # /joint_states keeps coming
    np.testing.assert_array_equal(bridge.position(), held)
    assert np.all(np.array(bridge.states[-1].velocity) == 0.0)
    # It stopped at the acceleration limit: at most v^2 / (2 a) + one cycle past
    # where it was at the fault (joint 1: 0.05 rad/s, 2 rad/s^2).
    assert np.all(held - q_home < moved + 0.05 ** 2 / (2 * 2.0) + 0.05 * 0.06)

    response = bridge.call("enable")
    assert not response.success and "reset_fault" in response.message

    response = bridge.call("reset_fault")
    assert response.success, response.message
    assert bridge.wait_diag(all_in("Switch On Disabled"))
    response = bridge.call("enable")
    assert response.success, response.message
    assert bridge.wait_diag(all_in("Operation Enabled"))
    np.testing.assert_array_equal(bridge.position(), held)

    # Operational again: a new stream from the held position is followed.
    bridge.stream_ramp(held, -velocity, 0.6)
    spin_until(bridge.node, lambda: False, 0.02)
    assert np.all(bridge.position() < held - 0.02)
    drives = bridge.drive_values()
    assert all(d["state"] == "Operation Enabled" for d in drives.values())
    response = bridge.call("disable")
    assert response.success, response.message
    assert bridge.wait_diag(all_in("Switch On Disabled"))


def test_joint_states_at_200_hz_and_commands_by_name(bridge):
    spin_until(bridge.node, lambda: len(bridge.states) > 150, 10)
    stamps = [s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec for s in bridge.states]
    # Median period: robust against a busy shared machine.
    assert np.median(np.diff(stamps)) == pytest.approx(0.005, abs=0.0005)

    assert bridge.call("enable").success
    q_home = home()
    target = q_home + 0.01
    # Joint order differs from the bridge's: matched by name. Velocity 0: at rest.
    for _ in range(40):
        bridge.send(target[::-1], np.zeros(9), names=NAMES[::-1])
        spin_until(bridge.node, lambda: False, 0.005)
    spin_until(bridge.node, lambda: False, 0.5)
    np.testing.assert_allclose(bridge.position(), target, atol=1e-4)
    # A command naming an unknown joint is dropped; the node keeps serving.
    bridge.send(target, np.zeros(9), names=NAMES[:-1] + ["elbow"])
    spin_until(bridge.node, lambda: False, 0.3)
    drives = bridge.drive_values()
    assert all(d["state"] == "Operation Enabled" for d in drives.values())
    np.testing.assert_allclose(bridge.position(), target, atol=1e-4)
    assert bridge.call("disable").success


@pytest.mark.parametrize("key, value, expected", [
    ("acceleration_limit_rad_s2", [2.0] * 8 + [-1.0], r"acceleration_limit_rad_s2[8] must be > 0"),
    ("velocity_limit_rad_s", [1.0] * 4, "velocity_limit_rad_s must have 9 entries"),
    ("watchdog_timeout_s", "soon", "watchdog_timeout_s"),
    ("initial_position_rad", [0.0] * 8 + [4.0], "initial_position_rad[8]"),
    ("velocity_feedforward", 1.5, "velocity_feedforward must be a number in [0, 1]"),
])
def test_invalid_parameter_stops_node_naming_it(launch_node, tmp_path, key, value, expected):
    params = yaml.safe_load(PARAMS.read_text())
    params["servo_bridge"]["ros__parameters"][key] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(params))
    process = launch_node(NODE, "--ros-args", "--params-file", str(path))
    code = process.wait_exit(30)
    assert code == 2, process.log()
    assert "invalid parameter" in process.log() and expected in process.log()
