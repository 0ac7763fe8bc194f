"""Cruise splits (``planner.cruise_split``): faster, the same ends, within every limit."""

import dataclasses

import numpy as np
import pytest

from fake_verification import violating
from sine_joint_path import assert_within_limits, searched_segments, sine_joint_path
from toas_planner import tolerances
from toas_planner.planner import cruise_split
from toas_planner.planner.schedule import SegmentPlan

JP = sine_joint_path(1.0, 401)
GRID = np.linspace(0.0, 1.0, 2001)


def _segments(seed, count):
    """Searched segments with a cruise: (SegmentPlan, v_lim, constraint, j_max)."""
    rows, options = searched_segments(seed, count, JP, GRID, cap_by_limit=True)
    out = []
    for result, length, _, con, s0, v_lim, j_max, v0, v1, a_acc, a_dec in rows:
        out.append((SegmentPlan(len(out), s0, length, v0, v1, result.profile,
                                result.profile_type, a_acc, a_dec), v_lim, con, j_max))
    return out, options


@pytest.fixture(scope="module")
def split_cases():
    rows, options = _segments(20261216, 80)
    return [(row, cruise_split.split_cruise(row[0], row[1], row[2], row[3], options,
                                            (7, row[0].index)))
            for row in rows], options


def test_the_gain_bound_is_the_time_above_the_cruise():
    x = np.linspace(0.0, 0.2, 101)
    # Twice the cruise speed everywhere: half the cruise's time.
    assert cruise_split.cruise_gain_bound(x, np.full(101, 0.6), 0.3) == pytest.approx(
        0.2 / 0.3 / 2.0, rel=1e-12)
    # At or below the cruise speed: nothing to gain.
    assert cruise_split.cruise_gain_bound(x, np.full(101, 0.25), 0.3) == 0.0
    # Above it on half the cruise only.
    half = np.where(x < 0.1, 0.6, 0.3)
    assert 0.1 / 0.3 / 2.0 * 0.95 < cruise_split.cruise_gain_bound(x, half, 0.3) \
        < 0.1 / 0.3 / 2.0 * 1.05


def test_split_parts_keep_the_ends_and_meet_at_the_cruise(split_cases):
    cases, _ = split_cases
    split = 0
    for (seg, _, _, _), parts in cases:
        if len(parts) == 1:
            assert parts[0] is seg
            continue
        split += 1
        first, second = parts
        p = seg.profile
        knots = p.boundary_positions
        # The split point lies in the cruise, where the speed is the cruise's.
        assert knots[3] <= first.length <= knots[4]
        assert first.s_start == seg.s_start
        assert second.s_start == pytest.approx(seg.s_start + first.length, abs=1e-15)
        assert first.length + second.length == pytest.approx(seg.length, rel=1e-12)
        assert first.v_start == seg.v_start and second.v_start == p.v_peak
        assert first.profile.v_end == pytest.approx(p.v_peak, rel=1e-9, abs=1e-12)
        assert second.profile.v_end == pytest.approx(p.v_end, rel=1e-9, abs=1e-12)
        for part in parts:
            assert part.profile.length == pytest.approx(part.length, rel=1e-9)
            _, _, a, _ = part.profile.evaluate(np.array([0.0, part.profile.duration]))
            assert np.all(np.abs(a) <= 1e-9)  # zero acceleration at both ends
        gain = p.duration - first.duration - second.duration
        assert gain >= cruise_split.MIN_GAIN * max(p.duration, 1.0)
        # Each part is no slower than the segment's own motion over it.
        for k, part in enumerate(parts):
            own = cruise_split.cruise_piece(p, first.length, k)
            assert own is not None and part.duration <= own.duration
    assert split >= 8  # the draws do split (the test can fail)


def test_split_parts_keep_every_limit_on_a_fine_grid(split_cases):
    # A second source of truth: the joint constraint's own numpy values on a
    # grid 4x finer than the searches' dense check (the searches hold it at
    # 0.99), the speed limit at the dense check's own samples (between them a
    # limit with a kink may be passed by ~1e-6: the searches' tolerance).
    cases, options = split_cases
    for (seg, v_lim, con, j_max), parts in cases:
        for part in parts:
            assert_within_limits(part, v_lim, con, j_max, options)


def test_a_cruise_with_little_to_gain_is_not_searched(split_cases, monkeypatch):
    # Where the limit along the cruise leaves less than GAIN_BOUND_S, no search runs.
    cases, options = split_cases

    def no_search(*args, **kwargs):
        raise AssertionError("searched")

    monkeypatch.setattr(cruise_split, "plan_asymmetric", no_search)
    skipped = 0
    for (seg, v_lim, con, j_max), _ in cases:
        p = seg.profile
        knots = p.boundary_positions
        x = np.linspace(knots[3], knots[4], cruise_split.CRUISE_POINTS)
        if cruise_split.cruise_gain_bound(x, v_lim(seg.s_start + x), p.v_peak) \
                < cruise_split.GAIN_BOUND_S:
            assert cruise_split.split_cruise(seg, v_lim, con, j_max, options, (7, 0)) == (seg,)
            skipped += 1
    assert skipped >= 5
    # A flat limit just above the cruise speed leaves nothing to gain.
    seg = cases[0][0][0]
    flat = type(v_lim)(GRID, np.full(GRID.size, seg.profile.v_peak * 1.001))
    assert cruise_split.split_cruise(seg, flat, None, 10.0, options, (7, 0)) == (seg,)


def test_a_cruise_piece_is_the_profiles_own_motion(split_cases):
    # cruise_piece against the profile itself (a second source of truth): the
    # piece before a point of the cruise is the profile up to there, the
    # piece after it the profile from there on, shifted in time and distance.
    cases, _ = split_cases
    rng = np.random.default_rng(20261217)
    tried = 0
    for (seg, _, _, _), _ in cases:
        p = seg.profile
        knots, times = p.boundary_positions, p.boundary_times
        if not p.durations[3] > 0.0:
            continue
        # Inside the cruise, and at its two ends (a piece without a cruise).
        for x_split in (float(rng.uniform(knots[3], knots[4])), float(knots[3]),
                        float(knots[4])):
            t_split = float(times[3]) + (x_split - float(knots[3])) / p.v_peak
            head = cruise_split.cruise_piece(p, x_split, 0)
            tail = cruise_split.cruise_piece(p, x_split, 1)
            assert head is not None and tail is not None
            assert head.duration + tail.duration == pytest.approx(p.duration, rel=1e-12)
            t = np.linspace(0.0, head.duration, 97)
            for a, b in zip(head.evaluate(t)[:3], p.evaluate(t)[:3]):
                np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-12)
            t = np.linspace(0.0, tail.duration, 97)
            x, v, a, _ = tail.evaluate(t)
            x0, v0, a0, _ = p.evaluate(t + t_split)
            np.testing.assert_allclose(x, x0 - x_split, rtol=0.0, atol=1e-12)
            np.testing.assert_allclose(v, v0, rtol=0.0, atol=1e-12)
            # (The tail starts at zero acceleration, where the profile's cruise
            # carries the rounding its acceleration block left, ~1e-16 m/s^2.)
            np.testing.assert_allclose(a, a0, rtol=0.0, atol=1e-9)
            assert head.v_end == pytest.approx(p.v_peak, rel=1e-12)
            assert tail.v_end == pytest.approx(p.v_end, rel=1e-12)
            assert head.length == pytest.approx(x_split, rel=1e-12, abs=1e-15)
            tried += 1
    assert tried >= 60


def test_a_part_the_search_misses_keeps_the_segments_own_motion(split_cases, monkeypatch):
    # Where one part's search finds no profile, that part is the segment's
    # own motion (cruise_piece) and the other part's search still counts; where
    # neither part's search finds one, the segment stays whole (two pieces of
    # its own motion are no shorter).
    cases, options = split_cases
    real = cruise_split.search_part
    for missed in (0, 1):
        def search(*args, missed=missed):
            return None if args[-1][-1] == missed else real(*args)

        monkeypatch.setattr(cruise_split, "search_part", search)
        kept = 0
        for (seg, v_lim, con, j_max), _ in cases:
            parts = cruise_split.split_cruise(seg, v_lim, con, j_max, options,
                                              (7, seg.index))
            if len(parts) == 1:
                assert parts[0] is seg
                continue
            kept += 1
            piece = cruise_split.cruise_piece(seg.profile, parts[0].length, missed)
            assert piece is not None
            got = parts[missed].profile
            np.testing.assert_array_equal(got.durations, piece.durations)
            np.testing.assert_array_equal(got.jerks, piece.jerks)
            assert got.v_start == piece.v_start
            assert sum(part.duration for part in parts) < tolerances.refined_below(seg.duration)
            for part in parts:
                assert_within_limits(part, v_lim, con, j_max, options)
        assert kept >= 3  # (the draws do split with one part missed)

    def nothing(*args):
        return None

    monkeypatch.setattr(cruise_split, "search_part", nothing)
    for (seg, v_lim, con, j_max), _ in cases:
        assert cruise_split.split_cruise(seg, v_lim, con, j_max, options, (7, 0)) == (seg,)


@pytest.mark.integration  # (plans the diamond end to end)
def test_the_scheduler_splits_and_takes_back_what_fails_verification(monkeypatch):
    # The diamond's segment between its second and third VLC minima cruises
    # under a limit that dips in the middle: TOAS splits it and is faster.
    # Where a split part breaks a limit at a 5 ms sample, that segment goes
    # back (sloped parts, parts, the segment as it was): the plan is then the
    # plan without splits, bit for bit. A refined chain that is longer at the
    # samples is not returned: the plan is then the one neither split nor sloped.
    from toas_planner.benchmarks.path_suite import _trajectory_digest
    from toas_planner.path.library import load_curve
    from toas_planner.planner import toas
    from toas_planner.planner.api import PlanRequest, plan

    def planned():
        return plan(PlanRequest(curve=load_curve("diamond")))

    # Tries enough for the faked failures and the plan's own step-backs; the
    # splits alone (test_segment_merge takes the merges).
    monkeypatch.setattr(toas, "REFINE_TRIES", 12)
    monkeypatch.setattr(toas.ToasScheduler, "merge_neighbours", False)
    with_splits = planned()
    monkeypatch.setattr(toas.ToasScheduler, "split_cruises", False)
    without = planned()
    monkeypatch.setattr(toas.ToasScheduler, "slope_plateaus", False)
    neither = planned()
    monkeypatch.setattr(toas.ToasScheduler, "slope_plateaus", True)
    assert with_splits.ok and without.ok
    assert with_splits.trajectory.duration < without.trajectory.duration
    assert with_splits.diagnostics.segments > without.diagnostics.segments
    assert with_splits.diagnostics.segment_boundaries_s.size \
        == with_splits.diagnostics.segments + 1
    old = set(np.round(without.diagnostics.segment_boundaries_s, 12))
    added = [x for x in with_splits.diagnostics.segment_boundaries_s
             if round(float(x), 12) not in old]
    # (One segment of the diamond is split, into two or three parts.)
    assert 1 <= len(added) <= 2
    inner = sorted(old)
    assert len({int(np.searchsorted(inner, x)) for x in added}) == 1
    monkeypatch.setattr(toas.ToasScheduler, "split_cruises", True)
    real = toas.sampled_schedule
    calls = []

    def at_a_split(schedule):
        starts = [seg.s_start for seg in schedule.segments]
        split_at = [x for x in starts if any(abs(x - a) < 1e-12 for a in added)]
        return float(split_at[0]) + 1e-6 if split_at else None

    split_fails = violating(real, at_a_split, calls)
    monkeypatch.setattr(toas, "sampled_schedule", split_fails)
    assert _trajectory_digest(planned()) == _trajectory_digest(without)
    assert len(calls) >= 2  # it went back and verified again

    def longer(schedule, *args, **kwargs):
        motion, joints, report = real(schedule, *args, **kwargs)
        t = np.asarray(motion.t)
        return dataclasses.replace(motion, t=np.append(t, t[-1] + 100.0)), joints, report

    monkeypatch.setattr(toas, "sampled_schedule", longer)
    assert _trajectory_digest(planned()) == _trajectory_digest(neither)


def test_step_back_takes_back_the_segment_or_what_came_before():
    from toas_planner.planner import toas

    starts = [0.0, 1.0, 2.0, 3.0]  # (where the groups start)
    step = [2, 0, 1, 2]
    # In a changed segment: it goes back one step.
    assert toas._step_back(starts, step, 3.5) and step == [2, 0, 1, 1]
    # In an unchanged one: every changed segment before it, back to the start.
    assert toas._step_back(starts, step, 1.5) and step == [0, 0, 1, 1]
    # In an unchanged one with nothing changed before it: the next changed one.
    assert toas._step_back(starts, step, 1.5) and step == [0, 0, 0, 1]
    assert toas._step_back(starts, step, 0.5) and step == [0, 0, 0, 0]
    # Nothing changed anywhere: nothing to take back.
    assert not toas._step_back(starts, step, 1.5) and step == [0, 0, 0, 0]
    assert not toas._step_back(starts, step, None)
    assert not toas._step_back(starts, step, float("nan"))


def test_renumbered_keeps_the_scans_speeds_and_gives_split_points_theirs(split_cases):
    # _renumbered: indices in order; the schedule's boundary speeds kept, and
    # a split point's speed its part's start speed (the cruise speed).
    from toas_planner.planner import toas
    from toas_planner.planner.schedule import Schedule

    cases, _ = split_cases
    pairs = [(row[0], parts) for row, parts in cases if len(parts) == 2][:2]
    assert len(pairs) == 2
    segs = tuple(dataclasses.replace(seg, index=k) for k, (seg, _) in enumerate(pairs))
    boundary_v = np.array([0.11, 0.22, 0.33])
    schedule = Schedule(True, "", segs, boundary_v)
    out = toas._renumbered(schedule, [pairs[0][1], (segs[1],)])
    assert [s.index for s in out.segments] == [0, 1, 2]
    np.testing.assert_array_equal(out.boundary_v,
                                  [0.11, pairs[0][1][1].v_start, 0.22, 0.33])
    assert pairs[0][1][1].v_start == pairs[0][0].profile.v_peak
    same = toas._renumbered(schedule, [(segs[0],), (segs[1],)])
    assert same.boundary_v is boundary_v and same.segments == segs
