"""Compiled (numba) evaluation of the joint path's piecewise polynomials.

:meth:`toas_planner.kinematics.joint_path.JointPath.q` in numpy gathers the
(N, 6, n) coefficients of every query point and evaluates them by Horner's
scheme in temporaries of shape (N, n); on the 25 um grid of the joint-rate
constraint (~55 000 points on the diamond) that was a tenth of a TOAS plan.
:func:`horner_loop` does the same floating-point operations in the same
order per point and joint (``out = c[-1]``, then ``out *= sigma;
out += c[j]`` for j downwards: two roundings a step, no fused multiply-add),
so its values are equal bit for bit (tested).

numba is a pinned dependency; import this module only where it is installed
(:data:`toas_planner.scurve.tables.HAVE_NUMBA`). Its on-disk cache keeps the
compiled code between processes.
"""

from typing import Any

import numba
import numpy as np

#: IEEE arithmetic as numpy does it (no ZeroDivisionError, no fast-math).
_jit: Any = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _first_node_above(nodes: np.ndarray, x: float, guess: int) -> int:  # pragma: no cover
    """Return the index of the first node > ``x`` (numpy's ``searchsorted(side="right")``).

    ``guess`` (the previous query's answer) is checked first, then the
    node after it (increasing queries: most grids and samples), else the
    index is bisected; the index is the same either way (``nodes`` is
    strictly increasing, so "first node > x" is one index; a NaN ``x``
    gives 0, as the bisection does).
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
def horner_loop(nodes: np.ndarray, coefs: np.ndarray, s: np.ndarray,
                out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Fill ``out[k]`` with the polynomial of ``s[k]``'s interval at ``s[k] - nodes[i]``.

    Parameters
    ----------
    nodes : numpy.ndarray
        (M,) strictly increasing node arc lengths (m), M >= 2.
    coefs : numpy.ndarray
        (M - 1, d, n) power-basis coefficients per interval, lowest power first.
    s : numpy.ndarray
        (N,) finite query arc lengths (m).
    out : numpy.ndarray
        (N, n) filled in place.

    Notes
    -----
    The interval is numpy's ``searchsorted(nodes, s, side="right") - 1``
    clipped to ``[0, M - 2]``: the last node at or before ``s``; each query
    first tries the previous one's interval and the next
    (:func:`_first_node_above`: the same interval, found without a
    bisection for increasing queries). A NaN query takes interval 0 (numpy:
    the last); its values are NaN either way where ``d >= 2`` (every
    :class:`~toas_planner.kinematics.joint_path.JointPath` order, whose
    :meth:`~toas_planner.kinematics.joint_path.JointPath.q` rejects NaN).
    """
    m = nodes.shape[0]
    d = coefs.shape[1]
    n = coefs.shape[2]
    lo = 0
    for k in range(s.shape[0]):
        x = s[k]
        lo = _first_node_above(nodes, x, lo)
        i = min(max(lo - 1, 0), m - 2)
        sigma = x - nodes[i]
        # Power by power for all joints at once (each joint's operations in
        # its order; side by side, the compiler vectorises them).
        for c in range(n):
            out[k, c] = coefs[i, d - 1, c]
        for j in range(d - 2, -1, -1):
            for c in range(n):
                out[k, c] = out[k, c] * sigma + coefs[i, j, c]


@_jit
def rate_table_path_loop(nodes: np.ndarray, coefs1: np.ndarray, coefs2: np.ndarray,
                         s: np.ndarray, qd_lim: np.ndarray, qdd_lim: np.ndarray,
                         table: np.ndarray) -> None:  # pragma: no cover - compiled
    """Fill the joint-rate table from the joint path's q' and q'' polynomials on a grid.

    The values of :func:`horner_loop` with ``coefs1`` and ``coefs2`` at
    every ``s[k]`` (the same interval, the same operations), put through
    the divisions and subtractions of
    :func:`toas_planner.scurve.compiled.rate_table_loop` (its operations,
    in its order), without the (N, n) arrays of q' and q'' between them.

    Parameters
    ----------
    nodes : numpy.ndarray
        (M,) strictly increasing node arc lengths (m), M >= 2.
    coefs1, coefs2 : numpy.ndarray
        (M - 1, d, n) power-basis coefficients of q' (rad/m) and q''
        (rad/m^2) per interval, lowest power first.
    s : numpy.ndarray
        (N,) finite grid (m), N >= 2; increasing grids find each interval
        from the previous one (the same interval as the bisection).
    qd_lim, qdd_lim : numpy.ndarray
        (n,) joint velocity (rad/s) and acceleration (rad/s^2) limits.
    table : numpy.ndarray
        (N - 1, 2 (2 n + 1)) filled in place: rows ``[P, Q, c | dP, dQ, dc]``.
    """
    m_nodes = nodes.shape[0]
    d1 = coefs1.shape[1]
    d2 = coefs2.shape[1]
    n = coefs1.shape[2]
    m = 2 * n + 1
    prev = np.empty(m)
    here = np.empty(m)
    q1 = np.empty(n)
    q2 = np.empty(n)
    lo = 0
    for k in range(s.shape[0]):
        x = s[k]
        lo = _first_node_above(nodes, x, lo)  # as in horner_loop
        i = min(max(lo - 1, 0), m_nodes - 2)
        sigma = x - nodes[i]
        # Horner's steps for all joints at once, power by power (the same
        # operations on each joint as horner_loop, in the same order; the
        # joints side by side let the compiler vectorise them: the table took
        # 6.2 ms of a diamond plan as one joint at a time, 3.9 ms so).
        for c in range(n):
            q1[c] = coefs1[i, d1 - 1, c]
            q2[c] = coefs2[i, d2 - 1, c]
        for j in range(d1 - 2, -1, -1):
            for c in range(n):
                q1[c] = q1[c] * sigma + coefs1[i, j, c]
        for j in range(d2 - 2, -1, -1):
            for c in range(n):
                q2[c] = q2[c] * sigma + coefs2[i, j, c]
        # scurve.compiled.rate_table_row's operations, written out here: a
        # jitted function of another file is compiled into this one, and
        # numba's on-disk cache does not see it change (the cache keys a
        # function on its own file only; see
        # test_compiled_loops_call_no_jitted_function_of_another_file). The
        # two are compared bit for bit in test_plan_windows.
        for j in range(n):
            here[j] = q1[j] / qdd_lim[j]
            here[n + j] = q2[j] / qdd_lim[j]
        best = abs(q1[0]) / qd_lim[0]
        for j in range(1, n):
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


def warm_up() -> None:
    """Load (or compile) the loops with the argument types the planner passes."""
    nodes = np.array([0.0, 1.0])
    nodes.setflags(write=False)
    coefs = np.zeros((1, 2, 1))
    coefs.setflags(write=False)
    horner_loop(nodes, coefs, np.zeros(1), np.empty((1, 1)))
    rate_table_path_loop(nodes, coefs, coefs, np.zeros(2), np.ones(1), np.ones(1),
                         np.empty((1, 6)))
