"""Constant-limit time-optimal durations of each profile type (closed form + root search).

For constant limits the fastest profile of a given block structure uses the
fastest jerk-limited block for every speed change and the highest peak speed
that still fits into L (Type 1), the highest reachable end speed (Type 2.1),
or the latest braking (Type 2.2). This is the TSS baseline when both blocks
share one acceleration limit, and the deterministic seed of the WOA search.
"""

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from toas_planner.scurve import tables
from toas_planner.scurve.jerk_solve import block_coefficients
from toas_planner.scurve.profile_type import ProfileType
from toas_planner.scurve.transitions import (_block_distance_float, block_distance,
                                             cruise_profile_durations, max_end_velocity,
                                             max_peak_velocity)

if TYPE_CHECKING:  # candidates imports this module
    from toas_planner.scurve.candidates import SegmentProblem


#: Tests set this to run the numpy reference of the compiled bisection.
_NUMPY_ONLY = False


def speed_range(problem: "SegmentProblem", j_acc: float, j_dec: float,
                v_cap: float | None = None, a_acc: float | None = None,
                a_dec: float | None = None) -> tuple[float, float] | None:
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
        if tables.HAVE_NUMBA and not _NUMPY_ONLY:
            # max_peak_velocity's operations in one compiled call (the symmetric
            # baseline asks for ~10^3 a plan); scipy where it cannot decide.
            top_c, state = type1_peak_speeds(
                problem, cap, np.array([float(a_acc)]), np.array([float(a_dec)]),
                np.array([float(j_acc)]), np.array([float(j_dec)]))
            if state[0] >= 0:
                return (max(vs, ve), float(top_c[0])) if state[0] == 1 else None
        top = max_peak_velocity(L, vs, ve, cap, a_acc, a_dec, j_acc, j_dec)
        return None if top is None else (max(vs, ve), top)
    if kind is ProfileType.TYPE_2_1:
        top = max_end_velocity(L, vs, min(ve, cap), a_acc, j_acc)
        return (vs, top)
    if kind is ProfileType.TYPE_2_2:
        # block_distance on floats (the same bits): the symmetric fallback asks
        # this of every Type 2.2 request, which classify made 2.2 for being
        # shorter than this very distance.
        if _block_distance_float(float(vs), float(ve), float(a_dec), float(j_dec)) > L:
            return None
        return (0.0, ve)
    return (vs, vs)


def family_durations(problem: "SegmentProblem", p: npt.ArrayLike, j_acc: float | np.ndarray,
                     j_dec: float | np.ndarray, a_acc: float | np.ndarray | None = None,
                     a_dec: float | np.ndarray | None = None) -> np.ndarray:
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
    if kind is ProfileType.TYPE_1 and tables.HAVE_NUMBA and not _NUMPY_ONLY:
        from toas_planner.scurve import compiled

        # One compiled loop (the seed grid asks for ~10^3 families a plan).
        T = np.empty((p.size, 7))
        compiled.family_type1_loop(float(L), float(vs), float(ve), p, _rows(j_acc, p.shape),
                                   _rows(j_dec, p.shape), _rows(a_acc, p.shape),
                                   _rows(a_dec, p.shape), T)
        return T
    v_end: float | np.ndarray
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


def type1_peak_speeds(problem: "SegmentProblem", v_cap: float, a_acc: np.ndarray,
                      a_dec: np.ndarray, j_acc: np.ndarray, j_dec: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Return the peak speeds of Type 1 block pairs (``compiled.peak_speed_loop``; needs numba).

    Parameters
    ----------
    problem : SegmentProblem
        Its length (m) and end speeds (m/s).
    v_cap : float
        Speed cap (m/s).
    a_acc, a_dec, j_acc, j_dec : numpy.ndarray
        (K,) block accelerations (m/s^2) and jerks (m/s^3) of each pair.

    Returns
    -------
    top : numpy.ndarray
        (K,) the peak speed (m/s) where ``state`` is 1.
    state : numpy.ndarray
        (K,) int8: 1 where the speed range is ``(max(v_start, v_end), top)``,
        0 where no profile fits, -1 where :func:`max_peak_velocity` must decide.
    """
    from toas_planner.scurve import compiled

    top = np.empty(a_acc.size)
    state = np.empty(a_acc.size, dtype=np.int8)
    compiled.peak_speed_loop(float(problem.length), float(problem.v_start),
                             float(problem.v_end), float(v_cap), a_acc, a_dec, j_acc, j_dec,
                             top, state)
    return top, state


def _rows(x: float | np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``x`` as a contiguous float array of ``shape`` (numpy's broadcast of a scalar)."""
    if (isinstance(x, np.ndarray) and x.shape == shape and x.dtype == np.float64
            and x.flags.c_contiguous):
        return x
    # A copy: a broadcast view is read-only, and the compiled loop would be
    # compiled again for read-only arrays (outside its warm-up).
    return np.array(np.broadcast_to(np.asarray(x, dtype=float), shape))


def time_optimal_durations(problem: "SegmentProblem", a_acc: float | None = None,
                           a_dec: float | None = None,
                           j_max: float | None = None) -> np.ndarray | None:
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


def _skewed_phases(dv: float | np.ndarray, a_max: float | np.ndarray, j_outer: float | np.ndarray,
                   j_inner: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phases (outer, constant, inner) of a block with two different jerk limits.

    ``j_outer`` acts in the jerk phase next to the boundary speed (T1 of the
    acceleration block, T7 of the deceleration block), ``j_inner`` in the
    one next to the peak speed (T3, T5). The block reaches the acceleration
    limit iff dv >= a_max^2 (1/j_outer + 1/j_inner) / 2.

    Returns
    -------
    t_outer, t_const, t_inner : ndarray
        Phase durations (s).
    """
    dv_clipped = np.maximum(np.asarray(dv, dtype=float), 0.0)
    k = 0.5 * (1.0 / j_outer + 1.0 / j_inner)
    a = np.minimum(a_max, np.sqrt(dv_clipped / k))
    t_const = np.where(a >= a_max, (dv_clipped - a_max * a_max * k) / a_max, 0.0)
    return a / j_outer, np.maximum(t_const, 0.0), a / j_inner


def _skewed_durations(problem: "SegmentProblem", v_peak: np.ndarray, v_end: np.ndarray,
                      shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Durations with T4 = 0 and the two block distances (m) of a skewed family."""
    j1, j3, a_acc, j5, j7, a_dec = shape
    vs = problem.v_start
    t1, t2, t3 = _skewed_phases(v_peak - vs, a_acc, j1, j3)
    t7, t6, t5 = _skewed_phases(v_peak - v_end, a_dec, j7, j5)
    T = np.stack([t1, t2, t3, np.zeros_like(t1), t5, t6, t7], axis=1)
    c = block_coefficients(T)
    # Block accelerations from the speed changes (an empty block gets 0).
    a_t = np.where(c["A_T"] > 0.0, c["A_T"], np.inf)
    c_t = np.where(c["C_T"] > 0.0, c["C_T"], np.inf)
    a = 2.0 * (v_peak - vs) / a_t
    d = 2.0 * (v_peak - v_end) / c_t
    # Distances inside the blocks (the linear coefficients of jerk_solve).
    dist = vs * (t1 + t2 + t3) + a * c["P_acc"] + v_peak * c["T_dec"] - d * c["P_dec"]
    return T, dist


def _skewed_peak_and_end(problem: "SegmentProblem",
                         p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    kind = problem.profile_type
    if kind is ProfileType.TYPE_1:
        return p, np.full_like(p, problem.v_end)
    if kind is ProfileType.TYPE_2_1:
        return p, p
    return np.full_like(p, problem.v_start), p


def skewed_speed_range(problem: "SegmentProblem", shapes: npt.ArrayLike,
                       iterations: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Speed-parameter range of skewed-block families (vectorised bisection).

    A skewed block has a different jerk limit in its two jerk phases: a
    gentle ramp next to the boundary speed (J1, J7) lets the acceleration
    grow slowly along a v_lim that rises from a near-stop, while a hard
    jerk next to the peak (J3, J5) ends the block quickly. The symmetric
    family cannot do both.

    Parameters
    ----------
    problem : toas_planner.scurve.candidates.SegmentProblem
        The segment (Type 1, 2.1 or 2.2).
    shapes : ndarray, shape (M, 6)
        Per family: J1, J3 (m/s^3), acceleration limit (m/s^2), J5, J7
        (m/s^3), deceleration limit (m/s^2).
    iterations : int
        Bisection steps on the largest speed parameter that fits into L.

    Returns
    -------
    lo, hi : ndarray, shape (M,)
        Speed parameter range (m/s) as in :func:`speed_range`; ``hi`` is NaN
        where no member fits.
    """
    shapes = np.asarray(shapes, dtype=float).reshape(-1, 6)
    lim = problem.limits
    L, vs, ve = problem.length, problem.v_start, problem.v_end
    m = shapes.shape[0]
    kind = problem.profile_type
    if kind is ProfileType.TYPE_1:
        lo, hi = np.full(m, max(vs, ve)), np.full(m, lim.v_max)
    elif kind is ProfileType.TYPE_2_1:
        lo, hi = np.full(m, vs), np.full(m, min(ve, lim.v_max))
    elif kind is ProfileType.TYPE_2_2:
        _, dist = _skewed_durations(problem, np.full(m, vs), np.full(m, ve), shapes.T)
        return np.zeros(m), np.where(dist <= L, ve, np.nan)
    else:
        return np.full(m, vs), np.full(m, np.nan)

    if tables.HAVE_NUMBA and not _NUMPY_ONLY:
        from toas_planner.scurve import compiled

        # The same bisection per family in one compiled loop (same operations).
        top = np.empty(m)
        compiled.skewed_top_loop(kind is ProfileType.TYPE_2_1, float(vs), float(ve), float(L),
                                 np.ascontiguousarray(lo), np.ascontiguousarray(hi),
                                 np.ascontiguousarray(shapes), int(iterations), top)
        return lo, top

    def fits(p: np.ndarray) -> np.ndarray:
        return _skewed_durations(problem, *_skewed_peak_and_end(problem, p), shapes.T)[1] <= L

    top_fits = fits(hi)
    low_fits = fits(lo)
    a, b = lo.copy(), hi.copy()
    for _ in range(iterations):
        mid = 0.5 * (a + b)
        ok = fits(mid)
        a = np.where(ok, mid, a)
        b = np.where(ok, b, mid)
    hi = np.where(top_fits, hi, np.where(low_fits, a, np.nan))
    return lo, hi


def skewed_family_durations(problem: "SegmentProblem", p: npt.ArrayLike,
                            shapes: npt.ArrayLike) -> np.ndarray:
    """Durations of skewed-block family members at speed parameters ``p``.

    Parameters
    ----------
    problem : toas_planner.scurve.candidates.SegmentProblem
        The segment (Type 1, 2.1 or 2.2).
    p : ndarray, shape (M,)
        Speed parameters inside :func:`skewed_speed_range` (m/s).
    shapes : ndarray, shape (M, 6)
        As in :func:`skewed_speed_range`.

    Returns
    -------
    ndarray, shape (M, 7)
        Phase durations (s); rows whose blocks do not fit get a NaN T4.
    """
    p = np.atleast_1d(np.asarray(p, dtype=float))
    shapes = np.asarray(shapes, dtype=float).reshape(-1, 6)
    v_peak, v_end = _skewed_peak_and_end(problem, p)
    T, dist = _skewed_durations(problem, v_peak, v_end, shapes.T)
    gap = problem.length - dist
    with np.errstate(divide="ignore", invalid="ignore"):
        T[:, 3] = np.where(gap >= -1e-12 * problem.length, np.maximum(gap, 0.0) / v_peak,
                           np.nan)
    return T
