"""Closed-loop inverse kinematics (CLIK) of the 6-D tool task along a path.

Task: tool position on the path ``p(s)`` and a fixed tool orientation
``R_target`` (default :func:`default_tool_rotation`, tool z along base +x).
The arm has 9 joints, so 3 degrees of redundancy remain; they are resolved
in the null space of the task Jacobian by descending the joint-limit cost

    H(q) = 1/2 * sum(((q_i - c_i) / r_i)**2),  c = mid-range, r = half-range,

i.e. the joint path is the integral curve of the vector field

    q'(s) = J+(q) xi(s) + N(q) z(q),   xi = (dp/ds, 0),  z = -k grad H(q),

with ``J+ = J^T (J J^T)^-1``, ``N = I - J+ J`` and ``k`` the null-space gain
(rad^2/m). Its exact derivative along the path is

    q''(s) = N g + J+ (xi' - J' q'),   g = J'^T c + z',  c = (J J^T)^-1 (xi - J z),

(J' = dJ/ds along q', z' = -k W q', W = diag(1 / r**2)), used both as the
second-order predictor from sample to sample and by
:mod:`toas_planner.kinematics.joint_path` for the Hermite interpolant. Each predicted
sample is then corrected by Newton steps ``dq = J+ e`` on the pose error
``e = (p* - p, log(R* R^T))`` until ``|e| <= tolerances.IK_POSE``.

Failures (unreachable sample, joint limit, singularity, branch jump) are
returned as a :class:`ClikResult` with a status, the failing arc length and
its residual, never raised.
"""

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Optional, Protocol, Tuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.linalg import lapack

from toas_planner import tolerances
from toas_planner.kinematics.robot import default_tool_rotation
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.scurve.tables import HAVE_NUMBA

if TYPE_CHECKING:
    from toas_planner.kinematics.joint_limits import JointLimits
    from toas_planner.kinematics.robot import RobotModel

__all__ = [
    "ArcLengthCurve", "ClikStatus", "ClikOptions", "ClikOutcome", "ClikResult", "IkSolution",
    "TrackState", "track_path", "track_path_resumable", "solve_pose", "increasing_steps",
    "optimal_configuration", "pose_error", "default_tool_rotation",
]


class ArcLengthCurve(Protocol):
    """What CLIK tracks: a path parametrised by arc length (e.g. ``ArcLengthPath``)."""

    @property
    def length(self) -> float:
        """Arc length of the whole path (m)."""

    def path(self, s: ArrayLike, order: int = 0) -> np.ndarray:
        """Return (N, 3): positions (m), unit tangents or curvature vectors (1/m) at ``s``."""


class ClikStatus(enum.Enum):
    """Outcome of a CLIK run."""

    SUCCESS = "success"
    #: The pose error of a sample did not fall below the tolerance.
    UNREACHABLE = "unreachable"
    #: A converged sample has a joint on or outside its position limit.
    JOINT_LIMIT = "joint_limit"
    #: |q'(s)| exceeded ``options.max_dq_ds`` or J J^T is not positive definite.
    SINGULAR = "singular"
    #: A sample converged to a configuration far from its prediction.
    DISCONTINUITY = "discontinuity"
    #: (JointPath.from_path) FK of the interpolant misses the path between
    #: nodes even at the finest node spacing allowed.
    INTERPOLATION = "interpolation"


@dataclass(frozen=True)
class ClikOptions:
    """Tuning of :func:`track_path` and :func:`solve_pose`.

    Parameters
    ----------
    tolerance : float
        Pose-error norm at which a sample is converged (m and rad combined).
    null_space_gain : float
        ``k`` of the joint-limit descent in the null space (rad^2/m): the
        self-motion relaxes towards mid-range over path lengths ~ 1/(k W).
    max_corrector_iterations : int
        Newton steps per path sample before falling back to the damped
        solver.
    max_iterations : int
        Damped Newton steps of the first sample and of fallbacks.
    max_step_rad : float
        Largest joint change of one damped step (rad).
    max_dq_ds : float
        Largest |q'(s)| component accepted (rad/m); above it the arm is
        taken to be at a singularity.
    max_joint_jump_rad : float
        Largest joint difference between a converged sample and its
        prediction (rad); above it the solver changed branch.
    """

    tolerance: float = tolerances.IK_POSE
    null_space_gain: float = 100.0
    max_corrector_iterations: int = 6
    max_iterations: int = 300
    max_step_rad: float = 0.2
    max_dq_ds: float = 200.0
    max_joint_jump_rad: float = 0.05

    def __post_init__(self) -> None:
        """Validate every field (ValueError naming it)."""
        for name in ("tolerance", "max_step_rad", "max_dq_ds", "max_joint_jump_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if not (np.isfinite(self.null_space_gain) and self.null_space_gain >= 0):
            raise ValueError(f"null_space_gain must be finite and >= 0, "
                             f"got {self.null_space_gain}")
        for name in ("max_corrector_iterations", "max_iterations"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value}")


class ClikOutcome:
    """Base of the results that carry a :class:`ClikStatus` (each declares the field)."""

    status: ClikStatus

    @property
    def ok(self) -> bool:
        """bool: True when ``status`` is :attr:`ClikStatus.SUCCESS`."""
        return self.status is ClikStatus.SUCCESS


@dataclass(frozen=True, eq=False)
class ClikResult(ClikOutcome):
    """Joint samples along a path, or why they stop.

    Attributes
    ----------
    status : ClikStatus
        ``SUCCESS`` (``ok``) when every sample converged.
    s : numpy.ndarray
        (N,) arc lengths of the converged samples (m); on failure the
        converged prefix only.
    q : numpy.ndarray
        (N, 9) joint angles (rad).
    dq_ds : numpy.ndarray
        (N, 9) q'(s) (rad/m).
    d2q_ds2 : numpy.ndarray
        (N, 9) q''(s) (rad/m^2).
    residual : numpy.ndarray
        (N,) pose-error norm of each sample.
    failed_s : float or None
        Arc length of the first failing sample (m).
    failed_residual : float or None
        Pose-error norm reached at ``failed_s``.
    message : str
    iterations : int
        Newton steps taken in total.
    """

    status: ClikStatus
    s: np.ndarray
    q: np.ndarray
    dq_ds: np.ndarray
    d2q_ds2: np.ndarray
    residual: np.ndarray
    failed_s: Optional[float]
    failed_residual: Optional[float]
    message: str
    iterations: int


@dataclass(frozen=True, eq=False)
class IkSolution(ClikOutcome):
    """One pose solved by :func:`solve_pose` or :func:`optimal_configuration`.

    Attributes
    ----------
    status : ClikStatus
        ``SUCCESS`` (``ok``) when the pose was reached inside the joint limits.
    q : numpy.ndarray
        (9,) best configuration found (rad); valid only if ``ok``.
    residual : float
        Its pose-error norm.
    iterations : int
    message : str
    """

    status: ClikStatus
    q: np.ndarray
    residual: float
    iterations: int
    message: str


def pose_error(R: np.ndarray, p: np.ndarray, R_target: np.ndarray,
               p_target: np.ndarray) -> np.ndarray:
    """Pose error twist from the current to the target tool pose.

    Parameters
    ----------
    R, R_target : numpy.ndarray
        (3, 3) current and target tool rotations (base frame).
    p, p_target : numpy.ndarray
        (3,) current and target tool positions (m).

    Returns
    -------
    numpy.ndarray
        (6,): position error (m) and rotation vector ``log(R_target R^T)``
        (rad), base axes — the LOCAL_WORLD_ALIGNED twist that closes it.
    """
    err = np.empty(6)
    err[:3] = p_target - p
    err[3:] = pin.log3(R_target @ R.T)
    return err


def _check_rotation(R_target: Optional[ArrayLike]) -> np.ndarray:
    if R_target is None:
        return np.array(default_tool_rotation())
    R = np.asarray(R_target, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"R_target must have shape (3, 3), got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError("R_target must be finite")
    ortho = float(np.abs(R.T @ R - np.eye(3)).max())
    if ortho > 1e-9 or np.linalg.det(R) < 0:
        raise ValueError(f"R_target must be a rotation matrix (|R^T R - I| = {ortho:.3g}, "
                         f"det = {np.linalg.det(R):.6g})")
    return R.copy()


def _limit_arrays(robot: "RobotModel", limits: Optional["JointLimits"]
                  ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if limits is None:
        lower, upper = robot.position_lower, robot.position_upper
    else:
        lower = np.asarray(limits.position_lower, dtype=float)
        upper = np.asarray(limits.position_upper, dtype=float)
        if lower.shape != (robot.nq,) or upper.shape != (robot.nq,):
            raise ValueError(f"limits position arrays must have shape ({robot.nq},)")
    centre = 0.5 * (lower + upper)
    weight = 1.0 / (0.5 * (upper - lower)) ** 2
    return np.array(lower), np.array(upper), centre, weight


class _Kinematics:
    """Hot-loop helper bound to one model, data, target rotation and limits."""

    def __init__(self, robot: "RobotModel", R_target: np.ndarray, limits: Optional["JointLimits"],
                 options: ClikOptions) -> None:
        self.model = robot.pinocchio_model
        self.data = robot.make_data().pin_data
        self.fid = robot.tool_frame_id
        self.R_target = R_target
        self.lower, self.upper, self.centre, self.weight = _limit_arrays(robot, limits)
        self.options = options
        self.gain_weight = options.null_space_gain * self.weight

    def evaluate(self, q: np.ndarray,
                 p_target: np.ndarray) -> Tuple[np.ndarray, np.ndarray, float]:
        """Return (J, error, |error|) at q; J is Pinocchio's buffer copy."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.fid,
                                     pin.LOCAL_WORLD_ALIGNED)
        placement = self.data.oMf[self.fid]
        err = np.empty(6)
        err[:3] = p_target - placement.translation
        err[3:] = pin.log3(self.R_target @ placement.rotation.T)
        return J, err, float(np.sqrt(err @ err))

    def inside(self, q: np.ndarray) -> bool:
        return bool(np.all(q > self.lower) and np.all(q < self.upper))

    def derivatives(self, q: np.ndarray, J: np.ndarray, xi: np.ndarray,
                    xi_s: np.ndarray) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """Return (q', q'') of the CLIK vector field, or None if J J^T is not PD."""
        chol, info = lapack.dpotrf(J @ J.T, lower=1)
        if info != 0:
            return None
        z = -self.gain_weight * (q - self.centre)
        c, _ = lapack.dpotrs(chol, xi - J @ z, lower=1)
        dq = J.T @ c + z
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, dq)
        dJ = pin.getFrameJacobianTimeVariation(self.model, self.data, self.fid,
                                               pin.LOCAL_WORLD_ALIGNED)
        g = dJ.T @ c - self.gain_weight * dq
        h, _ = lapack.dpotrs(chol, xi_s - dJ @ dq - J @ g, lower=1)
        return dq, g + J.T @ h

    def damped_solve(self, q: ArrayLike, p_target: np.ndarray, null_space: float = 0.0,
                     null_tol: Optional[float] = None) -> Tuple[np.ndarray, float, int, bool]:
        """Damped Newton from q; returns (q, residual, iterations, converged).

        With ``null_space > 0`` each step also descends H in the null space
        (step ``null_space`` times the projected gradient) and convergence
        additionally needs the projected gradient norm below ``null_tol``.
        """
        opts = self.options
        q = np.array(q, dtype=float)
        residual = np.inf
        for iteration in range(1, opts.max_iterations + 1):
            J, err, residual = self.evaluate(q, p_target)
            A = J @ J.T
            projected = None
            if null_space > 0.0:
                grad = self.weight * (q - self.centre)
                chol, info = lapack.dpotrf(A, lower=1)
                if info == 0:
                    y, _ = lapack.dpotrs(chol, J @ grad, lower=1)
                    projected = grad - J.T @ y
            if residual <= opts.tolerance and (
                    projected is None or null_tol is None
                    or float(np.abs(projected).max()) <= null_tol):
                return q, residual, iteration - 1, True
            # Levenberg-Marquardt damping vanishes as the error does, so the
            # last steps are plain Newton steps (quadratic convergence).
            damping = min(1e-2, (0.1 * residual) ** 2)
            x, info = lapack.dposv(A + damping * np.eye(6), err)[1:]
            if info != 0:
                return q, residual, iteration, False
            step = J.T @ x
            if projected is not None:
                step -= null_space * projected
            largest = float(np.abs(step).max())
            if largest > opts.max_step_rad:
                step *= opts.max_step_rad / largest
            q += step
        J, err, residual = self.evaluate(q, p_target)
        return q, residual, opts.max_iterations, False


def _empty_result(status: ClikStatus, message: str, failed_s: Optional[float] = None,
                  failed_residual: Optional[float] = None) -> ClikResult:
    empty9 = np.zeros((0, 9))
    return _freeze(ClikResult(status, np.zeros(0), empty9, empty9.copy(), empty9.copy(),
                              np.zeros(0), failed_s, failed_residual, message, 0))


def _freeze(result: ClikResult) -> ClikResult:
    for name in ("s", "q", "dq_ds", "d2q_ds2", "residual"):
        getattr(result, name).setflags(write=False)
    return result


def increasing_steps(s: np.ndarray) -> np.ndarray:
    """Return the steps of ``s``; ValueError naming the first sample that does not increase.

    Parameters
    ----------
    s : numpy.ndarray
        (N,) arc lengths (m), to be strictly increasing.

    Returns
    -------
    numpy.ndarray
        (N-1,) ``numpy.diff(s)`` (m), all > 0.
    """
    steps = np.diff(s)
    if np.any(steps <= 0):
        bad = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise ValueError(f"s must be strictly increasing: s[{bad}] = {s[bad]} "
                         f"<= s[{bad - 1}] = {s[bad - 1]}")
    return steps


def _check_samples(s: ArrayLike, path: ArcLengthCurve) -> np.ndarray:
    s = np.asarray(s, dtype=float)
    if s.ndim != 1 or s.size == 0:
        raise ValueError(f"s must be a non-empty 1-D array, got shape {s.shape}")
    if not np.all(np.isfinite(s)):
        bad = int(np.flatnonzero(~np.isfinite(s))[0])
        raise ValueError(f"s[{bad}] must be finite, got {s[bad]}")
    increasing_steps(s)
    length = float(path.length)
    slack = tolerances.ARC_LENGTH_M
    if s[0] < -slack or s[-1] > length + slack:
        raise ValueError(f"s must lie in [0, path.length = {length}], got "
                         f"[{s[0]}, {s[-1]}]")
    return np.clip(s, 0.0, length)


@dataclass(frozen=True, eq=False)
class TrackState:
    """What one CLIK run along a path computed, so that a run on refined nodes can resume.

    A later run whose first ``k`` samples have the same arc lengths and the
    same path values (bit for bit), with the same robot, target rotation,
    start guess, limits and options, computes the same first ``k`` samples:
    sample ``k`` depends only on sample ``k - 1`` and its own inputs. So it
    copies them and starts at ``k`` (:func:`track_path_resumable`); the
    result is the one a run from the first sample gives.

    Attributes
    ----------
    key : tuple
        The run's settings (robot, rotation, start guess, limits, options),
        compared by identity.
    s : numpy.ndarray
        (N,) the run's arc lengths (m).
    inputs : numpy.ndarray
        (N, 9) its path samples: position (m), tangent, curvature (1/m).
    q, dq_ds, d2q_ds2 : numpy.ndarray
        (N, 9) its samples (rad, rad/m, rad/m^2), valid for the first ``done``.
    residual : numpy.ndarray
        (N,) pose-error norms.
    iterations : numpy.ndarray
        (N,) Newton steps taken up to and including each sample.
    done : int
        Number of samples computed (all of them unless the run failed).
    path : object, optional
        The path the run tracked (compared by identity): a later run on the
        same :class:`~toas_planner.path.arc_length.ArcLengthPath` takes the
        path samples at arc lengths this run had from ``inputs``
        (:func:`rows_by_value`).
    """

    key: tuple
    s: np.ndarray
    inputs: np.ndarray
    q: np.ndarray
    dq_ds: np.ndarray
    d2q_ds2: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    done: int
    path: object = None

    def common_prefix(self, key: tuple, s: np.ndarray, inputs: np.ndarray) -> int:
        """Return how many leading samples a run with these inputs shares with this one."""
        if len(key) != len(self.key) or any(a is not b for a, b in zip(key, self.key)):
            return 0
        m = min(self.done, s.size, self.s.size)
        # Bit patterns, not values: -0.0 and 0.0 (or NaNs) must not be taken as equal.
        differs = s[:m].view(np.int64) != self.s[:m].view(np.int64)
        differs |= np.any(inputs[:m].view(np.int64) != self.inputs[:m].view(np.int64), axis=1)
        first = np.flatnonzero(differs)
        return int(first[0]) if first.size else m


def rows_by_value(s: np.ndarray, known_s: Optional[np.ndarray], known_rows: Optional[np.ndarray],
                  evaluate: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Return ``evaluate(s)``, its rows at arc lengths already evaluated copied from earlier.

    For a pointwise ``evaluate`` (each row depends on its own ``s[k]``
    only, bit for bit, whatever else the call holds: an
    :class:`~toas_planner.path.arc_length.ArcLengthPath`'s evaluations) the
    result equals ``evaluate(s)`` bit for bit; only the arc lengths whose
    bits are not in ``known_s`` are evaluated (the refinements of
    :meth:`JointPath.from_path <toas_planner.kinematics.joint_path.JointPath.from_path>`
    add a few nodes to thousands). (Pointwise as computed: the arc-length
    inversion's Gauss-Legendre sums are a matrix-vector product, ``values @
    weights``, whose rows numpy's BLAS computes independently of the other
    rows on the machines here, tested on 4096 rows; a BLAS that split a
    product's rows differently by batch size would break that, not the
    determinism of a request, which evaluates the same batches every time.)

    Parameters
    ----------
    s : numpy.ndarray
        (N,) arc lengths (m).
    known_s : numpy.ndarray or None
        (K,) strictly increasing arc lengths evaluated before (m); None:
        none.
    known_rows : numpy.ndarray or None
        (K, d) ``evaluate(known_s)``.
    evaluate : callable
        ``evaluate(x) -> (len(x), d)``, pointwise.

    Returns
    -------
    numpy.ndarray
        (N, d).
    """
    if known_s is None or known_rows is None or known_s.size == 0:
        return evaluate(s)
    idx = np.minimum(np.searchsorted(known_s, s), known_s.size - 1)
    # Bit patterns, not values: -0.0 and 0.0 are evaluated apart.
    found = known_s[idx].view(np.int64) == s.view(np.int64)
    if found.all():
        return known_rows[idx].copy()
    rows = np.empty((s.size,) + known_rows.shape[1:])
    rows[found] = known_rows[idx[found]]
    rows[~found] = evaluate(s[~found])
    return rows


def _path_inputs(path: ArcLengthCurve, s: np.ndarray,
                 resume: Optional[TrackState]) -> np.ndarray:
    """Return (N, 9) position (m), tangent and curvature (1/m) of ``path`` at ``s``.

    From an earlier run's inputs where ``resume`` tracked the same
    :class:`~toas_planner.path.arc_length.ArcLengthPath` (pointwise; the same
    numbers, see :func:`rows_by_value`).
    """
    def evaluate(x: np.ndarray) -> np.ndarray:
        # One arc-length inversion for the three orders where the path offers it
        # (ArcLengthPath.path_orders: the same numbers as three path() calls).
        orders = getattr(path, "path_orders", None)
        p0, p1, p2 = orders(x) if orders is not None else (path.path(x, k) for k in range(3))
        return np.concatenate([np.asarray(p, dtype=float).reshape(-1, 3)
                               for p in (p0, p1, p2)], axis=1)
    if resume is None or resume.path is not path or not isinstance(path, ArcLengthPath):
        return evaluate(s)
    return rows_by_value(s, resume.s, resume.inputs, evaluate)


def track_path(robot: "RobotModel", path: ArcLengthCurve, s: ArrayLike,
               R_target: Optional[ArrayLike] = None, q_start: Optional[ArrayLike] = None,
               limits: Optional["JointLimits"] = None,
               options: Optional[ClikOptions] = None) -> ClikResult:
    """Joint configurations along a path at the given arc lengths.

    Parameters
    ----------
    robot : toas_planner.kinematics.robot.RobotModel
    path : ArcLengthCurve
        Arc-length parametrised path: ``path.path(s, order)`` -> (N, 3)
        position (m), unit tangent, curvature vector (1/m); ``path.length``.
    s : array_like
        (N,) strictly increasing arc lengths in [0, path.length] (m).
    R_target : array_like, optional
        (3, 3) fixed tool orientation; default :func:`default_tool_rotation`.
    q_start : array_like, optional
        (9,) initial guess for the first sample (rad); default the robot's
        home configuration. The first sample is solved from it by damped
        Newton steps, later samples are warm-started from their predecessor.
    limits : toas_planner.kinematics.joint_limits.JointLimits, optional
        Position limits for the strict-inside check and the null-space cost;
        default the URDF limits.
    options : ClikOptions, optional

    Returns
    -------
    ClikResult
        On success every sample has pose error <= ``options.tolerance`` and
        every joint strictly inside its limits.
    """
    return track_path_resumable(robot, path, s, R_target, q_start, limits, options)[0]


#: Tests set this to track with the Pinocchio loop alone (the compiled loop's reference).
_PINOCCHIO_ONLY = False

#: ``tracker(k, total) -> (k_next, total)``: see :func:`_compiled_tracker`.
Tracker = Callable[[int, int], Tuple[int, int]]


def _compiled_tracker(robot: "RobotModel", kin: "_Kinematics", s: np.ndarray,
                      positions: np.ndarray, xi: np.ndarray, xi_s: np.ndarray,
                      q_out: np.ndarray, dq_out: np.ndarray, ddq_out: np.ndarray,
                      res_out: np.ndarray, iters_out: np.ndarray) -> Optional[Tracker]:
    """Return the compiled loop over these samples, or None (no numba, or not a serial chain).

    ``tracker(k, total)`` tracks samples ``k, k + 1, ...`` from sample
    ``k - 1`` into the ``*_out`` rows and returns the first sample it did not
    take and the running Newton step count
    (:func:`toas_planner.kinematics.compiled_clik.track_loop`).
    """
    chain = robot.serial_chain
    if chain is None or _PINOCCHIO_ONLY or not HAVE_NUMBA:
        return None
    from toas_planner.kinematics import compiled_clik

    fixed = compiled_clik.chain_arguments(chain)
    R_target = np.ascontiguousarray(kin.R_target, dtype=float)
    opts = kin.options

    def tracker(k: int, total: int) -> Tuple[int, int]:
        k_next, total = compiled_clik.track_loop(
            *fixed, R_target, kin.centre, kin.gain_weight, s, positions, xi, xi_s, int(k),
            float(opts.tolerance), int(opts.max_corrector_iterations),
            float(opts.max_joint_jump_rad), float(opts.max_dq_ds), q_out, dq_out, ddq_out,
            res_out, iters_out, int(total))
        return int(k_next), int(total)
    return tracker


def track_path_resumable(robot: "RobotModel", path: ArcLengthCurve, s: ArrayLike,
                         R_target: Optional[ArrayLike] = None,
                         q_start: Optional[ArrayLike] = None,
                         limits: Optional["JointLimits"] = None,
                         options: Optional[ClikOptions] = None,
                         resume: Optional[TrackState] = None) -> Tuple[ClikResult, TrackState]:
    """:func:`track_path`, resuming from an earlier run where its inputs are the same.

    Parameters
    ----------
    robot, path, s, R_target, q_start, limits, options
        As :func:`track_path`.
    resume : TrackState, optional
        An earlier run's state (:class:`TrackState`): its leading samples
        with the same inputs are copied instead of solved again (the
        refinements of :meth:`JointPath.from_path
        <toas_planner.kinematics.joint_path.JointPath.from_path>` add nodes
        but leave the path before the first one alone).

    Returns
    -------
    result : ClikResult
        Equal, bit for bit, to ``track_path(robot, path, s, ...)`` (tested).
    state : TrackState
        This run's state, to resume from.
    """
    key = (robot, R_target, q_start, limits, options)
    options = ClikOptions() if options is None else options
    if not isinstance(options, ClikOptions):
        raise ValueError(f"options must be a ClikOptions, got {type(options).__name__}")
    R_target = _check_rotation(R_target)
    s = _check_samples(s, path)
    q_start = robot.home_configuration() if q_start is None else q_start
    q_start = robot.check_configuration(q_start, "q_start")
    kin = _Kinematics(robot, R_target, limits, options)

    inputs = _path_inputs(path, s, resume)
    positions = np.ascontiguousarray(inputs[:, :3])
    xi = np.zeros((s.size, 6))
    xi_s = np.zeros((s.size, 6))
    xi[:, :3] = inputs[:, 3:6]
    xi_s[:, :3] = inputs[:, 6:]
    if not (np.all(np.isfinite(positions)) and np.all(np.isfinite(xi))
            and np.all(np.isfinite(xi_s))):
        raise ValueError("path returned non-finite values for the given s")

    n = s.size
    q_out = np.empty((n, 9))
    dq_out = np.empty((n, 9))
    ddq_out = np.empty((n, 9))
    res_out = np.empty(n)
    iters_out = np.zeros(n, dtype=np.int64)
    shared = 0 if resume is None else resume.common_prefix(key, s, inputs)
    tol = options.tolerance
    max_corr = options.max_corrector_iterations
    total_iterations = 0

    def outside_limits(k: int) -> Optional[int]:
        """Index of the first of samples [0, k) not strictly inside the limits, or None."""
        # Checked in bulk, not per sample: the IK of later samples does not depend on it.
        bad = np.flatnonzero(np.any((q_out[:k] <= kin.lower) | (q_out[:k] >= kin.upper),
                                    axis=1))
        return int(bad[0]) if bad.size else None

    def failure(k: int, status: ClikStatus, residual: float,
                message: str) -> Tuple[ClikResult, TrackState]:
        """Failure at sample k, unless an earlier sample already left the limits."""
        j = outside_limits(k)
        if j is not None:
            return limit_failure(j)
        return _failure(k, status, residual, message)

    def limit_failure(j: int) -> Tuple[ClikResult, TrackState]:
        q_j = q_out[j]
        i = int(np.flatnonzero((q_j <= kin.lower) | (q_j >= kin.upper))[0])
        return _failure(j, ClikStatus.JOINT_LIMIT, res_out[j],
                        f"at s = {s[j]:.6f} m joint {i + 1} = {q_j[i]:.6f} rad is outside "
                        f"({kin.lower[i]:.6f}, {kin.upper[i]:.6f})")

    def state(done: int) -> TrackState:
        return TrackState(key, s, inputs, q_out, dq_out, ddq_out, res_out, iters_out, done,
                          path)

    def _failure(k: int, status: ClikStatus, residual: float,
                 message: str) -> Tuple[ClikResult, TrackState]:
        result = ClikResult(status, s[:k].copy(), q_out[:k].copy(), dq_out[:k].copy(),
                            ddq_out[:k].copy(), res_out[:k].copy(), float(s[k]),
                            float(residual), message, total_iterations)
        return _freeze(result), state(k)

    if shared > 0:
        # The first `shared` samples are the earlier run's (same inputs, same
        # arithmetic); sample `shared` continues from its last one.
        assert resume is not None  # shared > 0 only with a state to resume from
        for mine, theirs in ((q_out, resume.q), (dq_out, resume.dq_ds),
                             (ddq_out, resume.d2q_ds2), (res_out, resume.residual),
                             (iters_out, resume.iterations)):
            mine[:shared] = theirs[:shared]
        q = q_out[shared - 1].copy()
        dq, ddq = dq_out[shared - 1].copy(), ddq_out[shared - 1].copy()
        total_iterations = int(iters_out[shared - 1])
    else:
        q, residual, its, converged = kin.damped_solve(q_start, positions[0])
        total_iterations += its
        q_pred = q_start
        dq = ddq = None  # set at sample 0, then predict every later sample
    compiled = _compiled_tracker(robot, kin, s, positions, xi, xi_s, q_out, dq_out, ddq_out,
                                 res_out, iters_out)
    k = shared
    while k < n:
        if k > 0 and compiled is not None:
            # The compiled loop takes the samples that go as expected and
            # stops at the first that does not: this loop takes that one.
            k_next, total_iterations = compiled(k, total_iterations)
            if k_next > k:
                q = q_out[k_next - 1].copy()
                dq, ddq = dq_out[k_next - 1].copy(), ddq_out[k_next - 1].copy()
                k = k_next
                if k == n:
                    break
        if k > 0:
            h = s[k] - s[k - 1]
            q_pred = q + h * dq + (0.5 * h * h) * ddq
            q = q_pred.copy()
            converged = False
            for _ in range(max_corr + 1):
                J, err, residual = kin.evaluate(q, positions[k])
                if residual <= tol:
                    converged = True
                    break
                x, info = lapack.dposv(J @ J.T, err)[1:]
                if info != 0:
                    break
                q += J.T @ x
                total_iterations += 1
            if not converged:
                q, residual, its, converged = kin.damped_solve(q_pred, positions[k])
                total_iterations += its
                if converged:
                    # The derivatives below need J at the solved q (J is the
                    # last corrector iterate's until here).
                    J = kin.evaluate(q, positions[k])[0]
            if converged:
                jump = float(np.abs(q - q_pred).max())
                if jump > options.max_joint_jump_rad:
                    return failure(k, ClikStatus.DISCONTINUITY, residual,
                                   f"sample at s = {s[k]:.6f} m converged {jump:.3g} rad away "
                                   f"from its prediction (> max_joint_jump_rad = "
                                   f"{options.max_joint_jump_rad})")
        else:
            J, err, residual = kin.evaluate(q, positions[0])
            converged = residual <= tol
        if not converged:
            return failure(k, ClikStatus.UNREACHABLE, residual,
                           f"pose at s = {s[k]:.6f} m not reached: pose error {residual:.3g} "
                           f"> tolerance {tol:.1e}")
        derivs = kin.derivatives(q, J, xi[k], xi_s[k])
        if derivs is None:
            return failure(k, ClikStatus.SINGULAR, residual,
                           f"task Jacobian is rank-deficient at s = {s[k]:.6f} m")
        dq, ddq = derivs
        speed = float(np.abs(dq).max())
        if not np.isfinite(speed) or speed > options.max_dq_ds:
            return failure(k, ClikStatus.SINGULAR, residual,
                           f"|q'(s)| = {speed:.3g} rad/m at s = {s[k]:.6f} m exceeds "
                           f"max_dq_ds = {options.max_dq_ds} (near a singularity)")
        q_out[k] = q
        dq_out[k] = dq
        ddq_out[k] = ddq
        res_out[k] = residual
        iters_out[k] = total_iterations
        k += 1
    j = outside_limits(n)
    if j is not None:
        return limit_failure(j)
    result = ClikResult(ClikStatus.SUCCESS, s.copy(), q_out, dq_out, ddq_out, res_out, None,
                        None, f"{n} samples converged", total_iterations)
    # The state shares the (now read-only) arrays: it is only read from.
    return _freeze(result), state(n)


def solve_pose(robot: "RobotModel", p_target: ArrayLike, R_target: Optional[ArrayLike] = None,
               q_start: Optional[ArrayLike] = None, limits: Optional["JointLimits"] = None,
               options: Optional[ClikOptions] = None) -> IkSolution:
    """Solve one tool pose by damped Newton steps from ``q_start``.

    If the minimum-norm solution leaves the joint limits, the pose is solved
    again with the joint-limit cost descended in the null space.

    Parameters
    ----------
    robot : toas_planner.kinematics.robot.RobotModel
    p_target : array_like
        (3,) tool position (m, base frame).
    R_target : array_like, optional
        (3, 3) tool orientation; default :func:`default_tool_rotation`.
    q_start : array_like, optional
        (9,) initial guess (rad); default the home configuration.
    limits : toas_planner.kinematics.joint_limits.JointLimits, optional
    options : ClikOptions, optional

    Returns
    -------
    IkSolution
    """
    return _solve(robot, p_target, R_target, q_start, limits, options, 0.0, None)


def optimal_configuration(robot: "RobotModel", p_target: ArrayLike,
                          R_target: Optional[ArrayLike] = None,
                          q_start: Optional[ArrayLike] = None,
                          limits: Optional["JointLimits"] = None,
                          options: Optional[ClikOptions] = None, null_step: float = 1.0,
                          gradient_tol: float = 1e-12) -> IkSolution:
    """Solve a tool pose at the minimum of the joint-limit cost H.

    Among the self-motions reaching the pose, descend H until its gradient
    projected on the null space is below ``gradient_tol`` (1/rad).

    Parameters
    ----------
    robot, p_target, R_target, q_start, limits, options
        As :func:`solve_pose`.
    null_step : float
        Gradient step in the null space (rad^2).
    gradient_tol : float
        Convergence threshold of the projected gradient (1/rad).

    Returns
    -------
    IkSolution
    """
    if not (np.isfinite(null_step) and null_step > 0):
        raise ValueError(f"null_step must be finite and > 0, got {null_step}")
    return _solve(robot, p_target, R_target, q_start, limits, options, null_step, gradient_tol)


def _solve(robot: "RobotModel", p_target: ArrayLike, R_target: Optional[ArrayLike],
           q_start: Optional[ArrayLike], limits: Optional["JointLimits"],
           options: Optional[ClikOptions],
           null_step: float, null_tol: Optional[float]) -> IkSolution:
    options = ClikOptions() if options is None else options
    R_target = _check_rotation(R_target)
    p_target = np.asarray(p_target, dtype=float)
    if p_target.shape != (3,) or not np.all(np.isfinite(p_target)):
        raise ValueError(f"p_target must be a finite (3,) array, got {p_target!r}")
    q_start = robot.home_configuration() if q_start is None else q_start
    q_start = robot.check_configuration(q_start, "q_start")
    kin = _Kinematics(robot, R_target, limits, options)
    q, residual, its, converged = kin.damped_solve(q_start, p_target, null_step, null_tol)
    if converged and not kin.inside(q) and null_step == 0.0:
        # The minimum-norm solution left the limits: let the null space descend H.
        q_alt, res_alt, its_alt, conv_alt = kin.damped_solve(q_start, p_target, 1.0, 1e-9)
        its += its_alt
        if conv_alt and kin.inside(q_alt):
            q, residual = q_alt, res_alt
    q.setflags(write=False)
    if not converged:
        return IkSolution(ClikStatus.UNREACHABLE, q, residual, its,
                          f"pose not reached: error {residual:.3g} > {options.tolerance:.1e}")
    if not kin.inside(q):
        return IkSolution(ClikStatus.JOINT_LIMIT, q, residual, its,
                          "solution outside the joint position limits")
    return IkSolution(ClikStatus.SUCCESS, q, residual, its, "converged")
