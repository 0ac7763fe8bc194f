"""Searches bounded by the duration their caller needs to beat (``below``).

:func:`~toas_planner.scurve.asymmetric.plan_asymmetric` with ``below``
stops, instead of searching again on a denser sample plan, where the
candidate that failed the dense check and every one after it last at least
``below``; any other result is the unbounded search's, bit for bit.
TOAS asks it through :attr:`~toas_planner.planner.toas.SegmentSearch.plan_below`
(the stretch searches of the mix, the raise's replanned pairs). What
matters: a bounded result is the unbounded one or a stop; a stop happens
only where a refinement would have; a lower bound stops where a higher one
did (the memo relies on it); a stop does not poison the memo; and whole
plans are the same bit for bit as with unbounded searches.
"""

import collections
import hashlib
import math

import numpy as np
import pytest

from toas_planner.path.suite import generate_suite
from toas_planner.planner import boundary_raise, toas
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.planner.segment_queries import planned_below_of, shorter
from toas_planner.planner.toas import SegmentChoice, SegmentSearch, woa_segment_planner
from toas_planner.scurve import asymmetric, tables
from toas_planner.scurve.options import AsymmetricOptions
from toas_planner.scurve.result import SCurveResult, SCurveStatus

from sine_joint_path import sine_joint_path
from test_seed_bound import same_result as _same
from test_seed_population_compiled import _problems

pytestmark = pytest.mark.skipif(not tables.HAVE_NUMBA, reason="numba is not installed")

#: The planner's search options with a coarse first sample plan: more
#: candidates fail the dense check, so more searches refine.
OPTIONS = AsymmetricOptions(report_seed_duration=False, samples_per_phase=(2, 1, 2, 3, 2, 1, 2))


def _refines(monkeypatch):
    """Count the sample-plan refinements of the searches that follow."""
    counter = collections.Counter()
    grow = asymmetric._Evaluator.add_samples

    def counted(self, durations, bad_times):
        counter["refinements"] += 1
        return grow(self, durations, bad_times)
    monkeypatch.setattr(asymmetric._Evaluator, "add_samples", counted)
    return counter


def _recorded_bounds(monkeypatch):
    """Record each stop test's candidates left and its bound (and the stops)."""
    seen = []
    least = asymmetric._least_duration

    def recorded(problem, rows):
        bound = least(problem, rows)
        seen.append((problem, [np.array(r) for r in rows], bound))
        return bound
    monkeypatch.setattr(asymmetric, "_least_duration", recorded)
    return seen


def _profile_durations(problem, rows):
    """The durations of the profiles ``rows`` give, fitted by a search's evaluator."""
    ev = asymmetric._Evaluator(problem, np.ones(7), OPTIONS.samples_per_phase,
                               OPTIONS.v_lim_margin, OPTIONS.constraint_margin)
    cands, _ = ev.fit(np.array(rows, dtype=float))
    out = []
    for r in range(cands.durations.shape[0]):
        try:
            out.append(asymmetric._profile(problem, cands, r).duration)
        except ValueError:  # a row no profile can be formed of is never a result
            continue
    return out


@pytest.mark.parametrize("seedless", [False, True])
def test_a_bounded_search_returns_the_unbounded_result_or_stops_where_it_would_refine(
        seedless, monkeypatch):
    # Random constrained segments (seedless: the WOA's own population, as
    # where the seed grids find nothing), each searched unbounded and under
    # bounds around its result: a bounded result is the unbounded one, bit
    # for bit, or a stop; a stop only where the unbounded search refined its
    # sample plan, and only where every candidate left gives a profile at
    # least as long as the bound (fitted by the search's own evaluator).
    counter = _refines(monkeypatch)
    seen = _recorded_bounds(monkeypatch)
    outcomes = collections.Counter()
    for problem in _problems(61 + seedless, 120 if not seedless else 40):
        args = (problem.length, min(problem.v_start, problem.limits.v_max),
                min(problem.v_end, problem.limits.v_max), problem.limits, OPTIONS)
        before = counter["refinements"]
        want = asymmetric.plan_asymmetric(*args, seedless=seedless)
        refined = counter["refinements"] > before
        unbounded = math.inf if want.profile is None else want.profile.duration
        stopped_at = []
        for factor in (4.0, 1.5, 1.0 + 1e-9, 1.0, 0.999, 0.9, 0.5, 1e-3):
            below = factor * (unbounded if want.profile is not None else args[0])
            seen.clear()
            got = asymmetric.plan_asymmetric(*args, seedless=seedless, below=below)
            if got.status is SCurveStatus.ABOVE_BOUND:
                assert got.profile is None
                # Only where the unbounded search refined its sample plan.
                assert refined, (problem, below)
                # The last stop test stopped it: its candidates all too long.
                stop_problem, rows, bound = seen[-1]
                assert bound >= below
                durations = _profile_durations(stop_problem, rows)
                assert durations and min(durations) >= below * (1.0 - 1e-9)
                stopped_at.append(below)
                outcomes["stopped", unbounded < below] += 1
            else:
                _same(got, want)
                outcomes["same"] += 1
        # A bound lower than one that stopped the search stops it too.
        if stopped_at:
            highest = max(stopped_at)
            for factor in (0.7, 0.2):
                low = asymmetric.plan_asymmetric(*args, seedless=seedless,
                                                 below=factor * highest)
                assert low.status is SCurveStatus.ABOVE_BOUND
        got = asymmetric.plan_asymmetric(*args, seedless=seedless, below=math.inf)
        _same(got, want)
    assert outcomes["same"] > (300 if not seedless else 100)
    assert outcomes["stopped", False] > (20 if not seedless else 3)
    # (A stop under a bound above the unbounded result: its refined search
    # found a shorter profile than the candidates the stop saw. Allowed, and
    # counted so the test shows what it covers.)
    assert outcomes["stopped", False] > outcomes["stopped", True]


@pytest.mark.parametrize("below", [0.0, -1.0, math.nan])
def test_a_bound_that_no_duration_is_under_is_refused(below):
    problem = _problems(3, 1)[0]
    with pytest.raises(ValueError, match="below"):
        asymmetric.plan_asymmetric(problem.length, 0.0, 0.0, problem.limits, OPTIONS,
                                   below=below)


QD = np.array([1.0, 2.0, 0.5])
QDD = np.array([2.0, 1.0, 4.0])
S0, LENGTH = 0.05, 0.3
SPEEDS = [0.0, 0.1, 0.2, 0.3, 0.45]


def _factory(constraint):
    return woa_segment_planner(30.0, OPTIONS, seed=5, constraint=constraint,
                               retry_low_peaks=True, one_block=True)


def test_plan_below_is_the_plan_where_shorter_and_leaves_the_memo_as_an_unbounded_plan_would():
    # A TOAS segment planner's plan_below against a fresh planner's plan of the
    # same requests: where it returns a result it is the plan, bit for bit, and
    # shorter than the bound; where it returns None the plan is not shorter
    # (or the search stopped where it would have refined). Its planner's
    # plans afterwards are a fresh planner's, bit for bit.
    con = JointRateConstraint(sine_joint_path(0.4, 401), QD, QDD)
    boundaries = np.array([0.0, S0, S0 + LENGTH, 0.4])

    def v_lim(s):
        return np.full(np.shape(s), 0.5)
    bounded_f, fresh_f = _factory(con), _factory(con)
    bounded, fresh = bounded_f(v_lim, boundaries), fresh_f(v_lim, boundaries)
    assert isinstance(bounded, SegmentSearch)
    answers = collections.Counter()
    for vs in SPEEDS:
        for ve in SPEEDS:
            want = fresh(1, LENGTH, vs, ve, 3.0, 3.0)
            for factor in (1.2, 1.0, 0.95):
                below = factor * (want.profile.duration if want.ok else 1.0)
                got = bounded.plan_below(1, LENGTH, vs, ve, 3.0, 3.0, below)
                if got is not None:
                    _same(got, want)
                    assert got.profile.duration < below
                    answers["planned"] += 1
                else:
                    answers["none", shorter(want, below)] += 1
            _same(bounded(1, LENGTH, vs, ve, 3.0, 3.0), want)
    assert answers["planned"] > 5 and answers["none", False] > 5
    assert answers["none", True] <= answers["none", False]


def test_a_stopped_search_still_gives_a_shorter_rescue_or_fallback(monkeypatch):
    # Every bounded search made to stop: plan_below returns the unbounded
    # plan wherever that plan is not a search's profile (the sloped
    # one-block profile, where the search found none or it is faster, or
    # the fallback) and is shorter than the bound; where it is a search's,
    # None or the plan itself (the rescue's profile was shorter than the
    # bound: the search ran unbounded). The planner's plans afterwards are a
    # fresh planner's.
    con = JointRateConstraint(sine_joint_path(0.4, 401), QD, QDD)
    boundaries = np.array([0.0, S0, S0 + LENGTH, 0.4])

    def v_lim(s):
        return np.full(np.shape(s), 0.5)
    search = toas.plan_asymmetric

    def stopping(*args, below=math.inf, **kwargs):
        if below < math.inf:
            return SCurveResult(SCurveStatus.ABOVE_BOUND, None, None)
        return search(*args, **kwargs)
    monkeypatch.setattr(toas, "plan_asymmetric", stopping)
    fresh_tally, bounded_tally = SegmentChoice(), SegmentChoice()
    fresh = woa_segment_planner(30.0, OPTIONS, seed=5, constraint=con, tally=fresh_tally,
                                one_block=True)(v_lim, boundaries)
    bounded = woa_segment_planner(30.0, OPTIONS, seed=5, constraint=con, tally=bounded_tally,
                                  one_block=True)(v_lim, boundaries)
    kinds = collections.Counter()
    for vs in SPEEDS + [0.55, 0.6]:
        for ve in SPEEDS + [0.55, 0.6]:
            before = fresh_tally.as_dict()
            want = fresh(1, LENGTH, vs, ve, 3.0, 3.0)
            after = fresh_tally.as_dict()
            # A search's own profile: counted as the WOA's and not sloped.
            searched = (after["woa"] > before["woa"] and after["sloped"] == before["sloped"])
            for factor in (1.01, 1.0):
                below = factor * (want.profile.duration if want.ok else 1.0)
                got = bounded.plan_below(1, LENGTH, vs, ve, 3.0, 3.0, below)
                if shorter(want, below) and not searched:
                    assert got is not None, (vs, ve, below)
                    _same(got, want)
                    kinds["rescued" if after["fallback"] == before["fallback"]
                          else "fallback"] += 1
                elif got is not None:
                    assert searched and shorter(want, below), (vs, ve, below)
                    _same(got, want)
                    kinds["searched again"] += 1
                else:
                    kinds["none", searched] += 1
            _same(bounded(1, LENGTH, vs, ve, 3.0, 3.0), want)
    assert kinds["rescued"] > 0 and kinds["fallback"] > 0 and kinds["none", True] > 0


def test_planned_below_of_a_plain_planner_is_its_plan_where_shorter():
    calls = []

    class Result:
        ok = True

        class profile:  # noqa: N801 (a stand-in with a duration)
            duration = 2.0

    def plan_segment(*args):
        calls.append(args)
        return Result()
    ask = planned_below_of(plan_segment)
    assert ask(0, 1.0, 0.0, 0.0, 1.0, 1.0, 2.5) is not None
    assert ask(0, 1.0, 0.0, 0.0, 1.0, 1.0, 2.0) is None
    assert len(calls) == 2


def _plain(plan_segment):
    """``plan_below`` by the plan alone (every search unbounded)."""
    def plan_below(i, length, v_start, v_end, a_acc, a_dec, below):
        result = plan_segment(i, length, v_start, v_end, a_acc, a_dec)
        return result if shorter(result, below) else None
    return plan_below


def _digest(result):
    traj = result.trajectory
    return hashlib.sha256(np.ascontiguousarray(traj.q).tobytes()
                          + np.ascontiguousarray(traj.t).tobytes()).hexdigest()


@pytest.mark.integration
@pytest.mark.parametrize("name", ["random_02", "random_09", "helix_01", "cusp_03"])
def test_plans_with_bounded_searches_are_the_plans_with_unbounded_ones(name, monkeypatch):
    # The whole planner, with its stretch searches and raise pairs bounded
    # (as shipped) and with every search unbounded: the same trajectory,
    # bit for bit (paths of the suite whose bounded searches stop).
    stops = collections.Counter()
    search = asymmetric.plan_asymmetric

    def counted(*args, **kwargs):
        result = search(*args, **kwargs)
        stops[result.status is SCurveStatus.ABOVE_BOUND] += 1
        return result
    monkeypatch.setattr(toas, "plan_asymmetric", counted)
    path = next(p for p in generate_suite() if p.name == name)
    request = PlanRequest(curve=path.curve, method="toas", limits=path.limits)
    bounded = plan(request)
    assert bounded.ok
    assert stops[True] > 0
    monkeypatch.setattr(toas, "planned_below_of", _plain)
    monkeypatch.setattr(boundary_raise, "planned_below_of", _plain)
    stops.clear()
    unbounded = plan(request)
    assert stops[True] == 0
    assert _digest(bounded) == _digest(unbounded)
    assert bounded.trajectory.duration == unbounded.trajectory.duration
