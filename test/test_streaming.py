"""PeriodicStreamer: absolute deadlines, no drift, one run at a time, stop."""

import threading
import time

import pytest
from toas_planner.streaming import PeriodicStreamer

PERIOD = 0.005


def test_sends_every_sample_in_order_on_an_absolute_schedule():
    sent = []
    streamer = PeriodicStreamer(PERIOD)
    t_sent = []

    def send(k):
        sent.append(k)
        t_sent.append(time.monotonic())
        if k == 10:
            time.sleep(0.030)  # a stall of six periods

    assert streamer.start(100, send)
    assert streamer.wait(timeout=10.0)
    report = streamer.last_report
    assert sent == list(range(100))
    assert report.sent == report.planned == 100 and not report.stopped and not report.error
    late = report.lateness_s
    # The stall delays the samples behind it, which then catch up: they are
    # sent at once, not re-spaced, so the schedule does not drift.
    assert late[11] > 0.020
    assert late[20:].max() < PERIOD
    elapsed = t_sent[-1] - t_sent[0]
    assert abs(elapsed - 99 * PERIOD) < PERIOD


def test_second_start_while_running_is_refused_and_stop_ends_the_run():
    streamer = PeriodicStreamer(PERIOD)
    started = threading.Event()

    def send(k):
        started.set()

    assert streamer.start(10_000, send)
    assert started.wait(5.0)
    assert streamer.busy
    assert streamer.start(5, send) is False
    assert streamer.stop() is True
    assert streamer.wait(timeout=5.0)
    report = streamer.last_report
    assert report.stopped and 0 < report.sent < 10_000
    assert streamer.stop() is False


def test_a_failing_send_ends_the_run_with_the_error_reported():
    streamer = PeriodicStreamer(PERIOD)

    def send(k):
        if k == 3:
            raise RuntimeError("publisher gone")

    assert streamer.start(10, send)
    assert streamer.wait(timeout=5.0)
    report = streamer.last_report
    assert report.sent == 3
    assert "publisher gone" in report.error
    assert not streamer.busy


@pytest.mark.parametrize("period", [0.0, -1.0])
def test_invalid_period_is_rejected(period):
    with pytest.raises(ValueError, match="period_s"):
        PeriodicStreamer(period)


def test_invalid_sample_count_is_rejected():
    with pytest.raises(ValueError, match="n_samples"):
        PeriodicStreamer(PERIOD).start(0, lambda k: None)
