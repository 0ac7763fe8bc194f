"""The dense check's blocks (``compiled.dense_scan_loop``) against its sample-by-sample scan.

A block of samples passes unformed only where a bound shows none of them
violates the speed limit or the rate table; the violating times, their
count and their order must be those of the scan that forms every sample
(``compiled.DENSE_BLOCK = 0``), bit for bit.
"""

import numpy as np
import pytest

from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.scurve import SegmentLimits, asymmetric, compiled, tables
from toas_planner.scurve.candidates import SegmentProblem, fit_candidates
from toas_planner.scurve.options import AsymmetricOptions
from toas_planner.scurve.profile_type import ProfileType

from sine_joint_path import sine_joint_path

pytestmark = pytest.mark.skipif(not tables.HAVE_NUMBA, reason="numba is not installed")

QD = np.array([1.0, 2.0, 0.5])
QDD = np.array([2.0, 1.0, 4.0])
S0 = 0.1  # m, where the segment starts on the path
OPTIONS = AsymmetricOptions()
JOINT_PATH = sine_joint_path(0.8, 801)


def _speed_nodes(scale):
    s = np.linspace(0.0, JOINT_PATH.length, 1601)
    return s, scale * (0.3 + 0.2 * np.sin(9.0 * s))


def _problem(v_start, v_end, nodes=None, v_scale=1.0, rate_scale=1.0, kind=ProfileType.TYPE_1):
    s, v = _speed_nodes(v_scale) if nodes is None else nodes
    v_lim = tables.InterpolatedSpeedLimit(s, v)
    assert v_lim.strictly_increasing
    con = JointRateConstraint(JOINT_PATH, QD * rate_scale, QDD * rate_scale)
    assert con.compiled
    lim = SegmentLimits(0.6, 2.0, 2.0, 20.0, v_lim.shifted(S0), con.shifted(S0))
    return SegmentProblem(kind, 0.4, v_start, v_end, lim)


def _scan(problem, cands, row, first_only, hint, block):
    total = float(cands.durations[row].sum())
    old = compiled.DENSE_BLOCK
    compiled.DENSE_BLOCK = block
    try:
        return asymmetric._compiled_dense_violations(problem, cands, row, total, OPTIONS,
                                                     first_only, hint)
    finally:
        compiled.DENSE_BLOCK = old


def _same(problem, cands, row, hints):
    """Compare the scans of every kind; return the reference's violation count (or -1)."""
    want = _scan(problem, cands, row, False, 0.0, 0)
    got = _scan(problem, cands, row, False, 0.0, compiled.DENSE_BLOCK)
    assert (want is None) == (got is None)
    if want is None:
        return -1
    assert want.tobytes() == got.tobytes(), (row, want.size, got.size)
    for hint in hints:
        want1 = _scan(problem, cands, row, True, hint, 0)
        got1 = _scan(problem, cands, row, True, hint, compiled.DENSE_BLOCK)
        assert want1.tobytes() == got1.tobytes(), (row, hint, want1, got1)
        assert want1.size == min(want.size, 1)
    return want.size


def _candidates(problem, rng, count):
    T = rng.uniform(0.02, 0.6, (count, 7)) * rng.choice([0.3, 1.0, 2.0], (count, 1))
    T[rng.uniform(size=T.shape) < 0.15] = 0.0  # empty phases: knots that coincide
    cands = fit_candidates(problem, T)
    keep = [r for r in range(count)
            if np.all(np.isfinite(cands.durations[r])) and np.isfinite(cands.a_acc[r])
            and np.isfinite(cands.a_dec[r])]
    return cands, keep


def _all_times(problem, cands, row):
    """Every sample time of the dense check, in order (a speed limit every sample breaks)."""
    s, v = _speed_nodes(1.0)
    every = _problem(problem.v_start, problem.v_end, (s, np.full_like(v, -10.0)),
                     rate_scale=1e9)
    times = _scan(every, cands, row, False, 0.0, 0)
    assert times is not None
    return times


def _hints(rng, times, m_linspace):
    """Hints at random, at the ends, and starting the scan near block edges."""
    block = compiled.DENSE_BLOCK
    hints = [0.0, 1.0, 1.0 + 3.0 / (m_linspace - 1)]  # (past the linspace: its phase points)
    for q in (block - 1, block, block + 1, 5 * block - 1, block // 4 + 1, 3 * block // 4 - 1,
              m_linspace // 2):
        hints.append(q / (m_linspace - 1))
    hints.extend(rng.uniform(0.0, 1.0, 3))
    return hints


def _threshold(make, lo, hi, violating, steps=60):
    """Bisect a limit scale between ``lo`` (violations) and ``hi`` (none): the last scale of each."""
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if violating(make(mid)):
            lo = mid
        else:
            hi = mid
    return lo, hi


@pytest.mark.parametrize("seed,v_start,v_end", [(1, 0.05, 0.1), (2, 0.0, 0.0), (3, 0.3, 0.02),
                                                (4, 0.2, 0.25)])
def test_blocks_equal_the_sample_scan(seed, v_start, v_end):
    rng = np.random.default_rng(seed)
    base = _problem(v_start, v_end)
    cands, rows = _candidates(base, rng, 24)
    assert len(rows) >= 8
    counts = []
    for row in rows[:8]:
        times = _all_times(base, cands, row)
        m_linspace = times.size - 7 * OPTIONS.verify_per_phase
        hints = _hints(rng, times, m_linspace)
        # Loose and as found.
        for problem in (_problem(v_start, v_end, v_scale=3.0, rate_scale=3.0), base):
            counts.append(_same(problem, cands, row, hints))

        # Each limit scaled to where it binds at one sample (just broken, just kept).
        def speed(scale):
            return _problem(v_start, v_end, v_scale=scale, rate_scale=50.0)

        def rate(scale):
            return _problem(v_start, v_end, v_scale=50.0, rate_scale=scale)

        def breaks(problem):
            return _scan(problem, cands, row, False, 0.0, 0).size > 0

        for make in (speed, rate):
            if breaks(make(50.0)) or not breaks(make(1e-3)):
                continue
            for scale in _threshold(make, 1e-3, 50.0, breaks):
                counts.append(_same(make(scale), cands, row, hints[:4]))

        # Notches of the speed limit that one sample breaks, at and beside block edges.
        notched = _notched(base, cands, row, times, rng)
        if notched is not None:
            counts.append(_same(notched, cands, row, hints))
    counts = np.array(counts)
    assert np.any(counts == 0) and np.any(counts > 0)
    assert np.any(counts == 1), "limits binding at an isolated sample"


def _notched(base, cands, row, times, rng):
    """The base speed limit with narrow notches that samples at block edges just break."""
    T = cands.durations[row]
    J = np.empty(7)
    compiled._jerks(cands.durations, cands.a_acc, cands.a_dec, row, J)
    tau, xb, vb, ab = compiled.profile_knots(T, J, base.v_start)
    block = compiled.DENSE_BLOCK
    limit = 1.0 + base_tol(base)
    s, v = _speed_nodes(3.0)
    s_new, v_new = [s], [v]
    picked = []
    for q in (block - 1, block, 2 * block + 1, 7 * block, 9 * block + block // 4,
              11 * block + block // 4 - 1, times.size - 3, int(rng.integers(0, times.size))):
        if not 0 <= q < times.size:
            continue
        x, vq, _ = compiled._profile_state(times[q], J, tau, xb, vb, ab)
        y = S0 + x
        if vq < 0.05 or any(abs(y - other) < 1e-5 for other in picked):
            continue
        f = vq / limit
        while not vq > f * limit:
            f = np.nextafter(f, 0.0)  # the largest node value this sample breaks
        picked.append(y)
        s_new.append(np.array([y - 1e-7, y, y + 1e-7]))
        v_new.append(np.array([np.interp(y - 1e-7, s, v), f, np.interp(y + 1e-7, s, v)]))
    if not picked:
        return None
    s_all = np.concatenate(s_new)
    v_all = np.concatenate(v_new)
    order = np.argsort(s_all, kind="stable")
    s_all, v_all = s_all[order], v_all[order]
    keep = np.concatenate([[True], np.diff(s_all) > 0.0])
    return _problem(base.v_start, base.v_end, (s_all[keep], v_all[keep]), rate_scale=50.0)


def base_tol(problem):
    speed, _ = _tabulated(problem)
    return speed[4]


def _tabulated(problem):
    from toas_planner.scurve import candidates

    return candidates.tabulated_limits(problem)


def test_a_block_the_bound_passes_has_no_violation():
    rng = np.random.default_rng(9)
    passed = failed = 0
    for v_scale, rate_scale in ((1.0, 1.0), (0.7, 0.8), (2.0, 0.6), (3.0, 3.0)):
        problem = _problem(0.05, 0.1, v_scale=v_scale, rate_scale=rate_scale)
        speed, rate = _tabulated(problem)
        has_v_lim, v_off, xp, fp, tol = speed
        has_rate, r_off, s_lo, h, count, table, n = rate
        groups = compiled._table_groups(table, n)
        limit = 1.0 + tol
        cands, rows = _candidates(problem, rng, 12)
        for row in rows[:6]:
            T = cands.durations[row]
            J = np.empty(7)
            compiled._jerks(cands.durations, cands.a_acc, cands.a_dec, row, J)
            tau, xb, vb, ab = compiled.profile_knots(T, J, problem.v_start)
            for _ in range(60):
                ta, tb = np.sort(rng.uniform(-0.01, tau[7] + 0.01, 2))
                if rng.uniform() < 0.5:
                    tb = ta + rng.uniform(0.0, 0.02)
                clear, _ = compiled._dense_block_clear(ta, tb, J, tau, xb, vb, ab, 0, has_v_lim,
                                                       v_off, xp, fp, limit, has_rate, r_off,
                                                       s_lo, h, count, n, groups)
                if not clear:
                    failed += 1
                    continue
                passed += 1
                guess = 0
                for t in np.concatenate([np.linspace(ta, tb, 400), [ta, tb]]):
                    x, v, a = compiled._profile_state(t, J, tau, xb, vb, ab)
                    hit, guess = compiled._dense_hit(x, v, a, guess, has_v_lim, v_off, xp, fp,
                                                     limit, has_rate, r_off, s_lo, h, count,
                                                     table, n)
                    assert not hit, (row, ta, tb, t)
                    assert v * 1.0 <= np.interp(v_off + x, xp, fp) * limit
    assert passed > 50 and failed > 50


def test_table_groups_bound_their_cells():
    rng = np.random.default_rng(4)
    table = rng.normal(size=(37, 2 * (2 * 3 + 1)))
    table[5, 9] = np.inf  # an increment: its whole group is left unbounded (NaN)
    groups = np.empty((-(-37 // compiled._CELL_GROUP), 4 * 3 + 1))
    compiled.table_groups_loop(table, 3, groups)
    m = 7
    assert np.all(np.isnan(groups[5 // compiled._CELL_GROUP]))
    for g in range(groups.shape[0]):
        if g == 5 // compiled._CELL_GROUP:
            continue
        rows = table[g * compiled._CELL_GROUP:(g + 1) * compiled._CELL_GROUP]
        c = np.abs(np.concatenate([rows[:, 6], rows[:, 6] + rows[:, m + 6]]))
        assert groups[g, 12] == c.max()
        for j in range(3):
            p = np.concatenate([rows[:, j], rows[:, j] + rows[:, m + j]])
            q = np.concatenate([rows[:, 3 + j], rows[:, 3 + j] + rows[:, m + 3 + j]])
            assert np.array_equal(groups[g, 4 * j:4 * j + 4], [p.min(), p.max(), q.min(), q.max()])


def test_non_finite_states_return_the_same():
    problem = _problem(0.05, 0.1)
    cands, rows = _candidates(problem, np.random.default_rng(3), 6)
    for row in rows[:3]:
        cands.a_acc[row] = 1e308  # the jerks overflow to inf
        assert _scan(problem, cands, row, False, 0.0, 0) is None
        assert _scan(problem, cands, row, False, 0.0, compiled.DENSE_BLOCK) is None
        assert _scan(problem, cands, row, True, 0.5, compiled.DENSE_BLOCK) is None
