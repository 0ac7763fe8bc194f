"""Seeded property tests of plan_symmetric / plan_asymmetric, WOA, and Ruckig optimality."""

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from toas_planner import tolerances
from toas_planner.benchmarks.scurve_vs_ruckig import ruckig_profile
from toas_planner.scurve import (ProfileType, SCurveStatus, SegmentLimits, plan_asymmetric,
                                 plan_symmetric)
from toas_planner.scurve.woa import WoaStatus, maximize_woa

END = tolerances.PROFILE_END_RELATIVE
LIM = tolerances.PROFILE_LIMIT_RELATIVE
FAST = settings(derandomize=True, deadline=None, max_examples=40,
                suppress_health_check=[HealthCheck.too_slow])


def _check_profile(res, L, ve, v_max, a_acc, a_dec, j_max, v_lim=None):
    p = res.profile
    d = p.durations
    assert np.all(d >= 0.0) and np.all(np.isfinite(d)) and np.all(np.isfinite(p.jerks))
    assert p.length == pytest.approx(L, rel=END)
    if res.profile_type is ProfileType.TYPE_1:
        assert abs(p.v_end - ve) <= END * v_max
    else:
        assert p.v_end <= ve * (1 + END)
    t = np.arange(0.0, p.duration, 1e-3)
    t = np.concatenate([t, p.boundary_times])
    x, v, a, j = p.evaluate(t)
    for arr in (x, v, a, j):
        assert np.all(np.isfinite(arr))
    assert np.all(v <= v_max * (1 + LIM)) and np.all(v >= -LIM * v_max)
    assert np.all(a <= a_acc * (1 + LIM)) and np.all(a >= -a_dec * (1 + LIM))
    assert np.all(np.abs(j) <= j_max * (1 + LIM))
    # J1, J5 >= 0 (Eq. 15-16).
    assert p.jerks[0] >= 0.0 and p.jerks[4] <= 0.0
    if v_lim is not None:
        assert np.all(v <= v_lim(x) * (1 + LIM))


problems = st.tuples(
    st.floats(0.005, 3.0),  # L
    st.floats(0.0, 1.0),  # vs / v_max
    st.floats(0.0, 1.0),  # ve / v_max
    st.floats(0.1, 2.0),  # v_max
    st.floats(0.2, 5.0),  # a_acc
    st.floats(0.2, 5.0),  # a_dec
    st.floats(0.5, 50.0),  # j_max
)


@FAST
@given(problems)
def test_symmetric_profiles_feasible_and_exact(prob):
    L, fs, fe, v_max, a, _, j = prob
    vs, ve = fs * v_max, fe * v_max
    res = plan_symmetric(L, vs, ve, v_max, a, j)
    if res.status is SCurveStatus.UNREACHABLE_END_VELOCITY:
        assert vs > ve
        return
    assert res.ok
    _check_profile(res, L, ve, v_max, a, a, j)


@settings(derandomize=True, deadline=None, max_examples=25,
          suppress_health_check=[HealthCheck.too_slow])
@given(problems)
def test_asymmetric_profiles_feasible_exact_and_not_slower_than_tss(prob):
    L, fs, fe, v_max, a_acc, a_dec, j = prob
    vs, ve = fs * v_max, fe * v_max
    res = plan_asymmetric(L, vs, ve, SegmentLimits(v_max, a_acc, a_dec, j))
    tss = plan_symmetric(L, vs, ve, v_max, min(a_acc, a_dec), j)
    if res.status is SCurveStatus.UNREACHABLE_END_VELOCITY:
        assert vs > ve and not tss.ok
        return
    assert res.ok
    _check_profile(res, L, ve, v_max, a_acc, a_dec, j)
    if res.profile_type is ProfileType.TYPE_1 and tss.profile_type is ProfileType.TYPE_1:
        assert res.profile.duration <= tss.profile.duration * (1 + 1e-9)


def _tent(vs, ve, v_top, L, slope=2.0):
    """A velocity-limit curve with V-shaped local minima at the ends (as at the
    corners of a path), equal to the boundary speeds there; a stop (v = 0)
    gets 0.05 m/s of room, as a real limit curve is positive everywhere."""
    v0, v1 = max(vs, 0.05), max(ve, 0.05)

    def v_lim(x):
        x = np.asarray(x, dtype=float)
        return np.minimum(np.minimum(v0 + slope * x, v1 + slope * (L - x)), v_top)
    return v_lim


@settings(derandomize=True, deadline=None, max_examples=8,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.3, 2.0), st.floats(0.0, 0.4), st.floats(0.0, 0.4), st.floats(0.5, 1.0))
# Feasible only with a gentle J1 (or J7) next to the stop and a hard J3 (J5):
# the skewed seed family.
@example(0.5, 0.0, 0.375, 1.0)
@example(0.5, 0.375, 0.0, 1.0)
@example(0.5, 0.25, 0.0, 1.0)
def test_asymmetric_respects_a_varying_velocity_limit(L, vs, ve, v_top):
    v_lim = _tent(vs, ve, v_top, L, slope=1.0)  # braking along it needs <= 0.4 m/s^2
    lim = SegmentLimits(1.0, 1.0, 0.8, 5.0, v_lim=v_lim)
    res = plan_asymmetric(L, vs, ve, lim)
    assert res.ok, res.message
    _check_profile(res, L, ve, 1.0, 1.0, 0.8, 5.0, v_lim)


def test_velocity_limit_gain_over_seed_and_reproducible():
    v_lim = _tent(0.0, 0.0, 0.508, 1.383)
    lim = SegmentLimits(1.0, 1.0, 0.8, 5.0, v_lim=v_lim)
    r1 = plan_asymmetric(1.383, 0.0, 0.0, lim, rng=np.random.default_rng(5))
    r2 = plan_asymmetric(1.383, 0.0, 0.0, lim, rng=np.random.default_rng(5))
    assert r1.ok
    np.testing.assert_array_equal(r1.profile.durations, r2.profile.durations)
    # The polish (from the best seed: with a seed the WOA does not run by
    # default, options.seeded_iterations = 0) beats the best deterministic seed.
    assert r1.profile.duration < r1.seed_duration * (1 - 1e-3)


def test_with_a_seed_the_woa_runs_only_for_seeded_iterations():
    from dataclasses import replace

    from toas_planner.scurve import load_options

    v_lim = _tent(0.0, 0.0, 0.508, 1.383)
    lim = SegmentLimits(1.0, 1.0, 0.8, 5.0, v_lim=v_lim)
    options = load_options()
    assert options.seeded_iterations == 0
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    skipped = plan_asymmetric(1.383, 0.0, 0.0, lim, options, rng)
    # No WOA: its population and sweeps are the search's only random draws.
    assert rng.bit_generator.state == state
    assert skipped.ok and skipped.profile.duration <= skipped.seed_duration
    rng = np.random.default_rng(5)
    woa = plan_asymmetric(1.383, 0.0, 0.0, lim,
                          replace(options, seeded_iterations=options.iterations), rng)
    assert rng.bit_generator.state != state
    assert woa.ok and woa.profile.duration <= woa.seed_duration
    # The WOA's population, sweeps and polish evaluate more candidates.
    assert woa.evaluations > skipped.evaluations


def test_infeasible_velocity_limit_is_a_status():
    lim = SegmentLimits(0.5, 1.0, 1.0, 5.0, v_lim=lambda x: np.full(np.shape(x), 0.1))
    res = plan_asymmetric(1.0, 0.3, 0.3, lim)
    assert res.status is SCurveStatus.VELOCITY_LIMIT_INFEASIBLE and res.profile is None


def test_ruckig_time_equals_on_constant_limits():
    pytest.importorskip("ruckig")
    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(40):
        v_max = rng.uniform(0.2, 1.0)
        a_acc, a_dec = rng.uniform(0.3, 2.0, 2)
        j = rng.uniform(1.0, 20.0)
        L = rng.uniform(0.02, 2.0)
        vs, ve = rng.uniform(0, v_max, 2)
        res = plan_asymmetric(L, vs, ve, SegmentLimits(v_max, a_acc, a_dec, j))
        if not res.ok or res.profile_type is not ProfileType.TYPE_1:
            continue
        t_ruckig, v_min = ruckig_profile(L, vs, ve, v_max, a_acc, a_dec, j, samples=400)
        assert t_ruckig is not None, "Ruckig found no trajectory"
        if v_min < -1e-9:
            continue
        compared += 1
        assert res.profile.duration == pytest.approx(t_ruckig, rel=1e-6)
    assert compared >= 15


def test_woa_generic_converges_and_respects_feasibility():
    target = np.array([0.3, 0.4])
    seen = []

    def evaluate(X):
        fitness = -np.sum((X - target) ** 2, axis=1)
        feasible = X.sum(axis=1) <= 0.8  # the unconstrained optimum is feasible
        seen.append(X[~feasible])
        return fitness + 10.0 * ~feasible, feasible  # infeasible would look better

    rng = np.random.default_rng(0)
    init = np.array([[0.1, 0.1]] + list(rng.uniform(0, 1, (19, 2))))
    res = maximize_woa(evaluate, init, np.zeros(2), np.ones(2), 100, rng)
    assert res.status is WoaStatus.SUCCESS
    assert res.best_x.sum() <= 0.8
    assert sum(len(x) for x in seen) > 0  # infeasible moves happened and were discarded
    np.testing.assert_allclose(res.best_x, target, atol=5e-3)
    never = maximize_woa(lambda X: (np.zeros(len(X)), np.zeros(len(X), bool)), init,
                         np.zeros(2), np.ones(2), 5, rng)
    assert never.status is WoaStatus.NO_FEASIBLE_AGENT and never.best_x is None


@pytest.mark.parametrize("L, vs, ve", [(0.5, 0.25, 0.0), (1.0, 0.0, 0.375)])
def test_narrow_block_acceleration_window_is_found(L, vs, ve):
    # Feasible only for block accelerations between two coarse seed scales
    # (braking/accelerating along a slope-1 v_lim near 0.05 m/s needs
    # a <~ 0.1 m/s^2); the fine seed grid must find them, whatever the
    # rounding of the coarse candidates.
    v_lim = _tent(vs, ve, 1.0, L, slope=1.0)
    lim = SegmentLimits(1.0, 1.0, 0.8, 5.0, v_lim=v_lim)
    res = plan_asymmetric(L, vs, ve, lim)
    assert res.ok, res.message
    _check_profile(res, L, ve, 1.0, 1.0, 0.8, 5.0, v_lim)


@pytest.mark.parametrize("kind, vs, ve", [(ProfileType.TYPE_1, 0.0, 0.375),
                                          (ProfileType.TYPE_1, 0.3, 0.1),
                                          (ProfileType.TYPE_2_1, 0.1, 0.9),
                                          (ProfileType.TYPE_2_2, 0.6, 0.2)])
def test_skewed_seed_family_meets_the_end_conditions_with_its_jerks(kind, vs, ve):
    from toas_planner.scurve.candidates import SegmentProblem, fit_candidates
    from toas_planner.scurve.profile import SCurveProfile
    from toas_planner.scurve.time_optimal import skewed_family_durations, skewed_speed_range

    L = 0.5
    problem = SegmentProblem(kind, L, vs, ve, SegmentLimits(1.0, 1.0, 0.8, 5.0))
    # J1, J3, A, J5, J7, D: gentle boundary jerks, hard peak jerks (and one saturated block).
    shapes = np.array([[0.06, 5.0, 1.0, 5.0, 1.0, 0.8], [0.3, 5.0, 0.2, 4.0, 0.5, 0.8]])
    lo, hi = skewed_speed_range(problem, shapes)
    assert np.all(np.isfinite(hi)) and np.all(hi >= lo)
    p = np.concatenate([lo + 0.3 * (hi - lo), hi])
    T = skewed_family_durations(problem, p, np.concatenate([shapes, shapes]))
    cands = fit_candidates(problem, T)
    for k in range(p.size):
        prof = SCurveProfile.from_accelerations(T[k], cands.a_acc[k], cands.a_dec[k], vs)
        j = prof.jerks
        shape = shapes[k % 2]
        # Second source: integrate the piecewise-constant jerk numerically.
        t = np.linspace(0.0, prof.duration, 200_001)
        _, v, a, jj = prof.evaluate(t)
        v_num = vs + np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))])
        x_num = np.sum(0.5 * (v_num[1:] + v_num[:-1]) * np.diff(t))
        assert x_num == pytest.approx(L, rel=1e-6)
        if kind is ProfileType.TYPE_1:
            assert v_num[-1] == pytest.approx(ve, abs=1e-6)
        elif kind is ProfileType.TYPE_2_1:
            assert v_num[-1] == pytest.approx(p[k], abs=1e-6)
        if T[k, 0] > 0:
            assert j[0] == pytest.approx(shape[0], rel=1e-6) and j[2] == pytest.approx(-shape[1])
        if T[k, 6] > 0:
            assert j[6] == pytest.approx(shape[4], rel=1e-6) and j[4] == pytest.approx(-shape[3])
        assert np.all(a <= shape[2] * (1 + LIM)) and np.all(-a <= shape[5] * (1 + LIM))
