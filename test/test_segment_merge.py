"""Segment merges (``planner.segment_merge``): faster, the same ends, within every limit."""

import dataclasses

import numpy as np
import pytest

from fake_verification import violating
from sine_joint_path import assert_within_limits, random_segment_limits, sine_joint_path
from toas_planner.planner import segment_merge
from toas_planner.planner.schedule import SegmentPlan

JP = sine_joint_path(1.0, 401)
GRID = np.linspace(0.0, 1.0, 2001)


def _flat_segment(index, s0, length, v0, v1, v_cap=0.5):
    """A segment searched under a flat 0.5 m/s limit (capped at ``v_cap``), no joints."""
    from toas_planner.scurve import SegmentLimits, plan_asymmetric
    from toas_planner.scurve.options import load_options
    from toas_planner.scurve.tables import InterpolatedSpeedLimit

    flat = InterpolatedSpeedLimit(GRID, np.full(GRID.size, 0.5))
    limits = SegmentLimits(v_cap, 1.0, 1.0, 10.0, flat, None)
    result = plan_asymmetric(length, v0, v1, limits, load_options(), rng_seed=[1])
    assert result.ok
    return SegmentPlan(index, s0, length, v0, v1, result.profile, result.profile_type, 1.0, 1.0)


def _pairs(seed, count):
    """Seeded neighbouring segment pairs the chain runs through, below the merge's fraction.

    Each draw (as the other seeded segment tests draw) is cut at 0.3-0.7
    of its length; the two parts are searched from and to drawn speeds
    (the cut's speed 0.5-0.94 of the limit there), as a schedule's
    neighbours are. Returns ``[(first, second, v_lim, con, j_max)]`` and
    the options.
    """
    from toas_planner.planner.cruise_split import search_part
    from toas_planner.scurve.options import load_options

    options = load_options()
    rng = np.random.default_rng(seed)
    out = []
    draws = 0
    while len(out) < count:
        draws += 1
        assert draws < 40 * count  # (the draws do give pairs: the test can fail)
        con, v_lim, a_acc, a_dec, j_max, length, s0, ends, _ = random_segment_limits(rng, JP,
                                                                                     GRID)
        cut = float(rng.uniform(0.3, 0.7)) * length
        v_cut = float(v_lim(np.array([s0 + cut]))[0]) * float(rng.uniform(0.5, 0.94))
        v0, v1 = (float(e) * f for e, f in zip(ends, rng.uniform(0.0, 0.9, 2)))
        parts = []
        for k, (x0, n, va, vb) in enumerate(((0.0, cut, v0, v_cut),
                                             (cut, length - cut, v_cut, v1))):
            result = search_part(s0 + x0, n, va, vb, a_acc, a_dec, v_lim, con, j_max, options,
                                 [seed, draws, k])
            if result is None:
                break
            parts.append(SegmentPlan(k, s0 + x0, n, va, vb, result.profile,
                                     result.profile_type, a_acc, a_dec))
        if len(parts) == 2 and segment_merge.mergeable(parts[0], parts[1], v_lim):
            out.append((parts[0], parts[1], v_lim, con, j_max))
    return out, options


@pytest.fixture(scope="module")
def merge_cases():
    pairs, options = _pairs(20261216, 40)
    return [(row, segment_merge.merge_segments(row[0], row[1], row[2], row[3], row[4],
                                               options, (7, k)))
            for k, row in enumerate(pairs)], options


def test_a_merge_keeps_the_ends_and_is_faster(merge_cases):
    cases, options = merge_cases
    merged = 0
    for (first, second, _, _, _), merge in cases:
        if merge is None:
            continue
        merged += 1
        assert merge.index == first.index and merge.s_start == first.s_start
        assert merge.length == pytest.approx(first.length + second.length, rel=1e-12)
        assert merge.v_start == first.v_start
        assert merge.v_end_requested == second.v_end_requested
        assert merge.profile.v_start == pytest.approx(first.profile.v_start, rel=1e-9, abs=1e-12)
        assert abs(merge.profile.v_end - second.profile.v_end) \
            <= 1e-12 * max(second.profile.v_end, 1.0)
        assert merge.profile.length == pytest.approx(merge.length, rel=1e-9)
        _, _, a, _ = merge.profile.evaluate(np.array([0.0, merge.profile.duration]))
        assert np.all(np.abs(a) <= 1e-9)  # zero acceleration at both ends
        assert merge.a_acc_max == min(first.a_acc_max, second.a_acc_max)
        total = first.duration + second.duration
        assert merge.duration <= total - segment_merge.MIN_GAIN * max(total, 1.0)
    assert merged >= 8  # the draws do merge (the test can fail)
    assert merged < len(cases)  # and some do not gain


def test_a_merge_keeps_every_limit_on_a_fine_grid(merge_cases):
    cases, options = merge_cases
    for (_, _, v_lim, con, j_max), merge in cases:
        if merge is not None:
            assert_within_limits(merge, v_lim, con, j_max, options)


def test_only_a_boundary_run_through_below_the_limit_is_merged():
    from toas_planner.scurve.tables import InterpolatedSpeedLimit

    flat = InterpolatedSpeedLimit(GRID, np.full(GRID.size, 0.5))
    # Both rise out of the boundary at 0.3 m/s: a dip, never merged.
    dip = _flat_segment(0, 0.0, 0.2, 0.4, 0.3), _flat_segment(1, 0.2, 0.2, 0.3, 0.4)
    assert dip[0].profile.v_peak > 0.303 and dip[1].profile.v_peak > 0.303
    assert not segment_merge.runs_through(*dip)
    assert not segment_merge.mergeable(*dip, flat)
    # Braking through it (the second, capped at its start speed, never rises
    # above it): merged below MERGE_BELOW of the limit there, not above.
    brake = (_flat_segment(0, 0.0, 0.2, 0.45, 0.3),
             _flat_segment(1, 0.2, 0.1, 0.3, 0.1, v_cap=0.3))
    assert brake[1].profile.v_peak <= 0.3 * (1.0 + segment_merge.THROUGH_RELATIVE)
    assert segment_merge.runs_through(*brake)
    assert segment_merge.mergeable(*brake, flat)
    v_b = brake[0].profile.v_end
    for factor, merged in ((1.0 - 1e-6, False), (1.0 + 1e-6, True)):
        limit = v_b / segment_merge.MERGE_BELOW * factor
        near = InterpolatedSpeedLimit(GRID, np.full(GRID.size, limit))
        assert segment_merge.mergeable(*brake, near) is merged


@pytest.mark.integration  # (plans the diamond end to end)
def test_the_scheduler_merges_and_takes_back_what_fails_verification(monkeypatch):
    # The diamond's chain brakes through boundaries TOAS added: TOAS merges
    # there and is faster. Where a merged segment breaks a limit at a 5 ms
    # sample, it goes back to its segments' own versions (split and sloped):
    # the plan is then the plan without merges, bit for bit.
    from toas_planner.benchmarks.path_suite import _trajectory_digest
    from toas_planner.path.library import load_curve
    from toas_planner.planner import toas
    from toas_planner.planner.api import PlanRequest, plan

    def planned():
        return plan(PlanRequest(curve=load_curve("diamond")))

    # (At the default budget of verifications: a merge's violation takes it
    # back to its segments' own versions in one step.)
    merged = planned()
    monkeypatch.setattr(toas.ToasScheduler, "merge_neighbours", False)
    without = planned()
    assert merged.ok and without.ok
    assert merged.trajectory.duration < without.trajectory.duration
    assert merged.diagnostics.segments < without.diagnostics.segments
    new = set(np.round(merged.diagnostics.segment_boundaries_s, 12))
    gone = [x for x in without.diagnostics.segment_boundaries_s if round(float(x), 12) not in new]
    assert gone
    monkeypatch.setattr(toas.ToasScheduler, "merge_neighbours", True)
    real = toas.sampled_schedule
    calls = []
    starts_of_merges = []

    def in_a_merge(schedule):
        ends = [seg.s_start + seg.length for seg in schedule.segments]
        spans = [seg.s_start for seg, end in zip(schedule.segments, ends)
                 if any(seg.s_start < x < end - 1e-12 for x in gone)]
        if not spans:
            return None
        starts_of_merges.append(spans[0])
        return spans[0] + 1e-6

    merge_fails = violating(real, in_a_merge, calls)
    monkeypatch.setattr(toas, "sampled_schedule", merge_fails)
    assert _trajectory_digest(planned()) == _trajectory_digest(without)
    assert len(calls) >= 2 and starts_of_merges  # it went back and verified again
    assert len(calls) <= toas.REFINE_TRIES + 1


def test_renumbered_gives_a_merged_group_the_scans_outer_speeds():
    # _renumbered with groups: a merged group of two segments is one segment
    # between the schedule's speeds at the group's ends; a group kept apart
    # keeps the scan's speed at its inner boundary (scan speeds other than
    # the segments' own start speeds, so the two cannot be mistaken).
    from toas_planner.planner import toas
    from toas_planner.planner.schedule import Schedule

    segs = (_flat_segment(0, 0.0, 0.1, 0.1, 0.2), _flat_segment(1, 0.1, 0.1, 0.2, 0.25),
            _flat_segment(2, 0.2, 0.1, 0.25, 0.3))
    boundary_v = np.array([0.11, 0.22, 0.33, 0.44])
    schedule = Schedule(True, "", segs, boundary_v)
    merge = dataclasses.replace(_flat_segment(0, 0.0, 0.2, 0.1, 0.25), v_end_requested=0.25)
    out = toas._renumbered(schedule, [(merge,), (segs[2],)], [1, 2])
    assert [s.index for s in out.segments] == [0, 1]
    np.testing.assert_array_equal(out.boundary_v, [0.11, 0.33, 0.44])
    apart = toas._renumbered(schedule, [segs[:2], (segs[2],)], [1, 2])
    assert apart.segments == segs
    np.testing.assert_array_equal(apart.boundary_v, boundary_v)
    # A merged group's own split parts get their start speed inside it.
    first, second = (dataclasses.replace(_flat_segment(0, 0.0, 0.12, 0.1, 0.27), index=5),
                     _flat_segment(1, 0.12, 0.08, 0.27, 0.25))
    split = toas._renumbered(schedule, [(first, second), (segs[2],)], [1, 2])
    assert [s.index for s in split.segments] == [0, 1, 2]
    np.testing.assert_array_equal(split.boundary_v, [0.11, 0.27, 0.33, 0.44])


class _Seg:
    """A stand-in segment: where it starts and how long it takes (s)."""

    def __init__(self, name, s_start, duration):
        self.name, self.s_start, self.duration = name, s_start, duration

    def __repr__(self):
        return self.name


def _stand_ins(gains):
    """Segments a-e, a ``stepped`` that slopes each by 0.1 s and splits "c", and a merge.

    ``gains[(k, j)]``: how much faster than its parts the merge of segment
    ``k``'s group with segment ``j`` is (s); pairs not in it are not merged.
    """
    segs = [_Seg(n, float(i), 1.0) for i, n in enumerate("abcde")]

    def stepped(seg):
        steps = [(seg,), (_Seg(seg.name + "'", seg.s_start, seg.duration - 0.1),)]
        if seg.name == "c":
            steps.append((_Seg("c1", seg.s_start, 0.4), _Seg("c2", seg.s_start + 0.5, 0.4)))
        return steps, 1

    def merge(tail, k, j):
        if (k, j) not in gains:
            return None
        return _Seg(tail.name + segs[j].name, tail.s_start, tail.duration + 1.0 - gains[(k, j)])
    return segs, stepped, merge


def test_grouping_grows_a_merge_and_keeps_it_only_where_it_beats_its_segments():
    from toas_planner.planner import toas

    # a+b+c merged (grown over three); d+e merged but not faster than d and e
    # sloped: kept apart.
    segs, stepped, merge = _stand_ins({(0, 1): 0.5, (0, 2): 0.5, (3, 4): 0.05})
    versions, ends, last, floor = toas._grouped(segs, stepped, merge)
    assert ends == [2, 3, 4]
    group = versions[0]
    # as they were, each sloped, their best (c split), then the merge's own
    assert [[p.name for p in v] for v in group] == [
        ["a", "b", "c"], ["a'", "b'", "c'"], ["a'", "b'", "c1", "c2"], ["abc"], ["abc'"]]
    assert last == [1, 1, 1] and floor == [3, 2, 2]
    assert [[p.name for p in v] for v in versions[1]] == [["d"], ["d'"]]
    # Without merges: every segment its own group, its own versions.
    versions, ends, last, floor = toas._grouped(segs, stepped, None)
    assert ends == [0, 1, 2, 3, 4] and last == [1] * 5 and floor == [2, 2, 3, 2, 2]
    # A merge that does not grow: b+c only (a and b not merged).
    segs, stepped, merge = _stand_ins({(1, 2): 0.5})
    versions, ends, _, _ = toas._grouped(segs, stepped, merge)
    assert ends == [0, 2, 3, 4] and versions[1][-1][0].name == "bc'"


def test_a_merges_violation_steps_back_to_its_segments_best_at_once():
    from toas_planner.planner import toas

    starts = [0.0, 3.0, 4.0]
    floor = [3, 2, 2]
    step = [4, 1, 1]  # the merge's last version; the others sloped
    assert toas._step_back(starts, step, 1.5, floor) and step == [2, 1, 1]
    assert toas._step_back(starts, step, 1.5, floor) and step == [1, 1, 1]
    assert toas._step_back(starts, step, 3.5, floor) and step == [1, 0, 1]
    # In an unchanged group: the changes before it go back to as they were.
    assert toas._step_back(starts, step, 3.5, floor) and step == [0, 0, 1]
