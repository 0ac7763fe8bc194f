"""What the path markers show: the planned tool path coloured by speed / VLC.

:func:`path_display` reduces a plan (its 5 ms joint samples, path speed and
velocity-limit curve) to a display: tool positions from forward kinematics
of the planned joints, each with the planned path speed as a fraction of the
velocity-limit curve at the same arc length, and the positions of the
segment boundaries, the start and the end. :mod:`toas_planner.ros.markers`
turns it into a ``visualization_msgs/MarkerArray``. No rclpy here.
"""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from toas_planner.kinematics.robot import RobotModel

#: Most points of the displayed line strip (a display, not the samples).
MAX_DISPLAY_POINTS = 600


@dataclass(frozen=True)
class PathDisplay:
    """The planned path as drawn.

    Attributes
    ----------
    points : numpy.ndarray
        (N, 3) tool positions (m, base frame), in path order.
    s : numpy.ndarray
        (N,) arc length of each point (m).
    speed : numpy.ndarray
        (N,) planned path speed (m/s).
    speed_ratio : numpy.ndarray
        (N,) planned speed / velocity-limit curve at the same arc length
        (1 = on the VLC; may exceed 1 where the plan leaves the VLC, which
        the joint check allows because the VLC is not the joint limit).
    boundary_points : numpy.ndarray
        (M, 3) positions of the segment boundaries (m).
    """

    points: np.ndarray
    s: np.ndarray
    speed: np.ndarray
    speed_ratio: np.ndarray
    boundary_points: np.ndarray

    @property
    def start(self) -> np.ndarray:
        """numpy.ndarray: (3,) the first point."""
        return self.points[0]

    @property
    def end(self) -> np.ndarray:
        """numpy.ndarray: (3,) the last point."""
        return self.points[-1]


def _check_1d(name: str, value: npt.ArrayLike, length: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or (length is not None and arr.shape[0] != length):
        want = f"({length},)" if length is not None else "one-dimensional"
        raise ValueError(f"{name} must be {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def path_display(robot: RobotModel, q: npt.ArrayLike, s: npt.ArrayLike, sd: npt.ArrayLike,
                 vlc_s: npt.ArrayLike, vlc_v: npt.ArrayLike, boundaries_s: npt.ArrayLike,
                 max_points: int = MAX_DISPLAY_POINTS) -> PathDisplay:
    """Reduce a plan to what its markers show.

    Parameters
    ----------
    robot : toas_planner.kinematics.robot.RobotModel
        Forward kinematics of the planned joints.
    q : array_like
        (K, 9) planned joint positions (rad), K >= 2.
    s, sd : array_like
        (K,) arc length (m, non-decreasing) and path speed (m/s) of the samples.
    vlc_s, vlc_v : array_like
        (L,) the velocity-limit curve: arc length (m, increasing) and speed
        limit (m/s, > 0). Empty means no VLC (ratio NaN).
    boundaries_s : array_like
        (M,) arc lengths of the segment boundaries (m).
    max_points : int
        Most points kept (evenly spread over the samples, ends kept).

    Returns
    -------
    PathDisplay

    Raises
    ------
    ValueError
        Naming the argument whose shape or values are wrong.
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] < 2 or q.shape[1] != robot.nq:
        raise ValueError(f"q must have shape (K >= 2, {robot.nq}), got {q.shape}")
    s = _check_1d("s", s, q.shape[0])
    sd = _check_1d("sd", sd, q.shape[0])
    vlc_s = _check_1d("vlc_s", vlc_s)
    vlc_v = _check_1d("vlc_v", vlc_v, vlc_s.shape[0])
    boundaries_s = _check_1d("boundaries_s", boundaries_s)
    if int(max_points) < 2:
        raise ValueError(f"max_points must be >= 2, got {max_points}")
    keep = np.unique(np.linspace(0, q.shape[0] - 1, min(int(max_points), q.shape[0]))
                     .round().astype(int))
    data = robot.make_data()
    points = np.array([robot.fk(q[k], data)[1] for k in keep])
    s_kept, sd_kept = s[keep], sd[keep]
    if vlc_s.size >= 2:
        v_lim = np.interp(s_kept, vlc_s, vlc_v)
        ratio = np.where(v_lim > 0.0, sd_kept / np.where(v_lim > 0.0, v_lim, 1.0), np.nan)
    else:
        ratio = np.full(s_kept.shape, np.nan)
    # A boundary's position: the kept points interpolated in arc length (a
    # display; the samples are 5 ms apart, the points at most a few mm).
    s_unique, first = np.unique(s_kept, return_index=True)
    boundary_points = np.array([[np.interp(b, s_unique, points[first, axis])
                                 for axis in range(3)] for b in boundaries_s]).reshape(-1, 3)
    return PathDisplay(points=points, s=s_kept, speed=sd_kept, speed_ratio=ratio,
                       boundary_points=boundary_points)


def speed_colour(ratio: npt.ArrayLike) -> np.ndarray:
    """Colour of a speed ratio: blue (slow) - green - yellow - red (on the VLC), magenta above.

    Parameters
    ----------
    ratio : array_like
        (N,) planned speed / VLC; NaN is grey.

    Returns
    -------
    numpy.ndarray
        (N, 4) RGBA in [0, 1].
    """
    ratio = np.asarray(ratio, dtype=float)
    stops = np.array([[0.0, 0.2, 0.3, 1.0], [0.5, 0.1, 0.8, 0.2], [0.8, 0.95, 0.85, 0.1],
                      [1.0, 0.9, 0.1, 0.1]])
    clipped = np.clip(np.nan_to_num(ratio, nan=0.0), 0.0, 1.0)
    rgba = np.ones((ratio.size, 4))
    for channel in range(3):
        rgba[:, channel] = np.interp(clipped, stops[:, 0], stops[:, channel + 1])
    # Above the VLC (allowed: the joint check is the limit) is shown apart.
    above = ratio > 1.0 + 1e-6
    rgba[above, :3] = (0.9, 0.1, 0.9)
    rgba[np.isnan(ratio), :3] = 0.6
    return rgba


__all__ = ["PathDisplay", "path_display", "speed_colour", "MAX_DISPLAY_POINTS"]
