"""Tabulated speed limits and path constraints that a compiled loop can check.

A segment's ``v_lim`` and ``path_constraint`` are callables
(:class:`~toas_planner.scurve.limits.SegmentLimits`). The WOA seed search
checks them at ~10^5 sampled states per segment, and in numpy that was the
largest item of a TOAS plan's profile: every candidate evaluated at every
sample, the profile states, the interpolation and the constraint each in
its own temporaries. When both callables are one of the tabulated forms
below, :func:`toas_planner.scurve.candidates.velocity_limit_ok` runs one
compiled loop instead (:mod:`toas_planner.scurve.compiled`) that does the
same floating-point operations in the same order per sample and stops at
a candidate's first violation, so the feasibility it returns is the same,
bit for bit (tested against the numpy path).

numba is a pinned dependency, imported on first use only; without it the
numpy path runs.
"""

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from toas_planner.arrays import readonly_view

#: True when numba is installed (the compiled checks can run).
HAVE_NUMBA = importlib.util.find_spec("numba") is not None


class InterpolatedSpeedLimit:
    """A piecewise-linear speed limit: ``v_lim(x) = numpy.interp(offset + x, s, v)``.

    Parameters
    ----------
    s : array_like, shape (K,)
        Arc-length nodes (m), increasing.
    v : array_like, shape (K,)
        Speed limit at the nodes (m/s).
    offset : float, optional
        Added to every argument (m): the start of a segment whose ``x`` is
        measured from there.

    Notes
    -----
    Holds read-only views of ``s`` and ``v`` (no copy when they are float
    and contiguous); the caller must not change them afterwards.
    """

    def __init__(self, s: npt.ArrayLike, v: npt.ArrayLike, offset: float = 0.0) -> None:
        s, v = readonly_view(s), readonly_view(v)
        if s.ndim != 1 or s.shape != v.shape or s.size < 1:
            raise ValueError(f"s and v must be (K,) arrays of one shape, got {s.shape}, "
                             f"{v.shape}")
        self.s = s
        self.v = v
        self.offset = float(offset)
        # The compiled interpolation finds the interval by bisection, which
        # equals numpy's search only on strictly increasing nodes.
        self.strictly_increasing = bool(np.all(s[1:] > s[:-1]))

    def __call__(self, x: float | np.ndarray) -> np.ndarray:
        """Return the limit (m/s) at ``x`` (m, any shape), same shape."""
        if self.offset == 0.0:
            return np.interp(x, self.s, self.v)
        return np.interp(self.offset + np.asarray(x, dtype=float), self.s, self.v)

    def shifted(self, s0: float) -> "InterpolatedSpeedLimit":
        """Return the same limit of ``x`` measured from ``s0`` (m) (``offset + s0``)."""
        out = InterpolatedSpeedLimit.__new__(InterpolatedSpeedLimit)
        out.s, out.v, out.strictly_increasing = self.s, self.v, self.strictly_increasing
        out.offset = float(s0) if self.offset == 0.0 else self.offset + float(s0)
        return out


@dataclass(frozen=True)
class RateTable:
    """A path constraint linear in ``a`` and ``v^2``, tabulated on a uniform grid.

    ``ratio(s, v, a) = max(|v| c(s), max_j |P_j(s) a + Q_j(s) v^2|)`` with
    ``c``, ``P_j``, ``Q_j`` linear between grid nodes ``s_lo + k h``
    (k = 0 .. count-1), ``s`` clipped to the grid. Row ``i`` of ``table``
    holds the values at node ``i`` and the increments to node ``i + 1``:
    ``[P (n), Q (n), c | dP (n), dQ (n), dc]``.

    Attributes
    ----------
    s_lo : float
        First node (m).
    h : float
        Node spacing (m), > 0.
    count : int
        Number of nodes, >= 2.
    table : ndarray, shape (count - 1, 2 (2 n + 1)), read-only
    n : int
        Number of terms (joints).
    """

    s_lo: float
    h: float
    count: int
    table: np.ndarray
    n: int


class ShiftedRateConstraint:
    """``ratio(offset + x, v, a)`` of a :class:`RateTable` for one segment.

    Parameters
    ----------
    ratio : callable
        ``ratio(s, v, a)`` of the whole path (the numpy or compiled
        evaluation of ``table``); called by :meth:`__call__`.
    table : RateTable
    offset : float
        Segment start (m).
    compiled : bool
        Whether a sampled check may evaluate ``table`` in the compiled loop
        (False: always call ``ratio``).
    """

    def __init__(self, ratio: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                 table: RateTable, offset: float, compiled: bool) -> None:
        self.ratio = ratio
        self.table = table
        self.offset = float(offset)
        self.compiled = bool(compiled)

    def __call__(self, x: npt.ArrayLike, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Return the ratio at (offset + x, v, a), the shape of ``x``."""
        return self.ratio(self.offset + np.asarray(x, dtype=float), v, a)
