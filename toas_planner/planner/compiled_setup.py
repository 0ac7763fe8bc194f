"""Compiled (numba) set-up passes of a TOAS plan over the velocity-limit curve.

:func:`toas_planner.planner.segmentation.subdivide` walks every sample of
the VLC in Python (6 600-20 700 samples on the suite's long paths, once per
plan and piece). :func:`subdivide_loop` is that walk with the same
floating-point operations in the same order (the comparisons, ``min`` and
``max`` as Python takes them, the jerk-limited distance of
:func:`toas_planner.planner.boundary_scan.speed_change_distance` with
``a_max ** 2 / j_max`` and ``a_max / j_max`` formed by the caller as
Python forms them), so its boundaries are equal bit for bit (tested).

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


def warm_up() -> None:
    """Load (or compile) :func:`subdivide_loop` with the argument types a plan passes."""
    grid = readonly_view(np.array([0.0, 0.5, 1.0]))
    ends = readonly_view(np.array([0.0, 1.0]))
    index = np.zeros(1, dtype=np.int64)
    subdivide_loop(grid, grid, ends, ends, index, index, 1.1, 1.0, 10.0, 0.1, 0.1,
                   np.empty(5))
