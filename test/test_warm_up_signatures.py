"""The compiled loops' warm-up covers the argument types a plan passes (a fresh process)."""

import json
import subprocess
import sys

import pytest

from toas_planner.scurve.tables import HAVE_NUMBA

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")

_SCRIPT = r"""
import json
from toas_planner.kinematics import compiled as joint_path_loops, compiled_clik
from toas_planner.path import compiled_nurbs
from toas_planner.planner import compiled_bla, compiled_setup, compiled_verify
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.planner.joint_constraint import warm_up
from toas_planner.path.library import load_curve
from toas_planner.path.suite import generate_suite
from toas_planner.scurve import compiled

warm_up()
modules = (compiled, joint_path_loops, compiled_clik, compiled_verify, compiled_setup,
           compiled_nurbs, compiled_bla)
def signatures():
    return {f"{m.__name__}.{name}": len(getattr(m, name).signatures)
            for m in modules for name in dir(m)
            if hasattr(getattr(m, name), "signatures")}
before = signatures()
suite = {p.name: p for p in generate_suite()}
for curve, limits, method in ((load_curve("diamond"), "simulation", "toas"),
                              (load_curve("diamond"), "simulation", "bla"),
                              (suite["random_03"].curve, suite["random_03"].limits, "toas"),
                              (suite["cusp_01"].curve, suite["cusp_01"].limits, "toas")):
    assert plan(PlanRequest(curve=curve, limits=limits, method=method)).ok
after = signatures()
print(json.dumps({"before": before, "after": after}))
"""


@pytest.mark.integration
def test_a_plan_after_the_warm_up_compiles_nothing_new():
    # The planner node warms the loops up at start-up so that its first request
    # does not compile them inside its deadline; a loop first called with other
    # argument types (memory order, read-only flags, dtypes) would.
    out = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True,
                         timeout=600, check=True)
    counts = json.loads(out.stdout.strip().splitlines()[-1])
    grew = {name: (counts["before"][name], n) for name, n in counts["after"].items()
            if n != counts["before"].get(name)}
    assert not grew, f"compiled after the warm-up (signatures before, after): {grew}"
    assert counts["before"]["toas_planner.kinematics.compiled_clik.track_loop"] >= 1
    assert counts["before"]["toas_planner.planner.compiled_verify.clean_maxima_loop"] >= 1
    assert counts["before"]["toas_planner.planner.compiled_setup.subdivide_loop"] >= 1
    assert counts["before"]["toas_planner.scurve.compiled.sample_chain_loop"] >= 1
    assert counts["before"]["toas_planner.path.compiled_nurbs.speed_terms_loop"] >= 1
    assert counts["before"]["toas_planner.planner.compiled_bla.bla_plan_loop"] >= 1
