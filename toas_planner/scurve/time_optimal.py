"""Constant-limit time-optimal durations of each profile type (closed form + root search).

For constant limits the fastest profile of a given block structure uses the
fastest jerk-limited block for every speed change and the highest peak speed
that still fits into L (Type 1), the highest reachable end speed (Type 2.1),
or the latest braking (Type 2.2). This is the TSS baseline when both blocks
share one acceleration limit, and the deterministic seed of the WOA search.
"""

import numpy as np

from toas_planner.scurve.profile_type import ProfileType
from toas_planner.scurve.transitions import (block_distance, cruise_profile_durations,
                                             max_end_velocity, max_peak_velocity)


def speed_range(problem, j_acc, j_dec, v_cap=None, a_acc=None, a_dec=None):
    """Range of the structure's speed parameter for the fastest-block family.

    The family is indexed by one speed p: the cruise speed for Type 1
    (accelerate to p, cruise, brake to v_e), the final cruise speed for
    Type 2.1 (accelerate to p, cruise), the end speed for Type 2.2 (cruise at
    v_s, brake to p). A larger p is never slower.

    Parameters
    ----------
    problem : toas_planner.scurve.candidates.SegmentProblem
        The segment.
    j_acc, j_dec : float
        Jerk limits of the two blocks (m/s^3).
    v_cap : float, optional
        Cap on the peak speed (m/s); defaults to ``limits.v_max``.
    a_acc, a_dec : float, optional
        Block acceleration limits (m/s^2); default to the problem's limits.

    Returns
    -------
    (float, float) or None
        ``(p_low, p_high)``: p_high is the fastest admissible value; None
        when no member of the family fits into L.
    """
    lim = problem.limits
    a_acc = lim.a_acc_max if a_acc is None else a_acc
    a_dec = lim.a_dec_max if a_dec is None else a_dec
    L, vs, ve = problem.length, problem.v_start, problem.v_end
    cap = lim.v_max if v_cap is None else v_cap
    kind = problem.profile_type
    if kind is ProfileType.TYPE_1:
        top = max_peak_velocity(L, vs, ve, cap, a_acc, a_dec, j_acc, j_dec)
        return None if top is None else (max(vs, ve), top)
    if kind is ProfileType.TYPE_2_1:
        top = max_end_velocity(L, vs, min(ve, cap), a_acc, j_acc)
        return (vs, top)
    if kind is ProfileType.TYPE_2_2:
        if float(block_distance(vs, ve, a_dec, j_dec)) > L:
            return None
        return (0.0, ve)
    return (vs, vs)


def family_durations(problem, p, j_acc, j_dec, a_acc=None, a_dec=None):
    """Durations of the fastest-block family at speed parameters ``p``.

    Parameters
    ----------
    problem : toas_planner.scurve.candidates.SegmentProblem
        The segment.
    p : ndarray, shape (M,)
        Speed parameters inside :func:`speed_range` (m/s).
    j_acc, j_dec : float or ndarray, shape (M,)
        Block jerk limits (m/s^3).
    a_acc, a_dec : float or ndarray, shape (M,), optional
        Block acceleration limits (m/s^2); default to the problem's limits.

    Returns
    -------
    ndarray, shape (M, 7)
        Phase durations (s); rows whose blocks do not fit get a NaN T4.
    """
    lim = problem.limits
    a_acc = lim.a_acc_max if a_acc is None else a_acc
    a_dec = lim.a_dec_max if a_dec is None else a_dec
    L, vs, ve = problem.length, problem.v_start, problem.v_end
    p = np.atleast_1d(np.asarray(p, dtype=float))
    kind = problem.profile_type
    if kind is ProfileType.TYPE_2_3:
        T = np.zeros((p.size, 7))
        T[:, 3] = L / vs
        return T
    if kind is ProfileType.TYPE_1:
        v_peak, v_end = p, ve
    elif kind is ProfileType.TYPE_2_1:
        v_peak, v_end = p, p
    else:
        v_peak, v_end = np.full_like(p, vs), p
    with np.errstate(divide="ignore", invalid="ignore"):
        T = cruise_profile_durations(L, vs, v_end, v_peak, a_acc, a_dec, j_acc, j_dec)
        gap = L - (block_distance(vs, v_peak, a_acc, j_acc)
                   + block_distance(v_peak, v_end, a_dec, j_dec))
    T[gap < -1e-12 * L, 3] = np.nan
    return T


def time_optimal_durations(problem, a_acc=None, a_dec=None, j_max=None):
    """Durations of the constant-limit time-optimal profile of the problem's type.

    Parameters
    ----------
    problem : toas_planner.scurve.candidates.SegmentProblem
        The segment (its ``v_lim`` is ignored).
    a_acc, a_dec, j_max : float, optional
        Override the limits (used by the symmetric baseline).

    Returns
    -------
    ndarray, shape (7,) or None
        Phase durations (s), or None when the end speed is unreachable.
    """
    lim = problem.limits
    if a_acc is not None or a_dec is not None or j_max is not None:
        from toas_planner.scurve.limits import SegmentLimits

        lim = SegmentLimits(lim.v_max, lim.a_acc_max if a_acc is None else a_acc,
                            lim.a_dec_max if a_dec is None else a_dec,
                            lim.j_max if j_max is None else j_max)
        problem = type(problem)(problem.profile_type, problem.length, problem.v_start,
                                problem.v_end, lim)
    span = speed_range(problem, lim.j_max, lim.j_max)
    if span is None:
        return None
    return family_durations(problem, np.array([span[1]]), lim.j_max, lim.j_max)[0]
