"""TOAS's local back-off: which boundary speed of an unplannable segment is lowered, how far.

The search (:func:`toas_planner.planner.repair._search_backoff`) only sees
the segment planner as a yes/no oracle. Here the oracle is a known
feasible set (a threshold on the start or the end speed, seeded), so a
brute-force scan of the factors gives the highest feasible one to compare
with. An integration test on a generated suite path (random_18, where the
old rule lowered the wrong end seven times) checks the whole loop.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.boundary_scan import max_reachable_speed
from toas_planner.planner.repair import (
    BACKOFF_BISECTIONS, BACKOFF_DEEP_LADDER, BACKOFF_LADDER, _search_backoff)

J_MAX = 2.0
A_MAX = 0.5


def _problem(boundaries, s, v_lim):
    # _search_backoff reads the boundaries, the VLC's grid and the jerk bound.
    return SimpleNamespace(boundaries_s=np.asarray(boundaries, dtype=float),
                           vlc=SimpleNamespace(s=s, v_lim=v_lim), j_max=J_MAX)


def _oracle(feasible):
    calls = []

    def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
        calls.append((v_start, v_end))
        return SimpleNamespace(ok=bool(feasible(v_start, v_end)))
    return plan_segment, calls


def _resolution():
    # The largest gap between ladder steps, halved by every bisection step.
    steps = np.diff(np.concatenate([[1.0], BACKOFF_LADDER]))
    return float(np.max(np.abs(steps))) / 2 ** BACKOFF_BISECTIONS


def _brute_best_factor(feasible_at):
    grid = np.linspace(BACKOFF_LADDER[-1], 1.0, 20001)
    ok = [f for f in grid if feasible_at(f)]
    return max(ok) if ok else None


def _case(rng):
    s = np.linspace(0.0, 0.3, 601)
    v_lim = 0.05 + 0.1 * rng.uniform(0.5, 1.0) * (1.0 + np.sin(20.0 * s + rng.uniform(0, 6)))
    b = np.array([0.0, 0.1, 0.2, 0.3])
    i = 1
    # Both ends below the limit at their boundaries and no dip below them inside.
    inside = (s > b[i]) & (s < b[i + 1])
    floor = float(v_lim[inside].min())
    v0, v1 = floor * rng.uniform(0.3, 1.0, 2)
    return s, v_lim, b, i, float(v0), float(v1)


@pytest.mark.parametrize("seed", range(40))
@pytest.mark.parametrize("blamed", ["start", "end"])
def test_the_blamed_end_is_lowered_to_within_the_search_resolution_of_the_highest_feasible(
        seed, blamed):
    rng = np.random.default_rng([20261215, seed, blamed == "end"])
    s, v_lim, b, i, v0, v1 = _case(rng)
    threshold = float(rng.uniform(BACKOFF_LADDER[-1] + 0.01, 0.99))
    length = b[i + 1] - b[i]
    if blamed == "start":
        def feasible(v_start, v_end):
            return v_start <= threshold * v0 * (1.0 + 1e-12)
    else:
        def feasible(v_start, v_end):
            return v_end <= threshold * v1 * (1.0 + 1e-12)
    plan_segment, calls = _oracle(feasible)
    ceiling = np.full(b.size, np.inf)
    a = np.full(b.size - 1, A_MAX)
    assert _search_backoff(_problem(b, s, v_lim), i, v0, v1, v_lim, plan_segment, ceiling, a, a)
    e = i if blamed == "start" else i + 1
    other = i + 1 if e == i else i
    # Only the blamed end is lowered; the other end and the path's ends keep theirs.
    assert np.isfinite(ceiling[e]) and np.isinf(ceiling[other])
    assert np.isinf(ceiling[0]) and np.isinf(ceiling[-1])
    v_e = v0 if e == i else v1
    found = ceiling[e] / v_e

    # Brute force: the highest factor on a fine grid with which the segment is
    # plannable, the other end brought within one jerk-limited speed change
    # as the scans would.
    def feasible_at(f):
        if e == i:
            return feasible(f * v0, min(v1, max_reachable_speed(f * v0, length, A_MAX, J_MAX)))
        return feasible(min(v0, max_reachable_speed(f * v1, length, A_MAX, J_MAX)), f * v1)
    best = _brute_best_factor(feasible_at)
    assert feasible_at(found)
    assert best - _resolution() - 1e-9 <= found <= best + 1e-9
    # Bounded work: two ends per ladder step, then the bisection.
    assert len(calls) <= 2 * len(BACKOFF_LADDER) + BACKOFF_BISECTIONS


@pytest.mark.parametrize("seed", range(20))
def test_under_a_dip_the_end_nearer_it_goes_below_it(seed):
    rng = np.random.default_rng([20261216, seed])
    s = np.linspace(0.0, 0.3, 601)
    v_lim = np.full(s.size, 0.2)
    b = np.array([0.0, 0.1, 0.2, 0.3])
    i = 1
    x_dip = float(rng.uniform(0.105, 0.195))
    k = int(np.argmin(np.abs(s - x_dip)))
    dip = float(rng.uniform(0.02, 0.05))
    v_lim[k] = dip
    v0, v1 = (float(x) for x in rng.uniform(1.2 * dip, 0.19, 2))

    def feasible(v_start, v_end):
        return min(v_start, v_end) <= dip * (1.0 + 1e-12)
    plan_segment, _ = _oracle(feasible)
    ceiling = np.full(b.size, np.inf)
    a = np.full(b.size - 1, A_MAX)
    assert _search_backoff(_problem(b, s, v_lim), i, v0, v1, v_lim, plan_segment, ceiling, a, a)
    near = i if abs(s[k] - b[i]) <= abs(s[k] - b[i + 1]) else i + 1
    assert np.isfinite(ceiling[near]) and ceiling[near] <= dip
    assert np.isinf(ceiling[2 * i + 1 - near])
    # The first factor already does it, and the bisection goes up from there.
    assert BACKOFF_LADDER[0] * dip <= ceiling[near] <= dip


def test_only_lowering_both_ends_plans_a_segment_under_a_dip_when_neither_alone_does():
    s = np.linspace(0.0, 0.3, 601)
    v_lim = np.full(s.size, 0.2)
    v_lim[300] = 0.03
    b = np.array([0.0, 0.1, 0.2, 0.3])

    def feasible(v_start, v_end):
        return max(v_start, v_end) <= 0.03
    plan_segment, _ = _oracle(feasible)
    ceiling = np.full(b.size, np.inf)
    a = np.full(b.size - 1, A_MAX)
    assert _search_backoff(_problem(b, s, v_lim), 1, 0.1, 0.12, v_lim, plan_segment, ceiling, a, a)
    assert ceiling[1] <= 0.03 and ceiling[2] <= 0.03


def test_nothing_changes_where_no_lowering_helps_or_only_path_ends_border_the_segment():
    s = np.linspace(0.0, 0.3, 601)
    v_lim = np.full(s.size, 0.2)
    b = np.array([0.0, 0.1, 0.2, 0.3])
    a = np.full(b.size - 1, A_MAX)
    never, _ = _oracle(lambda v_start, v_end: False)
    ceiling = np.full(b.size, np.inf)
    assert not _search_backoff(_problem(b, s, v_lim), 1, 0.1, 0.1, v_lim, never, ceiling, a, a)
    assert np.all(np.isinf(ceiling))
    # A single segment: both its ends are the path's, never lowered.
    single = np.array([0.0, 0.3])
    always, calls = _oracle(lambda v_start, v_end: True)
    ceiling = np.full(2, np.inf)
    assert not _search_backoff(_problem(single, s, v_lim), 0, 0.1, 0.1, v_lim, always, ceiling,
                               a[:1], a[:1])
    assert np.all(np.isinf(ceiling)) and not calls
    # The first segment: only its end can go down.
    end_only, _ = _oracle(lambda v_start, v_end: v_end <= 0.05)
    ceiling = np.full(b.size, np.inf)
    assert _search_backoff(_problem(b, s, v_lim), 0, 0.0, 0.1, v_lim, end_only, ceiling, a, a)
    assert np.isinf(ceiling[0]) and ceiling[1] <= 0.05


@pytest.mark.integration
def test_random_18_needs_at_most_three_repairs_and_stays_within_the_limits():
    # The suite path whose segment ending at a VLC minimum made the old
    # rule lower its start seven times (10 repairs in all, 6.105 s).
    path = suite_path("random_18")
    result = plan(PlanRequest(curve=path.curve, method="toas", limits=path.limits))
    assert result.status is PlanStatus.SUCCESS
    assert result.diagnostics.repair_iterations <= 3
    assert result.diagnostics.violations == 0
    assert result.trajectory.duration < 6.105


@pytest.mark.integration
@pytest.mark.parametrize("name, seed", [
    # generate_suite(1005) random_13: a segment needed its start at 0.29 of the
    # failing schedule's speed; the ladder stops at 0.5, so three blind x0.8
    # steps came first (4 repair iterations in all, 41.600 s).
    ("random_13", 1005),
    # generate_suite(1003) near_cusp_03: a segment after the near-cusp passed
    # with its end at 0.67 of its speed, not at 0.95, 0.8 nor 0.5 (4 repair
    # iterations, 22.605 s).
    ("near_cusp_03", 1003)])
def test_a_segment_no_ladder_factor_plans_costs_one_repair_iteration_not_blind_steps(name, seed):
    path = suite_path(name, seed=seed)
    result = plan(PlanRequest(curve=path.curve, method="toas", limits=path.limits))
    assert result.status is PlanStatus.SUCCESS, result.message
    assert result.diagnostics.violations == 0
    assert result.diagnostics.repair_iterations <= 2


@pytest.mark.parametrize("seed", range(20))
def test_without_a_dip_both_ends_go_down_together_only_where_neither_alone_plans_it(seed):
    # A short segment braking hard (as one of generate_suite(seed=3) random_18's): it
    # plans only with a lower start AND a lower end; each end alone fails at every factor.
    rng = np.random.default_rng([20261218, seed])
    s, v_lim, b, i, v0, v1 = _case(rng)
    f0, f1 = (float(x) for x in rng.uniform(BACKOFF_LADDER[-1] + 0.02, 0.97, 2))

    def feasible(v_start, v_end):
        return v_start <= f0 * v0 * (1 + 1e-12) and v_end <= f1 * v1 * (1 + 1e-12)
    plan_segment, calls = _oracle(feasible)
    ceiling = np.full(b.size, np.inf)
    a = np.full(b.size - 1, A_MAX)
    assert _search_backoff(_problem(b, s, v_lim), i, v0, v1, v_lim, plan_segment, ceiling, a, a)
    # Both ends lowered by one factor, feasible, within the search's resolution of the
    # highest common factor that is (the lower of the two thresholds).
    f = ceiling[i] / v0
    assert ceiling[i + 1] / v1 == pytest.approx(f, rel=1e-12)
    assert feasible(ceiling[i], ceiling[i + 1])
    assert min(f0, f1) - _resolution() - 1e-9 <= f <= min(f0, f1) + 1e-9
    assert np.isinf(ceiling[0]) and np.isinf(ceiling[-1])
    # The single ends were each tried at every factor first.
    assert len(calls) <= 3 * len(BACKOFF_LADDER) + BACKOFF_BISECTIONS


@pytest.mark.parametrize("seed", range(10))
def test_where_one_end_alone_plans_it_the_other_keeps_its_speed(seed):
    rng = np.random.default_rng([20261219, seed])
    s, v_lim, b, i, v0, v1 = _case(rng)
    threshold = float(rng.uniform(BACKOFF_LADDER[-1] + 0.01, 0.99))

    def feasible(v_start, v_end):  # the end alone, or both: one end suffices
        return v_end <= threshold * v1 * (1.0 + 1e-12)
    plan_segment, _ = _oracle(feasible)
    ceiling = np.full(b.size, np.inf)
    a = np.full(b.size - 1, A_MAX)
    assert _search_backoff(_problem(b, s, v_lim), i, v0, v1, v_lim, plan_segment, ceiling, a, a)
    assert np.isinf(ceiling[i]) and np.isfinite(ceiling[i + 1])


def _deep_resolution(best):
    # The gap between the deep factors either side of ``best``, halved by
    # every bisection step.
    factors = (1.0,) + BACKOFF_DEEP_LADDER
    k = next(k for k in range(1, len(factors)) if factors[k] <= best + 1e-12)
    return (factors[k - 1] - factors[k]) / 2 ** BACKOFF_BISECTIONS


@pytest.mark.parametrize("seed", range(30))
@pytest.mark.parametrize("blamed", ["start", "end", "both"])
def test_below_the_ladder_one_search_goes_deeper_instead_of_blind_steps(seed, blamed):
    # Hold-out seed 1005's random_13: a segment needing its start at 0.29 of
    # the failing schedule's speed took three blind x0.8 steps (one repair
    # iteration each) before the ladder, which stops at 0.5, found it.
    rng = np.random.default_rng([20261220, seed, ["start", "end", "both"].index(blamed)])
    s, v_lim, b, i, v0, v1 = _case(rng)
    threshold = float(rng.uniform(BACKOFF_DEEP_LADDER[-1] + 0.005, BACKOFF_LADDER[-1] - 0.005))
    length = b[i + 1] - b[i]

    def feasible(v_start, v_end):
        ok_start = v_start <= threshold * v0 * (1.0 + 1e-12)
        ok_end = v_end <= threshold * v1 * (1.0 + 1e-12)
        return {"start": ok_start, "end": ok_end, "both": ok_start and ok_end}[blamed]
    plan_segment, calls = _oracle(feasible)
    ceiling = np.full(b.size, np.inf)
    a = np.full(b.size - 1, A_MAX)
    assert _search_backoff(_problem(b, s, v_lim), i, v0, v1, v_lim, plan_segment, ceiling, a, a)
    assert np.isinf(ceiling[0]) and np.isinf(ceiling[-1])
    if blamed == "both":
        f = ceiling[i] / v0
        assert ceiling[i + 1] / v1 == pytest.approx(f, rel=1e-12)
        assert feasible(ceiling[i], ceiling[i + 1])
        assert threshold - _deep_resolution(threshold) - 1e-9 <= f <= threshold + 1e-9
    else:
        e = i if blamed == "start" else i + 1
        # One end alone passes at a deep factor: the other keeps its speed.
        assert np.isfinite(ceiling[e]) and np.isinf(ceiling[2 * i + 1 - e])
        v_e = v0 if e == i else v1

        def feasible_at(f):
            if e == i:
                return feasible(f * v0, min(v1, max_reachable_speed(f * v0, length, A_MAX,
                                                                    J_MAX)))
            return feasible(min(v0, max_reachable_speed(f * v1, length, A_MAX, J_MAX)), f * v1)
        found = ceiling[e] / v_e
        grid = np.linspace(BACKOFF_DEEP_LADDER[-1], BACKOFF_LADDER[-1], 20001)
        best = max(f for f in grid if feasible_at(f))
        assert feasible_at(found)
        assert best - _deep_resolution(best) - 1e-9 <= found <= best + 1e-9
    # Bounded: the ladder for the single ends and both, then the deep factors
    # for all three, then the bisection.
    assert len(calls) <= (3 * len(BACKOFF_LADDER) + 3 * len(BACKOFF_DEEP_LADDER)
                          + BACKOFF_BISECTIONS)


def test_below_the_deep_ladder_nothing_is_lowered():
    rng = np.random.default_rng([20261221])
    s, v_lim, b, i, v0, v1 = _case(rng)
    floor = 0.5 * BACKOFF_DEEP_LADDER[-1]
    plan_segment, calls = _oracle(lambda v_start, v_end: v_start <= floor * v0)
    ceiling = np.full(b.size, np.inf)
    a = np.full(b.size - 1, A_MAX)
    assert not _search_backoff(_problem(b, s, v_lim), i, v0, v1, v_lim, plan_segment, ceiling,
                               a, a)
    assert np.all(np.isinf(ceiling))
    # Every factor of both ladders was asked for both single ends and both together.
    assert len(calls) == 3 * len(BACKOFF_LADDER) + 3 * len(BACKOFF_DEEP_LADDER)


@pytest.mark.parametrize("seed", range(20))
def test_the_deep_stage_finds_a_higher_window_where_feasibility_is_not_monotone(seed):
    # Whether a segment can be planned is not monotone in a boundary speed (a
    # near-cusp of hold-out seed 1003: its end passed at 0.67 and 0.4 of its
    # speed, not at 0.7 nor 0.5). Here the end passes in a window between two
    # of the ladder's factors and again far below: the deep stage takes the window.
    rng = np.random.default_rng([20261222, seed])
    s, v_lim, b, i, v0, v1 = _case(rng)
    lo = float(rng.uniform(0.56, 0.7))
    hi = lo + 0.06
    low = float(rng.uniform(0.05, 0.3))

    def feasible(v_start, v_end):
        f = v_end / v1
        return lo <= f <= hi or f <= low
    plan_segment, _ = _oracle(feasible)
    ceiling = np.full(b.size, np.inf)
    a = np.full(b.size - 1, A_MAX)
    assert _search_backoff(_problem(b, s, v_lim), i, v0, v1, v_lim, plan_segment, ceiling, a, a)
    assert np.isinf(ceiling[i])
    assert lo - 1e-12 <= ceiling[i + 1] / v1 <= hi + 1e-12


@pytest.mark.parametrize("seed", range(10))
def test_the_deep_stage_keeps_the_other_end_where_one_end_alone_plans_it(seed):
    # As above the ladder: without a dip, both ends go down together only
    # where no single end does at any deep factor, though both together
    # would pass at a higher factor.
    rng = np.random.default_rng([20261223, seed])
    s, v_lim, b, i, v0, v1 = _case(rng)
    lo = float(rng.uniform(0.56, 0.68))

    def feasible(v_start, v_end):
        f0, f1 = v_start / v0, v_end / v1
        return lo <= f1 <= lo + 0.06 or (0.88 <= f0 <= 0.92 and 0.88 <= f1 <= 0.92)
    plan_segment, _ = _oracle(feasible)
    ceiling = np.full(b.size, np.inf)
    a = np.full(b.size - 1, A_MAX)
    assert _search_backoff(_problem(b, s, v_lim), i, v0, v1, v_lim, plan_segment, ceiling, a, a)
    assert np.isinf(ceiling[i])
    assert lo - 1e-12 <= ceiling[i + 1] / v1 <= lo + 0.06 + 1e-12
