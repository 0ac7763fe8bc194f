"""Arrays of one recorded execution, read from its bag without ROS.

:func:`load_execution` reads the planner node's bag (see
:mod:`toas_planner.ros.planner_node`) through
:class:`toas_planner.bags.reader.BagReader` and returns an
:class:`ExecutionData` whose fields are None where the bag lacks the topic,
so a report can draw what the bag supports and say what it cannot.

Times: ``*_stamp_ns`` fields are absolute header stamps of the node clock
(integer ns since the epoch; float seconds since the epoch would round to
0.24 us); ``planned_t`` and ``speed_t`` are times from the start of the
trajectory (s).
"""

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from toas_planner import interface_names as ifn
from toas_planner.arrays import readonly as _frozen
from toas_planner.bags.reader import BagReader
from toas_planner.path.nurbs import NurbsCurve


def _suffix(topic: ifn.Topic) -> str:
    return topic.name.rsplit("/", 1)[1]


#: Topic name suffixes (after the planner node's name) of the plan's review topics.
PLANNED_TRAJECTORY = _suffix(ifn.PLANNED_TRAJECTORY)
PATH = _suffix(ifn.PATH)
VELOCITY_LIMIT = _suffix(ifn.VELOCITY_LIMIT)
PLANNED_SPEED = _suffix(ifn.PLANNED_SPEED)
SEGMENT_BOUNDARIES = _suffix(ifn.SEGMENT_BOUNDARIES)
#: Absolute topics of an execution.
JOINT_COMMANDS = ifn.JOINT_COMMANDS.name
JOINT_STATES = ifn.JOINT_STATES.name
DIAGNOSTICS = ifn.DIAGNOSTICS.name

#: Type of each review topic (``pkg/msg/Type``), to find it under any node name.
_PLAN_TOPIC_TYPES = {_suffix(topic): topic.type_name for topic in ifn.PLAN_TOPICS}
#: DiagnosticStatus name of the planner node's command streamer.
STREAMER_STATUS = "toas_planner: command streamer"
#: Prefix of the servo bridge's per-drive DiagnosticStatus names.
DRIVE_STATUS_PREFIX = "servo_bridge: "


def _stamp_s(stamp: Any) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def series_from_decoded(msg: Any) -> dict[str, np.ndarray]:
    """Return ``{label: array}`` of a decoded Float64MultiArray series.

    Parameters
    ----------
    msg : object
        A decoded ``std_msgs/Float64MultiArray`` laid out as
        :func:`toas_planner.ros.conversions.series_msg` writes it:
        ``layout.dim[0].label`` the row labels joined by ``,``,
        ``layout.dim[1].size`` the samples per row.

    Returns
    -------
    dict
        Label -> (samples,) read-only float array.

    Raises
    ------
    ValueError
        If the data do not hold ``rows * samples`` values.
    """
    dims = list(msg.layout.dim)
    labels = dims[0].label.split(",") if dims and dims[0].label else []
    n = int(dims[1].size) if len(dims) > 1 else 0
    data = np.asarray(msg.data, dtype=float)
    if data.size != len(labels) * n:
        raise ValueError(f"series {labels}: {data.size} values for {len(labels)} rows of {n}")
    return {label: _frozen(data[i * n:(i + 1) * n]) for i, label in enumerate(labels)}


@dataclass(frozen=True)
class ExecutionData:
    """What one execution's bag holds, as arrays (None where a topic is missing).

    Attributes
    ----------
    bag_path : str
        The bag directory (or ``.mcap`` file) read.
    message_counts : dict
        Topic name -> number of messages in the bag.
    joint_names : tuple of str
        Joint order of every (., n) array: the planned trajectory's, else
        the first joint state's.
    planned_t : numpy.ndarray or None
        (N,) time from start of each planned point (s).
    planned_q, planned_qd, planned_qdd : numpy.ndarray or None
        (N, n) planned positions (rad), velocities (rad/s), accelerations (rad/s^2).
    speed_t, speed_s, speed_sd, speed_sdd : numpy.ndarray or None
        (K,) planned tool motion: time (s), arc length (m), speed (m/s),
        path acceleration (m/s^2).
    vlc_s, vlc_v : numpy.ndarray or None
        (L,) velocity-limit curve: arc length (m), speed limit (m/s).
    segment_boundaries_s : numpy.ndarray or None
        (M+1,) segment boundaries (m).
    path_points : numpy.ndarray or None
        (P, 3) tool positions of the path display (m, base frame).
    command_stamp_ns : numpy.ndarray or None
        (C,) int64 header stamps of the sent commands (ns, node clock).
    state_stamp_ns : numpy.ndarray or None
        (M,) int64 header stamps of the joint states (ns, node clock).
    state_q, state_qd : numpy.ndarray or None
        (M, n) measured positions (rad) and velocities (rad/s), in ``joint_names`` order.
    state_log_delay_s : numpy.ndarray or None
        (M,) bag log time minus header stamp of each joint state (s).
    streamer : dict or None
        Key/values of the last command-streamer diagnostic status.
    drive_commands_received : int or None
        Most ``commands_received`` any drive reported in ``/diagnostics``
        (the servo bridge counts per process, so this is the last execution's
        count only for a freshly started bridge).
    drive_commands_received_start : int or None
        The same count in the first diagnostics of the bag; the difference
        is what this execution delivered.
    drive_streams : dict
        ``stream_start_ns`` -> ``(applied, late)``: the last counts the
        servo bridge (``dc`` clock) reported for each command stream it saw,
        keyed by the stamp of the stream's first command. Empty for bags of
        a ``wall`` bridge.
    drive_servo_time_ns : int or None
        Servo time (ROS time, ns) the bridge had reached at its last
        diagnostics in the bag: commands stamped later were not yet due.
    """

    bag_path: str
    message_counts: dict[str, int] = field(default_factory=dict)
    joint_names: tuple[str, ...] = ()
    planned_t: Optional[np.ndarray] = None
    planned_q: Optional[np.ndarray] = None
    planned_qd: Optional[np.ndarray] = None
    planned_qdd: Optional[np.ndarray] = None
    speed_t: Optional[np.ndarray] = None
    speed_s: Optional[np.ndarray] = None
    speed_sd: Optional[np.ndarray] = None
    speed_sdd: Optional[np.ndarray] = None
    vlc_s: Optional[np.ndarray] = None
    vlc_v: Optional[np.ndarray] = None
    segment_boundaries_s: Optional[np.ndarray] = None
    path_points: Optional[np.ndarray] = None
    command_stamp_ns: Optional[np.ndarray] = None
    state_stamp_ns: Optional[np.ndarray] = None
    state_q: Optional[np.ndarray] = None
    state_qd: Optional[np.ndarray] = None
    state_log_delay_s: Optional[np.ndarray] = None
    streamer: Optional[dict[str, str]] = None
    drive_commands_received: Optional[int] = None
    drive_commands_received_start: Optional[int] = None
    drive_streams: dict[int, tuple[int, int]] = field(default_factory=dict)
    drive_servo_time_ns: Optional[int] = None

    @property
    def has_plan(self) -> bool:
        """bool: the planned joint trajectory is present."""
        return self.planned_t is not None and self.planned_t.size > 0

    @property
    def has_states(self) -> bool:
        """bool: measured joint states are present."""
        return self.state_stamp_ns is not None and self.state_stamp_ns.size > 0

    @property
    def has_commands(self) -> bool:
        """bool: sent commands are present."""
        return self.command_stamp_ns is not None and self.command_stamp_ns.size > 0

    @property
    def has_speed(self) -> bool:
        """bool: the planned tool speed is present."""
        return self.speed_s is not None and self.speed_s.size > 0

    @property
    def plan(self) -> "PlannedJoints | None":
        """The planned joint trajectory, None unless :attr:`has_plan`."""
        t, q, qd, qdd = self.planned_t, self.planned_q, self.planned_qd, self.planned_qdd
        if not self.has_plan or t is None or q is None or qd is None or qdd is None:
            return None
        return PlannedJoints(t, q, qd, qdd)

    @property
    def states(self) -> "MeasuredJoints | None":
        """The measured joint states, None unless :attr:`has_states`."""
        stamps, q, qd, delay = (self.state_stamp_ns, self.state_q, self.state_qd,
                                self.state_log_delay_s)
        if not self.has_states or stamps is None or q is None or qd is None or delay is None:
            return None
        return MeasuredJoints(stamps, q, qd, delay)


@dataclass(frozen=True)
class PlannedJoints:
    """The planned joint trajectory of an :class:`ExecutionData` (its ``planned_*``).

    Attributes
    ----------
    t : numpy.ndarray
        (N,) time from the trajectory's start (s).
    q, qd, qdd : numpy.ndarray
        (N, n) positions (rad), velocities (rad/s), accelerations (rad/s^2).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True)
class MeasuredJoints:
    """The measured joint states of an :class:`ExecutionData` (its ``state_*``).

    Attributes
    ----------
    stamp_ns : numpy.ndarray
        (M,) int64 header stamps (ns since the epoch).
    q, qd : numpy.ndarray
        (M, n) positions (rad), velocities (rad/s).
    log_delay_s : numpy.ndarray
        (M,) record time minus stamp (s).
    """

    stamp_ns: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    log_delay_s: np.ndarray


def _find_plan_topics(reader: BagReader) -> dict[str, str]:
    """Return {suffix: topic name} of the review topics present (any node name)."""
    found = {}
    for topic in reader.topics:
        for suffix, type_name in _PLAN_TOPIC_TYPES.items():
            if topic.name.endswith("/" + suffix) and topic.type_name == type_name \
                    and topic.message_count > 0 and suffix not in found:
                found[suffix] = topic.name
    return found


def _last_message(reader: BagReader, topic: str) -> Any:
    last = None
    for item in reader.messages(topic):
        last = item.message
    return last


def _joint_states(reader: BagReader, topic: str, joint_names: Sequence[str]
                  ) -> tuple[Sequence[str], tuple[np.ndarray, ...] | None]:
    stamps, positions, velocities, delays = [], [], [], []
    order = None
    names = joint_names
    for item in reader.messages(topic):
        msg = item.message
        if order is None:
            msg_names = list(msg.name)
            names = tuple(joint_names) or tuple(msg_names)
            missing = [n for n in names if n not in msg_names]
            if missing:
                raise ValueError(f"{topic}: joints {missing} missing from the joint states")
            order = [msg_names.index(n) for n in names]
        position = np.asarray(msg.position, dtype=float)
        velocity = np.asarray(msg.velocity, dtype=float)
        if position.size <= max(order):
            continue  # a malformed state: skip rather than misalign the joints
        stamp = _stamp_ns(msg.header.stamp)
        stamps.append(stamp)
        positions.append(position[order])
        velocities.append(velocity[order] if velocity.size > max(order)
                          else np.full(len(order), np.nan))
        delays.append((item.log_time_ns - stamp) * 1e-9)
    if not stamps:
        return names, None
    return names, (_frozen(stamps, np.int64), _frozen(positions), _frozen(velocities),
                   _frozen(delays))


def _diagnostics(reader: BagReader, topic: str) -> tuple[
        dict[str, str] | None, int | None, int | None, dict[int, tuple[int, int]], int | None]:
    streamer = None
    first_received = last_received = None
    streams = {}
    servo_time = None
    for item in reader.messages(topic):
        received = []
        for status in item.message.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name == STREAMER_STATUS:
                streamer = values
            if status.name.startswith(DRIVE_STATUS_PREFIX) and "stream_start_ns" in values:
                try:
                    start = int(values["stream_start_ns"])
                    counts = (int(values["stream_commands_applied"]),
                              int(values["stream_commands_late"]))
                except (KeyError, ValueError):
                    start = 0
                if start:
                    streams[start] = counts
                try:
                    servo_time = int(values["servo_time_ns"])
                except (KeyError, ValueError):
                    pass
            elif status.name.startswith(DRIVE_STATUS_PREFIX) and "commands_received" in values:
                try:
                    received.append(int(values["commands_received"]))
                except ValueError:
                    pass
        if received:
            last_received = max(received)
            if first_received is None:
                first_received = last_received
    return streamer, first_received, last_received, streams, servo_time


def command_counts(data: ExecutionData) -> dict[str, Any]:
    """Sent, received, late and lost commands of one execution, from its bag.

    The one count that ``toas demo`` and ``toas report`` both print.
    *Received* means applied by the drives in the servo cycle the command
    was due (``dc`` clock); *late* commands reached the bridge too late for
    their cycle (missed frames); *pending* ones were not yet due when the
    bridge's last diagnostics in the bag were taken (the bag closed first);
    *lost* are the rest: sent, never applied nor late. The bridge's
    counts are those of the stream whose first command is the bag's first
    command, so earlier executions of the same bridge do not count.

    Parameters
    ----------
    data : ExecutionData

    Returns
    -------
    dict
        ``commands_sent`` (the commands in the bag, else the streamer's
        last count) and, when the bag has the bridge's counts of this stream,
        ``commands_received``, ``commands_late``, ``commands_pending``,
        ``commands_lost``; with a
        ``wall`` bridge, ``commands_received`` and ``commands_lost`` from the
        change of its total over the bag (late ones are not told apart).
    """
    counts: dict[str, int] = {}
    streamer = data.streamer or {}
    stamps = data.command_stamp_ns if data.has_commands else None
    if stamps is not None:
        # The planner writes every command it sent into the bag when the run
        # ends; its last status in the bag may be from mid-stream.
        counts["commands_sent"] = int(stamps.size)
    else:
        try:
            counts["commands_sent"] = int(float(streamer["sent"]))
        except (KeyError, ValueError):
            pass
    first = int(stamps[0]) if stamps is not None else None
    if stamps is not None and first in data.drive_streams:
        applied, late = data.drive_streams[first]
        counts["commands_received"] = applied
        counts["commands_late"] = late
        if data.drive_servo_time_ns is not None:
            counts["commands_pending"] = int(np.count_nonzero(
                stamps >= data.drive_servo_time_ns))
    elif data.drive_commands_received is not None:
        counts["commands_received"] = (data.drive_commands_received
                                       - (data.drive_commands_received_start or 0))
    if "commands_sent" in counts and "commands_received" in counts:
        counts["commands_lost"] = (counts["commands_sent"] - counts["commands_received"]
                                   - counts.get("commands_late", 0)
                                   - counts.get("commands_pending", 0))
    return counts


def load_execution(bag: str | os.PathLike[str]) -> ExecutionData:
    """Read the arrays of one execution from a bag.

    Parameters
    ----------
    bag : str or os.PathLike
        A bag directory (``metadata.yaml`` + one ``.mcap``) or an ``.mcap`` file.

    Returns
    -------
    ExecutionData
        Fields of missing topics are None.

    Raises
    ------
    ValueError
        If ``bag`` does not exist or is not a readable bag (one line).
    """
    path = Path(bag)
    if not path.exists():
        raise ValueError(f"bag {str(path)!r} does not exist")
    try:
        reader = BagReader(path)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the same user error
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(f"{str(path)!r} is not a readable bag: {reason}") from None
    counts = reader.message_counts()
    plan_topics = _find_plan_topics(reader)
    fields: dict[str, Any] = {"bag_path": str(path), "message_counts": dict(counts)}

    joint_names: Sequence[str] = ()
    if PLANNED_TRAJECTORY in plan_topics:
        msg = _last_message(reader, plan_topics[PLANNED_TRAJECTORY])
        joint_names = tuple(msg.joint_names)
        points = list(msg.points)
        if points:
            fields.update(
                planned_t=_frozen([_stamp_s(p.time_from_start) for p in points]),
                planned_q=_frozen([p.positions for p in points]),
                planned_qd=_frozen([p.velocities for p in points]),
                planned_qdd=_frozen([p.accelerations for p in points]))
    if PLANNED_SPEED in plan_topics:
        series = series_from_decoded(_last_message(reader, plan_topics[PLANNED_SPEED]))
        if {"t_s", "s_m", "sd_m_s"} <= set(series):
            fields.update(speed_t=series["t_s"], speed_s=series["s_m"],
                          speed_sd=series["sd_m_s"], speed_sdd=series.get("sdd_m_s2"))
    if VELOCITY_LIMIT in plan_topics:
        series = series_from_decoded(_last_message(reader, plan_topics[VELOCITY_LIMIT]))
        if {"s_m", "v_lim_m_s"} <= set(series):
            fields.update(vlc_s=series["s_m"], vlc_v=series["v_lim_m_s"])
    if SEGMENT_BOUNDARIES in plan_topics:
        series = series_from_decoded(_last_message(reader, plan_topics[SEGMENT_BOUNDARIES]))
        if "s_m" in series:
            fields["segment_boundaries_s"] = series["s_m"]
    if PATH in plan_topics:
        msg = _last_message(reader, plan_topics[PATH])
        points = [(p.pose.position.x, p.pose.position.y, p.pose.position.z)
                  for p in msg.poses]
        if points:
            fields["path_points"] = _frozen(points)
    if counts.get(JOINT_COMMANDS, 0):
        stamps = [_stamp_ns(item.message.header.stamp)
                  for item in reader.messages(JOINT_COMMANDS)]
        fields["command_stamp_ns"] = _frozen(stamps, np.int64)
    if counts.get(JOINT_STATES, 0):
        joint_names, states = _joint_states(reader, JOINT_STATES, joint_names)
        if states is not None:
            (fields["state_stamp_ns"], fields["state_q"], fields["state_qd"],
             fields["state_log_delay_s"]) = states
    if counts.get(DIAGNOSTICS, 0):
        (fields["streamer"], fields["drive_commands_received_start"],
         fields["drive_commands_received"], fields["drive_streams"],
         fields["drive_servo_time_ns"]) = _diagnostics(reader, DIAGNOSTICS)
    return ExecutionData(joint_names=tuple(joint_names), **fields)


__all__ = ["ExecutionData", "MeasuredJoints", "PlannedJoints", "command_counts",
           "load_execution", "series_from_decoded", "tracking_from_bag"]


def tracking_from_bag(bag_dir: str | Path, first_command: int, t_plan: np.ndarray,
                      q_plan: np.ndarray, curve: NurbsCurve) -> dict[str, Any]:
    """Measure an execution's tracking error in its bag (what ``toas demo`` prints).

    Parameters
    ----------
    bag_dir : str or pathlib.Path
        A closed execution bag.
    first_command : int
        Index of the command that is the trajectory's first point (earlier
        ones are the approach move).
    t_plan : numpy.ndarray
        (N,) planned sample times (s).
    q_plan : numpy.ndarray
        (N, 9) planned joint positions (rad).
    curve : NurbsCurve
        The path (m).

    Returns
    -------
    dict
        The bag's command counts (:func:`command_counts`: the same figures as
        ``toas report``), ``commands_in_bag`` and ``tracking_*`` figures (these
        need commands and joint states in the bag).
    """
    from toas_planner.kinematics.robot import RobotModel
    from toas_planner.kinematics.tracking_error import tracking_error

    data = load_execution(bag_dir)
    # Received = applied by the drives in the cycle each command was due.
    counts = dict(command_counts(data))
    if data.command_stamp_ns is None or data.state_stamp_ns is None or data.state_q is None:
        return counts
    t_meas = (data.state_stamp_ns - data.command_stamp_ns[first_command]) * 1e-9
    u_min, u_max = curve.domain
    error = tracking_error(RobotModel.from_urdf(), t_meas, data.state_q, t_plan, q_plan,
                           curve.evaluate(np.linspace(u_min, u_max, 20001)))
    return {**counts, "commands_in_bag": int(data.command_stamp_ns.size),
            **{f"tracking_{k}": v for k, v in error.summary().items()}}
