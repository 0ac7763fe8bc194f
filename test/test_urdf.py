"""The URDF against yourdfpy, Pinocchio and the reconstructed PoE model (Table 1)."""

import numpy as np
import pytest
import yourdfpy
from scipy.linalg import expm

from toas_planner.resources import urdf_path
from toas_planner.kinematics.robot import RobotModel

D = (0.2878, 0.3498, 0.3187, 0.2940, 0.2350)
VELOCITY = (0.8, 0.8, 0.9, 0.9, 0.9, 0.9, 1.0, 1.0, 1.0)


@pytest.fixture(scope="module")
def urdf():
    return yourdfpy.URDF.load(str(urdf_path()), load_meshes=False,
                              build_collision_scene_graph=False)


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def _twist_matrix(omega, v):
    w = np.array([[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]],
                  [-omega[1], omega[0], 0]], dtype=float)
    out = np.zeros((4, 4))
    out[:3, :3] = w
    out[:3, 3] = v
    return out


def _poe_fk(q):
    """Space-frame product of exponentials from the screw axes in the URDF comment."""
    heights = np.cumsum(D)
    pose = np.eye(4)
    for i, angle in enumerate(q):
        if i % 2 == 0:  # joints 1, 3, 5, 7, 9 about z through the base axis
            omega, v = (0, 0, 1), (0, 0, 0)
        else:  # joint 2k about y at height d1 + ... + dk
            h = heights[i // 2]
            omega, v = (0, 1, 0), (-h, 0, 0)
        pose = pose @ expm(_twist_matrix(omega, v) * angle)
    m0 = np.eye(4)
    m0[2, 3] = sum(D)
    return pose @ m0


def _random_configurations(robot, n=100, seed=3):
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.position_lower, robot.position_upper, size=(n, robot.nq))


def test_joint_names_and_limits_agree(urdf, robot):
    assert tuple(urdf.actuated_joint_names) == robot.joint_names
    assert robot.joint_names == tuple(f"joint{i}" for i in range(1, 10))
    for i, name in enumerate(robot.joint_names):
        joint = urdf.joint_map[name]
        assert joint.type == "revolute"
        assert joint.limit.lower == robot.position_lower[i]
        assert joint.limit.upper == robot.position_upper[i]
        assert joint.limit.velocity == robot.velocity_limit[i]
    expected = np.array([np.pi, np.pi / 2] * 4 + [np.pi])
    np.testing.assert_array_equal(robot.position_upper, expected)
    np.testing.assert_array_equal(robot.position_lower, -expected)
    np.testing.assert_array_equal(robot.velocity_limit, VELOCITY)


def test_axes_follow_the_reconstruction(urdf):
    for i in range(1, 10):
        axis = urdf.joint_map[f"joint{i}"].axis
        np.testing.assert_array_equal(axis, (0, 0, 1) if i % 2 else (0, 1, 0))


def test_zero_configuration_is_m0(robot):
    data = robot.make_data()
    R, p = robot.fk(np.zeros(9), data)
    np.testing.assert_array_equal(R, np.eye(3))
    np.testing.assert_allclose(p, (0, 0, 1.4853), atol=1e-15)


def test_pinocchio_fk_agrees_with_yourdfpy(urdf, robot):
    data = robot.make_data()
    worst = 0.0
    for q in _random_configurations(robot):
        urdf.update_cfg(q)
        pose = urdf.get_transform("tool0", "base_link")
        R, p = robot.fk(q, data)
        worst = max(worst, np.abs(pose[:3, :3] - R).max(), np.abs(pose[:3, 3] - p).max())
    assert worst <= 1e-12


def test_pinocchio_fk_agrees_with_product_of_exponentials(robot):
    data = robot.make_data()
    for q in _random_configurations(robot, n=30, seed=4):
        R, p = robot.fk(q, data)
        pose = _poe_fk(q)
        np.testing.assert_allclose(R, pose[:3, :3], atol=1e-12)
        np.testing.assert_allclose(p, pose[:3, 3], atol=1e-12)


def test_links_have_plausible_inertia_and_geometry(urdf):
    links = [f"link{i}" for i in range(1, 10)] + ["base_link"]
    for name in links:
        link = urdf.link_map[name]
        assert link.inertial is not None and link.inertial.mass > 0, name
        eig = np.linalg.eigvalsh(link.inertial.inertia)
        assert np.all(eig > 0), name
        a, b, c = eig
        assert a + b >= c, name  # triangle inequality of principal moments
        assert link.visuals and link.collisions, name
