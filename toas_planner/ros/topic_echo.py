"""``ros2 topic echo`` for machines without ros2cli: print a topic's messages as YAML.

Usage::

    python -m toas_planner.ros.topic_echo /joint_commands [TYPE] [--once | --count N]

As ``ros2 topic echo`` does, it finds the topic's type in the ROS graph
(waiting at most ``--spin-time`` seconds) unless the type is given, imports
the message class by name, subscribes with a QoS compatible with the
publishers it sees (reliability and durability matched, see
:func:`toas_planner.ros.bag_recorder.qos_for_publishers`) and prints every
message as YAML followed by a ``---`` line. Arrays and strings longer than
``--truncate-length`` (128) are cut with ``'...'`` unless ``--full-length``.

Exit status: 0 after ``--count`` messages (or on Ctrl-C / SIGTERM), 1 if the
type cannot be determined or ``--timeout`` passes first, 2 on bad usage.
"""

import argparse
import array
import os
import sys
import time
from collections import OrderedDict
from types import ModuleType
from typing import TYPE_CHECKING, Any

import yaml

from toas_planner.runtime.dds_env import apply_loopback_env

if TYPE_CHECKING:  # rclpy is imported after the loopback DDS environment is applied
    from rclpy.node import Node

#: Default cut-off of arrays and strings, as ``ros2 topic echo``.
DEFAULT_TRUNCATE_LENGTH = 128


class _EchoDumper(yaml.SafeDumper):
    """YAML dumper keeping message field order (OrderedDict as a plain map)."""


_EchoDumper.add_representer(
    OrderedDict, lambda dumper, data: dumper.represent_dict(data.items()))


def _is_message(value: object) -> bool:
    return hasattr(value, "get_fields_and_field_types") and hasattr(value, "SLOT_TYPES")


def _convert(value: Any, truncate_length: int | None) -> Any:
    if _is_message(value):
        return message_to_ordereddict(value, truncate_length)
    if isinstance(value, (bytes, bytearray)):
        # rclpy holds ``byte`` fields as bytes; ros2 topic echo shows them as characters.
        value = "".join(chr(c) for c in value)
    elif isinstance(value, array.array):
        value = value.tolist()
    elif hasattr(value, "tolist") and hasattr(value, "dtype"):  # numpy array or scalar
        value = value.tolist()
    if isinstance(value, str):
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + "..."
        return value
    if isinstance(value, (list, tuple)):
        items = list(value)
        truncated = truncate_length is not None and len(items) > truncate_length
        if truncated:
            items = items[:truncate_length]
        out = [_convert(item, truncate_length) for item in items]
        return out + ["..."] if truncated else out
    return value


def message_to_ordereddict(msg: Any, truncate_length: int | None = None
                           ) -> "OrderedDict[str, Any]":
    """Return a message as nested ordered dictionaries, fields in definition order.

    Parameters
    ----------
    msg : message
        An rclpy message instance.
    truncate_length : int, optional
        Cut arrays and strings longer than this (appending ``'...'``).

    Returns
    -------
    collections.OrderedDict
        Field name -> plain Python value (lists, numbers, strings, dicts).
    """
    return OrderedDict(
        (name, _convert(getattr(msg, name), truncate_length))
        for name in msg.get_fields_and_field_types())


def message_to_yaml(msg: Any, truncate_length: int | None = None,
                    flow_style: bool = False) -> str:
    """Return a message as block YAML, as ``ros2 topic echo`` prints it.

    Parameters
    ----------
    msg : message
        An rclpy message instance.
    truncate_length : int, optional
        Cut arrays and strings longer than this.
    flow_style : bool
        Use YAML flow style for nested collections.

    Returns
    -------
    str
        YAML text ending in a newline.
    """
    return yaml.dump(message_to_ordereddict(msg, truncate_length), Dumper=_EchoDumper,
                     allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style,
                     sort_keys=False)


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of the echo tool.

    Returns
    -------
    argparse.ArgumentParser
        The parser.
    """
    parser = argparse.ArgumentParser(
        prog="topic_echo", description="Print the messages of a ROS 2 topic as YAML.")
    parser.add_argument("topic_name", help="topic to echo, e.g. /joint_commands")
    parser.add_argument("message_type", nargs="?", default=None,
                        help="type, e.g. sensor_msgs/msg/JointState (default: from the graph)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--once", action="store_true", help="print one message and exit")
    group.add_argument("--count", type=int, default=None, metavar="N",
                       help="print N messages and exit")
    parser.add_argument("--spin-time", type=float, default=5.0, metavar="S",
                        help="seconds to wait for the topic to appear in the graph (5)")
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="give up (exit 1) if the messages have not arrived after S seconds")
    parser.add_argument("--truncate-length", "-l", type=int, default=DEFAULT_TRUNCATE_LENGTH,
                        help="cut arrays and strings longer than this (128)")
    parser.add_argument("--full-length", "-f", action="store_true",
                        help="do not cut arrays and strings")
    parser.add_argument("--flow-style", action="store_true",
                        help="print nested collections in YAML flow style")
    return parser


def _validate(parser: argparse.ArgumentParser, ns: argparse.Namespace) -> None:
    if ns.count is not None and ns.count < 1:
        parser.error(f"--count must be >= 1, got {ns.count}")
    if ns.spin_time < 0:
        parser.error(f"--spin-time must be >= 0, got {ns.spin_time}")
    if ns.timeout is not None and ns.timeout <= 0:
        parser.error(f"--timeout must be > 0, got {ns.timeout}")
    if ns.truncate_length < 0:
        parser.error(f"--truncate-length must be >= 0, got {ns.truncate_length}")


def _wait_for_type(rclpy: ModuleType, node: "Node", topic: str, spin_time: float) -> str | None:
    """Return the topic's type from the graph, or None after ``spin_time`` s."""
    deadline = time.monotonic() + spin_time
    while True:
        types = dict(node.get_topic_names_and_types()).get(topic)
        if types:
            return types[0] if len(types) == 1 else None
        if time.monotonic() >= deadline:
            return None
        rclpy.spin_once(node, timeout_sec=0.05)


def _echo(rclpy: ModuleType, node: "Node", ns: argparse.Namespace, wanted: int | None) -> int:
    from toas_planner.ros.bag_recorder import qos_for_publishers
    from toas_planner.bags.message_definitions import message_class

    topic = ns.topic_name
    type_name = ns.message_type
    if type_name is None:
        type_name = _wait_for_type(rclpy, node, topic, ns.spin_time)
        if type_name is None:
            types = dict(node.get_topic_names_and_types()).get(topic)
            why = (f"it has several types {types}" if types else
                   f"it did not appear within {ns.spin_time} s")
            print(f"Could not determine the type for the passed topic {topic}: {why}",
                  file=sys.stderr)
            return 1
    try:
        cls = message_class(type_name)
    except ValueError as exc:
        print(f"The message type {type_name!r} is invalid: {exc}", file=sys.stderr)
        return 1
    # Publishers may be discovered a moment after the topic's type.
    endpoints = node.get_publishers_info_by_topic(topic)
    qos = qos_for_publishers(endpoints, depth=10)
    truncate = None if ns.full_length else ns.truncate_length
    received = [0]

    def on_message(msg: Any) -> None:
        if wanted is not None and received[0] >= wanted:
            return
        sys.stdout.write(message_to_yaml(msg, truncate, ns.flow_style) + "---\n")
        sys.stdout.flush()
        received[0] += 1

    node.create_subscription(cls, topic, on_message, qos)
    deadline = None if ns.timeout is None else time.monotonic() + ns.timeout
    while wanted is None or received[0] < wanted:
        if deadline is not None and time.monotonic() >= deadline:
            print(f"timeout: {received[0]} of {wanted} messages on {topic} after "
                  f"{ns.timeout} s", file=sys.stderr)
            return 1
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def main(args: list[str] | None = None) -> int:
    """Run the echo tool.

    Parameters
    ----------
    args : list of str, optional
        Command-line arguments without the program name (default
        ``sys.argv[1:]``); ROS arguments after ``--ros-args`` go to rclpy.

    Returns
    -------
    int
        Exit status (0 done, 1 failed, 2 bad usage).
    """
    apply_loopback_env()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv[1:] if args is None else args)
    parser = build_parser()
    ns = parser.parse_args(remove_ros_args(["topic_echo", *argv])[1:])
    _validate(parser, ns)
    wanted = 1 if ns.once else ns.count

    rclpy.init(args=["topic_echo", *argv])
    node = None
    try:
        node = rclpy.create_node(f"_topic_echo_{os.getpid()}", start_parameter_services=False)
        return _echo(rclpy, node, ns, wanted)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
