"""``client_tools.call_service``: its re-send of idempotent requests, on fake clients.

A reply that rmw_fastrtps loses to a client the server has just discovered
is a future that never completes; here it is one by construction, so what
the call does next does not depend on DDS or on the host's speed.
"""

import pytest
from fake_rclpy import FakeFuture as _Future, SpinExecutor as _Executor, spin_clock
from toas_planner.ros import client_tools
from toas_planner.ros.client_tools import call_service


class _Client:
    """A client whose ``lost`` first requests' replies never come; the next are answered.

    ``after``: the spins a reply takes.
    """

    srv_name = "/fake/service"

    def __init__(self, executor, lost, after=0):
        self.executor, self.lost, self.after = executor, lost, after
        self.requests = []

    def wait_for_service(self, timeout_sec):
        return True

    def call_async(self, request):
        self.requests.append(request)
        if len(self.requests) <= self.lost:
            return _Future(self.executor, None)
        return _Future(self.executor, f"reply to request {len(self.requests)}", self.after)


class Refused(Exception):
    pass


def test_a_lost_reply_is_asked_again_and_the_first_reply_returned():
    executor = _Executor()
    client = _Client(executor, lost=2)
    reply = call_service(executor, client, "req", 5.0, "the fake", Refused, resend_after=0.01)
    assert reply == "reply to request 3"
    assert client.requests == ["req"] * 3


def test_a_reply_that_comes_before_resend_after_is_not_asked_again():
    # Answered at the 50th spin: the spins take no time, far under 60 s.
    executor = _Executor()
    client = _Client(executor, lost=0, after=50)
    reply = call_service(executor, client, "req", 120.0, "the fake", Refused, resend_after=60.0)
    assert reply == "reply to request 1"
    assert client.requests == ["req"]
    assert executor.spins == 50


def test_a_slow_reply_is_returned_once_the_request_sent_again_is_answered_too(monkeypatch):
    # A clock of the spins (50 ms each), so "slow" does not depend on the host:
    # the first reply comes at spin 30 (1.5 s), after the re-send at about
    # 1 s; the server answers in order, the second 20 spins after it was sent.
    executor = _Executor()
    spin_clock(monkeypatch, executor, client_tools)

    class Slow(_Client):
        futures = []

        def call_async(self, request):
            self.requests.append(request)
            k = len(self.requests)
            self.futures.append(
                _Future(self.executor, f"reply to request {k}", 30 if k == 1 else 20))
            return self.futures[-1]

    client = Slow(executor, lost=0)
    reply = call_service(executor, client, "req", 120.0, "the fake", Refused, resend_after=1.0)
    assert reply == "reply to request 1"
    assert client.requests == ["req", "req"]
    assert all(f.done() for f in client.futures)  # the second waited for, not left in flight


def test_re_sending_stops_at_the_deadline_with_the_callers_error():
    executor = _Executor()
    client = _Client(executor, lost=10 ** 9)
    with pytest.raises(Refused, match=r"waiting for the fake \(\d+ request\(s\) sent\)"):
        call_service(executor, client, "req", 0.2, "the fake", Refused, resend_after=0.01)


def test_without_resend_a_lost_reply_is_the_callers_error_after_the_deadline():
    executor = _Executor()
    client = _Client(executor, lost=1)
    with pytest.raises(Refused, match="waiting for the fake"):
        call_service(executor, client, "req", 0.05, "the fake", Refused)
    assert client.requests == ["req"]


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_resend_after_must_be_positive(bad):
    client = _Client(_Executor(), lost=0)
    with pytest.raises(ValueError, match="resend_after"):
        call_service(_Executor(), client, "req", 1.0, "the fake", Refused, resend_after=bad)
    assert client.requests == []
