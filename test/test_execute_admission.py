"""Which execute_path goals the server admits, and its wait for goals, on fake nodes.

No ROS graph: ``ExecutePathServer._on_goal`` and ``wait_idle`` on a stand-in
server whose node says whether it executes, has a ``~/plan`` with execute
pending, or refuses (a signal is shutting it down). Found in a hostile-client
test: under ``preemption: reject`` a goal 50 ms after a ``~/plan`` with
execute was accepted and stopped that execution; a goal after a SIGTERM
was accepted while the node shut down under it.
"""

import threading
from types import SimpleNamespace

import pytest
from rclpy.action import GoalResponse
from toas_planner.ros.execute_action import ExecutePathServer


class _Logger:
    def __init__(self):
        self.warnings = []

    def warning(self, message):
        self.warnings.append(message)


def _server(preemption="reject", executing=False, requested=False, refusing="",
            in_flight=0):
    logger = _Logger()
    node = SimpleNamespace(executing=executing, execution_requested=requested,
                           refusing=refusing, config=SimpleNamespace(preemption=preemption),
                           get_logger=lambda: logger)
    server = SimpleNamespace(node=node, _lock=threading.Lock(), _in_flight=in_flight)
    server._idle = threading.Condition(server._lock)
    return server, logger


@pytest.mark.parametrize("state, admitted", [
    ({}, True),
    ({"executing": True}, False),
    ({"requested": True}, False),   # a ~/plan with execute being planned
    ({"in_flight": 1}, False),
    ({"refusing": "SIGTERM: the planner node is shutting down"}, False),
    ({"preemption": "replace", "executing": True}, True),
    ({"preemption": "replace", "requested": True}, True),
    ({"preemption": "replace", "refusing": "SIGINT: shutting down"}, False)])
def test_a_goal_is_admitted_only_when_nothing_runs_or_waits_to_run(state, admitted):
    server, logger = _server(**state)
    before = server._in_flight
    response = ExecutePathServer._on_goal(server, object())
    assert (response == GoalResponse.ACCEPT) is admitted
    # An admitted goal is counted in flight at once (the next one sees it).
    assert server._in_flight == before + (1 if admitted else 0)
    if state.get("refusing"):
        assert state["refusing"] in logger.warnings[0]


class _Condition(threading.Condition):
    """A condition that tells when somebody waits on it."""

    def __init__(self, lock):
        super().__init__(lock)
        self.waiting = threading.Event()

    def wait(self, timeout=None):
        self.waiting.set()
        return super().wait(timeout)


def test_wait_idle_says_whether_goals_were_waited_for_and_ended():
    server, _ = _server(in_flight=0)
    assert ExecutePathServer.wait_idle(server, 0.0) is False   # none was in flight
    server._in_flight = 1
    assert ExecutePathServer.wait_idle(server, 0.0) is False   # one still runs
    server._idle = _Condition(server._lock)
    result = []
    waiter = threading.Thread(
        target=lambda: result.append(ExecutePathServer.wait_idle(server, 60.0)))
    waiter.start()
    # The goal ends once the waiter waits (the finally of _execute).
    assert server._idle.waiting.wait(60.0)
    with server._lock:
        server._in_flight = 0
        server._idle.notify_all()
    waiter.join(60.0)
    assert result == [True]
