"""The ``ros2 topic echo`` emulation, run as its own process against another process.

ros2cli is not installable here, so ``python -m toas_planner.ros.topic_echo``
must do what ``ros2 topic echo`` does: find the type in the graph, import it,
match the publishers' QoS and print YAML documents separated by ``---``.
"""

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from toas_planner.ros.topic_echo import message_to_yaml

REPO_ROOT = Path(__file__).resolve().parent.parent

PUBLISHER = textwrap.dedent("""
    import sys
    from toas_planner.runtime.dds_env import apply_loopback_env
    apply_loopback_env()
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from toas_planner.ros.node_main import run_node
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    topic, mode = sys.argv[1], sys.argv[2]


    def make_node():
        node = rclpy.create_node("echo_test_publisher")
        if mode == "latched":
            qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
            pub = node.create_publisher(JointTrajectory, topic, qos)
            msg = JointTrajectory(joint_names=["joint_1", "joint_2"])
            for k in range(3):
                point = JointTrajectoryPoint(positions=[0.1 * k, -0.2 * k],
                                             velocities=[1.0, 2.0])
                point.time_from_start.nanosec = 5_000_000 * k
                msg.points.append(point)
            pub.publish(msg)  # once, before any echo exists
            print("published", flush=True)
        else:
            pub = node.create_publisher(JointState, topic, QoSProfile(depth=10))
            count = [0]

            def tick():
                i = count[0]
                msg = JointState(name=["j1", "j2", "j3"],
                                 position=[float(i), 0.5, -float(i)])
                msg.header.frame_id = "base_link"
                msg.header.stamp.sec = i
                pub.publish(msg)
                count[0] = i + 1

            node.create_timer(0.05, tick)
        return node


    sys.exit(run_node("echo_test_publisher", make_node))
""")


@contextlib.contextmanager
def _process(argv, env, tmp_path, name):
    """Run a process in its own session; stop its group by PID in any case."""
    out_path, err_path = tmp_path / f"{name}.out", tmp_path / f"{name}.err"
    with open(out_path, "wb") as out, open(err_path, "wb") as err:
        proc = subprocess.Popen(argv, env=env, stdout=out, stderr=err,
                                stdin=subprocess.DEVNULL, start_new_session=True,
                                cwd=str(REPO_ROOT))
        try:
            yield proc, out_path, err_path
        finally:
            for signum in (signal.SIGINT, signal.SIGKILL):
                if proc.poll() is not None:
                    break
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signum)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.wait(timeout=10)
            proc.wait(timeout=10)


def _echo_argv(*args):
    return [sys.executable, "-m", "toas_planner.ros.topic_echo", *args]


def _wait(proc, timeout, err_path):
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"echo did not finish in {timeout} s; stderr:\n{err_path.read_text()}")


def _documents(text):
    assert text.endswith("---\n"), text
    return [yaml.safe_load(doc) for doc in text.split("---\n")[:-1]]


def test_echo_prints_messages_of_another_process(tmp_path, ros_env):
    topic = f"/echo_test_{os.getpid()}/joint_commands"
    script = tmp_path / "publisher.py"
    script.write_text(PUBLISHER)
    with _process([sys.executable, str(script), topic, "stream"], ros_env, tmp_path, "pub"):
        with _process(_echo_argv(topic, "--count", "3", "--spin-time", "30", "--timeout", "60"),
                      ros_env, tmp_path, "echo") as (echo, out_path, err_path):
            code = _wait(echo, 90, err_path)
            assert code == 0, err_path.read_text()
            docs = _documents(out_path.read_text())
    assert len(docs) == 3
    first = docs[0]["position"][0]
    for k, doc in enumerate(docs):
        # Field order and content as ros2 topic echo prints sensor_msgs/JointState.
        assert list(doc) == ["header", "name", "position", "velocity", "effort"]
        i = first + k
        assert doc == {"header": {"stamp": {"sec": int(i), "nanosec": 0},
                                  "frame_id": "base_link"},
                       "name": ["j1", "j2", "j3"], "position": [i, 0.5, -i],
                       "velocity": [], "effort": []}


def test_echo_matches_transient_local_and_gets_the_latched_message(tmp_path, ros_env):
    # A volatile subscriber would never see a message published before it
    # existed: receiving it shows the durability was matched.
    topic = f"/echo_test_{os.getpid()}/planned_trajectory"
    script = tmp_path / "publisher.py"
    script.write_text(PUBLISHER)
    with _process([sys.executable, str(script), topic, "latched"], ros_env, tmp_path,
                  "pub") as (pub, pub_out, _):
        deadline_ok = _wait_for_text(pub_out, "published", 60)
        assert deadline_ok, "publisher did not start"
        with _process(_echo_argv(topic, "--once", "--spin-time", "30", "--timeout", "60"),
                      ros_env, tmp_path, "echo") as (echo, out_path, err_path):
            code = _wait(echo, 90, err_path)
            assert code == 0, err_path.read_text()
            docs = _documents(out_path.read_text())
    assert len(docs) == 1
    doc = docs[0]
    assert doc["joint_names"] == ["joint_1", "joint_2"]
    assert [p["positions"] for p in doc["points"]] == [[0.0, -0.0], [0.1, -0.2], [0.2, -0.4]]
    assert [p["time_from_start"] for p in doc["points"]] == \
        [{"sec": 0, "nanosec": 5_000_000 * k} for k in range(3)]


def _wait_for_text(path, text, timeout):
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text():
            return True
        time.sleep(0.05)
    return False


def test_echo_fails_clearly_when_the_topic_does_not_exist(tmp_path, ros_env):
    topic = f"/echo_test_{os.getpid()}/nobody_publishes_this"
    with _process(_echo_argv(topic, "--once", "--spin-time", "1"), ros_env, tmp_path,
                  "echo") as (echo, out_path, err_path):
        code = _wait(echo, 60, err_path)
    assert code == 1
    assert out_path.read_text() == ""
    assert f"Could not determine the type for the passed topic {topic}" in err_path.read_text()


def test_echo_times_out_with_a_given_type_and_no_messages(tmp_path, ros_env):
    topic = f"/echo_test_{os.getpid()}/silent"
    with _process(_echo_argv(topic, "sensor_msgs/msg/JointState", "--count", "2",
                             "--timeout", "1"), ros_env, tmp_path,
                  "echo") as (echo, out_path, err_path):
        code = _wait(echo, 60, err_path)
    assert code == 1
    assert "timeout: 0 of 2 messages" in err_path.read_text()


def test_usage_errors_exit_2(tmp_path, ros_env):
    with _process(_echo_argv("/x", "--count", "0"), ros_env, tmp_path,
                  "echo") as (echo, _, err_path):
        code = _wait(echo, 60, err_path)
    assert code == 2 and "--count must be >= 1" in err_path.read_text()


def test_yaml_text_is_what_ros2_topic_echo_prints():
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import JointState

    msg = JointState(name=["j1"], position=[1.5])
    msg.header.stamp.sec = 7
    assert message_to_yaml(msg) == textwrap.dedent("""\
        header:
          stamp:
            sec: 7
            nanosec: 0
          frame_id: ''
        name:
        - j1
        position:
        - 1.5
        velocity: []
        effort: []
        """)
    status = DiagnosticStatus(level=DiagnosticStatus.ERROR, name="drive 1")
    assert yaml.safe_load(message_to_yaml(status))["level"] == "\x02"


def test_long_arrays_and_strings_are_truncated_unless_asked():
    from std_msgs.msg import Float64MultiArray, String

    msg = Float64MultiArray(data=[float(i) for i in range(5)])
    assert yaml.safe_load(message_to_yaml(msg, truncate_length=3))["data"] == \
        [0.0, 1.0, 2.0, "..."]
    assert yaml.safe_load(message_to_yaml(msg))["data"] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert yaml.safe_load(message_to_yaml(String(data="abcdef"), truncate_length=2)) == \
        {"data": "ab..."}
