"""PeriodicStreamer: absolute deadlines, no drift, catch-up, one run at a time, stop.

The schedule is tested on a fake clock that only moves when the streamer
sleeps or a send "takes" time, so the figures are exact whatever the load of
the machine; one loose real-time smoke check (margins of seconds) remains.
"""

import threading
import time

import numpy as np
import pytest
from toas_planner.runtime.streaming import PeriodicStreamer

PERIOD = 0.005


class FakeClock:
    """Monotonic time that moves only on ``sleep`` (which oversleeps by ``jitter``)."""

    def __init__(self, jitter=(), now=1000.0):
        self.now = now
        self.jitter = list(jitter)
        self.sleeps = []

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        self.sleeps.append(seconds)
        self.now += seconds + (self.jitter.pop(0) if self.jitter else 0.0)


def fake_streamer(clock):
    return PeriodicStreamer(PERIOD, clock=clock, sleep=clock.sleep, spin_window_s=0.0)


def run(streamer, n, send):
    assert streamer.start(n, send)
    assert streamer.wait(timeout=60.0)
    return streamer.last_report


def test_deadlines_are_k_periods_from_t0_and_oversleeping_does_not_drift():
    rng = np.random.default_rng(3)
    jitter = rng.uniform(0.0, 0.8 * PERIOD, 500)
    clock = FakeClock(jitter)
    sent_at = []
    report = run(fake_streamer(clock), 500, lambda k: sent_at.append((k, clock.now)))
    ks, times = np.array(sent_at).T
    assert ks.tolist() == list(range(500))
    assert report.sent == report.planned == 500 and not report.stopped and not report.error
    assert report.start_s == 1000.0
    deadlines = report.start_s + PERIOD * np.arange(500)
    # Each sample goes out at its own deadline plus that one sleep's
    # oversleep: errors never add up (a relative sleep(PERIOD) after each
    # send would end 500 * mean(jitter) ~ 1 s late).
    np.testing.assert_allclose(times[1:], deadlines[1:] + jitter[:499], rtol=0, atol=1e-9)
    np.testing.assert_allclose(report.lateness_s, times - deadlines, rtol=0, atol=1e-9)
    assert report.lateness_s.max() < PERIOD


def test_after_a_stall_the_late_samples_go_at_once_and_the_schedule_resumes():
    clock = FakeClock()
    sent_at = []

    def send(k):
        sent_at.append(clock.now)
        if k == 10:
            clock.now += 0.0301  # the send stalls six periods and a bit

    report = run(fake_streamer(clock), 40, send)
    times = np.array(sent_at)
    deadlines = report.start_s + PERIOD * np.arange(40)
    stall_end = deadlines[10] + 0.0301
    # Samples 11..16 were due during the stall: sent back to back at its end,
    # not re-spaced; from sample 17 on, exactly on the original deadlines.
    np.testing.assert_allclose(times[11:17], stall_end, rtol=0, atol=1e-12)
    np.testing.assert_allclose(times[17:], deadlines[17:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(times[:11], deadlines[:11], rtol=0, atol=1e-9)
    np.testing.assert_allclose(report.lateness_s[11:17], stall_end - deadlines[11:17],
                               rtol=0, atol=1e-9)
    assert np.all(report.lateness_s >= -1e-12)


def test_stop_during_a_sleep_ends_the_run_after_the_current_sample():
    clock = FakeClock()
    streamer = fake_streamer(clock)

    def send(k):
        if k == 7:
            streamer.stop()

    report = run(streamer, 100, send)
    assert report.stopped and report.sent == 8 and report.planned == 100


def test_real_clock_smoke_a_long_stall_is_caught_up_not_replayed():
    # Real time, margins of seconds: 1500 samples of 2 ms (3 s) with a 2.5 s
    # stall at sample 10. With absolute deadlines the samples due during the
    # stall go out at once and the last one is about on time; a scheduler
    # that re-spaced them would end >= 2.5 s late.
    period = 0.002
    streamer = PeriodicStreamer(period)
    sent = []

    def send(k):
        sent.append(k)
        if k == 10:
            time.sleep(2.5)

    assert streamer.start(1500, send)
    assert streamer.wait(timeout=120.0)
    report = streamer.last_report
    assert sent == list(range(1500)) and report.sent == 1500 and not report.error
    assert report.lateness_s[11] > 2.0  # the stall was seen
    assert np.all(report.lateness_s >= -1e-6)  # never early
    assert report.lateness_s[-1] < 1.0


def test_second_start_while_running_is_refused_and_stop_ends_the_run():
    streamer = PeriodicStreamer(PERIOD)
    started = threading.Event()

    def send(k):
        started.set()

    assert streamer.start(10_000, send)
    assert started.wait(30.0)
    assert streamer.busy
    assert streamer.start(5, send) is False
    assert streamer.stop() is True
    assert streamer.wait(timeout=30.0)
    report = streamer.last_report
    assert report.stopped and 0 < report.sent < 10_000
    assert streamer.stop() is False


def test_a_failing_send_ends_the_run_with_the_error_reported():
    streamer = PeriodicStreamer(PERIOD)

    def send(k):
        if k == 3:
            raise RuntimeError("publisher gone")

    assert streamer.start(10, send)
    assert streamer.wait(timeout=30.0)
    report = streamer.last_report
    assert report.sent == 3
    assert "publisher gone" in report.error
    assert not streamer.busy


@pytest.mark.parametrize("period", [0.0, -1.0])
def test_invalid_period_is_rejected(period):
    with pytest.raises(ValueError, match="period_s"):
        PeriodicStreamer(period)


@pytest.mark.parametrize("window", [-1e-3, float("inf"), "short", True])
def test_invalid_spin_window_is_rejected(window):
    with pytest.raises(ValueError, match="spin_window_s"):
        PeriodicStreamer(PERIOD, spin_window_s=window)


def test_invalid_sample_count_is_rejected():
    with pytest.raises(ValueError, match="n_samples"):
        PeriodicStreamer(PERIOD).start(0, lambda k: None)
