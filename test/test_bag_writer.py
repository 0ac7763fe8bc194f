"""BagWriter bags read back by independent readers, and their survival of SIGINT/SIGTERM.

The reference reader is rosbags, with its type store built only from the
schemas stored in the bag (``Stores.EMPTY``), so a wrong or incomplete
schema fails here. The MCAP records are also checked with the ``mcap``
package directly, and the project's own :class:`BagReader` (mcap_ros2
decoding) must agree.
"""

import dataclasses
import re
import signal
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

from ros_testing import NodeProcess, read_bag_with_rosbags, wait_until
from toas_planner.bags.reader import BagReader
from toas_planner.ros.bag_writer import BagWriter, qos_profile_to_dict
from toas_planner.bags.message_definitions import message_definition_text, type_description_hash

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: I100
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
STREAM = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
TOPICS = {
    "/toas_planner/planned_trajectory": ("trajectory_msgs/msg/JointTrajectory", LATCHED),
    "/toas_planner/path": ("nav_msgs/msg/Path", LATCHED),
    "/joint_commands": ("sensor_msgs/msg/JointState", STREAM),
    "/joint_states": ("sensor_msgs/msg/JointState", STREAM),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", QoSProfile(depth=10)),
    "/toas_planner/velocity_limit_curve": ("std_msgs/msg/Float64MultiArray", LATCHED),
}
T0_NS = 1_765_000_000_000_000_000
JOINTS = [f"joint_{i}" for i in range(1, 10)]

#: Keys of ``rosbag2_bagfile_information`` in metadata version 9 (rosbag2 yaml.hpp).
V9_KEYS = {"version", "storage_identifier", "duration", "starting_time", "message_count",
           "topics_with_message_count", "compression_format", "compression_mode",
           "relative_file_paths", "files", "custom_data", "ros_distro"}


def _stamp(msg, t_ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)


def _make_messages():
    """Return [(topic, msg, log_time_ns, publish_time_ns)] in write order."""
    rng = np.random.default_rng(20261212)
    out = []
    traj = JointTrajectory(joint_names=JOINTS)
    traj.header.frame_id = "base_link"
    for k in range(40):
        p = JointTrajectoryPoint(positions=rng.normal(size=9).tolist(),
                                 velocities=rng.normal(size=9).tolist(),
                                 accelerations=rng.normal(size=9).tolist())
        p.time_from_start.sec, p.time_from_start.nanosec = divmod(5_000_000 * k, 1_000_000_000)
        traj.points.append(p)
    out.append(("/toas_planner/planned_trajectory", traj, T0_NS, T0_NS - 1000))
    path = PathMsg()
    path.header.frame_id = "base_link"
    for k in range(25):
        pose = PoseStamped()
        pose.header.frame_id = "base_link"
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = \
            rng.normal(size=3).tolist()
        pose.pose.orientation.w = 1.0
        path.poses.append(pose)
    out.append(("/toas_planner/path", path, T0_NS + 10, T0_NS + 10))
    curve = Float64MultiArray(data=rng.uniform(0.0, 0.3, size=2 * 50).tolist())
    curve.layout.dim = [MultiArrayDimension(label="row: s_m, sd_max_mps", size=2, stride=100),
                        MultiArrayDimension(label="sample", size=50, stride=50)]
    out.append(("/toas_planner/velocity_limit_curve", curve, T0_NS + 20, T0_NS + 20))
    for k in range(60):
        t = T0_NS + 1_000_000 + 5_000_000 * k
        cmd = JointState(name=JOINTS, position=rng.normal(size=9).tolist(),
                         velocity=rng.normal(size=9).tolist())
        _stamp(cmd, t)
        out.append(("/joint_commands", cmd, t + 37_000, t))
        state = JointState(name=JOINTS, position=rng.normal(size=9).tolist(),
                           velocity=rng.normal(size=9).tolist())
        _stamp(state, t + 2_000_000)
        out.append(("/joint_states", state, t + 2_100_000, t + 2_000_000))
        if k % 20 == 0:
            diag = DiagnosticArray()
            _stamp(diag, t)
            for j in range(9):
                diag.status.append(DiagnosticStatus(
                    level=DiagnosticStatus.OK if j else DiagnosticStatus.WARN,
                    name=f"servo_bridge: drive {j + 1}", message="Operation Enabled",
                    hardware_id=f"drive_{j + 1}",
                    values=[KeyValue(key="statusword", value="0x0237"),
                            KeyValue(key="following_error_rad", value=f"{1e-4 * j:.6f}")]))
            out.append(("/diagnostics", diag, t + 500, t + 400))
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    bag_dir = tmp_path_factory.mktemp("bags") / "run_0001"
    messages = _make_messages()
    with BagWriter(bag_dir) as writer:
        for name, (type_name, qos) in TOPICS.items():
            writer.add_topic(name, type_name, qos)
        for topic, msg, log_ns, pub_ns in messages:
            writer.write(topic, msg, log_ns, pub_ns)
    return bag_dir, messages


def _plain(obj):
    """Nested plain values of rclpy, rosbags or mcap_ros2 messages, for comparison."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        # rosbags adds __msgtype__ (checked per connection) and the constants
        # (upper case; checked separately) as fields.
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not f.name.startswith("__") and not f.name.isupper()}
    if hasattr(obj, "get_fields_and_field_types"):
        return {k: _plain(getattr(obj, k)) for k in obj.get_fields_and_field_types()}
    if hasattr(obj, "__slots__") and not isinstance(obj, (str, bytes)):
        return {k: _plain(getattr(obj, k)) for k in obj.__slots__}
    if isinstance(obj, bytes) and len(obj) == 1:
        return obj[0]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (list, tuple)) or hasattr(obj, "tolist"):
        return [_plain(x) for x in (obj.tolist() if hasattr(obj, "tolist") else obj)]
    return obj


def test_rosbags_reads_back_topics_counts_stamps_and_payloads(written):
    bag_dir, messages = written
    connections, rows, meta = read_bag_with_rosbags(bag_dir)
    expected_counts = {t: sum(1 for m in messages if m[0] == t) for t in TOPICS}
    assert connections == {t: (TOPICS[t][0], expected_counts[t]) for t in TOPICS}
    assert len(rows) == len(messages) == meta.message_count
    expected = sorted(messages, key=lambda m: m[2])
    for (topic, type_name, t_ns, decoded), (e_topic, e_msg, e_log, _) in zip(rows, expected):
        assert (topic, t_ns) == (e_topic, e_log)
        assert type_name == TOPICS[e_topic][0]
        assert _plain(decoded) == _plain(e_msg), topic
    diag = next(m for topic, _, _, m in rows if topic == "/diagnostics")
    assert [_plain(getattr(diag.status[0], c)) for c in ("OK", "WARN", "ERROR", "STALE")] == \
        [_plain(getattr(DiagnosticStatus, c)) for c in ("OK", "WARN", "ERROR", "STALE")]
    assert meta.start_time == min(m[2] for m in messages)
    # rosbags reports end = start + duration + 1 ns.
    assert meta.end_time == max(m[2] for m in messages) + 1


def test_metadata_yaml_has_rosbag2_v9_fields_matching_the_content(written):
    bag_dir, messages = written
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert set(info) == V9_KEYS
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    start, end = min(m[2] for m in messages), max(m[2] for m in messages)
    assert info["starting_time"] == {"nanoseconds_since_epoch": start}
    assert info["duration"] == {"nanoseconds": end - start}
    assert info["message_count"] == len(messages)
    assert info["relative_file_paths"] == ["run_0001_0.mcap"]
    assert (bag_dir / "run_0001_0.mcap").is_file()
    assert info["files"] == [{"path": "run_0001_0.mcap",
                              "starting_time": {"nanoseconds_since_epoch": start},
                              "duration": {"nanoseconds": end - start},
                              "message_count": len(messages)}]
    by_topic = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert list(by_topic) == list(TOPICS)
    for name, (type_name, qos) in TOPICS.items():
        entry = by_topic[name]
        assert entry["message_count"] == sum(1 for m in messages if m[0] == name)
        meta = entry["topic_metadata"]
        assert meta["type"] == type_name and meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == type_description_hash(type_name)
        assert meta["offered_qos_profiles"] == [qos_profile_to_dict(qos)]
    assert by_topic["/toas_planner/path"]["topic_metadata"]["offered_qos_profiles"][0][
        "durability"] == "transient_local"


def test_mcap_records_are_what_rosbag2_writes(written):
    bag_dir, messages = written
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with open(bag_dir / "run_0001_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {t for t, _ in TOPICS.values()}  # one schema per type
        for name, schema in schemas.items():
            assert schema.encoding == "ros2msg"
            assert schema.data.decode() == message_definition_text(name)
        for channel in summary.channels.values():
            type_name, qos = TOPICS[channel.topic]
            assert summary.schemas[channel.schema_id].name == type_name
            assert channel.message_encoding == "cdr"
            assert yaml.safe_load(channel.metadata["offered_qos_profiles"]) == \
                [qos_profile_to_dict(qos)]
            assert channel.metadata["topic_type_hash"] == type_description_hash(type_name)
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        assert len(records) == 1
        assert yaml.safe_load(records[0].metadata["serialized_metadata"]) == info
        times = [(c.topic, m.log_time, m.publish_time)
                 for _, c, m in reader.iter_messages(log_time_order=False)]
    assert times == [(t, log_ns, pub_ns) for t, _, log_ns, pub_ns in messages]


def test_project_reader_agrees(written):
    bag_dir, messages = written
    reader = BagReader(bag_dir)
    assert reader.profile == "ros2"
    assert reader.message_counts() == {t: sum(1 for m in messages if m[0] == t) for t in TOPICS}
    assert [(t.name, t.type_name) for t in reader.topics] == [(n, v[0]) for n, v in TOPICS.items()]
    got = list(reader.messages("/joint_commands"))
    want = [m for m in messages if m[0] == "/joint_commands"]
    assert [(g.log_time_ns, g.publish_time_ns) for g in got] == [(w[2], w[3]) for w in want]
    assert [_plain(g.message) for g in got] == [_plain(w[1]) for w in want]


def test_empty_bag_is_readable(tmp_path):
    writer = BagWriter(tmp_path / "empty")
    writer.add_topic("/joint_states", "sensor_msgs/JointState")
    writer.close()
    writer.close()  # idempotent
    connections, rows, meta = read_bag_with_rosbags(tmp_path / "empty")
    assert connections == {"/joint_states": ("sensor_msgs/msg/JointState", 0)}
    assert rows == [] and meta.message_count == 0


def test_bad_calls_are_refused_with_the_field_named(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(ValueError, match="already exists"):
        BagWriter(tmp_path / "full")
    with pytest.raises(ValueError, match="storage_id"):
        BagWriter(tmp_path / "b0", storage_id="sqlite3")
    with BagWriter(tmp_path / "b1") as writer:
        with pytest.raises(ValueError, match="name"):
            writer.add_topic("joint_states", "sensor_msgs/msg/JointState")
        with pytest.raises(ValueError, match="type_name"):
            writer.add_topic("/x", "sensor_msgs/msg/NoSuchType")
        with pytest.raises(ValueError, match="qos"):
            writer.add_topic("/x", "sensor_msgs/msg/JointState", qos="reliable")
        writer.add_topic("/x", "sensor_msgs/msg/JointState")
        with pytest.raises(ValueError, match="already added"):
            writer.add_topic("/x", "sensor_msgs/msg/JointState")
        with pytest.raises(ValueError, match="not added"):
            writer.write("/y", JointState(), 1)
        with pytest.raises(ValueError, match="sensor_msgs/msg/JointState"):
            writer.write("/x", Float64MultiArray(), 1)
        with pytest.raises(ValueError, match="log_time_ns"):
            writer.write("/x", JointState(), -1)
        with pytest.raises(ValueError, match="publish_time_ns"):
            writer.write("/x", JointState(), 1, 1.5)
        writer.write("/x", JointState(), 1)
    with pytest.raises(ValueError, match="closed"):
        writer.write("/x", JointState(), 2)
    assert writer.closed and writer.message_count == 1


# ----------------------------------------------------------------- metadata lost, reindex

def _reindex_cli(bag_dir, capsys):
    from toas_planner.cli import main

    code = main(["bag", "reindex", str(bag_dir), "--json"])
    out, err = capsys.readouterr()
    return code, out, err


def _rosbags_cannot_open(bag_dir):
    from rosbags.rosbag2 import Reader

    try:
        with Reader(bag_dir):
            return False
    except Exception:  # noqa: BLE001 - any refusal: the point is that it does not open
        return True


def test_reindex_rebuilds_the_metadata_the_writer_wrote(written, tmp_path, capsys):
    import json
    import shutil

    bag_dir, messages = written
    copy = tmp_path / "run_0001"
    shutil.copytree(bag_dir, copy)
    original = yaml.safe_load((copy / "metadata.yaml").read_text())
    (copy / "metadata.yaml").unlink()
    assert _rosbags_cannot_open(copy)  # what the lost metadata costs
    code, out, err = _reindex_cli(copy, capsys)
    assert code == 0, err
    report = json.loads(out)
    assert report == {"bag": str(copy), "mcap": "run_0001_0.mcap", "replaced": False,
                      "topics": len(TOPICS), "message_count": len(messages)}
    # Second source: the writer's own accounting of what it wrote, key for key.
    assert yaml.safe_load((copy / "metadata.yaml").read_text()) == original
    connections, rows, meta = read_bag_with_rosbags(copy)
    assert connections == {t: (TOPICS[t][0], sum(1 for m in messages if m[0] == t))
                           for t in TOPICS}
    assert meta.message_count == len(rows) == len(messages)
    # Run again on a bag that has its metadata: replaced, same content.
    code, out, _ = _reindex_cli(copy, capsys)
    assert code == 0 and json.loads(out)["replaced"] is True
    assert yaml.safe_load((copy / "metadata.yaml").read_text()) == original


def test_reindex_of_an_empty_bag_matches_the_writer(tmp_path):
    from toas_planner.bags.metadata import reindex

    with BagWriter(tmp_path / "empty") as writer:
        writer.add_topic("/joint_states", "sensor_msgs/msg/JointState", STREAM)
    original = yaml.safe_load((tmp_path / "empty" / "metadata.yaml").read_text())
    (tmp_path / "empty" / "metadata.yaml").unlink()
    assert reindex(tmp_path / "empty")["message_count"] == 0
    assert yaml.safe_load((tmp_path / "empty" / "metadata.yaml").read_text()) == original


def test_reindex_refuses_what_it_cannot_repair_and_writes_nothing(written, tmp_path, capsys):
    code, _, err = _reindex_cli(tmp_path / "missing", capsys)
    assert code == 2 and "bag_dir" in err and "not a directory" in err
    (tmp_path / "none").mkdir()
    code, _, err = _reindex_cli(tmp_path / "none", capsys)
    assert code == 2 and "expected one .mcap file, found 0" in err
    # An MCAP cut short (its writer was killed) has no summary: refused, named.
    bag_dir, _ = written
    cut = tmp_path / "cut"
    cut.mkdir()
    data = (bag_dir / "run_0001_0.mcap").read_bytes()
    (cut / "cut_0.mcap").write_bytes(data[:len(data) // 2])
    code, _, err = _reindex_cli(cut, capsys)
    assert code == 2 and "no summary" in err and "Traceback" not in err
    (tmp_path / "text").mkdir()
    (tmp_path / "text" / "x.mcap").write_text("not an mcap")
    code, _, err = _reindex_cli(tmp_path / "text", capsys)
    assert code == 2 and "not a readable MCAP" in err
    for d in ("none", "cut", "text"):
        assert sorted(p.name for p in (tmp_path / d).iterdir()) == \
            sorted(p.name for p in (tmp_path / d).iterdir() if p.suffix == ".mcap")


def test_metadata_not_writable_at_close_is_named_and_reindex_recovers_the_bag(
        tmp_path, capsys):
    from ros_testing import unwritable_directory

    bag_dir = tmp_path / "ro"
    messages = _make_messages()
    writer = BagWriter(bag_dir)
    for name, (type_name, qos) in TOPICS.items():
        writer.add_topic(name, type_name, qos)
    for topic, msg, log_ns, pub_ns in messages:
        writer.write(topic, msg, log_ns, pub_ns)
    with unwritable_directory(bag_dir):
        with pytest.raises(OSError, match=r"metadata.yaml not written .*the MCAP is complete: "
                                          r"`toas bag reindex "):
            writer.close()
        assert not (bag_dir / "metadata.yaml").exists()
        assert not (bag_dir / "metadata.yaml.tmp").exists()
        code, _, err = _reindex_cli(bag_dir, capsys)
        assert code == 2 and "cannot write" in err and "Traceback" not in err
    assert _rosbags_cannot_open(bag_dir)
    code, _, err = _reindex_cli(bag_dir, capsys)
    assert code == 0, err
    connections, rows, meta = read_bag_with_rosbags(bag_dir)
    assert meta.message_count == len(rows) == len(messages)
    assert connections == {t: (TOPICS[t][0], sum(1 for m in messages if m[0] == t))
                           for t in TOPICS}


# ----------------------------------------------------------------- signals

PLAIN_WRITER = textwrap.dedent("""
    import sys, time
    from toas_planner.ros.bag_writer import BagWriter, request_close_on_signals
    from std_msgs.msg import Float64MultiArray

    with BagWriter(sys.argv[1]) as writer, request_close_on_signals(writer):
        writer.add_topic("/counter", "std_msgs/msg/Float64MultiArray")
        i = 0
        while not writer.close_requested:
            writer.write("/counter", Float64MultiArray(data=[float(i), 0.5 * i]),
                         1_000_000_000 + 1000 * i)
            print(f"wrote {i}", flush=True)
            i += 1
            time.sleep(0.002)
    print("closed", flush=True)
""")

NODE_WRITER = textwrap.dedent("""
    import sys
    from toas_planner.runtime.dds_env import apply_loopback_env
    apply_loopback_env()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile
    from rclpy._rclpy_pybind11 import RCLError
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from toas_planner.ros.bag_recorder import BagRecorder
    from toas_planner.ros.bag_writer import BagWriter

    bag, prefix = sys.argv[1], sys.argv[2]
    rclpy.init()
    node = rclpy.create_node("bag_signal_child")
    writer = BagWriter(bag)
    try:
        qos = QoSProfile(depth=10)
        cmd_pub = node.create_publisher(JointState, prefix + "/cmd", qos)
        state_pub = node.create_publisher(Float64MultiArray, prefix + "/state", qos)
        recorder = BagRecorder(node, writer)
        recorder.add_topic(prefix + "/cmd", "sensor_msgs/msg/JointState", qos)
        recorder.subscribe(prefix + "/state", "std_msgs/msg/Float64MultiArray")
        count = [0]

        def tick():
            i = count[0]
            cmd = JointState(name=["j1"], position=[float(i)])
            # Publishing raises once the signal has shut the context down, so
            # both publishes come before the record: no record without a print.
            state_pub.publish(Float64MultiArray(data=[float(i), -float(i)]))
            cmd_pub.publish(cmd)
            recorder.record(prefix + "/cmd", cmd)
            recorder.poll()  # the subscribed copies that arrived so far
            # One string, one write: print("wrote", i) writes its parts one
            # by one, and SIGINT's KeyboardInterrupt can land between them.
            print(f"wrote {i}", flush=True)
            count[0] = i + 1

        node.create_timer(0.005, tick)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if node.context.ok():
            raise  # a real failure, not a publish racing the signal's shutdown
    finally:
        writer.close()
        node.destroy_node()
        rclpy.try_shutdown()
    print("closed", flush=True)
""")


_WROTE_LINE = re.compile(r"wrote (\d+)")


def _written_indices(log):
    # Only whole lines: the child may be half-way through writing the last
    # one when the log is read (a stress round read "wrote" without its number),
    # and a print cut short by SIGINT leaves a line such as "wrote closed" (a
    # CI run saw it): such a line is not a print, its record counts as extra.
    lines = log.split("\n")[:-1]
    return [int(m.group(1)) for m in map(_WROTE_LINE.fullmatch, lines) if m]


def test_written_indices_reads_only_whole_print_lines():
    # A CI run's SIGINT cut a print after "wrote " and the child then printed
    # "closed"; a last line may also be read before its newline.
    assert _written_indices("wrote 0\nwrote 1\nwrote closed\nwrote 2") == [0, 1]
    assert _written_indices("wrote 7closed\n") == []


def _run_until_signalled(tmp_path, ros_env, code, args, signum, min_written):
    script = tmp_path / "child.py"
    script.write_text(code)
    process = NodeProcess([sys.executable, str(script), *args], ros_env,
                          tmp_path / "child.log", "bag_child")
    try:
        assert wait_until(lambda: len(_written_indices(process.log())) >= min_written
                          or not process.alive(), 60.0), process.log()
        assert process.alive(), f"child exited early:\n{process.log()}"
        process.signal(signum)
        code = process.wait_exit(30.0)
        assert code == 0, f"exit code {code}:\n{process.log()}"
        return process.log()
    finally:
        process.stop()


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_plain_writer_process_leaves_a_whole_bag_on_signal(tmp_path, ros_env, signum):
    bag = tmp_path / "bag"
    log = _run_until_signalled(tmp_path, ros_env, PLAIN_WRITER, [str(bag)], signum, 50)
    assert "closed" in log
    written = _written_indices(log)
    assert len(written) >= 50
    connections, rows, meta = read_bag_with_rosbags(bag)
    # The handler only sets a flag, so nothing is cut: exactly the messages written are there.
    assert connections == {"/counter": ("std_msgs/msg/Float64MultiArray", len(written))}
    assert [(t, list(m.data)) for _, _, t, m in rows] == \
        [(1_000_000_000 + 1000 * i, [float(i), 0.5 * i]) for i in written]
    assert meta.message_count == len(written)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_node_with_recorder_leaves_a_whole_bag_on_signal(tmp_path, ros_env, signum):
    bag = tmp_path / "bag"
    prefix = f"/bag_sig_{int(signum)}"
    log = _run_until_signalled(tmp_path, ros_env, NODE_WRITER, [str(bag), prefix], signum, 100)
    assert "closed" in log
    written = _written_indices(log)
    connections, rows, meta = read_bag_with_rosbags(bag)
    cmd = [m for topic, _, _, m in rows if topic == prefix + "/cmd"]
    state = [m for topic, _, _, m in rows if topic == prefix + "/state"]
    # Every command recorded before the signal is there, in order. SIGINT may
    # interrupt the timer callback (rclpy raises KeyboardInterrupt) between
    # record() and the print, so one more than printed is possible then.
    extra = len(cmd) - len(written)
    assert extra == 0 if signum == signal.SIGTERM else extra in (0, 1)
    assert [list(m.position) for m in cmd] == [[float(i)] for i in range(len(cmd))]
    # The subscribed copies arrive over DDS (the first few may precede the
    # match): a gap-free run of what was sent, with the payloads intact.
    assert len(state) >= len(written) // 2
    first = int(state[0].data[0])
    assert [list(m.data) for m in state] == \
        [[float(i), -float(i)] for i in range(first, first + len(state))]
    assert meta.message_count == len(cmd) + len(state)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert counts == {prefix + "/cmd": len(cmd), prefix + "/state": len(state)}
    assert Path(bag, info["relative_file_paths"][0]).is_file()
    # Receive time on the node clock; publish time from the DDS source timestamp.
    received = list(BagReader(bag).messages(prefix + "/state"))
    assert len(received) == len(state)
    assert all(0 < m.publish_time_ns <= m.log_time_ns < m.publish_time_ns + 5_000_000_000
               for m in received)
    assert all(m.publish_time_ns == m.log_time_ns
               for m in BagReader(bag).messages(prefix + "/cmd"))
