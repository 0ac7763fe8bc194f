"""What the programs that drive the nodes share: wait by spinning, call, read diagnostics.

``toas demo``, ``toas execute`` (:mod:`toas_planner.ros.execute_client`) and the
streaming benchmark's probe each spin their own node on their own executor;
every wait here is a condition with a deadline, and a missed deadline raises
the caller's error type naming what was awaited.
"""

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from toas_planner import interface_names as ifn
from toas_planner.ros import interfaces as ifc

if TYPE_CHECKING:  # rclpy is imported after the loopback DDS environment is applied
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.client import Client
    from rclpy.executors import Executor
    from rclpy.node import Node


def spin_until(executor: "Executor", predicate: Callable[[], bool], timeout: float, what: str,
               error: type[Exception] = TimeoutError) -> None:
    """Spin ``executor`` until ``predicate()`` holds.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        The executor of the caller's node.
    predicate : callable
        ``predicate() -> bool``, checked between spins.
    timeout : float
        Deadline (s).
    what : str
        What is awaited, for the error message.
    error : type of Exception
        Raised when the deadline passes.
    """
    if not _spin_while_not(executor, predicate, time.monotonic() + timeout):
        raise error(f"timed out after {timeout:.0f} s waiting for {what}")


def _spin_while_not(executor: "Executor", predicate: Callable[[], bool], end: float) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``time.monotonic()`` passes ``end``.

    Returns
    -------
    bool
        Whether ``predicate()`` held (checked between spins, and once more
        at ``end``).
    """
    while not predicate():
        if time.monotonic() > end:
            return predicate()
        executor.spin_once(timeout_sec=0.05)
    return True


def send_until_answered(executor: "Executor", send: Callable[[], Any], timeout: float,
                        resend_after: float | None) -> list[Any]:
    """Send a request and spin ``executor`` until one of its futures is done; return them all.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        The executor of the client's node.
    send : callable
        ``send() -> Future``: sends the request once.
    timeout : float
        Deadline (s); the futures come back undone when it passes.
    resend_after : float or None
        For idempotent requests only: send again when no reply came within
        this time (s). rmw_fastrtps can lose the reply to a client the
        server discovered less than about 100 ms before it answers (the
        server logs "failed to send response"), which a loaded host makes
        likely for a service that answers at once on a client just created.

    Returns
    -------
    list
        The futures, in the order sent.
    """
    step = math.inf if resend_after is None else resend_after
    deadline = time.monotonic() + timeout
    futures = [send()]
    again = time.monotonic() + step
    while not any(f.done() for f in futures):
        now = time.monotonic()
        if now > deadline:
            break
        if now >= again:
            futures.append(send())
            again = now + step
        executor.spin_once(timeout_sec=0.05)
    return futures


def call_service(executor: "Executor", client: "Client", request: Any, timeout: float,
                 what: str, error: type[Exception] = TimeoutError,
                 service_timeout: float | None = None,
                 resend_after: float | None = None) -> Any:
    """Call a service and return its response, spinning ``executor`` meanwhile.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        The executor of the client's node.
    client : rclpy.client.Client
        The service client.
    request : Any
        The request message.
    timeout : float
        Deadline for the response (s).
    what : str
        What the call is for, for the error message.
    error : type of Exception
        Raised when the service is not there or the response is late.
    service_timeout : float, optional
        Longest wait for the service to appear (s); default ``timeout``.
    resend_after : float, optional
        For idempotent services only: send the request again when no reply
        came within this time (s), until ``timeout`` (see
        :func:`send_until_answered`). The first reply is returned once the
        requests sent after it are answered too, or ``resend_after`` more
        has passed.

    Returns
    -------
    Any
        The response message.
    """
    if resend_after is not None and not resend_after > 0.0:
        raise ValueError(f"resend_after must be > 0 (s) or None, got {resend_after!r}")
    wait_s = timeout if service_timeout is None else service_timeout
    if not client.wait_for_service(timeout_sec=wait_s):
        raise error(f"{client.srv_name} not available ({what})")
    deadline = time.monotonic() + timeout
    futures = send_until_answered(executor, lambda: client.call_async(request), timeout,
                                  resend_after)
    if not any(f.done() for f in futures):
        raise error(f"timed out after {timeout:.0f} s waiting for {what} "
                    f"({len(futures)} request(s) sent)")
    first = next(i for i, f in enumerate(futures) if f.done())
    later = futures[first + 1:]
    if later and resend_after is not None:  # (only re-sends come later)
        # The requests sent after the one answered are served too (those
        # before it were served before it): wait for them a while, so none
        # reaches the server after the caller has moved on.
        _spin_while_not(executor, lambda: all(f.done() for f in later),
                        min(time.monotonic() + resend_after, deadline))
    return futures[first].result()


class DiagnosticsWatch:
    """The last ``/diagnostics`` of the planner and of each drive of the servo bridge.

    Parameters
    ----------
    node : rclpy.node.Node
        The node the subscription is created on (its executor delivers).

    Attributes
    ----------
    planner_status : dict or None
        Key/values of the planner's last status; None before the first.
    drives : dict
        Status name -> (status message, its key/values) of each drive.
    """

    def __init__(self, node: "Node") -> None:
        self.planner_status: dict[str, str] | None = None
        self.drives: dict[str, tuple[str, dict[str, str]]] = {}
        ifc.subscription(node, ifn.DIAGNOSTICS, self._on_diagnostics)

    def _on_diagnostics(self, msg: "DiagnosticArray") -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.startswith("toas_planner"):
                self.planner_status = values
            elif status.name.startswith("servo_bridge"):
                self.drives[status.name] = (status.message, values)

    def commands_received(self) -> int:
        """Return the most commands any drive counted as received (0 before any status)."""
        counts = [int(values.get("commands_received", 0)) for _, values in self.drives.values()]
        return max(counts) if counts else 0

    def faults(self) -> dict[str, str]:
        """Return status name -> message of every drive that shows an active fault."""
        return {name: message for name, (message, values) in self.drives.items()
                if values.get("fault_active") == "true"}


__all__ = ["spin_until", "call_service", "DiagnosticsWatch"]
