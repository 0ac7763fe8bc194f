"""A client of ``/toas_planner/execute_path``: send a goal, follow it, cancel it.

Used by ``toas execute`` and ``toas demo``; the caller's node and executor
spin here, so feedback arrives while this waits.
"""

import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from toas_planner import interface_names as ifn
from toas_planner.ros import interfaces as ifc
from toas_planner.ros.client_tools import send_until_answered, spin_until
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.ros.conversions import plan_request

if TYPE_CHECKING:  # rclpy is imported after the loopback DDS environment is applied
    from rclpy.action import ActionClient
    from rclpy.executors import Executor
    from rclpy.node import Node
    from toas_planner_interfaces.action import ExecutePath

#: Names of the result's status codes.
STATUS_NAMES = {0: "SUCCEEDED", 1: "PLANNING_FAILED", 2: "ABORTED", 3: "CANCELED"}

#: Seconds between the cancels of a goal whose acceptance did not arrive, and
#: the longest the client keeps sending them (see :func:`execute_path`).
CANCEL_RESEND_S = 5.0
CANCEL_TIMEOUT_S = 30.0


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
        Longest wait for the action server, and then for the goal's acceptance (s).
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
        No server; no result within ``timeout``; or no acceptance within
        ``server_timeout`` (rmw_fastrtps can lose the reply to a client the
        server discovered less than about 100 ms before, while the goal
        runs). In the last two the goal gets a cancel by its id (re-sent
        every :data:`CANCEL_RESEND_S` until answered, up to
        :data:`CANCEL_TIMEOUT_S`), so the robot stops (the controlled stop)
        instead of moving while the caller reports a failure; the message
        gives the cancel's answer.
    """
    client = client or ifc.action_client(node, ifn.EXECUTE_PATH)
    if not client.wait_for_server(timeout_sec=server_timeout):
        raise ExecuteError(f"{ifn.EXECUTE_PATH.name} not available after {server_timeout:.0f} s")
    received = []

    def feedback(message: "ExecutePath.Impl.FeedbackMessage") -> None:
        received.append(message.feedback)
        if on_feedback is not None:
            on_feedback(message.feedback)

    goal_id = ifc.message_class("unique_identifier_msgs/msg/UUID")(
        uuid=list(uuid.uuid4().bytes))
    sent = client.send_goal_async(goal, feedback_callback=feedback, goal_uuid=goal_id)
    try:
        spin_until(executor, sent.done, server_timeout, "the goal's acceptance", ExecuteError)
    except ExecuteError as lost:
        raise ExecuteError(f"{lost}; {_cancel_unanswered(executor, client, goal_id)}") from None
    except KeyboardInterrupt:
        # Ctrl-C before the acceptance came: the goal may run all the same.
        outcome = _cancel_unanswered(executor, client, goal_id)
        sys.stderr.write(f"execute: interrupted; {outcome}\n")
        raise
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
                    # The caller reports a failure: the robot must not go on
                    # moving meanwhile (found in a hostile-client test: after
                    # --timeout the goal ran on to its end).
                    raise ExecuteError(f"no result after {timeout:.0f} s; "
                                       f"{_cancel_unanswered(executor, client, goal_id)}")
                executor.spin_once(timeout_sec=0.05)
        except KeyboardInterrupt:
            if canceled:
                raise
            canceled = True  # a second Ctrl-C leaves at once (the node still stops)
            handle.cancel_goal_async()
    result = result_future.result().result
    return ExecuteOutcome(result=result, feedback=tuple(received),
                          status=STATUS_NAMES.get(result.status, str(result.status)))


def _cancel_unanswered(executor: "Executor", client: "ActionClient", goal_id: Any) -> str:
    """Cancel the goal ``goal_id`` whose acceptance (or result) did not arrive; say what happened.

    The server may have accepted it (the reply lost) and be executing it:
    a cancel by its id stops it, and is harmless where it was never
    received (the server answers that no such goal is running). Sent
    again every :data:`CANCEL_RESEND_S` until one is answered, for at most
    :data:`CANCEL_TIMEOUT_S` (its reply can be lost the same way).
    """
    from rclpy.action.client import ClientGoalHandle

    response = ifc.message_class(ifn.EXECUTE_PATH.type_name).Impl.SendGoalService.Response(
        accepted=True)
    handle = ClientGoalHandle(client, goal_id, response)
    cancels = send_until_answered(executor, handle.cancel_goal_async, CANCEL_TIMEOUT_S,
                                  CANCEL_RESEND_S)
    goal_text = uuid.UUID(bytes=bytes(goal_id.uuid))
    answered = [f.result() for f in cancels if f.done()]
    if not answered:
        return (f"sent a cancel for goal {goal_text} in case it runs ({len(cancels)} times), "
                f"unanswered after {CANCEL_TIMEOUT_S:.0f} s")
    return f"sent a cancel for goal {goal_text} in case it runs: {_cancel_answer(answered[0])}"


def _cancel_answer(response: Any) -> str:
    """Return what a ``CancelGoal`` response to a cancel by goal id says about that goal."""
    code = int(response.return_code)
    if len(response.goals_canceling):
        return "it was running and is stopping"
    if code == response.ERROR_GOAL_TERMINATED:
        # (A goal already canceling cannot be cancelled again: a re-sent cancel
        # whose first one was taken, its reply lost, is answered so.)
        return f"it had finished, or an earlier cancel is stopping it (return code {code})"
    if code == response.ERROR_UNKNOWN_GOAL_ID:
        return f"the server has no such goal: it did not receive it (return code {code})"
    return f"the server did not cancel it (return code {code})"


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
