"""Sloped plateaus (``scurve.sloped``): faster, the same ends, within every limit."""

import numpy as np
import pytest

from sine_joint_path import searched_segments, sine_joint_path
from toas_planner import tolerances
from toas_planner.scurve import SegmentLimits, sloped
from toas_planner.scurve.options import load_options
from toas_planner.scurve.profile import SCurveProfile

JP = sine_joint_path(1.0, 401)
GRID = np.linspace(0.0, 1.0, 2001)


def _cases(seed, count):
    """Searched profiles of seeded random segments: (profile, length, limits, constraint, s0)."""
    rows, options = searched_segments(seed, count, JP, GRID)
    return [(r[0].profile, r[1], r[2], r[3], r[4]) for r in rows], options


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


@pytest.mark.parametrize("block", [0, 64])
def test_the_compiled_candidate_loop_is_the_numpy_reference(cases, monkeypatch, block):
    # block 0: every dense sample formed; 64: runs passed by their bounds.
    from toas_planner.scurve import compiled

    monkeypatch.setattr(compiled, "DENSE_BLOCK", block)
    rows, options = cases
    fast = [sloped.slope_plateaus(p, L, lim, options) for p, L, lim, _, _ in rows]
    monkeypatch.setattr(sloped, "_COMPILED", False)
    for (p, L, lim, _, _), want in zip(rows, fast):
        got = sloped.slope_plateaus(p, L, lim, options)
        assert got.durations.tobytes() == want.durations.tobytes()
        assert got.jerks.tobytes() == want.jerks.tobytes()


def test_a_profile_that_peaks_is_sloped_into_one_with_a_cruise(cases):
    # No cruise: the sloped blocks keep the peak speed and leave a cruise.
    rows, options = cases
    seen = 0
    for profile, length, limits, con, s0 in rows:
        T = np.array(profile.durations)
        if T[3] <= 0.0:
            continue
        # The same segment ends, peak and blocks, with the cruise's distance
        # taken out of the segment.
        peaked = SCurveProfile(np.where(np.arange(7) == 3, 0.0, T), profile.jerks,
                               profile.v_start)
        out = sloped.slope_plateaus(peaked, peaked.length, limits, options)
        if out is peaked:
            continue
        seen += 1
        assert out.durations[3] > 0.0
        assert out.v_peak == pytest.approx(peaked.v_peak, rel=1e-9)
        assert out.length == pytest.approx(peaked.length, rel=1e-12)
        assert out.v_end == pytest.approx(peaked.v_end, rel=1e-12, abs=1e-12)
        assert out.duration < peaked.duration
    assert seen >= 5, seen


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


@pytest.mark.parametrize("block", [0, 64])
def test_the_dense_samples_find_a_notch_the_first_test_misses(monkeypatch, block):
    # A speed limit with a 40 um notch in the middle of the cruise, between
    # two of the first test's points: only the dense check's samples (25 um
    # apart here) see it, in the compiled loop and in numpy alike.
    from toas_planner.scurve import compiled, tables
    from toas_planner.scurve.candidates import SegmentProblem, tabulated_limits
    from toas_planner.scurve.profile_type import ProfileType

    monkeypatch.setattr(compiled, "DENSE_BLOCK", block)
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
    found = compiled.first_passing(
        T[None, :].copy(), J[None, :].copy(), p.v_start, p.v_peak, np.inf, options.verify_dt,
        options.verify_dx, options.verify_per_phase, points, 200_000.0, args[0], args[1],
        rate_limit)
    assert found == -1
    # Without the notch the same candidate passes both.
    plain = SegmentLimits(5.0, 2.0, 2.0, 50.0, tables.InterpolatedSpeedLimit(s, np.full(6, 5.0)),
                          None)
    args = tabulated_limits(SegmentProblem(ProfileType.TYPE_1, p.length, p.v_start, p.v_end,
                                           plain))
    found = compiled.first_passing(
        T[None, :].copy(), J[None, :].copy(), p.v_start, p.v_peak, np.inf, options.verify_dt,
        options.verify_dx, options.verify_per_phase, points, 200_000.0, args[0], args[1],
        rate_limit)
    assert found == 0


def test_the_headroom_holds_at_the_checks_own_samples(cases):
    # The polish holds the constraint at 1 - constraint_margin (the search's
    # headroom), not at 1: checked at the dense check's own sample times.
    rows, options = cases
    limit = (1.0 - options.constraint_margin) * (1.0 + 1e-9)
    for profile, length, limits, con, s0 in rows:
        out = sloped.slope_plateaus(profile, length, limits, options)
        if out is profile:
            continue
        T = np.asarray(out.durations)
        n = int(min(np.ceil(max(out.duration / options.verify_dt,
                                out.duration * out.v_peak / options.verify_dx)) + 1, 200_000))
        t = np.linspace(0.0, out.duration, n)
        x, v, a, _ = out.evaluate(t)
        assert con(s0 + x, v, a).max() <= limit
        assert out.duration < profile.duration - sloped.MIN_GAIN * max(profile.duration, 1.0)
        assert T[3] >= 0.0


@pytest.mark.parametrize("dense_block", [0, 64])
def test_every_candidate_is_decided_as_the_numpy_reference_decides(
        cases, monkeypatch, dense_block):
    # Per candidate (not only the profile kept): the compiled loop on one row
    # against _passes' first and dense tests, for both blocks of ten segments,
    # at three rate limits; the dense samples formed one by one (0) and in
    # runs passed by their bounds (64).
    from toas_planner.scurve import compiled

    monkeypatch.setattr(compiled, "DENSE_BLOCK", dense_block)
    from toas_planner.scurve.candidates import SegmentProblem, tabulated_limits
    from toas_planner.scurve.profile_type import ProfileType

    rows, options = cases
    decided = 0
    for profile, length, limits, _, _ in rows[:10]:
        args = tabulated_limits(SegmentProblem(ProfileType.TYPE_1, length, profile.v_start,
                                               profile.v_end, limits))
        for block in (0, 1):
            _, Ts, Js, _ = sloped._candidates(profile, length, block, limits)
            for T, J in zip(Ts[::4], Js[::4]):
                for rate_limit in (0.99, 1.0, 0.999999):
                    want = all(sloped._passes(T, J, profile.v_start, profile.v_peak, options,
                                              limits, rate_limit, dense)
                               for dense in (False, True))
                    got = compiled.first_passing(
                        T[None, :].copy(), J[None, :].copy(), profile.v_start,
                        profile.v_peak, np.inf, options.verify_dt, options.verify_dx,
                        options.verify_per_phase, sloped._FIRST_TEST_POINTS, 200_000.0,
                        args[0], args[1], rate_limit) == 0
                    assert got == want
                    decided += 1
    assert decided > 300
    # A row that overflows fails in both.
    T = np.array([1e200, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    J = np.array([1e200, 0.0, -1e200, 0.0, -1.0, 0.0, 1.0])
    profile, length, limits, _, _ = rows[0]
    args = tabulated_limits(SegmentProblem(ProfileType.TYPE_1, length, profile.v_start,
                                           profile.v_end, limits))
    with np.errstate(all="ignore"):
        assert not sloped._passes(T, J, 0.0, 1.0, options, limits, 0.99, False)
    assert compiled.first_passing(
        T[None, :], J[None, :], 0.0, 1.0, np.inf, options.verify_dt, options.verify_dx,
        options.verify_per_phase, sloped._FIRST_TEST_POINTS, 200_000.0, args[0], args[1],
        0.99) == -1


@pytest.mark.integration  # (plans the diamond end to end)
def test_a_sloped_chain_that_fails_verification_or_is_longer_is_not_returned(monkeypatch):
    # ToasScheduler.sloped returns the unsloped outcome when the sloped chain's
    # 5 ms samples break a limit, or when it is longer: the plan is then the
    # plan without sloping, bit for bit.
    import dataclasses

    from toas_planner.benchmarks.path_suite import _trajectory_digest
    from toas_planner.path.library import load_curve
    from toas_planner.planner import toas
    from toas_planner.planner.api import PlanRequest, plan

    def digest():
        return _trajectory_digest(plan(PlanRequest(curve=load_curve("diamond"))))

    # (The cruise splits and merges off: their own fallbacks are tested in
    # test_cruise_split and test_segment_merge.)
    monkeypatch.setattr(toas.ToasScheduler, "split_cruises", False)
    monkeypatch.setattr(toas.ToasScheduler, "merge_neighbours", False)
    sloped_plan = digest()
    monkeypatch.setattr(toas.ToasScheduler, "slope_plateaus", False)
    flat_plan = digest()
    assert flat_plan != sloped_plan  # the diamond is sloped (the test can fail)
    monkeypatch.setattr(toas.ToasScheduler, "slope_plateaus", True)
    real = toas.sampled_schedule

    def one_violation(*args, **kwargs):
        motion, joints, report = real(*args, **kwargs)
        return motion, joints, dataclasses.replace(report, n_acceleration_violations=1)

    monkeypatch.setattr(toas, "sampled_schedule", one_violation)
    assert digest() == flat_plan

    def longer(*args, **kwargs):
        motion, joints, report = real(*args, **kwargs)
        t = np.asarray(motion.t)
        return dataclasses.replace(motion, t=np.append(t, t[-1] + 100.0)), joints, report

    monkeypatch.setattr(toas, "sampled_schedule", longer)
    assert digest() == flat_plan


@pytest.mark.parametrize("dense_block", [0, 64])
def test_the_dense_test_holds_the_rate_limit_it_is_given(cases, monkeypatch, dense_block):
    # The dense test alone (no first-test points) at a rate limit just under
    # and just over a profile's own largest ratio at the dense samples: it
    # fails and passes, also where runs of samples are passed by their
    # bounds (those bounds are held at the same rate limit, not at 1).
    from toas_planner.scurve import compiled
    from toas_planner.scurve.candidates import SegmentProblem, tabulated_limits
    from toas_planner.scurve.profile_type import ProfileType

    monkeypatch.setattr(compiled, "DENSE_BLOCK", dense_block)
    rows, options = cases
    for profile, length, limits, _, _ in rows[:12]:
        T, J = np.asarray(profile.durations), np.asarray(profile.jerks)
        total = float(T.sum())
        n = int(min(np.ceil(max(total / options.verify_dt,
                                total * profile.v_peak / options.verify_dx)) + 1, 200_000))
        tau = np.concatenate([[0.0], np.cumsum(T)])
        per = options.verify_per_phase
        phase_points = (tau[:7, None] + T[:, None] * (np.arange(per) / per)[None, :]).ravel()
        x, v, a, _ = profile.evaluate(np.concatenate([np.linspace(0.0, total, n),
                                                      phase_points]))
        top = float(np.max(limits.path_constraint(x, v, a)))
        assert 0.0 < top <= 1.0
        args = tabulated_limits(SegmentProblem(ProfileType.TYPE_1, length, profile.v_start,
                                               profile.v_end, limits))

        def found(rate_limit):
            return compiled.first_passing(
                T[None, :].copy(), J[None, :].copy(), profile.v_start, profile.v_peak, np.inf,
                options.verify_dt, options.verify_dx, per, 0, 200_000.0, args[0], args[1],
                rate_limit)

        assert found(top * (1.0 - 1e-9)) == -1
        assert found(top * (1.0 + 1e-9)) == 0


def test_the_compiled_candidates_are_the_numpy_rows(cases, monkeypatch):
    # sloped_candidates_loop against _candidate_rows: the same rows, in the
    # same order, with the same columns of the pairs, bit for bit; at the
    # segments' own bounds and with the bounds
    # lowered to 0.9 and 1.2 of each flat level (the caps then bind for part of
    # the factor pairs), for both blocks.
    import dataclasses

    rows, _ = cases
    compared = 0
    for profile, length, limits, _, _ in rows:
        for scale in (None, 0.9, 1.2):
            lim = limits
            if scale is not None:
                lim = dataclasses.replace(
                    limits,
                    a_acc_max=scale * profile.a_acc if profile.a_acc > 0 else limits.a_acc_max,
                    a_dec_max=scale * profile.a_dec if profile.a_dec > 0 else limits.a_dec_max)
            # The coarse grid, and a refinement's pairs around one of its pairs.
            near = sloped._PAIRS[:, 40][:, None] + sloped._FINE
            for block, pairs in ((0, sloped._PAIRS), (1, sloped._PAIRS), (0, near), (1, near)):
                monkeypatch.setattr(sloped, "_COMPILED_CANDIDATES", True)
                fast = sloped._candidates(profile, length, block, lim, np.inf, pairs)
                monkeypatch.setattr(sloped, "_COMPILED_CANDIDATES", False)
                ref = sloped._candidates(profile, length, block, lim, np.inf, pairs)
                for got, want in zip(fast, ref):
                    assert got.shape == want.shape
                    assert got.tobytes() == want.tobytes()
                compared += fast[0].size
    assert compared > 5000


def test_the_refinement_keeps_the_coarse_pick_or_a_faster_one(cases, monkeypatch):
    # Around the coarse grid's pair the refinement keeps what passes and is
    # fastest: never slower than the coarse grid alone, and faster somewhere.
    rows, options = cases
    refined = [sloped.slope_plateaus(p, L, lim, options) for p, L, lim, _, _ in rows]
    monkeypatch.setattr(sloped, "_REFINE", False)
    coarse = [sloped.slope_plateaus(p, L, lim, options) for p, L, lim, _, _ in rows]
    gains = [c.duration - r.duration for c, r in zip(coarse, refined)]
    assert min(gains) >= -1e-12
    assert sum(g > 1e-9 for g in gains) >= 5
