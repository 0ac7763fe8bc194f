"""RobotModel: Jacobians against finite differences, home configuration, input checks."""

import numpy as np
import pinocchio as pin
import pytest

from toas_planner import tolerances
from toas_planner.kinematics.clik import ClikOptions, optimal_configuration
from toas_planner.path.library import load_curve
from toas_planner.kinematics.robot import HOME_CONFIGURATION, RobotModel, default_tool_rotation


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def _configurations(robot, n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.9 * robot.position_lower, 0.9 * robot.position_upper, (n, robot.nq))


def test_jacobian_matches_central_differences(robot):
    data = robot.make_data()
    eps = 1e-6
    for q in _configurations(robot, 20, seed=11):
        J = robot.jacobian(q, data)
        assert J.shape == (6, 9)
        fd = np.empty((6, 9))
        for i in range(9):
            dq = np.zeros(9)
            dq[i] = eps
            R_plus, p_plus = robot.fk(q + dq, data)
            R_minus, p_minus = robot.fk(q - dq, data)
            fd[:3, i] = (p_plus - p_minus) / (2 * eps)
            fd[3:, i] = pin.log3(R_plus @ R_minus.T) / (2 * eps)  # world-frame angular rate
        np.testing.assert_allclose(J, fd, atol=1e-8)


def test_jacobian_derivative_matches_central_differences(robot):
    data = robot.make_data()
    eps = 1e-6
    rng = np.random.default_rng(12)
    for q in _configurations(robot, 10, seed=13):
        v = rng.normal(size=9)
        dJ = robot.jacobian_derivative(q, v, data)
        fd = (robot.jacobian(q + eps * v, data) - robot.jacobian(q - eps * v, data)) / (2 * eps)
        np.testing.assert_allclose(dJ, fd, atol=1e-7)


def test_default_tool_rotation_points_z_along_base_x():
    R = default_tool_rotation()
    np.testing.assert_array_equal(R[:, 2], (1, 0, 0))
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=0)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert not R.flags.writeable


def test_home_reaches_diamond_start_with_default_orientation(robot):
    home = robot.home_configuration()
    assert not home.flags.writeable
    start = load_curve("diamond").evaluate(0.0)
    R, p = robot.fk(home, robot.make_data())
    assert np.linalg.norm(p - start) <= 1e-12
    assert np.linalg.norm(pin.log3(default_tool_rotation() @ R.T)) <= 1e-12
    ratio = np.abs(home) / robot.position_upper
    assert ratio.max() < 0.4  # well inside every limit


def test_home_is_the_joint_limit_optimum_rederived(robot):
    # Independent start: the planar posture with the four pitch joints sharing pi/2.
    planar = np.array([0, 1, 0, 1, 0, 1, 0, 1, 0]) * np.pi / 8
    start = load_curve("diamond").evaluate(0.0)
    sol = optimal_configuration(robot, start, q_start=planar,
                                options=ClikOptions(max_iterations=20000))
    assert sol.ok, sol.message
    np.testing.assert_allclose(sol.q, HOME_CONFIGURATION, atol=1e-8)
    # The null-space projection of grad H vanishes at home: H is stationary on the self-motion.
    data = robot.make_data()
    J = robot.jacobian(robot.home_configuration(), data)
    grad = robot.home_configuration() / robot.position_upper ** 2
    projected = grad - np.linalg.pinv(J) @ (J @ grad)
    assert np.abs(projected).max() < 1e-9
    assert sol.residual <= tolerances.IK_POSE


def test_bad_configuration_is_a_value_error_naming_the_field(robot):
    data = robot.make_data()
    with pytest.raises(ValueError, match=r"q must have shape \(9,\)"):
        robot.fk(np.zeros(8), data)
    q = np.zeros(9)
    q[4] = np.nan
    with pytest.raises(ValueError, match=r"q\[4\] must be finite"):
        robot.jacobian(q, data)
    with pytest.raises(ValueError, match=r"v must have shape"):
        robot.jacobian_derivative(np.zeros(9), np.zeros(3), data)


def test_unknown_tool_frame_is_rejected():
    with pytest.raises(ValueError, match="tool_frame 'flange'"):
        RobotModel.from_urdf(tool_frame="flange")


def test_model_is_shared_data_is_per_call(robot):
    a, b = robot.make_data(), robot.make_data()
    q1, q2 = _configurations(robot, 2, seed=14)
    R1, p1 = robot.fk(q1, a)
    robot.fk(q2, b)
    R1_again, p1_again = robot.fk(q1, a)
    np.testing.assert_array_equal(p1, p1_again)
    assert robot.nq == 9 and len(robot.joint_names) == 9
