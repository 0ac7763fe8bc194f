"""The 9-DOF arm over Pinocchio: tool-frame forward kinematics and Jacobians.

:class:`RobotModel` holds the (never modified) Pinocchio model; every
computation writes into a :class:`RobotData` scratch object from
:meth:`RobotModel.make_data`, so one model can serve many threads or
callers, each with its own data.

Frames: ``oMtool`` is the tool frame ``tool0`` in the base frame ``{S}``;
Jacobians are LOCAL_WORLD_ALIGNED: rows 0-2 the tool-origin velocity (m/s
per rad/s), rows 3-5 the angular velocity (rad/s per rad/s), both in base
axes.
"""

import os
from typing import Any, Optional

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from toas_planner.kinematics.serial_chain import SerialChain, serial_chain
from toas_planner.resources import urdf_path

#: Number of joints of the arm.
N_JOINTS = 9

#: Home configuration (rad), joint1..joint9. The tool is at the diamond
#: path's start point (0.70, -0.15, 1.00) m with the default orientation
#: (tool z along base +x), and among the self-motions reaching that pose it
#: minimises the joint-limit cost sum((q_i / q_lim_i)**2) that the CLIK null
#: space descends, so a path starting there starts at rest in the null space.
#: Computed by ``toas_planner.kinematics.clik.optimal_configuration`` (see
#: test/test_robot.py, which re-derives it).
HOME_CONFIGURATION = (
    -0.3542434936414103, 0.07786586845849433, -0.1066806624226686,
    0.5667360714080567, 0.42657799570034277, 0.5775831842253818,
    0.26436942971225547, 0.4311179455066479, -0.48596145263429996,
)


def default_tool_rotation() -> np.ndarray:
    """Return the default fixed tool orientation ``oRtool``.

    The tool z axis points along base +x ("perpendicular to the yz-plane",
    paper Section 4); tool y stays along base y, so tool x points down. It
    is the zero-configuration tool frame pitched by +pi/2 about y.

    Returns
    -------
    numpy.ndarray
        (3, 3) rotation matrix, read-only.
    """
    rotation = np.array([[0.0, 0.0, 1.0],
                         [0.0, 1.0, 0.0],
                         [-1.0, 0.0, 0.0]])
    rotation.setflags(write=False)
    return rotation


class RobotData:
    """Per-caller scratch space: a Pinocchio ``Data`` for one model.

    Parameters
    ----------
    model : pinocchio.Model
        The model the data belongs to.
    """

    __slots__ = ("pin_data",)

    def __init__(self, model: Any) -> None:
        self.pin_data = model.createData()


class RobotModel:
    """Kinematic model of the arm, loaded from a URDF.

    Use :meth:`from_urdf`. The Pinocchio model is treated as immutable; all
    results are written into a :class:`RobotData`.

    Parameters
    ----------
    model : pinocchio.Model
        Model with 9 one-DOF revolute joints.
    tool_frame : str
        Name of the tool frame in the model.
    source : str
        Where the model came from (for messages).
    """

    def __init__(self, model: Any, tool_frame: str, source: str | os.PathLike[str]) -> None:
        if model.nq != N_JOINTS or model.nv != N_JOINTS:
            raise ValueError(f"model must have nq = nv = {N_JOINTS}, got nq = {model.nq}, "
                             f"nv = {model.nv} ({source})")
        if not model.existFrame(tool_frame):
            raise ValueError(f"tool_frame {tool_frame!r} is not a frame of {source}")
        self._model = model
        self._tool_frame = tool_frame
        self._frame_id = model.getFrameId(tool_frame)
        self._source = str(source)
        self._chain = serial_chain(model, self._frame_id)
        self._joint_names = tuple(model.names[i] for i in range(1, model.njoints))
        lower = np.array(model.lowerPositionLimit, dtype=float)
        upper = np.array(model.upperPositionLimit, dtype=float)
        velocity = np.array(model.velocityLimit, dtype=float)
        for arr in (lower, upper, velocity):
            arr.setflags(write=False)
        self._lower, self._upper, self._velocity = lower, upper, velocity
        home = np.array(HOME_CONFIGURATION, dtype=float)
        home.setflags(write=False)
        self._home = home

    @classmethod
    def from_urdf(cls, path: str | os.PathLike[str] | None = None,
                  tool_frame: str = "tool0") -> "RobotModel":
        """Load the arm from a URDF file.

        Parameters
        ----------
        path : str or path-like, optional
            URDF file; default the package's ``urdf/toas_9dof.urdf``.
        tool_frame : str
            Frame used as the tool (default ``tool0``).

        Returns
        -------
        RobotModel
        """
        path = urdf_path() if path is None else path
        model = pin.buildModelFromUrdf(str(path))
        return cls(model, tool_frame, path)

    @property
    def pinocchio_model(self) -> Any:
        """pinocchio.Model: the underlying model (do not modify)."""
        return self._model

    @property
    def serial_chain(self) -> Optional[SerialChain]:
        """The joints to the tool frame as arrays (SerialChain), or None if not a serial chain.

        What the compiled CLIK loop tracks with
        (:mod:`toas_planner.kinematics.compiled_clik`); None for a model it
        does not cover (:func:`~toas_planner.kinematics.serial_chain.serial_chain`).
        """
        return self._chain

    @property
    def tool_frame(self) -> str:
        """str: name of the tool frame."""
        return self._tool_frame

    @property
    def tool_frame_id(self) -> int:
        """int: Pinocchio frame index of the tool frame."""
        return self._frame_id

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names (tuple of 9 str) in configuration order."""
        return self._joint_names

    @property
    def nq(self) -> int:
        """int: number of configuration variables (9)."""
        return self._model.nq

    @property
    def position_lower(self) -> np.ndarray:
        """numpy.ndarray: (9,) lower position limits from the URDF (rad)."""
        return self._lower

    @property
    def position_upper(self) -> np.ndarray:
        """numpy.ndarray: (9,) upper position limits from the URDF (rad)."""
        return self._upper

    @property
    def velocity_limit(self) -> np.ndarray:
        """numpy.ndarray: (9,) URDF velocity limits (rad/s)."""
        return self._velocity

    def make_data(self) -> RobotData:
        """Return fresh scratch data for this model.

        Returns
        -------
        RobotData
        """
        return RobotData(self._model)

    def home_configuration(self) -> np.ndarray:
        """Return the home configuration (see :data:`HOME_CONFIGURATION`).

        Returns
        -------
        numpy.ndarray
            (9,) joint angles (rad), read-only.
        """
        return self._home

    def check_configuration(self, q: npt.ArrayLike, name: str = "q") -> np.ndarray:
        """Return ``q`` as a float (9,) array or raise ValueError naming ``name``."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nq,):
            raise ValueError(f"{name} must have shape ({self.nq},), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            bad = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise ValueError(f"{name}[{bad}] must be finite, got {arr[bad]}")
        return arr

    def fk(self, q: npt.ArrayLike, data: RobotData) -> tuple[np.ndarray, np.ndarray]:
        """Tool pose ``oMtool`` at configuration ``q``.

        Parameters
        ----------
        q : array_like
            (9,) joint angles (rad).
        data : RobotData
            Scratch data from :meth:`make_data`.

        Returns
        -------
        R : numpy.ndarray
            (3, 3) tool rotation in the base frame.
        p : numpy.ndarray
            (3,) tool-origin position in the base frame (m).
        """
        q = self.check_configuration(q)
        pin.framesForwardKinematics(self._model, data.pin_data, q)
        placement = data.pin_data.oMf[self._frame_id]
        return placement.rotation.copy(), placement.translation.copy()

    def jacobian(self, q: npt.ArrayLike, data: RobotData) -> np.ndarray:
        """Tool Jacobian at ``q``, LOCAL_WORLD_ALIGNED.

        Parameters
        ----------
        q : array_like
            (9,) joint angles (rad).
        data : RobotData
            Scratch data; its tool placement is updated as a side effect.

        Returns
        -------
        numpy.ndarray
            (6, 9): rows 0-2 tool-origin linear velocity (m/rad), rows 3-5
            angular velocity (rad/rad), base axes.
        """
        q = self.check_configuration(q)
        return pin.computeFrameJacobian(self._model, data.pin_data, q, self._frame_id,
                                        pin.LOCAL_WORLD_ALIGNED)

    def jacobian_derivative(self, q: npt.ArrayLike, v: npt.ArrayLike,
                            data: RobotData) -> np.ndarray:
        """Directional derivative of :meth:`jacobian` along ``v``.

        Parameters
        ----------
        q : array_like
            (9,) joint angles (rad).
        v : array_like
            (9,) direction, e.g. joint velocity (rad/s) or q'(s) (rad/m).
        data : RobotData
            Scratch data.

        Returns
        -------
        numpy.ndarray
            (6, 9) ``sum_i dJ/dq_i * v_i`` (per unit of ``v``'s time or
            path variable), LOCAL_WORLD_ALIGNED.
        """
        q = self.check_configuration(q)
        v = self.check_configuration(v, "v")
        pin.computeJointJacobiansTimeVariation(self._model, data.pin_data, q, v)
        return pin.getFrameJacobianTimeVariation(self._model, data.pin_data, self._frame_id,
                                                 pin.LOCAL_WORLD_ALIGNED)
