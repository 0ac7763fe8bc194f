"""End-to-end planner: feasibility, path following, baselines, bad requests."""

import numpy as np
import pytest

from plan_cache import cached_plan
from toas_planner import tolerances
from toas_planner.kinematics.joint_path import task_errors
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.path.library import load_curve
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.planner_config import EndEffectorLimits
from toas_planner.planner.verify import verify_samples
from toas_planner.kinematics.robot import RobotModel, default_tool_rotation
from toas_planner.path.arc_length import ArcLengthPath


@pytest.fixture(scope="module")
def diamond():
    return load_curve("diamond"), {m: cached_plan("diamond", m)
                                   for m in ("toas", "bla", "tss", "tmp", "toppra")}


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def _random_curve(seed):
    # A short planar degree-3 NURBS in the diamond's plane (x = 0.7 m), inside
    # the workspace the diamond already proves reachable.
    rng = np.random.default_rng(seed)
    n = 5
    y = np.cumsum(rng.uniform(0.03, 0.06, n)) - 0.12
    z = 0.9 + rng.uniform(-0.06, 0.06, n)
    points = np.column_stack([np.full(n, 0.7), y, z])
    knots = np.concatenate([[0.0] * 4, [0.5], [1.0] * 4])
    return NurbsCurve(3, knots, points, rng.uniform(0.8, 1.2, n))


def test_toas_and_bla_have_zero_violations_on_the_diamond(diamond):
    _, res = diamond
    for method in ("toas", "bla"):
        r = res[method]
        diag = r.diagnostics
        traj = r.trajectory
        assert r.ok, (method, r.message)
        assert diag.verification.n_violations == 0
        assert diag.max_velocity_ratio <= 1 + tolerances.LIMIT_RELATIVE
        assert diag.max_acceleration_ratio <= 1 + tolerances.LIMIT_RELATIVE
        # independent re-check of the returned samples with the verifier
        lim = diag.verification
        again = verify_samples(traj.q, traj.ts, _limits())
        assert again.n_violations == 0 and again.max_velocity_ratio == lim.max_velocity_ratio


def _limits():
    from toas_planner.kinematics.joint_limits import load_joint_limits
    return load_joint_limits("simulation")


def test_toas_is_faster_than_bla_and_than_any_feasible_tss(diamond):
    _, res = diamond
    assert res["toas"].trajectory.duration < res["bla"].trajectory.duration
    # TSS only respects end-effector limits; it may only beat TOAS by
    # violating joint limits (it does on this robot -- reported, not hidden).
    tss = res["tss"]
    assert (tss.trajectory.duration > res["toas"].trajectory.duration
            or tss.diagnostics.verification.n_violations > 0)
    assert tss.status in (PlanStatus.SUCCESS, PlanStatus.LIMITS_VIOLATED)
    assert (tss.status is PlanStatus.SUCCESS) == (tss.diagnostics.verification.n_violations == 0)


def test_tmp_matches_the_chosen_end_effector_limits(diamond):
    # The documented choice: the diamond's TMP lasts about the paper's 7.030 s.
    _, res = diamond
    assert res["tmp"].trajectory.duration == pytest.approx(7.03, abs=0.01)


def test_every_method_follows_the_path(diamond, robot):
    curve, res = diamond
    path = ArcLengthPath(curve)
    data = robot.make_data()
    for method, r in res.items():
        traj = r.trajectory
        assert traj.t.size > 100, method
        pos, rot = task_errors(robot, data, traj.q, path.path(traj.s, 0), default_tool_rotation())
        assert pos.max() <= tolerances.PATH_POSITION_M, method
        assert rot.max() <= tolerances.PATH_ORIENTATION_RAD, method


def test_samples_are_5ms_and_consistent(diamond):
    _, res = diamond
    r = res["toas"]
    diag = r.diagnostics
    traj = r.trajectory
    assert np.allclose(np.diff(traj.t), 0.005)
    assert traj.s[0] == 0.0 and traj.s[-1] == pytest.approx(diag.vlc_s[-1])
    assert np.all(np.diff(traj.s) >= -1e-12)
    # analytic qd against central differences of q (independent of the chain rule)
    fd = (traj.q[2:] - traj.q[:-2]) / (2 * traj.ts)
    assert np.max(np.abs(fd - traj.qd[1:-1])) < 2e-3
    assert diag.segments >= 2 and diag.segment_boundaries_s.size == diag.segments + 1
    assert set(diag.stage_times) == {"ik", "tmp", "vlc", "segmentation", "woa", "output"}
    for a in (traj.t, traj.s, traj.q, traj.qd, traj.qdd, diag.vlc_v):
        assert not a.flags.writeable


@pytest.mark.parametrize("seed", [3, 11])
def test_random_paths_are_feasible_for_toas_and_bla(seed):
    curve = _random_curve(seed)
    for method in ("toas", "bla"):
        r = plan(PlanRequest(curve=curve, method=method, seed=seed))
        diag = r.diagnostics
        assert r.ok, (seed, method, r.message)
        assert diag.verification.n_violations == 0


def test_plan_is_deterministic_for_a_fixed_seed():
    curve = _random_curve(5)
    a = plan(PlanRequest(curve=curve, method="toas", seed=7))
    b = plan(PlanRequest(curve=curve, method="toas", seed=7))
    assert a.ok and b.ok
    assert a.trajectory.duration == b.trajectory.duration
    assert np.array_equal(a.trajectory.q, b.trajectory.q)
    assert np.array_equal(a.trajectory.s, b.trajectory.s)


def test_unreachable_path_fails_with_where():
    far = NurbsCurve(1, [0, 0, 1, 1], [[3.0, 0.0, 1.0], [3.0, 0.3, 1.0]], [1.0, 1.0])
    r = plan(PlanRequest(curve=far, method="toas"))
    traj = r.trajectory
    assert r.status is PlanStatus.UNREACHABLE and not r.ok
    assert "s = " in r.message
    assert traj.t.size == 0


@pytest.mark.parametrize("kwargs,field", [
    (dict(method="fastest"), "method"),
    (dict(v_start=-0.1), "v_start"),
    (dict(ts=0.0), "ts"),
    (dict(limits="moon"), "limits"),
    (dict(seed=-1), "seed"),
    (dict(orientation=np.eye(3) * 2), "orientation"),
    (dict(q_start=[0.0] * 3), "q_start"),
])
def test_bad_requests_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        PlanRequest(curve=load_curve("diamond"), **kwargs)


def test_request_needs_exactly_one_path():
    with pytest.raises(ValueError, match="curve"):
        PlanRequest()


@pytest.mark.parametrize("name", ["v_max", "a_max", "j_max"])
def test_non_positive_end_effector_limits_are_rejected(name):
    values = dict(v_max=0.2, a_max=1.0, j_max=10.0)
    values[name] = 0.0
    with pytest.raises(ValueError, match=name):
        EndEffectorLimits(**values)


def test_start_speed_above_v_max_is_rejected():
    with pytest.raises(ValueError, match="v_start"):
        plan(PlanRequest(curve=load_curve("diamond"), v_start=5.0))


def test_request_robot_is_the_model_planned_with():
    from toas_planner.kinematics.robot import RobotModel

    robot = RobotModel.from_urdf()
    result = plan(PlanRequest(curve=load_curve("diamond"), method="tmp", robot=robot))
    assert result.trajectory.joint_names == tuple(robot.joint_names)
    with pytest.raises(ValueError, match="robot must be a RobotModel"):
        PlanRequest(curve=load_curve("diamond"), robot="toas_9dof.urdf")
