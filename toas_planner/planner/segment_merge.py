"""Segment merges: two neighbouring segments searched again as one, where the chain runs through.

Every boundary of TOAS's chain of S-curves is crossed at zero
acceleration. At a boundary where the motion slows down (or speeds up) on
both sides, that is a pause in the middle of one braking (or one speed-up):
on the diamond, the boundary TOAS added at s = 0.7605 m, between a VLC
ripple and the corner at 0.8687 m, was crossed at 0.327 m/s with zero
acceleration, where the jerk-limited optimum passes at 0.399 m/s braking
at 0.68 m/s^2; TOAS's two segments there took 0.027 and 0.038 s longer
than the optimum's.

:func:`merge_segments` searches the two segments again as one, from the
first one's start speed to the second one's end speed (the chain's speeds
on either side stay as they are), and keeps the merge only where it is
shorter by at least :data:`MIN_GAIN`.
It is tried only at a boundary the chain runs through (:func:`runs_through`:
where the speed rises on both sides, a single-peak S-curve over both
segments could not dip there, so a merge cannot follow the chain) and
crosses below :data:`MERGE_BELOW` of the limit (:func:`mergeable`).
Measured on the path suite (seed 20261214), on the schedules before their
plateaus are sloped: merging every pair of neighbours on its own would
gain 3.69 s over 1486 pairs (the pairs overlap); the 1069 pairs run
through gain 3.05 s of it. Of the 995 merge searches the scheduler ran
with boundaries merged below 0.97 of the limit, 38 % found a faster merge
and 537 were slower (by a median of 1.2 %); the figures of
:data:`MERGE_BELOW` are the plans' own.

This is a departure from the paper (one S-curve per segment between VLC
minima, where TOAS's added boundaries are its own departure); ``toas_paper``
does not merge.
"""

import dataclasses
from typing import Optional, Sequence

import numpy as np

from toas_planner import tolerances
from toas_planner.planner.cruise_split import search_part
from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.planner.schedule import SegmentPlan
from toas_planner.scurve.options import AsymmetricOptions
from toas_planner.scurve.tables import InterpolatedSpeedLimit

#: The chain runs through a boundary where one of its two segments peaks no
#: more than this (relative) above the boundary's speed.
THROUGH_RELATIVE = 0.01

#: A merge is kept only when shorter than its segments by at least this (s,
#: relative above 1 s; :data:`~toas_planner.tolerances.REFINED_MIN_GAIN_S`).
MIN_GAIN = tolerances.REFINED_MIN_GAIN_S

#: A boundary is merged only where it is crossed below this fraction of the
#: limit there. Measured on the path suite (seed 20261214, ``plan()`` per
#: path; CPU alternated against main in two workers, medians of 2): no bound
#: (below 1.5): 44 of 66 plans faster, none slower, median toas/optimal
#: 1.0316 -> 1.0291; 0.97: 42 faster, median 1.0291, CPU median per-path
#: ratio 1.094 and p99 0.730 -> 0.921 s (long_01 0.687 -> 0.936 s: 91 merge
#: searches, 20 at 0.95); 0.95: 40 faster, median 1.0305, CPU 1.060 and p99
#: 0.705 -> 0.736 s; 0.9: 14 faster, median 1.0314.
MERGE_BELOW = 0.95


def runs_through(first: SegmentPlan, second: SegmentPlan) -> bool:
    """Return whether the chain's speed does not rise on both sides of the boundary between.

    ``first`` ends where ``second`` starts. True where either one's peak
    is at most :data:`THROUGH_RELATIVE` above the boundary's speed (the
    first's end speed): the motion brakes into the boundary and on out
    of it, or speeds up into it and on, or cruises through, or peaks there
    (speeds up into it and brakes out of it).
    """
    v_b = float(first.profile.v_end)
    top = v_b * (1.0 + THROUGH_RELATIVE)
    return float(first.profile.v_peak) <= top or float(second.profile.v_peak) <= top


def mergeable(first: SegmentPlan, second: SegmentPlan,
              v_lim_fn: InterpolatedSpeedLimit) -> bool:
    """Return whether the boundary between ``first`` and ``second`` is worth a merge's search.

    Where the chain :func:`runs_through` it, below :data:`MERGE_BELOW` of
    the limit there.
    """
    if not runs_through(first, second):
        return False
    v_lim = float(np.asarray(v_lim_fn(np.array([second.s_start])), dtype=float)[0])
    return float(first.profile.v_end) < MERGE_BELOW * v_lim


def merge_segments(first: SegmentPlan, second: SegmentPlan,
                   v_lim_fn: InterpolatedSpeedLimit,
                   constraint: Optional[JointRateConstraint], j_max: float,
                   options: AsymmetricOptions, rng_seed: Sequence[int]
                   ) -> Optional[SegmentPlan]:
    """Return ``first`` and ``second`` searched again as one segment, or None.

    Parameters
    ----------
    first, second : SegmentPlan
        Neighbouring planned segments of a feasible schedule (``second``
        starts where ``first`` ends; ``first`` may itself be a merge).
    v_lim_fn, constraint, j_max, options
        As :func:`~toas_planner.planner.cruise_split.split_cruise`.
    rng_seed : sequence of int
        The search's seed.

    Returns
    -------
    SegmentPlan or None
        One segment over both (``first``'s index, start and chained start
        speed, ``second``'s requested end speed, the lower of their
        acceleration bounds), from ``first``'s profile's start speed to
        ``second``'s end speed, shorter than the two together by at least
        :data:`MIN_GAIN`; None where the
        search finds none such.
    """
    length = float(second.s_start + second.length - first.s_start)
    if not length > 0.0:
        return None
    # From the profile's own start speed (the chained one may be 1e-9 above
    # it, where the search brought it to what the segment can brake from).
    v0 = max(0.0, float(first.profile.v_start))
    v1 = max(0.0, float(second.profile.v_end))
    a_acc = min(first.a_acc_max, second.a_acc_max)
    a_dec = min(first.a_dec_max, second.a_dec_max)
    result = search_part(first.s_start, length, v0, v1, a_acc, a_dec, v_lim_fn, constraint,
                         j_max, options, rng_seed)
    if result is None or result.profile is None:
        return None
    duration = first.duration + second.duration
    if not result.profile.duration < tolerances.refined_below(duration):
        return None
    return dataclasses.replace(first, length=length, v_end_requested=second.v_end_requested,
                               profile=result.profile, profile_type=result.profile_type,
                               a_acc_max=a_acc, a_dec_max=a_dec)
