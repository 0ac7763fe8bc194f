"""Record topics into a :class:`~toas_planner.ros.bag_writer.BagWriter` from inside a node.

Two paths into the bag:

- :meth:`BagRecorder.subscribe`: a raw (still serialised) subscription that
  no executor runs (:mod:`toas_planner.ros.polled`); :meth:`BagRecorder.poll`
  writes every message waiting with its receive time (the middleware's
  reception stamp, system clock), like ``ros2 bag record``; the QoS is
  chosen to match the publishers already visible (:func:`qos_for_publishers`).
  The planner node runs this in a process of its own
  (:mod:`toas_planner.ros.recorder_process`), away from its streaming thread.
- :meth:`BagRecorder.record`: messages the node publishes itself, written
  directly (no loop-back through DDS), stamped with the node clock when it
  is called.
"""

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from toas_planner.runtime.dds_env import apply_loopback_env
from toas_planner.bags.message_definitions import message_class, normalize_type_name

apply_loopback_env()
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,  # noqa: E402
                       ReliabilityPolicy)

from rclpy.node import Node  # noqa: E402
from rclpy.subscription import Subscription  # noqa: E402
from rclpy.topic_endpoint_info import TopicEndpointInfo  # noqa: E402

from toas_planner.ros.polled import polled_subscription, take  # noqa: E402

if TYPE_CHECKING:
    from toas_planner.ros.bag_writer import BagWriter, QosArgument

#: History depth of the recorder's subscriptions: what waits between two
#: polls (1 s of the 200 Hz topics, for a poller delayed by a loaded host).
RECORD_DEPTH = 200


def qos_for_publishers(endpoints: Sequence[TopicEndpointInfo],
                       depth: int = RECORD_DEPTH) -> QoSProfile:
    """Return a subscription QoS compatible with every given publisher.

    The same rule as ``ros2 bag record`` and ``ros2 topic echo``: reliable
    only if all publishers are reliable, transient_local only if all are
    transient_local; with no publisher known, reliable and volatile (which
    matches every reliable publisher, the kind this project uses).

    Parameters
    ----------
    endpoints : sequence of rclpy.topic_endpoint_info.TopicEndpointInfo
        From ``node.get_publishers_info_by_topic(topic)``.
    depth : int
        Keep-last history depth.

    Returns
    -------
    rclpy.qos.QoSProfile
        The subscription profile.
    """
    profiles = [e.qos_profile for e in endpoints]
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class BagRecorder:
    """Feed a node's topics into a bag.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that owns the subscriptions and whose clock stamps messages.
    writer : toas_planner.ros.bag_writer.BagWriter
        The open bag.
    topics : sequence of (str, str), optional
        ``(topic, type_name)`` pairs to subscribe to at once.

    Notes
    -----
    The writer is thread-safe, so :meth:`poll` and :meth:`record` may run
    on different threads. Messages arriving after the writer was closed are
    dropped (counted in :attr:`dropped_after_close`).
    """

    def __init__(self, node: Node, writer: "BagWriter",
                 topics: Sequence[tuple[str, str]] = ()) -> None:
        self._node = node
        self._writer = writer
        self._subscriptions: dict[str, Subscription] = {}
        self.dropped_after_close = 0
        for i, pair in enumerate(topics):
            if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
                raise ValueError(f"topics[{i}] must be a (topic, type_name) pair, got {pair!r}")
            self.subscribe(pair[0], pair[1])

    #: Messages lost to a failed writer, and the first reason (see ``_write``).
    write_errors = 0
    error = ""

    def _now_ns(self) -> int:
        return int(self._node.get_clock().now().nanoseconds)

    def add_topic(self, topic: str, type_name: str, qos: "QosArgument" = None) -> None:
        """Add a topic the node publishes itself (then use :meth:`record`).

        Parameters
        ----------
        topic : str
            Fully qualified topic name.
        type_name : str
            ``pkg/msg/Type``.
        qos : rclpy.qos.QoSProfile or sequence of them, optional
            The profile(s) the node's publisher offers (or their dicts, see
            :meth:`BagWriter.add_topic`).
        """
        self._writer.add_topic(topic, type_name, qos)

    def subscribe(self, topic: str, type_name: str,
                  qos: QoSProfile | None = None) -> Subscription:
        """Subscribe to a topic; :meth:`poll` writes every message received.

        Parameters
        ----------
        topic : str
            Fully qualified topic name.
        type_name : str
            ``pkg/msg/Type``.
        qos : rclpy.qos.QoSProfile, optional
            Subscription profile; by default :func:`qos_for_publishers` of
            the publishers visible now.

        Returns
        -------
        rclpy.subscription.Subscription
            The (polled) subscription, kept alive by the recorder.
        """
        if topic in self._subscriptions:
            raise ValueError(f"topic {topic!r} is already recorded")
        type_name = normalize_type_name(type_name)
        cls = message_class(type_name)
        endpoints = self._node.get_publishers_info_by_topic(topic)
        sub_qos = qos if qos is not None else qos_for_publishers(endpoints)
        offered = [e.qos_profile for e in endpoints] or [sub_qos]
        self._writer.add_topic(topic, type_name, offered)

        sub = polled_subscription(self._node, cls, topic, sub_qos, raw=True)
        self._subscriptions[topic] = sub
        return sub

    def poll(self) -> int:
        """Write every message waiting on the subscriptions; return how many were written.

        Each is written as received (CDR), log time its reception stamp,
        publish time its source stamp (the node clock's now if missing).
        """
        written = 0
        for topic, sub in list(self._subscriptions.items()):
            for data, info in take(sub):
                publish_ns = int(info.get("source_timestamp") or 0) or None
                received_ns = int(info.get("received_timestamp") or 0) or None
                written += self._write(topic, data, publish_ns, received_ns)
        return written

    def record(self, topic: str, msg: Any, publish_time_ns: int | None = None,
               log_time_ns: int | None = None) -> bool:
        """Write a message the node publishes itself.

        Parameters
        ----------
        topic : str
            A topic added with :meth:`add_topic`.
        msg : message
            The message (an instance of the topic's type).
        publish_time_ns : int, optional
            When it was (or is scheduled to be) published, ns on the node
            clock; the record time when None.
        log_time_ns : int, optional
            The bag's time of the message (ns); the node clock's now when None.

        Returns
        -------
        bool
            False if the bag was already closed (message dropped).
        """
        return self._write(topic, msg, publish_time_ns, log_time_ns)

    def _write(self, topic: str, msg: Any, publish_time_ns: int | None,
               log_time_ns: int | None = None) -> bool:
        # "closing", not "closed": while close() waits for the writer thread
        # a record from another thread may still come, and a raise there
        # ended the node's executor when the recorder ran on it.
        if self._writer.closing:
            self.dropped_after_close += 1
            return False
        try:
            self._writer.write(topic, msg, self._now_ns() if log_time_ns is None else log_time_ns,
                               publish_time_ns)
        except ValueError:
            if self._writer.closing:  # closing began between the check and the write
                self.dropped_after_close += 1
                return False
            raise
        except OSError as exc:
            # The writer thread failed (disk full, directory gone): the poll
            # goes on (a raise would end the recorder's loop); keep the first
            # reason for the owner to report.
            self.write_errors += 1
            if not self.error:
                self.error = str(exc)
            return False
        return True

    def destroy(self) -> None:
        """Destroy the recorder's subscriptions (the writer stays open)."""
        for sub in self._subscriptions.values():
            self._node.destroy_subscription(sub)
        self._subscriptions.clear()


__all__ = ["BagRecorder", "qos_for_publishers", "RECORD_DEPTH"]
