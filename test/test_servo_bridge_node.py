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
    from toas_planner.kinematics.robot import HOME_CONFIGURATION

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
        # Deep enough for seconds of 200 Hz states while the test thread is
        # not spinning (a 10-deep reader lost most of them on a loaded host).
        node.create_subscription(JointState, "/joint_states", self.states.append,
                                 QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.VOLATILE))
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self.pub = node.create_publisher(JointState, "/joint_commands", qos)
        self.clients = {name: node.create_client(Trigger, f"/servo_bridge/{name}")
                        for name in ("enable", "disable", "reset_fault")}
        self._trigger = Trigger
        self._joint_state = JointState

    def _on_diag(self, msg):
        self.diagnostics = msg

    def call(self, name):
        # Re-sent where the reply is lost to a client the bridge has just
        # discovered (see call_service); idempotent while nothing streams
        # (every call here: a second enable would clear scheduled commands).
        return call_service(self.node, self.clients[name], self._trigger.Request(), timeout=60,
                            resend_after=5.0)

    def position(self):
        return np.array(self.states[-1].position)

    def drive_values(self):
        """Return {joint: {key: value}} of the latest diagnostics."""
        return {s.hardware_id.split("/", 1)[1]: {kv.key: kv.value for kv in s.values}
                for s in self.diagnostics.status}

    def wait_diag(self, predicate, timeout=60.0):
        return spin_until(self.node, lambda: self.diagnostics is not None
                          and predicate(self.drive_values()), timeout)

    def send(self, q, v, names=NAMES):
        msg = self._joint_state()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.name = list(names)
        msg.position = [float(x) for x in q]
        msg.velocity = [float(x) for x in v]
        self.pub.publish(msg)

    def stream_ramp(self, q_start, velocity, n_commands):
        """Publish ``n_commands`` of a ramp from a 200 Hz timer; return the last command.

        Command k is ``q_start + velocity * (k + 1) * 5 ms`` whenever it goes
        out: a stalled test process delays the ramp, it never makes it jump.
        """
        sent = []

        def tick():
            if len(sent) < n_commands:
                q = q_start + velocity * (len(sent) + 1) * 0.005
                self.send(q, velocity)
                sent.append(q)

        timer = self.node.create_timer(0.005, tick)
        try:
            assert spin_until(self.node, lambda: len(sent) >= n_commands, 60 + n_commands * 0.005)
        finally:
            self.node.destroy_timer(timer)
        return sent[-1]

    def wait_position(self, predicate, timeout=30.0):
        """Spin until the latest joint state satisfies ``predicate(position)``."""
        return spin_until(self.node, lambda: bool(self.states) and predicate(self.position()),
                          timeout)

    def commands_received(self):
        return int(self.drive_values()["joint1"]["commands_received"])


def all_in(state):
    return lambda drives: all(d["state"] == state for d in drives.values())


#: Watchdog of the node under test: seconds, so that a stalled test process
#: (the command stream here) on a loaded machine does not trip it; the
#: timeout itself is tested on a fake clock in test_servo_bridge_core.py.
WATCHDOG_S = 2.0
#: dc clock: a command may be sent this late after its stamp and still be
#: applied in its cycle. On this shared machine a process waits tens of ms
#: for a CPU between stamping and sending; the window's logic is tested in
#: test_servo_bridge_dc.py.
LATE_WINDOW_S = 0.25
BRIDGE_ARGS = ("-p", f"watchdog_timeout_s:={WATCHDOG_S}", "-p", f"late_window_s:={LATE_WINDOW_S}",
               "-p", f"dc_buffer_s:={LATE_WINDOW_S + 0.05}")


@pytest.fixture
def bridge(launch_node, ros_node):
    launch_node(NODE, "--ros-args", "--params-file", str(PARAMS),
                *BRIDGE_ARGS, wait_services=SERVICES, wait_topics=TOPICS)
    probe = Probe(ros_node)
    assert spin_until(ros_node, lambda: len(probe.states) > 0 and probe.diagnostics, 30)
    for client in probe.clients.values():
        assert client.wait_for_service(timeout_sec=30)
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

    # Stream a 0.05 rad/s ramp on every joint, 300 commands (1.5 s): the
    # joints follow to the last command (plus at most the one segment the
    # interpolator extrapolates when the stream ends).
    velocity = np.full(9, 0.05)
    q_last = bridge.stream_ramp(q_home, velocity, 300)
    np.testing.assert_allclose(q_last - q_home, 0.075, rtol=1e-9)
    step = 0.05 * 0.005
    assert bridge.wait_position(lambda q: np.all(q > q_last - step)), bridge.position() - q_last
    assert float(bridge.drive_values()["joint1"]["max_following_error_rad"]) < 0.01

    # Stop sending mid-motion: the watchdog faults every drive, which then holds.
    assert bridge.wait_diag(all_in("Fault"), timeout=30 + WATCHDOG_S)
    drives = bridge.drive_values()
    assert all(d["last_fault"] == "command watchdog" for d in drives.values())
    assert all(int(d["statusword"], 16) & 0x4F == 0x08 for d in drives.values())
    assert all(s.level == s.ERROR for s in bridge.diagnostics.status)
    assert spin_until(bridge.node, lambda: np.all(np.array(bridge.states[-1].velocity) == 0.0),
                      30)
    n_before = len(bridge.states)
    held = bridge.position()
    # /joint_states keeps coming, every one at the held position.
    assert spin_until(bridge.node, lambda: len(bridge.states) > n_before + 50, 30)
    for state in bridge.states[n_before:]:
        np.testing.assert_array_equal(np.array(state.position), held)
        assert np.all(np.array(state.velocity) == 0.0)
    # Where it stands: past the last command by at most the extrapolated
    # segment plus the stop at the acceleration limit (0.05 rad/s, 2 rad/s^2).
    assert np.all(held > q_last - step)
    assert np.all(held < q_last + step + 0.05 ** 2 / (2 * 2.0) + 1e-6)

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
    q_back = bridge.stream_ramp(held, -velocity, 120)
    np.testing.assert_allclose(held - q_back, 0.03, rtol=1e-9)
    assert bridge.wait_position(lambda q: np.all(q < q_back + step)), bridge.position() - q_back
    drives = bridge.drive_values()
    assert all(d["state"] == "Operation Enabled" for d in drives.values())
    response = bridge.call("disable")
    assert response.success, response.message
    assert bridge.wait_diag(all_in("Switch On Disabled"))


def test_joint_states_at_200_hz_and_commands_by_name(bridge):
    assert spin_until(bridge.node, lambda: len(bridge.states) > 400, 60)
    stamps = np.array([s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec
                       for s in bridge.states])
    assert np.all(np.diff(stamps) >= 0)
    # About 200 Hz: loose bounds (a stalled publisher catches up in a burst);
    # the schedule itself is tested on a fake clock in test_servo_bridge_core.py.
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert 100.0 < rate < 300.0, rate

    assert bridge.call("enable").success
    q_home = home()
    target = q_home + 0.01
    # The 40 commands are counted below: the bridge must have matched first.
    assert spin_until(bridge.node, lambda: bridge.pub.get_subscription_count() > 0, 30)
    # Joint order differs from the bridge's: matched by name. Velocity 0: at rest.
    for _ in range(40):
        bridge.send(target[::-1], np.zeros(9), names=NAMES[::-1])
        spin_until(bridge.node, lambda: False, 0.005)
    assert bridge.wait_position(lambda q: np.allclose(q, target, rtol=0, atol=1e-4)), \
        bridge.position() - target
    # A command naming an unknown joint is dropped (counted, once the bridge
    # had it); the node keeps serving.
    assert bridge.wait_diag(lambda d: int(d["joint1"]["commands_received"]) >= 40, 30)
    before = bridge.commands_received()
    bridge.send(target + 0.01, np.zeros(9), names=NAMES[:-1] + ["elbow"])
    assert bridge.wait_diag(lambda d: int(d["joint1"]["commands_received"]) > before, 30)
    drives = bridge.drive_values()
    assert all(d["state"] == "Operation Enabled" for d in drives.values())
    np.testing.assert_allclose(bridge.position(), target, atol=1e-4)
    assert bridge.call("disable").success


def test_forward_position_controller_commands_in_urdf_joint_order(bridge):
    """ros2_control's forward_command_controller convention moves the drives too."""
    from std_msgs.msg import Float64MultiArray
    from toas_planner import interface_names as ifn
    from toas_planner.ros import interfaces as ifc

    pub = ifc.publisher(bridge.node, ifn.FORWARD_COMMANDS)
    assert spin_until(bridge.node, lambda: pub.get_subscription_count() > 0, 30)
    assert bridge.call("enable").success
    # A different offset per joint: a reordering would show.
    target = home() + 0.002 * np.arange(1, 10)
    for _ in range(40):
        pub.publish(Float64MultiArray(data=[float(x) for x in target]))
        spin_until(bridge.node, lambda: False, 0.005)
    assert bridge.wait_position(lambda q: np.allclose(q, target, rtol=0, atol=1e-4)), \
        bridge.position() - target
    # The wrong number of positions is dropped (counted); the drives hold.
    assert bridge.wait_diag(lambda d: int(d["joint1"]["commands_received"]) >= 40, 30)
    before = bridge.commands_received()
    pub.publish(Float64MultiArray(data=[float(x) for x in target[:-1] + 0.05]))
    assert bridge.wait_diag(lambda d: int(d["joint1"]["commands_received"]) > before, 30)
    assert all(d["state"] == "Operation Enabled" for d in bridge.drive_values().values())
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


def _stamped_profile_run(probe, pub, q_start, t0_ns, n=100):
    """Publish a stamped rest-to-rest profile ahead of time; return (t, q - q_start)."""
    from sensor_msgs.msg import JointState

    peak = np.linspace(0.05, 0.2, 9)
    t = np.arange(n) * 0.005
    v = np.sin(np.pi * t / t[-1])[:, None] ** 2 * peak
    q = q_start + np.cumsum(v, axis=0) * 0.005
    for k in range(n):  # all at once, ahead of their stamps: none is late
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t0_ns + k * 5_000_000, 10**9)
        msg.name = NAMES
        msg.position = q[k].tolist()
        msg.velocity = v[k].tolist()
        pub.publish(msg)
    # When this process could not publish them all before the first stamp
    # (a host stall of more than the lead), the input itself was late: the
    # caller retries rather than judge the bridge on it.
    published_in_time = time.time_ns() < t0_ns
    t_end_ns = t0_ns + n * 5_000_000 + 300_000_000

    def stamp(s):
        return s.header.stamp.sec * 10**9 + s.header.stamp.nanosec

    assert spin_until(probe.node, lambda: stamp(probe.states[-1]) > t_end_ns, 60)
    rows = [(stamp(s) - t0_ns, np.array(s.position)) for s in probe.states
            if t0_ns <= stamp(s) <= t_end_ns]
    return (published_in_time, np.array([r[0] for r in rows]),
            np.array([r[1] for r in rows]) - q_start)


def test_the_same_stamped_stream_gives_the_same_joint_states_run_to_run(bridge):
    assert bridge.call("enable").success
    assert bridge.wait_diag(all_in("Operation Enabled"))
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    # A deep reader: after a stall the bridge publishes the states it kept
    # in a burst, which a 10-deep reader of a busy process may overflow.
    states = []
    bridge.node.create_subscription(
        JointState, "/joint_states", states.append,
        QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE))
    bridge.states = states
    assert spin_until(bridge.node, lambda: len(states) > 0, 30)
    # One deep publisher for both runs, its match with the bridge's reader
    # confirmed first (a volatile reader that matches late misses what was
    # published before): an unstamped at-rest command at home, which the
    # bridge counts and which moves nothing.
    pub = bridge.node.create_publisher(
        JointState, "/joint_commands",
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE))
    confirm = JointState(name=NAMES, position=home().tolist(), velocity=[0.0] * 9)

    last_sent = [0.0]

    def matched():
        if time.monotonic() - last_sent[0] > 2.0:  # a few, not a flood
            pub.publish(confirm)
            last_sent[0] = time.monotonic()
        return bridge.diagnostics is not None and bridge.commands_received() > 0
    assert spin_until(bridge.node, matched, 60)
    # Every confirmation taken by the drives before the stamped runs start.
    assert bridge.wait_diag(lambda d: d["joint1"]["commands_applied"]
                            == d["joint1"]["commands_received"], 30)
    results = []
    q_start = home()
    previous_end_ns = 0
    attempts = 0
    while len(results) < 2:
        attempts += 1
        assert attempts <= 6, "this process could not publish 100 commands in 1.5 s 6 times"
        # A new stream: more than the watchdog timeout after the last one.
        assert spin_until(bridge.node, lambda: time.time_ns() > previous_end_ns
                          + (WATCHDOG_S + 0.1) * 1e9, 30)
        # First stamp on the 5 ms grid, 1.5 s ahead (publishing 100 commands
        # took most of a second on a loaded machine; the bridge refuses
        # stamps more than 2 s ahead of their send time).
        t0_ns = (time.time_ns() // 5_000_000 + 300) * 5_000_000
        previous_end_ns = t0_ns + 100 * 5_000_000
        in_time, t_run, dq_run = _stamped_profile_run(bridge, pub, q_start, t0_ns)
        assert bridge.wait_diag(lambda d: d["joint1"]["stream_start_ns"] == str(t0_ns)
                                and int(d["joint1"]["stream_commands_applied"])
                                + int(d["joint1"]["stream_commands_late"]) == 100, 30), \
            (t0_ns, {k: v for k, v in bridge.drive_values()["joint1"].items()
                     if k.startswith(("stream", "commands", "servo"))})
        q_start = bridge.position()
        if not in_time:
            continue  # the input was late, not the bridge: run again
        # Sent before their stamps, so every one was applied in its cycle.
        assert bridge.drive_values()["joint1"]["stream_commands_applied"] == "100"
        assert bridge.drive_values()["joint1"]["stream_commands_late"] == "0"
        results.append((t_run, dq_run))
    (t_a, dq_a), (t_b, dq_b) = results
    # Joint states stamped with servo time, every 5 ms from the stream's start,
    # none lost: the same samples in both runs ...
    np.testing.assert_array_equal(t_a, t_b)
    assert len(t_a) > 150 and np.all(np.diff(t_a) == 5_000_000)
    # ... and the same motion relative to the start, to rounding, whatever the
    # load of the machine did to the two runs.
    np.testing.assert_allclose(dq_a, dq_b, rtol=0, atol=1e-9)
    assert np.max(np.abs(dq_a)) > 0.03  # it moved (joint 9: 0.05 rad)
    # Accelerations within the hardware limits (the profile asks for < 1.3 rad/s^2).
    acc = np.diff(dq_a, 2, axis=0) / 0.005 ** 2
    assert np.max(np.abs(acc)) < 2.0
    assert bridge.call("disable").success


def test_the_bursting_writers_keep_a_whole_burst_with_the_declared_policies(ros_node):
    """A reliable writer resends only from its history: it must hold a burst."""
    from rclpy.qos import ReliabilityPolicy
    from toas_planner import interface_names as ifn
    from toas_planner.ros import interfaces as ifc
    from toas_planner.ros.planner_node import COMMAND_WRITER_DEPTH
    from toas_planner.ros.servo_bridge_node import DC_COMMAND_DEPTH, STATE_WRITER_DEPTH
    from toas_planner.servo.bridge import MAX_STORED_SAMPLES

    # The bridge publishes at most what it kept; the planner's writer holds
    # as many commands as the bridge's dc reader.
    assert STATE_WRITER_DEPTH >= MAX_STORED_SAMPLES
    assert COMMAND_WRITER_DEPTH >= DC_COMMAND_DEPTH
    for topic, depth in ((ifn.JOINT_STATES, STATE_WRITER_DEPTH),
                         (ifn.JOINT_COMMANDS, COMMAND_WRITER_DEPTH)):
        pub = ifc.publisher(ros_node, topic, depth=depth)
        declared = ifc.qos_profile(topic)
        assert pub.qos_profile.depth == depth
        assert pub.qos_profile.reliability == declared.reliability == ReliabilityPolicy.RELIABLE
        assert pub.qos_profile.durability == declared.durability
        ros_node.destroy_publisher(pub)
