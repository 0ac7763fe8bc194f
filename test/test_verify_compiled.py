"""The verifier's compiled clean-case pass against its numpy path (equal reports)."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.planner import verify
from toas_planner.scurve.tables import HAVE_NUMBA

TS = 0.005


def _limits(rng, n):
    lower = -rng.uniform(0.5, 3.0, n)
    upper = rng.uniform(0.5, 3.0, n)
    return SimpleNamespace(position_lower=lower, position_upper=upper,
                           velocity=rng.uniform(0.5, 2.0, n),
                           acceleration=rng.uniform(1.0, 5.0, n),
                           names=tuple(f"j{i}" for i in range(n)))


def _trajectory(rng, limits, n_samples, scale):
    """Smooth joint samples whose peaks reach ``scale`` of the tighter of the limits."""
    n = limits.velocity.size
    t = np.arange(n_samples) * TS
    w = rng.uniform(0.5, 3.0, n)
    # q = A sin(w t): |qd| <= A w, |qdd| <= A w^2.
    amp = scale * np.minimum(limits.velocity / w, limits.acceleration / w ** 2)
    amp = np.minimum(amp, 0.9 * np.minimum(-limits.position_lower, limits.position_upper))
    q = amp * np.sin(w * t[:, None])
    qd = amp * w * np.cos(w * t[:, None])
    qdd = -amp * w ** 2 * np.sin(w * t[:, None])
    return q, qd, qdd


def _numpy_report(monkeypatch, *args, **kwargs):
    with monkeypatch.context() as m:
        m.setattr(verify, "HAVE_NUMBA", False)
        return verify.verify_samples(*args, **kwargs)


def _assert_reports_equal(a, b):
    for field in dataclasses.fields(verify.VerificationReport):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y, equal_nan=True), field.name
            assert not x.flags.writeable and not y.flags.writeable
        elif isinstance(x, float) and np.isnan(x):
            assert np.isnan(y), field.name
        else:
            assert x == y, field.name


@pytest.mark.parametrize("seed", range(6))
def test_clean_report_equals_the_numpy_report(seed, monkeypatch):
    assert HAVE_NUMBA, "numba is a pinned dependency"
    rng = np.random.default_rng(seed)
    limits = _limits(rng, int(rng.integers(1, 10)))
    for n_samples in (1, 2, 3, int(rng.integers(50, 3000))):
        q, qd, qdd = _trajectory(rng, limits, n_samples, 0.99)
        for analytic in (False, True):
            extra = {"qd": qd, "qdd": qdd} if analytic else {}
            s = np.linspace(0.0, 1.0, n_samples)
            fast = verify._clean_report(q, TS, limits, s, verify.tolerances.LIMIT_RELATIVE,
                                        extra.get("qd"), extra.get("qdd"))
            assert fast is not None and fast.ok
            _assert_reports_equal(verify.verify_samples(q, TS, limits, s=s, **extra),
                                  _numpy_report(monkeypatch, q, TS, limits, s=s, **extra))


@pytest.mark.parametrize("seed", range(4))
def test_any_violation_or_non_finite_value_leaves_the_report_to_numpy(seed, monkeypatch):
    rng = np.random.default_rng(100 + seed)
    limits = _limits(rng, 6)
    q, qd, qdd = _trajectory(rng, limits, 400, 0.99)
    k, j = int(rng.integers(2, 398)), int(rng.integers(0, 6))
    cases = []
    over = q.copy()
    over[k, j] = limits.position_upper[j] + 0.01  # position, and the differences around it
    cases.append((over, qd, qdd))
    fast_v = qd.copy()
    fast_v[k, j] = 1.01 * limits.velocity[j]  # analytic velocity only
    cases.append((q, fast_v, qdd))
    hard_a = qdd.copy()
    hard_a[k, j] = -1.01 * limits.acceleration[j]  # analytic acceleration only
    cases.append((q, qd, hard_a))
    not_finite = q.copy()
    not_finite[k, j] = np.nan
    cases.append((not_finite, None, None))
    seen_violation = False
    for q_c, qd_c, qdd_c in cases:
        assert verify._clean_report(q_c, TS, limits, None, verify.tolerances.LIMIT_RELATIVE,
                                    qd_c, qdd_c) is None
        extra = {} if qd_c is None else {"qd": qd_c, "qdd": qdd_c}
        report = verify.verify_samples(q_c, TS, limits, **extra)
        _assert_reports_equal(report, _numpy_report(monkeypatch, q_c, TS, limits, **extra))
        seen_violation |= not report.ok
    assert seen_violation


def test_a_ratio_at_the_tolerance_is_clean_and_just_above_it_is_not(monkeypatch):
    limits = SimpleNamespace(position_lower=np.array([-1.0]), position_upper=np.array([1.0]),
                             velocity=np.array([1.0]), acceleration=np.array([100.0]))
    tol = verify.tolerances.LIMIT_RELATIVE
    for step, clean in ((TS * (1.0 + tol), True), (TS * (1.0 + 3.0 * tol), False)):
        q = np.array([[0.0], [step]])
        fast = verify._clean_report(q, TS, limits, None, tol, None, None)
        numpy_report = _numpy_report(monkeypatch, q, TS, limits)
        assert numpy_report.ok is clean
        assert (fast is not None) is clean
        if clean:
            _assert_reports_equal(fast, numpy_report)
