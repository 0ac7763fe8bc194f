"""What a failed plan says: its status once, then where and why (``PlanResult.reason``).

Found in a hostile-client test: an unreachable pose was answered
``unreachable: path not trackable at s = 0.0000 m: unreachable: pose ...``,
the status word twice, once from the core's message and once from the
node's formatting. The message carries no status of its own; the reason
puts the status in front of it, once, for every status.
"""

import numpy as np
import pytest

from toas_planner.kinematics.joint_limits import JointLimits, load_joint_limits
from toas_planner.kinematics.joint_path import JointPath
from toas_planner.path.library import load_curve
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.planner.api import PlanRequest, PlanResult, PlanStatus, plan
from toas_planner.planner.toppra_baseline import plan_toppra

#: A line 3 m beyond the arm's reach: the IK fails at its first sample.
FAR = NurbsCurve(1, [0, 0, 1, 1], [[3.0, 0.0, 1.0], [3.0, 0.3, 1.0]], [1.0, 1.0])


def _status_words(text):
    return sum(text.count(f"{status.value}:") for status in PlanStatus)


def test_an_unreachable_pose_names_the_status_once():
    result = plan(PlanRequest(curve=FAR, method="bla"))
    assert result.status is PlanStatus.UNREACHABLE
    # As the planner node formatted it before PlanResult.reason existed.
    formatted = f"{result.status.value}: {result.message}"
    assert formatted.count("unreachable") == 1, formatted
    assert result.reason == formatted
    assert result.reason.startswith("unreachable: path not trackable at s = 0.0000 m: pose at "
                                    "s = 0.000000 m not reached: pose error "), result.reason


def test_an_ik_cause_beyond_unreachable_stays_named():
    # Joint 4 narrowed to +-0.8 rad: the IK runs out of a joint's range part
    # way along the diamond (as in test_clik.py), a cause the status alone
    # does not say.
    base = load_joint_limits("simulation")
    upper = np.array(base.position_upper)
    upper[3] = 0.8
    limits = JointLimits(base.names, -upper, upper, base.velocity, base.acceleration)
    result = plan(PlanRequest(curve=load_curve("diamond"), method="bla", limits=limits))
    assert result.status is PlanStatus.UNREACHABLE, result.reason
    assert result.reason.startswith("unreachable: path not trackable at s = "), result.reason
    assert ": joint_limit: at s = " in result.reason, result.reason
    assert _status_words(result.reason) == 1, result.reason


def test_toppra_without_a_parametrisation_leaves_the_status_to_the_reason():
    # Its message read "toppra found no parametrisation (infeasible)", and
    # the node's reply "infeasible: toppra found no parametrisation (infeasible)".
    s = np.array([0.0, 0.5, 1.0])
    joint_path = JointPath(s, np.outer(s, np.full(9, 0.1)), np.full((3, 9), 0.1),
                           np.zeros((3, 9)))
    outcome = plan_toppra(joint_path, 1.0, load_joint_limits("simulation"), 1.0, 0.005,
                          v_start=100.0)  # far above what the joints allow at the start
    assert not outcome.ok
    assert outcome.message == "toppra found no parametrisation", outcome.message


@pytest.mark.parametrize("status", list(PlanStatus))
def test_the_reason_is_the_status_then_the_message(status):
    assert PlanResult(status, "bla", "at s = 0.1 m: why").reason == \
        f"{status.value}: at s = 0.1 m: why"
    assert PlanResult(status, "bla").reason == status.value
