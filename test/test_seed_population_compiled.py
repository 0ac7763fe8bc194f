"""The segment search's seed population in one compiled call against the Python search."""

import collections

import numpy as np
import pytest

from toas_planner.scurve import SegmentLimits, asymmetric, compiled, tables
from toas_planner.scurve.candidates import SegmentProblem
from toas_planner.scurve.options import AsymmetricOptions
from toas_planner.scurve.profile_type import ProfileType

from sine_joint_path import random_segment_limits, sine_joint_path

pytestmark = pytest.mark.skipif(not tables.HAVE_NUMBA, reason="numba is not installed")


def _problems(seed, count):
    """Constrained Type 1 segments: random speed limits (dips to near zero), ends and limits."""
    rng = np.random.default_rng(seed)
    jp = sine_joint_path(0.8, 801)
    s = np.linspace(0.0, jp.length, 1601)
    out = []
    for _ in range(count):
        con, v_lim, a_acc, a_dec, j_max, length, s0, ends, v_max = \
            random_segment_limits(rng, jp, s)
        # Boundary speeds at rest, below the limit there, or at v_max (an
        # empty block: equal seeds of its scales).
        v_start, v_end = (float(rng.choice([0.0, 0.0, rng.uniform(0.2, 0.9) * v]))
                          for v in ends)
        if rng.integers(0, 3) == 0:
            v_max = v_start = float(min(ends[0], 0.6))
        elif rng.integers(0, 3) == 0:
            v_max = v_end = float(min(ends[1], 0.6))
        lim = SegmentLimits(v_max, a_acc, a_dec, j_max, v_lim.shifted(s0), con.shifted(s0))
        out.append(SegmentProblem(ProfileType.TYPE_1, length, v_start, v_end, lim))
    return out


def _evaluator(problem, options, weights, grown, rng):
    ev = asymmetric._Evaluator(problem, weights, options.samples_per_phase,
                               options.v_lim_margin, options.constraint_margin)
    if grown:
        ev.add_samples(np.full(7, problem.length / 7.0), rng.uniform(0.0, problem.length, 3))
    return ev


def _evaluator_pair(problem, options, weights, grown, rng):
    """Two evaluators with the same sample plan (``rng`` drawn once for both)."""
    state = rng.bit_generator.state
    first = _evaluator(problem, options, weights, grown, rng)
    rng.bit_generator.state = state
    return first, _evaluator(problem, options, weights, grown, rng)


def test_compiled_seed_population_equals_the_python_search(monkeypatch):
    # The coarse, fine and skewed grids, the refinement rounds and the orders
    # in one compiled call: the same seeds in the same order, and the same
    # evaluation count, as the Python search; on random segments (equal seeds
    # of different scale pairs among them, whose order is numpy's), uniform
    # and grown sample plans, the planner's options and the probes', two
    # weightings; a second seed search of one evaluator (a refinement) too.
    options = AsymmetricOptions()
    probe = asymmetric._probe_options(options)
    rng = np.random.default_rng(41)
    codes = collections.Counter()
    grids = collections.Counter()
    loop = compiled.seed_population_type1_loop

    def recorded(*args):
        out = loop(*args)
        codes[out[0]] += 1
        return out
    monkeypatch.setattr(compiled, "seed_population_type1_loop", recorded)
    python_seeds = asymmetric._seeds_for_scales

    def counted(problem, opts, ev, scales, skewed=False, grid=None):
        grids["skewed" if skewed else "trial" if grid is None else len(grid)] += 1
        return python_seeds(problem, opts, ev, scales, skewed, grid)
    compared = 0
    for problem in _problems(3, 100):
        for opts in (options, probe):
            weights = np.ones(7) if rng.integers(0, 3) else rng.uniform(0.5, 2.0, 7)
            grown = bool(rng.integers(0, 2))
            compiled_ev, python_ev = _evaluator_pair(problem, opts, weights, grown, rng)
            for again in (False, True):
                got = asymmetric._compiled_seed_population(problem, opts, compiled_ev)
                with monkeypatch.context() as m:
                    m.setattr(asymmetric, "_seeds_for_scales", counted)
                    want = asymmetric._seed_population_python(problem, opts, python_ev)
                assert got is not None
                assert got.shape == want.shape and np.array_equal(got, want)
                assert compiled_ev.count == python_ev.count
                compared += want.shape[0] > 0
                if not again:
                    bad = rng.uniform(0.0, problem.length, 2)
                    for ev in (compiled_ev, python_ev):
                        ev.add_samples(np.full(7, problem.length / 7.0), bad)
    assert compared > 100
    # Every grid searched, seeds found on each, questions asked and answered.
    assert grids[len(options.seed_jerk_scales)] > 50
    assert grids[len(options.seed_jerk_scales_fine)] > 5 and grids["skewed"] > 5
    assert grids["trial"] > 50
    assert codes[4] > 0 and codes[5] > 0 and set(codes) <= {0, 4, 5}


def test_compiled_seed_population_leaves_undecided_searches_to_python(monkeypatch):
    # A candidate the compiled check cannot decide (1), a peak speed for scipy
    # (2), an order the sums cannot tell (3) and a call that keeps asking (4,
    # beyond the questions a search can have): the Python search runs, from
    # scratch, with the same seeds and count as without the compiled call.
    options = AsymmetricOptions()
    rng = np.random.default_rng(5)
    for code in (1, 2, 3, 4):
        for problem in _problems(17 + code, 4):
            compiled_ev = _evaluator(problem, options, np.ones(7), False, rng)
            python_ev = _evaluator(problem, options, np.ones(7), False, rng)
            with monkeypatch.context() as m:
                m.setattr(compiled, "seed_population_type1_loop",
                          lambda *args: (code, 10**6, np.zeros((0, 7)), 0, 0))
                assert asymmetric._compiled_seed_population(problem, options,
                                                            compiled_ev) is None
                got = asymmetric._seed_population(problem, options, compiled_ev)
            want = asymmetric._seed_population_python(problem, options, python_ev)
            assert np.array_equal(got, want) and compiled_ev.count == python_ev.count


def test_seed_orders_too_close_to_tell_are_asked_of_numpy():
    # Two equal seeds of different pairs: whichever pair numpy's sums put
    # first is the caller's answer, so the loop asks (4) rather than choose;
    # with the answer it takes that pair. The sums' bound: seeds apart by
    # more than it are ordered by the loop alone.
    weights = np.ones(7)
    seeds = np.array([[0.1, 0.0, 0.1, 0.2, 0.1, 0.0, 0.1]] * 2)
    cost, slack = compiled._seed_cost(seeds, 0, weights)
    assert cost == 0.6 and 0.0 < slack < 1e-14
    assert compiled._same_row(seeds, 0, 1)
    other = seeds.copy()
    other[1, 3] = np.nextafter(other[1, 3], 1.0)
    assert not compiled._same_row(other, 0, 1)
    signed = seeds.copy()
    signed[1, 1] = -0.0  # equal under ==, another seed bit for bit
    assert not compiled._same_row(signed, 0, 1)
    # The slack bounds any order of the additions (here: reversed, pairwise).
    rng = np.random.default_rng(2)
    for _ in range(2000):
        row = rng.uniform(0.0, 1.0, 7) * 10.0 ** rng.uniform(-6.0, 1.0, 7)
        w = rng.uniform(0.5, 2.0, 7)
        got, bound = compiled._seed_cost(row[None, :], 0, w)
        terms = row * w
        for other_sum in (float(np.sum(terms[::-1])), float(row @ w),
                          float((terms[0] + terms[1]) + (terms[2] + terms[3])
                                + ((terms[4] + terms[5]) + terms[6]))):
            assert abs(other_sum - got) <= bound


def test_refinement_factors_are_formed_as_the_python_search_forms_them():
    options = AsymmetricOptions()
    grids = (tuple(options.seed_jerk_scales), tuple(options.seed_jerk_scales_fine),
             tuple(options.seed_skewed_scales))
    factors = asymmetric._refine_factors(*grids, 3)
    assert factors.shape == (3, 3, 7) and not factors.flags.writeable
    assert asymmetric._refine_factors(*grids, 3) is factors
    for g, grid in enumerate(grids):
        step = max(grid) / min(grid)
        step = step ** (1.0 / (len(grid) - 1))
        for r in range(3):
            assert np.array_equal(factors[g, r], step ** (np.arange(-3, 4) / 4.0))
            step = step ** 0.25
    one = asymmetric._refine_factors((0.5,), (0.5,), (0.5,), 1)
    assert np.array_equal(one[0, 0], 2.0 ** (np.arange(-3, 4) / 4.0))
    arrays = asymmetric._seed_grids(*grids)
    assert all(not a.flags.writeable for a in arrays)
    assert [a.tolist() for a in arrays] == [list(g) for g in grids]


@pytest.mark.parametrize("rounds", [3, 4])
def test_seed_grids_of_random_segments_equal_the_python_bisection(rounds, monkeypatch):
    # The compiled seed grid (which the one-call seed search runs) against
    # the Python bisection: the same seeds, pairs and evaluation counts on
    # the coarse, fine and skewed grids of random segments, uniform and grown
    # sample plans, three and four rounds.
    options = AsymmetricOptions(seed_rounds=rounds)
    rng = np.random.default_rng(59 + rounds)
    grids = [(tuple(options.seed_jerk_scales), False),
             (tuple(options.seed_jerk_scales_fine), False),
             (tuple(options.seed_skewed_scales), True)]
    codes = collections.Counter()
    loop = compiled.seed_grid_type1_loop

    def recorded(*args):
        out = loop(*args)
        codes[out[0]] += 1
        return out
    monkeypatch.setattr(compiled, "seed_grid_type1_loop", recorded)
    found = 0
    for problem in _problems(71 + rounds, 25):
        grown = bool(rng.integers(0, 2))
        for grid, skewed in grids:
            compiled_ev, python_ev = _evaluator_pair(problem, options, np.ones(7), grown, rng)
            pairs = asymmetric._grid_pairs(grid)
            got = asymmetric._seeds_for_scales(problem, options, compiled_ev, pairs, skewed,
                                               grid)
            with monkeypatch.context() as m:
                m.setattr(asymmetric, "_compiled_seed_grid", lambda *args: None)
                want = asymmetric._seeds_for_scales(problem, options, python_ev, pairs,
                                                    skewed, grid)
            assert np.array_equal(got[0], want[0]) and got[1] == want[1]
            assert compiled_ev.count == python_ev.count
            found += len(want[1])
    assert found > 200 and codes[0] > 30 and set(codes) == {0}


def test_one_evaluator_asked_with_other_grids_sizes_its_state_again():
    # The loop finds its cached families by grid index and does not check its
    # arrays' bounds: an evaluator asked with other grids or rounds must not
    # reuse the state sized and filled for the first ones.
    small = AsymmetricOptions(seed_jerk_scales=(1.0, 0.25), seed_refine_rounds=1)
    large = AsymmetricOptions()
    for problem in _problems(5, 20):
        ev = _evaluator(problem, small, np.ones(7), False, None)
        first = asymmetric._compiled_seed_population(problem, small, ev)
        got = asymmetric._compiled_seed_population(problem, large, ev)
        reference = _evaluator(problem, large, np.ones(7), False, None)
        want = asymmetric._seed_population_python(problem, large, reference)
        assert first is not None and got is not None
        assert got.tobytes() == want.tobytes()
        assert ev.seed_state_key == (tuple(large.seed_jerk_scales),
                                     tuple(large.seed_jerk_scales_fine),
                                     tuple(large.seed_skewed_scales),
                                     int(large.seed_refine_rounds))
