"""Helpers for tests that talk to nodes: processes, spinning, service calls.

The fixtures that use them live in ``conftest.py``; tests import the helper
functions from here (``from ros_testing import call_service``).
"""

import time
from pathlib import Path

import pytest
from toas_planner.processes import ManagedProcess

REPO_ROOT = Path(__file__).resolve().parent.parent

#: Seconds a node gets to exit after SIGINT before SIGTERM, then SIGKILL.
STOP_TIMEOUT_S = 5.0


class NodeProcess(ManagedProcess):
    """A node under test as a separate process (see :class:`ManagedProcess`).

    Parameters
    ----------
    argv : list of str
        The command line.
    env : dict
        Its environment.
    log_path : pathlib.Path
        File receiving its stdout and stderr.
    name : str
        Name used in messages.
    """

    def __init__(self, argv, env, log_path, name):
        super().__init__(name, argv, env, log_path, cwd=REPO_ROOT)

    def stop(self, timeout=STOP_TIMEOUT_S):
        """Stop the process: SIGINT, then SIGTERM, then SIGKILL; return its code."""
        return super().stop(timeout)


def wait_until(predicate, timeout, interval=0.05):
    """Poll ``predicate`` until it returns true or ``timeout`` seconds pass."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(interval)


def spin_until(node, predicate, timeout):
    """Spin ``node`` until ``predicate()`` is true; return whether it became true."""
    import rclpy

    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= deadline:
                return False
            executor.spin_once(timeout_sec=0.05)
        return True
    finally:
        executor.remove_node(node)


def call_service(node, client, request, timeout=30.0):
    """Call a service and return its response; fail the test on a time-out."""
    if not client.wait_for_service(timeout_sec=timeout):
        pytest.fail(f"service {client.srv_name} not available after {timeout:.0f} s",
                    pytrace=False)
    future = client.call_async(request)
    if not spin_until(node, future.done, timeout):
        pytest.fail(f"service {client.srv_name} did not answer within {timeout:.0f} s",
                    pytrace=False)
    return future.result()


def read_bag_with_rosbags(bag_dir):
    """Read a bag with rosbags, the independent reader, types taken only from the bag.

    Returns
    -------
    connections : dict
        topic -> (msgtype, msgcount).
    rows : list of tuple
        (topic, msgtype, log_time_ns, message) in log-time order.
    meta : types.SimpleNamespace
        ``message_count``, ``start_time``, ``end_time`` of the bag.
    """
    import types

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    with Reader(bag_dir) as reader:
        for conn in reader.connections:
            assert conn.msgdef.data, f"{conn.topic}: no schema in the bag"
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        connections = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        rows = [(conn.topic, conn.msgtype, t, store.deserialize_cdr(raw, conn.msgtype))
                for conn, t, raw in reader.messages()]
        meta = types.SimpleNamespace(message_count=reader.message_count,
                                     start_time=reader.start_time, end_time=reader.end_time)
    return connections, rows, meta
