"""The classical symmetric seven-phase S-curve (TSS baseline, paper ref. [37]).

Equal jerk magnitudes in every phase and one acceleration limit for both
blocks; the peak speed is v_max when the path is long enough, otherwise the
largest that fits (closed form when both blocks saturate the acceleration,
else a bracketing root search on the monotone distance function). If even
the direct transition v_s -> v_e does not fit, the end speed is relaxed
(Type 2.1) or the request is reported unreachable (Type 2.2).
"""

import numpy as np

from toas_planner.scurve.candidates import SegmentProblem, feasible_candidates, fit_candidates
from toas_planner.scurve.limits import SegmentLimits, check_segment_request
from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.profile_type import classify
from toas_planner.scurve.result import SCurveResult, SCurveStatus
from toas_planner.scurve.time_optimal import time_optimal_durations


def plan_symmetric(L: float, v_start: float, v_end: float, v_max: float, a_max: float,
                   j_max: float, rule: str = "reachable") -> SCurveResult:
    """Plan the symmetric S-curve (TSS) of one segment.

    Parameters
    ----------
    L : float
        Segment length (m), > 0.
    v_start, v_end : float
        Boundary speeds (m/s), in [0, v_max].
    v_max, a_max, j_max : float
        Speed (m/s), acceleration = deceleration (m/s^2) and jerk (m/s^3)
        limits, > 0.
    rule : {"reachable", "paper"}
        Type rule of :func:`toas_planner.scurve.profile_type.classify`.

    Returns
    -------
    SCurveResult
        SUCCESS with the profile, or UNREACHABLE_END_VELOCITY.
    """
    limits = SegmentLimits(v_max, a_max, a_max, j_max)
    L, vs, ve = check_segment_request(L, v_start, v_end, limits.v_max)
    kind = classify(L, vs, ve, limits.v_max, limits.a_acc_max, limits.j_max, rule=rule)
    problem = SegmentProblem(kind, L, vs, ve, limits)
    T = time_optimal_durations(problem)
    if T is None:
        return SCurveResult(SCurveStatus.UNREACHABLE_END_VELOCITY, None, kind,
                            f"cannot brake from v_start={vs} m/s to v_end={ve} m/s within "
                            f"L={L} m")
    cands = fit_candidates(problem, T[None, :])
    ok = feasible_candidates(problem, cands)
    if not ok[0]:  # pragma: no cover - closed form violates a limit: report, do not raise
        return SCurveResult(SCurveStatus.VELOCITY_LIMIT_INFEASIBLE, None, kind,
                            "closed-form TSS profile failed the limit check", float(T.sum()), 1)
    profile = SCurveProfile.from_accelerations(np.maximum(cands.durations[0], 0.0),
                                               float(cands.a_acc[0]), float(cands.a_dec[0]), vs)
    return SCurveResult(SCurveStatus.SUCCESS, profile, kind, "", profile.duration, 1)
