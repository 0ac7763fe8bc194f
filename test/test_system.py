"""The ROS system end to end: planner + servo bridge as separate processes.

Failure modes users meet: the planner process dies mid-stream (the bridge
must fault on its watchdog and hold), the planner is terminated mid-run (its
bag must still read back whole with an independent reader), somebody watches
the stream with the echo emulation, and ``toas demo`` itself.
"""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from conftest import TEST_PLANNING_TIMEOUT_S
from ros_testing import (REPO_ROOT, call_service, check_bag_robot_model,
                         read_bag_with_rosbags, spin_until, warm_up_plan)
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from toas_planner.path.library import load_curve
from toas_planner.ros.conversions import plan_request
from toas_planner_interfaces.srv import PlanTrajectory

PLANNER = "toas_planner.ros.planner_node"
BRIDGE = "toas_planner.ros.servo_bridge_node"
PLANNER_PARAMS = REPO_ROOT / "config" / "toas_planner.yaml"
BRIDGE_PARAMS = REPO_ROOT / "config" / "servo_bridge.yaml"
PLAN = "/toas_planner/plan"
BRIDGE_SERVICES = ("/servo_bridge/enable", "/servo_bridge/disable", "/servo_bridge/reset_fault")
STREAM_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Topics (and types) of an execution's bag.
BAG_TOPICS = {
    "/toas_planner/planned_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/toas_planner/path": "nav_msgs/msg/Path",
    "/toas_planner/velocity_limit": "std_msgs/msg/Float64MultiArray",
    "/toas_planner/planned_speed": "std_msgs/msg/Float64MultiArray",
    "/toas_planner/segment_boundaries": "std_msgs/msg/Float64MultiArray",
    "/joint_commands": "sensor_msgs/msg/JointState",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/robot_description": "std_msgs/msg/String",
    "/toas_planner/markers": "visualization_msgs/msg/MarkerArray",
}
#: A joint held in Fault (brake) does not move at all; allow float noise only.
HOLD_TOLERANCE_RAD = 1e-6
#: Watchdog of the bridge under test: seconds, so that a planner stalled by a
#: loaded machine does not trip it mid-stream (the timeout itself is tested
#: on a fake clock in test_servo_bridge_core.py).
WATCHDOG_S = 2.0
#: dc clock: how late after its stamp a command may be sent and still be
#: applied in its cycle; generous, since a process on this shared machine
#: may wait tens of ms for a CPU (the logic: test_servo_bridge_dc.py).
LATE_WINDOW_S = 0.25
TIMING_PARAMS = (f"late_window_s:={LATE_WINDOW_S}", f"dc_buffer_s:={LATE_WINDOW_S + 0.05}")
BRIDGE_ARGS = ("--ros-args", "--params-file", str(BRIDGE_PARAMS),
               "-p", f"watchdog_timeout_s:={WATCHDOG_S}",
               *[arg for item in TIMING_PARAMS for arg in ("-p", item)])


def diamond_request(method="bla", execute=True):
    """Return a PlanTrajectory request for the built-in diamond."""
    return plan_request(load_curve("diamond"), method, execute=execute)


class Watcher:
    """Test-side view of the bus: commands, joint states, latest diagnostics by name."""

    def __init__(self, node):
        self.node = node
        self.commands = []
        self.states = []
        self.status = {}
        node.create_subscription(JointState, "/joint_commands", self.commands.append, STREAM_QOS)
        node.create_subscription(JointState, "/joint_states", self.states.append, STREAM_QOS)
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        self.bridge = {name: node.create_client(Trigger, f"/servo_bridge/{name}")
                       for name in ("enable", "disable", "reset_fault")}
        self.plan = node.create_client(PlanTrajectory, PLAN)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.status[status.name] = (status, {kv.key: kv.value for kv in status.values})

    def drives(self):
        """Return {joint: (DiagnosticStatus, values)} of the bridge's drives."""
        return {name.split(": ", 1)[1]: entry for name, entry in self.status.items()
                if name.startswith("servo_bridge: ")}

    def wait_drives(self, predicate, timeout=60.0):
        def ready():
            drives = self.drives()
            return len(drives) == 9 and all(predicate(s, v) for s, v in drives.values())
        return spin_until(self.node, ready, timeout)

    def trigger(self, name):
        # Answered within a few servo cycles: re-sent where the reply is lost
        # to a client the bridge has just discovered (see call_service). Each
        # is idempotent before a stream (every call here; a second enable
        # during one would clear its scheduled commands): enable, disable,
        # reset_fault again ("no drive in Fault").
        return call_service(self.node, self.bridge[name], Trigger.Request(), timeout=60,
                            resend_after=5.0)

    def spin(self, seconds):
        spin_until(self.node, lambda: False, seconds)


def in_state(state):
    return lambda status, values: values["state"] == state


def positions(msgs):
    return np.array([m.position for m in msgs])


def _start_system(launch_node, ros_node, tmp_path, bridge_args):
    launch_node(BRIDGE, *bridge_args,
                wait_services=BRIDGE_SERVICES, wait_topics=("/joint_states",))
    planner = launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                          "-p", f"bag_directory:={tmp_path / 'bags'}", wait_services=[PLAN])
    watcher = Watcher(ros_node)
    warm_up_plan(ros_node, watcher.plan)  # its plans execute: each sent once
    assert watcher.wait_drives(in_state("Switch On Disabled"), timeout=30)
    response = watcher.trigger("enable")
    assert response.success, response.message
    assert watcher.wait_drives(in_state("Operation Enabled"))
    return planner, watcher


@pytest.fixture
def system(launch_node, ros_node, tmp_path):
    """Bridge (watchdog WATCHDOG_S) and planner, drives Operation Enabled; (planner, watcher)."""
    return _start_system(launch_node, ros_node, tmp_path, BRIDGE_ARGS)


@pytest.fixture
def system_configured_watchdog(launch_node, ros_node, tmp_path):
    """As ``system``, with the watchdog of config/servo_bridge.yaml (250 ms).

    A stopped stream must trip the watchdog before the drives, still moving
    up to 0.8 rad/s against a demand that stopped, build a following error
    beyond 0.1 rad (which the seconds-long WATCHDOG_S would let happen).
    """
    return _start_system(launch_node, ros_node, tmp_path,
                         ("--ros-args", "--params-file", str(BRIDGE_PARAMS),
                          *[arg for item in TIMING_PARAMS for arg in ("-p", item)]))


def start_execution(watcher, min_commands):
    """Plan the diamond with execute; return the response once streaming is under way."""
    response = call_service(watcher.node, watcher.plan, diamond_request(), timeout=120)
    assert response.success, response.message
    assert spin_until(watcher.node, lambda: len(watcher.commands) >= min_commands, 60), \
        f"only {len(watcher.commands)} commands arrived"
    assert len(watcher.commands) < len(response.trajectory.points), "execution already over"
    return response


def test_planner_killed_mid_stream_bridge_faults_on_watchdog_holds_and_resets(
        system_configured_watchdog):
    planner, watcher = system_configured_watchdog
    q_home = positions(watcher.states[-1:])[0]
    start_execution(watcher, min_commands=200)  # 1 s into the motion
    planner.signal(signal.SIGKILL)
    assert planner.wait_exit(timeout=10) == -signal.SIGKILL

    def watchdog_fault(status, values):
        return (values["state"] == "Fault" and values["fault_active"] == "true"
                and values["last_fault"] == "command watchdog")
    assert watcher.wait_drives(watchdog_fault, timeout=30), \
        {j: v["state"] + "/" + v["last_fault"] for j, (_, v) in watcher.drives().items()}
    for status, values in watcher.drives().values():
        assert status.level == status.ERROR
        assert int(values["statusword"], 16) & 0x4F == 0x08  # CiA 402: Fault
    n_commands = len(watcher.commands)

    # Holding: once stopped, every further /joint_states sample at the same position.
    assert spin_until(watcher.node,
                      lambda: np.all(np.array(watcher.states[-1].velocity) == 0.0), 30)
    first = len(watcher.states)
    assert spin_until(watcher.node, lambda: len(watcher.states) > first + 50, 30)
    held = positions(watcher.states[first:])
    assert np.max(np.abs(held - held[0])) <= HOLD_TOLERANCE_RAD
    assert np.all(np.array(watcher.states[-1].velocity) == 0.0)
    # It had really moved: holding is not just standing at home.
    assert np.max(np.abs(held[0] - q_home)) > 1e-3
    assert len(watcher.commands) == n_commands  # nobody streams any more

    response = watcher.trigger("reset_fault")
    assert response.success, response.message
    assert watcher.wait_drives(in_state("Switch On Disabled"))
    response = watcher.trigger("enable")
    assert response.success, response.message
    assert watcher.wait_drives(lambda s, v: v["state"] == "Operation Enabled"
                               and v["fault_active"] == "false" and s.level == s.OK)
    n_states = len(watcher.states)
    assert spin_until(watcher.node, lambda: len(watcher.states) > n_states + 20, 30)
    np.testing.assert_allclose(positions(watcher.states[n_states:]),
                               np.broadcast_to(held[0], (len(watcher.states) - n_states, 9)),
                               rtol=0, atol=HOLD_TOLERANCE_RAD)


def test_a_goal_running_when_the_planner_gets_sigterm_ends_with_its_result(system):
    # Found in a hostile-client test: the node stopped the arm and closed the
    # bag, then shut down under the goal, whose client never got a result
    # ("feedback publisher is invalid" in the log). The goal must end
    # aborted, saying why, before the node exits.
    from action_msgs.msg import GoalStatus
    from test_execute_action import GoalRun, diamond_goal, ready_action_client

    planner, watcher = system
    client = ready_action_client(watcher.node)
    signalled = []

    def sigterm_at_20_percent(run, feedback):
        if feedback.fraction > 0.2 and not signalled:
            signalled.append(feedback.arc_length)
            planner.signal(signal.SIGTERM)

    run = GoalRun(watcher.node, client, diamond_goal(), on_feedback=sigterm_at_20_percent)
    status, result = run.wait(timeout=120)
    assert signalled, "the run ended before 20 % feedback"
    assert status == GoalStatus.STATUS_ABORTED, result.message
    assert "SIGTERM" in result.message and "came to rest at s = " in result.message, \
        result.message
    assert signalled[0] <= result.arc_length < result.path_length
    assert planner.wait_exit(timeout=60) == 0, planner.log()
    assert "failed" not in planner.log() and "Traceback" not in planner.log(), planner.log()


def test_bag_survives_sigterm_of_the_planner_mid_execution(system, tmp_path):
    planner, watcher = system
    response = start_execution(watcher, min_commands=100)
    planner.signal(signal.SIGTERM)
    assert planner.wait_exit(timeout=20) == 0, planner.log()

    bags = sorted((tmp_path / "bags").iterdir())
    assert len(bags) == 1, bags
    bag_dir = bags[0]
    assert (bag_dir / "metadata.yaml").is_file()
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"]
                   for t in info["topics_with_message_count"]}
    meta_types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
                  for t in info["topics_with_message_count"]}
    assert meta_types == BAG_TOPICS

    connections, connections_rows, _ = read_bag_with_rosbags(bag_dir)
    rows = [(topic, t, msg) for topic, _, t, msg in connections_rows]
    assert {topic: msgtype for topic, (msgtype, _) in connections.items()} == BAG_TOPICS
    counted = {topic: sum(1 for r in rows if r[0] == topic) for topic in BAG_TOPICS}
    assert counted == meta_counts
    assert info["message_count"] == len(rows)
    for topic in ("/toas_planner/planned_trajectory", "/toas_planner/path"):
        assert counted[topic] == 1
    assert counted["/joint_states"] > 0 and counted["/diagnostics"] > 0

    # The commands are a gap-free prefix of the planned trajectory, in order,
    # then the controlled stop SIGTERM asked for: it ends at rest.
    points = response.trajectory.points
    commands = [msg for topic, _, msg in rows if topic == "/joint_commands"]
    assert len(watcher.commands) <= len(commands) < len(points)
    sent = np.array([c.position for c in commands])
    planned = np.array([p.positions for p in points[:len(commands)]])
    same = np.all(sent == planned, axis=1)
    start = int(np.argmin(same)) if not same.all() else len(commands)
    assert start >= 100 and same[:start].all()
    # (the stop's first command is the plan's sample, its velocity recomputed)
    np.testing.assert_allclose(
        np.array([c.velocity for c in commands[:start]]),
        np.array([p.velocities for p in points[:start]]), rtol=0, atol=1e-12)
    assert np.all(np.array(commands[-1].velocity) == 0.0)
    assert "stopping" in planner.log() and "SIGTERM" in planner.log()
    assert list(commands[0].name) == list(response.trajectory.joint_names)
    log_times = [t for topic, t, _ in rows if topic == "/joint_commands"]
    assert np.all(np.diff(log_times) > 0)
    # Sent on absolute 200 Hz deadlines: a late send may be followed by a
    # burst, but the stream never runs ahead of its schedule (50 ms of slack
    # for the first send's own lateness, which the bag cannot see).
    assert log_times[-1] - log_times[0] >= (len(log_times) - 1) * 5e6 - 50e6
    planned_in_bag = next(msg for topic, _, msg in rows
                          if topic == "/toas_planner/planned_trajectory")
    assert len(planned_in_bag.points) == len(points)
    check_bag_robot_model(connections_rows, REPO_ROOT / "urdf" / "toas_9dof.urdf")


def test_echo_emulation_prints_the_commands_of_an_execution(launch_node, ros_node, ros_env,
                                                            tmp_path):
    # No servo bridge: the execution streams open-loop.
    launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                "-p", f"bag_directory:={tmp_path / 'bags'}",
                "-p", "require_drive_feedback:=false", wait_services=[PLAN])
    out, err = tmp_path / "echo.out", tmp_path / "echo.err"
    with open(out, "wb") as out_file, open(err, "wb") as err_file:
        echo = subprocess.Popen(
            [sys.executable, "-m", "toas_planner.ros.topic_echo", "/joint_commands",
             "--count", "3", "--timeout", "60"],
            env=ros_env, stdout=out_file, stderr=err_file, stdin=subprocess.DEVNULL,
            start_new_session=True, cwd=str(REPO_ROOT))
    try:
        # Plan once the echo subscribes, so it sees the stream from its start.
        assert spin_until(ros_node, lambda: ros_node.count_subscribers("/joint_commands") > 0
                          or echo.poll() is not None, 30), err.read_text()
        assert echo.poll() is None, err.read_text()
        client = ros_node.create_client(PlanTrajectory, PLAN)
        warm_up_plan(ros_node, client)  # the plan executes: sent once
        response = call_service(ros_node, client, diamond_request(), timeout=120)
        assert response.success, response.message
        assert echo.wait(timeout=60) == 0, err.read_text()
    finally:
        if echo.poll() is None:
            echo.send_signal(signal.SIGINT)
            try:
                echo.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(echo.pid, signal.SIGKILL)
                echo.wait(timeout=10)
    text = out.read_text()
    docs = [yaml.safe_load(doc) for doc in text.split("---\n")[:-1]]
    assert len(docs) == 3, text
    planned = np.array([p.positions for p in response.trajectory.points])
    # YAML floats round-trip exactly: every document is a row of the
    # trajectory, in order. (Consecutive on an idle machine; a reliable
    # keep-last reader that falls behind on a loaded one may miss a sample.)
    previous = -1
    for doc in docs:
        rows = np.flatnonzero(np.all(planned == np.array(doc["position"]), axis=1))
        rows = rows[rows > previous]
        assert rows.size >= 1, (doc["position"], previous)
        k = rows[0]
        assert doc["name"] == list(response.trajectory.joint_names)
        assert isinstance(doc["position"], list) and len(doc["position"]) == 9
        assert doc["velocity"] == list(response.trajectory.points[k].velocities)
        previous = k


#: Runs of the demo when the host stalls its stream (as ``HostStalled`` in
#: test_execute_action.py: the bridge dropped late commands, and the run failed).
DEMO_ATTEMPTS = 3
#: What the bridge logs for a command sent after its late window.
MISSED_FRAME = "dropped /joint_commands message: missed frame"


def run_demo_json(ros_env, out_dir):
    """Run ``toas demo --json`` as a user would (the test's bridge timing); return the process."""
    return subprocess.run(
        [sys.executable, "-m", "toas_planner.cli", "demo", "--json", "--out", str(out_dir),
         "--bridge-param", f"watchdog_timeout_s:={WATCHDOG_S}",
         *[arg for item in TIMING_PARAMS for arg in ("--bridge-param", item)],
         "--planner-param", f"planning_timeout:={TEST_PLANNING_TIMEOUT_S}"],
        env=ros_env, capture_output=True, text=True, timeout=300 + TEST_PLANNING_TIMEOUT_S,
        cwd=str(REPO_ROOT))


def test_toas_demo_json_exits_0_without_losses_or_faults_and_its_bag_reads_back(
        ros_env, tmp_path):
    for attempt in range(1, DEMO_ATTEMPTS + 1):
        out_dir = tmp_path / f"run{attempt}"
        result = run_demo_json(ros_env, out_dir)
        bridge_log = out_dir / "servo_bridge.log"
        stalled = bridge_log.exists() and MISSED_FRAME in bridge_log.read_text(errors="replace")
        if result.returncode == 0 or not stalled:
            break
        print(f"\nrun {attempt} of {DEMO_ATTEMPTS} failed after the bridge dropped late "
              f"commands (the host stalled the stream): {result.stderr[-500:]}")
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads(result.stdout)
    assert summary["commands_lost"] == 0
    assert summary["drive_faults"] == 0
    assert summary["commands_sent"] == summary["commands_received"] > 0
    assert summary["tracking_samples"] > 0
    connections, rosbags_rows, _ = read_bag_with_rosbags(summary["bag"])
    # The arm is in the bag: URDF, TF that reproduces FK of the joint states.
    assert check_bag_robot_model(rosbags_rows, REPO_ROOT / "urdf" / "toas_9dof.urdf") > 100
    rows = [(topic, t, msg) for topic, _, t, msg in rosbags_rows]
    assert {topic: msgtype for topic, (msgtype, _) in connections.items()} == BAG_TOPICS
    commands = [msg for topic, _, msg in rows if topic == "/joint_commands"]
    assert len(commands) == summary["commands_sent"]
    assert connections["/joint_commands"][1] == summary["commands_sent"]
    # Stamped on the 5 ms grid (the bridge's distributed clock applies each
    # at its cycle), so exactly one period apart.
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in commands])
    assert np.all(np.diff(stamps) == 5_000_000) and stamps[0] % 5_000_000 == 0
    # One count of commands: toas report on the same bag prints the demo's.
    report = subprocess.run(
        [sys.executable, "-m", "toas_planner.cli", "report", summary["bag"], "--out",
         str(tmp_path / "report"), "--json"],
        env=ros_env, capture_output=True, text=True, timeout=300, cwd=str(REPO_ROOT))
    assert report.returncode == 0, report.stderr[-3000:]
    reported = json.loads(report.stdout)
    reported = reported.get("summary", reported)
    for key in ("commands_sent", "commands_received", "commands_late", "commands_pending",
                "commands_lost"):
        assert reported[key] == summary[key], (key, reported[key], summary[key])
    assert (summary["commands_received"] + summary["commands_late"]
            + summary["commands_pending"] == summary["commands_sent"])


def test_execution_from_elsewhere_starts_with_an_approach_and_ends_on_the_path(
        launch_node, ros_node, tmp_path):
    from toas_planner.kinematics.robot import RobotModel

    home = RobotModel.from_urdf().home_configuration()
    elsewhere = home + np.linspace(-0.15, 0.15, 9)
    launch_node(BRIDGE, *BRIDGE_ARGS, "-p",
                "initial_position_rad:=[" + ", ".join(f"{x:.12g}" for x in elsewhere) + "]",
                wait_services=BRIDGE_SERVICES, wait_topics=("/joint_states",))
    launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                "-p", f"bag_directory:={tmp_path / 'bags'}", wait_services=[PLAN])
    watcher = Watcher(ros_node)
    warm_up_plan(ros_node, watcher.plan)  # its plan executes: sent once
    assert watcher.wait_drives(in_state("Switch On Disabled"), timeout=30)
    assert watcher.trigger("enable").success
    assert watcher.wait_drives(in_state("Operation Enabled"))
    response = call_service(ros_node, watcher.plan, diamond_request("bla"), timeout=120)
    assert response.success, response.message
    n_points = len(response.trajectory.points)

    def finished():
        status = watcher.status.get("toas_planner: command streamer", (None, {}))[1]
        return status.get("busy") == "false" and int(status.get("sent", 0)) > n_points

    assert spin_until(ros_node, finished, response.duration + 60.0)
    status = watcher.status["toas_planner: command streamer"][1]
    assert float(status["approach_s"]) > 0.0
    # The approach starts where the arm stood and ends at the trajectory's
    # start: every command sent is in the bag (a live subscriber may match late).
    bag = Path(status["bag"])
    watcher.spin(1.0)
    assert spin_until(ros_node, lambda: (bag / "metadata.yaml").is_file(), 30.0)
    from toas_planner.bags.reader import BagReader

    commands = [m.message.position for m in BagReader(bag).messages(["/joint_commands"])]
    assert len(commands) == int(status["planned"])
    np.testing.assert_allclose(commands[0], elsewhere, atol=1e-9)
    first = int(status["planned"]) - n_points
    np.testing.assert_allclose(commands[first], response.trajectory.points[0].positions,
                               atol=1e-12)
    assert all(v["fault_active"] == "false" for _, v in watcher.drives().values()), \
        {j: (v["state"], v["fault_active"], v["last_fault"], v["last_fault_message"])
         for j, (_, v) in watcher.drives().items()}
    # The joint states carry servo time and trail the wall clock by the
    # bridge's dc buffer (more when its process stalls): wait for the end.
    goal = np.array(response.trajectory.points[-1].positions)
    assert spin_until(ros_node, lambda: np.allclose(watcher.states[-1].position, goal,
                                                    rtol=0, atol=1e-3), 60), \
        np.array(watcher.states[-1].position) - goal
