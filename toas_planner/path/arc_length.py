"""A NURBS curve re-parametrised by arc length s (paper Eq. 29-32).

The length is integrated per knot span by the composite Simpson rule of
Eq. (30)-(32), refined adaptively until the Richardson error estimate of
every piece is below its share of the tolerance. The accepted pieces form a
table ``(u_j, s_j)``; s(u) inside a piece is a fixed-order Gauss-Legendre
integral of |C'| from the piece's start, and u(s) is found by a cubic
Hermite guess from the table polished by safeguarded Newton steps.
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from toas_planner import tolerances
from toas_planner.path.nurbs import NurbsCurve

#: Gauss-Legendre nodes and weights on [0, 1] for integrals inside one piece.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W

#: Each knot span starts as this many Simpson pieces, so a single lucky
#: agreement of the two Simpson estimates cannot end the refinement early.
_INITIAL_PIECES_PER_SPAN = 4

#: Refinement depth after which a piece is no longer split.
_MAX_DEPTH = 30

#: Most pieces the refinement may hold at once (active plus accepted). The
#: built-in paths need a few thousand; a curve that needs more is far beyond
#: what a robot path needs (or its |C'| is not resolvable in floating point),
#: and without a bound the active arrays double at every depth (2**30
#: pieces, tens of GB).
MAX_PIECES = 1 << 21

#: Newton iterations of the inverse map before it gives up refining.
_MAX_NEWTON = 30


def _readonly(array: npt.ArrayLike) -> np.ndarray:
    array = np.ascontiguousarray(array, dtype=float)
    array.setflags(write=False)
    return array


def _require_finite(values: np.ndarray, where: np.ndarray) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        index = int(np.argmax(bad))
        raise ValueError(
            f"curve: |C'(u)| = {values[index]} is not finite at u = {where[index]:.6g}; the "
            "knots, weights or control points are beyond floating-point range")


def adaptive_simpson(speed: Callable[..., Any], spans: np.ndarray,
                     tol: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Integrate ``speed`` over ``spans`` by adaptive composite Simpson (Eq. 30-32).

    Parameters
    ----------
    speed : callable
        Vectorised integrand, (N,) -> (N,), here |C'(u)| (m per unit u).
    spans : numpy.ndarray, shape (K, 2)
        Intervals ``[u_a, u_b]`` on which the integrand is smooth.
    tol : float
        Bound on the total estimated error (m), shared among pieces in
        proportion to their width.

    Returns
    -------
    u_nodes : numpy.ndarray, shape (M + 1,)
        Increasing piece boundaries, covering every span.
    piece_lengths : numpy.ndarray, shape (M,)
        Integral over each piece (m).
    error_estimate : float
        Sum of the Richardson error estimates |S2 - S1| / 15 of all pieces
        (m). It exceeds ``tol`` only when pieces had to be accepted at the
        depth limit or at the resolution of floating point, where rounding
        in |C'| (not the Simpson rule) dominates their error.

    Raises
    ------
    ValueError
        If ``speed`` returns a value that is not finite (the error estimate
        would be NaN and no piece ever accepted), or the refinement would
        hold more than :data:`MAX_PIECES` pieces. Work and memory are
        bounded by ``MAX_PIECES`` evaluations per depth.
    """
    spans = np.asarray(spans, dtype=float)
    fractions = np.linspace(0.0, 1.0, _INITIAL_PIECES_PER_SPAN + 1)
    edges = spans[:, :1] + (spans[:, 1:] - spans[:, :1]) * fractions
    a = edges[:, :-1].ravel()
    b = edges[:, 1:].ravel()
    total_width = float(np.sum(b - a))
    m = 0.5 * (a + b)
    # One ulp inside the span: at a knot the curve's derivative is that of
    # the span to the right, and |C'| may jump there.
    fa, fm, fb = speed(a), speed(m), speed(np.nextafter(b, a))
    for values, where in ((fa, a), (fm, m), (fb, b)):
        _require_finite(values, where)
    whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb)
    share = tol * (b - a) / total_width
    done_a, done_values = [], []
    error_estimate = 0.0
    for depth in range(_MAX_DEPTH + 1):
        lm, rm = 0.5 * (a + m), 0.5 * (m + b)
        f_both = speed(np.concatenate([lm, rm]))
        _require_finite(f_both, np.concatenate([lm, rm]))
        flm, frm = f_both[:a.size], f_both[a.size:]
        # Eq. (31) and (32): the two halves of [u_a, u_b], each (u_b - u_a)/12 [...].
        # The paper prints the quarter points as (3 u_a + u_b)/2 and
        # (u_a + 3 u_b)/2; Simpson's rule on each half needs /4.
        left = (b - a) / 12.0 * (fa + 4.0 * flm + fm)
        right = (b - a) / 12.0 * (fm + 4.0 * frm + fb)
        error = left + right - whole
        accept = np.abs(error) <= 15.0 * share
        # Halving further would not change the quarter points in floating point.
        accept |= (lm - a) <= 4.0 * np.spacing(np.maximum(np.abs(a), np.abs(b)))
        if depth == _MAX_DEPTH:
            accept[:] = True
        error_estimate += float(np.sum(np.abs(error[accept]))) / 15.0
        # Both halves become table pieces; the Richardson term is split evenly.
        correction = error[accept] / 30.0
        done_a.append(np.concatenate([a[accept], m[accept]]))
        done_values.append(np.concatenate([left[accept] + correction,
                                           right[accept] + correction]))
        keep = ~accept
        if not keep.any():
            break
        held = sum(chunk.size for chunk in done_a) + 2 * int(np.count_nonzero(keep))
        if held > MAX_PIECES:
            raise ValueError(
                f"curve: the arc length does not converge to {tol:.3g} m within "
                f"{MAX_PIECES} Simpson pieces (depth {depth}); the curve is too long or "
                "too irregular for its parameter range")
        a, m, b = a[keep], m[keep], b[keep]
        fa, flm, fm, frm, fb = fa[keep], flm[keep], fm[keep], frm[keep], fb[keep]
        left, right, share = left[keep], right[keep], share[keep] / 2.0
        a, m, b, fa, fm, fb, whole, share = (
            np.concatenate([a, m]), np.concatenate([0.5 * (a + m), 0.5 * (m + b)]),
            np.concatenate([m, b]), np.concatenate([fa, fm]), np.concatenate([flm, frm]),
            np.concatenate([fm, fb]), np.concatenate([left, right]),
            np.concatenate([share, share]))
    starts = np.concatenate(done_a)
    values = np.concatenate(done_values)
    order = np.argsort(starts, kind="stable")
    u_nodes = np.append(starts[order], spans[-1, 1])
    return u_nodes, values[order], error_estimate


@dataclass(frozen=True, eq=False)
class ArcLengthPath:
    """A :class:`NurbsCurve` parametrised by arc length s in [0, length] (m).

    Parameters
    ----------
    curve : NurbsCurve
        The geometric path (m, base frame).
    tol : float
        Accuracy of :attr:`length`, :meth:`s_of_u` and :meth:`u_of_s` (m).

    Raises
    ------
    ValueError
        If ``tol`` is not finite and > 0, ``curve`` is not a NurbsCurve,
        its speed |C'(u)| vanishes at a table node (the arc-length
        parametrisation would be singular), the Simpson error estimate
        exceeds ``tol``, or the length is not above ``tol``.

    Notes
    -----
    Construction costs a few milliseconds for the built-in paths (a few
    thousand Simpson pieces); build one path and reuse it.
    """

    curve: NurbsCurve
    tol: float = tolerances.ARC_LENGTH_M
    _u_nodes: np.ndarray = field(init=False, repr=False)
    _s_nodes: np.ndarray = field(init=False, repr=False)
    _speed_start: np.ndarray = field(init=False, repr=False)
    _speed_end: np.ndarray = field(init=False, repr=False)
    _gl_scale: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Validate the inputs and build the arc-length table."""
        if not isinstance(self.curve, NurbsCurve):
            raise ValueError(f"curve must be a NurbsCurve, got {type(self.curve).__name__}")
        tol = float(self.tol)
        if not (np.isfinite(tol) and tol > 0.0):
            raise ValueError(f"tol must be finite and > 0, got {self.tol}")
        object.__setattr__(self, "tol", tol)
        breaks = self.curve.breakpoints
        spans = np.column_stack([breaks[:-1], breaks[1:]])
        # A quarter of the budget: the Richardson estimate is only an estimate.
        u_nodes, pieces, error_estimate = adaptive_simpson(self.curve.speed, spans, 0.25 * tol)
        # |C'| at each piece's start and (one ulp inside) at its end.
        speed_start = self.curve.speed(u_nodes[:-1])
        speed_end = self.curve.speed(np.nextafter(u_nodes[1:], u_nodes[:-1]))
        for speeds, nodes in ((speed_start, u_nodes[:-1]), (speed_end, u_nodes[1:])):
            if np.any(speeds <= 0.0):
                index = int(np.argmax(speeds <= 0.0))
                raise ValueError(
                    f"curve: |C'(u)| vanishes at u = {nodes[index]}; the curve has no "
                    "tangent there and cannot be parametrised by arc length")
        if not error_estimate <= tol:
            raise ValueError(
                f"curve: the arc length's error estimate {error_estimate:.3g} m exceeds "
                f"tol = {tol} m after {_MAX_DEPTH} Simpson refinements")
        s_nodes = np.concatenate([[0.0], np.cumsum(pieces)])
        if not s_nodes[-1] > tol:
            raise ValueError(f"curve has length {s_nodes[-1]} m, not above tol = {tol} m")
        # Scale the in-piece Gauss-Legendre integral so that it reproduces the
        # Simpson piece length at the piece's end: s(u) is then continuous.
        widths = np.diff(u_nodes)
        gl_full = self._gauss_legendre(u_nodes[:-1], widths)
        object.__setattr__(self, "_u_nodes", _readonly(u_nodes))
        object.__setattr__(self, "_s_nodes", _readonly(s_nodes))
        object.__setattr__(self, "_speed_start", _readonly(speed_start))
        object.__setattr__(self, "_speed_end", _readonly(speed_end))
        object.__setattr__(self, "_gl_scale", _readonly(pieces / gl_full))

    # ------------------------------------------------------------------
    @property
    def length(self) -> float:
        """float: Total arc length L (m)."""
        return float(self._s_nodes[-1])

    @property
    def knot_s(self) -> np.ndarray:
        """numpy.ndarray: Arc length at each distinct knot, shape (k,) (m).

        The path's curvature may jump at these points.
        """
        index = np.searchsorted(self._u_nodes, self.curve.breakpoints)
        values = self._s_nodes[index].copy()
        values.setflags(write=False)
        return values

    @property
    def n_table_pieces(self) -> int:
        """int: Number of Simpson pieces in the arc-length table."""
        return self._u_nodes.size - 1

    def _gauss_legendre(self, u_start: np.ndarray, width: np.ndarray) -> np.ndarray:
        points = u_start[:, None] + width[:, None] * _GL_X[None, :]
        values = np.asarray(self.curve.speed(points.ravel())).reshape(points.shape)
        return width * (values @ _GL_W)

    def _s_in_piece(self, piece: np.ndarray, u: np.ndarray) -> np.ndarray:
        start = self._u_nodes[piece]
        partial = self._gauss_legendre(start, u - start)
        return self._s_nodes[piece] + self._gl_scale[piece] * partial

    def _piece_of_u(self, u: np.ndarray) -> np.ndarray:
        piece = np.searchsorted(self._u_nodes, u, side="right") - 1
        return np.clip(piece, 0, self._u_nodes.size - 2)

    def s_of_u(self, u: npt.ArrayLike) -> float | np.ndarray:
        """Return the arc length s(u) from the start of the curve (m).

        Parameters
        ----------
        u : float or array_like, shape (N,)
            Curve parameter(s) in ``curve.domain``.

        Returns
        -------
        float or numpy.ndarray, shape (N,)
        """
        u = self.curve._parameter(u)
        scalar = u.ndim == 0
        u = np.atleast_1d(u)
        s = self._s_in_piece(self._piece_of_u(u), u)
        return float(s[0]) if scalar else s

    def _arc_length(self, s: npt.ArrayLike) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        if s.ndim > 1:
            raise ValueError(f"s must be a scalar or 1-D, got shape {s.shape}")
        flat = np.atleast_1d(s)
        bad = ~((flat >= -self.tol) & (flat <= self.length + self.tol))
        if bad.any():
            raise ValueError(
                f"s must lie in [0, {self.length}] m, got {flat[np.argmax(bad)]}")
        return s

    def u_of_s(self, s: npt.ArrayLike) -> float | np.ndarray:
        """Return the curve parameter u at arc length s (inverse of :meth:`s_of_u`).

        Parameters
        ----------
        s : float or array_like, shape (N,)
            Arc length(s) in [0, :attr:`length`] (m); values within ``tol``
            outside the interval are clamped.

        Returns
        -------
        float or numpy.ndarray, shape (N,)
            u with ``|s_of_u(u) - s| <= tol``.
        """
        s = self._arc_length(s)
        scalar = s.ndim == 0
        s = np.atleast_1d(s).clip(0.0, self.length)
        piece = np.searchsorted(self._s_nodes, s, side="right") - 1
        piece = np.clip(piece, 0, self._s_nodes.size - 2)
        lo = self._u_nodes[piece].copy()
        hi = self._u_nodes[piece + 1].copy()
        s0, s1 = self._s_nodes[piece], self._s_nodes[piece + 1]
        # Cubic Hermite guess of u(s) from du/ds = 1/|C'| at the piece ends.
        ds = s1 - s0
        t = (s - s0) / ds
        du = hi - lo
        d0 = ds / self._speed_start[piece]
        d1 = ds / self._speed_end[piece]
        t2, t3 = t * t, t * t * t
        u = (lo * (2 * t3 - 3 * t2 + 1) + d0 * (t3 - 2 * t2 + t)
             + (lo + du) * (-2 * t3 + 3 * t2) + d1 * (t3 - t2))
        u = np.clip(u, lo, hi)
        active = np.arange(s.size)
        # Far inside tol, so that finite differences of p(s) stay smooth.
        target = 1e-3 * self.tol
        for _ in range(_MAX_NEWTON):
            u_a = u[active]
            residual = self._s_in_piece(piece[active], u_a) - s[active]
            converged = np.abs(residual) <= target
            # Keep the bracket: s_of_u is increasing in u.
            lo[active] = np.where(residual < 0.0, u_a, lo[active])
            hi[active] = np.where(residual > 0.0, u_a, hi[active])
            active_next = ~converged
            if not active_next.any():
                break
            active = active[active_next]
            u_a, residual = u_a[active_next], residual[active_next]
            step = residual / self.curve.speed(u_a)
            u_new = u_a - step
            outside = ~((u_new > lo[active]) & (u_new < hi[active]))
            u_new[outside] = 0.5 * (lo[active] + hi[active])[outside]
            u[active] = u_new
        return float(u[0]) if scalar else u

    def path(self, s: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """Evaluate the path or a derivative with respect to arc length.

        Parameters
        ----------
        s : float or array_like, shape (N,)
            Arc length(s) in [0, :attr:`length`] (m).
        order : int
            0: position p(s) (m, base frame); 1: unit tangent dp/ds
            (dimensionless); 2: d2p/ds2, the curvature vector (1/m).

        Returns
        -------
        numpy.ndarray
            Shape (3,) for scalar ``s``, else (N, 3).
        """
        if order not in (0, 1, 2) or isinstance(order, bool):
            raise ValueError(f"order must be 0, 1 or 2, got {order!r}")
        return self._path_at(self.u_of_s(s), order)

    def path_orders(self, s: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return :meth:`path` of orders 0, 1 and 2 at ``s``, inverting the arc length once.

        The same numbers as three calls of :meth:`path` (tested: the
        inversion of a given ``s`` is deterministic, and the curve's
        derivatives and each order are formed as :meth:`path` forms them),
        for a caller that needs all three (the IK pass).

        Parameters
        ----------
        s : float or array_like, shape (N,)
            Arc length(s) in [0, :attr:`length`] (m).

        Returns
        -------
        position, tangent, curvature : numpy.ndarray
            Each shape (3,) for scalar ``s``, else (N, 3).
        """
        # One evaluation of C, C', C'' for the three orders (derivatives(u, 2)
        # forms C and C' as derivatives(u, 0) and (u, 1) do, and order 2 forms
        # the tangent as order 1 does): half the B-spline evaluations.
        position, tangent, curvature = self._orders_at(
            self.curve.derivatives(self.u_of_s(s), 2), 2)
        return position, tangent, curvature

    def _path_at(self, u: float | np.ndarray, order: int) -> np.ndarray:
        """Return :meth:`path` of ``order`` at curve parameter(s) ``u``."""
        return self._orders_at(self.curve.derivatives(u, order), order)[order]

    @staticmethod
    def _orders_at(derivatives: tuple[np.ndarray, ...], order: int) -> tuple[np.ndarray, ...]:
        """Return :meth:`path` of orders 0 to ``order`` from ``(C, C', ...)`` of the curve."""
        out = [derivatives[0]]
        if order >= 1:
            c1 = derivatives[1]
            speed = np.linalg.norm(c1, axis=-1, keepdims=True)
            tangent = c1 / speed
            out.append(tangent)
            if order >= 2:
                c2 = derivatives[2]
                # d2p/ds2 = (C'' - (C'' . T) T) / |C'|^2: the normal part of C''.
                along = np.sum(c2 * tangent, axis=-1, keepdims=True)
                out.append((c2 - along * tangent) / speed ** 2)
        return tuple(out)
