"""A validated NURBS curve C(u) in 3-D and its derivatives (paper Eq. 26-27).

The curve is evaluated in homogeneous coordinates: the B-spline with
coefficients ``(w_i * d_i, w_i)`` gives ``A(u) = sum w_i d_i N_i,p(u)`` and
``W(u) = sum w_i N_i,p(u)``, so ``C = A / W`` and its derivatives follow from
the quotient rule. :class:`scipy.interpolate.BSpline` evaluates the
non-rational part.
"""

import importlib.util
import numbers
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.interpolate import BSpline

from toas_planner.arrays import readonly as _readonly
from toas_planner.arrays import readonly_view

#: Highest derivative order :meth:`NurbsCurve.evaluate` provides.
MAX_ORDER = 2

#: numba is a pinned dependency (imported on first use); without it
#: :meth:`NurbsCurve.speed` evaluates by scipy alone, as it does with
#: :data:`_NUMPY_ONLY` set (the tests' reference).
HAVE_NUMBA = importlib.util.find_spec("numba") is not None

#: True: :meth:`NurbsCurve.speed` takes the scipy path even with numba.
_NUMPY_ONLY = False


def _first_bad_index(mask: np.ndarray) -> int | tuple[int, ...]:
    """Return the first index (as a tuple or int) where ``mask`` is true."""
    index = np.argwhere(mask)[0]
    return int(index[0]) if index.size == 1 else tuple(int(i) for i in index)


def _as_float_array(name: str, value: npt.ArrayLike, ndim: int) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of numbers: {exc}") from None
    if array.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {array.shape}")
    bad = ~np.isfinite(array)
    if bad.any():
        index = _first_bad_index(bad)
        raise ValueError(f"{name}[{index}] must be finite, got {array[index]}")
    return array


@dataclass(frozen=True, eq=False)
class NurbsCurve:
    """A clamped NURBS curve in 3-D, validated on construction.

    Parameters
    ----------
    degree : int
        Polynomial degree p >= 1.
    knots : array_like, shape (n + p + 1,)
        Finite, non-decreasing knot vector, clamped: the first and the last
        ``p + 1`` knots are equal. Interior knots have multiplicity <= p so
        the curve is continuous. The parameter domain is
        ``[knots[0], knots[-1]]`` (the paper uses [0, 1]).
    control_points : array_like, shape (n, 3)
        Finite control points d_i (m, base frame), n >= p + 1, not all equal.
    weights : array_like, shape (n,)
        Finite weights w_i > 0, one per control point.

    Raises
    ------
    ValueError
        Naming the offending field, index and value when any rule is broken.

    Notes
    -----
    The arrays are stored as read-only copies.
    """

    degree: int
    knots: np.ndarray
    control_points: np.ndarray
    weights: np.ndarray
    _homogeneous: BSpline = field(init=False, repr=False, compare=False)
    _spline_arrays: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Validate every field and store read-only copies."""
        degree = self.degree
        if isinstance(degree, (bool, np.bool_)) or not isinstance(degree, numbers.Integral):
            raise ValueError(f"degree must be an integer, got {degree!r}")
        degree = int(degree)
        if degree < 1:
            raise ValueError(f"degree must be >= 1, got {degree}")

        points = _as_float_array("control_points", self.control_points, 2)
        if points.shape[1] != 3:
            raise ValueError(f"control_points must have shape (n, 3), got {points.shape}")
        n_points = points.shape[0]
        if n_points < degree + 1:
            raise ValueError(
                f"control_points: a degree-{degree} curve needs at least {degree + 1} "
                f"control points, got {n_points}")

        weights = _as_float_array("weights", self.weights, 1)
        if weights.shape[0] != n_points:
            raise ValueError(
                f"weights must have one entry per control point ({n_points}), "
                f"got {weights.shape[0]}")
        bad = weights <= 0.0
        if bad.any():
            index = _first_bad_index(bad)
            raise ValueError(f"weights[{index}] must be > 0, got {weights[index]}")

        knots = _as_float_array("knots", self.knots, 1)
        expected = n_points + degree + 1
        if knots.shape[0] != expected:
            raise ValueError(
                f"knots must have n_control_points + degree + 1 = {n_points} + {degree} + 1 "
                f"= {expected} entries, got {knots.shape[0]}")
        decreasing = np.diff(knots) < 0.0
        if decreasing.any():
            index = _first_bad_index(decreasing) + 1
            raise ValueError(
                f"knots must be non-decreasing: knots[{index}] = {knots[index]} < "
                f"knots[{index - 1}] = {knots[index - 1]}")
        for end, block in (("first", knots[:degree + 1]), ("last", knots[-degree - 1:])):
            if np.any(block != block[0]):
                raise ValueError(
                    f"knots must be clamped: the {end} degree + 1 = {degree + 1} knots must "
                    f"be equal, got {block.tolist()}")
        if not knots[0] < knots[-1]:
            raise ValueError(
                f"knots must span a non-empty domain, got [{knots[0]}, {knots[-1]}]")
        for end, value in (("first", knots[0]), ("last", knots[-1])):
            count = int(np.count_nonzero(knots == value))
            if count > degree + 1:
                # A basis function would vanish identically and its control
                # point would have no effect on the curve.
                raise ValueError(
                    f"knots: the {end} knot {value} appears {count} times; a clamped "
                    f"degree-{degree} curve has it exactly {degree + 1} times")
        interior = knots[degree + 1:-degree - 1]
        if interior.size:
            values, counts = np.unique(interior, return_counts=True)
            too_many = counts > degree
            if too_many.any():
                index = int(np.argmax(too_many))
                raise ValueError(
                    f"knots: interior knot {values[index]} has multiplicity "
                    f"{counts[index]} > degree {degree}; the curve would be discontinuous")

        # With every basis function non-trivial (clamped, interior
        # multiplicity <= p) the basis is linearly independent, so C(u) is
        # constant exactly when all control points coincide.
        if np.all(points == points[0]):
            raise ValueError(
                f"control_points are all equal to {points[0].tolist()}: the curve has zero "
                "length")

        object.__setattr__(self, "degree", degree)
        object.__setattr__(self, "knots", _readonly(knots))
        object.__setattr__(self, "control_points", _readonly(points))
        object.__setattr__(self, "weights", _readonly(weights))
        # C(u) is unchanged by scaling every weight alike; scaled to a largest
        # weight of 1, W(u)^2 in the derivatives cannot underflow (weights of
        # 1e-300 made |C'| = 0/0).
        scaled = weights / weights.max()
        coefficients = np.hstack([points * scaled[:, None], scaled[:, None]])
        spline = BSpline(knots, coefficients, degree, extrapolate=True)
        object.__setattr__(self, "_homogeneous", spline)
        # The spline's own knots and coefficients, as the compiled speed reads them.
        object.__setattr__(self, "_spline_arrays",
                           (readonly_view(spline.t), readonly_view(spline.c)))

    # ------------------------------------------------------------------
    @property
    def n_control_points(self) -> int:
        """int: Number of control points n."""
        return self.control_points.shape[0]

    @property
    def domain(self) -> tuple[float, float]:
        """(float, float): Parameter interval ``(u_min, u_max)``."""
        return float(self.knots[0]), float(self.knots[-1])

    @property
    def breakpoints(self) -> np.ndarray:
        """numpy.ndarray: Distinct knots in the domain, shape (k,), increasing.

        C(u) is a smooth rational function between consecutive breakpoints;
        its derivatives may jump at them.
        """
        values = np.unique(self.knots)
        values.setflags(write=False)
        return values

    def _parameter(self, u: npt.ArrayLike) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        if u.ndim > 1:
            raise ValueError(f"u must be a scalar or 1-D, got shape {u.shape}")
        u_min, u_max = self.domain
        bad = ~((u >= u_min) & (u <= u_max))
        if np.any(bad):
            value = np.atleast_1d(u)[np.atleast_1d(bad)][0]
            raise ValueError(f"u must lie in [{u_min}, {u_max}], got {value}")
        return u

    def evaluate(self, u: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """Evaluate C(u) or one of its derivatives with respect to u.

        Parameters
        ----------
        u : float or array_like, shape (N,)
            Curve parameter(s) in :attr:`domain`.
        order : int
            0 for C(u) (m), 1 for C'(u) = dC/du (m), 2 for C''(u) (m).

        Returns
        -------
        numpy.ndarray
            Shape (3,) for scalar ``u``, else (N, 3). At a knot the
            derivative of the span to the right is returned (the left one at
            the domain's upper end).

        Raises
        ------
        ValueError
            If ``order`` is not 0, 1 or 2 or ``u`` leaves the domain.
        """
        if order not in (0, 1, 2) or isinstance(order, bool):
            raise ValueError(f"order must be 0, 1 or 2, got {order!r}")
        return self.derivatives(u, order)[order]

    def derivatives(self, u: npt.ArrayLike, order: int = MAX_ORDER) -> tuple[np.ndarray, ...]:
        """Return C(u) and its derivatives up to ``order`` in one pass.

        Parameters
        ----------
        u : float or array_like, shape (N,)
            Curve parameter(s) in :attr:`domain`.
        order : int
            Highest derivative order, 0, 1 or 2.

        Returns
        -------
        tuple of numpy.ndarray
            ``(C, C', ...)`` up to ``order``, each of shape (3,) or (N, 3) (m).
        """
        if order not in (0, 1, 2) or isinstance(order, bool):
            raise ValueError(f"order must be 0, 1 or 2, got {order!r}")
        u = self._parameter(u)
        spline = self._homogeneous
        h0 = spline(u)
        a0, w0 = h0[..., :3], h0[..., 3:]
        c0 = a0 / w0
        result = [c0]
        if order >= 1:
            h1 = spline(u, nu=1)
            a1, w1 = h1[..., :3], h1[..., 3:]
            c1 = (a1 - w1 * c0) / w0
            result.append(c1)
        if order >= 2:
            h2 = spline(u, nu=2)
            a2, w2 = h2[..., :3], h2[..., 3:]
            result.append((a2 - 2.0 * w1 * c1 - w2 * c0) / w0)
        return tuple(result)

    def rational_basis(self, u: npt.ArrayLike) -> np.ndarray:
        """Return the rational basis R_i,p(u) = w_i N_i,p(u) / sum_j w_j N_j,p(u).

        ``C(u) = sum_i R_i,p(u) d_i`` (Eq. 26); the R_i,p are non-negative
        and sum to one.

        Parameters
        ----------
        u : float or array_like, shape (N,)
            Curve parameter(s) in :attr:`domain`.

        Returns
        -------
        numpy.ndarray
            Shape (n,) for scalar ``u``, else (N, n), dimensionless.
        """
        u = self._parameter(u)
        basis = BSpline.design_matrix(np.atleast_1d(u), self.knots, self.degree).toarray()
        weighted = basis * self.weights
        rational = weighted / weighted.sum(axis=1, keepdims=True)
        return rational[0] if u.ndim == 0 else rational

    def speed(self, u: npt.ArrayLike) -> float | np.ndarray:
        """Return |C'(u)| (m per unit of u), shape () or (N,).

        The arc-length integrals call this on many points at once, so it
        forms C' = (A' W - A W') / W^2 directly rather than via
        :meth:`derivatives`; with numba ``A' W - A W'`` and ``W^2`` in one
        compiled pass per point
        (:func:`toas_planner.path.compiled_nurbs.speed_terms_loop`: scipy's
        two evaluations and the products here, bit for bit).
        """
        u = self._parameter(u)
        flat = np.atleast_1d(u)
        if HAVE_NUMBA and not _NUMPY_ONLY:
            from toas_planner.path import compiled_nurbs

            # Read-only views at every call, not only when built: a curve
            # unpickled in a planning worker has writable copies, and numba
            # would compile the loop again for them inside a request.
            knots, coefficients = (readonly_view(a) for a in self._spline_arrays)
            numerator, w_squared = compiled_nurbs.speed_terms(knots, coefficients, self.degree,
                                                              readonly_view(flat))
        else:
            h0 = self._homogeneous(flat)
            h1 = self._homogeneous(flat, nu=1)
            w0 = h0[:, 3:]
            numerator = h1[:, :3] * w0 - h0[:, :3] * h1[:, 3:]
            w_squared = w0[:, 0] * w0[:, 0]
        speed = np.sqrt(np.einsum("ij,ij->i", numerator, numerator)) / w_squared
        return speed[0] if u.ndim == 0 else speed

    def unit_tangent(self, u: npt.ArrayLike) -> np.ndarray:
        """Return the unit tangent C'/|C'| (dimensionless), shape (3,) or (N, 3)."""
        c1 = self.evaluate(u, 1)
        return c1 / np.linalg.norm(c1, axis=-1, keepdims=True)

    def curvature(self, u: npt.ArrayLike) -> float | np.ndarray:
        """Return the curvature |C' x C''| / |C'|^3 (1/m), shape () or (N,)."""
        _, c1, c2 = self.derivatives(u, 2)
        cross = np.linalg.norm(np.cross(c1, c2), axis=-1)
        return cross / np.linalg.norm(c1, axis=-1) ** 3
