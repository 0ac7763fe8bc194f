"""CLIK along paths: convergence, joint limits, failures reported with their arc length."""

import re

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from toas_planner import tolerances
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.kinematics.clik import ClikOptions, ClikStatus, solve_pose, track_path
from toas_planner.kinematics.joint_limits import JointLimits, load_joint_limits
from toas_planner.path.library import BUILTIN_PATHS, load_curve
from toas_planner.kinematics.robot import RobotModel, default_tool_rotation

D = (0.2878, 0.3498, 0.3187, 0.2940, 0.2350)
DIAMOND_START = np.array([0.70, -0.15, 1.00])


class LinePath:
    """p(s) = start + s * direction (unit), closed form."""

    def __init__(self, start, direction, length):
        self.start = np.asarray(start, dtype=float)
        self.direction = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        self.length = float(length)

    def path(self, s, order=0):
        s = np.atleast_1d(np.asarray(s, dtype=float))[:, None]
        if order == 0:
            return self.start + s * self.direction
        if order == 1:
            return np.repeat(self.direction[None], len(s), axis=0)
        return np.zeros((len(s), 3))


class CirclePath:
    """Circle of radius r in the plane x = x0, starting at its top, closed form."""

    def __init__(self, centre, radius):
        self.centre = np.asarray(centre, dtype=float)
        self.radius = float(radius)
        self.length = 2 * np.pi * radius

    def path(self, s, order=0):
        a = np.atleast_1d(np.asarray(s, dtype=float)) / self.radius
        zeros = np.zeros_like(a)
        if order == 0:
            return self.centre + self.radius * np.stack([zeros, np.sin(a), np.cos(a)], axis=1)
        if order == 1:
            return np.stack([zeros, np.cos(a), -np.sin(a)], axis=1)
        return np.stack([zeros, -np.sin(a), -np.cos(a)], axis=1) / self.radius


class JumpPath(LinePath):
    """A reachable line whose points beyond s_jump are moved 3 m further along +x."""

    def __init__(self, s_jump):
        super().__init__(DIAMOND_START, (0, 1, 0), 0.1)
        self.s_jump = s_jump

    def path(self, s, order=0):
        out = super().path(s, order)
        if order == 0:
            far = np.atleast_1d(s) >= self.s_jump
            out[far, 0] += 3.0
        return out


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def _pose_errors(robot, q, positions, R_target):
    """Independent recomputation: FK of every sample against its target."""
    data = robot.make_data()
    errors = []
    for qk, pk in zip(q, positions):
        R, p = robot.fk(qk, data)
        errors.append(np.linalg.norm(np.r_[pk - p, pin.log3(R_target @ R.T)]))
    return np.array(errors)


def _assert_tracked(robot, path, result, R_target):
    assert result.ok, result.message
    assert result.failed_s is None
    errors = _pose_errors(robot, result.q, path.path(result.s, 0), R_target)
    assert errors.max() <= tolerances.IK_POSE
    np.testing.assert_allclose(result.residual, errors, atol=1e-15)
    assert np.all(result.q > robot.position_lower) and np.all(result.q < robot.position_upper)


def _check_differential_kinematics(robot, path, result, R_target, stride=7):
    """J q' = (p', 0) and J q'' + J' q' = (p'', 0) at the nodes."""
    data = robot.make_data()
    tangents = path.path(result.s, 1)
    curvatures = path.path(result.s, 2)
    for k in range(0, len(result.s), stride):
        q, dq, ddq = result.q[k], result.dq_ds[k], result.d2q_ds2[k]
        J = robot.jacobian(q, data)
        dJ = robot.jacobian_derivative(q, dq, data)
        np.testing.assert_allclose(J @ dq, np.r_[tangents[k], 0, 0, 0], atol=1e-10)
        np.testing.assert_allclose(J @ ddq + dJ @ dq, np.r_[curvatures[k], 0, 0, 0],
                                   atol=1e-8 * max(1.0, np.abs(ddq).max()))


def test_circle_in_the_drawing_plane(robot):
    path = CirclePath((0.70, 0.0, 0.90), 0.12)
    s = np.arange(0.0, path.length, 1e-3)
    R = default_tool_rotation()
    result = track_path(robot, path, s, R)
    _assert_tracked(robot, path, result, R)
    _check_differential_kinematics(robot, path, result, R)
    # q' against finite differences of the converged IK samples themselves.
    h = s[1] - s[0]
    fd = (result.q[2:] - result.q[:-2]) / (2 * h)
    np.testing.assert_allclose(result.dq_ds[1:-1], fd, atol=1e-4 * np.abs(fd).max())
    fd2 = (result.dq_ds[2:] - result.dq_ds[:-2]) / (2 * h)
    np.testing.assert_allclose(result.d2q_ds2[1:-1], fd2, atol=1e-3 * np.abs(fd2).max())


@pytest.mark.parametrize("name", BUILTIN_PATHS)
def test_builtin_paths_converge_everywhere_at_1mm(robot, name):
    path = ArcLengthPath(load_curve(name))
    s = np.linspace(0.0, path.length, int(np.ceil(path.length / 1e-3)) + 1)
    assert np.diff(s).max() <= 1e-3
    R = default_tool_rotation()
    result = track_path(robot, path, s, R)
    _assert_tracked(robot, path, result, R)
    assert len(result.s) == len(s)
    _check_differential_kinematics(robot, path, result, R, stride=11)
    # No branch jumps: successive samples stay close (1 mm of path).
    assert np.abs(np.diff(result.q, axis=0)).max() < 0.05


def test_other_orientation_and_start_configuration(robot):
    # Tool z along +x, rolled by 30 degrees about it, started from the home posture.
    roll = pin.exp3(np.array([np.pi / 6, 0, 0]))
    R = roll @ default_tool_rotation()
    path = LinePath(DIAMOND_START, (0, 1, -1), 0.2)
    s = np.linspace(0, path.length, 201)
    result = track_path(robot, path, s, R, q_start=robot.home_configuration())
    _assert_tracked(robot, path, result, R)


def test_line_leaving_the_workspace_fails_at_its_boundary(robot):
    path = LinePath(DIAMOND_START, (1, 0, 0), 0.5)
    s = np.linspace(0, path.length, 501)
    result = track_path(robot, path, s)
    assert not result.ok
    assert result.status in (ClikStatus.UNREACHABLE, ClikStatus.SINGULAR)
    # Boundary: the wrist (d5 behind the tool) at full reach d2+d3+d4 from joint 2.
    wrist = DIAMOND_START - np.array([D[4], 0, 0]) - np.array([0, 0, D[0]])
    reach = sum(D[1:4])
    s_boundary = np.sqrt(reach ** 2 - wrist[1] ** 2 - wrist[2] ** 2) - wrist[0]
    assert s_boundary - 2e-3 <= result.failed_s <= s_boundary + 1e-3
    assert result.failed_s == s[len(result.s)]
    assert f"{result.failed_s:.6f}" in result.message
    # Everything returned before the failure is a valid configuration.
    _assert_tracked(robot, path, _as_success(result), default_tool_rotation())


def _as_success(result):
    from dataclasses import replace
    return replace(result, status=ClikStatus.SUCCESS, failed_s=None)


def test_target_3m_away_is_reported_at_its_arc_length(robot):
    path = JumpPath(s_jump=0.0405)
    s = np.linspace(0, path.length, 101)
    result = track_path(robot, path, s)
    assert result.status is ClikStatus.UNREACHABLE
    assert result.failed_s == pytest.approx(0.041, abs=1e-12)
    # Best reachable point is >= |target| - reach from the base.
    target = DIAMOND_START + np.array([3.0, 0.041, 0])
    assert result.failed_residual >= np.linalg.norm(target) - sum(D) - 0.3
    assert len(result.s) == 41 and result.s[-1] < path.s_jump
    _assert_tracked(robot, path, _as_success(result), default_tool_rotation())


def test_unreachable_first_sample(robot):
    path = LinePath(DIAMOND_START + np.array([3.0, 0, 0]), (0, 1, 0), 0.1)
    result = track_path(robot, path, [0.0, 0.05])
    assert result.status is ClikStatus.UNREACHABLE
    assert result.failed_s == 0.0
    assert result.q.shape == (0, 9)
    assert result.failed_residual > 1.0


def test_joint_limit_is_reported(robot):
    # With joint 4 narrowed to +-0.8 rad the null space shifts the fold of the arm onto the
    # other pitch joints until one of them runs out of range on the diamond's lower half.
    base = load_joint_limits("simulation", robot)
    upper = np.array(base.position_upper)
    upper[3] = 0.8
    limits = JointLimits(base.names, -upper, upper, base.velocity, base.acceleration)
    path = ArcLengthPath(load_curve("diamond"))
    s = np.linspace(0.0, path.length, 1388)
    result = track_path(robot, path, s, limits=limits)
    assert result.status is ClikStatus.JOINT_LIMIT, result.message
    assert 0 < result.failed_s < path.length
    assert result.failed_s == s[len(result.s)]
    assert re.search(r"joint \d = -?[0-9.]+ rad is outside", result.message)
    assert np.all(result.q > -upper) and np.all(result.q < upper)


@settings(derandomize=True, max_examples=30, deadline=None)
@given(a=st.floats(-1, 1), b=st.floats(-1, 1))
def test_solve_pose_inside_the_diamond_region(robot, a, b):
    # The diamond's corners are (+-0.3, 0.9) and (0, 0.9 +- 0.2) in the plane x = 0.70 m.
    assume(abs(a) + abs(b) <= 1)
    target = np.array([0.70, 0.3 * a, 0.9 + 0.2 * b])
    sol = solve_pose(robot, target)
    assert sol.ok, sol.message
    R, p = robot.fk(sol.q, robot.make_data())
    err = np.r_[target - p, pin.log3(default_tool_rotation() @ R.T)]
    assert np.linalg.norm(err) <= tolerances.IK_POSE
    assert np.all(np.abs(sol.q) < robot.position_upper)


@settings(derandomize=True, max_examples=15, deadline=None)
@given(angle=st.floats(-np.pi, np.pi), excess=st.floats(0.005, 2.0))
def test_solve_pose_beyond_the_wrist_reach_is_unreachable(robot, angle, excess):
    # Geometry: with the tool along +x the wrist (joint 8) sits d5 behind the tool and must
    # lie within d2 + d3 + d4 of joint 2; place it beyond that sphere, in the plane x = 0.465.
    reach = sum(D[1:4])
    wrist_x = 0.70 - D[4]
    radius = np.sqrt((reach + excess) ** 2 - wrist_x ** 2)
    target = np.array([0.70, radius * np.cos(angle), D[0] + radius * np.sin(angle)])
    sol = solve_pose(robot, target)
    assert sol.status is ClikStatus.UNREACHABLE
    assert sol.residual > 1e-6
    # Even giving up the orientation, the tool is within d2 + ... + d5 of joint 2.
    position_bound = np.linalg.norm(target - np.array([0, 0, D[0]])) - sum(D[1:])
    assert sol.residual >= position_bound - 1e-9
    assert f"{sol.residual:.3g}" in sol.message


@pytest.mark.parametrize("kwargs, message", [
    (dict(s=[0.0, 0.2, 0.1]), r"s must be strictly increasing: s\[2\]"),
    (dict(s=[0.0, 5.0]), r"s must lie in \[0, path.length"),
    (dict(s=[]), "s must be a non-empty 1-D array"),
    (dict(R_target=np.ones((3, 3))), "R_target must be a rotation matrix"),
    (dict(q_start=np.zeros(7)), r"q_start must have shape \(9,\)"),
    (dict(options="fast"), "options must be a ClikOptions"),
])
def test_bad_input_is_a_value_error_naming_the_field(robot, kwargs, message):
    path = LinePath(DIAMOND_START, (0, 1, 0), 0.3)
    args = dict(s=[0.0, 0.1])
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        track_path(robot, path, **args)


def test_options_validate_fields():
    with pytest.raises(ValueError, match="tolerance must be finite and > 0"):
        ClikOptions(tolerance=0.0)
    with pytest.raises(ValueError, match="max_iterations must be an integer >= 1"):
        ClikOptions(max_iterations=0)
    with pytest.raises(ValueError, match="null_space_gain must be finite and >= 0"):
        ClikOptions(null_space_gain=-1.0)


def test_result_arrays_are_read_only(robot):
    path = LinePath(DIAMOND_START, (0, 1, 0), 0.01)
    result = track_path(robot, path, np.linspace(0, 0.01, 11))
    assert result.ok
    for name in ("s", "q", "dq_ds", "d2q_ds2", "residual"):
        assert not getattr(result, name).flags.writeable


def test_start_outside_narrowed_limits_is_reported_at_s0(robot):
    base = load_joint_limits("simulation", robot)
    upper = np.array(base.position_upper)
    upper[3] = 0.5  # home has joint 4 at 0.567 rad
    limits = JointLimits(base.names, -upper, upper, base.velocity, base.acceleration)
    path = LinePath(DIAMOND_START, (0, 1, 0), 0.002)
    result = track_path(robot, path, [0.0, 0.001, 0.002], limits=limits)
    assert result.status is ClikStatus.JOINT_LIMIT
    assert result.failed_s == 0.0 and len(result.s) == 0
    assert "joint 4" in result.message
