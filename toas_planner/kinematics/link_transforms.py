"""Link-to-link transforms of the arm from its URDF, for TF and drawings.

The URDF's kinematic tree (``parent link --joint--> child link``) gives one
transform per joint: fixed joints (``tool0_joint``) never change and go to
``/tf_static``; moving joints change with the joint angles and go to
``/tf``. The moving ones are computed with Pinocchio forward kinematics of
the link frames (``oMf[parent]^-1 * oMf[child]``), the same model the
planner plans with, so the TF tree composed from the base to ``tool0``
reproduces :meth:`toas_planner.kinematics.robot.RobotModel.fk` exactly.

This module does not import rclpy; :mod:`toas_planner.ros.robot_topics`
turns the transforms into ``tf2_msgs/msg/TFMessage``.
"""

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

if TYPE_CHECKING:
    from toas_planner.kinematics.robot import RobotData, RobotModel

#: URDF joint types whose transform depends on the joint angle.
MOVING_JOINT_TYPES = ("revolute", "continuous", "prismatic")


def rotation_from_xyzw(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Return the (3, 3) rotation matrix of the unit quaternion (x, y, z, w).

    Parameters
    ----------
    x, y, z, w : float
        A unit quaternion (the caller normalises and validates).

    Returns
    -------
    numpy.ndarray
        (3, 3) rotation matrix.
    """
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quaternions_xyzw(rotations: npt.ArrayLike) -> np.ndarray:
    """Convert rotation matrices to unit quaternions (Shepperd's method, vectorised).

    Each quaternion comes from the formula of the largest of w, x, y, z, so
    no component is taken from the square root of a number near zero
    (accurate to rounding for every rotation).

    Parameters
    ----------
    rotations : array_like
        (n, 3, 3) rotation matrices.

    Returns
    -------
    numpy.ndarray
        (n, 4) quaternions (x, y, z, w) with w >= 0.
    """
    r = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    r00, r01, r02 = r[:, 0, 0], r[:, 0, 1], r[:, 0, 2]
    r10, r11, r12 = r[:, 1, 0], r[:, 1, 1], r[:, 1, 2]
    r20, r21, r22 = r[:, 2, 0], r[:, 2, 1], r[:, 2, 2]
    n = r.shape[0]
    rows = np.arange(n)
    trace = r00 + r11 + r22
    case = np.argmax(np.stack([trace, r00, r11, r22]), axis=0)
    # 4 |component| of the largest component in each case: w, x, y, z.
    big = np.empty((4, n))
    big[0], big[1], big[2], big[3] = (1.0 + trace, 1.0 + r00 - r11 - r22,
                                      1.0 - r00 + r11 - r22, 1.0 - r00 - r11 + r22)
    big = 2.0 * np.sqrt(np.maximum(big[case, rows], 0.0))
    big = np.where(big > 0.0, big, 1.0)
    wx, wy, wz = r21 - r12, r02 - r20, r10 - r01
    xy, xz, yz = r01 + r10, r02 + r20, r12 + r21
    quarter = big * big / 4.0
    # (x, y, z, w) times `big` for each case, then one division. Filled
    # element-wise: on nine rows numpy's stack() costs more than the maths.
    candidates = np.empty((4, n, 4))
    for k, row in enumerate(((wx, wy, wz, quarter), (quarter, xy, xz, wx),
                             (xy, quarter, yz, wy), (xz, yz, quarter, wz))):
        for j, value in enumerate(row):
            candidates[k, :, j] = value
    quat = candidates[case, rows] / big[:, None]
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    quat[quat[:, 3] < 0.0] *= -1.0
    return quat


@dataclass(frozen=True)
class LinkTransform:
    """Pose of a child link's frame in its parent link's frame.

    Attributes
    ----------
    parent : str
        Parent link (TF ``header.frame_id``).
    child : str
        Child link (TF ``child_frame_id``).
    rotation : numpy.ndarray
        (3, 3) rotation of the child frame in the parent frame.
    translation : numpy.ndarray
        (3,) child-frame origin in the parent frame (m).
    """

    parent: str
    child: str
    rotation: np.ndarray
    translation: np.ndarray

    @property
    def quaternion_xyzw(self) -> np.ndarray:
        """numpy.ndarray: (4,) the rotation as a unit quaternion (x, y, z, w), w >= 0."""
        return quaternions_xyzw(self.rotation)[0]


@dataclass(frozen=True)
class _Edge:
    joint: str
    joint_type: str
    parent: str
    child: str


def urdf_edges(urdf_text: str) -> tuple[tuple[Any, ...], ...]:
    """Return the joints of a URDF as ``(joint, type, parent, child)`` tuples.

    Parameters
    ----------
    urdf_text : str
        The URDF XML.

    Returns
    -------
    tuple of tuple
        In file order.

    Raises
    ------
    ValueError
        If the text is not a URDF or a joint lacks its parent or child.
    """
    try:
        root = ET.fromstring(urdf_text)
    except ET.ParseError as exc:
        raise ValueError(f"urdf: not valid XML ({exc})") from exc
    if root.tag != "robot":
        raise ValueError(f"urdf: root element must be <robot>, got <{root.tag}>")
    edges = []
    for joint in root.iter("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise ValueError(f"urdf: joint {joint.get('name')!r} lacks <parent> or <child>")
        edges.append((joint.get("name"), joint.get("type"), parent.get("link"),
                      child.get("link")))
    return tuple(edges)


class LinkTree:
    """The URDF's link tree over a :class:`~toas_planner.kinematics.robot.RobotModel`.

    Parameters
    ----------
    robot : toas_planner.kinematics.robot.RobotModel
        The kinematic model (its Pinocchio model must have a frame per link).
    urdf_text : str
        The URDF the model was built from (for the tree's parent/child links).

    Raises
    ------
    ValueError
        If a link of the URDF is not a frame of the model, or a moving joint
        is not one of the model's joints.
    """

    def __init__(self, robot: "RobotModel", urdf_text: str) -> None:
        self._robot = robot
        model = robot.pinocchio_model
        edges = [_Edge(*e) for e in urdf_edges(urdf_text)]
        children = {e.child for e in edges}
        roots = sorted({e.parent for e in edges} - children)
        if len(roots) != 1:
            raise ValueError(f"urdf: the link tree must have one root, got {roots}")
        self._base = roots[0]
        for edge in edges:
            for link in (edge.parent, edge.child):
                if not model.existFrame(link):
                    raise ValueError(f"urdf: link {link!r} is not a frame of the model")
            if edge.joint_type in MOVING_JOINT_TYPES and edge.joint not in robot.joint_names:
                raise ValueError(f"urdf: joint {edge.joint!r} is not a joint of the model")
        self._frame_ids = {link: model.getFrameId(link)
                           for e in edges for link in (e.parent, e.child)}
        self._moving = tuple(e for e in edges if e.joint_type in MOVING_JOINT_TYPES)
        self._static_edges = tuple(e for e in edges if e.joint_type not in MOVING_JOINT_TYPES)
        self._chain = self._chain_to(robot.tool_frame, edges)
        data = robot.make_data()
        # Fixed joints do not depend on q: evaluate them once, anywhere.
        poses = self._poses(np.zeros(robot.nq), data)
        self._static = tuple(self._relative(poses, e) for e in self._static_edges)

    def _chain_to(self, tip: str, edges: list[_Edge]) -> tuple[str, ...]:
        parent_of = {e.child: e.parent for e in edges}
        chain = [tip]
        while chain[-1] != self._base:
            if chain[-1] not in parent_of:
                raise ValueError(f"urdf: {tip!r} is not below the root {self._base!r}")
            chain.append(parent_of[chain[-1]])
        return tuple(reversed(chain))

    @classmethod
    def from_urdf_file(cls, robot: "RobotModel", path: str | os.PathLike[str]) -> "LinkTree":
        """Build the tree from the URDF file the robot was loaded from.

        Parameters
        ----------
        robot : toas_planner.kinematics.robot.RobotModel
        path : str or path-like

        Returns
        -------
        LinkTree
        """
        with open(path, encoding="utf-8") as handle:
            return cls(robot, handle.read())

    @property
    def robot(self) -> "RobotModel":
        """toas_planner.kinematics.robot.RobotModel: the model the transforms come from."""
        return self._robot

    @property
    def base_frame(self) -> str:
        """str: the root link (frame of every pose returned here)."""
        return self._base

    @property
    def chain(self) -> tuple[str, ...]:
        """Links from the base to the tool frame, in order (tuple of str)."""
        return self._chain

    @property
    def moving_joint_names(self) -> tuple[str, ...]:
        """Joints whose transform goes to ``/tf`` (tuple of str)."""
        return tuple(e.joint for e in self._moving)

    def static_transforms(self) -> tuple[LinkTransform, ...]:
        """Return the transforms of the fixed joints (for ``/tf_static``).

        Returns
        -------
        tuple of LinkTransform
        """
        return self._static

    def _poses(self, q: np.ndarray, data: "RobotData") -> dict[str, Any]:
        model = self._robot.pinocchio_model
        pin.framesForwardKinematics(model, data.pin_data, q)
        return {link: data.pin_data.oMf[fid] for link, fid in self._frame_ids.items()}

    @staticmethod
    def _relative(poses: dict[str, Any], edge: _Edge) -> LinkTransform:
        rel = poses[edge.parent].actInv(poses[edge.child])
        rotation = rel.rotation.copy()
        translation = rel.translation.copy()
        rotation.setflags(write=False)
        translation.setflags(write=False)
        return LinkTransform(edge.parent, edge.child, rotation, translation)

    def moving_transforms(self, q: npt.ArrayLike, data: "RobotData") -> tuple[LinkTransform, ...]:
        """Return the transforms of the moving joints at ``q`` (for ``/tf``).

        Parameters
        ----------
        q : array_like
            (9,) joint angles (rad), the robot's joint order.
        data : toas_planner.kinematics.robot.RobotData
            Scratch data from ``robot.make_data()``.

        Returns
        -------
        tuple of LinkTransform
            One per moving joint, URDF order.
        """
        q = self._robot.check_configuration(q)
        poses = self._poses(q, data)
        return tuple(self._relative(poses, e) for e in self._moving)

    def moving_poses(self, q: npt.ArrayLike, data: "RobotData") -> np.ndarray:
        """Return the moving joints' transforms at ``q`` as one array (the fast path of /tf).

        Parameters
        ----------
        q : array_like
            (9,) joint angles (rad), the robot's joint order.
        data : toas_planner.kinematics.robot.RobotData
            Scratch data.

        Returns
        -------
        numpy.ndarray
            (n_moving, 7): translation x, y, z (m) and quaternion x, y, z, w
            (w >= 0) of each child link in its parent, URDF order; the same
            transforms as :meth:`moving_transforms`.
        """
        q = self._robot.check_configuration(q)
        model = self._robot.pinocchio_model
        pin.framesForwardKinematics(model, data.pin_data, q)
        omf = data.pin_data.oMf
        parents = [omf[self._frame_ids[e.parent]] for e in self._moving]
        children = [omf[self._frame_ids[e.child]] for e in self._moving]
        rp = np.array([m.rotation for m in parents])
        rc = np.array([m.rotation for m in children])
        dp = np.array([c.translation - p.translation for p, c in zip(parents, children)])
        rotation = np.einsum("kji,kjl->kil", rp, rc)
        translation = np.einsum("kji,kj->ki", rp, dp)
        return np.hstack([translation, quaternions_xyzw(rotation)])

    def link_positions(self, q: npt.ArrayLike, data: "RobotData") -> np.ndarray:
        """Return the origins of the chain's links in the base frame at ``q``.

        Parameters
        ----------
        q : array_like
            (9,) joint angles (rad).
        data : toas_planner.kinematics.robot.RobotData

        Returns
        -------
        numpy.ndarray
            (len(chain), 3) positions (m), base first, tool frame last: the
            arm drawn as a polyline.
        """
        q = self._robot.check_configuration(q)
        poses = self._poses(q, data)
        return np.array([poses[link].translation for link in self._chain])


def compose(transforms: Iterable[LinkTransform], base: str,
            tip: str) -> tuple[np.ndarray, np.ndarray]:
    """Compose a set of link transforms from ``base`` down to ``tip``.

    An independent walk of the tree, as a TF listener does it: follow the
    parent of ``tip`` up to ``base`` and multiply the transforms.

    Parameters
    ----------
    transforms : iterable of LinkTransform
        Every transform of the tree (static and moving), each child once.
    base, tip : str
        Frames.

    Returns
    -------
    rotation : numpy.ndarray
        (3, 3) of ``tip`` in ``base``.
    translation : numpy.ndarray
        (3,) origin of ``tip`` in ``base`` (m).

    Raises
    ------
    ValueError
        If ``tip`` is not connected to ``base`` through ``transforms``.
    """
    by_child = {t.child: t for t in transforms}
    rotation, translation = np.eye(3), np.zeros(3)
    frame = tip
    for _ in range(len(by_child) + 1):
        if frame == base:
            return rotation, translation
        link = by_child.get(frame)
        if link is None:
            raise ValueError(f"no transform from {base!r} reaches {frame!r}")
        rotation_p = np.asarray(link.rotation, dtype=float)
        translation = rotation_p @ translation + np.asarray(link.translation, dtype=float)
        rotation = rotation_p @ rotation
        frame = link.parent
    raise ValueError(f"the transforms from {tip!r} loop without reaching {base!r}")


__all__ = ["LinkTransform", "quaternions_xyzw", "LinkTree", "compose", "urdf_edges",
           "MOVING_JOINT_TYPES"]
