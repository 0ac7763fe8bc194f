"""Fakes of an rclpy executor and future for tests of the client helpers without DDS.

A reply that rmw_fastrtps loses is a future that never completes; here it is
one by construction, and time is a clock of the executor's spins, so what a
helper does next depends neither on DDS nor on the host's speed.
"""

import types

#: Seconds of the fake clock per spin.
SPIN_S = 0.05


class SpinExecutor:
    """Counts spins (``spin_once``); :func:`spin_clock` makes them the clock."""

    def __init__(self):
        self.spins = 0

    def spin_once(self, timeout_sec):
        self.spins += 1


class FakeFuture:
    """A future answered ``result`` at the ``after``-th spin of ``executor`` from now.

    ``result`` None: never answered (a lost reply).
    """

    def __init__(self, executor, result, after=0):
        self._executor, self._result = executor, result
        self._at = None if result is None else executor.spins + after

    def done(self):
        return self._at is not None and self._executor.spins >= self._at

    def result(self):
        return self._result


def spin_clock(monkeypatch, executor, *modules):
    """Make ``time.monotonic`` of each of ``modules`` read the spins of ``executor``."""
    clock = types.SimpleNamespace(monotonic=lambda: SPIN_S * executor.spins)
    for module in modules:
        monkeypatch.setattr(module, "time", clock)
