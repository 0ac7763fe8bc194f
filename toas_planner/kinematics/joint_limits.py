"""Joint position, velocity and acceleration limits of the arm.

Position limits come from the URDF; velocity and acceleration limits from
the named sets of ``config/joint_limits.yaml`` (``simulation``: paper Eq. 40;
``experiment``: Section 5). All limits are symmetric in velocity and
acceleration: ``|qd_i| <= velocity[i]``, ``|qdd_i| <= acceleration[i]``.
"""

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import yaml

from toas_planner.resources import config_path

if TYPE_CHECKING:
    from toas_planner.kinematics.robot import RobotModel

#: Names of the shipped limit sets.
LIMIT_SETS = ("simulation", "experiment")


def _vector(value: npt.ArrayLike, name: str, n: int) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"{name}[{bad}] must be finite, got {arr[bad]}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Limits of every joint, validated on construction.

    Attributes
    ----------
    names : tuple of str
        Joint names, configuration order.
    position_lower, position_upper : numpy.ndarray
        (n,) position limits (rad), lower < upper.
    velocity : numpy.ndarray
        (n,) speed limits (rad/s), > 0.
    acceleration : numpy.ndarray
        (n,) acceleration limits (rad/s^2), > 0.
    set_name : str
        Name of the velocity/acceleration set these came from.
    """

    names: tuple[str, ...]
    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    set_name: str = "custom"

    def __post_init__(self) -> None:
        """Validate shapes and values (ValueError naming the field)."""
        names = tuple(self.names)
        if not names or not all(isinstance(n, str) and n for n in names):
            raise ValueError("names must be a non-empty sequence of non-empty strings")
        if len(set(names)) != len(names):
            raise ValueError(f"names must be unique, got {names}")
        n = len(names)
        object.__setattr__(self, "names", names)
        for field in ("position_lower", "position_upper", "velocity", "acceleration"):
            object.__setattr__(self, field, _vector(getattr(self, field), field, n))
        bad = np.flatnonzero(self.position_lower >= self.position_upper)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"position_lower[{i}] = {self.position_lower[i]} must be < "
                             f"position_upper[{i}] = {self.position_upper[i]}")
        for field in ("velocity", "acceleration"):
            arr = getattr(self, field)
            bad = np.flatnonzero(arr <= 0)
            if bad.size:
                i = int(bad[0])
                raise ValueError(f"{field}[{i}] must be > 0, got {arr[i]}")

    @property
    def n_joints(self) -> int:
        """int: number of joints."""
        return len(self.names)


def load_joint_limits(set_name: str = "simulation", robot: "RobotModel | None" = None,
                      file: str | os.PathLike[str] | None = None) -> JointLimits:
    """Load a named limit set, with position limits from the URDF.

    Parameters
    ----------
    set_name : str
        ``simulation`` (paper Eq. 40) or ``experiment`` (Section 5), or any
        other set of ``file``.
    robot : toas_planner.kinematics.robot.RobotModel, optional
        Source of joint names and position limits; default the package
        URDF.
    file : str or path-like, optional
        Limits YAML; default ``config/joint_limits.yaml``.

    Returns
    -------
    JointLimits
    """
    if robot is None:
        from toas_planner.kinematics.robot import RobotModel  # deferred: Pinocchio load is slow

        robot = RobotModel.from_urdf()
    path = config_path("joint_limits.yaml") if file is None else file
    with open(path, encoding="utf-8") as stream:
        data = yaml.safe_load(stream)
    if not isinstance(data, dict) or not isinstance(data.get("sets"), dict):
        raise ValueError(f"{path}: sets must be a mapping of limit-set names")
    names = tuple(data.get("joint_names") or ())
    if names != tuple(robot.joint_names):
        raise ValueError(f"{path}: joint_names {names} do not match the URDF joints "
                         f"{tuple(robot.joint_names)}")
    sets = data["sets"]
    if set_name not in sets:
        raise ValueError(f"limits set {set_name!r} unknown; choose one of {sorted(sets)}")
    entry = sets[set_name]
    if not isinstance(entry, dict):
        raise ValueError(f"{path}: sets.{set_name} must be a mapping")
    for key in ("velocity", "acceleration"):
        if key not in entry:
            raise ValueError(f"{path}: sets.{set_name}.{key} is missing")
    try:
        return JointLimits(names, robot.position_lower, robot.position_upper,
                           entry["velocity"], entry["acceleration"], set_name)
    except ValueError as exc:
        raise ValueError(f"{path}: sets.{set_name}: {exc}") from None
