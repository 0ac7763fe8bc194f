"""The BLA baseline: symmetric S-curves whose speed is only scaled down.

The bidirectional look-ahead (BLA, paper ref. [35]) plans per segment a
symmetric S-curve whose cruise speed is only ever scaled *down* to
``min(v_max, VLC)``; its boundary speeds come from the shared look-ahead
scans of :mod:`toas_planner.planner.boundary_scan`.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Optional

import numpy as np

from toas_planner.planner.joint_constraint import JointRateConstraint
from toas_planner.planner.scheduler import (
    BOUNDARY_SCALE, SchedulingProblem, SegmentPlanner, SegmentPlannerFactory, SegmentScheduler,
    SpeedLimitFn)
from toas_planner.planner.velocity_limit import VelocityLimitCurve
from toas_planner.scurve.candidates import _END_TOL, _TOL
from toas_planner.scurve.profile import _BLOCK_CLOSURE_RELATIVE, SCurveProfile
from toas_planner.scurve.profile_type import ProfileType
from toas_planner.scurve.symmetric import SymmetricCandidate, plan_symmetric_candidate
from toas_planner.scurve.tables import HAVE_NUMBA, InterpolatedSpeedLimit


@dataclass(frozen=True)
class BlaSegmentResult:
    """Outcome of one BLA segment (duck-compatible with ``SCurveResult``).

    Attributes
    ----------
    ok : bool
    profile : SCurveProfile or None
    profile_type : ProfileType or None
    message : str
    cruise_v : float
        The scaled-down cruise speed that was kept (m/s).
    """

    ok: bool
    profile: Optional[SCurveProfile]
    profile_type: Optional[ProfileType]
    message: str
    cruise_v: float = 0.0

    @property
    def status(self) -> str:
        """Short status text."""
        return "success" if self.ok else "velocity_limit_infeasible"


#: Headroom below ratio 1 that a sampled joint-constraint check demands, so
#: the variation between samples cannot hide a violation.
CONSTRAINT_MARGIN = 0.005


#: Arc-length spacing (m) of the joint-constraint check when the constraint
#: does not say its own grid spacing.
CONSTRAINT_SPACING_M = 2.5e-5

#: Upper bound of the samples of one joint-constraint check.
_MAX_CONSTRAINT_SAMPLES = 400_000


#: The rate table of no joint constraint (read-only: the compiled plan's argument types).
_NO_TABLE = np.zeros((1, 6))
_NO_TABLE.setflags(write=False)

#: ``v <= v_ref rel + slack`` is the speed test of :func:`_under_limit`.
_SPEED_REL = 1.0 + 1e-9
_SPEED_SLACK = 1e-12


def _compiled_speed(v_lim_fn: SpeedLimitFn, v_max: float) -> tuple | None:
    """Return the compiled speed check's ``(v_off, xp, fp, v_max)`` for ``min(v_lim, v_max)``.

    None where numba is missing or the limit is not a tabulated
    :class:`~toas_planner.scurve.tables.InterpolatedSpeedLimit` on strictly
    increasing nodes (the numpy check then runs).
    """
    if not (HAVE_NUMBA and isinstance(v_lim_fn, InterpolatedSpeedLimit)
            and v_lim_fn.strictly_increasing):
        return None
    return (v_lim_fn.offset, v_lim_fn.s, v_lim_fn.v, float(v_max))


def _under_limit(profile: SCurveProfile | SymmetricCandidate, s0: float,
                 v_ref_fn: Callable[[np.ndarray], np.ndarray], samples: int,
                 constraint: JointRateConstraint | None = None, dense: bool = True,
                 speed: tuple | None = None) -> bool:
    """Return whether the sampled profile stays under ``v_ref`` and the joint limits.

    ``profile``: a profile or a :class:`SymmetricCandidate` (its arrays and
    duration, the profile object built only where numpy evaluates it).
    ``speed`` (:func:`_compiled_speed` of the limit behind ``v_ref_fn``):
    run both tests in compiled loops, sample by sample the numpy tests of
    :func:`_under_limit_numpy` (the same outcome, tested; a non-finite state
    is left to numpy). The bisections of a segment call this ~30-60 times,
    and in numpy it was most of a BLA or TOAS-fallback segment's time.
    """
    if speed is None:
        return _under_limit_numpy(profile, s0, v_ref_fn, samples, constraint, dense)
    from toas_planner.scurve import compiled

    t = np.linspace(0.0, profile.duration, samples)
    # Copies: one compiled signature whether the profile's arrays are read-only or not.
    T = np.array(profile.durations, dtype=float)
    J = np.array(profile.jerks, dtype=float)
    v_start, start = float(profile.v_start), float(s0)
    status, v_peak = compiled.speed_check_loop(T, J, v_start, t, start, *speed, _SPEED_REL,
                                               _SPEED_SLACK)
    if status < 0:
        return _under_limit_numpy(profile, s0, v_ref_fn, samples, constraint, dense)
    if status == 0 or constraint is None:
        return bool(status)
    times, bound = _constraint_samples(profile, t, v_peak, samples, constraint, dense)
    if isinstance(constraint, JointRateConstraint) and constraint.compiled:
        tab = constraint.rate_table
        status = compiled.rate_check_loop(T, J, v_start, times, start, float(tab.s_lo),
                                          float(tab.h), int(tab.count), tab.table, int(tab.n),
                                          bound)
        if status == 1 and times is not t:
            status, _ = compiled.speed_check_loop(T, J, v_start, times, start, *speed,
                                                  _SPEED_REL, _SPEED_SLACK)
        if status >= 0:
            return bool(status)
    x, v, a, _ = profile.evaluate(times)
    return bool(np.all(constraint(s0 + x, v, a) <= bound)) and (
        times is t or _dense_speed_ok(s0, x, v, v_ref_fn))


def _constraint_samples(profile: SCurveProfile | SymmetricCandidate, t: np.ndarray,
                        v_peak: float, samples: int,
                        constraint: JointRateConstraint, dense: bool) -> tuple[np.ndarray, float]:
    """Return the times (s) and the ratio bound of :func:`_under_limit`'s joint check.

    ``t`` are the speed check's times and ``v_peak`` the largest speed
    there (m/s).
    """
    if not dense:
        return t, 1.0 - CONSTRAINT_MARGIN
    # The joint constraint has features as narrow as its grid (q''(s) peaks
    # of ~0.1 mm at the butterfly's near-cusps): sample it at most a quarter
    # of that grid apart in arc length, so a peak between two samples is seen
    # within a fraction of the margin. A fixed count in time missed such a
    # peak on a slow 0.06 m segment (samples 154 um apart), and the plan's
    # analytic qdd reached 1.0027 x the limit there.
    spacing = getattr(constraint, "spacing", CONSTRAINT_SPACING_M) / 4.0
    n_dense = int(min(np.ceil(profile.duration * v_peak / spacing) + 1,
                      _MAX_CONSTRAINT_SAMPLES))
    # The margin covers what lies between coarse samples; densely a fifth
    # of it is kept for what lies between dense ones.
    return (np.linspace(0.0, profile.duration, max(n_dense, samples)),
            1.0 - 0.2 * CONSTRAINT_MARGIN)


def _under_limit_numpy(profile: SCurveProfile | SymmetricCandidate, s0: float,
                       v_ref_fn: Callable[[np.ndarray], np.ndarray], samples: int,
                       constraint: JointRateConstraint | None = None,
                       dense: bool = True) -> bool:
    """:func:`_under_limit` in numpy (the reference of its compiled loops)."""
    t = np.linspace(0.0, profile.duration, samples)
    x, v, a, _ = profile.evaluate(t)
    if not np.all(v <= v_ref_fn(s0 + x) * _SPEED_REL + _SPEED_SLACK):
        return False
    if constraint is None:
        return True
    times, bound = _constraint_samples(profile, t, float(np.max(v)), samples, constraint, dense)
    if times is t:
        return bool(np.all(constraint(s0 + x, v, a) <= bound))
    x, v, a, _ = profile.evaluate(times)
    joints_ok = bool(np.all(constraint(s0 + x, v, a) <= bound))
    return joints_ok and _dense_speed_ok(s0, x, v, v_ref_fn)


def _dense_speed_ok(s0: float, x: np.ndarray, v: np.ndarray,
                    v_ref_fn: Callable[[np.ndarray], np.ndarray]) -> bool:
    """Return whether the dense samples (positions ``x``, speeds ``v``) stay under ``v_ref``.

    The speed test of :func:`_under_limit_numpy` at the joint check's dense
    times. A repair's speed cap is a notch a few of the limit's nodes wide
    (about 0.1 mm at a slow violation), which the coarse times can step
    over: then the segment came back the same after every repair, and the
    plan ran out of repair iterations (measured: 4 of 512 paths of eight
    fresh suite seeds, each with the verifier's analytic joint acceleration
    at 1.0003-1.05 of its limit under a cap the plan never saw).
    """
    return bool(np.all(v <= v_ref_fn(s0 + x) * _SPEED_REL + _SPEED_SLACK))


def bla_segment_planner(v_max: float, j_max: float, samples: int = 400, bisection_steps: int = 30,
                        constraint: JointRateConstraint | None = None,
                        acceleration_halvings: int = 5
                        ) -> Callable[[SpeedLimitFn, np.ndarray], SegmentPlanner]:
    """Return the ``plan_factory`` of the BLA baseline.

    Per segment a symmetric S-curve (end-effector acceleration and jerk)
    whose cruise speed is the largest in ``[max(v_start, v_end), v_max]``
    -- found by bisection, scaling *down* only -- for which the sampled
    speed stays below ``v_ref = min(v_max, VLC)`` everywhere in the
    segment. If even the lowest cruise exceeds ``v_ref`` the segment fails
    and the repair loop lowers its higher boundary speed.

    Parameters
    ----------
    v_max, j_max : float
        End-effector speed (m/s) and jerk (m/s^3) limits.
    samples : int, optional
        Time samples per profile for the ``v <= v_ref`` check.
    bisection_steps : int, optional
    constraint : JointRateConstraint, optional
        When given, a cruise speed is also kept only if the sampled motion
        meets the joint limits themselves (ratio <= 1 - ``CONSTRAINT_MARGIN``),
        the ``q' sdd`` term included; the kept cruise is then checked again
        at samples a quarter of the constraint's grid apart in arc length,
        both limits (see :func:`_dense_speed_ok`).
    acceleration_halvings : int, optional
        With a constraint: when no cruise speed fits at the segment's
        acceleration bound, retry with it halved, at most this many times.

    Returns
    -------
    callable
        ``factory(v_lim_fn, boundaries_s) -> plan_segment``.
    """
    # Checked once here (the compiled plan takes them as float64 and int; the
    # Python plan's numpy would otherwise compute in a float32 v_max's type).
    v_max, j_max = _positive_float("v_max", v_max), _positive_float("j_max", j_max)
    samples = _count("samples", samples, 1)
    bisection_steps = _count("bisection_steps", bisection_steps, 0)
    acceleration_halvings = _count("acceleration_halvings", acceleration_halvings, 0)

    def factory(v_lim_fn: SpeedLimitFn, boundaries_s: np.ndarray) -> SegmentPlanner:
        def v_ref_fn(s: np.ndarray) -> np.ndarray:
            return np.minimum(v_lim_fn(s), v_max)

        speed = _compiled_speed(v_lim_fn, v_max)
        compiled_plan = _compiled_plan_arguments(speed, constraint, v_max, j_max, samples)

        def plan_segment(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                         a_dec: float) -> BlaSegmentResult:
            a = min(a_acc, a_dec)
            # Only a joint constraint (q' sdd) can make a gentler block help.
            halvings = acceleration_halvings if constraint is not None else 0
            if compiled_plan is not None:
                planned = _compiled_plan(compiled_plan, float(boundaries_s[i]), length, v_start,
                                         v_end, a, halvings, v_max, bisection_steps, samples,
                                         constraint is not None)
                if planned is not None:
                    return planned
            for k in range(halvings + 1):
                result = _plan_at(i, length, v_start, v_end, a * 0.5 ** k)
                if result.ok:
                    return result
            return result

        def _plan_at(i: int, length: float, v_start: float, v_end: float,
                     a: float) -> BlaSegmentResult:
            s0 = boundaries_s[i]
            vs, ve = min(v_start, v_max), min(v_end, v_max)
            lo = max(vs, ve)

            def attempt(cruise: float, dense: bool) -> SymmetricCandidate | None:
                # plan_symmetric's plan; its profile object is built only for the one kept.
                res = plan_symmetric_candidate(length, vs, ve, max(cruise, 1e-9), a, j_max)
                if isinstance(res, SymmetricCandidate) and _under_limit(
                        res, s0, v_ref_fn, samples, constraint, dense, speed):
                    return res
                return None

            def bisect(dense: bool, hi: float) -> tuple[SymmetricCandidate | None, float]:
                # The largest cruise speed in [lo, hi] that passes (None: not even lo).
                best = attempt(hi, dense)
                if best is not None:
                    return best, hi
                floor = lo if lo > 0.0 else min(v_max, 1e-3 * v_max)
                best = attempt(floor, dense)
                cruise = lo
                if best is None:
                    return None, lo
                for _ in range(bisection_steps):
                    mid = 0.5 * (cruise + hi)
                    res = attempt(mid, dense)
                    if res is None:
                        hi = mid
                    else:
                        best, cruise = res, mid
                return best, cruise

            # Bisect with the cheap check (samples in time), then check the
            # result densely along the path (see _under_limit); only if that
            # fails bisect again below it with dense checks (373 of the 3973
            # segment plans of the suites of seeds 20261214 and 7; 334 before
            # the dense check tested the speed too).
            best, cruise = bisect(False, v_max)
            if best is not None and constraint is not None \
                    and not _under_limit(best, s0, v_ref_fn, samples, constraint, True, speed):
                best, cruise = bisect(True, cruise)
            if best is None:
                return _failed(lo, a, constraint is not None)
            return BlaSegmentResult(True, best.profile(), best.profile_type, "", cruise)
        return plan_segment
    return factory


def _positive_float(name: str, value: object) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name`` unless finite and > 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    x = float(value)
    if not 0.0 < x < math.inf:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return x


def _count(name: str, value: object, least: int) -> int:
    """Return ``value`` as an int; ValueError naming ``name`` unless an integer >= ``least``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def _failed(lo: float, a: float, constrained: bool) -> BlaSegmentResult:
    """Return the failed result of a segment (``lo`` m/s the lowest cruise, ``a`` m/s^2)."""
    return BlaSegmentResult(False, None, None, (
        f"even cruising at {lo:.6g} m/s exceeds min(v_max, VLC)"
        + (" or the joint limits" if constrained else "")
        + f" in the segment (a = {a:.6g} m/s^2)"))


#: Tests set this False to run the Python plan (the reference of the compiled one).
_COMPILED_PLAN = True

#: ``compiled_bla``'s profile types by its codes (``compiled_bla.TYPE_1`` = 1 and
#: ``compiled_bla.TYPE_2_1`` = 2; numbers here, so that this module does not import
#: the compiled one where numba is missing; a test checks they agree).
_KINDS = {1: ProfileType.TYPE_1, 2: ProfileType.TYPE_2_1}


def _compiled_plan_arguments(speed: tuple | None, constraint: JointRateConstraint | None,
                             v_max: float, j_max: float, samples: int) -> tuple | None:
    """Return the fixed arguments of ``compiled_bla.bla_plan_loop``, or None.

    None (the Python plan runs) where the speed check is not compiled
    (:func:`_compiled_speed`), the constraint is not a compiled
    :class:`JointRateConstraint`, a limit is not finite and > 0, or the
    numpy references of the symmetric candidate are forced, or ``samples`` < 2 (the
    loop forms at least the two ends' times).
    """
    from toas_planner.scurve import candidates, time_optimal

    if not _COMPILED_PLAN or speed is None or time_optimal._NUMPY_ONLY \
            or candidates._NUMPY_ONLY or int(samples) < 2:
        return None
    if not (math.isfinite(v_max) and v_max > 0.0 and math.isfinite(j_max) and j_max > 0.0):
        return None
    if constraint is None:
        rate = (False, 0.0, 1.0, 2, _NO_TABLE, 1)
        spacing = CONSTRAINT_SPACING_M
    elif isinstance(constraint, JointRateConstraint) and constraint.compiled:
        tab = constraint.rate_table
        rate = (True, float(tab.s_lo), float(tab.h), int(tab.count), tab.table, int(tab.n))
        spacing = getattr(constraint, "spacing", CONSTRAINT_SPACING_M)
    else:
        return None
    v_off, xp, fp, v_cap = speed
    # _constraint_samples' and _closed_form_ok's numbers, formed as they form them.
    constants = (v_cap, _SPEED_REL, _SPEED_SLACK, float(j_max), _TOL,
                 1.0 - CONSTRAINT_MARGIN, 1.0 - 0.2 * CONSTRAINT_MARGIN, spacing / 4.0,
                 float(_MAX_CONSTRAINT_SAMPLES), _END_TOL, _BLOCK_CLOSURE_RELATIVE)
    return float(v_off), xp, fp, rate, tuple(float(c) for c in constants)


def _compiled_plan(arguments: tuple, s0: float, length: float, v_start: float, v_end: float,
                   a: float, halvings: int, v_max: float, bisection_steps: int, samples: int,
                   constrained: bool) -> BlaSegmentResult | None:
    """Plan one segment with ``compiled_bla.bla_plan_loop``; None where Python must.

    The same result as the Python plan of ``bla_segment_planner`` (its
    bisections, dense re-check and halvings; tested), the profile object
    built for the kept candidate only. None where an input is not a finite
    float or the loop leaves the plan to Python (it would raise, ask scipy
    or evaluate in numpy).
    """
    from toas_planner.planner import compiled_bla

    vs, ve = min(v_start, v_max), min(v_end, v_max)
    lo = max(vs, ve)
    floor = lo if lo > 0.0 else min(v_max, 1e-3 * v_max)
    accelerations = [a * 0.5 ** k for k in range(halvings + 1)]
    values = (length, vs, ve, lo, floor, s0, *accelerations)
    if not all(isinstance(x, float) and math.isfinite(x) for x in values):
        return None
    v_off, xp, fp, rate, constants = arguments
    out = np.empty(compiled_bla.OUT_SIZE)
    status = compiled_bla.bla_plan_loop(length, vs, ve, lo, floor, np.array(accelerations),
                                        int(bisection_steps), int(samples), s0, v_off, xp, fp,
                                        rate, constants, out)
    if status < 0:
        return None
    if status == 0:
        return _failed(lo, accelerations[-1], constrained)
    kind = _KINDS[int(out[3])]
    # plan_symmetric_candidate's candidate of the kept attempt (its durations as it forms them).
    durations = np.array(np.maximum(out[6:13], 0.0), dtype=float).reshape(-1)
    best = SymmetricCandidate(kind, durations, float(out[4]), float(out[5]), float(vs))
    return BlaSegmentResult(True, best.profile(), best.profile_type, "", float(out[0]))


class BlaScheduler(SegmentScheduler):
    """BLA baseline: look-ahead symmetric S-curves scaled down to min(v_max, VLC)."""

    name = "bla"
    label = "BLA"
    feasible_by_construction = True
    description = "bidirectional look-ahead, speed only scaled down to min(v_max, VLC)"
    boundary_scale = BOUNDARY_SCALE

    def scheduled_vlc(self, problem: SchedulingProblem) -> VelocityLimitCurve:
        """Return the VLC capped at the end-effector v_max."""
        return problem.vlc.capped(problem.ee_limits.v_max)

    def segment_planner(self, problem: SchedulingProblem) -> SegmentPlannerFactory:
        """Return bisected cruise speeds under the VLC and the joint-rate constraint."""
        # The same joint-limit check as TOAS (a cruise speed is kept only if
        # the joints allow the whole segment, q' sdd included): the baseline
        # still only scales its speed down, but it is not handicapped by
        # learning about accelerations from repairs alone.
        constraint = JointRateConstraint(problem.joint_path, problem.limits.velocity,
                                         problem.limits.acceleration)
        return bla_segment_planner(problem.ee_limits.v_max, problem.ee_limits.j_max,
                                   constraint=constraint)
