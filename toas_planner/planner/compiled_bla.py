"""The whole segment plan of the BLA planner in one compiled (numba) call.

:func:`toas_planner.planner.bla.bla_segment_planner` plans a segment by
bisecting the cruise speed of a symmetric S-curve (a coarse bisection, a
dense re-check of its result, maybe a dense bisection below it, and with a
joint constraint up to a few retries at a halved acceleration). Every
attempt plans a candidate
(:func:`toas_planner.scurve.symmetric.plan_symmetric_candidate`) and
samples it (:func:`toas_planner.planner.bla._under_limit`); a segment takes
~10-170 attempts, and with Python around each of them it was most of a BLA
plan and ~12 % of a TOAS plan of the diamond (its fallback).
:func:`bla_plan_loop` is that plan with the same floating-point operations
in the same order:

* the request's checks and type (``check_segment_request``, ``classify``
  with the ``"reachable"`` rule: the jerk-limited block distance);
* Type 1: ``compiled.symmetric_type1_loop`` (the peak speed by the closed
  form or scipy's ``brentq`` steps, the member's durations, its fit);
  Type 2.1: ``transitions.max_end_velocity`` (``brentq``'s steps on the
  block distance), the member of ``time_optimal.family_durations`` and
  ``jerk_solve.solve_acceleration_only``; Type 2.2 is the unreachable end
  speed it always is under that rule;
* ``symmetric._closed_form_ok``, the candidate's jerks, duration and block
  closure (:class:`~toas_planner.scurve.symmetric.SymmetricCandidate`);
* the sampled checks: ``numpy.linspace``'s times, the speed test of
  ``compiled.speed_check_loop`` and the joint test of
  ``compiled.rate_check_loop`` (the dense times of
  ``bla._constraint_samples``, where the speed test runs again).

Wherever Python would raise, ask scipy or evaluate in numpy (a non-finite
state) the loop returns -1 and the caller plans the segment in Python from
the start (the same result, the reference). numba is a pinned dependency;
import this module only where it is installed. It calls only the jitted
functions it defines (numba's on-disk cache keys a function on its own
file): the helpers copied from :mod:`toas_planner.scurve.compiled` say so.
"""

from typing import Any, Tuple

import numba
import numpy as np

#: IEEE arithmetic as numpy does it (no ZeroDivisionError, no fast-math).
_jit: Any = numba.njit(cache=True, nogil=True, error_model="numpy")

#: Profile types of :func:`bla_plan_loop`'s output (``out[3]``).
TYPE_1 = 1
TYPE_2_1 = 2

#: Length of :func:`bla_plan_loop`'s ``out``.
OUT_SIZE = 13


@_jit
def _fastest_phases(dv: float, a_max: float, j_max: float) -> Tuple[float, float]:
    """``transitions.transition_phases`` of one speed change (copy of ``compiled``'s)."""
    # numpy.maximum(dv, 0), but for -0.0, which stays here (numpy: 0.0); a
    # caller's difference is -0.0 only at a peak speed of -0.0, which no plan
    # asks for. NaN stays in both.
    if dv < 0.0:
        dv = 0.0
    if dv * j_max > a_max * a_max:
        return a_max / j_max, dv / a_max - a_max / j_max
    return np.sqrt(dv / j_max), 0.0


@_jit
def _block_distance(v0: float, v1: float, a_max: float, j_max: float) -> float:
    """``transitions._block_distance_float`` (copy of ``compiled``'s)."""
    t1, t2 = _fastest_phases(abs(v1 - v0), a_max, j_max)
    return 0.5 * (v0 + v1) * (2.0 * t1 + t2)


@_jit
def _ramp_moment(t1: float, t2: float, t3: float) -> float:
    """Return the distance moment of a jerk-limited ramp (s^2) (copy of ``compiled``'s)."""
    return t1 * t1 / 6.0 + 0.5 * t1 * t2 + 0.5 * t2 * t2 + (0.5 * t1 + t2) * t3 \
        + t3 * t3 / 3.0


@_jit
def _gap(end_only: bool, x: float, vs: float, ve: float, a: float, j: float,
         length: float) -> float:
    """Return the function whose root ``brentq`` finds (m).

    ``end_only``: ``max_end_velocity``'s gap of the block ``vs -> x``; else
    ``max_peak_velocity``'s of the blocks ``vs -> x -> ve`` (both blocks
    ``a``, ``j``).
    """
    if end_only:
        return _block_distance(vs, x, a, j) - length
    return _block_distance(vs, x, a, j) + _block_distance(x, ve, a, j) - length


@_jit
def _brent(end_only: bool, xa: float, xb: float, xtol: float, rtol: float, maxiter: int,
           vs: float, ve: float, a: float, j: float, length: float) -> Tuple[float, bool]:
    """Run scipy's ``brentq`` steps on :func:`_gap` (``compiled._brent_peak``, copied).

    Returns ``(root, ok)``; ``ok`` False where scipy would raise (a NaN, no
    sign change, no convergence).
    """
    x_pre, x_cur = xa, xb
    x_blk, f_blk, s_pre, s_cur = 0.0, 0.0, 0.0, 0.0
    f_pre = _gap(end_only, x_pre, vs, ve, a, j, length)
    f_cur = _gap(end_only, x_cur, vs, ve, a, j, length)
    if f_pre != f_pre or f_cur != f_cur or f_pre * f_cur > 0.0:
        return 0.0, False
    if f_pre == 0.0:
        return x_pre, True
    if f_cur == 0.0:
        return x_cur, True
    for _ in range(maxiter):
        if f_pre != 0.0 and f_cur != 0.0 and (np.signbit(f_pre) != np.signbit(f_cur)):
            x_blk, f_blk = x_pre, f_pre
            s_cur = x_cur - x_pre
            s_pre = s_cur
        if abs(f_blk) < abs(f_cur):
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
        delta = (xtol + rtol * abs(x_cur)) / 2.0
        s_bis = (x_blk - x_cur) / 2.0
        if f_cur == 0.0 or abs(s_bis) < delta:
            return x_cur, True
        bisect = True
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            if x_pre == x_blk:  # interpolate
                s_try = -f_cur * (x_cur - x_pre) / (f_cur - f_pre)
            else:  # extrapolate
                d_pre = (f_pre - f_cur) / (x_pre - x_cur)
                d_blk = (f_blk - f_cur) / (x_blk - x_cur)
                s_try = -f_cur * (f_blk * d_blk - f_pre * d_pre) / (
                    d_blk * d_pre * (f_blk - f_pre))
            if 2.0 * abs(s_try) < min(abs(s_pre), 3.0 * abs(s_bis) - delta):
                s_pre = s_cur
                s_cur = s_try
                bisect = False
        if bisect:
            s_pre = s_bis
            s_cur = s_bis
        x_pre, f_pre = x_cur, f_cur
        if abs(s_cur) > delta:
            x_cur += s_cur
        else:
            x_cur += delta if s_bis > 0.0 else -delta
        f_cur = _gap(end_only, x_cur, vs, ve, a, j, length)
        if f_cur != f_cur:
            return 0.0, False
    return x_cur, False


@_jit
def _peak_speed(length: float, vs: float, ve: float, cap: float, a: float,
                j: float) -> Tuple[float, int]:
    """``compiled.peak_speed_loop`` of one block pair, both blocks ``a``, ``j`` (copied).

    Returns ``(peak, state)``: state 1 the peak speed (m/s), 0 none fits,
    -1 left to scipy.
    """
    v_low = max(vs, ve)
    if _gap(False, cap, vs, ve, a, j, 0.0) <= length:
        return cap, 1
    if _gap(False, v_low, vs, ve, a, j, 0.0) > length:
        return 0.0, 0
    # Both blocks acceleration-saturated: distance is quadratic in v_peak.
    qa = 0.5 / a + 0.5 / a
    qb = 0.5 * a / j + 0.5 * a / j
    qc = (-(vs * vs) / (2.0 * a) + vs * a / (2.0 * j) - (ve * ve) / (2.0 * a)
          + ve * a / (2.0 * j) - length)
    disc = qb * qb - 4.0 * qa * qc
    if disc >= 0.0:
        vp = (-qb + np.sqrt(disc)) / (2.0 * qa)
        if (v_low <= vp and vp <= cap and (vp - vs) * j >= a * a
                and (vp - ve) * j >= a * a):
            return vp, 1
    root, ok = _brent(False, v_low, cap, 1e-15 * max(cap, 1e-300), 1e-15, 200, vs, ve, a, j,
                      length)
    return root, 1 if ok else -1


@_jit
def _member(length: float, vs: float, ve: float, vp: float, a: float, j: float,
            T: np.ndarray) -> None:
    """``compiled.family_type1_loop`` of one row into ``T`` (7,) (copied).

    Also Type 2.1's member of ``time_optimal.family_durations`` with ``ve =
    vp`` (its numpy operations: the braking block of no speed change is
    empty and 0 m long).
    """
    t1, t2 = _fastest_phases(vp - vs, a, j)
    t5, t6 = _fastest_phases(vp - ve, a, j)
    gap = length - (_block_distance(vs, vp, a, j) + _block_distance(vp, ve, a, j))
    T[0] = t1
    T[1] = t2
    T[2] = t1
    T[3] = (gap if gap >= 0.0 or np.isnan(gap) else 0.0) / vp
    if gap < -1e-12 * length:
        T[3] = np.nan
    T[4] = t5
    T[5] = t6
    T[6] = t5


@_jit
def _sum7(T: np.ndarray) -> float:
    """Return ``T.sum()`` of seven durations (numpy sums fewer than 8 in order)."""
    acc = 0.0
    for k in range(7):
        acc += T[k]
    return acc


@_jit
def _fit_type1(T: np.ndarray, length: float, vs: float, ve: float) -> Tuple[float, float, float]:
    """``compiled.fit_type1_loop`` of one row, T4 repaired in place (copied).

    Returns ``(a_acc, a_dec, v_end)``.
    """
    total = _sum7(T)
    largest = max(total, 1e-300)
    threshold = 1e-14 * (largest * largest * largest)
    t4_cruise = length / vs if vs > 0.0 else np.inf
    t1, t2, t3, t4, t5, t6, t7 = T[0], T[1], T[2], T[3], T[4], T[5], T[6]
    a_t = t1 + 2.0 * t2 + t3
    c_t = t5 + 2.0 * t6 + t7
    p_acc = _ramp_moment(t1, t2, t3)
    p_dec = _ramp_moment(t5, t6, t7)
    t_dec = t5 + t6 + t7
    m11 = 0.5 * a_t
    m12 = -0.5 * c_t
    m21 = p_acc + 0.5 * a_t * (t4 + t_dec)
    m22 = -p_dec
    r1 = ve - vs
    r2 = length - vs * total
    det = m11 * m22 - m12 * m21
    if abs(det) <= threshold:
        acc, dec = np.nan, np.nan
    else:
        acc = (r1 * m22 - m12 * r2) / det
        dec = (m11 * r2 - m21 * r1) / det
    acc_empty = a_t <= 0.0
    dec_empty = c_t <= 0.0
    only_dec = acc_empty and not dec_empty
    only_acc = dec_empty and not acc_empty
    neither = acc_empty and dec_empty
    if only_dec:
        d_only = 2.0 * (vs - ve) / c_t
        T[3] = (length - vs * t_dec + d_only * p_dec) / vs
        acc, dec = 0.0, d_only
    elif only_acc:
        a_only = 2.0 * (ve - vs) / a_t
        T[3] = (length - vs * (t1 + t2 + t3) - a_only * p_acc) / ve
        acc, dec = a_only, 0.0
    elif neither:
        T[3] = t4_cruise
        acc, dec = 0.0, 0.0
    if vs != ve and neither:
        acc = np.nan  # a pure cruise cannot change speed
    return acc, dec, vs + 0.5 * acc * a_t - 0.5 * dec * c_t


@_jit
def _candidate(length: float, vs: float, ve: float, v_max: float, a: float, j: float,
               tol: float, end_tol: float, T: np.ndarray) -> Tuple[int, int, float, float]:
    """``plan_symmetric_candidate(length, vs, ve, v_max, a, j)`` (rule "reachable").

    ``T`` (7,) receives the fitted durations. Returns ``(status, kind,
    a_acc, a_dec)``: status 1 a candidate, 0 a failed result (the end speed
    unreachable, or the limit check failed), -1 Python must decide (it
    would raise, or ask scipy).
    """
    # check_segment_request and SegmentLimits: Python raises (ValueError).
    if not (np.isfinite(v_max) and v_max > 0.0 and np.isfinite(a) and a > 0.0
            and np.isfinite(j) and j > 0.0):
        return -1, 0, 0.0, 0.0
    if not (np.isfinite(length) and length > 0.0):
        return -1, 0, 0.0, 0.0
    if not (np.isfinite(vs) and vs >= 0.0 and vs <= v_max and np.isfinite(ve) and ve >= 0.0
            and ve <= v_max):
        return -1, 0, 0.0, 0.0
    # classify(rule="reachable").
    kind = TYPE_1
    if vs != ve:
        direct = _block_distance(vs, ve, a, j)
        if not length >= direct:
            if vs > ve:
                # Type 2.2: speed_range is None for the very distance classify
                # tested; a braking that fits up to rounding is planned over
                # its own length (Python's recursion: classified Type 1 there).
                if direct > length and direct <= length * (1.0 + ROUNDING_LENGTH_RELATIVE):
                    length = direct
                else:
                    return (0, 0, 0.0, 0.0) if direct > length else (-1, 0, 0.0, 0.0)
            else:
                kind = TYPE_2_1
    if kind == TYPE_1:
        top, state = _peak_speed(length, vs, ve, v_max, a, j)
        if state != 1:
            return state, kind, 0.0, 0.0
        _member(length, vs, ve, top, a, j, T)
        if ve >= v_max:  # SegmentProblem.zero_mask of Type 1
            for k in range(4, 7):
                T[k] = 0.0
        if vs >= v_max:
            for k in range(3):
                T[k] = 0.0
        a_acc, a_dec, v_fit = _fit_type1(T, length, vs, ve)
    else:
        # max_end_velocity(length, vs, min(ve, v_max), a, j); ve <= v_max.
        if _gap(True, ve, vs, ve, a, j, length) <= 0.0:
            top = ve
        else:
            xtol = 1e-15 * ve
            if not xtol > 0.0:  # scipy raises
                return -1, kind, 0.0, 0.0
            top, ok = _brent(True, vs, ve, xtol, 1e-15, 200, vs, ve, a, j, length)
            if not ok:
                return -1, kind, 0.0, 0.0
        _member(length, vs, top, top, a, j, T)
        for k in range(4, 7):  # zero_mask of Type 2.1, solve_acceleration_only's zeros
            T[k] = 0.0
        a_t = T[0] + 2.0 * T[1] + T[2]
        denom = _ramp_moment(T[0], T[1], T[2]) + 0.5 * a_t * T[3]
        total = _sum7(T)
        a_acc = (length - vs * total) / denom if denom > 0.0 else np.nan
        a_dec = 0.0
        v_fit = vs + 0.5 * a_acc * a_t
    if _closed_form_ok(T, a_acc, a_dec, v_fit, kind, vs, ve, v_max, a, j, tol, end_tol):
        return 1, kind, a_acc, a_dec
    # symmetric._without_rounding_blocks, then the check again.
    snapped, a_acc, a_dec, v_fit = _without_rounding_blocks(vs, v_max, T, a_acc, a_dec)
    if snapped and _closed_form_ok(T, a_acc, a_dec, v_fit, kind, vs, ve, v_max, a, j, tol,
                                   end_tol):
        return 1, kind, a_acc, a_dec
    return 0, kind, a_acc, a_dec


#: ``symmetric.ROUNDING_BLOCK_RELATIVE`` and ``ROUNDING_LENGTH_RELATIVE``
#: (the same values: tested).
ROUNDING_BLOCK_RELATIVE = 1e-12
ROUNDING_LENGTH_RELATIVE = 1e-12


@_jit
def _closed_form_ok(T: np.ndarray, a_acc: float, a_dec: float, v_fit: float, kind: int,
                    vs: float, ve: float, v_max: float, a: float, j: float, tol: float,
                    end_tol: float) -> bool:
    """``symmetric._closed_form_ok`` of one candidate (the same comparisons)."""
    for k in range(7):
        if not (np.isfinite(T[k]) and T[k] >= 0.0):
            return False
    if not (np.isfinite(a_acc) and np.isfinite(a_dec) and np.isfinite(v_fit)):
        return False
    if not (a_acc >= -tol * a and a_dec >= -tol * a and a_acc <= a * (1.0 + tol)
            and a_dec <= a * (1.0 + tol)):
        return False
    jt = j * (1.0 + tol)
    if not (a_acc <= jt * T[0] and a_acc <= jt * T[2] and a_dec <= jt * T[4]
            and a_dec <= jt * T[6]):
        return False
    v_peak = vs + 0.5 * a_acc * (T[0] + 2.0 * T[1] + T[2])
    if not (v_peak <= v_max * (1.0 + tol) and v_fit >= -tol * v_max):
        return False
    if kind == TYPE_1:
        return abs(v_fit - ve) <= end_tol * v_max
    return v_fit <= ve * (1.0 + end_tol)


@_jit
def _without_rounding_blocks(vs: float, v_max: float, T: np.ndarray, a_acc: float,
                             a_dec: float) -> Tuple[bool, float, float, float]:
    """``symmetric._without_rounding_blocks`` on ``T`` in place (written only where it changes).

    Returns ``(changed, a_acc, a_dec, v_end)``; ``changed`` False where it
    returns None (``T`` as it was).
    """
    total = 0.0
    for k in range(7):
        total += abs(T[k])
    floor = -ROUNDING_BLOCK_RELATIVE * total
    for k in range(7):
        if not (np.isfinite(T[k]) and T[k] >= floor):
            return False, a_acc, a_dec, 0.0
    t = T.copy()
    changed = False
    for k in range(7):
        if t[k] < 0.0:
            t[k] = 0.0
            changed = True
    v_tiny = ROUNDING_BLOCK_RELATIVE * v_max
    acc = np.array([a_acc, a_dec])
    for b in range(2):
        first = 4 * b
        if acc[b] != 0.0 and abs(0.5 * acc[b] * (t[first] + 2.0 * t[first + 1]
                                                 + t[first + 2])) <= v_tiny:
            t[3] = t[3] + ((t[first] + t[first + 1]) + t[first + 2])
            t[first] = 0.0
            t[first + 1] = 0.0
            t[first + 2] = 0.0
            acc[b] = 0.0
            changed = True
    if not changed:
        return False, a_acc, a_dec, 0.0
    for k in range(7):
        T[k] = t[k]
    v_end = (vs + 0.5 * acc[0] * (t[0] + 2.0 * t[1] + t[2])
             - 0.5 * acc[1] * (t[4] + 2.0 * t[5] + t[6]))
    return True, acc[0], acc[1], v_end


@_jit
def _profile_knots(T: np.ndarray, J: np.ndarray, v_start: float, tau: np.ndarray,
                   xb: np.ndarray, vb: np.ndarray, ab: np.ndarray) -> None:
    """``compiled.profile_knots`` into the given (8,) arrays (copied)."""
    tau[0] = 0.0
    xb[0] = 0.0
    vb[0] = v_start
    ab[0] = 0.0
    for k in range(7):
        dt = T[k]
        jk = J[k]
        tau[k + 1] = tau[k] + dt
        ab[k + 1] = ab[k] + jk * dt
        vb[k + 1] = vb[k] + dt * (ab[k] + 0.5 * jk * dt)
        xb[k + 1] = xb[k] + dt * (vb[k] + dt * (0.5 * ab[k] + jk * dt / 6.0))


@_jit
def _profile_state(time: float, J: np.ndarray, tau: np.ndarray, xb: np.ndarray,
                   vb: np.ndarray, ab: np.ndarray) -> Tuple[float, float, float]:
    """``compiled._profile_state`` (copied): ``(x, v, a)`` at one time."""
    t = min(max(time, 0.0), tau[7])
    k = 0
    for m in range(1, 7):
        if t >= tau[m]:
            k += 1
    dt = t - tau[k]
    jk = J[k]
    a0 = ab[k]
    v0 = vb[k]
    a = a0 + jk * dt
    v = v0 + dt * (a0 + 0.5 * jk * dt)
    x = xb[k] + dt * (v0 + dt * (0.5 * a0 + jk * dt / 6.0))
    return x, v, a


@_jit
def _linspace_at(q: int, num: int, stop: float, step: float) -> float:
    """Sample ``q`` of ``numpy.linspace(0.0, stop, num)`` (num >= 2; its operations).

    ``step`` is ``stop / (num - 1)``; where it is 0 numpy divides first.
    """
    if q == num - 1:
        return stop
    if step == 0.0:
        return (q / (num - 1)) * stop + 0.0
    return q * step + 0.0


@_jit
def _bisect_node(x: float, xp: np.ndarray, lo: int, hi: int) -> int:
    """``compiled._bisect`` (copied)."""
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@_jit
def _interp(x: float, xp: np.ndarray, fp: np.ndarray, guess: int) -> Tuple[float, int]:
    """``compiled._interp`` (copied): ``numpy.interp(x, xp, fp)`` on strictly increasing nodes.

    Returns the value and the interval index (the next guess).
    """
    k = xp.shape[0]
    if x < xp[0]:
        return fp[0], 0
    if x >= xp[k - 1]:
        return fp[k - 1], k - 2 if k > 1 else 0
    lo = min(max(guess, 0), k - 2)
    if xp[lo] <= x:
        steps = 0
        while xp[lo + 1] <= x and steps < 4:
            lo += 1
            steps += 1
        if xp[lo + 1] <= x:
            # compiled._bracket_above
            last = k - 1
            a = lo + 1
            width = 8
            b = a + width
            while b < last and xp[b] <= x:
                a = b
                width *= 2
                b = a + width
            lo = _bisect_node(x, xp, a, min(b, last))
    else:
        # compiled._bracket_below
        b = lo
        width = 8
        a = b - width
        while a > 0 and not xp[a] <= x:
            b = a
            width *= 2
            a = b - width
        lo = _bisect_node(x, xp, max(a, 0), b)
    if xp[lo] == x:
        return fp[lo], lo
    slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo])
    y = slope * (x - xp[lo]) + fp[lo]
    if y != y:
        y = slope * (x - xp[lo + 1]) + fp[lo + 1]
        if y != y and fp[lo] == fp[lo + 1]:
            y = fp[lo]
    return y, lo


@_jit
def _rate_exceeds(s: float, v: float, a: float, s_lo: float, h: float, count: int,
                  table: np.ndarray, n: int, bound: float) -> bool:
    """``compiled._rate_exceeds`` (copied): whether the ratio is not <= ``bound``."""
    u = (s - s_lo) / h  # compiled._rate_cell
    u = min(max(u, 0.0), count - 1.0)
    i = min(int(u), count - 2)
    w = u - i
    m = 2 * n + 1
    v2 = v * v
    best = abs(v) * (table[i, 2 * n] + w * table[i, m + 2 * n])
    if not best <= bound:
        return True
    ok = True
    for jj in range(n):
        p = table[i, jj] + w * table[i, m + jj]
        q = table[i, n + jj] + w * table[i, m + n + jj]
        ok &= abs(p * a + q * v2) <= bound
    return not ok


@_jit
def _under_limit(T: np.ndarray, a_acc: float, a_dec: float, vs: float, dense: bool,
                 s0: float, v_off: float, xp: np.ndarray, fp: np.ndarray,
                 rate: Tuple[bool, float, float, int, np.ndarray, int],
                 constants: Tuple[float, ...], samples: int, work: np.ndarray) -> int:
    """``bla._under_limit`` of one candidate with the compiled speed and joint checks.

    ``T`` (7,) its durations (s), ``vs`` its start speed (m/s); ``work``
    (5, 8) scratch. Returns 1 it passes, 0 it does not, -1 a non-finite
    state or sample count (numpy decides).
    """
    v_max, rel, slack, _, _, coarse, fine, quarter, most = constants[:9]
    has_rate, s_lo, h, count, table, n = rate
    J = work[0]
    tau, xb, vb, ab = work[1], work[2], work[3], work[4]
    # SymmetricCandidate's jerks (sign * magnitude / T) and duration (summed in order).
    for k in range(7):
        J[k] = 0.0
    if T[0] > 0.0:
        J[0] = (1.0 * a_acc) / T[0]
    if T[2] > 0.0:
        J[2] = (-1.0 * a_acc) / T[2]
    if T[4] > 0.0:
        J[4] = (-1.0 * a_dec) / T[4]
    if T[6] > 0.0:
        J[6] = (1.0 * a_dec) / T[6]
    duration = 0.0
    for k in range(7):
        duration += T[k]
    if not np.isfinite(duration):
        return -1
    _profile_knots(T, J, vs, tau, xb, vb, ab)
    # compiled.speed_check_loop at numpy.linspace(0, duration, samples).
    step = duration / (samples - 1)
    guess = 0
    v_peak = -np.inf
    for q in range(samples):
        status, v, guess = _speed_sample(q, samples, duration, step, J, tau, xb, vb, ab, s0,
                                         v_off, xp, fp, v_max, rel, slack, guess)
        if status != 1:
            return status
        if v > v_peak:
            v_peak = v
    if not has_rate:
        return 1
    # bla._constraint_samples.
    num, bound = samples, coarse
    if dense:
        wanted = duration * v_peak / quarter
        if wanted != wanted:
            return -1  # int(NaN) raises in Python
        c = np.ceil(wanted) + 1.0
        n_dense = most if most < c else c
        num = max(int(n_dense), samples)
        bound = fine
    step = duration / (num - 1)
    if not dense:
        return _rate_samples(0, num, num, duration, step, J, tau, xb, vb, ab, s0, rate, bound)
    status = _dense_rate_check(num, duration, step, J, tau, xb, vb, ab, s0, rate, bound)
    if status != 1:
        return status
    # bla._dense_speed_ok: the speed test at the dense times too (every one
    # of them finite: the joint test formed them all or bounded their blocks).
    return _dense_speed_check(num, duration, step, J, tau, xb, vb, ab, s0, v_off, xp, fp,
                              v_max, rel, slack)


@_jit
def _dense_speed_check(num: int, duration: float, step: float, J: np.ndarray,
                       tau: np.ndarray, xb: np.ndarray, vb: np.ndarray, ab: np.ndarray,
                       s0: float, v_off: float, xp: np.ndarray, fp: np.ndarray, v_max: float,
                       rel: float, slack: float) -> int:
    """``compiled.speed_check_loop``'s test at ``numpy.linspace(0, duration, num)`` (1, 0, -1).

    As :func:`_dense_rate_check`: a block of :data:`_BLOCK` samples whose
    speeds are provably under the limit (:func:`_speed_block_below`) passes
    without its samples being formed, the others are tested one by one.
    """
    guess = 0
    q0 = 0
    while q0 < num:
        q1 = min(q0 + _BLOCK, num)
        if not _speed_block_below(q0, q1, num, duration, step, J, tau, xb, vb, ab, s0, v_off,
                                  xp, fp, v_max, rel, slack):
            for q in range(q0, q1):
                status, _, guess = _speed_sample(q, num, duration, step, J, tau, xb, vb, ab,
                                                 s0, v_off, xp, fp, v_max, rel, slack, guess)
                if status != 1:
                    return status
        q0 = q1
    return 1


@_jit
def _speed_sample(q: int, num: int, duration: float, step: float, J: np.ndarray,
                  tau: np.ndarray, xb: np.ndarray, vb: np.ndarray, ab: np.ndarray, s0: float,
                  v_off: float, xp: np.ndarray, fp: np.ndarray, v_max: float, rel: float,
                  slack: float, guess: int) -> Tuple[int, float, int]:
    """Run the speed test at sample ``q`` of ``numpy.linspace(0, duration, num)``.

    Returns ``(status, v, guess)``: status 1 it passes, 0 it does not, -1 a
    non-finite state (numpy decides); its speed (m/s); the limit's interval
    (the next sample's guess).
    """
    x, v, a = _profile_state(_linspace_at(q, num, duration, step), J, tau, xb, vb, ab)
    if not (np.isfinite(x) and np.isfinite(v) and np.isfinite(a)):
        return -1, v, guess
    y = s0 + x
    if v_off != 0.0:
        y = v_off + y
    v_lim, guess = _interp(y, xp, fp, guess)
    v_ref = v_max if v_lim > v_max else v_lim  # numpy.minimum (v_max is finite)
    if not v <= v_ref * rel + slack:
        return 0, v, guess
    return 1, v, guess


@_jit
def _speed_block_below(q0: int, q1: int, num: int, duration: float, step: float,
                       J: np.ndarray, tau: np.ndarray, xb: np.ndarray, vb: np.ndarray,
                       ab: np.ndarray, s0: float, v_off: float, xp: np.ndarray, fp: np.ndarray,
                       v_max: float, rel: float, slack: float) -> bool:
    """Return True where every sample ``q0 .. q1 - 1`` provably passes the speed test.

    The samples' speeds are at most ``v_hi`` and their arc lengths in
    ``[s_a, s_z]`` (:func:`_block_states`); ``numpy.interp`` there is a
    lerp of the nodes around those arc lengths (clamped at the ends), so at
    least their least value less a rounding margin (:data:`_MARGIN` of the
    largest): the block passes where ``v_hi`` is below that (and ``v_max``)
    times ``rel`` plus ``slack``. (Rounding ``v_off + s`` is monotone, so
    every sample's ``v_off + s`` lies in the bounds' range; the node taken
    beyond each end only widens the range.)
    """
    ok, _, v_hi, _, _, s_a, s_z = _block_states(q0, q1, num, duration, step, J, tau, xb, vb,
                                                ab, s0)
    if not ok:
        return False
    y_a = s_a
    y_z = s_z
    if v_off != 0.0:
        y_a = v_off + s_a
        y_z = v_off + s_z
    k = xp.shape[0]
    i_a = _bisect_node(y_a, xp, 0, k - 1) - 1 if y_a >= xp[0] else 0
    i_z = _bisect_node(y_z, xp, 0, k - 1) + 2 if y_z >= xp[0] else 1
    i_a = max(i_a, 0)
    i_z = min(i_z, k - 1)
    least = np.inf
    largest = 0.0
    for i in range(i_a, i_z + 1):
        f = fp[i]
        if not np.isfinite(f):
            return False
        least = min(least, f)
        largest = max(largest, abs(f))
    least -= _MARGIN * largest
    v_ref = v_max if least > v_max else least
    return v_hi < v_ref * rel + slack


#: Samples of one block of the dense joint check (:func:`_block_below`).
_BLOCK = 64

#: Relative padding of a block's bounds: far above the rounding of the
#: samples' own operations (a few units in the last place, ~1e-16).
_PAD = 1e-12

#: Relative margin of a block's ratio bound below the check's bound.
_MARGIN = 1e-9


@_jit
def _dense_rate_check(num: int, duration: float, step: float, J: np.ndarray, tau: np.ndarray,
                      xb: np.ndarray, vb: np.ndarray, ab: np.ndarray, s0: float,
                      rate: Tuple[bool, float, float, int, np.ndarray, int],
                      bound: float) -> int:
    """:func:`_rate_samples` of all ``num`` samples, blocks of them passed by a bound.

    The dense check (~10^4 samples a segment, most of a BLA plan's checks):
    a block of samples whose every ratio is provably below ``bound``
    (:func:`_block_below`) passes without its samples being formed; the
    others are checked sample by sample. A block passes only where each of
    its samples would, so the outcome (which the first failing or
    non-finite sample decides) is the same (tested).
    """
    q0 = 0
    while q0 < num:
        q1 = min(q0 + _BLOCK, num)
        if not _block_below(q0, q1, num, duration, step, J, tau, xb, vb, ab, s0, rate,
                            bound):
            status = _rate_samples(q0, q1, num, duration, step, J, tau, xb, vb, ab, s0, rate,
                                   bound)
            if status != 1:
                return status
        q0 = q1
    return 1


@_jit
def _rate_samples(q0: int, q1: int, num: int, duration: float, step: float, J: np.ndarray,
                  tau: np.ndarray, xb: np.ndarray, vb: np.ndarray, ab: np.ndarray, s0: float,
                  rate: Tuple[bool, float, float, int, np.ndarray, int], bound: float) -> int:
    """``compiled.rate_check_loop`` on samples ``q0 .. q1 - 1`` of ``num`` (1 pass, 0, -1)."""
    _, s_lo, h, count, table, n = rate
    for q in range(q0, q1):
        x, v, a = _profile_state(_linspace_at(q, num, duration, step), J, tau, xb, vb, ab)
        if not (np.isfinite(x) and np.isfinite(v) and np.isfinite(a)):
            return -1
        if _rate_exceeds(s0 + x, v, a, s_lo, h, count, table, n, bound):
            return 0
    return 1


@_jit
def _phase(t: float, tau: np.ndarray) -> int:
    """Return the phase :func:`_profile_state` evaluates at the clipped time ``t``."""
    k = 0
    for m in range(1, 7):
        if t >= tau[m]:
            k += 1
    return k


@_jit
def _cell(s: float, s_lo: float, h: float, count: int) -> int:
    """Return the rate table's cell of arc length ``s`` as ``_rate_exceeds`` finds it."""
    u = (s - s_lo) / h
    u = min(max(u, 0.0), count - 1.0)
    return min(int(u), count - 2)


@_jit
def _block_states(q0: int, q1: int, num: int, duration: float, step: float, J: np.ndarray,
                  tau: np.ndarray, xb: np.ndarray, vb: np.ndarray, ab: np.ndarray, s0: float
                  ) -> Tuple[bool, float, float, float, float, float, float]:
    """Bounds of the states of samples ``q0 .. q1 - 1`` (one phase), for the block tests.

    Returns ``(ok, v_lo, v_hi, a_lo, a_hi, s_a, s_z)``: the speeds (the
    ends and the vertex) and accelerations of the samples lie in ``[v_lo,
    v_hi]`` and ``[a_lo, a_hi]``, their arc lengths in ``[s_a, s_z]``, each
    padded by :data:`_PAD` of its terms' magnitudes for the rounding of a
    sample's own operations (see :func:`_block_below`). ``ok`` False where
    the samples span two phases, a bound is not finite or ``v_lo <= 0`` (the
    position need not grow): the samples must then be formed.
    """
    ta = min(max(_linspace_at(q0, num, duration, step), 0.0), tau[7])
    tb = min(max(_linspace_at(q1 - 1, num, duration, step), 0.0), tau[7])
    k = _phase(ta, tau)
    if _phase(tb, tau) != k:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    jk, a0, v0, x0 = J[k], ab[k], vb[k], xb[k]
    d0 = ta - tau[k]
    d1 = tb - tau[k]
    va = v0 + d0 * (a0 + 0.5 * jk * d0)
    vz = v0 + d1 * (a0 + 0.5 * jk * d1)
    xa = x0 + d0 * (v0 + d0 * (0.5 * a0 + jk * d0 / 6.0))
    xz = x0 + d1 * (v0 + d1 * (0.5 * a0 + jk * d1 / 6.0))
    v_lo = min(va, vz)
    v_hi = max(va, vz)
    if jk != 0.0:
        d_top = -a0 / jk
        if d0 < d_top and d_top < d1:
            v_top = v0 + d_top * (a0 + 0.5 * jk * d_top)
            v_lo = min(v_lo, v_top)
            v_hi = max(v_hi, v_top)
    dm = max(abs(d0), abs(d1))
    pad_v = _PAD * (abs(v0) + abs(a0) * dm + abs(jk) * dm * dm)
    pad_a = _PAD * (abs(a0) + abs(jk) * dm)
    pad_x = _PAD * (abs(x0) + abs(v0) * dm + abs(a0) * dm * dm + abs(jk) * dm * dm * dm)
    v_lo -= pad_v
    v_hi += pad_v
    a_lo = min(a0 + jk * d0, a0 + jk * d1) - pad_a
    a_hi = max(a0 + jk * d0, a0 + jk * d1) + pad_a
    s_a = s0 + (xa - pad_x)
    s_z = s0 + (xz + pad_x)
    ok = (v_lo > 0.0 and np.isfinite(v_hi) and np.isfinite(a_lo) and np.isfinite(a_hi)
          and np.isfinite(s_a) and np.isfinite(s_z))
    return ok, v_lo, v_hi, a_lo, a_hi, s_a, s_z


@_jit
def _block_below(q0: int, q1: int, num: int, duration: float, step: float, J: np.ndarray,
                 tau: np.ndarray, xb: np.ndarray, vb: np.ndarray, ab: np.ndarray, s0: float,
                 rate: Tuple[bool, float, float, int, np.ndarray, int], bound: float) -> bool:
    """Return True where every sample ``q0 .. q1 - 1`` provably has a ratio below ``bound``.

    The samples lie in one phase (else False): their times, phase offsets
    ``d`` and so their ``a`` (linear in ``d``) and ``v`` (quadratic: the
    ends and the vertex) are bounded by the block's ends, padded by
    :data:`_PAD` of the terms' magnitudes for the rounding of each sample's
    own operations; with ``v > 0`` the position grows, so the samples' arc
    lengths, and so their cells (``_rate_exceeds`` forms a cell monotonically
    from ``s``), lie between the ends'. Over those cells every tabulated
    term lies between its node values; the ratio's terms are bounded by
    interval products, and the block passes only if each bound, with a
    margin :data:`_MARGIN` of the terms' magnitudes (the lerps' and
    products' rounding), is below ``bound``. False (check every sample)
    wherever a value is not finite or the bound is not met.
    """
    _, s_lo, h, count, table, n = rate
    ok, v_lo, v_hi, a_lo, a_hi, s_a, s_z = _block_states(q0, q1, num, duration, step, J, tau,
                                                         xb, vb, ab, s0)
    if not ok:
        return False
    i_a = _cell(s_a, s_lo, h, count)
    i_z = _cell(s_z, s_lo, h, count)
    w_lo = v_lo * v_lo
    w_hi = v_hi * v_hi
    m = 2 * n + 1
    # The velocity term |v| c: c between its node values over the cells.
    c_abs = 0.0
    for i in range(i_a, i_z + 1):
        c = table[i, 2 * n]
        c_end = c + table[i, m + 2 * n]
        if not (np.isfinite(c) and np.isfinite(c_end)):
            return False  # (max would drop a NaN)
        c_abs = max(c_abs, abs(c), abs(c_end))
    if not v_hi * c_abs * (1.0 + _MARGIN) < bound:
        return False
    for jj in range(n):
        p_lo = np.inf
        p_hi = -np.inf
        q_lo = np.inf
        q_hi = -np.inf
        for i in range(i_a, i_z + 1):
            p = table[i, jj]
            p_end = p + table[i, m + jj]
            q = table[i, n + jj]
            q_end = q + table[i, m + n + jj]
            if not (np.isfinite(p_end) and np.isfinite(q_end)):
                return False  # (so are p and q)
            p_lo = min(p_lo, p, p_end)
            p_hi = max(p_hi, p, p_end)
            q_lo = min(q_lo, q, q_end)
            q_hi = max(q_hi, q, q_end)
        # Interval products p a and q v^2 (v^2 > 0), their sum's largest magnitude.
        pa_lo = min(p_lo * a_lo, p_lo * a_hi, p_hi * a_lo, p_hi * a_hi)
        pa_hi = max(p_lo * a_lo, p_lo * a_hi, p_hi * a_lo, p_hi * a_hi)
        qw_lo = min(q_lo * w_lo, q_lo * w_hi)
        qw_hi = max(q_hi * w_lo, q_hi * w_hi)
        low, high = pa_lo + qw_lo, pa_hi + qw_hi
        if not (np.isfinite(low) and np.isfinite(high)):
            return False
        top = max(abs(low), abs(high))
        size = max(abs(p_lo), abs(p_hi)) * max(abs(a_lo), abs(a_hi)) \
            + max(abs(q_lo), abs(q_hi)) * w_hi
        if not top + _MARGIN * size < bound:
            return False
    return True


@_jit
def _attempt(cruise: float, dense: bool, length: float, vs: float, ve: float, a: float,
             s0: float, v_off: float, xp: np.ndarray, fp: np.ndarray,
             rate: Tuple[bool, float, float, int, np.ndarray, int],
             constants: Tuple[float, ...], samples: int, T: np.ndarray,
             work: np.ndarray) -> Tuple[int, int, float, float]:
    """``attempt`` of ``bla_segment_planner``: plan at ``cruise`` and check it.

    ``T`` (7,) receives the durations. Returns ``(status, kind, a_acc,
    a_dec)``: status 1 kept, 0 not, -1 Python must decide.
    """
    j_max, tol, end_tol, closure = constants[3], constants[4], constants[9], constants[10]
    v_cap = 1e-9 if 1e-9 > cruise else cruise  # max(cruise, 1e-9)
    status, kind, a_acc, a_dec = _candidate(length, vs, ve, v_cap, a, j_max, tol, end_tol, T)
    if status != 1:
        return status, kind, a_acc, a_dec
    # SymmetricCandidate: a block that does not close raises (the profile's validation).
    for first, last, mag in ((0, 2, a_acc), (4, 6, a_dec)):
        rise = ((1.0 if first == 0 else -1.0) * mag / T[first]) * T[first] \
            if T[first] > 0.0 else 0.0
        fall = ((-1.0 if first == 0 else 1.0) * mag / T[last]) * T[last] \
            if T[last] > 0.0 else 0.0
        if abs(rise + fall) > closure * max(abs(rise), abs(fall)):
            return -1, kind, a_acc, a_dec
    passed = _under_limit(T, a_acc, a_dec, vs, dense, s0, v_off, xp, fp, rate, constants,
                          samples, work)
    return passed, kind, a_acc, a_dec


@_jit
def _bisect(dense: bool, hi: float, lo: float, floor: float, steps: int, length: float,
            vs: float, ve: float, a: float, s0: float, v_off: float, xp: np.ndarray,
            fp: np.ndarray, rate: Tuple[bool, float, float, int, np.ndarray, int],
            constants: Tuple[float, ...], samples: int, T: np.ndarray, best: np.ndarray,
            work: np.ndarray) -> Tuple[int, float]:
    """``bisect`` of ``bla_segment_planner``: the largest cruise in ``[lo, hi]`` that passes.

    ``best`` (10,) receives the kept candidate: kind, a_acc, a_dec and its
    durations. Returns ``(status, cruise)``: status 1 found, 0 not even
    ``lo``, -1 Python must decide.
    """
    status, kind, a_acc, a_dec = _attempt(hi, dense, length, vs, ve, a, s0, v_off, xp, fp,
                                          rate, constants, samples, T, work)
    if status != 0:
        _keep(best, kind, a_acc, a_dec, T)
        return status, hi
    status, kind, a_acc, a_dec = _attempt(floor, dense, length, vs, ve, a, s0, v_off, xp, fp,
                                          rate, constants, samples, T, work)
    cruise = lo
    if status != 1:
        return status, lo
    _keep(best, kind, a_acc, a_dec, T)
    for _ in range(steps):
        mid = 0.5 * (cruise + hi)
        status, kind, a_acc, a_dec = _attempt(mid, dense, length, vs, ve, a, s0, v_off, xp,
                                              fp, rate, constants, samples, T, work)
        if status < 0:
            return -1, cruise
        if status == 0:
            hi = mid
        else:
            _keep(best, kind, a_acc, a_dec, T)
            cruise = mid
    return 1, cruise


@_jit
def _keep(best: np.ndarray, kind: int, a_acc: float, a_dec: float, T: np.ndarray) -> None:
    """Store a kept candidate in ``best`` (10,): kind, a_acc, a_dec, durations (7)."""
    best[0] = kind
    best[1] = a_acc
    best[2] = a_dec
    for k in range(7):
        best[3 + k] = T[k]


@_jit
def bla_plan_loop(length: float, vs: float, ve: float, lo: float, floor: float,
                  accelerations: np.ndarray, steps: int, samples: int, s0: float, v_off: float,
                  xp: np.ndarray, fp: np.ndarray,
                  rate: Tuple[bool, float, float, int, np.ndarray, int],
                  constants: Tuple[float, ...], out: np.ndarray) -> int:
    """``plan_segment`` of ``bla_segment_planner`` in one call (same operations).

    Parameters
    ----------
    length : float
        Segment length (m).
    vs, ve : float
        ``min(v_start, v_max)``, ``min(v_end, v_max)`` (m/s).
    lo, floor : float
        ``max(vs, ve)`` and the bisection's lowest cruise speed (m/s), as
        Python forms them.
    accelerations : numpy.ndarray
        (K,) the acceleration of each try, ``a * 0.5 ** k`` (m/s^2).
    steps, samples : int
        Bisection steps; time samples of a check (>= 2).
    s0 : float
        The segment's start arc length (m).
    v_off, xp, fp : float, numpy.ndarray
        The speed limit ``numpy.interp(v_off + s, xp, fp)`` (m, m/s),
        ``xp`` strictly increasing.
    rate : tuple
        ``(has_rate, s_lo, h, count, table, n)``: the joint constraint's
        rate table (``has_rate`` False: no joint check, no dense re-check).
    constants : tuple of float
        ``(v_max, rel, slack, j_max, tol, coarse_bound, dense_bound,
        quarter_spacing, max_samples, end_tol, closure)``: the speed cap
        (m/s), the speed test's factor and slack, the jerk limit (m/s^3),
        the limit check's relative tolerance, the joint ratio bounds, the
        dense samples' spacing (m) and largest count, the end-speed
        tolerance and the block-closure tolerance.
    out : numpy.ndarray
        (13,) receives the kept cruise speed (m/s), the index of the
        acceleration it was kept at, whether the dense bisection ran (1.0)
        at it, then kind (:data:`TYPE_1`, :data:`TYPE_2_1`), a_acc, a_dec
        and the fitted durations (7).

    Returns
    -------
    int
        1 planned, 0 no cruise speed fits at any acceleration, -1 the plan
        is left to Python.
    """
    if samples < 2:
        return -1
    T = np.empty(7)
    work = np.empty((5, 8))
    best = out[3:]
    has_rate = rate[0]
    for k in range(accelerations.shape[0]):
        a = accelerations[k]
        out[2] = 0.0
        # Bisect with the cheap check, then check the result densely; only if
        # that fails bisect again below it with dense checks.
        status, cruise = _bisect(False, constants[0], lo, floor, steps, length, vs, ve, a, s0,
                                 v_off, xp, fp, rate, constants, samples, T, best, work)
        if status < 0:
            return -1
        if status == 1 and has_rate:
            for m in range(7):
                T[m] = best[3 + m]
            again = _under_limit(T, best[1], best[2], vs, True, s0, v_off, xp, fp, rate,
                                 constants, samples, work)
            if again < 0:
                return -1
            if again == 0:
                out[2] = 1.0
                status, cruise = _bisect(True, cruise, lo, floor, steps, length, vs, ve, a,
                                         s0, v_off, xp, fp, rate, constants, samples, T,
                                         best, work)
                if status < 0:
                    return -1
        if status == 1:
            out[0] = cruise
            out[1] = k
            return 1
    return 0


def warm_up() -> None:
    """Load (or compile) the loop with the argument types the planner passes."""
    nodes = np.array([0.0, 1.0])
    nodes.setflags(write=False)  # InterpolatedSpeedLimit's arrays are read-only
    table = np.zeros((1, 6))
    table.setflags(write=False)  # the planner's rate tables are read-only
    constants = (1.0, 1.0, 0.0, 1.0, 1e-9, 0.995, 0.999, 1e-5, 400000.0, 1e-9, 1e-9)
    bla_plan_loop(0.5, 0.0, 0.0, 0.0, 1e-3, np.ones(1), 2, 4, 0.0, 0.0, nodes, nodes,
                  (True, 0.0, 1.0, 2, table, 1), constants, np.empty(OUT_SIZE))
