"""Compiled (numba) set-up passes of a TOAS plan.

:func:`toas_planner.planner.segmentation.subdivide` walks every sample of
the VLC in Python (6 600-20 700 samples on the suite's long paths, once per
plan and piece). :func:`subdivide_loop` is that walk with the same
floating-point operations in the same order (the comparisons, ``min`` and
``max`` as Python takes them, the jerk-limited distance of
:func:`toas_planner.planner.boundary_scan.speed_change_distance` with
``a_max ** 2 / j_max`` and ``a_max / j_max`` formed by the caller as
Python forms them), so its boundaries are equal bit for bit (tested). :func:`rows_within_loop`
is the joint-limit check of the braking blocks of
:func:`toas_planner.planner.boundary_scan.approach_speed` (up to 15 x 64
samples, ~14 times per call; a tenth of a plan of a path with many pieces,
the suite's long_01), without the (K, n) arrays between its steps;
:func:`braking_rows_within_loop` forms those blocks' samples too (but for
their cubes) and checks them by it.
:func:`envelope_binds_loop` answers the envelope test of the split
boundaries (:func:`toas_planner.planner.toas._drop_envelope_bound`, some
700 tests on a long path) without forming the envelope cap itself.
:func:`split_at_dips_loop` is the walk of
:func:`toas_planner.planner.toas.split_at_dips` (its single-peak envelope
times summed as numpy sums, :func:`_pairwise_sum`).

numba is a pinned dependency; import this module only where it is installed
(:data:`toas_planner.scurve.tables.HAVE_NUMBA`). It calls only the jitted
functions it defines (numba's on-disk cache keys a function on its own file).
"""

import math
from typing import Any

import numba
import numpy as np

from toas_planner.arrays import readonly_view

#: IEEE arithmetic as numpy does it (no ZeroDivisionError, no fast-math).
_jit: Any = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def subdivide_loop(s: np.ndarray, v_lim: np.ndarray, bounds: np.ndarray, v_bounds: np.ndarray,
                   first: np.ndarray, stop: np.ndarray, grow: float, a_max: float,
                   j_max: float, short_dv: float, a_over_j: float,
                   out: np.ndarray) -> int:  # pragma: no cover - compiled
    """Fill ``out`` with the boundaries of ``subdivide``; return how many.

    Parameters
    ----------
    s, v_lim : numpy.ndarray
        (N,) the speed limit on a non-decreasing arc-length grid (m, m/s).
    bounds : numpy.ndarray
        (M+1,) the boundaries to keep (m), increasing, none NaN.
    v_bounds : numpy.ndarray
        (M+1,) ``np.interp(bounds, s, v_lim)`` (m/s).
    first, stop : numpy.ndarray
        (M,) int: the samples strictly inside segment ``i`` are
        ``first[i] <= k < stop[i]``.
    grow : float
        ``1.0 + ratio``.
    a_max, j_max : float
        Path acceleration (m/s^2) and jerk (m/s^3) bounds.
    short_dv, a_over_j : float
        ``a_max ** 2 / j_max`` (m/s) and ``a_max / j_max`` (s), as Python forms them.
    out : numpy.ndarray
        (N + M + 1,) filled in place with the boundaries (m).

    Returns
    -------
    int
        How many of ``out``'s leading entries are the boundaries, increasing.
    """
    n = 0
    out[n] = bounds[0]
    n += 1
    for i in range(bounds.shape[0] - 1):
        last = bounds[i]
        lo = v_bounds[i]
        hi = lo
        for k in range(first[i], stop[i]):
            v = v_lim[k]
            # Python's min(lo, v) and max(hi, v): the first unless the second is beyond it.
            if v < lo:
                lo = v
            if v > hi:
                hi = v
            fell = v * grow < hi
            ref = hi if fell else lo
            if not (fell or v > grow * lo):
                continue
            # boundary_scan._speed_change_distance_float(ref, v, a_max, j_max)
            dv = abs(v - ref)
            if dv <= short_dv:
                dist = (ref + v) * math.sqrt(dv / j_max)
            else:
                dist = 0.5 * (ref + v) * (dv / a_max + a_over_j)
            if s[k] - last >= dist:
                last = s[k]
                out[n] = last
                n += 1
                lo = v
                hi = v
        out[n] = bounds[i + 1]
        n += 1
    return n


def subdivide(s: np.ndarray, v_lim: np.ndarray, boundaries_s: np.ndarray, ratio: float,
              a_max: float, j_max: float) -> np.ndarray:
    """Return :func:`~toas_planner.planner.segmentation.subdivide` by :func:`subdivide_loop`.

    Parameters
    ----------
    s, v_lim : numpy.ndarray
        (N,) float, ``s`` non-decreasing without NaN (m, m/s).
    boundaries_s : numpy.ndarray
        (M+1,) float, increasing, none NaN (m).
    ratio, a_max, j_max : float
        As the Python function's (validated by it).

    Returns
    -------
    numpy.ndarray
        (M'+1,) the boundaries (m).
    """
    bounds = readonly_view(boundaries_s)
    first = np.searchsorted(s, bounds[:-1], side="right")
    stop = np.maximum(first, np.searchsorted(s, bounds[1:], side="left"))
    v_bounds = readonly_view(np.interp(bounds, s, v_lim))
    out = np.empty(s.size + bounds.size)
    af, jf = float(a_max), float(j_max)
    n = subdivide_loop(readonly_view(s), readonly_view(v_lim), bounds, v_bounds,
                       first.astype(np.int64), stop.astype(np.int64), 1.0 + float(ratio), af,
                       jf, af ** 2 / jf, af / jf, out)
    return out[:n].copy()


@_jit
def _first_node_above(nodes: np.ndarray, x: float, guess: int) -> int:  # pragma: no cover
    """Return the index of the first node > ``x`` (numpy's ``searchsorted(side="right")``).

    :func:`toas_planner.kinematics.compiled._first_node_above`, written out
    here (a compiled loop calls only the jitted functions of its own file):
    ``guess`` and the node after it are checked first, else the index is
    bisected; the index is the same either way.
    """
    m = nodes.shape[0]
    if (guess == 0 or nodes[guess - 1] <= x) and (guess == m or nodes[guess] > x):
        return guess
    if guess < m and nodes[guess] <= x and (guess + 1 == m or nodes[guess + 1] > x):
        return guess + 1
    lo, hi = 0, m
    while lo < hi:
        mid = (lo + hi) >> 1
        if nodes[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_jit
def rows_within_loop(nodes: np.ndarray, coefs1: np.ndarray, coefs2: np.ndarray, s_lo: float,
                     s_hi: float, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray,
                     qd_lim: np.ndarray, qdd_lim: np.ndarray, limit: float,
                     out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Set ``out[r]``: every sample of row ``r`` within ``limit`` of the joint limits.

    The joint ratios of :func:`toas_planner.planner.repair.joint_ratio`
    (``|q' sd| / qd_lim`` and ``|q' sdd + q'' sd^2| / qdd_lim`` per joint,
    ``s`` clipped to ``[s_lo, s_hi]``, q' and q'' by Horner's scheme as
    :func:`toas_planner.kinematics.compiled.horner_loop` evaluates them: the
    same operations in the same order), a row stopping at its first sample
    and joint not ``<= limit`` (NaN included): ``np.all(ratio <= limit,
    axis=1)`` of the (R, K) ratios.

    Parameters
    ----------
    nodes : numpy.ndarray
        (M,) the joint path's strictly increasing nodes (m).
    coefs1, coefs2 : numpy.ndarray
        (M - 1, d, n) power-basis coefficients of q' (rad/m) and q''
        (rad/m^2) per interval.
    s_lo, s_hi : float
        The joint path's first and last node (m).
    s, sd, sdd : numpy.ndarray
        (R, K) finite samples: arc length (m), speed (m/s), acceleration (m/s^2).
    qd_lim, qdd_lim : numpy.ndarray
        (n,) joint velocity (rad/s) and acceleration (rad/s^2) limits.
    limit : float
        Largest admissible ratio.
    out : numpy.ndarray
        (R,) bool, filled in place.
    """
    m_nodes = nodes.shape[0]
    d1 = coefs1.shape[1]
    d2 = coefs2.shape[1]
    n = coefs1.shape[2]
    guess = 0
    for r in range(s.shape[0]):
        ok = True
        for k in range(s.shape[1]):
            x = s[r, k]
            # The same as np.clip(x, s_lo, s_hi) for s_lo <= s_hi and a finite x.
            if x > s_hi:
                x = s_hi
            if x < s_lo:
                x = s_lo
            guess = _first_node_above(nodes, x, guess)
            i = min(max(guess - 1, 0), m_nodes - 2)
            sigma = x - nodes[i]
            v = sd[r, k]
            acc_path = sdd[r, k]
            v2 = v * v
            for c in range(n):
                q1 = coefs1[i, d1 - 1, c]
                for j in range(d1 - 2, -1, -1):
                    q1 = q1 * sigma
                    q1 = q1 + coefs1[i, j, c]
                q2 = coefs2[i, d2 - 1, c]
                for j in range(d2 - 2, -1, -1):
                    q2 = q2 * sigma
                    q2 = q2 + coefs2[i, j, c]
                vel = abs(q1 * v) / qd_lim[c]
                acc = abs(q1 * acc_path + q2 * v2) / qdd_lim[c]
                if not (vel <= limit and acc <= limit):
                    ok = False
                    break
            if not ok:
                break
        out[r] = ok


@_jit
def braking_rows_within_loop(v0: np.ndarray, a_pk: np.ndarray, t_ramp: np.ndarray,
                             t_flat: np.ndarray, j: np.ndarray, cube1: np.ndarray,
                             cube3: np.ndarray, u1: np.ndarray, u2: np.ndarray, u3: np.ndarray,
                             s_end: float, nodes: np.ndarray, coefs1: np.ndarray,
                             coefs2: np.ndarray, s_lo: float, s_hi: float, qd_lim: np.ndarray,
                             qdd_lim: np.ndarray, limit: float,
                             out: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Set ``out[r]``: braking block ``r`` ending at ``s_end`` within ``limit`` of the joints.

    The samples of :func:`toas_planner.planner.boundary_scan.braking_block`
    (the same operations in the same order; its cubes ``t ** 3`` of the
    two ramps' sample times are numpy's, formed by the caller: numpy picks
    its ``power`` kernel by the CPU), placed to end at ``s_end`` as
    :func:`~toas_planner.planner.boundary_scan.approach_speed` places them,
    then :func:`rows_within_loop` on them: the answer of ``rows_fit`` there.

    Parameters
    ----------
    v0, a_pk, t_ramp, t_flat, j : numpy.ndarray
        (R,) per block: start speed (m/s), peak deceleration (m/s^2), ramp
        time (s), plateau time (s, ``np.maximum(., 0.0)`` taken) and jerk
        (m/s^3), as ``braking_block`` forms them.
    cube1, cube3 : numpy.ndarray
        (R, K1), (R, K3) ``(t_ramp[:, None] * u1) ** 3`` and ``(t_ramp[:, None] * u3) ** 3``.
    u1, u2, u3 : numpy.ndarray
        (K1,), (K2,), (K3,) the unit grids of the two ramps and the plateau
        (``np.linspace(0, 1, k)``).
    s_end : float
        Where every block ends (m).
    nodes, coefs1, coefs2, s_lo, s_hi, qd_lim, qdd_lim, limit
        As for :func:`rows_within_loop`.
    out : numpy.ndarray
        (R,) bool, filled in place.

    Returns
    -------
    bool
        False (``out`` not filled) where a sample is not finite: the caller
        then checks the blocks by the numpy ratios, as ``rows_fit`` does.
    """
    rows = v0.shape[0]
    k1, k2, k3 = u1.shape[0], u2.shape[0], u3.shape[0]
    k = k1 + k2 + k3
    x = np.empty((rows, k))
    v = np.empty((rows, k))
    a = np.empty((rows, k))
    for r in range(rows):
        v0c, a_c, j_c, t_r, t_f = v0[r], a_pk[r], j[r], t_ramp[r], t_flat[r]
        half_j = 0.5 * j_c
        half_a = 0.5 * a_c
        neg_j = -j_c
        neg_a = -a_c
        for c in range(k1):
            t1 = t_r * u1[c]
            x[r, c] = v0c * t1 - j_c * cube1[r, c] / 6.0
            v[r, c] = v0c - half_j * (t1 * t1)
            a[r, c] = neg_j * t1
        va, xa = v[r, k1 - 1], x[r, k1 - 1]
        for c in range(k2):
            t2 = t_f * u2[c]
            x[r, k1 + c] = xa + va * t2 - half_a * (t2 * t2)
            v[r, k1 + c] = va - a_c * t2
            a[r, k1 + c] = neg_a
        vb, xb = v[r, k1 + k2 - 1], x[r, k1 + k2 - 1]
        for c in range(k3):
            t3 = t_r * u3[c]
            x[r, k1 + k2 + c] = xb + vb * t3 - half_a * (t3 * t3) + j_c * cube3[r, c] / 6.0
            v[r, k1 + k2 + c] = vb - a_c * t3 + half_j * (t3 * t3)
            a[r, k1 + k2 + c] = neg_a + j_c * t3
        start = s_end - x[r, k - 1]
        for c in range(k):
            # np.maximum(v, 0.0): a NaN stays NaN.
            if v[r, c] < 0.0:
                v[r, c] = 0.0
            x[r, c] = start + x[r, c]
            if not (np.isfinite(x[r, c]) and np.isfinite(v[r, c]) and np.isfinite(a[r, c])):
                return False
    rows_within_loop(nodes, coefs1, coefs2, s_lo, s_hi, x, v, a, qd_lim, qdd_lim, limit, out)
    return True


@_jit
def _change_distance(v0: float, v1: float, a_max: float, j_max: float, short_dv: float,
                     a_over_j: float) -> float:  # pragma: no cover - compiled
    """``speed_change_distance(v0, v1, a_max, j_max)`` on floats.

    :func:`toas_planner.scurve.compiled._change_distance`, written out here
    (a compiled loop calls only the jitted functions of its own file);
    ``short_dv`` and ``a_over_j`` are ``a_max ** 2 / j_max`` and ``a_max /
    j_max`` as the caller forms them.
    """
    dv = abs(v1 - v0)
    if dv <= short_dv:
        return (v0 + v1) * np.sqrt(dv / j_max)
    return 0.5 * (v0 + v1) * (dv / a_max + a_over_j)


@_jit
def _reach_bisect(v0: float, lo: float, hi: float, a_max: float, j_max: float,
                  short_dv: float, a_over_j: float, distance: float, steps: int,
                  stop_at: float) -> float:  # pragma: no cover - compiled
    """:func:`toas_planner.scurve.compiled._reach_bisect`, written out here.

    ``steps`` halvings of ``[lo, hi]`` at most, stopping once the midpoint
    no longer moves or the lower end reaches ``stop_at``; returns the lower
    end.
    """
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo_was, hi_was = lo, hi
        if _change_distance(v0, mid, a_max, j_max, short_dv, a_over_j) <= distance:
            lo = mid
        else:
            hi = mid
        if mid == lo_was or mid == hi_was or lo >= stop_at:
            break
    return lo


@_jit
def envelope_binds_loop(x: float, s: np.ndarray, v: np.ndarray, reach: float, a_max: float,
                        j_max: float, short_dv: float, a_over_j: float, steps: int,
                        floor: float) -> bool:  # pragma: no cover - compiled
    """Return whether the envelope cap at ``x`` of the samples within ``reach`` is ``>= floor``.

    ``envelope_cap(x, s[near], v[near], a_max, j_max) >= floor`` with
    ``near = |s - x| <= reach`` (the test of
    :func:`toas_planner.planner.toas._drop_envelope_bound`), without the cap
    itself. The cap is the least over the samples of a bisection from the
    sample's limit (``toas_planner.scurve.compiled.envelope_cap_loop``, its
    operations); here a sample whose limit is not below ``floor`` is skipped
    (its bisection only rises from there), every other bisection stops once
    its lower end reaches ``floor`` (one that ends below it never does: its
    lower end only rises to its result), and the first result below
    ``floor`` (or NaN, which the comparison fails) answers False. On a
    non-decreasing ``s`` the samples within reach are one run, found from
    ``x`` outwards (``|s - x|`` does not fall away from ``x``).

    Parameters
    ----------
    x : float
        Where the cap is taken (m).
    s, v : numpy.ndarray
        (N,) non-decreasing sample positions (m) and their limits (m/s).
    reach : float
        Half-width of the samples taken (m).
    a_max, j_max : float
        Acceleration (m/s^2) and jerk (m/s^3) bounds.
    short_dv, a_over_j : float
        ``a_max ** 2 / j_max`` and ``a_max / j_max`` as the caller forms them.
    steps : int
        Bisection steps.
    floor : float
        The bound the cap is compared with (m/s), not NaN.

    Returns
    -------
    bool
        True where the cap is at least ``floor``.
    """
    count = s.shape[0]
    lo_i, hi_i = 0, count
    while lo_i < hi_i:
        mid_i = (lo_i + hi_i) >> 1
        if s[mid_i] < x:
            lo_i = mid_i + 1
        else:
            hi_i = mid_i
    left, right = lo_i - 1, lo_i
    while True:
        take_left = left >= 0 and abs(s[left] - x) <= reach
        take_right = right < count and abs(s[right] - x) <= reach
        if take_left:
            k = left
            left -= 1
        elif take_right:
            k = right
            right += 1
        else:
            return True
        v1 = v[k]
        if v1 >= floor:
            continue
        d = abs(s[k] - x)
        lo = _reach_bisect(v1, v1, np.sqrt(v1 * v1 + 2.0 * a_max * d) + 1e-12, a_max, j_max,
                           short_dv, a_over_j, d, steps, floor)
        if not lo >= floor:
            return False


@_jit
def _block_sum(a: np.ndarray, lo: int, n: int) -> float:  # pragma: no cover - compiled
    """Return numpy's pairwise sum of a block of at most 128 terms ``a[lo:lo + n]``.

    Below 8 terms in order from 0.0; else in eight running sums combined as
    ``((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))``, the rest added in
    order.
    """
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    stop = n - n % 8
    while i < stop:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@_jit
def _pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:  # pragma: no cover - compiled
    """Return numpy's sum of ``a[lo:lo + n]`` (a contiguous float64 array), bit for bit.

    numpy's pairwise summation of an add reduction: blocks of at most 128
    terms by :func:`_block_sum`; a longer run is split in two (the first
    part a multiple of 8, about half) and the two sums added, left plus
    right (tested against ``np.sum`` on seeded arrays of every size up to
    600 and larger ones). The halving runs on an explicit stack: numba's
    on-disk cache does not load a recursive function safely.
    """
    if n <= 128:
        return _block_sum(a, lo, n)
    f_lo = np.empty(64, dtype=np.int64)
    f_n = np.empty(64, dtype=np.int64)
    f_state = np.empty(64, dtype=np.int64)
    f_left = np.empty(64)
    f_lo[0], f_n[0], f_state[0] = lo, n, 0
    sp = 1
    result = 0.0
    while sp > 0:
        t = sp - 1
        nn = f_n[t]
        if nn <= 128:
            result = _block_sum(a, f_lo[t], nn)
            sp -= 1
            continue
        n2 = nn // 2
        n2 -= n2 % 8
        if f_state[t] == 0:  # the left part first
            f_state[t] = 1
            f_lo[sp], f_n[sp], f_state[sp] = f_lo[t], n2, 0
            sp += 1
        elif f_state[t] == 1:  # its sum kept, then the right part
            f_left[t] = result
            f_state[t] = 2
            f_lo[sp], f_n[sp], f_state[sp] = f_lo[t] + n2, nn - n2, 0
            sp += 1
        else:
            result = f_left[t] + result
            sp -= 1
    return result


@_jit
def _unimodal_time(s: np.ndarray, v: np.ndarray, lo: int, hi: int,
                   terms: np.ndarray) -> float:  # pragma: no cover - compiled
    """``toas._unimodal_time(s[lo:hi], v[lo:hi])``, its operations in its order.

    The peak at the first largest ``v``; the running minima towards it from
    either end; ``0.5 * (inv[k + 1] + inv[k]) * (s[k + 1] - s[k])`` with
    ``inv = 1 / max(u, 1e-12)``; numpy's sum of those (``terms`` is scratch
    of at least ``hi - lo - 1``). ``v`` holds no NaN.
    """
    p = lo
    for k in range(lo + 1, hi):
        if v[k] > v[p]:
            p = k
    # u[k] for k <= p: min(v[k..p]); for k >= p: min(v[p..k]); inv as it goes.
    run = v[p]
    inv_next = 1.0 / (run if run > 1e-12 else 1e-12)
    for k in range(p - 1, lo - 1, -1):
        if v[k] < run:
            run = v[k]
        inv_k = 1.0 / (run if run > 1e-12 else 1e-12)
        terms[k - lo] = 0.5 * (inv_next + inv_k) * (s[k + 1] - s[k])
        inv_next = inv_k
    run = v[p]
    inv_prev = 1.0 / (run if run > 1e-12 else 1e-12)
    for k in range(p + 1, hi):
        if v[k] < run:
            run = v[k]
        inv_k = 1.0 / (run if run > 1e-12 else 1e-12)
        terms[k - 1 - lo] = 0.5 * (inv_k + inv_prev) * (s[k] - s[k - 1])
        inv_prev = inv_k
    return _pairwise_sum(terms, 0, hi - lo - 1)


@_jit
def split_at_dips_loop(s: np.ndarray, v: np.ndarray, bounds: np.ndarray,
                       v_bounds: np.ndarray, gain: float, rise: float,
                       out: np.ndarray) -> int:  # pragma: no cover - compiled
    """Fill ``out`` with the boundaries of ``toas.split_at_dips``; return how many.

    The Python function's segments in its order (a split segment's left
    part first), each with its samples strictly inside, its envelope times
    (:func:`_unimodal_time`) and its candidates (local minima the limit
    rises from by ``rise`` on both sides), the first largest gain above the
    threshold splitting it. A segment end's limit is ``v_bounds`` for the
    given boundaries and the sample's own for a split (``np.interp`` at a
    node is the node's value).

    Parameters
    ----------
    s, v : numpy.ndarray
        (N,) the limit on a strictly increasing grid (m, m/s), no NaN.
    bounds, v_bounds : numpy.ndarray
        (M+1,) the boundaries to keep (m), increasing, and
        ``np.interp(bounds, s, v)`` (m/s).
    gain : float
        Smallest relative gain that splits.
    rise : float
        ``1.0 + depth``.
    out : numpy.ndarray
        (N + M + 1,) filled in place with the boundaries (m).

    Returns
    -------
    int
        How many of ``out``'s leading entries are the boundaries, increasing.
    """
    n_s = s.shape[0]
    ss = np.empty(n_s + 2)
    vv = np.empty(n_s + 2)
    terms = np.empty(n_s + 2)
    left = np.empty(n_s + 2)
    right = np.empty(n_s + 2)
    # The segments still to do, the next on top: (a, v(a), c, v(c), threshold).
    todo = np.empty((n_s + bounds.shape[0] + 2, 5))
    top = 0
    for i in range(bounds.shape[0] - 2, -1, -1):
        todo[top, 0], todo[top, 1] = bounds[i], v_bounds[i]
        todo[top, 2], todo[top, 3] = bounds[i + 1], v_bounds[i + 1]
        todo[top, 4] = np.nan  # no threshold yet
        top += 1
    n = 0
    out[n] = bounds[0]
    n += 1
    while top > 0:
        top -= 1
        a, va, c, vc, threshold = (todo[top, 0], todo[top, 1], todo[top, 2], todo[top, 3],
                                   todo[top, 4])
        # The samples with a < s < c.
        lo_i, hi_i = 0, n_s
        while lo_i < hi_i:
            mid = (lo_i + hi_i) >> 1
            if s[mid] <= a:
                lo_i = mid + 1
            else:
                hi_i = mid
        first = lo_i
        lo_i, hi_i = first, n_s
        while lo_i < hi_i:
            mid = (lo_i + hi_i) >> 1
            if s[mid] < c:
                lo_i = mid + 1
            else:
                hi_i = mid
        count = lo_i - first
        if count < 3:
            out[n] = c
            n += 1
            continue
        m = count + 2
        ss[0], vv[0] = a, va
        for k in range(count):
            ss[k + 1] = s[first + k]
            vv[k + 1] = v[first + k]
        ss[m - 1], vv[m - 1] = c, vc
        whole = _unimodal_time(ss, vv, 0, m, terms)
        if threshold != threshold:
            threshold = gain * whole
        left[0] = vv[0]
        for k in range(1, m):
            left[k] = vv[k] if vv[k] > left[k - 1] else left[k - 1]
        right[m - 1] = vv[m - 1]
        for k in range(m - 2, -1, -1):
            right[k] = vv[k] if vv[k] > right[k + 1] else right[k + 1]
        best = -1
        best_gain = threshold
        for k in range(1, m - 1):
            if not (vv[k] <= vv[k - 1] and vv[k] <= vv[k + 1]):
                continue
            rises = rise * vv[k]
            if not (left[k] > rises and right[k] > rises):
                continue
            split = (_unimodal_time(ss, vv, 0, k + 1, terms)
                     + _unimodal_time(ss, vv, k, m, terms))
            if whole - split > best_gain:
                best, best_gain = k, whole - split
        if best < 0:
            out[n] = c
            n += 1
            continue
        # The right part below the left one: the left is done first.
        todo[top, 0], todo[top, 1], todo[top, 2], todo[top, 3] = ss[best], vv[best], c, vc
        todo[top, 4] = threshold
        todo[top + 1, 0], todo[top + 1, 1] = a, va
        todo[top + 1, 2], todo[top + 1, 3] = ss[best], vv[best]
        todo[top + 1, 4] = threshold
        top += 2
    return n


def warm_up() -> None:
    """Load (or compile) the loops with the argument types a plan passes."""
    grid = readonly_view(np.array([0.0, 0.5, 1.0]))
    ends = readonly_view(np.array([0.0, 1.0]))
    index = np.zeros(1, dtype=np.int64)
    subdivide_loop(grid, grid, ends, ends, index, index, 1.1, 1.0, 10.0, 0.1, 0.1,
                   np.empty(5))
    nodes = readonly_view(np.array([0.0, 1.0]))
    coefs = readonly_view(np.zeros((1, 2, 1)))
    rows = readonly_view(np.zeros((1, 2)))
    one = readonly_view(np.ones(1))
    rows_within_loop(nodes, coefs, coefs, 0.0, 1.0, rows, rows, rows, one, one, 1.0,
                     np.empty(1, dtype=np.bool_))
    # The blocks' own arrays are formed per step (writable), the unit grids are shared.
    block, cube = np.ones(1), np.zeros((1, 2))
    braking_rows_within_loop(block, block, block, block, block, cube, cube, ends, ends, ends,
                             1.0, nodes, coefs, coefs, 0.0, 1.0, one, one, 1.0,
                             np.empty(1, dtype=np.bool_))
    envelope_binds_loop(0.5, grid, grid, 1.0, 1.0, 10.0, 0.1, 0.1, 60, 0.1)
    split_at_dips_loop(grid, grid, ends, ends, 0.02, 1.1, np.empty(5))
