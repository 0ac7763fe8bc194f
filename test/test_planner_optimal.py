"""Method ``optimal``: the jerk-limited optimum, against TOAS, TOPP-RA and its own bound."""

import numpy as np
import pytest

from plan_cache import cached_plan
from toas_planner import tolerances
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.kinematics.joint_path import task_errors
from toas_planner.path.library import load_curve
from toas_planner.planner import api
from toas_planner.planner.optimal import jerk_unlimited_bound, sample_cubic_motion
from toas_planner.planner.planner_config import load_planner_defaults
from toas_planner.planner.verify import verify_samples
from toas_planner.kinematics.robot import default_tool_rotation

#: The issue's measured optima (s) and the allowed relative distance.
PAPER_CASES = {("diamond", "simulation"): 5.76, ("butterfly", "experiment"): 54.91}
SLACK = 0.005


@pytest.fixture(scope="module", params=sorted(PAPER_CASES))
def case(request):
    name, limits = request.param
    results = {m: cached_plan(name, m, limits) for m in ("optimal", "toas", "toppra")}
    return name, limits, load_curve(name), results


@pytest.mark.integration
def test_optimal_is_feasible_and_on_the_path(case):
    name, limits, curve, res = case
    r = res["optimal"]
    traj = r.trajectory
    assert r.ok, r.message
    again = verify_samples(traj.q, traj.ts, load_joint_limits(limits))
    assert again.n_violations == 0
    assert np.allclose(np.diff(traj.t), traj.ts)
    robot = api._robot()
    pos, rot = task_errors(robot, robot.make_data(), traj.q, ArcLengthPath(curve).path(traj.s, 0),
                           default_tool_rotation())
    assert pos.max() <= tolerances.PATH_POSITION_M
    assert rot.max() <= tolerances.PATH_ORIENTATION_RAD


@pytest.mark.integration
def test_optimal_meets_the_end_effector_limits_and_rests(case):
    _, limits, _, res = case
    r = res["optimal"]
    traj = r.trajectory
    ee = load_planner_defaults().end_effector[limits]
    assert np.abs(traj.sdd).max() <= ee.a_max * (1 + 1e-6)
    # sdd is piecewise linear in t with slopes <= j_max: its difference
    # quotients at the samples are bounded by j_max as well.
    assert np.abs(np.diff(traj.sdd)).max() / traj.ts <= ee.j_max * (1 + 1e-6)
    assert traj.sd[0] == pytest.approx(0.0, abs=1e-12)
    assert traj.sd[-1] == pytest.approx(0, abs=1e-9)
    assert traj.s[-1] == pytest.approx(traj.s.max()) and np.all(np.diff(traj.s) >= 0)


@pytest.mark.integration
def test_optimal_matches_the_measured_optimum_and_bounds_toas(case):
    name, limits, _, res = case
    r = res["optimal"]
    diag = r.diagnostics
    traj = r.trajectory
    assert diag.continuous_duration == pytest.approx(PAPER_CASES[(name, limits)], rel=SLACK)
    # No method under the same limits is faster (TOAS is jerk-limited too) ...
    assert traj.duration <= res["toas"].trajectory.duration * (1 + SLACK)
    # ... and no jerk-limited motion beats the jerk-unlimited TOPP-RA optimum.
    assert diag.continuous_duration >= res["toppra"].diagnostics.continuous_duration * (1 - SLACK)


@pytest.mark.integration
def test_optimal_is_no_faster_than_its_own_jerk_unlimited_bound():
    curve = load_curve("diamond")
    defaults = load_planner_defaults()
    limits = load_joint_limits("simulation")
    r = cached_plan("diamond", "optimal")
    diag = r.diagnostics
    path = ArcLengthPath(curve)
    jp = api.default_joint_path(path, "simulation")
    bound = jerk_unlimited_bound(jp.joint_path, path.length, limits,
                                 defaults.end_effector["simulation"].a_max)
    assert bound is not None
    assert bound <= diag.continuous_duration
    # The bound is TOPP-RA's problem: the two solvers agree.
    toppra = cached_plan("diamond", "toppra")
    assert bound == pytest.approx(toppra.diagnostics.continuous_duration, rel=SLACK)


def test_sampled_cubic_motion_integrates_its_speed():
    # A hand-made three-interval solution: constant jerk per interval.
    rng = np.random.default_rng(7)
    h = rng.uniform(0.05, 0.2, 3)
    a = np.array([0.0, 0.4, -0.2, 0.0])
    x = np.zeros(4)
    s = np.zeros(4)
    for k in range(3):
        x[k + 1] = x[k] + h[k] * (a[k] + a[k + 1]) / 2
        s[k + 1] = s[k] + x[k] * h[k] + h[k] ** 2 * (2 * a[k] + a[k + 1]) / 6
    m = sample_cubic_motion(s, x, a, h, s[-1], 1e-4)
    # Second source: trapezoidal integration of the sampled speed and acceleration.
    s_int = np.concatenate([[0.0], np.cumsum(0.5 * (m.sd[1:] + m.sd[:-1]) * 1e-4)])
    v_int = np.concatenate([[0.0], np.cumsum(0.5 * (m.sdd[1:] + m.sdd[:-1]) * 1e-4)])
    assert np.allclose(m.s, s_int, atol=1e-8)
    assert np.allclose(m.sd, v_int, atol=1e-8)
    assert m.s[-1] == pytest.approx(s[-1])
