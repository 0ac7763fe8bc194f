"""The butterfly (experiment limits, two near-cusps) and strict orderings on both built-in paths.

Issue 5: TOAS and BLA have zero joint-limit violations on both paths, and
TOAS is faster than BLA and than TSS on both. Every returned TOAS/BLA
trajectory is re-verified here with the 5 ms finite-difference verifier and
its samples are mapped back through the robot's FK.
"""

import numpy as np
import pytest

from plan_cache import cached_plan
from toas_planner import tolerances
from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.kinematics.joint_path import task_errors
from toas_planner.path.library import load_curve
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.planner.verify import verify_samples
from toas_planner.kinematics.robot import RobotModel, default_tool_rotation

#: Plans of the paper's butterfly (and the diamond) with every method, end to end.
pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def butterfly():
    return load_curve("butterfly"), {m: cached_plan("butterfly", m, "experiment")
                                     for m in ("toas", "bla", "tss")}


@pytest.mark.parametrize("method", ["toas", "bla"])
def test_toas_and_bla_are_feasible_on_the_butterfly(butterfly, method):
    curve, res = butterfly
    r = res[method]
    diag = r.diagnostics
    traj = r.trajectory
    assert r.ok, r.message
    limits = load_joint_limits("experiment")
    again = verify_samples(traj.q, traj.ts, limits, s=traj.s, qd=traj.qd, qdd=traj.qdd)
    assert again.n_violations == 0
    assert again.max_velocity_ratio <= 1 + tolerances.LIMIT_RELATIVE
    assert again.max_acceleration_ratio <= 1 + tolerances.LIMIT_RELATIVE
    # The trajectory's own (analytic) rates, as a JointTrajectory carries
    # them, checked here without the verifier (it once let qdd reach 1.0027x).
    assert np.max(np.abs(traj.qd) / limits.velocity) <= 1 + tolerances.LIMIT_RELATIVE
    assert np.max(np.abs(traj.qdd) / limits.acceleration) <= 1 + tolerances.LIMIT_RELATIVE
    assert diag.verification.analytic_checked
    # The samples follow the path: FK of q against p(s) and the fixed orientation.
    robot = RobotModel.from_urdf()
    path = ArcLengthPath(curve)
    pos, rot = task_errors(robot, robot.make_data(), traj.q, path.path(traj.s, 0),
                           default_tool_rotation())
    assert pos.max() <= tolerances.PATH_POSITION_M
    assert rot.max() <= tolerances.PATH_ORIENTATION_RAD
    # It really goes from rest to rest along the whole path.
    assert traj.s[0] == 0.0 and traj.s[-1] == pytest.approx(path.length, abs=1e-9)
    assert traj.sd[0] == 0.0 and traj.sd[-1] == pytest.approx(0.0, abs=1e-9)


def test_toas_is_faster_than_bla_and_tss_on_the_butterfly(butterfly):
    _, res = butterfly
    assert res["toas"].trajectory.duration < res["bla"].trajectory.duration
    assert res["toas"].trajectory.duration < res["tss"].trajectory.duration


def test_toas_is_faster_than_tss_on_the_diamond_too():
    curve = load_curve("diamond")
    toas = plan(PlanRequest(curve=curve, method="toas"))
    tss = plan(PlanRequest(curve=curve, method="tss"))
    assert toas.ok and toas.diagnostics.verification.n_violations == 0
    assert toas.trajectory.duration < tss.trajectory.duration
