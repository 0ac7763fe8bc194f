"""``/toas_planner/execute_path`` through the real action interface, across processes.

One servo bridge and one planner node (``preemption: reject``) serve every
test of this module. Each test sends goals with its own rclpy
``ActionClient`` and judges the outcome from the result, the feedback and
the execution's bag read with ``rosbags`` (an independent reader): joint
limits by hand-written finite differences, tool speed by forward
kinematics of the recorded commands. Nothing here depends on wall-clock
margins: every wait is for a condition, with a deadline of tens of seconds.
"""

import functools
import math
import time

import numpy as np
import pytest
from action_msgs.msg import GoalStatus
from ros_testing import call_service, read_bag_with_rosbags, spin_until
from std_msgs.msg import Float64
from test_system import (BRIDGE, BRIDGE_ARGS, BRIDGE_SERVICES, PLAN, PLANNER, PLANNER_PARAMS,
                         Watcher, diamond_request)
from toas_planner import interface_names as ifn
from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.kinematics.robot import RobotModel
from toas_planner.path.library import load_curve
from toas_planner.ros import interfaces as ifc
from toas_planner.ros.conversions import plan_request

ExecutePath = ifc.message_class(ifn.EXECUTE_PATH.type_name)
Result = ExecutePath.Result
SEND_GOAL = f"{ifn.EXECUTE_PATH.name}/_action/send_goal"
#: Relative tolerance of the limit checks (the planner verifies to 1e-6).
REL = 1e-6
TS = 0.005
#: Longest wait for one goal's result (planning + execution + settle), s.
RESULT_TIMEOUT_S = 300.0


@pytest.fixture(scope="module")
def bags(module_launch_node, tmp_path_factory):
    """Start the bridge and the planner once; return the planner's bag directory."""
    bag_dir = tmp_path_factory.mktemp("bags")
    module_launch_node(BRIDGE, *BRIDGE_ARGS, wait_services=BRIDGE_SERVICES,
                       wait_topics=("/joint_states",))
    module_launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                       "-p", f"bag_directory:={bag_dir}", "-p", "preemption:=reject",
                       wait_services=[PLAN, SEND_GOAL])
    return bag_dir


def ready_drives(watcher):
    """Reset a fault and enable the drives; wait until every one is Operation Enabled."""
    assert watcher.wait_drives(lambda s, v: True, timeout=30)
    if any(v["state"] == "Fault" for _, v in watcher.drives().values()):
        assert watcher.trigger("reset_fault").success
        # (The bridge answers once no drive is in Fault; the diagnostics
        # read below come at 10 Hz and may not show it yet.)
        assert watcher.wait_drives(lambda s, v: v["state"] != "Fault", timeout=30)
    if not all(v["state"] == "Operation Enabled" for _, v in watcher.drives().values()):
        reply = watcher.trigger("enable")
        assert reply.success, reply.message
    assert watcher.wait_drives(lambda s, v: v["state"] == "Operation Enabled", timeout=30)


@pytest.fixture
def bus(bags, ros_node):
    """Return (watcher, action client) with every drive Operation Enabled."""
    watcher = Watcher(ros_node)
    ready_drives(watcher)
    return watcher, ready_action_client(ros_node)


def diamond_goal(method="bla", **fields):
    goal = ExecutePath.Goal()
    plan_request(load_curve("diamond"), method, message=goal)
    for name, value in fields.items():
        setattr(goal, name, value)
    return goal


#: Seconds before a warm-up goal, or the request for its result, is sent
#: again; and the most the warm-up waits for the other goals in flight.
WARM_UP_RESEND_S = 5.0
WARM_UP_GRACE_S = 30.0
#: The warm-up's deadline (s): an invalid goal is aborted by its planning in
#: well under a second.
WARM_UP_TIMEOUT_S = 120.0


def _warm_up_result(node, handle):
    """Wait for the result of an accepted warm-up goal, asking again until it comes."""
    results = []
    deadline = time.monotonic() + WARM_UP_TIMEOUT_S
    while not any(r.done() for r in results):
        results.append(handle.get_result_async())
        spin_until(node, lambda: any(r.done() for r in results), WARM_UP_RESEND_S)
        assert any(r.done() for r in results) or time.monotonic() < deadline, \
            "a warm-up goal has no result"


def ready_action_client(node):
    """Return an ``ExecutePath`` action client the server has discovered.

    A goal is accepted at once, and a reply to a client the server
    discovered less than rmw_fastrtps's 100 ms before can be lost (see
    ``ros_testing.call_service``); a goal is not sent twice, so an invalid
    one (accepted, then aborted by its planning) is sent until one is
    accepted (with ``preemption: reject`` a goal meeting another in
    flight is rejected), then the goals sent after it are waited for
    (those before it were answered before it), and each one accepted is
    followed to its result (asked again until it comes: a finished goal's
    result is kept). No warm-up goal is left running when the test's own
    goals come.
    """
    client = ifc.action_client(node, ifn.EXECUTE_PATH)
    assert client.wait_for_server(timeout_sec=30)
    goal = diamond_goal()
    goal.weights = [1.0] * (len(goal.weights) - 1) + [-2.0]
    sent = []
    deadline = time.monotonic() + WARM_UP_TIMEOUT_S

    def accepted():
        return [f.result() for f in sent if f.done() and f.result().accepted]

    while not accepted():
        assert time.monotonic() < deadline, f"no warm-up goal accepted ({len(sent)} sent)"
        sent.append(client.send_goal_async(goal))
        spin_until(node, lambda: bool(accepted()), WARM_UP_RESEND_S)
    first = next(i for i, f in enumerate(sent) if f.done() and f.result().accepted)
    assert spin_until(node, lambda: all(f.done() for f in sent[first:]), WARM_UP_GRACE_S), \
        "warm-up goals still unanswered"
    for handle in accepted():
        _warm_up_result(node, handle)
    return client


class GoalRun:
    """One goal sent through the action client: its handle, feedback and result."""

    def __init__(self, node, client, goal, on_feedback=None):
        self.node = node
        self.feedback = []
        self.handle = None
        self._on_feedback = on_feedback
        sent = client.send_goal_async(goal, feedback_callback=self._feedback)
        assert spin_until(node, sent.done, 60), "goal not answered"
        self.handle = sent.result()
        self._result = self.handle.get_result_async() if self.handle.accepted else None

    def _feedback(self, message):
        self.feedback.append(message.feedback)
        if self._on_feedback is not None and self.handle is not None:
            self._on_feedback(self, message.feedback)

    def wait(self, timeout=RESULT_TIMEOUT_S, judge_drives=True):
        """Return (goal status, result) once the result arrived.

        ``judge_drives`` False: a drive fault is the test's to judge (a halt
        faults moving drives by design), not a sign that the host stalled.
        """
        assert spin_until(self.node, self._result.done, timeout), "no result in time"
        response = self._result.result()
        if response.result.bag and judge_drives:
            # Before any assertion on the outcome: a drive fault after missed
            # frames (HostStalled) also ends the goal aborted.
            no_drive_fault(bag_rows(response.result))
        return response.status, response.result


def bag_rows(result):
    assert result.bag, result.message
    _, rows, _ = read_bag_with_rosbags(result.bag)
    return rows


def commands_of(rows):
    msgs = [msg for topic, _, _, msg in rows if topic == "/joint_commands"]
    return np.array([m.position for m in msgs]), np.array([m.velocity for m in msgs])


def fd_ratios(q, limits):
    """Max |qd|/limit, |qdd|/limit of 5 ms commands (the drives hold the last) and inside."""
    q = np.vstack([q, q[-1:]])
    qd = np.diff(q, axis=0) / TS
    qdd = (q[2:] - 2 * q[1:-1] + q[:-2]) / TS ** 2
    inside = bool(np.all((q >= np.asarray(limits.position_lower) - 1e-9)
                         & (q <= np.asarray(limits.position_upper) + 1e-9)))
    return (float(np.max(np.abs(qd) / np.asarray(limits.velocity))),
            float(np.max(np.abs(qdd) / np.asarray(limits.acceleration))), inside)


#: Runs of one test when the host stalls the stream (see HostStalled).
HOST_STALL_ATTEMPTS = 3


class HostStalled(Exception):
    """The host held the planner's stream past the bridge's late window.

    The bridge then drops those commands as missed frames, the drives
    extrapolate and fault on the step back, as CSP drives do: the run tests
    the host, not the planner, and is repeated (see ``repeat_if_host_stalled``).
    """


def _drive_values(rows):
    for topic, _, _, msg in rows:
        if topic == "/diagnostics":
            for status in msg.status:
                if status.name.startswith("servo_bridge: "):
                    yield {kv.key: kv.value for kv in status.values}


def late_commands(rows):
    """Commands the bridge dropped as late (missed frames) while the bag recorded."""
    late = [int(v["commands_late"]) for v in _drive_values(rows) if "commands_late" in v]
    return max(late) - min(late) if late else 0


def no_drive_fault(rows):
    """Return True when no drive faulted; raise HostStalled when late commands caused it."""
    if not any(v.get("fault_active") == "true" for v in _drive_values(rows)):
        return True
    late = late_commands(rows)
    if late:
        raise HostStalled(f"a drive faulted after the bridge dropped {late} commands sent "
                          f"after its late window")
    return False


def run_repeating_if_host_stalled(watcher, attempt_once):
    """Return ``attempt_once()``; run it again, drives re-enabled, when it raises HostStalled.

    At most ``HOST_STALL_ATTEMPTS`` runs; the test fails when the host stalled
    the stream in every one of them.
    """
    for attempt in range(1, HOST_STALL_ATTEMPTS + 1):
        try:
            return attempt_once()
        except HostStalled as exc:
            print(f"\nrun {attempt} of {HOST_STALL_ATTEMPTS}: {exc}")
            if attempt == HOST_STALL_ATTEMPTS:
                pytest.fail(f"the host stalled the stream in all {attempt} runs: {exc}")
            ready_drives(watcher)
    raise AssertionError("unreachable: the last attempt returns or fails")


def repeat_if_host_stalled(test):
    """Run ``test(bus, ros_node, ...)`` again, drives re-enabled, when it raises HostStalled."""
    @functools.wraps(test)
    def run(bus, ros_node, *args, **kwargs):
        return run_repeating_if_host_stalled(
            bus[0], lambda: test(bus, ros_node, *args, **kwargs))
    return run


def test_invalid_goal_is_aborted_with_the_field_named(bus, ros_node):
    watcher, client = bus
    goal = diamond_goal()
    goal.weights = [1.0] * (len(goal.weights) - 1) + [-2.0]
    run = GoalRun(ros_node, client, goal)
    assert run.handle.accepted  # accepted, then aborted with the planner's reason
    status, result = run.wait()
    assert status == GoalStatus.STATUS_ABORTED
    assert result.status == Result.STATUS_PLANNING_FAILED
    assert "goal.weights" in result.message, result.message
    assert not run.feedback
    # A goal field of its own: named too; so is a per-request limit above the set's.
    status, result = GoalRun(ros_node, client, diamond_goal(speed_scale=1.5)).wait()
    assert result.status == Result.STATUS_PLANNING_FAILED and "goal.speed_scale" in \
        result.message, result.message
    status, result = GoalRun(ros_node, client, diamond_goal(v_max=50.0)).wait()
    assert result.status == Result.STATUS_PLANNING_FAILED and "goal.v_max" in result.message
    # A client's string echoed in the message comes back as sent (found in a
    # hostile-client test: every "request." of the message was rewritten,
    # and a method 'bla.request.v2' came back 'bla.goal.v2').
    for field, kind in (("method", "method"), ("limits", "joint-limit set")):
        goal = diamond_goal(**{field: "bla.request.v2"})
        status, result = GoalRun(ros_node, client, goal).wait()
        assert result.status == Result.STATUS_PLANNING_FAILED
        assert result.message.startswith(f"goal.{field}: unknown {kind} 'bla.request.v2'; "), \
            result.message
    # PlanTrajectory has the same fields, named as request fields.
    request = diamond_request(execute=False)
    request.a_max = -1.0
    response = call_service(ros_node, watcher.plan, request, timeout=120)
    assert not response.success and "request.a_max" in response.message, response.message


@repeat_if_host_stalled
def test_valid_goal_feedback_is_monotone_and_it_succeeds_with_figures(bus, ros_node):
    watcher, client = bus
    run = GoalRun(ros_node, client, diamond_goal())
    assert run.handle.accepted
    status, result = run.wait()
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert result.status == Result.STATUS_SUCCEEDED, result.message
    feedback = run.feedback
    assert len(feedback) >= 2
    arc = np.array([f.arc_length for f in feedback])
    since = np.array([f.time_from_start for f in feedback])
    # Non-decreasing: a stalled stream may send nothing between two feedbacks.
    assert np.all(np.diff(arc) >= 0.0) and np.all(np.diff(since) >= 0.0)
    assert since[-1] > since[0] and arc[-1] > arc[0]
    assert all(0.0 <= f.fraction <= 1.0 and f.path_length == pytest.approx(result.path_length)
               for f in feedback)
    rate = (len(feedback) - 1) / (since[-1] - since[0]) if since[-1] > since[0] else math.nan
    print(f"\nfeedback: {len(feedback)} messages, {rate:.1f} per s of stream time; result: "
          f"{result.message}; planned {result.planned_duration:.3f} s, executed "
          f"{result.execution_time:.3f} s, max path deviation {result.max_path_deviation:.3e} m,"
          f" max tracking error {result.max_tracking_error:.3e} m, lateness p99 "
          f"{result.lateness_p99_ms:.2f} ms")
    assert result.arc_length == pytest.approx(result.path_length, rel=1e-9)
    assert result.execution_time >= result.planned_duration - TS
    assert 0.0 <= result.max_path_deviation < 0.05  # path_tolerance of the node
    assert 0.0 <= result.max_tracking_error < 0.05
    rows = bag_rows(result)
    q, _ = commands_of(rows)
    v, a, inside = fd_ratios(q, load_joint_limits("simulation"))
    assert v <= 1 + REL and a <= 1 + REL and inside
    assert no_drive_fault(rows)
    # The measured deviation in the feedback agrees with the result's maximum.
    measured = [f.path_deviation for f in feedback if not math.isnan(f.path_deviation)]
    assert measured and max(measured) <= result.max_path_deviation + 1e-3


@repeat_if_host_stalled
def test_cancel_mid_run_stops_along_the_path_and_drives_stay_enabled(bus, ros_node):
    watcher, client = bus
    canceled = []

    def cancel_at_30_percent(run, feedback):
        if feedback.fraction > 0.3 and not canceled:
            canceled.append(feedback.arc_length)
            run.handle.cancel_goal_async()

    run = GoalRun(ros_node, client, diamond_goal(), on_feedback=cancel_at_30_percent)
    status, result = run.wait()
    assert canceled, "the run ended before 30 % feedback"
    assert status == GoalStatus.STATUS_CANCELED, result.message
    assert result.status == Result.STATUS_CANCELED
    assert canceled[0] <= result.arc_length < result.path_length
    assert "came to rest at s = " in result.message, result.message
    rows = bag_rows(result)
    q, qd = commands_of(rows)
    v, a, inside = fd_ratios(q, load_joint_limits("simulation"))
    print(f"\ncancel at s = {canceled[0]:.4f} m: came to rest at s = {result.arc_length:.4f} m "
          f"({result.arc_length - canceled[0]:.4f} m later) of {result.path_length:.4f} m; "
          f"stop from the bag: max |qd|/limit {v:.4f}, |qdd|/limit {a:.4f}")
    assert v <= 1 + REL and a <= 1 + REL and inside
    assert np.all(qd[-1] == 0.0)
    assert no_drive_fault(rows)
    assert watcher.wait_drives(lambda s, v: v["state"] == "Operation Enabled"
                               and v["fault_active"] == "false", timeout=30)


def test_halt_mid_run_aborts_the_goal_saying_it_was_halted(bus, ros_node):
    # Found in a hostile-client test: ~/halt during a goal ended it with
    # "goal_tolerance: the tool ended ... m from the path's end", as if the
    # arm had missed the end by itself. It is aborted as ~/stop's is, saying
    # who halted it and where.
    from std_srvs.srv import Trigger

    from ros_testing import warm_up

    watcher, client = bus
    halt = ifc.client(ros_node, ifn.HALT)
    # Idle, a halt is answered "nothing to halt" at once: after this round
    # trip the single halt below is not lost to discovery.
    assert not warm_up(ros_node, halt, Trigger.Request()).success
    halts = []

    # Early in the run and at half speed, so the halt's round trip has the
    # rest of it (seconds) to arrive before the stream's last command: a
    # halt after that finds the run over, and rightly does not call it halted.
    def halt_at_10_percent(run, feedback):
        if feedback.fraction > 0.1 and not halts:
            halts.append((feedback.arc_length, halt.call_async(Trigger.Request())))

    run = GoalRun(ros_node, client, diamond_goal(speed_scale=0.5),
                  on_feedback=halt_at_10_percent)
    status, result = run.wait(judge_drives=False)
    assert halts, "the run ended before 10 % feedback"
    halted_at, reply = halts[0]
    assert spin_until(ros_node, reply.done, 60), "~/halt not answered"
    assert reply.result().success, reply.result().message
    print(f"\nhalt at s = {halted_at:.4f} m: {result.message}")
    assert status == GoalStatus.STATUS_ABORTED, result.message
    assert result.status == Result.STATUS_ABORTED
    assert result.message.startswith("halted: "), result.message
    assert "~/halt" in result.message and "goal_tolerance" not in result.message
    assert result.arc_length < result.path_length


def test_a_halt_while_a_goal_is_planned_keeps_it_from_starting(bus, ros_node):
    # Found in a review: ~/halt while a goal was being planned answered
    # "nothing to halt", and the arm started moving once the plan was ready.
    # A 5.3 m path (its plan takes most of a second of CPU) so the halt, sent
    # once the goal is accepted, comes while it plans; were it to come after
    # the stream started, the goal would end "halted:", also not moving on.
    from std_srvs.srv import Trigger

    from ros_testing import warm_up
    from toas_planner.path.suite import suite_path

    watcher, client = bus
    halt = ifc.client(ros_node, ifn.HALT)
    assert not warm_up(ros_node, halt, Trigger.Request()).success
    goal = ExecutePath.Goal()
    path = suite_path("long_00")
    plan_request(path.curve, "toas", limits=path.limits, message=goal)
    run = GoalRun(ros_node, client, goal)
    assert run.handle.accepted
    reply = halt.call_async(Trigger.Request())
    assert spin_until(ros_node, reply.done, 60), "~/halt not answered"
    print(f"\n~/halt: {reply.result().message}")
    status, result = run.wait(judge_drives=False)
    print(f"goal: {result.message}")
    assert status == GoalStatus.STATUS_ABORTED, result.message
    assert (result.message.startswith("not executed: ~/halt was called after")
            or result.message.startswith("halted: ")), result.message
    if result.message.startswith("not executed"):
        assert reply.result().success, reply.result().message
        assert "no execution asked for before this call starts" in reply.result().message


@repeat_if_host_stalled
def test_speed_override_one_to_03_to_one_holds_the_limits_and_rejects_a_second_goal(
        bus, ros_node):
    watcher, client = bus
    speed = ifc.publisher(ros_node, ifn.SPEED_SCALE)
    assert spin_until(ros_node, lambda: speed.get_subscription_count() > 0, 30)
    steps = []
    second = []

    def override(run, feedback):
        if not steps and feedback.fraction > 0.1:
            steps.append("0.3")
            speed.publish(Float64(data=0.3))
            # Preemption is `reject`: a second goal now is refused at once.
            second.append(client.send_goal_async(diamond_goal()))
        elif steps == ["0.3"] and feedback.speed_scale <= 0.3 + 1e-9:
            steps.append("at 0.3")
        elif steps == ["0.3", "at 0.3"] and feedback.fraction > 0.4:
            steps.append("1")
            speed.publish(Float64(data=1.0))

    run = GoalRun(ros_node, client, diamond_goal(), on_feedback=override)
    status, result = run.wait()
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert steps == ["0.3", "at 0.3", "1"], steps
    scales = np.array([f.speed_scale for f in run.feedback])
    assert scales.min() == pytest.approx(0.3) and scales[-1] == pytest.approx(1.0)
    assert spin_until(ros_node, second[0].done, 60)
    assert not second[0].result().accepted
    rows = bag_rows(result)
    q, qd = commands_of(rows)
    n_plan = len(next(msg for topic, _, _, msg in rows
                      if topic == "/toas_planner/planned_trajectory").points)
    v, a, inside = fd_ratios(q, load_joint_limits("simulation"))
    print(f"\nspeed override 1 -> 0.3 -> 1: {len(q)} commands for {n_plan} planned samples; "
          f"from the bag max |qd|/limit {v:.4f}, |qdd|/limit {a:.4f}")
    assert len(q) > n_plan  # slower part of the way
    assert v <= 1 + REL and a <= 1 + REL and inside
    assert no_drive_fault(rows)


def test_a_goal_while_a_plan_with_execute_is_being_planned_is_rejected(bus, ros_node):
    # Found in a hostile-client test: a goal sent 50 ms after a ~/plan
    # request with execute was accepted under ``preemption: reject`` and
    # stopped that plan's execution. The node says on /diagnostics when an
    # execution is asked for and still being planned; a goal then is refused.
    # (The optimum takes seconds to plan: the window is that long; whether
    # it then executes or times out does not matter here.)
    from ros_testing import warm_up_plan

    watcher, client = bus
    status_name = "toas_planner: command streamer"

    def planner(key):
        entry = watcher.status.get(status_name)
        return None if entry is None else entry[1].get(key)

    warm_up_plan(ros_node, watcher.plan)  # (the request below must not be sent twice)
    planned = watcher.plan.call_async(diamond_request(method="optimal"))
    assert spin_until(ros_node, lambda: planner("execution_requested") == "true", 60), \
        "the plan request never showed as pending with execute"
    sent = client.send_goal_async(diamond_goal())
    assert spin_until(ros_node, sent.done, 60), "goal not answered"
    assert not sent.result().accepted
    assert spin_until(ros_node, planned.done, RESULT_TIMEOUT_S)
    reply = planned.result()
    assert reply.success == reply.message.endswith("executing"), reply.message
    assert spin_until(ros_node, lambda: planner("busy") == "false"
                      and planner("execution_requested") == "false", RESULT_TIMEOUT_S)


@repeat_if_host_stalled
def test_per_request_v_max_caps_the_tool_speed(bus, ros_node):
    watcher, client = bus
    v_max = 0.1  # the simulation set's is 0.2062 m/s
    status, result = GoalRun(ros_node, client, diamond_goal(v_max=v_max)).wait()
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    rows = bag_rows(result)
    q, _ = commands_of(rows)
    planned = next(msg for topic, _, _, msg in rows
                   if topic == "/toas_planner/planned_trajectory")
    q_plan = np.array([p.positions for p in planned.points])
    # At speed scale 1 the stream ends with the plan's own samples (after an
    # approach move, which is a joint move, not on the path).
    np.testing.assert_allclose(q[-len(q_plan):], q_plan, atol=1e-12)
    robot = RobotModel.from_urdf()
    data = robot.make_data()

    def tool_speed(q):
        p = np.array([robot.fk(qk, data)[1] for qk in q])
        return float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1) / TS))

    # The same path planned with the configured limits goes faster than v_max,
    # so the request's v_max is what holds the speed down.
    default = call_service(ros_node, watcher.plan, diamond_request(execute=False), timeout=120)
    assert default.success, default.message
    fast = tool_speed(np.array([p.positions for p in default.trajectory.points]))
    capped = tool_speed(q_plan)
    print(f"\nv_max {v_max} m/s: planned {result.planned_duration:.3f} s, max tool speed "
          f"from the bag {capped:.5f} m/s; configured limits: {default.duration:.3f} s, "
          f"{fast:.5f} m/s")
    assert capped <= v_max * (1 + 1e-6) < fast
    v, a, inside = fd_ratios(q, load_joint_limits("simulation"))
    assert v <= 1 + REL and a <= 1 + REL and inside
