"""Array-level pieces of the planner against independent references."""

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.optimize import minimize

from toas_planner import tolerances
from toas_planner.planner import (bla, boundary_scan, sampling, segmentation, velocity_limit,
                                  verify)


# --------------------------------------------------------------- Eq. (37)
def _scipy_gamma(dq, d2q, qd_lim, qdd_lim):
    """Eq. (37) solved numerically by a general optimiser (SLSQP), not the closed form.

    The paper solves it by an interior-point method; SLSQP reaches the same
    optimum (to ~1e-11 here) in a twentieth of trust-constr's time.
    """
    cons = [{"type": "ineq", "fun": lambda g, i=i: qd_lim[i] - abs(dq[i]) * g[0]}
            for i in range(dq.size)]
    cons += [{"type": "ineq", "fun": lambda g, i=i: qdd_lim[i] - abs(d2q[i]) * g[0] ** 2}
             for i in range(dq.size)]
    res = minimize(lambda g: -g[0], x0=[1e-3], method="SLSQP",
                   constraints=cons, bounds=[(1e-9, None)],
                   options={"ftol": 1e-15, "maxiter": 1000})
    return res.x[0]


def test_closed_form_gamma_matches_scipy_on_random_instances():
    rng = np.random.default_rng(20261212)
    for _ in range(12):
        n = 9
        dq = rng.normal(scale=rng.uniform(1e-4, 1e-2), size=n)
        d2q = rng.normal(scale=rng.uniform(1e-6, 1e-4), size=n)
        qd_lim = rng.uniform(0.1, 1.0, n)
        qdd_lim = rng.uniform(0.5, 5.0, n)
        gamma, _, _, joint = velocity_limit.scaling_rate(dq[None], d2q[None], qd_lim, qdd_lim)
        ref = _scipy_gamma(dq, d2q, qd_lim, qdd_lim)
        assert gamma[0] == pytest.approx(ref, rel=1e-5)
        # and the closed form is active: the limiting joint sits on its bound
        j = joint[0]
        active = max(abs(dq[j]) * gamma[0] / qd_lim[j], abs(d2q[j]) * gamma[0] ** 2 / qdd_lim[j])
        assert active == pytest.approx(1.0, rel=1e-12)


def test_scaling_rate_zero_motion_is_unbounded():
    gamma, gv, ga, _ = velocity_limit.scaling_rate(np.zeros((1, 3)), np.zeros((1, 3)),
                                                   np.ones(3), np.ones(3))
    assert np.isinf(gamma[0]) and np.isinf(gv[0]) and np.isinf(ga[0])


def test_scaling_rate_rejects_bad_limits():
    with pytest.raises(ValueError, match=r"qdd_lim\[1\]"):
        velocity_limit.scaling_rate(np.ones((1, 2)), np.ones((1, 2)), [1, 1], [1, -2])


def _analytic_joint_path(s):
    c = np.linspace(0.5, 3.0, 9)
    q = np.sin(np.outer(s, c)) / c
    qp = np.cos(np.outer(s, c))
    qpp = -np.sin(np.outer(s, c)) * c
    return q, qp, qpp


def test_trial_vlc_at_constant_speed_approaches_geometric_vlc():
    # Constant trial speed: dq ~ q' v Ts, d2q ~ q'' v^2 Ts^2, so the two VLCs
    # must agree up to O(Ts) -- an independent check of Eq. (34)-(38).
    ts, v = 0.005, 0.2
    t = np.arange(0, 5.0, ts)
    s = v * t
    q, qp, qpp = _analytic_joint_path(s)
    qd_lim, qdd_lim = np.full(9, 0.8), np.full(9, 2.0)
    trial = velocity_limit.trial_vlc(s, np.full_like(s, v), q, ts, qd_lim, qdd_lim)
    geo = velocity_limit.geometric_vlc(s, qp, qpp, qd_lim, qdd_lim)
    inner = slice(2, -2)
    rel = np.abs(trial.v_lim[inner] - geo.v_lim[inner]) / geo.v_lim[inner]
    assert np.max(rel) < 0.02
    assert trial.kind == "trial" and geo.kind == "geometric"


def test_trial_vlc_merges_rest_samples_and_stays_finite():
    ts = 0.005
    s = np.array([0.0, 0.0, 0.001, 0.003, 0.006, 0.006])
    q, _, _ = _analytic_joint_path(s)
    v = np.array([0.0, 0.0, 0.3, 0.5, 0.0, 0.0])
    vlc = velocity_limit.trial_vlc(s, v, q, ts, np.ones(9), np.ones(9))
    assert np.all(np.diff(vlc.s) > 0) and np.all(np.isfinite(vlc.v_lim))


@given(st.integers(0, 10_000), st.floats(0.0, 2.0))
@settings(derandomize=True, max_examples=40, deadline=None)
def test_geometric_vlc_is_exactly_the_worst_case_bound(seed, sdd_bound):
    rng = np.random.default_rng(seed)
    qp = rng.normal(size=(5, 9))
    qpp = rng.normal(scale=3.0, size=(5, 9))
    qd_lim, qdd_lim = rng.uniform(0.5, 1.0, 9), rng.uniform(2.0, 5.0, 9)
    vlc = velocity_limit.geometric_vlc(np.arange(5.0), qp, qpp, qd_lim, qdd_lim, sdd_bound)
    v = vlc.v_lim[:, None]
    # Worst-case joint acceleration over |sdd| <= sdd_bound, and velocity.
    acc = (np.abs(qp) * sdd_bound + np.abs(qpp) * v ** 2) / qdd_lim
    vel = np.abs(qp) * v / qd_lim
    worst = np.maximum(acc, vel).max(axis=1)
    feasible_somewhere = vlc.v_lim > 0
    assert np.all(worst[feasible_somewhere] <= 1 + 1e-12)
    assert np.allclose(worst[feasible_somewhere], 1.0, rtol=1e-12)
    # zero limit only where sdd_bound alone saturates a joint
    sat = (np.abs(qp) * sdd_bound >= qdd_lim).any(axis=1)
    assert np.array_equal(~feasible_somewhere, sat)


# ------------------------------------------------------------ segmentation
def _dipped_vlc(noise, seed=1):
    s = np.linspace(0.0, 1.4, 2801)
    v = np.full_like(s, 0.6)
    for centre, depth in ((0.2, 0.15), (0.55, 0.1), (1.0, 0.2)):
        v -= (0.6 - depth) * np.exp(-0.5 * ((s - centre) / 0.02) ** 2)
    rng = np.random.default_rng(seed)
    v *= 1.0 + noise * rng.uniform(-1, 1, s.size)
    return s, v


@pytest.mark.parametrize("noise", [0.0, 0.02, 0.04])
def test_segmentation_finds_true_minima_despite_ripples(noise):
    s, v = _dipped_vlc(noise)
    seg = segmentation.segment(s, v)
    assert seg.count == 4
    assert np.allclose(seg.boundaries_s[1:-1], [0.2, 0.55, 1.0], atol=0.005)
    # the reported critical speed never exceeds the raw VLC nearby
    for sc, vc in zip(seg.boundaries_s[1:-1], seg.critical_v):
        near = np.abs(s - sc) <= 0.003
        assert vc <= v[near].min() + 1e-15


def test_naive_minima_would_have_split_at_every_ripple():
    s, v = _dipped_vlc(0.02)
    naive = np.sum((v[1:-1] < v[:-2]) & (v[1:-1] < v[2:]))
    assert naive > 100  # the robust segmentation above kept 3


def test_segmentation_options_validate():
    with pytest.raises(ValueError, match="grid_m"):
        segmentation.SegmentationOptions(grid_m=0.0)


# ---------------------------------------------------------------- verifier
def _limits(n=3):
    return SimpleNamespace(names=tuple(f"j{i}" for i in range(n)),
                           position_lower=np.full(n, -1.0), position_upper=np.full(n, 1.0),
                           velocity=np.full(n, 0.5), acceleration=np.full(n, 2.0))


def _naive_verify(q, ts, lim, tol):
    hits = []
    n, m = q.shape
    for k in range(n):
        for j in range(m):
            if q[k, j] > lim.position_upper[j] + tol * 1 or q[k, j] < lim.position_lower[j] - tol:
                hits.append((k, 0, j))
            if k >= 1 and abs(q[k, j] - q[k - 1, j]) / ts > lim.velocity[j] * (1 + tol):
                hits.append((k, 1, j))
            if 1 <= k < n - 1 and abs(q[k + 1, j] - 2 * q[k, j] + q[k - 1, j]) / ts ** 2 > \
                    lim.acceleration[j] * (1 + tol):
                hits.append((k, 2, j))
    return sorted(hits)


@given(st.integers(0, 10_000))
@settings(derandomize=True, max_examples=30, deadline=None)
def test_verifier_matches_naive_loops(seed):
    rng = np.random.default_rng(seed)
    ts = 0.005
    q = np.cumsum(rng.normal(scale=0.0024, size=(60, 3)), axis=0)
    q[rng.integers(0, 60), rng.integers(0, 3)] += rng.choice([0.0, 1.2])
    lim = _limits()
    rep = verify.verify_samples(q, ts, lim, s=np.linspace(0, 1, 60))
    hits = _naive_verify(q, ts, lim, tolerances.LIMIT_RELATIVE)
    assert rep.n_violations == len(hits)
    counts = [sum(1 for h in hits if h[1] == c) for c in range(3)]
    assert [rep.n_position_violations, rep.n_velocity_violations,
            rep.n_acceleration_violations] == counts
    if hits:
        k, c, j = hits[0]
        first = rep.first_violation
        assert (first.sample, verify.QUANTITIES.index(first.quantity), first.joint) == (k, c, j)
        assert first.time_s == pytest.approx(k * ts)
        assert first.s_m == pytest.approx(k / 59)
        assert "s = " in first.describe() and lim.names[j] in first.describe()
    else:
        assert rep.ok and rep.first_violation is None
    qd = np.abs(np.diff(q, axis=0)) / ts / 0.5
    assert rep.max_velocity_ratio == pytest.approx(qd.max())


def test_verifier_tolerance_is_relative():
    ts = 0.005
    lim = _limits(1)
    step = 0.5 * ts
    q_ok = (np.arange(10) * step * (1 + 0.5 * tolerances.LIMIT_RELATIVE))[:, None]
    q_bad = (np.arange(10) * step * (1 + 2 * tolerances.LIMIT_RELATIVE))[:, None]
    assert verify.verify_samples(q_ok, ts, lim).ok
    bad = verify.verify_samples(q_bad, ts, lim)
    assert bad.n_velocity_violations == 9 and bad.first_violation.sample == 1


def test_verifier_checks_analytic_values_against_a_naive_loop():
    # A smooth q whose finite differences are well inside the limits, with
    # analytic values that poke above them at a few random samples: only the
    # analytic check can see those (as on the butterfly, where the chain-rule
    # qdd reached 1.0027 x the limit and the 5 ms differences 0.99997 x).
    rng = np.random.default_rng(11)
    ts, n = 0.005, 80
    lim = _limits()
    t = np.arange(n) * ts
    q = 0.1 * np.sin(np.outer(t, [1.0, 2.0, 3.0]))
    qd = 0.1 * np.cos(np.outer(t, [1.0, 2.0, 3.0])) * [1.0, 2.0, 3.0]
    qdd = -q * np.array([1.0, 4.0, 9.0])
    assert verify.verify_samples(q, ts, lim, qd=qd, qdd=qdd).ok
    qd, qdd = qd.copy(), qdd.copy()
    cells = rng.integers(0, [n, 3], size=(6, 2))
    spikes = {("velocity" if i < 3 else "acceleration", int(k), int(j))
              for i, (k, j) in enumerate(cells)}
    for quantity, k, j in spikes:
        array, limit = (qd, lim.velocity[j]) if quantity == "velocity" else \
            (qdd, lim.acceleration[j])
        array[k, j] = -limit * (1.0 + 3.0 * tolerances.LIMIT_RELATIVE)
    # Values just inside the tolerance do not count.
    qd[0, 0] = lim.velocity[0] * (1.0 + 0.5 * tolerances.LIMIT_RELATIVE)
    rep = verify.verify_samples(q, ts, lim, s=np.linspace(0, 1, n), qd=qd, qdd=qdd)
    fd_only = verify.verify_samples(q, ts, lim)
    assert fd_only.ok and rep.n_velocity_violations == rep.n_acceleration_violations == 0
    naive = sorted((k, 0 if quantity == "velocity" else 1, j) for quantity, k, j in spikes)
    assert rep.n_analytic_velocity_violations == sum(1 for h in naive if h[1] == 0)
    assert rep.n_analytic_acceleration_violations == sum(1 for h in naive if h[1] == 1)
    assert rep.n_violations == len(naive) and not rep.ok
    first = rep.first_violation
    assert first.source == verify.ANALYTIC and first.sample == naive[0][0]
    assert first.joint == naive[0][2] and "analytic" in first.describe()
    assert rep.max_analytic_velocity_ratio == pytest.approx(np.max(np.abs(qd) / lim.velocity))
    assert rep.max_analytic_acceleration_ratio == pytest.approx(
        np.max(np.abs(qdd) / lim.acceleration))
    assert rep.worst_violation.ratio == pytest.approx(1.0 + 3.0 * tolerances.LIMIT_RELATIVE)


def test_verifier_rejects_bad_analytic_arrays():
    q = np.zeros((5, 3))
    with pytest.raises(ValueError, match="qd/qdd"):
        verify.verify_samples(q, 0.005, _limits(), qd=q)
    with pytest.raises(ValueError, match="qdd must have shape"):
        verify.verify_samples(q, 0.005, _limits(), qd=q, qdd=np.zeros((4, 3)))
    bad = q.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="qd must be finite"):
        verify.verify_samples(q, 0.005, _limits(), qd=bad, qdd=q)


class _NarrowPeakConstraint:
    """ratio = (v / 0.01)^2 (0.2 + 0.8 exp(-((s - c) / w)^2)): a q''-like peak 40 um wide."""

    spacing = 8e-6  # the planner samples a quarter of it: 2 um

    def __init__(self, centre, width=4e-5):
        self.centre, self.width = centre, width

    def __call__(self, s, v, a):
        s = np.asarray(s, dtype=float)
        peak = np.exp(-((s - self.centre) / self.width) ** 2)
        return (np.asarray(v) / 0.01) ** 2 * (0.2 + 0.8 * peak)


def test_bla_fallback_sees_a_constraint_peak_narrower_than_its_time_samples():
    # A slow 6 cm segment (as the butterfly's segment 10): 400 samples in
    # time lie ~150 um apart, far wider than the 40 um peak; the segment
    # planner must still keep the whole profile within the constraint.
    rng = np.random.default_rng(3)
    for centre in rng.uniform(0.01, 0.05, 4):
        constraint = _NarrowPeakConstraint(centre)
        planner = bla.bla_segment_planner(0.05, 0.1, constraint=constraint)(
            lambda s: np.full_like(np.asarray(s, dtype=float), 1.0), np.array([0.0, 0.06]))
        result = planner(0, 0.06, 0.005, 0.005, 0.05, 0.05)
        assert result.ok, result.message
        t = np.linspace(0.0, result.profile.duration, 200_001)
        x, v, a, _ = result.profile.evaluate(t)
        assert abs(x[-1] - 0.06) < 1e-9
        # Independent of the planner's sampling: 0.3 um apart.
        assert np.max(constraint(x, v, a)) <= 1.0
        # And not trivially slow: the cruise is the constraint's at the peak
        # (ratio 1 - margin there) within the bisection's resolution.
        assert np.max(constraint(x, v, a)) > 0.98


# ---------------------------------------------------------------- sampling
class _ConstAccel:
    """x = v0 t + a t^2 / 2 on [0, T]: an independent segment profile."""

    def __init__(self, v0, a, duration):
        self.v0, self.a, self.duration = v0, a, duration

    def evaluate(self, t):
        t = np.clip(t, 0.0, self.duration)
        x = self.v0 * t + 0.5 * self.a * t ** 2
        return x, self.v0 + self.a * t, np.full_like(t, self.a), np.zeros_like(t)


def test_sampling_concatenates_segments_in_time_and_space():
    profs = [_ConstAccel(0.0, 1.0, 0.1013), _ConstAccel(0.1013, 0.0, 0.2), _ConstAccel(
        0.1013, -1.0, 0.1013)]
    lengths = [0.5 * 0.1013 ** 2, 0.1013 * 0.2, 0.5 * 0.1013 ** 2]
    starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    motion = sampling.sample_segments(profs, starts, sum(lengths), 0.005)
    total = 0.1013 * 2 + 0.2
    assert motion.continuous_duration == pytest.approx(total)
    assert motion.duration == pytest.approx(np.ceil(total / 0.005) * 0.005)
    assert motion.duration >= total and motion.duration - total < 0.005
    assert np.allclose(np.diff(motion.t), 0.005)
    # independent evaluation of the piecewise motion at the sample times
    for t, s, sd, seg in zip(motion.t, motion.s, motion.sd, motion.segment):
        tt = min(t, total)
        if tt <= 0.1013:
            ref = 0.5 * tt ** 2
        elif tt <= 0.3013:
            ref = lengths[0] + 0.1013 * (tt - 0.1013)
        else:
            u = tt - 0.3013
            ref = lengths[0] + lengths[1] + 0.1013 * u - 0.5 * u ** 2
        assert s == pytest.approx(ref, abs=1e-15)
    assert motion.s[-1] == pytest.approx(sum(lengths))
    assert motion.sd[-1] == pytest.approx(0.0, abs=1e-15)
    assert list(np.unique(motion.segment)) == [0, 1, 2]


# ------------------------------------------------------------ look-ahead scans
def _simulate_speed_change(v0, v1, a, j, dt=1e-6):
    """Integrate the jerk-limited change numerically (second source of truth)."""
    dv = abs(v1 - v0)
    if dv <= a * a / j:
        tj, ta = np.sqrt(dv / j), 0.0
    else:
        tj, ta = a / j, dv / a - a / j
    sign = 1.0 if v1 >= v0 else -1.0
    phases = [(sign * j, tj), (0.0, ta), (-sign * j, tj)]
    x, v, acc = 0.0, v0, 0.0
    for jerk, dur in phases:
        n = max(int(round(dur / dt)), 1) if dur > 0 else 0
        h = dur / n if n else 0.0
        for _ in range(n):  # exact cubic step
            x += v * h + acc * h * h / 2 + jerk * h ** 3 / 6
            v += acc * h + jerk * h * h / 2
            acc += jerk * h
    return x, v


@pytest.mark.parametrize("v0,v1,a,j", [(0.0, 0.2, 4.0, 80.0), (0.05, 0.3, 0.5, 5.0),
                                       (0.3, 0.1, 1.0, 10.0), (0.0, 0.015, 0.05, 0.5)])
def test_speed_change_distance_matches_integration(v0, v1, a, j):
    x, v = _simulate_speed_change(v0, v1, a, j, dt=1e-5)
    assert v == pytest.approx(v1, abs=1e-9)
    assert boundary_scan.speed_change_distance(v0, v1, a, j) == pytest.approx(x, rel=1e-7)


@given(st.floats(0.0, 0.5), st.floats(1e-4, 0.5), st.floats(0.1, 5.0), st.floats(1.0, 100.0))
@settings(derandomize=True, max_examples=60, deadline=None)
def test_max_reachable_speed_inverts_distance(v0, d, a, j):
    v1 = boundary_scan.max_reachable_speed(v0, d, a, j)
    assert v1 >= v0
    assert boundary_scan.speed_change_distance(v0, v1, a, j) <= d * (1 + 1e-9)
    assert boundary_scan.speed_change_distance(v0, v1 * (1 + 1e-6) + 1e-12, a, j) > d


@given(st.integers(0, 10_000))
@settings(derandomize=True, max_examples=40, deadline=None)
def test_boundary_scan_is_consistent_and_never_raises_speeds(seed):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 8))
    lengths = rng.uniform(0.005, 0.3, m)
    req = rng.uniform(0.0, 0.5, m + 1)
    req[0] = req[-1] = 0.0
    a, j = rng.uniform(0.2, 3.0), rng.uniform(2.0, 50.0)
    out = boundary_scan.scan_boundary_speeds(req, lengths, a, a, j)
    v = out.v
    assert np.all(v <= req + 1e-15)
    assert not out.start_lowered and not out.end_lowered
    for i in range(m):
        assert boundary_scan.speed_change_distance(v[i], v[i + 1], a, j) <= lengths[i] * (1 + 1e-9)
