"""Bisected windows, per-plan caches: the same selections and results as before.

A plan's work outside the segment searches took windows of the sorted VLC
grid by masks over the whole grid (once per boundary or segment), rebuilt
each segment's memo key per call, asked the envelope bound again for the
same positions and found each segment's samples by a mask per segment.
Each faster form is checked here against the form it replaced.
"""

import numpy as np
import pytest

from toas_planner.planner import segmentation, toas
from toas_planner.planner.sampling import sample_segments
from toas_planner.planner.segmentation import (
    WINDOW_MIN_SAMPLES, bisectable, closed_window, open_window, segment, subdivide)
from toas_planner.scurve.tables import InterpolatedSpeedLimit


def _grid(rng, n, ties=False):
    s = np.sort(rng.uniform(0.0, rng.uniform(0.1, 5.0), n))
    if ties:
        s = np.sort(np.concatenate([s, rng.choice(s, size=max(1, n // 5))]))
    return s


def _bounds(rng, s):
    # On samples, between them, outside the grid, reversed or empty.
    pick = [lambda: float(rng.choice(s)), lambda: float(rng.uniform(s[0] - 0.1, s[-1] + 0.1)),
            lambda: float(s[0]), lambda: float(s[-1])]
    a, c = (pick[int(rng.integers(0, 4))]() for _ in range(2))
    return (a, c) if rng.random() < 0.8 else (c, a)


def test_windows_select_the_masks_indices():
    rng = np.random.default_rng(21)
    for trial in range(400):
        s = _grid(rng, int(rng.integers(1, 400)), ties=trial % 3 == 0)
        a, c = _bounds(rng, s)
        for ordered in (True, False):
            got = open_window(s, a, c, ordered)
            assert got.tolist() == np.flatnonzero((s > a) & (s < c)).tolist()
            got = closed_window(s, a, c, ordered)
            assert got.tolist() == np.flatnonzero((s >= a) & (s <= c)).tolist()


def test_windows_with_a_nan_bound_select_nothing_as_the_masks():
    s = np.linspace(0.0, 1.0, 11)
    for a, c in ((np.nan, 0.5), (0.5, np.nan), (np.nan, np.nan)):
        assert open_window(s, a, c, True).size == 0
        assert closed_window(s, a, c, True).size == 0


def test_bisectable_only_for_long_sorted_grids():
    n = WINDOW_MIN_SAMPLES + 1
    s = np.linspace(0.0, 1.0, n)
    assert bisectable(s)
    assert bisectable(np.repeat(s, 2))  # ties are fine
    assert not bisectable(s[:WINDOW_MIN_SAMPLES])
    unsorted = s.copy()
    unsorted[[10, 11]] = unsorted[[11, 10]]
    assert not bisectable(unsorted)
    with_nan = s.copy()
    with_nan[100] = np.nan
    assert not bisectable(with_nan)


def _long_vlc(rng, n=WINDOW_MIN_SAMPLES * 2):
    s = np.sort(rng.uniform(0.0, 4.0, n))
    s[0] = 0.0
    s = np.unique(s)
    v = np.exp(rng.normal(-2.5, 0.3, s.size)) * (1.2 + np.sin(rng.uniform(5, 40) * s))
    # A few deep, narrow dips (the segmentation's deep-dip split).
    for k in rng.choice(s.size, size=4, replace=False):
        v[k] *= 0.05
    return s, v


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_segmentation_on_long_grids_equals_its_masked_form(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    s, v = _long_vlc(rng)
    assert bisectable(s)
    a_max, j_max = 0.5, 5.0
    crit = segment(s, v)
    b = subdivide(s, v, crit.boundaries_s, 0.1, a_max, j_max)
    b2 = toas.split_at_dips(s, v, b, toas.DIP_SPLIT_GAIN, 0.1)
    b3 = toas._drop_envelope_bound(b2, crit.boundaries_s, s, v, 0.0, 0.0, a_max, j_max)
    assert b2.size > b.size >= crit.boundaries_s.size > 2  # every step did something
    # The same with every window a mask over the whole grid.
    monkeypatch.setattr(segmentation, "WINDOW_MIN_SAMPLES", 10 ** 9)
    assert not bisectable(s)
    crit_m = segment(s, v)
    assert crit_m.boundaries_s.tobytes() == crit.boundaries_s.tobytes()
    assert crit_m.critical_v.tobytes() == crit.critical_v.tobytes()
    assert subdivide(s, v, crit.boundaries_s, 0.1, a_max, j_max).tobytes() == b.tobytes()
    assert toas.split_at_dips(s, v, b, toas.DIP_SPLIT_GAIN, 0.1).tobytes() == b2.tobytes()
    assert toas._drop_envelope_bound(b2, crit.boundaries_s, s, v, 0.0, 0.0, a_max,
                                     j_max).tobytes() == b3.tobytes()


class _Ramp:
    """A stand-in profile: x = v0 t + t^2 / 2 on [0, duration] (clamped)."""

    def __init__(self, duration, v0):
        self.duration = duration
        self.v0 = v0

    def evaluate(self, t):
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        return self.v0 * t + 0.5 * t * t, self.v0 + t, np.ones_like(t), np.zeros_like(t)


def _sample_reference(profiles, s_start, length, ts):
    # The loop before: the samples of segment i by the mask seg == i.
    motion = sample_segments(profiles, s_start, length, ts)
    t, seg, starts = motion.t, motion.segment, motion.segment_start_t
    s, sd, sdd = np.empty_like(t), np.empty_like(t), np.empty_like(t)
    for i, profile in enumerate(profiles):
        idx = np.flatnonzero(seg == i)
        if idx.size == 0:
            continue
        x, v, a, _ = profile.evaluate(t[idx] - starts[i])
        s[idx], sd[idx], sdd[idx] = s_start[i] + x, v, a
    sdd[t > starts[-1]] = 0.0
    return motion, np.clip(s, s_start[0], length), sd, sdd


def test_sampled_segments_take_the_samples_of_the_mask():
    rng = np.random.default_rng(4)
    for _ in range(100):
        m = int(rng.integers(1, 30))
        durations = rng.choice([0.0, 0.005, 0.0125], size=m) + rng.exponential(0.05, m) * (
            rng.random(m) < 0.8)
        profiles = [_Ramp(float(d), float(rng.uniform(0, 1))) for d in durations]
        s_start = np.cumsum(rng.uniform(0.01, 0.1, m))
        motion, s, sd, sdd = _sample_reference(profiles, s_start, float(s_start[-1] + 0.1),
                                               0.005)
        assert motion.s.tobytes() == s.tobytes()
        assert motion.sd.tobytes() == sd.tobytes()
        assert motion.sdd.tobytes() == sdd.tobytes()


class _CountingLimit(InterpolatedSpeedLimit):
    """The limit, counting the calls with the memo's sample count (the segment's ``v_here``)."""

    samples = 0

    def __call__(self, x):
        if np.size(x) == toas._MEMO_SAMPLES:
            type(self).samples += 1
        return super().__call__(x)


def test_segment_keys_are_kept_per_segment_and_length():
    # The memo's keys of one factory: the limit's part is built once per
    # (segment, length), and differs where the length does; so are the
    # limit's samples that set the segment's cap.
    limit = _CountingLimit(np.linspace(0.0, 1.0, 101), np.linspace(1.0, 2.0, 101))
    _CountingLimit.samples = 0  # (a class counter: this test's own count, also when rerun)
    calls = []
    real = toas._limit_key

    def counting(lim, s0, length):
        calls.append((s0, length))
        return real(lim, s0, length)

    factory = toas.woa_segment_planner(10.0, fallback=False)
    boundaries = np.array([0.0, 0.3, 1.0])
    planner = factory(limit, boundaries)
    try:
        toas._limit_key = counting
        first = planner(0, 0.3, 0.1, 0.1, 1.0, 1.0)
        again = planner(0, 0.3, 0.1, 0.1, 1.0, 1.0)
        other = planner(0, 0.3, 0.2, 0.1, 1.0, 1.0)
        shorter = planner.plannable(0, 0.2, 0.1, 0.1, 1.0, 1.0)
    finally:
        toas._limit_key = real
    assert again is first and other is not first
    assert isinstance(shorter, bool)
    assert calls == [(0.0, 0.3), (0.0, 0.2)]
    assert _CountingLimit.samples == 2


def test_the_mix_delegates_each_segment_to_the_same_planner_and_index():
    critical = np.array([0.0, 0.5, 1.0])
    split = np.array([0.0, 0.25, 0.5, 1.0])
    asked = []

    def recording(name):
        def factory(v_lim_fn, boundaries_s):
            def plan(i, *args):
                asked.append((name, i, float(boundaries_s[i])))
                return name
            return plan
        return factory

    mixed = toas._delegating_factory(critical, split, recording("paper"), recording("split"))
    plan = mixed(None, np.array([0.0, 0.25, 0.5, 1.0]))
    for _ in range(2):
        for i in range(3):
            plan(i, 0.1, 0.0, 0.0, 1.0, 1.0)
    assert asked == [("split", 0, 0.0), ("split", 1, 0.25), ("paper", 1, 0.5)] * 2


def _random_joint_path(rng, n_nodes, n):
    from toas_planner.kinematics.joint_path import JointPath

    s = np.cumsum(np.concatenate([[rng.uniform(-0.1, 0.1)],
                                  np.exp(rng.normal(-7.0, 1.0, n_nodes - 1))]))
    scale = 10.0 ** rng.uniform(-2, 2)
    return JointPath(s, rng.normal(size=(n_nodes, n)), scale * rng.normal(size=(n_nodes, n)),
                     scale ** 2 * rng.normal(size=(n_nodes, n)))


@pytest.mark.parametrize("seed", range(4))
def test_rate_table_from_the_path_equals_both_earlier_constructions(seed):
    from toas_planner.kinematics import compiled as path_loops
    from toas_planner.planner.joint_constraint import HAVE_NUMBA, JointRateConstraint, _numpy_table
    from toas_planner.scurve import compiled

    assert HAVE_NUMBA, "numba is a pinned dependency"
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 10))
    jp = _random_joint_path(rng, int(rng.integers(2, 400)), n)
    qd, qdd = rng.uniform(0.1, 5.0, n), rng.uniform(0.1, 5.0, n)
    lo, hi = float(jp.s_nodes[0]), float(jp.s_nodes[-1])
    grids = [np.linspace(lo, hi, int(rng.integers(2, 5000))),
             np.sort(np.concatenate([rng.uniform(lo, hi, 300), jp.s_nodes])),  # on nodes
             rng.uniform(lo, hi, 500),  # unsorted: every interval by bisection
             np.repeat(np.linspace(lo, hi, 50), 3)]  # ties
    for grid in grids:
        got = np.empty((grid.size - 1, 2 * (2 * n + 1)))
        path_loops.rate_table_path_loop(jp.s_nodes, jp.coefficients(1), jp.coefficients(2),
                                        grid, qd, qdd, got)
        numpy_q = [jp._numpy_q(grid, order, False) for order in (1, 2)]
        assert got.tobytes() == _numpy_table(*numpy_q, qd, qdd).tobytes()
        before = np.empty_like(got)
        compiled.rate_table_loop(jp.q(grid, 1), jp.q(grid, 2), qd, qdd, before)
        assert got.tobytes() == before.tobytes()
    # And as the constraint builds it (compiled: the fused loop; else numpy).
    fast = JointRateConstraint(jp, qd, qdd, spacing=1e-4)
    slow = JointRateConstraint(jp, qd, qdd, spacing=1e-4, compiled=False)
    assert fast.rate_table.table.tobytes() == slow.rate_table.table.tobytes()


def test_joint_path_coefficients_are_what_q_evaluates():
    rng = np.random.default_rng(9)
    jp = _random_joint_path(rng, 20, 3)
    x = float(jp.s_nodes[4] + 0.3 * (jp.s_nodes[5] - jp.s_nodes[4]))
    for order in range(4):
        c = jp.coefficients(order)
        assert c.shape == (19, 6 - order, 3) and not c.flags.writeable
        sigma = x - jp.s_nodes[4]
        want = c[4, -1].copy()
        for j in range(c.shape[1] - 2, -1, -1):
            want = want * sigma + c[4, j]
        assert want.tobytes() == jp.q(x, order).tobytes()
    with pytest.raises(ValueError):
        jp.coefficients(4)


def test_joint_path_q_finds_each_interval_as_the_bisection_in_any_query_order():
    rng = np.random.default_rng(12)
    for _ in range(20):
        jp = _random_joint_path(rng, int(rng.integers(2, 200)), 4)
        lo, hi = float(jp.s_nodes[0]), float(jp.s_nodes[-1])
        queries = np.concatenate([np.sort(rng.uniform(lo, hi, 200)), jp.s_nodes,
                                  jp.s_nodes[::-1], rng.uniform(lo, hi, 100), [lo, hi, hi, lo]])
        for order in range(4):
            want = jp._numpy_q(queries, order, False)
            assert jp.q(queries, order).tobytes() == want.tobytes()


def test_a_vlc_or_segmentation_with_a_nan_position_is_rejected():
    # ToasScheduler.boundaries and repair._search_backoff bisect a VLC's s
    # on long grids without checking it again ("strictly increasing, checked
    # when it is built"); a NaN passed the check (NaN <= 0 is False), and
    # bisection and mask then take different windows.
    from toas_planner.planner.velocity_limit import VelocityLimitCurve

    n = WINDOW_MIN_SAMPLES + 10
    s = np.linspace(0.0, 1.0, n)
    s[n // 2] = np.nan
    v = np.ones(n)
    with pytest.raises(ValueError, match="strictly increasing"):
        VelocityLimitCurve(s, v, v, v, np.zeros(n, dtype=int), "geometric")
    with pytest.raises(ValueError, match="strictly increasing"):
        segmentation.Segmentation(np.array([0.0, np.nan, 1.0]), np.array([1.0]))
    # What the check let through: the windows the bisection takes differ.
    a, c = 0.2, 0.8
    assert open_window(s, a, c, True).size != np.flatnonzero((s > a) & (s < c)).size


@pytest.mark.parametrize("module_name", ["toas_planner.kinematics.compiled",
                                         "toas_planner.kinematics.compiled_clik",
                                         "toas_planner.planner.compiled_setup",
                                         "toas_planner.path.compiled_nurbs",
                                         "toas_planner.scurve.compiled"])
def test_compiled_loops_call_no_jitted_function_of_another_file(module_name):
    # numba's on-disk cache (cache=True) keys a compiled function on its own
    # source file only: a jitted function of another file that it calls is
    # compiled into it, and an edit there is not seen (its cached copy keeps
    # the old code until its own file changes; numba's documented cache
    # limitation, seen here with numba 0.68). So a compiled module calls
    # only the jitted functions it defines itself.
    import importlib

    from numba.core.registry import CPUDispatcher

    module = importlib.import_module(module_name)
    foreign = sorted(name for name, value in vars(module).items()
                     if isinstance(value, CPUDispatcher)
                     and value.py_func.__module__ != module_name)
    assert not foreign, f"{module_name} uses jitted functions of other files: {foreign}"
