"""Subscriptions no executor waits on: the thread that needs the messages takes them.

Why: an rclpy executor pays about a millisecond of Python per wake-up
(rebuilding its wait set over every entity of the node, handing the
callback to a thread), all of it holding the interpreter lock. For the
200 Hz ``/joint_states`` that cost 55-68 % of a CPU in the planner node
while it was idle, and while it streamed it was the interpreter lock the
200 Hz streaming thread had to wait for. A polled subscription is left in
the middleware's queue (its history depth bounds what waits there) until
:func:`take` drains it, a few microseconds per message on a thread that is
awake anyway.
"""

from typing import Any

from toas_planner.runtime.dds_env import apply_loopback_env

apply_loopback_env()
from rclpy.callback_groups import CallbackGroup  # noqa: E402
from rclpy.exceptions import InvalidHandle  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rclpy.subscription import Subscription  # noqa: E402

#: Most messages one :func:`take` returns (a bound on the time it holds the lock).
TAKE_LIMIT = 1000


class PolledGroup(CallbackGroup):
    """A callback group no executor runs (its entities never enter a wait set)."""

    def can_execute(self, entity: object) -> bool:
        """Return False: nothing in this group is executed by an executor."""
        return False

    def beginning_execution(self, entity: object) -> bool:
        """Return False: nothing in this group is executed by an executor."""
        return False

    def ending_execution(self, entity: object) -> None:
        """Do nothing (never called: nothing begins)."""


def _never_called(*_args: object) -> None:
    raise AssertionError("a polled subscription's callback is never called")


def polled_subscription(node: Node, msg_type: type, topic: str, qos: QoSProfile,
                        raw: bool = False) -> Subscription:
    """Create a subscription that only :func:`take` reads.

    Parameters
    ----------
    node : rclpy.node.Node
        Owner of the subscription.
    msg_type : type
        The message class.
    topic : str
        Topic name.
    qos : rclpy.qos.QoSProfile
        Its profile; the history depth is how many messages wait between two takes.
    raw : bool
        True: :func:`take` returns the CDR bytes (no deserialisation).

    Returns
    -------
    rclpy.subscription.Subscription
        The subscription.
    """
    return node.create_subscription(msg_type, topic, _never_called, qos,
                                    callback_group=PolledGroup(), raw=raw)


def take(subscription: Subscription, limit: int = TAKE_LIMIT) -> list[tuple[Any, dict[str, int]]]:
    """Return the messages waiting on a polled subscription, oldest first.

    Parameters
    ----------
    subscription : rclpy.subscription.Subscription
        From :func:`polled_subscription`.
    limit : int
        At most this many.

    Returns
    -------
    list of (message or bytes, dict)
        Message (bytes for a raw subscription) and its info
        (``source_timestamp``, ``received_timestamp``, ns); empty when none
        waits or the subscription was destroyed.
    """
    out = []
    try:
        with subscription.handle:
            handle, msg_type, raw = subscription.handle, subscription.msg_type, subscription.raw
            for _ in range(limit):
                got = handle.take_message(msg_type, raw)
                if got is None:
                    break
                out.append(got)
    except InvalidHandle:  # destroyed (node shutting down, bag closed)
        pass
    return out


__all__ = ["PolledGroup", "polled_subscription", "take", "TAKE_LIMIT"]
