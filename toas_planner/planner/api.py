"""``plan(PlanRequest) -> PlanResult``: the planner's single entry point.

Stages (each timed in ``PlanResult.diagnostics.stage_times``):

``ik``
    One CLIK pass along arc length and its quintic Hermite interpolant
    q(s) (:class:`toas_planner.kinematics.joint_path.JointPath`).
``tmp``
    The trial motion profile under end-effector limits, sampled at Ts.
``vlc``
    The velocity-limit curve: the paper's (``"trial"``, Eq. 34-38, from the
    TMP's joint samples) or the geometric one from q'(s), q''(s).
``segmentation``
    Critical points at the VLC's ripple-robust local minima.
``woa``
    The method's scheduling (a :class:`~toas_planner.planner.scheduler.Scheduler`
    from :data:`~toas_planner.planner.methods.METHODS`).
``output``
    5 ms samples, joint mapping through q(s) and verification (all repair
    iterations together).

Every result is verified at its 5 ms samples; TOAS and BLA are repaired
until no joint limit is exceeded, or fail. TMP, TSS and TOP-RA results that
exceed a limit are returned with status ``LIMITS_VIOLATED`` (``ok`` False)
and their arrays, so they can be compared. The core never imports rclpy.
"""

import enum
import functools
import math
import time
from dataclasses import dataclass, field, fields
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike

from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.kinematics.clik import ClikOptions, ClikStatus
from toas_planner.kinematics.joint_limits import JointLimits, load_joint_limits
from toas_planner.kinematics.joint_path import JointPath, JointPathResult
from toas_planner.kinematics.link_transforms import rotation_from_xyzw
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.planner.methods import METHODS, method_names
from toas_planner.planner.pieces import plan_pieces, split_request
from toas_planner.planner.planner_config import (
    VLC_KINDS, EndEffectorLimits, PlannerDefaults, load_planner_defaults)
from toas_planner.planner.scheduler import BOUNDARY_SCALE, SchedulingProblem  # noqa: F401
from toas_planner.planner.segmentation import SegmentationOptions
from toas_planner.planner.trial_profile import Eq28Drift, plan_trial
from toas_planner.planner.velocity_limit import geometric_vlc, trial_vlc
from toas_planner.planner.verify import VerificationReport
from toas_planner.kinematics.robot import RobotModel, default_tool_rotation
from toas_planner.scurve import AsymmetricOptions

#: Node spacing of the one IK pass along arc length (m).
IK_SPACING_M = 1e-3

#: Grid of the geometric VLC (m); the joint path's nodes are added to it.
GEOMETRIC_VLC_GRID_M = 5e-4


class PlanStatus(enum.Enum):
    """Outcome of :func:`plan`."""

    SUCCESS = "success"
    #: A baseline (TMP, TSS, TOPP-RA) whose samples exceed a joint limit.
    LIMITS_VIOLATED = "limits_violated"
    #: The path cannot be tracked by the arm (IK failed somewhere on it).
    UNREACHABLE = "unreachable"
    #: No trajectory within the joint limits was found (repair exhausted,
    #: or a segment could not be planned).
    INFEASIBLE = "infeasible"


def _rotation_from(orientation: ArrayLike) -> np.ndarray:
    value = np.asarray(orientation, dtype=float)
    if value.shape == (4,):  # quaternion (x, y, z, w)
        norm = np.linalg.norm(value)
        if not np.isfinite(norm) or norm < 1e-9:
            raise ValueError("orientation quaternion must be finite and non-zero")
        return rotation_from_xyzw(*(value / norm))
    if value.shape != (3, 3):
        raise ValueError(f"orientation must be a (3, 3) rotation or an (x, y, z, w) "
                         f"quaternion, got shape {value.shape}")
    if not (np.all(np.isfinite(value)) and np.allclose(value.T @ value, np.eye(3), atol=1e-6)
            and np.linalg.det(value) > 0.0):
        raise ValueError("orientation must be a proper rotation matrix (R^T R = I, det R = 1)")
    return value


def _clipped(value: object, limit: int = 64) -> str:
    """``repr(value)``, cut to ``limit`` characters (a client's string is echoed back)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} characters)"


def _finite_nonneg(name: str, value: Any) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (np.isfinite(value) and value >= 0.0):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return value


@dataclass(frozen=True)
class PlanRequest:
    """What to plan; validated on construction (ValueError naming the field).

    Attributes
    ----------
    curve : NurbsCurve, optional
        The path (m, base frame). Exactly one of ``curve`` and ``path``.
    path : ArcLengthPath, optional
        The path, already parametrised by arc length.
    orientation : array_like, optional
        Fixed tool orientation: (3, 3) rotation or (x, y, z, w) quaternion;
        default tool z along base +x.
    v_start, v_end : float
        Path speed at the ends (m/s), >= 0.
    method : str
        A name in :data:`toas_planner.planner.methods.METHODS`.
    limits : str or JointLimits
        Joint-limit set name (``simulation``, ``experiment``) or limits.
    ee_limits : EndEffectorLimits, optional
        Default: ``config/planner.yaml`` for the limit set's name.
    woa_options : AsymmetricOptions, optional
        Default ``config/woa.yaml``. Each method searches with its own
        changes applied (``ToasPaperScheduler.search_options``): ``toas``
        replaces their ``constraint_margin`` with 0 and their
        ``samples_per_phase`` with ``toas.TOAS_SAMPLES_PER_PHASE``,
        ``toas_paper`` their ``seeded_iterations`` with their ``iterations``.
    seed : int
        Seeds the WOA (segment i uses ``default_rng([seed, i])``).
    ts : float
        Output sampling period (s), default 0.005.
    vlc : str, optional
        ``"trial"`` or ``"geometric"``; default from ``config/planner.yaml``.
    v_max_hard_cap : bool
        Keep the end-effector ``v_max`` as a hard cap for TOAS/TOPP-RA too.
    max_repair_iterations : int, optional
        Default from ``config/planner.yaml``.
    q_start : array_like, optional
        (9,) initial IK guess (rad); default the robot's home configuration.
    segmentation : SegmentationOptions, optional
    report_eq28_drift : bool
        Also run the raw Eq. (28) recurrence on the TMP and report its drift.
    clik_options : ClikOptions, optional
        CLIK tuning of the one IK pass (e.g. ``null_space_gain``, which
        shapes q(s) and so the VLC); default ``ClikOptions()`` with the
        ``clik_null_space_gain`` of ``config/planner.yaml`` for the limit set.
    robot : RobotModel, optional
        The arm; default the package's ``urdf/toas_9dof.urdf``. A caller
        with a URDF of its own (the node's ``urdf_path``) passes its model.
    max_samples : int, optional
        Refuse before any work (ValueError naming the end-effector limit)
        a request whose trial profile cannot have fewer samples of ``ts``:
        its least duration from the path length and the end-effector
        limits (:func:`least_duration`) says so. A tiny ``v_max`` or
        ``a_max`` otherwise makes the trial profile millions of samples
        long (measured: ``v_max`` 1e-4 m/s on the diamond ran a planning
        worker out of 3000 MB). Checked per piece of a path cut at
        corners (the node checks the whole trajectory's samples after
        planning too). A schedule the repairs make longer than this (or,
        with None, than :data:`~toas_planner.planner.repair.SCHEDULE_MAX_SAMPLES`)
        fails before it is sampled (status ``infeasible``, naming the
        segment and its speed). None: no bound on the request, only that one.
    """

    curve: Optional[NurbsCurve] = None
    path: Optional[ArcLengthPath] = None
    orientation: Optional[ArrayLike] = None
    v_start: float = 0.0
    v_end: float = 0.0
    method: str = "toas"
    limits: Union[str, JointLimits] = "simulation"
    ee_limits: Optional[EndEffectorLimits] = None
    woa_options: Optional[AsymmetricOptions] = None
    seed: int = 0
    ts: float = 0.005
    vlc: Optional[str] = None
    v_max_hard_cap: bool = False
    max_repair_iterations: Optional[int] = None
    q_start: Optional[ArrayLike] = None
    segmentation: Optional[SegmentationOptions] = None
    report_eq28_drift: bool = False
    clik_options: Optional[ClikOptions] = None
    robot: Optional[RobotModel] = None
    max_samples: Optional[int] = None

    def __post_init__(self) -> None:
        """Validate every field."""
        if (self.curve is None) == (self.path is None):
            raise ValueError("curve/path: give exactly one of curve and path")
        if self.curve is not None and not isinstance(self.curve, NurbsCurve):
            raise ValueError(f"curve must be a NurbsCurve, got {type(self.curve).__name__}")
        if self.path is not None and not isinstance(self.path, ArcLengthPath):
            raise ValueError(f"path must be an ArcLengthPath, got {type(self.path).__name__}")
        if self.orientation is not None:
            rotation = _rotation_from(self.orientation)
            rotation.setflags(write=False)
            object.__setattr__(self, "orientation", rotation)
        object.__setattr__(self, "v_start", _finite_nonneg("v_start", self.v_start))
        object.__setattr__(self, "v_end", _finite_nonneg("v_end", self.v_end))
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {method_names()}, got "
                             f"{_clipped(self.method)}")
        if isinstance(self.limits, str):
            from toas_planner.kinematics.joint_limits import LIMIT_SETS
            if self.limits not in LIMIT_SETS:
                raise ValueError(f"limits must be one of {LIMIT_SETS} or a JointLimits, "
                                 f"got {self.limits!r}")
        elif not isinstance(self.limits, JointLimits):
            raise ValueError(f"limits must be a set name or a JointLimits, got "
                             f"{type(self.limits).__name__}")
        if self.ee_limits is not None and not isinstance(self.ee_limits, EndEffectorLimits):
            raise ValueError(f"ee_limits must be an EndEffectorLimits, got "
                             f"{type(self.ee_limits).__name__}")
        if self.woa_options is not None and not isinstance(self.woa_options, AsymmetricOptions):
            raise ValueError(f"woa_options must be an AsymmetricOptions, got "
                             f"{type(self.woa_options).__name__}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        ts = _finite_nonneg("ts", self.ts)
        if not 0.0 < ts <= 0.1:
            raise ValueError(f"ts must be in (0, 0.1] s, got {self.ts!r}")
        object.__setattr__(self, "ts", ts)
        if self.vlc is not None and self.vlc not in VLC_KINDS:
            raise ValueError(f"vlc must be one of {VLC_KINDS}, got {self.vlc!r}")
        if not isinstance(self.v_max_hard_cap, bool):
            raise ValueError(f"v_max_hard_cap must be a bool, got {self.v_max_hard_cap!r}")
        if self.max_repair_iterations is not None and (
                isinstance(self.max_repair_iterations, bool)
                or not isinstance(self.max_repair_iterations, (int, np.integer))
                or self.max_repair_iterations < 0):
            raise ValueError(f"max_repair_iterations must be an integer >= 0, got "
                             f"{self.max_repair_iterations!r}")
        if self.q_start is not None:
            q = np.array(self.q_start, dtype=float)
            if q.shape != (9,) or not np.all(np.isfinite(q)):
                raise ValueError(f"q_start must be 9 finite joint angles, got shape {q.shape}")
            q.setflags(write=False)
            object.__setattr__(self, "q_start", q)
        if self.segmentation is not None and not isinstance(self.segmentation,
                                                            SegmentationOptions):
            raise ValueError("segmentation must be a SegmentationOptions")
        if self.robot is not None and not isinstance(self.robot, RobotModel):
            raise ValueError(f"robot must be a RobotModel, got {type(self.robot).__name__}")
        if self.clik_options is not None and not isinstance(self.clik_options, ClikOptions):
            raise ValueError(f"clik_options must be a ClikOptions, got "
                             f"{type(self.clik_options).__name__}")
        if self.max_samples is not None and (
                isinstance(self.max_samples, bool)
                or not isinstance(self.max_samples, (int, np.integer)) or self.max_samples < 1):
            raise ValueError(f"max_samples must be an integer >= 1 or None, got "
                             f"{self.max_samples!r}")


def _empty(shape: tuple[int, ...] = (0,)) -> np.ndarray:
    array = np.zeros(shape)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class Trajectory:
    """The planned motion: 5 ms samples of the path and joint motion.

    Attributes
    ----------
    t : numpy.ndarray
        (N,) sample times ``k ts`` (s).
    s, sd, sdd : numpy.ndarray
        (N,) arc length (m), path speed (m/s), path acceleration (m/s^2).
    q, qd, qdd : numpy.ndarray
        (N, 9) joint positions (rad), velocities (rad/s) and accelerations
        (rad/s^2); qd, qdd analytic by the chain rule.
    joint_names : tuple of str
        (9,) the columns of ``q``, ``qd``, ``qdd``.
    duration : float
        Time of the last sample, a multiple of ``ts`` (s); 0 without samples.
    ts : float
        Sampling period (s).
    rest_points_s : numpy.ndarray
        (K,) arc lengths where the path was split at a tangent corner or a
        cusp and the motion comes to rest (m); empty for a smooth path.
    """

    t: np.ndarray = field(default_factory=_empty)
    s: np.ndarray = field(default_factory=_empty)
    sd: np.ndarray = field(default_factory=_empty)
    sdd: np.ndarray = field(default_factory=_empty)
    q: np.ndarray = field(default_factory=lambda: _empty((0, 9)))
    qd: np.ndarray = field(default_factory=lambda: _empty((0, 9)))
    qdd: np.ndarray = field(default_factory=lambda: _empty((0, 9)))
    joint_names: Tuple[str, ...] = ()
    duration: float = 0.0
    ts: float = 0.005
    rest_points_s: np.ndarray = field(default_factory=_empty)

    @property
    def n_samples(self) -> int:
        """Number of samples N (0 when planning failed before sampling)."""
        return int(self.t.size)


@dataclass(frozen=True)
class PlanDiagnostics:
    """How a trajectory was found: stage data, timings and verification.

    Attributes
    ----------
    continuous_duration : float
        Duration of the continuous profile (s).
    segments : int
        Number of path segments (1 for TMP and TOPP-RA).
    segment_boundaries_s : numpy.ndarray
        (M+1,) segment boundaries (m).
    planning_time : float
        Wall time of :func:`plan` (s).
    stage_times : dict
        Seconds per stage: ``ik``, ``tmp``, ``vlc``, ``segmentation``,
        ``woa``, ``output``.
    verification : VerificationReport or None
        The check of the trajectory's samples against every joint limit;
        None when there are no samples.
    vlc_s, vlc_v : numpy.ndarray
        The VLC before repair (m, m/s).
    vlc_used : numpy.ndarray
        (len(vlc_s),) the speed limit after the repairs (m/s).
    vlc_kind : str
        ``"trial"`` or ``"geometric"``.
    repair_iterations : int
        Repair iterations of the plan; for a path planned in pieces (cut at
        corners and cusps) the sum over its pieces.
    max_piece_repair_iterations : int
        The most repair iterations one plan needed: of the one piece, or of
        the piece that needed the most.
    eq28_drift : Eq28Drift or None
    failed_s : float or None
        Where a failure happened (m).
    failed_joint : str or None
    """

    continuous_duration: float = 0.0
    segments: int = 0
    segment_boundaries_s: np.ndarray = field(default_factory=_empty)
    planning_time: float = 0.0
    stage_times: Dict[str, float] = field(default_factory=dict)
    verification: Optional[VerificationReport] = None
    vlc_s: np.ndarray = field(default_factory=_empty)
    vlc_v: np.ndarray = field(default_factory=_empty)
    vlc_used: np.ndarray = field(default_factory=_empty)
    vlc_kind: str = ""
    repair_iterations: int = 0
    max_piece_repair_iterations: int = 0
    eq28_drift: Optional[Eq28Drift] = None
    failed_s: Optional[float] = None
    failed_joint: Optional[str] = None

    @property
    def max_velocity_ratio(self) -> float:
        """Max over joints and samples of ``|qd| / limit`` (finite differences)."""
        return float("nan") if self.verification is None else \
            self.verification.max_velocity_ratio

    @property
    def max_acceleration_ratio(self) -> float:
        """Max over joints and samples of ``|qdd| / limit`` (finite differences)."""
        return float("nan") if self.verification is None else \
            self.verification.max_acceleration_ratio

    @property
    def violations(self) -> int:
        """Number of violating (sample, joint) pairs, or -1 without samples."""
        return -1 if self.verification is None else self.verification.n_violations


#: Names of the :class:`Trajectory` and :class:`PlanDiagnostics` fields, so
#: a stage can hand :func:`plan_result` one flat set of keyword arguments.
TRAJECTORY_FIELDS = frozenset(f.name for f in fields(Trajectory))
DIAGNOSTICS_FIELDS = frozenset(f.name for f in fields(PlanDiagnostics))


@dataclass(frozen=True)
class PlanResult:
    """Outcome of :func:`plan`: the trajectory and how it was found.

    Attributes
    ----------
    status : PlanStatus
    method : str
        The method's name in :data:`~toas_planner.planner.methods.METHODS`.
    message : str
        Empty on success; on failure where on the path (``s = ... m``), which
        joint, and why. It does not start with the status: :attr:`reason`
        puts the two together, as clients read them.
    trajectory : Trajectory
        The samples (empty arrays when planning failed before sampling).
    diagnostics : PlanDiagnostics
        Stage data, timings and the verification report.
    """

    status: PlanStatus
    method: str
    message: str = ""
    trajectory: Trajectory = field(default_factory=Trajectory)
    diagnostics: PlanDiagnostics = field(default_factory=PlanDiagnostics)

    @property
    def ok(self) -> bool:
        """True when a trajectory within every joint limit was found."""
        return self.status is PlanStatus.SUCCESS

    @property
    def reason(self) -> str:
        """str: the status, then the message: ``"unreachable: path not trackable at ..."``.

        The one place the status is put in front of the message (the
        planner node's reply, the CLI's error line); the status alone when
        there is no message.
        """
        return f"{self.status.value}: {self.message}" if self.message else self.status.value

    def summary(self) -> Dict[str, Any]:
        """Return the CLI's ``plan`` keys as a JSON-serialisable dict."""
        traj, diag = self.trajectory, self.diagnostics
        return {
            "method": self.method,
            "status": self.status.value,
            "duration_s": round(traj.duration, 9),
            "segments": int(diag.segments),
            "planning_time_s": diag.planning_time,
            "samples": traj.n_samples,
            # None, not NaN, without samples: NaN is not valid JSON.
            "max_velocity_ratio": None if diag.verification is None else
            diag.max_velocity_ratio,
            "max_acceleration_ratio": None if diag.verification is None else
            diag.max_acceleration_ratio,
            "violations": None if diag.verification is None else int(diag.violations),
            "repair_iterations": int(diag.repair_iterations),
            "max_piece_repair_iterations": int(diag.max_piece_repair_iterations),
            "message": self.message,
        }


def plan_result(status: PlanStatus, method: str, message: str = "",
                **values: Any) -> PlanResult:
    """Build a :class:`PlanResult` from one flat set of field values.

    Parameters
    ----------
    status : PlanStatus
    method : str
    message : str
    **values
        Fields of :class:`Trajectory` and :class:`PlanDiagnostics` by name;
        an unknown name is a ``TypeError`` (a programming error, not input).
    """
    unknown = set(values) - TRAJECTORY_FIELDS - DIAGNOSTICS_FIELDS
    if unknown:
        raise TypeError(f"plan_result: unknown fields {sorted(unknown)}")
    return PlanResult(
        status=status, method=method, message=message,
        trajectory=Trajectory(**{k: v for k, v in values.items() if k in TRAJECTORY_FIELDS}),
        diagnostics=PlanDiagnostics(**{k: v for k, v in values.items()
                                       if k in DIAGNOSTICS_FIELDS}))


@functools.lru_cache(maxsize=4)
def _robot(urdf: str | None = None) -> RobotModel:
    return RobotModel.from_urdf(urdf)


@functools.lru_cache(maxsize=8)
def _joint_limits(set_name: str) -> JointLimits:
    return load_joint_limits(set_name, _robot())


@functools.lru_cache(maxsize=1)
def _defaults() -> PlannerDefaults:
    # config/planner.yaml is read once per process, like the robot and the
    # limit sets above (parsing it took 1.3 ms of every plan, of every piece
    # of a path split at corners).
    return load_planner_defaults()


def _default_clik_options(set_name: str) -> Optional[ClikOptions]:
    """Return the CLIK options of a request under limit set ``set_name`` that gives none."""
    gain = (_defaults().null_space_gain or {}).get(set_name)
    return None if gain is None else ClikOptions(null_space_gain=gain)


def default_joint_path(path: ArcLengthPath, set_name: str) -> JointPathResult:
    """Return q(s) along ``path`` as :func:`plan` forms it for a default request.

    A request with ``limits=set_name`` and no robot, orientation, start
    configuration or CLIK options of its own: the same robot, tool
    rotation, node spacing (:data:`IK_SPACING_M`), joint limits and
    null-space gain, so the same joint path bit for bit (benchmarks and
    tests that solve other problems on a plan's own q(s)). Not for a path
    that :func:`plan` splits at corners: it tracks each piece on its own,
    from the configuration the last one ended in.

    Parameters
    ----------
    path : ArcLengthPath
        The path (arc length in m).
    set_name : str
        A joint-limit set of ``config/joint_limits.yaml``.

    Returns
    -------
    JointPathResult
        Its ``joint_path`` when ``ok``.
    """
    return JointPath.from_path(_robot(), path, default_tool_rotation(), spacing=IK_SPACING_M,
                               limits=_joint_limits(set_name),
                               options=_default_clik_options(set_name))


class _Stages:
    def __init__(self) -> None:
        self.times = {name: 0.0 for name in ("ik", "tmp", "vlc", "segmentation", "woa",
                                             "output")}
        self._t = 0.0

    def start(self) -> None:
        self._t = time.perf_counter()

    def stop(self, name: str) -> None:
        self.times[name] += time.perf_counter() - self._t


def least_duration(length: float, v_start: float, v_end: float,
                   ee: EndEffectorLimits) -> tuple[float, str]:
    """Return a lower bound (s) of the trial profile's duration along a path, and what sets it.

    Every method plans the trial profile first (the TMP, within all three
    end-effector limits, sampled at ``ts``): its samples are what a tiny
    limit makes millions of. The bound holds for the plans of BLA, TSS,
    TMP and ``toas_paper`` too; TOAS, the optimum and TOPP-RA may pass
    ``v_max`` where the joints allow it (without ``v_max_hard_cap``), and
    TOPP-RA has no jerk limit.

    Parameters
    ----------
    length : float
        Path length (m).
    v_start, v_end : float
        Path speed at the ends (m/s), at most ``ee.v_max``.
    ee : EndEffectorLimits
        The end-effector limits.

    Returns
    -------
    (float, str)
        The largest of: ``length / v_max``; the time with ``|s̈| <= a_max``
        alone (accelerate from ``v_start`` to the peak that still brakes to
        ``v_end``, then brake); for a rest-to-rest path, the time with
        ``|s⃛| <= j_max`` alone, ``(32 length / j_max)^(1/3)``. And
        ``"v_max"``, ``"a_max"`` or ``"j_max"``, the limit of the largest.
    """
    bounds = {"v_max": length / ee.v_max}
    peak = math.sqrt(max(0.0, ee.a_max * length + 0.5 * (v_start ** 2 + v_end ** 2)))
    bounds["a_max"] = (2.0 * peak - v_start - v_end) / ee.a_max
    if v_start == 0.0 and v_end == 0.0:
        bounds["j_max"] = (32.0 * length / ee.j_max) ** (1.0 / 3.0)
    which = max(bounds, key=bounds.__getitem__)
    return bounds[which], which


def plan(request: PlanRequest) -> PlanResult:
    """Plan a trajectory along the request's path.

    Parameters
    ----------
    request : PlanRequest

    Returns
    -------
    PlanResult
        IK failures and infeasibility are statuses with messages.

    Raises
    ------
    ValueError
        ``request`` is not a :class:`PlanRequest`, its fields contradict
        each other or the robot (``v_start`` above ``v_max``, limits for
        other joints), or its trial profile would exceed ``max_samples``.
    """
    if not isinstance(request, PlanRequest):
        raise ValueError(f"request must be a PlanRequest, got {type(request).__name__}")
    # Tangent corners and cusps: plan the pieces between them, resting at each.
    pieces = split_request(request)
    if pieces is not None:
        limits = request.limits if isinstance(request.limits, JointLimits) else (
            _joint_limits(request.limits) if request.robot is None
            else load_joint_limits(request.limits, request.robot))
        return plan_pieces(request, pieces, _plan_one, limits, plan_result, PlanStatus)
    return _plan_one(request)


def _plan_one(request: PlanRequest) -> PlanResult:
    """Plan along a path that has a tangent everywhere (see :func:`plan`)."""
    t_begin = time.perf_counter()
    stages = _Stages()
    defaults = _defaults()
    robot = request.robot if request.robot is not None else _robot()
    if isinstance(request.limits, JointLimits):
        limits = request.limits
        set_name = limits.set_name if limits.set_name in defaults.end_effector else "simulation"
    else:
        limits = (_joint_limits(request.limits) if request.robot is None
                  else load_joint_limits(request.limits, robot))
        set_name = request.limits
    if tuple(limits.names) != tuple(robot.joint_names):
        raise ValueError(f"limits.names {tuple(limits.names)} do not match the robot's "
                         f"joints {tuple(robot.joint_names)}")
    ee = request.ee_limits or defaults.end_effector.get(set_name) or \
        defaults.end_effector["simulation"]
    for name in ("v_start", "v_end"):
        if getattr(request, name) > ee.v_max:
            raise ValueError(f"{name} = {getattr(request, name)} m/s exceeds the end-effector "
                             f"v_max = {ee.v_max} m/s")
    vlc_kind = request.vlc or defaults.vlc
    max_repairs = (defaults.max_repair_iterations if request.max_repair_iterations is None
                   else int(request.max_repair_iterations))
    R_target = default_tool_rotation() if request.orientation is None else request.orientation
    common: dict[str, Any] = dict(method=request.method, joint_names=tuple(robot.joint_names),
                                  ts=request.ts, vlc_kind=vlc_kind)

    def finish(**kwargs: Any) -> PlanResult:
        kwargs.setdefault("stage_times", dict(stages.times))
        return plan_result(planning_time=time.perf_counter() - t_begin, **common, **kwargs)

    clik_options = request.clik_options
    if clik_options is None:
        clik_options = _default_clik_options(set_name)
    stages.start()
    if request.path is not None:
        path = request.path
    else:
        assert request.curve is not None  # PlanRequest holds exactly one of the two
        path = ArcLengthPath(request.curve)
    if request.max_samples is not None:
        least, which = least_duration(path.length, request.v_start, request.v_end, ee)
        # (A float comparison: a denormal limit makes the bound infinite.)
        if least / request.ts + 1.0 > request.max_samples:
            raise ValueError(
                f"{which} = {getattr(ee, which):g} is too small for this path: its "
                f"{path.length:.4g} m take the trial profile at least {least:.4g} s, "
                f"{least / request.ts + 1.0:.4g} samples of {request.ts * 1e3:g} ms, more "
                f"than max_samples = {request.max_samples}")
    jp_result = JointPath.from_path(robot, path, R_target, spacing=IK_SPACING_M,
                                    q_start=request.q_start, limits=limits,
                                    options=clik_options)
    stages.stop("ik")
    if not jp_result.ok:
        failed_s = getattr(jp_result.clik, "failed_s", None)
        where = f" at s = {failed_s:.4f} m" if failed_s is not None else ""
        # The IK's status names the cause where it says more than this
        # result's own (joint_limit, singular, discontinuity, interpolation);
        # its "unreachable" is that status, which PlanResult.reason puts in
        # front of the message: written here too, it read "unreachable: path
        # not trackable ...: unreachable: pose ...".
        cause = ("" if jp_result.status is ClikStatus.UNREACHABLE
                 else f"{jp_result.status.value}: ")
        return finish(status=PlanStatus.UNREACHABLE, failed_s=failed_s,
                      message=f"path not trackable{where}: {cause}{jp_result.message}")
    jp = jp_result.joint_path
    assert jp is not None  # a result that is ok has its joint path

    stages.start()
    trial = plan_trial(path, request.v_start, request.v_end, ee, request.ts,
                       report_drift=request.report_eq28_drift)
    stages.stop("tmp")
    if not trial.ok:
        return finish(status=PlanStatus.INFEASIBLE, message=trial.message)
    assert trial.motion is not None  # a trial that is ok has its motion

    stages.start()
    if vlc_kind == "trial":
        q_trial = jp.q(trial.motion.s)
        vlc = trial_vlc(trial.motion.s, trial.motion.sd, q_trial, request.ts,
                        limits.velocity, limits.acceleration)
    else:
        grid = np.union1d(np.linspace(0.0, path.length,
                                      int(np.ceil(path.length / GEOMETRIC_VLC_GRID_M)) + 1),
                          np.clip(jp.s_nodes, 0.0, path.length))
        vlc = geometric_vlc(grid, jp.q(grid, 1), jp.q(grid, 2), limits.velocity,
                            limits.acceleration)
    if request.v_max_hard_cap:
        vlc = vlc.capped(ee.v_max)
    stages.stop("vlc")
    vlc_fields = dict(vlc_s=vlc.s, vlc_v=vlc.v_lim, eq28_drift=trial.drift)

    problem = SchedulingProblem(
        path_length=path.length, joint_path=jp, limits=limits, ee_limits=ee, vlc=vlc,
        trial=trial, v_start=request.v_start, v_end=request.v_end, ts=request.ts,
        seed=int(request.seed), v_max_hard_cap=request.v_max_hard_cap,
        max_repair_iterations=max_repairs, woa_options=request.woa_options,
        segmentation=request.segmentation, max_samples=request.max_samples)
    scheduler = METHODS[request.method]
    outcome = scheduler.schedule(problem)
    for name, seconds in outcome.stage_times.items():
        stages.times[name] += seconds
    fields = dict(segments=outcome.segments, segment_boundaries_s=outcome.boundaries_s,
                  repair_iterations=outcome.repair_iterations,
                  max_piece_repair_iterations=outcome.repair_iterations, failed_s=outcome.failed_s,
                  vlc_used=vlc.v_lim if outcome.v_lim_used is None else outcome.v_lim_used,
                  **vlc_fields)
    if outcome.motion is None:
        return finish(status=PlanStatus.INFEASIBLE, message=outcome.message, **fields)
    if outcome.ok:
        status = PlanStatus.SUCCESS
    elif scheduler.feasible_by_construction:
        status = PlanStatus.INFEASIBLE
    else:
        status = PlanStatus.LIMITS_VIOLATED
    motion, joints = outcome.motion, outcome.joints
    assert joints is not None  # the scheduler maps every motion it returns to the joints
    return finish(status=status, message=outcome.message, t=motion.t, s=motion.s, sd=motion.sd,
                  sdd=motion.sdd, q=joints.q, qd=joints.qd, qdd=joints.qdd,
                  duration=motion.duration, continuous_duration=motion.continuous_duration,
                  verification=outcome.report, failed_joint=outcome.failed_joint, **fields)
