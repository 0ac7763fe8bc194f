"""The bag recorder child process: what it records, how it ends, that it never outlives its parent.

Each bag is read back with rosbags (the independent reader). Every test
stops the child in a ``finally``, so a failing test leaks no process.
"""

import os
import signal

import pytest

from ros_testing import read_bag_with_rosbags, spin_until, wait_until

TOPIC = "/test_recorder_chatter"


@pytest.fixture
def recorder(ros_env):
    from toas_planner.ros.recorder_process import RecorderProcess

    process = RecorderProcess(env=ros_env)
    try:
        yield process
    finally:
        if process.alive():
            process.stop()
        assert not process.alive()


def _publisher(ros_node):
    from std_msgs.msg import String

    return ros_node.create_publisher(String, TOPIC, 100)


def _all_acked(pub, timeout_s=60):
    from rclpy.duration import Duration

    return pub.wait_for_all_acked(Duration(seconds=timeout_s))


def test_recorded_and_sent_messages_are_in_the_bag_as_given(ros_node, recorder, tmp_path):
    from rclpy.qos import QoSProfile
    from std_msgs.msg import String

    pub = _publisher(ros_node)
    bag = recorder.open(tmp_path / "bag", [(TOPIC, "std_msgs/msg/String")])
    assert bag.path == tmp_path / "bag"
    # The child's subscription must match before anything is published.
    assert spin_until(ros_node, lambda: pub.get_subscription_count() > 0, 60)
    published = [f"message {i}" for i in range(50)]
    for text in published:
        pub.publish(String(data=text))
    bag.add_topic("/test_recorder_own", "std_msgs/msg/String", QoSProfile(depth=3))
    own = [(f"own {i}", 1_000_000_000 + i, 2_000_000_000 + i) for i in range(5)]
    for text, log_ns, pub_ns in own:
        bag.write("/test_recorder_own", String(data=text), log_ns, pub_ns)
    bag.record("/test_recorder_own", String(data="own now"))
    # Reliable, keep-last 200 on the child's side: once acknowledged, all 50
    # wait in its subscription, and close() takes what waits first.
    assert _all_acked(pub)
    bag.close()
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    connections, rows, _ = read_bag_with_rosbags(tmp_path / "bag")
    assert connections[TOPIC] == ("std_msgs/msg/String", len(published))
    assert [m.data for t, _, _, m in rows if t == TOPIC] == published
    own_rows = [(m.data, log) for t, _, log, m in rows if t == "/test_recorder_own"]
    assert sorted(own_rows)[:5] == [(text, log_ns) for text, log_ns, _ in own]
    assert [text for text, _ in own_rows].count("own now") == 1
    # Received messages carry their reception time: after the publish, in order.
    logs = [log for t, _, log, _ in rows if t == TOPIC]
    assert logs == sorted(logs)


def test_a_bag_that_cannot_open_is_refused_and_the_child_serves_on(ros_node, recorder,
                                                                   tmp_path):
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "file").write_text("x")
    with pytest.raises(ValueError, match="already exists"):
        recorder.open(tmp_path / "taken", [(TOPIC, "std_msgs/msg/String")])
    with pytest.raises(ValueError, match="no_such_pkg"):
        recorder.open(tmp_path / "bad_type", [(TOPIC, "no_such_pkg/msg/Nothing")])
    bag = recorder.open(tmp_path / "good", [])
    bag.close()
    assert (tmp_path / "good" / "metadata.yaml").is_file()
    assert recorder.alive()


def test_the_child_ignores_group_signals_and_closes_its_bag_when_the_parent_goes(
        ros_node, recorder, tmp_path):
    from std_msgs.msg import String

    pub = _publisher(ros_node)
    first = recorder.open(tmp_path / "first", [(TOPIC, "std_msgs/msg/String")])
    # A Ctrl-C or a launch's SIGINT/SIGTERM reach the whole process group:
    # the parent decides when recording ends, so the child stays and answers.
    os.kill(recorder.pid, signal.SIGINT)
    os.kill(recorder.pid, signal.SIGTERM)
    first.close()
    assert recorder.alive()
    assert spin_until(ros_node, lambda: pub.get_subscription_count() == 0, 60)
    recorder.open(tmp_path / "second", [(TOPIC, "std_msgs/msg/String")])
    assert spin_until(ros_node, lambda: pub.get_subscription_count() > 0, 60)
    pub.publish(String(data="kept"))
    assert _all_acked(pub)
    # The parent's end (even SIGKILL) closes its end of the socket: the child
    # closes the open bag cleanly and exits by itself.
    recorder._conn.close()
    assert wait_until(lambda: not recorder.alive(), 60)
    assert recorder.popen.returncode == 0
    assert (tmp_path / "first" / "metadata.yaml").is_file()
    _, rows, _ = read_bag_with_rosbags(tmp_path / "second")
    assert [m.data for t, _, _, m in rows if t == TOPIC] == ["kept"]
