"""Send a sequence of samples at a fixed rate against absolute deadlines.

The streamer calls ``send(k)`` for k = 0..n-1 at ``t0 + k * period`` on a
dedicated thread. Deadlines are absolute, so a late wake-up delays one
sample and never the ones after it (no accumulated drift). Lateness of every
send is kept for the report. This module is ROS-free: the planner node gives
it a ``send`` that publishes a JointState.

Where lateness comes from (measured on the 2-core test machine, planner
node + servo bridge + a listener, 200 Hz): a streaming thread at normal
priority waits for a CPU behind every other process (p99 ~4-5 ms, max ~10 ms);
with ``SCHED_FIFO`` it wakes on time but can still wait for the interpreter
lock held by a normal-priority thread of its own process that other
processes have preempted (p99 ~1.5 ms). :func:`set_thread_priority` lets the
streaming thread (``realtime_priority``) and the threads that share its
interpreter lock run real-time; where the OS refuses (no CAP_SYS_NICE) the
run goes on at normal priority and the report says so.
"""

import gc
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Interpreter-lock switch interval while a run streams (s).
STREAM_SWITCH_INTERVAL_S = 2e-4

#: Sleep until this long (s) before a deadline, then spin: time.sleep wakes
#: up to ~0.1 ms late on a loaded Linux box, a short spin absorbs that.
SPIN_WINDOW_S = 2e-4


def set_thread_priority(priority: int | None) -> bool:
    """Set the calling thread's scheduling: ``SCHED_FIFO`` at ``priority``, or normal.

    Parameters
    ----------
    priority : int or None
        1..99 for ``SCHED_FIFO``; None or 0 for the normal policy
        (``SCHED_OTHER``). Threads created afterwards by this thread inherit it.

    Returns
    -------
    bool
        True if the policy was applied; False where the OS refused (no
        privilege) or has no such scheduler.
    """
    if priority is not None and (isinstance(priority, bool) or not isinstance(priority, int)
                                 or not 0 <= priority <= 99):
        raise ValueError(f"priority must be None or an int in [0, 99], got {priority!r}")
    try:
        if priority:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        else:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):  # not Linux, or not permitted
        return False
    return True


@dataclass(frozen=True)
class StreamReport:
    """What one streaming run did.

    Attributes
    ----------
    planned : int
        Samples the run was asked to send.
    sent : int
        Samples actually sent (less than ``planned`` when stopped).
    stopped : bool
        True if :meth:`PeriodicStreamer.stop` ended the run early.
    period_s : float
        The schedule's period (s).
    lateness_s : numpy.ndarray
        Shape (sent,): send time minus deadline (s), >= 0 up to clock noise.
    error : str
        Empty, or why ``send`` failed and the run ended.
    realtime : bool
        True if the streaming thread ran with ``SCHED_FIFO``.
    start_s : float
        ``t0`` on the streamer's clock (s): sample k was due at
        ``start_s + k * period_s``.
    """

    planned: int
    sent: int
    stopped: bool
    period_s: float
    lateness_s: np.ndarray
    error: str = ""
    realtime: bool = False
    start_s: float = 0.0

    def lateness_percentiles_ms(self) -> dict[str, float]:
        """Return ``{"p50", "p99", "max"}`` lateness in milliseconds (NaN if none sent)."""
        if self.sent == 0:
            return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
        late_ms = 1e3 * self.lateness_s
        return {"p50": float(np.percentile(late_ms, 50)),
                "p99": float(np.percentile(late_ms, 99)),
                "max": float(late_ms.max())}


class PeriodicStreamer:
    """Run ``send(k)`` at a fixed period on a dedicated thread, one run at a time.

    Parameters
    ----------
    period_s : float
        Period of the schedule (s), > 0.
    clock : callable, optional
        Monotonic clock in seconds (default ``time.monotonic``).
    realtime_priority : int, optional
        ``SCHED_FIFO`` priority (1..99) of the streaming thread; None (default)
        keeps the normal policy. Refused by the OS, the run goes on normally.
    sleep : callable, optional
        ``sleep(seconds)`` between sends. Default: a wait that :meth:`stop`
        interrupts. With ``clock`` it makes the schedule testable on a fake
        clock that only moves when slept on.
    spin_window_s : float, optional
        Time (s, >= 0) before a deadline spent spinning on ``clock`` instead
        of sleeping (default :data:`SPIN_WINDOW_S`); 0 for a fake clock,
        which a spin would never see move.
    """

    def __init__(self, period_s: float, clock: Callable[[], float] = time.monotonic,
                 realtime_priority: int | None = None,
                 sleep: Callable[[float], object] | None = None,
                 spin_window_s: float = SPIN_WINDOW_S) -> None:
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0, got {period_s!r}")
        if not (isinstance(spin_window_s, (int, float)) and not isinstance(spin_window_s, bool)
                and 0.0 <= spin_window_s < float("inf")):
            raise ValueError(f"spin_window_s must be a finite number >= 0, got {spin_window_s!r}")
        if realtime_priority is not None and (
                isinstance(realtime_priority, bool) or not isinstance(realtime_priority, int)
                or not 1 <= realtime_priority <= 99):
            raise ValueError(f"realtime_priority must be None or an int in [1, 99], "
                             f"got {realtime_priority!r}")
        self._realtime_priority = realtime_priority
        self._period = float(period_s)
        self._clock = clock
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        # An Event wait by default, so stop() interrupts a long sleep at once.
        self._sleep: Callable[[float], object] = self._stop.wait if sleep is None else sleep
        self._spin_window = float(spin_window_s)
        self._report: StreamReport | None = None

    @property
    def busy(self) -> bool:
        """Return True while a run is in progress."""
        with self._lock:
            return self._thread is not None and self._thread.is_alive()

    @property
    def last_report(self) -> "StreamReport | None":
        """Return the :class:`StreamReport` of the last finished run, or None."""
        return self._report

    def start(self, n_samples: int, send: Callable[[int], object],
              on_done: Callable[["StreamReport"], object] | None = None,
              start_s: float | None = None,
              planned: int | None = None) -> bool:
        """Start a run; return False (and do nothing) if one is in progress.

        Parameters
        ----------
        n_samples : int
            Number of samples to send at most, >= 1.
        send : callable
            ``send(k)`` sends sample k; an exception ends the run (reported);
            returning False says k was the last one (the run ends, not stopped).
        on_done : callable, optional
            ``on_done(report)`` called on the streaming thread at the end.
        start_s : float, optional
            Deadline of sample 0 on the streamer's clock (default: now). A
            caller that stamps sample k with a time on a grid of its own
            puts t0 on that grid this way.
        planned : int, optional
            The report's ``planned`` (default ``n_samples``): the samples the
            run is expected to send when ``n_samples`` is only a bound.

        Returns
        -------
        bool
            True if the run started.
        """
        if int(n_samples) < 1:
            raise ValueError(f"n_samples must be >= 1, got {n_samples!r}")
        with self._lock:
            if self._thread is not None and self._thread.is_alive():
                return False
            self._stop.clear()
            self._thread = threading.Thread(
                target=self._run,
                args=(int(n_samples), send, on_done, start_s,
                      int(n_samples) if planned is None else int(planned)),
                name="toas-streamer", daemon=True)
            self._thread.start()
        return True

    def stop(self) -> bool:
        """Ask a running stream to end after its current sample; return if one ran."""
        running = self.busy
        self._stop.set()
        return running

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the current run to finish; return True if none is running."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
        return not self.busy

    def _sleep_until(self, deadline: float) -> None:
        while True:
            remaining = deadline - self._clock()
            if remaining <= 0.0 or self._stop.is_set():
                return
            if remaining > self._spin_window:
                self._sleep(remaining - self._spin_window)

    def _run(self, n_samples: int, send: Callable[[int], object],
             on_done: Callable[["StreamReport"], object] | None, start_s: float | None = None,
             planned: int | None = None) -> None:
        realtime = (self._realtime_priority is not None
                    and set_thread_priority(self._realtime_priority))
        # A list: n_samples may be a loose bound (a time-scaled run).
        lateness: list[float] = []
        sent = 0
        error = ""
        # A full cyclic-garbage collection, run by whichever thread allocates,
        # holds the interpreter lock for tens of ms (measured: one 77 ms stall
        # per run); the run allocates little cyclic garbage, so collect after.
        gc_was_enabled = gc.isenabled()
        gc.disable()
        # Switch the interpreter lock often while streaming, so a due send
        # waits ~0.2 ms for it, not the default 5 ms; restored afterwards,
        # since frequent switching slows CPU-bound work such as planning.
        switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(STREAM_SWITCH_INTERVAL_S)
        t0 = self._clock() if start_s is None else float(start_s)
        try:
            for k in range(n_samples):
                deadline = t0 + k * self._period
                self._sleep_until(deadline)
                if self._stop.is_set():
                    break
                lateness.append(self._clock() - deadline)
                more = send(k)
                sent += 1
                if more is False:
                    break
        except Exception as exc:  # noqa: BLE001 - reported, the thread must not die silently
            error = f"{type(exc).__name__}: {exc}"
        finally:
            sys.setswitchinterval(switch_interval)
            if gc_was_enabled:
                gc.enable()
        report = StreamReport(planned=n_samples if planned is None else planned, sent=sent,
                              stopped=self._stop.is_set() and sent < n_samples,
                              period_s=self._period,
                              lateness_s=np.array(lateness[:sent], dtype=float),
                              error=error, realtime=realtime, start_s=t0)
        report.lateness_s.setflags(write=False)
        self._report = report
        if realtime:
            # on_done (and threads it starts) must not inherit real-time priority.
            set_thread_priority(None)
        if on_done is not None:
            on_done(report)
