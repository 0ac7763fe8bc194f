"""Sloped plateaus (``scurve.sloped``): faster, the same ends, within every limit."""

import numpy as np
import pytest

from sine_joint_path import random_segment_limits, sine_joint_path
from toas_planner import tolerances
from toas_planner.scurve import SegmentLimits, plan_asymmetric, sloped
from toas_planner.scurve.options import load_options
from toas_planner.scurve.profile import SCurveProfile

JP = sine_joint_path(1.0, 401)
GRID = np.linspace(0.0, 1.0, 2001)


def _cases(seed, count):
    """Searched profiles of seeded random segments: (profile, length, limits, constraint, s0)."""
    rng = np.random.default_rng(seed)
    options = load_options()
    out = []
    while len(out) < count:
        con, v_lim, a_acc, a_dec, j_max, length, s0, ends, v_max = \
            random_segment_limits(rng, JP, GRID)
        v0, v1 = (float(e) * f for e, f in zip(ends, rng.uniform(0.0, 0.9, 2)))
        v_cap = max(v_max, v0, v1)
        limits = SegmentLimits(v_cap, a_acc, a_dec, j_max, v_lim.shifted(s0), con.shifted(s0))
        result = plan_asymmetric(length, v0, v1, limits, options, rng_seed=[seed, len(out)])
        if result.ok and result.profile.durations[3] > 0.0:
            out.append((result.profile, length, limits, con, s0))
    return out, options


@pytest.fixture(scope="module")
def cases():
    return _cases(20261216, 60)


def test_sloped_profiles_are_faster_with_the_same_ends_and_peak(cases):
    rows, options = cases
    changed = 0
    for profile, length, limits, _, _ in rows:
        out = sloped.slope_plateaus(profile, length, limits, options)
        assert out.duration <= profile.duration
        if out is profile:
            continue
        changed += 1
        assert out.duration < profile.duration
        assert out.v_start == profile.v_start
        assert out.v_end == pytest.approx(profile.v_end, rel=1e-9, abs=1e-12)
        assert out.length == pytest.approx(length, rel=1e-9)
        assert out.v_peak == pytest.approx(profile.v_peak, rel=1e-9)
        assert out.durations[3] >= 0.0
        # Seven phases, the cruise flat, every jerk within the limit, and the
        # acceleration within the block bounds at every knot (it is linear
        # between them).
        assert out.jerks[3] == 0.0
        assert np.all(np.abs(out.jerks) <= limits.j_max * (1 + 1e-12))
        acc = out._a
        assert np.all(acc <= limits.a_acc_max * (1 + 1e-12))
        assert np.all(-acc <= limits.a_dec_max * (1 + 1e-12))
    # Sloping must pay somewhere, or the test shows nothing.
    assert changed >= 10, changed


def test_sloped_profiles_keep_the_joint_limits_on_a_finer_grid(cases):
    # A second source of truth: the constraint's own numpy ratio and the
    # limit, on a time grid four times finer than the dense check's.
    rows, options = cases
    for profile, length, limits, con, s0 in rows:
        out = sloped.slope_plateaus(profile, length, limits, options)
        if out is profile:
            continue
        t = np.linspace(0.0, out.duration, int(out.duration / options.verify_dt * 4) + 2)
        x, v, a, _ = out.evaluate(t)
        ratio = con(s0 + np.clip(x, 0.0, length), v, a)
        assert ratio.max() <= 1.0 + 1e-9, (ratio.max(), length)
        v_lim = limits.v_lim(np.clip(x, 0.0, length))
        assert np.all(v <= v_lim * (1.0 + tolerances.PROFILE_LIMIT_RELATIVE) + 1e-12)


def test_the_compiled_candidate_loop_is_the_numpy_reference(cases, monkeypatch):
    rows, options = cases
    fast = [sloped.slope_plateaus(p, L, lim, options) for p, L, lim, _, _ in rows]
    monkeypatch.setattr(sloped, "_COMPILED", False)
    for (p, L, lim, _, _), want in zip(rows, fast):
        got = sloped.slope_plateaus(p, L, lim, options)
        assert got.durations.tobytes() == want.durations.tobytes()
        assert got.jerks.tobytes() == want.jerks.tobytes()


def test_profiles_without_a_cruise_are_left_alone(cases):
    rows, options = cases
    profile, length, limits, con, s0 = rows[0]
    # No cruise: the peak would have to move.
    T = np.array(profile.durations)
    no_cruise = SCurveProfile(np.where(np.arange(7) == 3, 0.0, T), profile.jerks,
                              profile.v_start)
    assert sloped.slope_plateaus(no_cruise, no_cruise.length, limits, options) is no_cruise


def test_untabulated_limits_are_checked_in_numpy_with_the_same_outcome(cases):
    # A constraint the compiled loop cannot read (a plain callable, as where
    # numba is missing): the numpy check decides, and as the compiled one.
    rows, options = cases
    for profile, length, limits, con, s0 in rows[:25]:
        plain = SegmentLimits(limits.v_max, limits.a_acc_max, limits.a_dec_max, limits.j_max,
                              limits.v_lim,
                              lambda x, v, a, con=con, s0=s0: con(s0 + np.asarray(x), v, a))
        got = sloped.slope_plateaus(profile, length, plain, options)
        want = sloped.slope_plateaus(profile, length, limits, options)
        assert got.durations.tobytes() == want.durations.tobytes()


def test_a_sloped_profile_integrates_its_jerks():
    # Phases 2 and 6 with a jerk: the knots are the exact integration, and the
    # evaluated speed is the integral of the acceleration (trapezoid, fine grid).
    T = np.array([0.1, 0.3, 0.05, 0.2, 0.08, 0.25, 0.1])
    a1, a2 = 0.8, 0.5  # acceleration plateau from 0.8 down to 0.5
    d1, d2 = 0.6, 1.0  # deceleration plateau from 0.6 up to 1.0
    J = np.array([a1 / T[0], (a2 - a1) / T[1], -a2 / T[2], 0.0,
                  -d1 / T[4], -(d2 - d1) / T[5], d2 / T[6]])
    p = SCurveProfile(T, J, 0.2)
    assert p.a_acc == pytest.approx(a1) and p.a_dec == pytest.approx(d2)
    t = np.linspace(0.0, p.duration, 200001)
    x, v, a, _ = p.evaluate(t)
    v_int = 0.2 + np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))])
    x_int = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    assert np.max(np.abs(v - v_int)) < 1e-9
    assert np.max(np.abs(x - x_int)) < 1e-9
    assert a[-1] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="must cancel"):
        SCurveProfile(T, J + np.array([0, 0.1, 0, 0, 0, 0, 0]), 0.2)


def test_the_dense_samples_find_a_notch_the_first_test_misses():
    # A speed limit with a 40 um notch in the middle of the cruise, between
    # two of the first test's points: only the dense check's samples (25 um
    # apart here) see it, in the compiled loop and in numpy alike.
    from toas_planner.scurve import compiled, tables
    from toas_planner.scurve.candidates import SegmentProblem, tabulated_limits
    from toas_planner.scurve.profile_type import ProfileType

    options = load_options()
    T = np.array([0.1, 0.3, 0.05, 0.4, 0.08, 0.25, 0.1])
    a1, a2, d1, d2 = 0.8, 0.5, 0.6, 1.0
    J = np.array([a1 / T[0], (a2 - a1) / T[1], -a2 / T[2], 0.0,
                  -d1 / T[4], -(d2 - d1) / T[5], d2 / T[6]])
    p = SCurveProfile(T, J, 0.2)
    points = sloped._FIRST_TEST_POINTS
    t_notch = p.boundary_times[3] + T[3] * (0.5 / points)  # between the first two points
    x_notch = float(p.evaluate(np.array([t_notch]))[0][0])
    s = np.array([0.0, x_notch - 2e-5, x_notch - 1.5e-5, x_notch + 1.5e-5, x_notch + 2e-5,
                  p.length + 1.0])
    v = np.array([5.0, 5.0, 0.01, 0.01, 5.0, 5.0])
    limits = SegmentLimits(5.0, 2.0, 2.0, 50.0, tables.InterpolatedSpeedLimit(s, v), None)
    args = tabulated_limits(SegmentProblem(ProfileType.TYPE_1, p.length, p.v_start, p.v_end,
                                           limits))
    assert args is not None
    rate_limit = 0.99
    assert sloped._passes(T, J, p.v_start, p.v_peak, options, limits, rate_limit, False)
    assert not sloped._passes(T, J, p.v_start, p.v_peak, options, limits, rate_limit, True)
    found = compiled.first_passing_loop(
        T[None, :].copy(), J[None, :].copy(), p.v_start, p.v_peak, np.inf, options.verify_dt,
        options.verify_dx, options.verify_per_phase, points, 200_000.0, *args[0], *args[1],
        rate_limit)
    assert found == -1
    # Without the notch the same candidate passes both.
    plain = SegmentLimits(5.0, 2.0, 2.0, 50.0, tables.InterpolatedSpeedLimit(s, np.full(6, 5.0)),
                          None)
    args = tabulated_limits(SegmentProblem(ProfileType.TYPE_1, p.length, p.v_start, p.v_end,
                                           plain))
    found = compiled.first_passing_loop(
        T[None, :].copy(), J[None, :].copy(), p.v_start, p.v_peak, np.inf, options.verify_dt,
        options.verify_dx, options.verify_per_phase, points, 200_000.0, *args[0], *args[1],
        rate_limit)
    assert found == 0
