"""The robot model on the bus: ``/robot_description``, ``/tf_static``, ``/tf``, path markers.

What RViz's RobotModel and TF displays and Foxglove's 3D panel need to show
the arm (the role ``robot_state_publisher`` plays on a real system):

- ``/robot_description`` (std_msgs/String, reliable, transient_local,
  depth 1): the URDF text, once;
- ``/tf_static`` (tf2_msgs/TFMessage, reliable, transient_local, depth 1):
  the fixed joints (``link9 -> tool0``), once;
- ``/tf`` (tf2_msgs/TFMessage, reliable, volatile): one transform per moving
  joint, from Pinocchio FK of the *measured* joints, stamped like the
  ``/joint_states`` message they come from
  (:class:`RobotStatePublisher`, used by the servo bridge);
- ``/toas_planner/markers`` (visualization_msgs/MarkerArray, reliable,
  transient_local, depth 1): the planned path coloured by planned speed /
  VLC, the segment boundaries, the start and the end (:func:`markers_msg`).

The transforms themselves are computed in the core
(:mod:`toas_planner.kinematics.link_transforms`, :mod:`toas_planner.planner.path_display`).
"""

import os
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, Transform, TransformStamped, Vector3
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import ColorRGBA, String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from toas_planner import interface_names as ifn
from toas_planner.kinematics.link_transforms import LinkTransform, LinkTree
from toas_planner.ros import interfaces as ifc
from toas_planner.planner.path_display import PathDisplay, speed_colour

if TYPE_CHECKING:
    from toas_planner.kinematics.robot import RobotModel

#: Messages a bag records first, by topic: (message, its publisher's QoS).
LatchedRecords = dict[str, tuple[Any, QoSProfile]]

#: /robot_description and /tf_static: latched for late joiners (as robot_state_publisher).
LATCHED_QOS = ifc.qos_profile(ifn.ROBOT_DESCRIPTION)
#: /tf: tf2_ros's dynamic broadcaster profile (reliable, volatile, depth 100).
TF_QOS = ifc.qos_profile(ifn.TF)
#: Topic names (absolute: tools look for exactly these).
ROBOT_DESCRIPTION_TOPIC = ifn.ROBOT_DESCRIPTION.name
TF_TOPIC = ifn.TF.name
TF_STATIC_TOPIC = ifn.TF_STATIC.name
MARKERS_TOPIC = ifn.MARKERS.name
#: Width of the path line strip and size of the point markers (m).
PATH_LINE_WIDTH_M = 0.006
POINT_MARKER_SIZE_M = 0.025


def transform_stamped(link_transform: LinkTransform, stamp: Time) -> TransformStamped:
    """Return a geometry_msgs/TransformStamped of a :class:`LinkTransform`.

    Parameters
    ----------
    link_transform : toas_planner.kinematics.link_transforms.LinkTransform
    stamp : builtin_interfaces.msg.Time

    Returns
    -------
    geometry_msgs.msg.TransformStamped
    """
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = link_transform.parent
    msg.child_frame_id = link_transform.child
    x, y, z = (float(v) for v in link_transform.translation)
    qx, qy, qz, qw = (float(v) for v in link_transform.quaternion_xyzw)
    msg.transform = Transform(translation=Vector3(x=x, y=y, z=z),
                              rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))
    return msg


def tf_message(link_transforms: Iterable[LinkTransform], stamp: Time) -> TFMessage:
    """Return a tf2_msgs/TFMessage of link transforms, all with ``stamp``."""
    return TFMessage(transforms=[transform_stamped(t, stamp) for t in link_transforms])


class _TfTemplate:
    """A serialised TFMessage of the moving joints with the offsets of its numbers."""

    def __init__(self, tree: LinkTree) -> None:
        from rclpy.serialization import serialize_message

        n = len(tree.moving_joint_names)
        sentinel = 1.0e6 + np.arange(n * 7, dtype=float).reshape(n, 7) + 0.123456789
        transforms = tree.moving_transforms(np.zeros(tree.robot.nq), tree.robot.make_data())
        msg = TFMessage(transforms=[transform_stamped(t, Time()) for t in transforms])
        for k, out in enumerate(msg.transforms):
            out.header.stamp = Time(sec=0x5A000000 + 2 * k, nanosec=0x5A000001 + 2 * k)
            tr, rot = out.transform.translation, out.transform.rotation
            tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w = (float(v) for v in sentinel[k])
        self._buffer = bytearray(serialize_message(msg))
        # CDR aligns doubles to 8 and int32 to 4 bytes after the 4-byte header.
        n_doubles, n_words = (len(self._buffer) - 4) // 8, len(self._buffer) // 4
        doubles = np.frombuffer(self._buffer, dtype="<f8", offset=4, count=n_doubles)
        words = np.frombuffer(self._buffer, dtype="<u4", count=n_words)
        self._double_index = np.array([int(np.flatnonzero(doubles == v)[0])
                                       for v in sentinel.ravel()])
        self._sec_index = np.array([int(np.flatnonzero(words == 0x5A000000 + 2 * k)[0])
                                    for k in range(n)])
        self._nsec_index = np.array([int(np.flatnonzero(words == 0x5A000001 + 2 * k)[0])
                                     for k in range(n)])
        self._doubles, self._words = doubles, words  # views: writes patch the buffer

    def fill(self, poses: npt.ArrayLike, sec: int, nanosec: int) -> bytes:
        """Return the template's bytes with (n, 7) ``poses`` and the stamp written in."""
        self._doubles[self._double_index] = np.asarray(poses, dtype=float).ravel()
        self._words[self._sec_index] = np.uint32(int(sec) & 0xFFFFFFFF)
        self._words[self._nsec_index] = np.uint32(nanosec)
        return bytes(self._buffer)


class RobotModelTopics:
    """The URDF and its link tree, as the messages of this module.

    Parameters
    ----------
    robot : toas_planner.kinematics.robot.RobotModel
    urdf_text : str
        The URDF the robot was loaded from.
    """

    def __init__(self, robot: "RobotModel", urdf_text: str) -> None:
        self.robot = robot
        self.urdf_text = str(urdf_text)
        self.tree = LinkTree(robot, self.urdf_text)
        self._data = robot.make_data()
        self._tf_cache: _TfTemplate | None = None
        self._moving_links = [(t.parent, t.child) for t in self.tree.moving_transforms(
            np.zeros(robot.nq), self._data)]

    @classmethod
    def from_urdf_file(cls, robot: "RobotModel",
                       path: str | os.PathLike[str]) -> "RobotModelTopics":
        """Read the URDF at ``path`` (the one ``robot`` was built from)."""
        with open(path, encoding="utf-8") as handle:
            return cls(robot, handle.read())

    def robot_description(self) -> String:
        """std_msgs/String: the URDF."""
        return String(data=self.urdf_text)

    def tf_static(self, stamp: Time) -> TFMessage:
        """tf2_msgs/TFMessage: the fixed joints' transforms."""
        return tf_message(self.tree.static_transforms(), stamp)

    def tf(self, q: npt.ArrayLike, stamp: Time) -> TFMessage:
        """tf2_msgs/TFMessage of the moving joints at ``q`` (9,) rad, robot joint order.

        Not thread-safe (one scratch data and one reused message): call from
        one thread, and publish or copy the message before the next call.
        """
        poses = self.tree.moving_poses(q, self._data)
        msg = TFMessage()
        for (parent, child), pose in zip(self._moving_links, poses):
            out = TransformStamped()
            out.header.stamp = stamp
            out.header.frame_id, out.child_frame_id = parent, child
            x, y, z, qx, qy, qz, qw = (float(v) for v in pose)
            out.transform = Transform(translation=Vector3(x=x, y=y, z=z),
                                      rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))
            msg.transforms.append(out)
        return msg

    def tf_serialized(self, q: npt.ArrayLike, stamp_sec: int, stamp_nanosec: int) -> bytes:
        """Return the CDR bytes of :meth:`tf` (what a publisher sends), built fast.

        At 200 Hz, building nine TransformStamped messages and serialising
        them cost about 0.45 ms a call (measured), all of it holding the
        interpreter lock the bridge's 1 kHz servo thread needs. Only numbers
        change between calls, so a template serialised once is patched in
        place: every double and stamp sits at a fixed offset, found once by
        writing distinct sentinel values (test_robot_topics.py checks the
        bytes equal rclpy's serialisation of :meth:`tf`).

        Parameters
        ----------
        q : array_like
            (9,) joint angles (rad), robot joint order.
        stamp_sec, stamp_nanosec : int
            The header stamp of every transform.

        Returns
        -------
        bytes
        """
        if self._tf_cache is None:
            self._tf_cache = _TfTemplate(self.tree)
        return self._tf_cache.fill(self.tree.moving_poses(q, self._data), stamp_sec,
                                   stamp_nanosec)

    def latched_records(self, stamp: Time) -> LatchedRecords:
        """Return ``{topic: (message, qos)}`` of ``/robot_description`` and ``/tf_static``.

        What a bag needs so a viewer can draw the arm from its ``/tf``.
        """
        return {ROBOT_DESCRIPTION_TOPIC: (self.robot_description(), LATCHED_QOS),
                TF_STATIC_TOPIC: (self.tf_static(stamp), LATCHED_QOS)}


class RobotStatePublisher:
    """Publish ``/robot_description`` and ``/tf_static`` once and ``/tf`` per joint state.

    Parameters
    ----------
    node : rclpy.node.Node
    topics : RobotModelTopics
    joint_names : sequence of str
        Order of the joint positions passed to :meth:`publish` (the bridge's
        order, which may differ from the model's).
    every : int
        Publish ``/tf`` on every ``every``-th call of :meth:`publish` (1 = each
        joint state). Each ``/tf`` carries the stamp of its joint state.

    Raises
    ------
    ValueError
        If ``joint_names`` does not name each joint of the model once.
    """

    def __init__(self, node: Node, topics: RobotModelTopics, joint_names: Sequence[str],
                 every: int = 1) -> None:
        if int(every) < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        self._every = int(every)
        self._calls = 0
        model_names = list(topics.robot.joint_names)
        names = list(joint_names)
        if sorted(names) != sorted(model_names):
            raise ValueError(f"joint_names {names} must name each joint of the URDF "
                             f"{model_names} once")
        self._order = [names.index(n) for n in model_names]
        self._topics = topics
        self._tf_pub = node.create_publisher(TFMessage, TF_TOPIC, TF_QOS)
        self._static_pub = node.create_publisher(TFMessage, TF_STATIC_TOPIC, LATCHED_QOS)
        self._description_pub = node.create_publisher(String, ROBOT_DESCRIPTION_TOPIC,
                                                      LATCHED_QOS)
        stamp = node.get_clock().now().to_msg()
        self._description_pub.publish(topics.robot_description())
        self._static_pub.publish(topics.tf_static(stamp))

    @classmethod
    def for_urdf(cls, node: Node, path: str | os.PathLike[str], joint_names: Sequence[str],
                 tool_frame: str = "tool0", every: int = 1) -> "RobotStatePublisher":
        """Load the URDF at ``path`` and start publishing on ``node``.

        Parameters
        ----------
        node : rclpy.node.Node
        path : str or path-like
            The URDF (also the ``/robot_description`` text).
        joint_names : sequence of str
            See the class.
        tool_frame : str
            Tool frame of the model.
        every : int
            See the class.

        Returns
        -------
        RobotStatePublisher

        Raises
        ------
        ValueError
            If the URDF is not an arm this package can model (the message
            names ``urdf_path``).
        """
        from toas_planner.kinematics.robot import RobotModel

        try:
            robot = RobotModel.from_urdf(path, tool_frame=tool_frame)
            topics = RobotModelTopics.from_urdf_file(robot, path)
        except (OSError, RuntimeError, ValueError) as exc:
            raise ValueError(f"urdf_path: cannot publish the robot model of {path}: "
                             f"{exc}") from exc
        return cls(node, topics, joint_names, every=every)

    def publish(self, position: Sequence[float] | np.ndarray, stamp: Time) -> None:
        """Publish ``/tf`` for measured joint positions (on every ``every``-th call).

        Parameters
        ----------
        position : sequence of float
            Joint positions (rad) in the ``joint_names`` order.
        stamp : builtin_interfaces.msg.Time
            The stamp of the joint state they come from.
        """
        self._calls += 1
        if (self._calls - 1) % self._every:
            return
        q = [float(position[i]) for i in self._order]
        self._tf_pub.publish(self._topics.tf_serialized(q, stamp.sec, stamp.nanosec))


def _point(p: Sequence[float] | np.ndarray) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _colour(rgba: Sequence[float] | np.ndarray) -> ColorRGBA:
    return ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def markers_msg(display: PathDisplay, frame_id: str, stamp: Time) -> MarkerArray:
    """Return the MarkerArray of a plan's :class:`~toas_planner.planner.path_display.PathDisplay`.

    Parameters
    ----------
    display : toas_planner.planner.path_display.PathDisplay
    frame_id : str
        Frame of the points (the robot base).
    stamp : builtin_interfaces.msg.Time

    Returns
    -------
    visualization_msgs.msg.MarkerArray
        A DELETEALL first (the previous plan's markers go), then namespaces
        ``path_speed`` (LINE_STRIP, per-point colour: blue slow, red on the
        VLC, magenta above it), ``segment_boundaries`` (SPHERE_LIST),
        ``start`` (green sphere), ``end`` (red sphere), ``labels`` (text).
    """
    def marker(ns: str, kind: int, marker_id: int = 0) -> Marker:
        m = Marker()
        m.header.frame_id = frame_id
        m.header.stamp = stamp
        m.ns, m.id, m.type, m.action = ns, marker_id, kind, Marker.ADD
        m.pose.orientation.w = 1.0
        m.frame_locked = False
        return m

    clear = Marker()
    clear.header.frame_id = frame_id
    clear.header.stamp = stamp
    clear.action = Marker.DELETEALL
    markers = [clear]

    line = marker("path_speed", Marker.LINE_STRIP)
    line.scale.x = PATH_LINE_WIDTH_M
    line.color = _colour((1.0, 1.0, 1.0, 1.0))
    line.points = [_point(p) for p in display.points]
    line.colors = [_colour(c) for c in speed_colour(display.speed_ratio)]
    markers.append(line)

    if len(display.boundary_points):
        bounds = marker("segment_boundaries", Marker.SPHERE_LIST)
        bounds.scale.x = bounds.scale.y = bounds.scale.z = POINT_MARKER_SIZE_M * 0.7
        bounds.color = _colour((1.0, 1.0, 1.0, 0.9))
        bounds.points = [_point(p) for p in display.boundary_points]
        markers.append(bounds)

    for ns, where, rgba in (("start", display.start, (0.1, 0.8, 0.1, 1.0)),
                            ("end", display.end, (0.85, 0.1, 0.1, 1.0))):
        sphere = marker(ns, Marker.SPHERE)
        sphere.pose.position = _point(where)
        sphere.scale.x = sphere.scale.y = sphere.scale.z = POINT_MARKER_SIZE_M
        sphere.color = _colour(rgba)
        markers.append(sphere)
    for marker_id, (text, where) in enumerate((("start", display.start),
                                               ("end", display.end))):
        label = marker("labels", Marker.TEXT_VIEW_FACING, marker_id)
        label.pose.position = _point(where)
        # Above the start, below the end: on a closed path they coincide.
        label.pose.position.z += (2 if text == "start" else -2) * POINT_MARKER_SIZE_M
        label.scale.z = POINT_MARKER_SIZE_M * 1.5
        label.color = _colour((1.0, 1.0, 1.0, 1.0))
        label.text = text
        markers.append(label)
    return MarkerArray(markers=markers)


__all__ = ["RobotModelTopics", "RobotStatePublisher", "markers_msg", "tf_message",
           "transform_stamped", "LATCHED_QOS", "TF_QOS", "ROBOT_DESCRIPTION_TOPIC",
           "TF_TOPIC", "TF_STATIC_TOPIC", "MARKERS_TOPIC"]
