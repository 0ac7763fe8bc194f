"""Compiled (numba) clean-case pass of the joint-limit verifier.

:func:`toas_planner.planner.verify.verify_samples` forms eight (N, n)
arrays of ratios and masks in numpy (6 ms of a butterfly schedule's 11 335
samples, verified five times a TOAS plan) even though most schedules it
sees are within every limit. :func:`clean_maxima_loop` makes one pass over
the samples with the same floating-point operations per value in the same
order (``|q - mid| / half``; ``(q[k] - q[k-1]) / ts``;
``((q[k+1] - 2 q[k]) + q[k-1]) / ts2`` with ``ts2`` formed by the caller as
numpy's path forms it; ``|value| / limit``) and keeps only the maxima the
report holds; maxima do not depend on the order they are taken in, so a
clean report is equal to the numpy one (tested). Where any value is not
finite or any limit is exceeded it says so and the numpy path builds the
report (with its violations).

numba is a pinned dependency; import this module only where it is installed
(:data:`toas_planner.scurve.tables.HAVE_NUMBA`).
"""

from typing import Any

import numba
import numpy as np

from toas_planner.arrays import readonly_view

#: IEEE arithmetic as numpy does it (no ZeroDivisionError, no fast-math).
_jit: Any = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def clean_maxima_loop(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, analytic: bool,
                      lower: np.ndarray, upper: np.ndarray, mid: np.ndarray,
                      half: np.ndarray, position_tol: np.ndarray, v_lim: np.ndarray,
                      a_lim: np.ndarray, ts: float, ts2: float, limit: float,
                      out: np.ndarray, vel_pj: np.ndarray,
                      acc_pj: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Return True when every sample is finite and within every limit, with the maxima.

    Parameters
    ----------
    q : numpy.ndarray
        (N, n) joint positions (rad), N >= 1.
    qd, qdd : numpy.ndarray
        (N, n) analytic joint velocities (rad/s) and accelerations (rad/s^2);
        read only with ``analytic``.
    lower, upper, mid, half : numpy.ndarray
        (n,) position bounds (rad), their midpoint and half range as the
        numpy verifier forms them.
    position_tol : numpy.ndarray
        (n,) allowed distance outside the bounds (rad).
    v_lim, a_lim : numpy.ndarray
        (n,) velocity (rad/s) and acceleration (rad/s^2) limits.
    ts, ts2 : float
        Sampling period (s) and its square (s^2).
    limit : float
        ``1 + rel_tol``: a ratio above it is a violation.
    out : numpy.ndarray
        (3,) filled with the largest position ratio and the largest analytic
        velocity and acceleration ratios.
    vel_pj, acc_pj : numpy.ndarray
        (n,) filled with the largest finite-difference ratio per joint.

    Returns
    -------
    bool
        False where some value is not finite or exceeds its limit (the
        outputs are then incomplete).
    """
    n_samples, n_joints = q.shape
    pos_max = -np.inf
    an_v = 0.0
    an_a = 0.0
    for j in range(n_joints):
        vel_pj[j] = 0.0
        acc_pj[j] = 0.0
    for k in range(n_samples):
        for j in range(n_joints):
            x = q[k, j]
            if not np.isfinite(x):
                return False
            excess = max(x - upper[j], 0.0) + max(lower[j] - x, 0.0)
            if excess > position_tol[j]:
                return False
            r = abs(x - mid[j]) / half[j]
            if r > pos_max:
                pos_max = r
            if k >= 1:
                r = abs((x - q[k - 1, j]) / ts) / v_lim[j]
                if r > limit:
                    return False
                if r > vel_pj[j]:
                    vel_pj[j] = r
            if 1 <= k < n_samples - 1:
                r = abs((q[k + 1, j] - 2.0 * x + q[k - 1, j]) / ts2) / a_lim[j]
                if r > limit:
                    return False
                if r > acc_pj[j]:
                    acc_pj[j] = r
            if analytic:
                v = qd[k, j]
                a = qdd[k, j]
                if not (np.isfinite(v) and np.isfinite(a)):
                    return False
                r = abs(v) / v_lim[j]
                if r > limit:
                    return False
                if r > an_v:
                    an_v = r
                r = abs(a) / a_lim[j]
                if r > limit:
                    return False
                if r > an_a:
                    an_a = r
    out[0] = pos_max
    out[1] = an_v
    out[2] = an_a
    return True


def warm_up() -> None:
    """Load (or compile) :func:`clean_maxima_loop` with the argument types the verifier passes."""
    one = readonly_view(np.ones(1))
    rows = readonly_view(np.zeros((1, 1)))
    clean_maxima_loop(rows, rows, rows, True, one, one, one, one, one, one, one, 0.005,
                      2.5e-5, 1.0, np.empty(3), np.empty(1), np.empty(1))
