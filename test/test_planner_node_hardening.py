"""Issue 12 against the planner node as a process: no request hangs, exhausts or crashes it.

Every wait is a generous deadline on a condition; reply times are printed
(``pytest -s``) for the record, never asserted.
"""

import time

import numpy as np
import pytest
from geometry_msgs.msg import Point, Quaternion
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st
from bad_requests import diamond, issue_cases, limit_cases
from ros_testing import call_service, spin_until, warm_up, warm_up_plan
from std_srvs.srv import Trigger
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.ros.conversions import plan_request
from toas_planner_interfaces.srv import PlanTrajectory

NODE = "toas_planner.ros.planner_node"
PLAN = "/toas_planner/plan"
STOP = "/toas_planner/stop"
#: Generous deadline for one reply (s).
REPLY_DEADLINE_S = 120.0
#: The node's planning_timeout (s) while fuzzing: it bounds each of the 300
#: replies, and a timeout is one of the answers the fuzz accepts.
FUZZ_PLANNING_TIMEOUT_S = 5.0
#: Seconds without a reply (for a batch: without any new reply) before a
#: request is sent again. A server that answers at once can lose the reply
#: to a client it discovered less than rmw_fastrtps's 100 ms before (see
#: ``ros_testing.call_service``); these requests only plan or are refused,
#: so asking again is safe.
RESEND_AFTER_S = 30.0


def long_zigzag(n_points=1000):
    """A reachable path of about 85 m: seconds of arc length and IK work."""
    points = np.array([[0.7, 0.12 * (-1) ** i, 1.0 + 0.1 * np.sin(0.37 * i)]
                       for i in range(n_points)])
    degree = 3
    knots = np.concatenate([[0.0] * (degree + 1),
                            np.linspace(0.0, 1.0, n_points - degree + 1)[1:-1],
                            [1.0] * (degree + 1)])
    return plan_request(NurbsCurve(degree, knots, points, np.ones(n_points)), "bla")


def _launch(launch_node, tmp_path, *params):
    args = ["--ros-args", "-p", f"bag_directory:={tmp_path / 'bags'}"]
    for param in params:
        args += ["-p", param]
    return launch_node(NODE, *args, wait_services=[PLAN, STOP])


@pytest.fixture
def planner(launch_node, tmp_path):
    # The test default planning_timeout (conftest): these tests compare
    # answers, and a loaded machine must not turn a plan into a timeout.
    return _launch(launch_node, tmp_path)


def timed_call(node, client, request, timeout=REPLY_DEADLINE_S):
    begin = time.monotonic()
    response = call_service(node, client, request, timeout=timeout, resend_after=RESEND_AFTER_S)
    return response, time.monotonic() - begin


def test_every_case_of_the_issue_is_answered_with_a_reason(planner, ros_node):
    client = ros_node.create_client(PlanTrajectory, PLAN)
    rows = []
    for name, request, expected in issue_cases() + limit_cases():
        response, elapsed = timed_call(ros_node, client, request)
        rows.append((name, elapsed, response.success, response.message[:110]))
        assert "internal error" not in response.message, (name, response.message)
        assert len(response.message) < 1000, name
        if expected is not None:
            assert not response.success, name
            assert expected in response.message, (name, response.message)
        elif name == "weights_1e-300":
            # Uniform weights: a plain B-spline on the diamond's control points.
            assert response.success, response.message
        else:
            # Cusps and degenerate ends: planned or refused with a reason,
            # decided by the planner, never an internal error.
            assert response.success or ":" in response.message, (name, response.message)
        assert planner.alive(), planner.log()
    good, elapsed = timed_call(ros_node, client, diamond())
    rows.append(("diamond afterwards", elapsed, good.success, good.message[:110]))
    print("\ncase | reply time (s) | success | message")
    for row in rows:
        print(f"{row[0]} | {row[1]:.3f} | {row[2]} | {row[3]}")
    assert good.success, good.message


def test_planning_past_its_deadline_times_out_and_stop_answers_meanwhile(
        launch_node, tmp_path, ros_node):
    # 20 s: the long path needs minutes of CPU (over 370 s measured before it
    # was stopped), the diamond afterwards a fraction of a second, even on a
    # loaded machine.
    _launch(launch_node, tmp_path, "planning_timeout:=20.0")
    client = ros_node.create_client(PlanTrajectory, PLAN)
    stop = ros_node.create_client(Trigger, STOP)
    # Both clients discovered first: ~/stop answers at once (see ros_testing.warm_up).
    warm_up_plan(ros_node, client)
    idle = warm_up(ros_node, stop, Trigger.Request())
    assert idle.message == "nothing to stop", idle.message
    began = time.monotonic()
    slow = client.call_async(long_zigzag())
    stopped = stop.call_async(Trigger.Request())
    # ~/stop is served by the executor while the worker plans.
    assert spin_until(ros_node, stopped.done, REPLY_DEADLINE_S)
    assert not slow.done(), "the long plan finished before ~/stop was answered"
    assert stopped.result().message == "nothing to stop"
    assert spin_until(ros_node, slow.done, REPLY_DEADLINE_S)
    reply = slow.result()
    print(f"\nlong path: {time.monotonic() - began:.3f} s -> {reply.message}")
    assert not reply.success
    assert reply.message.startswith("timeout:"), reply.message
    good, elapsed = timed_call(ros_node, client, diamond())
    print(f"diamond afterwards: {elapsed:.3f} s -> {good.message}")
    assert good.success, good.message


def _distinct_requests():
    """Ten different requests (method, seed, speeds) of the diamond."""
    out = []
    for i, method in enumerate(["bla", "tss", "tmp", "toas", "bla",
                                "toas", "tss", "bla", "tmp", "toas"]):
        out.append(diamond(method, seed=i + 1, end_velocity=0.01 * (i % 3)))
    return out


def _positions(response):
    return np.array([p.positions for p in response.trajectory.points])


def _answers(ros_node, clients, requests, sends):
    """Return a reply to each of the twenty requests, re-sending lost ones.

    ``sends[i]``: the futures of request ``i`` (``requests[i % 10]`` on
    ``clients[i % 4]``). A reply to a client the server discovered less
    than rmw_fastrtps's 100 ms before can be lost (see ``RESEND_AFTER_S``).
    The node answers a queued request every plan's time (a fraction of a
    second, seconds on a loaded host): after ``RESEND_AFTER_S`` without
    any new reply it is most likely idle, so a request still unanswered
    lost its reply. Each is sent again then, but only once per new reply
    seen (a plan stalled past ``RESEND_AFTER_S`` does not pile them up),
    and only while fewer than ``plan_queue_depth`` (32) are outstanding;
    a "busy" reply does not answer a request.
    """
    def answered(f):
        return f.done() and not f.result().message.startswith("busy")

    def replies():
        return sum(answered(f) for futures in sends for f in futures)

    def done(i):
        return any(answered(f) for f in sends[i])

    sent_at = [[-1] for _ in range(20)]  # replies seen when each send was made
    deadline = time.monotonic() + 3.0 * REPLY_DEADLINE_S
    while not all(done(i) for i in range(20)):
        assert time.monotonic() < deadline, \
            f"requests {[i for i in range(20) if not done(i)]} not answered"
        seen = replies()
        if spin_until(ros_node, lambda: replies() > seen or all(done(i) for i in range(20)),
                      RESEND_AFTER_S):
            continue
        outstanding = sum(not f.done() for futures in sends for f in futures)
        for i in range(20):
            if not done(i) and sent_at[i][-1] < seen and outstanding < 32:
                sends[i].append(clients[i % 4].call_async(requests[i % 10]))
                sent_at[i].append(seen)
                outstanding += 1
    return [next(f for f in sends[i] if answered(f)).result() for i in range(20)]


def test_twenty_concurrent_requests_are_all_answered_as_sequential_ones(planner, ros_node):
    requests = _distinct_requests()
    clients = [ros_node.create_client(PlanTrajectory, PLAN) for _ in range(4)]
    for client in clients:
        assert client.wait_for_service(timeout_sec=30)
    sends = [[clients[i % 4].call_async(requests[i % 10])] for i in range(20)]
    concurrent = _answers(ros_node, clients, requests, sends)
    # The twenty themselves fit the queue: none of them was refused (only a
    # re-sent one could meet a full queue, and _answers passes over those).
    refused = [i for i in range(20) if sends[i][0].done()
               and sends[i][0].result().message.startswith("busy")]
    assert not refused, refused
    for i, response in enumerate(concurrent):
        assert "busy" not in response.message and "internal" not in response.message, \
            (i, response.message)
    for i, request in enumerate(requests):
        sequential = call_service(ros_node, clients[0], request, timeout=REPLY_DEADLINE_S)
        for response in (concurrent[i], concurrent[i + 10]):
            assert response.success == sequential.success, (i, response.message)
            assert response.duration == sequential.duration, i
            np.testing.assert_array_equal(_positions(response), _positions(sequential))


def test_beyond_the_queue_depth_requests_are_refused_at_once_and_none_is_lost(
        launch_node, tmp_path, ros_node):
    _launch(launch_node, tmp_path, "plan_queue_depth:=2")
    client = ros_node.create_client(PlanTrajectory, PLAN)
    # The refusals come at once: the client is discovered first (see ros_testing.warm_up).
    warm_up_plan(ros_node, client)
    futures = [client.call_async(diamond("toas", seed=i + 1)) for i in range(8)]
    order = []

    def all_done():
        # Replies of planned requests come a plan's time apart, far more
        # than one spin, so the order seen here is the order of arrival.
        order.extend(i for i, f in enumerate(futures) if f.done() and i not in order)
        return len(order) == len(futures)

    # (Under pytest-timeout's 600 s, so a lost reply fails here with its message.)
    assert spin_until(ros_node, all_done, 4 * REPLY_DEADLINE_S), \
        f"requests {[i for i in range(8) if i not in order]} not answered"
    replies = [f.result() for f in futures]
    accepted = [i for i, r in enumerate(replies) if r.success]
    refused = [i for i, r in enumerate(replies) if not r.success]
    assert len(accepted) >= 2, [r.message for r in replies]
    assert refused, "eight requests at once never filled a queue of two"
    for i in refused:
        assert replies[i].message.startswith("busy: queue full"), replies[i].message
    # The queued ones are answered in the order they were sent.
    assert [i for i in order if i in accepted] == accepted


# -- fuzz --------------------------------------------------------------------------

_FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e300, 1e-9, 0.5, 1.0]))


@st.composite
def _mutated_request(draw):
    request = diamond(draw(st.sampled_from(["bla", "tmp", "tss", "toas"])))
    for _ in range(draw(st.integers(0, 3))):
        field = draw(st.sampled_from(["knots", "knot", "point", "points_scale", "weight",
                                      "weights_scale", "degree", "method", "limits",
                                      "start_velocity", "end_velocity", "orientation",
                                      "truncate", "duplicate", "seed"]))
        if field == "knots":
            factor = 10.0 ** draw(st.integers(-320, 320))
            request.knots = [k * factor for k in request.knots]
        elif field == "knot" and request.knots:
            index = draw(st.integers(0, len(request.knots) - 1))
            knots = list(request.knots)
            knots[index] = draw(_FLOATS)
            request.knots = knots
        elif field == "point" and request.control_points:
            point = request.control_points[draw(st.integers(0, len(request.control_points) - 1))]
            setattr(point, draw(st.sampled_from("xyz")), draw(_FLOATS))
        elif field == "points_scale":
            factor = 10.0 ** draw(st.integers(-320, 320))
            request.control_points = [Point(x=p.x * factor, y=p.y * factor, z=p.z * factor)
                                      for p in request.control_points]
        elif field == "weight" and request.weights:
            weights = list(request.weights)
            weights[draw(st.integers(0, len(weights) - 1))] = draw(_FLOATS)
            request.weights = weights
        elif field == "weights_scale":
            factor = 10.0 ** draw(st.integers(-320, 320))
            request.weights = [w * factor for w in request.weights]
        elif field == "degree":
            request.degree = draw(st.integers(0, 2 ** 32 - 1))
        elif field in ("method", "limits"):
            setattr(request, field, draw(st.one_of(
                st.sampled_from(["", "toas", "bla", "tss", "tmp", "toppra", "simulation",
                                 "experiment"]),
                st.text(max_size=2000))))
        elif field in ("start_velocity", "end_velocity"):
            setattr(request, field, draw(_FLOATS))
        elif field == "orientation":
            request.orientation = Quaternion(x=draw(_FLOATS), y=draw(_FLOATS),
                                             z=draw(_FLOATS), w=draw(_FLOATS))
        elif field == "truncate":
            which = draw(st.sampled_from(["knots", "control_points", "weights"]))
            values = list(getattr(request, which))
            setattr(request, which, values[:draw(st.integers(0, len(values)))])
        elif field == "duplicate":
            which = draw(st.sampled_from(["knots", "control_points", "weights"]))
            values = list(getattr(request, which))
            setattr(request, which, values * draw(st.integers(2, 400)))
        elif field == "seed":
            request.seed = draw(st.integers(0, 2 ** 32 - 1))
    return request


def test_fuzzed_requests_are_all_answered_and_the_node_keeps_serving(
        launch_node, tmp_path, ros_node):
    planner = _launch(launch_node, tmp_path, f"planning_timeout:={FUZZ_PLANNING_TIMEOUT_S}")
    client = ros_node.create_client(PlanTrajectory, PLAN)
    assert client.wait_for_service(timeout_sec=30)
    seen = {"count": 0, "success": 0, "max_s": 0.0}

    @seed(12)
    @settings(max_examples=300, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(_mutated_request())
    def check(request):
        response, elapsed = timed_call(ros_node, client, request)
        seen["count"] += 1
        seen["success"] += int(response.success)
        seen["max_s"] = max(seen["max_s"], elapsed)
        assert "internal error" not in response.message, response.message
        assert response.success or response.message, "failure without a reason"
        assert len(response.message) < 2000, len(response.message)

    check()
    print(f"\nfuzz: {seen['count']} requests, {seen['success']} planned, "
          f"slowest reply {seen['max_s']:.3f} s")
    assert seen["count"] >= 300
    assert planner.alive(), planner.log()
    # The node still plans: the diamond succeeds. Under the fuzz's short
    # wall-clock deadline a loaded host may turn it into a timeout, which is
    # an answer too but proves nothing; only then is it asked again.
    for _ in range(5):
        good = call_service(ros_node, client, diamond(), timeout=REPLY_DEADLINE_S)
        if not good.message.startswith("timeout:"):
            break
    assert good.success, good.message
