"""The classical symmetric seven-phase S-curve (TSS baseline, paper ref. [37]).

Equal jerk magnitudes in every phase and one acceleration limit for both
blocks; the peak speed is v_max when the path is long enough, otherwise the
largest that fits (closed form when both blocks saturate the acceleration,
else a bracketing root search on the monotone distance function). If even
the direct transition v_s -> v_e does not fit, the end speed is relaxed
(Type 2.1) or the request is reported unreachable (Type 2.2).
"""

import math

import numpy as np
import numpy.typing as npt

from toas_planner.scurve.candidates import _END_TOL, _TOL, SegmentProblem, fit_candidates
from toas_planner.scurve.limits import SegmentLimits, check_segment_request
from toas_planner.scurve.profile import _BLOCK_CLOSURE_RELATIVE, SCurveProfile
from toas_planner.scurve.profile_type import ProfileType, classify
from toas_planner.scurve.result import SCurveResult, SCurveStatus
from toas_planner.scurve.time_optimal import time_optimal_durations
from toas_planner.scurve.transitions import block_distance


class SymmetricCandidate:
    """A successful TSS plan before its :class:`SCurveProfile` is built.

    The fallback's bisection plans ~10 symmetric profiles per segment and
    keeps at most one; building a profile object for each of them (its
    validation and boundary states) was about 40 % of
    :func:`plan_symmetric`. This holds what the sampled check needs:
    the same durations, jerks and duration as the profile's, bit for bit
    (tested).

    Attributes
    ----------
    profile_type : ProfileType
        The type that was planned.
    durations, jerks : ndarray, shape (7,)
        Phase durations (s) and signed jerks (m/s^3), as
        :meth:`SCurveProfile.from_accelerations` forms them.
    v_start : float
        Start speed (m/s).
    duration : float
        Total time (s), summed phase by phase as the profile sums it.
    """

    __slots__ = ("profile_type", "durations", "jerks", "v_start", "duration", "_a_acc",
                 "_a_dec", "_profile")

    def __init__(self, kind: ProfileType, durations: np.ndarray, a_acc: float, a_dec: float,
                 v_start: float) -> None:
        self.profile_type = kind
        self.durations = durations
        self.v_start = v_start
        self._a_acc = a_acc
        self._a_dec = a_dec
        self._profile: SCurveProfile | None = None
        T = durations.tolist()
        # jerks_from_accelerations' operations on floats (sign * magnitude / T).
        jerks = [0.0] * 7
        for k, magnitude, sign in ((0, a_acc, 1.0), (2, a_acc, -1.0), (4, a_dec, -1.0),
                                   (6, a_dec, 1.0)):
            if T[k] > 0.0:
                jerks[k] = sign * magnitude / T[k]
        self.jerks = np.array(jerks)
        total = 0.0
        for t in T:  # boundary_states' tau: tau[k + 1] = tau[k] + T[k]
            total += t
        self.duration = total
        for first, last in ((0, 2), (4, 6)):
            rise, fall = jerks[first] * T[first], jerks[last] * T[last]
            if abs(rise + fall) > _BLOCK_CLOSURE_RELATIVE * max(abs(rise), abs(fall)):
                self.profile()  # raises as the profile's own validation does

    def profile(self) -> SCurveProfile:
        """Return the profile (built once, the one :func:`plan_symmetric` returns)."""
        if self._profile is None:
            self._profile = SCurveProfile.from_accelerations(self.durations, self._a_acc,
                                                             self._a_dec, self.v_start)
        return self._profile

    def evaluate(self, t: npt.ArrayLike) -> tuple[np.ndarray, ...]:
        """Return :meth:`SCurveProfile.evaluate` of the profile at times ``t`` (s)."""
        return self.profile().evaluate(t)

    def result(self) -> SCurveResult:
        """Return the :class:`SCurveResult` of :func:`plan_symmetric`."""
        profile = self.profile()
        return SCurveResult(SCurveStatus.SUCCESS, profile, self.profile_type, "",
                            profile.duration, 1)


def _closed_form_ok(problem: SegmentProblem, T: np.ndarray, a_acc: float, a_dec: float,
                    v_end: float) -> bool:
    """Return :func:`feasible_candidates` of one unconstrained candidate, on floats.

    The same comparisons of the same IEEE products and sums, without the
    ~20 numpy operations on length-1 arrays (tested against it).
    """
    lim = problem.limits
    t = T.tolist()
    if not all(math.isfinite(x) and x >= 0.0 for x in t):
        return False
    if not (math.isfinite(a_acc) and math.isfinite(a_dec) and math.isfinite(v_end)):
        return False
    if not (a_acc >= -_TOL * lim.a_acc_max and a_dec >= -_TOL * lim.a_dec_max
            and a_acc <= lim.a_acc_max * (1.0 + _TOL) and a_dec <= lim.a_dec_max * (1.0 + _TOL)):
        return False
    jt = lim.j_max * (1.0 + _TOL)
    if not (a_acc <= jt * t[0] and a_acc <= jt * t[2] and a_dec <= jt * t[4]
            and a_dec <= jt * t[6]):
        return False
    v_peak = problem.v_start + 0.5 * a_acc * (t[0] + 2.0 * t[1] + t[2])
    if not (v_peak <= lim.v_max * (1.0 + _TOL) and v_end >= -_TOL * lim.v_max):
        return False
    if problem.profile_type is ProfileType.TYPE_1:
        return abs(v_end - problem.v_end) <= _END_TOL * lim.v_max
    return v_end <= problem.v_end * (1.0 + _END_TOL)


#: Rounding, relative (:func:`_without_rounding_blocks`): a duration down to
#: minus this fraction of the total is 0, a block whose speed change is at
#: most this fraction of ``v_max`` is no block.
ROUNDING_BLOCK_RELATIVE = 1e-12

#: A braking request that needs at most this fraction more than its length
#: is planned over the braking block's own length (:func:`plan_symmetric_candidate`).
ROUNDING_LENGTH_RELATIVE = 1e-12


def _without_rounding_blocks(v_start: float, v_max: float, T: np.ndarray, a_acc: float,
                             a_dec: float) -> "tuple[list[float], float, float, float] | None":
    """Return a fitted candidate that failed the check with its rounding removed, or None.

    Two valid requests fitted in closed form fail the check by rounding
    alone (found on generated suites: seed 2001 long_02, seed 2004
    random_16, TSS infeasible): a length that is exactly one block's
    distance leaves a cruise of -2e-17 s, and a boundary speed one ulp
    from ``v_max`` leaves a block of 3e-17 m/s whose ill-conditioned fit
    has a jerk 1.5 times the limit. Here a duration down to
    ``-ROUNDING_BLOCK_RELATIVE`` of the total becomes 0, and a block whose
    speed change is at most ``ROUNDING_BLOCK_RELATIVE`` of ``v_max``
    becomes cruise (its phases' time added to the cruise, its
    acceleration 0); the end speed is formed again from the result, which
    the caller checks again. Measured on 514 candidates it accepts (a
    review's fuzz): distance within 6e-16 of L, end speed within 3e-16 of
    ``v_max``. The same operations in the same order as
    ``compiled_bla._without_rounding_blocks`` (plain float loops, tested
    bit for bit).

    Parameters
    ----------
    v_start, v_max : float
        The request's start speed and speed limit (m/s).
    T : numpy.ndarray
        (7,) the fitted durations (s).
    a_acc, a_dec : float
        The fitted block accelerations (m/s^2).

    Returns
    -------
    (T, a_acc, a_dec, v_end) or None
        The durations (7 floats, s), block accelerations (m/s^2) and end
        speed (m/s); None where a duration is not finite or more negative
        than rounding, or nothing changed.
    """
    t = [float(x) for x in T]
    total = 0.0
    for x in t:
        total += abs(x)
    floor = -ROUNDING_BLOCK_RELATIVE * total
    changed = False
    for k in range(7):
        if not (math.isfinite(t[k]) and t[k] >= floor):
            return None
        if t[k] < 0.0:
            t[k] = 0.0
            changed = True
    v_tiny = ROUNDING_BLOCK_RELATIVE * v_max
    accelerations = [a_acc, a_dec]
    for b, first in enumerate((0, 4)):
        a = accelerations[b]
        if a != 0.0 and abs(0.5 * a * (t[first] + 2.0 * t[first + 1] + t[first + 2])) <= v_tiny:
            t[3] = t[3] + ((t[first] + t[first + 1]) + t[first + 2])
            t[first] = t[first + 1] = t[first + 2] = 0.0
            accelerations[b] = 0.0
            changed = True
    if not changed:
        return None
    a_acc, a_dec = accelerations
    v_end = (v_start + 0.5 * a_acc * (t[0] + 2.0 * t[1] + t[2])
             - 0.5 * a_dec * (t[4] + 2.0 * t[5] + t[6]))
    return t, a_acc, a_dec, v_end


def plan_symmetric_candidate(L: float, v_start: float, v_end: float, v_max: float,
                             a_max: float, j_max: float, rule: str = "reachable"
                             ) -> "SymmetricCandidate | SCurveResult":
    """Plan the symmetric S-curve of one segment; a success without its profile object.

    Parameters are those of :func:`plan_symmetric`.

    Returns
    -------
    SymmetricCandidate or SCurveResult
        The candidate on success (``.result()`` is :func:`plan_symmetric`'s
        result), else the failed result :func:`plan_symmetric` returns.
    """
    limits = SegmentLimits(v_max, a_max, a_max, j_max)
    L, vs, ve = check_segment_request(L, v_start, v_end, limits.v_max)
    kind = classify(L, vs, ve, limits.v_max, limits.a_acc_max, limits.j_max, rule=rule)
    problem = SegmentProblem(kind, L, vs, ve, limits)
    planned = _compiled_type1(problem) if kind is ProfileType.TYPE_1 else None
    if planned is None:
        T = time_optimal_durations(problem)
        if T is not None:
            cands = fit_candidates(problem, T[None, :])
            fitted, a_acc, a_dec, v_fit = (cands.durations[0], float(cands.a_acc[0]),
                                           float(cands.a_dec[0]), float(cands.v_end[0]))
    else:
        T = planned[1]
        if T is not None:
            out = planned[0]
            fitted, a_acc, a_dec, v_fit = out[:7], float(out[7]), float(out[8]), float(out[9])
    if T is None and vs > ve:
        # A request whose braking fits up to rounding (a boundary scan's
        # bisection puts the start speed there; seen on generated suites):
        # the one braking block, a hair longer than L (the candidate's
        # profile covers ``direct``; the recursion plans it as Type 1).
        direct = float(block_distance(vs, ve, limits.a_dec_max, limits.j_max))
        if direct > L and direct <= L * (1.0 + ROUNDING_LENGTH_RELATIVE):
            return plan_symmetric_candidate(direct, vs, ve, v_max, a_max, j_max, rule)
    if T is None:
        return SCurveResult(SCurveStatus.UNREACHABLE_END_VELOCITY, None, kind,
                            f"cannot brake from v_start={vs} m/s to v_end={ve} m/s within "
                            f"L={L} m")
    if not _closed_form_ok(problem, fitted, a_acc, a_dec, v_fit):
        snapped = _without_rounding_blocks(vs, limits.v_max, fitted, a_acc, a_dec)
        if snapped is None or not _closed_form_ok(problem, np.array(snapped[0]), *snapped[1:]):
            return SCurveResult(SCurveStatus.VELOCITY_LIMIT_INFEASIBLE, None, kind,
                                "closed-form TSS profile failed the limit check",
                                float(T.sum()), 1)
        fitted, a_acc, a_dec = np.array(snapped[0]), snapped[1], snapped[2]
    # (Finite and >= 0 after the check: the copy is what the profile's _vector7 would store.)
    durations = np.array(np.maximum(fitted, 0.0), dtype=float).reshape(-1)
    return SymmetricCandidate(kind, durations, a_acc, a_dec, vs)


def _compiled_type1(problem: SegmentProblem
                    ) -> tuple[np.ndarray, np.ndarray | None] | None:
    """Plan :func:`plan_symmetric_candidate`'s Type 1 profile in one compiled call, or None.

    ``compiled.symmetric_type1_loop``: the operations of
    :func:`~toas_planner.scurve.time_optimal.time_optimal_durations` and
    :func:`~toas_planner.scurve.candidates.fit_candidates` on one profile
    (the fallback's bisections plan ~20 a segment, and those two calls'
    small arrays were most of a plan's cost). Returns ``(out, T)``: the
    loop's output (17,) (fitted durations, a_acc, a_dec, v_end) and the
    member's durations (7,), None where no member fits; None where numba
    is missing, a numpy reference is forced, or scipy decides the speed
    range (the caller then plans it in numpy).
    """
    from toas_planner.scurve import candidates, tables, time_optimal

    if not tables.HAVE_NUMBA or time_optimal._NUMPY_ONLY or candidates._NUMPY_ONLY:
        return None
    from toas_planner.scurve import compiled

    lim = problem.limits
    out = np.empty(17)
    state = compiled.symmetric_type1_loop(float(problem.length), float(problem.v_start),
                                          float(problem.v_end), float(lim.v_max),
                                          float(lim.a_acc_max), float(lim.j_max), out)
    if state < 0:
        return None
    return out, (out[10:] if state == 1 else None)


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
    planned = plan_symmetric_candidate(L, v_start, v_end, v_max, a_max, j_max, rule)
    return planned.result() if isinstance(planned, SymmetricCandidate) else planned
