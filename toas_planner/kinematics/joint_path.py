"""The joint path q(s) along arc length and its derivatives q'(s), q''(s).

A :class:`JointPath` interpolates CLIK nodes ``(s_k, q_k, q'_k, q''_k)``
(:func:`toas_planner.kinematics.clik.track_path`) by a piecewise quintic Hermite
polynomial: on each interval it matches q, q' and q'' at both ends, so the
interpolant is C2, its q' and q'' at the nodes are the exact differential-
kinematics values, and between nodes the task error of FK(q(s)) vanishes
with its first two derivatives at both ends (error ~ h^6).

Joint velocity and acceleration of a motion s(t) along the path follow by
the chain rule::

    qd = q'(s) * sd,    qdd = q'(s) * sdd + q''(s) * sd**2.
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING, List, Optional, Tuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from toas_planner import tolerances
from toas_planner.kinematics.clik import (ArcLengthCurve, ClikOptions, ClikOutcome, ClikResult,
                                          ClikStatus, TrackState, increasing_steps,
                                          rows_by_value, track_path_resumable)
from toas_planner.kinematics.robot import default_tool_rotation
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.scurve.tables import HAVE_NUMBA

if TYPE_CHECKING:
    from toas_planner.kinematics.joint_limits import JointLimits
    from toas_planner.kinematics.robot import RobotData, RobotModel

__all__ = ["JointPath", "JointPathResult", "task_errors"]


def task_errors(robot: "RobotModel", data: "RobotData", q: ArrayLike, positions: ArrayLike,
                R_target: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
    """Tool position and orientation errors of configurations against targets.

    Parameters
    ----------
    robot : toas_planner.kinematics.robot.RobotModel
    data : toas_planner.kinematics.robot.RobotData
    q : numpy.ndarray
        (N, 9) joint angles (rad).
    positions : numpy.ndarray
        (N, 3) target tool positions (m).
    R_target : numpy.ndarray
        (3, 3) target tool orientation.

    Returns
    -------
    position_error : numpy.ndarray
        (N,) distance of the tool origin from its target (m).
    orientation_error : numpy.ndarray
        (N,) rotation angle between tool and target orientation (rad).
    """
    model, pdata, fid = robot.pinocchio_model, data.pin_data, robot.tool_frame_id
    q = np.asarray(q, dtype=float)
    n = len(q)
    positions = np.asarray(positions, dtype=float)
    tool_p = np.empty((n, 3))
    tool_R = np.empty((n, 3, 3))
    for k in range(n):
        pin.forwardKinematics(model, pdata, q[k])
        placement = pin.updateFramePlacement(model, pdata, fid)
        tool_p[k] = placement.translation
        tool_R[k] = placement.rotation
    pos_err = np.linalg.norm(tool_p - positions, axis=1)
    # Rotation angle of R_target R^T from its trace, clipped against rounding.
    trace = np.einsum("ij,kij->k", np.asarray(R_target, dtype=float), tool_R)
    cos_angle = np.clip(0.5 * (trace - 1.0), -1.0, 1.0)
    # arccos loses precision near 0; use the skew part for small angles instead.
    relative = np.einsum("ij,kjl->kil", np.asarray(R_target, dtype=float),
                         np.transpose(tool_R, (0, 2, 1)))
    skew = 0.5 * np.stack([relative[:, 2, 1] - relative[:, 1, 2],
                           relative[:, 0, 2] - relative[:, 2, 0],
                           relative[:, 1, 0] - relative[:, 0, 1]], axis=1)
    rot_err = np.arctan2(np.linalg.norm(skew, axis=1), cos_angle)
    return pos_err, rot_err


#: Tests set this to False to find the midpoint errors by Pinocchio alone (the reference).
_COMPILED_TASK_ERRORS = True

#: Least gap (m or rad) between the refinement tolerance and the errors the
#: compiled kinematics may decide (:func:`_refinement_errors`): twice their
#: 1e-12 agreement with Pinocchio's (a row below the tolerance by this much
#: by the one is below it by the other).
_EXACT_GAP = 2e-12


def _refinement_errors(robot: "RobotModel", data: "RobotData", q: np.ndarray,
                       positions: np.ndarray, R_target: np.ndarray,
                       exact_above: float) -> Tuple[np.ndarray, np.ndarray]:
    """:func:`task_errors` wherever either error is above ``exact_above``; close to it elsewhere.

    FK by Pinocchio, one Python call per configuration, was a fifth of
    :meth:`JointPath.from_path` on the diamond; the serial chain's compiled
    kinematics
    (:func:`toas_planner.kinematics.compiled_clik.task_errors_loop`) find
    the errors of all configurations in one call, within 1e-12 of
    Pinocchio's (tested), and the few rows where either is above
    ``exact_above`` are found again by :func:`task_errors`, bit for bit.
    With ``exact_above`` half the refinement tolerance (at most the
    tolerance less :data:`_EXACT_GAP`), every error that is compared with
    the tolerance and found above it is Pinocchio's, and one found below it
    is below ``exact_above`` by the compiled kinematics, so more than 1e-12
    below the tolerance by Pinocchio's: the intervals refined are those
    that :func:`task_errors` would refine.

    Parameters
    ----------
    robot, data, q, positions, R_target
        As :func:`task_errors`.
    exact_above : float
        Errors (m or rad) above which the row is :func:`task_errors`'s.

    Returns
    -------
    position_error, orientation_error : numpy.ndarray
        (N,) as :func:`task_errors`.
    """
    chain = robot.serial_chain
    if not (_COMPILED_TASK_ERRORS and HAVE_NUMBA and chain is not None):
        return task_errors(robot, data, q, positions, R_target)
    from toas_planner.kinematics import compiled_clik

    def array(x: ArrayLike) -> np.ndarray:
        # C-ordered and writable: the types the warm-up compiled for.
        return np.require(np.asarray(x, dtype=float), requirements=["C", "W"])
    q = array(q)
    pos_err = np.empty(q.shape[0])
    rot_err = np.empty(q.shape[0])
    compiled_clik.task_errors_loop(*compiled_clik.chain_arguments(chain), q, array(positions),
                                   array(R_target), pos_err, rot_err)
    # Not ~(<=): a NaN error is Pinocchio's too.
    again = np.flatnonzero(~((pos_err <= exact_above) & (rot_err <= exact_above)))
    if again.size:
        pos_err[again], rot_err[again] = task_errors(
            robot, data, q[again], np.asarray(positions, dtype=float)[again], R_target)
    return pos_err, rot_err


def _array(value: ArrayLike, name: str, shape_tail: Tuple[int, ...]) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(N" + "".join(f", {d}" for d in shape_tail) + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}[{', '.join(str(int(i)) for i in bad)}] must be finite")
    return arr


class JointPath:
    """Piecewise quintic Hermite joint path q(s) through CLIK nodes.

    Parameters
    ----------
    s : array_like
        (N,) strictly increasing node arc lengths (m), N >= 2.
    q : array_like
        (N, n) joint angles at the nodes (rad).
    dq_ds : array_like
        (N, n) q'(s) at the nodes (rad/m).
    d2q_ds2 : array_like
        (N, n) q''(s) at the nodes (rad/m^2).
    """

    def __init__(self, s: ArrayLike, q: ArrayLike, dq_ds: ArrayLike,
                 d2q_ds2: ArrayLike) -> None:
        s = _array(s, "s", ())
        if s.size < 2:
            raise ValueError(f"s must hold at least 2 nodes, got {s.size}")
        steps = increasing_steps(s)
        if np.ndim(q) != 2:
            raise ValueError(f"q must have shape (N, n), got {np.shape(q)}")
        n = np.shape(q)[1]
        q = _array(q, "q", (n,))
        dq = _array(dq_ds, "dq_ds", (n,))
        ddq = _array(d2q_ds2, "d2q_ds2", (n,))
        for name, arr in (("q", q), ("dq_ds", dq), ("d2q_ds2", ddq)):
            if arr.shape[0] != s.size:
                raise ValueError(f"{name} must have {s.size} rows (one per node), "
                                 f"got {arr.shape[0]}")
        # Power-basis coefficients in sigma = s - s_k of each interval.
        h = steps[:, None]
        delta0 = q[1:] - (q[:-1] + h * dq[:-1] + 0.5 * h * h * ddq[:-1])
        delta1 = dq[1:] - (dq[:-1] + h * ddq[:-1])
        delta2 = ddq[1:] - ddq[:-1]
        coef = np.empty((s.size - 1, 6, n))
        coef[:, 0] = q[:-1]
        coef[:, 1] = dq[:-1]
        coef[:, 2] = 0.5 * ddq[:-1]
        coef[:, 3] = (20 * delta0 - 8 * h * delta1 + h * h * delta2) / (2 * h ** 3)
        coef[:, 4] = (-30 * delta0 + 14 * h * delta1 - 2 * h * h * delta2) / (2 * h ** 4)
        coef[:, 5] = (12 * delta0 - 6 * h * delta1 + h * h * delta2) / (2 * h ** 5)
        # Each order's coefficients are formed on first use (the same
        # operations whenever they run): the refinement passes of
        # from_path discard all but the last joint path after evaluating
        # q(s) alone, and no planning stage asks for order 3.
        self._base = coef
        self._coefs: List[Optional[np.ndarray]] = [None] * 4
        for arr in (s, q, dq, ddq):
            arr.setflags(write=False)
        self._s, self._q, self._dq, self._ddq = s, q, dq, ddq

    @classmethod
    def from_clik(cls, result: ClikResult) -> "JointPath":
        """Build from a successful :class:`toas_planner.kinematics.clik.ClikResult`.

        Raises
        ------
        ValueError
            If the result is not a success or has fewer than 2 samples.
        """
        if not result.ok:
            raise ValueError(f"result must be a successful ClikResult, got status "
                             f"{result.status.value}: {result.message}")
        return cls(result.s, result.q, result.dq_ds, result.d2q_ds2)

    @classmethod
    def from_path(cls, robot: "RobotModel", path: ArcLengthCurve,
                  R_target: Optional[ArrayLike] = None, spacing: float = 1e-3,
                  q_start: Optional[ArrayLike] = None, limits: Optional["JointLimits"] = None,
                  options: Optional[ClikOptions] = None, refine_tol: Optional[float] = None,
                  min_spacing: float = 1e-9) -> "JointPathResult":
        """Track a whole path by CLIK and interpolate it, refining where needed.

        Nodes start uniform at ``spacing``. Where a sample converges far
        from its prediction (the path bends too sharply for the spacing),
        the interval before it is split in four and the path re-tracked.
        Wherever FK of the interpolant at
        an interval's midpoint misses the path by more than ``refine_tol``
        (position, m, or orientation, rad), the interval is split in four and
        the path re-tracked; this resolves sharp features (the butterfly has
        curvature radii of 0.1 mm) that 1 mm nodes cannot.

        Parameters
        ----------
        robot : toas_planner.kinematics.robot.RobotModel
        path : ArcLengthCurve
            ``path.path(s, order)`` and ``path.length`` as for
            :func:`toas_planner.kinematics.clik.track_path`.
        R_target : array_like, optional
            (3, 3) fixed tool orientation; default tool z along base +x.
        spacing : float
            Initial uniform node spacing (m).
        q_start, limits, options
            As :func:`toas_planner.kinematics.clik.track_path`.
        refine_tol : float, optional
            Midpoint FK tolerance (m and rad); default 1/100 of
            ``tolerances.PATH_POSITION_M`` (the interpolation error peaks at
            the midpoint and the margin covers the rest of the interval).
        min_spacing : float
            Smallest node spacing refinement may create (m); 1 nm resolves
            near-cusps of a few micrometres radius (1e-7 m did not).

        Returns
        -------
        JointPathResult
            ``joint_path`` is None unless ``ok``.
        """
        for name, value in (("spacing", spacing), ("min_spacing", min_spacing)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        refine_tol = 0.01 * tolerances.PATH_POSITION_M if refine_tol is None else refine_tol
        if not (np.isfinite(refine_tol) and refine_tol > 0):
            raise ValueError(f"refine_tol must be finite and > 0, got {refine_tol}")
        length = float(path.length)
        if not (np.isfinite(length) and length > 0):
            raise ValueError(f"path.length must be finite and > 0, got {length}")
        n_nodes = max(2, int(np.ceil(length / spacing - 1e-9)) + 1)
        s = np.linspace(0.0, length, n_nodes)
        R = default_tool_rotation() if R_target is None else np.asarray(R_target, dtype=float)
        data = robot.make_data()
        state: Optional[TrackState] = None
        # The previous pass's nodes, midpoints, their targets and errors:
        # refinements add a few nodes to thousands and re-track from the
        # first, so most of them are the same (see _MidpointErrors).
        previous = _MidpointErrors(path)
        while True:
            # Each refinement re-tracks from the first node it added: the
            # samples before it are the previous run's (bit for bit the same).
            clik, state = track_path_resumable(robot, path, s, R_target, q_start, limits,
                                               options, state)
            if not clik.ok:
                k = int(np.searchsorted(s, clik.failed_s)) if clik.failed_s is not None else 0
                if (clik.status is ClikStatus.DISCONTINUITY and 0 < k < s.size
                        and (s[k] - s[k - 1]) / 4 >= min_spacing):
                    # The predictor q + h q' + h^2/2 q'' overshot: where the
                    # path bends sharply (next to a cusp the curvature grows
                    # without bound) the nodes must be closer. Quarter the
                    # interval and track again.
                    s = np.union1d(s, s[k - 1] + (s[k] - s[k - 1]) * np.array([0.25, 0.5, 0.75]))
                    continue
                return JointPathResult(clik.status, None, clik, clik.message)
            joint_path = cls.from_clik(clik)
            mid = 0.5 * (s[:-1] + s[1:])
            # Below 2 * _EXACT_GAP the half tolerance would leave less than the
            # compiled errors' 1e-12 to Pinocchio's: every row is Pinocchio's.
            pos_err, rot_err = previous.errors(robot, data, joint_path, mid, R,
                                               min(0.5 * refine_tol, refine_tol - _EXACT_GAP))
            bad = np.flatnonzero((pos_err > refine_tol) | (rot_err > refine_tol))
            if bad.size == 0:
                return JointPathResult(ClikStatus.SUCCESS, joint_path, clik,
                                       f"{s.size} nodes, midpoint FK error <= {refine_tol:.1e}")
            width = s[bad + 1] - s[bad]
            if width.min() / 4 < min_spacing:
                i = int(bad[np.argmin(width)])
                return JointPathResult(
                    ClikStatus.INTERPOLATION, None, clik,
                    f"FK of the joint path misses the path by {pos_err[i]:.3g} m / "
                    f"{rot_err[i]:.3g} rad at s = {mid[i]:.6f} m even at node spacing "
                    f"{width.min():.3g} m (min_spacing = {min_spacing})")
            extra = s[bad][:, None] + width[:, None] * np.array([0.25, 0.5, 0.75])[None, :]
            s = np.union1d(s, extra.ravel())

    @property
    def length(self) -> float:
        """float: arc length covered, last node minus first (m)."""
        return float(self._s[-1] - self._s[0])

    @property
    def s_nodes(self) -> np.ndarray:
        """numpy.ndarray: (N,) node arc lengths (m)."""
        return self._s

    @property
    def q_nodes(self) -> np.ndarray:
        """numpy.ndarray: (N, n) node joint angles (rad)."""
        return self._q

    @property
    def n_joints(self) -> int:
        """int: number of joints n."""
        return self._q.shape[1]

    def coefficients(self, order: int) -> np.ndarray:
        """Return the power-basis coefficients of the ``order``-th derivative.

        Parameters
        ----------
        order : int
            0, 1, 2 or 3, as for :meth:`q`.

        Returns
        -------
        numpy.ndarray
            (N - 1, 6 - order, n) read-only: per interval ``[s_k, s_k+1]``
            the coefficients of ``sigma = s - s_k`` (m), lowest power first,
            the one of ``sigma^j`` in rad/m^(order + j) (:meth:`q` evaluates
            them by Horner's scheme).
        """
        if order not in (0, 1, 2, 3):
            raise ValueError(f"order must be 0, 1, 2 or 3, got {order}")
        return self._coefficients(order)

    def _coefficients(self, order: int) -> np.ndarray:
        """Return :meth:`coefficients` of ``order``, formed on the first call.

        A race of two threads forms the same array twice (one is kept).
        """
        c = self._coefs[order]
        if c is None:
            powers = np.arange(6, dtype=float)
            factor = np.ones(6 - order)
            for j in range(order):
                factor *= powers[order:] - j
            c = np.ascontiguousarray(self._base[:, order:] * factor[None, :, None])
            c.setflags(write=False)
            self._coefs[order] = c
        return c

    def q(self, s: ArrayLike, order: int = 0) -> np.ndarray:
        """Evaluate the joint path or a derivative w.r.t. arc length.

        Parameters
        ----------
        s : float or array_like
            Arc length(s) in [s_nodes[0], s_nodes[-1]] (m).
        order : int
            0: q(s) (rad); 1: q'(s) (rad/m); 2: q''(s) (rad/m^2);
            3: q'''(s) of the interpolant (rad/m^3, piecewise quadratic,
            not an exact kinematic value).

        Returns
        -------
        numpy.ndarray
            (n,) for scalar ``s``, else (N, n).
        """
        if order not in (0, 1, 2, 3):
            raise ValueError(f"order must be 0, 1, 2 or 3, got {order}")
        s_arr = np.asarray(s, dtype=float)
        scalar = s_arr.ndim == 0
        s_arr = np.atleast_1d(s_arr)
        if s_arr.ndim != 1:
            raise ValueError(f"s must be a scalar or 1-D array, got shape {s_arr.shape}")
        lo, hi = self._s[0], self._s[-1]
        slack = tolerances.ARC_LENGTH_M * max(1.0, abs(hi))
        if s_arr.size and not (np.all(s_arr >= lo - slack) and np.all(s_arr <= hi + slack)):
            bad = int(np.flatnonzero(~((s_arr >= lo - slack) & (s_arr <= hi + slack)))[0])
            raise ValueError(f"s[{bad}] = {s_arr[bad]} is outside [{lo}, {hi}]")
        if HAVE_NUMBA:
            from toas_planner.kinematics import compiled

            # The same operations per point and joint as below, without the
            # (N, 6, n) gather (tested bit for bit); s copied so that one
            # compiled signature serves read-only and strided queries alike.
            out = np.empty((s_arr.size, self._q.shape[1]))
            compiled.horner_loop(self._s, self._coefficients(order), np.array(s_arr, dtype=float),
                                 out)
            return out[0] if scalar else out
        return self._numpy_q(s_arr, order, scalar)

    def _numpy_q(self, s_arr: np.ndarray, order: int, scalar: bool) -> np.ndarray:
        """:meth:`q` in numpy: the reference of the compiled loop."""
        idx = np.searchsorted(self._s, s_arr, side="right") - 1
        np.clip(idx, 0, self._s.size - 2, out=idx)
        sigma = (s_arr - self._s[idx])[:, None]
        coef = self._coefficients(order)[idx]
        out = coef[:, -1].copy()
        for j in range(coef.shape[1] - 2, -1, -1):
            out *= sigma
            out += coef[:, j]
        return out[0] if scalar else out


class _MidpointErrors:
    """The midpoint task errors of :meth:`JointPath.from_path`'s passes, each from the last.

    ``errors(..., exact_above)`` of a pass equals, bit for bit,
    ``_refinement_errors(robot, data, joint_path.q(mid), path.path(mid, 0), R,
    exact_above)`` (tested), and so ``task_errors`` wherever either error
    is above ``exact_above``: the targets ``path.path(mid, 0)`` of midpoints the previous
    pass had are its own (an
    :class:`~toas_planner.path.arc_length.ArcLengthPath` evaluates every
    point on its own, :func:`~toas_planner.kinematics.clik.rows_by_value`),
    and the errors of the leading intervals whose both nodes are the
    previous pass's, bit for bit (a re-track copies the samples before the
    first new node), are the previous errors: FK of the same configuration
    against the same target, one sample at a time.
    """

    def __init__(self, path: ArcLengthCurve) -> None:
        """Start without a previous pass along ``path``."""
        self._path = path
        self._reuse = isinstance(path, ArcLengthPath)
        self._joint_path: Optional[JointPath] = None
        self._mid: Optional[np.ndarray] = None
        self._targets: Optional[np.ndarray] = None
        self._pos: Optional[np.ndarray] = None
        self._rot: Optional[np.ndarray] = None

    def errors(self, robot: "RobotModel", data: "RobotData", joint_path: JointPath,
               mid: np.ndarray, R_target: np.ndarray,
               exact_above: float) -> Tuple[np.ndarray, np.ndarray]:
        """Return :func:`_refinement_errors` of ``joint_path`` at the midpoints ``mid`` (m).

        Parameters
        ----------
        robot, data
            As :func:`task_errors`.
        joint_path : JointPath
            This pass's joint path.
        mid : numpy.ndarray
            (N - 1,) the midpoints of its node intervals (m).
        R_target : numpy.ndarray
            (3, 3) target tool orientation.
        exact_above : float
            As :func:`_refinement_errors` (m and rad); the same in every pass.

        Returns
        -------
        position_error, orientation_error : numpy.ndarray
            (N - 1,) as :func:`task_errors`.
        """
        def positions(x: np.ndarray) -> np.ndarray:
            return np.asarray(self._path.path(x, 0), dtype=float).reshape(-1, 3)
        if not self._reuse:
            targets = positions(mid)
            keep = 0
        else:
            targets = rows_by_value(mid, self._mid, self._targets, positions)
            keep = self._shared_intervals(joint_path)
        pos_err = np.empty(mid.size)
        rot_err = np.empty(mid.size)
        if keep:
            assert self._pos is not None and self._rot is not None  # kept from a pass
            pos_err[:keep], rot_err[:keep] = self._pos[:keep], self._rot[:keep]
        if keep < mid.size:
            pos_err[keep:], rot_err[keep:] = _refinement_errors(
                robot, data, joint_path.q(mid[keep:]), targets[keep:], R_target, exact_above)
        self._joint_path, self._mid, self._targets = joint_path, mid, targets
        self._pos, self._rot = pos_err, rot_err
        return pos_err, rot_err

    def _shared_intervals(self, joint_path: JointPath) -> int:
        """Return how many leading intervals have both nodes the previous pass's, bit for bit."""
        old = self._joint_path
        if old is None:
            return 0
        m = min(old.s_nodes.size, joint_path.s_nodes.size)
        differs = old.s_nodes[:m].view(np.int64) != joint_path.s_nodes[:m].view(np.int64)
        for a, b in ((old._q, joint_path._q), (old._dq, joint_path._dq),
                     (old._ddq, joint_path._ddq)):
            differs |= np.any(a[:m].view(np.int64) != b[:m].view(np.int64), axis=1)
        first = np.flatnonzero(differs)
        same_nodes = int(first[0]) if first.size else m
        return max(0, same_nodes - 1)


@dataclass(frozen=True, eq=False)
class JointPathResult(ClikOutcome):
    """Result of :meth:`JointPath.from_path`.

    Attributes
    ----------
    status : toas_planner.kinematics.clik.ClikStatus
        ``SUCCESS`` (``ok``) when the whole path was tracked.
    joint_path : JointPath or None
        The interpolated path when ``ok``.
    clik : toas_planner.kinematics.clik.ClikResult
        The underlying CLIK run (failing arc length and residual on failure).
    message : str
    """

    status: ClikStatus
    joint_path: Optional[JointPath]
    clik: ClikResult
    message: str
