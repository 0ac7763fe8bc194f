"""The planner watches its drives: no streaming to disabled drives or to a dead bridge."""

import signal

import pytest
from ros_testing import call_service, read_bag_with_rosbags, spin_until, warm_up_plan
from test_system import (BRIDGE, BRIDGE_ARGS, BRIDGE_SERVICES, PLAN, PLANNER,
                         PLANNER_PARAMS, Watcher, diamond_request, in_state)

STREAMER = "toas_planner: command streamer"


def _start(launch_node, ros_node, tmp_path):
    bridge = launch_node(BRIDGE, *BRIDGE_ARGS, wait_services=BRIDGE_SERVICES,
                         wait_topics=("/joint_states",))
    planner = launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                          "-p", f"bag_directory:={tmp_path / 'bags'}", wait_services=[PLAN])
    watcher = Watcher(ros_node)
    warm_up_plan(ros_node, watcher.plan)  # its plans execute: each sent once
    assert watcher.wait_drives(in_state("Switch On Disabled"), timeout=30)
    return bridge, planner, watcher


def test_execute_to_disabled_drives_is_refused_and_nothing_is_streamed(
        launch_node, ros_node, tmp_path):
    _, planner, watcher = _start(launch_node, ros_node, tmp_path)
    response = call_service(ros_node, watcher.plan, diamond_request("bla"), timeout=120)
    assert not response.success
    assert response.message.startswith("drives not enabled"), response.message
    assert "joint1: Switch On Disabled" in response.message
    print(f"\ndisabled drives: {response.message}")
    assert watcher.commands == []
    assert not (tmp_path / "bags").exists() or not any((tmp_path / "bags").iterdir())
    # Once enabled, the same request executes.
    assert watcher.trigger("enable").success
    assert watcher.wait_drives(in_state("Operation Enabled"), timeout=30)
    response = call_service(ros_node, watcher.plan, diamond_request("bla"), timeout=120)
    assert response.success, response.message
    assert spin_until(ros_node, lambda: len(watcher.commands) > 0, 60)


def test_bridge_killed_mid_run_stops_the_stream_with_an_error_in_the_bag(
        launch_node, ros_node, tmp_path):
    bridge, planner, watcher = _start(launch_node, ros_node, tmp_path)
    assert watcher.trigger("enable").success
    assert watcher.wait_drives(in_state("Operation Enabled"), timeout=30)
    request = diamond_request("bla")
    request.limits = "experiment"  # about 112 s: the run is surely under way
    response = call_service(ros_node, watcher.plan, request, timeout=120)
    assert response.success, response.message
    assert spin_until(ros_node, lambda: len(watcher.commands) >= 100, 60)
    bridge.signal(signal.SIGKILL)

    def failed():
        entry = watcher.status.get(STREAMER)
        return entry is not None and entry[0].level == entry[0].ERROR

    assert spin_until(ros_node, failed, 60), watcher.status.get(STREAMER)
    status, values = watcher.status[STREAMER]
    print(f"\nbridge killed: {status.message}")
    assert "feedback lost: no /joint_states" in status.message
    assert int(values["sent"]) < int(values["planned"])
    bags = tmp_path / "bags"
    assert spin_until(ros_node, lambda: any((d / "metadata.yaml").is_file()
                                            for d in bags.iterdir()), 60)
    bag_dir = next(d for d in bags.iterdir() if (d / "metadata.yaml").is_file())
    _, rows, _ = read_bag_with_rosbags(bag_dir)
    recorded = [s for topic, _, _, msg in rows if topic == "/diagnostics"
                for s in msg.status if s.name == STREAMER and s.level == s.ERROR]
    assert recorded and "feedback lost" in recorded[0].message
    commands = sum(1 for topic, *_ in rows if topic == "/joint_commands")
    assert commands == int(values["sent"]) < len(response.trajectory.points)
    # The node itself is fine and answers.
    good = call_service(ros_node, watcher.plan, diamond_request("bla", execute=False),
                        timeout=120)
    assert good.success, good.message


def _stream_with_bag(launch_node, ros_node, tmp_path):
    """Start the planner alone (open-loop) and one diamond execution with a bag.

    Returns the planner, the reply, the commands received so far (a live
    list) and the last streamer status (a live dict), once 20 commands came.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from toas_planner_interfaces.srv import PlanTrajectory

    planner = launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                          "-p", f"bag_directory:={tmp_path / 'bags'}",
                          "-p", "require_drive_feedback:=false", wait_services=[PLAN])
    commands, status = [], {}
    ros_node.create_subscription(JointState, "/joint_commands", commands.append, 10)
    ros_node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda msg: status.update({s.name: s for s in msg.status}), 10)
    client = ros_node.create_client(PlanTrajectory, PLAN)
    warm_up_plan(ros_node, client)  # the plan executes: sent once
    response = call_service(ros_node, client, diamond_request("bla"), timeout=120)
    assert response.success, response.message
    assert spin_until(ros_node, lambda: len(commands) >= 20, 60)
    return planner, response, commands, status


def _wait_bag_lost(ros_node, planner, response, status):
    """Wait for ``bag lost`` on the streamer status; check it is one line, no traceback."""
    def bag_lost():
        entry = status.get(STREAMER)
        return entry is not None and "bag lost" in entry.message

    assert spin_until(ros_node, bag_lost, response.duration + 60), status.get(STREAMER)
    assert status[STREAMER].level == status[STREAMER].ERROR
    assert planner.alive()
    assert "Traceback" not in planner.log(), planner.log()
    assert "bag lost" in planner.log()
    return status[STREAMER]


def test_bag_directory_removed_mid_run_is_reported_as_bag_lost(launch_node, ros_node,
                                                               tmp_path):
    import shutil

    planner, response, _, status = _stream_with_bag(launch_node, ros_node, tmp_path)
    shutil.rmtree(tmp_path / "bags")
    lost = _wait_bag_lost(ros_node, planner, response, status)
    print(f"\nbag removed: {lost.message}")
    assert "no longer exists" in lost.message and "reindex" not in lost.message


def test_bag_directory_made_read_only_mid_run_is_reported_and_reindex_recovers_it(
        launch_node, ros_node, tmp_path):
    from ros_testing import unwritable_directory
    from toas_planner.cli import main

    planner, response, commands, status = _stream_with_bag(launch_node, ros_node, tmp_path)
    (bag_dir,) = (tmp_path / "bags").iterdir()
    with unwritable_directory(bag_dir):
        lost = _wait_bag_lost(ros_node, planner, response, status)
        print(f"\nbag made read-only: {lost.message}")
        assert "metadata.yaml not written" in lost.message
        assert f"toas bag reindex {bag_dir}" in lost.message
        assert not (bag_dir / "metadata.yaml").exists()
    # The MCAP is complete: rebuilt metadata makes the bag readable by rosbags,
    # with every command the streamer reports as sent.
    assert main(["bag", "reindex", str(bag_dir)]) == 0
    connections, rows, _ = read_bag_with_rosbags(bag_dir)
    sent = int({kv.key: kv.value for kv in lost.values}["sent"])
    assert connections["/joint_commands"] == ("sensor_msgs/msg/JointState", sent)
    assert sent >= len(commands) > 0


def test_the_following_check_judges_a_joint_state_by_its_stamp_not_by_its_arrival():
    """A joint state that arrives seconds late is compared with the commands due at its stamp."""
    from types import SimpleNamespace

    import numpy as np

    from toas_planner.ros.planner_node import FEEDBACK_WINDOW_S, PlannerNode

    ts, stamp0 = 0.005, 1_000_000_000
    sent_q = [np.full(2, 0.001 * k) for k in range(3000)]  # 0.2 rad/s on both joints
    node = SimpleNamespace(
        config=SimpleNamespace(feedback_timeout=1.0, feedback_max_error_rad=0.5,
                               sample_period=ts),
        joint_names=("joint1", "joint2"), _measured_at=float("inf"),
        _drives_not_enabled=lambda: "")

    def check(k_stamp, q):
        node._measured = (np.asarray(q, dtype=float), stamp0 + round(k_stamp * ts * 1e9))
        return PlannerNode._feedback_failure(node, sent_q, stamp0)

    # Stamped at command 1000 and where command 1000 put it, 10 s of commands
    # later: the bridge is late, the arm is not off its commands.
    assert check(1000, sent_q[1000]) == ""
    # Lagging its command within the window is fine; beyond it is not.
    lag = round(0.5 * FEEDBACK_WINDOW_S / ts)
    assert check(1000, sent_q[1000 - lag]) == ""
    failure = check(1000, [sent_q[1000][0], sent_q[1000][1] + 0.6])
    assert failure.startswith("following error: joint2 is 0.6") and "before its joint" in failure
    # Before the first command's stamp (at rest before the stream): command 0.
    assert check(-50, sent_q[0]) == ""
    assert "joint1" in check(-50, [0.7, 0.0])


def _publish_enabled_drives(ros_node):
    """Report every drive Operation Enabled on /diagnostics at 10 Hz while ``ros_node`` spins.

    A bridge whose diagnostics arrive but whose /joint_states do not: the
    planner then lacks only the measured joints.
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from toas_planner import interface_names as ifn
    from toas_planner.ros import interfaces as ifc
    from toas_planner.ros.planner_node import DRIVE_STATUS_PREFIX

    publisher = ifc.publisher(ros_node, ifn.DIAGNOSTICS)
    msg = DiagnosticArray(status=[
        DiagnosticStatus(name=f"{DRIVE_STATUS_PREFIX}joint{i}",
                         values=[KeyValue(key="state", value="Operation Enabled")])
        for i in range(1, 10)])
    return ros_node.create_timer(0.1, lambda: publisher.publish(msg))


def test_execute_without_measured_joints_is_refused_and_nothing_is_streamed(
        launch_node, ros_node, tmp_path):
    """With drive feedback required, no /joint_states: no execution, not one without approach."""
    from action_msgs.msg import GoalStatus
    from test_execute_action import SEND_GOAL, GoalRun, Result, diamond_goal, \
        ready_action_client

    launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                "-p", f"bag_directory:={tmp_path / 'bags'}", wait_services=[PLAN, SEND_GOAL])
    watcher = Watcher(ros_node)
    warm_up_plan(ros_node, watcher.plan)  # its plans execute: each sent once
    # No bridge at all: both parts of the feedback are missing, each named.
    response = call_service(ros_node, watcher.plan, diamond_request("bla"), timeout=120)
    print(f"\nno bridge: {response.message}")
    assert not response.success
    assert response.message.startswith("drives not enabled (joint1: no report"), \
        response.message
    assert "no /joint_states received" in response.message
    # Drives reported enabled, joint states absent: refused for the joints alone.
    _publish_enabled_drives(ros_node)
    assert watcher.wait_drives(in_state("Operation Enabled"), timeout=30)
    response = call_service(ros_node, watcher.plan, diamond_request("bla"), timeout=120)
    print(f"no /joint_states: {response.message}")
    assert not response.success
    assert response.message.startswith("no /joint_states received; is the servo bridge "
                                       "running?"), response.message
    client = ready_action_client(ros_node)
    run = GoalRun(ros_node, client, diamond_goal())
    assert run.handle.accepted
    status, result = run.wait()
    print(f"execute_path: {result.message}")
    assert status == GoalStatus.STATUS_ABORTED and result.status == Result.STATUS_ABORTED
    assert result.message.startswith("not executed: no /joint_states received"), result.message
    assert not run.feedback and result.bag == ""
    assert watcher.commands == []
    assert not (tmp_path / "bags").exists() or not any((tmp_path / "bags").iterdir())


def test_open_loop_execute_without_joint_states_says_it_has_no_approach(
        launch_node, ros_node, tmp_path):
    """require_drive_feedback false, no bridge: streamed from the first sample, and said so."""
    from action_msgs.msg import GoalStatus
    from test_execute_action import SEND_GOAL, GoalRun, Result, diamond_goal, \
        ready_action_client

    launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                "-p", f"bag_directory:={tmp_path / 'bags'}",
                "-p", "require_drive_feedback:=false", wait_services=[PLAN, SEND_GOAL])
    watcher = Watcher(ros_node)
    warm_up_plan(ros_node, watcher.plan)  # the plan executes: sent once
    response = call_service(ros_node, watcher.plan, diamond_request("bla"), timeout=120)
    print(f"\n~/plan: {response.message}")
    assert response.success, response.message
    assert "; executing (no approach move: no /joint_states received" in response.message
    assert spin_until(ros_node, lambda: len(watcher.commands) > 0, 60)

    def idle():
        entry = watcher.status.get(STREAMER)
        return entry is not None and entry[1].get("busy") == "false" and "sent" in entry[1]

    assert spin_until(ros_node, idle, 120), watcher.status.get(STREAMER)
    values = watcher.status[STREAMER][1]
    assert values["no_approach"].startswith("no approach move: no /joint_states received")
    # The stream was the trajectory's own samples, none of an approach move.
    assert values["samples"] == values["planned"] == str(len(response.trajectory.points))
    assert values["approach_s"] == "0.0"
    client = ready_action_client(ros_node)
    status, result = GoalRun(ros_node, client, diamond_goal()).wait()
    print(f"execute_path: {result.message}")
    assert status == GoalStatus.STATUS_SUCCEEDED and result.status == Result.STATUS_SUCCEEDED
    assert "+ approach 0.000 s" in result.message
    assert "; no approach move: no /joint_states received" in result.message


def test_diagnostic_status_reads_a_snapshot_of_an_execution_other_threads_write():
    """The status timer must not iterate the execution dict the streaming threads add to."""
    from types import SimpleNamespace

    from diagnostic_msgs.msg import DiagnosticStatus

    from toas_planner.ros.planner_node import PlannerNode

    class WrittenWhileRead(dict):
        # Iterating it adds a key per item, as the stopping and bag threads
        # did while a CI run's timer iterated: the dict changes size mid-loop.
        def items(self):
            for key, value in list(dict.items(self)):
                self[f"{key}_late"] = "x"
                yield key, value

    from toas_planner.ros.callback_guard import CallbackGuard

    execution = WrittenWhileRead(method="bla", samples=1716, stop="SIGTERM: stopping")
    node = SimpleNamespace(_execution=execution, _streamer=SimpleNamespace(busy=True),
                           callback_guard=CallbackGuard(SimpleNamespace(error=print)),
                           _pending_jobs=1, _pending_executes=0)
    status = PlannerNode._diagnostic_status(node)
    values = {kv.key: kv.value for kv in status.values}
    assert values == {"busy": "true", "plans_pending": "1", "execution_requested": "false",
                      "callback_errors": "0", "callback_error_counts": "",
                      "last_callback_error": "",
                      "method": "bla", "samples": "1716", "stop": "SIGTERM: stopping"}
    assert status.level == DiagnosticStatus.OK and status.message == "executing"
    assert dict(execution) == {"method": "bla", "samples": 1716, "stop": "SIGTERM: stopping"}


@pytest.mark.parametrize("missing, hint", [
    ("drives not enabled (joint1: Switch On Disabled, joint2: Switch On Disabled)",
     "call /servo_bridge/enable"),
    # Found in a hostile-client test: the hint said enable, and the bridge
    # then answered "drives in Fault, call reset_fault first".
    ("drives not enabled (joint1: Operation Enabled, joint8: Fault)",
     "call /servo_bridge/reset_fault, then /servo_bridge/enable"),
    ("drives not enabled (joint1: no report for 2.1 s); no /joint_states received",
     "is the servo bridge running?")])
def test_the_hint_of_a_refused_execute_names_the_call_that_helps(missing, hint):
    from toas_planner.ros.planner_node import feedback_hint

    assert feedback_hint(missing) == hint
