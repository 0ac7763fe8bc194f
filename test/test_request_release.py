"""The planner node frees a request's control points in bounded chunks, on fake nodes.

No ROS graph: ``PlannerNode._planning_loop``, ``_on_plan`` and ``queue_plan``
and ``ExecutePathServer._goal_response`` run on stand-ins, with the request's
``control_points`` a list that records every deletion. Found in a hostile-client
test: a ``~/plan`` request of 3e6 points, refused for its size while an
execution streamed. When the node dropped it, CPython freed the 3e6 Points in
one C call chain with the interpreter lock held (143-448 ms measured), the
streaming thread sent 261 ms late and the bridge faulted joint8. Dropped
whole, a list records no deletion. These tests judge what the node does with
the list, never a time.
"""

import math
import threading
from collections import deque
from types import SimpleNamespace

import pytest
from geometry_msgs.msg import Point
from rclpy.action import GoalResponse
from toas_planner.ros.conversions import RELEASE_CHUNK, curve_from_request, release_points
from toas_planner.ros.execute_action import ExecutePathServer
from toas_planner.ros.node_config import PlannerNodeConfig
from toas_planner.ros.planner_node import PlannerNode, _PlanJob
from toas_planner_interfaces.action import ExecutePath
from toas_planner_interfaces.srv import PlanTrajectory

#: Points in a request: several chunks, and more than max_control_points (2000).
N_POINTS = 3 * RELEASE_CHUNK + 17


class DeletionLog(list):
    """A list that records how many items each deletion (or clear) removed."""

    def __init__(self, items=()):
        super().__init__(items)
        self.deleted = []
        self.iterations = 0

    def __delitem__(self, index):
        before = len(self)
        super().__delitem__(index)
        self.deleted.append(before - len(self))

    def clear(self):
        self.deleted.append(len(self))
        super().clear()

    def __iter__(self):
        self.iterations += 1
        return super().__iter__()


def _points(n=N_POINTS):
    return DeletionLog(Point(x=0.7, y=1e-6 * i, z=1.0) for i in range(n))


def _request(n=N_POINTS):
    request = PlanTrajectory.Request(degree=3, method="bla")
    request.control_points = _points(n)
    request.knots = [0.0] * 4 + [0.5] * (n - 4) + [1.0] * 4
    request.weights = [1.0] * n
    return request


def assert_freed_in_chunks(points, n=N_POINTS):
    assert len(points) == 0, f"{len(points)} of {n} control points left to be freed at once"
    assert sum(points.deleted) == n
    assert max(points.deleted) <= RELEASE_CHUNK, points.deleted


class _Logger:
    def __init__(self):
        self.lines = []

    def __getattr__(self, level):
        return lambda message: self.lines.append((level, message))


def _planner(depth=4, pending=0):
    """A stand-in planner node: the real config, queue and plan validation, no ROS."""
    node = SimpleNamespace(
        config=PlannerNodeConfig.from_parameters({"plan_queue_depth": depth}),
        joint_limits={"simulation": None, "experiment": None},
        _jobs_ready=threading.Condition(), _jobs=deque(), _deferred={}, _closing=False,
        _pending_jobs=pending, _pending_executes=0, _refusing="", sent=[],
        _streamer=SimpleNamespace(busy=False), errors=[], _stop_calls=0)
    node.get_logger = lambda logger=_Logger(): logger
    node.callback_guard = SimpleNamespace(record=lambda name, exc: node.errors.append(
        (name, exc)))
    node.release_points = lambda message: PlannerNode.release_points(node, message)
    node._queue_full = lambda: PlannerNode._queue_full(node)
    node._answer = lambda *args: PlannerNode._answer(node, *args)
    node._plan = lambda *args: PlannerNode._plan(node, *args)

    def send_response(response, header):
        node.sent.append((response, header))
        node._closing = True  # the loop returns once this job is done

    node._send_response = send_response
    return node


def test_release_points_empties_the_list_a_chunk_at_a_time():
    request = _request()
    points = request.control_points
    assert release_points(request) == N_POINTS
    assert list(request.control_points) == []
    assert_freed_in_chunks(points)
    assert release_points(request) == 0  # a released message releases nothing more


@pytest.mark.parametrize("goal", [False, True], ids=["plan_request", "goal_job"])
def test_the_planning_loop_answers_then_frees_a_refused_requests_points_in_chunks(goal):
    node = _planner(pending=1)
    request = _request()
    points = request.control_points
    replied_with = []
    if goal:
        job = _PlanJob(request, PlanTrajectory.Response(),
                       on_done=lambda job: (replied_with.append(len(points)),
                                            setattr(node, "_closing", True)))
    else:
        job = _PlanJob(request, PlanTrajectory.Response())
        job.header = "header"
    node._jobs.append(job)
    PlannerNode._planning_loop(node)
    if goal:
        assert replied_with == [N_POINTS]  # answered first: the release does not delay it
    else:
        assert [header for _, header in node.sent] == ["header"]
    response = job.response
    assert not response.success
    assert f"request.control_points has {N_POINTS} points" in response.message
    assert list(request.control_points) == []
    assert_freed_in_chunks(points)
    assert node._pending_jobs == 0


def test_the_reply_is_sent_before_the_points_are_freed():
    node = _planner(pending=1)
    request = _request()
    points = request.control_points
    left_at_reply = []
    send = node._send_response
    node._send_response = lambda response, header: (left_at_reply.append(len(points)),
                                                    send(response, header))
    job = _PlanJob(request, PlanTrajectory.Response())
    node._jobs.append(job)
    PlannerNode._planning_loop(node)
    assert left_at_reply == [N_POINTS]
    assert_freed_in_chunks(points)


def test_a_request_refused_for_a_full_queue_is_freed_in_chunks():
    node = _planner(depth=2, pending=2)
    request = _request()
    points = request.control_points
    response = PlannerNode._on_plan(node, request, PlanTrajectory.Response())
    assert not response.success and response.message.startswith("busy: queue full")
    assert_freed_in_chunks(points)
    assert node._pending_jobs == 2 and not node._deferred


def test_a_queued_request_keeps_its_points_until_planned():
    node = _planner(depth=2)
    request = _request()
    PlannerNode._on_plan(node, request, PlanTrajectory.Response())
    assert len(request.control_points) == N_POINTS
    assert request.control_points.deleted == []
    assert node._pending_jobs == 1 and len(node._deferred) == 1


def test_a_goal_refused_for_a_full_queue_is_freed_in_chunks_with_its_request():
    node = _planner(depth=1, pending=1)
    goal = ExecutePath.Goal()
    goal.control_points = _points()
    request = PlanTrajectory.Request()
    request.control_points = goal.control_points  # as ExecutePathServer._plan copies it
    why = PlannerNode.queue_plan(node, request, PlanTrajectory.Response())
    assert why.startswith("busy: queue full")
    assert_freed_in_chunks(goal.control_points)


@pytest.mark.parametrize("answer", [GoalResponse.REJECT, ZeroDivisionError, GoalResponse.ACCEPT])
def test_a_rejected_goal_is_freed_in_chunks_and_an_accepted_one_kept(answer):
    # An _on_goal that raises is a rejection too: the callback guard returns None.
    def on_goal(goal):
        if answer is ZeroDivisionError:
            raise ZeroDivisionError("division by zero in _on_goal")
        return answer

    server = SimpleNamespace(_on_goal=on_goal,
                             node=SimpleNamespace(release_points=release_points))
    goal = ExecutePath.Goal()
    points = goal.control_points = _points()
    if answer is ZeroDivisionError:
        with pytest.raises(ZeroDivisionError):
            ExecutePathServer._goal_response(server, goal)
    else:
        assert ExecutePathServer._goal_response(server, goal) is answer
    if answer is GoalResponse.ACCEPT:
        assert len(goal.control_points) == N_POINTS and points.deleted == []
    else:
        assert_freed_in_chunks(points)


def test_an_oversized_request_is_refused_before_its_points_are_read():
    request = _request()
    with pytest.raises(ValueError, match=f"control_points has {N_POINTS} points"):
        curve_from_request(request, max_control_points=2000)
    assert request.control_points.iterations == 0


def test_the_conversion_reads_every_point_once_and_names_a_non_finite_one():
    n = 50
    request = _request(n)
    request.knots = [0.0] * 4 + [i / (n - 3) for i in range(1, n - 3)] + [1.0] * 4
    curve = curve_from_request(request, max_control_points=n)
    assert request.control_points.iterations == 1
    assert curve.control_points.shape == (n, 3)
    assert curve.control_points[7].tolist() == [0.7, 7e-6, 1.0]
    request.control_points[2].y = math.nan
    with pytest.raises(ValueError, match=r"request.control_points\[2\] must be finite, "
                                         r"got \[0.7, nan, 1.0\]"):
        curve_from_request(request, max_control_points=n)


@pytest.mark.parametrize("chunk", [0, -5, 2.5])
def test_a_chunk_that_would_not_free_in_steps_is_refused(chunk):
    request = _request()
    with pytest.raises(ValueError, match="chunk must be an int >= 1"):
        release_points(request, chunk=chunk)
    assert len(request.control_points) == N_POINTS  # untouched


def test_a_failure_to_free_is_counted_and_the_node_goes_on():
    node = _planner()

    class Unfreeable:
        @property
        def control_points(self):
            raise MemoryError("no memory to free with")
    node.release_points(Unfreeable())  # does not raise
    assert [(name, type(exc)) for name, exc in node.errors] == [
        ("control point release", MemoryError)]


def test_an_execute_callback_frees_its_goals_points_whatever_its_end():
    # A goal with an invalid tolerance ends before it is planned: its Points
    # stayed with rclpy's goal handle (900 s) and went whole at its expiry.
    goal = ExecutePath.Goal()
    points = goal.control_points = _points()
    released = []
    node = SimpleNamespace(release_points=lambda message: released.append(
        release_points(message)), get_logger=lambda: _Logger(),
        controlled_stop=lambda why: None)
    server = SimpleNamespace(node=node, _lock=threading.Lock(), _active=None, _in_flight=1,
                             _run_goal=lambda handle, state, previous: "ended early")
    server._idle = threading.Condition(server._lock)
    handle = SimpleNamespace(request=goal)
    assert ExecutePathServer._execute(server, handle) == "ended early"
    assert released == [N_POINTS] and server._in_flight == 0
    assert_freed_in_chunks(points)
