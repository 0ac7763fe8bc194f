"""Look-ahead scans on segment-boundary speeds, and the BLA baseline.

A jerk-limited change of speed from ``v0`` to ``v1`` that starts and ends at
zero acceleration, with peak acceleration ``a`` and jerk ``j``, travels
(paper Eq. 7-8, exact for this symmetric-jerk shape)::

    (v0 + v1) sqrt(|v1 - v0| / j)                   if |v1 - v0| <= a^2 / j
    (v0 + v1) / 2 (|v1 - v0| / a + a / j)           otherwise

The bidirectional look-ahead (BLA, paper ref. [35]) makes boundary speeds
consistent with that: a backward scan lowers each boundary speed to what
can still be decelerated to the next one within the segment, a forward scan
lowers it to what can be reached from the previous one. TOAS and TSS use the
same scans on their segment boundaries. :func:`plan_bla` is the BLA
baseline itself: per segment a symmetric S-curve whose speed is only ever
scaled *down* to ``min(v_max, VLC)``.
"""

from dataclasses import dataclass

import numpy as np

#: Bisection steps for speeds (relative resolution ~ 2**-60).
_BISECTION_STEPS = 60


def speed_change_distance(v0, v1, a_max, j_max):
    """Return the distance a jerk-limited speed change ``v0 -> v1`` needs.

    Parameters
    ----------
    v0, v1 : float or numpy.ndarray
        Start and end speed (m/s), >= 0 (either order).
    a_max : float or numpy.ndarray
        Acceleration bound (m/s^2), > 0.
    j_max : float or numpy.ndarray
        Jerk bound (m/s^3), > 0.

    Returns
    -------
    float or numpy.ndarray
        Distance (m).
    """
    v0, v1 = np.asarray(v0, dtype=float), np.asarray(v1, dtype=float)
    dv = np.abs(v1 - v0)
    short = dv <= a_max ** 2 / j_max
    d_short = (v0 + v1) * np.sqrt(dv / j_max)
    d_long = 0.5 * (v0 + v1) * (dv / a_max + a_max / j_max)
    out = np.where(short, d_short, d_long)
    return float(out) if out.ndim == 0 else out


def speed_change_time(v0, v1, a_max, j_max):
    """Return the time a jerk-limited speed change ``v0 -> v1`` takes (s)."""
    dv = np.abs(np.asarray(v1, dtype=float) - np.asarray(v0, dtype=float))
    out = np.where(dv <= a_max ** 2 / j_max, 2.0 * np.sqrt(dv / j_max),
                   dv / a_max + a_max / j_max)
    return float(out) if out.ndim == 0 else out


def max_reachable_speed(v0, distance, a_max, j_max, v_cap=np.inf):
    """Return the largest ``v1 >= v0`` reachable from ``v0`` within ``distance``.

    The same number answers the backward question: the largest speed from
    which ``v0`` can still be reached by braking within ``distance``.

    Parameters
    ----------
    v0 : float
        Speed at one end (m/s), >= 0.
    distance : float
        Available distance (m), >= 0.
    a_max, j_max : float
        Acceleration (m/s^2) and jerk (m/s^3) bounds, > 0.
    v_cap : float, optional
        No answer above this (m/s).

    Returns
    -------
    float
        ``v1`` (m/s), ``v0 <= v1 <= max(v0, v_cap)``.
    """
    if v0 >= v_cap:
        return float(v0)
    # Upper bracket: with constant a_max alone, v1^2 <= v0^2 + 2 a d.
    hi = min(v_cap, np.sqrt(v0 * v0 + 2.0 * a_max * distance) + 1e-12)
    if speed_change_distance(v0, hi, a_max, j_max) <= distance:
        return float(hi)
    lo = float(v0)
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if speed_change_distance(v0, mid, a_max, j_max) <= distance:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class BoundaryScan:
    """Result of :func:`scan_boundary_speeds`.

    Attributes
    ----------
    v : numpy.ndarray
        (M+1,) consistent boundary speeds (m/s).
    start_lowered : bool
        True when the path's start speed had to be lowered (infeasible
        request: the caller must not silently start slower).
    end_lowered : bool
        True when the path's end speed had to be lowered.
    """

    v: np.ndarray
    start_lowered: bool
    end_lowered: bool


def scan_boundary_speeds(v_requested, lengths, a_acc, a_dec, j_max):
    """Make boundary speeds reachable: backward scan, then forward scan.

    Parameters
    ----------
    v_requested : numpy.ndarray
        (M+1,) upper bounds on the speed at each boundary (m/s), >= 0; the
        first and last are the path's start and end speeds.
    lengths : numpy.ndarray
        (M,) segment lengths (m), > 0.
    a_acc, a_dec : float or numpy.ndarray
        Acceleration / deceleration bounds per segment (m/s^2), > 0.
    j_max : float or numpy.ndarray
        Jerk bound per segment (m/s^3), > 0.

    Returns
    -------
    BoundaryScan
        After it, for every segment ``i``: ``v[i+1]`` is reachable from
        ``v[i]`` and ``v[i+1]`` can be braked to from ``v[i]``, within
        ``lengths[i]``.
    """
    v = np.array(v_requested, dtype=float)
    lengths = np.asarray(lengths, dtype=float)
    m = lengths.size
    if v.shape != (m + 1,):
        raise ValueError(f"v_requested must have shape ({m + 1},), got {v.shape}")
    if np.any(v < 0.0) or np.any(~np.isfinite(v)):
        raise ValueError("v_requested must be finite and >= 0")
    if np.any(~(lengths > 0.0)):
        raise ValueError("lengths must be > 0")
    a_acc = np.broadcast_to(np.asarray(a_acc, dtype=float), (m,))
    a_dec = np.broadcast_to(np.asarray(a_dec, dtype=float), (m,))
    j_max = np.broadcast_to(np.asarray(j_max, dtype=float), (m,))
    v_start, v_end = v[0], v[-1]
    for i in range(m - 1, -1, -1):
        v[i] = min(v[i], max_reachable_speed(v[i + 1], lengths[i], a_dec[i], j_max[i]))
    for i in range(m):
        v[i + 1] = min(v[i + 1], max_reachable_speed(v[i], lengths[i], a_acc[i], j_max[i]))
    v.setflags(write=False)
    return BoundaryScan(v, bool(v[0] < v_start), bool(v[-1] < v_end))


@dataclass(frozen=True)
class BlaSegmentResult:
    """Outcome of one BLA segment (duck-compatible with ``SCurveResult``).

    Attributes
    ----------
    ok : bool
    profile : SCurveProfile or None
    profile_type : ProfileType or None
    message : str
    cruise_v : float
        The scaled-down cruise speed that was kept (m/s).
    """

    ok: bool
    profile: object
    profile_type: object
    message: str
    cruise_v: float = 0.0

    @property
    def status(self):
        """Short status text."""
        return "success" if self.ok else "velocity_limit_infeasible"


#: Headroom below ratio 1 that a sampled joint-constraint check demands, so
#: the variation between samples cannot hide a violation.
CONSTRAINT_MARGIN = 0.005


#: Arc-length spacing (m) of the joint-constraint check when the constraint
#: does not say its own grid spacing.
CONSTRAINT_SPACING_M = 2.5e-5

#: Upper bound of the samples of one joint-constraint check.
_MAX_CONSTRAINT_SAMPLES = 400_000


def _under_limit(profile, s0, v_ref_fn, samples, constraint=None):
    t = np.linspace(0.0, profile.duration, samples)
    x, v, a, _ = profile.evaluate(t)
    if not np.all(v <= v_ref_fn(s0 + x) * (1.0 + 1e-9) + 1e-12):
        return False
    if constraint is None:
        return True
    # The joint constraint has features as narrow as its grid (q''(s) peaks
    # of ~0.1 mm at the butterfly's near-cusps): sample it at most a quarter
    # of that grid apart in arc length, so a peak between two samples is seen
    # within a fraction of the margin. A fixed count in time missed such a
    # peak on a slow 0.06 m segment (samples 154 um apart), and the plan's
    # analytic qdd reached 1.0027 x the limit there.
    spacing = getattr(constraint, "spacing", CONSTRAINT_SPACING_M) / 4.0
    dense = int(min(np.ceil(profile.duration * float(np.max(v)) / spacing) + 1,
                    _MAX_CONSTRAINT_SAMPLES))
    if dense > samples:
        t = np.linspace(0.0, profile.duration, dense)
        x, v, a, _ = profile.evaluate(t)
    return bool(np.all(constraint(s0 + x, v, a) <= 1.0 - CONSTRAINT_MARGIN))


def bla_segment_planner(v_max, j_max, samples=400, bisection_steps=30, constraint=None,
                        acceleration_halvings=5):
    """Return the ``plan_factory`` of the BLA baseline.

    Per segment a symmetric S-curve (end-effector acceleration and jerk)
    whose cruise speed is the largest in ``[max(v_start, v_end), v_max]``
    -- found by bisection, scaling *down* only -- for which the sampled
    speed stays below ``v_ref = min(v_max, VLC)`` everywhere in the
    segment. If even the lowest cruise exceeds ``v_ref`` the segment fails
    and the repair loop lowers its higher boundary speed.

    Parameters
    ----------
    v_max, j_max : float
        End-effector speed (m/s) and jerk (m/s^3) limits.
    samples : int, optional
        Time samples per profile for the ``v <= v_ref`` check.
    bisection_steps : int, optional
    constraint : JointRateConstraint, optional
        When given, a cruise speed is also kept only if the sampled motion
        meets the joint limits themselves (ratio <= 1 - ``CONSTRAINT_MARGIN``),
        the ``q' sdd`` term included.
    acceleration_halvings : int, optional
        With a constraint: when no cruise speed fits at the segment's
        acceleration bound, retry with it halved, at most this many times.

    Returns
    -------
    callable
        ``factory(v_lim_fn, boundaries_s) -> plan_segment``.
    """
    from toas_planner.scurve import plan_symmetric

    def factory(v_lim_fn, boundaries_s):
        def v_ref_fn(s):
            return np.minimum(v_lim_fn(s), v_max)

        def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
            a = min(a_acc, a_dec)
            # Only a joint constraint (q' sdd) can make a gentler block help.
            halvings = acceleration_halvings if constraint is not None else 0
            for k in range(halvings + 1):
                result = _plan_at(i, length, v_start, v_end, a * 0.5 ** k)
                if result.ok:
                    return result
            return result

        def _plan_at(i, length, v_start, v_end, a):
            s0 = boundaries_s[i]
            vs, ve = min(v_start, v_max), min(v_end, v_max)
            lo = max(vs, ve)

            def attempt(cruise):
                res = plan_symmetric(length, vs, ve, max(cruise, 1e-9), a, j_max)
                if res.ok and _under_limit(res.profile, s0, v_ref_fn, samples, constraint):
                    return res
                return None

            best = attempt(v_max)
            cruise = v_max
            if best is None:
                best = attempt(lo) if lo > 0.0 else attempt(min(v_max, 1e-3 * v_max))
                cruise = lo
                if best is None:
                    return BlaSegmentResult(False, None, None, (
                        f"even cruising at {lo:.6g} m/s exceeds min(v_max, VLC)"
                        + (" or the joint limits" if constraint is not None else "")
                        + f" in the segment (a = {a:.6g} m/s^2)"))
                hi = v_max
                for _ in range(bisection_steps):
                    mid = 0.5 * (cruise + hi)
                    res = attempt(mid)
                    if res is None:
                        hi = mid
                    else:
                        best, cruise = res, mid
            return BlaSegmentResult(True, best.profile, best.profile_type, "", cruise)
        return plan_segment
    return factory


def max_reachable_speed_array(v0, distance, a_max, j_max, steps=_BISECTION_STEPS):
    """Vectorised :func:`max_reachable_speed` (no cap).

    Parameters
    ----------
    v0, distance : numpy.ndarray
        Speeds (m/s) and distances (m) of the same shape, >= 0.
    a_max, j_max : float
        Acceleration (m/s^2) and jerk (m/s^3) bounds.
    steps : int, optional
        Bisection steps.

    Returns
    -------
    numpy.ndarray
        The largest ``v1 >= v0`` with ``speed_change_distance(v0, v1) <= distance``.
    """
    v0 = np.asarray(v0, dtype=float)
    distance = np.asarray(distance, dtype=float)
    lo = v0.copy()
    hi = np.sqrt(v0 * v0 + 2.0 * a_max * distance) + 1e-12
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        ok = speed_change_distance(v0, mid, a_max, j_max) <= distance
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    return lo
