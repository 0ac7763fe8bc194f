"""Conversions between ROS messages and the core library's inputs and results.

Everything a service request carries is validated here, at the boundary, and
a bad field raises ``ValueError`` naming it (``request.weights[3] must be >
0``), so the node can answer ``success=false`` and keep serving.
"""

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Path
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from toas_planner.kinematics.link_transforms import rotation_from_xyzw
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.path.bounds import PathBounds, check_path_arrays

if TYPE_CHECKING:
    from builtin_interfaces.msg import Time
    from toas_planner_interfaces.srv import PlanTrajectory

#: A request quaternion whose norm is off by more than this is rejected
#: rather than silently normalised (it is then not a rotation the user meant).
QUATERNION_NORM_TOLERANCE = 1e-3


#: Control points :func:`release_points` frees per step: 0.5-1 ms of
#: deallocation at the 45-110 ns a Point measured on the 2-core test machine.
RELEASE_CHUNK = 10_000


def release_points(message: Any, chunk: int = RELEASE_CHUNK) -> int:
    """Empty ``message.control_points`` in place, freeing its Points ``chunk`` at a time.

    When the last reference to a list of Points goes, CPython frees every
    Point in one C call chain. The interpreter lock stays held and no
    bytecode runs, so the 200 Hz streaming thread of the same process
    cannot send. Measured beside a 5 ms ticker with the streaming thread's
    settings: a request of 3e6 points freed in 143-448 ms with a tick gap
    of as long (47 ms at 1e6, 33 ms at 3e5); a hostile-client test with
    such a request saw a 261 ms late send and a joint8 following-error
    fault. Freed a chunk at a time, the lock changes hands between chunks
    (every 0.2 ms while streaming): the same 3e6 points in 155-245 ms, the
    longest tick gap 11-19 ms. Within that, one step of about 8 ms remains:
    glibc giving the emptied heap back to the OS (``brk``, 8.3 ms in strace).

    Parameters
    ----------
    message : PlanTrajectory.Request or ExecutePath.Goal
        A message with a ``control_points`` field. The field is set to an
        empty list, and the list it held is emptied. That list is also
        emptied for any other holder: a goal and the plan request made from
        it share one list. Release a message only when no one needs it.
    chunk : int
        Points freed per step, >= 1.

    Returns
    -------
    int
        The number of control points the message had.

    Raises
    ------
    ValueError
        If ``chunk`` < 1 (0 would free the whole list in one step, a
        negative one never end).
    """
    if not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"chunk must be an int >= 1, got {chunk!r}")
    points = message.control_points
    message.control_points = []
    n_points = len(points)
    if isinstance(points, list):
        while points:
            del points[-chunk:]
    return n_points


def _finite_list(field: str, values: npt.ArrayLike | Sequence[float]) -> np.ndarray:
    # A request's float64[] fields are array.array (a Sequence, not an ArrayLike).
    array = np.asarray(values, dtype=float)
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        index = int(bad[0][0])
        raise ValueError(f"{field}[{index}] must be finite, got {array[index].tolist()}")
    return array


def curve_from_request(request: "PlanTrajectory.Request", max_control_points: int,
                       bounds: PathBounds | None = None, name: str = "request") -> NurbsCurve:
    """Build the NURBS curve of a PlanTrajectory request.

    Parameters
    ----------
    request : toas_planner_interfaces.srv.PlanTrajectory.Request
        The request (or a message with its path fields: an ExecutePath goal).
    max_control_points : int
        Largest accepted number of control points (a memory bound).
    bounds : toas_planner.path.bounds.PathBounds, optional
        Workspace box, degree, knot and weight ranges, minimum length
        (checked before the curve is built); None checks only the curve's
        own rules.
    name : str
        What the client calls the message, in front of each field name of
        an error (``request.weights[3]``, ``goal.weights[3]``).

    Returns
    -------
    toas_planner.path.nurbs.NurbsCurve

    Raises
    ------
    ValueError
        Naming the field that is wrong, ``name.field``.
    """
    n_points = len(request.control_points)
    if n_points > max_control_points:
        raise ValueError(f"{name}.control_points has {n_points} points, more than the "
                         f"configured limit of {max_control_points}")
    if len(request.knots) > max_control_points + 64 or len(request.weights) > max_control_points:
        raise ValueError(f"{name}.knots/weights are longer than the configured size limit")
    # np.fromiter pulls the values one by one from a generator: bytecode, in
    # which the interpreter lock changes hands. np.asarray of a list of
    # [x, y, z] lists was one C call with the lock held (measured beside a
    # 5 ms ticker: 594 ms and a 299 ms gap for 1e6 points, 57 and 32 ms for
    # 1e5, sizes a large max_control_points lets through; fromiter 340 ms,
    # gaps <= 5.3 ms).
    points = _finite_list(f"{name}.control_points", np.fromiter(
        (v for p in request.control_points for v in (p.x, p.y, p.z)), dtype=float,
        count=3 * n_points).reshape(-1, 3))
    knots = _finite_list(f"{name}.knots", request.knots)
    weights = _finite_list(f"{name}.weights", request.weights)
    if bounds is not None:
        check_path_arrays(int(request.degree), knots, points, weights, bounds, prefix=f"{name}.")
    try:
        return NurbsCurve(degree=int(request.degree), knots=knots, control_points=points,
                          weights=weights)
    except ValueError as exc:
        # NurbsCurve's messages start with the field's own name (weights[3] ...).
        raise ValueError(f"{name}.{exc}") from None


def plan_request(curve: NurbsCurve, method: str = "toas", limits: str = "",
                 execute: bool = False, rotation: npt.ArrayLike | None = None,
                 message: Any = None) -> Any:
    """Return a PlanTrajectory request (or fill ``message``) for a NURBS curve.

    The inverse of :func:`curve_from_request`.

    Parameters
    ----------
    curve : toas_planner.path.nurbs.NurbsCurve
        The path (m, base frame).
    method, limits : str
        Request fields (empty = the node's defaults).
    execute : bool
        Stream the result after planning.
    rotation : numpy.ndarray, optional
        (3, 3) tool orientation; None sends the all-zero quaternion, i.e.
        the node's configured default.
    message : toas_planner_interfaces.action.ExecutePath.Goal, optional
        A message with the same path fields to fill instead; ``execute`` is
        then not set.

    Returns
    -------
    toas_planner_interfaces.srv.PlanTrajectory.Request or ExecutePath.Goal
        ``message`` when given, filled in.
    """
    from toas_planner_interfaces.srv import PlanTrajectory

    request = PlanTrajectory.Request() if message is None else message
    request.degree = int(curve.degree)
    request.knots = np.asarray(curve.knots, dtype=float).tolist()
    request.control_points = [Point(x=float(x), y=float(y), z=float(z))
                              for x, y, z in curve.control_points]
    request.weights = np.asarray(curve.weights, dtype=float).tolist()
    request.orientation = (Quaternion(x=0.0, y=0.0, z=0.0, w=0.0) if rotation is None
                           else quaternion_from_rotation(rotation))
    request.method = method
    request.limits = limits
    if message is None:
        request.execute = bool(execute)
    return request


def rotation_from_quaternion(q: Quaternion,
                             field: str = "request.orientation") -> np.ndarray | None:
    """Return the rotation matrix of a quaternion, or None for all zeros.

    Parameters
    ----------
    q : geometry_msgs.msg.Quaternion
        Orientation (x, y, z, w); all four zero selects the configured default.
    field : str
        Name used in error messages.

    Returns
    -------
    numpy.ndarray or None
        (3, 3) rotation matrix, base frame.

    Raises
    ------
    ValueError
        For non-finite values or a norm that is not 1 within tolerance.
    """
    xyzw = np.array([q.x, q.y, q.z, q.w], dtype=float)
    if not np.all(np.isfinite(xyzw)):
        raise ValueError(f"{field} must be finite, got {xyzw.tolist()}")
    norm = float(np.linalg.norm(xyzw))
    if norm == 0.0:
        return None
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise ValueError(f"{field} must be a unit quaternion (or all zero for the default), "
                         f"got norm {norm:.6g}")
    return rotation_from_xyzw(*(xyzw / norm))


def quaternion_from_rotation(rotation: npt.ArrayLike) -> Quaternion:
    """Return the geometry_msgs Quaternion of a (3, 3) rotation matrix."""
    m = np.asarray(rotation, dtype=float)
    trace = np.trace(m)
    if trace > 0:
        k = 2.0 * math.sqrt(trace + 1.0)
        w, x, y, z = 0.25 * k, (m[2, 1] - m[1, 2]) / k, (m[0, 2] - m[2, 0]) / k, \
            (m[1, 0] - m[0, 1]) / k
    else:
        i = int(np.argmax(np.diag(m)))
        j, k_ = (i + 1) % 3, (i + 2) % 3
        k = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k_, k_])
        xyz = np.empty(3)
        xyz[i] = 0.25 * k
        xyz[j] = (m[j, i] + m[i, j]) / k
        xyz[k_] = (m[k_, i] + m[i, k_]) / k
        w = (m[k_, j] - m[j, k_]) / k
        x, y, z = xyz
    return Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))


def duration_msg(seconds: float) -> Duration:
    """Return a builtin_interfaces Duration of ``seconds`` (>= 0), nanosecond-exact."""
    total_ns = int(round(seconds * 1e9))
    return Duration(sec=total_ns // 1_000_000_000, nanosec=total_ns % 1_000_000_000)


def joint_trajectory_msg(joint_names: Sequence[str], t: np.ndarray, q: npt.ArrayLike,
                         qd: npt.ArrayLike, qdd: npt.ArrayLike, stamp: "Time | None" = None,
                         frame_id: str = "") -> JointTrajectory:
    """Return a JointTrajectory with one point per sample.

    Parameters
    ----------
    joint_names : sequence of str
        Length n.
    t : numpy.ndarray
        Shape (N,): time from start of each sample (s).
    q, qd, qdd : numpy.ndarray
        Shape (N, n): positions (rad), velocities (rad/s), accelerations (rad/s^2).
    stamp : builtin_interfaces.msg.Time, optional
        Header stamp (start time of the trajectory); zero means "now" to a controller.
    frame_id : str
        Header frame.

    Returns
    -------
    trajectory_msgs.msg.JointTrajectory
    """
    msg = JointTrajectory()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.joint_names = list(joint_names)
    q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
    msg.points = [
        JointTrajectoryPoint(positions=q[k].tolist(), velocities=qd[k].tolist(),
                             accelerations=qdd[k].tolist(),
                             time_from_start=duration_msg(float(t[k])))
        for k in range(len(t))
    ]
    return msg


def path_msg(positions: npt.ArrayLike, rotation: npt.ArrayLike, frame_id: str,
             stamp: "Time") -> Path:
    """Return a nav_msgs Path of tool poses.

    Parameters
    ----------
    positions : numpy.ndarray
        Shape (N, 3): tool positions (m) in ``frame_id``.
    rotation : numpy.ndarray
        (3, 3) fixed tool orientation.
    frame_id : str
        Frame of the poses (the robot base).
    stamp : builtin_interfaces.msg.Time
        Stamp of the header and of every pose.

    Returns
    -------
    nav_msgs.msg.Path
    """
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    orientation = quaternion_from_rotation(rotation)
    for x, y, z in np.asarray(positions, dtype=float):
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose = Pose(position=Point(x=float(x), y=float(y), z=float(z)),
                         orientation=orientation)
        msg.poses.append(pose)
    return msg


def series_msg(series: Mapping[str, npt.ArrayLike]) -> Float64MultiArray:
    """Return a Float64MultiArray holding equally long named series row by row.

    Parameters
    ----------
    series : dict of str -> array_like
        Label -> values, all of the same length N; labels carry units
        (``"s_m"``, ``"v_lim_m_s"``).

    Returns
    -------
    std_msgs.msg.Float64MultiArray
        ``layout.dim[0]`` lists the rows with the labels joined by ``,``;
        ``layout.dim[1]`` is the sample axis.
    """
    rows = [np.asarray(v, dtype=float).ravel() for v in series.values()]
    n = len(rows[0]) if rows else 0
    if any(len(r) != n for r in rows):
        raise ValueError("series must all have the same length")
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=",".join(series), size=len(rows), stride=len(rows) * n),
        MultiArrayDimension(label="sample", size=n, stride=n),
    ]
    msg.data = np.concatenate(rows).tolist() if rows else []
    return msg


def series_from_msg(msg: Float64MultiArray) -> dict[str, np.ndarray]:
    """Invert :func:`series_msg`: return ``{label: (N,) numpy array}`` in the message's units."""
    labels = msg.layout.dim[0].label.split(",") if msg.layout.dim else []
    n = msg.layout.dim[1].size if len(msg.layout.dim) > 1 else 0
    data = np.asarray(msg.data, dtype=float)
    return {label: data[i * n:(i + 1) * n] for i, label in enumerate(labels)}


def joint_state_msg(joint_names: Sequence[str], position: Iterable[float],
                    velocity: Iterable[float], stamp: "Time") -> JointState:
    """Return a JointState with positions (rad) and velocities (rad/s), one per joint name."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(joint_names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    return msg
