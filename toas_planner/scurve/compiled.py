"""Compiled (numba) loops of the sampled checks; import only where numba is installed.

Each loop does the floating-point operations of its numpy reference in the
same order, so results are equal bit for bit (tested):

* :func:`rate_ratio_loop` -- :meth:`JointRateConstraint.__call__
  <toas_planner.planner.joint_constraint.JointRateConstraint.__call__>`
  on a :class:`~toas_planner.scurve.tables.RateTable`.
* :func:`feasible_loop` -- :func:`toas_planner.scurve.candidates.feasible_candidates`
  with its sampled part (:func:`~toas_planner.scurve.candidates.velocity_limit_ok`):
  the bounds, the jerks, the profile states of
  :func:`~toas_planner.scurve.profile.evaluate_in_phases`, the speed limit
  by ``numpy.interp`` and the rate table, per candidate, with an exit at
  its first violation.
* :func:`dense_bad_loop` -- :func:`toas_planner.scurve.candidates.velocity_violations`;
  :func:`dense_scan_loop` -- the same with its sample times formed in the loop
  (the dense check of ``asymmetric._dense_violations``); blocks of samples
  that a bound shows free of violations are passed unformed (the same
  violating times in the same order; ``DENSE_BLOCK = 0``: every sample).
* :func:`speed_check_loop`, :func:`rate_check_loop` -- the two sampled tests of
  :func:`toas_planner.planner.bla._under_limit`.
* :func:`fit_type1_loop` -- :func:`toas_planner.scurve.candidates.fit_candidates`
  of Type 1.
* :func:`family_type1_loop` -- :func:`toas_planner.scurve.time_optimal.family_durations`
  of Type 1.
* :func:`family_skewed_type1_loop` --
  :func:`toas_planner.scurve.time_optimal.skewed_family_durations` of Type 1.
* :func:`symmetric_type1_loop` -- :func:`toas_planner.scurve.symmetric.plan_symmetric_candidate`
  of Type 1 (the time-optimal member and its fit; the loops above).
* :func:`seed_grid_type1_loop` -- the seed grid bisection of the segment search for
  Type 1 families, symmetric or skewed (the fit and check loops above).
* :func:`family_type21_loop`, :func:`fit_type21_loop` -- ``family_durations`` and
  ``fit_candidates`` of Type 2.1; :func:`seed_grid_type21_loop` -- the seed grid
  bisection of the segment search for its symmetric families;
  :func:`end_speed_loop` -- :func:`toas_planner.scurve.transitions.max_end_velocity`
  for many block limits (their speed ranges), with scipy's ``brentq`` steps.
* :func:`seed_population_type1_loop` -- the seed search of a constrained Type 1
  segment (``asymmetric._seed_population``: its grids, families, refinement
  rounds and orders; the loops above).
* :func:`woa_type1_loop` -- the sweeps of :func:`toas_planner.scurve.woa.maximize_woa`
  with the fitness of the Type 1 segment search (the two loops above).
* :func:`polish_type1_loop` -- the polish (``asymmetric._polish``) of the Type 1
  segment search (the fit and check loops above).
* :func:`skewed_top_loop` -- the bisection of
  :func:`toas_planner.scurve.time_optimal.skewed_speed_range`.
* :func:`peak_speed_loop` -- :func:`toas_planner.scurve.transitions.max_peak_velocity`
  for many block limits, with scipy's ``brentq`` steps.
* :func:`rate_table_loop` -- the tables of
  :class:`~toas_planner.planner.joint_constraint.JointRateConstraint`.
* :func:`envelope_cap_loop` -- the vectorised bisection of
  :func:`toas_planner.planner.boundary_scan.envelope_cap_numpy`.
* :func:`reach_bisect_loop` -- the bisection of
  :func:`toas_planner.planner.boundary_scan.max_reachable_speed`.

numba's on-disk cache keeps the compiled code between processes; the
first call in a process loads it (:func:`warm_up`).
"""

import math
import weakref
from typing import Any, Tuple

import numba
import numpy as np

#: IEEE arithmetic as in numpy and C: a division by zero gives inf or NaN
#: (numba's default would raise ZeroDivisionError, as Python does).
_jit: Any = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _rate_cell(s: float, s_lo: float, h: float, count: int) -> Tuple[int, float]:
    """Return the rate table's cell ``i`` holding arc length ``s`` and the weight ``w`` in it."""
    u = (s - s_lo) / h
    u = min(max(u, 0.0), count - 1.0)
    i = min(int(u), count - 2)
    return i, u - i


@_jit
def _rate_ratio(s: float, v: float, a: float, s_lo: float, h: float, count: int,
                table: np.ndarray, n: int) -> float:
    """One sample of the rate table's ratio (the order of ``_numpy_ratio``)."""
    m = 2 * n + 1
    i, w = _rate_cell(s, s_lo, h, count)
    v2 = v * v
    best = abs(v) * (table[i, 2 * n] + w * table[i, m + 2 * n])
    worst_acc = -1.0
    for j in range(n):
        p = table[i, j] + w * table[i, m + j]
        q = table[i, n + j] + w * table[i, m + n + j]
        r = abs(p * a + q * v2)
        if r > worst_acc or r != r:  # NaN propagates, as in numpy's max
            worst_acc = r
    return worst_acc if (worst_acc > best or worst_acc != worst_acc) else best


@_jit
def _rate_exceeds(s: float, v: float, a: float, s_lo: float, h: float, count: int,
                  table: np.ndarray, n: int, bound: float) -> bool:
    """Return ``not _rate_ratio(s, v, a, ...) <= bound``.

    The ratio is NaN exactly when one of its terms is and else their
    largest, so it is not <= ``bound`` exactly when some term is NaN or
    above ``bound``: the same terms, formed the same way, in the same
    cell. The velocity term is tested first (a sample over it needs no
    other); the joint terms are then all formed and their tests combined
    without a branch per joint (the loop is vectorised; a feasible sample,
    most of a feasible candidate's check, needs every term anyway).
    """
    m = 2 * n + 1
    i, w = _rate_cell(s, s_lo, h, count)
    v2 = v * v
    best = abs(v) * (table[i, 2 * n] + w * table[i, m + 2 * n])
    if not best <= bound:
        return True
    ok = True
    for j in range(n):
        p = table[i, j] + w * table[i, m + j]
        q = table[i, n + j] + w * table[i, m + n + j]
        ok &= abs(p * a + q * v2) <= bound
    return not ok


@_jit
def _rate_over(s: float, v: float, a: float, s_lo: float, h: float, count: int,
               table: np.ndarray, n: int, limit: float) -> bool:
    """Return ``_rate_ratio(s, v, a, ...) > limit``.

    The ratio is NaN (never above ``limit``) exactly when one of its terms
    is, and else their largest: it is above ``limit`` exactly when no term
    is NaN and some term is above it. The same terms as
    :func:`_rate_ratio`, formed the same way, their tests combined without
    a branch per joint.
    """
    m = 2 * n + 1
    i, w = _rate_cell(s, s_lo, h, count)
    v2 = v * v
    best = abs(v) * (table[i, 2 * n] + w * table[i, m + 2 * n])
    over = best > limit
    nan = best != best
    for j in range(n):
        p = table[i, j] + w * table[i, m + j]
        q = table[i, n + j] + w * table[i, m + n + j]
        r = abs(p * a + q * v2)
        over |= r > limit
        nan |= r != r
    return over and not nan


@_jit
def rate_table_loop(q1: np.ndarray, q2: np.ndarray, qd_lim: np.ndarray, qdd_lim: np.ndarray,
                    table: np.ndarray) -> None:
    """Fill the (count - 1, 2 (2 n + 1)) rate table from q' and q'' on its grid.

    Row ``i``: ``[P, Q, c]`` at node ``i`` and the increments to node
    ``i + 1``, with ``P = q1 / qdd_lim``, ``Q = q2 / qdd_lim`` and ``c =
    max_j |q1_j| / qd_lim_j`` (NaN propagates, as in ``numpy.max``): the
    divisions and subtractions of the numpy construction, one per entry.
    """
    m = 2 * q1.shape[1] + 1
    prev = np.empty(m)
    here = np.empty(m)
    for k in range(q1.shape[0]):
        rate_table_row(q1[k], q2[k], qd_lim, qdd_lim, k, prev, here, table)


@_jit
def rate_table_row(q1: np.ndarray, q2: np.ndarray, qd_lim: np.ndarray, qdd_lim: np.ndarray,
                   k: int, prev: np.ndarray, here: np.ndarray, table: np.ndarray) -> None:
    """Put node ``k``'s values into the rate table (one step of :func:`rate_table_loop`).

    ``q1``, ``q2`` (n,): q' (rad/m) and q'' (rad/m^2) at node ``k``;
    ``here`` (2 n + 1,) gets ``[P, Q, c]`` there; for ``k > 0`` row
    ``k - 1`` of ``table`` gets node ``k - 1``'s values (``prev``) and the
    increments to node ``k``; then ``prev`` is ``here``. The loops of this
    file that build the table take their rows from here;
    ``kinematics.compiled.rate_table_path_loop`` writes the same operations
    out (numba's cache does not follow a jitted call into another file),
    compared with these bit for bit in ``test/test_plan_windows.py``.
    """
    n = q1.shape[0]
    m = 2 * n + 1
    best = abs(q1[0]) / qd_lim[0]
    for j in range(n):
        here[j] = q1[j] / qdd_lim[j]
        here[n + j] = q2[j] / qdd_lim[j]
        if j > 0:
            r = abs(q1[j]) / qd_lim[j]
            if r > best or r != r:
                best = r
    here[2 * n] = best
    if k > 0:
        for j in range(m):
            table[k - 1, j] = prev[j]
            table[k - 1, m + j] = here[j] - prev[j]
    for j in range(m):
        prev[j] = here[j]


@_jit
def rate_ratio_loop(s: np.ndarray, sd: np.ndarray, sdd: np.ndarray, s_lo: float, h: float,
                    count: int, table: np.ndarray, n: int, out: np.ndarray) -> None:
    """Fill ``out[k]`` with the ratio at ``(s[k], sd[k], sdd[k])`` (NaN propagates)."""
    for k in range(s.shape[0]):
        out[k] = _rate_ratio(s[k], sd[k], sdd[k], s_lo, h, count, table, n)


@_jit
def _bisect(x: float, xp: np.ndarray, lo: int, hi: int) -> int:
    """Return j in [lo, hi) with xp[j] <= x < xp[j + 1], given xp[lo] <= x < xp[hi]."""
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@_jit
def _bracket_above(x: float, xp: np.ndarray, a: int) -> Tuple[int, int]:
    """Return ``(a', b)`` with ``xp[a'] <= x < xp[b]``, given ``xp[a] <= x < xp[-1]``.

    ``b`` is ``a`` plus 8, 24, 56, ... nodes (at most the last node), the
    first such node above ``x``; ``a'`` the one before it.
    """
    last = xp.shape[0] - 1
    width = 8
    b = a + width
    while b < last and xp[b] <= x:
        a = b
        width *= 2
        b = a + width
    return a, min(b, last)


@_jit
def _bracket_below(x: float, xp: np.ndarray, b: int) -> Tuple[int, int]:
    """Return ``(a, b')`` with ``xp[a] <= x < xp[b']``, given ``xp[0] <= x < xp[b]``.

    The mirror of :func:`_bracket_above` (a NaN ``x`` is above no node: the
    bracket grows to the first node, as bisecting from it would find).
    """
    width = 8
    a = b - width
    while a > 0 and not xp[a] <= x:
        b = a
        width *= 2
        a = b - width
    return max(a, 0), b


@_jit
def _interp(x: float, xp: np.ndarray, fp: np.ndarray, guess: int) -> Tuple[float, int]:
    """``numpy.interp(x, xp, fp)`` of one finite ``x`` on strictly increasing ``xp``.

    numpy's algorithm: ends and exact nodes return the node value, inside an
    interval ``slope * (x - xp[j]) + fp[j]`` with the slope formed first,
    and where that is NaN the same from the right node. The interval is
    searched from ``guess`` (the previous sample's, as numpy does; on
    strictly increasing nodes it is the same interval). Returns the value
    and the interval index (the next guess).
    """
    k = xp.shape[0]
    if x < xp[0]:
        return fp[0], 0
    if x >= xp[k - 1]:
        return fp[k - 1], k - 2 if k > 1 else 0
    # Find lo with xp[lo] <= x < xp[lo + 1]: a few steps from the guess,
    # else a bracket grown from the guess in doubling steps, then bisected
    # (on strictly increasing nodes one interval holds x, whichever bracket
    # is bisected; bisecting all nodes beyond the guess was most of a
    # feasibility check's cost where samples are far apart: the seed grids
    # of the path suite, -17 % CPU in their loop).
    lo = min(max(guess, 0), k - 2)
    if xp[lo] <= x:
        steps = 0
        while xp[lo + 1] <= x and steps < 4:
            lo += 1
            steps += 1
        if xp[lo + 1] <= x:
            a, b = _bracket_above(x, xp, lo + 1)
            lo = _bisect(x, xp, a, b)
    else:
        a, b = _bracket_below(x, xp, lo)
        lo = _bisect(x, xp, a, b)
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
def _jerks(T: np.ndarray, A: np.ndarray, D: np.ndarray, c: int, J: np.ndarray) -> None:
    """``jerks_from_accelerations`` of candidate ``c`` into ``J`` (7,)."""
    for k in range(7):
        J[k] = 0.0
    if T[c, 0] > 0.0:
        J[0] = (1.0 * A[c]) / T[c, 0]
    if T[c, 2] > 0.0:
        J[2] = (-1.0 * A[c]) / T[c, 2]
    if T[c, 4] > 0.0:
        J[4] = (-1.0 * D[c]) / T[c, 4]
    if T[c, 6] > 0.0:
        J[6] = (1.0 * D[c]) / T[c, 6]


@_jit
def _bounds_ok(T: np.ndarray, A: np.ndarray, D: np.ndarray, V: np.ndarray, c: int,
               v_start: float, bounds: Tuple[float, ...]) -> bool:
    """Return the cheap inequality checks of ``feasible_candidates`` for candidate ``c``.

    ``bounds`` = (a_lo, d_lo, a_hi, d_hi, jt, v_peak_hi, v_end_lo, type1,
    end_abs, v_end_target, v_end_hi), each formed as the numpy check forms it.
    """
    a_lo, d_lo, a_hi, d_hi, jt, v_peak_hi, v_end_lo, type1, end_abs, target, v_end_hi = bounds
    for k in range(7):
        if not (np.isfinite(T[c, k]) and T[c, k] >= 0.0):
            return False
    a, d, v_end = A[c], D[c], V[c]
    if not (np.isfinite(a) and np.isfinite(d) and np.isfinite(v_end)):
        return False
    if not (a >= a_lo and d >= d_lo and a <= a_hi and d <= d_hi):
        return False
    if not (a <= jt * T[c, 0] and a <= jt * T[c, 2] and d <= jt * T[c, 4]
            and d <= jt * T[c, 6]):
        return False
    a_t = T[c, 0] + 2.0 * T[c, 1] + T[c, 2]
    if not v_start + 0.5 * a * a_t <= v_peak_hi:
        return False
    if not v_end >= v_end_lo:
        return False
    if type1 > 0.0:
        return abs(v_end - target) <= end_abs
    return v_end <= v_end_hi


#: Samples at which recent candidates failed, tried first by :func:`feasible_loop`.
_RECENT_FAILURES = 16


@_jit
def _move_to_front(recent: np.ndarray, n_recent: int, q: int) -> int:
    """Put sample ``q`` first in ``recent[:n_recent]`` (dropping the oldest when full).

    Returns the new count.
    """
    at = n_recent
    for k in range(n_recent):
        if recent[k] == q:
            at = k
            break
    if at == n_recent:
        if n_recent < recent.shape[0]:
            n_recent += 1
        at = n_recent - 1
    for k in range(at, 0, -1):
        recent[k] = recent[k - 1]
    recent[0] = q
    return n_recent


@_jit
def feasible_loop(T: np.ndarray, A: np.ndarray, D: np.ndarray, V: np.ndarray,
                  check_bounds: bool, bounds: Tuple[float, ...], v_start: float,
                  v_end: float, phase: np.ndarray, frac: np.ndarray, has_v_lim: bool,
                  v_off: float, xp: np.ndarray, fp: np.ndarray, tol: float, margin: float,
                  has_rate: bool, r_off: float, s_lo: float, h: float, count: int,
                  table: np.ndarray, n: int, r_bound: float, group: np.ndarray,
                  out: np.ndarray) -> int:
    """Feasibility of every candidate: 1 feasible, 0 not, -1 undecided; returns the -1 count.

    ``T`` (N, 7) durations, ``A``, ``D``, ``V`` (N,) block accelerations
    and end speeds. With ``check_bounds`` the cheap checks of
    ``feasible_candidates`` come first (:func:`_bounds_ok`). Then the
    samples at ``frac[k]`` of phase ``phase[k]``: a candidate fails at a
    sample with ``v > v_lim (1 + tol) - margin d(v)`` or ``ratio > r_bound``;
    the check stops there, and the next candidates try that sample first
    (with the last 16 such samples, most recent first).

    ``group`` (N,) int, non-decreasing, or empty: candidates of one group
    where only the last feasible one is wanted (a grid search). They are
    checked from the last one back, and once one is feasible the earlier
    ones of its group are not checked (status 0).

    A candidate with a non-finite state at some sample and no violation is
    left undecided (-1) for the numpy check, which defines that case.
    """
    return _feasible_core(T, A, D, V, check_bounds, bounds, v_start, v_end, phase, frac,
                          has_v_lim, v_off, xp, fp, tol, margin, has_rate, r_off, s_lo, h,
                          count, table, n, r_bound, group, np.zeros(0, dtype=np.intp),
                          np.zeros((0, 2)), np.zeros(0), out)


@_jit
def _feasible_core(T: np.ndarray, A: np.ndarray, D: np.ndarray, V: np.ndarray,
                   check_bounds: bool, bounds: Tuple[float, ...], v_start: float,
                   v_end: float, phase: np.ndarray, frac: np.ndarray, has_v_lim: bool,
                   v_off: float, xp: np.ndarray, fp: np.ndarray, tol: float, margin: float,
                   has_rate: bool, r_off: float, s_lo: float, h: float, count: int,
                   table: np.ndarray, n: int, r_bound: float, group: np.ndarray,
                   order: np.ndarray, cost: np.ndarray, best: np.ndarray,
                   out: np.ndarray) -> int:
    """:func:`feasible_loop`, optionally in another order and bounded by a cost.

    ``order`` (N,) or empty: the rows in the order they are taken,
    ``order[0]`` first (each group's rows together, its last row first;
    empty: as :func:`feasible_loop`). ``cost`` (N, 2) or empty: per row a
    lower bound of the weighted sums it can lead to and its own weighted
    sum; a row whose bound exceeds ``best[0]`` by more than
    :data:`PRUNE_MARGIN` (relative) is not checked (status 0, counted in
    ``best[1]``) and a feasible row lowers ``best[0]`` to its own sum. A
    row's status is its own otherwise, whatever the order.
    """
    bounded = cost.shape[0] > 0
    ordered = order.shape[0] > 0
    xb = np.empty(8)
    vb = np.empty(8)
    ab = np.empty(8)
    J = np.empty(7)
    count_samples = phase.shape[0]
    # The order the samples are tried in (the outcome of a candidate does not
    # depend on it: it fails at any violating sample, and is undecided only
    # if no sample violates): first the samples at which the last candidates
    # failed, most recent first (neighbours in a population fail at the same
    # few places: the suite's skewed seed grids, 9000 candidates, needed
    # about half the samples), then the others in order. ``tried[q] == c``:
    # sample q was one of candidate c's first ones.
    recent = np.empty(_RECENT_FAILURES, dtype=np.intp)
    n_recent = 0
    tried = np.full(count_samples, -1, dtype=np.intp)
    grouped = group.shape[0] > 0
    found = -1
    found_group = 0
    # The interval of the speed limit's last sample: the next candidate's
    # search starts there (its samples start where the last one failed, so
    # usually in the same interval; the interpolated value does not depend
    # on where the search starts, see _interp).
    guess = 0
    undecided = 0
    for c_step in range(T.shape[0]):
        c = T.shape[0] - 1 - c_step if grouped else c_step
        if ordered:
            c = order[c_step]
        if grouped and found >= 0 and group[c] == found_group:
            out[c] = 0
            continue
        if bounded and cost[c, 0] > best[0] + PRUNE_MARGIN * abs(best[0]):
            out[c] = 0
            best[1] += 1.0
            continue
        if check_bounds and not _bounds_ok(T, A, D, V, c, v_start, bounds):
            out[c] = 0
            continue
        _jerks(T, A, D, c, J)
        xb[0] = 0.0
        vb[0] = v_start
        ab[0] = 0.0
        # The phases' start states are formed as far as a sample needs them
        # (most candidates fail at the first sample tried, often an early one).
        known = 0
        status = 1
        failed_at = -1
        for step in range(n_recent + count_samples):
            if step < n_recent:
                q = recent[step]
                tried[q] = c
            else:
                q = step - n_recent
                if tried[q] == c:
                    continue
            k = phase[q]
            while known < k:  # boundary_states, operation for operation
                dt = T[c, known]
                j = J[known]
                ab[known + 1] = ab[known] + j * dt
                vb[known + 1] = vb[known] + dt * (ab[known] + 0.5 * j * dt)
                xb[known + 1] = xb[known] + dt * (vb[known]
                                                  + dt * (0.5 * ab[known] + j * dt / 6.0))
                known += 1
            dt = T[c, k] * frac[q]
            j = J[k]
            a0 = ab[k]
            v0 = vb[k]
            v = v0 + dt * (a0 + 0.5 * j * dt)
            x = xb[k] + dt * (v0 + dt * (0.5 * a0 + j * dt / 6.0))
            a = a0 + j * dt
            if not (np.isfinite(x) and np.isfinite(v) and np.isfinite(a)):
                status = -1
                continue
            if has_v_lim:
                v_lim, guess = _interp(v_off + x, xp, fp, guess)
                bound = v_lim * (1.0 + tol)
                if margin > 0.0:
                    bound = bound - margin * min(abs(v - v_start), abs(v - v_end))
                if not v <= bound:
                    failed_at = q
                    break
            if has_rate and _rate_exceeds(r_off + x, v, a, s_lo, h, count, table, n, r_bound):
                failed_at = q
                break
        if failed_at >= 0:
            status = 0
            n_recent = _move_to_front(recent, n_recent, failed_at)
        out[c] = status
        if status < 0:
            undecided += 1
        if grouped and status == 1:
            found = c
            found_group = group[c]
        if bounded and status == 1 and cost[c, 1] < best[0]:
            best[0] = cost[c, 1]
    return undecided


@_jit
def profile_knots(T: np.ndarray, J: np.ndarray, v_start: float
                  ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return ``boundary_states`` of one profile, operation for operation: tau, x, v, a (8,)."""
    tau = np.empty(8)
    xb = np.empty(8)
    vb = np.empty(8)
    ab = np.empty(8)
    tau[0] = 0.0
    xb[0] = 0.0
    vb[0] = v_start
    ab[0] = 0.0
    for k in range(7):
        dt = T[k]
        j = J[k]
        tau[k + 1] = tau[k] + dt
        ab[k + 1] = ab[k] + j * dt
        vb[k + 1] = vb[k] + dt * (ab[k] + 0.5 * j * dt)
        xb[k + 1] = xb[k] + dt * (vb[k] + dt * (0.5 * ab[k] + j * dt / 6.0))
    return tau, xb, vb, ab


@_jit
def _profile_state(time: float, J: np.ndarray, tau: np.ndarray, xb: np.ndarray,
                   vb: np.ndarray, ab: np.ndarray) -> Tuple[float, float, float]:
    """Return ``(x, v, a)`` of ``evaluate_batch`` at one time, operation for operation.

    The time is clipped to the profile; the phase is the number of interior
    boundaries at or before it.
    """
    t = min(max(time, 0.0), tau[7])
    k = 0
    for m in range(1, 7):
        if t >= tau[m]:
            k += 1
    dt = t - tau[k]
    j = J[k]
    a0 = ab[k]
    v0 = vb[k]
    a = a0 + j * dt
    v = v0 + dt * (a0 + 0.5 * j * dt)
    x = xb[k] + dt * (v0 + dt * (0.5 * a0 + j * dt / 6.0))
    return x, v, a


@_jit
def sample_chain_loop(T: np.ndarray, J: np.ndarray, v_start: np.ndarray, starts: np.ndarray,
                      s_start: np.ndarray, t: np.ndarray, ends: np.ndarray, s: np.ndarray,
                      sd: np.ndarray, sdd: np.ndarray) -> None:
    """Fill the samples of a chain of profiles as ``sampling.sample_segments`` does per profile.

    ``T``, ``J`` (M, 7) and ``v_start`` (M,) the profiles, ``starts``
    (M + 1,) their start times (s), ``s_start`` (M,) their start arc lengths
    (m); ``t`` (K,) the sample times and ``ends`` (M + 1,) where each
    profile's run of samples begins. Per sample of profile ``i``:
    ``SCurveProfile.evaluate(t - starts[i])`` (:func:`profile_knots`,
    :func:`_profile_state`, the same operations), ``s = s_start[i] + x``.
    """
    for i in range(T.shape[0]):
        if ends[i + 1] <= ends[i]:
            continue
        tau, xb, vb, ab = profile_knots(T[i], J[i], v_start[i])
        for q in range(ends[i], ends[i + 1]):
            x, v, a = _profile_state(t[q] - starts[i], J[i], tau, xb, vb, ab)
            s[q] = s_start[i] + x
            sd[q] = v
            sdd[q] = a


@_jit
def speed_check_loop(T: np.ndarray, J: np.ndarray, v_start: float, times: np.ndarray,
                     s0: float, v_off: float, xp: np.ndarray, fp: np.ndarray, v_max: float,
                     rel: float, slack: float) -> Tuple[int, float]:
    """Run the BLA speed check of one profile: ``v <= min(v_lim(s0 + x), v_max) rel + slack``.

    :func:`toas_planner.planner.bla._under_limit`'s first test at every time,
    with ``v_lim(y) = numpy.interp(v_off + y, xp, fp)`` (``v_off`` 0: no
    shift). Returns ``(status, v_peak)``: status 1 when every sample passes
    (``v_peak`` their largest speed, as ``numpy.max``), 0 at the first that
    does not, -1 at a non-finite state (the numpy check decides then).
    """
    tau, xb, vb, ab = profile_knots(T, J, v_start)
    guess = 0
    v_peak = -np.inf
    for q in range(times.shape[0]):
        x, v, a = _profile_state(times[q], J, tau, xb, vb, ab)
        if not (np.isfinite(x) and np.isfinite(v) and np.isfinite(a)):
            return -1, v_peak
        y = s0 + x
        if v_off != 0.0:
            y = v_off + y
        v_lim, guess = _interp(y, xp, fp, guess)
        v_ref = v_max if v_lim > v_max else v_lim  # numpy.minimum (v_max is finite)
        if not v <= v_ref * rel + slack:
            return 0, v_peak
        if v > v_peak:
            v_peak = v
    return 1, v_peak


@_jit
def rate_check_loop(T: np.ndarray, J: np.ndarray, v_start: float, times: np.ndarray,
                    s0: float, s_lo: float, h: float, count: int, table: np.ndarray, n: int,
                    bound: float) -> int:
    """Run the BLA joint check of one profile: the rate table's ratio at ``s0 + x`` <= ``bound``.

    Returns 1 when every sample passes, 0 at the first that does not, -1 at
    a non-finite state (the numpy check decides then).
    """
    tau, xb, vb, ab = profile_knots(T, J, v_start)
    for q in range(times.shape[0]):
        x, v, a = _profile_state(times[q], J, tau, xb, vb, ab)
        if not (np.isfinite(x) and np.isfinite(v) and np.isfinite(a)):
            return -1
        if _rate_exceeds(s0 + x, v, a, s_lo, h, count, table, n, bound):
            return 0
    return 1


@_jit
def _dense_hit(x: float, v: float, a: float, guess: int, has_v_lim: bool, v_off: float,
               xp: np.ndarray, fp: np.ndarray, limit: float, has_rate: bool, r_off: float,
               s_lo: float, h: float, count: int, table: np.ndarray,
               n: int) -> Tuple[bool, int]:
    """Return ``(hit, guess)``: the state breaks ``v_lim * limit`` or the rate table's limit."""
    hit = False
    if has_v_lim:
        v_lim, guess = _interp(v_off + x, xp, fp, guess)
        hit = v > v_lim * limit
    if has_rate and not hit:
        hit = _rate_over(r_off + x, v, a, s_lo, h, count, table, n, limit)
    return hit, guess


@_jit
def dense_bad_loop(T: np.ndarray, J: np.ndarray, v_start: float, times: np.ndarray,
                   has_v_lim: bool, v_off: float, xp: np.ndarray, fp: np.ndarray, tol: float,
                   has_rate: bool, r_off: float, s_lo: float, h: float, count: int,
                   table: np.ndarray, n: int, first_only: bool, bad: np.ndarray,
                   start: int = 0) -> bool:
    """Mark the times of one profile that break the speed limit or the rate table.

    The states of :func:`~toas_planner.scurve.profile.evaluate_batch` (time
    clipped to the profile, phase = number of interior boundaries at or
    before it), ``bad[k]`` where ``v > v_lim (1 + tol)`` or
    ``ratio > 1 + tol``. With ``first_only`` it stops at the first one it
    meets, scanning from ``times[start]`` on and wrapping around (whether a
    profile has a violation does not depend on the order; each sample's
    outcome is the same). Returns False (``bad`` incomplete) at a
    non-finite state, which the numpy check defines.
    """
    tau, xb, vb, ab = profile_knots(T, J, v_start)
    guess = 0
    limit = 1.0 + tol
    count_times = times.shape[0]
    first = min(max(start, 0), count_times - 1) if first_only and count_times > 0 else 0
    for step in range(count_times):
        q = first + step
        if q >= count_times:
            q -= count_times
        x, v, a = _profile_state(times[q], J, tau, xb, vb, ab)
        if not (np.isfinite(x) and np.isfinite(v) and np.isfinite(a)):
            return False
        hit, guess = _dense_hit(x, v, a, guess, has_v_lim, v_off, xp, fp, limit, has_rate,
                                r_off, s_lo, h, count, table, n)
        if hit:
            bad[q] = True
            if first_only:
                return True
    return True


@_jit
def _sloped_state_fails(t: float, J: np.ndarray, tau: np.ndarray, xb: np.ndarray,
                        vb: np.ndarray, ab: np.ndarray, guess: int, has_v_lim: bool,
                        v_off: float, xp: np.ndarray, fp: np.ndarray, limit: float,
                        has_rate: bool, r_off: float, s_lo: float, h: float, count: int,
                        table: np.ndarray, n: int, rate_limit: float) -> Tuple[bool, int]:
    """Return ``(fails, guess)`` of :func:`first_passing_loop`'s state at time ``t`` (s).

    Fails where a value is not finite, ``v > v_lim * limit`` or the rate
    table's ratio exceeds ``rate_limit``.
    """
    x, v, a = _profile_state(t, J, tau, xb, vb, ab)
    if not (np.isfinite(x) and np.isfinite(v) and np.isfinite(a)):
        return True, guess
    hit, guess = _dense_hit(x, v, a, guess, has_v_lim, v_off, xp, fp, limit, False, r_off,
                            s_lo, h, count, table, n)
    if hit:
        return True, guess
    return has_rate and _rate_over(r_off + x, v, a, s_lo, h, count, table, n,
                                   rate_limit), guess


@_jit
def first_passing_loop(Ts: np.ndarray, Js: np.ndarray, v_start: float, v_peak: float,
                       below: float, verify_dt: float, verify_dx: float, per_phase: int,
                       first_points: int, max_samples: float, has_v_lim: bool, v_off: float,
                       xp: np.ndarray, fp: np.ndarray, tol: float, has_rate: bool,
                       r_off: float, s_lo: float, h: float, count: int, table: np.ndarray,
                       n: int, rate_limit: float, block: int, groups: np.ndarray,
                       dense: bool) -> int:
    """Return the first row of ``Ts``, ``Js`` (K, 7) that passes both checks, or -1.

    ``scurve.sloped``'s candidate loop: rows in order, up to the first whose
    duration (the sum of its durations, in order) is not below ``below``
    (s); each is tested at ``first_points`` points of every phase, then at
    the dense check's samples (``numpy.linspace(0, total, m)`` with
    ``m = min(ceil(max(total / verify_dt, total v_peak / verify_dx)) + 1,
    max_samples)``, then ``per_phase`` points of every phase), each state
    against ``v_lim (1 + tol)`` as :func:`dense_bad_loop` does and against
    the rate table's ``rate_limit`` (:func:`_sloped_state_fails`). A
    non-finite state fails the row. The same times and tests as
    ``sloped._passes`` (its reference, tested); the first test starts at
    the point where the previous row failed it and wraps around, which
    changes only how soon a failing row is rejected. In the dense test,
    runs of up to ``block`` samples that :func:`_dense_block_clear` shows
    free of failures are passed without being formed, as
    :func:`dense_scan_blocks_loop` passes them (``block`` 0 or 1: every
    sample; ``groups`` the rate table's :func:`table_groups_loop` bounds).
    ``dense`` False: the first test alone decides.
    """
    limit = 1.0 + tol
    # Where the last row failed the first test: the next row is tried there
    # first (the rows are variants of one profile, most of which fail at the
    # same point), then around. Whether a row passes does not depend on the
    # order of its points.
    first_at = 0
    count_first = 7 * first_points
    for c in range(Ts.shape[0]):
        T = Ts[c]
        J = Js[c]
        total = 0.0
        for k in range(7):
            total += T[k]
        if not total < below:
            return -1
        tau, xb, vb, ab = profile_knots(T, J, v_start)
        guess = 0
        fails = False
        for step in range(count_first):
            q = first_at + step
            if q >= count_first:
                q -= count_first
            k = q // first_points
            t = tau[k] + T[k] * ((q - k * first_points) / first_points)
            fails, guess = _sloped_state_fails(t, J, tau, xb, vb, ab, guess, has_v_lim, v_off,
                                               xp, fp, limit, has_rate, r_off, s_lo, h,
                                               count, table, n, rate_limit)
            if fails:
                first_at = q
                break
        if fails:
            continue
        if not dense:  # (the first test alone decides)
            return c
        m = int(min(np.ceil(max(total / verify_dt, total * v_peak / verify_dx)) + 1,
                    max_samples))
        fails = _sloped_dense_fails(T, J, tau, xb, vb, ab, total, m, per_phase, has_v_lim,
                                    v_off, xp, fp, limit, has_rate, r_off, s_lo, h, count,
                                    table, n, rate_limit, block, groups)
        if not fails:
            return c
    return -1


@_jit
def sloped_candidates_loop(T: np.ndarray, J: np.ndarray, dv: float, v_in: float, v_peak: float,
                           length: float, x_other: float, first: int, cap: float, sign: float,
                           j_up: float, j_down: float, j_max: float, level: float,
                           pairs: np.ndarray, Tn: np.ndarray, Jn: np.ndarray,
                           Pn: np.ndarray) -> int:
    """Fill the first rows of ``Tn``, ``Jn`` (P, 7) and ``Pn`` (P,); return their count K.

    ``sloped._candidate_rows``: the rows and their columns of ``pairs``. Its
    reference's operations per factor pair (``pairs`` (2, P), in
    order), element by element: the start and end levels
    (``numpy.minimum`` with ``cap``, NaN kept), the plateau's duration and
    jerk, the block's distance phase by phase, the cruise; a pair is kept
    where the plateau is positive, its jerk within ``j_max`` and the cruise
    not negative. The same rows bit for bit (tested): in numpy they were
    ~0.1 ms per block, the sloping's largest part after its dense checks.
    """
    k = 0
    for p in range(pairs.shape[1]):
        start = level * pairs[0, p]
        if not (start < cap or start != start):
            start = cap
        end = level * pairs[1, p]
        if not (end < cap or end != end):
            end = cap
        ramps = start * start / (2.0 * j_up) + end * end / (2.0 * j_down)
        plateau = (dv - ramps) / (0.5 * (start + end))
        jerk = (end - start) / plateau
        if not (plateau > 0.0 and abs(jerk) <= j_max):
            continue
        t_up = start / j_up
        t_down = end / j_down
        x = 0.0
        v = v_in
        a = 0.0
        for phase in range(3):
            if phase == 0:
                t, j = t_up, sign * j_up
            elif phase == 1:
                t, j = plateau, sign * jerk
            else:
                t, j = t_down, -sign * j_down
            x += t * (v + t * (0.5 * a + j * t / 6.0))
            v += t * (a + 0.5 * j * t)
            a += j * t
        cruise = (length - x - x_other) / v_peak
        if not cruise >= 0.0:
            continue
        for q in range(7):
            Tn[k, q] = T[q]
            Jn[k, q] = J[q]
        Tn[k, first] = t_up
        Tn[k, first + 1] = plateau
        Tn[k, first + 2] = t_down
        Jn[k, first + 1] = sign * jerk
        Tn[k, 3] = cruise
        Pn[k] = p
        k += 1
    return k


@_jit
def _run_end(q: int, k_step: int, first: int, m: int, per_phase: int, split_until: int,
             size: int) -> int:
    """Return the end (exclusive) of the run of dense samples from sample ``q``.

    Of a scan that started at sample ``first`` and is at step ``k_step``
    (``q`` is ``first + k_step``, wrapped): up to ``size`` samples, not past
    the sample's part (the linspace less its last time, or its phase's
    points), the scan's start or (a quarter) its block's end, the step
    ``split_until`` (:func:`dense_scan_blocks_loop`, :func:`_sloped_dense_fails`).
    """
    if q < m:
        end = m - 1
    else:
        end = m + ((q - m) // per_phase + 1) * per_phase
    if q < first and first < end:
        end = first
    if k_step < split_until and q + (split_until - k_step) < end:
        end = q + (split_until - k_step)
    if q + size < end:
        end = q + size
    return end


@_jit
def _sloped_dense_fails(T: np.ndarray, J: np.ndarray, tau: np.ndarray, xb: np.ndarray,
                        vb: np.ndarray, ab: np.ndarray, total: float, m: int, per_phase: int,
                        has_v_lim: bool, v_off: float, xp: np.ndarray, fp: np.ndarray,
                        limit: float, has_rate: bool, r_off: float, s_lo: float, h: float,
                        count: int, table: np.ndarray, n: int, rate_limit: float, block: int,
                        groups: np.ndarray) -> bool:
    """Return whether a dense sample of :func:`first_passing_loop`'s row fails.

    The samples of :func:`_dense_time` (``m`` of the linspace over
    ``total`` s, then ``per_phase`` per phase), in order, each by
    :func:`_sloped_state_fails`; runs of up to ``block`` samples (the
    linspace less its last time, or one phase's points) that
    :func:`_dense_block_clear` shows free of failures are passed unformed, a
    run not passed is tried again in quarters, then sample by sample (the
    scheme of :func:`dense_scan_blocks_loop`). A run passes only where none
    of its samples fails, so the outcome is the sample-by-sample one
    (tested): the accepted rows' ~10^4 samples each were most of the
    sloping's CPU (the diamond's 8 rows: 66 202 samples).
    """
    step = total / (m - 1) if m > 1 else 0.0
    count_times = m + 7 * per_phase
    # Blocks only where the knots and jerks are finite, the times are spaced
    # and the limits positive (as dense_scan_blocks_loop, for the same reasons).
    blocks = block > 1 and m > 2 and per_phase > 0 and np.isfinite(step) and limit > 0.0 \
        and rate_limit > 0.0
    for k in range(8):
        blocks = blocks and np.isfinite(tau[k]) and np.isfinite(xb[k]) \
            and np.isfinite(vb[k]) and np.isfinite(ab[k])
    for k in range(7):
        blocks = blocks and np.isfinite(J[k])
    quarter = block // 4
    split_until = 0  # samples before it lie in a block not passed
    plain_until = 0  # samples before it are checked one by one
    guess = 0
    q = 0
    while q < count_times:
        if blocks and q >= plain_until:
            size = block if q >= split_until else quarter
            end = _run_end(q, q, 0, m, per_phase, split_until, size)
            if end - q >= 2:
                clear, guess = _dense_block_clear(
                    _dense_time(q, m, step, total, tau, T, per_phase),
                    _dense_time(end - 1, m, step, total, tau, T, per_phase), J, tau, xb, vb,
                    ab, guess, has_v_lim, v_off, xp, fp, limit, has_rate, r_off, s_lo, h,
                    count, n, groups, rate_limit)
                if clear:
                    q = end
                    continue
                if size == block and quarter >= 2:
                    split_until = end
                    continue
                plain_until = end
        t = _dense_time(q, m, step, total, tau, T, per_phase)
        fails, guess = _sloped_state_fails(t, J, tau, xb, vb, ab, guess, has_v_lim, v_off, xp,
                                           fp, limit, has_rate, r_off, s_lo, h, count, table,
                                           n, rate_limit)
        if fails:
            return True
        q += 1
    return False


def first_passing(Ts: np.ndarray, Js: np.ndarray, v_start: float, v_peak: float,
                  below: float, verify_dt: float, verify_dx: float, per_phase: int,
                  first_points: int, max_samples: float, speed: tuple, rate: tuple,
                  rate_limit: float, dense: bool = True) -> int:
    """:func:`first_passing_loop` with runs of :data:`DENSE_BLOCK` samples.

    ``dense`` False: the first test alone decides.

    ``speed`` ``(has_v_lim, v_off, xp, fp, tol)`` and ``rate`` ``(has_rate,
    r_off, s_lo, h, count, table, n)`` as ``candidates.tabulated_limits``
    returns them. The rate table's group bounds (:func:`_table_groups`) are
    formed once per table. ``DENSE_BLOCK`` 0: every dense sample formed.
    """
    block = DENSE_BLOCK
    has_rate, table, n = rate[0], rate[5], rate[6]
    groups = _table_groups(table, n) if block > 1 and has_rate else _NO_CELL_GROUPS
    return first_passing_loop(Ts, Js, v_start, v_peak, below, verify_dt, verify_dx, per_phase,
                              first_points, max_samples, *speed, *rate, rate_limit, block,
                              groups, bool(dense))


#: Samples of one block of the dense check that a bound may pass unformed
#: (:func:`_dense_block_clear`; a block not passed is tried in quarters);
#: 0 or 1: every sample is formed and checked (the reference scan, sample
#: by sample). 64 and quarters: the diamond's 51 dense checks 2.1 ms (32:
#: 2.5 ms; 32 without quarters 2.9 ms; every sample 19 ms).
DENSE_BLOCK = 64

#: Relative padding of a block's bounds: far above the rounding of the
#: samples' own operations (a few units in the last place, ~1e-16).
_DENSE_PAD = 1e-12

#: Relative margin of a block's ratio and speed-limit bounds (the lerps'
#: and products' rounding).
_DENSE_MARGIN = 1e-9

#: Rate-table cells per row of :func:`table_groups_loop` (a block of the
#: dense check meets about as many cells as it has samples: bounding it
#: cell by cell cost as much as forming its samples).
_CELL_GROUP = 16

#: Recent rate tables and their group bounds (:func:`_table_groups`): a
#: plan checks all its segments against one table.
_GROUPS_CACHE: list = []


@_jit
def table_groups_loop(table: np.ndarray, n: int, groups: np.ndarray) -> None:
    """Fill the bounds of every :data:`_CELL_GROUP` rate-table cells (rows of ``table``).

    ``groups`` (ceil(rows / group), 4 n + 1): per joint ``j`` the least and
    largest ``P_j`` and ``Q_j`` at the cells' two nodes (a row's values and
    their sums with its increments, formed as the ratio's lerps form them
    at w = 0 and w = 1; a lerp lies between them up to its rounding), then
    the largest ``|c|``; all NaN where a row of the group holds a value
    that is not finite. One pass over the rows in order (the table, ~10^4-
    10^5 rows, is formed once per plan: ~1.4 ms on the diamond's).
    """
    rows = table.shape[0]
    m = 2 * n + 1
    count_groups = groups.shape[0]
    for g in range(count_groups):
        for j in range(n):
            groups[g, 4 * j] = np.inf
            groups[g, 4 * j + 1] = -np.inf
            groups[g, 4 * j + 2] = np.inf
            groups[g, 4 * j + 3] = -np.inf
        groups[g, 4 * n] = 0.0
    bad = np.zeros(count_groups, dtype=np.bool_)
    for i in range(rows):
        g = i // _CELL_GROUP
        finite = True
        for j in range(2 * m):
            finite &= np.isfinite(table[i, j])
        if not finite:
            bad[g] = True
            continue
        for j in range(n):
            p = table[i, j]
            p_end = p + table[i, m + j]
            q = table[i, n + j]
            q_end = q + table[i, m + n + j]
            groups[g, 4 * j] = min(groups[g, 4 * j], min(p, p_end))
            groups[g, 4 * j + 1] = max(groups[g, 4 * j + 1], max(p, p_end))
            groups[g, 4 * j + 2] = min(groups[g, 4 * j + 2], min(q, q_end))
            groups[g, 4 * j + 3] = max(groups[g, 4 * j + 3], max(q, q_end))
        c = table[i, 2 * n]
        c_end = c + table[i, m + 2 * n]
        groups[g, 4 * n] = max(groups[g, 4 * n], max(abs(c), abs(c_end)))
    for g in range(count_groups):
        if bad[g]:
            for j in range(4 * n + 1):
                groups[g, j] = np.nan


def _table_groups(table: np.ndarray, n: int) -> np.ndarray:
    """Return :func:`table_groups_loop`'s bounds of ``table``, kept for its next checks.

    Kept (by a weak reference, the last four tables) only for a read-only
    table that owns its data (the planner's: ``JointRateConstraint`` forms
    its table and sets it read-only for good). A read-only view of a
    writable array can change under the view, so its bounds are formed
    again on every check.
    """
    for ref, width, groups in _GROUPS_CACHE:
        if ref() is table and width == n:
            return groups
    groups = np.empty((-(-table.shape[0] // _CELL_GROUP), 4 * n + 1))
    table_groups_loop(table, n, groups)
    if not table.flags.writeable and table.base is None:
        _GROUPS_CACHE.insert(0, (weakref.ref(table), n, groups))
        del _GROUPS_CACHE[4:]
    return groups


@_jit
def _dense_time(q: int, m: int, step: float, total: float, tau: np.ndarray, T: np.ndarray,
                per_phase: int) -> float:
    """Sample time ``q`` of :func:`dense_scan_loop` (s): ``numpy.linspace``, then phase points."""
    if q < m:
        if q == m - 1 and m > 1:
            return total
        if m <= 1:
            return 0.0 * total + 0.0
        if step == 0.0:
            return (q / (m - 1)) * total + 0.0
        return q * step + 0.0
    r = q - m
    k = r // per_phase
    return tau[k] + T[k] * ((r - k * per_phase) / per_phase)


@_jit
def _phase_of(t: float, tau: np.ndarray) -> int:
    """Return the phase :func:`_profile_state` evaluates at the clipped time ``t``."""
    k = 0
    for m in range(1, 7):
        if t >= tau[m]:
            k += 1
    return k


@_jit
def _speed_limit_floor(y_a: float, y_z: float, xp: np.ndarray, fp: np.ndarray,
                       guess: int) -> Tuple[float, int]:
    """Return a value at or below :func:`_interp` of every ``y`` in ``[y_a, y_z]``, and a guess.

    The interpolant is piecewise linear (constant beyond the end nodes):
    over the range its least value is at an end or at a node inside. The
    ends' values are :func:`_interp`'s, the nodes' their ``fp``; the
    least, less :data:`_DENSE_MARGIN` of the largest ``|fp|`` of the
    intervals met (far above the rounding of a lerp: a few units in the
    last place of its nodes' values). NaN where a value or slope met is not
    finite.
    """
    k = xp.shape[0]
    low, lo_a = _interp(y_a, xp, fp, guess)
    high, lo_z = _interp(y_z, xp, fp, lo_a)
    if high < low:
        low = high
    scale = 0.0
    last = min(lo_z + 1, k - 1)
    for j in range(lo_a, last + 1):
        f = fp[j]
        if not np.isfinite(f):
            return np.nan, lo_z
        if j < last and not np.isfinite((fp[j + 1] - f) / (xp[j + 1] - xp[j])):
            return np.nan, lo_z  # (a lerp of it could be infinite or NaN)
        if j > lo_a and j <= lo_z and f < low:
            low = f  # a node inside the range (xp[lo_a] <= y_a < xp[lo_a + 1])
        scale = max(scale, abs(f))
    if not np.isfinite(low):
        return np.nan, lo_z
    return low - _DENSE_MARGIN * scale, lo_z


@_jit
def _dense_block_clear(ta: float, tb: float, J: np.ndarray, tau: np.ndarray, xb: np.ndarray,
                       vb: np.ndarray, ab: np.ndarray, guess: int, has_v_lim: bool,
                       v_off: float, xp: np.ndarray, fp: np.ndarray, limit: float,
                       has_rate: bool, r_off: float, s_lo: float, h: float, count: int,
                       n: int, groups: np.ndarray, rate_limit: float) -> Tuple[bool, int]:
    """Return ``(clear, guess)``: True where no sample at times in ``[ta, tb]`` can be a hit.

    A hit: ``v > v_lim limit`` or a rate-table term above ``rate_limit``
    (:func:`_dense_hit` with ``rate_limit = limit``, or
    :func:`_sloped_state_fails`). The state bounds and the rate part are a copy of
    ``compiled_bla._block_below`` (numba's cache does not follow a jitted
    call into another file), its cells' bounds read from their groups',
    with the speed-limit test added. The times (clipped as
    :func:`_profile_state` clips them) lie in one phase (else False): their
    phase offsets ``d`` and so their ``a`` (linear in ``d``) and ``v``
    (quadratic: the ends and the vertex) are bounded by the block's ends,
    padded by :data:`_DENSE_PAD` of the terms' magnitudes for the rounding
    of each sample's own operations; with ``v > 0`` the position grows, so
    the samples' positions (padded), their shifted arc lengths (a rounded
    sum grows with its term) and so their rate-table cells and speed-limit
    intervals lie between the ends'. The speed test is cleared where the
    largest speed is below the speed limit's floor over the range
    (:func:`_speed_limit_floor`) times ``limit`` (a rounded product grows
    with its factor); the rate test where, over the cells met (their
    groups' bounds ``groups``, :func:`table_groups_loop`), interval
    products bound every term below ``limit`` with a margin
    :data:`_DENSE_MARGIN` of their magnitudes. False (check every sample)
    wherever a value is not finite or a bound is not met.
    """
    ta = min(max(ta, 0.0), tau[7])
    tb = min(max(tb, 0.0), tau[7])
    if tb < ta:  # (times fall where their step or phase is negative)
        ta, tb = tb, ta
    k = _phase_of(ta, tau)
    if _phase_of(tb, tau) != k:
        return False, guess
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
    pad_v = _DENSE_PAD * (abs(v0) + abs(a0) * dm + abs(jk) * dm * dm)
    pad_a = _DENSE_PAD * (abs(a0) + abs(jk) * dm)
    pad_x = _DENSE_PAD * (abs(x0) + abs(v0) * dm + abs(a0) * dm * dm + abs(jk) * dm * dm * dm)
    v_lo -= pad_v
    v_hi += pad_v
    a_lo = min(a0 + jk * d0, a0 + jk * d1) - pad_a
    a_hi = max(a0 + jk * d0, a0 + jk * d1) + pad_a
    x_lo = xa - pad_x
    x_hi = xz + pad_x
    if not (v_lo > 0.0 and np.isfinite(v_hi) and np.isfinite(a_lo) and np.isfinite(a_hi)
            and np.isfinite(x_lo) and np.isfinite(x_hi)):
        return False, guess
    if has_v_lim:
        if xp.shape[0] < 2:
            return False, guess
        floor, guess = _speed_limit_floor(v_off + x_lo, v_off + x_hi, xp, fp, guess)
        if not v_hi < floor * limit:
            return False, guess
    if not has_rate:
        return True, guess
    s_a = r_off + x_lo
    s_z = r_off + x_hi
    if not (np.isfinite(s_a) and np.isfinite(s_z)):
        return False, guess
    i_a, _ = _rate_cell(s_a, s_lo, h, count)
    i_z, _ = _rate_cell(s_z, s_lo, h, count)
    if not (h > 0.0 and i_a <= i_z):
        return False, guess  # (the cells grow with s on a grid of positive step)
    g_a = i_a // _CELL_GROUP
    g_z = i_z // _CELL_GROUP
    w_lo = v_lo * v_lo
    w_hi = v_hi * v_hi
    # The velocity term |v| c: c between its node values over the cells.
    c_abs = 0.0
    for g in range(g_a, g_z + 1):
        c = groups[g, 4 * n]
        if not np.isfinite(c):
            return False, guess  # (max would drop a NaN)
        c_abs = max(c_abs, c)
    if not v_hi * c_abs * (1.0 + _DENSE_MARGIN) < rate_limit:
        return False, guess
    for jj in range(n):
        p_lo = np.inf
        p_hi = -np.inf
        q_lo = np.inf
        q_hi = -np.inf
        for g in range(g_a, g_z + 1):
            if not np.isfinite(groups[g, 4 * jj]):
                return False, guess  # (so are the group's other bounds)
            p_lo = min(p_lo, groups[g, 4 * jj])
            p_hi = max(p_hi, groups[g, 4 * jj + 1])
            q_lo = min(q_lo, groups[g, 4 * jj + 2])
            q_hi = max(q_hi, groups[g, 4 * jj + 3])
        # Interval products p a and q v^2 (v^2 > 0), their sum's largest magnitude.
        pa_lo = min(p_lo * a_lo, p_lo * a_hi, p_hi * a_lo, p_hi * a_hi)
        pa_hi = max(p_lo * a_lo, p_lo * a_hi, p_hi * a_lo, p_hi * a_hi)
        qw_lo = min(q_lo * w_lo, q_lo * w_hi)
        qw_hi = max(q_hi * w_lo, q_hi * w_hi)
        low, high = pa_lo + qw_lo, pa_hi + qw_hi
        if not (np.isfinite(low) and np.isfinite(high)):
            return False, guess
        top = max(abs(low), abs(high))
        size = max(abs(p_lo), abs(p_hi)) * max(abs(a_lo), abs(a_hi)) \
            + max(abs(q_lo), abs(q_hi)) * w_hi
        if not top + _DENSE_MARGIN * size < rate_limit:
            return False, guess
    return True, guess


def dense_scan_loop(T2: np.ndarray, A: np.ndarray, D: np.ndarray, c: int, v_start: float,
                    total: float, verify_dt: float, verify_dx: float, per_phase: int,
                    max_samples: float, hint: float, first_only: bool, bad: np.ndarray,
                    has_v_lim: bool, v_off: float, xp: np.ndarray, fp: np.ndarray, tol: float,
                    has_rate: bool, r_off: float, s_lo: float, h: float, count: int,
                    table: np.ndarray, n: int) -> int:
    """:func:`dense_scan_blocks_loop` with runs of :data:`DENSE_BLOCK` samples.

    The rate table's group bounds (:func:`_table_groups`) are formed once
    per table. ``DENSE_BLOCK`` 0: the reference scan, every sample formed.
    """
    block = DENSE_BLOCK
    groups = _table_groups(table, n) if block > 1 and has_rate else _NO_CELL_GROUPS
    return dense_scan_blocks_loop(T2, A, D, c, v_start, total, verify_dt, verify_dx, per_phase,
                                  max_samples, hint, first_only, bad, has_v_lim, v_off, xp, fp,
                                  tol, has_rate, r_off, s_lo, h, count, table, n, block, groups)


#: The group bounds passed where no rate table is checked by blocks.
_NO_CELL_GROUPS = np.full((1, 1), np.nan)


@_jit
def dense_scan_blocks_loop(T2: np.ndarray, A: np.ndarray, D: np.ndarray, c: int,
                           v_start: float, total: float, verify_dt: float, verify_dx: float,
                           per_phase: int, max_samples: float, hint: float, first_only: bool,
                           bad: np.ndarray, has_v_lim: bool, v_off: float, xp: np.ndarray,
                           fp: np.ndarray, tol: float, has_rate: bool, r_off: float,
                           s_lo: float, h: float, count: int, table: np.ndarray, n: int,
                           block: int, groups: np.ndarray) -> int:
    """Run the dense check of candidate ``c``, its sample times formed inside.

    ``asymmetric._dense_violations`` followed by :func:`dense_bad_loop`,
    operation for operation, without the arrays of sample times: the
    speed at the profile's knots (as ``evaluate_batch`` at the cumulative
    durations) gives their count ``m``; the times are
    ``numpy.linspace(0, total, m)`` (``k * (total / (m - 1))``, the last
    one ``total``) followed by ``per_phase`` points of every phase
    (``tau_k + T_k (i / per_phase)``). With ``first_only`` they are scanned
    from ``rint(hint (m - 1))`` on, wrapping around, up to the first
    violation; else all of them, in order.

    Runs of up to ``block`` samples met in the scan (consecutive times of
    one part: the linspace less its last time, or one phase's points) that
    :func:`_dense_block_clear` shows free of violations are passed without
    being formed, a run not passed is tried again in runs of ``block // 4``,
    and every other sample is formed and checked as in the
    sample-by-sample scan (``block`` 0 or 1, the reference). A run passes
    only where none of its samples is a violation or non-finite, so the
    violating times and their order are the same (tested): a feasible
    candidate's ~10^4 samples were ~13 % of a TOAS plan's CPU (diamond).

    ``T2`` (N, 7), ``A``, ``D`` (N,): the fitted candidates; ``total`` the
    candidate's duration as ``numpy.sum`` forms it (s). The violating
    times go to ``bad`` (as many as ``max_samples + 7 per_phase``), in
    the order met; returns their count, or -1 where a non-finite value
    leaves the case to the numpy reference. ``groups``: the rate table's
    :func:`table_groups_loop` bounds (read where ``has_rate`` and
    ``block`` > 1).
    """
    J = np.empty(7)
    _jerks(T2, A, D, c, J)
    T = T2[c]
    tau, xb, vb, ab = profile_knots(T, J, v_start)
    v_peak = -np.inf
    for k in range(8):
        x, v, a = _profile_state(tau[k], J, tau, xb, vb, ab)
        if not np.isfinite(v):
            return -1
        if v > v_peak:
            v_peak = v
    if not np.isfinite(total):
        return -1
    per_time = total / verify_dt
    per_space = total * v_peak / verify_dx
    # int(min(ceil(max(per_time, per_space)) + 1, max_samples)), as Python does it.
    most = per_space if per_space > per_time else per_time
    if not np.isfinite(most):
        return -1
    m_f = np.ceil(most) + 1.0
    if max_samples < m_f:
        m_f = max_samples
    m = int(m_f)
    step = total / (m - 1) if m > 1 else 0.0
    count_times = m + 7 * per_phase
    first = 0
    if first_only:
        first = min(max(int(np.rint(hint * (m - 1))), 0), count_times - 1)
    found = 0
    guess = 0
    limit = 1.0 + tol
    # Blocks only where the profile's knots and jerks are finite (a block's
    # bounds then are, or it is not passed), the times are spaced and the
    # limit's factor is positive (a bound times a negative factor is not
    # monotone in the bound: with 1 + tol <= 0 and negative limit values a
    # block could pass where a sample breaks).
    blocks = block > 1 and m > 2 and per_phase > 0 and np.isfinite(step) and limit > 0.0
    for k in range(8):
        blocks = blocks and np.isfinite(tau[k]) and np.isfinite(xb[k]) \
            and np.isfinite(vb[k]) and np.isfinite(ab[k])
    for k in range(7):
        blocks = blocks and np.isfinite(J[k])
    # A block not passed is tried again in quarters (the samples near a
    # binding limit are usually a few of its own); a quarter not passed is
    # checked sample by sample.
    quarter = block // 4
    split_until = 0  # scan steps before it lie in a block not passed
    plain_until = 0  # scan steps before it are checked one by one
    k_step = 0
    while k_step < count_times:
        q = first + k_step
        if q >= count_times:
            q -= count_times
        if blocks and k_step >= plain_until:
            size = block if k_step >= split_until else quarter
            end = _run_end(q, k_step, first, m, per_phase, split_until, size)
            if end - q >= 2:
                clear, guess = _dense_block_clear(
                    _dense_time(q, m, step, total, tau, T, per_phase),
                    _dense_time(end - 1, m, step, total, tau, T, per_phase), J, tau, xb, vb,
                    ab, guess, has_v_lim, v_off, xp, fp, limit, has_rate, r_off, s_lo, h,
                    count, n, groups, limit)
                if clear:
                    k_step += end - q
                    continue
                if size == block and quarter >= 2:
                    split_until = k_step + (end - q)
                    continue
                plain_until = k_step + (end - q)
        t = _dense_time(q, m, step, total, tau, T, per_phase)
        x, v, a = _profile_state(t, J, tau, xb, vb, ab)
        if not (np.isfinite(x) and np.isfinite(v) and np.isfinite(a)):
            return -1
        hit, guess = _dense_hit(x, v, a, guess, has_v_lim, v_off, xp, fp, limit, has_rate,
                                r_off, s_lo, h, count, table, n)
        if hit:
            bad[found] = t
            found += 1
            if first_only:
                return found
        k_step += 1
    return found


@_jit
def _fastest_phases(dv: float, a_max: float, j_max: float) -> Tuple[float, float]:
    """``transitions.transition_phases`` of one speed change, operation for operation."""
    if dv < 0.0:  # numpy.maximum(dv, 0): NaN and -0.0 stay
        dv = 0.0
    if dv * j_max > a_max * a_max:
        return a_max / j_max, dv / a_max - a_max / j_max
    return np.sqrt(dv / j_max), 0.0


@_jit
def family_type1_loop(length: float, vs: float, ve: float, p: np.ndarray, j_acc: np.ndarray,
                      j_dec: np.ndarray, a_acc: np.ndarray, a_dec: np.ndarray,
                      out: np.ndarray) -> None:
    """``time_optimal.family_durations`` of Type 1 (same operations) into ``out`` (M, 7).

    ``p`` (M,) peak speeds (m/s) and the block limits (M,) of each row.
    """
    for m in range(p.shape[0]):
        _family_row(length, vs, ve, p[m], a_acc[m], a_dec[m], j_acc[m], j_dec[m], out, m)


@_jit
def _family_row(length: float, vs: float, ve: float, vp: float, aa: float, ad: float,
                ja: float, jd: float, out: np.ndarray, m: int) -> None:
    """Row ``m`` of :func:`family_type1_loop` (Type 2.1's with ``ve = vp``) into ``out``.

    Peak speed ``vp`` and end speed ``ve`` (m/s), the blocks' accelerations
    ``aa``, ``ad`` (m/s^2) and jerks ``ja``, ``jd`` (m/s^3).
    """
    t1, t2 = _fastest_phases(vp - vs, aa, ja)
    t5, t6 = _fastest_phases(vp - ve, ad, jd)
    # transitions.block_distance of each block (_block_distance: the same operations).
    gap = length - (_block_distance(vs, vp, aa, ja) + _block_distance(vp, ve, ad, jd))
    out[m, 0] = t1
    out[m, 1] = t2
    out[m, 2] = t1
    # numpy.maximum(gap, 0) / v_peak (NaN propagates), NaN where the blocks overrun L.
    out[m, 3] = (gap if gap >= 0.0 or np.isnan(gap) else 0.0) / vp
    if gap < -1e-12 * length:
        out[m, 3] = np.nan
    out[m, 4] = t5
    out[m, 5] = t6
    out[m, 6] = t5


@_jit
def _ramp_moment(t1: float, t2: float, t3: float) -> float:
    """Return the distance moment of a jerk-limited ramp with phases t1, t2, t3 (s^2).

    The acceleration (or deceleration) block's distance is ``v0 (t1 + t2 + t3)
    + a * moment``; the operations are those of the numpy references, in
    their order.
    """
    return t1 * t1 / 6.0 + 0.5 * t1 * t2 + 0.5 * t2 * t2 + (0.5 * t1 + t2) * t3 \
        + t3 * t3 / 3.0


#: Columns of :func:`_skewed_columns` (families or members formed side by side
#: by :func:`family_skewed_type1_loop` and :func:`skewed_top_loop`).
SKEWED_BLOCK = 16


@_jit
def _skewed_columns(vs: float, v_peak: np.ndarray, v_end: np.ndarray, shapes: np.ndarray,
                    t: np.ndarray, distance: np.ndarray) -> None:
    """``time_optimal._skewed_phases`` of both blocks and their distance, column by column.

    Column ``q``: peak and end speed ``v_peak[q]``, ``v_end[q]`` (m/s), block
    limits ``shapes[:, q]`` (J1, J3, a_acc, J5, J7, a_dec); out: the phase
    durations ``t[:, q]`` (7, s; row 3, the cruise, is left as it is) and
    the blocks' distance ``distance[q]`` (m), as ``time_optimal._skewed_durations``
    forms it. The numpy references' operations in their order, written out
    with their conditionals as selects: the columns are independent, and a
    loop body without calls or branches is one LLVM vectorises (the
    divisions and square roots, most of the work, several columns per
    instruction; one family after another, the skewed families' bisection
    was a third of the diamond's seed searches). The same bits as the numpy
    references; the tests compare with their families and bisection.
    """
    for q in range(v_peak.shape[0]):
        vp = v_peak[q]
        j1 = shapes[0, q]
        j3 = shapes[1, q]
        a_acc = shapes[2, q]
        j5 = shapes[3, q]
        j7 = shapes[4, q]
        a_dec = shapes[5, q]
        # _skewed_phases(vp - vs, a_acc, j1, j3)
        dv = vp - vs
        dv = max(dv, 0.0) if dv == dv else dv
        k = 0.5 * (1.0 / j1 + 1.0 / j3)
        acc = min(a_acc, np.sqrt(dv / k)) if dv == dv else dv
        t_const = (dv - a_acc * a_acc * k) / a_acc if acc >= a_acc else 0.0
        t_const = max(t_const, 0.0) if t_const == t_const else t_const
        t1, t2, t3 = acc / j1, t_const, acc / j3
        # _skewed_phases(vp - v_end, a_dec, j7, j5)
        dv = vp - v_end[q]
        dv = max(dv, 0.0) if dv == dv else dv
        k = 0.5 * (1.0 / j7 + 1.0 / j5)
        dec = min(a_dec, np.sqrt(dv / k)) if dv == dv else dv
        t_const = (dv - a_dec * a_dec * k) / a_dec if dec >= a_dec else 0.0
        t_const = max(t_const, 0.0) if t_const == t_const else t_const
        t7, t6, t5 = dec / j7, t_const, dec / j5
        # The blocks' distance (_ramp_moment written out).
        a_big = t1 + 2.0 * t2 + t3
        c_big = t5 + 2.0 * t6 + t7
        p_acc = t1 * t1 / 6.0 + 0.5 * t1 * t2 + 0.5 * t2 * t2 + (0.5 * t1 + t2) * t3 \
            + t3 * t3 / 3.0
        p_dec = t5 * t5 / 6.0 + 0.5 * t5 * t6 + 0.5 * t6 * t6 + (0.5 * t5 + t6) * t7 \
            + t7 * t7 / 3.0
        t_dec = t5 + t6 + t7
        a_t = a_big if a_big > 0.0 else np.inf
        c_t = c_big if c_big > 0.0 else np.inf
        a_fit = 2.0 * (vp - vs) / a_t
        d_fit = 2.0 * (vp - v_end[q]) / c_t
        distance[q] = vs * (t1 + t2 + t3) + a_fit * p_acc + vp * t_dec - d_fit * p_dec
        t[0, q] = t1
        t[1, q] = t2
        t[2, q] = t3
        t[4, q] = t5
        t[5, q] = t6
        t[6, q] = t7


@_jit
def family_skewed_type1_loop(length: float, vs: float, ve: float, p: np.ndarray,
                             shapes: np.ndarray, rows: np.ndarray, out: np.ndarray) -> None:
    """``time_optimal.skewed_family_durations`` of Type 1 (same operations) into ``out`` (M, 7).

    ``p`` (M,) peak speeds (m/s); member ``m`` has the block limits
    ``shapes[rows[m]]`` (J1, J3, a_acc, J5, J7, a_dec, as
    :func:`skewed_top_loop` takes them). Formed :data:`SKEWED_BLOCK`
    members at a time by :func:`_skewed_columns` (a short last block
    repeats its last member).
    """
    width = SKEWED_BLOCK
    v_peak = np.empty(width)
    v_end = np.full(width, ve)
    block = np.empty((6, width))
    t = np.zeros((7, width))
    distance = np.empty(width)
    n = p.shape[0]
    for start in range(0, n, width):
        used = min(width, n - start)
        for q in range(width):
            m = start + min(q, used - 1)
            v_peak[q] = p[m]
            for c in range(6):
                block[c, q] = shapes[rows[m], c]
        _skewed_columns(vs, v_peak, v_end, block, t, distance)
        for q in range(used):
            m = start + q
            for c in range(7):
                out[m, c] = t[c, q]
            # numpy.where(gap >= -1e-12 L, numpy.maximum(gap, 0) / v_peak, NaN)
            gap = length - distance[q]
            if gap >= -1e-12 * length:
                out[m, 3] = (gap if gap >= 0.0 else 0.0) / v_peak[q]
            else:
                out[m, 3] = np.nan


@_jit
def skewed_top_loop(end_is_peak: bool, vs: float, ve: float, length: float, lo: np.ndarray,
                    hi: np.ndarray, shapes: np.ndarray, iterations: int,
                    out: np.ndarray) -> None:
    """``time_optimal.skewed_speed_range``'s bisection per family (Types 1 and 2.1).

    ``end_is_peak``: Type 2.1 (the end speed is the parameter), else the
    end speed is ``ve``. ``out[m]`` gets the range's top (NaN: none fits).

    The families whose top does not fit and whose bottom does are bisected
    :data:`SKEWED_BLOCK` at a time, side by side (:func:`_skewed_columns`;
    a short last block repeats its last family), as the numpy bisection
    bisects all at once: ``iterations``
    steps, fewer where every bracket of the block has closed to
    neighbouring floats (each further step would test ``a``, which fits,
    or ``b``, which does not, and keep both: the same result).
    """
    n = shapes.shape[0]
    width = SKEWED_BLOCK
    a = np.empty(width)
    b = np.empty(width)
    block = np.empty((6, width))
    mid = np.empty(width)
    end = np.full(width, ve)
    t = np.empty((7, width))
    distance = np.empty(width)
    top_fits = np.empty(width, dtype=np.bool_)
    # Each family's top and bottom, tested by blocks too: the top fits (the
    # range's top is the limit), the bottom does not (no member fits), or
    # the family is bisected.
    todo = np.empty(n, dtype=np.intp)
    n_todo = 0
    for start in range(0, n, width):
        used = min(width, n - start)
        for bottom in range(2):
            for q in range(width):
                m = start + min(q, used - 1)
                for c in range(6):
                    block[c, q] = shapes[m, c]
                mid[q] = lo[m] if bottom else hi[m]
                if end_is_peak:
                    end[q] = mid[q]
            _skewed_columns(vs, mid, end, block, t, distance)
            for q in range(used):
                m = start + q
                fits = distance[q] <= length
                if not bottom:
                    top_fits[q] = fits
                elif top_fits[q]:
                    out[m] = hi[m]
                elif not fits:
                    out[m] = np.nan
                else:
                    todo[n_todo] = m
                    n_todo += 1
    for start in range(0, n_todo, width):
        used = min(width, n_todo - start)
        for q in range(width):
            m = todo[start + min(q, used - 1)]
            a[q] = lo[m]
            b[q] = hi[m]
            for c in range(6):
                block[c, q] = shapes[m, c]
        for _ in range(iterations):
            open_ = False
            for q in range(width):
                mid[q] = 0.5 * (a[q] + b[q])
                open_ |= not (mid[q] == a[q] or mid[q] == b[q])
                if end_is_peak:
                    end[q] = mid[q]
            if not open_:
                break
            _skewed_columns(vs, mid, end, block, t, distance)
            for q in range(width):
                fits = distance[q] <= length
                a[q] = mid[q] if fits else a[q]
                b[q] = b[q] if fits else mid[q]
        for q in range(used):
            out[todo[start + q]] = a[q]


@_jit
def _block_distance(v0: float, v1: float, a_max: float, j_max: float) -> float:
    """``transitions._block_distance_float`` (same operations)."""
    t1, t2 = _fastest_phases(abs(v1 - v0), a_max, j_max)  # abs: the clamp never acts
    return 0.5 * (v0 + v1) * (2.0 * t1 + t2)


@_jit
def _peak_gap(vp: float, vs: float, ve: float, aa: float, ad: float, ja: float, jd: float,
              length: float) -> float:
    return _block_distance(vs, vp, aa, ja) + _block_distance(vp, ve, ad, jd) - length


@_jit
def _brent_peak(xa: float, xb: float, xtol: float, rtol: float, maxiter: int, vs: float,
                ve: float, aa: float, ad: float, ja: float, jd: float,
                length: float) -> Tuple[float, bool]:
    """Brent's bracketing root search of :func:`_peak_gap` between ``xa`` and ``xb``.

    The steps of scipy's ``brentq`` (its C implementation, in the same
    order), so the root is the one ``scipy.optimize.brentq`` returns.
    Returns ``(root, ok)``; ``ok`` False where scipy would raise (a NaN, no
    sign change, no convergence): the caller then asks scipy itself.
    """
    x_pre, x_cur = xa, xb
    x_blk, f_blk, s_pre, s_cur = 0.0, 0.0, 0.0, 0.0
    f_pre = _peak_gap(x_pre, vs, ve, aa, ad, ja, jd, length)
    f_cur = _peak_gap(x_cur, vs, ve, aa, ad, ja, jd, length)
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
        f_cur = _peak_gap(x_cur, vs, ve, aa, ad, ja, jd, length)
        if f_cur != f_cur:
            return 0.0, False
    return x_cur, False


@_jit
def peak_speed_loop(length: float, vs: float, ve: float, cap: float, a_acc: np.ndarray,
                    a_dec: np.ndarray, j_acc: np.ndarray, j_dec: np.ndarray,
                    out: np.ndarray, state: np.ndarray) -> None:
    """``transitions.max_peak_velocity`` for every block-limit set (same operations).

    ``state[m]``: 1 ``out[m]`` is the peak speed, 0 none fits (None), -1
    left to the Python version (where scipy would raise).
    """
    v_low = max(vs, ve)
    for m in range(a_acc.shape[0]):
        aa, ad, ja, jd = a_acc[m], a_dec[m], j_acc[m], j_dec[m]
        if _peak_gap(cap, vs, ve, aa, ad, ja, jd, 0.0) <= length:
            out[m] = cap
            state[m] = 1
            continue
        if _peak_gap(v_low, vs, ve, aa, ad, ja, jd, 0.0) > length:
            state[m] = 0
            continue
        # Both blocks acceleration-saturated: distance is quadratic in v_peak.
        qa = 0.5 / aa + 0.5 / ad
        qb = 0.5 * aa / ja + 0.5 * ad / jd
        qc = (-(vs * vs) / (2.0 * aa) + vs * aa / (2.0 * ja) - (ve * ve) / (2.0 * ad)
              + ve * ad / (2.0 * jd) - length)
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            vp = (-qb + np.sqrt(disc)) / (2.0 * qa)
            if (v_low <= vp and vp <= cap and (vp - vs) * ja >= aa * aa
                    and (vp - ve) * jd >= ad * ad):
                out[m] = vp
                state[m] = 1
                continue
        root, ok = _brent_peak(v_low, cap, 1e-15 * max(cap, 1e-300), 1e-15, 200, vs, ve, aa,
                               ad, ja, jd, length)
        out[m] = root
        state[m] = 1 if ok else -1


@_jit
def fit_type1_loop(T: np.ndarray, total: np.ndarray, threshold: np.ndarray, length: float,
                   vs: float, ve: float, a_acc: np.ndarray, a_dec: np.ndarray,
                   v_end: np.ndarray) -> None:
    """``candidates.fit_candidates`` of Type 1 (same operations), T4 repaired in place.

    ``T`` (N, 7) durations after the type's zeroing; ``total`` (N,) their
    sums and ``threshold`` (N,) ``1e-14 max(total, 1e-300)^3`` (numpy's
    reduction, the cube as two products, formed by the caller); outputs (N,).
    """
    t4_cruise = length / vs if vs > 0.0 else np.inf
    for c in range(T.shape[0]):
        t1, t2, t3, t4, t5, t6, t7 = T[c, 0], T[c, 1], T[c, 2], T[c, 3], T[c, 4], T[c, 5], \
            T[c, 6]
        a_t = t1 + 2.0 * t2 + t3
        c_t = t5 + 2.0 * t6 + t7
        p_acc = _ramp_moment(t1, t2, t3)
        p_dec = _ramp_moment(t5, t6, t7)
        t_dec = t5 + t6 + t7
        # solve_type1
        m11 = 0.5 * a_t
        m12 = -0.5 * c_t
        m21 = p_acc + 0.5 * a_t * (t4 + t_dec)
        m22 = -p_dec
        r1 = ve - vs
        r2 = length - vs * total[c]
        det = m11 * m22 - m12 * m21
        if abs(det) <= threshold[c]:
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
            T[c, 3] = (length - vs * t_dec + d_only * p_dec) / vs
            acc, dec = 0.0, d_only
        elif only_acc:
            a_only = 2.0 * (ve - vs) / a_t
            T[c, 3] = (length - vs * (t1 + t2 + t3) - a_only * p_acc) / ve
            acc, dec = a_only, 0.0
        elif neither:
            T[c, 3] = t4_cruise
            acc, dec = 0.0, 0.0
        if vs != ve and neither:
            acc = np.nan  # a pure cruise cannot change speed
        a_acc[c] = acc
        a_dec[c] = dec
        v_end[c] = vs + 0.5 * acc * a_t - 0.5 * dec * c_t


@_jit
def symmetric_type1_loop(length: float, vs: float, ve: float, v_max: float, a_max: float,
                         j_max: float, out: np.ndarray) -> int:
    """``symmetric.plan_symmetric_candidate``'s Type 1 plan in one call (same operations).

    ``time_optimal.time_optimal_durations`` (its speed range by
    :func:`peak_speed_loop`, the member by :func:`family_type1_loop`, each
    on one block-limit set, both blocks ``a_max``, ``j_max``) and
    ``candidates.fit_candidates`` of that member (the type's zero columns,
    the sum in order, :func:`fit_type1_loop`), as ``_fit_population``
    forms them. ``out`` (17,): the fitted durations (7), a_acc, a_dec,
    v_end, then the member's durations before the fit (7).

    Returns
    -------
    int
        1 planned; 0 no member fits into ``length`` (the speed range is
        None); -1 the speed range is left to scipy (the caller plans it).
    """
    a = np.empty(1)
    a[0] = a_max
    j = np.empty(1)
    j[0] = j_max
    top = np.empty(1)
    state = np.empty(1, dtype=np.int8)
    peak_speed_loop(length, vs, ve, v_max, a, a, j, j, top, state)
    if state[0] != 1:
        return int(state[0])
    T = np.empty((1, 7))
    family_type1_loop(length, vs, ve, top, j, j, a, a, T)
    for k in range(7):
        out[10 + k] = T[0, k]
    if ve >= v_max:  # SegmentProblem.zero_mask of Type 1
        for k in range(4, 7):
            T[0, k] = 0.0
    if vs >= v_max:
        for k in range(3):
            T[0, k] = 0.0
    total = np.empty(1)
    threshold = np.empty(1)
    acc = 0.0
    for k in range(7):
        acc += T[0, k]
    total[0] = acc
    largest = max(acc, 1e-300)
    threshold[0] = 1e-14 * (largest * largest * largest)
    a_acc = np.empty(1)
    a_dec = np.empty(1)
    v_end = np.empty(1)
    fit_type1_loop(T, total, threshold, length, vs, ve, a_acc, a_dec, v_end)
    for k in range(7):
        out[k] = T[0, k]
    out[7] = a_acc[0]
    out[8] = a_dec[0]
    out[9] = v_end[0]
    return 1


@_jit
def _zeroed_sums(T: np.ndarray, zero: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Zero the type's columns ``zero`` of ``T`` (N, 7) in place; return the rows' sums.

    Each row's sum of durations (s) and its degeneracy threshold
    ``1e-14 * max(sum, 1e-300) ** 3`` (s^3), (N,) each, as
    ``_Evaluator._fit_compiled`` forms them for :func:`fit_type1_loop`.
    """
    n = T.shape[0]
    total = np.empty(n)
    threshold = np.empty(n)
    for i in range(n):
        for j in zero:
            T[i, j] = 0.0
        acc = 0.0
        for j in range(7):
            acc += T[i, j]
        total[i] = acc
        largest = max(acc, 1e-300)
        threshold[i] = 1e-14 * (largest * largest * largest)
    return total, threshold


@_jit
def _fit_population(T: np.ndarray, zero: np.ndarray, length: float, vs: float, ve: float,
                    bounds: Tuple[float, ...], phase: np.ndarray, fraction: np.ndarray,
                    has_v_lim: bool, v_off: float, xp: np.ndarray, fp: np.ndarray, tol: float,
                    margin: float, has_rate: bool, r_off: float, s_lo: float, h: float,
                    count: int, table: np.ndarray, n_table: int, r_bound: float,
                    groups: np.ndarray, a_acc: np.ndarray, a_dec: np.ndarray,
                    v_fit: np.ndarray, status: np.ndarray) -> int:
    """Fit and check the candidates ``T`` (N, 7) in place as ``_Evaluator._fit_compiled`` does.

    The type's zero columns, each row's sum and degeneracy threshold,
    :func:`fit_type1_loop` (``a_acc``, ``a_dec``, ``v_fit`` (N,) filled, T4
    repaired) and :func:`feasible_loop` (``status`` (N,)); returns its count
    of undecided rows.
    """
    total, threshold = _zeroed_sums(T, zero)
    fit_type1_loop(T, total, threshold, length, vs, ve, a_acc, a_dec, v_fit)
    return feasible_loop(T, a_acc, a_dec, v_fit, True, bounds, vs, ve, phase, fraction,
                         has_v_lim, v_off, xp, fp, tol, margin, has_rate, r_off, s_lo, h,
                         count, table, n_table, r_bound, groups, status)


@_jit
def seed_grid_type1_loop(lo: np.ndarray, hi: np.ndarray, frac: np.ndarray, rounds: int,
                         skewed: bool, shapes: np.ndarray, zero: np.ndarray, length: float,
                         vs: float,
                         ve: float, bounds: Tuple[float, ...], phase: np.ndarray,
                         fraction: np.ndarray, has_v_lim: bool, v_off: float, xp: np.ndarray,
                         fp: np.ndarray, tol: float, margin: float, has_rate: bool,
                         r_off: float, s_lo: float, h: float, count: int, table: np.ndarray,
                         n_table: int, r_bound: float, best: np.ndarray,
                         have: np.ndarray) -> Tuple[int, int]:
    """Run the seed grid bisection of ``asymmetric._seeds_for_scales`` for Type 1 families.

    Rows are scale pairs: ``lo``, ``hi`` (R,) their speed-parameter ranges
    (m/s; updated in place), ``shapes`` their block limits: (R, 4) j_acc,
    j_dec (m/s^3), a_acc, a_dec (m/s^2) of the symmetric families, or with
    ``skewed`` (R, 6) J1, J3, a_acc, J5, J7, a_dec of the skewed ones (as
    ``time_optimal.skewed_speed_range`` takes them).
    Per round, the pairs still open get the grid ``lo + (hi - lo) * frac``
    (``frac`` (g,)), their family members (:func:`family_type1_loop` or
    :func:`family_skewed_type1_loop`), fitted
    and checked as ``_Evaluator._fit_compiled`` does with each pair a group
    (:func:`fit_type1_loop`, :func:`feasible_loop`); the largest feasible
    point of a pair is its seed (``best`` (R, 7), ``have`` (R,)) and brackets
    the next round, a pair without one closes. At most ``rounds`` rounds.

    Returns
    -------
    status : int
        0 done; 1 a candidate was left undecided by ``feasible_loop`` (the
        numpy check must settle it: the caller runs the Python bisection).
    evaluations : int
        Candidates fitted.
    """
    code, evaluations, _ = _bounded_seed_grid(
        lo, hi, frac, rounds, skewed, shapes, False, np.inf, frac, zero, length, vs, ve, bounds,
        phase, fraction, has_v_lim, v_off, xp, fp, tol, margin, has_rate, r_off, s_lo, h,
        count, table, n_table, r_bound, best, have)
    return code, evaluations


#: Relative margin of the seed grids' branch and bound
#: (:func:`_bounded_seed_grid`): a pair is left where its bracket's top is
#: slower than the best seed by more than this (far above the rounding of
#: a 7-term sum, ~1e-15, and the largest rise of a family's weighted
#: duration between neighbouring grid points measured on the path suite,
#: below 1e-12 relative).
PRUNE_MARGIN = 1e-9


@_jit
def _row_cost(T: np.ndarray, i: int, weights: np.ndarray) -> float:
    """Return ``T[i] @ weights``, summed in order."""
    cost = 0.0
    for j in range(T.shape[1]):
        cost += T[i, j] * weights[j]
    return cost


@_jit
def _close_round(status: np.ndarray, T: np.ndarray, P: np.ndarray, active: np.ndarray,
                 n_active: int, g: int, best: np.ndarray, have: np.ndarray, lo: np.ndarray,
                 hi: np.ndarray, upper: np.ndarray) -> int:
    """Take one round of a seed grid bisection: each open pair's seed and next bracket.

    The pairs ``active[:n_active]``, ``g`` members each (rows ``r g`` to
    ``r g + g - 1`` of ``T`` (N, 7), their speed parameters ``P`` (N,),
    their check ``status`` (N,)): a pair's largest feasible member is its
    seed (``best[row]``, ``have[row]``) and brackets the next round with the
    member above it (``lo[row]``, ``hi[row]``; ``upper[row]`` that
    member's row of ``T``); a pair without one closes. Returns how many
    pairs stay open, first in ``active``, in order.
    """
    still = 0
    for r in range(n_active):
        row = active[r]
        top = -1
        for k in range(g - 1, -1, -1):
            if status[r * g + k] == 1:
                top = k
                break
        if top >= 0:
            for j in range(7):
                best[row, j] = T[r * g + top, j]
            have[row] = True
            lo[row] = P[r * g + top]
            hi[row] = P[r * g + min(top + 1, g - 1)]
            upper[row] = r * g + min(top + 1, g - 1)
        else:
            hi[row] = lo[row]
        if hi[row] > lo[row]:
            active[still] = row
            still += 1
    return still


@_jit
def _bounded_seed_grid(lo: np.ndarray, hi: np.ndarray, frac: np.ndarray, rounds: int,
                       skewed: bool, shapes: np.ndarray, prune: bool, bound: float,
                       weights: np.ndarray, zero: np.ndarray, length: float, vs: float, ve: float,
                       bounds: Tuple[float, ...], phase: np.ndarray, fraction: np.ndarray,
                       has_v_lim: bool, v_off: float, xp: np.ndarray, fp: np.ndarray,
                       tol: float, margin: float, has_rate: bool, r_off: float, s_lo: float,
                       h: float, count: int, table: np.ndarray, n_table: int, r_bound: float,
                       best: np.ndarray, have: np.ndarray) -> Tuple[int, int, int]:
    """:func:`seed_grid_type1_loop` with a branch and bound on the seeds' weighted sums.

    With ``prune`` (else this is :func:`seed_grid_type1_loop`), ``bound``
    is the weighted sum (``T @ weights``, ``weights`` (7,), all equal) of
    the best seed known before the call (inf: none), lowered by every seed
    found. A family's duration falls with its speed parameter, so a seed
    bisected from a grid point lies between its member and the member
    above it. Each round checks the pairs fastest top member first
    (:func:`_bounded_population`) and skips a member whose member above
    is slower than the bound by more than :data:`PRUNE_MARGIN` (relative);
    after a round, a pair still open whose bracket's top (the member above
    its seed) is that slow is closed, its seed kept as it is. So the best
    seed, its pair and every seed at least as fast are those of the
    unbounded bisection, bit for bit; other pairs' seeds may be less
    bisected (slower) or missing, and a grid finds a seed exactly where
    the unbounded one does while the bound is inf.

    Returns
    -------
    status, evaluations : int
        As :func:`seed_grid_type1_loop`.
    pruned : int
        Pairs closed and members skipped by the bound.
    """
    n_rows = lo.shape[0]
    g = frac.shape[0]
    active = np.arange(n_rows)
    n_active = n_rows
    evaluations = 0
    pruned = 0
    upper = np.empty(n_rows, dtype=np.intp)
    best_cost = np.empty(2)  # the bound and the rows it skipped
    best_cost[0] = bound
    best_cost[1] = 0.0
    for round_ in range(rounds):
        size = n_active * g
        P = np.empty(size)
        src = np.empty(size, dtype=np.intp)
        groups = np.empty(size, dtype=np.intp)
        for r in range(n_active):
            row = active[r]
            span = hi[row] - lo[row]
            for k in range(g):
                i = r * g + k
                P[i] = lo[row] + span * frac[k]
                src[i] = row
                groups[i] = r
        T = np.empty((size, 7))
        if skewed:
            family_skewed_type1_loop(length, vs, ve, P, shapes, src, T)
        else:
            ja = np.empty(size)
            jd = np.empty(size)
            aa = np.empty(size)
            ad = np.empty(size)
            for i in range(size):
                ja[i] = shapes[src[i], 0]
                jd[i] = shapes[src[i], 1]
                aa[i] = shapes[src[i], 2]
                ad[i] = shapes[src[i], 3]
            family_type1_loop(length, vs, ve, P, ja, jd, aa, ad, T)
        status = np.empty(size, dtype=np.int8)
        if prune:
            undecided = _bounded_population(T, zero, length, vs, ve, bounds, phase, fraction,
                                            has_v_lim, v_off, xp, fp, tol, margin, has_rate,
                                            r_off, s_lo, h, count, table, n_table, r_bound,
                                            groups, g, weights, best_cost, status)
        else:
            undecided = _fit_population(T, zero, length, vs, ve, bounds, phase, fraction,
                                        has_v_lim, v_off, xp, fp, tol, margin, has_rate, r_off,
                                        s_lo, h, count, table, n_table, r_bound, groups,
                                        np.empty(size), np.empty(size), np.empty(size), status)
        evaluations += size
        if undecided:
            return 1, evaluations, pruned
        still = _close_round(status, T, P, active, n_active, g, best, have, lo, hi, upper)
        if prune and round_ + 1 < rounds:
            # The bound: pairs whose bracket cannot hold a seed as fast as
            # the best one close (NaN sums never do). Each pair still open
            # has a seed and its bracket's top member (row upper[row]).
            kept = 0
            bound = best_cost[0]
            for q in range(still):
                row = active[q]
                if _row_cost(T, upper[row], weights) > bound + PRUNE_MARGIN * abs(bound):
                    pruned += 1
                else:
                    active[kept] = row
                    kept += 1
            still = kept
        n_active = still
        if n_active == 0:
            break
    return 0, evaluations, pruned + int(best_cost[1])


@_jit
def _bounded_population(T: np.ndarray, zero: np.ndarray, length: float, vs: float, ve: float,
                        bounds: Tuple[float, ...], phase: np.ndarray, fraction: np.ndarray,
                        has_v_lim: bool, v_off: float, xp: np.ndarray, fp: np.ndarray,
                        tol: float, margin: float, has_rate: bool, r_off: float, s_lo: float,
                        h: float, count: int, table: np.ndarray, n_table: int,
                        r_bound: float, groups: np.ndarray, g: int, weights: np.ndarray,
                        best: np.ndarray, status: np.ndarray) -> int:
    """:func:`_fit_population` of a seed grid's round, bounded by the best seed's cost.

    ``T`` (N, 7), N = P g: P pairs' g members each (group ``groups``). The
    same fits; the pairs are then checked fastest top member first (the
    stable order of its weighted sum), each from its top member down, by
    :func:`_feasible_core` with the rows' bounds (the weighted sum of the
    member above) and sums and ``best`` (2,)
    (the bound, and a count of the rows it skipped). Returns the count of
    undecided rows.
    """
    n = T.shape[0]
    total, threshold = _zeroed_sums(T, zero)
    a_acc = np.empty(n)
    a_dec = np.empty(n)
    v_fit = np.empty(n)
    fit_type1_loop(T, total, threshold, length, vs, ve, a_acc, a_dec, v_fit)
    # Per row: the weighted sum of the member above it in its grid (a seed
    # the row leads to lies between the two: the sums fall with the speed
    # parameter), of the top member itself, and its own.
    cost = np.empty((n, 2))
    for i in range(n):
        cost[i, 1] = _row_cost(T, i, weights)
    m = n // g
    key = np.empty(m)
    for r in range(m):
        for k in range(g):
            cost[r * g + k, 0] = cost[r * g + min(k + 1, g - 1), 1]
        key[r] = cost[r * g + g - 1, 1]
    pairs = np.argsort(key, kind="mergesort")
    order = np.empty(n, dtype=np.intp)
    q = 0
    for r in pairs:
        for k in range(g - 1, -1, -1):
            order[q] = r * g + k
            q += 1
    return _feasible_core(T, a_acc, a_dec, v_fit, True, bounds, vs, ve, phase, fraction,
                          has_v_lim, v_off, xp, fp, tol, margin, has_rate, r_off, s_lo, h,
                          count, table, n_table, r_bound, groups, order, cost, best, status)


#: Relative bound (of the sum of the terms' magnitudes) on the difference
#: between two roundings of a 7-term weighted sum in any order, with or
#: without fused multiply-adds: 2 gamma_7 ~ 1.6e-15 (see
#: :func:`seed_population_type1_loop`).
_COST_SLACK = 2e-15


@_jit
def _seed_cost(T: np.ndarray, i: int, weights: np.ndarray) -> Tuple[float, float]:
    """Return row ``i``'s weighted sum ``T[i] @ weights`` (in order) and its rounding slack."""
    cost = 0.0
    size = 0.0
    for j in range(T.shape[1]):
        term = T[i, j] * weights[j]
        cost += term
        size += abs(term)
    return cost, _COST_SLACK * size


@_jit
def _same_row(T: np.ndarray, i: int, j: int) -> bool:
    """Return True where rows ``i`` and ``j`` of ``T`` are equal, the signs of zeros too."""
    for c in range(T.shape[1]):
        if not T[i, c] == T[j, c] or math.copysign(1.0, T[i, c]) != math.copysign(1.0, T[j, c]):
            return False
    return True


@_jit
def _pair_families(sa: np.ndarray, sd: np.ndarray, n: int, skewed: bool, v_low: float,
                   v_max: float, j_max: float, a_acc_max: float, a_dec_max: float,
                   length: float, vs: float, ve: float, top: np.ndarray,
                   state: np.ndarray) -> int:
    """``asymmetric._family``'s speed ranges of the scale pairs ``(sa[k], sd[k])``, k < n.

    The same block limits (each limit times its scale; the skewed
    families' J3, J5 and acceleration limits unscaled) and the same loops:
    :func:`peak_speed_loop` (symmetric) or :func:`skewed_top_loop` with 60
    iterations (skewed, as ``time_optimal.skewed_speed_range``). ``top[k]``
    the range's top (m/s), ``state[k]`` 1 where the pair is kept (its range
    ``(v_low, top[k])``), else 0. Returns -1 where a symmetric pair's peak
    speed is left to scipy (``_family`` then asks ``_family_reference``),
    else 0.
    """
    if skewed:
        shapes = np.empty((n, 6))
        lo = np.empty(n)
        hi = np.empty(n)
        for k in range(n):
            shapes[k, 0] = sa[k] * j_max
            shapes[k, 1] = j_max
            shapes[k, 2] = a_acc_max
            shapes[k, 3] = j_max
            shapes[k, 4] = sd[k] * j_max
            shapes[k, 5] = a_dec_max
            lo[k] = v_low
            hi[k] = v_max
        skewed_top_loop(False, vs, ve, length, lo, hi, shapes, 60, top)
        for k in range(n):
            state[k] = 1 if np.isfinite(top[k]) else 0
        return 0
    ja = np.empty(n)
    jd = np.empty(n)
    aa = np.empty(n)
    ad = np.empty(n)
    for k in range(n):
        ja[k] = sa[k] * j_max
        jd[k] = sd[k] * j_max
        aa[k] = sa[k] * a_acc_max
        ad[k] = sd[k] * a_dec_max
    peak_speed_loop(length, vs, ve, v_max, aa, ad, ja, jd, top[:n], state[:n])
    for k in range(n):
        if state[k] < 0:
            return -1
    return 0


@_jit
def _pair_seeds(sa: np.ndarray, sd: np.ndarray, n: int, skewed: bool, top: np.ndarray,
                state: np.ndarray, v_low: float, j_max: float, a_acc_max: float,
                a_dec_max: float, frac: np.ndarray, rounds: int, weights: np.ndarray,
                prune: bool, bound: float, answers: np.ndarray, asked: np.ndarray,
                journal: Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                               np.ndarray],
                zero: np.ndarray, length: float, vs: float, ve: float,
                bounds: Tuple[float, ...], phase: np.ndarray, fraction: np.ndarray,
                has_v_lim: bool, v_off: float, xp: np.ndarray, fp: np.ndarray, tol: float,
                margin: float, has_rate: bool, r_off: float, s_lo: float, h: float,
                count: int, table: np.ndarray, n_table: int, r_bound: float,
                out: np.ndarray, out_a: np.ndarray, out_b: np.ndarray,
                at: int) -> Tuple[int, int, int]:
    """``asymmetric._seeds_for_scales`` of the pairs ``(sa[k], sd[k])`` with their families.

    ``top``, ``state`` as :func:`_pair_families` leaves them. The kept
    pairs' grid bisection (:func:`seed_grid_type1_loop`, as
    ``asymmetric._compiled_seed_grid`` calls it); their seeds best first
    (the stable order of their weighted sums) into ``out[at:]``, their
    pairs into ``out_a``, ``out_b``. Where the sums cannot tell the order
    (see :func:`seed_population_type1_loop`) it is the caller's answer,
    ``answers[asked[0]:]`` (``asked[0]`` moves past it).

    With ``prune``, the bisection is bounded by ``bound`` (the weighted
    sum of the best seed so far, inf: none; :func:`_bounded_seed_grid`):
    the first seed is that of the unbounded bisection, the others may not
    be.

    ``journal`` keeps each call's seeds between the calls of
    :func:`seed_population_type1_loop` that answer its questions (which
    repeat the same calls): ``counts`` (4,) the calls so far, the calls
    kept, the rows kept and the pairs or rows the bound closed or skipped;
    per call (C,) its seed count, evaluations and first row; the seeds
    (R, 7) in the pairs' order and their pair indices (R,). A call already
    kept is taken from it.

    Returns
    -------
    status : int
        0 done; 1 a candidate was left undecided by ``feasible_loop``; 4 a
        question without its answer: numpy's order of the seeds
        ``out[at:at + found]`` (in their pairs' order).
    evaluations : int
        Candidates fitted.
    found : int
        Seeds written.
    """
    counts, j_found, j_eval, j_start, j_seeds, j_index = journal
    call = counts[0]
    counts[0] += 1
    if call < counts[1]:
        found, evaluations, start = j_found[call], j_eval[call], j_start[call]
    else:
        kept = 0
        for k in range(n):
            if state[k] == 1:
                kept += 1
        rows = np.empty(kept, dtype=np.intp)
        lo = np.empty(kept)
        hi = np.empty(kept)
        block = np.empty((kept, 6 if skewed else 4))
        r = 0
        for k in range(n):
            if state[k] != 1:
                continue
            rows[r] = k
            lo[r] = v_low
            hi[r] = top[k]
            if skewed:
                block[r, 0] = sa[k] * j_max
                block[r, 1] = j_max
                block[r, 2] = a_acc_max
                block[r, 3] = j_max
                block[r, 4] = sd[k] * j_max
                block[r, 5] = a_dec_max
            else:
                block[r, 0] = sa[k] * j_max
                block[r, 1] = sd[k] * j_max
                block[r, 2] = sa[k] * a_acc_max
                block[r, 3] = sd[k] * a_dec_max
            r += 1
        evaluations = 0
        best = np.empty((kept, 7))
        have = np.zeros(kept, dtype=np.bool_)
        if kept:
            code, evaluations, pruned = _bounded_seed_grid(
                lo, hi, frac, rounds, skewed, block, prune, bound, weights, zero, length, vs,
                ve, bounds, phase, fraction, has_v_lim, v_off, xp, fp, tol, margin, has_rate,
                r_off, s_lo, h, count, table, n_table, r_bound, best, have)
            if code:
                return 1, evaluations, 0
            counts[3] += pruned
        start = counts[2]
        found = 0
        for r in range(kept):
            if have[r]:
                for c in range(7):
                    j_seeds[start + found, c] = best[r, c]
                j_index[start + found] = rows[r]
                found += 1
        j_found[call], j_eval[call], j_start[call] = found, evaluations, start
        counts[1] = call + 1
        counts[2] = start + found
    if found == 0:
        return 0, evaluations, 0
    cost = np.empty(found)
    slack = np.empty(found)
    for f in range(found):
        cost[f], slack[f] = _seed_cost(j_seeds, start + f, weights)
    order = np.argsort(cost, kind="mergesort")
    ask = False
    lead = 1  # the seeds equal to the first whose order the sums cannot tell
    for q in range(found - 1):
        i, j = order[q], order[q + 1]
        if cost[i] + slack[i] < cost[j] - slack[j]:
            continue
        # Too close to tell. The same seed twice is the same whatever the
        # order, except first (its pair is the refinement's centre).
        if not _same_row(j_seeds, start + i, start + j):
            ask = True
        elif q + 1 == lead:
            lead += 1
    if ask or lead > 1:
        if asked[0] + found > answers.shape[0]:
            for q in range(found):
                for c in range(7):
                    out[at + q, c] = j_seeds[start + q, c]
            return 4, evaluations, found
        for q in range(found):
            order[q] = answers[asked[0] + q]
        asked[0] += found
    for q in range(found):
        i = order[q]
        for c in range(7):
            out[at + q, c] = j_seeds[start + i, c]
        out_a[at + q] = sa[j_index[start + i]]
        out_b[at + q] = sd[j_index[start + i]]
    return 0, evaluations, found


@_jit
def seed_population_type1_loop(grids: Tuple[np.ndarray, np.ndarray, np.ndarray],
                               factors: np.ndarray, refine_rounds: int, v_low: float,
                               v_max: float, j_max: float, a_acc_max: float,
                               a_dec_max: float, frac: np.ndarray, rounds: int,
                               weights: np.ndarray, prune: bool, answers: np.ndarray,
                               families: Tuple[np.ndarray, np.ndarray, np.ndarray],
                               journal: Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                              np.ndarray, np.ndarray],
                               zero: np.ndarray, length: float, vs: float, ve: float,
                               bounds: Tuple[float, ...], phase: np.ndarray,
                               fraction: np.ndarray, has_v_lim: bool, v_off: float,
                               xp: np.ndarray, fp: np.ndarray, tol: float, margin: float,
                               has_rate: bool, r_off: float, s_lo: float, h: float,
                               count: int, table: np.ndarray, n_table: int,
                               r_bound: float) -> Tuple[int, int, np.ndarray, int, int]:
    """``asymmetric._seed_population`` of a constrained Type 1 segment in one call.

    The grids (``grids``: the coarse, fine and skewed scales, (G,) each;
    every pair ``(a, b)`` of a grid, ``a`` the outer one), each only where
    the one before gave no seed, the skewed one only after the fine one;
    then ``refine_rounds`` rounds around the best pair, ``factors[g, r]``
    (7,) the round's factors after grid ``g`` (formed by the caller as the
    Python search forms them); the same families (:func:`_pair_families`),
    seed grids and orders (:func:`_pair_seeds`) as the Python search.
    ``families``: the grids' tops and states (3, P) and which are formed
    (3,), kept between the calls of one search (they depend on the
    segment alone); ``journal`` as :func:`_pair_seeds` takes it.

    With ``prune`` the seed grids are bounded (:func:`_bounded_seed_grid`:
    within a grid by its own seeds, in a refinement round also by the best
    seed so far): the best seed, its pair and so the refinement's centres
    are those of the unbounded search, bit for bit (the first seed of every
    grid and round is, and every seed as fast as it), other seeds may be
    slower (less bisected); ``journal[0][3]`` counts the pairs closed by
    the bound (0: the same seeds as without it). The same seed count.

    The seeds of each grid or round are ordered as numpy orders them by
    ``seeds @ weights`` (a BLAS kernel, whose order of additions is its
    own): the sums are formed in order here with a bound on how far any
    two roundings of a sum can differ (:data:`_COST_SLACK` times the terms'
    magnitudes). Where two seeds are closer than that (other than equal
    seeds behind the first), and where the first seed of a round and the
    best so far are, the order is a question to the caller: ``answers``
    holds the answers so far, in the order asked; a question beyond them
    returns status 4 or 5, and the caller calls again with its answer
    added (the calls kept in ``journal`` are not repeated). The caller
    sorts the result as the Python search does (numpy).

    Returns
    -------
    status : int
        0 done; 1 a candidate was left undecided by ``feasible_loop``, 2 a
        peak speed is left to scipy (the caller runs the Python search); 4
        numpy's (stable) order of the seeds ``out[i:i + j]`` is asked (``j``
        answers); 5 whether ``out[i] @ weights < out[j] @ weights`` in numpy
        (one answer, 0 or 1).
    evaluations : int
        Candidates fitted.
    out : ndarray, shape (C, 7)
        The seeds, in the order the Python search concatenates them, in
        ``out[:i]`` (status 0).
    i, j : int
        As above.
    """
    family_top, family_state, family_done = families
    largest = 0
    for g in range(3):
        size = grids[g].shape[0] * grids[g].shape[0]
        if size > largest:
            largest = size
    width = 2 * factors.shape[2]
    capacity = largest + width * refine_rounds
    out = np.empty((capacity, 7))
    out_a = np.empty(capacity)
    out_b = np.empty(capacity)
    asked = np.zeros(1, dtype=np.intp)
    evaluations = 0
    found = 0
    last = 0
    for g in range(3):
        last = g
        scales = grids[g]
        m = scales.shape[0]
        n = m * m
        sa = np.empty(n)
        sd = np.empty(n)
        for a in range(m):
            for b in range(m):
                sa[a * m + b] = scales[a]
                sd[a * m + b] = scales[b]
        skewed = g == 2
        if not family_done[g]:
            code = _pair_families(sa, sd, n, skewed, v_low, v_max, j_max, a_acc_max,
                                  a_dec_max, length, vs, ve, family_top[g], family_state[g])
            if code < 0:
                return 2, evaluations, out, 0, 0
            family_done[g] = True
        code, done, found = _pair_seeds(
            sa, sd, n, skewed, family_top[g], family_state[g], v_low, j_max, a_acc_max,
            a_dec_max, frac, rounds, weights, prune, np.inf, answers, asked, journal, zero,
            length, vs, ve, bounds, phase, fraction, has_v_lim, v_off, xp, fp, tol, margin,
            has_rate, r_off, s_lo, h, count, table, n_table, r_bound, out, out_a, out_b, 0)
        evaluations += done
        if code:
            return code, evaluations, out, 0, found
        if found:
            break
    skewed = last == 2
    total = found
    # The pairs tried: the seeds' pairs of the grid, then every trial.
    tried_a = np.empty(found + width * refine_rounds)
    tried_b = np.empty(found + width * refine_rounds)
    n_tried = found
    for q in range(found):
        tried_a[q] = out_a[q]
        tried_b[q] = out_b[q]
    best = 0  # the row of the best seed so far (its pair is the centre)
    sa = np.empty(width)
    sd = np.empty(width)
    top = np.empty(width)
    state = np.empty(width, dtype=np.int8)
    for r in range(refine_rounds):
        if found == 0:
            break
        sa0, sd0 = out_a[best], out_b[best]
        n = 0
        for half in range(2):
            for k in range(factors.shape[2]):
                # (min(1.0, sa0 * f), sd0), then (sa0, min(1.0, sd0 * f)); the
                # new ones (by value, as a set of pairs tells them) in order.
                f = factors[last, r, k]
                if half == 0:
                    pa = sa0 * f
                    pa, pb = (pa if pa < 1.0 else 1.0), sd0
                else:
                    pb = sd0 * f
                    pa, pb = sa0, (pb if pb < 1.0 else 1.0)
                fresh = True
                for q in range(n):
                    if sa[q] == pa and sd[q] == pb:
                        fresh = False
                for q in range(n_tried):
                    if tried_a[q] == pa and tried_b[q] == pb:
                        fresh = False
                if fresh:
                    sa[n] = pa
                    sd[n] = pb
                    n += 1
        for q in range(n):
            tried_a[n_tried] = sa[q]
            tried_b[n_tried] = sd[q]
            n_tried += 1
        more = 0
        if n:
            code = _pair_families(sa, sd, n, skewed, v_low, v_max, j_max, a_acc_max,
                                  a_dec_max, length, vs, ve, top, state)
            if code < 0:
                return 2, evaluations, out, 0, 0
            bound = np.inf
            if prune:
                bound = _row_cost(out, best, weights)
            code, done, more = _pair_seeds(
                sa, sd, n, skewed, top, state, v_low, j_max, a_acc_max, a_dec_max, frac,
                rounds, weights, prune, bound, answers, asked, journal, zero, length, vs, ve,
                bounds, phase, fraction, has_v_lim, v_off, xp, fp, tol, margin, has_rate, r_off,
                s_lo, h, count, table, n_table, r_bound, out, out_a, out_b, total)
            evaluations += done
            if code:
                return code, evaluations, out, total, more
        if more:
            new, new_slack = _seed_cost(out, total, weights)
            old, old_slack = _seed_cost(out, best, weights)
            if new + new_slack < old - old_slack:
                best = total
            elif not new - new_slack > old + old_slack:
                if asked[0] >= answers.shape[0]:
                    return 5, evaluations, out, total, best
                if answers[asked[0]]:
                    best = total
                asked[0] += 1
        total += more
    return 0, evaluations, out, total, 0


@_jit
def woa_type1_loop(X: np.ndarray, fitness: np.ndarray, best_x: np.ndarray, best_fit: float,
                   lower: np.ndarray, upper: np.ndarray, r1: np.ndarray, r2: np.ndarray,
                   p: np.ndarray, spiral_exp: np.ndarray, spiral_cos: np.ndarray,
                   partner: np.ndarray, weights: np.ndarray, zero: np.ndarray, length: float,
                   vs: float, ve: float, bounds: Tuple[float, ...], phase: np.ndarray,
                   frac: np.ndarray, has_v_lim: bool, v_off: float, xp: np.ndarray,
                   fp: np.ndarray, tol: float, margin: float, has_rate: bool, r_off: float,
                   s_lo: float, h: float, count: int, table: np.ndarray, n_table: int,
                   r_bound: float) -> Tuple[int, float, int]:
    """Run the sweeps of ``woa.maximize_woa`` with the Type 1 fitness of ``_Evaluator``.

    ``X`` (N, 7) the clipped population and ``fitness`` (N,) its fitness
    (-inf where infeasible), ``best_x`` (7,) and ``best_fit`` the best agent,
    all updated in place. The random numbers of sweep ``k`` are row ``k`` of
    ``r1``, ``r2``, ``p`` (uniform), ``spiral_exp`` = exp(b l) and
    ``spiral_cos`` = cos(2 pi l) (formed by numpy) and ``partner`` (int),
    each (iterations, N). A sweep's candidates are fitted and checked as
    ``_Evaluator._fit_compiled`` does (``fit_type1_loop``, ``feasible_loop``
    with the search's other arguments) and their fitness is 1 / (T @
    weights) where feasible and positive.

    Returns
    -------
    status : int
        0 done; 1 a candidate of sweep ``swept`` was left undecided by
        ``feasible_loop`` (the numpy check must settle it: the caller runs
        the Python WOA instead, from the same random state).
    best_fit : float
    accepted : int
        Moves accepted.
    """
    n = X.shape[0]
    dim = X.shape[1]
    iterations = r1.shape[0]
    cand = np.empty((n, dim))
    T = np.empty((n, dim))
    a_acc = np.empty(n)
    a_dec = np.empty(n)
    v_fit = np.empty(n)
    status = np.empty(n, dtype=np.int8)
    no_groups = np.zeros(0, dtype=np.intp)
    accepted = 0
    for sweep in range(iterations):
        a = 2.0 - 2.0 * sweep / iterations
        for i in range(n):
            coef_a = 2.0 * a * r1[sweep, i] - a
            coef_c = 2.0 * r2[sweep, i]
            k = partner[sweep, i]
            for j in range(dim):
                x = X[i, j]
                if p[sweep, i] < 0.5:
                    if abs(coef_a) < 1.0:
                        y = best_x[j] - coef_a * abs(coef_c * best_x[j] - x)
                    else:
                        y = X[k, j] - coef_a * abs(coef_c * X[k, j] - x)
                else:
                    y = abs(best_x[j] - x) * spiral_exp[sweep, i] * spiral_cos[sweep, i] \
                        + best_x[j]
                # numpy.clip: maximum, then minimum (NaN passes through).
                if y < lower[j]:
                    y = lower[j]
                if y > upper[j]:
                    y = upper[j]
                cand[i, j] = y
        for i in range(n):
            for j in range(dim):
                T[i, j] = cand[i, j]
        undecided = _fit_population(T, zero, length, vs, ve, bounds, phase, frac, has_v_lim,
                                    v_off, xp, fp, tol, margin, has_rate, r_off, s_lo, h,
                                    count, table, n_table, r_bound, no_groups, a_acc, a_dec,
                                    v_fit, status)
        if undecided:
            return 1, best_fit, accepted
        top = 0
        for i in range(n):
            if status[i] == 1:
                accepted += 1
                fitness[i] = _fitness(T, i, status, weights)
                for j in range(dim):
                    X[i, j] = cand[i, j]
            if fitness[i] > fitness[top]:
                top = i
        if fitness[top] > best_fit:
            best_fit = fitness[top]
            for j in range(dim):
                best_x[j] = X[top, j]
    return 0, best_fit, accepted


@_jit
def family_type21_loop(length: float, vs: float, p: np.ndarray, j_acc: np.ndarray,
                       j_dec: np.ndarray, a_acc: np.ndarray, a_dec: np.ndarray,
                       out: np.ndarray) -> None:
    """``time_optimal.family_durations`` of Type 2.1 (same operations) into ``out`` (M, 7).

    Accelerate to ``p[m]`` (m/s) and cruise at it: :func:`family_type1_loop`
    with the end speed the peak speed, row by row (the deceleration block
    changes the speed by 0, as in ``cruise_profile_durations``); the block
    limits (M,) of each row.
    """
    for m in range(p.shape[0]):
        _family_row(length, vs, p[m], p[m], a_acc[m], a_dec[m], j_acc[m], j_dec[m], out, m)


@_jit
def fit_type21_loop(T: np.ndarray, total: np.ndarray, length: float, vs: float,
                    a_acc: np.ndarray, a_dec: np.ndarray, v_end: np.ndarray) -> None:
    """``candidates.fit_candidates`` of Type 2.1 (``jerk_solve.solve_acceleration_only``).

    The same operations: ``T`` (N, 7) durations after the type's zeroing
    (T5..T7 = 0), ``total`` (N,) their sums (numpy's reduction, formed by
    the caller, :func:`_zeroed_sums`); ``a_acc`` from the distance
    equation (NaN where the block is empty), ``a_dec`` 0 and ``v_end`` the
    resulting end speed, (N,) each.
    """
    for c in range(T.shape[0]):
        t1, t2, t3, t4 = T[c, 0], T[c, 1], T[c, 2], T[c, 3]
        a_t = t1 + 2.0 * t2 + t3
        denom = _ramp_moment(t1, t2, t3) + 0.5 * a_t * t4
        acc = (length - vs * total[c]) / denom if denom > 0.0 else np.nan
        a_acc[c] = acc
        a_dec[c] = 0.0
        v_end[c] = vs + 0.5 * acc * a_t


@_jit
def end_speed_loop(length: float, vs: float, cap: float, a_acc: np.ndarray,
                   j_acc: np.ndarray, out: np.ndarray, state: np.ndarray) -> None:
    """``transitions.max_end_velocity`` for every block-limit set (same operations).

    ``a_acc``, ``j_acc`` (K,) the acceleration block's limits; ``out`` (K,)
    the end speed (m/s) where ``state`` (K,) is 1, -1 where the Python
    version must decide (where scipy's ``brentq`` would raise).
    """
    for m in range(a_acc.shape[0]):
        aa, ja = a_acc[m], j_acc[m]
        if _block_distance(vs, cap, aa, ja) - length <= 0.0:
            out[m] = cap
            state[m] = 1
            continue
        if not 1e-15 * cap > 0.0:  # scipy rejects the tolerance
            state[m] = -1
            continue
        # _brent_peak's steps on _peak_gap with a deceleration block of
        # infinite limits: its distance is 0 for every finite peak speed
        # (no phase: dv * inf > inf * inf is False, sqrt(dv / inf) = 0), and
        # x + 0.0 is x (the distance is never -0.0), so the gap is
        # max_end_velocity's, bit for bit.
        root, ok = _brent_peak(vs, cap, 1e-15 * cap, 1e-15, 200, vs, cap, aa, np.inf, ja,
                               np.inf, length)
        out[m] = root
        state[m] = 1 if ok else -1


@_jit
def seed_grid_type21_loop(lo: np.ndarray, hi: np.ndarray, frac: np.ndarray, rounds: int,
                          shapes: np.ndarray, zero: np.ndarray, length: float, vs: float,
                          ve: float, bounds: Tuple[float, ...], phase: np.ndarray,
                          fraction: np.ndarray, has_v_lim: bool, v_off: float,
                          xp: np.ndarray, fp: np.ndarray, tol: float, margin: float,
                          has_rate: bool, r_off: float, s_lo: float, h: float, count: int,
                          table: np.ndarray, n_table: int, r_bound: float, best: np.ndarray,
                          have: np.ndarray) -> Tuple[int, int]:
    """Run the seed grid bisection of ``asymmetric._seeds_for_scales`` for Type 2.1 families.

    :func:`seed_grid_type1_loop` (unbounded, symmetric families) with the
    Type 2.1 family (:func:`family_type21_loop`) and fit
    (:func:`fit_type21_loop`, as ``_Evaluator.fit`` forms it through
    ``fit_candidates``), checked by :func:`feasible_loop` with the bounds
    of ``candidates.feasible_candidates``, each pair a group. ``shapes``
    (R, 4) j_acc, j_dec (m/s^3), a_acc, a_dec (m/s^2) of each pair;
    ``lo``, ``hi`` (R,) their speed ranges (m/s; updated in place); seeds
    into ``best`` (R, 7) where ``have`` (R,).

    Returns
    -------
    status : int
        0 done; 1 a candidate was left undecided by ``feasible_loop`` (the
        numpy check must settle it: the caller runs the Python bisection).
    evaluations : int
        Candidates fitted.
    """
    n_rows = lo.shape[0]
    g = frac.shape[0]
    active = np.arange(n_rows)
    n_active = n_rows
    upper = np.empty(n_rows, dtype=np.intp)  # (unused here: no bound)
    evaluations = 0
    for _ in range(rounds):
        size = n_active * g
        P = np.empty(size)
        groups = np.empty(size, dtype=np.intp)
        ja = np.empty(size)
        jd = np.empty(size)
        aa = np.empty(size)
        ad = np.empty(size)
        for r in range(n_active):
            row = active[r]
            span = hi[row] - lo[row]
            for k in range(g):
                i = r * g + k
                P[i] = lo[row] + span * frac[k]
                groups[i] = r
                ja[i] = shapes[row, 0]
                jd[i] = shapes[row, 1]
                aa[i] = shapes[row, 2]
                ad[i] = shapes[row, 3]
        T = np.empty((size, 7))
        family_type21_loop(length, vs, P, ja, jd, aa, ad, T)
        total, _ = _zeroed_sums(T, zero)
        a_acc = np.empty(size)
        a_dec = np.empty(size)
        v_fit = np.empty(size)
        fit_type21_loop(T, total, length, vs, a_acc, a_dec, v_fit)
        status = np.empty(size, dtype=np.int8)
        undecided = feasible_loop(T, a_acc, a_dec, v_fit, True, bounds, vs, ve, phase,
                                  fraction, has_v_lim, v_off, xp, fp, tol, margin, has_rate,
                                  r_off, s_lo, h, count, table, n_table, r_bound, groups,
                                  status)
        evaluations += size
        if undecided:
            return 1, evaluations
        n_active = _close_round(status, T, P, active, n_active, g, best, have, lo, hi, upper)
        if n_active == 0:
            break
    return 0, evaluations


@_jit
def polish_type1_loop(x: np.ndarray, free: np.ndarray, steps: np.ndarray, sweeps: int,
                      weights: np.ndarray, zero: np.ndarray, length: float, vs: float,
                      ve: float, bounds: Tuple[float, ...], phase: np.ndarray,
                      frac: np.ndarray, has_v_lim: bool, v_off: float, xp: np.ndarray,
                      fp: np.ndarray, tol: float, margin: float, has_rate: bool, r_off: float,
                      s_lo: float, h: float, count: int, table: np.ndarray, n_table: int,
                      r_bound: float) -> Tuple[int, int]:
    """Run ``asymmetric._polish`` with the Type 1 fitness of ``_Evaluator``, in place on ``x``.

    ``x`` (7,) the durations to polish (s), ``free`` (F,) the columns that
    may shrink, ``steps`` (S,) the shrink fractions: per sweep (at most
    ``sweeps``) the trials are ``x`` with one free column times ``1 -
    step`` (column-major over ``free``, then ``steps``), fitted and checked
    as :func:`woa_type1_loop` does; the first trial of the largest fitness
    replaces ``x`` while it beats the best so far, else the polish ends.
    Only the trials whose fitness (if feasible) beats the best so far are
    checked, in falling fitness, up to the first feasible one: the same
    trial as checking all (numpy's argmax takes the first of the largest),
    for the checks of one feasible trial instead of all of them.

    Returns
    -------
    status : int
        0 done; 1 a candidate was left undecided by ``feasible_loop`` (the
        caller polishes in Python instead, from the ``x`` it passed, which
        is then unchanged).
    evaluations : int
        Candidates fitted (``x`` itself included).
    """
    dim = x.shape[0]
    n = free.shape[0] * steps.shape[0]
    no_groups = np.zeros(0, dtype=np.intp)
    start = x.copy()
    # The fitness of x itself.
    one = np.empty((1, dim))
    for j in range(dim):
        one[0, j] = x[j]
    status = np.empty(1, dtype=np.int8)
    undecided = _fit_population(one, zero, length, vs, ve, bounds, phase, frac, has_v_lim,
                                v_off, xp, fp, tol, margin, has_rate, r_off, s_lo, h, count,
                                table, n_table, r_bound, no_groups, np.empty(1), np.empty(1),
                                np.empty(1), status)
    if undecided:
        return 1, 1
    best_fit = _fitness(one, 0, status, weights)
    evaluations = 1
    trials = np.empty((n, dim))
    T = np.empty((n, dim))
    a_acc = np.empty(n)
    a_dec = np.empty(n)
    v_fit = np.empty(n)
    total = np.empty(n)
    threshold = np.empty(n)
    feasible = np.ones(n, dtype=np.int8)
    raw = np.empty(n)
    order = np.empty(n, dtype=np.intp)
    for _ in range(sweeps):
        for f in range(free.shape[0]):
            for k in range(steps.shape[0]):
                i = f * steps.shape[0] + k
                for j in range(dim):
                    trials[i, j] = x[j]
                trials[i, free[f]] *= 1.0 - steps[k]
        for i in range(n):
            for j in range(dim):
                T[i, j] = trials[i, j]
        # _fit_population's fit of every trial (its zero columns, sums, thresholds).
        for i in range(n):
            for j in zero:
                T[i, j] = 0.0
            acc = 0.0
            for j in range(dim):
                acc += T[i, j]
            total[i] = acc
            largest = max(acc, 1e-300)
            threshold[i] = 1e-14 * (largest * largest * largest)
        fit_type1_loop(T, total, threshold, length, vs, ve, a_acc, a_dec, v_fit)
        evaluations += n
        # The new x is the first trial of the largest fitness among the
        # feasible ones (numpy.argmax), if that beats best_fit. A trial's
        # fitness if feasible is known before its check: the trials above
        # best_fit are checked in falling fitness (ties in index order) up
        # to the first feasible one, which is that trial; the others' checks
        # (most of a sweep's samples: every sample of each feasible trial)
        # cannot change it.
        above = 0
        for i in range(n):
            raw[i] = _fitness(T, i, feasible, weights)
            if raw[i] > best_fit:
                order[above] = i
                above += 1
        if above == 0:
            break
        for r in range(1, above):  # insertion sort, stable: falling fitness
            i = order[r]
            q = r
            while q > 0 and raw[order[q - 1]] < raw[i]:
                order[q] = order[q - 1]
                q -= 1
            order[q] = i
        # One group, the first to check last (feasible_loop checks a group from
        # its end and stops at its first feasible row).
        T_c = np.empty((above, dim))
        a_c = np.empty(above)
        d_c = np.empty(above)
        v_c = np.empty(above)
        for r in range(above):
            i = order[r]
            c = above - 1 - r
            for j in range(dim):
                T_c[c, j] = T[i, j]
            a_c[c] = a_acc[i]
            d_c[c] = a_dec[i]
            v_c[c] = v_fit[i]
        status = np.empty(above, dtype=np.int8)
        undecided = feasible_loop(T_c, a_c, d_c, v_c, True, bounds, vs, ve, phase, frac,
                                  has_v_lim, v_off, xp, fp, tol, margin, has_rate, r_off,
                                  s_lo, h, count, table, n_table, r_bound,
                                  np.zeros(above, dtype=np.intp), status)
        if undecided:
            for j in range(dim):
                x[j] = start[j]
            return 1, evaluations
        top = -1
        for c in range(above - 1, -1, -1):
            if status[c] == 1:
                top = order[above - 1 - c]
                break
        if top < 0:
            break
        best_fit = raw[top]
        for j in range(dim):
            x[j] = trials[top, j]
    return 0, evaluations


@_jit
def _fitness(T: np.ndarray, i: int, status: np.ndarray, weights: np.ndarray) -> float:
    """``_Evaluator.__call__``'s fitness of fitted row ``i``: 1 / weighted duration, or -inf."""
    if status[i] != 1:
        return -np.inf
    cost = 0.0
    for j in range(T.shape[1]):
        cost += T[i, j] * weights[j]
    return 1.0 / cost if cost > 0.0 else -np.inf


@_jit
def _change_distance(v0: float, v1: float, a_max: float, j_max: float, short_dv: float,
                     a_over_j: float) -> float:
    """``speed_change_distance(v0, v1, a_max, j_max)`` of the planner's boundary scans.

    Operation for operation its float form; ``short_dv`` is its ``a_max ** 2
    / j_max`` and ``a_over_j`` its ``a_max / j_max``, formed by the caller
    (a power is not left to the compiler).
    """
    dv = abs(v1 - v0)
    if dv <= short_dv:
        return (v0 + v1) * np.sqrt(dv / j_max)
    return 0.5 * (v0 + v1) * (dv / a_max + a_over_j)


@_jit
def reach_bisect_loop(v0: float, hi: float, a_max: float, j_max: float, short_dv: float,
                      a_over_j: float, distance: float, steps: int) -> float:
    """Run the bisection of :func:`toas_planner.planner.boundary_scan.max_reachable_speed`.

    From its upper bracket ``hi``: ``hi`` when that is reachable within
    ``distance``, else ``steps`` halvings of ``[v0, hi]``, stopping early
    once the midpoint no longer moves (no later step could change the lower
    end then).
    """
    if _change_distance(v0, hi, a_max, j_max, short_dv, a_over_j) <= distance:
        return hi
    return _reach_bisect(v0, v0, hi, a_max, j_max, short_dv, a_over_j, distance, steps,
                         np.inf)


@_jit
def _reach_bisect(v0: float, lo: float, hi: float, a_max: float, j_max: float,
                  short_dv: float, a_over_j: float, distance: float, steps: int,
                  stop_at: float) -> float:
    """Bisect ``[lo, hi]`` for the highest speed reached from ``v0`` within ``distance``.

    ``steps`` halvings at most; they stop once the midpoint no longer moves
    (no later step could change the lower end) or the lower end reaches
    ``stop_at`` (``inf``: never). Returns the lower end.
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
def scan_loop(v: np.ndarray, lengths: np.ndarray, a_acc: np.ndarray, a_dec: np.ndarray,
              j_max: np.ndarray, short_acc: np.ndarray, short_dec: np.ndarray,
              a_over_j_acc: np.ndarray, a_over_j_dec: np.ndarray, steps: int) -> None:
    """Run the backward and forward scans of ``scan_boundary_speeds`` on ``v`` in place.

    ``v`` (M+1,) boundary speeds, ``lengths`` (M,) segment lengths; per
    segment the bounds, ``short_*`` their ``a ** 2 / j`` and ``a_over_j_*``
    their ``a / j`` (formed by the caller). Each boundary speed becomes the
    smaller of itself and ``max_reachable_speed`` from its neighbour, as
    the Python loops do it, operation for operation.
    """
    m = lengths.shape[0]
    for i in range(m - 1, -1, -1):
        r = _reach_speed(v[i + 1], lengths[i], a_dec[i], j_max[i], short_dec[i],
                         a_over_j_dec[i], steps)
        if r < v[i]:
            v[i] = r
    for i in range(m):
        r = _reach_speed(v[i], lengths[i], a_acc[i], j_max[i], short_acc[i],
                         a_over_j_acc[i], steps)
        if r < v[i + 1]:
            v[i + 1] = r


@_jit
def _reach_speed(v0: float, distance: float, a_max: float, j_max: float, short_dv: float,
                 a_over_j: float, steps: int) -> float:
    """``max_reachable_speed(v0, distance, a_max, j_max)`` without a cap (v_cap = inf)."""
    if v0 >= np.inf:
        return v0
    top = np.sqrt(v0 * v0 + 2.0 * a_max * distance) + 1e-12
    # min(inf, top) as Python's min: top only when it is smaller.
    hi = np.inf
    if top < hi:
        hi = top
    return reach_bisect_loop(v0, hi, a_max, j_max, short_dv, a_over_j, distance, steps)


@_jit
def envelope_cap_loop(s_b: float, s: np.ndarray, v_lim: np.ndarray, a_max: float,
                      j_max: float, short_dv: float, a_over_j: float, steps: int) -> float:
    """Return ``min_k`` of the highest speed at ``s_b`` that still reaches ``v_lim[k]``.

    The bisection of :func:`toas_planner.planner.boundary_scan.envelope_cap_numpy`
    per sample, operation for operation (:func:`_change_distance` from the
    limit to the midpoint). Two exits that cannot change the minimum: a
    sample is skipped when its limit (the bisection's lower end, which only
    rises) is not below the minimum so far, and its bisection stops once the
    lower end reaches that minimum or the midpoint no longer moves (then no
    later step changes the lower end). The samples are visited from the one
    nearest ``s_b`` outwards (on increasing ``s``; any order visits each
    once), since the nearest usually bind and then prune the rest. NaN
    propagates as in ``numpy.min``.
    """
    best = np.inf
    count = s.shape[0]
    # First sample at or after s_b (bisection; exact for increasing s).
    lo_i, hi_i = 0, count
    while lo_i < hi_i:
        mid_i = (lo_i + hi_i) >> 1
        if s[mid_i] < s_b:
            lo_i = mid_i + 1
        else:
            hi_i = mid_i
    left, right = lo_i - 1, lo_i
    for _ in range(count):
        if right >= count or (left >= 0 and abs(s[left] - s_b) <= abs(s[right] - s_b)):
            k = left
            left -= 1
        else:
            k = right
            right += 1
        v1 = v_lim[k]
        if v1 >= best:
            continue
        d = abs(s[k] - s_b)
        lo = _reach_bisect(v1, v1, np.sqrt(v1 * v1 + 2.0 * a_max * d) + 1e-12, a_max, j_max,
                           short_dv, a_over_j, d, steps, best)
        if lo != lo:
            return lo
        if lo < best:
            best = lo
    return best


def warm_up() -> None:
    """Load (or compile) the loops with the argument types the planner passes."""
    table = np.zeros((1, 6))
    table.setflags(write=False)  # the planner's tables are read-only
    one = np.zeros(1)
    out = np.empty(1)
    rate_ratio_loop(one, one, one, 0.0, 1.0, 2, table, 1, out)
    nodes = np.array([0.0, 1.0])
    nodes.setflags(write=False)
    status = np.empty(1, dtype=np.int8)
    feasible_loop(np.zeros((1, 7)), one, one, one, True, (0.0,) * 11, 0.0, 0.0,
                  np.zeros(1, dtype=np.intp), one, True, 0.0, nodes, nodes, 0.0, 0.0, True, 0.0,
                  0.0, 1.0, 2, table, 1, 1.0, np.zeros(0, dtype=np.intp), status)
    dense_bad_loop(np.zeros(7), np.zeros(7), 0.0, one, True, 0.0, nodes, nodes, 0.0, True,
                   0.0, 0.0, 1.0, 2, table, 1, False, np.zeros(1, dtype=bool), 0)
    dense_scan_loop(np.ones((1, 7)), one, one, 0, 0.0, 7.0, 1e-3, 1e-5, 2, 10.0, 0.0, True,
                    np.empty(24), True, 0.0, nodes, nodes, 0.0, True, 0.0, 0.0, 1.0, 2, table, 1)
    speed_check_loop(np.zeros(7), np.zeros(7), 0.0, one, 0.0, 0.0, nodes, nodes, 1.0, 1.0, 0.0)
    rate_check_loop(np.zeros(7), np.zeros(7), 0.0, one, 0.0, 0.0, 1.0, 2, table, 1, 1.0)
    skewed_top_loop(False, 0.0, 0.0, 1.0, one, one, np.ones((1, 6)), 1, np.empty(1))
    fit_type1_loop(np.ones((1, 7)), one, one, 1.0, 0.0, 0.0, np.empty(1), np.empty(1),
                   np.empty(1))
    family_type1_loop(1.0, 0.0, 0.0, one + 0.5, one + 1.0, one + 1.0, one + 1.0, one + 1.0,
                      np.empty((1, 7)))
    peak_speed_loop(1.0, 0.0, 0.0, 1.0, one + 1.0, one + 1.0, one + 1.0, one + 1.0, np.empty(1),
                    np.empty(1, dtype=np.int8))
    symmetric_type1_loop(1.0, 0.0, 0.0, 1.0, 1.0, 1.0, np.empty(17))
    envelope_cap_loop(0.0, one, one, 1.0, 1.0, 1.0, 1.0, 1)
    reach_bisect_loop(0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1)
    bound = np.ones(1)
    bound.setflags(write=False)  # boundary_scan keeps its bound arrays read-only
    scan_loop(np.zeros(2), one, bound, bound, bound, bound, bound, bound, bound, 1)
    seven = np.ones(7)
    seven.setflags(write=False)  # a profile's own arrays are read-only
    sloped_candidates_loop(seven, seven, 1.0, 0.0, 1.0, 1.0, 0.0, 0, 1.0, 1.0, 1.0, 1.0, 1.0,
                           1.0, np.ones((2, 1)), np.empty((1, 7)), np.empty((1, 7)),
                           np.empty(1, dtype=np.intp))
    first_passing_loop(np.ones((1, 7)), np.zeros((1, 7)), 0.0, 1.0, 10.0, 1e-3, 1e-3, 2, 2,
                       10.0, True, 0.0, nodes, nodes, 0.0, True, 0.0, 0.0, 1.0, 2, table, 1,
                       1.0, DENSE_BLOCK, _NO_CELL_GROUPS, True)
    knots = np.ones(7)
    knots.setflags(write=False)  # a profile's own arrays are read-only
    profile_knots(knots, knots, 0.0)
    sample_chain_loop(np.ones((1, 7)), np.ones((1, 7)), np.zeros(1), np.zeros(2), np.zeros(1),
                      np.zeros(1), np.zeros(2, dtype=np.intp), np.empty(1), np.empty(1),
                      np.empty(1))
    _fit_population(np.ones((1, 7)), np.zeros(0, dtype=np.intp), 1.0, 0.0, 0.0, (0.0,) * 11,
                    np.zeros(1, dtype=np.intp), one, True, 0.0, nodes, nodes, 0.0, 0.0, True, 0.0,
                    0.0, 1.0, 2, table, 1, 1.0, np.zeros(0, dtype=np.intp), np.empty(1),
                    np.empty(1), np.empty(1), np.empty(1, dtype=np.int8))
    frac = np.linspace(0.0, 1.0, 2)
    frac.setflags(write=False)  # asymmetric._grid_fractions is read-only
    for skewed, width in ((False, 4), (True, 6)):  # one compiled form for both
        seed_grid_type1_loop(one + 0.0, one + 1.0, frac, 1, skewed,
                             np.ones((1, width)), np.zeros(0, dtype=np.intp), 1.0, 0.0,
                             0.0, (0.0,) * 11, np.zeros(1, dtype=np.intp), one, True, 0.0,
                             nodes, nodes, 0.0, 0.0, True, 0.0, 0.0, 1.0, 2, table, 1, 1.0,
                             np.empty((1, 7)), np.zeros(1, dtype=bool))
    end_speed_loop(1.0, 0.0, 1.0, one + 1.0, one + 1.0, np.empty(1), np.empty(1, dtype=np.int8))
    seed_grid_type21_loop(one + 0.0, one + 1.0, frac, 1, np.ones((1, 4)),
                          np.zeros(3, dtype=np.intp), 1.0, 0.0, 1.0, (0.0,) * 11,
                          np.zeros(1, dtype=np.intp), one, True, 0.0, nodes, nodes, 0.0, 0.0,
                          True, 0.0, 0.0, 1.0, 2, table, 1, 1.0, np.empty((1, 7)),
                          np.zeros(1, dtype=bool))
    grid = np.ones(1)
    grid.setflags(write=False)  # asymmetric._seed_grids and _refine_factors are read-only
    factors = np.ones((3, 1, 7))
    factors.setflags(write=False)
    seed_population_type1_loop(
        (grid, grid, grid), factors, 1, 0.0, 1.0, 1.0, 1.0, 1.0, frac, 1, np.ones(7), True,
        np.zeros(0, dtype=np.intp),
        (np.empty((3, 1)), np.empty((3, 1), dtype=np.int8), np.zeros(3, dtype=bool)),
        (np.zeros(4, dtype=np.intp), np.empty(4, dtype=np.intp), np.empty(4, dtype=np.intp),
         np.empty(4, dtype=np.intp), np.empty((17, 7)), np.empty(17, dtype=np.intp)),
        np.zeros(0, dtype=np.intp), 1.0, 0.0, 0.0, (0.0,) * 11, np.zeros(1, dtype=np.intp), one,
        True, 0.0, nodes, nodes, 0.0, 0.0, True, 0.0, 0.0, 1.0, 2, table, 1, 1.0)
    rows = np.zeros((1, 1))
    woa_type1_loop(np.ones((1, 7)), one, np.ones(7), 0.0, np.zeros(7), np.ones(7), rows, rows,
                   rows, rows, rows, np.zeros((1, 1), dtype=np.intp), np.ones(7),
                   np.zeros(0, dtype=np.intp), 1.0, 0.0, 0.0, (0.0,) * 11,
                   np.zeros(1, dtype=np.intp), one, True, 0.0, nodes, nodes, 0.0, 0.0, True, 0.0,
                   0.0, 1.0, 2, table, 1, 1.0)
    polish_type1_loop(np.ones(7), np.zeros(1, dtype=np.intp), one + 0.5, 1, np.ones(7),
                      np.zeros(0, dtype=np.intp), 1.0, 0.0, 0.0, (0.0,) * 11,
                      np.zeros(1, dtype=np.intp), one, True, 0.0, nodes, nodes, 0.0, 0.0, True,
                      0.0, 0.0, 1.0, 2, table, 1, 1.0)
    rate_table_loop(np.zeros((2, 1)), np.zeros((2, 1)), one + 1.0, one + 1.0, np.empty((1, 6)))
