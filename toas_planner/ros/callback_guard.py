"""Keep a node spinning when one of its callbacks raises: log it (throttled), count it, go on.

rclpy runs timer, subscription and service callbacks inside the executor's
``spin``, and an exception escaping one propagates out of ``spin()`` (a
``MultiThreadedExecutor`` re-raises it from the callback's future at its
next turn): the node's process ends, the planner or the servo bridge in the
middle of an execution, and a service whose handler raised sends no reply.
A :class:`CallbackGuard` wraps the callbacks where a node registers them
(:meth:`CallbackGuard.timer`, :meth:`~CallbackGuard.subscription`,
:meth:`~CallbackGuard.service`, or :meth:`~CallbackGuard.wrap` for another
registration): an exception is logged with its traceback, at most once per
``log_period_s`` for each callback (the rest are counted, and the next
logged one says how many were not), counted in :attr:`CallbackGuard.errors`
for the node's diagnostics (:meth:`CallbackGuard.diagnostic_values`), and
the executor goes on. A service whose handler raised answers the response it
was given, with ``success`` false and ``message`` naming the error where
the type has those fields.

Not caught: ``BaseException`` outside ``Exception`` (``KeyboardInterrupt``,
``SystemExit``: a callback meant to end the node still does), rclpy's
``ExternalShutdownException``, and anything raised once ``is_running()`` is
false (the context shutting down: the executor stops as before).
"""

import functools
import threading
import time
import traceback
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol, TypeVar

if TYPE_CHECKING:
    from rclpy.node import Node
    from rclpy.service import Service as RclpyService
    from rclpy.subscription import Subscription
    from rclpy.timer import Timer

    from toas_planner.interface_names import Service, Topic

__all__ = ["CallbackGuard", "LOG_PERIOD_S"]

#: Seconds between two logged tracebacks of one callback (the ones between are counted).
LOG_PERIOD_S = 10.0

CallbackT = TypeVar("CallbackT", bound=Callable[..., Any])


class _Logger(Protocol):
    def error(self, message: str) -> Any: ...


class CallbackGuard:
    """Catch, log (throttled) and count what a node's callbacks raise.

    Parameters
    ----------
    logger : rclpy logger or any object with ``error(str)``
        Where the tracebacks go.
    is_running : callable, optional
        ``is_running() -> bool``; while false (e.g. ``node.context.ok`` after
        shutdown) exceptions pass through as without the guard.
    log_period_s : float, optional
        Seconds between two logged tracebacks of one callback; default
        :data:`LOG_PERIOD_S`.
    clock : callable, optional
        Monotonic seconds (``time.monotonic``), for the throttle.
    """

    def __init__(self, logger: _Logger, is_running: Callable[[], bool] | None = None,
                 log_period_s: float | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._logger = logger
        self._is_running = is_running
        self.log_period_s = LOG_PERIOD_S if log_period_s is None else float(log_period_s)
        self._clock = clock
        self._lock = threading.Lock()
        self._counts: dict[str, int] = {}
        self._logged_at: dict[str, float] = {}
        self._unlogged: dict[str, int] = {}
        self.last_error = ""

    @classmethod
    def for_node(cls, node: "Node", log_period_s: float | None = None) -> "CallbackGuard":
        """Return a guard logging to ``node``'s logger, passive once its context shut down."""
        return cls(node.get_logger(), node.context.ok, log_period_s)

    @property
    def errors(self) -> int:
        """Exceptions caught so far, over all callbacks."""
        with self._lock:
            return sum(self._counts.values())

    def counts(self) -> dict[str, int]:
        """Return the exceptions caught so far by callback name."""
        with self._lock:
            return dict(self._counts)

    def diagnostic_values(self) -> list[tuple[str, str]]:
        """Return the diagnostics' ``(key, value)`` pairs of the errors caught so far.

        ``callback_errors`` (the total), ``callback_error_counts``
        (``"name: n; name: n"``, by callback) and ``last_callback_error``
        (``"name: Type: text"``; both '' before any).
        """
        with self._lock:
            return [("callback_errors", str(sum(self._counts.values()))),
                    ("callback_error_counts",
                     "; ".join(f"{name}: {n}" for name, n in self._counts.items())),
                    ("last_callback_error", self.last_error)]

    def record(self, name: str, exc: BaseException) -> None:
        """Count ``exc`` raised by callback ``name`` and log it unless logged recently."""
        now = self._clock()
        with self._lock:
            count = self._counts[name] = self._counts.get(name, 0) + 1
            self.last_error = f"{name}: {type(exc).__name__}: {exc}"
            last = self._logged_at.get(name)
            if last is not None and now - last < self.log_period_s:
                self._unlogged[name] = self._unlogged.get(name, 0) + 1
                return
            self._logged_at[name] = now
            skipped = self._unlogged.pop(name, 0)
        text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        more = f", {skipped} more since the last one logged" if skipped else ""
        self._logger.error(
            f"callback {name} raised (error {count} of it{more}; the node goes on, the next "
            f"{self.log_period_s:g} s of its errors are only counted):\n{text.rstrip()}")

    def _passes(self, exc: Exception) -> bool:
        """Whether ``exc`` must leave the callback as without the guard."""
        from rclpy.executors import ExternalShutdownException

        return isinstance(exc, ExternalShutdownException) or (
            self._is_running is not None and not self._is_running())

    def wrap(self, name: str, callback: CallbackT) -> CallbackT:
        """Return ``callback`` guarded (same signature, so rclpy passes the same arguments).

        Parameters
        ----------
        name : str
            The callback's name in the log and the diagnostics.
        callback : callable
            A timer or subscription callback (the guarded one returns None
            when it raised).
        """
        @functools.wraps(callback)  # keeps __wrapped__: inspect.signature sees the arity
        def guarded(*args: Any) -> Any:
            try:
                return callback(*args)
            except Exception as exc:  # noqa: BLE001 - the point of the guard
                if self._passes(exc):
                    raise
                self.record(name, exc)
                return None

        return guarded  # type: ignore[return-value]

    def wrap_service(self, name: str, callback: Callable[[Any, Any], Any]
                     ) -> Callable[[Any, Any], Any]:
        """Return a service handler guarded: on an exception it answers ``response``.

        ``response.success`` is set false and ``response.message`` to
        ``internal error: Type: text`` where the type has those fields.
        """
        @functools.wraps(callback)
        def guarded(request: Any, response: Any) -> Any:
            try:
                return callback(request, response)
            except Exception as exc:  # noqa: BLE001 - the point of the guard
                if self._passes(exc):
                    raise
                self.record(name, exc)
                if hasattr(response, "success"):
                    response.success = False
                if hasattr(response, "message"):
                    response.message = f"internal error: {type(exc).__name__}: {exc}"
                return response

        return guarded

    # -- registration --------------------------------------------------------
    def timer(self, node: "Node", period_s: float, callback: Callable[[], Any],
              name: str | None = None, **kwargs: Any) -> "Timer":
        """Create ``node``'s timer of ``callback``, guarded (``create_timer`` keywords)."""
        return node.create_timer(period_s, self.wrap(name or _name_of(callback), callback),
                                 **kwargs)

    def subscription(self, node: "Node", topic: "Topic", callback: Callable[..., Any],
                     **kwargs: Any) -> "Subscription":
        """Create a guarded subscription (:func:`toas_planner.ros.interfaces.subscription`)."""
        from toas_planner.ros import interfaces as ifc

        return ifc.subscription(node, topic, self.wrap(topic.name, callback), **kwargs)

    def service(self, node: "Node", declared: "Service", callback: Callable[[Any, Any], Any],
                **kwargs: Any) -> "RclpyService":
        """Create a guarded service server (:func:`toas_planner.ros.interfaces.service`)."""
        from toas_planner.ros import interfaces as ifc

        return ifc.service(node, declared, self.wrap_service(declared.name, callback),
                           **kwargs)


def _name_of(callback: Callable[..., Any]) -> str:
    return getattr(callback, "__qualname__", None) or repr(callback)
