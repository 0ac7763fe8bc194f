"""The compiled boundary-speed bisections (envelope cap, reachable speed) vs. their references."""

import numpy as np
import pytest

from toas_planner.planner import boundary_scan
from toas_planner.planner.boundary_scan import envelope_cap, envelope_cap_numpy
from toas_planner.scurve.tables import HAVE_NUMBA


def _limit(rng, n):
    s = np.sort(rng.uniform(0.0, 0.5, n))
    v = 0.05 + 0.4 * rng.random(n) * (1.0 + np.sin(40.0 * s))
    return s, v


@pytest.mark.parametrize("seed", range(6))
def test_compiled_envelope_cap_equals_the_numpy_bisection(seed):
    assert HAVE_NUMBA, "numba is a pinned dependency"
    rng = np.random.default_rng(seed)
    s, v = _limit(rng, int(rng.integers(1, 400)))
    # Limits from the two limit sets' scales: short (sqrt) and long (linear) speed changes.
    for a_max, j_max in ((2.0, 20.0), (0.5, 100.0), (3.0, 1.0)):
        for s_b in np.concatenate([rng.uniform(-0.05, 0.55, 8), s[[0, -1]]]):
            want = envelope_cap_numpy(s_b, s, v, a_max, j_max)
            got = envelope_cap(s_b, s, v, a_max, j_max)
            assert got == want, (seed, a_max, j_max, s_b)
            # The visiting order is a heuristic: unsorted samples give the same cap.
            order = rng.permutation(s.size)
            assert envelope_cap(s_b, s[order], v[order], a_max, j_max) == want


def test_the_cap_binds_somewhere_and_is_reachable_from_every_sample():
    # A check of the reference itself against its definition: from the cap the
    # limit is reachable at every sample, and a hair above it at some sample not.
    rng = np.random.default_rng(3)
    s, v = _limit(rng, 200)
    s_b, a_max, j_max = 0.25, 2.0, 20.0
    cap = envelope_cap(s_b, s, v, a_max, j_max)
    d = np.abs(s - s_b)
    reach = boundary_scan.speed_change_distance(v, np.maximum(v, cap), a_max, j_max)
    assert np.all(reach <= d + 1e-12)
    above = boundary_scan.speed_change_distance(v, np.maximum(v, cap * (1 + 1e-9)), a_max,
                                                j_max)
    assert np.any(above > d)


def test_empty_and_nan_limits_behave_like_numpy():
    assert envelope_cap(0.1, np.zeros(0), np.zeros(0), 2.0, 20.0) == np.inf
    s = np.array([0.0, 0.1, 0.2])
    v = np.array([0.3, np.nan, 0.1])
    assert np.isnan(envelope_cap(0.05, s, v, 2.0, 20.0))
    assert np.isnan(envelope_cap_numpy(0.05, s, v, 2.0, 20.0))


def test_without_numba_the_numpy_reference_runs(monkeypatch):
    rng = np.random.default_rng(8)
    s, v = _limit(rng, 50)
    reach = boundary_scan.max_reachable_speed(0.1, 0.02, 2.0, 20.0)
    monkeypatch.setattr(boundary_scan, "HAVE_NUMBA", False)
    assert envelope_cap(0.2, s, v, 2.0, 20.0) == envelope_cap_numpy(0.2, s, v, 2.0, 20.0)
    assert boundary_scan.max_reachable_speed(0.1, 0.02, 2.0, 20.0) == reach


@pytest.mark.parametrize("seed", range(4))
def test_compiled_reachable_speed_equals_the_float_bisection(seed):
    rng = np.random.default_rng(seed)
    for _ in range(400):
        v0 = float(rng.choice([0.0, rng.uniform(0.0, 1.0)]))
        distance = float(10.0 ** rng.uniform(-6, 0))
        a_max, j_max = float(rng.uniform(0.1, 5.0)), float(10.0 ** rng.uniform(-1, 3))
        v_cap = float(rng.choice([np.inf, v0 + rng.uniform(0.0, 0.5)]))
        hi = min(v_cap, np.sqrt(v0 * v0 + 2.0 * a_max * distance) + 1e-12)
        want = boundary_scan._max_reachable_speed_float(v0, float(hi), a_max, j_max, distance)
        if v0 >= v_cap:
            want = v0
        got = boundary_scan.max_reachable_speed(v0, distance, a_max, j_max, v_cap)
        assert got == want, (v0, distance, a_max, j_max, v_cap)
        # And it is what it claims: reachable, and a hair more is not (below the cap).
        assert boundary_scan.speed_change_distance(v0, got, a_max, j_max) <= distance
        if got < v_cap and got > v0:
            assert boundary_scan.speed_change_distance(v0, got * (1 + 1e-9), a_max,
                                                       j_max) > distance
