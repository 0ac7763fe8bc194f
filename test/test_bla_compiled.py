"""BLA's sampled speed and joint checks in compiled loops against the numpy checks."""

import numpy as np
import pytest

from toas_planner.planner import bla
from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.scurve import plan_symmetric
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
