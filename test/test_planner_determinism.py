"""Same request and seed -> the same trajectory, bit for bit.

Within one process (the TOAS segment memo and the module caches warm), in a
fresh process (other hash seed, cold caches, the compiled loop loaded from
numba's disk cache) and with the numpy reference of the joint constraint
instead of the compiled loop.
"""

import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

from toas_planner.path.nurbs import NurbsCurve
from toas_planner.planner import joint_constraint
from toas_planner.planner.api import PlanRequest, plan

#: (part of the PlanResult, field) of every array compared.
ARRAYS = tuple([("trajectory", name) for name in ("t", "s", "sd", "sdd", "q", "qd", "qdd")]
               + [("diagnostics", "segment_boundaries_s"), ("diagnostics", "vlc_used")])


def _array(result, part, name):
    return getattr(getattr(result, part), name)


def _curve(seed=4):
    # A short planar cubic in the diamond's plane (reachable, as in test_planner_plan).
    rng = np.random.default_rng(seed)
    n = 6
    y = np.cumsum(rng.uniform(0.03, 0.06, n)) - 0.15
    z = 0.9 + rng.uniform(-0.06, 0.06, n)
    points = np.column_stack([np.full(n, 0.7), y, z])
    knots = np.concatenate([[0.0] * 4, [0.4, 0.7], [1.0] * 4])
    return NurbsCurve(3, knots, points, rng.uniform(0.8, 1.2, n))


def _digest(result):
    h = hashlib.sha256()
    for part, name in ARRAYS:
        h.update(np.ascontiguousarray(_array(result, part, name), dtype=float).tobytes())
    return h.hexdigest()


_CHILD = """
import hashlib, sys
import numpy as np
sys.path.insert(0, {test_dir!r})
from test_planner_determinism import _curve, _digest
from toas_planner.planner.api import PlanRequest, plan
r = plan(PlanRequest(curve=_curve(), seed={seed}))
print(r.status.value, _digest(r))
"""


@pytest.fixture(scope="module")
def first():
    result = plan(PlanRequest(curve=_curve(), seed=3))
    assert result.ok, result.message
    return result


def test_planning_twice_in_one_process_gives_the_same_bits(first):
    again = plan(PlanRequest(curve=_curve(), seed=3))
    for part, name in ARRAYS:
        a, b = _array(first, part, name), _array(again, part, name)
        assert a.shape == b.shape and np.array_equal(a, b), name
    assert again.trajectory.duration == first.trajectory.duration
    assert again.diagnostics.repair_iterations == first.diagnostics.repair_iterations


@pytest.mark.system
def test_a_fresh_process_plans_the_same_bits(first):
    env = dict(os.environ, PYTHONHASHSEED="12345")
    code = _CHILD.format(test_dir=os.path.dirname(__file__), seed=3)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=600, check=True).stdout.split()
    assert out == ["success", _digest(first)]


def test_the_numpy_constraint_plans_the_same_bits_as_the_compiled_one(first, monkeypatch):
    assert joint_constraint.HAVE_NUMBA
    monkeypatch.setattr(joint_constraint, "HAVE_NUMBA", False)
    reference = plan(PlanRequest(curve=_curve(), seed=3))
    assert _digest(reference) == _digest(first)
