"""rclpy views of :mod:`toas_planner.interface_names`: QoS profiles and message classes.

Nodes, the demo, probes and tests create every publisher, subscription and
service through these, so a name, type or QoS is written in one place.
"""

import functools
import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.client import Client
from rclpy.publisher import Publisher
from rclpy.service import Service as RclpyService
from rclpy.subscription import Subscription

from toas_planner.interface_names import Action, QosSpec, Service, Topic

if TYPE_CHECKING:  # rclpy.action is imported where it is used
    from rclpy.action import ActionClient, ActionServer

__all__ = ["qos_profile", "message_class", "publisher", "subscription", "service", "client",
           "action_server", "action_client"]


def qos_profile(spec: QosSpec | Topic, depth: int | None = None) -> QoSProfile:
    """Return the rclpy profile of a :class:`QosSpec` (or a Topic's), optionally deeper.

    Parameters
    ----------
    spec : QosSpec or Topic
    depth : int, optional
        A subscriber's own history depth (same policies, so it still matches).
    """
    if isinstance(spec, Topic):
        spec = spec.qos
    if not isinstance(spec, QosSpec):
        raise ValueError(f"spec must be a QosSpec or Topic, got {type(spec).__name__}")
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=int(spec.depth if depth is None else depth),
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local
        else DurabilityPolicy.VOLATILE)


@functools.lru_cache(maxsize=None)
def message_class(type_name: str) -> Any:
    """Return the Python class of ``pkg/msg/Name``, ``pkg/srv/Name`` or ``pkg/action/Name``."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _resolve(node: Node, name: str) -> str:
    # Declarations are the names in the root namespace; the owning node creates its own
    # as private names (~/x), so a node started in a namespace keeps them under it.
    own = f"/{node.get_name()}/"
    return "~/" + name[len(own):] if name.startswith(own) else name


def publisher(node: Node, topic: Topic, depth: int | None = None,
              **kwargs: Any) -> Publisher:
    """Create ``node``'s publisher of ``topic`` with its declared type and QoS.

    ``depth``: the writer's own history depth (same policies, so it still
    matches). A reliable writer can resend only what its history still
    holds, so one that publishes in bursts keeps a burst.
    """
    return node.create_publisher(message_class(topic.type_name), _resolve(node, topic.name),
                                 qos_profile(topic, depth), **kwargs)


def subscription(node: Node, topic: Topic,
                 callback: Callable[[Any], None] | Callable[[Any, dict[str, int]], None],
                 depth: int | None = None, **kwargs: Any) -> Subscription:
    """Create a subscription to ``topic`` (declared QoS; optionally a deeper queue).

    ``callback(msg)`` or ``callback(msg, info)``: rclpy passes the message info
    (``source_timestamp``, ``received_timestamp``, ns) to a two-argument callback.
    """
    # rclpy's annotation names only the one-argument form it also accepts.
    return node.create_subscription(message_class(topic.type_name), _resolve(node, topic.name),
                                    cast(Callable[[Any], None], callback),
                                    qos_profile(topic, depth), **kwargs)


def service(node: Node, declared: Service, callback: Callable[[Any, Any], Any],
            **kwargs: Any) -> RclpyService:
    """Create ``node``'s server of ``declared``."""
    return node.create_service(message_class(declared.type_name),
                               _resolve(node, declared.name), callback, **kwargs)


def client(node: Node, declared: Service, **kwargs: Any) -> Client:
    """Create a client of ``declared``."""
    return node.create_client(message_class(declared.type_name), declared.name, **kwargs)


def action_server(node: Node, declared: Action, execute_callback: Callable[[Any], Any],
                  **kwargs: Any) -> "ActionServer":
    """Create ``node``'s server of ``declared`` (``rclpy.action.ActionServer`` keywords)."""
    from rclpy.action import ActionServer

    return ActionServer(node, message_class(declared.type_name), _resolve(node, declared.name),
                        execute_callback, **kwargs)


def action_client(node: Node, declared: Action, **kwargs: Any) -> "ActionClient":
    """Create a client of ``declared``."""
    from rclpy.action import ActionClient

    return ActionClient(node, message_class(declared.type_name), declared.name, **kwargs)
