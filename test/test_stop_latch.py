"""A ``~/stop`` or ``~/halt`` cancels the executions asked for before it, on fake nodes.

Found in a review: ``~/halt`` while an execute_path goal (or a ``~/plan``
with execute) was still being planned, or waiting for the drives'
feedback, answered "nothing to halt", and the arm started moving once the
plan was ready. Now every call is counted, each execution request keeps
the count it came with (``_PlanJob.stops_seen``), and
``PlannerNode._start_execution`` refuses one whose count is behind. The
whole path through a node is in test_execute_action.py.
"""

import threading
from types import SimpleNamespace

import pytest
from toas_planner.ros.planner_node import PlannerNode, _PlanJob


def _node(streaming=False, pending=0, goals=0):
    return SimpleNamespace(
        _execution_lock=threading.Lock(), _stop_calls_lock=threading.Lock(),
        _jobs_ready=threading.Condition(), _stop_calls=0, _last_stop_call="", _refusing="",
        _pending_executes=pending, _execute_server=SimpleNamespace(goals_in_flight=goals),
        _streamer=SimpleNamespace(busy=streaming),
        config=SimpleNamespace(require_drive_feedback=False),
        _wait_feedback=lambda drives, timeout: "")


def _start(node, stops_seen):
    return PlannerNode._start_execution(node, None, {}, "toas", None, stops_seen=stops_seen)


@pytest.mark.parametrize("why", ["~/stop", "~/halt"])
def test_an_execution_asked_for_before_a_stop_or_halt_does_not_start(why):
    node = _node(pending=1)
    job = _PlanJob(None, None, stops_seen=node._stop_calls)
    assert PlannerNode._stop_call(node, why) == (
        "nothing streaming; no execution asked for before this call starts (1 goal(s) or "
        "~/plan request(s) in progress)")
    started, message, run = _start(node, job.stops_seen)
    assert (started, run) == (False, None)
    assert message == f"{why} was called after this execution was asked for"


def test_a_stop_during_the_wait_for_the_drives_feedback_counts_too():
    node = _node(goals=1)
    seen = node._stop_calls

    def wait_feedback(drives, timeout):  # a halt comes while the node waits
        PlannerNode._stop_call(node, "~/halt")
        return ""
    node._wait_feedback = wait_feedback
    started, message, _ = _start(node, seen)
    assert not started and message.startswith("~/halt was called after")


def test_with_nothing_waiting_or_a_stream_running_the_reply_is_left_to_the_stop():
    idle = _node()
    assert PlannerNode._stop_call(idle, "~/halt") == ""
    assert idle._stop_calls == 1
    streaming = _node(streaming=True, goals=1)
    assert PlannerNode._stop_call(streaming, "~/stop") == ""
    assert streaming._stop_calls == 1


def test_stop_calls_from_many_threads_are_all_counted():
    node = _node()
    threads = [threading.Thread(target=lambda: [PlannerNode._stop_call(node, "~/stop")
                                                for _ in range(200)]) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert node._stop_calls == 800
