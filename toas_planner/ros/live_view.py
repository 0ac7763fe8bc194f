"""Foxglove live view: the running system on a Foxglove WebSocket server.

Node name ``toas_live``. It subscribes (raw, still serialised) to the topics
a viewer needs and forwards every message unchanged to a Foxglove WebSocket
server (``foxglove-sdk``, an optional dependency) as a channel with message
encoding ``cdr`` and a ``ros2msg`` schema holding the full definition (the
same schema text the bags carry), so Foxglove decodes them as it decodes a
ROS 2 bag:

``/robot_description``, ``/tf_static``, ``/toas_planner/path``,
``/toas_planner/markers``, ``/toas_planner/planned_speed``,
``/toas_planner/velocity_limit``
    latched (transient_local); the last message of each is sent again to a
    client when it subscribes, as transient_local does for a late joiner.
``/joint_states``, ``/tf``, ``/joint_commands``
    as they come.
``/toas_live/tool_speed`` (JSON)
    ``{"t": s, "measured_m_s": ..., "planned_m_s": ...}``: the tool speed
    |J(q) q̇| of the measured ``/joint_states`` and of the last command sent
    (the planned motion as streamed; null before the first command), on
    every ``tool_speed_every``-th joint state.

The server listens on 127.0.0.1 only (``port`` parameter; 0 = any free
port, logged as ``foxglove server on ws://127.0.0.1:PORT``). Connect
Foxglove with "Open connection" -> "Foxglove WebSocket" -> that address.
"""

import json
import sys
import threading
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import TYPE_CHECKING, cast

from toas_planner.runtime.dds_env import apply_loopback_env
from toas_planner.ros.node_main import run_node

if TYPE_CHECKING:  # rclpy after the loopback DDS environment; foxglove-sdk is optional
    from foxglove import Channel
    from foxglove.websocket import ChannelView, Client
    from rclpy.node import Node

    from toas_planner.kinematics.robot import RobotModel

    class LiveViewNodeType(Node):
        """The interface of the node class :func:`_make_node_class` builds."""

        port: int

        def __init__(self) -> None: ...

        def resend_latched(self, topic: str) -> None:
            """Send the last message of a latched topic again."""

        def stop_server(self) -> None:
            """Stop the WebSocket server."""

#: The only interface the server binds to: the view is for this machine.
HOST = "127.0.0.1"
#: Default port (Foxglove's default).
DEFAULT_PORT = 8765
#: Tool-speed channel (JSON).
TOOL_SPEED_TOPIC = "/toas_live/tool_speed"
#: Topics forwarded: (topic, type, latched).
FORWARDED = (
    ("/robot_description", "std_msgs/msg/String", True),
    ("/tf_static", "tf2_msgs/msg/TFMessage", True),
    ("/toas_planner/path", "nav_msgs/msg/Path", True),
    ("/toas_planner/markers", "visualization_msgs/msg/MarkerArray", True),
    ("/toas_planner/planned_speed", "std_msgs/msg/Float64MultiArray", True),
    ("/toas_planner/velocity_limit", "std_msgs/msg/Float64MultiArray", True),
    ("/joint_states", "sensor_msgs/msg/JointState", False),
    ("/tf", "tf2_msgs/msg/TFMessage", False),
    ("/joint_commands", "sensor_msgs/msg/JointState", False),
)
TOOL_SPEED_SCHEMA = {
    "type": "object",
    "title": "toas_live/ToolSpeed",
    "properties": {
        "t": {"type": "number", "description": "stamp of the joint state (s)"},
        "measured_m_s": {"type": "number", "description": "|J(q) qd| of /joint_states"},
        "planned_m_s": {"type": ["number", "null"],
                        "description": "|J(q) qd| of the last /joint_commands"},
    },
}


def import_foxglove() -> ModuleType:
    """Import ``foxglove`` (foxglove-sdk) or raise ImportError saying how to get it."""
    try:
        import foxglove
    except ImportError as exc:
        raise ImportError("the live view needs the optional dependency foxglove-sdk "
                          "(pip install foxglove-sdk==0.30.3)") from exc
    return foxglove


class ToolSpeed:
    """Tool speed |v| = |J(q) q̇|[:3] of joint states (m/s).

    Parameters
    ----------
    robot : toas_planner.kinematics.robot.RobotModel
    """

    def __init__(self, robot: "RobotModel") -> None:
        import numpy as np

        self._np = np
        self._robot = robot
        self._data = robot.make_data()
        self._names = list(robot.joint_names)

    def of(self, names: Sequence[str], position: Sequence[float],
           velocity: Sequence[float]) -> float | None:
        """Return the tool speed (m/s) of one JointState's fields, or None if incomplete.

        Parameters
        ----------
        names : sequence of str
            Joint names, in the order of ``position`` and ``velocity``.
        position, velocity : sequence of float
            Joint positions (rad) and velocities (rad/s), one per name.
        """
        np = self._np
        if len(position) != len(names) or len(velocity) != len(names):
            return None
        q_by, v_by = dict(zip(names, position)), dict(zip(names, velocity))
        if any(n not in q_by for n in self._names):
            return None
        q = np.array([q_by[n] for n in self._names])
        v = np.array([v_by[n] for n in self._names])
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return None
        return float(np.linalg.norm((self._robot.jacobian(q, self._data) @ v)[:3]))


def _make_node_class() -> "type[LiveViewNodeType]":
    # Built here: rclpy is imported after the loopback DDS environment is
    # applied; its type is declared above.
    apply_loopback_env()
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from toas_planner.kinematics.robot import RobotModel
    from toas_planner.bags.message_definitions import message_class, message_definition_text
    from toas_planner.ros.callback_guard import CallbackGuard

    latched_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
    stream_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)

    class LiveViewNode(Node):
        """The ``toas_live`` node; see the module docstring."""

        def __init__(self) -> None:
            super().__init__("toas_live")
            foxglove = import_foxglove()
            port = self.declare_parameter("port", DEFAULT_PORT).value
            every = self.declare_parameter("tool_speed_every", 4).value
            if not isinstance(port, int) or not 0 <= port <= 65535:
                raise ValueError(f"port must be an integer in [0, 65535], got {port!r}")
            if not isinstance(every, int) or every < 1:
                raise ValueError(f"tool_speed_every must be an integer >= 1, got {every!r}")
            self._every = every
            # Not self._context: that is rclpy's Node attribute (node.context).
            self._foxglove_context = foxglove.Context()
            self._lock = threading.Lock()
            # topic -> (payload, log_time_ns) of the last message
            self._latched: dict[str, tuple[bytes, int]] = {}
            self._channels: dict[str, Channel] = {}
            self._channel_topics: dict[str, str] = {}
            for topic, type_name, _ in FORWARDED:
                schema = foxglove.Schema(
                    name=type_name, encoding="ros2msg",
                    data=message_definition_text(type_name).encode("utf-8"))
                channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                           context=self._foxglove_context)
                self._channels[topic] = channel
            self._speed_channel = foxglove.Channel(TOOL_SPEED_TOPIC, schema=TOOL_SPEED_SCHEMA,
                                                   context=self._foxglove_context)
            self._server = foxglove.start_server(name="toas_planner live view", host=HOST,
                                                 port=port, context=self._foxglove_context,
                                                 server_listener=_Listener(self))
            self.port = self._server.port
            self._tool_speed = ToolSpeed(RobotModel.from_urdf())
            self._last_planned: bytes | None = None  # CDR of the last /joint_commands
            self._states_seen = 0
            # A forwarder that raises is logged (throttled) and counted; the
            # node goes on (rclpy would end it).
            self.guard = CallbackGuard.for_node(self)
            for topic, type_name, latched in FORWARDED:
                self.create_subscription(
                    message_class(type_name), topic,
                    self.guard.wrap(topic, self._forwarder(topic, latched)),
                    latched_qos if latched else stream_qos, raw=True)
            self._deserialize = deserialize_message
            self._joint_state = JointState
            self.get_logger().info(f"foxglove server on ws://{HOST}:{self.port}")

        def _forwarder(self, topic: str, latched: bool) -> Callable[[bytes], None]:
            channel = self._channels[topic]

            def forward(data: bytes) -> None:
                now_ns = self.get_clock().now().nanoseconds
                if latched:
                    with self._lock:
                        self._latched[topic] = (bytes(data), now_ns)
                channel.log(bytes(data), log_time=now_ns)
                if topic == "/joint_states":
                    self._on_joint_state(data, now_ns)
                elif topic == "/joint_commands":
                    self._last_planned = data

            return forward

        def _on_joint_state(self, data: bytes, now_ns: int) -> None:
            self._states_seen += 1
            if (self._states_seen - 1) % self._every:
                return
            state = self._deserialize(bytes(data), self._joint_state)
            measured = self._tool_speed.of(state.name, state.position, state.velocity)
            if measured is None:
                return
            planned = None
            if self._last_planned is not None:
                command = self._deserialize(bytes(self._last_planned), self._joint_state)
                planned = self._tool_speed.of(command.name, command.position, command.velocity)
            stamp = state.header.stamp.sec + 1e-9 * state.header.stamp.nanosec
            self._speed_channel.log(json.dumps({"t": stamp, "measured_m_s": measured,
                                                "planned_m_s": planned}).encode("utf-8"),
                                    log_time=now_ns)

        def resend_latched(self, topic: str) -> None:
            """Send the last message of a latched topic again (a client subscribed)."""
            with self._lock:
                last = self._latched.get(topic)
            if last is not None:
                self._channels[topic].log(last[0], log_time=last[1])

        def stop_server(self) -> None:
            """Stop the WebSocket server."""
            self._server.stop()

    class _Listener:
        """Foxglove server callbacks: replay latched topics to a new subscriber."""

        def __init__(self, node: LiveViewNode) -> None:
            self._node = node

        def on_subscribe(self, client: "Client", channel: "ChannelView") -> None:
            self._node.resend_latched(channel.topic)

        def on_unsubscribe(self, client: "Client", channel: "ChannelView") -> None:
            pass

    return cast("type[LiveViewNodeType]", LiveViewNode)


def main(args: list[str] | None = None) -> int:
    """Run the ``toas_live`` node until SIGINT/SIGTERM; return an exit code."""
    # A missing SDK, a bad port, a port in use: one line and exit code 2.
    return run_node("toas_live", lambda: _make_node_class()(),
                    stop=lambda node: node.stop_server(), refused=(Exception,), args=args)


if __name__ == "__main__":
    sys.exit(main())
