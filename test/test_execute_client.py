"""``execute_path`` when a goal's acceptance or result does not arrive: it is cancelled by its id.

The acceptance reply that rmw_fastrtps loses to a client the server has just
discovered is a future that never completes; here it is one by construction,
on fake clients, with a clock that counts the executor's spins (50 ms each),
so nothing depends on DDS or on the host's speed.
"""

import pytest
from action_msgs.msg import GoalInfo
from action_msgs.srv import CancelGoal
from fake_rclpy import FakeFuture, SpinExecutor, spin_clock
from toas_planner.path.library import load_curve
from toas_planner.ros import client_tools, execute_client
from toas_planner.ros.execute_client import ExecuteError, execute_path, make_goal


class _ActionClient:
    """Its goals' acceptance is lost; its cancels are answered after the first ``lost_cancels``.

    ``running``: whether the server runs the goal (it accepted it) when the cancel comes.
    """

    def __init__(self, executor, lost_cancels, running):
        self.executor, self.lost_cancels, self.running = executor, lost_cancels, running
        self.goal_ids, self.cancelled_ids = [], []

    def wait_for_server(self, timeout_sec):
        return True

    def send_goal_async(self, goal, feedback_callback=None, goal_uuid=None):
        self.goal_ids.append(bytes(goal_uuid.uuid))
        return FakeFuture(self.executor, None)

    def _cancel_goal_async(self, goal_handle):  # what ClientGoalHandle.cancel_goal_async calls
        self.cancelled_ids.append(bytes(goal_handle.goal_id.uuid))
        # As rcl answers a cancel by id: a running goal goes to CANCELING and is
        # listed; a goal already CANCELING is not cancelable again (terminated).
        response = CancelGoal.Response()
        if not self.running:
            response.return_code = CancelGoal.Response.ERROR_UNKNOWN_GOAL_ID
        elif len(self.cancelled_ids) == 1:
            response.goals_canceling = [GoalInfo(goal_id=goal_handle.goal_id)]
        else:
            response.return_code = CancelGoal.Response.ERROR_GOAL_TERMINATED
        if len(self.cancelled_ids) <= self.lost_cancels:
            return FakeFuture(self.executor, None)  # taken by the server, its reply lost
        return FakeFuture(self.executor, response)


@pytest.fixture
def executor(monkeypatch):
    executor = SpinExecutor()
    spin_clock(monkeypatch, executor, client_tools, execute_client)
    return executor


def _execute(executor, client):
    goal = make_goal(load_curve("diamond"), "bla")
    with pytest.raises(ExecuteError) as raised:
        execute_path(None, executor, goal, server_timeout=10.0, client=client)
    return str(raised.value)


def test_a_lost_acceptance_cancels_the_running_goal_by_its_id(executor):
    client = _ActionClient(executor, lost_cancels=0, running=True)
    message = _execute(executor, client)
    assert "the goal's acceptance" in message and "it was running and is stopping" in message
    assert len(client.goal_ids) == 1 and len(client.goal_ids[0]) == 16
    assert client.cancelled_ids == client.goal_ids


def test_a_cancel_whose_reply_is_lost_is_sent_again_and_its_answer_read_right(executor):
    # The first cancel was taken (the goal is stopping) and its reply lost: the
    # second is answered "terminated", which must not read as "no such goal".
    client = _ActionClient(executor, lost_cancels=1, running=True)
    message = _execute(executor, client)
    assert "an earlier cancel is stopping it" in message, message
    assert client.cancelled_ids == client.goal_ids * 2


def test_a_goal_the_server_never_got_is_cancelled_harmlessly(executor):
    client = _ActionClient(executor, lost_cancels=0, running=False)
    message = _execute(executor, client)
    assert "the server has no such goal: it did not receive it" in message, message
    assert client.cancelled_ids == client.goal_ids


def test_ctrl_c_before_the_acceptance_cancels_the_goal_too(monkeypatch, capsys):
    class Interrupted(SpinExecutor):
        def spin_once(self, timeout_sec):
            super().spin_once(timeout_sec)
            if self.spins == 3 and not client.cancelled_ids:
                raise KeyboardInterrupt  # during the wait for the acceptance

    executor = Interrupted()
    spin_clock(monkeypatch, executor, client_tools, execute_client)
    client = _ActionClient(executor, lost_cancels=0, running=True)
    goal = make_goal(load_curve("diamond"), "bla")
    with pytest.raises(KeyboardInterrupt):
        execute_path(None, executor, goal, server_timeout=10.0, client=client)
    assert client.cancelled_ids == client.goal_ids
    assert "it was running and is stopping" in capsys.readouterr().err


def test_cancels_stop_after_their_deadline_and_say_so(executor):
    client = _ActionClient(executor, lost_cancels=10 ** 9, running=True)
    message = _execute(executor, client)
    assert f"unanswered after {execute_client.CANCEL_TIMEOUT_S:.0f} s" in message, message
    # One every CANCEL_RESEND_S, until CANCEL_TIMEOUT_S.
    expected = execute_client.CANCEL_TIMEOUT_S / execute_client.CANCEL_RESEND_S
    assert expected <= len(client.cancelled_ids) <= expected + 1
    assert set(client.cancelled_ids) == set(client.goal_ids)


class _AcceptingClient(_ActionClient):
    """Accepts its goals at once; their result never comes (a goal running past the timeout)."""

    def send_goal_async(self, goal, feedback_callback=None, goal_uuid=None):
        from rclpy.action.client import ClientGoalHandle

        self.goal_ids.append(bytes(goal_uuid.uuid))
        response = execute_client.ifc.message_class(
            execute_client.ifn.EXECUTE_PATH.type_name).Impl.SendGoalService.Response(accepted=True)
        client = self

        class Handle(ClientGoalHandle):
            def get_result_async(self):
                return FakeFuture(client.executor, None)
        return FakeFuture(self.executor, Handle(self, goal_uuid, response))


def test_a_goal_with_no_result_within_the_timeout_is_cancelled_by_its_id(executor):
    # Found in a hostile-client test: ``toas execute --timeout 3`` exited with
    # "no result after 3 s" while the goal ran on to its end.
    client = _AcceptingClient(executor, lost_cancels=0, running=True)
    cancelled_at = []
    cancel = client._cancel_goal_async

    def timed_cancel(goal_handle):
        cancelled_at.append(executor.spins)
        return cancel(goal_handle)
    client._cancel_goal_async = timed_cancel
    goal = make_goal(load_curve("diamond"), "bla")
    with pytest.raises(ExecuteError) as raised:
        execute_path(None, executor, goal, timeout=3.0, server_timeout=10.0, client=client)
    message = str(raised.value)
    assert message.startswith("no result after 3 s")
    assert "it was running and is stopping" in message
    assert client.cancelled_ids == client.goal_ids
    # The cancel came after the timeout, not before: 3 s of spins at 50 ms.
    assert cancelled_at and cancelled_at[0] >= 3.0 / 0.05
