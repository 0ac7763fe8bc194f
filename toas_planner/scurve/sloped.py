"""Sloped plateaus: a searched profile's acceleration plateaus tilted where the joints allow.

A seven-phase S-curve holds one acceleration level over each block's
plateau (phases 2 and 6), and the search sets it to the lowest level the
joint limits allow anywhere along the block. The joints often allow more at
one end: more acceleration at low speed, where ``q'' sd^2`` uses little of
the limit, so a block leaving rest could start its plateau higher and end
it lower, and a block braking into a minimum could end higher. A plateau
whose level changes linearly in time (a constant jerk in phase 2 or 6) is
still a seven-phase S-curve with zero acceleration at both ends of the
segment; it reaches the same speed change sooner, and the cruise at the
same peak speed takes up the distance.

:func:`slope_plateaus` tries that on a profile the search returned: per
block (acceleration first), start and end levels on a fixed grid of factors
of the flat level, each candidate's speed change, peak speed, end speed and
length the profile's own, its ramps at the profile's ramp jerks and the
plateau's jerk within ``j_max``; candidates in order of duration, the first
that passes the dense check is kept. The dense check is the search's final
one (the same sample spacing, the compiled loop) with the constraint held at
``1 - constraint_margin`` (the search's headroom) instead of 1, so a sloped
plateau does not run closer to the joint limits than the searched profiles'
sampled checks do. A profile is replaced only where that gains at least
:data:`MIN_GAIN`. A profile that peaks (no cruise) is sloped the same way:
its peak speed is kept and the shorter blocks leave a cruise. Where the
limits are not in the tabulated forms the compiled loop reads (numba
missing), the same check runs in numpy. This is a
departure from the paper, whose plateaus are flat (``toas_paper`` keeps
them).
"""

import numpy as np

from toas_planner import tolerances
from toas_planner.scurve.candidates import SegmentProblem, tabulated_limits
from toas_planner.scurve.limits import SegmentLimits
from toas_planner.scurve.options import AsymmetricOptions
from toas_planner.scurve.profile import SCurveProfile, evaluate_batch
from toas_planner.scurve.profile_type import ProfileType
from toas_planner.scurve.tables import HAVE_NUMBA as _HAVE_NUMBA

#: Factors of the flat level tried for a plateau's start and end levels
#: (each pair but (1, 1)).
LEVEL_FACTORS = (0.45, 0.55, 0.65, 0.75, 0.85, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2, 1.3, 1.45)


def _factor_pairs() -> np.ndarray:
    """Return (2, P): every (start, end) pair of :data:`LEVEL_FACTORS` but (1, 1)."""
    f_start, f_end = np.meshgrid(LEVEL_FACTORS, LEVEL_FACTORS, indexing="ij")
    pair = ~((f_start == 1.0) & (f_end == 1.0))
    return np.stack([f_start[pair], f_end[pair]])


#: The factor pairs, formed once.
_PAIRS = _factor_pairs()

#: Candidates tested in one compiled loop where the limits are tabulated (False:
#: :func:`_passes` per candidate in numpy, the reference; the same times and tests).
_COMPILED = True

#: Candidates formed in a compiled loop where numba is installed (False:
#: :func:`_candidate_rows` in numpy, the reference; the same rows bit for bit).
_COMPILED_CANDIDATES = True

#: Points per phase of the cheap first test of a candidate (:func:`_passes`).
_FIRST_TEST_POINTS = 8

#: Most samples of one dense check (as the search's, see ``asymmetric``).
_MAX_SAMPLES = 200_000

#: A candidate must end within this of the profile's end speed and length
#: (relative; the chain's handover takes 1e-12 as rounding).
_END_RELATIVE = 1e-12

#: A sloped profile is kept only when shorter by at least this (s, and relative to
#: the duration): a triangular block "sloped" at its ramp jerk, a level already at
#: its cap or a cruise of rounding size rewrites the same motion, shorter by
#: rounding alone, and would change the trajectory's bits for nothing.
MIN_GAIN = 1e-9


def _candidates(profile: SCurveProfile, length: float, block: int, limits: SegmentLimits
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the block's sloped variants, fastest first: durations (K,), T (K, 7), J (K, 7).

    Every pair of :data:`LEVEL_FACTORS` but (1, 1) as the plateau's start
    and end levels (capped at the block's bound), side by side. The block's
    acceleration (magnitude, m/s^2) rises from 0 to the start level at the
    profile's ramp jerk, runs linearly to the end level over the plateau and
    falls to 0 at the profile's other ramp jerk, changing the speed by as
    much as the flat block; kept where the plateau has a positive duration,
    its jerk is within ``j_max`` and the cruise a non-negative one.
    """
    T = np.asarray(profile.durations, dtype=float)
    J = np.asarray(profile.jerks, dtype=float)
    first = 0 if block == 0 else 4
    empty = (np.zeros(0), np.zeros((0, 7)), np.zeros((0, 7)))
    if T[first] <= 0.0 or T[first + 2] <= 0.0 or J[first + 1] != 0.0:
        return empty
    v_peak = profile.v_peak
    if block == 0:
        dv, cap, sign = v_peak - profile.v_start, limits.a_acc_max, 1.0
        j_up, j_down = float(J[0]), float(-J[2])
    else:
        dv, cap, sign = v_peak - profile.v_end, limits.a_dec_max, -1.0
        j_up, j_down = float(-J[4]), float(J[6])
    level = j_up * float(T[first])
    # The other block's distance, from the profile's knots.
    x_knots = profile.boundary_positions
    x_other = float(x_knots[7] - x_knots[4]) if block == 0 else float(x_knots[3])
    # The block's entry speed.
    v_in = float(profile.v_start) if block == 0 else v_peak
    if _COMPILED_CANDIDATES and _HAVE_NUMBA:
        from toas_planner.scurve import compiled

        Tn = np.empty((_PAIRS.shape[1], 7))
        Jn = np.empty((_PAIRS.shape[1], 7))
        k = compiled.sloped_candidates_loop(T, J, float(dv), v_in, v_peak, float(length),
                                            x_other, first, float(cap), sign, j_up, j_down,
                                            float(limits.j_max), float(level), _PAIRS, Tn, Jn)
        if k == 0:
            return empty
        Tn, Jn = Tn[:k], Jn[:k]
    else:
        Tn, Jn = _candidate_rows(T, J, float(dv), v_in, v_peak, float(length), x_other, first,
                                 float(cap), sign, j_up, j_down, float(limits.j_max),
                                 float(level))
        if Tn.shape[0] == 0:
            return empty
    durations = Tn.sum(axis=1)
    order = np.argsort(durations, kind="stable")
    return durations[order], Tn[order], Jn[order]


def _candidate_rows(T: np.ndarray, J: np.ndarray, dv: float, v_in: float, v_peak: float,
                    length: float, x_other: float, first: int, cap: float, sign: float,
                    j_up: float, j_down: float, j_max: float, level: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Return the kept candidates' (K, 7) durations and jerks, in pair order (numpy).

    The work of :func:`_candidates` between the profile's block and the
    sort: ``first`` the block's first phase (0 or 4), ``dv`` its speed
    change and ``v_in`` its entry speed (m/s), ``cap`` its bound (m/s^2),
    ``sign`` +1 (accelerating) or -1, ``j_up``, ``j_down`` its ramp jerks
    (m/s^3, > 0), ``level`` its flat level (m/s^2) and ``x_other`` the
    other block's distance (m). The reference of
    :func:`~toas_planner.scurve.compiled.sloped_candidates_loop` (the same
    rows bit for bit, tested).
    """
    none = (np.zeros((0, 7)), np.zeros((0, 7)))
    start = np.minimum(level * _PAIRS[0], cap)
    end = np.minimum(level * _PAIRS[1], cap)
    ramps = start * start / (2.0 * j_up) + end * end / (2.0 * j_down)
    plateau = (dv - ramps) / (0.5 * (start + end))
    with np.errstate(divide="ignore", invalid="ignore"):
        jerk = (end - start) / plateau
    ok = (plateau > 0.0) & (np.abs(jerk) <= j_max)
    if not ok.any():
        return none
    start, end, plateau, jerk = start[ok], end[ok], plateau[ok], jerk[ok]
    t_up, t_down = start / j_up, end / j_down
    # The block's distance from its entry speed (the other block's and the
    # cruise's do not change: the peak speed is kept), phase by phase as
    # boundary_states integrates.
    x = np.zeros(start.size)
    v = np.full(start.size, v_in)
    a = np.zeros(start.size)
    for t, j in ((t_up, sign * j_up), (plateau, sign * jerk), (t_down, -sign * j_down)):
        x += t * (v + t * (0.5 * a + j * t / 6.0))
        v += t * (a + 0.5 * j * t)
        a += j * t
    cruise = (length - x - x_other) / v_peak
    keep = cruise >= 0.0
    k = int(np.count_nonzero(keep))
    if k == 0:
        return none
    Tn = np.repeat(T[None, :], k, axis=0)
    Jn = np.repeat(J[None, :], k, axis=0)
    Tn[:, first] = t_up[keep]
    Tn[:, first + 1] = plateau[keep]
    Tn[:, first + 2] = t_down[keep]
    Jn[:, first + 1] = sign * jerk[keep]
    Tn[:, 3] = cruise[keep]
    return Tn, Jn


def _passes(T: np.ndarray, J: np.ndarray, v_start: float, v_peak: float,
            options: AsymmetricOptions, limits: SegmentLimits, rate_limit: float,
            dense: bool) -> bool:
    """Whether one candidate passes the check (see the module docstring), in numpy.

    ``dense`` False: only :data:`_FIRST_TEST_POINTS` points per phase (a
    cheap first test: a candidate that fails there fails the dense check);
    True: the dense check's samples and ``options.verify_per_phase`` points
    per phase. States by :func:`~toas_planner.scurve.profile.evaluate_batch`,
    ``v <= v_lim(x) (1 + tol)`` and ``path_constraint(x, v, a) <=
    rate_limit``; a non-finite state fails. The reference of
    :func:`~toas_planner.scurve.compiled.first_passing_loop`.
    """
    total = float(T.sum())
    tau = np.concatenate([[0.0], np.cumsum(T)])
    points = options.verify_per_phase if dense else _FIRST_TEST_POINTS
    per_phase = tau[:7, None] + T[:, None] * (np.arange(points) / points)[None, :]
    times = per_phase.reshape(-1)
    if dense:
        per_time = total / options.verify_dt
        per_space = total * v_peak / options.verify_dx
        n = int(min(np.ceil(max(per_time, per_space)) + 1, _MAX_SAMPLES))
        times = np.concatenate([np.linspace(0.0, total, n), times])
    x, v, a, _ = evaluate_batch(T[None, :], J[None, :], float(v_start), times[None, :])
    x, v, a = x[0], v[0], a[0]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
        return False
    speed_limit = 1.0 + tolerances.PROFILE_LIMIT_RELATIVE
    if limits.v_lim is not None and np.any(v > np.asarray(limits.v_lim(x)) * speed_limit):
        return False
    if limits.path_constraint is not None and np.any(
            np.asarray(limits.path_constraint(x, v, a)) > rate_limit):
        return False
    return True


def slope_plateaus(profile: SCurveProfile, length: float, limits: SegmentLimits,
                   options: AsymmetricOptions) -> SCurveProfile:
    """Return ``profile`` with its plateaus sloped where that is faster and passes; else itself.

    Parameters
    ----------
    profile : SCurveProfile
        A profile the segment search returned for this segment (flat
        plateaus).
    length : float
        Segment length (m); the profile's own length.
    limits : SegmentLimits
        The segment's limits (its ``v_lim`` and ``path_constraint`` in the
        tabulated forms the search's compiled check takes).
    options : AsymmetricOptions
        The search's options: its dense check's spacing and its
        ``constraint_margin``.

    Returns
    -------
    SCurveProfile
        A profile with the same start, peak and end speeds and length (to
        1e-12 relative) and a duration shorter by at least :data:`MIN_GAIN`
        (s, relative above 1 s), or ``profile`` itself.
    """
    if not profile.v_peak > 0.0:
        return profile
    args = tabulated_limits(SegmentProblem(ProfileType.TYPE_1, float(length),
                                           float(profile.v_start), float(profile.v_end),
                                           limits))
    rate_limit = (1.0 + tolerances.PROFILE_LIMIT_RELATIVE) * (1.0 - options.constraint_margin)
    best = profile
    for block in (0, 1):
        below = best.duration - MIN_GAIN * max(best.duration, 1.0)
        durations, Ts, Js = _candidates(best, length, block, limits)
        row = 0
        while row < durations.size:
            row = _first_passing(durations, Ts, Js, row, best, below, options, limits, args,
                                 rate_limit)
            if row < 0:
                break
            try:
                sloped = SCurveProfile(Ts[row], Js[row], best.v_start)
            except ValueError:  # a block that does not close to rounding: keep the flat one
                row += 1
                continue
            if (abs(sloped.v_end - profile.v_end) <= _END_RELATIVE * max(profile.v_end, 1.0)
                    and abs(sloped.length - length) <= _END_RELATIVE * max(length, 1.0)):
                best = sloped
                break
            row += 1
    return best


def _first_passing(durations: np.ndarray, Ts: np.ndarray, Js: np.ndarray, row: int,
                   best: SCurveProfile, below: float, options: AsymmetricOptions,
                   limits: SegmentLimits, args: tuple | None, rate_limit: float) -> int:
    """Return the first row from ``row`` on shorter than ``below`` (s) that passes, or -1.

    By :func:`~toas_planner.scurve.compiled.first_passing` with the
    limits' tabulated arguments ``args``; where they are None (numba
    missing, limits in other forms) or :data:`_COMPILED` is False,
    :func:`_passes` per row, the first test and then the dense one (the
    same times and tests, in numpy).
    """
    if _COMPILED and args is not None:
        from toas_planner.scurve import compiled

        speed, rate = args

        found = compiled.first_passing(
            Ts[row:], Js[row:], float(best.v_start), float(best.v_peak), float(below),
            float(options.verify_dt), float(options.verify_dx), int(options.verify_per_phase),
            _FIRST_TEST_POINTS, float(_MAX_SAMPLES), speed, rate, float(rate_limit))
        return -1 if found < 0 else row + found
    for k in range(row, durations.size):
        if not durations[k] < below:
            return -1
        if all(_passes(Ts[k], Js[k], best.v_start, best.v_peak, options, limits, rate_limit,
                       dense) for dense in (False, True)):
            return k
    return -1
