"""PeriodicStreamer real-time priority: applied where the OS allows it, reported, undone."""

import os
import threading

import pytest
from toas_planner.runtime.streaming import PeriodicStreamer, set_thread_priority

PERIOD = 0.005


def _os_allows_fifo():
    """Independent check: try SCHED_FIFO on a throw-away thread."""
    result = {}

    def probe():
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            result["ok"] = os.sched_getscheduler(0) == os.SCHED_FIFO
        except (AttributeError, OSError):
            result["ok"] = False

    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    return result["ok"]


def test_streaming_thread_runs_fifo_where_allowed_and_on_done_runs_normal():
    policies = {}

    def send(k):
        policies.setdefault("send", (os.sched_getscheduler(0),
                                     os.sched_getparam(0).sched_priority))

    def on_done(report):
        policies["on_done"] = os.sched_getscheduler(0)

    streamer = PeriodicStreamer(PERIOD, realtime_priority=20)
    assert streamer.start(5, send, on_done=on_done)
    assert streamer.wait(timeout=5.0)
    report = streamer.last_report
    allowed = _os_allows_fifo()
    assert report.realtime is allowed
    if allowed:
        assert policies["send"] == (os.SCHED_FIFO, 20)
    else:
        assert policies["send"][0] == os.SCHED_OTHER
    assert policies["on_done"] == os.SCHED_OTHER  # threads it starts must not inherit FIFO
    assert report.sent == 5 and not report.error


def test_default_streamer_stays_at_normal_priority():
    seen = []
    streamer = PeriodicStreamer(PERIOD)
    assert streamer.start(2, lambda k: seen.append(os.sched_getscheduler(0)))
    assert streamer.wait(timeout=5.0)
    assert seen == [os.SCHED_OTHER] * 2
    assert streamer.last_report.realtime is False


@pytest.mark.parametrize("priority", [0, 100, 5.0, "high", True])
def test_bad_realtime_priority_is_refused_with_its_name(priority):
    with pytest.raises(ValueError, match="realtime_priority must be None or an int in"):
        PeriodicStreamer(PERIOD, realtime_priority=priority)


def test_set_thread_priority_validates_and_restores_normal():
    with pytest.raises(ValueError, match="priority must be None or an int"):
        set_thread_priority(-1)
    result = {}

    def body():
        result["fifo"] = set_thread_priority(3)
        result["fifo_policy"] = os.sched_getscheduler(0)
        result["normal"] = set_thread_priority(None)
        result["normal_policy"] = os.sched_getscheduler(0)

    thread = threading.Thread(target=body)
    thread.start()
    thread.join()
    assert result["fifo"] is _os_allows_fifo()
    assert result["fifo_policy"] == (os.SCHED_FIFO if result["fifo"] else os.SCHED_OTHER)
    assert result["normal"] is True and result["normal_policy"] == os.SCHED_OTHER
