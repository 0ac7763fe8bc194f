"""Joint limit sets: values of Eq. (40) and Section 5, validation of bad input."""

import numpy as np
import pytest

from toas_planner.kinematics.joint_limits import LIMIT_SETS, JointLimits, load_joint_limits
from toas_planner.kinematics.robot import RobotModel


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def test_simulation_set_is_equation_40(robot):
    limits = load_joint_limits("simulation", robot)
    assert limits.names == robot.joint_names
    np.testing.assert_array_equal(limits.position_upper, [np.pi, np.pi / 2] * 4 + [np.pi])
    np.testing.assert_array_equal(limits.position_lower, -limits.position_upper)
    np.testing.assert_array_equal(limits.velocity, [0.8, 0.8, 0.9, 0.9, 0.9, 0.9, 1, 1, 1])
    np.testing.assert_array_equal(limits.acceleration, [2, 2, 3, 3, 3, 3, 5, 5, 5])
    # The URDF velocity limits are the simulation set.
    np.testing.assert_array_equal(limits.velocity, robot.velocity_limit)
    assert not limits.velocity.flags.writeable


def test_experiment_set_is_section_5(robot):
    limits = load_joint_limits("experiment", robot)
    np.testing.assert_array_equal(limits.velocity, np.full(9, 0.1))
    np.testing.assert_array_equal(limits.acceleration, np.full(9, 0.5))
    assert set(LIMIT_SETS) == {"simulation", "experiment"}


def test_unknown_set_names_the_choices(robot):
    with pytest.raises(ValueError, match="limits set 'fast' unknown"):
        load_joint_limits("fast", robot)


def _valid_kwargs():
    return dict(names=("a", "b"), position_lower=[-1, -1], position_upper=[1, 1],
                velocity=[1, 1], acceleration=[2, 2])


@pytest.mark.parametrize("field, value, message", [
    ("velocity", [1, -1.0], r"velocity\[1\] must be > 0, got -1.0"),
    ("acceleration", [0, 1], r"acceleration\[0\] must be > 0"),
    ("position_upper", [1, -2], r"position_lower\[1\] = -1.0 must be < position_upper\[1\]"),
    ("velocity", [1, 1, 1], r"velocity must have shape \(2,\)"),
    ("position_lower", [np.nan, 0], r"position_lower\[0\] must be finite"),
    ("names", ("a", "a"), "names must be unique"),
])
def test_joint_limits_validate_fields(field, value, message):
    kwargs = _valid_kwargs()
    kwargs[field] = value
    with pytest.raises(ValueError, match=message):
        JointLimits(**kwargs)


def test_malformed_file_names_the_field(robot, tmp_path):
    bad = tmp_path / "limits.yaml"
    names = ", ".join(robot.joint_names)
    bad.write_text(f"joint_names: [{names}]\nsets:\n  simulation:\n"
                   "    velocity: [1, 1, 1, 1, 1, 1, 1, 1, -1]\n"
                   "    acceleration: [1, 1, 1, 1, 1, 1, 1, 1, 1]\n")
    with pytest.raises(ValueError, match=r"sets.simulation: velocity\[8\] must be > 0"):
        load_joint_limits("simulation", robot, file=bad)
    bad.write_text("joint_names: [a, b]\nsets: {simulation: {}}\n")
    with pytest.raises(ValueError, match="do not match the URDF joints"):
        load_joint_limits("simulation", robot, file=bad)
    bad.write_text(f"joint_names: [{names}]\nsets:\n  simulation:\n    velocity: [1]\n")
    with pytest.raises(ValueError, match="sets.simulation.acceleration is missing"):
        load_joint_limits("simulation", robot, file=bad)
