"""The one interface of a velocity-scheduling method, and what it is given.

A *method* turns the planner's shared stages -- the joint path q(s), the
trial profile, the velocity-limit curve -- into a path motion s(t) at the
5 ms samples, mapped to joints and verified. Every method is one
:class:`Scheduler` registered in :data:`toas_planner.planner.methods.METHODS`;
:func:`toas_planner.planner.api.plan` knows nothing of any method by name.

Two bases cover the methods so far:

:class:`WholePathScheduler`
    Plans s(t) over the whole path at once (TMP, TOPP-RA); the base maps it
    to joints and verifies it.
:class:`SegmentScheduler`
    Splits the path at the VLC's minima and plans one profile per segment
    with :func:`toas_planner.planner.repair.schedule_and_repair` (TOAS,
    BLA, TSS); a subclass gives the per-segment planner.
"""

import abc
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Optional, Protocol

import numpy as np

from toas_planner.arrays import readonly as _frozen
from toas_planner.kinematics.joint_limits import JointLimits
from toas_planner.kinematics.joint_path import JointPath
from toas_planner.planner.joint_samples import JointSamples, map_to_joints
from toas_planner.planner.planner_config import EndEffectorLimits
from toas_planner.planner.repair import ScheduledMotion, ScheduleProblem, schedule_and_repair
from toas_planner.planner.sampling import PathMotion
from toas_planner.planner.schedule import Schedule
from toas_planner.planner.segmentation import SegmentationOptions, segment
from toas_planner.planner.trial_profile import TrialProfile
from toas_planner.planner.velocity_limit import VelocityLimitCurve
from toas_planner.planner.verify import VerificationReport, verify_samples
from toas_planner.scurve import AsymmetricOptions
from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.profile_type import ProfileType
from toas_planner.scurve.result import SCurveStatus


class SegmentResult(Protocol):
    """What a per-segment planner returns (an ``SCurveResult``, or BLA's own result)."""

    @property
    def ok(self) -> bool:
        """Whether ``profile`` is a feasible profile of the segment."""

    @property
    def profile(self) -> Optional[SCurveProfile]:
        """The segment's speed profile (None unless ``ok``)."""

    @property
    def profile_type(self) -> Optional[ProfileType]:
        """Its block structure."""

    @property
    def message(self) -> str:
        """Why it failed ('' on success)."""

    @property
    def status(self) -> "SCurveStatus | str":
        """Outcome, for messages."""


#: ``plan_segment(i, length, v_start, v_end, a_acc, a_dec)``: segment ``i`` of
#: ``length`` (m) from ``v_start`` to ``v_end`` (m/s) within block accelerations
#: ``a_acc``, ``a_dec`` (m/s^2), as :func:`toas_planner.planner.schedule.chain_segments`
#: calls it.
SegmentPlanner = Callable[[int, float, float, float, float, float], SegmentResult]
#: ``v_lim_fn(s)``: the speed limit (m/s) at arc lengths ``s`` (m), same shape.
SpeedLimitFn = Callable[[np.ndarray], np.ndarray]
#: ``plan_factory(v_lim_fn, boundaries_s) -> plan_segment`` as
#: :func:`toas_planner.planner.repair.schedule_and_repair` takes it;
#: ``boundaries_s`` (M+1,) in m.
SegmentPlannerFactory = Callable[[SpeedLimitFn, np.ndarray], SegmentPlanner]

#: BLA and ``toas_paper`` ask for at most this fraction of the VLC at segment
#: boundaries, so a segment can accelerate away from a VLC minimum within the
#: joint limits (there the ``q'' sd^2`` term alone may use the whole limit,
#: leaving nothing for ``q' sdd``). Measured: BLA on the butterfly 140.8 s
#: with 26 repairs at 1.0, 105.0 s with none at 0.97. TOAS asks for 0.98
#: (:data:`toas_planner.planner.toas.TOAS_BOUNDARY_SCALE`).
BOUNDARY_SCALE = 0.97


@dataclass(frozen=True)
class SchedulingProblem:
    """What every method is given (built once per :func:`plan` call).

    Attributes
    ----------
    path_length : float
        Arc length of the path (m).
    joint_path : JointPath
        q(s) of the one IK pass.
    limits : JointLimits
        Joint position/velocity/acceleration limits.
    ee_limits : EndEffectorLimits
        End-effector v_max (m/s), a_max (m/s^2), j_max (m/s^3).
    vlc : VelocityLimitCurve
        The velocity-limit curve (already capped at ``v_max`` when
        ``v_max_hard_cap``).
    trial : TrialProfile
        The trial motion profile (TMP) under the end-effector limits.
    v_start, v_end : float
        Path speed at the ends (m/s).
    ts : float
        Output sampling period (s).
    seed : int
        Seed of any stochastic search.
    v_max_hard_cap : bool
        Whether ``v_max`` is a hard cap for every method.
    max_repair_iterations : int
        Bound of the repair loop of feasible-by-construction methods.
    woa_options : AsymmetricOptions, optional
    segmentation : SegmentationOptions, optional
    max_samples : int, optional
        Most samples of ``ts`` a schedule may have before it is sampled
        (:attr:`~toas_planner.planner.repair.ScheduleProblem.max_samples`).
    """

    path_length: float
    joint_path: JointPath
    limits: JointLimits
    ee_limits: EndEffectorLimits
    vlc: VelocityLimitCurve
    trial: TrialProfile
    v_start: float
    v_end: float
    ts: float
    seed: int
    v_max_hard_cap: bool
    max_repair_iterations: int
    woa_options: Optional[AsymmetricOptions] = None
    segmentation: Optional[SegmentationOptions] = None
    max_samples: Optional[int] = None


@dataclass(frozen=True)
class MethodOutcome:
    """What a :class:`Scheduler` returns.

    Attributes
    ----------
    ok : bool
        True only when ``motion`` exists and the verifier found no violation.
    message : str
        Empty when ``ok``; else where (``s = ... m``), which joint and why.
    motion : PathMotion or None
        s(t), sd, sdd at the 5 ms samples; None when no motion was found.
    joints : JointSamples or None
        q, qd, qdd at the samples.
    report : VerificationReport or None
    segments : int
        Number of path segments (1 for whole-path methods).
    boundaries_s : numpy.ndarray
        (segments + 1,) segment boundaries (m).
    repair_iterations : int
    v_lim_used : numpy.ndarray or None
        The speed limit after repairs on the VLC's grid (m/s); None = unchanged.
    failed_s : float or None
        Where it failed (m).
    failed_joint : str or None
    stage_times : Mapping[str, float]
        Seconds per planner stage this method spent (``segmentation``,
        ``woa``, ``output``).
    schedule : Schedule or None
        Of a segment schedule: the chained segments ``motion`` samples.
    v_lim_s : numpy.ndarray or None
        Of a segment schedule: the arc lengths (m) of ``v_lim_used``'s grid.
    v_lim_search : numpy.ndarray or None
        Of a segment schedule: the limit its segment searches were checked
        against, after repairs, on the same grid (m/s; see
        :meth:`SegmentScheduler.search_speed_limit`).
    """

    ok: bool
    message: str
    motion: Optional[PathMotion] = None
    joints: Optional[JointSamples] = None
    report: Optional[VerificationReport] = None
    segments: int = 0
    boundaries_s: np.ndarray = field(default_factory=lambda: _frozen([]))
    repair_iterations: int = 0
    v_lim_used: Optional[np.ndarray] = None
    failed_s: Optional[float] = None
    failed_joint: Optional[str] = None
    stage_times: Mapping[str, float] = field(default_factory=dict)
    schedule: Optional[Schedule] = field(default=None, compare=False, repr=False)
    v_lim_s: Optional[np.ndarray] = field(default=None, compare=False, repr=False)
    v_lim_search: Optional[np.ndarray] = field(default=None, compare=False, repr=False)


class Scheduler(abc.ABC):
    """A velocity-scheduling method.

    Attributes
    ----------
    name : str
        The method's name in requests, the CLI and figures (lower case).
    label : str
        Its name in tables and figures.
    feasible_by_construction : bool
        True when a successful outcome is guaranteed within every joint limit
        (the method repairs or fails); False for comparison baselines whose
        violations are reported as ``limits_violated``. Only such methods
        are offered for execution.
    description : str
        One line for help texts.
    """

    name: str = ""
    label: str = ""
    feasible_by_construction: bool = False
    description: str = ""

    @abc.abstractmethod
    def schedule(self, problem: SchedulingProblem) -> MethodOutcome:
        """Plan, sample, map to joints and verify the motion along the path."""


class WholePathScheduler(Scheduler):
    """A method that plans s(t) over the whole path at once."""

    @abc.abstractmethod
    def plan_motion(self, problem: SchedulingProblem) -> tuple[PathMotion | None, str]:
        """Return ``(motion, message)``: the path motion, or None and why not."""

    def schedule(self, problem: SchedulingProblem) -> MethodOutcome:
        """Plan the motion, then map it to joints and verify it at every sample."""
        t0 = time.perf_counter()
        motion, message = self.plan_motion(problem)
        t1 = time.perf_counter()
        boundaries = _frozen([0.0, problem.path_length])
        if motion is None:
            return MethodOutcome(False, message, segments=1, boundaries_s=boundaries,
                                 stage_times={"woa": t1 - t0})
        joints = map_to_joints(problem.joint_path, motion.s, motion.sd, motion.sdd)
        report = verify_samples(joints.q, problem.ts, problem.limits, s=motion.s,
                                qd=joints.qd, qdd=joints.qdd)
        times = {"woa": t1 - t0, "output": time.perf_counter() - t1}
        if report.ok:
            return MethodOutcome(True, "", motion, joints, report, 1, boundaries,
                                 stage_times=times)
        first = report.first_violation
        assert first is not None  # a report that is not ok has one
        return MethodOutcome(False, first.describe(), motion, joints, report, 1, boundaries,
                             failed_s=first.s_m, failed_joint=first.joint_name,
                             stage_times=times)


class SegmentScheduler(Scheduler):
    """A method that plans one profile per segment between the VLC's minima.

    Attributes
    ----------
    boundary_scale : float
        Boundary speeds are this fraction of the VLC (<= 1; headroom for the
        segments' own accelerations, see :data:`BOUNDARY_SCALE`).
    local_backoff : bool
        Where a segment cannot be planned, search which of its boundary
        speeds to lower and by how much (see
        :func:`~toas_planner.planner.repair.schedule_and_repair`).
    raise_boundaries : bool
        Once feasible, raise the boundary speeds the repairs left below
        their requests where that is faster (see
        :func:`~toas_planner.planner.boundary_raise.raise_boundary_speeds`).
    approach_end : bool
        Cap the speed before the path's end at what the joints let one
        braking block take down to the end speed (see
        :func:`~toas_planner.planner.repair.end_approach_caps`).
    exact_handover : bool
        False: a segment that reached its requested end speed up to
        rounding hands the requested speed to the next (see
        :func:`~toas_planner.planner.schedule.handover_speed`).
    """

    boundary_scale: float = 1.0
    local_backoff: bool = False
    raise_boundaries: bool = False
    approach_end: bool = False
    exact_handover: bool = True

    @abc.abstractmethod
    def segment_planner(self, problem: SchedulingProblem) -> SegmentPlannerFactory:
        """Return the per-segment ``plan_factory`` for ``schedule_and_repair``."""

    def scheduled_vlc(self, problem: SchedulingProblem) -> VelocityLimitCurve:
        """Return the speed limit the segments are planned under (default: the VLC)."""
        return problem.vlc

    def search_speed_limit(self, problem: SchedulingProblem) -> Optional[np.ndarray]:
        """Return the limit the segment searches are checked against on the VLC's grid, or None.

        Before the repairs' caps (m/s), at least :meth:`scheduled_vlc`'s;
        None (the default): that VLC itself.
        """
        return None

    def boundaries(self, problem: SchedulingProblem) -> tuple[np.ndarray, np.ndarray | None]:
        """Return the segment boundaries and upper bounds of their speeds.

        Returns
        -------
        boundaries_s : numpy.ndarray
            (M+1,) segment boundaries (m); by default the VLC's critical points.
        caps : numpy.ndarray or None
            (M+1,) upper bounds of the boundary speeds (m/s) beyond the
            default requests of :func:`~toas_planner.planner.repair.schedule_and_repair`;
            None: none.
        """
        return segment(problem.vlc.s, problem.vlc.v_lim, problem.segmentation).boundaries_s, None

    def schedule(self, problem: SchedulingProblem) -> MethodOutcome:
        """Segment, schedule, sample, verify and (if feasible by construction) repair."""
        t0 = time.perf_counter()
        boundaries, caps = self.boundaries(problem)
        return self.schedule_on(problem, boundaries, caps, time.perf_counter() - t0)

    def schedule_on(self, problem: SchedulingProblem, boundaries: np.ndarray,
                    caps: Optional[np.ndarray] = None,
                    segmentation_s: float = 0.0,
                    factory: Optional[SegmentPlannerFactory] = None,
                    approach_memo: Optional[dict[tuple[float, ...], float]] = None
                    ) -> MethodOutcome:
        """Schedule, sample, verify and (if feasible by construction) repair on given segments.

        Parameters
        ----------
        problem : SchedulingProblem
        boundaries : numpy.ndarray
            (M+1,) segment boundaries (m).
        caps : numpy.ndarray, optional
            (M+1,) upper bounds of the boundary speeds (m/s), see :meth:`boundaries`.
        segmentation_s : float, optional
            Seconds spent finding the boundaries (reported as a stage time).
        factory : SegmentPlannerFactory, optional
            The per-segment planner; defaults to :meth:`segment_planner`.
        approach_memo : dict, optional
            Shared by schedules of the same problem: the caps before the
            path's end already found (see
            :func:`~toas_planner.planner.repair.end_approach_caps`).
        """
        factory = self.segment_planner(problem) if factory is None else factory
        strict = self.feasible_by_construction
        ee = problem.ee_limits
        sched_problem = ScheduleProblem(
            problem.path_length, boundaries, self.scheduled_vlc(problem),
            problem.joint_path, problem.limits, problem.v_start, problem.v_end, ee.a_max,
            ee.j_max, problem.ts, boundary_scale=self.boundary_scale, boundary_caps=caps,
            search_v_lim=self.search_speed_limit(problem), max_samples=problem.max_samples)
        outcome = schedule_and_repair(sched_problem, factory,
                                      problem.max_repair_iterations if strict else 0,
                                      require_feasible=strict,
                                      local_backoff=self.local_backoff,
                                      raise_boundaries=self.raise_boundaries,
                                      approach_end=self.approach_end,
                                      approach_memo=approach_memo,
                                      exact_handover=self.exact_handover)
        return _method_outcome(outcome, boundaries, segmentation_s)


def _method_outcome(outcome: ScheduledMotion, boundaries: np.ndarray,
                    segmentation_s: float) -> MethodOutcome:
    """Return the :class:`MethodOutcome` of one :func:`schedule_and_repair` on ``boundaries``.

    ``boundaries`` (M+1,) (m); ``segmentation_s`` the seconds spent finding them.
    """
    times = {"segmentation": segmentation_s,
             "woa": outcome.timings.get("woa", 0.0),
             "output": outcome.timings.get("output", 0.0)}
    common: dict[str, Any] = dict(
        segments=boundaries.size - 1, boundaries_s=_frozen(boundaries),
        repair_iterations=outcome.repair_iterations,
        v_lim_used=None if outcome.v_lim is None else _frozen(outcome.v_lim),
        failed_s=outcome.failed_s, stage_times=times)
    if outcome.motion is None:
        return MethodOutcome(False, outcome.message, **common)
    return MethodOutcome(bool(outcome.ok), "" if outcome.ok else outcome.message,
                         outcome.motion, outcome.joints, outcome.report,
                         failed_joint=outcome.failed_joint,
                         schedule=outcome.schedule,
                         v_lim_s=None if outcome.v_lim_s is None else _frozen(outcome.v_lim_s),
                         v_lim_search=(None if outcome.v_lim_search is None
                                       else _frozen(outcome.v_lim_search)),
                         **common)
