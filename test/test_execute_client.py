"""``execute_path`` when a goal's acceptance does not arrive: the goal is cancelled by its id.

The acceptance reply that rmw_fastrtps loses to a client the server has just
discovered is a future that never completes; here it is one by construction,
on fake clients, with a clock that counts the executor's spins (50 ms each),
so nothing depends on DDS or on the host's speed.
"""

import types

import pytest
from action_msgs.msg import GoalInfo
from action_msgs.srv import CancelGoal
from toas_planner.path.library import load_curve
from toas_planner.ros import client_tools, execute_client
from toas_planner.ros.execute_client import ExecuteError, execute_path, make_goal


class _Executor:
    def __init__(self):
        self.spins = 0

    def spin_once(self, timeout_sec):
        self.spins += 1


class _Future:
    def __init__(self, result=None):
        self._result = result

    def done(self):
        return self._result is not None

    def result(self):
        return self._result


class _ActionClient:
    """Its goals' acceptance is lost; its cancels are answered after the first ``lost_cancels``.

    ``running``: whether the server runs the goal (it accepted it) when the cancel comes.
    """

    def __init__(self, lost_cancels, running):
        self.lost_cancels, self.running = lost_cancels, running
        self.goal_ids, self.cancelled_ids = [], []

    def wait_for_server(self, timeout_sec):
        return True

    def send_goal_async(self, goal, feedback_callback=None, goal_uuid=None):
        self.goal_ids.append(bytes(goal_uuid.uuid))
        return _Future()

    def _cancel_goal_async(self, goal_handle):  # what ClientGoalHandle.cancel_goal_async calls
        self.cancelled_ids.append(bytes(goal_handle.goal_id.uuid))
        if len(self.cancelled_ids) <= self.lost_cancels:
            return _Future()
        response = CancelGoal.Response()
        if self.running:
            response.goals_canceling = [GoalInfo(goal_id=goal_handle.goal_id)]
        else:
            response.return_code = CancelGoal.Response.ERROR_UNKNOWN_GOAL_ID
        return _Future(response)


@pytest.fixture
def executor(monkeypatch):
    executor = _Executor()
    clock = types.SimpleNamespace(monotonic=lambda: 0.05 * executor.spins)
    monkeypatch.setattr(client_tools, "time", clock)
    monkeypatch.setattr(execute_client, "time", clock)
    return executor


def _execute(executor, client):
    goal = make_goal(load_curve("diamond"), "bla")
    with pytest.raises(ExecuteError) as raised:
        execute_path(None, executor, goal, server_timeout=10.0, client=client)
    return str(raised.value)


def test_a_lost_acceptance_cancels_the_goal_by_its_id_asking_again(executor):
    client = _ActionClient(lost_cancels=1, running=True)
    message = _execute(executor, client)
    assert "the goal's acceptance" in message and "it was running and is stopping" in message
    assert len(client.goal_ids) == 1 and len(client.goal_ids[0]) == 16
    assert client.cancelled_ids == client.goal_ids * 2  # the first cancel's reply lost too


def test_a_goal_the_server_never_got_is_cancelled_harmlessly(executor):
    client = _ActionClient(lost_cancels=0, running=False)
    message = _execute(executor, client)
    assert "the server has no such goal running" in message, message
    assert client.cancelled_ids == client.goal_ids


def test_cancels_stop_after_their_deadline_and_say_so(executor):
    client = _ActionClient(lost_cancels=10 ** 9, running=True)
    message = _execute(executor, client)
    assert f"unanswered after {execute_client.CANCEL_TIMEOUT_S:.0f} s" in message, message
    # One every CANCEL_RESEND_S, until CANCEL_TIMEOUT_S.
    expected = execute_client.CANCEL_TIMEOUT_S / execute_client.CANCEL_RESEND_S
    assert expected <= len(client.cancelled_ids) <= expected + 1
    assert set(client.cancelled_ids) == set(client.goal_ids)
