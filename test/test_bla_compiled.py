"""BLA's sampled speed and joint checks in compiled loops against the numpy checks."""

import numpy as np
import pytest

from toas_planner.planner import bla
from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.scurve import plan_symmetric
from toas_planner.scurve.profile_type import ProfileType
from toas_planner.scurve.tables import HAVE_NUMBA, InterpolatedSpeedLimit

from sine_joint_path import sine_joint_path


@pytest.mark.parametrize("seed", range(3))
def test_compiled_under_limit_equals_the_numpy_check(seed):
    assert HAVE_NUMBA, "numba is a pinned dependency"
    rng = np.random.default_rng(seed)
    jp = sine_joint_path(0.8, 801)
    constraint = JointRateConstraint(jp, np.array([1.0, 2.0, 0.5]), np.array([2.0, 1.0, 4.0]))
    s = np.linspace(0.0, 0.8, 1601)
    v_lim = InterpolatedSpeedLimit(s, 0.25 + 0.15 * np.sin(rng.uniform(5, 15) * s))
    outcomes = set()
    for _ in range(120):
        L = float(rng.uniform(0.01, 0.3))
        s0 = float(rng.uniform(0.0, 0.8 - L))
        vs, ve = rng.uniform(0.0, 0.2, 2)
        cruise = float(rng.uniform(max(vs, ve), 0.6))
        res = plan_symmetric(L, float(vs), float(ve), cruise, float(rng.uniform(0.2, 3.0)),
                             float(rng.uniform(2.0, 30.0)))
        if not res.ok:
            continue
        v_max = float(rng.choice([0.3, 0.5, np.inf]))
        speed = bla._compiled_speed(v_lim, v_max)
        assert speed is not None

        def v_ref(x):
            return np.minimum(v_lim(x), v_max)

        for con in (None, constraint):
            for dense in (False, True):
                want = bla._under_limit_numpy(res.profile, s0, v_ref, 400, con, dense)
                got = bla._under_limit(res.profile, s0, v_ref, 400, con, dense, speed)
                assert got == want
                outcomes.add(want)
    assert outcomes == {True, False}, "both outcomes must be compared"


def test_an_untabulated_limit_takes_the_numpy_check():
    assert bla._compiled_speed(lambda x: np.ones_like(x), 1.0) is None
    s = np.array([0.0, 0.1, 0.1, 0.2])  # not strictly increasing
    assert bla._compiled_speed(InterpolatedSpeedLimit(s, np.ones(4)), 1.0) is None


def _same(a, b):
    """Equal bit for bit (floats and arrays of them)."""
    return np.array_equal(np.asarray(a, dtype=float).view(np.int64),
                          np.asarray(b, dtype=float).view(np.int64))


def _candidate_inputs(rng):
    """A random request of the fallback's candidates, with the type edges often hit."""
    v_max = float(rng.uniform(0.05, 2.0))
    stop = rng.choice([0.0, 1.0], 2, p=[0.2, 0.8])
    vs, ve = (float(x) for x in rng.uniform(0.0, v_max, 2) * stop)
    a, j = float(10.0 ** rng.uniform(-1, 1)), float(10.0 ** rng.uniform(0, 2.5))
    edge = rng.integers(8)
    if edge == 0:
        ve = vs  # vs = ve: Type 1 under the "reachable" rule
    elif edge == 1:
        vs = v_max  # the acceleration block zeroed
    elif edge == 2:
        ve = v_max  # the braking block zeroed
    L = float(10.0 ** rng.uniform(-4.0, 0.5))
    if vs != ve and edge >= 5:
        # L at the direct transition's length and a step either side: the Type 1 /
        # Type 2.1 / 2.2 boundary of classify.
        from toas_planner.scurve.transitions import _block_distance_float
        L = _block_distance_float(vs, ve, a, j)
        L = float(np.nextafter(L, (0.0, L, np.inf)[edge - 5])) if L > 0.0 else 1e-6
    return L, vs, ve, v_max, a, j


@pytest.mark.parametrize("seed", range(3))
def test_compiled_candidate_equals_plan_symmetric_candidate_bit_for_bit(seed):
    from toas_planner.planner import compiled_bla
    from toas_planner.scurve import symmetric
    from toas_planner.scurve.candidates import _END_TOL, _TOL

    rng = np.random.default_rng(seed)
    seen = set()
    T = np.empty(7)
    for _ in range(1500):
        L, vs, ve, v_max, a, j = _candidate_inputs(rng)
        want = symmetric.plan_symmetric_candidate(L, vs, ve, v_max, a, j)
        status, kind, a_acc, a_dec = compiled_bla._candidate(L, vs, ve, v_max, a, j, _TOL,
                                                             _END_TOL, T)
        assert status >= 0, "left to Python without a reason"
        ok = isinstance(want, symmetric.SymmetricCandidate)
        assert bool(status) is ok
        seen.add((str(want.profile_type), ok))
        if ok:
            assert bla._KINDS[kind] is want.profile_type
            assert _same(np.maximum(T, 0.0), want.durations)
            assert _same(a_acc, want._a_acc) and _same(a_dec, want._a_dec)
    assert seen >= {("ProfileType.TYPE_1", True), ("ProfileType.TYPE_2_1", True),
                    ("ProfileType.TYPE_2_2", False)}


def test_compiled_sample_times_equal_numpy_linspace():
    from toas_planner.planner import compiled_bla

    rng = np.random.default_rng(3)
    stops = [0.0, 5e-324, 1e-310, *rng.uniform(0.0, 3.0, 20), *(10.0 ** rng.uniform(-8, 2, 20))]
    for stop in stops:
        for num in (2, 3, 400, 1237):
            want = np.linspace(0.0, stop, num)
            step = stop / (num - 1)
            got = [compiled_bla._linspace_at(q, num, stop, step) for q in range(num)]
            assert _same(got, want), (stop, num)


def _segment_cases(seed, n):
    """Random BLA segments on a sine joint path under a wavy speed limit."""
    rng = np.random.default_rng(seed)
    jp = sine_joint_path(0.8, 801)
    scale = rng.uniform(0.3, 3.0, 2)
    constraint = JointRateConstraint(jp, np.array([1.0, 2.0, 0.5]) * scale[0],
                                     np.array([2.0, 1.0, 4.0]) * scale[1])
    s = np.linspace(0.0, 0.8, 1601)
    v_lim = InterpolatedSpeedLimit(s, 0.25 + 0.15 * np.sin(rng.uniform(5, 15) * s))
    for _ in range(n):
        inner = np.sort(rng.uniform(0.0, 0.8, 2))
        bounds = np.array([0.0, inner[0], inner[1], 0.8])
        i = int(rng.integers(0, 3))
        length = float(bounds[i + 1] - bounds[i])
        v_max, j_max = float(rng.uniform(0.1, 0.6)), float(10.0 ** rng.uniform(0, 2))
        stop = rng.choice([0.0, 1.0], 2, p=[0.2, 0.8])
        vs, ve = (float(x) for x in rng.uniform(0.0, 0.3, 2) * stop)
        a_acc, a_dec = (float(x) for x in 10.0 ** rng.uniform(-1, 1, 2))
        con = constraint if rng.uniform() < 0.8 else None
        steps = int(rng.choice([6, 30]))
        if length > 0.0:
            yield (bla.bla_segment_planner(v_max, j_max, bisection_steps=steps, constraint=con),
                   v_lim, bounds, (i, length, vs, ve, a_acc, a_dec))


@pytest.mark.parametrize("seed", range(4))
def test_compiled_segment_plan_equals_the_python_plan_bit_for_bit(seed, monkeypatch):
    from toas_planner.planner import compiled_bla

    paths = set()
    loop = compiled_bla.bla_plan_loop

    def spied(*args):
        status = loop(*args)
        out = args[-1]
        # (kept at a halved acceleration, after the dense bisection, its type) or a failure.
        paths.add((status, out[1] > 0, out[2] == 1.0, out[3]) if status == 1 else (status,))
        return status

    monkeypatch.setattr(compiled_bla, "bla_plan_loop", spied)
    for factory, v_lim, bounds, request in _segment_cases(seed, 250):
        monkeypatch.setattr(bla, "_COMPILED_PLAN", False)
        want = factory(v_lim, bounds)(*request)
        monkeypatch.setattr(bla, "_COMPILED_PLAN", True)
        got = factory(v_lim, bounds)(*request)
        assert (got.ok, got.message, got.profile_type) == (want.ok, want.message,
                                                           want.profile_type)
        assert _same(got.cruise_v, want.cruise_v)
        if want.ok:
            for name in ("durations", "jerks", "boundary_times", "v_start"):
                assert _same(getattr(got.profile, name), getattr(want.profile, name)), name
    assert (-1,) not in paths, "left to Python without a reason"
    kinds = {p[3] for p in paths if p[0] == 1}
    assert (0,) in paths and kinds == {compiled_bla.TYPE_1, compiled_bla.TYPE_2_1}
    assert any(p[0] == 1 and p[1] for p in paths), "no plan kept at a halved acceleration"
    if seed in (0, 1):  # (the dense bisection is rare: these seeds have some)
        assert any(p[0] == 1 and p[2] for p in paths), "no dense bisection"


def test_the_compiled_plan_leaves_what_it_cannot_answer_to_python(monkeypatch):
    factory, v_lim, bounds, (i, length, vs, ve, a_acc, a_dec) = next(_segment_cases(0, 1))
    # A non-finite acceleration: Python raises as it did (SegmentLimits' ValueError).
    for compiled in (False, True):
        monkeypatch.setattr(bla, "_COMPILED_PLAN", compiled)
        with pytest.raises(ValueError, match="a_acc_max"):
            factory(v_lim, bounds)(i, length, vs, ve, np.inf, np.inf)
    # Inputs the loop itself declines (-1: Python would raise): the Python plan
    # runs from the start and raises its own error, as without the loop.
    from toas_planner.planner import compiled_bla

    statuses = []

    def spied(*args):
        statuses.append(loop(*args))
        return statuses[-1]

    loop = compiled_bla.bla_plan_loop
    monkeypatch.setattr(compiled_bla, "bla_plan_loop", spied)
    for args, field in (((i, length, vs, ve, 0.0, 0.0), "a_acc_max"),
                        ((i, 0.0, vs, ve, a_acc, a_dec), "L must"),
                        ((i, length, vs, ve, -1.0, -1.0), "a_acc_max")):
        for compiled in (False, True):
            monkeypatch.setattr(bla, "_COMPILED_PLAN", compiled)
            statuses.clear()
            with pytest.raises(ValueError, match=field):
                factory(v_lim, bounds)(*args)
            assert statuses == ([-1] if compiled else [])
    # A speed limit that is not tabulated, or a constraint that is not compiled: no loop.
    assert bla._compiled_plan_arguments(None, None, 1.0, 1.0, 400) is None
    speed = bla._compiled_speed(v_lim, 1.0)
    assert bla._compiled_plan_arguments(speed, lambda s, v, a: v, 1.0, 1.0, 400) is None
    assert bla._compiled_plan_arguments(speed, None, np.inf, 1.0, 400) is None
    assert bla._compiled_plan_arguments(speed, None, 1.0, 1.0, 400) is not None


def _dense_cases(seed, n):
    """Random symmetric profiles on a sine joint path: (profile, s0, constraint, rate, num)."""
    from toas_planner.scurve import symmetric

    rng = np.random.default_rng(seed)
    jp = sine_joint_path(0.8, 801)
    for _ in range(n):
        scale = rng.uniform(0.3, 3.0, 2)
        con = JointRateConstraint(jp, np.array([1.0, 2.0, 0.5]) * scale[0],
                                  np.array([2.0, 1.0, 4.0]) * scale[1])
        L = float(rng.uniform(0.005, 0.5))
        vs, ve = (float(x) for x in rng.uniform(0.0, 0.2, 2) * rng.choice([0.0, 1.0], 2))
        cand = symmetric.plan_symmetric_candidate(L, vs, ve, float(rng.uniform(0.2, 0.6)),
                                                  float(10.0 ** rng.uniform(-1, 1)),
                                                  float(10.0 ** rng.uniform(0, 2)))
        if not isinstance(cand, symmetric.SymmetricCandidate):
            continue
        tab = con.rate_table
        rate = (True, float(tab.s_lo), float(tab.h), int(tab.count), tab.table, int(tab.n))
        yield (cand, float(rng.uniform(0.0, 0.8 - L)), con, rate,
               int(rng.choice([401, 4000, 20000])))


def _knots(cand):
    from toas_planner.planner import compiled_bla

    T, J = np.array(cand.durations), np.array(cand.jerks)
    tau, xb, vb, ab = (np.empty(8) for _ in range(4))
    compiled_bla._profile_knots(T, J, float(cand.v_start), tau, xb, vb, ab)
    return J, tau, xb, vb, ab


@pytest.mark.parametrize("seed", range(3))
def test_a_block_passed_by_its_bound_has_every_sample_below_it(seed):
    from toas_planner.planner import compiled_bla

    passed = failed = 0
    for cand, s0, con, rate, num in _dense_cases(seed, 40):
        J, tau, xb, vb, ab = _knots(cand)
        t = np.linspace(0.0, cand.duration, num)
        x, v, a, _ = cand.evaluate(t)
        ratio = con(s0 + x, v, a)
        step = cand.duration / (num - 1)
        for q0 in range(0, num, compiled_bla._BLOCK):
            q1 = min(q0 + compiled_bla._BLOCK, num)
            top = float(np.max(ratio[q0:q1]))
            # Bounds just at, just above and well above the block's largest ratio.
            for bound in (top, float(np.nextafter(top, np.inf)), top * (1.0 + 1e-9),
                          top * (1.0 + 1e-6), top * 1.01, top * 1.5):
                below = compiled_bla._block_below(q0, q1, num, cand.duration, step, J, tau,
                                                  xb, vb, ab, s0, rate, bound)
                if below:
                    assert top < bound
                passed += below
                failed += not below
    assert passed > 1000 and failed > 1000, (passed, failed)


@pytest.mark.parametrize("seed", range(3))
def test_the_dense_check_by_blocks_equals_the_check_of_every_sample(seed):
    from toas_planner.planner import compiled_bla

    outcomes = set()
    for cand, s0, con, rate, num in _dense_cases(10 + seed, 40):
        J, tau, xb, vb, ab = _knots(cand)
        t = np.linspace(0.0, cand.duration, num)
        x, v, a, _ = cand.evaluate(t)
        top = float(np.max(con(s0 + x, v, a)))
        step = cand.duration / (num - 1)
        for bound in (top * (1.0 - 1e-9), float(np.nextafter(top, -np.inf)), top,
                      top * (1.0 + 1e-12), top * (1.0 + 1e-6), top * 1.01, 0.999):
            want = compiled_bla._rate_samples(0, num, num, cand.duration, step, J, tau, xb,
                                              vb, ab, s0, rate, bound)
            got = compiled_bla._dense_rate_check(num, cand.duration, step, J, tau, xb, vb,
                                                 ab, s0, rate, bound)
            assert got == want
            outcomes.add(want)
    assert outcomes == {0, 1}


def _wavy_limit(rng):
    """A tabulated limit with narrow notches (as repairs' caps), shorter than the path.

    Nodes on [0, 0.7] (the profiles run to 0.8 m: past the last node
    numpy.interp holds the last value) and the offset ``v_off`` of the
    nodes (``InterpolatedSpeedLimit.shifted``'s).
    """
    s = np.linspace(0.0, 0.7, 11201)
    v = 0.25 + 0.15 * np.sin(rng.uniform(5, 15) * s)
    for k in rng.integers(2, s.size - 2, 40):
        v[k - 1:k + 2] *= rng.uniform(0.9, 0.999)
    return s, v, float(rng.choice([0.0, 0.013]))


def _speed_test(cand, s0, s, v_lim, v_off, v_max, num):
    """Per sample of ``linspace(0, duration, num)``: the numpy speed test of ``bla``, and v."""
    x, v, _, _ = cand.evaluate(np.linspace(0.0, cand.duration, num))
    ref = np.minimum(np.interp(v_off + (s0 + x), s, v_lim), v_max)
    return v <= ref * bla._SPEED_REL + bla._SPEED_SLACK, v / ref


def _speed_cases(seed):
    """Random profiles under random notched limits, with their knots and speed ratios."""
    rng = np.random.default_rng(100 + seed)
    for cand, s0, _, _, num in _dense_cases(20 + seed, 30):
        step = cand.duration / (num - 1)
        s, base_v, v_off = _wavy_limit(rng)
        v_max = float(rng.choice([0.3, np.inf]))
        _, ratio = _speed_test(cand, s0, s, base_v, v_off, v_max, num)
        yield cand, s0, num, _knots(cand), step, s, base_v, v_off, v_max, ratio


@pytest.mark.parametrize("seed", range(3))
def test_a_speed_block_passed_by_its_bound_has_every_sample_under_the_limit(seed):
    from toas_planner.planner import compiled_bla

    passed = failed = 0
    for cand, s0, num, knots, step, s, base_v, v_off, v_max, ratio in _speed_cases(seed):
        J, tau, xb, vb, ab = knots
        for scale in (1.0, 1.0 + 1e-9, 1.0 + 1e-6, 1.01, 1.5):
            # The limit scaled to just at, just above and well above each block's speeds.
            for q0 in range(0, num, compiled_bla._BLOCK):
                q1 = min(q0 + compiled_bla._BLOCK, num)
                v_lim = base_v * float(np.max(ratio[q0:q1])) * scale
                below = compiled_bla._speed_block_below(
                    q0, q1, num, cand.duration, step, J, tau, xb, vb, ab, s0, v_off, s, v_lim,
                    v_max, bla._SPEED_REL, bla._SPEED_SLACK)
                if below:
                    ok, _ = _speed_test(cand, s0, s, v_lim, v_off, v_max, num)
                    assert np.all(ok[q0:q1])
                passed += below
                failed += not below
    assert passed > 500 and failed > 500, (passed, failed)


@pytest.mark.parametrize("seed", range(3))
def test_the_dense_speed_check_by_blocks_equals_the_test_of_every_sample(seed):
    from toas_planner.planner import compiled_bla

    outcomes = set()
    for cand, s0, num, knots, step, s, base_v, v_off, v_max, ratio in _speed_cases(10 + seed):
        J, tau, xb, vb, ab = knots
        top = float(np.max(ratio))
        for scale in (top * (1.0 - 1e-9), top, top * (1.0 + 1e-12), top * 1.01, 0.5):
            v_lim = base_v * scale
            ok, _ = _speed_test(cand, s0, s, v_lim, v_off, v_max, num)
            got = compiled_bla._dense_speed_check(num, cand.duration, step, J, tau, xb, vb,
                                                  ab, s0, v_off, s, v_lim, v_max,
                                                  bla._SPEED_REL, bla._SPEED_SLACK)
            assert got == int(np.all(ok))
            outcomes.add(got)
    assert outcomes == {0, 1}


@pytest.mark.parametrize("field,value", [
    ("v_max", 0.0), ("v_max", np.inf), ("v_max", "1"), ("j_max", -1.0), ("j_max", np.nan),
    ("samples", 400.0), ("samples", 0), ("bisection_steps", 30.0), ("bisection_steps", -1),
    ("acceleration_halvings", -1), ("acceleration_halvings", True)])
def test_the_planner_names_a_bad_argument(field, value):
    args = {"v_max": 0.4, "j_max": 10.0}
    args[field] = value
    with pytest.raises(ValueError, match=field):
        bla.bla_segment_planner(**args)


@pytest.mark.parametrize("compiled", [False, True])
def test_a_float32_speed_limit_plans_as_its_float64_value(compiled, monkeypatch):
    # Both plans take v_max as a float64 (the compiled one always did; the
    # Python one bisected in a float32 v_max's type before).
    monkeypatch.setattr(bla, "_COMPILED_PLAN", compiled)
    factory, v_lim, bounds, request = next(_segment_cases(0, 1))
    a = bla.bla_segment_planner(np.float32(0.4), 10.0)(v_lim, bounds)(*request)
    b = bla.bla_segment_planner(float(np.float32(0.4)), 10.0)(v_lim, bounds)(*request)
    assert a.ok == b.ok and a.cruise_v == b.cruise_v and type(a.cruise_v) is type(b.cruise_v)


def test_the_profile_type_codes_agree():
    from toas_planner.planner import compiled_bla

    assert bla._KINDS == {compiled_bla.TYPE_1: ProfileType.TYPE_1,
                          compiled_bla.TYPE_2_1: ProfileType.TYPE_2_1}


def test_the_compiled_candidate_takes_the_same_rounding_bounds_as_tss():
    from toas_planner.planner import compiled_bla
    from toas_planner.scurve import symmetric

    assert compiled_bla.ROUNDING_BLOCK_RELATIVE == symmetric.ROUNDING_BLOCK_RELATIVE
    assert compiled_bla.ROUNDING_LENGTH_RELATIVE == symmetric.ROUNDING_LENGTH_RELATIVE


@pytest.mark.parametrize("seed", range(4))
def test_the_compiled_candidate_equals_tss_where_only_rounding_fits(seed):
    # The requests TSS now plans through its rounding (test_tss_rounding.py):
    # braking a few ulps short of its block, a length of exactly one block,
    # a boundary speed one ulp from v_max. BLA's compiled candidate must
    # agree with plan_symmetric_candidate bit for bit there too.
    from toas_planner.planner import compiled_bla
    from toas_planner.scurve import symmetric
    from toas_planner.scurve.candidates import _END_TOL, _TOL
    from toas_planner.scurve.transitions import block_distance

    rng = np.random.default_rng([20261218, 5, seed])
    T = np.empty(7)
    outcomes = set()
    for i in range(600):
        v_max, a, j = (float(rng.uniform(0.05, 1.0)), float(rng.uniform(0.3, 3.0)),
                       float(10.0 ** rng.uniform(0.5, 2.0)))
        low, high = float(rng.uniform(0.0, 0.5 * v_max)), float(rng.uniform(0.5, 1.0) * v_max)
        case = i % 3
        if case == 0:  # braking a few ulps short
            vs, ve = high, low
            L = float(block_distance(vs, ve, a, j))
            for _ in range(int(rng.integers(1, 6))):
                L = float(np.nextafter(L, 0.0))
        elif case == 1:  # exactly one block, either way
            vs, ve = (low, high) if rng.random() < 0.5 else (high, low)
            L = float(block_distance(vs, ve, a, j))
        else:  # one end one ulp below v_max
            near = float(np.nextafter(v_max, 0.0))
            vs, ve = (near, low) if rng.random() < 0.5 else (low, near)
            L = float(block_distance(vs, ve, a, j)) * float(rng.uniform(1.0, 4.0)) + 1e-4
        want = symmetric.plan_symmetric_candidate(L, vs, ve, v_max, a, j)
        status, kind, a_acc, a_dec = compiled_bla._candidate(L, vs, ve, v_max, a, j, _TOL,
                                                             _END_TOL, T)
        ok = isinstance(want, symmetric.SymmetricCandidate)
        assert status >= 0 and bool(status) is ok, (i, L, vs, ve, v_max, a, j)
        outcomes.add(ok)
        if ok:
            assert bla._KINDS[kind] is want.profile_type
            assert _same(np.maximum(T, 0.0), want.durations)
            assert _same(a_acc, want._a_acc) and _same(a_dec, want._a_dec)
    assert outcomes == {True}
