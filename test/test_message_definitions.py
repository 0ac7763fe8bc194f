"""Full ros2msg definitions against two independent parsers and rosidl's type hashes.

rosbags parses each complete definition and computes its RIHS01 type hash
from the parsed fields; rosidl computed the same hash at build time from the
interface files (``share/<pkg>/msg/<Type>.json``). Equal hashes mean every
type in the closure is present with the right fields in the right order.
mcap_ros2 (the decoder Foxglove-style tools use) must decode rclpy's CDR with
the same text.
"""

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2._dynamic import generate_dynamic
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from toas_planner.ros.bag_writer import _exact_cdr
from toas_planner.bags.message_definitions import (DELIMITER, message_class,
                                                   message_definition_text, msg_file_path,
                                                   normalize_type_name, type_description_hash)

SHARE = Path(sys.prefix) / "share"
ALL_TYPES = sorted(f"{p.parent.parent.name}/msg/{p.stem}" for p in SHARE.glob("*/msg/*.msg"))
STANDARD_TYPES = ["trajectory_msgs/msg/JointTrajectory", "nav_msgs/msg/Path",
                  "sensor_msgs/msg/JointState", "diagnostic_msgs/msg/DiagnosticArray",
                  "std_msgs/msg/Float64MultiArray"]


def _uses_char(text):
    """True if a definition has a ``char`` field (rosbags hashes char as uint8)."""
    return any(re.match(r"\s*char(\[|\s)", line) for line in text.splitlines())


def _rosbags_hash(text, type_name):
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, type_name))
    return store.hash_rihs01(type_name)


def _closure_by_introspection(cls):
    """Dependency closure from rclpy's generated classes (a second source)."""
    from rosidl_parser import definition as rd

    seen = set()

    def visit(slot_type):
        while isinstance(slot_type, (rd.Array, rd.AbstractSequence)):
            slot_type = slot_type.value_type
        if isinstance(slot_type, rd.NamespacedType):
            name = "/".join([*slot_type.namespaces, slot_type.name])
            if name not in seen:
                seen.add(name)
                for inner in message_class(name).SLOT_TYPES:
                    visit(inner)

    for slot in cls.SLOT_TYPES:
        visit(slot)
    return seen


def test_enough_installed_types_to_be_meaningful():
    assert len(ALL_TYPES) > 100
    assert set(STANDARD_TYPES) <= set(ALL_TYPES)


def test_rosbags_type_hash_equals_rosidl_hash_for_every_installed_type():
    checked, char_types = 0, []
    for type_name in ALL_TYPES:
        text = message_definition_text(type_name)
        expected = type_description_hash(type_name)
        assert expected.startswith("RIHS01_"), type_name
        got = _rosbags_hash(text, type_name)
        if _uses_char(text):
            char_types.append(type_name)
            continue
        assert got == expected, type_name
        checked += 1
    assert checked > 140
    # The excluded few are exactly the char-using ones, none of our topics' types.
    assert set(char_types) == {"rmw_dds_common/msg/Gid", "rmw_dds_common/msg/NodeEntitiesInfo",
                               "rmw_dds_common/msg/ParticipantEntitiesInfo",
                               "service_msgs/msg/ServiceEventInfo", "std_msgs/msg/Char"}


def test_hash_check_detects_a_wrong_definition():
    text = message_definition_text("sensor_msgs/msg/JointState")
    swapped = text.replace("float64[] position\nfloat64[] velocity",
                           "float64[] velocity\nfloat64[] position")
    assert swapped != text
    assert _rosbags_hash(swapped, "sensor_msgs/msg/JointState") != \
        type_description_hash("sensor_msgs/msg/JointState")


@pytest.mark.parametrize("type_name", STANDARD_TYPES)
def test_layout_matches_rosbag2_encoding(type_name):
    text = message_definition_text(type_name)
    top = msg_file_path(type_name).read_text()
    assert text.startswith(top)
    blocks = text.split("\n" + DELIMITER + "\n")
    assert blocks[0] == top
    names = []
    for block in blocks[1:]:
        header, _, body = block.partition("\n")
        assert re.fullmatch(r"MSG: [a-z_]+/msg/[A-Za-z0-9]+", header), header
        names.append(header[len("MSG: "):])
        assert body == msg_file_path(names[-1]).read_text()
    assert len(names) == len(set(names)), "a dependency is repeated"
    assert type_name not in names
    assert set(names) == _closure_by_introspection(message_class(type_name))


def _sample(type_name):
    rng = np.random.default_rng(7)
    cls = message_class(type_name)
    if type_name == "sensor_msgs/msg/JointState":
        return cls(name=["j1", "j2", "j3"], position=rng.normal(size=3).tolist(),
                   velocity=[0.25, -0.5, 1.0])
    if type_name == "trajectory_msgs/msg/JointTrajectory":
        from trajectory_msgs.msg import JointTrajectoryPoint

        msg = cls(joint_names=["a", "b"])
        msg.header.frame_id = "base_link"
        for k in range(3):
            p = JointTrajectoryPoint(positions=rng.normal(size=2).tolist(),
                                     velocities=[0.1 * k, 0.2], accelerations=[0.0, -1.5])
            p.time_from_start.nanosec = 5_000_000 * k
            msg.points.append(p)
        return msg
    if type_name == "nav_msgs/msg/Path":
        from geometry_msgs.msg import PoseStamped

        msg = cls()
        msg.header.frame_id = "base_link"
        for k in range(4):
            pose = PoseStamped()
            pose.pose.position.x = 0.1 * k
            pose.pose.orientation.w = 1.0
            msg.poses.append(pose)
        return msg
    if type_name == "diagnostic_msgs/msg/DiagnosticArray":
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        return cls(status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name="drive 3",
                                            message="following error",
                                            values=[KeyValue(key="statusword", value="0x0237")])])
    msg = cls(data=[1.5, -2.0, 3.25])
    return msg


def _plain(obj):
    """Nested plain values of an rclpy or mcap_ros2 message, for comparison."""
    if hasattr(obj, "get_fields_and_field_types"):
        return {k: _plain(getattr(obj, k)) for k in obj.get_fields_and_field_types()}
    if hasattr(obj, "__slots__") and not isinstance(obj, (str, bytes)):
        return {k: _plain(getattr(obj, k)) for k in obj.__slots__}
    if isinstance(obj, bytes) and len(obj) == 1:  # rclpy's ``byte``; mcap_ros2 gives an int
        return obj[0]
    if isinstance(obj, (list, tuple)) or hasattr(obj, "tolist"):
        return [_plain(x) for x in (obj.tolist() if hasattr(obj, "tolist") else obj)]
    return obj


@pytest.mark.parametrize("type_name", STANDARD_TYPES)
def test_mcap_ros2_decodes_rclpy_cdr_with_this_definition(type_name):
    msg = _sample(type_name)
    decoders = generate_dynamic(type_name, message_definition_text(type_name))
    decoded = decoders[type_name](_exact_cdr(msg))
    assert _plain(decoded) == _plain(msg)


def test_exact_cdr_equals_rosbags_serialisation_and_round_trips_in_rclpy():
    from rclpy.serialization import deserialize_message

    store = get_typestore(Stores.EMPTY)
    for type_name in STANDARD_TYPES:
        store.register(get_types_from_msg(message_definition_text(type_name), type_name))
    for type_name in STANDARD_TYPES:
        msg = _sample(type_name)
        data = _exact_cdr(msg)
        again = bytes(store.serialize_cdr(store.deserialize_cdr(data, type_name), type_name))
        assert data == again, type_name
        assert deserialize_message(data, type(msg)) == msg


@pytest.mark.parametrize("bad", ["JointState", "sensor_msgs/srv/JointState", "a/b/c/d", "",
                                 "sensor_msgs//JointState", 3])
def test_bad_type_names_are_refused(bad):
    with pytest.raises(ValueError, match="type_name"):
        normalize_type_name(bad)


def test_unknown_types_name_what_is_missing():
    with pytest.raises(ValueError, match="no_such_pkg"):
        message_class("no_such_pkg/msg/Foo")
    with pytest.raises(ValueError, match="NoSuchType"):
        message_class("sensor_msgs/msg/NoSuchType")
    with pytest.raises(LookupError, match="sensor_msgs/msg/NoSuchType"):
        message_definition_text("sensor_msgs/NoSuchType")


def test_short_and_long_names_give_the_same_definition():
    assert message_definition_text("std_msgs/Header") == \
        message_definition_text("std_msgs/msg/Header")
