"""A schedule longer than the sample bound fails before it is sampled, naming where.

Found on hold-out seed 4003's long_02: the repairs took one 34 mm segment
near a joint-path singularity down to 6.5e-7 m/s, a 52,559 s schedule, and
sampling it raised MemoryError (allocating 722 MiB for one of its arrays)
out of ``plan()`` instead of a result. ``repair._too_long`` checks the
schedule's samples against ``PlanRequest.max_samples`` (else
``repair.SCHEDULE_MAX_SAMPLES``) first.
"""

import math
from types import SimpleNamespace

import pytest

from toas_planner.path.suite import suite_path
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.planner.api import PlanRequest, PlanStatus, least_duration, plan
from toas_planner.planner.planner_config import load_planner_defaults
from toas_planner.planner.repair import SCHEDULE_MAX_SAMPLES, _too_long


def _schedule(durations, lengths, v_peaks):
    segs = tuple(SimpleNamespace(duration=d, length=length, profile=SimpleNamespace(v_peak=v))
                 for d, length, v in zip(durations, lengths, v_peaks))
    return SimpleNamespace(segments=segs, duration=float(sum(durations)))


def test_the_longest_segment_is_named_with_its_place_and_speed():
    problem = SimpleNamespace(max_samples=None, ts=0.005,
                              boundaries_s=[0.0, 0.5, 0.534, 1.0])
    slow = _schedule([2.0, 52521.08, 3.0], [0.5, 0.034, 0.466], [0.2, 6.47e-7, 0.2])
    message, where = _too_long(problem, slow)
    assert where == 0.5
    assert message.startswith(f"the schedule takes 52526.1 s, 1.05052e+07 samples of 5 ms, "
                              f"more than max_samples = {SCHEDULE_MAX_SAMPLES}: segment 1 "
                              f"(s = 0.5000 .. 0.5340 m) takes 52521.1 s at up to 6.47e-07 m/s")
    # Within the bound it is sampled; the request's own bound replaces the default.
    at_bound = _schedule([(SCHEDULE_MAX_SAMPLES - 1.5) * 0.005], [1.0], [0.1])
    assert _too_long(SimpleNamespace(max_samples=None, ts=0.005, boundaries_s=[0.0, 1.0]),
                     at_bound) == ("", None)
    tight = SimpleNamespace(max_samples=100, ts=0.005, boundaries_s=[0.0, 1.0])
    assert "max_samples = 100" in _too_long(tight, _schedule([0.5], [1.0], [2.0]))[0]
    assert _too_long(tight, _schedule([0.49], [1.0], [2.0])) == ("", None)


@pytest.mark.parametrize("method", ["toas", "bla", "toas_paper"])
def test_a_plan_whose_schedule_exceeds_max_samples_fails_as_infeasible(method):
    # max_samples just above what the trial profile needs (so the request is
    # not refused up front), below what the joint limits make the schedule
    # take. A smooth path: one cut at corners is bounded per piece.
    path = suite_path("random_14")
    curve = path.curve
    ee = load_planner_defaults().end_effector[path.limits]
    least, _ = least_duration(ArcLengthPath(curve).length, 0.0, 0.0, ee)
    bound = math.ceil(least / 0.005) + 2
    result = plan(PlanRequest(curve=curve, method=method, limits=path.limits,
                              max_samples=bound))
    assert result.status is PlanStatus.INFEASIBLE, result.message
    assert "the schedule takes" in result.message and f"max_samples = {bound}" in result.message
    full = plan(PlanRequest(curve=curve, method=method, limits=path.limits))
    assert full.ok and full.trajectory.n_samples > bound
