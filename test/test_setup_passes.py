"""Set-up passes of a TOAS plan formed at once: the same numbers as the loops they replace."""

from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.planner import repair
from toas_planner.planner.segmentation import bisectable


def _reference_requests(problem, v_lim):
    """_boundary_requests as one loop over the boundaries (its earlier form)."""
    s, b = problem.vlc.s, problem.boundaries_s
    req = np.empty(b.size)
    req[0], req[-1] = problem.v_start, problem.v_end
    ordered = bisectable(s)
    for i in range(1, b.size - 1):
        req[i] = problem.boundary_scale * min(
            float(np.interp(b[i], s, v_lim)),
            repair.window_min(s, v_lim, b[i], problem.boundary_window_m, ordered))
    return req if problem.boundary_caps is None else np.minimum(req, problem.boundary_caps)


def _grid(rng, n):
    s = np.union1d(np.linspace(0.0, 1.0, n), np.sort(rng.uniform(0.0, 1.0, n // 3)))
    v = 0.05 + 0.3 * np.abs(np.sin(7.0 * s + rng.uniform(0, 3))) + rng.uniform(0, 0.01, s.size)
    return s, v


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n", [40, 2000, 9000])
def test_window_mins_equal_window_min_per_point(seed, n):
    rng = np.random.default_rng(seed)
    s, v = _grid(rng, n)
    x = np.concatenate([rng.uniform(-0.01, 1.01, 50), s[rng.choice(s.size, 20)], [0.0, 1.0]])
    for w in (0.0, 1e-4, 3e-3, 0.2):
        got = repair.window_mins(s, v, x, w)
        ref = [repair.window_min(s, v, xi, w, bisectable(s)) for xi in x]
        assert np.array_equal(got, np.array(ref))
    # An unsorted grid and a NaN centre take the per-point function.
    shuffled = rng.permutation(s.size)
    got = repair.window_mins(s[shuffled], v[shuffled], x, 3e-3)
    assert np.array_equal(got, [repair.window_min(s[shuffled], v[shuffled], xi, 3e-3, False)
                                for xi in x])
    with_nan = np.append(x, np.nan)
    assert np.array_equal(repair.window_mins(s, v, with_nan, 3e-3)[:-1],
                          repair.window_mins(s, v, x, 3e-3))
    assert repair.window_mins(s, v, with_nan, 3e-3)[-1] == np.inf


def test_window_mins_of_wide_windows_loop_over_slices(monkeypatch):
    rng = np.random.default_rng(4)
    s, v = _grid(rng, 3000)
    x = rng.uniform(0.0, 1.0, 30)
    full = repair.window_mins(s, v, x, 0.05)
    monkeypatch.setattr(repair, "_WINDOW_GATHER", 10)
    assert np.array_equal(repair.window_mins(s, v, x, 0.05), full)


@pytest.mark.parametrize("seed", range(8))
def test_boundary_requests_equal_the_loop(seed):
    rng = np.random.default_rng(100 + seed)
    s, v = _grid(rng, int(rng.choice([300, 5000, 12000])))
    b = np.concatenate([[0.0], np.sort(rng.uniform(0.0, 1.0, int(rng.integers(0, 60)))),
                        [1.0]])
    caps = None if seed % 2 else np.where(rng.uniform(size=b.size) < 0.3, 0.1, np.inf)
    problem = SimpleNamespace(vlc=SimpleNamespace(s=s), boundaries_s=b, v_start=0.0,
                              v_end=0.01 * seed, boundary_window_m=3e-3,
                              boundary_scale=0.98, boundary_caps=caps)
    for v_lim in (v, np.minimum(v, rng.uniform(0.04, 0.4, v.size))):
        assert np.array_equal(repair._boundary_requests(problem, v_lim),
                              _reference_requests(problem, v_lim))


def _vlc_like(rng, n):
    s = np.cumsum(rng.uniform(1e-4, 1e-3, n))
    s -= s[0]
    v = 0.02 + np.abs(np.cumsum(rng.normal(0.0, 0.004, n))) + rng.uniform(0, 1e-3, n)
    v[rng.choice(n, n // 50)] *= rng.uniform(0.2, 0.9, n // 50)  # narrow dips
    return s, v


@pytest.mark.parametrize("seed", range(10))
def test_compiled_subdivide_equals_the_python_walk(seed):
    from toas_planner.planner import segmentation
    from toas_planner.scurve.tables import HAVE_NUMBA

    if not HAVE_NUMBA:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(200 + seed)
    s, v = _vlc_like(rng, [50, 3000, 15000][seed % 3])
    inner = np.sort(rng.choice(s[1:-1], int(rng.integers(0, 12)), replace=False))
    for bounds in (np.array([s[0], s[-1]]), np.concatenate([[s[0]], inner, [s[-1]]]),
                   np.concatenate([[s[0]], 0.5 * (inner + np.roll(inner, -1))[:-1], [s[-1]]])):
        for ratio, a_max, j_max in ((0.1, 1.0, 10.0), (0.03, 0.3, 2.0), (0.5, 5.0, 100.0)):
            got = segmentation.subdivide(s, v, bounds, ratio, a_max, j_max)
            ref = segmentation._subdivide_python(s, v, bounds, ratio, a_max, j_max)
            assert got.dtype == ref.dtype and np.array_equal(got, ref)
    # An unsorted grid (or a NaN boundary) takes the Python walk.
    swapped = s.copy()
    swapped[[3, 4]] = swapped[[4, 3]]
    assert np.array_equal(segmentation.subdivide(swapped, v, np.array([s[0], s[-1]]), 0.1, 1, 10),
                          segmentation._subdivide_python(swapped, v, np.array([s[0], s[-1]]),
                                                         0.1, 1, 10))


@pytest.mark.integration
def test_compiled_subdivide_on_the_suites_limits():
    from toas_planner.path.library import load_curve
    from toas_planner.path.suite import generate_suite
    from toas_planner.planner import segmentation
    from toas_planner.planner.api import PlanRequest, plan

    suite = {p.name: p for p in generate_suite(seed=20261214)}
    cases = [(load_curve("diamond"), "simulation")] + [
        (suite[n].curve, suite[n].limits) for n in ("random_08", "circle_02", "line_01")]
    for curve, limits in cases:
        result = plan(PlanRequest(curve=curve, limits=limits, method="tss"))
        s, v = result.diagnostics.vlc_s, result.diagnostics.vlc_v
        critical = segmentation.segment(s, v).boundaries_s
        for ratio in (0.1, 0.05):
            assert np.array_equal(segmentation.subdivide(s, v, critical, ratio, 1.0, 10.0),
                                  segmentation._subdivide_python(s, v, critical, ratio, 1.0,
                                                                 10.0))


@pytest.mark.integration
def test_schedule_plans_on_the_boundaries_that_boundaries_returns(monkeypatch):
    # schedule() segments the VLC once and splits from those critical points:
    # the schedules it plans must be on exactly what boundaries() returns.
    from toas_planner.path.suite import suite_path
    from toas_planner.planner.api import PlanRequest, plan
    from toas_planner.planner.toas import ToasPaperScheduler, ToasScheduler

    seen = []
    schedule_on = ToasScheduler.schedule_on

    def recording(self, problem, boundaries, caps, *args, **kwargs):
        seen.append((problem, np.array(boundaries), None if caps is None else np.array(caps)))
        return schedule_on(self, problem, boundaries, caps, *args, **kwargs)
    monkeypatch.setattr(ToasScheduler, "schedule_on", recording)
    case = suite_path("random_14")
    assert plan(PlanRequest(curve=case.curve, method="toas", limits=case.limits)).ok
    monkeypatch.undo()
    problem = seen[0][0]
    toas = ToasScheduler()
    critical, _ = ToasPaperScheduler.boundaries(toas, problem)
    b, caps = toas.boundaries(problem)
    assert b.size > critical.size
    assert np.array_equal(seen[0][1], b) and np.array_equal(seen[0][2], caps)  # the split one
    assert len(seen) == 2  # and the mix (random_14's paper segment is faster on a stretch)
    mixed, mixed_caps = seen[1][1], seen[1][2]
    keep = np.isin(b, mixed)
    assert np.isin(critical, mixed).all() and keep.sum() == mixed.size  # minima and split points
    assert np.array_equal(mixed_caps, caps[keep])


@pytest.fixture(scope="module")
def joint_path_and_limits():
    from toas_planner.kinematics.joint_limits import load_joint_limits
    from toas_planner.kinematics.joint_path import JointPath
    from toas_planner.kinematics.robot import RobotModel
    from toas_planner.path.arc_length import ArcLengthPath
    from toas_planner.path.library import load_curve

    robot = RobotModel.from_urdf()
    path = ArcLengthPath(load_curve("diamond"))
    result = JointPath.from_path(robot, path, spacing=1e-3)
    assert result.ok
    return result.joint_path, load_joint_limits("simulation", robot)


@pytest.mark.parametrize("seed", range(5))
def test_compiled_rows_fit_equals_the_joint_ratios(joint_path_and_limits, seed):
    jp, limits = joint_path_and_limits
    fit = repair.joint_rows_fit(jp, limits)
    if fit is None:
        pytest.skip("numba is not installed")
    ratio = repair.joint_ratio(jp, limits)
    rng = np.random.default_rng(300 + seed)
    rows, k = 15, 64
    s = rng.uniform(-0.01, jp.s_nodes[-1] + 0.01, (rows, k))  # clipped at both ends
    sd = rng.uniform(0.0, 0.3, (rows, k)) * rng.uniform(0.0, 1.0, (rows, 1))
    sdd = rng.normal(0.0, 1.0, (rows, k)) * rng.uniform(0.0, 1.0, (rows, 1))
    r = ratio(s.ravel(), sd.ravel(), sdd.ravel()).reshape(rows, k)
    for limit in (0.5, 0.98, float(np.median(r.max(axis=1))), float(r.max())):
        ref = np.all(r <= limit, axis=1)
        assert np.array_equal(fit(s, sd, sdd, limit), ref)
    # A NaN takes the numpy ratios: a NaN speed fails its row, a NaN arc
    # length is refused by the joint path.
    sd[3, 5] = np.nan
    r = ratio(s.ravel(), sd.ravel(), sdd.ravel()).reshape(rows, k)
    ref = np.all(r <= float(np.nanmax(r)), axis=1)
    assert not ref[3] and np.array_equal(fit(s, sd, sdd, float(np.nanmax(r))), ref)
    s[2, 0] = np.nan
    with pytest.raises(ValueError):
        fit(s, sd, sdd, 0.98)


def _approach_arguments(rng, jp, ratio):
    """A random end approach on ``jp``: ``approach_speed``'s arguments (end at s_end, m)."""
    s_end = float(rng.uniform(0.05, jp.s_nodes[-1]))
    return (s_end, float(rng.choice([0.0, rng.uniform(0.0, 0.05)])),
            float(rng.uniform(0.005, 0.05)), float(rng.uniform(0.3, 3.0)),
            float(rng.uniform(2.0, 60.0)), ratio, 0.98)


def test_approach_speed_with_the_compiled_rows_fit_is_the_same(joint_path_and_limits):
    from toas_planner.planner.boundary_scan import approach_speed

    jp, limits = joint_path_and_limits
    fit = repair.joint_rows_fit(jp, limits)
    if fit is None:
        pytest.skip("numba is not installed")
    ratio = repair.joint_ratio(jp, limits)
    rng = np.random.default_rng(8)
    raised = 0
    for _ in range(40):
        args = _approach_arguments(rng, jp, ratio)
        got = approach_speed(*args, rows_fit=fit)
        assert got == approach_speed(*args)
        raised += got > args[1]
    assert raised > 10


def _braking_blocks(rng, jp):
    """Random braking blocks on ``jp``: ``(v0, v1, a, j, s_end, limit)`` as _blocks_fit takes them.

    (R,) start speeds (m/s; some equal to the end speed, some 1e-9 of a speed
    change above it), the end speed, (R,) peak decelerations (m/s^2) and
    jerks (m/s^3), where the blocks end (m; up to 1 cm past the path's end)
    and the joint-ratio limit.
    """
    rows = int(rng.integers(1, 16))
    v1 = float(rng.choice([0.0, rng.uniform(0.0, 0.1)]))
    v0 = v1 + rng.uniform(0.0, 0.5, rows) * rng.choice([0.0, 1e-9, 1.0], rows,
                                                       p=[0.1, 0.1, 0.8])
    a = rng.uniform(0.05, 3.0, rows)
    j = rng.uniform(1.0, 60.0, rows)
    s_end = float(rng.uniform(0.0, jp.s_nodes[-1] + 0.01))
    limit = float(rng.choice([0.5, 0.98, 1.0, 2.0]))
    return v0, v1, a, j, s_end, limit


def test_compiled_braking_blocks_fit_as_the_rows_fit_of_their_numpy_samples(
        joint_path_and_limits):
    from toas_planner.planner.boundary_scan import _blocks_fit, braking_block

    jp, limits = joint_path_and_limits
    fit = repair.joint_rows_fit(jp, limits)
    blocks = repair.joint_blocks_fit(jp, limits)
    if fit is None or blocks is None:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(31)
    answers = set()
    for trial in range(200):
        v0, v1, a, j, s_end, limit = _braking_blocks(rng, jp)
        x, v, acc = braking_block(v0, v1, a, j)
        ref = fit(s_end - x[:, -1:] + x, v, acc, limit)
        got = _blocks_fit(blocks, v0, v1, a, j, s_end, limit)
        assert got is not None and got.dtype == bool and np.array_equal(got, ref)
        answers.update(ref.tolist())
    assert answers == {True, False}
    # A sample that is not finite: no answer (approach_speed then takes the numpy blocks).
    assert _blocks_fit(blocks, np.array([0.2, np.nan]), 0.0, np.ones(2), np.full(2, 10.0),
                       0.1, 0.98) is None
    assert _blocks_fit(blocks, np.array([0.2]), np.nan, np.ones(1), np.full(1, 10.0), 0.1,
                       0.98) is None
    # An infinite bound: finite blocks (its ramp's peak is the square root's), the same answer.
    v0, a, j = np.array([0.2, 0.3]), np.array([np.inf, 1.0]), np.array([10.0, 10.0])
    x, v, acc = braking_block(v0, 0.0, a, j)
    assert np.all(np.isfinite(x)) and np.array_equal(
        _blocks_fit(blocks, v0, 0.0, a, j, 0.1, 0.98), fit(0.1 - x[:, -1:] + x, v, acc, 0.98))


#: Braking blocks at the edges, ``(v0, v1, a, j, s_end)`` as _blocks_fit takes them: no
#: speed change (a block of length 0), a change of 1e-12 m/s (ramps of ~2e-7 s), an
#: infinite peak deceleration (the ramps' peak is the square root's), a long plateau
#: (a tiny deceleration and a large jerk), a fast start (ratios far over 1), and blocks
#: ending at the path's start (placed before it: the joint path clips them) and 1 cm
#: past its end. ``None`` for s_end: 0.6 of the path's length.
_EDGE_BLOCKS = (
    (np.array([0.0, 0.05, 0.2]), 0.0, np.array([1.0, 1.0, 1.0]), np.array([10.0, 10.0, 10.0]),
     None),
    (np.array([0.05, 0.05 + 1e-12, 0.05 + 1e-6]), 0.05, np.array([2.0, 2.0, 2.0]),
     np.array([30.0, 30.0, 30.0]), None),
    (np.array([0.2, 0.3, 1e-9]), 0.0, np.array([np.inf, np.inf, np.inf]),
     np.array([10.0, 60.0, 1.0]), None),
    (np.array([0.3, 0.1]), 0.0, np.array([1e-3, 0.01]), np.array([1e6, 1e4]), None),
    (np.array([2.0, 5.0]), 0.5, np.array([3.0, 0.5]), np.array([60.0, 2.0]), None),
    (np.array([0.2, 0.4]), 0.0, np.array([1.0, 2.0]), np.array([10.0, 20.0]), 0.0),
    (np.array([0.2, 0.4]), 0.1, np.array([1.0, 2.0]), np.array([10.0, 20.0]), "end"),
)


def _edge_and_random_blocks(jp, seed, trials):
    """The :data:`_EDGE_BLOCKS`, then ``trials`` of :func:`_braking_blocks` (without a limit)."""
    for v0, v1, a, j, s_end in _EDGE_BLOCKS:
        s_end = {None: 0.6 * jp.s_nodes[-1], "end": jp.s_nodes[-1] + 0.01}.get(s_end, s_end)
        yield v0, v1, a, j, float(s_end)
    rng = np.random.default_rng(seed)
    for _ in range(trials):
        yield _braking_blocks(rng, jp)[:5]


def _blocks_arguments(v0, v1, a, j, s_end):
    """The arguments _blocks_fit hands ``blocks_fit`` for these blocks (limit left out)."""
    from toas_planner.planner.boundary_scan import _blocks_fit

    seen = []
    _blocks_fit(lambda *args: seen.append(args[:-1]), v0, v1, a, j, s_end, 1.0)
    return seen[0]


def test_compiled_braking_loop_forms_the_samples_of_braking_block_bit_for_bit(
        joint_path_and_limits, monkeypatch):
    # The loop's own code (its Python function: numba compiles the same
    # operations without fastmath), its samples caught where it hands them to
    # rows_within_loop, against braking_block's placed as approach_speed places them.
    from toas_planner.planner import compiled_setup
    from toas_planner.planner.boundary_scan import braking_block

    jp, limits = joint_path_and_limits
    arrays = repair._compiled_joint_arrays(jp, limits)
    if arrays is None:
        pytest.skip("numba is not installed")
    caught = []
    rows_within = compiled_setup.rows_within_loop

    def catch(nodes, coefs1, coefs2, s_lo, s_hi, x, v, a, *rest):
        caught.append((x.copy(), v.copy(), a.copy()))
        return rows_within(nodes, coefs1, coefs2, s_lo, s_hi, x, v, a, *rest)

    monkeypatch.setattr(compiled_setup, "rows_within_loop", catch)
    loop = compiled_setup.braking_rows_within_loop.py_func
    for v0, v1, a, j, s_end in _edge_and_random_blocks(jp, 32, 60):
        s_end_arg, *args = _blocks_arguments(v0, v1, a, j, s_end)
        out = np.empty(v0.size, dtype=bool)
        caught.clear()
        assert loop(*args, s_end_arg, *arrays, 0.98, out)
        x, v, acc = braking_block(v0, v1, a, j)
        ((got_x, got_v, got_a),) = caught
        assert np.array_equal(got_x, s_end - x[:, -1:] + x)
        assert np.array_equal(got_v, v) and np.array_equal(got_a, acc)


def _least_passing_limit(passes):
    """Return the least float ``limit >= 0`` with ``passes(limit)``, by bisecting its bits.

    ``passes`` rises with ``limit`` and holds at inf; positive doubles order
    as their bit patterns do, so 63 halvings find it exactly.
    """
    if passes(0.0):
        return 0.0
    lo, hi = 0, int(np.float64(np.inf).view(np.int64))  # fails at lo, passes at hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if passes(float(np.int64(mid).view(np.float64))):
            hi = mid
        else:
            lo = mid
    return float(np.int64(hi).view(np.float64))


def test_compiled_braking_blocks_reach_the_largest_joint_ratio_of_numpys_samples(
        joint_path_and_limits):
    # The compiled loop's answers rise with the limit: the least limit a block
    # passes is the largest joint ratio of its samples as the loop forms them,
    # the same bits as joint_ratio's largest of braking_block's samples.
    from toas_planner.planner.boundary_scan import braking_block

    jp, limits = joint_path_and_limits
    blocks = repair.joint_blocks_fit(jp, limits)
    if blocks is None:
        pytest.skip("numba is not installed")
    ratio = repair.joint_ratio(jp, limits)
    largest = []
    for v0, v1, a, j, s_end in _edge_and_random_blocks(jp, 33, 30):
        s_end_arg, *args = _blocks_arguments(v0, v1, a, j, s_end)
        x, v, acc = braking_block(v0, v1, a, j)
        ref = ratio((s_end - x[:, -1:] + x).ravel(), v.ravel(), acc.ravel()).reshape(x.shape)
        for r in range(v0.size):
            # Block r alone: its (1,) and (1, K) rows of the per-block arguments
            # (v0, a_pk, t_ramp, t_flat, j, cube1, cube3), the unit grids as they are.
            row = [arg[r:r + 1] for arg in args[:7]] + list(args[7:])

            def passes(limit):
                answer = blocks(s_end_arg, *row, limit)
                assert answer is not None
                return bool(answer[0])
            got = _least_passing_limit(passes)
            assert got == ref[r].max(), (v0[r], v1, a[r], j[r], s_end)
            largest.append(got)
    assert min(largest) == 0.0 and max(largest) > 1.0  # a block of no motion, one over


def test_approach_speed_with_the_compiled_blocks_is_the_same(joint_path_and_limits):
    from toas_planner.planner.boundary_scan import approach_speed

    jp, limits = joint_path_and_limits
    fit = repair.joint_rows_fit(jp, limits)
    blocks = repair.joint_blocks_fit(jp, limits)
    if fit is None or blocks is None:
        pytest.skip("numba is not installed")
    ratio = repair.joint_ratio(jp, limits)
    rng = np.random.default_rng(9)
    raised = 0
    for _ in range(40):
        args = _approach_arguments(rng, jp, ratio)
        got = approach_speed(*args, rows_fit=fit, blocks_fit=blocks)
        assert got == approach_speed(*args) == approach_speed(*args, rows_fit=fit)
        raised += got > args[1]
    assert raised > 10


def _envelope_limit(rng, n, v_start, v_end):
    """A limit on a sorted grid with the path's end speeds beside its ends (as s_all, v_all)."""
    s = np.sort(rng.uniform(0.0, 1.0, n))
    v = 0.02 + 0.4 * rng.random(n) * (1.0 + np.sin(rng.uniform(5, 60) * s))
    return np.concatenate([[s[0]], s, [s[-1]]]), np.concatenate([[v_start], v, [v_end]])


@pytest.mark.parametrize("seed", range(6))
def test_compiled_envelope_test_answers_as_the_envelope_cap(seed):
    from toas_planner.planner import toas
    from toas_planner.planner.boundary_scan import speed_change_distance
    from toas_planner.scurve.tables import HAVE_NUMBA

    assert HAVE_NUMBA, "numba is a pinned dependency"
    rng = np.random.default_rng(seed)
    s, v = _envelope_limit(rng, int(rng.integers(2, 6000)), 0.0, float(rng.uniform(0, 0.1)))
    for a_max, j_max in ((2.0, 20.0), (0.5, 100.0), (3.0, 1.0)):
        reach = float(speed_change_distance(0.0, float(v.max()), a_max, j_max)) + 1e-9
        for scale in (1.0, 0.05, 1e-3):
            test = toas._compiled_binds(s, v, reach * scale, a_max, j_max)
            assert test is not None
            xs = np.concatenate([rng.uniform(-0.05, 1.05, 12), s[rng.choice(s.size, 12)],
                                 s[[0, -1]]])
            for x in xs:
                s_near, v_near = toas.near_samples(s, v, float(x), reach * scale,
                                                   bisectable(s))
                env = toas._envelope_cap(float(x), s_near, v_near, a_max, j_max)
                for floor in (env, np.nextafter(env, 0.0), np.nextafter(env, np.inf),
                              0.95 * env, 1.05 * env, float(rng.uniform(0.0, 0.5)), 0.0,
                              np.inf, np.nan):
                    assert test(float(x), float(floor)) == bool(env >= floor), (x, floor)
    # Unsorted samples take the reference.
    assert toas._compiled_binds(s[::-1], v, 0.1, 2.0, 20.0) is None


@pytest.mark.parametrize("seed", range(6))
def test_dropped_envelope_bounds_equal_the_reference(seed, monkeypatch):
    from toas_planner.planner import toas

    rng = np.random.default_rng(seed)
    n = int(rng.integers(50, 9000))
    s = np.linspace(0.0, float(rng.uniform(0.3, 5.0)), n)
    v = 0.03 + 0.3 * np.abs(np.sin(rng.uniform(3, 40) * s + rng.uniform(0, 3)))
    keep = np.unique(np.concatenate([s[[0, -1]], rng.choice(s, 4)]))
    b = np.unique(np.concatenate([keep, rng.choice(s, int(rng.integers(5, 80)))]))
    for a_max, j_max in ((2.0, 20.0), (0.5, 5.0)):
        got = toas._drop_envelope_bound(b, keep, s, v, 0.0, 0.0, a_max, j_max)
        monkeypatch.setattr(toas, "_COMPILED_BINDS", False)
        want = toas._drop_envelope_bound(b, keep, s, v, 0.0, 0.0, a_max, j_max)
        monkeypatch.setattr(toas, "_COMPILED_BINDS", True)
        assert np.array_equal(got, want)


def test_compiled_pairwise_sum_is_numpys():
    from toas_planner.planner import compiled_setup

    rng = np.random.default_rng(11)
    sizes = list(range(0, 600)) + [int(n) for n in rng.integers(600, 30000, 60)]
    for n in sizes:
        x = rng.normal(size=n) * rng.uniform(1e-3, 1e3, n)
        assert compiled_setup._pairwise_sum(x, 0, n) == np.sum(x), n
        if n > 3:  # and of a slice, as the loop sums its scratch
            assert compiled_setup._pairwise_sum(x, 2, n - 3) == np.sum(x[2:n - 1]), n


def _dipping_limit(rng, n):
    s = np.union1d(np.linspace(0.0, float(rng.uniform(0.2, 6.0)), n),
                   np.sort(rng.uniform(0.0, 0.2, n // 5)))
    v = 0.05 + 0.3 * np.abs(np.sin(rng.uniform(2, 30) * s + rng.uniform(0, 3)))
    dips = rng.choice(s.size, max(1, n // 40))
    v[dips] *= rng.uniform(0.1, 0.9, dips.size)  # narrow deep dips
    v[rng.choice(s.size, 3)] = 1e-14  # limits below the 1e-12 floor
    return s, v


@pytest.mark.parametrize("seed", range(10))
def test_compiled_split_at_dips_equals_the_python_walk(seed, monkeypatch):
    from toas_planner.planner import toas

    rng = np.random.default_rng(seed)
    s, v = _dipping_limit(rng, int(rng.integers(20, 12000)))
    b = np.unique(np.concatenate([s[[0, -1]], rng.uniform(s[0], s[-1], int(rng.integers(1, 40))),
                                  rng.choice(s, 5)]))
    for gain, depth in ((0.02, 0.1), (0.005, 0.02), (0.2, 0.5)):
        got = toas.split_at_dips(s, v, b, gain, depth)
        monkeypatch.setattr(toas, "_COMPILED_DIPS", False)
        want = toas.split_at_dips(s, v, b, gain, depth)
        monkeypatch.setattr(toas, "_COMPILED_DIPS", True)
        assert got.tobytes() == want.tobytes()
        assert got.size > b.size or gain == 0.2  # the small gains split


@pytest.mark.parametrize("seed", range(4))
def test_split_at_dips_on_repeated_or_empty_grids_is_the_python_walk(seed, monkeypatch):
    # The compiled loop assumes a strictly increasing grid: elsewhere the
    # Python walk decides (at a repeated s its np.interp takes the last sample).
    from toas_planner.planner import toas

    rng = np.random.default_rng(100 + seed)
    s, v = _dipping_limit(rng, int(rng.integers(200, 3000)))
    twice = rng.choice(s.size - 2, s.size // 10, replace=False) + 1
    s_rep = np.sort(np.concatenate([s, s[twice]]))
    v_rep = np.interp(s_rep, s, v) * rng.uniform(0.5, 1.0, s_rep.size)
    b = np.unique(np.concatenate([s[[0, -1]], rng.uniform(s[0], s[-1], 6)]))
    for grid, limit in ((s_rep, v_rep), (np.empty(0), np.empty(0))):
        got = toas.split_at_dips(grid, limit, b, 0.005, 0.02)
        monkeypatch.setattr(toas, "_COMPILED_DIPS", False)
        want = toas.split_at_dips(grid, limit, b, 0.005, 0.02)
        monkeypatch.setattr(toas, "_COMPILED_DIPS", True)
        assert got.tobytes() == want.tobytes()


def test_the_binding_bound_by_columns_is_the_row_reduction(monkeypatch):
    from toas_planner.planner import velocity_limit

    rng = np.random.default_rng(41)
    pool = [0.5, 1.0, 2.0, np.inf, 0.0, -0.0, 1e-300]
    fast_paths = 0
    for trial in range(600):
        k, n = int(rng.integers(1, 40)), int(rng.integers(1, 10))
        vel = rng.choice(pool, (k, n)) if trial % 2 else rng.random((k, n))
        acc = rng.choice(pool[:5], (k, n)) if trial % 3 else rng.random((k, n))
        if trial % 7 == 0:
            vel[rng.random((k, n)) < 0.1] = np.nan
        if trial % 5 == 0:
            vel, acc = np.asfortranarray(vel), acc[:, ::-1]  # other layouts
        monkeypatch.setattr(velocity_limit, "_COLUMNWISE_BOUND", True)
        got = velocity_limit._binding_bound(vel, acc)
        monkeypatch.setattr(velocity_limit, "_COLUMNWISE_BOUND", False)
        ref = velocity_limit._binding_bound(vel, acc)
        for x, y in zip(got, ref):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
        fast_paths += not (np.isnan(vel).any() or np.signbit(vel).any() or np.signbit(acc).any())
    assert fast_paths > 200
