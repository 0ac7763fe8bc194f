"""NurbsCurve against an independent Cox-de Boor evaluator, closed forms and FD."""

import dataclasses
import math

import numpy as np
import pytest

from toas_planner import tolerances
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.path.library import load_curve

EVAL_TOL = tolerances.NURBS_EVALUATION_M


# ----------------------------------------------------------------------------
# Reference: Eq. (27) written out, scalar recursion, 0/0 = 0.
def _ratio(numerator, denominator):
    return 0.0 if denominator == 0.0 else numerator / denominator


def cox_de_boor(i, p, u, knots):
    """N_{i,p}(u) by the recursion of Eq. (27).

    Eq. (27) prints N_{i,0} = 1 on the closed interval [u_i, u_{i+1}], which
    would count a point on an interior knot twice; the usual half-open span
    [u_i, u_{i+1}) is used, closed at the end of the domain.
    """
    if p == 0:
        last = len(knots) - 1
        if knots[i] <= u < knots[i + 1]:
            return 1.0
        # The domain's right end belongs to the last non-empty span.
        if u == knots[last] and knots[i] < knots[i + 1] == knots[last]:
            return 1.0
        return 0.0
    left = _ratio(u - knots[i], knots[i + p] - knots[i]) * cox_de_boor(i, p - 1, u, knots)
    right = _ratio(knots[i + p + 1] - u, knots[i + p + 1] - knots[i + 1]) * cox_de_boor(
        i + 1, p - 1, u, knots)
    return left + right


def reference_point(curve_data, u):
    degree, knots, points, weights = curve_data
    basis = np.array([cox_de_boor(i, degree, u, knots) for i in range(len(points))])
    return (basis * weights) @ points / (basis @ weights), basis


def random_curve_data(seed):
    rng = np.random.default_rng(seed)
    degree = int(rng.integers(1, 5))
    n_points = int(rng.integers(degree + 1, degree + 9))
    n_interior = n_points - degree - 1
    interior = np.sort(rng.uniform(0.0, 1.0, n_interior))
    if n_interior >= 2 and degree >= 2:
        interior[1] = interior[0]  # a double knot, allowed for degree >= 2
    knots = np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])
    points = rng.uniform(-1.0, 1.0, (n_points, 3))
    weights = rng.uniform(0.2, 5.0, n_points)
    return degree, knots, points, weights


def make(data):
    degree, knots, points, weights = data
    return NurbsCurve(degree, knots, points, weights)


def circle_data(radius=0.3, center=(0.7, 0.1, 0.9)):
    """Rational quadratic full circle in the xy-plane, 9 control points."""
    square = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1],
                       [1, 0]], dtype=float)
    points = np.column_stack([radius * square, np.zeros(9)]) + np.asarray(center)
    weights = np.array([1.0, math.sqrt(0.5)] * 4 + [1.0])
    knots = np.array([0, 0, 0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1, 1, 1], dtype=float)
    return 2, knots, points, weights


SEEDS = range(12)


def sample_parameters(knots, count, seed):
    rng = np.random.default_rng(1000 + seed)
    return np.concatenate([rng.uniform(knots[0], knots[-1], count), np.unique(knots)])


# ----------------------------------------------------------------------------
@pytest.mark.parametrize("seed", SEEDS)
def test_evaluation_matches_cox_de_boor(seed):
    data = random_curve_data(seed)
    curve = make(data)
    u = sample_parameters(data[1], 40, seed)
    expected = np.array([reference_point(data, x)[0] for x in u])
    np.testing.assert_allclose(curve.evaluate(u), expected, rtol=0, atol=EVAL_TOL)
    np.testing.assert_allclose(curve.evaluate(float(u[0])), expected[0], rtol=0, atol=EVAL_TOL)


@pytest.mark.parametrize("name", ["diamond", "butterfly"])
def test_builtin_paths_match_cox_de_boor(name):
    curve = load_curve(name)
    data = (curve.degree, curve.knots, curve.control_points, curve.weights)
    u = sample_parameters(curve.knots, 60, 7)
    expected = np.array([reference_point(data, x)[0] for x in u])
    np.testing.assert_allclose(curve.evaluate(u), expected, rtol=0, atol=EVAL_TOL)


@pytest.mark.parametrize("seed", SEEDS)
def test_partition_of_unity(seed):
    data = random_curve_data(seed)
    curve = make(data)
    u = sample_parameters(data[1], 40, seed)
    rational = curve.rational_basis(u)
    assert rational.shape == (u.size, curve.n_control_points)
    assert np.all(rational >= -EVAL_TOL)
    np.testing.assert_allclose(rational.sum(axis=1), 1.0, rtol=0, atol=EVAL_TOL)
    # Reference: the plain B-spline basis of Eq. (27) sums to one as well,
    # and the rational basis is w_i N_i / sum w_j N_j.
    for x, row in zip(u, rational):
        _, basis = reference_point(data, x)
        assert abs(basis.sum() - 1.0) <= EVAL_TOL
        np.testing.assert_allclose(row, basis * data[3] / (basis @ data[3]), atol=EVAL_TOL)
    # Consequence for the curve: translating every control point moves C(u)
    # by the same vector.
    shift = np.array([0.3, -1.2, 2.5])
    moved = NurbsCurve(data[0], data[1], data[2] + shift, data[3])
    np.testing.assert_allclose(moved.evaluate(u) - curve.evaluate(u), np.tile(shift, (u.size, 1)),
                               atol=EVAL_TOL)


def _central_difference(function, u, h):
    # Fourth-order five-point stencil.
    return (-function(u + 2 * h) + 8 * function(u + h) - 8 * function(u - h)
            + function(u - 2 * h)) / (12 * h)


def _points_away_from_knots(knots, count, seed, margin):
    rng = np.random.default_rng(2000 + seed)
    u = rng.uniform(knots[0], knots[-1], 4 * count)
    distance = np.min(np.abs(u[:, None] - np.unique(knots)[None, :]), axis=1)
    return u[distance > margin][:count]


@pytest.mark.parametrize("seed", SEEDS)
def test_derivatives_match_finite_differences(seed):
    data = random_curve_data(seed)
    curve = make(data)
    h = 1e-4
    u = _points_away_from_knots(data[1], 20, seed, 3 * h)
    d0, d1, d2 = curve.derivatives(u, 2)
    fd1 = _central_difference(lambda x: curve.evaluate(x, 0), u, h)
    fd2 = _central_difference(lambda x: curve.evaluate(x, 1), u, h)
    scale1 = 1.0 + np.max(np.abs(d1))
    scale2 = 1.0 + np.max(np.abs(d2))
    np.testing.assert_allclose(d1, fd1, rtol=0, atol=1e-6 * scale1)
    np.testing.assert_allclose(d2, fd2, rtol=0, atol=1e-6 * scale2)
    np.testing.assert_array_equal(d0, curve.evaluate(u, 0))
    np.testing.assert_array_equal(d2, curve.evaluate(u, 2))


@pytest.mark.parametrize("seed", SEEDS)
def test_unit_tangent_and_curvature(seed):
    data = random_curve_data(seed)
    curve = make(data)
    u = _points_away_from_knots(data[1], 20, seed, 1e-3)
    tangent = curve.unit_tangent(u)
    np.testing.assert_allclose(np.linalg.norm(tangent, axis=1), 1.0, atol=1e-14)
    d1 = curve.evaluate(u, 1)
    np.testing.assert_allclose(np.sum(tangent * d1, axis=1), np.linalg.norm(d1, axis=1),
                               rtol=1e-13)
    # Curvature as the turning rate of the tangent: |dT/du| / |C'|.
    h = 1e-5
    turning = np.linalg.norm(_central_difference(curve.unit_tangent, u, h), axis=1)
    np.testing.assert_allclose(curve.curvature(u), turning / curve.speed(u), rtol=1e-5,
                               atol=1e-8)


def test_circle_is_a_circle():
    radius, center = 0.3, np.array([0.7, 0.1, 0.9])
    curve = make(circle_data(radius, center))
    u = np.linspace(0.0, 1.0, 1001)
    np.testing.assert_allclose(np.linalg.norm(curve.evaluate(u) - center, axis=1), radius,
                               rtol=0, atol=EVAL_TOL)
    np.testing.assert_allclose(curve.curvature(u), 1.0 / radius, rtol=1e-12)
    np.testing.assert_allclose(curve.evaluate(0.0), center + [radius, 0, 0], atol=EVAL_TOL)
    np.testing.assert_allclose(curve.evaluate(1.0), center + [radius, 0, 0], atol=EVAL_TOL)


def test_shapes_and_read_only():
    curve = make(random_curve_data(3))
    assert curve.evaluate(0.5).shape == (3,)
    assert curve.evaluate(np.array([0.1, 0.5]), 2).shape == (2, 3)
    assert curve.speed(0.5).shape == ()
    assert curve.curvature(np.array([0.1, 0.5])).shape == (2,)
    assert curve.rational_basis(0.5).shape == (curve.n_control_points,)
    for array in (curve.knots, curve.control_points, curve.weights, curve.breakpoints):
        with pytest.raises(ValueError):
            array[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        curve.degree = 3


def test_inputs_are_copied():
    degree, knots, points, weights = random_curve_data(4)
    curve = NurbsCurve(degree, knots, points, weights)
    before = curve.evaluate(0.5).copy()
    points[:] = 0.0
    weights[:] = 1.0
    np.testing.assert_array_equal(curve.evaluate(0.5), before)


# ----------------------------------------------------------------------------
# Validation: every rule raises ValueError naming the field.
GOOD = dict(degree=2, knots=[0, 0, 0, 0.5, 1, 1, 1],
            control_points=[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1]],
            weights=[1.0, 2.0, 1.0, 1.0])


def _with(**changes):
    kwargs = {key: (np.array(value, dtype=float) if key != "degree" else value)
              for key, value in GOOD.items()}
    kwargs.update(changes)
    return kwargs


def test_good_curve_is_accepted():
    curve = NurbsCurve(**_with())
    assert curve.degree == 2 and curve.n_control_points == 4
    assert curve.domain == (0.0, 1.0)


@pytest.mark.parametrize("changes, pattern", [
    (dict(degree=0), r"degree must be >= 1, got 0"),
    (dict(degree=-1), r"degree must be >= 1"),
    (dict(degree=2.0), r"degree must be an integer"),
    (dict(degree=True), r"degree must be an integer"),
    (dict(degree="2"), r"degree must be an integer"),
    (dict(knots=[0, 0, 0, np.nan, 1, 1, 1]), r"knots\[3\] must be finite, got nan"),
    (dict(knots=[0, 0, 0, np.inf, 1, 1, 1]), r"knots\[3\] must be finite"),
    (dict(knots=[0, 0, 0, 0.5, 0.4, 1, 1, 1][:7]), r"knots must be non-decreasing"),
    (dict(knots=[0, 0, 0, 0.5, 1, 1]), r"knots must have .* = 7 entries, got 6"),
    (dict(knots=[0, 0, 0, 0.3, 0.5, 1, 1, 1]), r"knots must have .* got 8"),
    (dict(knots=[0, 0, 0.1, 0.5, 1, 1, 1]), r"knots must be clamped: the first"),
    (dict(knots=[0, 0, 0, 0.5, 0.9, 1, 1]), r"knots must be clamped: the last"),
    (dict(knots=[[0, 0, 0, 0.5, 1, 1, 1]]), r"knots must be 1-D"),
    (dict(knots=[1, 1, 1, 1, 1, 1, 1]), r"knots must span a non-empty domain"),
    (dict(knots=["a", 0, 0, 0.5, 1, 1, 1]), r"knots must be an array of numbers"),
    (dict(weights=[1.0, 0.0, 1.0, 1.0]), r"weights\[1\] must be > 0, got 0.0"),
    (dict(weights=[1.0, 1.0, -1.0, 1.0]), r"weights\[2\] must be > 0, got -1.0"),
    (dict(weights=[1.0, np.nan, 1.0, 1.0]), r"weights\[1\] must be finite"),
    (dict(weights=[1.0, 1.0, 1.0]), r"weights must have one entry per control point \(4\), got 3"),
    (dict(control_points=[[0, 0], [1, 0], [1, 1], [0, 1]]),
     r"control_points must have shape \(n, 3\), got \(4, 2\)"),
    (dict(control_points=[0, 1, 2, 3]), r"control_points must be 2-D"),
    (dict(control_points=[[0, 0, 0], [1, np.inf, 0], [1, 1, 0], [0, 1, 1]]),
     r"control_points\[\(1, 1\)\] must be finite, got inf"),
    (dict(control_points=[[0.5, 0.5, 0.5]] * 4), r"control_points are all equal .* zero length"),
])
def test_validation_names_the_field(changes, pattern):
    with pytest.raises(ValueError, match=pattern):
        NurbsCurve(**_with(**changes))


def test_too_few_control_points():
    with pytest.raises(ValueError, match=r"control_points: a degree-3 curve needs at least 4 "
                                         r"control points, got 3"):
        NurbsCurve(3, [0, 0, 0, 0, 1, 1, 1], [[0, 0, 0], [1, 0, 0], [2, 0, 0]], [1, 1, 1])


def test_end_knot_multiplicity_above_degree_plus_one():
    # The paper's butterfly data read as degree 2 (55 knots -> 54 by dropping
    # one leading zero) has a fourfold end knot: the last control point would
    # have no effect.
    with pytest.raises(ValueError, match=r"knots: the last knot 1.0 appears 4 times; a clamped "
                                         r"degree-2 curve has it exactly 3 times"):
        NurbsCurve(2, [0, 0, 0, 0.5, 1, 1, 1, 1],
                   [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1], [0, 2, 0]], [1.0] * 5)
    with pytest.raises(ValueError, match=r"knots: the first knot 0.0 appears 4 times"):
        NurbsCurve(2, [0, 0, 0, 0, 0.5, 1, 1, 1],
                   [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1], [0, 2, 0]], [1.0] * 5)


def test_interior_knot_multiplicity_above_degree():
    with pytest.raises(ValueError, match=r"knots: interior knot 0.5 has multiplicity 3 > "
                                         r"degree 2"):
        NurbsCurve(2, [0, 0, 0, 0.5, 0.5, 0.5, 1, 1, 1],
                   [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1], [0, 2, 0], [1, 2, 0]],
                   [1.0] * 6)


@pytest.mark.parametrize("u, order, pattern", [
    (1.5, 0, r"u must lie in \[0.0, 1.0\], got 1.5"),
    (np.array([0.5, -0.1]), 1, r"u must lie in .* got -0.1"),
    (np.nan, 0, r"u must lie in"),
    (np.zeros((2, 2)), 0, r"u must be a scalar or 1-D"),
    (0.5, 3, r"order must be 0, 1 or 2, got 3"),
])
def test_evaluation_rejects_bad_input(u, order, pattern):
    curve = NurbsCurve(**_with())
    with pytest.raises(ValueError, match=pattern):
        curve.evaluate(u, order)
