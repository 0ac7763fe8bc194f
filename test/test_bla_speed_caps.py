"""BLA keeps under a speed cap narrower than its coarse samples (a repair's cap).

The repair loop caps the speed limit over a few of its nodes around a
violation (about 0.1 mm where the motion is slow). BLA's bisection checks
the speed at 400 times per profile; its dense re-check of the kept cruise
must test the speed too, or a cap between two coarse samples is never seen
and every repair returns the same plan. The second source of truth here is
the profile evaluated at 200,000 times against ``numpy.interp`` of the
limit.
"""

import numpy as np
import pytest

from toas_planner.planner import bla
from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.scurve.tables import InterpolatedSpeedLimit

from sine_joint_path import sine_joint_path

#: The limit's node spacing (m) and the flat limit (m/s).
H, V_FLAT = 6.25e-5, 0.3


def _limit(notch_s=None, depth=0.0):
    s = np.arange(0.0, 0.8 + H / 2, H)
    v = np.full(s.size, V_FLAT)
    if notch_s is not None:
        k = int(np.argmin(np.abs(s - notch_s)))
        v[k - 1:k + 2] = V_FLAT - depth  # three nodes, as a repair's cap at a slow sample
    return InterpolatedSpeedLimit(s, v)


def _over(profile, s0, v_lim):
    """Largest v - v_lim over 200,000 times of the profile (m/s)."""
    t = np.linspace(0.0, profile.duration, 200_000)
    x, v, _, _ = profile.evaluate(t)
    return float(np.max(v - np.interp(s0 + x, v_lim.s, v_lim.v)))


def _untabulated(limit):
    """The same limit as a plain callable: BLA then takes its numpy checks throughout."""
    def v_lim(s):
        return np.interp(s, limit.s, limit.v)
    v_lim.s, v_lim.v = limit.s, limit.v  # (for _over)
    return v_lim


@pytest.mark.parametrize("checks", ["numpy", "python", "compiled"])
@pytest.mark.parametrize("seed", range(3))
def test_a_cap_between_the_coarse_samples_lowers_the_cruise(seed, checks, monkeypatch):
    # numpy: an untabulated limit (bla._under_limit_numpy); python: the Python
    # plan with the compiled speed and joint loops; compiled: bla_plan_loop.
    monkeypatch.setattr(bla, "_COMPILED_PLAN", checks == "compiled")
    form = _untabulated if checks == "numpy" else (lambda limit: limit)
    rng = np.random.default_rng(seed)
    # Generous joint limits: only the speed limit binds (the constraint is
    # what makes BLA re-check densely, as it always does in a plan).
    constraint = JointRateConstraint(sine_joint_path(0.8, 801), np.full(3, 50.0),
                                     np.full(3, 500.0))
    factory = bla.bla_segment_planner(0.5, float(rng.uniform(5.0, 20.0)),
                                      constraint=constraint)
    bounds = np.array([0.0, 0.2, 0.6, 0.8])
    a_max = float(rng.uniform(0.5, 2.0))
    request = (1, 0.4, 0.0, 0.0, a_max, a_max)  # (segment, length, v_start, v_end, a_acc, a_dec)
    flat = form(_limit())
    plain = factory(flat, bounds)(*request)
    assert plain.ok and plain.cruise_v == pytest.approx(V_FLAT, rel=1e-6)
    # The notch midway between two of the plain profile's coarse samples, in its cruise.
    t = np.linspace(0.0, plain.profile.duration, 400)
    x, v, _, _ = plain.profile.evaluate(t)
    cruising = np.flatnonzero(np.abs(v - plain.cruise_v) < 1e-9)
    q = int(rng.choice(cruising[len(cruising) // 4: -len(cruising) // 4]))
    notch_s = 0.2 + 0.5 * (x[q] + x[q + 1])
    assert x[q + 1] - x[q] > 8 * H, "the coarse samples must be able to step over the notch"
    depth = float(rng.uniform(0.002, 0.01))
    notched = form(_limit(notch_s, depth))
    # The premise: the coarse test alone passes the plain profile, which runs over the notch.
    assert bla._under_limit_numpy(plain.profile, 0.2, notched, 400, None, False)
    assert _over(plain.profile, 0.2, notched) > 0.5 * depth

    refused = []
    dense_speed_ok = bla._dense_speed_ok

    def spied(*args):
        refused.append(not dense_speed_ok(*args))
        return not refused[-1]

    monkeypatch.setattr(bla, "_dense_speed_ok", spied)
    result = factory(notched, bounds)(*request)

    # The numpy checks refused the notch with their own dense test (the others do not call it).
    assert any(refused) == (checks == "numpy")

    assert result.ok
    assert _over(result.profile, 0.2, notched) <= 1e-9 * V_FLAT
    assert V_FLAT - depth - 1e-6 < result.cruise_v < V_FLAT
