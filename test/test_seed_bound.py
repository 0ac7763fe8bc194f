"""The seed grids' branch and bound (TOAS's searches): the same best seed and the same profiles."""

import collections

import numpy as np
import pytest

from toas_planner.scurve import asymmetric, compiled, tables
from toas_planner.scurve.options import AsymmetricOptions

from test_seed_population_compiled import _evaluator, _evaluator_pair, _problems

pytestmark = pytest.mark.skipif(not tables.HAVE_NUMBA, reason="numba is not installed")


def same_result(got, want):
    """Assert two search results are the same: status, and profile bit for bit."""
    assert got.status is want.status
    assert (got.profile is None) == (want.profile is None)
    if want.profile is not None:
        for field in ("durations", "jerks"):
            assert np.array_equal(getattr(got.profile, field), getattr(want.profile, field))
        assert got.profile.v_start == want.profile.v_start


def test_bounded_seed_population_keeps_the_best_seed():
    # Random constrained Type 1 segments, uniform and grown sample plans,
    # two weightings, a second search of one evaluator (a refinement): the
    # bounded search's first seed is the unbounded (Python) search's, bit for
    # bit, and it finds a seed exactly where that one does; where the bound
    # closed no pair, every seed is the same. It fits fewer candidates.
    options = AsymmetricOptions()
    rng = np.random.default_rng(83)
    pruned = collections.Counter()
    fits = [0, 0]
    for problem in _problems(29, 100):
        weights = np.ones(7) if rng.integers(0, 3) else rng.uniform(0.5, 2.0, 7)
        grown = bool(rng.integers(0, 2))
        bounded_ev, python_ev = _evaluator_pair(problem, options, weights, grown, rng)
        for again in (False, True):
            got = asymmetric._seed_population(problem, options, bounded_ev, True)
            want = asymmetric._seed_population_python(problem, options, python_ev)
            assert (got.shape[0] > 0) == (want.shape[0] > 0)
            if want.shape[0]:
                assert np.array_equal(got[0], want[0])
            if not bounded_ev.pruned:
                assert np.array_equal(got, want)
            pruned[bounded_ev.pruned, want.shape[0] > 0] += 1
            if not again:
                bad = rng.uniform(0.0, problem.length, 2)
                for ev in (bounded_ev, python_ev):
                    ev.add_samples(np.full(7, problem.length / 7.0), bad)
        fits[0] += bounded_ev.count
        fits[1] += python_ev.count
    assert pruned[True, True] > 40 and pruned[False, True] > 5
    assert fits[0] < fits[1]


@pytest.mark.parametrize("refinements", [0, 3])
def test_bounded_searches_return_the_unbounded_profiles(refinements, monkeypatch):
    # plan_asymmetric with the planner's options (no WOA after seeds, no
    # seed-duration report: the bound is on) against the same search with
    # the bound off: the same status and profile, bit for bit; among them
    # searches whose best seed and polished profile both fail the dense
    # check, so that the seeds after the first are read (formed unbounded).
    # (A coarse sample plan: more candidates fail the dense check.)
    options = AsymmetricOptions(report_seed_duration=False, refinements=refinements,
                                samples_per_phase=(2, 1, 2, 3, 2, 1, 2))
    search = asymmetric._seed_population
    calls = collections.Counter()
    bound = {"on": True}

    def seeds(problem, opts, evaluator, prune=False):
        calls[prune and bound["on"]] += 1
        return search(problem, opts, evaluator, prune and bound["on"])
    monkeypatch.setattr(asymmetric, "_seed_population", seeds)
    outcomes = collections.Counter()
    for problem in _problems(37 + refinements, 120):
        v_max = problem.limits.v_max
        results = []
        for on in (True, False):
            bound["on"] = on
            results.append(asymmetric.plan_asymmetric(
                problem.length, min(problem.v_start, v_max), min(problem.v_end, v_max),
                problem.limits, options))
        got, want = results
        same_result(got, want)
        outcomes[want.status.value] += 1
    # Unbounded searches inside the bounded runs: the seeds after the first read
    # (without refinements, the first attempt is the last).
    assert calls[True] > 90 and calls[False] >= calls[True] + (5 if refinements == 0 else 0)
    assert outcomes["success"] > 20 and outcomes["velocity_limit_infeasible"] > 3


def test_bounded_check_skips_only_rows_over_the_bound():
    # _feasible_core in another order and with a bound: each checked row's
    # status is feasible_loop's; a row is skipped only where its bound is
    # above the best cost so far (by more than the margin), and the best
    # cost falls to the feasible rows' own costs.
    options = AsymmetricOptions()
    rng = np.random.default_rng(7)
    checked = skipped = 0
    for problem in _problems(11, 30):
        ev = _evaluator(problem, options, np.ones(7), False, rng)
        if ev._fixed is None:
            continue
        args = ev._population_arguments()
        zero, length, vs, ve, bounds, phase, fraction = args[:7]
        rest = args[7:]
        n = 40
        T = rng.uniform(0.0, problem.length / max(problem.limits.v_max, 1e-3) / 3.0, (n, 7))
        T[:, zero] = 0.0
        total = T.sum(axis=1)
        threshold = 1e-14 * np.maximum(total, 1e-300) ** 3
        a_acc, a_dec, v_fit = np.empty(n), np.empty(n), np.empty(n)
        compiled.fit_type1_loop(T, total, threshold, length, vs, ve, a_acc, a_dec, v_fit)
        no_groups = np.zeros(0, dtype=np.intp)
        want = np.empty(n, dtype=np.int8)
        compiled.feasible_loop(T, a_acc, a_dec, v_fit, True, bounds, vs, ve, phase, fraction,
                               *rest, no_groups, want)
        cost = np.stack([rng.uniform(0.0, 1.0, n), T.sum(axis=1)], axis=1)
        order = rng.permutation(n).astype(np.intp)
        best = np.array([float(rng.uniform(0.2, 1.0)), 0.0])
        start = best[0]
        got = np.empty(n, dtype=np.int8)
        compiled._feasible_core(T, a_acc, a_dec, v_fit, True, bounds, vs, ve, phase, fraction,
                                *rest, no_groups, order, cost, best, got)
        level, here = start, 0
        for c in order:
            if cost[c, 0] > level + compiled.PRUNE_MARGIN * abs(level):
                assert got[c] == 0
                here += 1
                continue
            assert got[c] == want[c]
            checked += 1
            if want[c] == 1:
                level = min(level, cost[c, 1])
        assert best[0] == level and best[1] == here
        skipped += here
    assert checked > 100 and skipped > 100
