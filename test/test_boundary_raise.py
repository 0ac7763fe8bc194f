"""Raising the boundary speeds a feasible schedule left below their requests.

:func:`toas_planner.planner.boundary_raise.raise_boundary_speeds` sees the
segment planner as an oracle. Here it is the symmetric S-curve under
constant limits (deterministic, exact) that refuses any segment whose
start or end speed is above a seeded threshold, so the highest feasible
speed of every boundary is known: a brute-force scan over a fine grid of
speeds gives it to compare with, and re-chaining the segments with the
raised speeds as requests (:func:`~toas_planner.planner.schedule.chain_segments`)
is a second computation of the raised schedule's duration. An
integration test on a generated suite path checks the whole planner.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.boundary_raise import RAISE_BELOW, raise_boundary_speeds
from toas_planner.planner.boundary_scan import max_reachable_speed
from toas_planner.planner.schedule import chain_segments
from toas_planner.planner.toas import ToasScheduler
from toas_planner.scurve import plan_symmetric

J_MAX = 2.0
A_MAX = 0.5
V_MAX = 0.6


def _oracle(start_cap, end_cap):
    """Symmetric S-curves, refused above ``start_cap[i]`` / ``end_cap[i]`` (m/s)."""
    calls = []

    def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
        calls.append(i)
        if v_start > start_cap[i] * (1 + 1e-12) or v_end > end_cap[i] * (1 + 1e-12):
            return SimpleNamespace(ok=False, profile=None, profile_type=None,
                                   message="refused", status="refused")
        return plan_symmetric(length, v_start, v_end, V_MAX, min(a_acc, a_dec), J_MAX)
    return plan_segment, calls


def _case(seed):
    """A feasible schedule below its requests, and the oracle's thresholds."""
    rng = np.random.default_rng([20261215, seed])
    while True:  # (the closed-form S-curve fails a few draws: drawn again)
        m = int(rng.integers(3, 7))
        b = np.concatenate([[0.0], np.cumsum(rng.uniform(0.02, 0.12, m))])
        request = np.concatenate([[0.0], rng.uniform(0.05, 0.4, m - 1), [0.0]])
        # Boundary k is refused above a threshold on the segment ending
        # there or the one starting there; the schedule starts below both.
        limit_in = request * rng.uniform(0.3, 1.3, m + 1)
        limit_out = request * rng.uniform(0.3, 1.3, m + 1)
        end_cap = np.concatenate([limit_in[1:m], [np.inf]])
        start_cap = np.concatenate([[np.inf], limit_out[1:m]])
        below = rng.uniform(0.2, 1.0, m + 1)
        low = np.minimum(request, np.minimum(limit_in, limit_out)) * below
        low[0] = low[-1] = 0.0
        plan_segment, _ = _oracle(start_cap, end_cap)
        before = chain_segments(b, low, plan_segment, A_MAX, A_MAX, J_MAX)
        if before.ok:
            return b, request, before, plan_segment, start_cap, end_cap


def _highest_feasible(k, left_start, right_end, b, request, start_cap, end_cap):
    """Brute force: the highest speed at boundary k both neighbours accept (m/s)."""
    # (Within 1 % of the reachable speed the closed-form S-curve may fail
    # its own limit check: such speeds are not counted as feasible.)
    grid = np.linspace(0.0, request[k], 2001)
    for v in grid[::-1]:
        if v > end_cap[k - 1] * (1 + 1e-12) or v > start_cap[k] * (1 + 1e-12):
            continue
        if v <= 0.99 * max_reachable_speed(left_start, b[k] - b[k - 1], A_MAX, J_MAX) and \
                v <= 0.99 * max_reachable_speed(right_end, b[k + 1] - b[k], A_MAX, J_MAX):
            return float(v)
    return 0.0


@pytest.mark.parametrize("seed", range(30))
def test_raised_speeds_are_feasible_faster_and_near_the_highest_feasible(seed):
    b, request, before, plan_segment, start_cap, end_cap = _case(seed)
    after = raise_boundary_speeds(before, request, plan_segment, J_MAX)
    assert after.ok
    assert after.duration <= before.duration
    segs = after.segments
    v = np.array([s.v_start for s in segs] + [segs[-1].v_end])
    # The chain holds: each segment starts where the previous one ended,
    # the path's end speeds are kept, and no boundary is above its request.
    np.testing.assert_allclose([s.v_start for s in segs[1:]], [s.v_end for s in segs[:-1]],
                               rtol=1e-9, atol=1e-12)
    assert v[0] == before.segments[0].v_start
    assert abs(v[-1] - before.segments[-1].v_end) <= 1e-9
    assert np.all(v[1:-1] <= request[1:-1] * (1 + 1e-12))
    assert np.all(v[1:-1] >= np.array([s.v_start for s in before.segments[1:]]) - 1e-12)
    # Applied until nothing rises (one call makes RAISE_PASSES passes; a
    # chain of boundaries each held by the reach of its neighbour rises a
    # step per pass), no boundary is left where the middle of its bracket
    # (from its speed to the highest one its neighbours could reach) is
    # feasible: the bisection starts there. The brute force below is the
    # oracle's thresholds and reach; where it says the middle is feasible,
    # both neighbours planned through it by the oracle itself must show
    # why not (a jerk-limited block from a higher start can need more
    # distance to the same end speed: feasibility is not monotone once the
    # closed form plans exact fits, see test_tss_rounding.py).
    for _ in range(30):
        again = raise_boundary_speeds(after, request, plan_segment, J_MAX)
        if again is after:
            break
        after = again
    assert again is after
    segs = after.segments
    v = np.array([s.v_start for s in segs] + [segs[-1].v_end])
    for k in range(1, len(segs)):
        best = _highest_feasible(k, v[k - 1], v[k + 1], b, request, start_cap, end_cap)
        if v[k] >= RAISE_BELOW * best:
            continue
        top = min(request[k], max_reachable_speed(v[k - 1], b[k] - b[k - 1], A_MAX, J_MAX),
                  max_reachable_speed(v[k + 1], b[k + 1] - b[k], A_MAX, J_MAX))
        middle = 0.5 * (v[k] + top)
        if best < middle + 1e-9:
            continue
        left = plan_segment(k - 1, b[k] - b[k - 1], v[k - 1], middle, A_MAX, A_MAX)
        right = plan_segment(k, b[k + 1] - b[k], middle, v[k + 1], A_MAX, A_MAX)
        through = (left.ok and abs(left.profile.v_end - middle) <= 1e-9 and right.ok
                   and abs(right.profile.v_end - v[k + 1]) <= 1e-9)
        assert not through, (k, v[k], best, top)
    # Each segment is a real motion over its own length between its speeds
    # (its profile integrated at 10 us steps, not its closed form).
    for seg in segs:
        t = np.linspace(0.0, seg.duration, max(2, int(seg.duration / 1e-5)))
        _, v_t, _, _ = seg.profile.evaluate(t)
        assert np.trapezoid(v_t, t) == pytest.approx(seg.length, rel=1e-6)
        assert v_t[0] == pytest.approx(seg.v_start, abs=1e-9)
        assert v_t[-1] == pytest.approx(seg.v_end, abs=1e-9)
    assert after.duration == pytest.approx(sum(s.duration for s in segs), rel=1e-12)


def test_a_schedule_at_its_requests_is_returned_unchanged_without_planning():
    b = np.array([0.0, 0.05, 0.1, 0.2])
    request = np.array([0.0, 0.2, 0.15, 0.0])
    plan_segment, calls = _oracle(np.full(3, np.inf), np.full(3, np.inf))
    before = chain_segments(b, request, plan_segment, A_MAX, A_MAX, J_MAX)
    calls.clear()
    assert raise_boundary_speeds(before, request, plan_segment, J_MAX) is before
    assert calls == []


def test_a_boundary_neither_neighbour_accepts_higher_stays():
    b = np.array([0.0, 0.05, 0.1, 0.2])
    request = np.array([0.0, 0.2, 0.15, 0.0])
    low = np.array([0.0, 0.1, 0.15, 0.0])
    # Segment 0 refuses to end above 0.1 m/s: boundary 1 cannot rise.
    plan_segment, _ = _oracle(np.full(3, np.inf), np.array([0.1, np.inf, np.inf]))
    before = chain_segments(b, low, plan_segment, A_MAX, A_MAX, J_MAX)
    assert raise_boundary_speeds(before, request, plan_segment, J_MAX) is before


@pytest.mark.integration
def test_toas_on_a_suite_path_with_backed_off_boundaries_is_verified_and_faster(monkeypatch):
    """random_14 of the path suite: TOAS with the raise against TOAS without it.

    Measured: 8.065 s without, 7.885 s with (the optimum: 7.19 s), before the
    segment merges; with them the path plans in 7.76 s with the raise and
    7.75 s without (the merges take away the low boundaries the raise
    lifts), so the raise is compared here with the merges off, as it was
    measured (with the searches' first headroom, 0.01; at the limit, as TOAS
    ships, it still pays more than 0.1 s here with the merges off).
    """
    case = suite_path("random_14")
    request = PlanRequest(curve=case.curve, method="toas", limits=case.limits)
    monkeypatch.setattr(ToasScheduler, "merge_neighbours", False)
    raised = plan(request)
    monkeypatch.setattr(ToasScheduler, "raise_boundaries", False)
    unraised = plan(request)
    assert raised.status is PlanStatus.SUCCESS, raised.message
    assert unraised.status is PlanStatus.SUCCESS, unraised.message
    # plan() verified every 5 ms sample (finite differences and analytic rates).
    assert raised.diagnostics.verification is not None and raised.diagnostics.verification.ok
    assert raised.trajectory.duration < unraised.trajectory.duration - 0.1


@pytest.mark.parametrize("a_acc,a_dec", [(0.5, 0.2), (0.2, 0.5), (0.5, 0.5)])
def test_the_raise_passes_shared_reach_is_that_of_each_question(a_acc, a_dec, monkeypatch):
    # The passes keep max_reachable_speed by (speed, length, bound): a
    # segment asked as the right one of a pair (its end speed, its
    # deceleration bound) and as the left one of the next (its start speed,
    # its acceleration bound) with equal speeds and lengths asks two
    # questions. Equal lengths and interior speeds make every such pair; the
    # raised schedule is the one each question answered afresh gives.
    from toas_planner.planner import boundary_raise

    m = 5
    b = np.linspace(0.0, 0.3, m + 1)
    low = np.concatenate([[0.0], np.full(m - 1, 0.05), [0.0]])
    request = np.concatenate([[0.0], np.full(m - 1, 0.4), [0.0]])
    plan_segment, _ = _oracle(np.full(m, np.inf), np.full(m, np.inf))
    before = chain_segments(b, low, plan_segment, a_acc, a_dec, J_MAX)
    assert before.ok
    shared = raise_boundary_speeds(before, request, plan_segment, J_MAX)
    one_pass = boundary_raise._raise_pass

    def fresh(segs, request, plan_segment, j_max, exact_handover=True, reach=None,
              lower=None):
        return one_pass(segs, request, plan_segment, j_max, exact_handover, None, lower)
    monkeypatch.setattr(boundary_raise, "_raise_pass", fresh)
    alone = raise_boundary_speeds(before, request, plan_segment, J_MAX)
    speeds = [[(s.v_start, s.v_end, s.duration) for s in x.segments] for x in (shared, alone)]
    assert speeds[0] == speeds[1]
    assert shared.duration < before.duration
