"""JointRateConstraint against the joint path's own derivatives, and its use in plan_asymmetric."""

import numpy as np
import pytest

from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.scurve import SegmentLimits, plan_asymmetric

from sine_joint_path import sine_joint_path

QD = np.array([1.0, 2.0, 0.5])
QDD = np.array([2.0, 1.0, 4.0])


def _analytic_path(length=0.4, nodes=401):
    return sine_joint_path(length, nodes)


def _exact_ratio(jp, s, v, a):
    q1, q2 = jp.q(s, 1), jp.q(s, 2)
    vel = np.abs(q1 * v[:, None]) / QD
    acc = np.abs(q1 * a[:, None] + q2 * (v * v)[:, None]) / QDD
    return np.maximum(vel.max(axis=1), acc.max(axis=1))


def test_compiled_ratio_equals_the_numpy_version_bit_for_bit():
    jp = _analytic_path()
    fast = JointRateConstraint(jp, QD, QDD)
    reference = JointRateConstraint(jp, QD, QDD, compiled=False)
    assert fast.compiled, "numba is a pinned dependency: the compiled loop must be in use"
    assert not reference.compiled
    rng = np.random.default_rng(7)
    # Arc lengths beyond both ends are clipped the same way.
    s = rng.uniform(-0.05, jp.length + 0.05, 20_000)
    v = rng.uniform(-2.0, 2.0, 20_000)
    a = rng.uniform(-3.0, 3.0, 20_000)
    got, want = fast(s, v, a), reference(s, v, a)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    v[5] = np.nan
    assert np.isnan(fast(s[:10], v[:10], a[:10])[5])
    assert np.isnan(reference(s[:10], v[:10], a[:10])[5])


def test_ratio_matches_the_chain_rule_on_random_states():
    jp = _analytic_path()
    con = JointRateConstraint(jp, QD, QDD)
    rng = np.random.default_rng(3)
    s = rng.uniform(0.0, jp.length, 5000)
    v = rng.uniform(0.0, 2.0, 5000)
    a = rng.uniform(-3.0, 3.0, 5000)
    np.testing.assert_allclose(con(s, v, a), _exact_ratio(jp, s, v, a), rtol=1e-6, atol=1e-6)
    # Shape is preserved and the shifted form adds the segment start.
    got = con.shifted(0.1)(np.full((2, 3), 0.05), np.ones((2, 3)), np.zeros((2, 3)))
    assert got.shape == (2, 3)
    np.testing.assert_allclose(got, _exact_ratio(jp, np.full(6, 0.15), np.ones(6),
                                                 np.zeros(6)).reshape(2, 3), rtol=1e-6)


def test_bad_limits_are_rejected():
    jp = _analytic_path()
    with pytest.raises(ValueError, match="qdd_lim"):
        JointRateConstraint(jp, QD, np.array([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="spacing"):
        JointRateConstraint(jp, QD, QDD, spacing=0.0)


def test_asymmetric_profile_meets_the_joint_constraint_including_the_sdd_term():
    jp = _analytic_path()
    con = JointRateConstraint(jp, QD, QDD)
    s0, length = 0.05, 0.3
    lim = SegmentLimits(1.0, 3.0, 3.0, 30.0, path_constraint=con.shifted(s0))
    res = plan_asymmetric(length, 0.0, 0.0, lim)
    assert res.ok, res.message
    p = res.profile
    t = np.concatenate([np.arange(0.0, p.duration, 1e-4), p.boundary_times])
    x, v, a, _ = p.evaluate(t)
    ratio = _exact_ratio(jp, s0 + x, v, a)
    assert ratio.max() <= 1.0 + 1e-6
    # The constraint binds (the unconstrained profile would break it) ...
    free = plan_asymmetric(length, 0.0, 0.0, SegmentLimits(1.0, 3.0, 3.0, 30.0))
    xf, vf, af, _ = free.profile.evaluate(np.arange(0.0, free.profile.duration, 1e-3))
    assert _exact_ratio(jp, s0 + xf, vf, af).max() > 1.05
    # ... and the q' sdd term is part of what is checked: it is not small here.
    q1 = jp.q(s0 + x, 1)
    assert np.max(np.abs(q1 * a[:, None]) / QDD) > 0.2


def _dip_limit(depth):
    # 0.5 m/s with one narrow dip to `depth` at s = 0.25 m.
    def v_lim(s):
        s = np.asarray(s, dtype=float)
        return 0.5 - (0.5 - depth) * np.exp(-((s - 0.25) / 0.02) ** 2)
    return v_lim


@pytest.mark.parametrize("vs,ve", [(0.2, 0.2), (0.2, 0.3), (0.0, 0.2), (0.3, 0.2)])
def test_a_dip_below_both_boundary_speeds_fails_at_once_as_the_full_search_would(vs, ve):
    from toas_planner.planner.toas import SegmentChoice, woa_segment_planner
    boundaries = np.array([0.0, 0.5])
    tally = SegmentChoice()
    planner = woa_segment_planner(10.0, tally=tally)(_dip_limit(0.1), boundaries)
    result = planner(0, 0.5, vs, ve, 1.0, 1.0)
    # The full search (WOA seeds, WOA, then the fallback) on the same
    # segment, without the shortcut, comes to the same verdict.
    full = plan_asymmetric(0.5, vs, ve, SegmentLimits(0.5, 1.0, 1.0, 10.0, _dip_limit(0.1)))
    if min(vs, ve) > 0.1:
        assert not result.ok and "dips to" in result.message and tally.woa_failed == 1
        assert not full.ok
    else:
        # From rest the profile may pass below the dip: no shortcut, searched as usual.
        assert "dips to" not in result.message
        if result.ok:
            x, v, _, _ = result.profile.evaluate(np.linspace(0, result.profile.duration, 20001))
            assert np.all(v <= _dip_limit(0.1)(x) * (1 + 1e-9))


def test_a_dip_above_the_boundary_speeds_is_searched_as_usual():
    from toas_planner.planner.toas import woa_segment_planner
    planner = woa_segment_planner(10.0)(_dip_limit(0.25), np.array([0.0, 0.5]))
    result = planner(0, 0.5, 0.2, 0.2, 1.0, 1.0)
    assert result.ok
    x, v, _, _ = result.profile.evaluate(np.linspace(0, result.profile.duration, 20001))
    assert np.all(v <= _dip_limit(0.25)(x) * (1 + 1e-9))


@pytest.mark.parametrize("seed", range(3))
def test_compiled_table_equals_the_numpy_construction_bit_for_bit(seed):
    from toas_planner.planner.joint_constraint import HAVE_NUMBA, _numpy_table

    assert HAVE_NUMBA, "numba is a pinned dependency"
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 10))
    q1 = rng.normal(size=(int(rng.integers(2, 3000)), n)) * 10.0 ** rng.uniform(-3, 3)
    q2 = rng.normal(size=q1.shape) * 10.0 ** rng.uniform(-3, 3)
    q1[rng.integers(0, q1.shape[0], 3)] = 0.0  # ties and zeros in the max
    qd, qdd = rng.uniform(0.1, 5.0, n), rng.uniform(0.1, 5.0, n)
    from toas_planner.scurve import compiled

    got = np.empty((q1.shape[0] - 1, 2 * (2 * n + 1)))
    compiled.rate_table_loop(q1, q2, qd, qdd, got)
    assert np.array_equal(got, _numpy_table(q1, q2, qd, qdd))
    q1[1, 0] = np.nan  # NaN propagates through the max as numpy's does
    compiled.rate_table_loop(q1, q2, qd, qdd, got)
    assert np.array_equal(got, _numpy_table(q1, q2, qd, qdd), equal_nan=True)
