"""TSS on requests that its closed form fits only up to rounding.

Found on generated suites (seed 2001 long_02, seed 2004 random_16): TSS
failed the whole plan as infeasible because one segment's closed-form
profile failed its own limit check. Its length was exactly one block's
distance (a cruise of -2e-17 s), or its start speed one ulp below
``v_max`` (a block of 3e-17 m/s whose fit had 1.5 times the jerk limit).
Each such request must plan, and the profile must be within the limits
and reach its end, checked here on dense samples of the profile (finite
differences for the jerk), not by the planner's own check.
"""

import numpy as np
import pytest

from toas_planner.scurve import plan_symmetric
from toas_planner.scurve.result import SCurveStatus
from toas_planner.scurve.transitions import block_distance

REL = 1e-9


def _check_profile(r, L, v_start, v_end, v_max, a_max, j_max):
    p = r.profile
    assert p is not None
    t = np.linspace(0.0, p.duration, 20001)
    x, v, a, _ = p.evaluate(t)
    assert x[-1] == pytest.approx(L, rel=REL, abs=1e-15)
    assert np.all(np.diff(x) >= -1e-15)
    assert v[0] == pytest.approx(v_start, rel=REL, abs=1e-15)
    assert v[-1] <= v_end * (1.0 + REL) + 1e-15
    assert np.all(v >= -REL * v_max) and np.all(v <= v_max * (1.0 + REL))
    assert np.all(np.abs(a) <= a_max * (1.0 + REL))
    if t[1] > 0.0:
        assert np.all(np.abs(np.diff(a)) / t[1] <= j_max * (1.0 + 1e-6))


def _limits(rng):
    return (float(rng.uniform(0.05, 1.0)), float(rng.uniform(0.3, 3.0)),
            float(10.0 ** rng.uniform(0.5, 2.0)))


@pytest.mark.parametrize("seed", range(300))
def test_a_length_of_exactly_one_block_plans_within_the_limits(seed):
    rng = np.random.default_rng([20261218, 1, seed])
    v_max, a_max, j_max = _limits(rng)
    low, high = float(rng.uniform(0.0, 0.5 * v_max)), float(rng.uniform(0.5, 1.0) * v_max)
    v0, v1 = (low, high) if seed % 2 == 0 else (high, low)   # accelerating, braking
    L = float(block_distance(v0, v1, a_max, j_max))
    r = plan_symmetric(L, v0, v1, v_max, a_max, j_max)
    assert r.status is SCurveStatus.SUCCESS, r.message
    _check_profile(r, L, v0, v1, v_max, a_max, j_max)
    assert r.profile.v_end == pytest.approx(v1, rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("seed", range(300))
def test_a_boundary_speed_one_ulp_from_v_max_plans_within_the_limits(seed):
    rng = np.random.default_rng([20261218, 2, seed])
    v_max, a_max, j_max = _limits(rng)
    near = float(np.nextafter(v_max, 0.0))
    other = float(rng.uniform(0.0, v_max))
    v0, v1 = (near, other) if seed % 2 == 0 else (other, near)
    L = float(block_distance(v0, v1, a_max, j_max)) * float(rng.uniform(1.0, 4.0)) + 1e-4
    r = plan_symmetric(L, v0, v1, v_max, a_max, j_max)
    assert r.status is SCurveStatus.SUCCESS, r.message
    _check_profile(r, L, v0, v1, v_max, a_max, j_max)
    assert r.profile.v_end == pytest.approx(v1, rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("args", [
    (0.02299975459377229, 0.0, 0.17022604112035566, 0.2062, 1.0, 10.0),
    (0.049990952157175195, 0.20619999999999997, 0.05595297380270276, 0.2062, 1.0, 10.0)])
def test_the_two_segments_found_on_the_suites_plan(args):
    r = plan_symmetric(*args)
    assert r.status is SCurveStatus.SUCCESS, r.message
    _check_profile(r, *args)


@pytest.mark.parametrize("seed", range(200))
def test_braking_that_fits_up_to_rounding_plans_and_a_real_shortfall_does_not(seed):
    # A boundary scan's bisection can leave a braking request a few ulps
    # longer than its segment (seed 1005 random_18: 0.198 -> 0 m/s in
    # 0.0294966 m, TSS infeasible). Up to 1e-12 of the length it is
    # rounding: the braking block is planned. 1e-9 short is not.
    rng = np.random.default_rng([20261218, 3, seed])
    v_max, a_max, j_max = _limits(rng)
    v0 = float(rng.uniform(0.3, 1.0) * v_max)
    v1 = float(rng.choice([0.0, rng.uniform(0.0, 0.25) * v_max]))
    direct = float(block_distance(v0, v1, a_max, j_max))
    L = direct
    for _ in range(int(rng.integers(1, 6))):
        L = float(np.nextafter(L, 0.0))
    r = plan_symmetric(L, v0, v1, v_max, a_max, j_max)
    assert r.status is SCurveStatus.SUCCESS, r.message
    _check_profile(r, L, v0, v1, v_max, a_max, j_max)
    assert r.profile.v_end == pytest.approx(v1, abs=1e-12 * v_max)
    short = plan_symmetric(direct * (1.0 - 1e-9), v0, v1, v_max, a_max, j_max)
    assert short.status is SCurveStatus.UNREACHABLE_END_VELOCITY
