"""Sampling a chain of S-curves in one compiled pass against the per-profile numpy sampling."""

import numpy as np
import pytest

from toas_planner.planner import sampling
from toas_planner.scurve import SCurveProfile
from toas_planner.scurve.tables import HAVE_NUMBA


def _chain(rng, m):
    """``m`` profiles, each starting at the speed the previous one ended with."""
    profiles, v = [], float(rng.uniform(0.0, 0.2))
    for _ in range(m):
        T = rng.uniform(0.0, 0.3, 7)
        T[rng.random(7) < 0.25] = 0.0  # empty phases, as many real profiles have
        a_acc, a_dec = float(rng.uniform(0.1, 2.0)), float(rng.uniform(0.1, 2.0))
        if T[0] == 0.0 or T[2] == 0.0:
            T[0] = T[1] = T[2] = 0.0
        if T[4] == 0.0 or T[6] == 0.0:
            T[4] = T[5] = T[6] = 0.0
        p = SCurveProfile.from_accelerations(T, a_acc, a_dec, v)
        profiles.append(p)
        v = max(float(p.evaluate(np.array([p.duration]))[1][0]), 0.0)
    return profiles


def _numpy(monkeypatch, *args):
    with monkeypatch.context() as m:
        m.setattr(sampling, "HAVE_NUMBA", False)
        return sampling.sample_segments(*args)


@pytest.mark.parametrize("seed", range(8))
def test_compiled_chain_samples_equal_the_per_profile_numpy_samples(seed, monkeypatch):
    assert HAVE_NUMBA, "numba is a pinned dependency"
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 40))
    profiles = _chain(rng, m)
    s_start = np.cumsum(np.concatenate([[rng.uniform(0.0, 0.1)],
                                        [p.length for p in profiles[:-1]]]))
    length = float(s_start[-1] + profiles[-1].length)
    for ts in (0.005, float(rng.uniform(1e-4, 0.02))):
        fast = sampling.sample_segments(profiles, s_start, length, ts)
        slow = _numpy(monkeypatch, profiles, s_start, length, ts)
        for name in ("t", "s", "sd", "sdd", "segment", "segment_start_t"):
            a, b = getattr(fast, name), getattr(slow, name)
            assert a.dtype == b.dtype and np.array_equal(a, b), name
            assert not a.flags.writeable


def test_other_profile_types_are_sampled_one_by_one_with_the_same_result():
    rng = np.random.default_rng(42)
    profiles = _chain(rng, 5)
    calls = []

    class Wrapped:
        """Not an SCurveProfile: only ``duration`` and ``evaluate``."""

        def __init__(self, p):
            self.p, self.duration = p, p.duration

        def evaluate(self, t):
            calls.append(len(t))
            return self.p.evaluate(t)

    s_start = np.cumsum(np.concatenate([[0.0], [p.length for p in profiles[:-1]]]))
    length = float(s_start[-1] + profiles[-1].length)
    wrapped = sampling.sample_segments([Wrapped(p) for p in profiles], s_start, length, 0.005)
    direct = sampling.sample_segments(profiles, s_start, length, 0.005)
    assert len(calls) >= 1 and sum(calls) <= wrapped.t.size
    for name in ("t", "s", "sd", "sdd", "segment"):
        assert np.array_equal(getattr(wrapped, name), getattr(direct, name)), name
