"""TOAS's schedules beyond Algorithm 2: dips split, envelope-bound splits dropped, the mix.

Seeded random limits check the properties the scheduling relies on, with
a brute-force second computation where one exists; generated suite paths
check that the mix is returned only where it beats the split schedule
alone, and that TOAS is not slower than ``toas_paper`` on two of them.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.boundary_scan import speed_change_distance
from toas_planner.planner.toas import (ENVELOPE_DROP, _delegating_factory, _drop_envelope_bound,
                                       _mixed_boundaries, _split_kept, _unimodal_time,
                                       split_at_dips)


def _smooth_limit(rng, n=1500):
    s = np.linspace(0.0, rng.uniform(0.1, 1.0), n)
    phases = rng.uniform(0, 2 * np.pi, 3)
    v = 0.05 + 0.04 * sum(np.sin(f * s / s[-1] * np.pi * 2 + p) / f
                          for f, p in zip((1, 2, 3), phases)) ** 2
    return s, v


def _brute_unimodal_time(s, v):
    # The single-peak minorant peaking at the highest sample, point by point.
    p = int(np.argmax(v))
    u = np.array([v[k:p + 1].min() if k <= p else v[p:k + 1].min() for k in range(v.size)])
    inv = 1.0 / u
    return float(np.sum(0.5 * (inv[1:] + inv[:-1]) * np.diff(s)))


@pytest.mark.parametrize("seed", range(20))
def test_unimodal_time_is_the_time_under_the_minorant_peaking_at_the_maximum(seed):
    rng = np.random.default_rng([20261217, seed])
    s = np.sort(rng.uniform(0.0, 1.0, 40))
    v = rng.uniform(0.01, 1.0, 40)
    assert _unimodal_time(s, v) == pytest.approx(_brute_unimodal_time(s, v), rel=1e-12)


@pytest.mark.parametrize("seed", range(30))
def test_a_deep_narrow_dip_inside_a_segment_becomes_a_boundary(seed):
    rng = np.random.default_rng([20261218, seed])
    s, v = _smooth_limit(rng)
    keep = np.array([0.0, s[-1]])
    k = int(rng.integers(300, 1200))
    width = int(rng.integers(1, 6))
    v = v.copy()
    vee = 0.2 * v.min() + 1e-4 * np.abs(np.arange(-width, width + 1))
    v[k - width:k + width + 1] = np.minimum(v[k - width:k + width + 1], vee)
    b = split_at_dips(s, v, keep, 0.02, 0.1)
    assert set(keep) <= set(b) and np.all(np.diff(b) > 0.0)
    assert s[k] in b
    # Every added boundary is a local minimum of the limit that it rises
    # from by more than 10 % on both sides within its parent segment.
    for x in b[1:-1]:
        i = int(np.searchsorted(s, x))
        assert s[i] == x and v[i] <= v[i - 1] and v[i] <= v[i + 1]
        assert v[:i].max() > 1.1 * v[i] and v[i + 1:].max() > 1.1 * v[i]


@pytest.mark.parametrize("seed", range(10))
def test_a_monotone_limit_is_not_split_at_dips(seed):
    rng = np.random.default_rng([20261219, seed])
    s = np.linspace(0.0, 0.5, 800)
    v = np.cumsum(rng.uniform(0.0, 1e-3, s.size)) + 0.01
    keep = np.array([0.0, 0.5])
    assert np.array_equal(split_at_dips(s, v, keep, 0.02, 0.1), keep)
    assert np.array_equal(split_at_dips(s, v[::-1].copy(), keep, 0.02, 0.1), keep)


@pytest.mark.parametrize("seed", range(30))
def test_only_boundaries_the_limit_binds_at_survive_the_envelope_drop(seed):
    rng = np.random.default_rng([20261220, seed])
    s, v = _smooth_limit(rng, 600)
    a_max, j_max = rng.uniform(0.05, 1.0), rng.uniform(0.5, 10.0)
    keep = np.array([0.0, s[-1]])
    candidates = np.concatenate([[0.0], np.sort(rng.choice(s[1:-1], 12, replace=False)),
                                 [s[-1]]])
    out = _drop_envelope_bound(candidates, keep, s, v, 0.0, 0.0, a_max, j_max)
    assert set(keep) <= set(out) and set(out) <= set(candidates) | set(s)
    assert np.all(np.diff(out) > 0.0)
    # Brute force: the limit binds at x iff from ENVELOPE_DROP times the
    # limit at x every sample of the limit below that speed -- and rest at
    # both path ends -- is reachable by one jerk-limited speed change
    # within its distance.
    s_all = np.concatenate([[s[0]], s, [s[-1]]])
    v_all = np.concatenate([[0.0], v, [0.0]])

    def fits(x, factor):
        v_x = factor * ENVELOPE_DROP * float(np.interp(x, s, v))
        below = v_all < v_x
        return bool(np.all(speed_change_distance(v_all[below], v_x, a_max, j_max)
                           <= np.abs(s_all[below] - x)))

    for x in out[1:-1]:  # every added boundary left (kept or moved) is one the limit binds at
        assert fits(x, 1.0 - 1e-9)
    for x in candidates[1:-1]:  # and every candidate the limit binds at is kept
        if fits(x, 1.0 + 1e-9):
            assert x in out


def test_boundaries_to_keep_survive_the_envelope_drop_where_the_limit_does_not_bind():
    # The critical boundaries (the VLC's minima) are kept whatever the
    # envelope: interior ones among the candidates, some of them where the
    # limit does not bind (the drop would move or remove those otherwise).
    unbound = 0
    for seed in range(30):
        rng = np.random.default_rng([20261216, seed])
        s, v = _smooth_limit(rng, 600)
        a_max, j_max = rng.uniform(0.05, 1.0), rng.uniform(0.5, 10.0)
        candidates = np.concatenate([[0.0], np.sort(rng.choice(s[1:-1], 12, replace=False)),
                                     [s[-1]]])
        keep = np.concatenate([[0.0], candidates[1:-1][::3], [s[-1]]])
        out = _drop_envelope_bound(candidates, keep, s, v, 0.0, 0.0, a_max, j_max)
        assert set(keep) <= set(out)
        alone = _drop_envelope_bound(candidates, keep[[0, -1]], s, v, 0.0, 0.0, a_max, j_max)
        unbound += len(set(keep) - set(alone))
    assert unbound > 0, "some kept boundaries must be ones the drop moves when not kept"


def test_the_mix_takes_the_split_segments_only_on_the_stretches_marked_split():
    critical = np.array([0.0, 1.0, 2.0, 3.0])
    split_b = np.array([0.0, 0.5, 1.0, 1.3, 1.6, 2.0, 2.5, 3.0])
    caps = np.arange(split_b.size, dtype=float)
    b, c = _mixed_boundaries(critical, split_b, caps, np.array([True, False, True]))
    assert b.tolist() == [0.0, 0.5, 1.0, 2.0, 2.5, 3.0]
    assert c.tolist() == [0.0, 1.0, 2.0, 5.0, 6.0, 7.0]
    assert _mixed_boundaries(critical, split_b, caps, np.array([True, True, True])) is None
    b, c = _mixed_boundaries(critical, split_b, caps, np.array([False, False, False]))
    assert b.tolist() == critical.tolist()  # the paper's own schedule
    assert c.tolist() == [0.0, 2.0, 5.0, 7.0]


def _split_outcome(starts, durations, v_starts, v_end, limit_s, limit):
    """A feasible split outcome as _split_kept reads it (its chained segments, its limit)."""
    segments = [SimpleNamespace(s_start=s0, duration=d, v_start=v, v_end_requested=v_end)
                for s0, d, v in zip(starts, durations, v_starts)]
    return SimpleNamespace(schedule=SimpleNamespace(segments=segments), v_lim_s=limit_s,
                           v_lim_search=limit, v_lim_used=None)


def test_each_divided_stretch_is_searched_as_the_papers_segment_at_the_split_speeds():
    critical = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    # Stretch 0 split in two, 1 left whole, 2 in three, 3 in two.
    starts = [0.0, 0.5, 1.0, 2.0, 2.3, 2.6, 3.0, 3.5]
    durations = [1.0, 1.0, 1.5, 0.4, 0.4, 0.4, 0.6, 0.6]
    v_starts = [0.0, 0.3, 0.2, 0.25, 0.4, 0.35, 0.1, 0.5]
    limit_s, limit = np.linspace(0.0, 4.0, 9), np.full(9, 0.6)
    split = _split_outcome(starts, durations, v_starts, 0.0, limit_s, limit)
    # The paper's segment is shorter on stretch 0, shorter by rounding only on
    # 2 (the split's 1.2 s less 1e-12 of it), not found on 3.
    answers = {0: SimpleNamespace(ok=True, profile=SimpleNamespace(duration=1.999)),
               2: SimpleNamespace(ok=True, profile=SimpleNamespace(duration=1.2 * (1 - 1e-12))),
               3: SimpleNamespace(ok=False, profile=None)}
    asked = []

    def f_paper(v_lim_fn, boundaries_s):
        assert np.array_equal(boundaries_s, critical)  # the paper's indices
        assert np.array_equal(v_lim_fn(limit_s), limit)  # under the split's final limit

        def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
            asked.append((i, length, v_start, v_end, a_acc, a_dec))
            return answers[i]
        return plan_segment

    use_split = _split_kept(critical, split, f_paper, 2.0)
    assert use_split.tolist() == [False, True, True, True]
    # From the split's speed at each minimum to its speed at the next (the
    # path's end: the end speed the split schedule asked for).
    assert asked == [(0, 1.0, 0.0, 0.2, 2.0, 2.0), (2, 1.0, 0.25, 0.1, 2.0, 2.0),
                     (3, 1.0, 0.1, 0.0, 2.0, 2.0)]


@pytest.mark.parametrize("name", ["paper_01", "random_18"])
def test_toas_returns_the_mix_where_it_is_faster_than_the_split_schedule(monkeypatch, name):
    from toas_planner.planner import toas

    path = suite_path(name)
    request = PlanRequest(curve=path.curve, method="toas", limits=path.limits)
    marked = []
    real = toas._split_kept

    def recording(*args):
        marked.append(real(*args))
        return marked[-1]
    monkeypatch.setattr(toas, "_split_kept", recording)
    mixed = plan(request)
    assert mixed.status is PlanStatus.SUCCESS, mixed.message
    assert mixed.diagnostics.violations == 0
    assert marked and not marked[0].all(), "the paper's segment must be faster somewhere here"
    monkeypatch.setattr(toas, "_split_kept", lambda critical, *a: np.ones(
        critical.size - 1, dtype=bool))
    split_only = plan(request)
    assert split_only.status is PlanStatus.SUCCESS, split_only.message
    assert split_only.diagnostics.violations == 0
    # On both paths the mix is strictly faster than the split schedule alone.
    assert mixed.trajectory.duration < split_only.trajectory.duration


def test_where_the_split_schedule_fails_the_papers_schedule_is_planned(monkeypatch):
    from toas_planner.planner import toas
    from toas_planner.planner.scheduler import MethodOutcome

    path = suite_path("random_14")
    request = PlanRequest(curve=path.curve, method="toas", limits=path.limits)
    real = toas.ToasScheduler.schedule_on
    seen = []

    def split_fails(self, problem, boundaries, caps=None, *args, **kwargs):
        critical, _ = toas.ToasPaperScheduler.boundaries(self, problem)
        paper = np.array_equal(boundaries, critical)
        seen.append(paper)
        if not paper:
            return MethodOutcome(False, "split schedule failed (test)")
        return real(self, problem, boundaries, caps, *args, **kwargs)
    monkeypatch.setattr(toas.ToasScheduler, "schedule_on", split_fails)
    result = plan(request)
    assert seen == [False, True]  # the split one first, then the paper's instead of a mix
    assert result.status is PlanStatus.SUCCESS, result.message
    assert result.diagnostics.violations == 0

    def both_fail(self, problem, boundaries, caps=None, *args, **kwargs):
        critical, _ = toas.ToasPaperScheduler.boundaries(self, problem)
        which = "paper" if np.array_equal(boundaries, critical) else "split"
        return MethodOutcome(False, f"{which} schedule failed (test)")
    monkeypatch.setattr(toas.ToasScheduler, "schedule_on", both_fail)
    failed = plan(request)
    assert failed.status is not PlanStatus.SUCCESS
    assert "paper schedule failed (test)" in failed.message  # the paper's failure, reported


def test_a_stretch_left_whole_is_planned_as_the_papers_segment():
    # The split and mixed schedules plan a segment between two consecutive
    # minima with the paper's planner under its paper index (its seed and
    # memo), every other segment with the split planner under its split index.
    critical = np.array([0.0, 1.0, 2.0, 3.0])
    split_b = np.array([0.0, 0.5, 1.0, 2.0, 2.5, 3.0])
    calls = []

    def recording(label, own):
        def factory(v_lim_fn, boundaries_s):
            assert np.array_equal(boundaries_s, own)  # each planner keeps its own indices

            def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
                calls.append((label, i, length))
                return label
            return plan_segment
        return factory

    factory = _delegating_factory(critical, split_b, recording("paper", critical),
                                  recording("split", split_b))
    for b in (split_b, np.array([0.0, 1.0, 2.0, 2.5, 3.0])):  # the split and a mix
        plan_segment = factory(None, b)
        for i in range(b.size - 1):
            plan_segment(i, b[i + 1] - b[i], 0.1, 0.1, 1.0, 1.0)
    assert calls == [("split", 0, 0.5), ("split", 1, 0.5), ("paper", 1, 1.0), ("split", 3, 0.5),
                     ("split", 4, 0.5),
                     ("paper", 0, 1.0), ("paper", 1, 1.0), ("split", 3, 0.5), ("split", 4, 0.5)]


@pytest.mark.parametrize("name", ["cusp_02", "random_08"])
def test_toas_is_not_slower_than_toas_paper_on_these_paths_and_within_the_limits(name):
    path = suite_path(name)
    toas = plan(PlanRequest(curve=path.curve, method="toas", limits=path.limits))
    paper = plan(PlanRequest(curve=path.curve, method="toas_paper", limits=path.limits))
    assert toas.status is PlanStatus.SUCCESS, toas.message
    assert toas.diagnostics.violations == 0
    assert toas.trajectory.duration <= paper.trajectory.duration


@pytest.mark.parametrize("method,after_seeds", [("toas_paper", True), ("toas", False)])
def test_the_paper_variant_runs_the_woa_after_a_seed_and_toas_does_not(monkeypatch, method,
                                                                       after_seeds):
    from toas_planner.planner import toas
    from toas_planner.scurve.options import load_options

    seen = []
    real = toas.woa_segment_planner

    def spy(j_max, options=None, *args, **kwargs):
        seen.append(options)
        return real(j_max, options, *args, **kwargs)
    monkeypatch.setattr(toas, "woa_segment_planner", spy)
    path = suite_path("cusp_02")
    result = plan(PlanRequest(curve=path.curve, method=method, limits=path.limits))
    assert result.status is PlanStatus.SUCCESS, result.message
    defaults = load_options()
    assert seen and defaults.seeded_iterations == 0 < defaults.iterations
    for options in seen:
        expected = defaults.iterations if after_seeds else defaults.seeded_iterations
        assert options.seeded_iterations == expected
        assert options.iterations == defaults.iterations


def test_the_mix_planned_after_the_split_is_the_mix_planned_afresh(monkeypatch):
    # The mix is planned on factories whose memos the split schedule and the
    # stretch searches filled first; the searches are pure functions of their
    # inputs (seeded per segment), so planning it on fresh factories must give
    # the same motion bit for bit.
    from toas_planner.planner import toas

    path = suite_path("random_14")
    calls = []
    real = toas.ToasScheduler.schedule_on

    def recording(self, problem, boundaries, caps=None, *args, **kwargs):
        outcome = real(self, problem, boundaries, caps, *args, **kwargs)
        calls.append((problem, np.array(boundaries), np.array(caps), outcome))
        return outcome
    monkeypatch.setattr(toas.ToasScheduler, "schedule_on", recording)
    assert plan(PlanRequest(curve=path.curve, method="toas", limits=path.limits)).ok
    monkeypatch.undo()
    assert len(calls) == 2  # the split schedule, then the mix
    problem, mixed_b, mixed_caps, mixed = calls[1]
    scheduler = toas.ToasScheduler()
    critical, _ = toas.ToasPaperScheduler.boundaries(scheduler, problem)
    split_b, _ = scheduler.split_boundaries(problem, critical)
    constraint = toas._joint_constraint(problem)
    fresh = _delegating_factory(critical, split_b, scheduler.segment_planner(problem, constraint),
                                scheduler.segment_planner(problem, constraint))
    again = real(scheduler, problem, mixed_b, mixed_caps, 0.0, fresh, {})
    assert mixed.ok and again.ok
    for name in ("t", "s", "sd", "sdd"):
        assert np.array_equal(getattr(mixed.motion, name), getattr(again.motion, name)), name
