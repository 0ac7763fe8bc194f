"""The compiled sampled check of the segment search against its numpy reference, bit for bit."""

import numpy as np
import pytest

from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.scurve import SegmentLimits, asymmetric, candidates, compiled, tables
from toas_planner.scurve.candidates import (SamplePlan, SegmentProblem, fit_candidates,
                                            velocity_limit_ok)
from toas_planner.scurve.profile_type import ProfileType

from sine_joint_path import sine_joint_path

QD = np.array([1.0, 2.0, 0.5])
QDD = np.array([2.0, 1.0, 4.0])


def _joint_path(length=0.6, nodes=601):
    return sine_joint_path(length, nodes)


def test_interpolation_equals_numpy_interp_bit_for_bit():
    rng = np.random.default_rng(5)
    xp = np.cumsum(rng.uniform(1e-4, 2e-3, 800))
    fp = rng.uniform(0.01, 0.5, xp.size)
    fp[100:103] = fp[100]  # a flat stretch
    x = np.concatenate([rng.uniform(xp[0] - 0.01, xp[-1] + 0.01, 4000), xp, xp[[0, -1]],
                        np.nextafter(xp, np.inf), np.nextafter(xp, -np.inf)])
    want = np.interp(x, xp, fp)
    for order in (np.arange(x.size), rng.permutation(x.size), np.argsort(x)):
        guess = 0
        for k in order:  # guesses from well-ordered and from shuffled keys
            got, guess = compiled._interp(x[k], xp, fp, guess)
            assert got == want[k] or (np.isnan(got) and np.isnan(want[k])), (k, x[k])


def _problem(kind=ProfileType.TYPE_1, v_start=0.05, v_end=0.1, s0=0.1, length=0.4):
    jp = _joint_path()
    con = JointRateConstraint(jp, QD, QDD)
    assert con.compiled, "numba is a pinned dependency"
    s = np.linspace(0.0, jp.length, 1201)
    v_lim = tables.InterpolatedSpeedLimit(s, 0.3 + 0.2 * np.sin(9.0 * s))
    lim = SegmentLimits(0.6, 2.0, 2.0, 20.0, v_lim.shifted(s0), con.shifted(s0))
    return SegmentProblem(kind, length, v_start, v_end, lim)


@pytest.mark.parametrize("kind,v_start,v_end", [(ProfileType.TYPE_1, 0.05, 0.1),
                                                (ProfileType.TYPE_1, 0.0, 0.0),
                                                (ProfileType.TYPE_2_1, 0.05, 0.5)])
def test_compiled_feasibility_equals_the_numpy_check(kind, v_start, v_end):
    problem = _problem(kind, v_start, v_end)
    rng = np.random.default_rng(11)
    T = rng.uniform(0.0, 1.0, (3000, 7)) * rng.choice([0.1, 0.5, 1.0, 2.0], (3000, 1))
    cands = fit_candidates(problem, T)
    keep = np.all(np.isfinite(cands.durations), axis=1) & np.isfinite(cands.a_acc) \
        & np.isfinite(cands.a_dec) & np.all(cands.durations >= 0.0, axis=1)
    sub = candidates.Candidates(cands.durations[keep], cands.a_acc[keep], cands.a_dec[keep],
                                cands.v_end[keep])
    plan = SamplePlan.uniform([16, 8, 16, 32, 16, 8, 16]).with_samples([3, 5], [0.37, 0.9])
    for margin, constraint_margin in ((0.0, 0.0), (0.003, 0.01)):
        status = candidates._compiled_status(problem, sub, plan, margin, constraint_margin)
        assert status is not None, "the tabulated limits must take the compiled path"
        want = candidates._numpy_velocity_limit_ok(problem, sub, plan, margin,
                                                   constraint_margin)
        got = velocity_limit_ok(problem, sub, plan, margin, constraint_margin)
        assert np.array_equal(got, want)
        # The population has both outcomes, so the comparison can fail.
        assert 0 < int(want.sum()) < want.size


def test_non_finite_states_are_left_to_the_numpy_check():
    problem = _problem()
    T = np.full((3, 7), 0.2)
    cands = fit_candidates(problem, T)
    jerks_overflow = candidates.Candidates(cands.durations.copy(), cands.a_acc.copy(),
                                           cands.a_dec.copy(), cands.v_end.copy())
    jerks_overflow.a_acc[1] = 1e308  # a / T overflows to inf inside the loop
    plan = SamplePlan.uniform([4] * 7)
    status = candidates._compiled_status(problem, jerks_overflow, plan, 0.0, 0.0)
    assert status[1] in (-1, 0)
    with np.errstate(all="ignore"):  # the numpy check meets the same inf and NaN
        got = velocity_limit_ok(problem, jerks_overflow, plan)
        want = candidates._numpy_velocity_limit_ok(problem, jerks_overflow, plan, 0.0, 0.0)
    assert np.array_equal(got, want)


def test_untabulated_limits_take_the_numpy_path():
    problem = _problem()
    lim = problem.limits
    plain = SegmentLimits(lim.v_max, lim.a_acc_max, lim.a_dec_max, lim.j_max,
                          lambda x: lim.v_lim(x), lim.path_constraint)
    other = SegmentProblem(problem.profile_type, problem.length, problem.v_start,
                           problem.v_end, plain)
    cands = fit_candidates(other, np.full((2, 7), 0.2))
    assert candidates._compiled_status(other, cands, SamplePlan.uniform([4] * 7), 0.0,
                                       0.0) is None


def _untabulated(problem):
    lim = problem.limits
    return SegmentProblem(problem.profile_type, problem.length, problem.v_start,
                          problem.v_end,
                          SegmentLimits(lim.v_max, lim.a_acc_max, lim.a_dec_max, lim.j_max,
                                        lambda x: lim.v_lim(x),
                                        lambda x, v, a: lim.path_constraint(x, v, a)))


@pytest.mark.parametrize("kind,v_start,v_end", [(ProfileType.TYPE_1, 0.05, 0.1),
                                                (ProfileType.TYPE_1, 0.0, 0.0),
                                                (ProfileType.TYPE_2_1, 0.05, 0.5),
                                                (ProfileType.TYPE_2_2, 0.3, 0.1)])
def test_compiled_bounds_equal_the_numpy_ones(kind, v_start, v_end):
    problem = _problem(kind, v_start, v_end)
    rng = np.random.default_rng(19)
    T = rng.uniform(-0.05, 1.0, (4000, 7)) * rng.choice([0.1, 0.5, 1.0, 2.0], (4000, 1))
    T[::97, 2] = np.nan
    with np.errstate(all="ignore"):
        cands = fit_candidates(problem, T)
        plan = SamplePlan.uniform([8] * 7)
        got = candidates.feasible_candidates(problem, cands, plan, 0.003, 0.01)
        want = candidates.feasible_candidates(_untabulated(problem), cands, plan, 0.003, 0.01)
    assert candidates.tabulated_limits(problem) is not None
    assert np.array_equal(got, want)
    assert 0 < int(want.sum()) < want.size


def test_grouped_check_keeps_each_groups_last_feasible_candidate():
    problem = _problem()
    rng = np.random.default_rng(13)
    # Ten groups of twelve grid points each, as the seed search asks.
    T = rng.uniform(0.0, 1.0, (120, 7)) * rng.choice([0.2, 0.6, 1.5], (120, 1))
    cands = fit_candidates(problem, T)
    groups = np.repeat(np.arange(10), 12)
    plan = SamplePlan.uniform([16, 8, 16, 32, 16, 8, 16])
    full = candidates.feasible_candidates(problem, cands, plan, 0.003, 0.01)
    got = candidates.feasible_candidates(problem, cands, plan, 0.003, 0.01, groups)
    want = np.zeros_like(full)
    for g in range(10):
        idx = np.flatnonzero(full & (groups == g))
        if idx.size:
            want[idx[-1]] = True
    assert np.array_equal(got, want)
    assert 1 < int(want.sum()) < 10 and int(full.sum()) > int(want.sum())
    # The bounds of the compiled loop equal the numpy ones (all checks, no groups).
    ref = _untabulated(problem)
    assert np.array_equal(full, candidates.feasible_candidates(ref, cands, plan, 0.003, 0.01))
    # The numpy path (untabulated limits) keeps the same ones.
    lim = problem.limits
    plain = SegmentProblem(problem.profile_type, problem.length, problem.v_start,
                           problem.v_end,
                           SegmentLimits(lim.v_max, lim.a_acc_max, lim.a_dec_max, lim.j_max,
                                         lambda x: lim.v_lim(x),
                                         lambda x, v, a: lim.path_constraint(x, v, a)))
    assert np.array_equal(candidates.feasible_candidates(plain, cands, plan, 0.003, 0.01,
                                                         groups), want)


@pytest.mark.parametrize("v_start,v_end", [(0.05, 0.1), (0.0, 0.0), (0.05, 0.6)])
def test_search_evaluator_fits_and_checks_as_the_candidate_functions(v_start, v_end):
    # The search's own compiled path (arguments formed once per search) gives
    # what fit_candidates and feasible_candidates give, with and without
    # groups, before and after the sample plan grows; v_end = v_max forces
    # the deceleration block's durations to zero.
    problem = _problem(ProfileType.TYPE_1, v_start, v_end)
    evaluator = asymmetric._Evaluator(problem, np.ones(7), [16, 8, 16, 32, 16, 8, 16],
                                      0.003, 0.01)
    assert evaluator._fixed is not None, "Type 1 under tabulated limits"
    rng = np.random.default_rng(23)
    T = rng.uniform(0.0, 1.0, (600, 7)) * rng.choice([0.1, 0.5, 1.0, 2.0], (600, 1))
    T[::53, 1] = 1e300  # overflows: non-finite fits and states
    groups = np.repeat(np.arange(50), 12)
    for refine in (False, True):
        if refine:
            evaluator.add_samples(T[1], [0.05, 0.4, 1.1])
        for grouping in (None, groups):
            with np.errstate(all="ignore"):
                want_cands = fit_candidates(problem, T)
                want = candidates.feasible_candidates(problem, want_cands, evaluator.plan,
                                                      0.003, 0.01, grouping)
            got_cands, got = evaluator.fit(T, grouping)
            assert np.array_equal(got, want)
            for name in ("durations", "a_acc", "a_dec", "v_end"):
                assert np.array_equal(getattr(got_cands, name), getattr(want_cands, name),
                                      equal_nan=True), name
            if v_end < problem.limits.v_max:  # (no profile can end at v_max under v_lim)
                assert 0 < int(want.sum()) < want.size
            else:
                assert not np.any(got_cands.durations[:, 4:])


def test_search_evaluator_leaves_undecided_rows_to_the_numpy_check(monkeypatch):
    problem = _problem()
    evaluator = asymmetric._Evaluator(problem, np.ones(7), [16, 8, 16, 32, 16, 8, 16],
                                      0.003, 0.01)
    rng = np.random.default_rng(29)
    T = rng.uniform(0.0, 1.0, (120, 7)) * rng.choice([0.2, 0.6, 1.5], (120, 1))
    # The evaluator fits and checks in one compiled call (fit_type1_loop and
    # feasible_loop inside compiled._fit_population).
    loop = compiled._fit_population
    marked = {}

    def undecided_every_fifth(*args):
        loop(*args)
        status = args[-1]
        status[::5] = -1  # as if a state were not finite there
        marked["status"] = status.copy()
        return int(np.count_nonzero(status < 0))

    monkeypatch.setattr(compiled, "_fit_population", undecided_every_fifth)
    cands, got = evaluator.fit(T)
    want = candidates.settle_status(problem, cands, marked["status"], evaluator.plan, 0.003,
                                    0.01, None)
    assert np.array_equal(got, want)
    full = candidates._numpy_velocity_limit_ok(problem, cands, evaluator.plan, 0.003, 0.01)
    assert np.array_equal(got[::5], full[::5]) and 0 < int(full[::5].sum()) < full[::5].size


def test_compiled_dense_check_equals_the_numpy_one():
    problem = _problem()
    rng = np.random.default_rng(17)
    cands = fit_candidates(problem, rng.uniform(0.05, 1.0, (40, 7)))
    seen = set()
    for r in range(40):
        if not (np.all(np.isfinite(cands.durations[r])) and np.isfinite(cands.a_acc[r])
                and np.isfinite(cands.a_dec[r])):
            continue
        T, J = cands.durations[r], cands.jerks[r]
        times = np.concatenate([np.linspace(-0.1, T.sum() + 0.1, 5000),
                                np.concatenate([[0.0], np.cumsum(T)])])
        want = candidates._numpy_violations(problem, T, J, times)
        got = candidates.velocity_violations(problem, T, J, times)
        assert np.array_equal(got, want)
        speed, rate = candidates.tabulated_limits(problem)
        mask = np.zeros(times.size, dtype=bool)
        assert compiled.dense_bad_loop(T, J, problem.v_start, times, *speed, *rate, False,
                                       mask), "finite states: the compiled loop decides"
        assert np.array_equal(times[mask], want)
        first = candidates.velocity_violations(problem, T, J, times, first_only=True)
        assert np.array_equal(first, want[:1])
        # From any start: a violation iff there is one, and it is one of them,
        # the first at or after the start (wrapping around).
        for start in (1, times.size // 2, times.size - 1, times.size + 5):
            hit = candidates.velocity_violations(problem, T, J, times, first_only=True,
                                                 start=start)
            assert hit.size == min(want.size, 1)
            if want.size:
                k = min(start, times.size - 1)
                later = np.flatnonzero(np.isin(times, want) & (np.arange(times.size) >= k))
                expect = times[later[0]] if later.size else want[0]
                assert hit[0] == expect
        seen.add(want.size > 0)
    assert seen == {True, False}, "both passing and failing profiles must be compared"


@pytest.mark.parametrize("v_start,v_end", [(0.05, 0.1), (0.0, 0.0), (0.3, 0.02)])
def test_compiled_type1_families_equal_the_numpy_ones(v_start, v_end, monkeypatch):
    from toas_planner.scurve import time_optimal

    problem = _problem(ProfileType.TYPE_1, v_start, v_end)
    rng = np.random.default_rng(37)
    m = 4000
    # Peak speeds below, inside and beyond what fits into L; block limits
    # scaled as the seed grid scales them, with saturated and unsaturated blocks.
    p = rng.uniform(0.0, 1.2, m)
    p[::13] = max(v_start, v_end)
    scale = rng.choice([1.0, 0.25, 0.06, 0.015, 0.003], (m, 2))
    lim = problem.limits
    args = (scale[:, 0] * lim.j_max, scale[:, 1] * lim.j_max, scale[:, 0] * lim.a_acc_max,
            scale[:, 1] * lim.a_dec_max)
    got = time_optimal.family_durations(problem, p, *args)
    monkeypatch.setattr(time_optimal, "_NUMPY_ONLY", True)
    want = time_optimal.family_durations(problem, p, *args)
    assert np.array_equal(got, want, equal_nan=True)
    assert np.isnan(want[:, 3]).any() and np.isfinite(want[:, 3]).any()
    # Scalar block limits broadcast as numpy broadcasts them.
    want = time_optimal.family_durations(problem, p, lim.j_max, 0.5 * lim.j_max)
    monkeypatch.setattr(time_optimal, "_NUMPY_ONLY", False)
    got = time_optimal.family_durations(problem, p, lim.j_max, 0.5 * lim.j_max)
    assert np.array_equal(got, want, equal_nan=True)


def test_dense_check_forms_the_numpy_sample_times(monkeypatch):
    # The search's dense check of a candidate forms its sample times inside
    # the compiled loop; the numpy path builds them as arrays. Same times,
    # same scan (from the hint, for the first violation only): the same answer.
    from toas_planner.scurve import asymmetric
    from toas_planner.scurve.options import load_options

    problem = _problem()
    options = load_options()
    rng = np.random.default_rng(23)
    T = rng.uniform(0.0, 0.6, (60, 7)) * rng.choice([0.05, 0.3, 1.0], (60, 1))
    T[::7, 3] = 0.0
    T[3::11, [1, 5]] = 0.0
    cands = fit_candidates(problem, T)
    captured = []
    reference = candidates.velocity_violations
    compiled_check = asymmetric._compiled_dense_violations

    def capture(problem, durations, jerks, times, first_only=False, start=0):
        captured.append(np.array(times))
        return reference(problem, durations, jerks, times, first_only, start)

    monkeypatch.setattr(asymmetric, "velocity_violations", capture)
    outcomes = set()
    for r in range(T.shape[0]):
        if not (np.all(np.isfinite(cands.durations[r])) and np.isfinite(cands.a_acc[r])
                and np.isfinite(cands.a_dec[r])):
            continue
        captured.clear()
        with monkeypatch.context() as numpy_path:  # the times built as numpy arrays
            numpy_path.setattr(asymmetric, "_compiled_dense_violations", lambda *a: None)
            every = asymmetric._dense_violations(problem, cands, options, row=r)
        times = captured[0]
        bad = np.isin(times, every)
        total = float(cands.durations[r].sum())
        got = compiled_check(problem, cands, r, total, options, False, 0.0)
        assert got is not None, "finite candidates: the compiled loop decides"
        assert np.array_equal(got, every), r
        assert np.array_equal(asymmetric._dense_violations(problem, cands, options, row=r),
                              every)
        n = times.size - 7 * options.verify_per_phase
        for hint in (0.0, 0.37, 0.999, 1.0):
            got = compiled_check(problem, cands, r, total, options, True, hint)
            assert got.size == min(every.size, 1)
            if every.size:
                start = min(int(round(hint * (n - 1))), times.size - 1)
                later = np.flatnonzero(bad & (np.arange(times.size) >= start))
                want = times[later[0]] if later.size else times[np.flatnonzero(bad)[0]]
                assert got[0] == want, (r, hint)
        outcomes.add(every.size > 0)
    assert outcomes == {True, False}, "both passing and failing candidates must be compared"


@pytest.mark.parametrize("kind,v_start,v_end", [(ProfileType.TYPE_1, 0.02, 0.1),
                                                (ProfileType.TYPE_1, 0.0, 0.0),
                                                (ProfileType.TYPE_2_1, 0.05, 0.5)])
def test_compiled_skewed_bisection_equals_the_numpy_one(kind, v_start, v_end, monkeypatch):
    from toas_planner.scurve import time_optimal

    rng = np.random.default_rng(23)
    outcomes = set()
    for length in (0.002, 0.01, 0.05, 0.4, 3.0):
        problem = _problem(kind, v_start, v_end, length=length)
        lim = problem.limits
        s1, s7 = rng.uniform(0.001, 1.0, (2, 300))
        one = np.ones(300)
        shapes = np.stack([s1 * lim.j_max, one * lim.j_max, one * lim.a_acc_max,
                           one * lim.j_max, s7 * lim.j_max, one * lim.a_dec_max], axis=1)
        lo, hi = time_optimal.skewed_speed_range(problem, shapes)
        monkeypatch.setattr(time_optimal, "_NUMPY_ONLY", True)
        want_lo, want_hi = time_optimal.skewed_speed_range(problem, shapes)
        monkeypatch.setattr(time_optimal, "_NUMPY_ONLY", False)
        assert np.array_equal(lo, want_lo)
        assert np.array_equal(hi, want_hi, equal_nan=True)
        top = lim.v_max if kind is ProfileType.TYPE_1 else min(v_end, lim.v_max)
        outcomes |= {"none" if np.isnan(h) else "top" if h == top else "bisected" for h in hi}
    assert {"top", "bisected"} <= outcomes
    if kind is ProfileType.TYPE_1 and v_start != v_end:  # from rest to rest everything fits
        assert "none" in outcomes


@pytest.mark.parametrize("kind,v_start,v_end", [(ProfileType.TYPE_1, 0.02, 0.1),
                                                (ProfileType.TYPE_2_1, 0.05, 0.5)])
@pytest.mark.parametrize("count", [1, compiled.SKEWED_BLOCK - 1, compiled.SKEWED_BLOCK,
                                   compiled.SKEWED_BLOCK + 1, 203])
@pytest.mark.parametrize("iterations", [1, 7, 60])
def test_skewed_bisection_by_blocks_equals_the_numpy_one(kind, v_start, v_end, count, iterations,
                                                         monkeypatch):
    # The compiled bisection takes its families a block at a time, side by
    # side, and leaves a block once every bracket in it has closed: whatever
    # the count (a short last block, a single family), the step budget (open
    # brackets when it runs out) and where each family's top lies, the tops
    # are the numpy bisection's, which takes every step for every family.
    from toas_planner.scurve import time_optimal

    rng = np.random.default_rng(1000 * count + iterations)
    bisected = 0
    for length in (0.01, 0.05, 0.4):
        problem = _problem(kind, v_start, v_end, length=length)
        lim = problem.limits
        s1, s7, s3 = rng.uniform(0.003, 1.0, (3, count))
        one = np.ones(count)
        shapes = np.stack([s1 * lim.j_max, s3 * lim.j_max, one * lim.a_acc_max,
                           one * lim.j_max, s7 * lim.j_max, one * lim.a_dec_max], axis=1)
        lo, hi = time_optimal.skewed_speed_range(problem, shapes, iterations)
        monkeypatch.setattr(time_optimal, "_NUMPY_ONLY", True)
        want_lo, want_hi = time_optimal.skewed_speed_range(problem, shapes, iterations)
        monkeypatch.setattr(time_optimal, "_NUMPY_ONLY", False)
        assert np.array_equal(lo, want_lo)
        assert np.array_equal(hi, want_hi, equal_nan=True)
        top = lim.v_max if kind is ProfileType.TYPE_1 else min(v_end, lim.v_max)
        bisected += int(np.sum(np.isfinite(hi) & (hi != top)))
    assert bisected > 0, "bisected families must be compared"


@pytest.mark.parametrize("v_start,v_end", [(0.02, 0.1), (0.0, 0.0), (0.3, 0.02)])
@pytest.mark.parametrize("m", [2000, 2003, compiled.SKEWED_BLOCK + 1])
def test_compiled_skewed_families_equal_the_numpy_ones(v_start, v_end, m):
    # The compiled members are formed a block at a time (m: whole blocks, a
    # short last block).
    from toas_planner.scurve import time_optimal

    rng = np.random.default_rng(41 + m)
    fits = set()
    for length in (0.002, 0.05, 0.4, 3.0):
        problem = _problem(ProfileType.TYPE_1, v_start, v_end, length=length)
        lim = problem.limits
        # Peak speeds below, at, inside and beyond what fits into L; gentle to
        # hard outer jerks, saturated and unsaturated blocks.
        p = rng.uniform(0.0, 1.2, m)
        p[::11] = max(v_start, v_end)
        s1, s7 = rng.choice(np.geomspace(1.0, 0.003, 30), (2, m))
        one = np.ones(m)
        shapes = np.stack([s1 * lim.j_max, one * lim.j_max, one * lim.a_acc_max,
                           one * lim.j_max, s7 * lim.j_max, one * lim.a_dec_max], axis=1)
        rows = rng.permutation(m)
        want = time_optimal.skewed_family_durations(problem, p, shapes[rows])
        got = np.empty((m, 7))
        compiled.family_skewed_type1_loop(float(length), v_start, v_end, p, shapes, rows, got)
        assert np.array_equal(got, want, equal_nan=True)
        fits |= set(np.isnan(want[:, 3]).tolist())
    assert fits == {True, False}, "members that fit and that do not must be compared"


@pytest.mark.parametrize("v_start,v_end", [(0.02, 0.1), (0.0, 0.05)])
def test_skewed_seed_grid_is_compiled_with_the_python_seeds(v_start, v_end, monkeypatch):
    # The skewed families' grid bisection runs in the compiled loop (as the
    # symmetric one) and finds the seeds of the Python bisection, with the same
    # evaluation count; a declined (undecided) compiled call leaves it to Python.
    from toas_planner.scurve.options import AsymmetricOptions

    options = AsymmetricOptions()
    problem = _problem(ProfileType.TYPE_1, v_start, v_end)
    scales = [(a, b) for a in options.seed_skewed_scales[::2]
              for b in options.seed_skewed_scales[::2]]
    make = lambda: asymmetric._Evaluator(problem, np.ones(7), options.samples_per_phase,  # noqa
                                         options.v_lim_margin, options.constraint_margin)
    calls = []
    loop = compiled.seed_grid_type1_loop

    def counted(*args):
        code, evaluations = loop(*args)
        calls.append((args[4], code))  # the skewed flag; 0: not declined
        return code, evaluations
    monkeypatch.setattr(compiled, "seed_grid_type1_loop", counted)
    compiled_ev, python_ev, declined_ev = make(), make(), make()
    got = asymmetric._seeds_for_scales(problem, options, compiled_ev, scales, skewed=True)
    assert calls == [(True, 0)]
    with monkeypatch.context() as m:
        m.setattr(asymmetric, "_compiled_seed_grid", lambda *args: None)
        want = asymmetric._seeds_for_scales(problem, options, python_ev, scales, skewed=True)
    assert np.array_equal(got[0], want[0]) and got[1] == want[1] and len(got[1]) > 0
    assert compiled_ev.count == python_ev.count
    monkeypatch.setattr(compiled, "seed_grid_type1_loop", lambda *args: (1, 10**6))
    declined = asymmetric._seeds_for_scales(problem, options, declined_ev, scales,
                                            skewed=True)
    assert np.array_equal(declined[0], want[0]) and declined[1] == want[1]
    assert declined_ev.count == python_ev.count


@pytest.mark.parametrize("v_start,v_end", [(0.05, 0.1), (0.0, 0.0), (0.3, 0.02)])
def test_compiled_polish_equals_the_python_one(v_start, v_end, monkeypatch):
    from toas_planner.scurve.options import AsymmetricOptions

    options = AsymmetricOptions()
    problem = _problem(ProfileType.TYPE_1, v_start, v_end)
    make = lambda: asymmetric._Evaluator(problem, np.ones(7), options.samples_per_phase,  # noqa
                                         options.v_lim_margin, options.constraint_margin)
    seeds = asymmetric._seed_population(problem, options, make())
    assert seeds.shape[0] > 0
    lower, upper = asymmetric._bounds(problem, seeds, np.ones(7), options)
    rng = np.random.default_rng(17)
    # Seeds (feasible) and log-perturbed seeds (feasible or not).
    starts = list(seeds[:4]) + list(seeds[rng.integers(0, seeds.shape[0], 12)]
                                    * np.exp(rng.uniform(-0.2, 0.2, (12, 7))))
    codes = []
    loop = compiled.polish_type1_loop

    def recorded(*args):
        code, evaluations = loop(*args)
        codes.append(code)
        return code, evaluations
    moved = 0
    for x in starts:
        compiled_ev, python_ev = make(), make()
        with monkeypatch.context() as m:
            m.setattr(compiled, "polish_type1_loop", recorded)
            got = asymmetric._polish(np.array(x), compiled_ev, lower, upper, options)
        with monkeypatch.context() as m:
            m.setattr(asymmetric, "_compiled_polish", lambda *args: None)
            want = asymmetric._polish(np.array(x), python_ev, lower, upper, options)
        assert np.array_equal(got, want)
        assert compiled_ev.count == python_ev.count
        moved += not np.array_equal(want, x)
    assert moved > 0, "some polish must shorten its start"
    assert 0 in codes, "the compiled loop itself must have polished (not only declined)"
    # A declined (undecided) compiled call: the Python polish, its count only.
    monkeypatch.setattr(compiled, "polish_type1_loop", lambda *args: (1, 99))
    declined_ev, python_ev = make(), make()
    got = asymmetric._polish(np.array(starts[0]), declined_ev, lower, upper, options)
    monkeypatch.setattr(asymmetric, "_compiled_polish", lambda *args: None)
    want = asymmetric._polish(np.array(starts[0]), python_ev, lower, upper, options)
    assert np.array_equal(got, want) and declined_ev.count == python_ev.count


def test_compiled_speed_range_equals_the_scipy_one(monkeypatch):
    # speed_range of Type 1 (what the symmetric baseline and the seed families
    # ask) through the compiled peak speed, against max_peak_velocity.
    from toas_planner.scurve import time_optimal

    rng = np.random.default_rng(31)
    kinds = set()
    for _ in range(400):
        length = float(rng.choice([1e-3, 0.01, 0.05, 0.2, 1.0]) * rng.uniform(0.5, 1.5))
        vs, ve = (float(v) for v in rng.uniform(0.0, 0.4, 2) * rng.integers(0, 2, 2))
        lim = SegmentLimits(max(vs, ve) + float(rng.uniform(0.0, 0.6)), 2.0, 2.0, 20.0)
        problem = SegmentProblem(ProfileType.TYPE_1, length, vs, ve, lim)
        sa, sd = rng.choice([1.0, 0.25, 0.06, 0.015], 2)
        args = (lim.j_max * sa, lim.j_max * sd)
        kwargs = dict(a_acc=lim.a_acc_max * sa, a_dec=lim.a_dec_max * sd)
        if rng.random() < 0.3:
            kwargs["v_cap"] = lim.v_max * 0.5 + 0.5 * max(vs, ve)
        got = time_optimal.speed_range(problem, *args, **kwargs)
        monkeypatch.setattr(time_optimal, "_NUMPY_ONLY", True)
        want = time_optimal.speed_range(problem, *args, **kwargs)
        monkeypatch.setattr(time_optimal, "_NUMPY_ONLY", False)
        assert got == want, (length, vs, ve, sa, sd)
        kinds.add("none" if want is None else "range")
    assert kinds == {"none", "range"}


def test_compiled_peak_speed_equals_max_peak_velocity():
    from toas_planner.scurve.transitions import max_peak_velocity

    rng = np.random.default_rng(29)
    kinds = set()
    for _ in range(300):
        length = float(rng.choice([1e-3, 0.01, 0.05, 0.2, 1.0]) * rng.uniform(0.5, 1.5))
        vs, ve = (float(v) for v in rng.uniform(0.0, 0.4, 2) * rng.integers(0, 2, 2))
        cap = max(vs, ve) + float(rng.uniform(0.0, 0.6))
        m = 40
        scale = rng.choice([1.0, 0.25, 0.06, 0.015], (2, m))
        a_acc, a_dec = 2.0 * scale
        j_acc, j_dec = 20.0 * scale
        top = np.empty(m)
        state = np.empty(m, dtype=np.int8)
        compiled.peak_speed_loop(length, vs, ve, cap, a_acc, a_dec, j_acc, j_dec, top, state)
        for k in range(m):
            want = max_peak_velocity(length, vs, ve, cap, float(a_acc[k]), float(a_dec[k]),
                                     float(j_acc[k]), float(j_dec[k]))
            assert state[k] >= 0
            if want is None:
                assert state[k] == 0
                kinds.add("none")
            else:
                assert state[k] == 1 and top[k] == want, (length, vs, ve, cap, k)
                kinds.add("cap" if want == cap else "root")
    assert kinds == {"none", "cap", "root"}


#: Found by drawing limits and speeds that are not short binary fractions: the
#: quadratic root of max_peak_velocity, where a square formed as ``x ** 2``
#: (libm's pow, not always correctly rounded) and as ``x * x`` differ in the
#: last bit (of v_start, v_end and v_start).
_SQUARE_EDGES = [
    (1.8322049129374758, 0.6742673262576934, 0.36205692439994985, 3.3851892000806347,
     1.4575522528028848, 2.9701306903471547, 13.016761973581108, 10.088774741318737),
    (1.799366295173545, 0.5171253447564108, 0.6470415207761188, 3.5786672364419525,
     1.0309370452270137, 1.0869653235743493, 13.740072891118034, 15.153976434261061),
    (0.6510588779415262, 0.8175101137429948, 0.0823515481653414, 1.4876465748817043,
     0.9035582330770953, 2.155160773030897, 17.725444396420258, 18.899487209486182),
]


@pytest.mark.parametrize("case", range(len(_SQUARE_EDGES) + 1))
def test_compiled_peak_speed_equals_max_peak_velocity_for_any_floats(case):
    # The limits above are products of short binary fractions, whose squares
    # are exact either way; these are not. Case 0-2: known edges; 3: a draw.
    from toas_planner.scurve.transitions import max_peak_velocity

    if case < len(_SQUARE_EDGES):
        draws = [_SQUARE_EDGES[case]]
    else:
        rng = np.random.default_rng(43)
        draws = [(float(rng.uniform(0.05, 2.0)), vs, ve,
                  max(vs, ve) + float(rng.uniform(0.5, 3.0)),
                  *(float(x) for x in rng.uniform(0.2, 3.0, 2)),
                  *(float(x) for x in rng.uniform(1.0, 20.0, 2)))
                 for vs, ve in rng.uniform(0.0, 1.0, (3000, 2)).tolist()]
    for length, vs, ve, cap, aa, ad, ja, jd in draws:
        top, state = np.empty(1), np.empty(1, dtype=np.int8)
        compiled.peak_speed_loop(length, vs, ve, cap, np.array([aa]), np.array([ad]),
                                 np.array([ja]), np.array([jd]), top, state)
        want = max_peak_velocity(length, vs, ve, cap, aa, ad, ja, jd)
        if state[0] < 0:
            continue
        got = None if state[0] == 0 else float(top[0])
        assert got == want, (length, vs, ve, cap, aa, ad, ja, jd)


def test_compiled_peak_speed_equals_max_peak_velocity_at_zero_acceleration():
    # A block of zero acceleration never changes the speed: its distance is
    # infinite (the compiled loop's numpy divisions), so a profile fits only
    # where that block has nothing to do. The Python reference divided by
    # zero (ZeroDivisionError); it now divides as the loop does, no warning.
    import warnings

    from toas_planner.scurve.transitions import max_peak_velocity

    cases = [(length, vs, ve, 1.0, aa, ad, 10.0, 10.0)
             for length in (0.0, 0.01, 1.0)
             for vs, ve in ((0.0, 0.0), (0.2, 0.2), (0.0, 0.3), (0.3, 0.1), (0.5, 0.5))
             for aa, ad in ((0.0, 0.0), (0.0, 2.0), (2.0, 0.0), (-0.0, 2.0))]
    answers = set()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for length, vs, ve, cap, aa, ad, ja, jd in cases:
            top, state = np.empty(1), np.empty(1, dtype=np.int8)
            compiled.peak_speed_loop(length, vs, ve, cap, np.array([aa]), np.array([ad]),
                                     np.array([ja]), np.array([jd]), top, state)
            assert state[0] >= 0  # the loop decides every one itself
            got = None if state[0] == 0 else float(top[0])
            want = max_peak_velocity(length, vs, ve, cap, aa, ad, ja, jd)
            assert got == want, (length, vs, ve, aa, ad, got, want)
            answers.add(got)
    # Both kinds occur: none fits (a speed change a zero-acceleration block
    # would have to make), and the end speed (the other block makes it).
    assert None in answers and {0.0, 0.2, 0.3, 0.5} <= answers


def test_the_peak_speed_references_divide_by_zero_as_numpy():
    from toas_planner.scurve import transitions

    inf = float("inf")
    with np.errstate(all="ignore"):
        for x, y in ((1.0, 0.0), (-1.0, 0.0), (1.0, -0.0), (0.0, 0.0), (float("nan"), 0.0),
                     (3.0, 2.0), (inf, 0.0)):
            want = float(np.float64(x) / np.float64(y))
            got = transitions._quotient(x, y)
            assert got == want or (got != got and want != want), (x, y, got, want)
    assert transitions._block_distance_float(0.0, 0.3, 0.0, 10.0) == inf
    assert transitions._block_distance_float(0.2, 0.2, 0.0, 10.0) == 0.0


@pytest.mark.parametrize("v_start,v_end", [(0.05, 0.1), (0.0, 0.0), (0.2, 0.2), (0.3, 0.0)])
def test_compiled_type1_fit_equals_the_numpy_one(v_start, v_end, monkeypatch):
    problem = _problem(ProfileType.TYPE_1, v_start, v_end)
    rng = np.random.default_rng(31)
    T = rng.uniform(0.0, 1.0, (5000, 7)) * rng.choice([1e-3, 0.1, 1.0, 3.0], (5000, 1))
    T[rng.random((5000, 7)) < 0.15] = 0.0  # empty phases
    T[7::100, [0, 1, 2, 4, 5, 6]] = 0.0  # cruise only
    T[9::100, :3] = 0.0  # deceleration block only
    T[11::100, 4:] = 0.0  # acceleration block only
    T[::211] = np.nan
    T[5::307, 4] = np.inf
    with np.errstate(all="ignore"):
        got = fit_candidates(problem, T)
        monkeypatch.setattr(candidates, "_NUMPY_ONLY", True)
        want = fit_candidates(problem, T)
    for name in ("durations", "a_acc", "a_dec", "v_end"):
        assert np.array_equal(getattr(got, name), getattr(want, name), equal_nan=True), name
    assert np.isnan(want.a_acc).any() and np.isfinite(want.a_acc).any()


def _woa_case(seed, v_start, v_end):
    problem = _problem(ProfileType.TYPE_1, v_start, v_end)
    evaluator = asymmetric._Evaluator(problem, np.ones(7), [16, 8, 16, 32, 16, 8, 16],
                                      0.003, 0.01)
    assert evaluator._fixed is not None, "Type 1 under tabulated limits"
    rng = np.random.default_rng(seed)
    upper = rng.uniform(0.2, 1.5, 7)
    # Seeds that may be feasible (a scaled-down profile), the rest uniform in the box.
    pop = rng.uniform(0.0, 1.0, (12, 7)) * upper
    return problem, evaluator, pop, np.zeros(7), upper


@pytest.mark.parametrize("seed,v_start,v_end", [(1, 0.05, 0.1), (2, 0.0, 0.0), (3, 0.2, 0.05),
                                                (4, 0.05, 0.1), (5, 0.0, 0.3)])
def test_compiled_woa_equals_maximize_woa(seed, v_start, v_end):
    # The same random numbers, moves and fits: the same best agent bit for bit,
    # the same counts, and the generator left in the same state.
    from toas_planner.scurve.options import AsymmetricOptions
    from toas_planner.scurve.woa import maximize_woa

    options = AsymmetricOptions()
    problem, evaluator, pop, lower, upper = _woa_case(seed, v_start, v_end)
    rng_a, rng_b = np.random.default_rng([seed, 7]), np.random.default_rng([seed, 7])
    want = maximize_woa(evaluator, pop, lower, upper, options.iterations, rng_a,
                        options.spiral_b, options.spiral_l_range)
    count = evaluator.count
    got = evaluator.woa(pop, lower, upper, options, rng_b)
    assert got.status is want.status
    assert (got.best_x is None) == (want.best_x is None)
    if want.best_x is not None:
        assert np.array_equal(got.best_x, want.best_x) and got.best_fitness == want.best_fitness
    assert (got.evaluations, got.accepted) == (want.evaluations, want.accepted)
    assert evaluator.count - count == count  # one WOA's evaluations each
    assert rng_a.random() == rng_b.random()


def test_compiled_woa_moves_agents_and_finds_a_better_profile():
    # Not a vacuous equality: the search accepts moves and improves on its best seed.
    from toas_planner.scurve.options import AsymmetricOptions

    problem, evaluator, pop, lower, upper = _woa_case(1, 0.05, 0.1)
    fitness, ok = evaluator(np.clip(pop, lower, upper))
    got = evaluator.woa(pop, lower, upper, AsymmetricOptions(), np.random.default_rng(8))
    assert got.accepted > 0 and got.best_fitness > np.max(np.where(ok, fitness, -np.inf))


def test_compiled_woa_hands_an_undecided_sweep_to_maximize_woa(monkeypatch):
    # Where the compiled check leaves a candidate undecided, the Python WOA runs
    # from the same random state (and its numpy check settles the candidate).
    from toas_planner.scurve.options import AsymmetricOptions
    from toas_planner.scurve.woa import maximize_woa

    options = AsymmetricOptions()
    problem, evaluator, pop, lower, upper = _woa_case(2, 0.05, 0.1)
    want = maximize_woa(evaluator, pop, lower, upper, options.iterations,
                        np.random.default_rng(9), options.spiral_b, options.spiral_l_range)
    calls = []

    def undecided(*args):
        calls.append(1)
        return 1, -np.inf, 0

    monkeypatch.setattr(compiled, "woa_type1_loop", undecided)
    rng = np.random.default_rng(9)
    count = evaluator.count
    got = evaluator.woa(pop, lower, upper, options, rng)
    assert calls and np.array_equal(got.best_x, want.best_x)
    assert evaluator.count - count == want.evaluations
    rng_ref = np.random.default_rng(9)
    maximize_woa(evaluator, pop, lower, upper, options.iterations, rng_ref, options.spiral_b,
                 options.spiral_l_range)
    assert rng_ref.random() == rng.random()


def test_sweep_draws_are_the_per_sweep_stream():
    from toas_planner.scurve.woa import sweep_draws

    for low, high in ((0.0, 1.0), (-1.0, 1.0), (0.25, 0.75)):
        a, b = np.random.default_rng(11), np.random.default_rng(11)
        draws = sweep_draws(a, 12, 4, (low, high))
        for k in range(4):
            for want, got in ((b.random(12), draws.r1[k]), (b.random(12), draws.r2[k]),
                              (b.random(12), draws.p[k]), (b.uniform(low, high, 12),
                                                           draws.ell[k]),
                              (b.integers(0, 12, 12), draws.partner[k])):
                assert np.array_equal(got, want)
        assert a.random() == b.random()


def _naive_seeds(problem, options, evaluator, scales, skewed):
    """The seed grid bisection as first written: every pair in every round."""
    keep, lo, hi, durations, _ = asymmetric._family(problem, scales, skewed)
    rows = [scales[k] for k in keep]
    every = np.arange(len(rows))
    g = options.seed_grid
    frac = np.linspace(0.0, 1.0, g)
    best_t = [None] * len(rows)
    for _ in range(options.seed_rounds):
        p = lo[:, None] + (hi - lo)[:, None] * frac[None, :]
        cands, ok = evaluator.fit(durations(p.reshape(-1), np.repeat(every, g)),
                                  groups=np.repeat(every, g))
        ok = ok.reshape(len(rows), g)
        has = ok.any(axis=1)
        k = g - 1 - np.argmax(ok[:, ::-1], axis=1)
        for r in np.flatnonzero(has):
            best_t[r] = cands.durations[r * g + k[r]]
        lo, hi = (np.where(has, p[every, k], lo),
                  np.where(has, p[every, np.minimum(k + 1, g - 1)], lo))
        if np.all(hi <= lo):
            break
    seeds = np.array([t for t in best_t if t is not None]).reshape(-1, 7)
    pairs = [r for r, t in zip(rows, best_t) if t is not None]
    order = np.argsort(seeds @ evaluator.weights, kind="stable")
    return seeds[order], [pairs[k] for k in order]


@pytest.mark.parametrize("python_grid", [False, True], ids=["compiled", "python"])
@pytest.mark.parametrize("v_start,v_end,skewed", [(0.05, 0.1, False), (0.0, 0.0, False),
                                                  (0.3, 0.02, False), (0.02, 0.1, True),
                                                  (0.0, 0.05, True)])
def test_seed_bisection_skips_closed_pairs_with_the_same_seeds(v_start, v_end, skewed,
                                                               python_grid, monkeypatch):
    # A pair whose bracket closed (no feasible grid point, or its top one) is not
    # evaluated again: the same seeds and pairs as evaluating every pair every
    # round, for fewer evaluations.
    from toas_planner.scurve.options import AsymmetricOptions

    options = AsymmetricOptions()
    if python_grid:  # the Python bisection (where the compiled grid does not apply)
        monkeypatch.setattr(asymmetric, "_compiled_seed_grid", lambda *args: None)
    problem = _problem(ProfileType.TYPE_1, v_start, v_end)
    scales = ([(a, b) for a in options.seed_skewed_scales[::3]
               for b in options.seed_skewed_scales[::3]] if skewed else
              [(a, b) for a in options.seed_jerk_scales_fine for b in options.seed_jerk_scales])
    evaluators = [asymmetric._Evaluator(problem, np.ones(7), options.samples_per_phase,
                                        options.v_lim_margin, options.constraint_margin)
                  for _ in range(2)]
    want = _naive_seeds(problem, options, evaluators[0], scales, skewed)
    got = asymmetric._seeds_for_scales(problem, options, evaluators[1], scales, skewed)
    assert np.array_equal(got[0], want[0]) and got[1] == want[1]
    assert 0 < len(got[1]) < len(scales)  # some pairs find a seed, some close without one
    assert evaluators[1].count <= evaluators[0].count
    if skewed:  # skewed pairs without a member that fits close in the first round
        assert evaluators[1].count < evaluators[0].count


def test_compiled_seed_grid_hands_an_undecided_round_to_the_python_bisection(monkeypatch):
    from toas_planner.scurve.options import AsymmetricOptions

    options = AsymmetricOptions()
    problem = _problem(ProfileType.TYPE_1, 0.05, 0.1)
    scales = [(a, b) for a in options.seed_jerk_scales for b in options.seed_jerk_scales]
    make = lambda: asymmetric._Evaluator(problem, np.ones(7), options.samples_per_phase,  # noqa
                                         options.v_lim_margin, options.constraint_margin)
    compiled_ev, python_ev = make(), make()
    want = asymmetric._seeds_for_scales(problem, options, compiled_ev, scales)
    monkeypatch.setattr(compiled, "seed_grid_type1_loop", lambda *args: (1, 10**6))
    got = asymmetric._seeds_for_scales(problem, options, python_ev, scales)
    assert np.array_equal(got[0], want[0]) and got[1] == want[1] and len(got[1]) > 0
    # The declined compiled call counts none of its evaluations.
    assert compiled_ev.count == python_ev.count


def test_the_seed_grids_pairs_and_fractions_are_formed_once_as_before():
    from toas_planner.scurve.options import AsymmetricOptions

    skew = AsymmetricOptions().seed_skewed_scales
    pairs = asymmetric._grid_pairs(tuple(skew))
    assert pairs == tuple((a, b) for a in skew for b in skew)  # outer: the first scale
    assert asymmetric._grid_pairs(tuple(skew)) is pairs
    frac = asymmetric._grid_fractions(10)
    assert np.array_equal(frac, np.linspace(0.0, 1.0, 10))
    # One array shared by every search: read-only, so no caller can change the others'.
    assert asymmetric._grid_fractions(10) is frac and not frac.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        frac[1] = 0.5
    assert np.array_equal(asymmetric._grid_fractions(10), np.linspace(0.0, 1.0, 10))


def test_rate_term_tests_equal_the_ratios_comparisons():
    # _rate_exceeds (not ratio <= bound) and _rate_over (ratio > limit) combine
    # their joint terms without a branch per joint: the same answers as the
    # ratio's own comparison, on seeded tables with terms at, around, over the
    # bound, infinite and NaN, and on the joint path's own table.
    rng = np.random.default_rng(23)
    answers = set()
    for trial in range(300):
        n = int(rng.integers(1, 10))
        count = int(rng.integers(2, 40))
        table = rng.uniform(-1.0, 1.0, (count - 1, 2 * (2 * n + 1))) * rng.choice([0.1, 1.0, 3.0])
        if trial % 3 == 0:
            table.flat[rng.integers(0, table.size, 3)] = rng.choice([np.nan, np.inf, -np.inf],
                                                                    3)
        s_lo, h = float(rng.uniform(-1.0, 1.0)), float(rng.uniform(1e-3, 0.1))
        for _ in range(40):
            s = s_lo + float(rng.uniform(-0.1, 1.1)) * h * (count - 1)
            v, a = float(rng.uniform(-1.5, 1.5)), float(rng.uniform(-3.0, 3.0))
            ratio = compiled._rate_ratio(s, v, a, s_lo, h, count, table, n)
            # Bounds at the ratio itself and its neighbours, and arbitrary ones.
            for bound in (ratio, np.nextafter(ratio, np.inf), np.nextafter(ratio, -np.inf),
                          float(rng.uniform(0.0, 2.0)), 1.0):
                if np.isnan(bound):
                    bound = 1.0
                exceeds = compiled._rate_exceeds(s, v, a, s_lo, h, count, table, n, bound)
                over = compiled._rate_over(s, v, a, s_lo, h, count, table, n, bound)
                assert exceeds == (not ratio <= bound), (trial, s, v, a, bound)
                assert over == (ratio > bound), (trial, s, v, a, bound)
                answers.add((exceeds, over, bool(np.isnan(ratio))))
    assert answers == {(True, True, False), (False, False, False), (True, False, True)}
    tab = JointRateConstraint(_joint_path(), QD, QDD).rate_table
    for s, v, a in rng.uniform([0.0, 0.0, -3.0], [0.6, 0.6, 3.0], (2000, 3)):
        ratio = compiled._rate_ratio(s, v, a, tab.s_lo, tab.h, tab.count, tab.table, tab.n)
        for bound in (ratio, np.nextafter(ratio, -np.inf), 1.0):
            assert compiled._rate_exceeds(s, v, a, tab.s_lo, tab.h, tab.count, tab.table,
                                          tab.n, bound) == (not ratio <= bound)
            assert compiled._rate_over(s, v, a, tab.s_lo, tab.h, tab.count, tab.table, tab.n,
                                       bound) == (ratio > bound)


def test_the_grids_scale_arrays_and_the_uniform_plan_are_formed_once_as_before():
    from toas_planner.scurve.options import AsymmetricOptions

    options = AsymmetricOptions()
    for scales in (options.seed_jerk_scales, options.seed_jerk_scales_fine,
                   options.seed_skewed_scales):
        grid = tuple(scales)
        s_acc, s_dec = asymmetric._grid_scales(grid)
        pairs = np.array(asymmetric._grid_pairs(grid), dtype=float)
        assert np.array_equal(s_acc, pairs[:, 0]) and np.array_equal(s_dec, pairs[:, 1])
        assert asymmetric._grid_scales(grid)[0] is s_acc
        assert not s_acc.flags.writeable and not s_dec.flags.writeable
    per_phase = tuple(options.samples_per_phase)
    want = SamplePlan.uniform(per_phase)
    first, second = asymmetric._uniform_plan(per_phase), asymmetric._uniform_plan(per_phase)
    for plan in (first, second):
        assert np.array_equal(plan.phase, want.phase) and plan.phase.dtype == want.phase.dtype
        assert np.array_equal(plan.fraction, want.fraction)
        # Writable copies (a plan of one search never shares the other's arrays).
        assert plan.phase.flags.writeable and plan.fraction.flags.writeable
    assert not np.shares_memory(first.fraction, second.fraction)
    first.fraction[0] = 0.5
    assert np.array_equal(asymmetric._uniform_plan(per_phase).fraction, want.fraction)


@pytest.mark.parametrize("v_start,v_end", [(0.05, 0.1), (0.0, 0.0), (0.3, 0.02), (0.0, 0.05)])
def test_seeds_of_a_grid_equal_those_of_its_pairs(v_start, v_end):
    # _seeds_for_scales given the grid (its family cache key and the pairs'
    # arrays formed once): the same seeds, pairs and evaluation count as given
    # the pairs alone, on the coarse, fine and skewed grids, and each grid's
    # families formed once per search.
    from toas_planner.scurve.options import AsymmetricOptions

    options = AsymmetricOptions()
    problem = _problem(ProfileType.TYPE_1, v_start, v_end)
    make = lambda: asymmetric._Evaluator(problem, np.ones(7), options.samples_per_phase,  # noqa
                                         options.v_lim_margin, options.constraint_margin)
    found = 0
    for scales, skewed in ((options.seed_jerk_scales, False),
                           (options.seed_jerk_scales_fine, False),
                           (options.seed_skewed_scales, True)):
        grid = tuple(scales)
        pairs = asymmetric._grid_pairs(grid)
        by_grid, by_pairs = make(), make()
        for _ in range(2):  # the second call takes the cached families
            got = asymmetric._seeds_for_scales(problem, options, by_grid, pairs, skewed,
                                               grid=grid)
            want = asymmetric._seeds_for_scales(problem, options, by_pairs, list(pairs),
                                                skewed)
            assert np.array_equal(got[0], want[0]) and got[1] == want[1]
            assert by_grid.count == by_pairs.count
        assert list(by_grid.families) == [(grid, skewed, "grid")]
        fam_grid, fam_pairs = by_grid.families[(grid, skewed, "grid")], \
            by_pairs.families[(tuple(pairs), skewed)]
        assert fam_grid[0] == fam_pairs[0]
        for a, b in zip(fam_grid[1:3] + fam_grid[4:], fam_pairs[1:3] + fam_pairs[4:]):
            assert np.array_equal(a, b)
        found += len(got[1])
    assert found > 0


@pytest.mark.parametrize("kind,v_start,v_end", [(ProfileType.TYPE_2_1, 0.05, 0.5),
                                                (ProfileType.TYPE_2_1, 0.0, 0.3),
                                                (ProfileType.TYPE_2_2, 0.5, 0.05),
                                                (ProfileType.TYPE_2_2, 0.3, 0.0)])
@pytest.mark.parametrize("compiled_ranges", [False, True])
def test_families_ask_speed_range_once_per_block_scale_with_the_same_ranges(
        kind, v_start, v_end, compiled_ranges, monkeypatch):
    # Type 2.1's speed range depends on the acceleration block alone, 2.2's on
    # the deceleration block alone: _family asks once per scale of that block,
    # and its families are those of asking every pair. Type 2.1's compiled
    # ranges (compiled.end_speed_loop) ask none, with the same families.
    from toas_planner.scurve import time_optimal
    from toas_planner.scurve.options import AsymmetricOptions

    monkeypatch.setattr(asymmetric, "_COMPILED_TYPE21_GRID", compiled_ranges)
    options = AsymmetricOptions()
    for length in (0.4, 0.02, 0.002):
        problem = _problem(kind, v_start, v_end, length=length)
        lim = problem.limits
        fine = tuple(options.seed_jerk_scales_fine)
        pairs = asymmetric._grid_pairs(fine)
        asked = []
        real = time_optimal.speed_range

        def counted(*args, **kwargs):
            asked.append(1)
            return real(*args, **kwargs)
        monkeypatch.setattr(asymmetric, "speed_range", counted)
        keep, lo, hi, durations, block = asymmetric._family(problem, pairs, False)
        assert len(asked) == (0 if compiled_ranges and kind is ProfileType.TYPE_2_1
                              else len(fine))
        want = [real(problem, lim.j_max * a, lim.j_max * b, a_acc=lim.a_acc_max * a,
                     a_dec=lim.a_dec_max * b) for a, b in pairs]
        assert keep == [k for k, span in enumerate(want) if span is not None]
        assert lo.tolist() == [want[k][0] for k in keep]
        assert hi.tolist() == [want[k][1] for k in keep]
        rows = np.arange(len(keep))
        if keep:
            p = lo + 0.5 * (hi - lo)
            sa, sd = np.array(pairs)[keep].T
            ref = time_optimal.family_durations(problem, p, sa * lim.j_max, sd * lim.j_max,
                                                sa * lim.a_acc_max, sd * lim.a_dec_max)
            assert np.array_equal(durations(p, rows), ref, equal_nan=True)


def test_interpolation_finds_far_intervals_as_numpy_interp():
    # _interp grows a bracket from its guess (8, 24, 56, ... nodes) before
    # bisecting: the same values as numpy.interp for jumps of every length, up
    # and down, on long uneven grids (a guess at every node of one of them).
    rng = np.random.default_rng(41)
    for size in (2, 3, 9, 10, 17, 700, 5000):
        xp = np.cumsum(rng.uniform(1e-5, 1e-3, size) * rng.choice([0.1, 1.0, 10.0], size))
        fp = rng.uniform(0.0, 1.0, size)
        x = np.concatenate([rng.uniform(xp[0] - 1e-3, xp[-1] + 1e-3, 3000), xp,
                            np.nextafter(xp, np.inf), np.nextafter(xp, -np.inf)])
        want = np.interp(x, xp, fp)
        guesses = rng.integers(-2, size + 2, x.size)
        for k in range(x.size):
            got, interval = compiled._interp(x[k], xp, fp, int(guesses[k]))
            assert got == want[k], (size, k)
            if xp[0] <= x[k] < xp[-1]:
                assert xp[interval] <= x[k] < xp[interval + 1]
        if size == 700:
            for guess in range(size):
                for k in rng.integers(0, x.size, 20):
                    assert compiled._interp(x[k], xp, fp, guess)[0] == want[k]
