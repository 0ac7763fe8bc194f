"""The segment search's lean paths (session 13) against their references, bit for bit."""

import numpy as np
import pytest

from toas_planner.scurve import SegmentLimits, asymmetric
from toas_planner.scurve.candidates import SegmentProblem
from toas_planner.scurve.options import AsymmetricOptions
from toas_planner.scurve.profile_type import ProfileType


def _same(a, b):
    return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


def _random_problems(seed, count):
    """Type 1, 2.1 and 2.2 problems of random lengths, speeds and limits (no v_lim)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        v_max = float(rng.uniform(0.05, 1.0))
        a_acc, a_dec = (float(x) for x in rng.uniform(0.05, 3.0, 2))
        j_max = float(rng.uniform(0.1, 30.0))
        length = float(10.0 ** rng.uniform(-4.0, 0.5))
        vs, ve = (float(x) for x in rng.choice([0.0, 1.0], 2) * rng.uniform(0.0, v_max, 2))
        kind = ProfileType(rng.choice([k.value for k in (ProfileType.TYPE_1,
                                                         ProfileType.TYPE_2_1,
                                                         ProfileType.TYPE_2_2)]))
        if kind is ProfileType.TYPE_2_1 and not vs < ve or \
                kind is ProfileType.TYPE_2_2 and not vs > ve:
            kind = ProfileType.TYPE_1
        lim = SegmentLimits(v_max, a_acc, a_dec, j_max)
        out.append(SegmentProblem(kind, length, vs, ve, lim))
    return out


def _check_family(problem, pairs, skewed, grid):
    want = asymmetric._family_reference(problem, pairs, skewed)
    for got in (asymmetric._family(problem, pairs, skewed),
                asymmetric._family(problem, pairs, skewed, grid=grid)):
        assert got[0] == want[0]
        assert _same(got[1], want[1]) and _same(got[2], want[2])
        assert _same(got[4], want[4]) and got[4].flags.c_contiguous
        if want[0]:
            rows = np.arange(len(want[0]))
            for t in (0.0, 0.37, 1.0):
                p = want[1] + t * (want[2] - want[1])
                assert _same(got[3](p, rows), want[3](p, rows))
            back = rows[::-1].copy()
            assert _same(got[3](want[2][back], back), want[3](want[2][back], back))
    return len(want[0])


@pytest.mark.parametrize("skewed", [False, True], ids=["symmetric", "skewed"])
def test_lean_families_equal_the_reference(skewed):
    # The block limits of every pair formed first (once per grid and limits)
    # and the kept pairs' rows taken from them: the same kept pairs, speed
    # ranges, block limits and member durations as the reference, on random
    # problems of every type the search plans, coarse, fine and skewed grids.
    options = AsymmetricOptions()
    grids = [tuple(options.seed_skewed_scales)] if skewed else \
        [tuple(options.seed_jerk_scales), tuple(options.seed_jerk_scales_fine)]
    kept = 0
    for problem in _random_problems(7 + skewed, 60):
        for grid in grids:
            pairs = asymmetric._grid_pairs(grid)
            kept += _check_family(problem, pairs, skewed, grid)
    assert kept > 0


def test_lean_families_of_trial_pairs_equal_the_reference():
    # The refinement's trial pairs (no grid): the same families too, an empty
    # list included.
    rng = np.random.default_rng(3)
    for problem in _random_problems(11, 40):
        for skewed in (False, True):
            pairs = [(float(a), float(b)) for a, b in rng.uniform(0.003, 1.0, (7, 2))]
            _check_family(problem, pairs, skewed, None)
            _check_family(problem, [], skewed, None)


def test_grid_block_limits_are_formed_once_and_left_unwritten():
    options = AsymmetricOptions()
    grid = tuple(options.seed_jerk_scales_fine)
    first = asymmetric._grid_block_limits(grid, False, 10.0, 1.0, 2.0)
    assert asymmetric._grid_block_limits(grid, False, 10.0, 1.0, 2.0) is first
    every, columns = first
    s_acc, s_dec = asymmetric._grid_scales(grid)
    assert _same(every, np.stack([s_acc * 10.0, s_dec * 10.0, s_acc * 1.0, s_dec * 2.0], 1))
    assert all(c.flags.c_contiguous and c.flags.writeable for c in columns)
    before = [every.copy()] + [c.copy() for c in columns]
    problem = SegmentProblem(ProfileType.TYPE_1, 0.3, 0.05, 0.1, SegmentLimits(0.5, 1.0, 2.0,
                                                                               10.0))
    family = asymmetric._family(problem, asymmetric._grid_pairs(grid), False, grid=grid)
    family[4][:] = -1.0  # the caller's rows are its own
    assert all(_same(a, b) for a, b in zip(before, [every] + list(columns)))


def _symmetric_requests(seed, count):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        v_max = float(rng.uniform(0.01, 1.0))
        a_max = float(10.0 ** rng.uniform(-2.0, 0.7))
        j_max = float(10.0 ** rng.uniform(-1.0, 1.7))
        length = float(10.0 ** rng.uniform(-5.0, 0.7))
        # Speeds at zero, at v_max and between (the type's zero columns).
        vs, ve = (float(rng.choice([0.0, v_max, rng.uniform(0.0, v_max)])) for _ in range(2))
        yield length, vs, ve, v_max, a_max, j_max


def test_compiled_symmetric_candidate_equals_the_numpy_plan(monkeypatch):
    # plan_symmetric_candidate's Type 1 plan in one compiled call: the same
    # candidate (durations, jerks, duration, accelerations) or the same failure
    # as the numpy plan (time_optimal_durations and fit_candidates), on random
    # requests of every type.
    from toas_planner.scurve import symmetric

    requests = list(_symmetric_requests(5, 3000))
    fast = [symmetric.plan_symmetric_candidate(*r) for r in requests]
    asked = []
    real = symmetric._compiled_type1

    def counted(problem):
        got = real(problem)
        asked.append(got is not None)
        return None
    monkeypatch.setattr(symmetric, "_compiled_type1", counted)
    slow = [symmetric.plan_symmetric_candidate(*r) for r in requests]
    assert sum(asked) > 1000  # most requests are Type 1 and compiled
    planned = 0
    for a, b in zip(fast, slow):
        assert type(a) is type(b)
        if isinstance(a, symmetric.SymmetricCandidate):
            planned += 1
            assert a.profile_type is b.profile_type
            assert _same(a.durations, b.durations) and _same(a.jerks, b.jerks)
            assert a.duration == b.duration and a.v_start == b.v_start
            assert (a._a_acc, a._a_dec) == (b._a_acc, b._a_dec)
            assert _same(a.profile().boundary_times, b.profile().boundary_times)
        else:
            assert (a.status, a.message) == (b.status, b.message)
            assert _same(np.nan if a.seed_duration is None else a.seed_duration,
                         np.nan if b.seed_duration is None else b.seed_duration)
    assert planned > 1000


def test_compiled_symmetric_plan_leaves_scipy_cases_to_numpy(monkeypatch):
    # Where the compiled peak-speed search leaves the range to scipy (state
    # -1), _compiled_type1 returns None and the numpy plan runs.
    from toas_planner.scurve import compiled, symmetric

    monkeypatch.setattr(compiled, "symmetric_type1_loop", lambda *args: -1)
    problem = SegmentProblem(ProfileType.TYPE_1, 0.3, 0.0, 0.0, SegmentLimits(0.5, 1.0, 1.0,
                                                                              10.0))
    assert symmetric._compiled_type1(problem) is None
    assert isinstance(symmetric.plan_symmetric_candidate(0.3, 0.0, 0.0, 0.5, 1.0, 10.0),
                      symmetric.SymmetricCandidate)


def test_float_block_distance_equals_numpy_and_classify_keeps_its_types():
    # classify's "reachable" rule measures the direct transition with
    # _block_distance_float: block_distance's value bit for bit (finite
    # speeds, positive limits), so the same types.
    from toas_planner.scurve import profile_type, transitions

    rng = np.random.default_rng(13)
    for _ in range(20000):
        v0, v1 = (float(x) for x in rng.uniform(0.0, 2.0, 2) * rng.choice([0.0, 1.0], 2))
        a, j = float(10.0 ** rng.uniform(-2, 1)), float(10.0 ** rng.uniform(-1, 2))
        assert transitions._block_distance_float(v0, v1, a, j) == \
            float(transitions.block_distance(v0, v1, a, j))
    for length, vs, ve, v_max, a_max, j_max in _symmetric_requests(17, 3000):
        want = profile_type.ProfileType.TYPE_1
        if vs != ve:
            direct = float(transitions.block_distance(vs, ve, a_max, j_max))
            if length < direct:
                want = ProfileType.TYPE_2_1 if vs < ve else ProfileType.TYPE_2_2
        assert profile_type.classify(length, vs, ve, v_max, a_max, j_max,
                                     rule="reachable") is want


def test_probe_options_are_formed_once_per_options_object():
    import dataclasses

    options = AsymmetricOptions()
    probe = asymmetric._probe_options(options)
    assert probe == dataclasses.replace(options, seed_rounds=asymmetric.PROBE_SEED_ROUNDS,
                                        seed_refine_rounds=0)
    assert asymmetric._probe_options(options) is probe
    other = dataclasses.replace(options, seed_grid=12)
    assert asymmetric._probe_options(other).seed_grid == 12
    assert asymmetric._probe_options(options) is probe
    for k in range(40):  # the table stays small, and a dropped entry is formed again
        asymmetric._probe_options(dataclasses.replace(options, seed=k))
    assert len(asymmetric._PROBE_OPTIONS) <= 16
    assert asymmetric._probe_options(options) == probe


def test_type_2_2_speed_range_on_floats_equals_numpy():
    # speed_range of Type 2.2 compares the direct braking distance (on floats,
    # _block_distance_float) with L: the same answer as block_distance's.
    from toas_planner.scurve import time_optimal, transitions

    seen = set()
    for length, vs, ve, v_max, a_max, j_max in _symmetric_requests(23, 3000):
        if not vs > ve:
            continue
        problem = SegmentProblem(ProfileType.TYPE_2_2, length, vs, ve,
                                 SegmentLimits(v_max, a_max, a_max, j_max))
        fits = float(transitions.block_distance(vs, ve, a_max, j_max)) <= length
        got = time_optimal.speed_range(problem, j_max, j_max)
        assert got == ((0.0, ve) if fits else None)
        seen.add(fits)
    assert seen == {True, False}


def test_population_arguments_follow_the_sample_plan():
    # Formed once per sample plan: the same tuple until the plan grows, then
    # the grown plan's arrays (as the compiled loops must see them).
    from toas_planner.planner.joint_constraint import JointRateConstraint
    from toas_planner.scurve import tables

    from sine_joint_path import sine_joint_path

    jp = sine_joint_path(0.6, 601)
    con = JointRateConstraint(jp, np.array([1.0, 2.0, 0.5]), np.array([2.0, 1.0, 4.0]))
    s = np.linspace(0.0, jp.length, 1201)
    v_lim = tables.InterpolatedSpeedLimit(s, 0.3 + 0.2 * np.sin(9.0 * s))
    lim = SegmentLimits(0.6, 2.0, 2.0, 20.0, v_lim.shifted(0.1), con.shifted(0.1))
    options = AsymmetricOptions()
    search = asymmetric._segment_search(0.4, 0.05, 0.1, lim, options)
    problem, evaluator = search
    first = evaluator._population_arguments()
    assert evaluator._population_arguments() is first
    assert _same(first[5], evaluator.plan.phase) and _same(first[6], evaluator.plan.fraction)
    T = np.array([0.1, 0.05, 0.1, 0.5, 0.1, 0.05, 0.1])
    evaluator.add_samples(T, np.array([0.12, 0.6]))
    grown = evaluator._population_arguments()
    assert grown is not first and grown[5].size > first[5].size
    assert _same(grown[5], evaluator.plan.phase) and _same(grown[6], evaluator.plan.fraction)
    for k, (a, b) in enumerate(zip(first, grown)):
        if k not in (5, 6):
            assert a is b if isinstance(a, np.ndarray) else a == b


def test_max_end_velocity_on_floats_equals_its_numpy_root_search():
    # max_end_velocity's root search measures the block on floats: the same
    # end speed as the search on numpy's block_distance.
    from scipy.optimize import brentq

    from toas_planner.scurve import transitions

    rng = np.random.default_rng(29)
    for _ in range(400):
        a, j = float(10.0 ** rng.uniform(-2, 1)), float(10.0 ** rng.uniform(-1, 2))
        vs = float(rng.uniform(0.0, 0.5)) * float(rng.choice([0.0, 1.0]))
        cap = vs + float(rng.uniform(1e-3, 1.0))
        length = float(10.0 ** rng.uniform(-5, 0))

        def gap(v1):
            return float(transitions.block_distance(vs, v1, a, j)) - length
        want = cap if gap(cap) <= 0.0 else float(brentq(gap, vs, cap, xtol=1e-15 * cap,
                                                        rtol=1e-15, maxiter=200))
        assert transitions.max_end_velocity(length, vs, cap, a, j) == want


def test_evaluator_fit_in_one_call_equals_fit_and_check():
    # _Evaluator.fit of Type 1 under tabulated limits (compiled._fit_population)
    # against fit_candidates and feasible_candidates, with and without groups,
    # on perturbed candidates (seeded).
    from toas_planner.planner.joint_constraint import JointRateConstraint
    from toas_planner.scurve import candidates, tables

    from sine_joint_path import sine_joint_path

    jp = sine_joint_path(0.6, 601)
    con = JointRateConstraint(jp, np.array([1.0, 2.0, 0.5]), np.array([2.0, 1.0, 4.0]))
    s = np.linspace(0.0, jp.length, 1201)
    v_lim = tables.InterpolatedSpeedLimit(s, 0.3 + 0.2 * np.sin(9.0 * s))
    rng = np.random.default_rng(31)
    seen = set()
    for v_start, v_end, v_max in ((0.05, 0.1, 0.6), (0.0, 0.0, 0.6), (0.2, 0.6, 0.6)):
        lim = SegmentLimits(v_max, 2.0, 2.0, 20.0, v_lim.shifted(0.1), con.shifted(0.1))
        problem, evaluator = asymmetric._segment_search(0.4, v_start, v_end, lim,
                                                        AsymmetricOptions())
        assert evaluator._fixed is not None
        evaluator.add_samples(np.full(7, 0.1), np.array([0.15, 0.33]))
        T = rng.uniform(0.0, 0.6, (400, 7)) * rng.choice([0.1, 0.5, 1.0, 2.0], (400, 1))
        T[::7, rng.integers(0, 7)] = 0.0
        groups = np.repeat(np.arange(40), 10)
        for g in (None, groups):
            cands, ok = evaluator.fit(T, g)
            want = candidates.fit_candidates(problem, T)
            for a, b in zip((cands.durations, cands.a_acc, cands.a_dec, cands.v_end),
                            (want.durations, want.a_acc, want.a_dec, want.v_end)):
                assert _same(a, b)
            assert np.array_equal(ok, candidates.feasible_candidates(
                problem, want, evaluator.plan, evaluator.margin, evaluator.constraint_margin,
                g))
            seen.update(ok.tolist())
    assert seen == {True, False}


def _tabulated_problem(v_start, v_end, length, v_max=0.6):
    from toas_planner.planner.joint_constraint import JointRateConstraint
    from toas_planner.scurve import tables

    from sine_joint_path import sine_joint_path

    jp = sine_joint_path(0.6, 601)
    con = JointRateConstraint(jp, np.array([1.0, 2.0, 0.5]), np.array([2.0, 1.0, 4.0]))
    s = np.linspace(0.0, jp.length, 1201)
    v_lim = tables.InterpolatedSpeedLimit(s, 0.3 + 0.2 * np.sin(9.0 * s))
    lim = SegmentLimits(v_max, 2.0, 2.0, 20.0, v_lim.shifted(0.1), con.shifted(0.1))
    return SegmentProblem(ProfileType.TYPE_1, length, v_start, v_end, lim)


def test_polish_checking_only_its_best_trials_equals_the_python_polish(monkeypatch):
    # The compiled polish checks a sweep's trials in falling fitness up to the
    # first feasible one (not all of them): the same polished durations and
    # evaluation count as the Python polish (which checks every trial), from
    # seeds (their T1 = T3 make ties of fitness) and perturbed seeds, on
    # several segments, uniform and grown sample plans, two weightings.
    from toas_planner.scurve import compiled

    options = AsymmetricOptions()
    rng = np.random.default_rng(37)
    codes = []
    loop = compiled.polish_type1_loop

    def recorded(*args):
        out = loop(*args)
        codes.append(out[0])
        return out
    moved = 0
    for v_start, v_end, length in ((0.05, 0.1, 0.4), (0.0, 0.0, 0.05), (0.3, 0.02, 0.2),
                                   (0.1, 0.25, 0.01)):
        problem = _tabulated_problem(v_start, v_end, length)
        for weights in (np.ones(7), rng.uniform(0.5, 2.0, 7)):
            def make(grown):
                ev = asymmetric._Evaluator(problem, weights, options.samples_per_phase,
                                           options.v_lim_margin, options.constraint_margin)
                if grown:
                    ev.add_samples(np.full(7, length / 7.0), rng.uniform(0.0, length, 3))
                return ev
            seeds = asymmetric._seed_population(problem, options, make(False))
            if not seeds.shape[0]:
                continue
            lower, upper = asymmetric._bounds(problem, seeds, weights, options)
            picks = seeds[rng.integers(0, seeds.shape[0], 6)]
            starts = list(seeds[:3]) + list(picks * np.exp(rng.uniform(-0.2, 0.2, (6, 7))))
            for x in starts:
                grown = bool(rng.integers(0, 2))
                state = rng.bit_generator.state
                compiled_ev = make(grown)
                rng.bit_generator.state = state
                python_ev = make(grown)
                with monkeypatch.context() as m:
                    m.setattr(compiled, "polish_type1_loop", recorded)
                    got = asymmetric._polish(np.array(x), compiled_ev, lower, upper, options)
                with monkeypatch.context() as m:
                    m.setattr(asymmetric, "_compiled_polish", lambda *args: None)
                    want = asymmetric._polish(np.array(x), python_ev, lower, upper, options)
                assert np.array_equal(got, want)
                assert compiled_ev.count == python_ev.count
                moved += not np.array_equal(want, x)
    assert moved > 10
    assert codes.count(0) > 10
