"""Raise boundary speeds that a schedule left below their request, where that is faster.

The repair loop only ever lowers: a segment that could not be planned
gets one of its boundary speeds backed off (by a coarse search, see
:func:`toas_planner.planner.repair._search_backoff`), and a violation next to
a boundary caps that boundary's speed. Once the whole chain is feasible,
several of those boundaries sit far below their requested speed (0.98 of
the limit there for TOAS). Measured on the path suite against the jerk-limited
optimum: on the worst paths (random_14, random_16, random_10) half or more
of TOAS's time over the optimum was in the segments next to a boundary
TOAS crossed 10 % or more slower than the optimum (random_14: one
29 mm segment left at 0.086 m/s where the optimum passes at 0.175 m/s, and
planned alone its end is feasible up to 0.15 m/s).

:func:`raise_boundary_speeds` walks the interior boundaries of a feasible
schedule left to right (up to :data:`RAISE_PASSES` times, as a raise can
make room for its neighbour's); at each one below its request it replans
the two segments on either side with the boundary raised, keeping the
left one's start and the right one's end speed, and keeps the raise when
both plan and their time falls. The speed is bisected from the middle of
[present speed, the highest the neighbours can reach or brake from, at
most the request] (:data:`RAISE_PROBES` searches at most; where the
middle fails, nothing is raised: the lower half is worth less than half
the raise, and every probe costs a search or two). The
segment planner is the schedule's own (memoised, seeded per segment), so
the result is deterministic. The caller verifies the raised schedule at
the 5 ms samples and keeps the original if it breaks a limit or is
longer at the samples (a tie keeps the raised one, continuously shorter).

A boundary can also be too fast. The requests sit at 0.98 of the limit
at the boundary itself; where the limit is lower in the half of a
neighbouring segment next to the boundary (it rises slowly into it, or
falls out of it), a single S-curve must creep under that stretch to reach
or leave the boundary speed at zero acceleration (measured on the path
suite: near_cusp_02's first 46 mm took 0.80 s, its acceleration block a
0.74 s ramp of jerk, where the optimum takes about 0.35 s). So where a
boundary is not raised, and one of its two segments is slow (it takes at
least :data:`LOWER_SLOWER` times its length over its peak speed), the
pair is replanned through the lower of those half segments' scaled
least limits (:func:`lowering_speeds`; once per pass, where the raise did
not change the boundary), and the lower speed kept where the pair is
faster. A segment that starts or ends at rest takes about twice its
length over its peak, so the boundaries next to one are always tried.
Where the schedule with its lowerings fails verification, the caller
verifies the raises alone. This is a departure from the paper, as the
raise is.
"""

from typing import TYPE_CHECKING

import numpy as np

from toas_planner.planner.boundary_scan import max_reachable_speed
from toas_planner.planner.schedule import Schedule, SegmentPlan, handover_speed
from toas_planner.planner.segment_queries import planned_below_of
from toas_planner.planner.segmentation import bisectable, closed_window

if TYPE_CHECKING:  # scheduler imports repair, which imports this module
    from toas_planner.planner.scheduler import SegmentPlanner

#: A boundary is raised only when its speed is below this fraction of the
#: highest it may have (its request, and what its neighbours can reach).
#: Measured on the path suite (main ca2a3ee, 699 raise attempts at 0.98):
#: the 436 boundaries between 0.9 and 0.98 of it took 3.36 s of the raise's
#: 6.47 s CPU, 66 of them were raised, and they shortened their pairs of
#: segments by 0.46 s in all (the other 263 by 11.0 s).
RAISE_BELOW = 0.9

#: A boundary is tried lower only where one of its two segments takes at
#: least this many times its length over its peak speed. Measured on the
#: path suite (seed 20261214): with a lowering tried at every boundary not
#: raised, 113 of 2628 pairs were faster; at 1.3, 258 pairs are tried and
#: 35 faster, with 95 % of the time the 113 gained. Per plan: at 1.1, 18 of
#: 66 TOAS plans faster and 2 slower, median toas/optimal 1.0269, CPU +5.1 %
#: (median per-path ratio, alternated against main); at 1.3, 14 faster and
#: 1 slower, 1.0274, +3.4 %.
LOWER_SLOWER = 1.3

#: Speeds tried per boundary and pass at most (bisection steps).
RAISE_PROBES = 3

#: Passes over the boundaries at most (a raise can make room for its neighbours').
RAISE_PASSES = 3

#: Smallest time gain (s) of a pair of segments that counts as faster.
_MIN_GAIN_S = 1e-6

#: Slack of a replanned segment's bound (:func:`_replan_pair`), relative to
#: the pair's duration above 1 s and in s below: far above the rounding of a
#: sum of two durations.
_BOUND_SLACK = 1e-12

#: Relative tolerance on a replanned segment reaching the unchanged speed at its far end.
_END_MATCH = 1e-9


def raise_boundary_speeds(schedule: Schedule, request: np.ndarray,
                          plan_segment: "SegmentPlanner", j_max: float,
                          exact_handover: bool = True,
                          lower: "np.ndarray | None" = None) -> Schedule:
    """Return ``schedule`` with interior boundary speeds raised towards ``request``.

    Parameters
    ----------
    schedule : Schedule
        A successful schedule (every segment planned).
    request : numpy.ndarray
        (M+1,) the highest speed each boundary may have (m/s): the
        requests before any back-off, under the repaired limit and the
        repairs' boundary caps.
    plan_segment : callable
        The planner the schedule was built with, as for
        :func:`~toas_planner.planner.schedule.chain_segments`.
    j_max : float
        Jerk bound (m/s^3).
    exact_handover : bool, optional
        False: a replanned left segment that reaches the raised speed up to
        rounding hands that speed to the right one
        (:func:`~toas_planner.planner.schedule.handover_speed`).
    lower : numpy.ndarray, optional
        (2, M+1) :func:`lowering_speeds` of the schedule's boundaries
        (m/s): where given, a boundary not raised may be lowered (see the
        module docstring). None: boundaries are only raised.

    Returns
    -------
    Schedule
        The same object when nothing changed; else a new schedule whose
        segments chain (each starts at the speed the previous one reached)
        and whose duration is smaller. Its samples are not verified here.

    Raises
    ------
    ValueError
        If ``lower`` is not (2, M+1).
    """
    if lower is not None:
        lower = np.asarray(lower, dtype=float)
    if lower is not None and lower.shape != (2, len(schedule.boundary_v)):
        raise ValueError(f"lower must be (2, {len(schedule.boundary_v)}) (one column per "
                         f"boundary), got shape {lower.shape}")
    if not schedule.ok or len(schedule.segments) < 2:
        return schedule
    segs = list(schedule.segments)
    changed = False
    # max_reachable_speed by (v0, distance, a_max) (a pure function of them at
    # this j_max): the passes after the first ask mostly the same segments.
    reach: dict[tuple[float, float, float], float] = {}
    for _ in range(RAISE_PASSES):
        raised = _raise_pass(segs, request, plan_segment, j_max, exact_handover, reach, lower)
        changed = changed or raised
        if not raised:
            break
    if not changed:
        return schedule
    boundary_v = np.array([seg.v_start for seg in segs] + [segs[-1].v_end])
    return Schedule(True, "", tuple(segs), boundary_v)


def _raise_pass(segs: list[SegmentPlan], request: np.ndarray, plan_segment: "SegmentPlanner",
                j_max: float, exact_handover: bool = True,
                reach: "dict[tuple[float, float, float], float] | None" = None,
                lower: "np.ndarray | None" = None) -> bool:
    """Raise the boundaries of ``segs`` once, left to right, in place; True if any changed.

    ``reach``: :func:`max_reachable_speed` at ``j_max`` by ``(v0, distance,
    a_max)`` as floats, filled in (the pass's own without it). ``lower``:
    as for :func:`raise_boundary_speeds`; a boundary not raised is then
    tried lower (:func:`_lowered_pair`).
    """
    reach = {} if reach is None else reach

    def reachable(v0: float, distance: float, a_max: float) -> float:
        key = (float(v0), float(distance), float(a_max))
        v = reach.get(key)
        if v is None:
            v = reach[key] = max_reachable_speed(*key, j_max)
        return v

    changed = False
    for k in range(1, len(segs)):
        left, right = segs[k - 1], segs[k]
        v_now = right.v_start
        v_far = right.v_end
        top = min(float(request[k]), reachable(left.v_start, left.length, left.a_acc_max),
                  reachable(max(v_far, 0.0), right.length, right.a_dec_max))
        if not v_now < RAISE_BELOW * top or not top > 0.0:
            pair = None if lower is None else _lowered_pair(left, right, lower[:, k],
                                                            plan_segment, exact_handover)
            if pair is not None:
                segs[k - 1], segs[k] = pair
                changed = True
            continue
        # Bisection from the middle of [v_now, top]; where the middle fails
        # the lower half, worth less than half the raise, is not searched.
        # A raise probe costs about the same failed or not (12.2 against
        # 12.3 ms CPU on average, the suite subset): what the raise costs is
        # the number of probes. (Trying the top first, then bisecting down,
        # gained 0.001-0.007 of the optimum on four paths for 2-7 times the
        # CPU of the raise.)
        best = None
        lo, hi = v_now, top
        for _ in range(RAISE_PROBES):
            trial = 0.5 * (lo + hi)
            pair = _replan_pair(left, right, trial, v_far, plan_segment, exact_handover)
            # A real gain, not rounding (a relaxed replan may come back the same).
            if pair is not None and pair[0].duration + pair[1].duration < (
                    left.duration + right.duration - _MIN_GAIN_S):
                best, lo = pair, trial
            elif best is None:
                break
            else:
                hi = trial
        if best is None and lower is not None:
            best = _lowered_pair(left, right, lower[:, k], plan_segment, exact_handover)
        if best is not None:
            segs[k - 1], segs[k] = best
            changed = True
    return changed


def lowering_speeds(boundaries_s: np.ndarray, s: np.ndarray, v_lim: np.ndarray,
                    scale: float) -> np.ndarray:
    """Return (2, M+1) the speeds a boundary may be lowered to (m/s; inf: none).

    Row 0: ``scale`` times the least limit over the half of the segment
    before each boundary next to it, row 1 over the half of the segment
    after it (the limit's samples in the closed half, inf where there are
    none, and at the path's ends).

    Parameters
    ----------
    boundaries_s : numpy.ndarray
        (M+1,) increasing segment boundaries (m).
    s, v_lim : numpy.ndarray
        (N,) the speed limit the schedule was planned under, on its arc
        lengths (m, m/s).
    scale : float
        The boundary requests' fraction of the limit (TOAS: 0.98).
    """
    b = np.asarray(boundaries_s, dtype=float)
    s = np.asarray(s, dtype=float)
    v_lim = np.asarray(v_lim, dtype=float)
    ordered = bisectable(s)
    out = np.full((2, b.size), np.inf)
    for k in range(1, b.size - 1):
        for row, (lo, hi) in enumerate(((0.5 * (b[k - 1] + b[k]), b[k]),
                                        (b[k], 0.5 * (b[k] + b[k + 1])))):
            inside = closed_window(s, lo, hi, ordered)
            if inside.size:
                out[row, k] = scale * float(np.min(v_lim[inside]))
    return out


def _slow(seg: SegmentPlan) -> bool:
    """Whether ``seg`` takes at least :data:`LOWER_SLOWER` times its length over its peak."""
    v_peak = float(seg.profile.v_peak)
    return v_peak > 0.0 and seg.duration * v_peak >= LOWER_SLOWER * seg.length


def _lowered_pair(left: SegmentPlan, right: SegmentPlan, lower: np.ndarray,
                  plan_segment: "SegmentPlanner",
                  exact_handover: bool = True) -> "tuple[SegmentPlan, SegmentPlan] | None":
    """Return the pair replanned through a lower boundary speed where that is faster, or None.

    ``lower`` (2,): the boundary's :func:`lowering_speeds`. A half
    segment's speed counts where its segment runs into the boundary from
    below (the left one) or out of it downwards (the right one), and is
    below the boundary's speed; the lower of the two is tried, once, and
    only where either segment is slow (:func:`_slow`).
    """
    v_now = float(right.v_start)
    v_far = float(right.v_end)
    halves = ((lower[0], left.v_start < v_now), (lower[1], v_far < v_now))
    tries = [float(v) for v, counts in halves if counts and v < v_now]
    if not tries or not (_slow(left) or _slow(right)):
        return None
    pair = _replan_pair(left, right, min(tries), v_far, plan_segment, exact_handover)
    if pair is None or not pair[0].duration + pair[1].duration < (
            left.duration + right.duration - _MIN_GAIN_S):
        return None
    return pair


def _replan_pair(left: SegmentPlan, right: SegmentPlan, v_mid: float, v_far: float,
                 plan_segment: "SegmentPlanner",
                 exact_handover: bool = True) -> "tuple[SegmentPlan, SegmentPlan] | None":
    """Return the two segments replanned through ``v_mid`` (m/s), or None if either fails.

    ``left`` keeps its start speed and ``right`` must still end at ``v_far``,
    as it did before (so the rest of the chain is unchanged). Each is
    planned only where it can still make the pair faster than
    :data:`_MIN_GAIN_S` below the pair's present duration (by
    :func:`~toas_planner.planner.segment_queries.planned_below_of`, whose
    search may stop early where its candidates are all too long); None
    also where one cannot.
    """
    plan_below = planned_below_of(plan_segment)
    # (The callers' own test: the new pair's sum below this. Each search's
    # bound is a hair above what the test leaves it, so the rounding of the
    # sum cannot pass a pair the bound stopped.)
    within = left.duration + right.duration - _MIN_GAIN_S
    slack = _BOUND_SLACK * max(within, 1.0)
    # (A result plan_below returns succeeded with its profile: the None tests
    # only narrow the types.)
    a = plan_below(left.index, left.length, left.v_start, v_mid, left.a_acc_max,
                   left.a_dec_max, within + slack)
    if a is None or a.profile is None:
        return None
    v_join = max(min(handover_speed(a.profile, v_mid, exact_handover), v_mid), 0.0)
    # The far end is asked for at the speed the chain reached there (a relaxed
    # Type 2.x segment ends below its request, and from a higher start it
    # would end elsewhere), and must come out at it.
    b = plan_below(right.index, right.length, v_join, max(v_far, 0.0), right.a_acc_max,
                   right.a_dec_max, within - float(a.profile.duration) + slack)
    if b is None or b.profile is None or abs(float(b.profile.v_end) - v_far) > (
            _END_MATCH * max(abs(v_far), 1e-12) + 1e-12):
        return None
    return (SegmentPlan(left.index, left.s_start, left.length, left.v_start, v_mid, a.profile,
                        a.profile_type, left.a_acc_max, left.a_dec_max),
            SegmentPlan(right.index, right.s_start, right.length, v_join, v_far, b.profile,
                        b.profile_type, right.a_acc_max, right.a_dec_max))
