"""Schedule, sample, verify -- and repair until the joints are within limits.

The VLC (trial or geometric) only estimates what the final profile needs:
its accelerations differ from the trial's, and the path-acceleration term
``q'(s) sdd`` is not in a speed limit at all. So after every schedule the
5 ms samples are verified (:mod:`toas_planner.planner.verify`), and each
violation is repaired locally:

* a velocity violation of ratio ``r`` at ``s_k``: cap the speed near
  ``s_k`` at ``sd_k / r`` (less a margin);
* an acceleration violation dominated by ``q'' sd^2``: cap the speed near
  ``s_k`` at ``sd_k / sqrt(r)``;
* one dominated by ``q' sdd``: lower the acceleration (or deceleration)
  bound of that segment so ``q' sdd`` fits the remaining headroom.

Then the affected segments are rescheduled (all segments are, in order, so
the chained speeds stay consistent). A segment that cannot be planned at
all gets one of its boundary speeds lowered: by default its higher end by
:data:`BOUNDARY_BACKOFF` per iteration (BLA, TSS, toas_paper); with
``local_backoff`` (TOAS) a local search picks the end and the factor
(:func:`_search_backoff`), and the chain is continued to fix every later
unplannable segment in the same iteration. With ``approach_end`` (TOAS) the
speed before the path's end is capped before the first schedule at what the
joints let one braking block take down to the end speed
(:func:`end_approach_caps`), where the scans' end-effector deceleration would
need such a back-off. The loop is bounded; if it runs out,
or a segment cannot be planned at all, the result is unsuccessful with a
message naming the arc length and the joint -- a violating trajectory is
never returned as a success.
"""

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Optional

import numpy as np

from toas_planner import tolerances
from toas_planner.arrays import readonly_view
from toas_planner.kinematics.joint_limits import JointLimits
from toas_planner.kinematics.joint_path import JointPath
from toas_planner.planner.boundary_raise import lowering_speeds, raise_boundary_speeds
from toas_planner.planner.boundary_scan import (
    approach_speed, max_reachable_speed, scan_boundary_speeds)
from toas_planner.planner.joint_samples import JointSamples, map_to_joints
from toas_planner.planner.sampling import PathMotion, sample_segments
from toas_planner.planner.schedule import _SPEED_SLACK as _CHAIN_SLACK
from toas_planner.planner.schedule import Schedule, chain_segments, handover_speed
from toas_planner.planner.segment_queries import plannable_of
from toas_planner.planner.segmentation import bisectable, closed_window, open_window
from toas_planner.planner.velocity_limit import VelocityLimitCurve
from toas_planner.planner.verify import (
    VerificationReport, Violation, limit_ratios, verify_samples)
from toas_planner.scurve.tables import HAVE_NUMBA, InterpolatedSpeedLimit

if TYPE_CHECKING:  # scheduler imports this module
    from toas_planner.planner.scheduler import SegmentPlanner
    from toas_planner.planner.scheduler import SegmentPlannerFactory as PlanFactory

#: Fraction below the exact repair target, so one step usually suffices.
REPAIR_MARGIN = 0.01

#: Half width of a local speed cap: the distance travelled in this time at
#: the violating speed (s), and at least out to the VLC grid nodes on both
#: sides of the violation (so the interpolated limit there is capped).
#: There is no fixed floor in metres: a 2 mm floor once made a 0.44 mm/s cap
#: at a near-cusp 4 mm wide (10 s of travel), a plateau at the boundary
#: speed reaching into both neighbouring segments, which no single-peak
#: S-curve can follow (it is above its end speed until its very end).
CAP_HALF_WIDTH_S = 0.02

#: A boundary speed that made its segment unplannable is lowered by this.
BOUNDARY_BACKOFF = 0.8

#: Smallest factor one repair step applies to a segment's acceleration bound.
MIN_ACCEL_FACTOR = 0.2

#: Even points over the window of one sample's travel either side of a
#: violation (both sides together) at which a speed-term repair looks for a
#: higher ``|q''|``, with the joint path's nodes in the window
#: (:func:`_curvature_spread`): 0.05 µm apart at the measured near-cusp,
#: whose peak is about 0.5 µm wide.
SPREAD_POINTS = 65

#: Most samples a schedule may have where the problem sets no bound
#: (``ScheduleProblem.max_samples`` None): 10,000 s at 5 ms, ten arrays of
#: (N, 9) float64 about 1.4 GB. Found on hold-out seed 4003's long_02: its
#: repairs took one 34 mm segment near a joint-path singularity down to
#: 6.5e-7 m/s, a 52,559 s schedule whose sampling raised MemoryError.
SCHEDULE_MAX_SAMPLES = 2_000_000

#: Headroom below the joint limits of the braking block that caps the speed
#: before a path's end (``approach_end``). Measured with TOAS's searches at
#: the limits (``ToasScheduler.constraint_margin`` 0; the first version's
#: kept their samples 0.01 below them): 0.01 made 2 of the suite's 66 plans
#: (seed 20261214) faster, by 5 ms each.
APPROACH_MARGIN = 0.02


@dataclass(frozen=True)
class ScheduleProblem:
    """Everything the scheduling loop needs.

    Attributes
    ----------
    path_length : float
        Arc length (m).
    boundaries_s : numpy.ndarray
        (M+1,) segment boundaries (m).
    vlc : VelocityLimitCurve
        Speed limit before any repair (already capped where a hard cap applies).
    joint_path : JointPath
    limits : JointLimits
    v_start, v_end : float
        Path speed at the ends (m/s).
    a_max, j_max : float
        End-effector acceleration (m/s^2) and jerk (m/s^3) bounds.
    ts : float
        Output sampling period (s).
    boundary_window_m : float
        A boundary's requested speed is the VLC minimum within this distance (m).
    boundary_scale : float
        ... times this factor (<= 1): headroom for the segments' own
        accelerations where the joint constraint is searched directly (at a
        VLC minimum the ``q'' sd^2`` term alone may use the whole limit).
    boundary_caps : numpy.ndarray, optional
        (M+1,) further upper bounds of the requested boundary speeds (m/s),
        before the repairs' caps; None: none.
    search_v_lim : numpy.ndarray, optional
        (N,) on ``vlc.s``: the speed limit the segment searches are checked
        against, before the repairs' caps (m/s), at least ``vlc.v_lim``;
        None: the VLC. The boundary requests, the back-off search and the
        boundary lowering keep the VLC.
    max_samples : int, optional
        Most samples of ``ts`` a schedule may have: a longer one fails before
        it is sampled (:func:`schedule_and_repair`); None:
        :data:`SCHEDULE_MAX_SAMPLES`.
    """

    path_length: float
    boundaries_s: np.ndarray
    vlc: VelocityLimitCurve
    joint_path: JointPath
    limits: JointLimits
    v_start: float
    v_end: float
    a_max: float
    j_max: float
    ts: float
    boundary_window_m: float = 0.003
    boundary_scale: float = 1.0
    boundary_caps: Optional[np.ndarray] = None
    search_v_lim: Optional[np.ndarray] = None
    max_samples: Optional[int] = None


@dataclass(frozen=True)
class ScheduledMotion:
    """Outcome of :func:`schedule_and_repair` (or of one unrepaired pass).

    Attributes
    ----------
    ok : bool
        True only with zero violations (when ``require_feasible``) .
    message : str
    schedule : Schedule or None
    motion : PathMotion or None
    joints : JointSamples or None
    report : VerificationReport or None
    repair_iterations : int
        Schedules rebuilt after the first one.
    v_lim_s, v_lim : numpy.ndarray or None
        The (repaired) speed limit the last schedule used (m, m/s).
    failed_s : float or None
        Where it failed (m).
    failed_joint : str or None
    timings : dict
        Seconds spent per stage: ``"woa"`` (segment scheduling), ``"output"``
        (sampling, joint mapping, verification).
    v_lim_search : numpy.ndarray or None
        On ``v_lim_s``: the (repaired) limit the last schedule's segment
        searches were checked against (m/s; ``ScheduleProblem.search_v_lim``
        under the repairs' caps, else ``v_lim``).
    """

    ok: bool
    message: str
    schedule: Optional[Schedule] = None
    motion: Optional[PathMotion] = None
    joints: Optional[JointSamples] = None
    report: Optional[VerificationReport] = None
    repair_iterations: int = 0
    v_lim_s: Optional[np.ndarray] = None
    v_lim: Optional[np.ndarray] = None
    failed_s: Optional[float] = None
    failed_joint: Optional[str] = None
    timings: dict[str, float] = field(default_factory=dict)
    v_lim_search: Optional[np.ndarray] = field(default=None, compare=False, repr=False)


def window_min(s: np.ndarray, v: np.ndarray, x: float, w: float, ordered: bool) -> float:
    """Return the smallest ``v`` where ``x - w <= s <= x + w``, inf where there is none.

    Parameters
    ----------
    s, v : numpy.ndarray
        (N,) grid (m) and values (m/s).
    x, w : float
        Centre and half-width of the window (m).
    ordered : bool
        ``s`` is non-decreasing: the window is found by bisection
        (:func:`~toas_planner.planner.segmentation.closed_window`, the same
        samples as the mask over the grid).

    Returns
    -------
    float
        The minimum (m/s).
    """
    window = v[closed_window(s, x - w, x + w, ordered)]
    return float(window.min()) if window.size else np.inf


#: Most samples :func:`window_mins` gathers at once (windows times the widest).
_WINDOW_GATHER = 1 << 20


def window_mins(s: np.ndarray, v: np.ndarray, x: np.ndarray, w: float) -> np.ndarray:
    """Return :func:`window_min` of every ``x``, in one pass over a sorted grid.

    Equal to ``[window_min(s, v, xi, w, bisectable(s)) for xi in x]`` (tested):
    on a non-decreasing grid without NaN the window of ``x - w <= s <= x + w``
    is the same samples by bisection as by the mask, and a minimum is
    exact whatever the order; any other grid takes :func:`window_min` per
    point.

    Parameters
    ----------
    s, v : numpy.ndarray
        (N,) grid (m) and values (m/s).
    x : numpy.ndarray
        (K,) window centres (m).
    w : float
        Half-width of the windows (m).

    Returns
    -------
    numpy.ndarray
        (K,) the minima (m/s), inf where a window holds no sample.
    """
    x = np.asarray(x, dtype=float)
    sorted_grid = s.size > 0 and bool(np.all(s[1:] >= s[:-1]))
    if not sorted_grid or not np.all(x == x):
        ordered = bisectable(s)
        return np.array([window_min(s, v, float(xi), w, ordered) for xi in x])
    lo = np.searchsorted(s, x - w, side="left")
    hi = np.maximum(lo, np.searchsorted(s, x + w, side="right"))
    width = int(np.max(hi - lo, initial=0))
    if width * x.size > _WINDOW_GATHER:
        return np.array([float(v[a:c].min()) if c > a else np.inf for a, c in zip(lo, hi)])
    idx = lo[:, None] + np.arange(width)[None, :]
    inside = idx < hi[:, None]
    gathered = np.where(inside, v[np.minimum(idx, s.size - 1)], np.inf)
    return gathered.min(axis=1, initial=np.inf)


def _boundary_requests(problem: ScheduleProblem, v_lim: np.ndarray) -> np.ndarray:
    """Return (M+1,) the requested boundary speeds under the limit ``v_lim`` (m/s).

    Per interior boundary ``scale * min(v_lim there, window_min around it)``,
    formed for all of them at once (the same numbers: ``np.interp`` of each
    point is the scalar one's, :func:`window_mins` the minima of
    :func:`window_min`, and ``where(b < a, b, a)`` is Python's ``min(a, b)``).
    """
    s = problem.vlc.s
    b = problem.boundaries_s
    req = np.empty(b.size)
    req[0], req[-1] = problem.v_start, problem.v_end
    inner = np.asarray(b[1:-1], dtype=float)
    if inner.size:
        at = np.interp(inner, s, v_lim)
        low = window_mins(s, v_lim, inner, problem.boundary_window_m)
        req[1:-1] = problem.boundary_scale * np.where(low < at, low, at)
    return req if problem.boundary_caps is None else np.minimum(req, problem.boundary_caps)


def _curvature_spread(problem: ScheduleProblem, s_k: float, sd_k: float, j: int,
                      q2_k: float) -> float:
    """Return how much more curved joint ``j`` gets within one sample's travel of ``s_k``.

    The repairs cap a speed from the ``q'' ṡ^2`` term at the violating
    sample. The next schedule's samples land elsewhere by up to one
    sample's travel (``ṡ ts``), and next to a near-cusp ``q''`` can peak
    within that: measured on ``generate_suite(606)`` near_cusp_02, a
    boundary at 0.3 mm/s (1.6 µm per sample) where ``|q''|`` is 3.0e7
    rad/m² at the sample and 1e5 one micrometre away, with nodes of the
    joint path 0.24 µm apart; the cap from the sample's own ``q''`` left
    the next schedule's sample there at 1.0014 of the limit, one more
    verification and repair.

    Parameters
    ----------
    problem : ScheduleProblem
        Its ``joint_path`` and ``ts`` (s) are used.
    s_k, sd_k : float
        The violating sample's arc length (m) and speed (m/s).
    j : int
        The joint.
    q2_k : float
        ``|q_j''(s_k)|`` (rad/m^2) the violation was found with.

    Returns
    -------
    float
        The largest ``|q_j''|`` at :data:`SPREAD_POINTS` even points of
        ``[s_k - sd_k ts, s_k + sd_k ts]`` and at the joint path's nodes
        in it, over ``q2_k``; at least 1 (1 where ``sd_k`` or ``q2_k`` is
        0).
    """
    reach = sd_k * problem.ts
    if not (reach > 0.0 and q2_k > 0.0):
        return 1.0
    path = problem.joint_path
    nodes = path.s_nodes
    inside = nodes[np.searchsorted(nodes, s_k - reach):
                   np.searchsorted(nodes, s_k + reach, "right")]
    s = np.clip(np.concatenate([np.linspace(s_k - reach, s_k + reach, SPREAD_POINTS), inside]),
                nodes[0], nodes[-1])
    return max(1.0, float(np.max(np.abs(path.q(s, 2)[:, j]))) / q2_k)


def _cap_half_width(vlc_s: np.ndarray, s_k: float, v_k: float) -> float:
    """Return the half width (m) of a speed cap at ``s_k`` for a violation at ``v_k`` (m/s)."""
    k = int(np.clip(np.searchsorted(vlc_s, s_k), 1, vlc_s.size - 1))
    bracket = max(s_k - vlc_s[k - 1], vlc_s[k] - s_k)
    return max(CAP_HALF_WIDTH_S * float(v_k), float(bracket))


class _SpeedCaps:
    """The repairs' speed caps: on the VLC grid, and on the segment boundaries.

    A violation within a cap's half width of an interior segment boundary
    lowers that boundary's speed instead of the limit around it: a capped
    plateau next to a boundary, a few per cent above the boundary speed,
    cannot be followed by a single-peak S-curve leaving (or reaching) the
    boundary at full jerk (measured on a near-cusp of the path suite: every
    reschedule then failed).
    """

    def __init__(self, vlc_s: np.ndarray, boundaries_s: np.ndarray) -> None:
        """Start without caps on the grid ``vlc_s`` (m) and at ``boundaries_s`` (m)."""
        self.s = vlc_s
        self.grid = np.full(vlc_s.size, np.inf)
        self.interior = np.asarray(boundaries_s, dtype=float)[1:-1]
        self.boundary = np.full(self.interior.size + 2, np.inf)
        # Verification passes that capped each boundary so far, and the
        # boundaries the present pass caps (see apply and end_pass).
        self.boundary_passes = np.zeros(self.boundary.size, dtype=int)
        self._capped_now: set[int] = set()

    def apply(self, s_k: float, v_cap: float, v_k: float) -> None:
        """Cap the speed at ``v_cap`` (m/s) around ``s_k`` (m), violating speed ``v_k``.

        A boundary that an earlier pass capped already gets ``v_cap`` times
        ``(1 - REPAIR_MARGIN) ** passes``: lowering a boundary speed makes
        the braking into it harder (the ``q' s̈`` term grows as the ``q'' ṡ^2``
        term the cap is computed from falls), so a cap from the speed term
        alone undershoots and, without the extra margin, crept down over
        several passes (measured: ``generate_suite(seed=7)`` near_cusp_00, one
        boundary capped four times, the violation 1.058 -> 1.032 -> 1.0085 ->
        1.0005).
        """
        half = _cap_half_width(self.s, s_k, v_k)
        at = np.flatnonzero(np.abs(self.interior - s_k) <= half)
        if at.size:
            idx = at + 1
            extra = (1.0 - REPAIR_MARGIN) ** self.boundary_passes[idx]
            self.boundary[idx] = np.minimum(self.boundary[idx], v_cap * extra)
            self._capped_now.update(int(i) for i in idx)
            return
        near = np.abs(self.s - s_k) <= half
        self.grid[near] = np.minimum(self.grid[near], v_cap)

    def end_pass(self) -> None:
        """Count the boundaries capped since the last call as capped by one more pass."""
        for i in self._capped_now:
            self.boundary_passes[i] += 1
        self._capped_now.clear()


def schedule_and_repair(problem: ScheduleProblem, plan_factory: "PlanFactory",
                        max_iterations: int, require_feasible: bool = True,
                        local_backoff: bool = False,
                        raise_boundaries: bool = False,
                        approach_end: bool = False,
                        approach_memo: Optional[dict[tuple[float, ...], float]] = None,
                        exact_handover: bool = True) -> ScheduledMotion:
    """Run schedule -> 5 ms samples -> verification, repairing violations.

    Parameters
    ----------
    problem : ScheduleProblem
    plan_factory : callable
        ``plan_factory(v_lim_fn, boundaries_s) -> plan_segment`` where ``v_lim_fn(s)``
        gives the current speed limit at arc length ``s`` (m -> m/s) and
        ``plan_segment`` is as for
        :func:`toas_planner.planner.schedule.chain_segments`.
    max_iterations : int
        Repairs allowed after the first schedule (0: verify only).
    require_feasible : bool, optional
        False runs exactly one pass and reports its violations (TSS).
    local_backoff : bool, optional
        Where a segment cannot be planned, search which of its ends to
        lower and by how much (:func:`_search_backoff`) instead of lowering
        its higher end by :data:`BOUNDARY_BACKOFF` per iteration.
    raise_boundaries : bool, optional
        Once a schedule is feasible, raise the boundary speeds it left below
        their requests where that is faster
        (:func:`~toas_planner.planner.boundary_raise.raise_boundary_speeds`),
        keeping the raised schedule only if its samples pass verification.
    approach_end : bool, optional
        Cap the speed at the last interior boundary at what one braking
        block can take down to ``v_end`` within the last segment under the
        joint limits (:func:`end_approach_caps`), instead of what the
        end-effector deceleration of the boundary scans allows.
    approach_memo : dict, optional
        For ``approach_end``: the caps already found for this problem's
        joint path and limits (see :func:`end_approach_caps`), filled in.
    exact_handover : bool, optional
        False: a segment that reached its requested end speed up to
        rounding hands the requested speed to the next, in the chain, the
        back-off search's continuation and the boundary raise
        (:func:`~toas_planner.planner.schedule.handover_speed`).

    Returns
    -------
    ScheduledMotion
    """
    timings = {"woa": 0.0, "output": 0.0}
    vlc = problem.vlc
    m = problem.boundaries_s.size - 1
    a_acc = np.full(m, problem.a_max)
    a_dec = np.full(m, problem.a_max)
    caps = _SpeedCaps(vlc.s, problem.boundaries_s)
    approach = (end_approach_caps(problem, approach_memo) if approach_end
                else np.full(m + 1, np.inf))
    backoff = np.ones(m + 1)
    # Upper bounds of boundary speeds found by the local back-off search.
    ceiling = np.full(m + 1, np.inf)
    qdd_lim = np.asarray(problem.limits.acceleration, dtype=float)
    names = tuple(problem.limits.names)
    last = None
    for iteration in range(max_iterations + 1):
        v_lim = np.minimum(vlc.v_lim, caps.grid)
        # The searches' limit under the same caps (a cap above the VLC holds
        # there too: a profile may pass above the VLC, and a violation there
        # caps it).
        v_search = (v_lim if problem.search_v_lim is None
                    else np.minimum(problem.search_v_lim, caps.grid))
        v_lim_fn = InterpolatedSpeedLimit(vlc.s, v_search)
        # This limit's requests (never written): also the raise's target below.
        requests = _boundary_requests(problem, v_lim)
        request = np.minimum(np.minimum(requests * backoff,
                                        np.minimum(caps.boundary, approach)), ceiling)
        request[0], request[-1] = problem.v_start, problem.v_end
        t0 = time.perf_counter()
        plan_segment = plan_factory(v_lim_fn, problem.boundaries_s)
        schedule = chain_segments(problem.boundaries_s, request, plan_segment, a_acc, a_dec,
                                  problem.j_max, exact_handover)
        timings["woa"] += time.perf_counter() - t0
        if not schedule.ok and local_backoff and require_feasible and iteration < max_iterations:
            t0 = time.perf_counter()
            fixed = _search_backoffs(problem, schedule, request, v_lim, plan_segment, ceiling,
                                     a_acc, a_dec, exact_handover)
            timings["woa"] += time.perf_counter() - t0
            if fixed:
                continue
        if not schedule.ok:
            i = schedule.failed_segment
            # Lower the higher end of the failing segment (never the path's ends).
            target = None
            if i is not None and schedule.segments is not None:
                lo_end, hi_end = i, i + 1
                v_b = schedule.boundary_v
                target = lo_end if v_b[lo_end] >= v_b[hi_end] else hi_end
                if target in (0, m):
                    target = hi_end if target == lo_end else lo_end
                if target in (0, m):
                    target = None
            if target is None or iteration == max_iterations or not require_feasible:
                return ScheduledMotion(False, schedule.message, schedule,
                                       repair_iterations=iteration, v_lim_s=vlc.s,
                                       v_lim=v_lim, failed_s=schedule.failed_s,
                                       timings=timings, v_lim_search=v_search)
            backoff[target] *= BOUNDARY_BACKOFF
            continue
        too_long, slowest_s = _too_long(problem, schedule)
        if too_long:
            # Repairs only lower speeds: no later schedule would be shorter.
            return ScheduledMotion(False, too_long, schedule, repair_iterations=iteration,
                                   v_lim_s=vlc.s, v_lim=v_lim, failed_s=slowest_s,
                                   timings=timings, v_lim_search=v_search)
        t0 = time.perf_counter()
        motion, joints, report = _sampled(problem, schedule)
        timings["output"] += time.perf_counter() - t0
        last = ScheduledMotion(report.ok or not require_feasible, "", schedule, motion, joints,
                               report, iteration, vlc.s, v_lim, timings=timings,
                               v_lim_search=v_search)
        if report.ok and require_feasible and raise_boundaries:
            target = np.minimum(requests, np.minimum(caps.boundary, approach))
            last = _raised(problem, last, target, plan_segment, timings, exact_handover)
        if report.ok or not require_feasible:
            if not report.ok:
                first = report.first_violation
                assert first is not None  # a report that is not ok has one
                last = _with_failure(last, False, first.describe(), first)
            return last
        if report.n_position_violations:
            first = report.first_violation
            assert first is not None
            return _with_failure(last, False, "joint position limit on the path itself: "
                                 + first.describe(), first)
        if iteration == max_iterations:
            break
        _repair(problem, motion, joints, caps, a_acc, a_dec, qdd_lim)
    assert last is not None and last.report is not None  # the loop verified a schedule
    first = last.report.worst_violation
    assert first is not None
    return _with_failure(last, False, (f"no feasible trajectory after {max_iterations} repair "
                                       f"iterations; worst remaining: {first.describe()}"),
                         first, names)


def joint_ratio(joint_path: JointPath, limits: JointLimits
                ) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """Return ``ratio(s, sd, sdd) -> (K,)``, the largest joint-limit ratio at (K,) samples.

    ``max_i max(|q_i' sd| / qd_lim_i, |q_i' sdd + q_i'' sd^2| / qdd_lim_i)``
    from ``joint_path`` itself (no table: for the few samples of
    :func:`end_approach_caps`).
    """
    qd_lim = np.asarray(limits.velocity, dtype=float)
    qdd_lim = np.asarray(limits.acceleration, dtype=float)
    lo, hi = float(joint_path.s_nodes[0]), float(joint_path.s_nodes[-1])

    def ratio(s: np.ndarray, sd: np.ndarray, sdd: np.ndarray) -> np.ndarray:
        s = np.clip(np.asarray(s, dtype=float), lo, hi)
        sd = np.asarray(sd, dtype=float)[:, None]
        q1 = joint_path.q(s, 1)
        acc = np.abs(q1 * np.asarray(sdd, dtype=float)[:, None]
                     + joint_path.q(s, 2) * sd ** 2) / qdd_lim
        return np.maximum(np.abs(q1 * sd) / qd_lim, acc).max(axis=1)
    return ratio


#: ``fit(s, sd, sdd, limit) -> (R,)`` of (R, K) samples (m, m/s, m/s^2): True
#: where every sample of a row has its largest joint-limit ratio <= ``limit``.
RowsFit = Callable[[np.ndarray, np.ndarray, np.ndarray, float], np.ndarray]


def joint_rows_fit(joint_path: JointPath, limits: JointLimits) -> Optional[RowsFit]:
    """Return ``fit(s, sd, sdd, limit) -> (R,)``: every sample of a row within the limits.

    ``np.all(joint_ratio(joint_path, limits)(s.ravel(), sd.ravel(),
    sdd.ravel()).reshape(s.shape) <= limit, axis=1)`` of (R, K) samples, by
    a compiled loop that stops a row at its first sample over the limit
    (:func:`toas_planner.planner.compiled_setup.rows_within_loop`, the same
    ratios bit for bit: tested); samples that are not all finite take
    :func:`joint_ratio`.

    Parameters
    ----------
    joint_path : JointPath
        q(s) of the plan.
    limits : JointLimits
        Its joint velocity (rad/s) and acceleration (rad/s^2) limits.

    Returns
    -------
    RowsFit or None
        None without numba, for a joint path that is not a
        :class:`~toas_planner.kinematics.joint_path.JointPath`, or where the
        limits do not have one entry per joint of ``joint_path`` (the
        compiled loop reads one limit per joint column; :func:`joint_ratio`
        raises on such a mismatch, so callers fall back to it).
    """
    arrays = _compiled_joint_arrays(joint_path, limits)
    if arrays is None:
        return None
    from toas_planner.planner import compiled_setup

    ratio = joint_ratio(joint_path, limits)

    def fit(s: np.ndarray, sd: np.ndarray, sdd: np.ndarray, limit: float) -> np.ndarray:
        s, sd, sdd = (readonly_view(x) for x in (s, sd, sdd))
        if not (s.ndim == 2 and s.shape == sd.shape == sdd.shape
                and np.all(np.isfinite(s)) and np.all(np.isfinite(sd))
                and np.all(np.isfinite(sdd))):
            r = ratio(s.ravel(), sd.ravel(), sdd.ravel())
            return np.all(r.reshape(s.shape) <= limit, axis=1)
        out = np.empty(s.shape[0], dtype=bool)
        compiled_setup.rows_within_loop(*arrays[:5], s, sd, sdd, *arrays[5:], float(limit),
                                        out)
        return out
    return fit


def _compiled_joint_arrays(joint_path: JointPath, limits: JointLimits) -> Optional[tuple]:
    """Return ``(nodes, coefs1, coefs2, s_lo, s_hi, qd_lim, qdd_lim)`` of the compiled checks.

    As :func:`toas_planner.planner.compiled_setup.rows_within_loop` takes
    them; None where :func:`joint_rows_fit` is None.
    """
    if not HAVE_NUMBA or not isinstance(joint_path, JointPath):
        return None
    qd_lim = readonly_view(np.asarray(limits.velocity, dtype=float))
    qdd_lim = readonly_view(np.asarray(limits.acceleration, dtype=float))
    nodes = joint_path.s_nodes
    coefs1, coefs2 = joint_path.coefficients(1), joint_path.coefficients(2)
    if not (qd_lim.ndim == qdd_lim.ndim == 1
            and qd_lim.size == qdd_lim.size == coefs1.shape[-1] == coefs2.shape[-1]):
        return None
    return (readonly_view(nodes), coefs1, coefs2, float(nodes[0]), float(nodes[-1]), qd_lim,
            qdd_lim)


#: :func:`joint_blocks_fit`'s callable (see there).
BlocksFit = Callable[..., Optional[np.ndarray]]


def joint_blocks_fit(joint_path: JointPath, limits: JointLimits) -> Optional[BlocksFit]:
    """Return the ``blocks_fit`` of :func:`~toas_planner.planner.boundary_scan.approach_speed`.

    ``blocks_fit(s_end, v0, a_pk, t_ramp, t_flat, j, cube1, cube3, u1, u2,
    u3, limit) -> (R,) bool or None``: the samples of the braking blocks
    (see :func:`toas_planner.planner.compiled_setup.braking_rows_within_loop`)
    checked as :func:`joint_rows_fit` checks them, in one compiled loop
    (the same samples and answers bit for bit: tested); None from it where
    a sample is not finite (the caller then forms the samples in numpy).

    Returns
    -------
    callable or None
        None where :func:`joint_rows_fit` is None.
    """
    arrays = _compiled_joint_arrays(joint_path, limits)
    if arrays is None:
        return None
    from toas_planner.planner import compiled_setup

    def blocks_fit(s_end: float, v0: np.ndarray, a_pk: np.ndarray, t_ramp: np.ndarray,
                   t_flat: np.ndarray, j: np.ndarray, cube1: np.ndarray, cube3: np.ndarray,
                   u1: np.ndarray, u2: np.ndarray, u3: np.ndarray,
                   limit: float) -> Optional[np.ndarray]:
        out = np.empty(v0.shape[0], dtype=bool)
        if not compiled_setup.braking_rows_within_loop(
                v0, a_pk, t_ramp, t_flat, j, cube1, cube3, u1, u2, u3, float(s_end), *arrays,
                float(limit), out):
            return None
        return out
    return blocks_fit


def end_approach_caps(problem: ScheduleProblem,
                      memo: Optional[dict[tuple[float, ...], float]] = None) -> np.ndarray:
    """Return (M+1,) caps of the boundary speeds from the braking before the path's end (m/s).

    The boundary scans let the last segment brake to ``v_end`` at the
    end-effector deceleration ``a_max``; at low speed the joints may allow
    less (``q' sdd`` alone near a stop). Measured on the path suite
    (polyline_06, which rests at each of its 20 corners): five of its
    pieces' last segments, 2.8-3.6 cm braking to rest from 0.18-0.22 m/s,
    could not be planned at the scanned speed, each costing a back-off
    iteration. Here
    the last interior boundary is capped at
    :func:`~toas_planner.planner.boundary_scan.approach_speed` (braking
    blocks under the joint limits, :data:`APPROACH_MARGIN` below them);
    every other entry is inf, and so is every entry with a single segment
    (its start is the path's start speed).

    ``memo`` (optional) keeps the cap per last segment, end speed and
    end-effector limits for problems on the same joint path and joint
    limits: TOAS's schedules of one path often end in the same
    segment (the cap was ~3 % of a plan's CPU, asked once per schedule).
    """
    b = problem.boundaries_s
    m = b.size - 1
    caps = np.full(m + 1, np.inf)
    if m < 2:
        return caps
    key = (float(b[m]), float(problem.v_end), float(b[m] - b[m - 1]), float(problem.a_max),
           float(problem.j_max))
    memo = {} if memo is None else memo
    if key not in memo:
        memo[key] = approach_speed(*key, joint_ratio(problem.joint_path, problem.limits),
                                   1.0 - APPROACH_MARGIN,
                                   rows_fit=joint_rows_fit(problem.joint_path, problem.limits),
                                   blocks_fit=joint_blocks_fit(problem.joint_path,
                                                               problem.limits))
    caps[m - 1] = memo[key]
    return caps


def sampled_schedule(schedule: Schedule, path_length: float, ts: float, joint_path: JointPath,
                     limits: JointLimits) -> tuple[PathMotion, JointSamples, VerificationReport]:
    """Return a schedule's samples, their joints and their verification.

    Parameters
    ----------
    schedule : Schedule
        Chained segment profiles along the path.
    path_length : float
        Arc length of the path (m).
    ts : float
        Sampling period (s).
    joint_path : JointPath
        q(s) the samples are mapped through.
    limits : JointLimits
        The limits every sample is verified against.

    Returns
    -------
    motion : PathMotion
        s(t), sd, sdd every ``ts``.
    joints : JointSamples
        q, qd, qdd at those samples.
    report : VerificationReport
        Finite differences and analytic values against ``limits``.
    """
    motion = sample_segments(schedule.profiles, schedule.s_start, path_length, ts)
    joints = map_to_joints(joint_path, motion.s, motion.sd, motion.sdd)
    report = verify_samples(joints.q, ts, limits, s=motion.s, qd=joints.qd, qdd=joints.qdd)
    return motion, joints, report


def _too_long(problem: ScheduleProblem, schedule: Schedule) -> tuple[str, Optional[float]]:
    """Why ``schedule`` has too many samples to be sampled, and where; ('', None) if it has not.

    The message names the longest segment (its arc lengths, duration and
    peak speed); the place is that segment's start (m).
    """
    bound = SCHEDULE_MAX_SAMPLES if problem.max_samples is None else problem.max_samples
    samples = schedule.duration / problem.ts + 1.0
    if samples <= bound:
        return "", None
    k = int(np.argmax([seg.duration for seg in schedule.segments]))
    seg = schedule.segments[k]
    b = problem.boundaries_s
    return (f"the schedule takes {schedule.duration:.6g} s, {samples:.6g} samples of "
            f"{problem.ts * 1e3:g} ms, more than max_samples = {bound}: segment {k} (s = "
            f"{b[k]:.4f} .. {b[k + 1]:.4f} m) takes {seg.duration:.6g} s at up to "
            f"{float(seg.profile.v_peak):.3g} m/s"), float(b[k])


def _sampled(problem: ScheduleProblem, schedule: Schedule
             ) -> tuple[PathMotion, JointSamples, VerificationReport]:
    """Return :func:`sampled_schedule` of a schedule of ``problem``."""
    return sampled_schedule(schedule, problem.path_length, problem.ts, problem.joint_path,
                            problem.limits)


def _raised(problem: ScheduleProblem, result: ScheduledMotion, target: np.ndarray,
            plan_segment: "SegmentPlanner", timings: dict[str, float],
            exact_handover: bool = True) -> ScheduledMotion:
    """Return ``result`` with boundary speeds raised (or lowered) if that verifies, else itself.

    See :func:`~toas_planner.planner.boundary_raise.raise_boundary_speeds`.
    Where the schedule with its lowerings breaks a limit at a 5 ms sample or
    is longer there, the raises alone are tried (and verified) as before
    the lowerings were added, so a lowering cannot cost a raise.
    """
    assert result.schedule is not None and result.motion is not None  # a verified schedule
    target = target.copy()
    target[0], target[-1] = problem.v_start, problem.v_end
    # (The limit the schedule was planned under: the lowering's half segments.)
    lower = (None if result.v_lim_s is None or result.v_lim is None else
             lowering_speeds(problem.boundaries_s, result.v_lim_s, result.v_lim,
                             problem.boundary_scale))
    for attempt in (lower, None) if lower is not None else (None,):
        t0 = time.perf_counter()
        schedule = raise_boundary_speeds(result.schedule, target, plan_segment,
                                         problem.j_max, exact_handover, attempt)
        t1 = time.perf_counter()
        timings["woa"] += t1 - t0
        if schedule is result.schedule:
            return result
        motion, joints, report = _sampled(problem, schedule)
        timings["output"] += time.perf_counter() - t1
        # The sampled duration decides (the continuous one fell, but samples
        # are whole periods).
        if report.ok and not motion.duration > result.motion.duration:
            return ScheduledMotion(True, "", schedule, motion, joints, report,
                                   result.repair_iterations, result.v_lim_s, result.v_lim,
                                   timings=timings, v_lim_search=result.v_lim_search)
    return result


def _with_failure(result: ScheduledMotion, ok: bool, message: str, violation: Violation,
                  names: Optional[tuple[str, ...]] = None) -> ScheduledMotion:
    return ScheduledMotion(ok, message, result.schedule, result.motion, result.joints,
                           result.report, result.repair_iterations, result.v_lim_s,
                           result.v_lim, violation.s_m, violation.joint_name, result.timings,
                           v_lim_search=result.v_lim_search)


def _repair(problem: ScheduleProblem, motion: PathMotion, joints: JointSamples,
            caps: _SpeedCaps, a_acc: np.ndarray, a_dec: np.ndarray,
            qdd_lim: np.ndarray) -> None:
    """Cap speeds and lower segment accelerations where the samples violate a limit."""
    ratios = limit_ratios(joints.q, problem.ts, problem.limits, joints.qd, joints.qdd)
    tol = tolerances.LIMIT_RELATIVE
    # Both analytic arrays exist: qd and qdd were passed.
    assert ratios.analytic_velocity is not None and ratios.analytic_acceleration is not None
    # Velocity: row k is the step k-1 -> k; cap the speed over both samples.
    for k, j in np.argwhere(ratios.velocity > 1.0 + tol):
        r = ratios.velocity[k, j]
        v_k = max(motion.sd[k], motion.sd[k - 1])
        caps.apply(0.5 * (motion.s[k] + motion.s[k - 1]), v_k * (1.0 - REPAIR_MARGIN) / r, v_k)
    # A sample's own (analytic) velocity: qd = q' sd, so cap sd there.
    for k, j in np.argwhere(ratios.analytic_velocity > 1.0 + tol):
        r = ratios.analytic_velocity[k, j]
        caps.apply(motion.s[k], motion.sd[k] * (1.0 - REPAIR_MARGIN) / r, motion.sd[k])
    accel_factor: dict[tuple[int, bool], float] = {}
    # Finite-difference and analytic accelerations are both attributed to
    # the sample itself and split into the same two terms.
    acc_ratio = np.maximum(ratios.acceleration, ratios.analytic_acceleration)
    for k, j in np.argwhere(acc_ratio > 1.0 + tol):
        r = acc_ratio[k, j]
        seg = int(motion.segment[k])
        term_v = abs(joints.q_second[k, j]) * motion.sd[k] ** 2
        term_a = abs(joints.q_prime[k, j] * motion.sdd[k])
        if term_v >= term_a or abs(motion.sdd[k]) == 0.0:
            r = r * _curvature_spread(problem, motion.s[k], motion.sd[k], j,
                                      abs(joints.q_second[k, j]))
            caps.apply(motion.s[k], motion.sd[k] * np.sqrt((1.0 - REPAIR_MARGIN) / r),
                       motion.sd[k])
        else:
            room = qdd_lim[j] * (1.0 - REPAIR_MARGIN) - term_v
            factor = room / term_a if room > 0.0 else MIN_ACCEL_FACTOR
            factor = float(np.clip(factor, MIN_ACCEL_FACTOR, 1.0 - REPAIR_MARGIN))
            key = (seg, bool(motion.sdd[k] > 0.0))
            accel_factor[key] = min(accel_factor.get(key, 1.0), factor)
            if room <= 0.0:  # the speed term alone is over: slow down too
                caps.apply(motion.s[k], motion.sd[k] * np.sqrt((1.0 - REPAIR_MARGIN) / r),
                           motion.sd[k])
    for (seg, accelerating), factor in accel_factor.items():
        # Relative to the peak the segment actually used in that block.
        sdd = motion.sdd[motion.segment == seg]
        if accelerating:
            a_acc[seg] = min(a_acc[seg], factor * max(float(sdd.max()), 1e-12))
        else:
            a_dec[seg] = min(a_dec[seg], factor * max(float(-sdd.min()), 1e-12))
    caps.end_pass()


def _search_backoffs(problem: ScheduleProblem, schedule: Schedule, request: np.ndarray,
                     v_lim: np.ndarray, plan_segment: "SegmentPlanner", ceiling: np.ndarray,
                     a_acc: np.ndarray, a_dec: np.ndarray, exact_handover: bool = True) -> bool:
    """Fix the segment that could not be planned, and every later one that cannot be either.

    The failed segment ``i`` gets :func:`_search_backoff`; then the chain
    is continued as :func:`~toas_planner.planner.schedule.chain_segments`
    would continue it (after the boundary scans of the lowered requests),
    and each later segment that cannot be planned is fixed the same way --
    so one repair iteration fixes every unplannable segment it can see,
    as one verification pass caps every violation. The searches are
    memoised, so the next schedule reuses these plans (``exact_handover``
    as for :func:`~toas_planner.planner.schedule.chain_segments`).

    Returns
    -------
    bool
        True when ``ceiling`` was lowered at least once.
    """
    i = schedule.failed_segment
    if i is None or schedule.segments is None:
        return False
    v_b = schedule.boundary_v
    v0 = float(schedule.segments[-1].v_end) if i > 0 and schedule.segments else float(v_b[i])
    if not _search_backoff(problem, i, min(v0, float(v_b[i])), float(v_b[i + 1]), v_lim,
                           plan_segment, ceiling, a_acc, a_dec):
        return False
    lengths = np.diff(problem.boundaries_s)
    m = lengths.size
    v_prev = None
    for k in range(i + 1, m):
        if v_prev is None:  # a ceiling changed: rescan as the next schedule will
            scan = scan_boundary_speeds(np.minimum(request, ceiling), lengths, a_acc, a_dec,
                                        problem.j_max)
            if scan.start_lowered or scan.end_lowered:
                break
            v_b = scan.v
            v_prev = float(v_b[k])
        v_start = min(v_prev, float(v_b[k]) * (1.0 + _CHAIN_SLACK))
        result = plan_segment(k, float(lengths[k]), v_start, float(v_b[k + 1]),
                              float(a_acc[k]), float(a_dec[k]))
        if result.ok:
            assert result.profile is not None  # an ok result has its profile
            v_prev = handover_speed(result.profile, float(v_b[k + 1]), exact_handover)
            continue
        if not _search_backoff(problem, k, min(v_start, float(v_b[k])), float(v_b[k + 1]),
                               v_lim, plan_segment, ceiling, a_acc, a_dec):
            break
        v_prev = None
    return True


#: Factors the local back-off search tries on a boundary speed, in order
#: (relative to the highest speed that can pass the segment's lowest limit).
BACKOFF_LADDER = (0.95, 0.8, 0.5)

#: Bisection steps between the last failing and the first feasible factor.
BACKOFF_BISECTIONS = 2

#: Factors tried, with the same bisection, only where no end (alone or both
#: together) passes at any factor of :data:`BACKOFF_LADDER`; those are among
#: them (TOAS's :class:`~toas_planner.planner.toas.SegmentSearch` memoises
#: its answers, so they cost nothing again). Before this stage such a
#: segment took blind :data:`BOUNDARY_BACKOFF` steps, one repair iteration
#: each: on a random path of hold-out seed 1005 a segment needed its start
#: at 0.29 of the failing schedule's speed, three blind steps and a fourth
#: search. The steps above 0.5 are fine because whether a segment can be
#: planned is not monotone in a boundary speed (the seeds are a grid): on
#: a near-cusp of seed 1003 an end passed at 0.67 and 0.4 of its speed but
#: not at 0.7 nor 0.5. The ladder itself stays short: trying all of these
#: on every unplannable segment would cost each search several times over.
BACKOFF_DEEP_LADDER = (0.95, 0.9, 0.85, 0.8, 0.75, 0.7, 0.65, 0.6, 0.55, 0.5,
                       0.4, 0.3, 0.2, 0.14, 0.1, 0.07, 0.05, 0.03)


def _search_backoff(problem: ScheduleProblem, i: int, v0: float, v1: float, v_lim: np.ndarray,
                    plan_segment: "SegmentPlanner", ceiling: np.ndarray, a_acc: np.ndarray,
                    a_dec: np.ndarray) -> bool:
    """Lower one end of segment ``i`` that could not be planned, by a local search.

    The segment is tried on its own with one of its interior ends
    lowered, the other brought within a jerk-limited speed change of it as
    the boundary scans would; a try asks only whether it can be planned
    (:func:`~toas_planner.planner.segment_queries.plannable_of`: for TOAS
    the seeds and the fallback, not the WOA,
    :class:`~toas_planner.planner.toas.SegmentSearch`), and the next
    schedule plans the segment at the speeds found. Down the factors of :data:`BACKOFF_LADDER`,
    both ends are tried at each factor (the end nearer its own speed limit
    first); the first feasible one is refined by :data:`BACKOFF_BISECTIONS`
    bisection steps and gets ``ceiling`` lowered. Where the limit dips
    inside the segment below both ends, a single-peak profile needs one end
    at or below the dip: the factors then apply to the dip's speed, and the
    end nearer the dip is tried first (less distance to cross under it).
    Where neither end alone can be lowered far enough at any factor, both
    are lowered together, each by the same factor (a short segment braking
    hard may need a lower start and a lower end). Where nothing passes at
    any factor, the factors of :data:`BACKOFF_DEEP_LADDER` are tried in the
    same order (under a dip single ends and both at each factor; without
    one, single ends down all the factors, then both), so the repair does
    not fall back to one blind :data:`BOUNDARY_BACKOFF` step per iteration.

    Measured on the path suite (random_18): a segment ending at a VLC
    minimum at 0.97 of the limit could not be planned from any start
    speed, and lowering its (higher) start by 0.8 per iteration took seven
    iterations and a boundary at 0.016 m/s where the optimum passes at
    0.07 m/s; lowering its end by 7 % plans it.

    Parameters
    ----------
    problem : ScheduleProblem
    i : int
        The segment.
    v0, v1 : float
        Its start and end speed in the schedule that failed (m/s).
    v_lim : numpy.ndarray
        (N,) the speed limit that schedule used, on ``problem.vlc.s`` (m/s).
    plan_segment : callable
        As for :func:`~toas_planner.planner.schedule.chain_segments`.
    ceiling : numpy.ndarray
        (M+1,) upper bounds of the boundary speeds (m/s), lowered in place.
    a_acc, a_dec : numpy.ndarray
        (M,) the segments' acceleration bounds (m/s^2).

    Returns
    -------
    bool
        True when ``ceiling`` was lowered (a fix was found).
    """
    m = problem.boundaries_s.size - 1
    b = problem.boundaries_s
    length = float(b[i + 1] - b[i])
    ends = [e for e in (i, i + 1) if 0 < e < m]
    if not ends:
        return False
    s = problem.vlc.s
    speed = {i: v0, i + 1: v1}
    inside = open_window(s, b[i], b[i + 1], bisectable(s))
    top = {e: speed[e] for e in ends}
    dip = inside.size and float(np.min(v_lim[inside])) < min(v0, v1)
    if dip:
        k = inside[int(np.argmin(v_lim[inside]))]
        top = {e: float(v_lim[k]) for e in ends}
        ends.sort(key=lambda e: abs(float(b[e]) - float(s[k])))
    else:
        ends.sort(key=lambda e: -speed[e] / max(float(np.interp(b[e], s, v_lim)), 1e-12))
    j_max = problem.j_max
    ask = plannable_of(plan_segment)

    def plannable(e: Optional[int], f: float) -> bool:
        if e is None:  # both ends, each at f of its top (under a dip: both the dip's)
            return ask(i, length, min(v0, f * top[i]), min(v1, f * top[i + 1]),
                       float(a_acc[i]), float(a_dec[i]))
        v = f * top[e]
        if e == i:
            hi = min(v1, max_reachable_speed(v, length, a_acc[i], j_max))
            return ask(i, length, v, hi, float(a_acc[i]), float(a_dec[i]))
        lo = min(v0, max_reachable_speed(v, length, a_dec[i], j_max))
        return ask(i, length, lo, v, float(a_acc[i]), float(a_dec[i]))

    def ladder(options: list[Optional[int]],
               factors: tuple[float, ...] = BACKOFF_LADDER) -> bool:
        fail = 1.0
        for f in factors:
            found = next((e for e in options if plannable(e, f)), -1)
            if found == -1:
                fail = f
                continue
            for _ in range(BACKOFF_BISECTIONS):
                mid = 0.5 * (fail + f)
                if plannable(found, mid):
                    f = mid
                else:
                    fail = mid
            for e in ends if found is None else [found]:
                ceiling[e] = min(ceiling[e], f * top[e])
            return True
        return False

    # Under a dip, last both ends at once (when lowering either alone does not do).
    single: list[Optional[int]] = list(ends)
    both: list[Optional[int]] = [None] if len(ends) == 2 else []
    if ladder(single + both if dip else single):
        return True
    # Without a dip, both ends lowered together (each by the factor) only where
    # no single end does at any factor, so a segment one end can fix keeps its
    # other end's speed.
    if both and not dip and ladder(both):
        return True
    # Nothing passes down to the ladder's last factor: go deeper in this
    # iteration rather than by blind steps, one iteration each; in the
    # same order (without a dip, both ends only where no single end does).
    deep = [single + both] if dip else [single, both]
    return any(ladder(options, BACKOFF_DEEP_LADDER) for options in deep if options)
