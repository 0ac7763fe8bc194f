"""Progress and outcome figures of an execution along a planned path (no ROS).

The planner node's ``execute_path`` action reports, while a trajectory
streams, where along the path the commanded pose is, how far the measured
tool is from the path, and at the end the largest path deviation and
tracking error measured from ``/joint_states``. The figures are computed
here from plain arrays, so they are testable without ROS; the action server
only converts them to messages.
"""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from toas_planner.kinematics.robot import RobotModel
from toas_planner.kinematics.tracking_error import tracking_error
from toas_planner.path.nurbs import NurbsCurve

#: Spacing of the path points the deviation is measured against (m).
PATH_POINT_SPACING_M = 2e-5
#: Bounds of the number of those points.
PATH_POINTS_MIN, PATH_POINTS_MAX = 1000, 200000


@dataclass(frozen=True)
class Progress:
    """Where an execution is (one feedback message).

    Attributes
    ----------
    arc_length, path_length : float
        Arc length of the commanded pose and of the whole path (m).
    fraction : float
        ``arc_length / path_length`` in [0, 1].
    time_from_start, time_remaining : float
        Seconds since the first command, and the planned rest at the current rate.
    segment : int
        0-based segment of the velocity-limit curve of the commanded pose.
    commanded_position, measured_position : numpy.ndarray
        (3,) tool positions (m); measured is NaN when no joint state was seen.
    path_deviation : float
        Distance of the measured tool position to the path (m); NaN during
        the approach move or without a measurement.
    rate : float
        The clock rate (speed scale) in effect.
    """

    arc_length: float
    path_length: float
    fraction: float
    time_from_start: float
    time_remaining: float
    segment: int
    commanded_position: np.ndarray
    measured_position: np.ndarray
    path_deviation: float
    rate: float


@dataclass(frozen=True)
class Outcome:
    """What an execution achieved, from the commands sent and the joint states measured.

    Attributes
    ----------
    arc_length : float
        Arc length of the last command (m): where the arm came to rest.
    execution_time : float
        Seconds from the first to the last command.
    max_path_deviation : float
        Largest distance of the measured tool to the path (m), after the approach.
    max_tracking_error : float
        Largest distance of the measured tool to the commanded one at the same time (m).
    final_distance_to_end : float
        Distance of the last measured tool position to the path's end (m).
    samples : int
        Joint states used.
    """

    arc_length: float
    execution_time: float
    max_path_deviation: float
    max_tracking_error: float
    final_distance_to_end: float
    samples: int


class PathProgress:
    """Progress figures of one execution of a planned trajectory.

    Parameters
    ----------
    robot : RobotModel
        The arm (FK of commanded and measured joints).
    curve : NurbsCurve
        The path (m, base frame).
    path_length : float
        Arc length of the path (m).
    segment_boundaries_s : numpy.ndarray
        (B,) arc lengths of the segment boundaries (m), increasing.
    ts : float
        Sampling period (s).

    Notes
    -----
    The constructor samples the path and builds its search tree (tens of ms
    of CPU): done before the stream starts, so it never competes with it;
    :meth:`start` then gives the streamed samples' arc lengths.
    """

    def __init__(self, robot: RobotModel, curve: NurbsCurve, path_length: float,
                 segment_boundaries_s: npt.ArrayLike, ts: float) -> None:
        self.robot = robot
        self.s = np.zeros(1)
        self.ts = float(ts)
        self.n_approach = 0
        self.path_length = float(path_length)
        self.bounds = np.asarray(segment_boundaries_s, dtype=float)
        u_min, u_max = curve.domain
        count = int(np.clip(self.path_length / PATH_POINT_SPACING_M, PATH_POINTS_MIN,
                            PATH_POINTS_MAX))
        self.path_points = np.asarray(curve.evaluate(np.linspace(u_min, u_max, count)))
        self._tree = cKDTree(self.path_points)
        self._data = robot.make_data()

    def start(self, s: np.ndarray, n_approach: int) -> None:
        """Set the streamed samples: (N,) arc lengths at rate 1 (m), approach samples first.

        Parameters
        ----------
        s : numpy.ndarray
            (N,) arc length of each streamed sample (m), 0 during the approach.
        n_approach : int
            Samples of the approach move before the path's first sample.
        """
        self.s = np.asarray(s, dtype=float)
        self.n_approach = int(n_approach)

    def arc_length_at(self, tau: float) -> float:
        """Return the arc length (m) of trajectory time ``tau`` (s)."""
        return float(np.interp(tau / self.ts, np.arange(len(self.s)), self.s))

    def tool_position(self, q: np.ndarray) -> np.ndarray:
        """Return the tool position (3,) of joints ``q`` (m)."""
        return self.robot.fk(q, self._data)[1]

    def deviation(self, position: npt.ArrayLike) -> float:
        """Return the distance (m) of a tool position (3,) to the path."""
        return float(self._tree.query(np.asarray(position, dtype=float))[0])

    def progress(self, k: int, tau: float, rate: float, q_command: np.ndarray,
                 q_measured: np.ndarray | None, remaining: float,
                 measured_tau: float | None = None) -> "Progress":
        """Return the :class:`Progress` after the command of sample ``k``.

        Parameters
        ----------
        k : int
            Index of the last command sent.
        tau, rate : float
            Its trajectory time (s) and the clock rate.
        q_command : numpy.ndarray
            (n,) the last command (rad).
        q_measured : numpy.ndarray or None
            (n,) the last measured joints (rad), None before the first.
        remaining : float
            Seconds to the last command as scheduled (s).
        measured_tau : float, optional
            Trajectory time (s) of the command that ``q_measured`` belongs
            to (its stamp on the commands' grid). The measurement trails the
            command (drive loop, transport, a distributed-clock buffer:
            seconds on a loaded host), so the path deviation is computed
            only once the measurement itself is past the approach, which
            ends at trajectory time ``n_approach * ts`` whatever the clock
            rate (at a speed scale of 0.5 it takes twice as many commands);
            by default ``tau``, the last command's.
        """
        s_now = self.arc_length_at(tau)
        commanded = self.tool_position(q_command)
        if q_measured is None:
            measured, deviation = np.full(3, np.nan), float("nan")
        else:
            measured = self.tool_position(q_measured)
            on_path = (tau if measured_tau is None else measured_tau) >= (
                self.n_approach * self.ts - 1e-12)
            deviation = self.deviation(measured) if on_path else float("nan")
        segment = int(np.clip(np.searchsorted(self.bounds, s_now, side="right") - 1, 0,
                              max(len(self.bounds) - 2, 0)))
        return Progress(arc_length=s_now, path_length=self.path_length,
                        fraction=s_now / self.path_length if self.path_length > 0 else 1.0,
                        time_from_start=k * self.ts, time_remaining=max(remaining, 0.0),
                        segment=segment, commanded_position=commanded,
                        measured_position=measured, path_deviation=deviation, rate=rate)

    def outcome(self, command_t: np.ndarray, command_q: np.ndarray, command_tau: np.ndarray,
                measured_t: np.ndarray, measured_q: np.ndarray) -> "Outcome":
        """Return the :class:`Outcome` of a finished execution.

        Parameters
        ----------
        command_t : numpy.ndarray
            (K,) time stamp of each command sent (s, any common origin).
        command_q : numpy.ndarray
            (K, n) the commands (rad).
        command_tau : numpy.ndarray
            (K,) their trajectory times (s).
        measured_t, measured_q : numpy.ndarray
            (M,) stamps (s, same origin) and (M, n) joints of the joint states.
        """
        command_t = np.asarray(command_t, dtype=float)
        command_q = np.asarray(command_q, dtype=float)
        command_tau = np.asarray(command_tau, dtype=float)
        arc = self.arc_length_at(float(command_tau[-1])) if command_tau.size else 0.0
        duration = float(command_t[-1] - command_t[0]) if command_t.size else 0.0
        measured_t = np.asarray(measured_t, dtype=float).reshape(-1)
        if command_t.size < 2 or measured_t.size == 0:
            # Nothing measured (open loop, no bridge): (0, n) has no shape to infer.
            return Outcome(arc, duration, float("nan"), float("nan"), float("nan"), 0)
        measured_q = np.asarray(measured_q, dtype=float).reshape(len(measured_t), -1)
        error = tracking_error(self.robot, measured_t, measured_q, command_t, command_q,
                               self.path_points)
        # The path deviation counts from the first command on the path (the
        # approach move before it is not on the path).
        on_path = np.flatnonzero(command_tau >= self.n_approach * self.ts - 1e-12)
        first_on_path = command_t[on_path[0]] if on_path.size else np.inf
        deviation = error.path_deviation_m[error.t >= first_on_path]
        final = self.robot.fk(measured_q[-1], self._data)[1]
        return Outcome(
            arc_length=arc, execution_time=duration,
            max_path_deviation=float(deviation.max()) if deviation.size else float("nan"),
            max_tracking_error=float(error.position_m.max()) if error.position_m.size
            else float("nan"),
            final_distance_to_end=float(np.linalg.norm(final - self.path_points[-1])),
            samples=int(error.t.size))
