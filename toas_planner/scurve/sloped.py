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
block (acceleration first), start and end levels on a coarse grid of
factors of the flat level (:data:`LEVEL_FACTORS`), each candidate's speed
change, peak speed, end speed and length the profile's own, its ramps at
the profile's ramp jerks and the plateau's jerk within ``j_max``; in order
of duration, the first candidate past a cheap first test is the centre of
a finer grid (:data:`FINE_STEPS`), whose fastest candidate that passes the
dense check is kept (where none does, or the coarse pair failed the dense
check and a faster coarse one passes, the coarse grid's first that passes
both). The dense check is the search's final
one (the same sample spacing, the compiled loop) with the constraint held at
``1 - constraint_margin`` (the search's headroom) instead of 1, so a sloped
plateau does not run closer to the joint limits than the searched profiles'
sampled checks do. A profile is replaced only where that gains at least
:data:`MIN_GAIN`. A profile that peaks (no cruise) is sloped the same way:
its peak speed is kept and the shorter blocks leave a cruise. Where the
limits are not in the tabulated forms the compiled loop reads (numba
missing), the same check runs in numpy.

:func:`sloped_one_block` builds a profile the same way for a segment whose
search found none: a cruise at the higher boundary speed and one block,
its levels searched from the flat block at its bound with no bound on the
duration. TOAS asks it where a search (or a back-off probe) fails, so a
boundary speed is not held down by the flat levels alone, and where a
searched profile barely peaks above its higher end (keeping the faster).

Both are a departure from the paper, whose plateaus are flat
(``toas_paper`` keeps them).
"""

import numpy as np

from toas_planner import tolerances
from toas_planner.scurve.candidates import SegmentProblem, tabulated_limits
from toas_planner.scurve.limits import SegmentLimits
from toas_planner.scurve.options import AsymmetricOptions
from toas_planner.scurve.profile import SCurveProfile, boundary_states, evaluate_batch
from toas_planner.scurve.profile_type import ProfileType
from toas_planner.scurve.tables import HAVE_NUMBA as _HAVE_NUMBA

#: Factors of the flat level tried for a plateau's start and end levels
#: (each pair but (1, 1)), then refined around the pair kept (:data:`FINE_STEPS`).
LEVEL_FACTORS = (0.3, 0.35, 0.4, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95, 1.0, 1.05, 1.1, 1.15,
                 1.2, 1.3, 1.45, 1.6, 1.8, 2.0)

#: Offsets of the start and end factors tried around the coarse pair found
#: (the first to pass the cheap first test). Measured on the path suite (seed
#: 20261214), against the first grid (13 factors 0.45-1.45, no refinement):
#: a full grid of 0.3-2.0 in steps of 0.05 (1224 pairs) made 33 of the 62
#: plannable paths faster and none slower, for 14 times the candidates
#: tested on the diamond; steps of 0.025, or 0.1-3.0, gained at most 0.035 s
#: more on any path. See the fourteenth round in docs/toas_rounds.md for this grid.
FINE_STEPS = (-0.05, -0.025, 0.0, 0.025, 0.05)


def _factor_pairs(factors: tuple[float, ...] = LEVEL_FACTORS, flat: bool = False
                  ) -> np.ndarray:
    """Return (2, P): every (start, end) pair of ``factors`` but (1, 1) (``flat``: every one)."""
    f_start, f_end = np.meshgrid(factors, factors, indexing="ij")
    pair = flat | ~((f_start == 1.0) & (f_end == 1.0))
    return np.stack([f_start[pair], f_end[pair]])


#: The factor pairs, formed once.
_PAIRS = _factor_pairs()

#: The pairs of :func:`sloped_one_block`: its flat block is at its bound, where
#: every factor above 1 is capped to the bound (the level of 1 again), or a
#: triangle, where a level above the flat one needs a plateau jerk above the
#: ramps' (j_max); so its coarse grid is the factors up to 1, (1, 1) the flat
#: block itself. (Measured: the same profiles as with :data:`_PAIRS` on the
#: path suite, both seeds, and on the test's seeded segments; not bit for bit
#: by construction: the refinement around a coarse pick of the flat pair, and
#: a level rebuilt one ulp below the bound, can differ.)
_PAIRS_ONE_BLOCK = _factor_pairs(tuple(f for f in LEVEL_FACTORS if f <= 1.0), flat=True)

#: Refine around the coarse pair (False: the coarse grid alone).
_REFINE = True

#: The refinement's offsets as (2, Q) pairs (the coarse pair's own among them), formed once.
_FINE = np.stack([a.ravel() for a in np.meshgrid(FINE_STEPS, FINE_STEPS, indexing="ij")])

#: Candidates tested in one compiled loop where the limits are tabulated (False:
#: :func:`_passes` per candidate in numpy, the reference; the same times and tests).
_COMPILED = True

#: Candidates formed in a compiled loop where numba is installed (False:
#: :func:`_candidate_rows` in numpy, the reference; the same rows bit for bit).
_COMPILED_CANDIDATES = True

#: Relative slack of the rows :func:`_candidates` keeps below a duration: far
#: above the rounding of two sums of seven durations (~1e-16 relative).
_BELOW_SLACK = 1e-12

#: Points per phase of the cheap first test of a candidate (:func:`_passes`).
_FIRST_TEST_POINTS = 8

#: Most samples of one dense check (as the search's, see ``asymmetric``).
_MAX_SAMPLES = 200_000

#: A candidate must end within this of the profile's end speed and length
#: (relative; :data:`~toas_planner.tolerances.REFINED_END_RELATIVE`).
_END_RELATIVE = tolerances.REFINED_END_RELATIVE

#: A sloped profile is kept only when shorter by at least this (s, and relative to
#: the duration; :data:`~toas_planner.tolerances.REFINED_MIN_GAIN_S`): a triangular
#: block "sloped" at its ramp jerk, a level already at its cap or a cruise of
#: rounding size rewrites the same motion, shorter by rounding alone.
MIN_GAIN = tolerances.REFINED_MIN_GAIN_S


def _candidates(profile: SCurveProfile, length: float, block: int, limits: SegmentLimits,
                below: float = np.inf, pairs: np.ndarray = _PAIRS
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return the block's sloped variants, fastest first: durations (K,), T, J (K, 7), pairs (K,).

    Every factor pair of ``pairs`` (2, P) (default every pair of
    :data:`LEVEL_FACTORS` but (1, 1)) as the plateau's start and end levels
    (capped at the block's bound), side by side; the last array holds each
    row's column of ``pairs``. The block's
    acceleration (magnitude, m/s^2) rises from 0 to the start level at the
    profile's ramp jerk, runs linearly to the end level over the plateau and
    falls to 0 at the profile's other ramp jerk, changing the speed by as
    much as the flat block; kept where the plateau has a positive duration,
    its jerk is within ``j_max`` and the cruise a non-negative one. Only
    those shorter than ``below`` (s) up to :data:`_BELOW_SLACK` are
    returned: :func:`_first_passing` stops at the first that is not
    shorter, and the slack keeps every row its own sum of the durations may
    still find shorter.
    """
    T = np.asarray(profile.durations, dtype=float)
    J = np.asarray(profile.jerks, dtype=float)
    first = 0 if block == 0 else 4
    empty = (np.zeros(0), np.zeros((0, 7)), np.zeros((0, 7)), np.zeros(0, dtype=np.intp))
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

        Tn = np.empty((pairs.shape[1], 7))
        Jn = np.empty((pairs.shape[1], 7))
        Pn = np.empty(pairs.shape[1], dtype=np.intp)
        k = compiled.sloped_candidates_loop(T, J, float(dv), v_in, v_peak, float(length),
                                            x_other, first, float(cap), sign, j_up, j_down,
                                            float(limits.j_max), float(level), pairs, Tn, Jn,
                                            Pn)
        if k == 0:
            return empty
        Tn, Jn, Pn = Tn[:k], Jn[:k], Pn[:k]
    else:
        Tn, Jn, Pn = _candidate_rows(T, J, float(dv), v_in, v_peak, float(length), x_other,
                                     first, float(cap), sign, j_up, j_down,
                                     float(limits.j_max), float(level), pairs)
        if Tn.shape[0] == 0:
            return empty
    durations = Tn.sum(axis=1)
    # (A stable sort of the rows kept orders them as the sort of all rows does.)
    kept = np.flatnonzero(durations < below * (1.0 + _BELOW_SLACK))
    order = kept[np.argsort(durations[kept], kind="stable")]
    return durations[order], Tn[order], Jn[order], Pn[order]


def _candidate_rows(T: np.ndarray, J: np.ndarray, dv: float, v_in: float, v_peak: float,
                    length: float, x_other: float, first: int, cap: float, sign: float,
                    j_up: float, j_down: float, j_max: float, level: float,
                    pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the kept candidates' (K, 7) durations and jerks and (K,) columns of ``pairs``.

    The work of :func:`_candidates` between the profile's block and the
    sort: ``first`` the block's first phase (0 or 4), ``dv`` its speed
    change and ``v_in`` its entry speed (m/s), ``cap`` its bound (m/s^2),
    ``sign`` +1 (accelerating) or -1, ``j_up``, ``j_down`` its ramp jerks
    (m/s^3, > 0), ``level`` its flat level (m/s^2) and ``x_other`` the
    other block's distance (m); ``pairs`` (2, P) the factor pairs, in
    order. The reference of
    :func:`~toas_planner.scurve.compiled.sloped_candidates_loop` (the same
    rows bit for bit, tested).
    """
    none = (np.zeros((0, 7)), np.zeros((0, 7)), np.zeros(0, dtype=np.intp))
    start = np.minimum(level * pairs[0], cap)
    end = np.minimum(level * pairs[1], cap)
    ramps = start * start / (2.0 * j_up) + end * end / (2.0 * j_down)
    plateau = (dv - ramps) / (0.5 * (start + end))
    with np.errstate(divide="ignore", invalid="ignore"):
        jerk = (end - start) / plateau
    ok = (plateau > 0.0) & (np.abs(jerk) <= j_max)
    if not ok.any():
        return none
    column = np.flatnonzero(ok)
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
    return Tn, Jn, column[keep]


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


def _one_block_flat(length: float, v_start: float, v_end: float, limits: SegmentLimits
                    ) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Return the flat profile of :func:`sloped_one_block` as (T, J, duration), or None.

    It cruises at ``max(v_start, v_end)`` (m/s) and changes speed in one
    block at the block's bound (or the triangle's level where that is
    lower), its ramps at ``limits.j_max``: (7,) durations (s) and jerks
    (m/s^3), and its duration as :class:`SCurveProfile` integrates it (s).
    None where the block alone is longer than ``length`` (m), or the peak
    is 0 or above ``limits.v_max``. (Not formed as a profile: most callers
    stop at its duration, and a profile's checks cost more than the rest.)
    """
    v_peak = max(v_start, v_end)
    if not 0.0 < v_peak <= limits.v_max:
        return None
    j = float(limits.j_max)
    T = np.zeros(7)
    J = np.array([j, 0.0, -j, 0.0, -j, 0.0, j])
    for first, dv, cap in ((0, v_peak - v_start, limits.a_acc_max),
                           (4, v_peak - v_end, limits.a_dec_max)):
        if dv <= 0.0:
            continue
        level = min(float(cap), float(np.sqrt(dv * j)))
        T[first] = T[first + 2] = level / j
        T[first + 1] = max(dv / level - level / j, 0.0)
    block = _integrated(T, J, float(v_start))[1]
    cruise = (length - block) / v_peak
    if cruise < 0.0:
        return None
    T[3] = cruise
    return T, J, _integrated(T, J, float(v_start))[0]


def _integrated(T: np.ndarray, J: np.ndarray, v_start: float) -> tuple[float, float]:
    """Return (duration, length) (s, m) of (7,) durations and jerks, as a profile has them.

    The same integration on the same (read-only) arrays as the profile's
    own: the same numbers, and the compiled loop's signature the warm-up
    loaded (a writable array is another type to numba, compiled anew).
    """
    T_ro, J_ro = T.copy(), J.copy()
    T_ro.setflags(write=False)
    J_ro.setflags(write=False)
    tau, x, _, _ = boundary_states(T_ro[None, :], J_ro[None, :], v_start)
    return float(tau[0, 7]), float(x[0, 7])


def sloped_one_block(length: float, v_start: float, v_end: float, limits: SegmentLimits,
                     options: AsymmetricOptions, below: float = np.inf
                     ) -> SCurveProfile | None:
    """Return a profile with one (sloped) block that passes the dense check, or None.

    For a segment whose search found no profile (or whose profile barely
    peaks above its higher end speed): where the joints allow
    more acceleration at one end of a block than at the other, every flat
    level the search can try may break a limit while a sloped one passes
    (measured on the diamond: a 81 mm segment braking into a minimum at
    0.1165 m/s could be searched from at most 0.3115 m/s, sloped from
    0.325 m/s). The profile cruises at ``max(v_start, v_end)`` and changes
    speed in one block, whose start and end levels are searched as
    :func:`slope_plateaus` searches them, from the flat block at its bound
    (the fastest flat one), with no bound on the duration (the flat one
    may fail). The same dense check as :func:`slope_plateaus` (the
    constraint held at ``1 - constraint_margin``), the same ends and length.

    Parameters
    ----------
    length : float
        Segment length (m).
    v_start, v_end : float
        Boundary speeds (m/s).
    limits : SegmentLimits
        The segment's limits, as for :func:`slope_plateaus`.
    options : AsymmetricOptions
        The search's options.
    below : float, optional
        A duration (s) the caller needs a profile to beat (a searched
        profile's, where the two are compared): where the flat block at its
        bound is not shorter, no pair can be and none is searched. (A
        profile found may still be longer: the pairs are searched at any
        duration, as where nothing is compared; measured, holding them below
        ``below`` made 7 of the 132 suite plans of two seeds slower and
        none faster, by propagation.)

    Returns
    -------
    SCurveProfile or None
        The pair the search keeps (as :func:`slope_plateaus` keeps one: the
        fastest of a coarse grid past a first test, refined; at the bound
        the flat block is the pair (1, 1)); None where the block does not
        fit in ``length``,
        ``max(v_start, v_end)`` is above ``limits.v_max``, the flat block is
        not shorter than ``below`` or no pair passes.
    """
    formed = _one_block_flat(length, v_start, v_end, limits)
    # No pair is faster than the flat block at its bound, up to rounding: a
    # pair keeps the peak and the length, so its duration is L / v_peak plus
    # the block's integral of (v_peak - v) / v_peak, and with positive levels
    # at most the bound, ramps at j_max and a plateau jerk within j_max its
    # speed is nowhere nearer the peak than the flat block's. Where that is
    # not below ``below``, none is searched.
    if formed is None or not formed[2] < below:
        return None
    # (Each block closes exactly: equal ramp times at opposite jerks.)
    flat = SCurveProfile(formed[0], formed[1], float(v_start))
    out = slope_plateaus(flat, length, limits, options, any_duration=True,
                         pairs=_PAIRS_ONE_BLOCK)
    return None if out is flat else out


def slope_plateaus(profile: SCurveProfile, length: float, limits: SegmentLimits,
                   options: AsymmetricOptions, any_duration: bool = False,
                   pairs: np.ndarray = _PAIRS) -> SCurveProfile:
    """Return ``profile`` with its plateaus sloped where that passes and is faster; else itself.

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
    any_duration : bool, optional
        True: a passing variant of ``profile``'s first sloped block is kept
        at any duration instead of only where it is faster (for a profile
        that need not pass itself, see :func:`sloped_one_block`).
    pairs : numpy.ndarray, optional
        (2, P) the coarse grid's factor pairs (default every pair of
        :data:`LEVEL_FACTORS` but (1, 1)).

    Returns
    -------
    SCurveProfile
        A profile with the same start, peak and end speeds and length (to
        1e-12 relative) and a duration shorter by at least :data:`MIN_GAIN`
        (s, relative above 1 s; with ``any_duration``, any duration), or
        ``profile`` itself.
    """
    if not profile.v_peak > 0.0:
        return profile
    args = tabulated_limits(SegmentProblem(ProfileType.TYPE_1, float(length),
                                           float(profile.v_start), float(profile.v_end),
                                           limits))
    rate_limit = (1.0 + tolerances.PROFILE_LIMIT_RELATIVE) * (1.0 - options.constraint_margin)
    best = profile
    for block in (0, 1):
        flat = best
        # (Where the profile given fails, every passing variant of it is worth
        # taking; a variant found passes the dense check whole.)
        below = (np.inf if any_duration and flat is profile
                 else tolerances.refined_below(flat.duration))
        # The coarse grid's fastest pair past the first test, then the fastest
        # pair around it that passes both (else the coarse grid's, as without
        # the refinement): one dense check per block where the first passes.
        picked = None
        # The coarse grid's candidates once per block (each later search of
        # them asks for a part of the same sorted rows).
        rows = _candidates(flat, length, block, limits, below, pairs)
        if _REFINE:
            coarse = _pick(flat, length, block, limits, below, rows, profile, options, args,
                           rate_limit, dense=False)
            if coarse is None:
                continue
            near = pairs[:, coarse[1]][:, None] + _FINE
            # (C order: the layout the compiled loop is warmed up for.)
            near = np.ascontiguousarray(near[:, (near > 0.0).all(axis=0)])
            picked = _pick(flat, length, block, limits, below,
                           _candidates(flat, length, block, limits, below, near),
                           profile, options, args, rate_limit)
            if picked is not None and picked[0].duration > coarse[0].duration:
                # The coarse pair failed the dense test: a coarse pair faster
                # than the pick that passes both, as the coarse grid alone would
                # find it (every coarse pair faster than the coarse one failed
                # the first test, so where the pick is as fast, none can be).
                faster = _pick(flat, length, block, limits, picked[0].duration, rows, profile,
                               options, args, rate_limit)
                picked = picked if faster is None else faster
        if picked is None:
            picked = _pick(flat, length, block, limits, below, rows, profile, options, args,
                           rate_limit)
        if picked is not None:
            best = picked[0]
    return best


def _pick(flat: SCurveProfile, length: float, block: int, limits: SegmentLimits,
          below: float, rows: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
          profile: SCurveProfile, options: AsymmetricOptions, args: tuple | None,
          rate_limit: float, dense: bool = True) -> tuple[SCurveProfile, int] | None:
    """Return the fastest of ``flat``'s block variants ``rows`` below ``below`` that passes.

    ``rows``: :func:`_candidates` of ``flat`` (at ``below`` or above it).
    With its column of their pairs; None where none does. ``dense`` False:
    the first test alone decides (see :func:`_passes`). Fastest first, by
    :func:`_first_passing`; one whose block does not close to rounding
    (``SCurveProfile`` refuses it), or whose end speed or length is not
    ``profile``'s (to :data:`_END_RELATIVE`), is passed over.
    """
    durations, Ts, Js, columns = rows
    row = 0
    while row < durations.size:
        row = _first_passing(durations, Ts, Js, row, flat, below, options, limits, args,
                             rate_limit, dense)
        if row < 0:
            return None
        try:
            sloped = SCurveProfile(Ts[row], Js[row], flat.v_start)
        except ValueError:  # a block that does not close to rounding: keep the flat one
            row += 1
            continue
        if (abs(sloped.v_end - profile.v_end) <= _END_RELATIVE * max(profile.v_end, 1.0)
                and abs(sloped.length - length) <= _END_RELATIVE * max(length, 1.0)):
            return sloped, int(columns[row])
        row += 1
    return None


def _first_passing(durations: np.ndarray, Ts: np.ndarray, Js: np.ndarray, row: int,
                   best: SCurveProfile, below: float, options: AsymmetricOptions,
                   limits: SegmentLimits, args: tuple | None, rate_limit: float,
                   dense: bool = True) -> int:
    """Return the first row from ``row`` on shorter than ``below`` (s) that passes, or -1.

    ``dense`` False: the first test only.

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
            _FIRST_TEST_POINTS, float(_MAX_SAMPLES), speed, rate, float(rate_limit), dense)
        return -1 if found < 0 else row + found
    for k in range(row, durations.size):
        if not durations[k] < below:
            return -1
        if all(_passes(Ts[k], Js[k], best.v_start, best.v_peak, options, limits, rate_limit,
                       test) for test in ((False, True) if dense else (False,))):
            return k
    return -1
