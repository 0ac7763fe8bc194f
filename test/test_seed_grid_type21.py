"""The seed grids of constrained Type 2.1 segments compiled, against the Python search."""

import collections

import numpy as np
import pytest

from toas_planner.scurve import SegmentLimits, asymmetric, compiled, tables, time_optimal
from toas_planner.scurve.candidates import SegmentProblem, fit_candidates
from toas_planner.scurve.options import AsymmetricOptions
from toas_planner.scurve.profile_type import ProfileType

from sine_joint_path import random_segment_limits, sine_joint_path
from test_seed_population_compiled import _evaluator_pair

pytestmark = pytest.mark.skipif(not tables.HAVE_NUMBA, reason="numba is not installed")


def _problems(seed, count, rate=True):
    """Constrained Type 2.1 segments: random speed limits (dips to near zero), ends and limits.

    ``v_end`` is the end speed's upper bound (below the limit there, or above
    it: the family's top is then the speed the block reaches in L).
    """
    rng = np.random.default_rng(seed)
    jp = sine_joint_path(0.8, 801)
    s = np.linspace(0.0, jp.length, 1601)
    out = []
    for _ in range(count):
        con, v_lim, a_acc, a_dec, j_max, length, s0, ends, v_max = \
            random_segment_limits(rng, jp, s)
        v_start = float(rng.choice([0.0, 0.0, rng.uniform(0.05, 0.6) * ends[0]]))
        v_end = float(min(v_max, rng.uniform(1.0, 3.0) * max(ends[1], v_start + 0.01)))
        lim = SegmentLimits(v_max, a_acc, a_dec, j_max, v_lim.shifted(s0),
                            con.shifted(s0) if rate else None)
        out.append(SegmentProblem(ProfileType.TYPE_2_1, length, v_start, v_end, lim))
    return out


def test_type21_family_and_fit_loops_equal_numpy():
    # family_durations and fit_candidates of Type 2.1, bit for bit: random
    # block limits and speeds, the range's ends (p = v_start: an empty block),
    # blocks that overrun L (NaN T4) and durations with an empty block (NaN a).
    rng = np.random.default_rng(8)
    lim = SegmentLimits(1.0, 2.0, 3.0, 20.0)
    for _ in range(200):
        length = float(10.0 ** rng.uniform(-3.0, 0.0))
        vs = float(rng.choice([0.0, rng.uniform(0.0, 0.5)]))
        problem = SegmentProblem(ProfileType.TYPE_2_1, length, vs, 1.0, lim)
        m = 40
        p = vs + rng.uniform(0.0, 1.5, m) * rng.choice([0.0, 1.0, 1.0, 1.0], m)
        ja, jd = rng.uniform(0.1, 30.0, m), rng.uniform(0.1, 30.0, m)
        aa, ad = rng.uniform(0.05, 3.0, m), rng.uniform(0.05, 3.0, m)
        want = time_optimal.family_durations(problem, p, ja, jd, aa, ad)
        got = np.empty((m, 7))
        compiled.family_type21_loop(length, vs, p, ja, jd, aa, ad, got)
        assert got.tobytes() == want.tobytes()
        assert np.isnan(want[:, 3]).any() or m > 0
        X = want.copy()
        X[rng.integers(0, m, 5), 4:] = rng.uniform(0.0, 0.1, (5, 3))  # zeroed by the fit
        X[rng.integers(0, m, 3), :3] = 0.0  # an empty block
        with np.errstate(all="ignore"):  # NaN durations (as _Evaluator.fit)
            cands = fit_candidates(problem, X)
        T = np.array(X)
        zero = asymmetric._zero_columns(problem)
        total, _ = compiled._zeroed_sums(T, zero)
        a_acc, a_dec, v_end = np.empty(m), np.empty(m), np.empty(m)
        compiled.fit_type21_loop(T, total, length, vs, a_acc, a_dec, v_end)
        assert T.tobytes() == cands.durations.tobytes()
        for a, b in ((a_acc, cands.a_acc), (a_dec, cands.a_dec), (v_end, cands.v_end)):
            assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("rounds", [3, 4])
def test_type21_seed_grids_equal_the_python_bisection(rounds, monkeypatch):
    # The compiled seed grid against the Python bisection: the same seeds
    # (bit for bit), pairs and evaluation counts on the coarse and fine grids
    # and refinement trials of random segments, uniform and grown sample
    # plans, with and without a path constraint, three and four rounds.
    options = AsymmetricOptions(seed_rounds=rounds)
    rng = np.random.default_rng(29 + rounds)
    codes = collections.Counter()
    loop = compiled.seed_grid_type21_loop

    def recorded(*args):
        out = loop(*args)
        codes[out[0]] += 1
        return out
    monkeypatch.setattr(compiled, "seed_grid_type21_loop", recorded)
    found = 0
    problems = _problems(41 + rounds, 20) + _problems(43 + rounds, 10, rate=False)
    for problem in problems:
        grown = bool(rng.integers(0, 2))
        trial = [(float(a), float(b)) for a, b in rng.uniform(0.01, 1.0, (9, 2))]
        for grid in (tuple(options.seed_jerk_scales), tuple(options.seed_jerk_scales_fine),
                     None):
            pairs = trial if grid is None else asymmetric._grid_pairs(grid)
            compiled_ev, python_ev = _evaluator_pair(problem, options, np.ones(7), grown, rng)
            got = asymmetric._seeds_for_scales(problem, options, compiled_ev, pairs, False,
                                               grid)
            with monkeypatch.context() as m:
                m.setattr(asymmetric, "_COMPILED_TYPE21_GRID", False)
                want = asymmetric._seeds_for_scales(problem, options, python_ev, pairs,
                                                    False, grid)
            assert got[0].tobytes() == want[0].tobytes() and got[1] == want[1]
            assert compiled_ev.count == python_ev.count
            found += len(want[1])
    assert found > 200 and codes[0] > 60 and set(codes) == {0}


def test_type21_seed_population_equals_the_python_search(monkeypatch):
    # The whole seed search of Type 2.1 segments (grids, refinement rounds,
    # the skewed grid where no symmetric seed is found): the same seeds in
    # the same order and the same evaluation count with the compiled grids
    # as with the Python ones; a second search of one evaluator (a grown plan).
    options = AsymmetricOptions()
    probe = asymmetric._probe_options(options)
    rng = np.random.default_rng(17)
    calls = collections.Counter()
    loop = compiled.seed_grid_type21_loop

    def recorded(*args):
        calls["compiled"] += 1
        return loop(*args)
    monkeypatch.setattr(compiled, "seed_grid_type21_loop", recorded)
    compared = 0
    for problem in _problems(11, 40):
        for opts in (options, probe):
            weights = np.ones(7) if rng.integers(0, 3) else rng.uniform(0.5, 2.0, 7)
            grown = bool(rng.integers(0, 2))
            compiled_ev, python_ev = _evaluator_pair(problem, opts, weights, grown, rng)
            for again in (False, True):
                got = asymmetric._seed_population(problem, opts, compiled_ev)
                with monkeypatch.context() as m:
                    m.setattr(asymmetric, "_COMPILED_TYPE21_GRID", False)
                    want = asymmetric._seed_population(problem, opts, python_ev)
                assert got.tobytes() == want.tobytes() and got.shape == want.shape
                assert compiled_ev.count == python_ev.count
                compared += want.shape[0] > 0
                if not again:
                    bad = rng.uniform(0.0, problem.length, 2)
                    for ev in (compiled_ev, python_ev):
                        ev.add_samples(np.full(7, problem.length / 7.0), bad)
    assert compared > 60 and calls["compiled"] > 200


def test_type21_grid_leaves_other_cases_to_python(monkeypatch):
    # Skewed families, other types, the numpy references and an undecided
    # candidate (the loop's status 1): the Python bisection, with its count.
    options = AsymmetricOptions()
    problem = _problems(3, 1)[0]
    ev, _ = _evaluator_pair(problem, options, np.ones(7), False, np.random.default_rng(0))
    lo, hi, block = np.zeros(2), np.ones(2), np.ones((2, 4))
    assert asymmetric._compiled_seed_grid(ev, options, lo, hi, np.ones((2, 6)), True) is None
    other = SegmentProblem(ProfileType.TYPE_2_2, problem.length, problem.v_start,
                           problem.v_end, problem.limits)
    assert asymmetric._type21_grid_arguments(other) is None
    with monkeypatch.context() as m:
        m.setattr(time_optimal, "_NUMPY_ONLY", True)
        assert asymmetric._type21_grid_arguments(problem) is None
    monkeypatch.setattr(compiled, "seed_grid_type21_loop", lambda *args: (1, 99))
    count = ev.count
    assert asymmetric._compiled_seed_grid(ev, options, lo, hi, block) is None
    assert ev.count == count


def test_end_speed_loop_equals_max_end_velocity():
    # max_end_velocity with scipy's brentq against the compiled steps, bit for
    # bit: the cap reached (a cruise remains) or not (the root), boundary
    # speeds at rest, and caps at the start speed or below it.
    from toas_planner.scurve.transitions import max_end_velocity

    rng = np.random.default_rng(12)
    roots = 0
    for _ in range(300):
        length = float(10.0 ** rng.uniform(-3.0, 0.5))
        vs = float(rng.choice([0.0, rng.uniform(0.0, 1.0)]))
        cap = float(rng.choice([vs, rng.uniform(0.0, 1.0) + vs, rng.uniform(0.0, 3.0)]))
        aa = rng.uniform(0.05, 5.0, 8) * rng.choice([1.0, 0.25, 0.06, 0.015])
        ja = rng.uniform(0.5, 100.0, 8) * rng.choice([1.0, 0.25, 0.06, 0.015])
        top, state = np.empty(8), np.empty(8, dtype=np.int8)
        compiled.end_speed_loop(length, vs, cap, aa, ja, top, state)
        for k in range(8):
            want = max_end_velocity(length, vs, cap, float(aa[k]), float(ja[k]))
            assert state[k] == 1 and np.float64(want).tobytes() == top[k].tobytes()
            roots += want != cap
    assert roots > 500


def test_type21_families_equal_the_reference():
    # The compiled speed ranges of the symmetric Type 2.1 families: the same
    # kept pairs, ranges, block limits and family members as _family_reference.
    options = AsymmetricOptions()
    rng = np.random.default_rng(4)
    for problem in _problems(19, 30, rate=False):
        for grid in (tuple(options.seed_jerk_scales), tuple(options.seed_jerk_scales_fine)):
            pairs = asymmetric._grid_pairs(grid)
            got = asymmetric._family(problem, pairs, False, grid=grid)
            want = asymmetric._family_reference(problem, pairs, False,
                                                asymmetric._grid_scales(grid))
            assert got[0] == want[0]
            for a, b in ((got[1], want[1]), (got[2], want[2]), (got[4], want[4])):
                assert a.tobytes() == b.tobytes()
            rows = rng.integers(0, len(got[0]), 12)
            p = got[1][rows] + (got[2][rows] - got[1][rows]) * rng.uniform(0.0, 1.0, 12)
            assert got[3](p, rows).tobytes() == want[3](p, rows).tobytes()
