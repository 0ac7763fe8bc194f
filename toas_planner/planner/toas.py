"""TOAS: WOA-based asymmetric S-curves per segment under the VLC (Algorithm 2).

Per segment the WOA scheduler (:func:`toas_planner.scurve.plan_asymmetric`)
gets the segment length, the chained start speed, the scanned end speed,
the end-effector acceleration/jerk limits (lowered per segment by the repair
loop where the joints need it) and an in-segment speed limit ``v_lim(x)``:
the VLC in ``toas_paper``, the VLC's velocity part in ``toas``
(:func:`velocity_part`), under the repairs' caps. The segment's own speed
cap is the largest value of that limit in it, so TOAS may exceed the
end-effector ``v_max`` wherever the joints allow -- unless the request keeps
``v_max`` as a hard cap, in which case the caller has capped the VLC and
:func:`velocity_part` caps its part too.

With a :class:`~toas_planner.planner.joint_constraint.JointRateConstraint`
the search also enforces the joint limits themselves on (s, sd, sdd) -- the
``q' sdd`` term included, which no speed limit can hold -- so segment
profiles are feasible by construction and the repair loop is a rare fix-up.

The search (the best of bisected seed families, polished; the WOA over
seven durations where no seed is feasible, and in ``toas_paper`` after a
seed too) checks its constraints on samples; against a limit that rises and
falls steeply inside a segment it sometimes finds no candidate. In TOAS such
a segment is then given a profile with one sloped block where one passes
(:func:`~toas_planner.scurve.sloped.sloped_one_block`); a segment without one
(every ``toas_paper`` segment without a candidate) is planned by
the deterministic fallback of
:func:`toas_planner.planner.bla.bla_segment_planner` (a symmetric S-curve
whose cruise speed is bisected under the same limits, here not capped at
the end-effector ``v_max``); optionally every segment is, keeping the faster
profile. :class:`SegmentChoice` counts how often each won.
"""

import dataclasses
import math
import time
from typing import Any, Callable, Optional, Sequence, TypeVar, cast

import numpy as np

from toas_planner.planner.bla import bla_segment_planner
from toas_planner.planner.boundary_scan import (
    envelope_cap, max_reachable_speed, speed_change_distance)
from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.planner.cruise_split import split_cruise
from toas_planner.planner.segment_merge import merge_segments, mergeable
from toas_planner.planner.repair import sampled_schedule
from toas_planner.planner.segment_queries import (Plannable, PlannedBelow, planned_below_of,
                                                  plannable_of, shorter)
from toas_planner.planner.schedule import Schedule, SegmentPlan
from toas_planner.planner.scheduler import (
    BOUNDARY_SCALE, MethodOutcome, SchedulingProblem, SegmentPlanner, SegmentPlannerFactory,
    SegmentResult, SegmentScheduler, SpeedLimitFn)
from toas_planner.planner.segmentation import bisectable, closed_window, open_window, subdivide
from toas_planner.planner.velocity_limit import VelocityLimitCurve
from toas_planner import tolerances
from toas_planner.arrays import readonly, readonly_view
from toas_planner.scurve import SegmentLimits, plan_asymmetric
from toas_planner.scurve.asymmetric import probe_seeds
from toas_planner.scurve.sloped import slope_plateaus, sloped_one_block
from toas_planner.scurve.profile_type import ProfileType, classify
from toas_planner.scurve.result import SCurveResult, SCurveStatus
from toas_planner.scurve.options import AsymmetricOptions, load_options
from toas_planner.scurve.tables import HAVE_NUMBA, InterpolatedSpeedLimit

#: Samples of the speed limit per segment that set its speed cap and its dip
#: test (``v_here``), and key the reuse of a segment's result where the limit
#: is not an :class:`InterpolatedSpeedLimit` (whose key is exact, see
#: :func:`_limit_key`).
_MEMO_SAMPLES = 1025

#: Relative excess of a chained start speed over the brakeable one that is
#: taken as rounding (the chain's own slack, see
#: :mod:`toas_planner.planner.schedule`).
_START_SLACK = 1e-9

#: Bisection steps of TOAS's fallback cruise speed (the BLA baseline's and
#: ``toas_paper``'s: 30). 15 steps leave it within 2**-15 of ``[max(v_start, v_end), v_cap]``
#: below the highest that passes (~3e-5 of the segment's speed cap).
#: Measured on the path suite (62 plannable paths, seed 20261214; 689
#: fallback plans, 232 of them feasible): no TOAS duration changed with 15
#: or with 10 steps.
FALLBACK_BISECTIONS = 15

#: Sample-plan refinements of the "is this plannable?" probes of the local
#: back-off search (:class:`SegmentSearch`; the searches' own:
#: ``config/woa.yaml`` ``refinements``, 3). With none, a probe whose seeds
#: pass the search's sample plan but fail its dense check answers "no" at
#: once instead of refining the sample plan and searching the seeds again
#: (such a probe cost ~13 ms CPU, four times one that finds a seed). Measured
#: on the path suite (62 plannable paths, seed 20261214; ~620 probes): no
#: TOAS duration changed with 0 or with 1 refinement.
PROBE_REFINEMENTS = 0


class SegmentChoice:
    """Counts of which planner produced each TOAS segment (mutable tally).

    A bounded search that stopped (``SegmentSearch.plan_below``) produced
    no segment and is not counted.
    """

    def __init__(self) -> None:
        self.woa = 0
        self.fallback = 0
        self.woa_failed = 0
        #: Segments that got a sloped one-block profile: where the search found
        #: none (also counted in ``woa_failed``), or faster than its profile
        #: (also counted in ``woa``).
        self.sloped = 0

    def as_dict(self) -> dict[str, int]:
        """Return the tally as a dict."""
        return {"woa": self.woa, "fallback": self.fallback, "woa_failed": self.woa_failed,
                "sloped": self.sloped}


class SegmentSearch:
    """A TOAS ``plan_segment`` that can also answer "is this plannable?" more cheaply.

    Calling it plans the segment (a
    :data:`~toas_planner.planner.scheduler.SegmentPlanner`); :attr:`plannable`
    answers whether it could be planned at those speeds, from the memo when
    it was, else from the search's seeds, TOAS's sloped one-block profile
    and the fallback only
    (:func:`~toas_planner.scurve.asymmetric.probe_seeds`, with
    :data:`PROBE_REFINEMENTS` sample-plan refinements), without the WOA.
    The local back-off search (:func:`toas_planner.planner.repair._search_backoff`)
    asks only that question of each speed it tries. :attr:`plan_below`
    plans it only where the result is shorter than a bound: where the
    search shows that none of its candidates left is, it stops
    (``plan_asymmetric``'s ``below``).

    Parameters
    ----------
    plan : callable
        The ``plan_segment``.
    plannable : callable
        ``plannable(i, L, v_start, v_end, a_acc, a_dec) -> bool``.
    plan_below : callable
        ``plan_below(i, L, v_start, v_end, a_acc, a_dec, below) ->
        SegmentResult | None``: the plan where it succeeds in less than
        ``below`` (s), else None.
    """

    def __init__(self, plan: SegmentPlanner, plannable: Plannable,
                 plan_below: PlannedBelow) -> None:
        self._plan = plan
        self.plannable = plannable
        self.plan_below = plan_below

    def __call__(self, i: int, length: float, v_start: float, v_end: float, a_acc: float,
                 a_dec: float) -> SegmentResult:
        """Plan segment ``i`` (see :data:`~toas_planner.planner.scheduler.SegmentPlanner`)."""
        return self._plan(i, length, v_start, v_end, a_acc, a_dec)


def woa_segment_planner(j_max: float, options: Optional[AsymmetricOptions] = None,
                        seed: int = 0, tally: Optional[SegmentChoice] = None,
                        fallback: bool = True,
                        constraint: Optional[JointRateConstraint] = None,
                        fallback_always: bool = False,
                        fallback_bisections: int = 30,
                        retry_low_peaks: bool = False,
                        one_block: bool = False
                        ) -> Callable[[SpeedLimitFn, np.ndarray], SegmentPlanner]:
    """Return the ``plan_factory`` of TOAS for :func:`schedule_and_repair`.

    Parameters
    ----------
    j_max : float
        Path jerk limit (m/s^3).
    options : AsymmetricOptions, optional
        WOA parameters; default ``config/woa.yaml``.
    seed : int, optional
        Segment ``i`` uses ``numpy.random.default_rng([seed, i])``, so a plan
        is reproducible and a segment's search does not depend on how many
        repairs came before.
    tally : SegmentChoice, optional
        Receives which planner won each segment.
    fallback : bool, optional
        Plan the deterministic fallback where the search finds no profile.
    constraint : JointRateConstraint, optional
        The joint limits as a constraint on (s, sd, sdd); when given, every
        segment profile is searched under it (feasible by construction),
        and the fallback is checked against it too.
    fallback_always : bool, optional
        Plan the fallback for every segment and keep the faster profile.
        Measured (seed 0): it won 7 of 28 butterfly segment plans but
        shortened the trajectory by 0.5 % (61.42 -> 61.09 s) for 40 % more
        planning time, and never won on the diamond; so off by default.
    fallback_bisections : int, optional
        Bisection steps of the fallback's cruise speed (the BLA baseline's
        30 by default; TOAS: :data:`FALLBACK_BISECTIONS`).
    retry_low_peaks : bool, optional
        Search a segment again with lower block bounds where its profile
        peaks far below what its limit and length allow
        (:func:`_low_peak_retried`; TOAS, not ``toas_paper``).
    one_block : bool, optional
        Where a segment's search (or its back-off probe) finds no profile,
        take one with a sloped block where one passes
        (:func:`~toas_planner.scurve.sloped.sloped_one_block`), instead of
        the fallback, which then runs only where that finds none too; and
        where the search's profile peaks at most
        :data:`ONE_BLOCK_PEAK_RATIO` times the higher boundary speed, keep
        the faster of the two (TOAS, not ``toas_paper``).

    Returns
    -------
    callable
        ``factory(v_lim_fn, boundaries_s) -> plan_segment(i, L, v_start, v_end,
        a_acc, a_dec)``.
    """
    # Checked here: each search forms its generator from [seed, i] only where
    # the WOA runs, so a bad seed would otherwise pass on most requests.
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    tally = SegmentChoice() if tally is None else tally
    options, probe_options = _planner_options(load_options() if options is None else options)
    # Repairs reschedule every segment but change the inputs of only a few;
    # a segment's search is a pure function of its inputs (its rng is seeded
    # by [seed, i]), so an unchanged segment reuses its earlier result.
    memo: dict[tuple[Any, ...], SegmentResult] = {}
    # Per key, the highest bound a bounded search (plan_below) stopped under.
    above: dict[tuple[Any, ...], float] = {}
    # The answers of SegmentSearch.plannable (the same keys) where no plan was memoised.
    probed: dict[tuple[Any, ...], bool] = {}
    # Keys whose probe found no seed at all (plan_asymmetric's `seedless`), and
    # the fallback's results (asked by a probe and again by the plan after it).
    seedless: set[tuple[Any, ...]] = set()
    fallbacks: dict[tuple[Any, ...], SegmentResult] = {}
    # sloped_one_block's results by (key, below) (asked by a probe and again by the plan).
    one_blocks: dict[tuple[tuple[Any, ...], float], Optional[SCurveResult]] = {}
    # The limit's samples (v_here below) by (start, length, _limit_key) where
    # the limit is an InterpolatedSpeedLimit: equal keys give the same
    # samples bit for bit (see _limit_key), and the repairs' and schedules'
    # factories ask the same segments under limits that differ elsewhere.
    shared_v_heres: dict[tuple[float, float, Any], np.ndarray] = {}

    def factory(v_lim_fn: SpeedLimitFn, boundaries_s: np.ndarray) -> SegmentPlanner:
        tabulated = isinstance(v_lim_fn, InterpolatedSpeedLimit)
        # The limit's samples per (segment, length), as the keys below: the
        # probes and raises search one segment at many speeds.
        v_heres: dict[tuple[int, float], np.ndarray] = {}

        def v_here_of(i: int, length: float) -> np.ndarray:
            where = (int(i), float(length))
            v_here = v_heres.get(where)
            if v_here is None:
                shared = None
                if tabulated:
                    s0, limit = limit_of(where)
                    shared = (s0, where[1], limit)
                    v_here = shared_v_heres.get(shared)
                if v_here is None:
                    x = np.linspace(0.0, length, _MEMO_SAMPLES)
                    v_here = np.array(v_lim_fn(boundaries_s[i] + x), dtype=float)
                    v_here.setflags(write=False)
                    if shared is not None:
                        shared_v_heres[shared] = v_here
                v_heres[where] = v_here
            return v_here

        # The limit's part of the keys per (segment, length): this factory's
        # limit and boundaries are fixed, so it is the same for every speed
        # and acceleration asked of that segment (built once instead of per
        # call: the chains, probes and raises ask each segment many times).
        limit_keys: dict[tuple[int, float], tuple[float, Any]] = {}

        def limit_of(where: tuple[int, float]) -> tuple[float, Any]:
            hit = limit_keys.get(where)
            if hit is None:
                s0 = float(boundaries_s[where[0]])
                # (tabulated: v_lim_fn is an InterpolatedSpeedLimit.)
                hit = limit_keys[where] = (s0, _limit_key(cast(InterpolatedSpeedLimit, v_lim_fn),
                                                          s0, where[1])
                                           if tabulated
                                           else v_here_of(*where).tobytes())
            return hit

        def key_of(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                   a_dec: float) -> tuple[Any, ...]:
            where = (int(i), float(length))
            s0, limit = limit_of(where)
            return (where[0], s0, where[1], float(v_start), float(v_end), float(a_acc),
                    float(a_dec), limit)

        def plan_segment(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                         a_dec: float) -> SegmentResult:
            key = key_of(i, length, v_start, v_end, a_acc, a_dec)
            if key not in memo:
                memo[key] = _plan(key, i, boundaries_s[i], length, v_start, v_end, a_acc,
                                  a_dec, v_here_of(i, length))
            return memo[key]

        def plan_below(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                       a_dec: float, below: float) -> Optional[SegmentResult]:
            if not below > 0.0:  # (no duration is under it; NaN: none either)
                return None
            key = key_of(i, length, v_start, v_end, a_acc, a_dec)
            result = memo.get(key)
            if result is None:
                # A search bounded lower stops where one bounded higher did
                # (the same steps up to there, the same test, a lower bound).
                if below <= above.get(key, -math.inf):
                    return None
                result = _plan(key, i, boundaries_s[i], length, v_start, v_end, a_acc, a_dec,
                               v_here_of(i, length), below)
                if result.status is SCurveStatus.ABOVE_BOUND:
                    # (Not the unbounded search's result: not memoised as one.)
                    above[key] = max(below, above.get(key, -math.inf))
                    return None
                # Any other result is the unbounded search's (see plan_asymmetric).
                memo[key] = result
            return result if shorter(result, below) else None

        def plannable(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                      a_dec: float) -> bool:
            key = key_of(i, length, v_start, v_end, a_acc, a_dec)
            if key in memo:
                return memo[key].ok
            if key not in probed:
                probed[key] = _plannable(key, i, boundaries_s[i], length, v_start, v_end,
                                         a_acc, a_dec, v_here_of(i, length))
            return probed[key]

        # The limits of a segment's searches by (start, cap, a_acc, a_dec): this
        # factory's limit, constraint and jerk are fixed, so they are a function
        # of those (validated once, when first built; the probes and raises ask
        # one segment at many speeds, most of them under the same cap). The
        # parts are immutable, so sharing them changes nothing.
        segment_limits: dict[tuple[float, float, float, float], SegmentLimits] = {}
        # max and min of v_here per v_here object (fixed per segment and length).
        v_here_range: dict[int, tuple[np.ndarray, float, float]] = {}

        def _limits(s0: float, length: float, v_start: float, v_end: float, a_acc: float,
                    a_dec: float, v_here: np.ndarray
                    ) -> tuple[float, Optional[SCurveResult], SegmentLimits]:
            """Return the start speed, the certain failure of a dip (or None), the limits."""
            # The chain may hand over a start speed up to 1e-9 (relative) above
            # the boundary speed the scan made brakeable within this segment;
            # where the scan's bound is tight (short segments, a small jerk)
            # that hair made the segment unplannable.
            v_brake = max_reachable_speed(v_end, length, a_dec, j_max)
            if v_brake < v_start <= v_brake * (1.0 + _START_SLACK):
                v_start = v_brake
            span = v_here_range.get(id(v_here))
            if span is None or span[0] is not v_here:
                span = v_here_range[id(v_here)] = (v_here, float(np.max(v_here)),
                                                   float(np.min(v_here)))
            v_cap = max(span[1], v_start, v_end)

            dip = _dip_below_both_ends(length, v_start, v_end, v_cap, a_acc, a_dec, j_max,
                                       v_here, options.type_rule, span[2])
            failed = None if dip is None else SCurveResult(
                SCurveStatus.VELOCITY_LIMIT_INFEASIBLE, None, dip[0], (
                    f"v_lim dips to {dip[1]:.6g} m/s inside the segment, below both "
                    f"boundary speeds ({v_start:.6g}, {v_end:.6g} m/s)"))
            where = (float(s0), v_cap, float(a_acc), float(a_dec))
            limits = segment_limits.get(where)
            if limits is None:
                v_lim: SpeedLimitFn
                if isinstance(v_lim_fn, InterpolatedSpeedLimit):
                    # The same numbers, in a form the sampled check can compile.
                    v_lim = v_lim_fn.shifted(s0)
                else:
                    def v_lim(dist: np.ndarray) -> np.ndarray:
                        return v_lim_fn(s0 + np.asarray(dist, dtype=float))
                seg_constraint = None if constraint is None else constraint.shifted(s0)
                limits = segment_limits[where] = SegmentLimits(v_cap, a_acc, a_dec, j_max,
                                                               v_lim, seg_constraint)
            return v_start, failed, limits

        # The fallback's planner per speed cap under this factory's limit (the
        # back-off probes ask one segment, so one cap, at many speeds; forming
        # the planner checks its arguments and forms its compiled plan's).
        fallback_planners: dict[float, SegmentPlanner] = {}

        def _fallback(key: tuple[Any, ...], i: int, length: float, v_start: float,
                      v_end: float, a_acc: float, a_dec: float, v_cap: float) -> SegmentResult:
            # Deterministic and a function of the key, as the search (a probe
            # that found no seed asks for it, and the plan of those speeds again).
            if key not in fallbacks:
                planner = fallback_planners.get(v_cap)
                if planner is None:
                    planner = fallback_planners[v_cap] = bla_segment_planner(
                        v_cap, j_max, bisection_steps=fallback_bisections,
                        constraint=constraint)(v_lim_fn, boundaries_s)
                fallbacks[key] = planner(i, length, v_start, v_end, a_acc, a_dec)
            return fallbacks[key]

        def _one_block(key: tuple[Any, ...], length: float, v_start: float, v_end: float,
                       limits: SegmentLimits, below: float = np.inf
                       ) -> Optional[SCurveResult]:
            # A function of the key, as the search: a probe that found no
            # profile asks for it, and the plan of those speeds again.
            where = (key, below)
            if where not in one_blocks:
                found = sloped_one_block(length, v_start, v_end, limits, options, below)
                # (Not classified: nothing downstream reads a result's type.)
                one_blocks[where] = None if found is None else SCurveResult(
                    SCurveStatus.SUCCESS, found, None)
            return one_blocks[where]

        def _plannable(key: tuple[Any, ...], i: int, s0: float, length: float,
                       v_start: float, v_end: float, a_acc: float, a_dec: float,
                       v_here: np.ndarray) -> bool:
            v_start, failed, limits = _limits(s0, length, v_start, v_end, a_acc, a_dec, v_here)
            if failed is not None:
                return False
            probe = probe_seeds(length, v_start, v_end, limits, probe_options)
            if probe.plannable:
                return True
            if probe.seedless:
                seedless.add(key)
            if one_block and _one_block(key, length, v_start, v_end, limits) is not None:
                return True
            return fallback and _fallback(key, i, length, v_start, v_end, a_acc, a_dec,
                                          limits.v_max).ok

        def _plan(key: tuple[Any, ...], i: int, s0: float, length: float, v_start: float,
                  v_end: float, a_acc: float, a_dec: float,
                  v_here: np.ndarray, below: float = math.inf) -> SegmentResult:
            v_start, failed, limits = _limits(s0, length, v_start, v_end, a_acc, a_dec, v_here)
            if failed is not None:
                tally.woa_failed += 1
                return failed
            if retry_low_peaks and min(v_start, v_end) <= 0.0:
                # (A segment at rest may be searched again with a block's bound
                # lowered, depending on the search's profile: it is searched
                # unbounded, once.)
                below = math.inf
            # Where this request's probe found no seed, the search's first seed
            # search would find none either: skipped (the same profile).
            # The generator default_rng([seed, i]), formed only where the WOA runs.
            woa = plan_asymmetric(length, v_start, v_end, limits, options,
                                  seedless=key in seedless, rng_seed=[int(seed), int(i)],
                                  below=below)
            if woa.status is SCurveStatus.ABOVE_BOUND:
                # plan_below's: the search stopped where it would have searched
                # again, its candidates left all too long (the search it did not
                # start is plan_asymmetric's one inexactness). After a search,
                # _plan takes the sloped one-block rescue where it failed, the
                # fallback where that finds none too, and a faster one-block
                # profile where its profile barely peaks -- which, where shorter
                # than `below`, is the rescue's profile (a one-block search
                # under any bound returns its unbounded profile or none). Where
                # the rescue or that fallback is shorter, the search runs
                # unbounded: the result is then the unbounded one.
                rescue = _one_block(key, length, v_start, v_end, limits) if one_block else None
                if not (shorter(rescue, below)
                        or (fallback and (rescue is None or fallback_always)
                            and shorter(_fallback(key, i, length, v_start, v_end, a_acc,
                                                  a_dec, limits.v_max), below))):
                    return woa
                woa = plan_asymmetric(length, v_start, v_end, limits, options,
                                      seedless=key in seedless, rng_seed=[int(seed), int(i)])
            if retry_low_peaks:
                woa = _low_peak_retried(woa, length, v_start, v_end, limits, options,
                                        (int(seed), int(i)), v_here)
            rescued = faster = False
            if one_block and not woa.ok:
                # Where no flat level passes, a sloped one may: it is taken
                # instead of the fallback (compared with it only where every
                # segment's fallback is, fallback_always).
                sloped = _one_block(key, length, v_start, v_end, limits)
                if sloped is not None:
                    woa, rescued = sloped, True
            elif (one_block and woa.profile is not None
                  and woa.profile.v_peak <= ONE_BLOCK_PEAK_RATIO * max(v_start, v_end)):
                # A profile that barely peaks above its higher end: its flat
                # blocks may be slower than one sloped block (the sloping
                # after the schedule keeps its peak).
                # (Faster by the refinements' least gain: not by rounding alone.)
                below = tolerances.refined_below(woa.profile.duration)
                sloped = _one_block(key, length, v_start, v_end, limits, below)
                # (A result of _one_block has its profile.)
                if (sloped is not None and sloped.profile is not None
                        and sloped.profile.duration < below):
                    woa, faster = sloped, True
            if not fallback or (woa.ok and not fallback_always):
                _count(woa, rescued, faster)
                return woa
            other = _fallback(key, i, length, v_start, v_end, a_acc, a_dec, limits.v_max)
            # (An ok result has its profile: the None tests only narrow the types.)
            if other.ok and other.profile is not None and (
                    not woa.ok or woa.profile is None
                    or other.profile.duration < woa.profile.duration):
                tally.woa_failed += int(rescued or not woa.ok)
                tally.fallback += 1
                return other
            _count(woa, rescued, faster)
            return woa

        def _count(result: SCurveResult, rescued: bool, faster: bool) -> None:
            """Tally a result of the search, or its sloped one-block profile.

            ``rescued``: where the search found none; ``faster``: faster than its profile.
            """
            if rescued:
                tally.woa_failed += 1
                tally.sloped += 1
            elif result.ok:
                tally.woa += 1
                tally.sloped += int(faster)
            else:
                tally.woa_failed += 1

        return SegmentSearch(plan_segment, plannable, plan_below)
    return factory


_Formed = TypeVar("_Formed")

#: Entries a :func:`_once_per_options` memo holds before it is emptied.
_OPTIONS_MEMO_SIZE = 16


def _once_per_options(memo: dict[tuple[Any, ...], tuple[AsymmetricOptions, _Formed]],
                      options: AsymmetricOptions, key: tuple[Any, ...],
                      form: Callable[[], _Formed]) -> _Formed:
    """Return ``form()`` for ``options`` and ``key``, formed once per options object.

    ``memo`` maps ``(id(options), *key)`` to ``(options, formed)``: the
    entry holds ``options``, so its id stays its own, and a hit must be
    that very object. Emptied when it holds :data:`_OPTIONS_MEMO_SIZE`
    entries (a process sees a few options objects: the configured ones
    and its callers').
    """
    where = (id(options), *key)
    hit = memo.get(where)
    if hit is not None and hit[0] is options:
        return hit[1]
    formed = form()
    if len(memo) >= _OPTIONS_MEMO_SIZE:
        memo.clear()
    memo[where] = (options, formed)
    return formed


#: :func:`_planner_options` per options object (see :func:`_once_per_options`).
_PLANNER_OPTIONS: dict[tuple[Any, ...],
                       tuple[AsymmetricOptions, tuple[AsymmetricOptions, AsymmetricOptions]]] = {}


def _planner_options(options: AsymmetricOptions
                     ) -> tuple[AsymmetricOptions, AsymmetricOptions]:
    """Return the searches' and the probes' options of :func:`woa_segment_planner`.

    The planner never reads SCurveResult.seed_duration: its dense check of
    the best seed is skipped (the trajectory does not depend on it); the
    probes refine their sample plan :data:`PROBE_REFINEMENTS` times. Formed
    once per options object (each ``dataclasses.replace`` validates every
    field again, and a plan forms two planners; the same objects also keep
    the searches' own per-options constants; see :func:`_once_per_options`).
    """
    def form() -> tuple[AsymmetricOptions, AsymmetricOptions]:
        search = dataclasses.replace(options, report_seed_duration=False)
        return search, dataclasses.replace(
            search, refinements=min(PROBE_REFINEMENTS, search.refinements))
    return _once_per_options(_PLANNER_OPTIONS, options, (PROBE_REFINEMENTS,), form)


#: :func:`_scheduler_options` per options object and changes (see :func:`_once_per_options`).
_SCHEDULER_OPTIONS: dict[tuple[Any, ...], tuple[AsymmetricOptions, AsymmetricOptions]] = {}


def _scheduler_options(options: AsymmetricOptions, woa_after_seeds: bool,
                       constraint_margin: Optional[float],
                       samples_per_phase: Optional[tuple[int, ...]] = None
                       ) -> AsymmetricOptions:
    """Return ``options`` with a scheduler's changes (see ``ToasPaperScheduler.search_options``).

    ``woa_after_seeds``: ``seeded_iterations`` set to ``iterations``;
    ``constraint_margin`` and ``samples_per_phase`` (None: the options' own)
    in place of the options'. ``options`` itself where none changes it;
    else formed once per options object (later searches key their own
    constants on the object, see :func:`_planner_options`).
    """
    samples = None if samples_per_phase is None else tuple(samples_per_phase)
    changes: dict[str, Any] = {}
    if woa_after_seeds and options.seeded_iterations != options.iterations:
        changes["seeded_iterations"] = options.iterations
    if constraint_margin is not None and constraint_margin != options.constraint_margin:
        changes["constraint_margin"] = constraint_margin
    if samples is not None and samples != options.samples_per_phase:
        changes["samples_per_phase"] = samples
    if not changes:
        return options
    return _once_per_options(_SCHEDULER_OPTIONS, options,
                             (woa_after_seeds, constraint_margin, samples),
                             lambda: dataclasses.replace(options, **changes))


#: A segment search whose profile peaks below this fraction of the highest
#: speed the segment allows (:func:`_low_peak_retried`) is searched again.
RETRY_PEAK_FRACTION = 0.85

#: The factors that search applies to one block's acceleration bound at a
#: time (deceleration block first), each a search of its own.
RETRY_BOUND_FACTORS = (0.9, 0.8, 0.6)


def _low_peak_retried(result: SCurveResult, length: float, v_start: float, v_end: float,
                      limits: SegmentLimits, options: AsymmetricOptions,
                      seed: tuple[int, int], v_here: np.ndarray) -> SCurveResult:
    """Return the fastest of ``result`` and searches with one block's bound lowered.

    Only where the segment starts or ends at rest and ``result``'s profile
    peaks below :data:`RETRY_PEAK_FRACTION` of the highest speed the
    segment allows: its lowest limit (the least of ``v_here``, the samples the
    memo keys on), ``limits.v_max`` and what the jerk-limited blocks can
    reach from either end within its length (m). Near a stop the joint
    acceleration is ``q' s̈`` alone, and where the joints allow less path
    acceleration there than the block's bound, every seed that reaches the
    bound fails: the seed families scale a block's jerk and plateau
    together from the block's full bound, so the search keeps a profile
    with a low peak (a hold-out path, ``generate_suite(seed=11)``
    polyline_00: a 6.2 cm piece rest to rest under a 0.27 m/s limit peaked
    at 0.084 m/s and took 0.922 s, BLA 0.920 s, the optimum 0.62 s; with the
    deceleration bound at 0.9 of its own the same search peaks at 0.19 m/s).
    Every try is a whole search under the lowered bound, which is within
    the segment's own, so its profile is feasible for the segment; each has
    its own seeded generator (``seed`` + the try's number), so the result is
    deterministic. (Each end's reachable speed is taken over the whole
    length, so a segment from rest to rest, which must also brake within
    it, cannot peak above about 0.63-0.74 of ``top``: such segments are
    searched again unless their limit is lower than that; measured on the
    path suite, 35 of 3103 searches.)

    Parameters
    ----------
    result : SCurveResult
        The segment's search under ``limits``.
    length : float
        Segment length (m).
    v_start, v_end : float
        Boundary speeds (m/s).
    limits : SegmentLimits
        The segment's limits (the lowered ones are derived from them).
    options : AsymmetricOptions
        The search's options.
    seed : tuple of int
        ``(plan seed, segment index)``; try ``k`` uses ``default_rng([*seed, k])``.
    v_here : numpy.ndarray
        (K,) the segment's speed limit at the samples the memo keys on (m/s);
        its least value is taken only for a segment at rest.

    Returns
    -------
    SCurveResult
        ``result`` itself, or the fastest try when one is faster.
    """
    if not result.ok or result.profile is None or min(v_start, v_end) > 0.0:
        return result
    top = min(float(np.min(v_here)), limits.v_max,
              max_reachable_speed(v_start, length, limits.a_acc_max, limits.j_max),
              max_reachable_speed(v_end, length, limits.a_dec_max, limits.j_max))
    if not result.profile.v_peak < RETRY_PEAK_FRACTION * top:
        return result
    best = result
    tries = ((factor, bound) for factor in RETRY_BOUND_FACTORS
             for bound in ("a_dec_max", "a_acc_max"))
    for k, (factor, bound) in enumerate(tries, start=1):
        lowered = dataclasses.replace(limits, **{bound: factor * getattr(limits, bound)})
        other = plan_asymmetric(length, v_start, v_end, lowered, options,
                                rng_seed=[*seed, k])
        if (other.ok and other.profile is not None and best.profile is not None
                and other.profile.duration < best.profile.duration):
            best = other
    return best


def _limit_key(limit: InterpolatedSpeedLimit, s0: float, length: float) -> tuple[Any, ...]:
    """Return what fixes ``limit`` on the segment ``[s0, s0 + length]`` exactly.

    The limit is linear between its nodes, so on the segment it is fixed by
    the nodes inside and the two that bracket it strictly (the last before
    the start, the first after the end; the first or last node where the
    segment reaches beyond them, as ``numpy.interp`` holds the end values).
    The bracketing nodes rather than the end values: ``numpy.interp`` and the
    compiled interpolation compute a value from the two nodes of its
    interval, so equal keys give every evaluation on the segment (``v_here``,
    the sampled checks) bit for bit. Strictly: TOAS's segments start and end
    on the limit's nodes, and a profile reaches its segment's end only up to
    rounding (up to ~6e-17 m beyond it), which is in the interval after that
    node. The 1025 samples that keyed a segment before could agree for two
    limits that differ between them (a cap between two samples on a segment
    over ~1 m).

    Returns
    -------
    tuple
        ``(offset, s nodes (bytes), v nodes (bytes))``.
    """
    s, v = limit.s, limit.v
    a = limit.offset + s0
    b = limit.offset + (s0 + length)
    # The array's own searchsorted: numpy.searchsorted's, without its two
    # Python layers (a repair round keys every segment again).
    lo = max(int(s.searchsorted(a, "left")) - 1, 0)
    hi = min(int(s.searchsorted(b, "right")), s.size - 1)
    return limit.offset, s[lo:hi + 1].tobytes(), v[lo:hi + 1].tobytes()


def _dip_below_both_ends(length: float, v_start: float, v_end: float, v_cap: float,
                         a_acc: float, a_dec: float, j_max: float, v_here: np.ndarray,
                         type_rule: str, dip: Optional[float] = None
                         ) -> Optional[tuple[ProfileType, float]]:
    """Return ``(type, dip)`` when the segment is infeasible for certain, else None.

    Every profile the segment searches can return is unimodal in speed (an
    acceleration block, a cruise, a deceleration block; J1, J5 >= 0), so
    along the segment ``v >= min(v_start, v_end)`` -- except Type 2.2, whose
    end speed is only an upper bound. If the sampled v_lim lies below both
    boundary speeds somewhere, no candidate can pass: the searches (WOA
    seeds, WOA, fallback) would fail after their full cost, which on
    generated paths was most of the planning time (random_10 of the path
    suite: 15 of 19 failed searches, ~0.35 s CPU each). Failing at once
    gives the same schedule. ``dip``: ``float(numpy.min(v_here))`` where
    the caller has it.
    """
    dip = float(np.min(v_here)) if dip is None else dip
    if min(v_start, v_end) <= dip * (1.0 + tolerances.PROFILE_LIMIT_RELATIVE):
        return None
    kind = classify(length, v_start, v_end, v_cap, a_acc, j_max, a_dec_max=a_dec,
                    rule=type_rule)
    return None if kind is ProfileType.TYPE_2_2 else (kind, dip)


#: TOAS asks for this fraction of the VLC at segment boundaries (BLA and
#: ``toas_paper`` for :data:`~toas_planner.planner.scheduler.BOUNDARY_SCALE`,
#: 0.97). TOAS searches the joint constraint directly, backs off a segment it
#: cannot plan by a local search and raises the boundaries left low, so it
#: can ask for more of the limit than BLA. Measured on the 31-path subset of
#: the path suite (``plan()`` per path, the scales alternated in one
#: process): toas/optimal median 1.0477 (0.97), 1.0464 (0.975), 1.0441
#: (0.98), 1.0416 (0.985), 1.0410 (0.99); worst 1.1197, 1.1083, 1.1053,
#: 1.1342, 1.1443; planning CPU sum +2 %, +12 %, +24 %, +40 % over 0.97
#: (more segments need a back-off). 0.98 is the largest with the worst
#: path no worse and the CPU within +15 %.
TOAS_BOUNDARY_SCALE = 0.98

#: TOAS's coarse sample plan: the points per phase (T1..T7) at which its
#: segment searches check a candidate first (``config/woa.yaml``'s
#: ``samples_per_phase``, (16, 8, 16, 32, 16, 8, 16), stays toas_paper's). A
#: candidate that passes them still passes the dense check before it is
#: returned, and where that fails the violating times join the sample plan
#: and the search runs again (the options' ``refinements``), so a sparser
#: plan costs refinements where it misses a violation and saves checks
#: everywhere else. Measured on the path suite (``plan()`` per path): seed
#: 20261214 5 plans faster and 4 slower (all within 1.1 %: random_18
#: 5.665 -> 5.605 s, helix_01 74.850 -> 75.005 s), seed 7 4 and 5 (random_18
#: 10.995 -> 11.100 s); planning CPU alternated per path in one process (A B
#: B A twice, medians of 4): median ratio 0.954, suite sum -4 %; in single A B
#: B A runs 0.946 and 0.953, (8, 4, 8, 16, 8, 4, 8) 0.955, (12, 6, 12, 24, 12,
#: 6, 12) 0.970, (4, 2, 4, 8, 4, 2, 4) 0.950, and twice the configured plan,
#: (32, 16, 32, 64, 32, 16, 32), 1.096 (on 8 paths).
TOAS_SAMPLES_PER_PHASE = (6, 3, 6, 12, 6, 3, 6)

#: Rounds of cruise splits (:meth:`ToasScheduler.sloped`): the parts of one
#: round may be split again in the next. Measured on the path suite (seed
#: 20261214): two rounds p90 of toas/optimal 1.0720 -> 1.0701 for +4 % CPU.
SPLIT_ROUNDS = 2

#: Verifications of a refined chain (:meth:`ToasScheduler.sloped`), each after
#: the group of the last violation went back one step (see :func:`_step_back`).
REFINE_TRIES = 4

#: TOAS splits a segment where its speed limit has changed by this ratio
#: (measured on four suite paths, seeded: 0.025, 0.05 and 0.1 gave durations
#: within 2 % of each other; 0.1 makes the fewest segments).
SUBDIVIDE_RATIO = 0.1

#: A segment search's profile is compared with the sloped one-block one
#: (:func:`~toas_planner.scurve.sloped.sloped_one_block`) where it peaks at
#: most this times the higher boundary speed; the faster (by the
#: refinements' least gain, :func:`~toas_planner.tolerances.refined_below`)
#: is kept. Measured on the path suite, against the one-block profile only
#: where the search fails: at 1.05 45 of the 66 plans (62 plannable paths,
#: the diamond and the butterfly) faster on seed 20261214 and 41 on seed 7,
#: none slower; at 1.15, against 1.05, 3 and 5 more faster, none slower.
ONE_BLOCK_PEAK_RATIO = 1.15


class ToasPaperScheduler(SegmentScheduler):
    """TOAS as the paper's Algorithm 2: one S-curve per segment between VLC minima."""

    name = "toas_paper"
    label = "TOAS (paper)"
    feasible_by_construction = True
    description = "TOAS with the paper's segments (VLC minima only), for the reproduction"
    boundary_scale = BOUNDARY_SCALE
    #: Run the WOA in every segment search, also after a feasible seed (the
    #: paper's Algorithm 1 optimises every segment with it): the search's
    #: ``seeded_iterations`` is set to its ``iterations``. TOAS does not (its
    #: ``seeded_iterations``, 0 by default: measured on the path suite, the
    #: WOA beat the polished best seed in 16 of 3153 searches by more than
    #: 0.1 % and lost in 57).
    woa_after_seeds = True
    #: Bisection steps of the fallback's cruise speed (see :func:`woa_segment_planner`).
    fallback_bisections = 30
    #: Search again, with lower block bounds, segments whose profile peaks far
    #: below what they allow (see :func:`woa_segment_planner`); not the paper's.
    retry_low_peaks = False
    #: Give a segment whose search (or back-off probe) finds no profile, or
    #: whose profile barely peaks above its higher end, one with a sloped
    #: block where that passes (and is faster) (see
    #: :func:`woa_segment_planner`); the paper's plateaus are flat.
    one_block = False
    #: Slope the returned schedule's plateaus where the joints allow
    #: (:meth:`sloped`); the paper's plateaus are flat.
    slope_plateaus = False
    #: Split the returned schedule's cruises where the limit rises away from
    #: their least point, both parts searched again (:meth:`sloped`); the
    #: paper has one S-curve per segment.
    split_cruises = False
    #: Merge neighbouring segments of the returned schedule where the chain
    #: runs through their boundary, searched again as one (:meth:`sloped`);
    #: the paper's segments are fixed by the VLC's minima.
    merge_neighbours = False
    #: Search the segments under the VLC's velocity part alone (with the
    #: repairs' caps), the joint constraint checking accelerations directly
    #: (:func:`velocity_part`; the geometric VLC only); the paper's search
    #: is under the VLC.
    relax_search_limit = False
    #: The searches' headroom below the joint constraint, in place of the
    #: search options' ``constraint_margin``; None: the options' own
    #: (``config/woa.yaml``: 0.01, the first version's, kept for the
    #: reproduction).
    constraint_margin: Optional[float] = None
    #: The searches' coarse sample plan (points per phase, T1..T7), in place of
    #: the search options' ``samples_per_phase``; None: the options' own
    #: (``config/woa.yaml``, kept for the reproduction).
    samples_per_phase: Optional[tuple[int, ...]] = None

    def search_options(self, problem: SchedulingProblem) -> AsymmetricOptions:
        """Return the problem's search options (or ``config/woa.yaml``'s) as this method searches.

        With :attr:`woa_after_seeds` (the options' ``seeded_iterations`` set
        to their ``iterations``), :attr:`constraint_margin` and
        :attr:`samples_per_phase` applied (over a caller's options too); the
        same object for the same options while it is memoised (see
        :func:`_scheduler_options`).
        """
        options = load_options() if problem.woa_options is None else problem.woa_options
        return _scheduler_options(options, self.woa_after_seeds, self.constraint_margin,
                                  self.samples_per_phase)

    def segment_planner(self, problem: SchedulingProblem,
                        constraint: Optional[JointRateConstraint] = None
                        ) -> SegmentPlannerFactory:
        """Return the WOA per segment, under the joint-rate constraint of q(s).

        ``constraint`` (the problem's, see :func:`_joint_constraint`) is
        built when not given. The search options are :meth:`search_options`.
        """
        constraint = _joint_constraint(problem) if constraint is None else constraint
        options = self.search_options(problem)
        return woa_segment_planner(problem.ee_limits.j_max, options, problem.seed,
                                   constraint=constraint,
                                   fallback_bisections=self.fallback_bisections,
                                   retry_low_peaks=self.retry_low_peaks,
                                   one_block=self.one_block)

    def search_speed_limit(self, problem: SchedulingProblem) -> Optional[np.ndarray]:
        """With :attr:`relax_search_limit`, the VLC's velocity part; else None (the VLC).

        See :func:`velocity_part`. The repairs cap it as they cap the VLC
        (:func:`~toas_planner.planner.repair.schedule_and_repair`).
        """
        if not self.relax_search_limit:
            return None
        return velocity_part(self.scheduled_vlc(problem),
                             problem.ee_limits.v_max if problem.v_max_hard_cap else None)


def velocity_part(vlc: VelocityLimitCurve, v_max: Optional[float] = None
                  ) -> Optional[np.ndarray]:
    """Return the speed limit TOAS's segment searches are checked against, before repairs.

    The VLC's velocity part, ``vlc.velocity_bound`` (the joint velocity
    limits alone), at least ``vlc.v_lim``. The VLC's acceleration part,
    ``sqrt(qdd_lim / |q''|)``, is the joint acceleration limit at zero path
    acceleration only: a profile that accelerates (or brakes) may pass above
    it where ``q' sdd`` takes up part of ``q'' sd^2``, and the search checks
    ``|q' sdd + q'' sd^2| <= qdd_lim`` directly. Measured on the path
    suite: the jerk-limited optimum passes up to 30 % above the VLC near
    cusps (near_cusp_02, accelerating at 1 m/s^2); TOAS's plans, searched
    so, up to 12 % (random_12), and others gain without passing above it
    (cusp_00 1.795 -> 1.755 s): the search's seed families and margins are
    then held by the joint limits, not by the VLC. The boundaries, their
    speeds (each crossed at zero acceleration), the back-off search, the
    cruise splits and the merges of :meth:`ToasScheduler.sloped` keep the
    VLC; its sloped plateaus are checked under this limit, as the searches
    are.

    Parameters
    ----------
    vlc : VelocityLimitCurve
        The schedule's VLC.
    v_max : float, optional
        A hard cap (m/s) (the request's ``v_max_hard_cap``: the VLC was
        capped, its velocity part was not).

    Returns
    -------
    numpy.ndarray or None
        (N,) on ``vlc.s`` (m/s), read-only; None where the VLC is not the
        geometric one (the trial VLC's parts are not joint limits alone).
    """
    if vlc.kind != "geometric":
        return None
    out = np.maximum(vlc.velocity_bound, vlc.v_lim)
    if v_max is not None:
        out = np.minimum(out, v_max)
    return readonly(out)


def _joint_constraint(problem: SchedulingProblem) -> JointRateConstraint:
    """Return the joint-rate constraint of the problem's q(s) and joint limits."""
    return JointRateConstraint(problem.joint_path, problem.limits.velocity,
                               problem.limits.acceleration)


class ToasScheduler(ToasPaperScheduler):
    """TOAS: the paper's segments, and the same split further where the limit changes.

    Beyond Algorithm 2: a segment between two VLC minima is also split
    wherever its limit has changed by :data:`SUBDIVIDE_RATIO`, so the chain
    of single-peak S-curves follows a limit that rises and falls inside the
    paper's segment instead of staying under its lowest stretch. The split
    schedule is planned, then a mix that takes the paper's segment on each
    stretch between minima where that is faster (:meth:`schedule`); the
    shorter feasible one is returned (the split one on a tie). Measured: the
    split one wins on slowly varying limits (a circle under the experiment
    limits 28.995 -> 23.45 s), the paper's segments where the limit rises
    steeply out of sharp minima and the split ends leave no room for the
    joint constraint's ``q' sdd`` term (diamond: 6.15 s paper, 6.60 s split).
    """

    name = "toas"
    label = "TOAS"
    boundary_scale = TOAS_BOUNDARY_SCALE
    local_backoff = True
    raise_boundaries = True
    approach_end = True
    exact_handover = False
    woa_after_seeds = False
    fallback_bisections = FALLBACK_BISECTIONS
    retry_low_peaks = True
    one_block = True
    slope_plateaus = True
    split_cruises = True
    merge_neighbours = True
    relax_search_limit = True
    #: TOAS's searches hold the joint constraint itself (no headroom): every
    #: profile still passes the dense check at the limit (of the tabulated
    #: constraint), and the trajectory its 5 ms verification (a schedule that
    #: fails it is repaired; a raise or refinement that fails it is dropped
    #: or stepped back). Measured on the path suite against 0.01 (``plan()``
    #: per path): 55 of 66 plans faster and 2 slower on seed 20261214, 56 and
    #: 2 on seed 7; on seed 20261214 the median toas/optimal 1.0223 -> 1.0189
    #: (0.0025: 1.0195, 0.005: 1.0212); planning CPU per path, alternated in
    #: two workers, median ratio 0.995 (suite sum -2 %).
    constraint_margin = 0.0
    samples_per_phase = TOAS_SAMPLES_PER_PHASE
    description = ("WOA asymmetric S-curves per VLC segment (and per sub-segment where the "
                   "limit changes), joint limits searched directly")

    def schedule(self, problem: SchedulingProblem) -> MethodOutcome:
        """Plan on the split segments, and on a mix with the paper's where faster; return the best.

        The split schedule is planned (verified, repaired, raised) first.
        Then each stretch between two consecutive VLC minima that it split
        is searched as the paper's single segment, between the split
        schedule's speeds at the two minima and under its final limit
        (:func:`_split_kept`). The mix takes the paper's segment on
        the stretches where that is faster than the split's segments there,
        the split's elsewhere; it is planned (and verified, and repaired)
        like the split schedule, its segments by the same searches with the
        same seeds, so most of them are the earlier results reused. Where
        the split schedule fails, the paper's is planned instead.
        """
        t0 = time.perf_counter()
        critical, _ = ToasPaperScheduler.boundaries(self, problem)
        # The critical points once (segmenting the VLC again for the split
        # boundaries was ~1 % of a plan's CPU).
        boundaries, caps = self.split_boundaries(problem, critical)
        t1 = time.perf_counter()
        # One tabulated constraint for every schedule: it depends on the
        # problem only, and building it was ~0.2 s of a diamond plan.
        constraint = _joint_constraint(problem)
        f_paper = self.segment_planner(problem, constraint)
        # The cap before the path's end, per last segment (the same for most).
        approach: dict[tuple[float, ...], float] = {}
        if boundaries.size == critical.size:  # nothing split: the paper's schedule
            paper = self.schedule_on(problem, critical, None, t1 - t0, f_paper, approach)
            return self.sloped(problem, paper, constraint)
        # A stretch between two minima that the split left whole is the
        # paper's segment again: planned by the paper's planner, so with its
        # seed and, where the speeds are the same, from its memo (the split
        # schedule's CPU -15 % on the suite subset).
        by_stretch = _delegating_factory(critical, boundaries, f_paper,
                                         self.segment_planner(problem, constraint))
        split = self.schedule_on(problem, boundaries, caps, t1 - t0, by_stretch, approach)
        outcomes = [split]
        t_stretches = 0.0
        if not split.ok:
            outcomes.append(self.schedule_on(problem, critical, None, 0.0, f_paper, approach))
        else:
            t2 = time.perf_counter()
            use_split = _split_kept(critical, split, f_paper, problem.ee_limits.a_max)
            t_stretches = time.perf_counter() - t2
            mixed = _mixed_boundaries(critical, boundaries, caps, use_split)
            if mixed is not None:
                outcomes.append(self.schedule_on(problem, mixed[0], mixed[1], 0.0, by_stretch,
                                                 approach))
        feasible = [o for o in outcomes if o.ok]
        # min() keeps the first of equal durations: the split one. Where none
        # is feasible, the last is the paper's (the split one failed).
        best = min(feasible, key=_duration) if feasible else outcomes[-1]
        times = {k: sum(o.stage_times.get(k, 0.0) for o in outcomes)
                 for o in outcomes for k in o.stage_times}
        times["woa"] = times.get("woa", 0.0) + t_stretches  # the stretches' searches
        return self.sloped(problem, dataclasses.replace(best, stage_times=times), constraint)

    def sloped(self, problem: SchedulingProblem, outcome: MethodOutcome,
               constraint: JointRateConstraint) -> MethodOutcome:
        """Return ``outcome`` with segments merged, cruises split, plateaus sloped where faster.

        With :attr:`merge_neighbours`, first, neighbouring segments of the
        feasible schedule are searched again as one where the chain runs
        through their boundary below the limit
        (:func:`~toas_planner.planner.segment_merge.mergeable`), left to
        right, a merge growing while the next boundary is run through and
        the merge is faster
        (:func:`~toas_planner.planner.segment_merge.merge_segments`); a merge
        is kept only where, split and sloped as below, it is faster than its
        segments split and sloped. With :attr:`split_cruises`, a segment of
        the feasible schedule whose cruise runs under a limit that rises
        away from its least point is split there and both parts searched again
        (:func:`~toas_planner.planner.cruise_split.split_cruise`, up to
        :data:`SPLIT_ROUNDS` times); with :attr:`slope_plateaus`, every
        segment (part) then keeps its boundary speeds, peak and length and
        :func:`~toas_planner.scurve.sloped.slope_plateaus` tilts its
        plateaus where that is faster and passes the search's dense check
        under the searches' own limit (:func:`velocity_part` with the
        repairs' caps, where TOAS searches so) and the joint constraint (a split
        segment is sloped whole too, as a version to fall back on).

        The chain is then sampled and verified as every schedule is. The
        searches check the joint constraint's table, and the verifier the
        joint path itself: where they differ a changed segment can break a
        limit at a 5 ms sample (measured: 2.5-2.9 % on one hold-out path,
        between the samples the schedule had). The changed segments (or
        merges) then go back (:func:`_step_back`) and the chain is verified
        again, :data:`REFINE_TRIES` verifications in all, then one of the
        chain sloped without splits or merges. The
        chain is returned only when it has no violation and is no longer at
        the 5 ms samples, else ``outcome`` as it was. Measured on the path
        suite (seed 20261214): see the thirteenth to fifteenth rounds in
        docs/toas_rounds.md.
        """
        schedule = outcome.schedule
        if (not (self.slope_plateaus or self.split_cruises or self.merge_neighbours)
                or not outcome.ok or schedule is None or outcome.motion is None
                or outcome.v_lim_s is None
                or outcome.v_lim_used is None):
            return outcome
        t0 = time.perf_counter()
        options = self.search_options(problem)
        v_lim_fn = InterpolatedSpeedLimit(outcome.v_lim_s, outcome.v_lim_used)
        j_max = problem.ee_limits.j_max
        search_options = _planner_options(options)[0]

        # The sloped plateaus' dense check under the searches' own limit.
        # Measured on the path suite, against the searches relaxed alone: seed
        # 20261214 15 plans faster and 1 slower against 13 and 1, seed 7 15
        # and 3 against 13 and 4. The cruise splits and merges keep the VLC:
        # relaxing their searches too (split points and merge tests on the
        # VLC) moved 5 plans by at most 0.05 %, 3 faster and 2 slower.
        slope_limit = (v_lim_fn if outcome.v_lim_search is None
                       else InterpolatedSpeedLimit(outcome.v_lim_s, outcome.v_lim_search))

        def slope(seg: SegmentPlan) -> SegmentPlan:
            profile = seg.profile
            v_cap = max(profile.v_peak, seg.v_start, profile.v_end)
            if not (self.slope_plateaus and v_cap > 0.0):
                return seg
            limits = SegmentLimits(v_cap, seg.a_acc_max, seg.a_dec_max, j_max,
                                   slope_limit.shifted(seg.s_start),
                                   constraint.shifted(seg.s_start))
            profile = slope_plateaus(profile, seg.length, limits, options)
            return seg if profile is seg.profile else dataclasses.replace(seg, profile=profile)

        def split(seg: SegmentPlan) -> tuple[SegmentPlan, ...]:
            parts: tuple[SegmentPlan, ...] = (seg,)
            if not self.split_cruises:
                return parts
            # Each round splits the parts the last one made (a segment it left
            # whole would be left whole again).
            fresh = parts
            for depth in range(SPLIT_ROUNDS):
                out: list[SegmentPlan] = []
                made: list[SegmentPlan] = []
                for where, part in enumerate(parts):
                    pieces = (split_cruise(part, v_lim_fn, constraint, j_max, search_options,
                                           (int(problem.seed), int(seg.index), depth, where))
                              if any(part is f for f in fresh) else (part,))
                    out.extend(pieces)
                    if len(pieces) > 1:
                        made.extend(pieces)
                if not made:
                    break
                parts, fresh = tuple(out), tuple(made)
            return parts

        def stepped(seg: SegmentPlan) -> tuple[list[tuple[SegmentPlan, ...]], int]:
            # Its versions in the order they are taken back: the segment as it
            # was, sloped, split, split and sloped (equal versions once; the
            # split ones only where, sloped, they are faster than the segment
            # sloped whole); and which one is the segment sloped whole.
            whole = slope(seg)
            steps: list[tuple[SegmentPlan, ...]] = [(seg,)]
            if whole is not seg:
                steps.append((whole,))
            alone = len(steps) - 1
            parts = split(seg)
            if len(parts) > 1:
                sloped_parts = tuple(slope(part) for part in parts)
                if sum(p.duration for p in sloped_parts) < whole.duration:
                    steps.append(parts)
                    if any(a is not b for a, b in zip(sloped_parts, parts)):
                        steps.append(sloped_parts)
            return steps, alone

        segments = schedule.segments

        def merge(tail: SegmentPlan, k: int, j: int) -> Optional[SegmentPlan]:
            if not mergeable(tail, segments[j], v_lim_fn):
                return None
            return merge_segments(tail, segments[j], v_lim_fn, constraint, j_max,
                                  search_options, (int(problem.seed), k, j))

        versions, ends, last, floor = _grouped(segments, stepped,
                                               merge if self.merge_neighbours else None)
        starts = [float(segments[0 if not g else ends[g - 1] + 1].s_start)
                  for g in range(len(ends))]
        step = [len(v) - 1 for v in versions]

        times = dict(outcome.stage_times)
        t1 = time.perf_counter()
        times["woa"] = times.get("woa", 0.0) + t1 - t0
        for attempt in range(REFINE_TRIES + 1):
            if attempt == REFINE_TRIES:  # (the slopes alone, as before the splits)
                if step == last or not any(last):
                    break
                step = last
            if not any(step):
                break
            refined = _renumbered(schedule, [versions[g][j] for g, j in enumerate(step)], ends)
            motion, joints, report = sampled_schedule(refined, problem.path_length, problem.ts,
                                                      problem.joint_path, problem.limits)
            if report.ok:
                if motion.duration > outcome.motion.duration:
                    break
                times["output"] = times.get("output", 0.0) + time.perf_counter() - t1
                bounds = readonly(np.append(refined.s_start, problem.path_length))
                return dataclasses.replace(outcome, motion=motion, joints=joints,
                                           report=report, schedule=refined,
                                           segments=len(refined.segments),
                                           boundaries_s=bounds,
                                           stage_times=times)
            first = report.first_violation
            if not _step_back(starts, step, None if first is None else first.s_m, floor):
                break
        times["output"] = times.get("output", 0.0) + time.perf_counter() - t1
        return dataclasses.replace(outcome, stage_times=times)

    def boundaries(self, problem: SchedulingProblem) -> tuple[np.ndarray, np.ndarray]:
        """Return the VLC's critical points plus the splits of :func:`subdivide`.

        An added boundary is not at a minimum of the limit, so its speed is
        also capped by the limit's jerk-limited envelope over both
        neighbouring segments (:func:`_envelope_cap`): a profile leaving it
        at 0.97-0.98 of the limit right there could not brake under a steeply
        falling limit (the searches failed, and the back-off lost more than
        the split won).
        """
        critical, _ = super().boundaries(problem)
        return self.split_boundaries(problem, critical)

    def split_boundaries(self, problem: SchedulingProblem,
                         critical: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return :meth:`boundaries` from the paper's boundaries ``critical`` (m).

        :meth:`schedule` calls this directly with the critical points it
        has already found (the VLC segmented once per plan), so a subclass
        that changes the split overrides this, not :meth:`boundaries`.

        Parameters
        ----------
        problem : SchedulingProblem
            The plan's problem (its VLC and end-effector limits are used).
        critical : numpy.ndarray
            (M+1,) the VLC's critical points,
            ``ToasPaperScheduler.boundaries(self, problem)[0]`` (m).

        Returns
        -------
        boundaries_s, caps : numpy.ndarray
            (M'+1,) the boundaries (m) and the caps of their speeds (m/s,
            inf where none), as :meth:`boundaries` returns them. Every
            entry of ``critical`` is one of the boundaries, bit for bit
            (:meth:`schedule` plans the paper's segments between them).
        """
        ee = problem.ee_limits
        vlc = problem.vlc
        b = subdivide(vlc.s, vlc.v_lim, critical, SUBDIVIDE_RATIO, ee.a_max, ee.j_max)
        b = split_at_dips(vlc.s, vlc.v_lim, b, DIP_SPLIT_GAIN, SUBDIVIDE_RATIO)
        b = _drop_envelope_bound(b, critical, vlc.s, vlc.v_lim, problem.v_start, problem.v_end,
                                 ee.a_max, ee.j_max)
        caps = np.full(b.size, np.inf)
        added = ~np.isin(b, critical)
        scale = self.boundary_scale
        ordered = bisectable(vlc.s)
        for i in np.flatnonzero(added):
            near = closed_window(vlc.s, b[i - 1], b[i + 1], ordered)
            caps[i] = scale * _envelope_cap(b[i], vlc.s[near], vlc.v_lim[near], ee.a_max,
                                            ee.j_max)
        # A single-peak profile never goes below the lower of its end speeds,
        # so one end of every segment must be at or below the segment's
        # lowest limit: where the limit dips inside a new segment below both
        # ends, the added end with the lower speed is brought down to it
        # (else the search can only creep: measured 9.8 s instead of 4.2 s
        # on a 94 mm segment).
        v_at = np.minimum(caps, scale * np.interp(b, vlc.s, vlc.v_lim))
        for k in range(b.size - 1):
            ends = [e for e in (k, k + 1) if added[e]]
            if not ends:  # (the segment's lowest limit is asked only where an end may move)
                continue
            inside = closed_window(vlc.s, b[k], b[k + 1], ordered)
            low = scale * float(np.min(vlc.v_lim[inside], initial=np.inf))
            if min(v_at[k], v_at[k + 1]) <= low:
                continue
            lower = ends[int(np.argmin([v_at[e] for e in ends]))]
            caps[lower] = v_at[lower] = low
        return b, caps


#: ``stepped(seg) -> (versions, alone)`` of :meth:`ToasScheduler.sloped`: a
#: segment's versions in the order they are taken back, and which one is the
#: segment sloped whole.
Stepped = Callable[[SegmentPlan], tuple[list[tuple[SegmentPlan, ...]], int]]

#: ``merge(tail, k, j) -> SegmentPlan or None``: ``tail`` (segment ``k`` or a
#: merge from it) merged with segment ``j``, or None where it is not merged.
Merge = Callable[[SegmentPlan, int, int], Optional[SegmentPlan]]


def _grouped(segments: Sequence[SegmentPlan], stepped: Stepped, merge: Optional[Merge]
             ) -> tuple[list[list[tuple[SegmentPlan, ...]]], list[int], list[int], list[int]]:
    """Group a schedule's segments, merged where that is faster; return each group's versions.

    Left to right, a group starts at segment ``k`` and grows while ``merge``
    joins its merge so far with the next segment (greedy; a run whose merge
    is not kept becomes single segments). A merged group's versions are
    its segments as they were, each sloped whole, their last versions
    (where those differ: split and sloped), then the merge's own
    (``stepped(merge)``); it is kept only where the merge's last version is
    shorter than its segments' last versions together by at least
    :data:`~toas_planner.tolerances.REFINED_MIN_GAIN_S`. A single segment's
    versions are ``stepped(seg)``'s.

    Returns
    -------
    versions : list of list of tuple of SegmentPlan
        (G,) per group, its versions (each the parts that take its place).
    ends : list of int
        (G,) the index of each group's last segment.
    last : list of int
        (G,) per group, the version of the chain sloped without splits or
        merges (the segments each sloped whole).
    floor : list of int
        (G,) per group, the number of versions that are not a merge's: a
        step back from a merge's version goes to ``floor - 1``, the
        segments' own last versions (one verification, however many
        versions the merge has).
    """
    versions: list[list[tuple[SegmentPlan, ...]]] = []
    ends: list[int] = []
    last: list[int] = []
    floor: list[int] = []
    k = 0
    while k < len(segments):
        run, merged = k, None
        while merge is not None and run + 1 < len(segments):
            joined = merge(segments[run] if merged is None else merged, k, run + 1)
            if joined is None:
                break
            merged, run = joined, run + 1
        own = [stepped(seg) for seg in segments[k:run + 1]]
        if merged is not None:
            steps_of_merge, _ = stepped(merged)
            best = tuple(p for steps, _ in own for p in steps[-1])
            apart = sum(p.duration for p in best)
            if sum(p.duration for p in steps_of_merge[-1]) < tolerances.refined_below(apart):
                group = [tuple(segments[k:run + 1])]
                each = tuple(p for steps, alone in own for p in steps[alone])
                for version in (each, best):
                    if len(version) != len(group[-1]) or any(
                            a is not b for a, b in zip(version, group[-1])):
                        group.append(version)
                last.append(1 if len(group) > 1 and group[1] is each else 0)
                floor.append(len(group))
                versions.append(group + steps_of_merge)
                ends.append(run)
                k = run + 1
                continue
        for j, (steps, alone) in enumerate(own):
            versions.append(steps)
            last.append(alone)
            floor.append(len(steps))
            ends.append(k + j)
        k = run + 1
    return versions, ends, last, floor


def _step_back(starts: Sequence[float], step: list[int], s_m: Optional[float],
               floor: Optional[Sequence[int]] = None) -> bool:
    """Take changed groups back after a violation at ``s_m`` (m); False: none.

    ``starts`` (G,) are where the groups of :meth:`ToasScheduler.sloped`
    start (m), ``step`` (G,) the version each is at, ``floor`` (G,) the
    versions of each that are not a merge's (:func:`_grouped`; default:
    none is). The group that holds ``s_m``, where it is changed, goes back
    one step (``step[k] -= 1``; from a merge's version to ``floor[k] - 1``).
    Where it is unchanged, the violation lies between its samples as the
    schedule had them (the samples' times follow from the durations before
    them): every changed group before it goes back to its segments as they
    were, so its samples are the verified ones again. Where none before it
    is changed, the violation's finite differences reach into the next
    changed group: that one goes back one step.
    """
    if s_m is None or not np.isfinite(s_m):
        return False

    def back(g: int) -> None:
        top = step[g] if floor is None else floor[g]
        step[g] = min(step[g], top) - 1

    k = max(int(np.searchsorted(starts, s_m, side="right")) - 1, 0)
    if step[k] > 0:
        back(k)
        return True
    before = [i for i in range(k) if step[i] > 0]
    for i in before:
        step[i] = 0
    if before:
        return True
    after = next((i for i in range(k + 1, len(step)) if step[i] > 0), None)
    if after is None:
        return False
    back(after)
    return True


def _renumbered(schedule: Schedule, versions: Sequence[tuple[SegmentPlan, ...]],
                ends: Optional[Sequence[int]] = None) -> Schedule:
    """Return ``schedule`` with each group of segments replaced by its version's parts, renumbered.

    ``versions`` (G,): per group of ``schedule``'s segments, the parts (one
    or more) that take its place; ``ends`` (G,): the index of each group's
    last segment (default: one segment per group). The boundary speeds
    stay the schedule's (the look-ahead scan's) where a version keeps its
    group's segment boundaries, and a split or merged segment's inner
    boundary gets its part's start speed.
    """
    ends = list(range(len(versions))) if ends is None else list(ends)
    segs: list[SegmentPlan] = []
    v = [float(schedule.boundary_v[0])] if len(schedule.boundary_v) else []
    for g, parts in enumerate(versions):
        first = 0 if g == 0 else ends[g - 1] + 1
        own = schedule.segments[first:ends[g] + 1]
        aligned = len(parts) == len(own) and all(
            p.s_start == o.s_start for p, o in zip(parts, own))
        for j, part in enumerate(parts):
            n = len(segs)
            segs.append(part if part.index == n else dataclasses.replace(part, index=n))
            if j > 0:
                v.append(float(schedule.boundary_v[first + j]) if aligned
                         else float(part.v_start))
        v.append(float(schedule.boundary_v[ends[g] + 1]))
    if len(segs) == len(schedule.segments) and len(versions) == len(schedule.segments):
        return dataclasses.replace(schedule, segments=tuple(segs))
    return dataclasses.replace(schedule, segments=tuple(segs), boundary_v=np.array(v))


#: A segment is split at a dip of its limit where that shortens the time
#: under its single-peak envelope by at least this fraction (see
#: :func:`split_at_dips`).
DIP_SPLIT_GAIN = 0.02


def _unimodal_time(s: np.ndarray, v: np.ndarray) -> float:
    """Return the time (s) along ``s`` (m) under a single-peak minorant of ``v`` (m/s).

    The minorant peaks at the highest sample of ``v`` and is the running
    minimum towards it from either end: an estimate (not always the best
    peak) of what one single-peak S-curve can follow, ignoring its
    accelerations.
    """
    p = int(np.argmax(v))
    u = np.empty_like(v)
    u[:p + 1] = np.minimum.accumulate(v[:p + 1][::-1])[::-1]
    u[p:] = np.minimum.accumulate(v[p:])
    inv = 1.0 / np.maximum(u, 1e-12)
    return float(np.sum(0.5 * (inv[1:] + inv[:-1]) * np.diff(s)))


def split_at_dips(s: np.ndarray, v_lim: np.ndarray, boundaries_s: np.ndarray, gain: float,
                  depth: float) -> np.ndarray:
    """Split segments at the dips of the limit that a single peak cannot follow.

    One seven-phase S-curve has a single speed peak: where the limit dips
    inside a segment and rises again, the speed after the peak stays under
    the dip. Neither the VLC's minima (prominence and a minimum segment
    length) nor :func:`~toas_planner.planner.segmentation.subdivide` (a
    change must fit a jerk-limited speed change in the distance) split at a
    dip that is deep and narrow; measured on the path suite, such a
    segment's end speed was brought down to the dip (random_08: a boundary
    at 0.026 m/s where the optimum passes at 0.083 m/s, 0.28 s of its 0.73 s
    over the optimum). Repeatedly, the sample inside a segment whose split
    shortens the time under the single-peak envelopes
    (:func:`_unimodal_time`) the most becomes a boundary, as long as that
    gain is at least ``gain`` of the segment's envelope time.

    Parameters
    ----------
    s, v_lim : numpy.ndarray
        (N,) the speed limit on arc length (m, m/s).
    boundaries_s : numpy.ndarray
        (M+1,) boundaries to keep (m), increasing.
    gain : float
        Smallest relative gain that splits (> 0).

    Returns
    -------
    numpy.ndarray
        (M'+1,) the boundaries, every one of ``boundaries_s`` among them (m).

    Notes
    -----
    With numba, on a strictly increasing grid without NaN (the VLC's), the
    walk runs in one compiled loop
    (:func:`toas_planner.planner.compiled_setup.split_at_dips_loop`: the
    same operations, numpy's pairwise sums; the same boundaries bit for bit,
    tested).
    """
    s = np.asarray(s, dtype=float)
    v = np.asarray(v_lim, dtype=float)
    bounds = np.asarray(boundaries_s, dtype=float)
    # Strictly increasing: at a repeated s the walk's np.interp takes the last
    # of the equal samples, the loop the sample itself.
    if (_COMPILED_DIPS and HAVE_NUMBA and s.ndim == 1 and v.ndim == 1 and s.size
            and s.size == v.size and bounds.size
            and bool(np.all(s[1:] > s[:-1])) and not np.isnan(v).any()
            and bool(np.all(bounds[1:] > bounds[:-1]))):
        from toas_planner.planner import compiled_setup

        # The same boundaries (tested): the walk below in one compiled loop.
        out_c = np.empty(s.size + bounds.size + 1)
        count = compiled_setup.split_at_dips_loop(
            readonly_view(s), readonly_view(v), readonly_view(bounds),
            readonly_view(np.interp(bounds, s, v)), float(gain), float(1.0 + depth), out_c)
        return out_c[:count].copy()
    todo: list = [(float(a), float(c), None) for a, c in zip(boundaries_s[:-1], boundaries_s[1:])]
    out = [float(boundaries_s[0])]
    ordered = bisectable(s)
    while todo:
        a, c, threshold = todo.pop(0)
        inside = open_window(s, a, c, ordered)
        if inside.size < 3:
            out.append(c)
            continue
        ss = np.concatenate([[a], s[inside], [c]])
        vv = np.concatenate([[np.interp(a, s, v)], v[inside], [np.interp(c, s, v)]])
        whole = _unimodal_time(ss, vv)
        # Relative to the segment as given, so ripples of the pieces do not split them.
        threshold = gain * whole if threshold is None else threshold
        # Only local minima of the limit are candidates (a boundary anywhere
        # else forces the profile's acceleration to zero on a slope), and
        # only those the limit rises from by ``depth`` on both sides.
        left = np.maximum.accumulate(vv)
        right = np.maximum.accumulate(vv[::-1])[::-1]
        cand = np.flatnonzero((vv[1:-1] <= vv[:-2]) & (vv[1:-1] <= vv[2:])) + 1
        rises = (1.0 + depth) * vv[cand]
        cand = cand[(left[cand] > rises) & (right[cand] > rises)]
        best, best_gain = None, threshold
        for k in cand:
            split = _unimodal_time(ss[:k + 1], vv[:k + 1]) + _unimodal_time(ss[k:], vv[k:])
            if whole - split > best_gain:
                best, best_gain = k, whole - split
        if best is None:
            out.append(c)
            continue
        todo[:0] = [(a, float(ss[best]), threshold), (float(ss[best]), c, threshold)]
    return np.array(out)


#: False: :func:`split_at_dips` walks its segments in Python (the tests' reference).
_COMPILED_DIPS = True


#: An added boundary is dropped where the jerk-limited envelope of the limit
#: (braking towards a lower limit or a path end, accelerating from one) is
#: below this fraction of the limit there.
ENVELOPE_DROP = 0.95


def near_samples(s: np.ndarray, v: np.ndarray, x: float, reach: float,
                 ordered: bool) -> tuple[np.ndarray, np.ndarray]:
    """Return the samples with ``|s - x| <= reach``, in order: ``s[mask], v[mask]``.

    Parameters
    ----------
    s, v : numpy.ndarray
        (N,) sample positions (m) and values.
    x, reach : float
        Centre and half-width (m).
    ordered : bool
        ``s`` is non-decreasing: the mask is then formed only on the window
        that bisection finds twice as wide as ``reach`` on each side (the
        same samples: none outside it is within reach).

    Returns
    -------
    s_near, v_near : numpy.ndarray
        (K,) the selected samples.
    """
    if ordered:
        lo = int(np.searchsorted(s, x - 2.0 * reach, side="left"))
        hi = int(np.searchsorted(s, x + 2.0 * reach, side="right"))
        s, v = s[lo:hi], v[lo:hi]
    near = np.abs(s - x) <= reach
    return s[near], v[near]


def _drop_envelope_bound(b: np.ndarray, keep: np.ndarray, s: np.ndarray, v_lim: np.ndarray,
                         v_start: float, v_end: float, a_max: float,
                         j_max: float) -> np.ndarray:
    """Return ``b`` with the added boundaries where the envelope, not the limit, binds moved.

    Where the speed is set by a jerk-limited speed change towards (or from)
    a lower limit or a path end, one S-curve follows that change exactly;
    a boundary inside it only forces the acceleration to zero there and
    back (measured: a braking staircase into a path end on the suite's
    cusp_02). Such a boundary moves to the nearest sample between its
    neighbours where the limit binds again (where the speed reached from
    rest meets a rising limit: on the suite's circle_02 the one S-curve
    from rest otherwise crept under the limit for 0.2 m), or is dropped
    when there is none. Boundaries in ``keep`` stay.
    """
    s_all = np.concatenate([[s[0]], s, [s[-1]]])
    v_all = np.concatenate([[v_start], v_lim, [v_end]])
    v_top = float(np.max(v_lim))
    # No speed change from v_top needs more distance than this.
    reach = float(speed_change_distance(0.0, v_top, a_max, j_max)) + 1e-9

    # (Bisection pays from a few thousand samples: long paths' VLCs.)
    ordered = bisectable(s_all)
    grid_ordered = bisectable(s)

    # The answers by position: a pure function of x here, and the positions
    # tried for one boundary are often tried again for the next.
    answers: dict[float, bool] = {}
    # The compiled test (the same answers: compiled_setup.envelope_binds_loop)
    # where the samples are sorted; the grid's are, and so are the path's end
    # speeds beside them.
    test = _compiled_binds(s_all, v_all, reach, a_max, j_max)

    def binds(x: float, limit_x: float) -> bool:
        # limit_x: np.interp(x, s, v_lim), formed for many x at once by the
        # caller (each element is the scalar call's number).
        x = float(x)
        if x not in answers:
            floor = ENVELOPE_DROP * float(limit_x)
            if test is not None:
                answers[x] = test(x, floor)
            else:
                s_near, v_near = near_samples(s_all, v_all, x, reach, ordered)
                answers[x] = _envelope_cap(x, s_near, v_near, a_max, j_max) >= floor
        return answers[x]

    limit_b = np.interp(b, s, v_lim)
    # ``x in keep`` for every x at once (equality either way: a NaN is in neither).
    kept = np.isin(b, keep)
    out = []
    for i, x in enumerate(b):
        if kept[i] or x <= s[0] or x >= s[-1] or binds(x, limit_b[i]):
            out.append(float(x))
            continue
        between = s[open_window(s, out[-1], b[i + 1], grid_ordered)]
        order = between[np.argsort(np.abs(between - x), kind="stable")]
        # A bounded number of tries, nearest first (each is a bisection
        # over the samples within reach).
        tries = order[::max(1, order.size // _MOVE_TRIES)][:_MOVE_TRIES]
        for y, limit_y in zip(tries, np.interp(tries, s, v_lim)):
            if binds(y, limit_y):
                out.append(float(y))
                break
    return np.array(out)


#: Most positions tried for a boundary :func:`_drop_envelope_bound` moves.
_MOVE_TRIES = 24

#: False: :func:`_drop_envelope_bound` forms every envelope cap (the tests' reference).
_COMPILED_BINDS = True


def _compiled_binds(s: np.ndarray, v: np.ndarray, reach: float, a_max: float, j_max: float
                    ) -> Optional[Callable[[float, float], bool]]:
    """Return ``test(x, floor)``: whether the envelope cap at ``x`` is ``>= floor``.

    ``_envelope_cap(x, *near_samples(s, v, x, reach, ...), a_max, j_max) >=
    floor`` (the same answer, tested) by
    :func:`toas_planner.planner.compiled_setup.envelope_binds_loop`; None
    where numba is missing or ``s`` is not non-decreasing.
    """
    if not (_COMPILED_BINDS and HAVE_NUMBA and s.size and bool(np.all(s[1:] >= s[:-1]))):
        return None
    from toas_planner.planner import compiled_setup
    from toas_planner.planner.boundary_scan import _BISECTION_STEPS

    s_c, v_c = readonly_view(s), readonly_view(v)
    # Formed as envelope_cap forms them, from the same objects.
    short_dv = a_max ** 2 / j_max
    a_over_j = a_max / j_max
    args = (float(reach), float(a_max), float(j_max), float(short_dv), float(a_over_j),
            _BISECTION_STEPS)

    def test(x: float, floor: float) -> bool:
        if floor != floor:  # NaN: the comparison fails
            return False
        return bool(compiled_setup.envelope_binds_loop(x, s_c, v_c, *args, float(floor)))
    return test


def _split_kept(critical: np.ndarray, split: MethodOutcome, f_paper: SegmentPlannerFactory,
                a_max: float) -> np.ndarray:
    """Return where the split schedule is kept, per stretch between two minima.

    ``critical`` (M+1,) the VLC's minima (m), boundaries of ``split``'s
    schedule too; ``f_paper`` the paper's segment planner factory, ``a_max``
    the block accelerations (m/s^2). A stretch ``j`` that ``split`` divided
    is searched as the paper's segment ``j`` from the split schedule's speed
    at ``critical[j]`` to its speed at ``critical[j + 1]`` (at the path's
    end, the end speed the split schedule asked for), under the split
    outcome's final search limit (its repairs' caps included) and with the
    full block accelerations ``a_max``, as the mix's chain first asks for
    the segment; it is the paper's (False) where that finds a profile
    shorter than the split's segments there. The search is asked for
    that profile only (:func:`~toas_planner.planner.segment_queries.planned_below_of`):
    where it stops, its candidates all longer, the stretch is the
    split's. A stretch left whole is the split's (True): its segment is
    the paper's already.

    Returns
    -------
    numpy.ndarray
        (M,) bool, True where the split schedule's segments are kept.
    """
    schedule = split.schedule
    assert schedule is not None and split.v_lim_s is not None  # a feasible outcome
    segments = schedule.segments
    starts = np.array([seg.s_start for seg in segments])
    limit = split.v_lim_search
    assert limit is not None  # (schedule_and_repair gives every feasible outcome its limit)
    by_paper = f_paper(InterpolatedSpeedLimit(split.v_lim_s, limit), critical)
    # Each minimum is a boundary of both schedules: the split's segment starting there.
    first = np.searchsorted(starts, critical)
    assert np.array_equal(starts[first[:-1]], critical[:-1])  # minima are split boundaries
    use_split = np.ones(critical.size - 1, dtype=bool)
    for j in range(critical.size - 1):
        i0, i1 = int(first[j]), int(first[j + 1])
        if i1 - i0 < 2:
            continue
        t_split = sum(seg.duration for seg in segments[i0:i1])
        v_end = (segments[i1].v_start if i1 < len(segments)
                 else segments[-1].v_end_requested)
        # (A speed handed on, or scanned, at a stop can be a rounding below 0;
        # an end speed asked for may not be.)
        # (Shorter by more than rounding: a gain of a few ulps would plan a
        # second schedule for nothing.) A search that shows none of its
        # candidates left can be that short stops there.
        if planned_below_of(by_paper)(j, float(critical[j + 1] - critical[j]),
                                      float(segments[i0].v_start), max(float(v_end), 0.0),
                                      a_max, a_max, tolerances.refined_below(t_split)) is not None:
            use_split[j] = False
    return use_split


def _mixed_boundaries(critical: np.ndarray, boundaries: np.ndarray, caps: np.ndarray,
                      use_split: np.ndarray) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """Return ``(boundaries, caps)`` of the mix: the split's where ``use_split``, else the paper's.

    ``critical`` (M+1,) the VLC's minima (m), boundaries of both;
    ``boundaries``/``caps`` the split ones (m, m/s); ``use_split`` (M,) per
    stretch between minima. None where every stretch is the split's.
    """
    if use_split.all():
        return None
    region = np.clip(np.searchsorted(critical, boundaries, side="right") - 1, 0,
                     critical.size - 2)
    keep = np.isin(boundaries, critical) | use_split[region]
    return boundaries[keep], caps[keep]


def _delegating_factory(critical: np.ndarray, boundaries: np.ndarray,
                        f_paper: SegmentPlannerFactory,
                        f_split: SegmentPlannerFactory) -> SegmentPlannerFactory:
    """Return a ``plan_factory`` for the mixed schedule that plans with the two others.

    A mixed segment is one of the paper's (between two of ``critical``) or
    one of the split schedule's; it is planned by that schedule's planner
    under that schedule's index, so with the same seed and, where the
    inputs are unchanged, from its memo. The split schedule is planned by
    it too: a stretch between minima it left whole is the paper's segment.
    """
    # Per boundaries and segment: (the paper's?, its index there). A function
    # of the boundaries alone, so found once for every repair round of a
    # schedule (each round asks a new factory), not once per factory.
    found: dict[bytes, dict[int, tuple[bool, int]]] = {}

    def factory(v_lim_fn: SpeedLimitFn, boundaries_s: np.ndarray) -> SegmentPlanner:
        by_paper = f_paper(v_lim_fn, critical)
        by_split = f_split(v_lim_fn, boundaries)
        where = found.setdefault(np.asarray(boundaries_s, dtype=float).tobytes(), {})

        def delegate(i: int) -> tuple[SegmentPlanner, int]:
            hit = where.get(i)
            if hit is None:
                j = int(np.searchsorted(critical, boundaries_s[i]))
                if (j + 1 < critical.size and critical[j] == boundaries_s[i]
                        and critical[j + 1] == boundaries_s[i + 1]):
                    hit = where[i] = (True, j)
                else:
                    hit = where[i] = (False, int(np.searchsorted(boundaries, boundaries_s[i])))
            return (by_paper if hit[0] else by_split), hit[1]

        def plan_segment(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                         a_dec: float) -> SegmentResult:
            planner, j = delegate(i)
            return planner(j, length, v_start, v_end, a_acc, a_dec)

        def plannable(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                      a_dec: float) -> bool:
            planner, j = delegate(i)
            return plannable_of(planner)(j, length, v_start, v_end, a_acc, a_dec)

        def plan_below(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                       a_dec: float, below: float) -> Optional[SegmentResult]:
            planner, j = delegate(i)
            return planned_below_of(planner)(j, length, v_start, v_end, a_acc, a_dec, below)
        return SegmentSearch(plan_segment, plannable, plan_below)
    return factory


def _duration(outcome: MethodOutcome) -> float:
    """Return the duration (s) of a successful outcome's motion."""
    assert outcome.motion is not None  # only outcomes with a motion are compared
    return float(outcome.motion.t[-1])


def _envelope_cap(s_b: float, s: np.ndarray, v_lim: np.ndarray, a_max: float,
                  j_max: float) -> float:
    """Return the highest speed at ``s_b`` from which the limit is never crossed.

    :func:`~toas_planner.planner.boundary_scan.envelope_cap` (a compiled
    loop, bit for bit its numpy reference).
    """
    return envelope_cap(s_b, s, v_lim, a_max, j_max)
