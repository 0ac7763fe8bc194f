"""The robot model on the bus: URDF, TF from the bridge, markers from the planner.

Second sources of truth: the rosbags Jazzy type store for the type hashes,
rclpy's own serialisation for the bridge's patched /tf bytes, Pinocchio FK
(RobotModel.fk) of the /joint_states for the composed /tf, FK of the planned
trajectory for the markers.
"""

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from ros_testing import REPO_ROOT, call_service, link_transforms_of, spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from toas_planner.kinematics.link_transforms import compose
from toas_planner.planner.path_display import path_display
from toas_planner.path.library import load_curve
from toas_planner.resources import urdf_path
from toas_planner.kinematics.robot import RobotModel
from toas_planner.ros.conversions import plan_request
from toas_planner.bags.message_definitions import msg_file_path, type_description_hash
from toas_planner.ros.robot_topics import RobotModelTopics, RobotStatePublisher, markers_msg
from toas_planner_interfaces.srv import PlanTrajectory
from visualization_msgs.msg import Marker, MarkerArray

BRIDGE = "toas_planner.ros.servo_bridge_node"
PLANNER = "toas_planner.ros.planner_node"
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
STREAM = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)


@pytest.fixture(scope="module")
def topics():
    robot = RobotModel.from_urdf()
    return RobotModelTopics.from_urdf_file(robot, urdf_path())


_transforms = link_transforms_of


@pytest.mark.parametrize("type_name", ["tf2_msgs/msg/TFMessage",
                                       "visualization_msgs/msg/MarkerArray",
                                       "std_msgs/msg/String"])
def test_type_hashes_equal_jazzys(type_name):
    from rosbags.typesys import Stores, get_typestore

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    assert type_description_hash(type_name) == jazzy.hash_rihs01(type_name)
    assert msg_file_path(type_name).is_file()


def test_tf2_msgs_fallback_is_jazzys_definition():
    # The fallback package carries Jazzy's one-line TFMessage; if the build
    # used it, the installed definition is exactly that line.
    fallback = (REPO_ROOT / "tools" / "tf2_msgs" / "msg" / "TFMessage.msg").read_text()
    assert fallback.strip() == "geometry_msgs/TransformStamped[] transforms"
    assert (REPO_ROOT / "tools" / "tf2_msgs" / "COLCON_IGNORE").is_file()
    installed = [line for line in msg_file_path("tf2_msgs/msg/TFMessage").read_text()
                 .splitlines() if line.strip() and not line.startswith("#")]
    assert installed == ["geometry_msgs/TransformStamped[] transforms"]


def test_patched_tf_bytes_decode_to_the_message_path(topics):
    from builtin_interfaces.msg import Time

    rng = np.random.default_rng(31)
    robot = topics.robot
    for q in rng.uniform(robot.position_lower, robot.position_upper, (10, 9)):
        sec, nanosec = int(rng.integers(0, 2**31)), int(rng.integers(0, 10**9))
        fast = deserialize_message(topics.tf_serialized(q, sec, nanosec), TFMessage)
        slow = topics.tf(q, Time(sec=sec, nanosec=nanosec))
        assert fast == slow
        rotation, position = compose(_transforms(fast) + _transforms(topics.tf_static(
            Time())), "base_link", "tool0")
        r_fk, p_fk = robot.fk(q, robot.make_data())
        np.testing.assert_allclose(position, p_fk, atol=1e-12)
        np.testing.assert_allclose(rotation, r_fk, atol=1e-12)


def test_markers_message(topics):
    from builtin_interfaces.msg import Time

    robot = topics.robot
    q = robot.home_configuration() + np.linspace(0, 0.2, 50)[:, None]
    s = np.linspace(0, 0.5, 50)
    display = path_display(robot, q, s, np.full(50, 0.1), [0.0, 0.5], [0.2, 0.2], [0.25])
    msg = markers_msg(display, "base_link", Time(sec=3))
    assert msg.markers[0].action == Marker.DELETEALL
    by_ns = {m.ns: m for m in msg.markers[1:]}
    assert set(by_ns) == {"path_speed", "segment_boundaries", "start", "end", "labels"}
    line = by_ns["path_speed"]
    assert line.type == Marker.LINE_STRIP and line.header.frame_id == "base_link"
    assert len(line.points) == len(line.colors) == 50
    np.testing.assert_allclose([[p.x, p.y, p.z] for p in line.points], display.points)
    # Half the VLC everywhere: one colour, between the slow and the fast end.
    assert len({(c.r, c.g, c.b) for c in line.colors}) == 1
    assert len(by_ns["segment_boundaries"].points) == 1
    start = by_ns["start"].pose.position
    np.testing.assert_allclose([start.x, start.y, start.z], display.start)


def test_state_publisher_needs_every_joint_once(topics, ros_node):
    with pytest.raises(ValueError, match="must name each joint"):
        RobotStatePublisher(ros_node, topics, list(topics.robot.joint_names)[:8])


def test_bridge_publishes_urdf_static_tf_and_tf_that_is_fk_of_its_joint_states(
        launch_node, ros_node):
    launch_node(BRIDGE, "--ros-args", "--params-file",
                str(REPO_ROOT / "config" / "servo_bridge.yaml"),
                wait_topics=("/joint_states", "/tf", "/tf_static", "/robot_description"))
    got = {"description": [], "static": [], "tf": [], "states": []}
    ros_node.create_subscription(String, "/robot_description", got["description"].append,
                                 LATCHED)
    ros_node.create_subscription(TFMessage, "/tf_static", got["static"].append, LATCHED)
    ros_node.create_subscription(TFMessage, "/tf", got["tf"].append, STREAM)
    ros_node.create_subscription(JointState, "/joint_states", got["states"].append, STREAM)

    def paired():
        stamps = {(m.transforms[0].header.stamp.sec, m.transforms[0].header.stamp.nanosec)
                  for m in got["tf"]}
        return (got["description"] and got["static"] and sum(
            (s.header.stamp.sec, s.header.stamp.nanosec) in stamps for s in got["states"]) >= 20)

    assert spin_until(ros_node, paired, 60), {k: len(v) for k, v in got.items()}
    assert got["description"][0].data == urdf_path().read_text()
    static = _transforms(got["static"][0])
    robot = RobotModel.from_urdf()
    data = robot.make_data()
    tf_by_stamp = {(m.transforms[0].header.stamp.sec, m.transforms[0].header.stamp.nanosec): m
                   for m in got["tf"]}
    checked = 0
    for state in got["states"]:
        tf = tf_by_stamp.get((state.header.stamp.sec, state.header.stamp.nanosec))
        if tf is None:
            continue
        rotation, position = compose(static + _transforms(tf), "base_link", "tool0")
        q = dict(zip(state.name, state.position))
        r_fk, p_fk = robot.fk([q[n] for n in robot.joint_names], data)
        np.testing.assert_allclose(position, p_fk, atol=1e-12)
        np.testing.assert_allclose(rotation, r_fk, atol=1e-12)
        checked += 1
    assert checked >= 20


def test_planner_publishes_markers_of_each_plan(launch_node, ros_node, tmp_path):
    launch_node(PLANNER, "--ros-args", "-p", f"bag_directory:={tmp_path / 'bags'}",
                wait_services=["/toas_planner/plan"])
    markers = []
    ros_node.create_subscription(MarkerArray, "/toas_planner/markers", markers.append, LATCHED)
    client = ros_node.create_client(PlanTrajectory, "/toas_planner/plan")
    response = call_service(ros_node, client, plan_request(load_curve("diamond"), "toas"),
                            timeout=120)
    assert response.success, response.message
    assert spin_until(ros_node, lambda: markers, 30)
    by_ns = {m.ns: m for m in markers[-1].markers}
    line = by_ns["path_speed"]
    points = np.array([[p.x, p.y, p.z] for p in line.points])
    # Every drawn point is the tool position of a planned sample (FK).
    robot = RobotModel.from_urdf()
    data = robot.make_data()
    tool = np.array([robot.fk(p.positions, data)[1] for p in response.trajectory.points])
    nearest = np.min(np.linalg.norm(points[:, None, :] - tool[None, :, :], axis=2), axis=1)
    assert np.max(nearest) < 1e-9
    assert 100 <= len(points) <= 600
    np.testing.assert_allclose(points[0], tool[0], atol=1e-12)
    np.testing.assert_allclose(points[-1], tool[-1], atol=1e-12)
    # The diamond splits into 6 segments: 7 boundaries drawn.
    assert len(by_ns["segment_boundaries"].points) == response.segments + 1
