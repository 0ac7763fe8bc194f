"""End-effector tracking error of measured joint states (paper Tables 3-5).

Two measures, both through forward kinematics of the measured joints:

* the *tracking error*: the distance between the measured tool pose and the
  designed pose at the same time (the paper's "Euclidean metric between the
  designed and measured positions", and the rotation angle between the
  measured and designed orientations);
* the *path deviation*: the distance from the measured tool position to the
  nearest point of the path, which a time lag alone does not produce.
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

if TYPE_CHECKING:
    from toas_planner.kinematics.robot import RobotModel


@dataclass(frozen=True)
class TrackingError:
    """Tracking-error figures of one execution.

    Attributes
    ----------
    t : numpy.ndarray
        (M,) time of each measured sample from the start of the trajectory (s).
    position_m : numpy.ndarray
        (M,) |p_measured - p_designed| (m).
    orientation_rad : numpy.ndarray
        (M,) rotation angle of R_designed^T R_measured (rad).
    path_deviation_m : numpy.ndarray
        (M,) distance of p_measured to the path (m).
    """

    t: np.ndarray
    position_m: np.ndarray
    orientation_rad: np.ndarray
    path_deviation_m: np.ndarray

    def summary(self) -> dict[str, float]:
        """Return mean/max of each measure as a dict of floats."""
        def stats(values: np.ndarray) -> tuple[float, float]:
            if values.size == 0:
                return float("nan"), float("nan")
            return float(values.mean()), float(values.max())

        out: dict[str, float] = {"samples": int(self.t.size)}
        for name in ("position_m", "orientation_rad", "path_deviation_m"):
            mean, peak = stats(getattr(self, name))
            out[f"mean_{name}"] = mean
            out[f"max_{name}"] = peak
        return out


def _rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Return the angle (rad) of R_a^T R_b for stacks of rotations, shape (M,)."""
    cos = (np.einsum("mij,mij->m", R_a, R_b) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


def tracking_error(robot: "RobotModel", t_measured: np.ndarray, q_measured: np.ndarray,
                   t_planned: np.ndarray, q_planned: np.ndarray,
                   path_points: np.ndarray) -> TrackingError:
    """Compute the tracking error of measured joint positions.

    Parameters
    ----------
    robot : toas_planner.kinematics.robot.RobotModel
        The arm.
    t_measured : numpy.ndarray
        (M,) time of each measurement from the trajectory's start (s).
    q_measured : numpy.ndarray
        (M, n) measured joint positions (rad).
    t_planned : numpy.ndarray
        (N,) sample times of the designed trajectory (s), increasing.
    q_planned : numpy.ndarray
        (N, n) designed joint positions (rad).
    path_points : numpy.ndarray
        (P, 3) dense samples of the path (m) for the path deviation.

    Returns
    -------
    TrackingError
        Measurements outside [t_planned[0], t_planned[-1]] are left out.
    """
    t_measured = np.asarray(t_measured, dtype=float)
    q_measured = np.asarray(q_measured, dtype=float)
    t_planned = np.asarray(t_planned, dtype=float)
    q_planned = np.asarray(q_planned, dtype=float)
    inside = (t_measured >= t_planned[0]) & (t_measured <= t_planned[-1])
    t_measured, q_measured = t_measured[inside], q_measured[inside]
    # Designed joints at the measurement times: linear between 5 ms samples.
    q_design = np.column_stack([np.interp(t_measured, t_planned, q_planned[:, j])
                                for j in range(q_planned.shape[1])])
    data = robot.make_data()
    p_meas = np.empty((len(t_measured), 3))
    p_design = np.empty_like(p_meas)
    R_meas = np.empty((len(t_measured), 3, 3))
    R_design = np.empty_like(R_meas)
    for m in range(len(t_measured)):
        R_meas[m], p_meas[m] = robot.fk(q_measured[m], data)
        R_design[m], p_design[m] = robot.fk(q_design[m], data)
    deviation = cKDTree(np.asarray(path_points, dtype=float)).query(p_meas)[0] \
        if len(p_meas) else np.zeros(0)
    return TrackingError(t=t_measured, position_m=np.linalg.norm(p_meas - p_design, axis=1),
                         orientation_rad=_rotation_angle(R_design, R_meas),
                         path_deviation_m=np.asarray(deviation))
