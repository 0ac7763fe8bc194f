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
    """Bisect a limit scale between ``lo`` (violations) and ``hi`` (none): the last of each."""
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
    limit = 1.0 + _speed_tol(base)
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


def _speed_tol(problem):
    speed, _ = _tabulated(problem)
    return speed[4]


def _tabulated(problem):
    from toas_planner.scurve import candidates

    return candidates.tabulated_limits(problem)


def test_a_block_the_bound_passes_has_no_violation():
    rng = np.random.default_rng(9)
    passed = failed = tight_passed = 0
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
                # The bound held at a lower rate limit than the speed's (the
                # sloped plateaus' dense check): a block it passes has no
                # sample over that rate limit.
                tight = 0.97 * limit
                clear, _ = compiled._dense_block_clear(ta, tb, J, tau, xb, vb, ab, 0, has_v_lim,
                                                       v_off, xp, fp, limit, has_rate, r_off,
                                                       s_lo, h, count, n, groups, tight)
                if clear:
                    tight_passed += 1
                    for t in np.linspace(ta, tb, 400):
                        x, v, a = compiled._profile_state(t, J, tau, xb, vb, ab)
                        assert not compiled._rate_over(r_off + x, v, a, s_lo, h, count, table,
                                                       n, tight), (row, ta, tb, t)
                clear, _ = compiled._dense_block_clear(ta, tb, J, tau, xb, vb, ab, 0, has_v_lim,
                                                       v_off, xp, fp, limit, has_rate, r_off,
                                                       s_lo, h, count, n, groups, limit)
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
    assert 0 < tight_passed < passed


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


def _ro(a):
    a = np.ascontiguousarray(a, dtype=float).copy()
    a.setflags(write=False)
    return a


def _raw_scan(case, block, hint, first_only, table, n):
    """``dense_scan_blocks_loop`` on a raw candidate: (count, violating times' bytes)."""
    (T2, A, D, v0, total, vdt, vdx, pp, ms, xp, fp, tol, v_off, has_v, has_r, r_off, s_lo, h,
     count) = case
    bad = np.full(int(ms) + 7 * pp, np.nan)
    groups = compiled._table_groups(table, n) if block > 1 and has_r else \
        compiled._NO_CELL_GROUPS
    found = compiled.dense_scan_blocks_loop(
        T2, A, D, 0, v0, total, vdt, vdx, pp, ms, hint, first_only, bad, has_v, v_off, xp, fp,
        tol, has_r, r_off, s_lo, h, count, table, n, block, groups)
    return found, (bad[:found].tobytes() if found > 0 else b"")


def _raw_case(rng):
    """A random candidate (any durations, a deceleration of either sign: the acceleration
    can change sign inside a phase, so the speed peaks inside a run), speed limit and rate
    table (from the review of ef2f09a, whose fuzz found a missing vertex term that the
    fitted candidates above never reach)."""
    T = rng.uniform(0.01, 0.5, 7) * rng.choice([0.2, 1.0, 3.0])
    T[rng.uniform(size=7) < 0.2] = 0.0
    v0 = float(rng.choice([0.0, 1e-3, 0.05, 0.3, 1.0]))
    A = float(rng.uniform(0.2, 3.0))
    D = float(rng.uniform(0.2, 3.0)) * float(rng.choice([1, 1, -1]))
    T2 = _ro(T[None, :])
    total = float(np.sum(T2[0]))
    vdt = total / int(rng.integers(50, 3000)) if total > 0 else 1e-3
    vdx = float(rng.uniform(0.5, 50.0)) * vdt
    pp = int(rng.choice([1, 2, 3, 7, 16, 17, 63, 64, 65, 100]))
    ms = float(rng.choice([400000.0, float(rng.integers(3, 2000))]))
    xp = np.unique(np.sort(rng.uniform(-1.0, 10.0, int(rng.choice([2, 3, 50, 2000])))))
    if xp.size < 2:
        xp = np.array([0.0, 1.0])
    fp = rng.uniform(0.2, 2.0, xp.size) if rng.uniform() < 0.5 else \
        1.0 + 0.5 * np.sin(rng.uniform(1, 40) * xp)
    v_off = float(rng.choice([0.0, rng.uniform(-0.5, 0.5)]))
    tol = float(rng.choice([0.0, 1e-9, 1e-6, 1e-3]))
    n = int(rng.integers(1, 4))
    cnt = int(rng.choice([2, 3, 17, 33, 400, 5000]))
    s_lo = float(rng.uniform(-0.5, 0.5))
    h = float(rng.uniform(0.5, 12.0)) / (cnt - 1)
    mm = 2 * n + 1
    nodes = rng.normal(size=(cnt, mm))
    if rng.uniform() < 0.5:
        xs = s_lo + h * np.arange(cnt)[:, None]
        nodes = np.sin(xs * rng.uniform(1, 30, (1, mm)) + rng.uniform(0, 6, (1, mm))) * \
            rng.uniform(0.1, 2, (1, mm))
    nodes[:, 2 * n] = np.abs(nodes[:, 2 * n])
    table = np.empty((cnt - 1, 2 * mm))
    table[:, :mm] = nodes[:-1]
    table[:, mm:] = nodes[1:] - nodes[:-1]
    case = [T2, _ro([A]), _ro([D]), v0, total, vdt, vdx, pp, ms, _ro(xp), _ro(fp), tol, v_off,
            bool(rng.uniform() < 0.8), bool(rng.uniform() < 0.8), float(rng.uniform(-0.5, 0.5)),
            s_lo, h, cnt]
    return case, _ro(table), n


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_raw_candidates_whose_speed_peaks_inside_a_phase_scan_the_same(seed):
    # Speed limits scaled to bind at one sample (bisected on the reference's count),
    # scanned whole and first-only from several hints, blocks against samples.
    rng = np.random.default_rng(seed)
    bound_cases = 0
    for _ in range(60):
        case, table, n = _raw_case(rng)
        hints = [0.0, 1.0, float(rng.uniform()), 1.5, -0.2]
        variants = [case]
        if case[13] and _raw_scan(case, 0, 0.0, False, table, n)[0] >= 0:
            fp0 = np.array(case[10])

            def scaled(scale):
                other = list(case)
                other[10] = _ro(fp0 * scale)
                return other

            def breaks(scale):
                return _raw_scan(scaled(scale), 0, 0.0, False, table, n)[0] > 0

            lo, hi = 1e-6, 1e6
            if breaks(lo) and not breaks(hi):
                for _ in range(60):
                    mid = np.sqrt(lo * hi) if hi / lo > 1.001 else 0.5 * (lo + hi)
                    if mid in (lo, hi):
                        break
                    lo, hi = (mid, hi) if breaks(mid) else (lo, mid)
                variants += [scaled(lo), scaled(hi)]
                bound_cases += 1
        for variant in variants:
            want = _raw_scan(variant, 0, 0.0, False, table, n)
            assert _raw_scan(variant, compiled.DENSE_BLOCK, 0.0, False, table, n) == want
            for hint in hints:
                assert _raw_scan(variant, compiled.DENSE_BLOCK, hint, True, table, n) == \
                    _raw_scan(variant, 0, hint, True, table, n)
    assert bound_cases >= 5


def test_group_bounds_of_a_view_follow_its_base():
    # A read-only view of a writable table can change under it: its bounds are
    # not kept (an owned read-only table's are, as the planner's).
    rng = np.random.default_rng(4)
    n = 2
    base = rng.normal(size=(40, 2 * (2 * n + 1)))
    view = base.view()
    view.setflags(write=False)
    first = compiled._table_groups(view, n).copy()
    base *= 1e4
    again = compiled._table_groups(view, n)
    fresh = np.empty_like(again)
    compiled.table_groups_loop(np.array(base), n, fresh)
    assert again.tobytes() == fresh.tobytes() and again.tobytes() != first.tobytes()
    owned = np.array(base)
    owned.setflags(write=False)
    assert compiled._table_groups(owned, n) is compiled._table_groups(owned, n)
