"""The braking before a path's end: capped at what the joints allow near the stop.

:func:`toas_planner.planner.boundary_scan.approach_speed` checks braking
blocks (:func:`~toas_planner.planner.boundary_scan.braking_block`) against a
joint-limit ratio; :func:`toas_planner.planner.repair.end_approach_caps` caps
the last interior boundary with it. Checked on blocks against the scans'
own distance, on a constant joint path where the admissible deceleration is
known, and on the generated suite path whose pieces (corner to corner, each
braking to rest) needed five back-offs with the end-effector deceleration.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.boundary_scan import (
    APPROACH_SCALES, approach_speed, braking_block, max_reachable_speed, speed_change_distance)
from toas_planner.planner.repair import end_approach_caps, joint_ratio


@pytest.mark.parametrize("v0, v1, a, j", [(0.3, 0.0, 1.0, 10.0), (0.05, 0.0, 1.0, 10.0),
                                          (0.2, 0.15, 0.5, 2.0), (0.4, 0.1, 0.3, 50.0)])
def test_a_braking_block_is_the_scans_block(v0, v1, a, j):
    x, v, acc = braking_block(v0, v1, a, j)
    assert x.shape == v.shape == acc.shape and x.shape[0] == 1
    assert x[0, -1] == pytest.approx(speed_change_distance(v0, v1, a, j), rel=1e-12)
    assert v[0, 0] == pytest.approx(v0) and v[0, -1] == pytest.approx(v1, abs=1e-12)
    assert acc[0, 0] == 0.0 and abs(acc[0, -1]) < 1e-12
    assert np.all(np.diff(x[0]) >= -1e-15) and np.all(np.diff(v[0]) <= 1e-15)
    assert np.all(acc <= 0.0) and np.all(acc >= -a * (1.0 + 1e-12))


def test_blocks_of_several_scales_at_once_are_the_blocks_one_by_one():
    v0, a, j = np.array([0.3, 0.2, 0.1]), np.array([1.0, 0.6, 0.2]), np.array([10.0, 6.0, 2.0])
    x, v, acc = braking_block(v0, 0.02, a, j)
    for k in range(3):
        xk, vk, ak = braking_block(v0[k], 0.02, a[k], j[k])
        assert np.array_equal(xk[0], x[k]) and np.array_equal(vk[0], v[k])
        assert np.array_equal(ak[0], acc[k])


class _LinePath:
    """q(s) = g s (q' = g, q'' = 0): the joints allow |sdd| <= min(qdd_lim / |g|)."""

    def __init__(self, g, length):
        self.g = np.asarray(g, dtype=float)
        self.s_nodes = np.array([0.0, length])

    def q(self, s, order=0):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if order == 0:
            return s[:, None] * self.g
        if order == 1:
            return np.tile(self.g, (s.size, 1))
        return np.zeros((s.size, self.g.size))


def _problem(boundaries, a_max, j_max, v_end=0.0):
    b = np.asarray(boundaries, dtype=float)
    limits = SimpleNamespace(velocity=np.full(2, 100.0), acceleration=np.array([2.0, 3.0]))
    return SimpleNamespace(boundaries_s=b, joint_path=_LinePath([4.0, -1.0], float(b[-1])),
                           limits=limits, v_end=v_end, a_max=a_max, j_max=j_max)


def test_the_last_boundary_is_capped_at_the_joints_deceleration():
    # The joints allow |sdd| <= 2 / 4 = 0.5 m/s^2; the end effector 1.0.
    problem = _problem([0.0, 0.2, 0.25], a_max=1.0, j_max=10.0)
    caps = end_approach_caps(problem)
    assert np.isinf(caps[0]) and np.isinf(caps[2])
    scan = max_reachable_speed(0.0, 0.05, 1.0, 10.0)
    # The best block: the largest scale whose deceleration fits 0.98 x 0.5.
    f = max(f for f in APPROACH_SCALES if f * 1.0 <= 0.98 * 0.5)
    best = max_reachable_speed(0.0, 0.05, f, f * 10.0)
    assert caps[1] < scan
    assert caps[1] == pytest.approx(best, rel=1e-3)


def test_a_path_ending_at_speed_is_capped_between_its_end_speed_and_the_scans():
    # As above, braking to 0.1 m/s instead of to rest.
    problem = _problem([0.0, 0.2, 0.25], a_max=1.0, j_max=10.0, v_end=0.1)
    caps = end_approach_caps(problem)
    assert np.isinf(caps[0]) and np.isinf(caps[2])
    f = max(f for f in APPROACH_SCALES if f * 1.0 <= 0.98 * 0.5)
    assert 0.1 < caps[1] < max_reachable_speed(0.1, 0.05, 1.0, 10.0)
    assert caps[1] == pytest.approx(max_reachable_speed(0.1, 0.05, f, f * 10.0), rel=1e-3)


def test_nothing_is_capped_where_the_end_effector_deceleration_fits():
    problem = _problem([0.0, 0.2, 0.25], a_max=0.3, j_max=10.0)
    caps = end_approach_caps(problem)
    assert caps[1] == pytest.approx(max_reachable_speed(0.0, 0.05, 0.3, 10.0), rel=1e-12)


def test_a_single_segment_has_no_interior_boundary_to_cap():
    assert np.all(np.isinf(end_approach_caps(_problem([0.0, 0.1], a_max=1.0, j_max=10.0))))


def test_the_approach_speed_never_exceeds_the_scans_and_falls_with_the_limit():
    path = _LinePath([4.0, -1.0], 0.3)
    ratio = joint_ratio(path, SimpleNamespace(velocity=np.full(2, 100.0),
                                              acceleration=np.array([2.0, 3.0])))
    speeds = [approach_speed(0.3, 0.01, 0.05, 1.0, 10.0, ratio, limit)
              for limit in (1.0, 0.8, 0.5, 0.2)]
    assert speeds[0] <= max_reachable_speed(0.01, 0.05, 1.0, 10.0)
    assert all(a > b for a, b in zip(speeds, speeds[1:]))
    assert approach_speed(0.3, 0.01, 0.05, 1.0, 10.0, ratio, 1e-9) == 0.01


@pytest.mark.integration
def test_pieces_braking_to_rest_at_corners_plan_with_at_most_three_repairs():
    # A generated polyline of the suite: 21 pieces, each from a corner to the
    # next and braking to rest there; with the end-effector deceleration in
    # the scans five of them needed a back-off (5 repairs, 17.070 s).
    path = suite_path("polyline_06")
    result = plan(PlanRequest(curve=path.curve, method="toas", limits=path.limits))
    assert result.status is PlanStatus.SUCCESS
    assert len(result.trajectory.rest_points_s) == 20
    assert result.diagnostics.repair_iterations <= 3
    assert result.diagnostics.violations == 0
    assert result.trajectory.duration <= 17.070 + 1e-9


class _WavyPath:
    """q_k(s) = c_k sin(w_k s + p_k): q' and q'' change along the braking block."""

    def __init__(self, c, w, p, length):
        self.c, self.w, self.p = (np.asarray(x, dtype=float) for x in (c, w, p))
        self.s_nodes = np.array([0.0, length])

    def q(self, s, order=0):
        u = np.atleast_1d(np.asarray(s, dtype=float))[:, None] * self.w + self.p
        if order == 0:
            return self.c * np.sin(u)
        if order == 1:
            return self.c * self.w * np.cos(u)
        return -self.c * self.w ** 2 * np.sin(u)


def _every_scale_approach_speed(s_end, v_end, length, a_max, j_max, ratio, limit):
    """approach_speed as first written: every scale bisected in all 12 steps."""
    f = np.asarray(APPROACH_SCALES, dtype=float)
    a, j = f * a_max, f * j_max
    lo = np.full(f.size, float(v_end))
    hi = np.array([max_reachable_speed(v_end, length, ai, ji) for ai, ji in zip(a, j)])

    def fits(v0):
        x, v, acc = braking_block(v0, v_end, a, j)
        r = ratio((s_end - x[:, -1:] + x).ravel(), v.ravel(), acc.ravel())
        return np.all(r.reshape(x.shape) <= limit, axis=1)

    ok = fits(hi)
    if ok[0]:
        return float(hi[0])
    lo[ok] = hi[ok]
    for _ in range(12):
        mid = np.where(ok, hi, 0.5 * (lo + hi))
        good = fits(mid)
        lo = np.where(good, mid, lo)
        hi = np.where(good, hi, mid)
    return float(np.max(lo))


def test_the_approach_speed_is_that_of_bisecting_every_scale():
    # The bisection drops the scales that can no longer give the largest
    # speed; the answer must be the same number (seeded random problems).
    rng = np.random.default_rng(11)
    same = 0
    for _ in range(60):
        path = _WavyPath(rng.uniform(0.2, 2.0, 3), rng.uniform(1.0, 40.0, 3),
                         rng.uniform(0.0, 6.3, 3), 1.0)
        limits = SimpleNamespace(velocity=rng.uniform(0.5, 3.0, 3),
                                 acceleration=rng.uniform(0.5, 6.0, 3))
        ratio = joint_ratio(path, limits)
        args = (float(rng.uniform(0.3, 1.0)), float(rng.choice([0.0, rng.uniform(0.0, 0.1)])),
                float(rng.uniform(0.01, 0.2)), float(rng.uniform(0.3, 3.0)),
                float(rng.uniform(2.0, 60.0)), ratio, 0.98)
        got = approach_speed(*args)
        assert got == _every_scale_approach_speed(*args)
        same += got > args[1]
    assert same > 20  # most cases found a block above the end speed


def test_the_memo_of_the_caps_gives_the_same_caps_and_is_asked_first():
    problem = _problem([0.0, 0.2, 0.25], a_max=1.0, j_max=10.0, v_end=0.1)
    memo: dict = {}
    caps = end_approach_caps(problem, memo)
    assert np.array_equal(caps, end_approach_caps(problem))
    assert list(memo.values()) == [caps[1]]
    # Another problem ending in the same segment reads the memo.
    key = next(iter(memo))
    memo[key] = 0.123
    assert end_approach_caps(_problem([0.0, 0.1, 0.2, 0.25], 1.0, 10.0, 0.1), memo)[2] == 0.123
    assert end_approach_caps(_problem([0.0, 0.21, 0.25], 1.0, 10.0, 0.1), memo)[1] != 0.123
