"""A deferred boundary raise is the raise, run later.

TOAS plans its schedule on the paper's segments with the raise deferred
where a split schedule follows (``schedule_on(..., defer_raise=True)``) and
raises it only when it is the schedule returned. The deferred outcome must
be the unraised one, and its ``raise_pending()`` bit for bit the outcome the
raise gives at once: the segment searches are pure functions of their
inputs (seeded per segment), so running the raise after other schedules
have used the same memo changes nothing.
"""

import numpy as np

from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.toas import ToasScheduler


def _problem(monkeypatch, name):
    """Return the SchedulingProblem that plan() gives TOAS for the suite path ``name``."""
    seen = []
    schedule = ToasScheduler.schedule

    def recording(self, problem):
        seen.append(problem)
        return schedule(self, problem)
    monkeypatch.setattr(ToasScheduler, "schedule", recording)
    case = suite_path(name)
    result = plan(PlanRequest(curve=case.curve, method="toas", limits=case.limits))
    monkeypatch.undo()
    assert result.status is PlanStatus.SUCCESS, result.message
    return seen[0]


def _same_motion(a, b):
    for name in ("t", "s", "sd", "sdd"):
        np.testing.assert_array_equal(getattr(a.motion, name), getattr(b.motion, name))
    for name in ("q", "qd", "qdd"):
        np.testing.assert_array_equal(getattr(a.joints, name), getattr(b.joints, name))


def test_a_deferred_raise_returns_the_unraised_schedule_and_raises_it_when_asked(monkeypatch):
    """random_08 (split segments, boundaries left low that the raise lifts).

    Each schedule gets its own segment planner; the deferred one is raised
    after a third schedule has run on the same planner. (random_14, used
    before TOAS searched at the limits, is raised no more: its raised
    schedule now breaks a limit at a 5 ms sample, and the raise is dropped.)
    """
    problem = _problem(monkeypatch, "random_08")
    toas = ToasScheduler()
    boundaries, caps = toas.boundaries(problem)
    at_once = toas.schedule_on(problem, boundaries, caps)
    monkeypatch.setattr(ToasScheduler, "raise_boundaries", False)
    unraised = toas.schedule_on(problem, boundaries, caps)
    monkeypatch.undo()
    factory = toas.segment_planner(problem)
    deferred = toas.schedule_on(problem, boundaries, caps, factory=factory, defer_raise=True)
    # The memo of the deferred schedule's planner is used by another schedule first.
    coarser = np.concatenate([boundaries[:-1:2], boundaries[-1:]])
    toas.schedule_on(problem, coarser, None, factory=factory)
    assert at_once.ok and unraised.ok and deferred.ok
    assert at_once.raise_pending is None and unraised.raise_pending is None
    assert deferred.raise_pending is not None
    assert at_once.motion.duration < unraised.motion.duration  # the raise matters here
    _same_motion(deferred, unraised)
    raised = deferred.raise_pending()
    assert raised.ok and raised.raise_pending is None
    _same_motion(raised, at_once)
    np.testing.assert_array_equal(raised.boundaries_s, at_once.boundaries_s)
