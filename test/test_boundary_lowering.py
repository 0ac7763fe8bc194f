"""Lowering a boundary speed that makes a neighbouring segment creep.

:func:`toas_planner.planner.boundary_raise.raise_boundary_speeds` with
``lower`` (:func:`~toas_planner.planner.boundary_raise.lowering_speeds`)
replans a pair through a lower boundary speed where a segment is slow.
Here the segment planner is an oracle: symmetric S-curves under constant
limits, whose acceleration bound drops (a creep) where the left segment
ends above a seeded speed, so which speed is faster is known. The
lowering speeds are compared with a naive scan of the limit's samples; an
integration test on a generated suite path checks the whole planner.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.path.suite import suite_path
from toas_planner.planner import boundary_raise
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.boundary_raise import lowering_speeds, raise_boundary_speeds
from toas_planner.planner.schedule import chain_segments
from toas_planner.scurve import plan_symmetric

J_MAX = 2.0
A_MAX = 0.5
V_MAX = 0.6


def _naive_lowering(b, s, v_lim, scale):
    """The least limit sample over each boundary's two half segments, sample by sample."""
    out = np.full((2, b.size), np.inf)
    for k in range(1, b.size - 1):
        halves = ((0.5 * (b[k - 1] + b[k]), b[k]), (b[k], 0.5 * (b[k] + b[k + 1])))
        for row, (lo, hi) in enumerate(halves):
            inside = [v for x, v in zip(s, v_lim) if lo <= x <= hi]
            if inside:
                out[row, k] = scale * min(inside)
    return out


@pytest.mark.parametrize("seed", range(20))
def test_lowering_speeds_are_the_least_limit_of_each_half_segment(seed):
    rng = np.random.default_rng([20261217, seed])
    m = int(rng.integers(2, 9))
    b = np.concatenate([[0.0], np.cumsum(rng.uniform(0.001, 0.2, m))])
    # A grid with repeated points and some boundaries on it, as the VLC's.
    s = np.sort(np.concatenate([rng.uniform(0.0, b[-1], int(rng.integers(5, 400))), b[1:-1],
                                b[1:-1][: m // 2]]))
    v_lim = rng.uniform(0.01, 0.5, s.size)
    got = lowering_speeds(b, s, v_lim, 0.98)
    assert got.shape == (2, b.size)
    np.testing.assert_array_equal(got, _naive_lowering(b, s, v_lim, 0.98))
    assert np.all(got[:, 0] == np.inf) and np.all(got[:, -1] == np.inf)


def _creep_oracle(v_creep, creep_factor, calls=None):
    """Symmetric S-curves; segment 0 ending above ``v_creep`` gets ``creep_factor`` of A_MAX."""
    def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
        if calls is not None:
            calls.append((i, v_start, v_end))
        a = min(a_acc, a_dec)
        if i == 0 and v_end > v_creep * (1 + 1e-12):
            a = creep_factor * a
        result = plan_symmetric(length, v_start, v_end, V_MAX, a, J_MAX)
        if not result.ok:
            return SimpleNamespace(ok=False, profile=None, profile_type=None,
                                   message="refused", status="refused")
        return result
    return plan_segment


def _lower(b, row, k, v):
    lower = np.full((2, b.size), np.inf)
    lower[row, k] = v
    return lower


def test_a_boundary_that_makes_its_left_segment_creep_is_lowered_where_faster():
    b = np.array([0.0, 0.3, 0.45])
    request = np.array([0.0, 0.2, 0.0])
    plan_segment = _creep_oracle(0.15, 0.3)
    before = chain_segments(b, request, plan_segment, A_MAX, A_MAX, J_MAX)
    assert before.ok and before.segments[0].duration * before.segments[0].profile.v_peak >= (
        boundary_raise.LOWER_SLOWER * before.segments[0].length)
    after = raise_boundary_speeds(before, request, plan_segment, J_MAX,
                                  lower=_lower(b, 0, 1, 0.15))
    assert after is not before and after.ok
    left, right = after.segments
    assert left.v_end == pytest.approx(0.15, abs=1e-12)
    assert right.v_start == pytest.approx(left.profile.v_end, rel=1e-9)
    assert right.v_end == pytest.approx(before.segments[1].v_end, abs=1e-12)
    # The same pair planned directly at the lower speed (a second computation).
    direct = [plan_segment(0, 0.3, 0.0, 0.15, A_MAX, A_MAX),
              plan_segment(1, 0.15, float(left.profile.v_end), 0.0, A_MAX, A_MAX)]
    assert after.duration == pytest.approx(sum(r.profile.duration for r in direct), rel=1e-12)
    assert after.duration < before.duration - 0.4


def test_a_lowering_that_is_not_faster_leaves_the_schedule():
    b = np.array([0.0, 0.3, 0.45])
    request = np.array([0.0, 0.2, 0.0])
    # No creep: a lower boundary only slows the pair down.
    plan_segment = _creep_oracle(np.inf, 1.0)
    before = chain_segments(b, request, plan_segment, A_MAX, A_MAX, J_MAX)
    assert before.ok
    assert raise_boundary_speeds(before, request, plan_segment, J_MAX,
                                 lower=_lower(b, 0, 1, 0.1)) is before


def test_no_lowering_is_tried_where_neither_segment_is_slow(monkeypatch):
    b = np.array([0.0, 0.3, 0.45])
    request = np.array([0.0, 0.2, 0.0])
    calls = []
    plan_segment = _creep_oracle(0.15, 0.3, calls)
    before = chain_segments(b, request, plan_segment, A_MAX, A_MAX, J_MAX)
    # Both segments count as fast when the bar is above their slowness.
    slowness = max(seg.duration * seg.profile.v_peak / seg.length for seg in before.segments)
    monkeypatch.setattr(boundary_raise, "LOWER_SLOWER", 1.01 * slowness)
    calls.clear()
    assert raise_boundary_speeds(before, request, plan_segment, J_MAX,
                                 lower=_lower(b, 0, 1, 0.15)) is before
    assert calls == []


def test_a_half_segment_that_does_not_bound_its_segment_is_not_tried():
    # The left segment brakes into the boundary (it does not run into it from
    # below) and the right one speeds up out of it: neither half's limit
    # holds the boundary down, so nothing is planned.
    b = np.array([0.0, 0.3, 0.45, 0.6])
    request = np.array([0.0, 0.05, 0.2, 0.0])
    calls = []
    plan_segment = _creep_oracle(0.0, 0.3, calls)
    before = chain_segments(b, request, plan_segment, A_MAX, A_MAX, J_MAX)
    assert before.ok
    lower = np.full((2, b.size), np.inf)
    lower[1, 1] = 0.04  # boundary 1: the right segment rises out of it
    calls.clear()
    after = raise_boundary_speeds(before, request, plan_segment, J_MAX, lower=lower)
    assert not any(c[0] == 0 and c[2] < 0.05 - 1e-12 for c in calls)
    assert after.segments[1].v_start >= before.segments[1].v_start - 1e-12


def test_lower_of_the_wrong_shape_is_refused():
    b = np.array([0.0, 0.3, 0.45])
    plan_segment = _creep_oracle(np.inf, 1.0)
    before = chain_segments(b, np.array([0.0, 0.2, 0.0]), plan_segment, A_MAX, A_MAX, J_MAX)
    with pytest.raises(ValueError, match="lower"):
        raise_boundary_speeds(before, np.array([0.0, 0.2, 0.0]), plan_segment, J_MAX,
                              lower=np.full(3, np.inf))


@pytest.mark.integration
def test_toas_on_a_suite_path_whose_boundary_makes_a_segment_creep_is_faster(monkeypatch):
    """near_cusp_02 of the path suite: TOAS with the lowering against TOAS without it.

    Measured: 3.775 s without (its first 46 mm alone took 0.80 s), 3.53 s
    with; the optimum takes 3.38 s.
    """
    case = suite_path("near_cusp_02")
    request = PlanRequest(curve=case.curve, method="toas", limits=case.limits)
    lowered = plan(request)
    monkeypatch.setattr(boundary_raise, "LOWER_SLOWER", np.inf)
    unlowered = plan(request)
    assert lowered.status is PlanStatus.SUCCESS, lowered.message
    assert unlowered.status is PlanStatus.SUCCESS, unlowered.message
    # plan() verified every 5 ms sample (finite differences and analytic rates).
    assert lowered.diagnostics.verification is not None and lowered.diagnostics.verification.ok
    assert lowered.trajectory.duration < unlowered.trajectory.duration - 0.1
