"""A serial chain of one-axis joints as plain arrays, for the compiled CLIK loop.

:mod:`toas_planner.kinematics.compiled_clik` tracks a path with its own
forward kinematics, frame Jacobian and Jacobian time variation instead of
Pinocchio's (one Python call per sample instead of five Pinocchio calls and
a dozen small numpy operations). It needs the chain as numbers: every
joint's placement in its parent, its axis and whether it turns or slides,
and the tool frame's placement in the last joint. :func:`serial_chain` reads
them from a Pinocchio model, or returns None for a model it does not cover
(a branching tree, a joint with more than one coordinate, an unaligned
axis, a tool frame not on the last joint): such a model is tracked by the
Pinocchio loop alone.
"""

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

#: ``SerialChain.kinds`` values.
REVOLUTE, PRISMATIC = 0, 1

#: Pinocchio joint model short names covered, with their kind and axis.
_JOINTS = {
    "JointModelRX": (REVOLUTE, (1.0, 0.0, 0.0)),
    "JointModelRY": (REVOLUTE, (0.0, 1.0, 0.0)),
    "JointModelRZ": (REVOLUTE, (0.0, 0.0, 1.0)),
    "JointModelPX": (PRISMATIC, (1.0, 0.0, 0.0)),
    "JointModelPY": (PRISMATIC, (0.0, 1.0, 0.0)),
    "JointModelPZ": (PRISMATIC, (0.0, 0.0, 1.0)),
}


@dataclass(frozen=True)
class SerialChain:
    """Kinematic parameters of a serial chain with n one-axis joints (read-only arrays).

    Attributes
    ----------
    kinds : numpy.ndarray
        (n,) int64, :data:`REVOLUTE` or :data:`PRISMATIC`, joint ``j``
        driven by ``q[j]``.
    axes : numpy.ndarray
        (n, 3) unit joint axes in the joint's own frame.
    placement_rotation : numpy.ndarray
        (n, 3, 3) rotation of joint ``j``'s frame (at q = 0) in its parent's
        (the world for joint 0).
    placement_translation : numpy.ndarray
        (n, 3) its origin in the parent's frame (m).
    tool_rotation : numpy.ndarray
        (3, 3) the tool frame in the last joint's frame.
    tool_translation : numpy.ndarray
        (3,) the tool frame's origin in the last joint's frame (m).
    """

    kinds: np.ndarray
    axes: np.ndarray
    placement_rotation: np.ndarray
    placement_translation: np.ndarray
    tool_rotation: np.ndarray
    tool_translation: np.ndarray

    def __post_init__(self) -> None:
        n = np.asarray(self.kinds).shape[0]
        shapes = {"kinds": (n,), "axes": (n, 3), "placement_rotation": (n, 3, 3),
                  "placement_translation": (n, 3), "tool_rotation": (3, 3),
                  "tool_translation": (3,)}
        for name, shape in shapes.items():
            # C order: Pinocchio's matrices come column-major, and the compiled
            # loop is compiled (and warmed up) for C-ordered arrays.
            value = np.array(getattr(self, name), dtype=np.int64 if name == "kinds" else float,
                             order="C")
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ValueError(f"{name} must be a finite array of shape {shape}, "
                                 f"got shape {value.shape}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if not np.all(np.isin(self.kinds, (REVOLUTE, PRISMATIC))):
            raise ValueError(f"kinds must be {REVOLUTE} (revolute) or {PRISMATIC} (prismatic)")


def serial_chain(model: Any, frame_id: int) -> Optional[SerialChain]:
    """Return the chain from the world to frame ``frame_id`` of a Pinocchio model, or None.

    Parameters
    ----------
    model : pinocchio.Model
    frame_id : int
        The tool frame.

    Returns
    -------
    SerialChain or None
        None unless joint ``j`` (1-based, as Pinocchio counts) has parent
        ``j - 1``, one coordinate ``q[j - 1]`` and an axis along x, y or z
        of its frame, and the tool frame hangs on the last joint.
    """
    n = model.njoints - 1
    if n < 1 or model.nq != n or model.nv != n:
        return None
    kinds, axes, rotations, translations = [], [], [], []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        spec = _JOINTS.get(joint.shortname())
        if (spec is None or model.parents[j] != j - 1 or joint.idx_q != j - 1
                or joint.idx_v != j - 1 or joint.nq != 1 or joint.nv != 1):
            return None
        kinds.append(spec[0])
        axes.append(spec[1])
        placement = model.jointPlacements[j]
        rotations.append(np.array(placement.rotation, dtype=float))
        translations.append(np.array(placement.translation, dtype=float))
    frame = model.frames[frame_id]
    if frame.parentJoint != n:
        return None
    return SerialChain(np.array(kinds), np.array(axes), np.array(rotations),
                       np.array(translations), np.array(frame.placement.rotation, dtype=float),
                       np.array(frame.placement.translation, dtype=float))
