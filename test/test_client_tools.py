"""``client_tools.call_service``: its re-send of idempotent requests, on fake clients.

A reply that rmw_fastrtps loses to a client the server has just discovered
is a future that never completes; here it is one by construction, so what
the call does next does not depend on DDS or on the host's speed.
"""

import pytest
from toas_planner.ros.client_tools import call_service


class _Future:
    def __init__(self, result=None):
        self._result = result

    def done(self):
        return self._result is not None

    def result(self):
        return self._result


class _Client:
    """A client whose ``lost`` first requests' replies never come; the next are answered."""

    srv_name = "/fake/service"

    def __init__(self, lost):
        self.lost = lost
        self.requests = []

    def wait_for_service(self, timeout_sec):
        return True

    def call_async(self, request):
        self.requests.append(request)
        if len(self.requests) <= self.lost:
            return _Future()
        return _Future(f"reply to request {len(self.requests)}")


class _Executor:
    def __init__(self):
        self.spins = 0

    def spin_once(self, timeout_sec):
        self.spins += 1


def test_a_lost_reply_is_asked_again_and_the_first_reply_returned():
    client = _Client(lost=2)
    reply = call_service(_Executor(), client, "req", 600.0, "the fake", resend_after=0.01)
    assert reply == "reply to request 3"
    assert client.requests == ["req"] * 3


def test_an_answered_request_is_sent_once():
    client = _Client(lost=0)
    assert call_service(_Executor(), client, "req", 600.0, "the fake",
                        resend_after=0.01) == "reply to request 1"
    assert client.requests == ["req"]


def test_without_resend_a_lost_reply_is_the_callers_error_after_the_deadline():
    class Refused(Exception):
        pass

    client = _Client(lost=1)
    with pytest.raises(Refused, match="waiting for the fake"):
        call_service(_Executor(), client, "req", 0.05, "the fake", Refused)
    assert client.requests == ["req"]


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_resend_after_must_be_positive(bad):
    client = _Client(lost=0)
    with pytest.raises(ValueError, match="resend_after"):
        call_service(_Executor(), client, "req", 1.0, "the fake", resend_after=bad)
    assert client.requests == []
