"""The symmetric planner's candidate path against the old path (population check, profile)."""

import numpy as np
import pytest

from toas_planner.scurve import symmetric
from toas_planner.scurve.candidates import (SegmentProblem, feasible_candidates,
                                            fit_candidates)
from toas_planner.scurve.limits import SegmentLimits, check_segment_request
from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.profile_type import classify
from toas_planner.scurve.result import SCurveStatus
from toas_planner.scurve.time_optimal import time_optimal_durations


def _reference(L, v_start, v_end, v_max, a_max, j_max, rule="reachable"):
    """The plan_symmetric of before the candidate path: (status, profile or None)."""
    limits = SegmentLimits(v_max, a_max, a_max, j_max)
    L, vs, ve = check_segment_request(L, v_start, v_end, limits.v_max)
    kind = classify(L, vs, ve, limits.v_max, limits.a_acc_max, limits.j_max, rule=rule)
    problem = SegmentProblem(kind, L, vs, ve, limits)
    T = time_optimal_durations(problem)
    if T is None:
        return SCurveStatus.UNREACHABLE_END_VELOCITY, None, kind
    cands = fit_candidates(problem, T[None, :])
    if not feasible_candidates(problem, cands)[0]:
        return SCurveStatus.VELOCITY_LIMIT_INFEASIBLE, None, kind
    return SCurveStatus.SUCCESS, SCurveProfile.from_accelerations(
        np.maximum(cands.durations[0], 0.0), float(cands.a_acc[0]), float(cands.a_dec[0]),
        vs), kind


def _same(a, b):
    return np.array_equal(np.asarray(a).view(np.int64), np.asarray(b).view(np.int64))


@pytest.mark.parametrize("seed", range(4))
def test_candidate_path_equals_the_reference_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    kinds = set()
    for _ in range(400):
        v_max = float(rng.uniform(0.05, 2.0))
        stop = rng.choice([0.0, 1.0], 2, p=[0.2, 0.8])
        vs, ve = (float(x) for x in rng.uniform(0.0, v_max, 2) * stop)
        L = float(10.0 ** rng.uniform(-4.0, 0.5))
        cruise = float(rng.uniform(max(vs, ve), v_max)) if rng.uniform() < 0.7 else v_max
        a_max, j_max = float(10.0 ** rng.uniform(-1, 1)), float(10.0 ** rng.uniform(0, 2.5))
        rule = "paper" if rng.uniform() < 0.2 else "reachable"
        status, profile, kind = _reference(L, vs, ve, cruise, a_max, j_max, rule)
        cand = symmetric.plan_symmetric_candidate(L, vs, ve, cruise, a_max, j_max, rule)
        res = symmetric.plan_symmetric(L, vs, ve, cruise, a_max, j_max, rule)
        assert res.status is status and res.profile_type is kind
        kinds.add((kind, status))
        if status is not SCurveStatus.SUCCESS:
            assert not isinstance(cand, symmetric.SymmetricCandidate)
            assert cand.status is status and res.profile is None
            continue
        assert isinstance(cand, symmetric.SymmetricCandidate)
        # What the sampled checks read, without the profile object ...
        assert _same(cand.durations, profile.durations) and _same(cand.jerks, profile.jerks)
        assert _same(cand.duration, profile.duration) and cand.v_start == profile.v_start
        # ... and the profile it builds, the one plan_symmetric returns.
        for built in (cand.profile(), res.profile):
            assert _same(built.durations, profile.durations)
            assert _same(built.jerks, profile.jerks)
            assert _same(built.boundary_times, profile.boundary_times)
        assert _same(res.seed_duration, profile.duration) and res.evaluations == 1
        t = np.linspace(0.0, profile.duration, 7)
        for got, want in zip(cand.evaluate(t), profile.evaluate(t)):
            assert _same(got, want)
    assert len(kinds) >= 3  # several types and an unreachable end speed were seen


@pytest.mark.parametrize("seed", range(2))
def test_closed_form_check_equals_feasible_candidates(seed):
    # Perturbed closed-form candidates, so the scalar check also sees failures of each test.
    rng = np.random.default_rng(100 + seed)
    outcomes = set()
    for _ in range(600):
        v_max = float(rng.uniform(0.05, 2.0))
        vs, ve = (float(x) for x in rng.uniform(0.0, v_max, 2))
        L = float(10.0 ** rng.uniform(-3.0, 0.5))
        limits = SegmentLimits(v_max, float(rng.uniform(0.2, 5.0)), float(rng.uniform(0.2, 5.0)),
                               float(rng.uniform(1.0, 100.0)))
        kind = classify(L, vs, ve, limits.v_max, limits.a_acc_max, limits.j_max)
        problem = SegmentProblem(kind, L, vs, ve, limits)
        T = time_optimal_durations(problem)
        if T is None:
            T = rng.uniform(0.0, 1.0, 7)
        T = T * (1.0 + rng.choice([0.0, 1e-6, -1e-3, 0.05], 7))
        if rng.uniform() < 0.05:
            T[rng.integers(7)] = rng.choice([np.nan, -1e-9, np.inf])
        with np.errstate(invalid="ignore", over="ignore"):
            cands = fit_candidates(problem, T[None, :])
        a_acc, a_dec, v_end = (float(cands.a_acc[0]) * rng.choice([1.0, 1.0 + 1e-8, 1.1]),
                               float(cands.a_dec[0]), float(cands.v_end[0]))
        cands = type(cands)(cands.durations, np.array([a_acc]), np.array([a_dec]),
                            np.array([v_end]))
        want = bool(feasible_candidates(problem, cands)[0])
        got = symmetric._closed_form_ok(problem, cands.durations[0], a_acc, a_dec, v_end)
        assert got is want
        outcomes.add(want)
    assert outcomes == {True, False}
