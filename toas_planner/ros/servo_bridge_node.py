"""ROS 2 node ``servo_bridge``: the simulated EtherCAT-style joint-servo bridge.

Wraps :class:`toas_planner.servo.bridge.ServoBridge` (nine CiA 402 drives in
cyclic synchronous position mode) for the rest of the system:

* subscribes ``/joint_commands`` (sensor_msgs/JointState, position +
  velocity, reliable, volatile, depth 10), matched to the drives by joint
  name, and ``/forward_position_controller/commands``
  (std_msgs/Float64MultiArray: one position per joint in the URDF's joint
  order, ros2_control's forward_command_controller convention; no stamp, so
  applied on arrival, no velocity feed-forward);
* publishes ``/joint_states`` at 200 Hz, ``/tf`` from them (Pinocchio FK,
  same stamp; ``/robot_description`` and ``/tf_static`` once, latched; off
  with ``publish_tf: false``; ``tf_rate_hz`` sets how often, on every n-th
  joint state) and ``/diagnostics``
  (diagnostic_msgs/DiagnosticArray, one status per drive) at 10 Hz, each
  status with the node's ``callback_errors`` (exceptions its callbacks
  raised, logged and survived: :mod:`toas_planner.ros.callback_guard`);
* services ``~/enable``, ``~/disable``, ``~/reset_fault`` (std_srvs/Trigger),
  each answering once the drives got there or with the reason they did not.

The 1 kHz servo cycle and the 200 Hz joint-state publisher run in threads
of their own on absolute ``time.monotonic`` deadlines; ROS callbacks only
hand data to the bridge.

Timing (parameter ``clock``). ``dc`` (default), a distributed-clock model:
servo time is the system clock (the clock of ROS stamps) on a 1 ms grid,
and a command is applied at the cycle its ``header.stamp`` belongs to. The
servo thread computes cycle n once the system clock has passed its end by
``dc_buffer_s`` (100 ms), so stalls of this process up to that long delay
publication, not physics. A command whose DDS source timestamp is more than
``late_window_s`` after its stamp, or that arrives after its cycle was
computed, is a missed frame (``commands_late`` in ``/diagnostics``). Joint
states carry the servo time of their cycle as stamp, so they are
``dc_buffer_s`` old when published, and none is lost or duplicated by a
stall. A command with a zero stamp is queued as with ``wall``. ``wall``:
commands are queued on arrival and the servo cycle follows the wall clock,
catching up after a stall (host jitter shows in the physics).

Parameters come from ``config/servo_bridge.yaml``;
an invalid one stops the node at start-up with a message naming it.
"""

import math
import sys
import time
import traceback
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, cast

from toas_planner.ros.node_main import run_node

if TYPE_CHECKING:  # rclpy is imported after the loopback DDS environment is applied
    import os

    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    from toas_planner.servo.bridge import (BridgeConfig, BridgeSnapshot, DriveDiagnostics,
                                           RunnerStats)

    class ServoBridgeNodeType(Node):
        """The interface of the node class :func:`_make_node_class` builds."""

        def __init__(self) -> None: ...

        def stop_threads(self) -> None:
            """Stop the servo and publisher threads."""

#: Joint types that the bridge drives (fixed joints have no drive).
_ACTUATED_JOINT_TYPES = ("revolute", "continuous", "prismatic")

#: Seconds a service waits for the drives to reach the requested state.
SERVICE_WAIT_S = 2.0


class ParameterError(ValueError):
    """An invalid node parameter; the message names it."""


def urdf_joints(path: "str | os.PathLike[str]"
                ) -> list[tuple[str | None, float | None, float | None]]:
    """Read the actuated joints of a URDF with a small XML parse.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    list of tuple
        ``(name, lower_rad or None, upper_rad or None)`` in file order.
    """
    try:
        root = ET.parse(str(path)).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ParameterError(f"urdf_path: cannot read URDF {path}: {exc}") from exc
    joints = []
    for joint in root.iter("joint"):
        if joint.get("type") not in _ACTUATED_JOINT_TYPES:
            continue
        limit = joint.find("limit")
        lower = upper = None
        if limit is not None and joint.get("type") != "continuous":
            lower = float(limit.get("lower", "nan"))
            upper = float(limit.get("upper", "nan"))
        joints.append((joint.get("name"), lower, upper))
    if not joints:
        raise ParameterError(f"urdf_path: no actuated joints in {path}")
    return joints


def _declare(node: "Node", name: str, default: Any) -> Any:
    from rclpy.exceptions import InvalidParameterTypeException

    try:
        return node.declare_parameter(name, default).value
    except InvalidParameterTypeException as exc:
        raise ParameterError(f"{name}: wrong type ({exc})") from exc


def _declare_optional(node: "Node", name: str, kind: Any) -> Any:
    from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException

    try:
        return node.declare_parameter(name, kind).value
    except (ParameterUninitializedException, InvalidParameterTypeException) as exc:
        if isinstance(exc, InvalidParameterTypeException):
            raise ParameterError(f"{name}: wrong type ({exc})") from exc
        return None


def _positive(name: str, value: object) -> float:
    if not (isinstance(value, float) and math.isfinite(value) and value > 0.0):
        raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def load_config(node: "Node") -> "tuple[BridgeConfig, dict[str, Any]]":
    """Declare the node's parameters and build the bridge configuration.

    Parameters
    ----------
    node : rclpy.node.Node

    Returns
    -------
    tuple of (BridgeConfig, dict)
        The bridge configuration and the node's own settings (rates).

    Raises
    ------
    ParameterError
        Naming the invalid parameter.
    """
    import numpy as np
    from rclpy.parameter import Parameter

    from toas_planner.resources import urdf_path
    from toas_planner.servo.bridge import BridgeConfig
    from toas_planner.servo.drive_model import DriveParameters

    path = _declare(node, "urdf_path", "") or str(urdf_path())
    joints = urdf_joints(path)
    names = _declare_optional(node, "joint_names", Parameter.Type.STRING_ARRAY)
    if names is None:
        names = [j[0] for j in joints]
    by_name = {j[0]: j for j in joints}
    qmin = _declare_optional(node, "position_min_rad", Parameter.Type.DOUBLE_ARRAY)
    qmax = _declare_optional(node, "position_max_rad", Parameter.Type.DOUBLE_ARRAY)
    for key, values, index in (("position_min_rad", qmin, 1), ("position_max_rad", qmax, 2)):
        if values is None:
            missing = [n for n in names if n not in by_name or by_name[n][index] is None]
            if missing:
                raise ParameterError(f"{key}: not set and the URDF {path} has no position "
                                     f"limits for {missing}")
    if qmin is None:
        qmin = [by_name[n][1] for n in names]
    if qmax is None:
        qmax = [by_name[n][2] for n in names]

    settings = {"urdf_path": path, "publish_tf": _declare(node, "publish_tf", True),
                "tf_rate_hz": _positive("tf_rate_hz", _declare(node, "tf_rate_hz", 50.0))}
    for key, default in (("servo_rate_hz", 1000.0), ("command_rate_hz", 200.0),
                         ("joint_state_rate_hz", 200.0), ("diagnostics_rate_hz", 10.0)):
        settings[key] = _positive(key, _declare(node, key, default))
    values = {}
    for key, default in (("velocity_bandwidth_hz", 18.0), ("position_gain_1_s", 0.0),
                         ("watchdog_timeout_s", 0.05), ("following_error_limit_rad", 0.1),
                         ("watchdog_rest_velocity_rad_s", 1e-3), ("velocity_feedforward", 1.0)):
        values[key] = _declare(node, key, default)
    flags = {}
    for key, default in (("watchdog_trip_at_rest", False), ("stop_all_on_fault", True)):
        flags[key] = _declare(node, key, default)
    timing = {key: _declare(node, key, default) for key, default in (
        ("clock", "dc"), ("late_window_s", 0.01), ("missed_frame", "extrapolate"))}
    settings["dc_buffer_s"] = _positive("dc_buffer_s", _declare(node, "dc_buffer_s", 0.1))
    option = _declare(node, "quick_stop_option_code", 2)
    arrays = {}
    for key in ("velocity_limit_rad_s", "acceleration_limit_rad_s2", "initial_position_rad"):
        arrays[key] = _declare_optional(node, key, Parameter.Type.DOUBLE_ARRAY)
        if arrays[key] is None:
            raise ParameterError(f"{key}: required (one value per joint of {list(names)})")
        if len(arrays[key]) != len(names):
            raise ParameterError(f"{key} must have {len(names)} entries (one per joint of "
                                 f"{list(names)}), got {len(arrays[key])}")
    if settings["servo_rate_hz"] < settings["command_rate_hz"]:
        raise ParameterError(f"servo_rate_hz must be >= command_rate_hz "
                             f"({settings['command_rate_hz']}), got {settings['servo_rate_hz']}")
    gain = values["position_gain_1_s"]
    try:
        drive = DriveParameters(
            velocity_limit_rad_s=np.array(arrays["velocity_limit_rad_s"], dtype=float),
            acceleration_limit_rad_s2=np.array(arrays["acceleration_limit_rad_s2"], dtype=float),
            velocity_bandwidth_hz=values["velocity_bandwidth_hz"],
            # 0 means "critically damped default"; a pure feed-forward loop
            # would drift, so it is no useful setting for the bridge.
            position_gain_1_s=None if gain == 0.0 else gain,
            servo_period_s=1.0 / settings["servo_rate_hz"],
            command_period_s=1.0 / settings["command_rate_hz"],
            velocity_feedforward=values["velocity_feedforward"])
        config = BridgeConfig(
            joint_names=tuple(names), position_min_rad=np.array(qmin, dtype=float),
            position_max_rad=np.array(qmax, dtype=float),
            initial_position_rad=np.array(arrays["initial_position_rad"], dtype=float),
            drive=drive,
            watchdog_timeout_s=values["watchdog_timeout_s"],
            following_error_limit_rad=values["following_error_limit_rad"],
            watchdog_trip_at_rest=flags["watchdog_trip_at_rest"],
            watchdog_rest_velocity_rad_s=values["watchdog_rest_velocity_rad_s"],
            quick_stop_option_code=option, stop_all_on_fault=flags["stop_all_on_fault"],
            clock=timing["clock"], late_window_s=timing["late_window_s"],
            missed_frame=timing["missed_frame"])
    except ValueError as exc:
        raise ParameterError(str(exc)) from exc
    return config, settings


def _state_level(drive: "DriveDiagnostics") -> bytes:
    from diagnostic_msgs.msg import DiagnosticStatus

    from toas_planner.servo.cia402 import Cia402State

    if drive.fault_active:
        return DiagnosticStatus.ERROR
    if drive.state is Cia402State.OPERATION_ENABLED:
        return DiagnosticStatus.OK
    return DiagnosticStatus.WARN


def diagnostics_message(snapshot: "BridgeSnapshot", stamp: "Time",
                        runner_stats: "RunnerStats | None" = None,
                        origin_ns: int = 0,
                        node_values: "Sequence[tuple[str, str]]" = ()) -> "DiagnosticArray":
    """Build the ``/diagnostics`` message of a bridge snapshot.

    Parameters
    ----------
    snapshot : BridgeSnapshot
    stamp : builtin_interfaces.msg.Time
    runner_stats : RunnerStats, optional
        Timing of the servo thread, reported on every drive status.
    origin_ns : int
        System time (ns) of servo time 0, to turn stream stamps back into
        ROS time.
    node_values : sequence of (str, str)
        The node's own ``(key, value)`` pairs, appended to every status
        (the callback guard's ``callback_errors``, ``callback_error_counts``,
        ``last_callback_error``).

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray
        One status per drive, name ``servo_bridge: <joint>``, hardware id
        ``drive/<joint>``; keys ``state``, ``statusword`` (hex),
        ``controlword``, ``mode_of_operation``, ``following_error_rad``,
        ``max_following_error_rad``, ``position_rad``, ``velocity_rad_s``,
        ``fault_active``, ``last_fault``, ``last_fault_message``,
        ``fault_count``, ``commands_received``, ``commands_applied``,
        ``commands_skipped``, ``commands_late`` (missed frames),
        ``stream_start_ns`` (stamp of the current stream's first command, 0
        before any), ``stream_commands_applied``, ``stream_commands_late``,
        ``servo_cycle``, ``servo_time_ns`` (servo time reached, ROS time),
        then ``runner_stats``' and ``node_values``.
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    msg = DiagnosticArray()
    msg.header.stamp = stamp
    for drive in snapshot.drives:
        status = DiagnosticStatus()
        status.level = _state_level(drive)
        status.name = f"servo_bridge: {drive.name}"
        status.hardware_id = f"drive/{drive.name}"
        status.message = drive.state.value
        if drive.fault_active:
            status.message += f" ({drive.last_fault.value}: {drive.last_fault_message})"
        values = [
            ("state", drive.state.value),
            ("statusword", f"0x{drive.statusword:04X}"),
            ("controlword", f"0x{drive.controlword:04X}"),
            ("mode_of_operation", str(drive.mode_of_operation)),
            ("following_error_rad", repr(drive.following_error_rad)),
            ("max_following_error_rad", repr(drive.max_following_error_rad)),
            ("position_rad", repr(drive.position_rad)),
            ("velocity_rad_s", repr(drive.velocity_rad_s)),
            ("fault_active", str(drive.fault_active).lower()),
            ("last_fault", drive.last_fault.value),
            ("last_fault_message", drive.last_fault_message),
            ("fault_count", str(drive.fault_count)),
            ("commands_received", str(snapshot.commands_received)),
            ("commands_applied", str(snapshot.commands_applied)),
            ("commands_skipped", str(snapshot.commands_skipped)),
            ("commands_late", str(snapshot.commands_late)),
            ("stream_start_ns", str(0 if math.isnan(snapshot.stream_start_s) else
                                    origin_ns + round(snapshot.stream_start_s * 1e9))),
            ("stream_commands_applied", str(snapshot.stream_commands_applied)),
            ("stream_commands_late", str(snapshot.stream_commands_late)),
            ("servo_cycle", str(snapshot.cycle)),
            ("servo_time_ns", str(origin_ns + round(snapshot.time_s * 1e9))),
        ]
        if runner_stats is not None:
            values.append(("servo_late_cycles", str(runner_stats.late_cycles)))
            values.append(("servo_max_lateness_s", repr(runner_stats.max_lateness_s)))
        values.extend(node_values)
        status.values = [KeyValue(key=k, value=v) for k, v in values]
        msg.status.append(status)
    return msg


#: Servo cycles a stalled servo thread may run back to back to catch up (1 s).
SERVO_MAX_CATCH_UP = 1000
#: History depth of the command subscription (0.5 s of 200 Hz commands).
COMMAND_QUEUE_DEPTH = 100
#: dc: depth of the command reader (5 s at 200 Hz).
DC_COMMAND_DEPTH = 1000
#: dc: commands the servo thread takes per step at most.
MAX_COMMANDS_PER_STEP = 2000
#: History depth of the /joint_states writer: after a stall the bridge
#: publishes every sample it kept (up to MAX_STORED_SAMPLES, 10 s) in one
#: burst, and a reliable writer resends what a reader missed (a full socket
#: buffer on a loaded machine) only from its history. With 10, a stress
#: round saw a deep reader miss 136 of the 161 states of one stream.
STATE_WRITER_DEPTH = 2000


def _make_node_class() -> "type[ServoBridgeNodeType]":
    # The class is built here so that rclpy is imported after the loopback
    # DDS environment is applied (main); its type is declared above.
    import numpy as np
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from toas_planner import interface_names as ifn
    from toas_planner.ros import interfaces as ifc
    from toas_planner.ros.callback_guard import CallbackGuard
    from toas_planner.ros.robot_topics import RobotStatePublisher
    from toas_planner.servo.bridge import PeriodicRunner, ServoBridge

    class ServoBridgeNode(Node):
        """The ``servo_bridge`` node; see the module docstring."""

        def __init__(self) -> None:
            super().__init__("servo_bridge")
            config, settings = load_config(self)
            self._dc = config.clock == "dc"
            period_ns = round(config.drive.command_period_s * 1e9)
            # dc: servo time 0 on the command-period grid of the system clock,
            # which stamps the planner's commands (on its 5 ms grid): a command
            # stamped on the grid is due exactly at a cycle, and the joint
            # states (every 5 cycles) fall on the same grid in every run.
            self._origin_ns = -(-time.time_ns() // period_ns) * period_ns
            self._dc_buffer_s = settings["dc_buffer_s"]
            sample_every = max(1, round(settings["servo_rate_hz"]
                                        / settings["joint_state_rate_hz"]))
            # wall: the watchdog measures real gaps in the stream, not
            # simulated time a late servo thread catches up on; dc: servo time.
            self.bridge = ServoBridge(config, clock=None if self._dc else time.monotonic,
                                      sample_every_cycles=sample_every if self._dc else 0)
            self._names = config.joint_names
            self._index = {name: i for i, name in enumerate(self._names)}
            self._state_pub = ifc.publisher(self, ifn.JOINT_STATES, depth=STATE_WRITER_DEPTH)
            self._diag_pub = ifc.publisher(self, ifn.DIAGNOSTICS)
            # Same policies as the 200 Hz publishers (reliable, volatile), a
            # deeper queue: 0.5 s of commands survive a stalled executor.
            # Every timer, subscription and service callback is guarded: one
            # that raises is logged (throttled) and counted (callback_errors
            # in /diagnostics), and the node goes on instead of ending.
            self._guard = CallbackGuard.for_node(self)
            # dc: the servo thread calls it (an exception would end that thread).
            self._guarded_command = self._guard.wrap(ifn.JOINT_COMMANDS.name, self._on_command)
            self._command_node: Node | None = None
            if self._dc:
                # dc: the servo thread takes the commands from the DDS reader
                # itself before each step, on a node no executor spins: DDS
                # fills the reader on native threads, so a command is there
                # when its cycle is computed even if this process's Python
                # threads were starved (the executor thread was measured
                # delivering commands > 300 ms late on the loaded machine).
                # 5 s of commands: the servo thread was measured stalling for
                # over 1 s there, and a keep-last reader that overflows drops
                # commands for good.
                self._command_node = Node("servo_bridge_commands", context=self.context)
                self._command_sub = ifc.subscription(self._command_node, ifn.JOINT_COMMANDS,
                                                     self._guarded_command,
                                                     depth=DC_COMMAND_DEPTH)
            else:
                ifc.subscription(self, ifn.JOINT_COMMANDS, self._guarded_command,
                                 depth=COMMAND_QUEUE_DEPTH)
            self._guard.subscription(self, ifn.FORWARD_COMMANDS, self._on_forward_command,
                                     depth=COMMAND_QUEUE_DEPTH)
            self._guard.service(self, ifn.ENABLE, self._on_enable)
            self._guard.service(self, ifn.DISABLE, self._on_disable)
            self._guard.service(self, ifn.RESET_FAULT, self._on_reset_fault)
            self._guard.timer(self, 1.0 / settings["diagnostics_rate_hz"],
                              self._publish_diagnostics, "diagnostics timer")
            # /robot_description, /tf_static once; /tf from each joint state.
            self._robot_state: RobotStatePublisher | None = None
            if settings["publish_tf"]:
                try:
                    self._robot_state = RobotStatePublisher.for_urdf(
                        self, settings["urdf_path"], self._names,
                        every=max(1, round(settings["joint_state_rate_hz"]
                                           / settings["tf_rate_hz"])))
                except ValueError as exc:
                    raise ParameterError(str(exc)) from exc
            self._bad_command_logged = 0
            self._reported_runners: set[str] = set()  # threads whose end was logged
            # Simulated time keeps pace with the wall clock: after a stall of
            # the (non-real-time) servo thread the missed cycles are run, up to
            # 1 s of them, so queued commands are replayed at the servo rate
            # rather than piling up behind a schedule that skipped ahead.
            self.servo = PeriodicRunner(config.drive.servo_period_s,
                                        self._dc_step if self._dc else
                                        lambda: self.bridge.cycle(snapshot=False),
                                        name="servo_cycle",
                                        max_catch_up=SERVO_MAX_CATCH_UP)
            self.state_publisher = PeriodicRunner(1.0 / settings["joint_state_rate_hz"],
                                                  self._publish_joint_state,
                                                  name="joint_state_publisher")
            self.servo.start()
            self.state_publisher.start()
            self.get_logger().info(
                f"servo_bridge: {len(self._names)} drives {list(self._names)}, servo "
                f"{settings['servo_rate_hz']:g} Hz, velocity loop "
                f"{config.drive.velocity_bandwidth_hz:g} Hz, watchdog "
                f"{config.watchdog_timeout_s * 1e3:g} ms, clock {config.clock}"
                + (f" (late window {config.late_window_s * 1e3:g} ms, buffer "
                   f"{self._dc_buffer_s * 1e3:g} ms, missed frames: {config.missed_frame})"
                   if self._dc else ""))

        def stop_threads(self) -> None:
            """Stop the servo and publisher threads (and the dc command node)."""
            self.state_publisher.stop()
            self.servo.stop()
            if self._command_node is not None:
                self._command_node.destroy_node()
                self._command_node = None

        def _servo_time_s(self, ns: int) -> float:
            return (ns - self._origin_ns) * 1e-9

        def _dc_step(self) -> None:
            sub = self._command_sub
            for _ in range(MAX_COMMANDS_PER_STEP):
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    break
                self._guarded_command(*taken)
            # Cycles up to dc_buffer_s behind the system clock: commands sent
            # on time have arrived by then, even if this process stalled.
            self.bridge.run_until(self._servo_time_s(time.time_ns()) - self._dc_buffer_s)

        def _on_command(self, msg: JointState, info: dict[str, int]) -> None:
            # Two parameters, no default: rclpy then passes the message info
            # (with a default it would bind one argument and pass none).
            n = len(self._names)
            try:
                if list(msg.name) == list(self._names):
                    q = np.asarray(msg.position, dtype=float)
                    v = np.asarray(msg.velocity, dtype=float) if len(msg.velocity) else \
                        np.zeros(n)
                else:
                    q, v = self._reorder(msg)
            except ValueError as exc:
                self._log_bad_command(str(exc))
                self.bridge.submit_command([], [])  # counted as rejected
                return
            stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if self._dc and stamp_ns:
                sent_ns = int(info.get("source_timestamp", 0)) if isinstance(info, dict) else 0
                ok, reason = self.bridge.submit_command(
                    q, v, stamp_s=self._servo_time_s(stamp_ns),
                    sent_s=self._servo_time_s(sent_ns or time.time_ns()))
            else:
                ok, reason = self.bridge.submit_command(q, v)
            if not ok:
                self._log_bad_command(reason)

        def _on_forward_command(self, msg: "Float64MultiArray") -> None:
            """Apply a forward_command_controller command: positions in URDF joint order."""
            n = len(self._names)
            q = np.asarray(msg.data, dtype=float)
            if q.shape != (n,) or not np.all(np.isfinite(q)):
                self._log_bad_command(
                    f"{ifn.FORWARD_COMMANDS.name}: data must be {n} finite positions in the "
                    f"joint order {list(self._names)}, got {len(msg.data)} values")
                self.bridge.submit_command([], [])  # counted as rejected
                return
            ok, reason = self.bridge.submit_command(q, np.zeros(n))
            if not ok:
                self._log_bad_command(reason)

        def _reorder(self, msg: JointState) -> tuple[np.ndarray, np.ndarray]:
            n = len(self._names)
            if len(msg.name) != len(msg.position):
                raise ValueError(f"command has {len(msg.name)} names and "
                                 f"{len(msg.position)} positions")
            if len(msg.velocity) not in (0, len(msg.name)):
                raise ValueError(f"command has {len(msg.name)} names and "
                                 f"{len(msg.velocity)} velocities")
            q = np.full(n, np.nan)
            v = np.zeros(n)
            for k, name in enumerate(msg.name):
                i = self._index.get(name)
                if i is None:
                    raise ValueError(f"command names unknown joint {name!r}")
                q[i] = msg.position[k]
                if len(msg.velocity):
                    v[i] = msg.velocity[k]
            if np.any(np.isnan(q)):
                missing = [self._names[i] for i in np.flatnonzero(np.isnan(q))]
                raise ValueError(f"command lacks joints {missing}")
            return q, v

        def _log_bad_command(self, reason: str) -> None:
            # Bounded: a stream of bad commands must not flood the log.
            self._bad_command_logged += 1
            if self._bad_command_logged <= 10:
                self.get_logger().warning(f"dropped /joint_commands message: {reason}")

        def _publish_joint_state(self) -> None:
            if self._dc:
                # Every sample the servo kept, stamped with its servo time.
                for time_s, q, v in self.bridge.drain_samples():
                    msg = JointState()
                    ns = self._origin_ns + round(time_s * 1e9)
                    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
                    msg.name = list(self._names)
                    msg.position = q.tolist()
                    msg.velocity = v.tolist()
                    self._state_pub.publish(msg)
                    if self._robot_state is not None:
                        self._robot_state.publish(msg.position, msg.header.stamp)
                return
            snapshot = self.bridge.snapshot()
            msg = JointState()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.name = list(self._names)
            msg.position = snapshot.position_rad.tolist()
            msg.velocity = snapshot.velocity_rad_s.tolist()
            self._state_pub.publish(msg)
            if self._robot_state is not None:
                self._robot_state.publish(msg.position, msg.header.stamp)

        def _publish_diagnostics(self) -> None:
            msg = diagnostics_message(self.bridge.snapshot(),
                                      self.get_clock().now().to_msg(), self.servo.stats,
                                      origin_ns=self._origin_ns,
                                      node_values=self._guard.diagnostic_values())
            self._diag_pub.publish(msg)
            # Once per thread (this timer runs at 10 Hz, the error stays).
            for what, runner in (("servo", self.servo),
                                 ("joint state publisher", self.state_publisher)):
                if runner.error is not None and what not in self._reported_runners:
                    self._reported_runners.add(what)
                    error = runner.error
                    self.get_logger().error(
                        f"{what} thread stopped: {error!r}\n" + "".join(
                            traceback.format_exception(type(error), error,
                                                       error.__traceback__)).rstrip())

        def _wait(self, predicate: "Callable[[BridgeSnapshot], bool]"
                  ) -> "tuple[bool, BridgeSnapshot]":
            deadline = time.monotonic() + SERVICE_WAIT_S
            while time.monotonic() < deadline:
                snapshot = self.bridge.snapshot()
                if predicate(snapshot):
                    return True, snapshot
                time.sleep(0.002)
            return False, self.bridge.snapshot()

        @staticmethod
        def _states(snapshot: "BridgeSnapshot") -> str:
            return ", ".join(f"{d.name}: {d.state.value}" for d in snapshot.drives)

        def _on_enable(self, request: "Trigger.Request",
                       response: "Trigger.Response") -> "Trigger.Response":
            ok, message = self.bridge.request_enable()
            if ok:
                ok, snapshot = self._wait(lambda s: s.all_operation_enabled or s.any_fault)
                ok = ok and snapshot.all_operation_enabled
                message = ("all drives Operation Enabled" if ok else
                           "drives did not reach Operation Enabled: " + self._states(snapshot))
            response.success, response.message = ok, message
            return response

        def _on_disable(self, request: "Trigger.Request",
                        response: "Trigger.Response") -> "Trigger.Response":
            from toas_planner.servo.cia402 import Cia402State

            self.bridge.request_disable()
            powered = (Cia402State.OPERATION_ENABLED, Cia402State.QUICK_STOP_ACTIVE)
            ok, snapshot = self._wait(lambda s: all(d.state not in powered for d in s.drives))
            response.success = ok
            response.message = ("drives stopped and disabled" if ok else
                                "drives did not disable: " + self._states(snapshot))
            return response

        def _on_reset_fault(self, request: "Trigger.Request",
                            response: "Trigger.Response") -> "Trigger.Response":
            from toas_planner.servo.cia402 import Cia402State

            # A drive still stopping (Fault Reaction Active) is waited for.
            self._wait(lambda s: all(d.state is not Cia402State.FAULT_REACTION_ACTIVE
                                     for d in s.drives))
            ok, message = self.bridge.request_fault_reset()
            if ok:
                ok, snapshot = self._wait(lambda s: not s.any_fault)
                message = (message + "; drives in Switch On Disabled, call enable" if ok else
                           "fault reset did not clear: " + self._states(snapshot))
            response.success, response.message = ok, message
            return response

    return cast("type[ServoBridgeNodeType]", ServoBridgeNode)


def main(args: list[str] | None = None) -> int:
    """Run the ``servo_bridge`` node until SIGINT/SIGTERM; return an exit code."""
    # Everything loaded at start-up lives for the whole run (freeze_gc): a
    # full collection must not stall the 1 kHz cycle walking it.
    return run_node("servo_bridge", lambda: _make_node_class()(),
                    stop=lambda node: node.stop_threads(), refused=(ParameterError,),
                    refused_as="invalid parameter", freeze_gc=True, args=args)


if __name__ == "__main__":
    sys.exit(main())
