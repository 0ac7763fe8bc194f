"""The segment search's lean paths give what the checked ones give.

The search skips checks of what it has already checked (classification of
validated limits, a profile from its own fitted durations, limits built once
per segment), forms its random generator only where the WOA draws from it
and takes a square root by ``math``: each is tested here against the path
it replaces, on seeded random inputs and on the edge cases.
"""

import math

import numpy as np
import pytest

from toas_planner.planner import boundary_scan
from toas_planner.planner.boundary_scan import max_reachable_speed
from toas_planner.scurve import SegmentLimits, plan_asymmetric
from toas_planner.scurve import asymmetric
from toas_planner.scurve.limits import check_segment_request
from toas_planner.scurve.options import load_options
from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.profile_type import classify, reference_length
from toas_planner.scurve.tables import InterpolatedSpeedLimit

BAD = (math.nan, math.inf, -math.inf, 0.0, -1.0)


@pytest.mark.parametrize("bad", BAD)
def test_the_checks_still_name_the_field(bad):
    fields = ("v_max", "a_acc_max", "a_dec_max", "j_max")
    for k, name in enumerate(fields):
        values = [1.0] * 4
        values[k] = bad
        with pytest.raises(ValueError, match=name):
            SegmentLimits(*values)
    with pytest.raises(ValueError, match="L must"):
        check_segment_request(bad, 0.1, 0.1, 1.0)
    with pytest.raises(ValueError, match="a_max"):
        classify(1.0, 0.1, 0.1, 1.0, bad, 1.0)
    with pytest.raises(ValueError, match="j_max"):
        reference_length(0.1, 0.1, 1.0, 1.0, bad)
    if bad != 0.0:  # a speed may be 0
        with pytest.raises(ValueError, match="v_start"):
            check_segment_request(1.0, bad, 0.1, 1.0)
        with pytest.raises(ValueError, match="v_end"):
            check_segment_request(1.0, 0.1, bad, 1.0)
    with pytest.raises(ValueError, match="v_end must be <= v_max"):
        check_segment_request(1.0, 0.1, 2.0, 1.0)
    assert check_segment_request(2, 0, -0.0, 1.0) == (2.0, 0.0, -0.0)


def test_a_generator_by_its_seed_gives_the_same_search():
    # A falling limit from rest: some requests run the WOA (no seed), some do not.
    s = np.linspace(0.0, 0.4, 81)
    options = load_options()
    for v_top, v_end in ((0.6, 0.0), (0.3, 0.2), (0.05, 0.05)):
        v = v_top * (1.0 - 0.8 * np.sin(np.pi * s / 0.4) ** 2) + 0.01
        limits = SegmentLimits(1.0, 3.0, 3.0, 30.0, InterpolatedSpeedLimit(s, v))
        for seedless in (False, True):
            a = plan_asymmetric(0.3, 0.0, min(v_end, float(v[-20])), limits, options,
                                np.random.default_rng([3, 7]), seedless=seedless)
            b = plan_asymmetric(0.3, 0.0, min(v_end, float(v[-20])), limits, options,
                                seedless=seedless, rng_seed=[3, 7])
            assert a.status is b.status and a.evaluations == b.evaluations
            if a.profile is not None:
                assert a.profile.durations.tobytes() == b.profile.durations.tobytes()
    with pytest.raises(ValueError, match="rng_seed"):
        plan_asymmetric(0.3, 0.0, 0.0, limits, options, np.random.default_rng(1), rng_seed=1)


def test_a_bad_seed_is_refused_whether_or_not_the_woa_runs():
    # The generator is formed only where the WOA runs: the seeds are checked first.
    options = load_options()
    limits = SegmentLimits(1.0, 3.0, 3.0, 30.0)
    for bad in (-1, [3, -1], 1.5, [1.0, 2], True, "7"):
        with pytest.raises(ValueError, match="rng_seed"):
            plan_asymmetric(0.3, 0.0, 0.2, limits, options, rng_seed=bad)
    # Both given: refused before the search, also where it would end at once
    # (Type 2.2 whose end speed cannot be reached).
    with pytest.raises(ValueError, match="not both"):
        plan_asymmetric(1e-6, 1.0, 0.0, limits, options, np.random.default_rng(1), rng_seed=1)
    assert plan_asymmetric(0.3, 0.0, 0.2, limits, options, rng_seed=np.array([3, 7])).ok
    from toas_planner.planner.toas import woa_segment_planner
    for bad in (-1, 1.0, True, None):
        with pytest.raises(ValueError, match="seed"):
            woa_segment_planner(30.0, seed=bad)


def test_the_search_profile_is_that_of_from_accelerations():
    rng = np.random.default_rng(5)
    for _ in range(200):
        keep = rng.choice([0.0, 1.0], 7, p=[0.2, 0.8])
        keep[2], keep[6] = keep[0], keep[4]  # a block's jerk phases together
        T = rng.uniform(0.0, 0.3, (1, 7)) * keep
        T[0, 1] = -0.0 if rng.random() < 0.2 else T[0, 1]
        a_acc, a_dec = rng.uniform(0.1, 3.0, 2)
        cands = asymmetric.Candidates(T, np.array([a_acc]), np.array([a_dec]), np.zeros(1))
        problem = asymmetric.SegmentProblem(asymmetric.ProfileType.TYPE_1, 1.0, 0.1, 0.1,
                                            SegmentLimits(1.0, 3.0, 3.0, 30.0))
        got = asymmetric._profile(problem, cands)
        want = SCurveProfile.from_accelerations(np.maximum(T[0], 0.0), a_acc, a_dec, 0.1)
        for name in ("durations", "jerks", "_tau", "_x", "_v", "_a"):
            assert getattr(got, name).tobytes() == getattr(want, name).tobytes()
            assert not getattr(got, name).flags.writeable
        assert got.v_start == want.v_start
    # Where a check fails, the constructor's error as from_accelerations raises it.
    T = np.array([[0.0, 0.1, 0.2, 0.1, 0.1, 0.1, 0.1]])
    cands = asymmetric.Candidates(T, np.array([1.0]), np.array([1.0]), np.zeros(1))
    with pytest.raises(ValueError, match="must cancel"):
        asymmetric._profile(problem, cands)


def test_max_reachable_speed_bracket_by_math_sqrt_is_numpys():
    rng = np.random.default_rng(11)
    for _ in range(3000):
        v0, d, a, j = rng.uniform(0.0, 2.0), rng.uniform(0.0, 0.5), *rng.uniform(0.1, 20.0, 2)
        square = v0 * v0 + 2.0 * a * d
        assert (math.sqrt(square) + 1e-12) == float(np.sqrt(square) + 1e-12)
        got = max_reachable_speed(v0, d, a, j)
        hi = min(np.inf, np.sqrt(v0 * v0 + 2.0 * a * d) + 1e-12)
        ref = boundary_scan._max_reachable_speed_float(float(v0), float(hi), float(a), float(j),
                                                       d)
        assert got == ref
    # A negative distance reaches no speed above the start (the former numpy
    # bracket's answers, checked against main 4937a86).
    with np.errstate(invalid="ignore"):
        for v0, d, a, j in ((0.0, -1.0, 1.0, 1.0), (0.5, -1.0, 1.0, 1.0), (0.0, 0.0, 1.0, 1.0),
                            (1.0, -0.1, 2.0, 3.0)):
            assert max_reachable_speed(v0, d, a, j) == v0


def test_the_compiled_scan_with_squares_per_distinct_bound_is_the_reference():
    # Repaired segments lower their own bounds: a few distinct values, or many.
    rng = np.random.default_rng(21)
    for trial in range(300):
        m = int(rng.integers(1, 80))
        v = rng.uniform(0.0, 1.5, m + 1)
        lengths = rng.uniform(1e-3, 0.4, m)
        many = trial % 3 == 0
        a_acc = rng.choice([2.0, 1.7, 0.31], m) * (rng.uniform(0.5, 1.5, m) if many else 1.0)
        a_dec = rng.choice([2.0, 1.1], m)
        j_max = rng.uniform(1.0, 30.0, m) if trial % 2 else 20.0
        fast = boundary_scan.scan_boundary_speeds(v, lengths, a_acc, a_dec, j_max).v
        ref = boundary_scan.scan_boundary_speeds(v, lengths, a_acc, a_dec, j_max,
                                                 compiled=False).v
        assert fast.tobytes() == ref.tobytes()
    squares = boundary_scan._python_squares(np.array([3.0, -0.0, 0.1, 3.0, 0.0, 1e-160]))
    assert squares.tolist() == [a ** 2 for a in (3.0, -0.0, 0.1, 3.0, 0.0, 1e-160)]
    # A zero jerk fails as the per-segment Python quotients do.
    for compiled in (True, False):
        with pytest.raises(ZeroDivisionError):
            boundary_scan.scan_boundary_speeds(np.ones(3), np.ones(2), 1.0, 1.0, 0.0,
                                               compiled=compiled)


def test_the_scans_kept_bounds_are_those_of_the_bounds_asked():
    # The bound arrays are kept by the bytes of the bounds: asking again (the
    # same bounds, or the same numbers in another array) gives the reference,
    # and so do bounds changed in place between two scans.
    rng = np.random.default_rng(22)
    m = 12
    v = rng.uniform(0.0, 1.5, m + 1)
    lengths = rng.uniform(1e-3, 0.4, m)
    a_acc, a_dec, j = np.full(m, 2.0), np.full(m, 1.5), np.full(m, 20.0)
    answers = set()
    for trial in range(12):
        for bounds in ((a_acc, a_dec, j), (a_acc.copy(), np.broadcast_to(a_dec, (m,)),
                                           j.copy())):
            fast = boundary_scan.scan_boundary_speeds(v, lengths, *bounds).v
            ref = boundary_scan.scan_boundary_speeds(v, lengths, *bounds, compiled=False).v
            assert fast.tobytes() == ref.tobytes()
        answers.add(fast.tobytes())
        # A repair lowers one segment's bound; each of the three in turn (the
        # others the same), so a key missing one of them serves stale arrays.
        (a_acc, a_dec, j)[trial % 3][trial // 3] *= (0.5, 0.2, 0.1)[trial % 3]
    assert len(answers) > 6, "the changed bounds must change the scans"
    # The kept arrays are shared by every later scan with those bounds: read-only.
    kept = boundary_scan._scan_bounds(a_acc, a_dec, j)
    assert len(kept) == 7 and not any(arr.flags.writeable for arr in kept)
    with pytest.raises(ValueError):
        kept[3][0] = 1.0
    assert np.shares_memory(boundary_scan._per_segment(a_acc, m), a_acc)
    assert boundary_scan._per_segment(2.0, m).tolist() == [2.0] * m


@pytest.mark.parametrize("bad", (math.nan, math.inf, -math.inf, -1e-300, -0.0, 0.0))
def test_checked_profile_rejects_what_its_checks_rejected(bad):
    from toas_planner.scurve.profile import _checked_profile

    def make(k_d=None, k_j=None, v=0.1):
        d = np.array([0.1, 0.0, 0.1, 0.2, 0.1, 0.0, 0.1])
        j = np.array([2.0, 0.0, -2.0, 0.0, -3.0, 0.0, 3.0])
        if k_d is not None:
            d[k_d] = bad
        if k_j is not None:
            j[k_j] = bad
        return d, j, v
    finite_nonneg = math.isfinite(bad) and bad >= 0.0
    for k in range(7):
        d, j, v = make(k_d=k)
        got = _checked_profile(SCurveProfile, d, j, v)
        if not finite_nonneg:
            assert got is None
    for k in (0, 2, 4, 6):
        d, j, v = make(k_j=k)
        got = _checked_profile(SCurveProfile, d, j, v)
        if not math.isfinite(bad):
            assert got is None
    d, j, _ = make()
    assert (_checked_profile(SCurveProfile, d, j, bad) is None) == (not finite_nonneg)


def test_the_planners_options_are_formed_once_per_options_object(monkeypatch):
    import dataclasses

    from toas_planner.planner import toas
    from toas_planner.scurve.options import AsymmetricOptions, load_options

    for options in (load_options(), AsymmetricOptions(refinements=2, seed=3)):
        search, probe = toas._planner_options(options)
        assert search == dataclasses.replace(options, report_seed_duration=False)
        refinements = min(toas.PROBE_REFINEMENTS, options.refinements)
        assert probe == dataclasses.replace(search, refinements=refinements)
        assert toas._planner_options(options)[0] is search  # kept
        # Equal options in another object: equal results (a new entry).
        again = dataclasses.replace(options)
        assert toas._planner_options(again) == (search, probe)
        monkeypatch.setattr(toas, "PROBE_REFINEMENTS", 1)
        assert toas._planner_options(options)[1].refinements == min(1, options.refinements)
        monkeypatch.undo()
