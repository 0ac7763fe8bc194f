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


def _creep_oracle(v_creep, creep_factor, calls=None, creeper=0, at_end=True, refuse=np.inf):
    """Symmetric S-curves under A_MAX, J_MAX; one segment creeps above a speed.

    Segment ``creeper`` gets ``creep_factor`` of the acceleration bound
    where its end speed (``at_end``, else its start speed) is above
    ``v_creep``; every segment is refused where its start or end speed is
    above ``refuse``.
    """
    def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
        if calls is not None:
            calls.append((i, v_start, v_end))
        a = min(a_acc, a_dec)
        if i == creeper and (v_end if at_end else v_start) > v_creep * (1 + 1e-12):
            a = creep_factor * a
        result = plan_symmetric(length, v_start, v_end, V_MAX, a, J_MAX)
        if not result.ok or max(v_start, v_end) > refuse * (1 + 1e-12):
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


def test_a_right_segment_that_creeps_out_of_its_boundary_lowers_it():
    # The mirror of the left case: segment 1 brakes out of boundary 1 and
    # creeps from any start above 0.15 m/s.
    b = np.array([0.0, 0.15, 0.45])
    request = np.array([0.0, 0.2, 0.0])
    plan_segment = _creep_oracle(0.15, 0.3, creeper=1, at_end=False)
    before = chain_segments(b, request, plan_segment, A_MAX, A_MAX, J_MAX)
    assert before.ok and before.segments[1].v_start > 0.15
    lowered = raise_boundary_speeds(before, request, plan_segment, J_MAX,
                                    lower=_lower(b, 1, 1, 0.15))
    assert lowered is not before
    assert lowered.segments[1].v_start == pytest.approx(0.15, rel=1e-9)
    assert lowered.segments[1].v_end == pytest.approx(before.segments[1].v_end, abs=1e-12)
    assert lowered.duration < before.duration - 0.1


def test_the_lower_of_two_halves_is_the_one_tried():
    b = np.array([0.0, 0.3, 0.45])
    request = np.array([0.0, 0.2, 0.0])
    calls = []
    plan_segment = _creep_oracle(0.15, 0.3, calls)
    before = chain_segments(b, request, plan_segment, A_MAX, A_MAX, J_MAX)
    lower = np.full((2, b.size), np.inf)
    lower[:, 1] = (0.17, 0.12)  # both halves count: segment 0 rises, 1 brakes
    calls.clear()
    after = raise_boundary_speeds(before, request, plan_segment, J_MAX, lower=lower)
    assert (0, 0.0, 0.12) in calls and not any(c[0] == 0 and c[2] == 0.17 for c in calls)
    assert after.segments[0].v_end == pytest.approx(0.12, abs=1e-12)


def test_a_half_segment_that_does_not_hold_its_boundary_down_is_not_tried():
    # Boundary 2: segment 1 brakes into it (from 0.2 down to 0.05 m/s), so
    # the limit over its half does not hold the boundary down; segment 2
    # speeds up out of it, so neither does its half. Nothing is planned
    # through a speed below 0.05 m/s there.
    b = np.array([0.0, 0.3, 0.45, 0.6, 0.9])
    request = np.array([0.0, 0.2, 0.05, 0.2, 0.0])
    calls = []
    plan_segment = _creep_oracle(0.0, 0.3, calls, creeper=1, at_end=False)
    before = chain_segments(b, request, plan_segment, A_MAX, A_MAX, J_MAX)
    assert before.ok
    assert before.segments[1].v_start > before.segments[1].v_end  # brakes into boundary 2
    assert before.segments[2].v_end > before.segments[2].v_start  # speeds up out of it
    lower = np.full((2, b.size), np.inf)
    lower[:, 2] = (0.04, 0.04)
    calls.clear()
    raise_boundary_speeds(before, request, plan_segment, J_MAX, lower=lower)
    assert not any(c[0] == 1 and c[2] < 0.05 - 1e-12 for c in calls)
    assert not any(c[0] == 2 and c[1] < 0.05 - 1e-12 for c in calls)


def test_a_boundary_the_raise_cannot_lift_may_be_lowered():
    # Boundary 1 sits well below its request, so the raise bisects first;
    # every speed above 0.17 m/s is refused, so the raise fails, and the
    # lowering then finds the creep of segment 0 (above 0.15 m/s).
    b = np.array([0.0, 0.3, 0.45])
    request = np.array([0.0, 0.5, 0.0])
    low = np.array([0.0, 0.17, 0.0])
    plan_segment = _creep_oracle(0.15, 0.3, refuse=0.17)
    before = chain_segments(b, low, plan_segment, A_MAX, A_MAX, J_MAX)
    assert before.ok and before.segments[1].v_start < 0.9 * 0.5
    after = raise_boundary_speeds(before, request, plan_segment, J_MAX,
                                  lower=_lower(b, 0, 1, 0.15))
    assert after.segments[0].v_end == pytest.approx(0.15, abs=1e-12)
    assert after.duration < before.duration - 0.1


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
    with; the optimum takes 3.38 s. Both without TOAS's sloped one-block
    profiles (``ToasScheduler.one_block``), which recover most of it on
    their own (session 22: 3.525 s without the lowering, 3.46 s with it),
    and with the searches' first headroom (``ToasScheduler.constraint_margin``
    None: the options' 0.01), as it was measured: at the limit, without the
    one-block profiles, 3.54 s without the lowering and 3.515 s with it.
    """
    from toas_planner.planner.toas import ToasScheduler

    monkeypatch.setattr(ToasScheduler, "one_block", False)
    monkeypatch.setattr(ToasScheduler, "constraint_margin", None)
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


@pytest.mark.integration
def test_the_lowering_still_pays_on_that_path_as_toas_ships(monkeypatch):
    """The same path with TOAS as it ships (its one-block profiles on): still faster.

    Measured (session 22): 3.525 s without the lowering, 3.46 s with it;
    session 23 (the searches at the limit): 3.50 s without, 3.455 s with it.
    """
    case = suite_path("near_cusp_02")
    request = PlanRequest(curve=case.curve, method="toas", limits=case.limits)
    lowered = plan(request)
    monkeypatch.setattr(boundary_raise, "LOWER_SLOWER", np.inf)
    unlowered = plan(request)
    assert lowered.status is PlanStatus.SUCCESS and unlowered.status is PlanStatus.SUCCESS
    assert lowered.diagnostics.verification is not None and lowered.diagnostics.verification.ok
    assert lowered.trajectory.duration < unlowered.trajectory.duration


def test_a_lowering_that_breaks_a_limit_does_not_cost_the_raises(monkeypatch):
    """``repair._raised``: where the schedule with a lowering fails verification, the raises alone.

    Boundary 1 is below its request and can rise; boundary 2 makes
    segment 1 creep and can be lowered. The verification (a stand-in) fails
    every schedule whose boundary 2 was lowered: the raise of boundary 1 is
    then kept without the lowering.
    """
    from toas_planner.planner import repair

    b = np.array([0.0, 0.1, 0.4, 0.55])
    request = np.array([0.0, 0.3, 0.2, 0.0])
    low = np.array([0.0, 0.1, 0.2, 0.0])
    plan_segment = _creep_oracle(0.15, 0.1, creeper=1)
    before = chain_segments(b, low, plan_segment, A_MAX, A_MAX, J_MAX)
    assert before.ok
    v2 = before.segments[2].v_start
    assert v2 > 0.15
    verified = []

    def sampled(problem, schedule):
        lowered = schedule.segments[2].v_start < v2 - 1e-12
        verified.append(lowered)
        motion = SimpleNamespace(duration=round(schedule.duration, 9))
        return motion, None, SimpleNamespace(ok=not lowered)

    monkeypatch.setattr(repair, "_sampled", sampled)
    # The limit: 0.153 m/s over boundary 2's left half (so it is tried at
    # 0.98 * 0.153 m/s, below the creep), far above every speed elsewhere.
    s = np.linspace(0.0, 0.55, 111)
    v_lim = np.where((s >= 0.25) & (s <= 0.4), 0.153, 1.0)
    problem = SimpleNamespace(boundaries_s=b, boundary_scale=0.98, v_start=0.0, v_end=0.0,
                              j_max=J_MAX)
    result = repair.ScheduledMotion(True, "", before, SimpleNamespace(duration=before.duration),
                                    v_lim_s=s, v_lim=v_lim)
    out = repair._raised(problem, result, request, plan_segment, {"woa": 0.0, "output": 0.0})
    assert verified == [True, False]  # with the lowering (refused), then without it
    assert out is not result
    assert out.schedule.segments[1].v_start > 0.1 + 1e-3  # boundary 1 raised
    assert out.schedule.segments[2].v_start == pytest.approx(v2, abs=1e-12)  # 2 not lowered
    # Without the stand-in's refusal the lowering is kept, with the raise.
    monkeypatch.setattr(repair, "_sampled", lambda problem, schedule: (
        SimpleNamespace(duration=schedule.duration), None, SimpleNamespace(ok=True)))
    both = repair._raised(problem, result, request, plan_segment, {"woa": 0.0, "output": 0.0})
    assert both.schedule.segments[2].v_start < v2 - 1e-3
    assert both.schedule.segments[1].v_start > 0.1 + 1e-3
