"""ArcLengthPath against scipy quad, closed forms and finite differences."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad

from toas_planner import tolerances
from toas_planner.path.arc_length import ArcLengthPath, adaptive_simpson
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.path.library import BUILTIN_PATHS, load_curve

TOL = tolerances.ARC_LENGTH_M


def quad_length(curve, u_end=None):
    """Independent arc length: scipy quad of |C'| span by span."""
    u_end = curve.domain[1] if u_end is None else u_end
    breaks = curve.breakpoints
    total = 0.0
    for a, b in zip(breaks[:-1], breaks[1:]):
        if a >= u_end:
            break
        value, _ = quad(lambda x: float(np.linalg.norm(curve.evaluate(x, 1))), a, min(b, u_end),
                        epsabs=1e-14, epsrel=1e-14, limit=200)
        total += value
    return total


@pytest.fixture(scope="module", params=BUILTIN_PATHS)
def builtin(request):
    curve = load_curve(request.param)
    return request.param, curve, ArcLengthPath(curve)


def circle(radius=0.25):
    square = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1],
                       [1, 0]], dtype=float)
    points = np.column_stack([radius * square, np.full(9, 0.8)])
    weights = [1.0, math.sqrt(0.5)] * 4 + [1.0]
    knots = [0, 0, 0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1, 1, 1]
    return NurbsCurve(2, knots, points, weights)


# ----------------------------------------------------------------------------
# Length
@pytest.mark.parametrize("radius", [0.05, 0.25, 1.7])
def test_rational_circle_has_length_two_pi_r(radius):
    path = ArcLengthPath(circle(radius))
    assert abs(path.length - 2 * math.pi * radius) <= TOL


def test_circle_arc_length_parametrisation_is_exact():
    radius = 0.25
    path = ArcLengthPath(circle(radius))
    s = np.linspace(0.0, path.length, 997)
    angle = s / radius
    expected = np.column_stack([radius * np.cos(angle), radius * np.sin(angle),
                                np.full(s.size, 0.8)])
    np.testing.assert_allclose(path.path(s), expected, rtol=0, atol=TOL)
    np.testing.assert_allclose(path.path(s, 1), np.column_stack(
        [-np.sin(angle), np.cos(angle), np.zeros(s.size)]), rtol=0, atol=1e-8)
    np.testing.assert_allclose(path.path(s, 2), np.column_stack(
        [-np.cos(angle), -np.sin(angle), np.zeros(s.size)]) / radius, rtol=0, atol=1e-7)


def test_polyline_length_is_exact():
    # Degree 1, unit weights: |C'| is constant on every span, so Simpson is
    # exact up to rounding.
    points = np.array([[0, 0, 0], [0.3, 0.4, 0], [0.3, 0.4, 1.2], [1.3, 0.4, 1.2]])
    knots = [0, 0, 0.2, 0.7, 1, 1]
    path = ArcLengthPath(NurbsCurve(1, knots, points, [1, 1, 1, 1]))
    assert path.length == pytest.approx(0.5 + 1.2 + 1.0, rel=1e-15)


@pytest.mark.parametrize("degree", [2, 3, 5])
def test_rational_straight_line_has_exact_length(degree):
    # Collinear control points in order along a line: the curve runs from the
    # first to the last point without turning back, whatever the weights.
    rng = np.random.default_rng(degree)
    n_points = degree + 4
    start, end = np.array([0.7, -0.2, 0.9]), np.array([0.7, 0.35, 1.3])
    fractions = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, n_points - 2)]))
    points = start + fractions[:, None] * (end - start)
    interior = np.sort(rng.uniform(0, 1, n_points - degree - 1))
    knots = np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])
    weights = rng.uniform(0.3, 4.0, n_points)
    path = ArcLengthPath(NurbsCurve(degree, knots, points, weights))
    assert abs(path.length - np.linalg.norm(end - start)) <= TOL


def test_builtin_length_matches_quad(builtin):
    name, curve, path = builtin
    assert abs(path.length - quad_length(curve)) <= TOL


def test_adaptive_simpson_integrates_to_tolerance():
    # A smooth integrand with a closed-form integral: exp on [0, 3].
    nodes, pieces, error_estimate = adaptive_simpson(
        np.exp, np.array([[0.0, 1.0], [1.0, 3.0]]), 1e-10)
    assert error_estimate <= 1e-10
    assert abs(pieces.sum() - (math.exp(3.0) - 1.0)) <= 1e-10
    assert np.all(np.diff(nodes) > 0) and nodes[0] == 0.0 and nodes[-1] == 3.0
    cumulative = np.concatenate([[0.0], np.cumsum(pieces)])
    np.testing.assert_allclose(cumulative, np.exp(nodes) - 1.0, rtol=0, atol=1e-10)


# ----------------------------------------------------------------------------
# s(u) and its inverse
def test_s_of_u_matches_quad(builtin):
    name, curve, path = builtin
    rng = np.random.default_rng(11)
    u = np.concatenate([rng.uniform(0, 1, 25), curve.breakpoints[::3], [0.0, 1.0]])
    expected = np.array([quad_length(curve, x) for x in u])
    np.testing.assert_allclose(path.s_of_u(u), expected, rtol=0, atol=TOL)
    assert path.s_of_u(0.0) == 0.0
    assert abs(path.s_of_u(1.0) - path.length) <= 1e-15


def test_s_of_u_is_increasing(builtin):
    name, curve, path = builtin
    u = np.linspace(0.0, 1.0, 200001)
    assert np.all(np.diff(path.s_of_u(u)) > 0)


def test_u_of_s_inverts_s_of_u(builtin):
    name, curve, path = builtin
    rng = np.random.default_rng(12)
    s = np.concatenate([rng.uniform(0, path.length, 20000), [0.0, path.length],
                        path.knot_s])
    u = path.u_of_s(s)
    assert np.all((u >= 0.0) & (u <= 1.0))
    assert np.max(np.abs(path.s_of_u(u) - s)) <= TOL
    # Independent check: quad of |C'| from 0 to u(s) gives back s.
    for s_value, u_value in zip(s[:30], u[:30]):
        assert abs(quad_length(curve, u_value) - s_value) <= TOL
    assert path.u_of_s(0.0) == 0.0
    assert path.u_of_s(path.length) == pytest.approx(1.0, abs=1e-12)


def test_knot_s_are_the_arc_lengths_of_the_knots(builtin):
    name, curve, path = builtin
    np.testing.assert_allclose(path.knot_s, path.s_of_u(curve.breakpoints), rtol=0, atol=1e-15)
    assert path.knot_s[0] == 0.0 and path.knot_s[-1] == path.length


# ----------------------------------------------------------------------------
# Derivatives with respect to arc length
def _five_point(function, s, h):
    """Fourth-order central difference of a (N,) -> (N, 3) function, steps h (N,)."""
    return (-function(s + 2 * h) + 8 * function(s + h) - 8 * function(s - h)
            + function(s - 2 * h)) / (12 * h[:, None])


def _s_away_from_knots(path, count, seed, margin):
    rng = np.random.default_rng(seed)
    s = rng.uniform(margin, path.length - margin, 4 * count)
    distance = np.min(np.abs(s[:, None] - path.knot_s[None, :]), axis=1)
    return s[distance > margin][:count]


def test_path_order_0_is_the_curve(builtin):
    name, curve, path = builtin
    s = np.linspace(0.0, path.length, 501)
    np.testing.assert_array_equal(path.path(s), curve.evaluate(path.u_of_s(s)))


def _steps(path, s):
    # The butterfly has near-cusps (curvature ~1e4 1/m): scale the step with
    # the local radius of curvature so the stencil resolves the turn.
    curvature = np.linalg.norm(path.path(s, 2), axis=1)
    return np.minimum(1e-5, 5e-3 / curvature)


def test_unit_tangent_matches_finite_differences(builtin):
    name, curve, path = builtin
    s = _s_away_from_knots(path, 300, 21, 3e-4)
    h = _steps(path, s)
    tangent = path.path(s, 1)
    np.testing.assert_allclose(np.linalg.norm(tangent, axis=1), 1.0, rtol=0, atol=1e-14)
    fd = _five_point(path.path, s, h)
    np.testing.assert_allclose(tangent, fd, rtol=0, atol=1e-6)


def test_curvature_vector_matches_finite_differences(builtin):
    name, curve, path = builtin
    s = _s_away_from_knots(path, 300, 22, 3e-4)
    h = _steps(path, s)
    normal = path.path(s, 2)
    fd = _five_point(lambda x: path.path(x, 1), s, h)
    curvature = np.linalg.norm(normal, axis=1)
    error = np.linalg.norm(normal - fd, axis=1)
    assert np.all(error <= 1e-5 * (1.0 + curvature))
    # A unit-speed curve's acceleration is normal to its tangent and has the
    # magnitude of the curvature.
    np.testing.assert_allclose(np.sum(normal * path.path(s, 1), axis=1) / (1.0 + curvature), 0.0,
                               atol=1e-12)
    np.testing.assert_allclose(curvature, curve.curvature(path.u_of_s(s)), rtol=1e-10)


def test_scalar_and_vector_shapes(builtin):
    name, curve, path = builtin
    assert path.path(0.1).shape == (3,)
    assert path.path(np.array([0.1, 0.2]), 2).shape == (2, 3)
    assert isinstance(path.u_of_s(0.1), float)
    assert isinstance(path.s_of_u(0.1), float)
    assert path.u_of_s(np.array([0.1])).shape == (1,)
    np.testing.assert_array_equal(path.path(0.3, 1), path.path(np.array([0.3]), 1)[0])


# ----------------------------------------------------------------------------
# Bad input
def test_path_is_immutable(builtin):
    name, curve, path = builtin
    with pytest.raises(dataclasses.FrozenInstanceError):
        path.tol = 1.0
    with pytest.raises(ValueError):
        path.knot_s[0] = 1.0


@pytest.mark.parametrize("tol", [0.0, -1e-9, float("nan"), float("inf")])
def test_bad_tolerance(tol):
    with pytest.raises(ValueError, match=r"tol must be finite and > 0"):
        ArcLengthPath(circle(), tol=tol)


def test_curve_must_be_a_nurbs_curve():
    with pytest.raises(ValueError, match=r"curve must be a NurbsCurve, got list"):
        ArcLengthPath([1, 2, 3])


def test_vanishing_speed_is_rejected():
    # Two coincident leading control points: C'(0) = 0, no tangent there.
    points = [[0, 0, 0], [0, 0, 0], [1, 0, 0], [1, 1, 0]]
    curve = NurbsCurve(2, [0, 0, 0, 0.5, 1, 1, 1], points, [1, 1, 1, 1])
    with pytest.raises(ValueError, match=r"curve: \|C'\(u\)\| vanishes at u = 0.0"):
        ArcLengthPath(curve)


def test_length_below_tolerance_is_rejected():
    curve = NurbsCurve(1, [0, 0, 1, 1], [[0, 0, 0], [1e-12, 0, 0]], [1, 1])
    with pytest.raises(ValueError, match=r"curve has length .* not above tol"):
        ArcLengthPath(curve)


@pytest.mark.parametrize("s, order, pattern", [
    (-1e-3, 0, r"s must lie in \[0, .*\] m, got -0.001"),
    (np.array([0.1, 5.0]), 1, r"s must lie in .* got 5.0"),
    (np.nan, 0, r"s must lie in"),
    (np.zeros((2, 2)), 0, r"s must be a scalar or 1-D"),
    (0.1, 3, r"order must be 0, 1 or 2, got 3"),
])
def test_bad_arc_length(s, order, pattern):
    path = ArcLengthPath(circle())
    with pytest.raises(ValueError, match=pattern):
        path.path(s, order)


def test_arc_length_within_tolerance_outside_is_clamped():
    path = ArcLengthPath(circle())
    np.testing.assert_array_equal(path.path(-0.5 * TOL), path.path(0.0))
    np.testing.assert_array_equal(path.path(path.length + 0.5 * TOL), path.path(path.length))


def test_path_orders_are_the_three_path_calls_bit_for_bit():
    from toas_planner.path.library import BUILTIN_PATHS, load_curve
    from toas_planner.path.suite import generate_suite

    suite = {e.name: e.curve for e in generate_suite(seed=20261214)}
    curves = [load_curve(name) for name in BUILTIN_PATHS]
    curves += [suite["random_03"], suite["helix_01"]]
    for i, curve in enumerate(curves):
        path = ArcLengthPath(curve)
        s = np.linspace(0.0, path.length, 997)
        for got, order in zip(path.path_orders(s), range(3)):
            # Bits: path_orders evaluates the curve once for the three orders.
            want = path.path(s, order)
            assert np.array_equal(got.view(np.int64), want.view(np.int64)), (i, order)
        scalar = path.path_orders(0.3 * path.length)
        assert all(a.shape == (3,) and np.array_equal(a, path.path(0.3 * path.length, k))
                   for k, a in enumerate(scalar))
