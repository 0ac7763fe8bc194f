"""Chain per-segment S-curves along a segmented path (Algorithm 2's loop).

Boundary speeds are first made consistent by the look-ahead scans
(:func:`toas_planner.planner.boundary_scan.scan_boundary_speeds`); then the segments
are planned in order, each starting at the speed the previous one *actually*
reached (a relaxed Type 2.1/2.2 segment may end below its requested end
speed; with ``exact_handover=False``, TOAS, a segment that reached its
request up to rounding hands over the requested speed, see
:func:`handover_speed`). The segment planner itself is a parameter, so TOAS (WOA under the
VLC), TSS (symmetric, end-effector limits) and BLA share this chaining.
A segment planner failure is returned as an unsuccessful :class:`Schedule`
naming the segment and its arc length, never raised.
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional

import numpy as np

from toas_planner.planner.boundary_scan import scan_boundary_speeds
from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.profile_type import ProfileType

if TYPE_CHECKING:  # scheduler imports this module (through repair)
    from toas_planner.planner.scheduler import SegmentPlanner

#: Relative slack when comparing a chained start speed with a boundary speed.
_SPEED_SLACK = 1e-9


#: A profile that ends within this of its requested end speed (relative:
#: rounding; measured on the path suite's TOAS plans at most 9e-14) hands
#: over the requested speed itself (:func:`handover_speed`).
HANDOVER_RELATIVE = 1e-12


def handover_speed(profile: SCurveProfile, v_end: float, exact: bool = True) -> float:
    """Return the speed (m/s) a segment hands to the next: its profile's end speed.

    With ``exact=False``, where that is ``v_end`` (m/s, the end speed the
    segment was asked for) up to :data:`HANDOVER_RELATIVE`, ``v_end``
    itself: the next segment's request then does not depend on the last
    bits of this one's profile. (The segment searches are memoised on their
    exact inputs; with the profile's bits handed on, a segment replanned
    after a repair, in a back-off or in a raise gave its successor a start
    speed with other last bits, and the successor was searched again: of
    the 3687 TOAS segment searches over the path suite, 493 were of a
    segment already searched with a start speed within 1e-9 of it, 6 with
    this handover.) A relaxed segment that ended below its request hands
    over its own end speed either way.
    """
    v = float(profile.v_end)
    if not exact and abs(v - v_end) <= HANDOVER_RELATIVE * v_end:
        return float(v_end)
    return v


@dataclass(frozen=True)
class SegmentPlan:
    """One planned segment.

    Attributes
    ----------
    index : int
    s_start : float
        Arc length of the segment start (m).
    length : float
        Segment length (m).
    v_start : float
        Speed at the start, as chained (m/s).
    v_end_requested : float
        End speed the scans asked for (m/s).
    profile : SCurveProfile
        Its speed profile (a segment is only kept once it is planned).
    profile_type : ProfileType or None
    a_acc_max, a_dec_max : float
        Acceleration bounds it was planned with (m/s^2).
    """

    index: int
    s_start: float
    length: float
    v_start: float
    v_end_requested: float
    profile: SCurveProfile
    profile_type: Optional[ProfileType]
    a_acc_max: float
    a_dec_max: float

    @property
    def v_end(self) -> float:
        """Speed actually reached at the end (m/s)."""
        return float(self.profile.v_end)

    @property
    def duration(self) -> float:
        """Segment duration (s)."""
        return float(self.profile.duration)


@dataclass(frozen=True)
class Schedule:
    """Result of :func:`chain_segments`.

    Attributes
    ----------
    ok : bool
    message : str
        Empty on success; else which segment, where, and why.
    segments : tuple of SegmentPlan
        The planned segments (all of them on success).
    boundary_v : numpy.ndarray
        (M+1,) boundary speeds after the look-ahead scans (m/s).
    failed_segment : int or None
    failed_s : float or None
        Arc length of the failing segment's start (m).
    """

    ok: bool
    message: str
    segments: tuple[SegmentPlan, ...]
    boundary_v: np.ndarray
    failed_segment: Optional[int] = None
    failed_s: Optional[float] = None

    @property
    def duration(self) -> float:
        """Sum of the segment durations (s)."""
        return float(sum(seg.duration for seg in self.segments))

    @property
    def profiles(self) -> list[SCurveProfile]:
        """The segment profiles, in order."""
        return [seg.profile for seg in self.segments]

    @property
    def s_start(self) -> np.ndarray:
        """(M,) arc length of each segment start (m)."""
        return np.array([seg.s_start for seg in self.segments])


def chain_segments(boundaries_s: np.ndarray, v_request: np.ndarray,
                   plan_segment: "SegmentPlanner", a_acc: "float | np.ndarray",
                   a_dec: "float | np.ndarray", j_max: float,
                   exact_handover: bool = True) -> Schedule:
    """Plan all segments in order, chaining the reached speeds.

    Parameters
    ----------
    boundaries_s : numpy.ndarray
        (M+1,) segment boundaries (m).
    v_request : numpy.ndarray
        (M+1,) upper bounds of the boundary speeds (m/s); first and last are
        the path's start and end speed, which must not be lowered.
    plan_segment : callable
        ``plan_segment(i, length, v_start, v_end, a_acc_i, a_dec_i) ->
        SCurveResult``.
    a_acc, a_dec : float or numpy.ndarray
        (M,) acceleration / deceleration bounds per segment (m/s^2), or one
        for all.
    j_max : float
        Jerk bound (m/s^3).
    exact_handover : bool, optional
        False: a segment that reached its requested end speed up to
        rounding hands over the requested speed (:func:`handover_speed`).

    Returns
    -------
    Schedule
    """
    boundaries_s = np.asarray(boundaries_s, dtype=float)
    lengths = np.diff(boundaries_s)
    m = lengths.size
    a_acc = np.broadcast_to(np.asarray(a_acc, dtype=float), (m,))
    a_dec = np.broadcast_to(np.asarray(a_dec, dtype=float), (m,))
    scan = scan_boundary_speeds(v_request, lengths, a_acc, a_dec, j_max)
    v_b = scan.v
    if scan.start_lowered:
        return Schedule(False, (f"start speed {v_request[0]:.6g} m/s cannot be braked to "
                                f"{v_b[1]:.6g} m/s within the first segment "
                                f"(s = {boundaries_s[0]:.4f} .. {boundaries_s[1]:.4f} m)"),
                        (), v_b, 0, float(boundaries_s[0]))
    if scan.end_lowered:
        return Schedule(False, (f"end speed {v_request[-1]:.6g} m/s cannot be reached: at most "
                                f"{v_b[-1]:.6g} m/s at s = {boundaries_s[-1]:.4f} m"),
                        (), v_b, m - 1, float(boundaries_s[-2]))
    segments: list[SegmentPlan] = []
    v_start = float(v_b[0])
    for i in range(m):
        # A relaxed previous segment may have ended slower; never faster.
        v_start = min(v_start, float(v_b[i]) * (1.0 + _SPEED_SLACK))
        v_end = float(v_b[i + 1])
        result = plan_segment(i, float(lengths[i]), v_start, v_end, float(a_acc[i]),
                              float(a_dec[i]))
        if not result.ok:
            return Schedule(False, (f"segment {i} (s = {boundaries_s[i]:.4f} .. "
                                    f"{boundaries_s[i + 1]:.4f} m, v {v_start:.6g} -> "
                                    f"{v_end:.6g} m/s): {result.message or result.status}"),
                            tuple(segments), v_b, i, float(boundaries_s[i]))
        profile = result.profile
        assert profile is not None  # SegmentResult: an ok result has its profile
        segments.append(SegmentPlan(i, float(boundaries_s[i]), float(lengths[i]), v_start,
                                    v_end, profile, result.profile_type,
                                    float(a_acc[i]), float(a_dec[i])))
        v_start = handover_speed(profile, v_end, exact_handover)
    if m and abs(segments[-1].v_end - v_request[-1]) > 1e-6 * v_request[-1] + 1e-9:
        return Schedule(False, (f"last segment ends at {segments[-1].v_end:.6g} m/s, not at the "
                                f"requested end speed {v_request[-1]:.6g} m/s"),
                        tuple(segments), v_b, m - 1, float(boundaries_s[-2]))
    return Schedule(True, "", tuple(segments), v_b)
