"""Split a NURBS path where it has no tangent: tangent corners and cusps.

A motion with a finite jerk cannot pass a jump of the path's tangent at a
non-zero speed (the tool would turn its velocity instantly), and at a cusp
(``C'(u) = 0`` inside the domain) the arc-length parametrisation itself is
singular. Such paths are planned as pieces that come to rest at every
such point:

* **tangent corners** -- an interior knot of multiplicity >= degree (every
  interior knot of a polyline) whose one-sided tangents differ by more
  than :data:`CORNER_ANGLE_RAD`;
* **cusps** -- interior points where ``|C'(u)|`` vanishes (relative to the
  curve's largest speed, below :data:`CUSP_RELATIVE_SPEED`). Near-cusps,
  where ``|C'|`` is small but not zero, are not split: the planner slows
  down through them like through any sharp bend.

At a cusp (and at an end of the domain where ``C'`` vanishes) the piece
stops a parameter distance ``delta`` short, chosen so the skipped bit of
path is at most :data:`CUSP_GAP_M` long: far below the planner's 1e-6 m
path tolerance, and the piece has a tangent at its end.

Pieces are exact sub-curves (knot insertion, The NURBS Book A5.1, in
homogeneous coordinates), re-parametrised to ``[0, 1]``.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from toas_planner.path.nurbs import NurbsCurve

#: One-sided tangents further apart than this are a corner (rad).
CORNER_ANGLE_RAD = 1e-7

#: ``|C'(u)| / max |C'|`` at or below this is a cusp (no tangent).
CUSP_RELATIVE_SPEED = 1e-7

#: Largest distance between the cusp and the end of a piece next to it (m).
CUSP_GAP_M = 1e-9

#: Samples of |C'| per knot span when looking for its zeros.
_SAMPLES_PER_SPAN = 48


@dataclass(frozen=True)
class SplitPoint:
    """Where a path is split.

    Attributes
    ----------
    u : float
        Curve parameter of the corner or cusp.
    kind : str
        ``"corner"`` or ``"cusp"``.
    u_left, u_right : float
        Where the piece before ends and the piece after starts (equal to
        ``u`` at a corner with tangents on both sides).
    angle_rad : float
        Angle between the one-sided tangents (pi for an out-and-back cusp;
        nan where a side has no tangent).
    """

    u: float
    kind: str
    u_left: float
    u_right: float
    angle_rad: float


def insert_knot(curve: NurbsCurve, u: float, times: int) -> tuple[np.ndarray, np.ndarray]:
    """Insert the knot ``u`` ``times`` times (the curve does not change).

    Parameters
    ----------
    curve : NurbsCurve
    u : float
        Inside the domain.
    times : int
        >= 0; the result's multiplicity of ``u`` is at most ``degree``.

    Returns
    -------
    knots : numpy.ndarray
        (n + p + 1 + times,)
    homogeneous : numpy.ndarray
        (n + times, 4) control points ``(w x, w y, w z, w)``.
    """
    p = curve.degree
    knots = np.array(curve.knots, dtype=float)
    pw = np.column_stack([curve.control_points * curve.weights[:, None], curve.weights])
    for _ in range(int(times)):
        k = int(np.searchsorted(knots, u, side="right") - 1)
        k = min(k, knots.size - p - 2)
        new = np.empty((pw.shape[0] + 1, 4))
        new[:k - p + 1] = pw[:k - p + 1]
        new[k + 1:] = pw[k:]
        for i in range(k - p + 1, k + 1):
            alpha = (u - knots[i]) / (knots[i + p] - knots[i])
            new[i] = alpha * pw[i] + (1.0 - alpha) * pw[i - 1]
        pw = new
        knots = np.insert(knots, k + 1, u)
    return knots, pw


def sub_curve(curve: NurbsCurve, u_a: float, u_b: float) -> NurbsCurve:
    """Return the part of ``curve`` on ``[u_a, u_b]`` as a NURBS on [0, 1].

    Parameters
    ----------
    curve : NurbsCurve
    u_a, u_b : float
        ``domain[0] <= u_a < u_b <= domain[1]``.

    Returns
    -------
    NurbsCurve
        The same points: ``sub(t) = curve(u_a + t (u_b - u_a))``.
    """
    lo, hi = curve.domain
    if not lo <= u_a < u_b <= hi:
        raise ValueError(f"u_a, u_b must satisfy {lo} <= u_a < u_b <= {hi}, got {u_a}, {u_b}")
    p = curve.degree
    knots = np.array(curve.knots, dtype=float)
    pw = np.column_stack([curve.control_points * curve.weights[:, None], curve.weights])
    tmp = NurbsCurve(p, knots, curve.control_points, curve.weights)
    for u in (u_a, u_b):
        if lo < u < hi:
            have = int(np.sum(knots == u))
            knots, pw = insert_knot(tmp, u, p - have)
            tmp = NurbsCurve(p, knots, pw[:, :3] / pw[:, 3:], pw[:, 3])
    knots = np.array(tmp.knots)
    pw = np.column_stack([tmp.control_points * tmp.weights[:, None], tmp.weights])
    # With multiplicity p at u_a, control point (first index of u_a) - 1 is C(u_a).
    first = 0 if u_a == lo else int(np.searchsorted(knots, u_a, side="left")) - 1
    last = pw.shape[0] - 1 if u_b == hi else int(np.searchsorted(knots, u_b, side="left")) - 1
    pts = pw[first:last + 1]
    inner = knots[(knots > u_a) & (knots < u_b)]
    new_knots = np.concatenate([[u_a] * (p + 1), inner, [u_b] * (p + 1)])
    new_knots = (new_knots - u_a) / (u_b - u_a)
    new_knots[:p + 1], new_knots[-p - 1:] = 0.0, 1.0
    return NurbsCurve(p, new_knots, pts[:, :3] / pts[:, 3:], pts[:, 3])


def _one_sided_derivative(curve: NurbsCurve, u: float, side: int) -> np.ndarray:
    """C'(u) from the span left (side -1) or right (+1) of u."""
    lo, hi = curve.domain
    eps = 1e-10 * (hi - lo)
    # Richardson-free: the derivative a tiny step inside the span; its error
    # (|C''| eps) is far below anything the angle test resolves.
    v = float(np.clip(u + side * eps, lo, hi))
    return curve.derivatives(np.array([v]), 1)[1][0]


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0.0 or nb == 0.0:
        return float("nan")
    cos = np.clip(np.dot(a, b) / (na * nb), -1.0, 1.0)
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)) / (na * nb), cos))


def _trim(curve: NurbsCurve, u: float, direction: int, limit: float) -> float:
    """Parameter step from ``u`` towards ``limit`` after which the curve is CUSP_GAP_M away."""
    p0 = curve.evaluate(np.array([u]))[0]
    width = abs(limit - u)
    lo_d, hi_d = 0.0, 0.5 * width
    far = np.linalg.norm(curve.evaluate(np.array([u + direction * hi_d]))[0] - p0)
    if far <= CUSP_GAP_M:
        return hi_d
    for _ in range(200):
        mid = 0.5 * (lo_d + hi_d)
        dist = np.linalg.norm(curve.evaluate(np.array([u + direction * mid]))[0] - p0)
        if dist > CUSP_GAP_M:
            hi_d = mid
        else:
            lo_d = mid
        if hi_d - lo_d <= 1e-15 * max(1.0, abs(u)):
            break
    return lo_d


def find_split_points(curve: NurbsCurve) -> tuple[SplitPoint, ...]:
    """Find the tangent corners and cusps of a curve.

    Parameters
    ----------
    curve : NurbsCurve

    Returns
    -------
    tuple of SplitPoint
        Interior split points in increasing ``u``; a domain end without a
        tangent appears with ``kind = "cusp"`` and ``u`` at that end (only
        its trimmed side matters).
    """
    p = curve.degree
    lo, hi = curve.domain
    breaks = np.asarray(curve.breakpoints, dtype=float)
    dense = np.concatenate([np.linspace(a, b, _SAMPLES_PER_SPAN + 1)[:-1]
                            for a, b in zip(breaks[:-1], breaks[1:])] + [[hi]])
    derivs = curve.derivatives(dense, 2)
    speed = np.linalg.norm(derivs[1], axis=1)
    bend = np.linalg.norm(derivs[2], axis=1)
    scale = float(speed.max())
    threshold = CUSP_RELATIVE_SPEED * scale
    candidates = {}
    knots = np.asarray(curve.knots, dtype=float)
    for u in breaks[1:-1]:
        mult = int(np.sum(knots == u))
        if mult < p:
            continue  # C' is continuous there; a zero of it is found below
        left = _one_sided_derivative(curve, u, -1)
        right = _one_sided_derivative(curve, u, +1)
        small = min(np.linalg.norm(left), np.linalg.norm(right)) <= threshold
        angle = _angle(left, right)
        if small:
            candidates[float(u)] = ("cusp", angle)
        elif angle > CORNER_ANGLE_RAD:
            candidates[float(u)] = ("corner", angle)
    # Zeros of |C'| inside the spans (and at the domain ends).
    for i in range(1, dense.size - 1):
        if speed[i] <= speed[i - 1] and speed[i] <= speed[i + 1]:
            a, b = dense[i - 1], dense[i + 1]
            # |C'| can only vanish within the bracket if |C''| times the
            # distance allows it (twice the sampled |C''| as a safety factor).
            if speed[i] > 2.0 * bend[i - 1:i + 2].max() * (b - a):
                continue
            res = minimize_scalar(lambda v: float(np.sum(curve.derivatives(
                np.array([v]), 1)[1][0] ** 2)), bounds=(a, b), method="bounded",
                options={"xatol": 1e-14 * max(1.0, abs(hi))})
            u = float(res.x)
            if np.sqrt(res.fun) <= threshold and lo < u < hi:
                if not any(abs(u - c) <= 1e-6 * (hi - lo) for c in candidates):
                    left = _one_sided_derivative(curve, u - 1e-6 * (b - a), -1)
                    right = _one_sided_derivative(curve, u + 1e-6 * (b - a), +1)
                    candidates[u] = ("cusp", _angle(left, right))
    points = []
    for u in sorted(candidates):
        kind, angle = candidates[u]
        if kind == "cusp":
            u_left = u - _trim(curve, u, -1, lo)
            u_right = u + _trim(curve, u, +1, hi)
        else:
            u_left = u_right = u
        points.append(SplitPoint(u, kind, u_left, u_right, angle))
    for end, direction in ((lo, +1), (hi, -1)):
        if np.linalg.norm(_one_sided_derivative(curve, end, direction)) <= threshold:
            step = _trim(curve, end, direction, hi if direction > 0 else lo)
            points.append(SplitPoint(end, "cusp", end + direction * step,
                                     end + direction * step, float("nan")))
    return tuple(sorted(points, key=lambda sp: sp.u))


@dataclass(frozen=True)
class CurvePiece:
    """One piece of a split curve.

    Attributes
    ----------
    curve : NurbsCurve
        The piece, parameter in [0, 1].
    u_start, u_end : float
        Its parameter range on the original curve.
    start_kind, end_kind : str
        What bounds it: ``"end"``, ``"corner"`` or ``"cusp"``.
    """

    curve: NurbsCurve
    u_start: float
    u_end: float
    start_kind: str
    end_kind: str


def split_curve(curve: NurbsCurve) -> tuple[CurvePiece, ...]:
    """Split a curve at its tangent corners and cusps.

    Parameters
    ----------
    curve : NurbsCurve

    Returns
    -------
    tuple of CurvePiece
        One piece (the curve itself, untouched) when there is nothing to
        split; otherwise the pieces in order.
    """
    lo, hi = curve.domain
    points = find_split_points(curve)
    if not points:
        return (CurvePiece(curve, lo, hi, "end", "end"),)
    starts, ends, kinds = [lo], [], ["end"]
    for sp in points:
        if sp.u == lo:
            starts[0] = sp.u_right
            continue
        if sp.u == hi:
            ends.append(sp.u_left)
            continue
        ends.append(sp.u_left)
        starts.append(sp.u_right)
        kinds.append(sp.kind)
    if len(ends) < len(starts):
        ends.append(hi)
    end_kinds = kinds[1:] + ["end"]
    pieces = []
    for a, b, k0, k1 in zip(starts, ends, kinds, end_kinds):
        if b > a:
            pieces.append(CurvePiece(sub_curve(curve, a, b), a, b, k0, k1))
    return tuple(pieces)
