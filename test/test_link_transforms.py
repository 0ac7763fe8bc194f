"""Link transforms (TF) and the path display against independent references.

References: a naive URDF walk (origin xyz/rpy then the joint's axis rotation,
scipy's rotations, no Pinocchio) for every link transform, RobotModel.fk for
the composed chain, scipy for the quaternions.
"""

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toas_planner.kinematics.link_transforms import (LinkTransform, LinkTree, compose,
                                                     quaternions_xyzw, urdf_edges)
from toas_planner.planner.path_display import path_display, speed_colour
from toas_planner.resources import urdf_path
from toas_planner.kinematics.robot import RobotModel


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


@pytest.fixture(scope="module")
def tree(robot):
    return LinkTree.from_urdf_file(robot, urdf_path())


def _configurations(robot, n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.position_lower, robot.position_upper, (n, robot.nq))


def _naive_transforms(q_by_joint):
    """parent -> child transforms straight from the URDF text (no Pinocchio)."""
    root = ET.parse(str(urdf_path())).getroot()
    out = {}
    for joint in root.iter("joint"):
        origin = joint.find("origin")
        xyz = np.array([float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None
                                           else "0 0 0").split()])
        rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None
                                  else "0 0 0").split()]
        rotation = Rotation.from_euler("xyz", rpy).as_matrix()
        if joint.get("type") == "revolute":
            axis = np.array([float(v) for v in joint.find("axis").get("xyz").split()])
            rotation = rotation @ Rotation.from_rotvec(axis * q_by_joint[joint.get("name")]) \
                .as_matrix()
        out[joint.find("child").get("link")] = (joint.find("parent").get("link"), rotation, xyz)
    return out


def test_tree_of_the_urdf(tree, robot):
    assert tree.base_frame == "base_link"
    assert tree.chain == ("base_link",) + tuple(f"link{i}" for i in range(1, 10)) + ("tool0",)
    assert tree.moving_joint_names == robot.joint_names
    static = tree.static_transforms()
    assert [(t.parent, t.child) for t in static] == [("link9", "tool0")]
    np.testing.assert_allclose(static[0].rotation, np.eye(3), atol=1e-15)


def test_every_transform_matches_a_naive_urdf_walk(tree, robot):
    data = robot.make_data()
    for q in _configurations(robot, 25, seed=3):
        naive = _naive_transforms(dict(zip(robot.joint_names, q)))
        for t in tree.moving_transforms(q, data) + tree.static_transforms():
            parent, rotation, xyz = naive[t.child]
            assert t.parent == parent
            np.testing.assert_allclose(t.rotation, rotation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(t.translation, xyz, rtol=0, atol=1e-12)


def test_composed_chain_is_the_tool_pose_and_fast_path_agrees(tree, robot):
    data = robot.make_data()
    for q in _configurations(robot, 25, seed=5):
        moving = tree.moving_transforms(q, data)
        rotation, position = compose(moving + tree.static_transforms(), "base_link", "tool0")
        r_fk, p_fk = robot.fk(q, data)
        np.testing.assert_allclose(position, p_fk, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rotation, r_fk, rtol=0, atol=1e-12)
        poses = tree.moving_poses(q, data)
        assert poses.shape == (9, 7)
        for pose, t in zip(poses, moving):
            np.testing.assert_allclose(pose[:3], t.translation, rtol=0, atol=1e-15)
            np.testing.assert_allclose(Rotation.from_quat(pose[3:]).as_matrix(), t.rotation,
                                       rtol=0, atol=1e-12)
        positions = tree.link_positions(q, data)
        assert positions.shape == (11, 3)
        np.testing.assert_allclose(positions[0], 0.0, atol=1e-15)
        np.testing.assert_allclose(positions[-1], p_fk, rtol=0, atol=1e-12)


def test_quaternions_match_scipy_including_half_turns():
    rotations = Rotation.random(500, random_state=17).as_matrix()
    half_turns = Rotation.from_rotvec(np.pi * np.array(
        [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0] / np.sqrt(2)])).as_matrix()
    matrices = np.concatenate([rotations, half_turns, np.eye(3)[None]])
    ours = quaternions_xyzw(matrices)
    assert np.all(ours[:, 3] >= 0.0)
    # q and -q are one rotation: compare the rotations they give.
    np.testing.assert_allclose(Rotation.from_quat(ours).as_matrix(), matrices, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(ours, axis=1), 1.0, atol=1e-15)


def test_compose_and_inputs_fail_loudly(tree, robot):
    data = robot.make_data()
    with pytest.raises(ValueError, match="reaches 'tool0'"):
        compose(tree.moving_transforms(robot.home_configuration(), data), "base_link", "tool0")
    loop = [LinkTransform("a", "b", np.eye(3), np.zeros(3)),
            LinkTransform("b", "a", np.eye(3), np.zeros(3))]
    with pytest.raises(ValueError, match="loop"):
        compose(loop, "base_link", "a")
    with pytest.raises(ValueError, match=r"q must have shape \(9,\)"):
        tree.moving_transforms(np.zeros(8), data)
    with pytest.raises(ValueError, match="not valid XML"):
        urdf_edges("<robot")
    with pytest.raises(ValueError, match="must be <robot>"):
        urdf_edges("<model/>")
    with pytest.raises(ValueError, match="not a frame of the model"):
        LinkTree(robot, urdf_path().read_text().replace('link name="link3"', 'link name="x"')
                 .replace('<child link="link3"/>', '<child link="x"/>')
                 .replace('<parent link="link3"/>', '<parent link="x"/>'))


def test_path_display_points_speeds_and_boundaries(robot):
    rng = np.random.default_rng(23)
    n = 1000
    q = robot.home_configuration() + np.cumsum(rng.normal(0, 1e-3, (n, 9)), axis=0)
    s = np.cumsum(np.abs(rng.normal(1e-3, 2e-4, n)))
    sd = rng.uniform(0.0, 0.3, n)
    vlc_s = np.linspace(0, s[-1], 50)
    vlc_v = rng.uniform(0.1, 0.4, 50)
    display = path_display(robot, q, s, sd, vlc_s, vlc_v, [s[300], s[700]], max_points=200)
    assert display.points.shape == (200, 3)
    data = robot.make_data()
    keep = np.linspace(0, n - 1, 200).round().astype(int)
    np.testing.assert_allclose(display.points, [robot.fk(q[k], data)[1] for k in keep],
                               atol=1e-15)
    np.testing.assert_array_equal(display.speed, sd[keep])
    np.testing.assert_allclose(display.speed_ratio, sd[keep] / np.interp(s[keep], vlc_s, vlc_v))
    np.testing.assert_allclose(display.start, robot.fk(q[0], data)[1], atol=1e-15)
    np.testing.assert_allclose(display.end, robot.fk(q[-1], data)[1], atol=1e-15)
    # A boundary lies on the drawn polyline, within one display step of its sample.
    step = np.max(np.linalg.norm(np.diff(display.points, axis=0), axis=1))
    for b, k in zip(display.boundary_points, (300, 700)):
        assert np.min(np.linalg.norm(display.points - b, axis=1)) <= step
        assert np.linalg.norm(b - robot.fk(q[k], data)[1]) <= step
    colours = speed_colour(np.array([0.0, 0.5, 1.0, 1.5, np.nan]))
    assert colours.shape == (5, 4) and np.all((0 <= colours) & (colours <= 1))
    assert colours[0, 2] > colours[0, 0] and colours[2, 0] > colours[2, 2]  # blue .. red
    np.testing.assert_allclose(colours[3, :3], (0.9, 0.1, 0.9))
    np.testing.assert_allclose(colours[4, :3], 0.6)


def test_path_display_rejects_bad_shapes_by_name(robot):
    q = np.tile(robot.home_configuration(), (5, 1))
    s = np.linspace(0, 1, 5)
    with pytest.raises(ValueError, match="q must have shape"):
        path_display(robot, q[:, :8], s, s, s, s, [])
    with pytest.raises(ValueError, match=r"sd must be \(5,\)"):
        path_display(robot, q, s, s[:4], s, s, [])
    with pytest.raises(ValueError, match="vlc_v"):
        path_display(robot, q, s, s, s, s[:3], [])
    with pytest.raises(ValueError, match="s must be finite"):
        path_display(robot, q, np.full(5, np.nan), s, s, s, [])
