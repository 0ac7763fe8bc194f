"""A client of ``/toas_planner/execute_path``: send a goal, follow it, cancel it.

Used by ``toas execute`` and ``toas demo``; the caller's node and executor
spin here, so feedback arrives while this waits.
"""

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from toas_planner import interface_names as ifn
from toas_planner.ros import interfaces as ifc
from toas_planner.ros.client_tools import spin_until
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.ros.conversions import plan_request

if TYPE_CHECKING:  # rclpy is imported after the loopback DDS environment is applied
    from rclpy.action import ActionClient
    from rclpy.executors import Executor
    from rclpy.node import Node
    from toas_planner_interfaces.action import ExecutePath

#: Names of the result's status codes.
STATUS_NAMES = {0: "SUCCEEDED", 1: "PLANNING_FAILED", 2: "ABORTED", 3: "CANCELED"}


class ExecuteError(Exception):
    """The goal could not be sent or its result not obtained; the message says why."""


@dataclass(frozen=True)
class ExecuteOutcome:
    """A finished goal: its result message, the feedback received, and the status name.

    Attributes
    ----------
    result : ExecutePath.Result or None
        The action's result; None when the goal was rejected.
    feedback : tuple of ExecutePath.Feedback
        Every feedback message received, in order.
    status : str
        A :data:`STATUS_NAMES` value, or ``"REJECTED"``.
    accepted : bool
        False when the server rejected the goal.
    """

    result: "ExecutePath.Result | None"
    feedback: "tuple[ExecutePath.Feedback, ...]"
    status: str
    accepted: bool = True


def make_goal(curve: NurbsCurve, method: str = "toas", limits: str = "",
              speed_scale: float = 0.0, v_max: float = 0.0, a_max: float = 0.0,
              j_max: float = 0.0, seed: int = 0) -> "ExecutePath.Goal":
    """Return an ``ExecutePath.Goal`` for a NURBS curve (0 = the node's configured value)."""
    goal = ifc.message_class(ifn.EXECUTE_PATH.type_name).Goal()
    plan_request(curve, method, limits, message=goal)
    goal.speed_scale = float(speed_scale)
    goal.v_max, goal.a_max, goal.j_max = float(v_max), float(a_max), float(j_max)
    goal.seed = int(seed)
    return goal


def execute_path(node: "Node", executor: "Executor", goal: "ExecutePath.Goal",
                 on_feedback: "Callable[[ExecutePath.Feedback], object] | None" = None,
                 timeout: float = 600.0, server_timeout: float = 60.0,
                 client: "ActionClient | None" = None) -> ExecuteOutcome:
    """Send ``goal`` and wait for its result; Ctrl-C (KeyboardInterrupt) cancels it.

    Parameters
    ----------
    node, executor
        The caller's rclpy node and the executor spinning it.
    goal : ExecutePath.Goal
    on_feedback : callable, optional
        ``on_feedback(feedback)`` for each feedback message, in order.
    timeout : float
        Longest wait for the result after acceptance (s).
    server_timeout : float
        Longest wait for the action server (s).
    client : ActionClient, optional
        Reused between calls (default: a new one).

    Returns
    -------
    ExecuteOutcome
        ``accepted`` False (and ``result`` None) when the server rejected
        the goal (another runs and ``preemption`` is ``reject``).

    Raises
    ------
    ExecuteError
        No server, or no result in time.
    """
    client = client or ifc.action_client(node, ifn.EXECUTE_PATH)
    if not client.wait_for_server(timeout_sec=server_timeout):
        raise ExecuteError(f"{ifn.EXECUTE_PATH.name} not available after {server_timeout:.0f} s")
    received = []

    def feedback(message: "ExecutePath.Impl.FeedbackMessage") -> None:
        received.append(message.feedback)
        if on_feedback is not None:
            on_feedback(message.feedback)

    sent = client.send_goal_async(goal, feedback_callback=feedback)
    spin_until(executor, sent.done, server_timeout, "the goal's acceptance", ExecuteError)
    handle = sent.result()
    if not handle.accepted:
        return ExecuteOutcome(result=None, feedback=tuple(received), status="REJECTED",
                              accepted=False)
    result_future = handle.get_result_async()
    canceled = False
    deadline = time.monotonic() + timeout
    while not result_future.done():
        try:
            while not result_future.done():
                if time.monotonic() > deadline:
                    raise ExecuteError(f"no result after {timeout:.0f} s")
                executor.spin_once(timeout_sec=0.05)
        except KeyboardInterrupt:
            if canceled:
                raise
            canceled = True  # a second Ctrl-C leaves at once (the node still stops)
            handle.cancel_goal_async()
    result = result_future.result().result
    return ExecuteOutcome(result=result, feedback=tuple(received),
                          status=STATUS_NAMES.get(result.status, str(result.status)))


def execute_standalone(goal: "ExecutePath.Goal",
                       on_feedback: "Callable[[ExecutePath.Feedback], object] | None" = None,
                       timeout: float = 600.0, node_name: str = "toas_execute") -> ExecuteOutcome:
    """Send ``goal`` from a node of its own (rclpy initialised here) and return its outcome.

    See :func:`execute_path`; rclpy is shut down again before returning.
    """
    from toas_planner.runtime.dds_env import apply_loopback_env

    apply_loopback_env()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    # rclpy's own SIGINT handler would shut the context down; Python's
    # KeyboardInterrupt is what cancels the goal here.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(node_name)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    try:
        return execute_path(node, executor, goal, on_feedback=on_feedback, timeout=timeout)
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
