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
    clipped to ``[0, M - 2]``: the last node at or before ``s``.
    """
    m = nodes.shape[0]
    d = coefs.shape[1]
    n = coefs.shape[2]
    for k in range(s.shape[0]):
        x = s[k]
        # Bisection for the first node > x (numpy's side="right").
        lo, hi = 0, m
        while lo < hi:
            mid = (lo + hi) >> 1
            if nodes[mid] <= x:
                lo = mid + 1
            else:
                hi = mid
        i = min(max(lo - 1, 0), m - 2)
        sigma = x - nodes[i]
        for c in range(n):
            acc = coefs[i, d - 1, c]
            for j in range(d - 2, -1, -1):
                acc = acc * sigma
                acc = acc + coefs[i, j, c]
            out[k, c] = acc


def warm_up() -> None:
    """Load (or compile) :func:`horner_loop` with the argument types the planner passes."""
    nodes = np.array([0.0, 1.0])
    nodes.setflags(write=False)
    coefs = np.zeros((1, 2, 1))
    coefs.setflags(write=False)
    horner_loop(nodes, coefs, np.zeros(1), np.empty((1, 1)))
