"""Record topics into a :class:`~toas_planner.ros.bag_writer.BagWriter` from inside a node.

Two paths into the bag:

- :meth:`BagRecorder.subscribe`: a raw (still serialised) subscription whose
  callback writes every message with its receive time on the node clock,
  like ``ros2 bag record``; the QoS is chosen to match the publishers
  already visible (:func:`qos_for_publishers`).
- :meth:`BagRecorder.record`: messages the node publishes itself, written
  directly (no loop-back through DDS), stamped with the node clock when it
  is called.
"""

from toas_planner.runtime.dds_env import apply_loopback_env
from toas_planner.bags.message_definitions import message_class, normalize_type_name

apply_loopback_env()
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,  # noqa: E402
                       ReliabilityPolicy)

#: History depth of the recorder's subscriptions (absorbs executor hiccups).
RECORD_DEPTH = 100


def qos_for_publishers(endpoints, depth=RECORD_DEPTH):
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
    callback_group : rclpy.callback_groups.CallbackGroup, optional
        Group of the subscriptions (e.g. to keep them off the service's).

    Notes
    -----
    The writer is thread-safe, so subscriptions and :meth:`record` may run
    on different threads. Messages arriving after the writer was closed are
    dropped (counted in :attr:`dropped_after_close`).
    """

    def __init__(self, node, writer, topics=(), callback_group=None):
        self._node = node
        self._writer = writer
        self._callback_group = callback_group
        self._subscriptions = {}
        self.dropped_after_close = 0
        for i, pair in enumerate(topics):
            if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
                raise ValueError(f"topics[{i}] must be a (topic, type_name) pair, got {pair!r}")
            self.subscribe(pair[0], pair[1])

    #: Messages lost to a failed writer, and the first reason (see ``_write``).
    write_errors = 0
    error = ""

    def _now_ns(self):
        return int(self._node.get_clock().now().nanoseconds)

    def add_topic(self, topic, type_name, qos=None):
        """Add a topic the node publishes itself (then use :meth:`record`).

        Parameters
        ----------
        topic : str
            Fully qualified topic name.
        type_name : str
            ``pkg/msg/Type``.
        qos : rclpy.qos.QoSProfile, optional
            The profile the node's publisher offers.
        """
        self._writer.add_topic(topic, type_name, qos)

    def subscribe(self, topic, type_name, qos=None):
        """Subscribe to a topic and write every message received.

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
            The subscription (kept alive by the recorder).
        """
        if topic in self._subscriptions:
            raise ValueError(f"topic {topic!r} is already recorded")
        type_name = normalize_type_name(type_name)
        cls = message_class(type_name)
        endpoints = self._node.get_publishers_info_by_topic(topic)
        sub_qos = qos if qos is not None else qos_for_publishers(endpoints)
        offered = [e.qos_profile for e in endpoints] or [sub_qos]
        self._writer.add_topic(topic, type_name, offered)

        def on_message(data, info):
            # data is the CDR payload as received (raw subscription).
            publish_ns = int(info.get("source_timestamp", 0)) if isinstance(info, dict) else 0
            self._write(topic, data, publish_ns or None)

        sub = self._node.create_subscription(cls, topic, on_message, sub_qos, raw=True,
                                             callback_group=self._callback_group)
        self._subscriptions[topic] = sub
        return sub

    def record(self, topic, msg, publish_time_ns=None):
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

        Returns
        -------
        bool
            False if the bag was already closed (message dropped).
        """
        return self._write(topic, msg, publish_time_ns)

    def _write(self, topic, msg, publish_time_ns):
        # "closing", not "closed": while close() waits for the writer thread
        # a subscription callback may still fire, and a raise there ends the
        # node's executor (measured: it took the planner node down).
        if self._writer.closing:
            self.dropped_after_close += 1
            return False
        try:
            self._writer.write(topic, msg, self._now_ns(), publish_time_ns)
        except ValueError:
            if self._writer.closing:  # closing began between the check and the write
                self.dropped_after_close += 1
                return False
            raise
        except OSError as exc:
            # The writer thread failed (disk full, directory gone): this runs
            # in a subscription callback, where a raise is only a traceback.
            # Keep the first reason for the owner to report.
            self.write_errors += 1
            if not self.error:
                self.error = str(exc)
            return False
        return True

    def destroy(self):
        """Destroy the recorder's subscriptions (the writer stays open)."""
        for sub in self._subscriptions.values():
            self._node.destroy_subscription(sub)
        self._subscriptions.clear()


__all__ = ["BagRecorder", "qos_for_publishers", "RECORD_DEPTH"]
