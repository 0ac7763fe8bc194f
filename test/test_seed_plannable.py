"""The back-off search's cheaper question: can this segment be planned at these speeds?

:func:`toas_planner.scurve.asymmetric.seed_plannable` answers it from the
search's seeds alone; :class:`toas_planner.planner.toas.SegmentSearch`
asks it (after its memo) for the local back-off search of
:mod:`toas_planner.planner.repair`. What matters: a yes is a yes of the
full search too, the answers of a plan already made are that plan's, and
the back-off search asks nothing else of a TOAS planner.
"""

import numpy as np
import pytest

from toas_planner.planner import segment_queries, toas
from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.planner.toas import SegmentSearch, woa_segment_planner
from toas_planner.scurve import SegmentLimits, plan_asymmetric
from toas_planner.scurve.asymmetric import seed_plannable

from sine_joint_path import sine_joint_path

QD = np.array([1.0, 2.0, 0.5])
QDD = np.array([2.0, 1.0, 4.0])
S0, LENGTH = 0.05, 0.3


def _limits(v_cap=1.0):
    con = JointRateConstraint(sine_joint_path(0.4, 401), QD, QDD)
    return SegmentLimits(v_cap, 3.0, 3.0, 30.0, path_constraint=con.shifted(S0))


SPEEDS = [0.0, 0.1, 0.2, 0.3, 0.45, 0.6]


def test_a_yes_is_a_yes_of_the_full_search_and_both_answers_occur():
    lim = _limits()
    answers = []
    for vs in SPEEDS:
        for ve in SPEEDS:
            yes = seed_plannable(LENGTH, vs, ve, lim)
            full = plan_asymmetric(LENGTH, vs, ve, lim, rng=np.random.default_rng(0))
            answers.append(yes)
            if yes:
                assert full.ok, (vs, ve)
            if full.ok and full.seed_duration is not None:
                # The full search's best seed passed the dense check; on these
                # pairs one of the probe's (less bisected) seeds does too.
                assert yes, (vs, ve)
    # The joint constraint makes the fast pairs unplannable: both answers occur.
    assert any(answers) and not all(answers)


def test_an_end_speed_that_cannot_be_braked_to_is_a_no():
    lim = SegmentLimits(1.0, 3.0, 3.0, 30.0)
    assert not plan_asymmetric(0.01, 0.9, 0.0, lim).ok
    assert not seed_plannable(0.01, 0.9, 0.0, lim)
    assert seed_plannable(0.5, 0.3, 0.2, lim)


def test_invalid_requests_are_rejected_as_the_search_rejects_them():
    with pytest.raises(ValueError):
        seed_plannable(-1.0, 0.1, 0.1, SegmentLimits(1.0, 3.0, 3.0, 30.0))


def _dip_limit(depth):
    def v_lim(s):
        s = np.asarray(s, dtype=float)
        return 0.5 - (0.5 - depth) * np.exp(-((s - 0.25) / 0.02) ** 2)
    return v_lim


def test_a_planned_segment_answers_from_its_plan_and_a_probed_one_is_asked_once(monkeypatch):
    planner = woa_segment_planner(10.0)(_dip_limit(0.25), np.array([0.0, 0.5]))
    assert isinstance(planner, SegmentSearch)
    calls = []
    real = toas.probe_seeds

    def counting(*args, **kwargs):
        calls.append(args[:3])
        return real(*args, **kwargs)
    monkeypatch.setattr(toas, "probe_seeds", counting)
    result = planner(0, 0.5, 0.2, 0.2, 1.0, 1.0)
    assert result.ok
    assert planner.plannable(0, 0.5, 0.2, 0.2, 1.0, 1.0) and not calls
    assert planner.plannable(0, 0.5, 0.2, 0.15, 1.0, 1.0)
    assert planner.plannable(0, 0.5, 0.2, 0.15, 1.0, 1.0)
    assert len(calls) == 1
    # A dip below both ends: no, without a search (as the plan fails at once).
    dipped = woa_segment_planner(10.0)(_dip_limit(0.1), np.array([0.0, 0.5]))
    assert not dipped.plannable(0, 0.5, 0.2, 0.2, 1.0, 1.0)
    assert len(calls) == 1
    assert not dipped(0, 0.5, 0.2, 0.2, 1.0, 1.0).ok


def test_a_planners_yes_is_a_yes_of_its_plan_and_a_no_may_be_the_woas_alone():
    v_lim = _dip_limit(0.25)
    answers = {}
    for vs, ve in [(0.2, 0.2), (0.0, 0.3), (0.45, 0.05), (0.3, 0.0), (0.2, 0.45)]:
        asked = woa_segment_planner(10.0)(v_lim, np.array([0.0, 0.5]))
        planned = woa_segment_planner(10.0)(v_lim, np.array([0.0, 0.5]))
        answers[vs, ve] = (asked.plannable(0, 0.5, vs, ve, 1.0, 1.0),
                           planned(0, 0.5, vs, ve, 1.0, 1.0).ok)
        if answers[vs, ve][0]:
            assert answers[vs, ve][1], (vs, ve)
    assert answers[0.2, 0.2] == (True, True)
    # From rest up to 0.3 m/s past the 0.25 m/s dip: no seed (nor the
    # fallback) passes, the WOA's own population finds a profile.
    assert answers[0.0, 0.3] == (False, True)


def test_the_back_off_asks_a_planner_without_its_own_answer_for_a_plan():
    seen = []

    class Result:
        ok = True

    def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
        seen.append((i, v_start, v_end))
        return Result()
    ask = segment_queries.plannable_of(plan_segment)
    assert ask(2, 0.1, 0.3, 0.2, 1.0, 1.0) and seen == [(2, 0.3, 0.2)]
    planner = woa_segment_planner(10.0)(_dip_limit(0.25), np.array([0.0, 0.5]))
    assert segment_queries.plannable_of(planner) == planner.plannable


def test_the_mixed_schedule_asks_the_planner_of_the_segment():
    critical = np.array([0.0, 0.5, 1.0])
    split = np.array([0.0, 0.25, 0.5, 1.0])
    asked = []

    def recording(name):
        def factory(v_lim_fn, boundaries_s):
            def plannable(i, *args):
                asked.append((name, i))
                return True

            def plan_below(i, *args):
                asked.append((name, "below", i, args[-1]))
                return None
            return SegmentSearch(lambda *args: None, plannable, plan_below)
        return factory
    factory = toas._delegating_factory(critical, split, recording("paper"), recording("split"))
    mixed = factory(lambda s: np.ones_like(s), np.array([0.0, 0.25, 0.5, 1.0]))
    assert mixed.plannable(0, 0.25, 0.1, 0.1, 1.0, 1.0)
    assert mixed.plannable(2, 0.5, 0.1, 0.1, 1.0, 1.0)
    assert mixed.plan_below(2, 0.5, 0.1, 0.1, 1.0, 1.0, 3.5) is None
    assert asked == [("split", 0), ("paper", 1), ("paper", "below", 1, 3.5)]


def _same_result(a, b):
    if a.status != b.status or a.ok != b.ok:
        return False
    if a.profile is None or b.profile is None:
        return a.profile is None and b.profile is None
    return (np.array_equal(a.profile.durations, b.profile.durations)
            and np.array_equal(a.profile.jerks, b.profile.jerks))


@pytest.mark.parametrize("limits", ["joints", "dip"])
def test_a_seedless_probe_lets_the_search_skip_its_first_seed_search_with_the_same_result(
        limits):
    from toas_planner.scurve import asymmetric
    from toas_planner.scurve.options import load_options

    lim = _limits() if limits == "joints" else SegmentLimits(10.0, 1.0, 1.0, 10.0,
                                                             v_lim=_dip_limit(0.25))
    length = LENGTH if limits == "joints" else 0.5
    options = load_options()
    seen = set()
    for vs in SPEEDS:
        for ve in SPEEDS:
            probe = asymmetric.probe_seeds(length, vs, ve, lim, options)
            assert probe.plannable == seed_plannable(length, vs, ve, lim, options)
            assert not (probe.plannable and probe.seedless)
            seen.add(probe.seedless)
            if not probe.seedless:
                continue
            # The full search's seed grids find no seed either.
            search = asymmetric._segment_search(length, vs, ve, lim, options)
            problem, evaluator = search
            assert asymmetric._seed_population(problem, options, evaluator).shape[0] == 0
            want = plan_asymmetric(length, vs, ve, lim, options, np.random.default_rng(3))
            got = plan_asymmetric(length, vs, ve, lim, options, np.random.default_rng(3),
                                  seedless=True)
            assert _same_result(got, want), (vs, ve)
    assert seen == {True, False}


def test_a_probed_request_plans_its_fallback_once_and_the_same_as_an_unprobed_one(monkeypatch):
    # From rest to 0.45 m/s under the joint constraint: the probe finds no seed
    # and asks the fallback; the plan of the same request then skips its first
    # seed search and takes the fallback's result from the probe.
    made = []
    real_bla = toas.bla_segment_planner

    def counting_bla(*args, **kwargs):
        factory = real_bla(*args, **kwargs)

        def counted(*fargs):
            plan = factory(*fargs)

            def plan_segment(*pargs):
                made.append(pargs)
                return plan(*pargs)
            return plan_segment
        return counted
    monkeypatch.setattr(toas, "bla_segment_planner", counting_bla)
    flags = []
    real_plan = toas.plan_asymmetric

    def recording_plan(*args, seedless=False, **kwargs):
        flags.append(seedless)
        return real_plan(*args, seedless=seedless, **kwargs)
    monkeypatch.setattr(toas, "plan_asymmetric", recording_plan)
    con = JointRateConstraint(sine_joint_path(0.4, 401), QD, QDD)
    bounds = np.array([S0, S0 + LENGTH])
    request = (0, LENGTH, 0.0, 0.45, 3.0, 3.0)

    def v_lim(s):
        return np.ones_like(np.asarray(s, dtype=float))
    probed = woa_segment_planner(30.0, constraint=con)(v_lim, bounds)
    answer = probed.plannable(*request)
    assert answer and len(made) == 1 and not flags  # seedless: the fallback answered
    got = probed(*request)
    assert flags == [True] and len(made) == 1
    assert got.ok == answer
    want = woa_segment_planner(30.0, constraint=con)(v_lim, bounds)(*request)
    assert flags == [True, False]
    assert got.ok == want.ok and got.profile is not None and want.profile is not None
    assert np.array_equal(got.profile.durations, want.profile.durations)
