"""The compiled NURBS speed: scipy's B-spline evaluations and the speed formula, bit for bit."""

import pickle

import numpy as np
import pytest

from toas_planner.path import nurbs
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.library import load_curve
from toas_planner.path.nurbs import NurbsCurve

pytestmark = pytest.mark.skipif(not nurbs.HAVE_NUMBA, reason="numba is not installed")


def _random_curve(rng):
    """A clamped NURBS of degree 1-5, some interior knots repeated up to the degree."""
    p = int(rng.integers(1, 6))
    n = int(rng.integers(p + 1, p + 40))
    inner = np.sort(rng.uniform(0.0, 1.0, n - p - 1))
    if inner.size > 2 and rng.random() < 0.5:
        j = int(rng.integers(0, inner.size - 1))
        inner[j:j + int(rng.integers(1, p + 1))] = inner[j]
        inner = np.sort(inner)
    lo, hi = sorted(rng.uniform(-2.0, 2.0, 2))
    knots = lo + (hi - lo + 0.1) * np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)])
    points = rng.normal(size=(n, 3)) * rng.uniform(0.01, 2.0)
    return NurbsCurve(p, knots, points, rng.uniform(0.2, 3.0, n))


def _points(rng, curve):
    """Random points, the knots, the domain's ends and the points an ulp beside each knot."""
    lo, hi = curve.domain
    knots = np.unique(curve.knots)
    u = np.concatenate([rng.uniform(lo, hi, 500), knots, np.nextafter(knots[1:], -np.inf),
                        np.nextafter(knots[:-1], np.inf), [lo, hi]])
    return np.clip(u, lo, hi)


def _scipy_speed(curve, u, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(nurbs, "_NUMPY_ONLY", True)
        return curve.speed(u)


@pytest.mark.parametrize("seed", range(8))
def test_compiled_speed_equals_scipy_bit_for_bit(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    for _ in range(12):
        curve = _random_curve(rng)
        u = _points(rng, curve)
        got = curve.speed(u)
        ref = _scipy_speed(curve, u, monkeypatch)
        assert np.array_equal(got.view(np.int64), ref.view(np.int64))
        # Scalars, unsorted and strided points alike.
        assert curve.speed(float(u[3])) == _scipy_speed(curve, float(u[3]), monkeypatch)
        shuffled = rng.permutation(u)[::2]
        assert np.array_equal(curve.speed(shuffled), _scipy_speed(curve, shuffled, monkeypatch))


@pytest.mark.parametrize("name", ["diamond", "butterfly"])
def test_arc_length_table_is_the_scipy_one(name, monkeypatch):
    curve = load_curve(name)
    path = ArcLengthPath(curve)
    s = np.linspace(0.0, path.length, 777)
    with monkeypatch.context() as m:
        m.setattr(nurbs, "_NUMPY_ONLY", True)
        ref = ArcLengthPath(curve)
        ref_u = ref.u_of_s(s)
    for field in ("_u_nodes", "_s_nodes", "_speed_start", "_speed_end", "_gl_scale"):
        assert np.array_equal(getattr(path, field), getattr(ref, field)), field
    assert np.array_equal(path.u_of_s(s), ref_u)


def test_an_unpickled_curve_needs_no_new_compilation():
    # A planning worker warms up, then unpickles each request's curve, whose
    # arrays come back writable: speed() must still match the warmed-up signature.
    from toas_planner.path import compiled_nurbs

    compiled_nurbs.warm_up()
    before = len(compiled_nurbs.speed_terms_loop.signatures)
    curve = pickle.loads(pickle.dumps(load_curve("diamond")))
    assert any(a.flags.writeable for a in curve._spline_arrays)  # what pickling does
    speed = curve.speed(np.linspace(*curve.domain, 7))
    assert len(compiled_nurbs.speed_terms_loop.signatures) == before
    assert np.array_equal(speed, load_curve("diamond").speed(np.linspace(*curve.domain, 7)))


def test_compiled_speed_of_every_block_remainder_equals_scipy(monkeypatch):
    # The loop takes the points in blocks: sizes around and below a block,
    # sorted and not, on a curve with repeated knots (the recursion's skipped
    # steps) and on the built-in degree-2 and degree-3 paths.
    from toas_planner.path import compiled_nurbs

    rng = np.random.default_rng(11)
    curves = [load_curve("diamond"), load_curve("butterfly")]
    while len(curves) < 5:
        curve = _random_curve(rng)
        if np.unique(curve.knots).size < curve.knots.size - 2 * (curve.degree + 1):
            curves.append(curve)
    block = compiled_nurbs._BLOCK
    for curve in curves:
        lo, hi = curve.domain
        for size in list(range(1, 2 * block + 2)) + [5 * block - 1, 5 * block + 3]:
            u = rng.uniform(lo, hi, size)
            for points in (u, np.sort(u)):
                got = curve.speed(points)
                ref = _scipy_speed(curve, points, monkeypatch)
                assert np.array_equal(got.view(np.int64), ref.view(np.int64))
