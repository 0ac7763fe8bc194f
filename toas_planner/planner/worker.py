"""Planning in a worker process, with a deadline and a memory bound.

:func:`toas_planner.planner.api.plan` is bounded in its loops, but a valid
request can still ask for a lot of work (a long, winding path), and a bug
must not take a service down with it. :class:`PlanWorker` runs ``plan`` in a
separate interpreter (``python -m toas_planner.planner.worker``) whose
address space is limited (``RLIMIT_AS``); a call that exceeds its deadline
kills the worker, which is restarted for the next call. The caller's process
(the node) is never affected: its memory does not grow and its threads keep
serving.

The worker imports only the core library (never rclpy). Requests and
results cross two pipes as pickles (both ends are this package).
"""

import enum
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING, Optional

if TYPE_CHECKING:
    from toas_planner.planner.api import PlanRequest, PlanResult

#: Seconds a freshly started worker gets to import the library and say ready.
START_TIMEOUT_S = 120.0


class WorkerStatus(enum.Enum):
    """How a worker call ended."""

    #: ``plan`` returned a :class:`~toas_planner.planner.api.PlanResult`.
    DONE = "done"
    #: ``plan`` raised ValueError: the request is invalid (message names it).
    INVALID = "invalid"
    #: The deadline passed; the worker was killed.
    TIMEOUT = "timeout"
    #: The worker ran out of its memory limit or died.
    RESOURCES = "resources"
    #: ``plan`` raised something else: a bug, reported with its type.
    ERROR = "error"


@dataclass(frozen=True)
class WorkerOutcome:
    """Result of :meth:`PlanWorker.run`.

    Attributes
    ----------
    status : WorkerStatus
    result : PlanResult or None
        Set when ``status`` is DONE.
    message : str
        Why, for every other status.
    elapsed : float
        Wall time of the call in the caller (s), including the transfer.
    """

    status: WorkerStatus
    result: Optional["PlanResult"] = None
    message: str = ""
    elapsed: float = 0.0


class PlanWorker:
    """A planning worker process, started lazily and restarted after a kill.

    Parameters
    ----------
    memory_limit_bytes : int, optional
        ``RLIMIT_AS`` of the worker; None leaves it unlimited.
    start : bool
        Start the worker now (it imports the library in the background, so
        the first call does not pay for it).

    Notes
    -----
    One call at a time: :meth:`run` holds a lock, so results never mix
    between requests. Each call carries a sequence number the worker echoes.
    """

    def __init__(self, memory_limit_bytes: int | None = None, start: bool = True) -> None:
        if memory_limit_bytes is not None and int(memory_limit_bytes) <= 0:
            raise ValueError(f"memory_limit_bytes must be > 0, got {memory_limit_bytes!r}")
        self._limit = None if memory_limit_bytes is None else int(memory_limit_bytes)
        self._lock = threading.Lock()
        self._process: subprocess.Popen[bytes] | None = None
        self._send: Connection | None = None
        self._recv: Connection | None = None
        self._ready = False
        self._sequence = 0
        #: Workers started after the first (a kill, a crash, a close).
        self.restarts = -1
        if start:
            with self._lock:
                self._spawn()
                self.restarts = 0

    # -- process management --------------------------------------------------
    def _spawn(self) -> None:
        request_r, request_w = os.pipe()
        result_r, result_w = os.pipe()
        argv = [sys.executable, "-m", "toas_planner.planner.worker", str(request_r),
                str(result_w), str(self._limit or 0)]
        self._process = subprocess.Popen(argv, pass_fds=(request_r, result_w),
                                         stdin=subprocess.DEVNULL, close_fds=True)
        os.close(request_r)
        os.close(result_w)
        self._send = Connection(request_w, readable=False)
        self._recv = Connection(result_r, writable=False)
        self._ready = False

    def _kill(self) -> None:
        process, self._process = self._process, None
        for connection in (self._send, self._recv):
            if connection is not None:
                connection.close()
        self._send = self._recv = None
        if process is not None and process.poll() is None:
            process.kill()
        if process is not None:
            process.wait()

    def _pipes(self) -> tuple[Connection, Connection]:
        """Return the request and result connections of the running worker."""
        if self._send is None or self._recv is None:
            raise EOFError("the planning worker is not running")
        return self._send, self._recv

    def _ensure_ready(self, deadline: float) -> bool:
        if self._process is None or self._process.poll() is not None:
            self._kill()
            self.restarts += 1
            self._spawn()
        if not self._ready:
            _, results = self._pipes()
            if not results.poll(max(0.0, deadline - time.monotonic())):
                return False
            message = results.recv()
            if message != ("ready",):
                raise RuntimeError(f"planning worker said {message!r} instead of ready")
            self._ready = True
        return True

    @property
    def pid(self) -> int | None:
        """Return the PID of the running worker, or None."""
        return None if self._process is None else self._process.pid

    # -- calls ---------------------------------------------------------------
    def run(self, request: "PlanRequest", timeout: float) -> WorkerOutcome:
        """Plan ``request`` in the worker within ``timeout`` seconds.

        Parameters
        ----------
        request : toas_planner.planner.api.PlanRequest
            A validated request.
        timeout : float
            Deadline (s) for the planning itself; the worker's start-up, if
            it had to be restarted, is not counted against it.

        Returns
        -------
        WorkerOutcome
        """
        if not (timeout > 0):
            raise ValueError(f"timeout must be > 0, got {timeout!r}")
        with self._lock:
            begin = time.monotonic()
            try:
                ready = self._ensure_ready(begin + START_TIMEOUT_S)
            except (OSError, EOFError, RuntimeError) as exc:
                self._kill()
                return WorkerOutcome(WorkerStatus.RESOURCES,
                                     message=f"planning worker failed to start: {exc}")
            if not ready:
                self._kill()
                return WorkerOutcome(WorkerStatus.RESOURCES,
                                     message="planning worker did not start within "
                                             f"{START_TIMEOUT_S:.0f} s")
            self._sequence += 1
            sequence = self._sequence
            start = time.monotonic()
            try:
                requests, results = self._pipes()
                requests.send(("plan", sequence, request))
                while True:
                    remaining = start + timeout - time.monotonic()
                    if remaining <= 0 or not results.poll(remaining):
                        # A fresh worker imports while the caller reports.
                        self._kill()
                        self._spawn()
                        self.restarts += 1
                        return WorkerOutcome(
                            WorkerStatus.TIMEOUT,
                            message=f"planning took longer than {timeout:g} s; stopped",
                            elapsed=time.monotonic() - start)
                    reply = results.recv()
                    if reply[1] == sequence:
                        break
            except (OSError, EOFError):
                code = None if self._process is None else self._process.poll()
                self._kill()
                why = ("out of its memory limit" if self._limit else "died")
                return WorkerOutcome(
                    WorkerStatus.RESOURCES,
                    message=f"planning worker {why} (exit code {code})",
                    elapsed=time.monotonic() - start)
            status, _, payload = reply
            elapsed = time.monotonic() - start
            if status == "done":
                return WorkerOutcome(WorkerStatus.DONE, result=payload, elapsed=elapsed)
            return WorkerOutcome(WorkerStatus(status), message=payload, elapsed=elapsed)

    def close(self) -> None:
        """Stop the worker (it is started again by the next :meth:`run`).

        A call in progress ends at once with status RESOURCES: the worker is
        killed first, without waiting for the call's lock.
        """
        process = self._process
        if process is not None and process.poll() is None:
            process.kill()
        with self._lock:
            self._kill()


def _serve(request_fd: int, result_fd: int, memory_limit: int) -> int:
    """Worker main loop: plan every request received, reply with the outcome."""
    # The node's process group gets the user's Ctrl-C too: the worker ends
    # when its parent closes the pipe (or kills it), not on SIGINT.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    requests = Connection(request_fd, writable=False)
    results = Connection(result_fd, readable=False)
    from toas_planner.planner.api import plan  # noqa: F401 - import before the limit
    from toas_planner.planner.joint_constraint import warm_up

    warm_up()  # load the compiled loop before the first request, not in it

    if memory_limit:
        resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
    results.send(("ready",))
    while True:
        try:
            message = requests.recv()
        except EOFError:
            return 0
        _, sequence, request = message
        reply: "tuple[str, int, PlanResult | str]"
        try:
            reply = ("done", sequence, plan(request))
        except MemoryError:
            reply = ("resources", sequence,
                     "planning exceeded the worker's memory limit "
                     f"({memory_limit / 1e6:.0f} MB)")
        except ValueError as exc:
            reply = ("invalid", sequence, str(exc))
        except Exception as exc:  # noqa: BLE001 - reported, the worker keeps serving
            reply = ("error", sequence, f"{type(exc).__name__}: {exc}")
        try:
            results.send(reply)
        except MemoryError:
            results.send(("resources", sequence, "the result exceeded the worker's memory "
                                                 "limit"))


if __name__ == "__main__":
    raise SystemExit(_serve(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])))
