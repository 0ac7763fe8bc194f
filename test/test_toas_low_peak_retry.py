"""TOAS searches again, with lower block bounds, a segment at rest whose profile peaks low.

A unit check of :func:`toas_planner.planner.toas._low_peak_retried` on a
segment with a joint-like constraint that allows less braking near the stop
than the block's bound (the case it exists for), and a hold-out suite path
(``generate_suite(seed=11)`` polyline_00) planned end to end: TOAS not slower
than BLA there, and every TOAS trajectory within its limits.
"""

import numpy as np
import pytest

from toas_planner.path.suite import suite_path
from toas_planner.planner import toas
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.scurve import SegmentLimits, load_options, plan_asymmetric


def _braking_bound_near_the_stop(length, a_end):
    """Return a path constraint allowing deceleration ``a_end`` (m/s^2) at the segment's end.

    The ratio is ``|a| / a_allowed(x)`` with ``a_allowed`` falling linearly
    from 1.0 m/s^2 at the start to ``a_end`` at ``length``: near the stop the
    path may brake less than the deceleration bound of 1.0 m/s^2.
    """
    def ratio(x, v, a):
        allowed = 1.0 + (a_end - 1.0) * np.clip(np.asarray(x) / length, 0.0, 1.0)
        return np.abs(np.asarray(a)) / allowed
    return ratio


def _limits(length, a_end):
    return SegmentLimits(0.3, 1.0, 1.0, 20.0,
                         path_constraint=_braking_bound_near_the_stop(length, a_end))


@pytest.mark.parametrize("a_end", [0.85, 0.9, 0.95])
def test_the_retry_is_never_slower_is_deterministic_and_keeps_the_segment_limits(a_end):
    length = 0.06
    limits = _limits(length, a_end)
    options = load_options()
    first = plan_asymmetric(length, 0.0, 0.0, limits, options, np.random.default_rng([5, 1]))
    assert first.ok
    v_here = np.array([0.3])
    out = toas._low_peak_retried(first, length, 0.0, 0.0, limits, options, (5, 1), v_here)
    again = toas._low_peak_retried(first, length, 0.0, 0.0, limits, options, (5, 1), v_here)
    assert out.ok and out.profile is not None and first.profile is not None
    # Braking near the stop is bounded below 1.0 m/s^2: the search under the
    # full bound peaks low, and one with a lower bound is faster by > 4 %
    # (measured 12.5 %, 8.7 % and 5.4 %).
    assert out.profile.duration < 0.96 * first.profile.duration
    assert again.profile is not None and again.profile.duration == out.profile.duration
    # The profile kept meets the segment's own limits (not only a lowered bound).
    t = np.linspace(0.0, out.profile.duration, 2001)
    x, v, a, _ = out.profile.evaluate(t)
    assert np.max(_braking_bound_near_the_stop(length, a_end)(x, v, a)) <= 1.0 + 1e-9
    assert np.max(np.abs(a)) <= 1.0 + 1e-9 and np.max(v) <= 0.3 + 1e-9
    assert abs(x[-1] - length) < 1e-9 and abs(v[-1]) < 1e-9


def test_no_retry_where_neither_end_is_at_rest_or_the_peak_is_high():
    length = 0.06
    limits = _limits(length, 0.9)
    options = load_options()
    moving = plan_asymmetric(length, 0.05, 0.05, limits, options,
                             np.random.default_rng([5, 2]))
    assert moving.ok
    # Not at rest: returned as it is, whatever its peak.
    assert toas._low_peak_retried(moving, length, 0.05, 0.05, limits, options, (5, 2),
                                  np.array([0.3])) is moving
    rest = plan_asymmetric(length, 0.0, 0.0, limits, options, np.random.default_rng([5, 3]))
    assert rest.ok and rest.profile is not None
    # A limit at the peak itself: the peak is not low, nothing is searched again.
    assert toas._low_peak_retried(rest, length, 0.0, 0.0, limits, options, (5, 3),
                                  np.array([rest.profile.v_peak])) is rest


@pytest.mark.integration
def test_a_hold_out_path_at_rest_is_not_slower_than_bla_with_the_retry_only(monkeypatch):
    # generate_suite(seed=11) polyline_00: a 6.2 cm piece rest to rest, where
    # the search without the retry peaked at 0.084 m/s (TOAS 1.440 s, BLA 1.435 s,
    # the optimum 1.135 s for the whole path).
    path = suite_path("polyline_00", seed=11)

    def planned(method):
        result = plan(PlanRequest(curve=path.curve, method=method, limits=path.limits))
        assert result.status is PlanStatus.SUCCESS, (method, result.message)
        assert result.diagnostics.violations == 0
        return result.trajectory.duration
    default, bla = planned("toas"), planned("bla")
    assert default <= bla
    # The retry alone: the refinements after the schedule (sloped plateaus,
    # cruise splits, segment merges) also shorten this path without the retry
    # (1.41 s), so they are off for the comparison that shows what the retry does;
    # and the searches keep their first headroom, as it was measured (at the
    # limit, without the refinements, TOAS took 1.435 s with the retry and BLA
    # 1.425 s; as TOAS ships, checked above, it is not slower than BLA).
    monkeypatch.setattr(toas.ToasScheduler, "constraint_margin", None)
    monkeypatch.setattr(toas.ToasScheduler, "slope_plateaus", False)
    monkeypatch.setattr(toas.ToasScheduler, "split_cruises", False)
    monkeypatch.setattr(toas.ToasScheduler, "merge_neighbours", False)
    with_retry = planned("toas")
    monkeypatch.setattr(toas.ToasScheduler, "retry_low_peaks", False)
    without = planned("toas")
    assert with_retry <= bla < without
