"""Sanity bounds for a robot path given by a client, checked before any numerics.

:class:`~toas_planner.path.nurbs.NurbsCurve` accepts every finite, well-formed
curve; a client of the plan service can still send one that is finite but
absurd for a robot (coordinates of 1e300 m, a knot domain of 1e-300, weights
differing by 1e400), and the arc-length integration of such a curve either
overflows or never converges. :func:`check_path_arrays` rejects those with
the field named, in time linear in the request's size, so no numerical loop
ever sees them. Cusps and corners are *not* rejected here: whether and how
they are planned is the planner's business.
"""

from dataclasses import dataclass

import numpy as np

#: Longest excerpt of a client's string echoed back in an error message.
MAX_ECHO_CHARS = 64


def echo(value: object, limit: int = MAX_ECHO_CHARS) -> str:
    """Return ``repr(value)`` cut to about ``limit`` characters for an error message.

    Parameters
    ----------
    value : object
        Usually a string sent by a client.
    limit : int
        Characters kept of the repr.

    Returns
    -------
    str
        The repr, or its first ``limit`` characters followed by
        ``... (N characters)``.
    """
    text = repr(value)
    if len(text) <= limit:
        return text
    size = len(value) if isinstance(value, (str, bytes)) else len(text)
    return f"{text[:limit]}... ({size} characters)"


@dataclass(frozen=True)
class PathBounds:
    """Bounds a requested path must meet (node parameters ``path_bounds.*``).

    Attributes
    ----------
    workspace_min, workspace_max : tuple of float
        (3,) corners of the box (m, base frame) every control point must lie
        in. A NURBS curve lies in the convex hull of its control points, so
        the whole path then lies in the box.
    max_degree : int
        Highest accepted polynomial degree.
    min_knot_domain, max_knot_domain : float
        Accepted range of the knot domain width ``knots[-1] - knots[0]``
        (dimensionless).
    max_abs_knot : float
        Largest accepted |knot|.
    min_knot_span_ratio : float
        Every non-empty knot span must be at least this fraction of the
        domain; shorter spans make |C'(u)| overflow.
    max_weight_ratio : float
        Largest accepted ``max(weights) / min(weights)``.
    min_path_length : float
        Shortest accepted path (m); checked on the control polygon here
        (which bounds the curve's length from above) and on the arc length
        once it is known.
    """

    workspace_min: tuple[float, float, float] = (-4.0, -4.0, -4.0)
    workspace_max: tuple[float, float, float] = (4.0, 4.0, 4.0)
    max_degree: int = 7
    min_knot_domain: float = 1e-6
    max_knot_domain: float = 1e6
    max_abs_knot: float = 1e6
    min_knot_span_ratio: float = 1e-9
    max_weight_ratio: float = 1e6
    min_path_length: float = 1e-4

    def __post_init__(self) -> None:
        """Validate the bounds themselves (ValueError naming the attribute)."""
        low = np.asarray(self.workspace_min, dtype=float)
        high = np.asarray(self.workspace_max, dtype=float)
        if low.shape != (3,) or high.shape != (3,):
            raise ValueError("workspace_min/workspace_max must have 3 entries each")
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)):
            raise ValueError(f"workspace_min {low.tolist()} must be finite and below "
                             f"workspace_max {high.tolist()} on every axis")
        object.__setattr__(self, "workspace_min", tuple(float(x) for x in low))
        object.__setattr__(self, "workspace_max", tuple(float(x) for x in high))
        if not (isinstance(self.max_degree, int) and self.max_degree >= 1):
            raise ValueError(f"max_degree must be an integer >= 1, got {self.max_degree!r}")
        for name in ("min_knot_domain", "max_knot_domain", "max_abs_knot",
                     "min_knot_span_ratio", "max_weight_ratio", "min_path_length"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not self.min_knot_domain < self.max_knot_domain:
            raise ValueError("min_knot_domain must be below max_knot_domain")
        if self.max_weight_ratio < 1.0:
            raise ValueError(f"max_weight_ratio must be >= 1, got {self.max_weight_ratio}")


def check_path_arrays(degree: int, knots: np.ndarray, control_points: np.ndarray,
                      weights: np.ndarray, bounds: PathBounds, prefix: str = "request.") -> None:
    """Check a path's raw arrays against ``bounds``; raise naming the first bad field.

    Call it after the arrays are known to be finite and before building the
    curve. Shapes are left to :class:`~toas_planner.path.nurbs.NurbsCurve`, which
    names them too; an array of the wrong shape is skipped here.

    Parameters
    ----------
    degree : int
        Polynomial degree.
    knots : numpy.ndarray
        Shape (m,), finite.
    control_points : numpy.ndarray
        Shape (n, 3), finite (m, base frame).
    weights : numpy.ndarray
        Shape (n,), finite.
    bounds : PathBounds
        The bounds.
    prefix : str
        Prepended to field names in messages (``"request."``).

    Raises
    ------
    ValueError
        ``"<prefix><field>...: <why>"`` for the first bound broken.
    """
    if degree > bounds.max_degree:
        raise ValueError(f"{prefix}degree = {degree} exceeds the configured maximum "
                         f"max_degree = {bounds.max_degree}")
    points = np.asarray(control_points, dtype=float)
    if points.ndim == 2 and points.shape[1] == 3 and points.shape[0]:
        low, high = np.asarray(bounds.workspace_min), np.asarray(bounds.workspace_max)
        outside = np.any((points < low) | (points > high), axis=1)
        if outside.any():
            index = int(np.argmax(outside))
            raise ValueError(
                f"{prefix}control_points[{index}] = {points[index].tolist()} lies outside the "
                f"workspace box {list(bounds.workspace_min)} .. {list(bounds.workspace_max)} m")
        # The curve is no longer than its control polygon.
        polygon = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
        if polygon < bounds.min_path_length:
            raise ValueError(
                f"{prefix}control_points: the path is at most {polygon:.3g} m long (its "
                f"control polygon), below min_path_length = {bounds.min_path_length} m")
    w = np.asarray(weights, dtype=float)
    if w.ndim == 1 and w.size and np.all(w > 0):
        # In logarithms: 1e200 / 1e-200 overflows.
        ratio = float(np.exp(min(np.log(w.max()) - np.log(w.min()), 700.0)))
        if not ratio <= bounds.max_weight_ratio:
            raise ValueError(
                f"{prefix}weights: max/min = {ratio:.3g} exceeds max_weight_ratio = "
                f"{bounds.max_weight_ratio:.3g} (weights[{int(np.argmax(w))}] = {w.max():.3g}, "
                f"weights[{int(np.argmin(w))}] = {w.min():.3g})")
    k = np.asarray(knots, dtype=float)
    if k.ndim == 1 and k.size >= 2:
        big = np.abs(k) > bounds.max_abs_knot
        if big.any():
            index = int(np.argmax(big))
            raise ValueError(f"{prefix}knots[{index}] = {k[index]:.6g} exceeds "
                             f"max_abs_knot = {bounds.max_abs_knot:.3g} in magnitude")
        domain = float(k[-1] - k[0])
        if domain > 0 and not (bounds.min_knot_domain <= domain <= bounds.max_knot_domain):
            raise ValueError(
                f"{prefix}knots: the domain [{k[0]:.6g}, {k[-1]:.6g}] has width {domain:.3g}, "
                f"outside [{bounds.min_knot_domain:.3g}, {bounds.max_knot_domain:.3g}]")
        spans = np.diff(k)
        short = (spans > 0) & (spans < bounds.min_knot_span_ratio * domain)
        if domain > 0 and short.any():
            index = int(np.argmax(short))
            raise ValueError(
                f"{prefix}knots[{index + 1}]: the knot span {spans[index]:.3g} is below "
                f"min_knot_span_ratio = {bounds.min_knot_span_ratio:.3g} of the domain")
