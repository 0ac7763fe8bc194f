"""Compiled (numba) evaluation of a NURBS curve's speed |C'(u)|.

The arc-length table of a long path evaluates |C'(u)| at ~10 points per
Simpson piece (52 078 pieces on the path suite's long_02: about 7 % of its
plan), and :meth:`toas_planner.path.nurbs.NurbsCurve.speed` evaluated the
homogeneous B-spline twice per point (scipy's ``BSpline.__call__`` with
``nu=0`` and ``nu=1``), each time its basis from scratch.
:func:`speed_terms_loop` forms both in one pass over the knots: the ``k - 1``
Cox-de Boor steps the two evaluations share once, then the last step of
each, with the operations of scipy's ``_deBoor_D`` and ``evaluate_spline`` in
the same order (the interval search, the in-place recursion, the linear
combinations summed from 0.0), and from them the speed formula's elementwise
terms, so they are scipy's and numpy's numbers bit for bit (tested on seeded
random curves and points, with this machine's x86-64 scipy wheel; a scipy
built to fuse multiply-adds, as compilers may on other architectures,
could differ in the last bit, which the test would show). The squared
norm stays in numpy: its ``einsum`` sums with the CPU's vector
instructions, in an order that depends on the machine.

numba is a pinned dependency; import this module only where it is installed
(:data:`toas_planner.path.nurbs.HAVE_NUMBA`). It calls only the jitted
functions it defines (numba's on-disk cache keys a function on its own file).
"""

from typing import Any

import numba
import numpy as np

from toas_planner.arrays import readonly_view

#: IEEE arithmetic as numpy does it (no ZeroDivisionError, no fast-math).
_jit: Any = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _find_interval(t: np.ndarray, k: int, x: float, prev: int) -> int:  # pragma: no cover
    """Return ``l`` with ``t[l] <= x < t[l + 1]`` as scipy's ``_find_interval`` finds it.

    ``x`` is inside the domain ``[t[k], t[n]]`` (``n = t.size - k - 1``);
    at its upper end the last interval ``n - 1``. ``prev`` is the previous
    point's interval, where the search starts.
    """
    n = t.shape[0] - k - 1
    el = prev if (k < prev and prev < n) else k
    while x < t[el] and el != k:
        el -= 1
    el += 1
    while x >= t[el] and el != n:
        el += 1
    return el - 1


#: Points :func:`speed_terms_loop` takes side by side (see there).
_BLOCK = 8


@_jit
def speed_terms_loop(t: np.ndarray, c: np.ndarray, k: int, u: np.ndarray,
                     numerator: np.ndarray, w_squared: np.ndarray) -> None:  # pragma: no cover
    """Fill the terms of :meth:`~toas_planner.path.nurbs.NurbsCurve.speed` at every ``u``.

    The homogeneous B-spline ``(A, W)`` and its derivative ``(A', W')`` are
    scipy's ``BSpline(t, c, k)(u)`` and ``(u, nu=1)`` bit for bit:
    ``_deBoor_D``'s recursion (the ``k - 1`` standard steps both share once,
    then the last step of each) and ``evaluate_spline``'s linear
    combinations, each summed from 0.0 in the same order. From them, as
    ``NurbsCurve.speed`` forms them elementwise, ``A' W - A W'`` and ``W W``.

    Parameters
    ----------
    t : numpy.ndarray
        (n + k + 1,) the knots.
    c : numpy.ndarray
        (n, 4) the coefficients ``(w d, w)``.
    k : int
        The degree, >= 1.
    u : numpy.ndarray
        (N,) points inside the domain ``[t[k], t[n]]``, none NaN.
    numerator : numpy.ndarray
        (N, 3) filled in place with ``A' W - A W'`` (m).
    w_squared : numpy.ndarray
        (N,) filled in place with ``W W``.

    Notes
    -----
    The points go through the recursion :data:`_BLOCK` at a time, each step
    for all of them before the next (each point's operations are the ones
    above, in their order): one point's recursion is a chain of dependent
    divisions, and side by side the processor overlaps the chains of
    several (the arc-length tables of the diamond and the butterfly 35-40 %
    faster).
    """
    h = np.empty((k + 1, _BLOCK))
    g = np.empty((k + 1, _BLOCK))
    saved = np.empty(_BLOCK)
    saved_g = np.empty(_BLOCK)
    xs = np.empty(_BLOCK)
    at = np.empty(_BLOCK, dtype=np.int64)
    interval = k
    total = u.shape[0]
    for i0 in range(0, total, _BLOCK):
        count = min(_BLOCK, total - i0)
        for b in range(count):
            x = u[i0 + b]
            interval = _find_interval(t, k, x, interval)
            at[b] = interval
            xs[b] = x
            h[0, b] = 1.0
        for j in range(1, k):
            for b in range(count):
                saved[b] = 0.0
            for m in range(1, j + 1):
                for b in range(count):
                    x = xs[b]
                    xb = t[at[b] + m]
                    xa = t[at[b] + m - j]
                    if xb == xa:
                        h[m - 1, b] = saved[b]
                        saved[b] = 0.0
                        continue
                    w = h[m - 1, b] / (xb - xa)
                    h[m - 1, b] = saved[b] + w * (xb - x)
                    saved[b] = w * (x - xa)
            for b in range(count):
                h[j, b] = saved[b]
        for a in range(k):
            for b in range(count):
                g[a, b] = h[a, b]
        # The last step: a standard one for nu = 0 (h), a derivative one for nu = 1 (g).
        for b in range(count):
            saved[b] = 0.0
            saved_g[b] = 0.0
        for m in range(1, k + 1):
            for b in range(count):
                x = xs[b]
                xb = t[at[b] + m]
                xa = t[at[b] + m - k]
                if xb == xa:
                    h[m - 1, b] = saved[b]
                    saved[b] = 0.0
                    g[m - 1, b] = saved_g[b]
                    saved_g[b] = 0.0
                    continue
                w = h[m - 1, b] / (xb - xa)
                h[m - 1, b] = saved[b] + w * (xb - x)
                saved[b] = w * (x - xa)
                wg = k * g[m - 1, b] / (xb - xa)
                g[m - 1, b] = saved_g[b] - wg
                saved_g[b] = wg
        for b in range(count):
            h[k, b] = saved[b]
            g[k, b] = saved_g[b]
        for b in range(count):
            # Each column's two combinations summed from 0.0 over a, as before;
            # the four columns side by side.
            first = at[b] - k
            a0 = a1 = a2 = w0 = 0.0
            d0 = d1 = d2 = dw = 0.0
            for a in range(k + 1):
                ha = h[a, b]
                ga = g[a, b]
                row = first + a
                a0 += c[row, 0] * ha
                d0 += c[row, 0] * ga
                a1 += c[row, 1] * ha
                d1 += c[row, 1] * ga
                a2 += c[row, 2] * ha
                d2 += c[row, 2] * ga
                w0 += c[row, 3] * ha
                dw += c[row, 3] * ga
            i = i0 + b
            numerator[i, 0] = d0 * w0 - a0 * dw
            numerator[i, 1] = d1 * w0 - a1 * dw
            numerator[i, 2] = d2 * w0 - a2 * dw
            w_squared[i] = w0 * w0


def speed_terms(t: np.ndarray, c: np.ndarray, k: int, u: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Return :func:`speed_terms_loop`'s ``(numerator, w_squared)`` at the points ``u``.

    Parameters
    ----------
    t, c, k
        As :func:`speed_terms_loop` (read-only C-contiguous float64 arrays).
    u : numpy.ndarray
        (N,) points inside the domain, a read-only C-contiguous float64
        array (one compiled signature for every caller).

    Returns
    -------
    numerator : numpy.ndarray
        (N, 3) ``A' W - A W'`` (m).
    w_squared : numpy.ndarray
        (N,) ``W W``.
    """
    numerator = np.empty((u.shape[0], 3))
    w_squared = np.empty(u.shape[0])
    speed_terms_loop(t, c, int(k), u, numerator, w_squared)
    return numerator, w_squared


def warm_up() -> None:
    """Load (or compile) the loop with the argument types a plan passes."""
    t = readonly_view(np.array([0.0, 0.0, 1.0, 1.0]))
    c = readonly_view(np.ones((2, 4)))
    speed_terms(t, c, 1, readonly_view(np.array([0.5])))
