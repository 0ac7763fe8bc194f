"""Cruise splits: a segment's cruise split where its limit is least, both parts searched again.

A segment's S-curve cruises at one speed, and that speed is held down by
the least the limit allows anywhere along the cruise. Where the limit
rises away from that point, the cruise leaves time behind: on the
diamond's 0.35 m segment between its second and third VLC minima the
cruise holds 0.303 m/s under a limit that dips to 0.306 m/s at s = 0.340 m
and is 0.321 and 0.361 m/s at the cruise's two ends.

A point of the cruise moves at the cruise speed with zero acceleration,
which is what a segment boundary of TOAS's chain asks. So the segment can
be split there without changing its motion, and each part searched again
as a segment of its own, from and to the same speeds: each part's peak is
then held down only by its own stretch of the limit. :func:`split_cruise`
does this at the cruise's point of least limit, and keeps the two parts
only where together they are shorter than the segment by at least
:data:`MIN_GAIN`. Each part is the faster of its search's profile and the
segment's own motion over it (:func:`cruise_piece`), so a part whose search
finds no profile, or a slower one, does not stop the other part's gain:
because a part starts or ends at the cruise speed, its search may leave only
a narrow band of block levels that pass, which the seed grids can miss
(measured on the path suite, seed 20261214: 90 of the 254 splits searched
had one part without a profile; in 39 the other part was faster). Where
the limit along the cruise leaves less than :data:`GAIN_BOUND_S` to gain
(the time at the cruise speed less the time at the limit itself, an upper
bound), no search is run.

This is a departure from the paper (one S-curve per segment between VLC
minima); ``toas_paper`` does not split.
"""

import dataclasses
from typing import Optional, Sequence

import numpy as np

from toas_planner import tolerances
from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.planner.schedule import SegmentPlan
from toas_planner.scurve import SegmentLimits, plan_asymmetric
from toas_planner.scurve.options import AsymmetricOptions
from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.result import SCurveResult
from toas_planner.scurve.tables import InterpolatedSpeedLimit

#: Points along a cruise where the limit is read (its least and the gain bound).
CRUISE_POINTS = 65

#: Points along a part where the limit is read for its speed cap (as the
#: segment searches read theirs).
PART_POINTS = 1025

#: A cruise is split only where the limit along it leaves at least this to
#: gain (s). Measured on the path suite (seed 20261214, 66 plans): no bound:
#: 2158 part searches, 2.44 s gained; 2 ms: 592, 2.36 s; 5 ms: 292, 2.33 s.
GAIN_BOUND_S = 5e-3

#: A part must end within this of its end speed (relative above 1 m/s; the
#: chain's handover takes 1e-12 as rounding).
END_RELATIVE = tolerances.REFINED_END_RELATIVE

#: The parts are kept only when shorter than the segment by at least this (s,
#: relative above 1 s): a split that gains only rounding would change the
#: trajectory's bits for nothing.
MIN_GAIN = tolerances.REFINED_MIN_GAIN_S


def cruise_gain_bound(x_m: np.ndarray, v_lim: np.ndarray, v_cruise: float) -> float:
    """Return the most a cruise at ``v_cruise`` could gain under ``v_lim`` (s).

    ``integral (1 / v_cruise - 1 / max(v_cruise, v_lim(x))) dx`` over the
    samples ``x_m`` (K,) (m, increasing) and ``v_lim`` (K,) (m/s), by the
    trapezoid rule: the time at the cruise speed less the time at the limit
    wherever that is faster, which no motion under the limit beats.
    """
    x = np.asarray(x_m, dtype=float)
    gap = 1.0 / v_cruise - 1.0 / np.maximum(v_cruise, np.asarray(v_lim, dtype=float))
    return float(np.sum(np.diff(x) * 0.5 * (gap[1:] + gap[:-1])))


def split_cruise(seg: SegmentPlan, v_lim_fn: InterpolatedSpeedLimit,
                 constraint: Optional[JointRateConstraint], j_max: float,
                 options: AsymmetricOptions, rng_seed: Sequence[int]
                 ) -> tuple[SegmentPlan, ...]:
    """Return ``seg`` split at its cruise's point of least limit, or ``(seg,)``.

    Parameters
    ----------
    seg : SegmentPlan
        A planned segment of a feasible schedule.
    v_lim_fn : InterpolatedSpeedLimit
        The schedule's speed limit (m/s) over the path's arc length (m).
    constraint : JointRateConstraint or None
        The joint-rate constraint the segments were searched under.
    j_max : float
        Path jerk limit (m/s^3).
    options : AsymmetricOptions
        The segment searches' options.
    rng_seed : sequence of int
        The parts' searches use ``rng_seed + [part]``.

    Returns
    -------
    tuple of SegmentPlan
        Two parts (the first from ``seg``'s start speed to its cruise speed,
        the second from there to its end speed; zero acceleration at the
        split), each the faster of its search's profile and ``seg``'s own
        motion over it (:func:`cruise_piece`), shorter together by at least
        :data:`MIN_GAIN`; else ``(seg,)``.
    """
    profile = seg.profile
    if not (profile.durations[3] > 0.0 and profile.v_peak > 0.0):
        return (seg,)
    knots = profile.boundary_positions
    x = np.linspace(float(knots[3]), float(knots[4]), CRUISE_POINTS)
    v_here = np.asarray(v_lim_fn(seg.s_start + x), dtype=float)
    v_cruise = float(profile.v_peak)
    if cruise_gain_bound(x, v_here, v_cruise) < GAIN_BOUND_S:
        return (seg,)
    x_split = float(x[int(np.argmin(v_here))])
    # (Both parts of some length: the least point may be the cruise's end,
    # within rounding of the segment's.)
    margin = END_RELATIVE * max(seg.length, 1.0)
    if not (margin < x_split < seg.length - margin):
        return (seg,)
    # From the profile's own start speed (the chained one may be 1e-9 above
    # it, where the search brought it to what the segment can brake from).
    ends = ((0.0, x_split, max(0.0, float(profile.v_start)), v_cruise),
            (x_split, seg.length - x_split, v_cruise, max(0.0, float(profile.v_end))))
    below = tolerances.refined_below(float(profile.duration))
    parts: list[SegmentPlan] = []
    for part, (offset, length, v0, v1) in enumerate(ends):
        s0 = seg.s_start + offset
        result = search_part(s0, length, v0, v1, seg.a_acc_max, seg.a_dec_max, v_lim_fn,
                             constraint, j_max, options, [int(k) for k in rng_seed] + [part])
        # The faster of the search's profile and the segment's own motion over
        # the part (see the module docstring). (Two pieces of the segment's own
        # motion are no shorter than the segment: the test below returns it whole.)
        own = cruise_piece(profile, x_split, part)
        found = None if result is None else result.profile
        if found is not None and (own is None or found.duration < own.duration):
            assert result is not None  # (found is its profile)
            profile_part, type_part = found, result.profile_type
        elif own is not None:
            profile_part, type_part = own, None  # (a piece of a profile: not classified)
        else:
            return (seg,)
        # (The first part starts where the chain handed the segment over.)
        parts.append(dataclasses.replace(seg, s_start=s0, length=length,
                                         v_start=seg.v_start if part == 0 else v0,
                                         v_end_requested=v1, profile=profile_part,
                                         profile_type=type_part))
        # (Where the first part alone is not shorter, the second need not be searched.)
        if not sum(p.duration for p in parts) < below:
            return (seg,)
    return tuple(parts)


def cruise_piece(profile: SCurveProfile, x_split: float, part: int) -> Optional[SCurveProfile]:
    """Return ``profile``'s motion before (``part`` 0) or after (1) ``x_split``, or None.

    Parameters
    ----------
    profile : SCurveProfile
        A profile with a cruise (phase 4 of positive duration).
    x_split : float
        Distance from the profile's start (m), in its cruise.
    part : int
        0: the acceleration block and the cruise up to ``x_split``; 1: the
        cruise from there and the deceleration block.

    Returns
    -------
    SCurveProfile or None
        The piece as a profile of its own (the other block's phases of zero
        duration, their jerks kept); None where part 0 does not end at the
        cruise speed and ``x_split``, or part 1 at the profile's end speed and
        ``profile.length - x_split``, to :data:`END_RELATIVE`.
    """
    knots = profile.boundary_positions
    v_peak = float(profile.v_peak)
    durations = np.array(profile.durations, dtype=float)
    jerks = np.array(profile.jerks, dtype=float)
    if part == 0:
        durations[3] = max(0.0, (x_split - float(knots[3])) / v_peak)
        durations[4:] = 0.0
        piece = SCurveProfile(durations, jerks, float(profile.v_start))
        v_want, x_want = v_peak, x_split
    else:
        durations[3] = max(0.0, (float(knots[4]) - x_split) / v_peak)
        durations[:3] = 0.0
        piece = SCurveProfile(durations, jerks, v_peak)
        v_want, x_want = float(profile.v_end), float(profile.length) - x_split
    if (abs(piece.v_end - v_want) > END_RELATIVE * max(v_want, 1.0)
            or abs(piece.length - x_want) > END_RELATIVE * max(x_want, 1.0)):
        return None
    return piece


def search_part(s0: float, length: float, v0: float, v1: float, a_acc: float, a_dec: float,
                v_lim_fn: InterpolatedSpeedLimit, constraint: Optional[JointRateConstraint],
                j_max: float, options: AsymmetricOptions, rng_seed: Sequence[int]
                ) -> Optional[SCurveResult]:
    """Search one stretch of a schedule again as a segment of its own; None: no profile.

    Parameters
    ----------
    s0, length : float
        Where the stretch starts and how long it is (m).
    v0, v1 : float
        Its start and end speed (m/s).
    a_acc, a_dec : float
        Its acceleration bounds (m/s^2).
    v_lim_fn, constraint, j_max, options
        As :func:`split_cruise`.
    rng_seed : sequence of int
        The search's seed.

    Returns
    -------
    SCurveResult or None
        The search's result where it found a profile that ends at ``v1``
        within :data:`END_RELATIVE` (a step in the speed would pass the
        verifier's analytic check unseen); else None.
    """
    v_part = np.asarray(v_lim_fn(s0 + np.linspace(0.0, length, PART_POINTS)), dtype=float)
    limits = SegmentLimits(max(float(np.max(v_part)), v0, v1), a_acc, a_dec, j_max,
                           v_lim_fn.shifted(s0),
                           None if constraint is None else constraint.shifted(s0))
    result = plan_asymmetric(length, v0, v1, limits, options, rng_seed=list(rng_seed))
    if not result.ok or result.profile is None:
        return None
    if abs(result.profile.v_end - v1) > END_RELATIVE * max(v1, 1.0):
        return None
    return result
