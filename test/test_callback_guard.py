"""A callback that raises must not end a node: the guard logs (throttled), counts, goes on.

Without the guard, rclpy propagates an exception escaping a timer,
subscription or service callback out of ``executor.spin()`` and the node's
process ends (``test_without_the_guard_*`` pin that behaviour of rclpy).
The guarded nodes here (a small one in this process, and the real planner
node and servo bridge with a fault injected by ``nodes/faulty_node.py``)
keep answering their services and publishing, log the traceback once per
throttle period and count the errors in their diagnostics.
"""

import ast
import inspect
import threading
import time
from pathlib import Path

import pytest
from ros_testing import REPO_ROOT, call_service, spin_until, wait_until

from toas_planner.ros.callback_guard import CallbackGuard

FAULTY_NODE = str(REPO_ROOT / "test" / "nodes" / "faulty_node.py")
FAULT = "injected fault for the callback guard test"
POISON = 12345.0
#: Generous bounds for conditions on a loaded machine (nothing waits them out when healthy).
DEADLINE_S = 60.0


class ListLogger:
    """A logger that keeps the messages."""

    def __init__(self):
        self.messages = []

    def error(self, message):
        self.messages.append(message)


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def _fail(*_args):
    raise ZeroDivisionError("division by zero in a callback")


# -- the guard alone --------------------------------------------------------------
def test_errors_are_counted_and_logged_once_per_period_per_callback():
    log, clock = ListLogger(), FakeClock()
    guard = CallbackGuard(log, log_period_s=10.0, clock=clock)
    timer = guard.wrap("timer", _fail)
    other = guard.wrap("other", _fail)
    for k in range(5):
        clock.now = 0.1 * k
        assert timer() is None
    assert guard.errors == 5 and len(log.messages) == 1
    assert "callback timer raised (error 1 of it;" in log.messages[0]
    assert "Traceback" in log.messages[0] and "ZeroDivisionError" in log.messages[0]
    other()  # another callback has a throttle of its own
    assert len(log.messages) == 2
    clock.now = 9.99
    timer()
    assert len(log.messages) == 2
    clock.now = 10.01  # a period after the last logged one
    timer()
    assert len(log.messages) == 3
    assert "error 7 of it, 5 more since the last one logged" in log.messages[2]
    assert guard.counts() == {"timer": 7, "other": 1}
    assert dict(guard.diagnostic_values()) == {
        "callback_errors": "8", "callback_error_counts": "timer: 7; other: 1",
        "last_callback_error": "timer: ZeroDivisionError: division by zero in a callback"}


def test_a_guarded_callback_returns_its_value_and_keeps_its_signature():
    guard = CallbackGuard(ListLogger())

    def with_info(msg, info):
        return msg, info

    guarded = guard.wrap("sub", with_info)
    assert guarded(1, 2) == (1, 2)
    # rclpy passes the message info to a callback whose signature binds two arguments.
    assert list(inspect.signature(guarded).parameters) == ["msg", "info"]
    assert guard.errors == 0


def test_a_guarded_service_answers_its_response_with_the_error():
    from std_srvs.srv import Trigger

    log = ListLogger()
    guard = CallbackGuard(log)
    response = guard.wrap_service("/srv", _fail)(Trigger.Request(), Trigger.Response())
    assert isinstance(response, Trigger.Response)
    assert response.success is False
    assert response.message == "internal error: ZeroDivisionError: division by zero in a callback"
    assert guard.errors == 1 and len(log.messages) == 1


def test_exit_requests_and_a_shut_down_context_pass_through():
    from rclpy.executors import ExternalShutdownException

    running = [True]
    guard = CallbackGuard(ListLogger(), is_running=lambda: running[0])

    def leave():
        raise SystemExit(3)

    def external():
        raise ExternalShutdownException()

    with pytest.raises(SystemExit):
        guard.wrap("exit", leave)()
    with pytest.raises(ExternalShutdownException):
        guard.wrap("external", external)()
    running[0] = False
    with pytest.raises(ZeroDivisionError):
        guard.wrap("late", _fail)()
    assert guard.errors == 0


# -- every node's callbacks are registered through it ------------------------------
#: Registration calls: method name -> index of the callback among the positional arguments.
_REGISTRATIONS = {"create_timer": 1, "create_subscription": 2, "create_service": 2,
                  "subscription": 2, "service": 2, "timer": 2}
#: The node modules: every callback an executor runs goes through a guard.
NODE_MODULES = ("planner_node.py", "servo_bridge_node.py", "live_view.py", "execute_action.py")


@pytest.mark.parametrize("module", NODE_MODULES)
def test_every_timer_subscription_and_service_callback_of_a_node_is_guarded(module):
    path = Path(REPO_ROOT) / "toas_planner" / "ros" / module
    tree = ast.parse(path.read_text(encoding="utf-8"))
    seen = []
    for call in ast.walk(tree):
        if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute)):
            continue
        name, owner = call.func.attr, ast.unparse(call.func.value)
        if name == "action_server":  # rclpy catches what its execute callback raises
            for keyword in call.keywords:
                if keyword.arg in ("goal_callback", "cancel_callback"):
                    value = keyword.value
                    assert isinstance(value, ast.Call) and ast.unparse(value.func).endswith(
                        "guard.wrap"), f"{module}:{call.lineno}: unguarded {keyword.arg}"
                    seen.append(keyword.arg)
            continue
        if name not in _REGISTRATIONS:
            continue
        if owner.rsplit(".", 1)[-1].endswith("guard"):
            seen.append(name)  # the guard's own registration wraps the callback
            continue
        index = _REGISTRATIONS[name]
        assert len(call.args) > index, f"{module}:{call.lineno}: {ast.unparse(call)}"
        callback = call.args[index]
        guarded = (isinstance(callback, ast.Call) and isinstance(callback.func, ast.Attribute)
                   and callback.func.attr in ("wrap", "wrap_service")) or (
            isinstance(callback, ast.Attribute) and callback.attr == "_guarded_command")
        assert guarded, f"{module}:{call.lineno}: unguarded callback in {ast.unparse(call)}"
        seen.append(name)
    assert seen, f"{module}: no registration found (the check looks for the wrong names)"


# -- a node in this process --------------------------------------------------------
class _Spinner:
    """A node spun by a MultiThreadedExecutor on a thread (as the planner node is)."""

    def __init__(self, context, node):
        from rclpy.executors import MultiThreadedExecutor

        self.node = node
        self.executor = MultiThreadedExecutor(num_threads=2, context=context)
        self.executor.add_node(node)
        self.error = None
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception as exc:  # noqa: BLE001 - what ended the spin is the observation
            self.error = exc

    def close(self):
        self.executor.shutdown(timeout_sec=10.0)
        self.thread.join(timeout=10.0)
        self.node.destroy_node()


def _test_node(context, name, guard_period_s, guarded=True, raising_service=False,
               failing_timer=True):
    """A node with a 200 Hz timer that always raises, a ~/ping service, 20 Hz diagnostics."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from std_srvs.srv import Trigger

    node = rclpy.create_node(name, context=context)
    log = ListLogger()
    guard = CallbackGuard(log, node.context.ok, guard_period_s)
    pub = node.create_publisher(DiagnosticArray, f"/{name}/diagnostics", 10)

    def ping(request, response):
        if raising_service:
            raise ZeroDivisionError("division by zero in a service")
        response.success, response.message = True, "pong"
        return response

    def publish():
        status = DiagnosticStatus(name=name, values=[
            KeyValue(key=k, value=v) for k, v in guard.diagnostic_values()])
        pub.publish(DiagnosticArray(status=[status]))

    def maybe(cb):
        return guard.wrap("failing timer", cb) if guarded else cb

    if failing_timer:
        node.create_timer(0.005, maybe(_fail))
    node.create_timer(0.05, guard.wrap("diagnostics", publish))
    node.create_service(Trigger, f"/{name}/ping",
                        guard.wrap_service("ping", ping) if guarded else ping)
    return node, guard, log


def test_a_guarded_node_whose_timer_raises_keeps_serving_publishing_and_counting(
        rclpy_session, ros_node):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_srvs.srv import Trigger

    node, guard, log = _test_node(rclpy_session, "guard_test", guard_period_s=3600.0)
    spinner = _Spinner(rclpy_session, node)
    seen = []
    ros_node.create_subscription(DiagnosticArray, "/guard_test/diagnostics",
                                 lambda m: seen.append({kv.key: kv.value
                                                        for kv in m.status[0].values}), 10)
    try:
        assert wait_until(lambda: guard.errors >= 100 or spinner.error, DEADLINE_S)
        assert spinner.error is None and spinner.thread.is_alive()
        client = ros_node.create_client(Trigger, "/guard_test/ping")
        response = call_service(ros_node, client, Trigger.Request(), timeout=DEADLINE_S,
                                resend_after=5.0)
        assert (response.success, response.message) == (True, "pong")
        assert spin_until(ros_node, lambda: seen and int(seen[-1]["callback_errors"]) >= 100,
                          DEADLINE_S)
        assert seen[-1]["last_callback_error"] == (
            "failing timer: ZeroDivisionError: division by zero in a callback")
        assert spinner.error is None and spinner.thread.is_alive()
        # Hundreds of errors, one traceback in the log (one throttle period).
        assert guard.counts()["failing timer"] >= 100
        assert len(log.messages) == 1, log.messages
        assert "ZeroDivisionError" in log.messages[0] and "Traceback" in log.messages[0]
    finally:
        spinner.close()


def test_a_guarded_service_that_raises_answers_and_the_node_goes_on(rclpy_session, ros_node):
    from std_srvs.srv import Trigger

    node, guard, log = _test_node(rclpy_session, "guard_test_srv", guard_period_s=3600.0,
                                  raising_service=True)
    spinner = _Spinner(rclpy_session, node)
    try:
        client = ros_node.create_client(Trigger, "/guard_test_srv/ping")
        response = call_service(ros_node, client, Trigger.Request(), timeout=DEADLINE_S,
                                resend_after=5.0)
        assert response.success is False
        assert response.message == (
            "internal error: ZeroDivisionError: division by zero in a service")
        assert guard.counts()["ping"] >= 1
        assert spinner.error is None and spinner.thread.is_alive()
    finally:
        spinner.close()


@pytest.mark.parametrize("raising", ["timer", "service"])
def test_without_the_guard_a_raising_callback_ends_the_spin(rclpy_session, ros_node, raising):
    """rclpy's behaviour the guard exists for: the exception leaves ``executor.spin()``."""
    from std_srvs.srv import Trigger

    name = f"unguarded_{raising}"
    node, _, _ = _test_node(rclpy_session, name, 3600.0, guarded=False,
                            raising_service=raising == "service",
                            failing_timer=raising == "timer")
    spinner = _Spinner(rclpy_session, node)
    try:
        if raising == "service":
            client = ros_node.create_client(Trigger, f"/{name}/ping")
            assert client.wait_for_service(timeout_sec=DEADLINE_S)
            futures = []

            def ended():
                if not futures or time.monotonic() - futures[-1][1] > 2.0:
                    futures.append((client.call_async(Trigger.Request()), time.monotonic()))
                return not spinner.thread.is_alive()

            assert spin_until(ros_node, ended, DEADLINE_S)
            assert not any(f.done() for f, _ in futures)  # and no reply was sent
        else:
            spinner.thread.join(timeout=DEADLINE_S)
        assert not spinner.thread.is_alive()
        assert isinstance(spinner.error, ZeroDivisionError)
    finally:
        spinner.close()


# -- the real nodes, a fault injected ----------------------------------------------
def _diagnostics_probe(ros_node, status_name):
    """Subscribe to /diagnostics; return the list of {key: value} of ``status_name``'s status."""
    from toas_planner import interface_names as ifn
    from toas_planner.ros import interfaces as ifc

    seen = []

    def on_diagnostics(msg):
        for status in msg.status:
            if status.name == status_name:
                seen.append({kv.key: kv.value for kv in status.values})

    ifc.subscription(ros_node, ifn.DIAGNOSTICS, on_diagnostics)
    return seen


def _errors(seen):
    return int(seen[-1].get("callback_errors", -1)) if seen else -1


def _publish_until(ros_node, publish, predicate, timeout=DEADLINE_S, every_s=0.5):
    """Publish now and every ``every_s`` until ``predicate()`` (volatile: one may be lost)."""
    last = [-float("inf")]

    def check():
        if predicate():
            return True
        if time.monotonic() - last[0] >= every_s:
            publish()
            last[0] = time.monotonic()
        return False

    return spin_until(ros_node, check, timeout)


def _counts(seen):
    """Return the latest ``callback_error_counts`` as {callback: n}."""
    text = seen[-1].get("callback_error_counts", "") if seen else ""
    return {name: int(n) for name, n in (item.rsplit(": ", 1) for item in text.split("; ")
                                         if item)}


def test_the_planner_node_survives_its_raising_timer_subscription_and_poller(launch_node,
                                                                             ros_node):
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger

    from toas_planner import interface_names as ifn
    from toas_planner.ros import interfaces as ifc

    seen = _diagnostics_probe(ros_node, "toas_planner: command streamer")
    planner = launch_node(FAULTY_NODE, "planner", "--ros-args",
                          "-p", "require_drive_feedback:=false",
                          name="faulty_planner", wait_services=[ifn.PLAN.name, ifn.STOP.name],
                          timeout=120)
    # The first diagnostics tick raised; the next ones publish and count it.
    # The poller's handler of the node's own /diagnostics raised on the first
    # and third message: its second error is counted only if it survived.
    assert spin_until(ros_node, lambda: _counts(seen).get("feedback poller", 0) >= 2
                      or not planner.alive(), DEADLINE_S)
    assert planner.alive(), planner.log()
    assert _counts(seen) == {"diagnostics timer": 1, "feedback poller": 2}, seen[-1]
    assert _errors(seen) == 3
    assert seen[-1]["last_callback_error"] == f"feedback poller: RuntimeError: {FAULT}"
    pub = ifc.publisher(ros_node, ifn.SPEED_SCALE)
    assert _publish_until(ros_node, lambda: pub.publish(Float64(data=POISON)),
                          lambda: _errors(seen) >= 5 or not planner.alive())
    assert planner.alive() and _counts(seen)[ifn.SPEED_SCALE.name] >= 2, planner.log()
    assert seen[-1]["last_callback_error"] == f"{ifn.SPEED_SCALE.name}: RuntimeError: {FAULT}"
    assert planner.alive(), planner.log()
    stop = call_service(ros_node, ifc.client(ros_node, ifn.STOP), Trigger.Request(),
                        timeout=DEADLINE_S, resend_after=5.0)
    assert (stop.success, stop.message) == (False, "nothing to stop")
    # One traceback per callback: three in the log for five or more errors.
    log = planner.log()
    assert log.count(f"RuntimeError: {FAULT}") == 3, log
    assert log.count("callback diagnostics timer raised (error 1 of it;") == 1, log
    assert log.count("callback feedback poller raised (error 1 of it;") == 1, log
    assert log.count(f"callback {ifn.SPEED_SCALE.name} raised (error 1 of it;") == 1, log
    assert planner.alive(), planner.log()


def test_the_servo_bridge_survives_a_raising_subscription(launch_node, ros_node):
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    from toas_planner import interface_names as ifn
    from toas_planner.ros import interfaces as ifc

    seen = _diagnostics_probe(ros_node, "servo_bridge: joint1")
    bridge = launch_node(FAULTY_NODE, "bridge", "--ros-args", "--params-file",
                         str(REPO_ROOT / "config" / "servo_bridge.yaml"), name="faulty_bridge",
                         wait_services=[ifn.ENABLE.name], wait_topics=["/joint_states"])
    assert spin_until(ros_node, lambda: bool(seen), DEADLINE_S), bridge.log()
    pub = ifc.publisher(ros_node, ifn.FORWARD_COMMANDS)
    poisoned = Float64MultiArray(data=[POISON] + [0.0] * 8)
    assert _publish_until(ros_node, lambda: pub.publish(poisoned),
                          lambda: _errors(seen) >= 3 or not bridge.alive())
    assert bridge.alive() and _errors(seen) >= 3, bridge.log()
    assert seen[-1]["last_callback_error"] == (
        f"{ifn.FORWARD_COMMANDS.name}: RuntimeError: {FAULT}")
    assert bridge.alive(), bridge.log()
    enable = call_service(ros_node, ifc.client(ros_node, ifn.ENABLE), Trigger.Request(),
                          timeout=DEADLINE_S, resend_after=5.0)
    assert enable.success, enable.message
    # The diagnostics timer still runs: the drives report Operation Enabled.
    assert spin_until(ros_node, lambda: seen and seen[-1]["state"] == "Operation Enabled",
                      DEADLINE_S), bridge.log()
    log = bridge.log()
    assert log.count(f"RuntimeError: {FAULT}") == 1, log
    assert bridge.alive(), bridge.log()


def test_the_bridge_logs_the_end_of_each_of_its_threads_once(monkeypatch):
    from types import SimpleNamespace

    from diagnostic_msgs.msg import DiagnosticArray

    from toas_planner.ros import servo_bridge_node

    node_class = servo_bridge_node._make_node_class()
    monkeypatch.setattr(servo_bridge_node, "diagnostics_message",
                        lambda *args, **kwargs: DiagnosticArray())

    def failed(text):
        try:
            raise RuntimeError(text)
        except RuntimeError as exc:
            return exc

    log, published = ListLogger(), []
    node = SimpleNamespace(
        bridge=SimpleNamespace(snapshot=lambda: None),
        get_clock=lambda: SimpleNamespace(now=lambda: SimpleNamespace(to_msg=lambda: None)),
        servo=SimpleNamespace(stats=None, error=failed("servo step failed")),
        state_publisher=SimpleNamespace(error=None), _origin_ns=0,
        _diag_pub=SimpleNamespace(publish=published.append), get_logger=lambda: log,
        _guard=CallbackGuard(log), _reported_runners=set())
    for _ in range(3):  # the 10 Hz diagnostics timer
        node_class._publish_diagnostics(node)
    assert len(published) == 3 and len(log.messages) == 1
    assert log.messages[0].startswith("servo thread stopped: RuntimeError('servo step failed')")
    assert "Traceback" in log.messages[0]
    node.state_publisher.error = failed("publish failed")
    for _ in range(3):
        node_class._publish_diagnostics(node)
    assert len(log.messages) == 2
    assert log.messages[1].startswith("joint state publisher thread stopped: RuntimeError(")
