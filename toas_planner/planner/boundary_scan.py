"""Look-ahead scans on segment-boundary speeds, shared by every segmented method.

A jerk-limited change of speed from ``v0`` to ``v1`` that starts and ends at
zero acceleration, with peak acceleration ``a`` and jerk ``j``, travels
(paper Eq. 7-8, exact for this symmetric-jerk shape)::

    (v0 + v1) sqrt(|v1 - v0| / j)                   if |v1 - v0| <= a^2 / j
    (v0 + v1) / 2 (|v1 - v0| / a + a / j)           otherwise

(the same distance as :func:`toas_planner.scurve.transitions.block_distance`,
written in this form because the scans' results are pinned bit for bit by the
trajectory-hash test). The bidirectional look-ahead (paper ref. [35]) makes
boundary speeds consistent with it: a backward scan lowers each boundary speed
to what can still be decelerated to the next one within the segment, a forward
scan lowers it to what can be reached from the previous one.
"""

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike

from toas_planner.scurve.tables import HAVE_NUMBA

#: Bisection steps for speeds (relative resolution ~ 2**-60).
_BISECTION_STEPS = 60


#: ``compiled.reach_bisect_loop`` once loaded (:func:`_reach_bisect`).
_REACH_BISECT: Optional[Callable[..., float]] = None


def _reach_bisect() -> Callable[..., float]:
    """Return ``toas_planner.scurve.compiled.reach_bisect_loop``, imported once.

    Not at the top: this module stays usable without loading numba; kept
    after the first call, as :func:`max_reachable_speed` is asked ~10^3
    times a plan.
    """
    global _REACH_BISECT
    if _REACH_BISECT is None:
        from toas_planner.scurve import compiled
        _REACH_BISECT = compiled.reach_bisect_loop
    return _REACH_BISECT


def speed_change_distance(v0: float | np.ndarray, v1: float | np.ndarray,
                          a_max: float | np.ndarray,
                          j_max: float | np.ndarray) -> float | np.ndarray:
    """Return the distance a jerk-limited speed change ``v0 -> v1`` needs.

    Parameters
    ----------
    v0, v1 : float or numpy.ndarray
        Start and end speed (m/s), >= 0 (either order).
    a_max : float or numpy.ndarray
        Acceleration bound (m/s^2), > 0.
    j_max : float or numpy.ndarray
        Jerk bound (m/s^3), > 0.

    Returns
    -------
    float or numpy.ndarray
        Distance (m).
    """
    v0, v1 = np.asarray(v0, dtype=float), np.asarray(v1, dtype=float)
    dv = np.abs(v1 - v0)
    short = dv <= a_max ** 2 / j_max
    d_short = (v0 + v1) * np.sqrt(dv / j_max)
    d_long = 0.5 * (v0 + v1) * (dv / a_max + a_max / j_max)
    out = np.where(short, d_short, d_long)
    return float(out) if out.ndim == 0 else out


def _speed_change_distance_float(v0: float, v1: float, a_max: float, j_max: float) -> float:
    """:func:`speed_change_distance` of Python floats, operation for operation."""
    dv = abs(v1 - v0)
    if dv <= a_max ** 2 / j_max:
        return (v0 + v1) * math.sqrt(dv / j_max)
    return 0.5 * (v0 + v1) * (dv / a_max + a_max / j_max)


def max_reachable_speed(v0: float, distance: float, a_max: float, j_max: float,
                        v_cap: float = np.inf) -> float:
    """Return the largest ``v1 >= v0`` reachable from ``v0`` within ``distance``.

    The same number answers the backward question: the largest speed from
    which ``v0`` can still be reached by braking within ``distance``.

    Parameters
    ----------
    v0 : float
        Speed at one end (m/s), >= 0.
    distance : float
        Available distance (m), >= 0.
    a_max, j_max : float
        Acceleration (m/s^2) and jerk (m/s^3) bounds, > 0.
    v_cap : float, optional
        No answer above this (m/s).

    Returns
    -------
    float
        ``v1`` (m/s), ``v0 <= v1 <= max(v0, v_cap)``.
    """
    # Python floats first: the same IEEE operations as on the callers' numpy
    # scalars, without numpy's scalar arithmetic (~10^3 calls a plan).
    v0f, af, jf, df = float(v0), float(a_max), float(j_max), float(distance)
    if v0f >= v_cap:
        return v0f
    # Upper bracket: with constant a_max alone, v1^2 <= v0^2 + 2 a d.
    # (math.sqrt of a float >= 0: numpy's correctly rounded square root, the
    # same bits without an array scalar; numpy's NaN where there is none.)
    square = v0f * v0f + 2.0 * af * df
    hi = float(min(v_cap, (math.sqrt(square) if square >= 0.0 else np.sqrt(square)) + 1e-12))
    # The bisection runs on floats (_speed_change_distance_float, same bits
    # as speed_change_distance without its array overhead: 60 calls a scan).
    if HAVE_NUMBA:
        # The same bisection compiled (tested bit for bit): the scans of a
        # long path (long_02 of the suite: 8000 calls, 490 000 distances)
        # took a tenth of its plan in this loop.
        bisect = _REACH_BISECT or _reach_bisect()
        return float(bisect(v0f, hi, af, jf, af ** 2 / jf, af / jf, df, _BISECTION_STEPS))
    return _max_reachable_speed_float(v0f, hi, af, jf, df)


def _max_reachable_speed_float(v0f: float, hi: float, af: float, jf: float,
                               distance: float) -> float:
    """Return the bisection of :func:`max_reachable_speed` in Python floats (the reference)."""
    if _speed_change_distance_float(v0f, float(hi), af, jf) <= distance:
        return float(hi)
    lo = v0f
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if _speed_change_distance_float(v0f, mid, af, jf) <= distance:
            lo = mid
        else:
            hi = mid
    return lo


def envelope_cap_numpy(s_b: float, s: ArrayLike, v_lim: ArrayLike, a_max: float,
                       j_max: float) -> float:
    """Return the highest speed at ``s_b`` from which the limit is never crossed (numpy).

    For every sample ``(s, v_lim)``: the speed at ``s_b`` from which
    ``v_lim`` can still be reached within ``|s - s_b|`` by one jerk-limited
    speed change (:func:`speed_change_distance`, braking ahead of ``s_b``,
    accelerating behind it); the minimum of these. Vectorised bisection
    (60 steps, relative resolution ~1e-18). The reference of
    :func:`envelope_cap`.

    Parameters
    ----------
    s_b : float
        Where the speed is capped (m).
    s, v_lim : array_like
        (K,) samples of the speed limit (m, m/s).
    a_max, j_max : float
        Acceleration (m/s^2) and jerk (m/s^3) bounds, > 0.

    Returns
    -------
    float
        The cap (m/s); inf without samples.
    """
    d = np.abs(np.asarray(s, dtype=float) - s_b)
    v1 = np.asarray(v_lim, dtype=float)
    lo = v1.copy()
    hi = np.sqrt(v1 * v1 + 2.0 * a_max * d) + 1e-12
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        fits = speed_change_distance(v1, mid, a_max, j_max) <= d
        lo = np.where(fits, mid, lo)
        hi = np.where(fits, hi, mid)
    return float(np.min(lo)) if lo.size else np.inf


def envelope_cap(s_b: float, s: ArrayLike, v_lim: ArrayLike, a_max: float,
                 j_max: float) -> float:
    """Return :func:`envelope_cap_numpy`, by a compiled loop when numba is installed.

    The same number bit for bit (tested): the loop does the reference's
    operations per sample and skips only work that cannot change the
    minimum. It was the largest item of a TOAS plan's profile (a quarter
    of the butterfly's CPU time: ~500 calls of 60 numpy steps each).

    Parameters
    ----------
    s_b, s, v_lim, a_max, j_max
        As :func:`envelope_cap_numpy`.

    Returns
    -------
    float
        The cap (m/s); inf without samples.
    """
    if not HAVE_NUMBA:
        return envelope_cap_numpy(s_b, s, v_lim, a_max, j_max)
    from toas_planner.scurve import compiled

    s_arr = np.ascontiguousarray(s, dtype=float)
    v_arr = np.ascontiguousarray(v_lim, dtype=float)
    if s_arr.shape != v_arr.shape or s_arr.ndim != 1:
        # Let numpy broadcast (or refuse) odd shapes as the reference does.
        return envelope_cap_numpy(s_b, s, v_lim, a_max, j_max)
    # Formed as speed_change_distance forms them, from the same objects.
    short_dv = a_max ** 2 / j_max
    a_over_j = a_max / j_max
    return float(compiled.envelope_cap_loop(float(s_b), s_arr, v_arr, float(a_max),
                                            float(j_max), float(short_dv), float(a_over_j),
                                            _BISECTION_STEPS))


@dataclass(frozen=True)
class BoundaryScan:
    """Result of :func:`scan_boundary_speeds`.

    Attributes
    ----------
    v : numpy.ndarray
        (M+1,) consistent boundary speeds (m/s).
    start_lowered : bool
        True when the path's start speed had to be lowered (infeasible
        request: the caller must not silently start slower).
    end_lowered : bool
        True when the path's end speed had to be lowered.
    """

    v: np.ndarray
    start_lowered: bool
    end_lowered: bool


def scan_boundary_speeds(v_requested: np.ndarray, lengths: np.ndarray, a_acc: float | np.ndarray,
                         a_dec: float | np.ndarray, j_max: float | np.ndarray,
                         compiled: bool = True) -> BoundaryScan:
    """Make boundary speeds reachable: backward scan, then forward scan.

    Parameters
    ----------
    v_requested : numpy.ndarray
        (M+1,) upper bounds on the speed at each boundary (m/s), >= 0; the
        first and last are the path's start and end speeds.
    lengths : numpy.ndarray
        (M,) segment lengths (m), > 0.
    a_acc, a_dec : float or numpy.ndarray
        Acceleration / deceleration bounds per segment (m/s^2), > 0.
    j_max : float or numpy.ndarray
        Jerk bound per segment (m/s^3), > 0.
    compiled : bool, optional
        Run both scans as one compiled loop when numba is installed (False:
        the Python loops over :func:`max_reachable_speed`; both give the
        same bits).

    Returns
    -------
    BoundaryScan
        After it, for every segment ``i``: ``v[i+1]`` is reachable from
        ``v[i]`` and ``v[i+1]`` can be braked to from ``v[i]``, within
        ``lengths[i]``.
    """
    v = np.array(v_requested, dtype=float)
    lengths = np.asarray(lengths, dtype=float)
    m = lengths.size
    if v.shape != (m + 1,):
        raise ValueError(f"v_requested must have shape ({m + 1},), got {v.shape}")
    # (The arrays' own methods: the same tests without numpy's Python layers;
    # a plan scans ~10 times.)
    if (v < 0.0).any() or not np.isfinite(v).all():
        raise ValueError("v_requested must be finite and >= 0")
    if not (lengths > 0.0).all():
        raise ValueError("lengths must be > 0")
    a_acc, a_dec, j_max = (_per_segment(x, m) for x in (a_acc, a_dec, j_max))
    v_start, v_end = v[0], v[-1]
    if HAVE_NUMBA and compiled:
        _compiled_scan(v, lengths, a_acc, a_dec, j_max)
    else:
        for i in range(m - 1, -1, -1):
            v[i] = min(v[i], max_reachable_speed(v[i + 1], lengths[i], a_dec[i], j_max[i]))
        for i in range(m):
            v[i + 1] = min(v[i + 1], max_reachable_speed(v[i], lengths[i], a_acc[i], j_max[i]))
    v.setflags(write=False)
    return BoundaryScan(v, bool(v[0] < v_start), bool(v[-1] < v_end))


def _per_segment(x: float | np.ndarray, m: int) -> np.ndarray:
    """Return ``np.broadcast_to(np.asarray(x, dtype=float), (m,))``; ``x`` itself where it is that.

    (The scans only read it; ``broadcast_to`` was a third of a scan's cost.)
    """
    if type(x) is np.ndarray and x.shape == (m,) and x.dtype == np.float64:
        return x
    return np.broadcast_to(np.asarray(x, dtype=float), (m,))


def _compiled_scan(v: np.ndarray, lengths: np.ndarray, a_acc: np.ndarray, a_dec: np.ndarray,
                   j_max: np.ndarray) -> None:
    """Run both scans on ``v`` in place as ``compiled.scan_loop`` (bit for bit the loops).

    The bisection's ``a ** 2 / j`` and ``a / j`` are formed here in Python
    floats, as :func:`max_reachable_speed` forms them (a power is not left
    to the compiler).
    """
    from toas_planner.scurve import compiled as loops

    loops.scan_loop(v, np.ascontiguousarray(lengths, dtype=float),
                    *_scan_bounds(a_acc, a_dec, j_max), _BISECTION_STEPS)


#: :func:`_scan_bounds` by the bytes of its three arrays (a pure function of
#: them; a plan's scans share a few: its bounds change only where a repair
#: lowers a segment's acceleration).
_SCAN_BOUNDS: dict[tuple[bytes, bytes, bytes], tuple[np.ndarray, ...]] = {}


def _scan_bounds(a_acc: np.ndarray, a_dec: np.ndarray, j_max: np.ndarray
                 ) -> tuple[np.ndarray, ...]:
    """Return the bound arrays of ``compiled.scan_loop`` after ``v`` and ``lengths``.

    ``(a_acc, a_dec, j, a_acc ** 2 / j, a_dec ** 2 / j, a_acc / j, a_dec / j)``
    per segment, (M,) each, formed once per distinct ``(a_acc, a_dec, j_max)``
    and kept read-only (the same numbers as forming them again).
    """
    key = (a_acc.tobytes(), a_dec.tobytes(), j_max.tobytes())
    hit = _SCAN_BOUNDS.get(key)
    if hit is not None:
        return hit
    acc_c, dec_c, j_c = (np.array(x, dtype=float) for x in (a_acc, a_dec, j_max))
    if bool(np.all(np.isfinite(acc_c)) and np.all(np.isfinite(dec_c))
            and np.all(j_c > 0.0) and np.all(np.isfinite(j_c))):
        # The same numbers without a Python loop over the segments: the
        # squares by Python's ``**`` once per distinct bound (libm's pow, as
        # above; a path's segments share a few), the quotients elementwise
        # (IEEE division either way).
        hit = (acc_c, dec_c, j_c, _python_squares(acc_c) / j_c, _python_squares(dec_c) / j_c,
               acc_c / j_c, dec_c / j_c)
    else:
        jf = [float(x) for x in j_max]
        acc = [float(x) for x in a_acc]
        dec = [float(x) for x in a_dec]
        hit = (np.array(acc), np.array(dec), np.array(jf),
               np.array([a ** 2 / j for a, j in zip(acc, jf)]),
               np.array([a ** 2 / j for a, j in zip(dec, jf)]),
               np.array([a / j for a, j in zip(acc, jf)]),
               np.array([a / j for a, j in zip(dec, jf)]))
    for arr in hit:
        # Shared by every later scan with these bounds: a write would change them all.
        arr.setflags(write=False)
    if len(_SCAN_BOUNDS) >= 64:
        _SCAN_BOUNDS.clear()
    _SCAN_BOUNDS[key] = hit
    return hit


def _python_squares(x: np.ndarray) -> np.ndarray:
    """Return ``[float(a) ** 2 for a in x]`` as an array, (M,) of finite (M,) ``x``.

    Python's power (libm's ``pow``, not always the correctly rounded product
    ``a * a`` numpy may form), taken once per distinct value.
    """
    values, where = np.unique(x, return_inverse=True)
    return np.array([a ** 2 for a in values.tolist()], dtype=float)[where.reshape(-1)]


#: Scales of the end-effector deceleration and jerk of the braking blocks
#: :func:`approach_speed` tries (both scaled, as the segment searches' seeds
#: scale a block: ``config/woa.yaml`` ``seed_jerk_scales``).
APPROACH_SCALES = tuple(round(1.0 - 0.05 * k, 2) for k in range(15))

#: Samples per jerk ramp and on the plateau of a braking block.
_APPROACH_SAMPLES = (24, 16, 24)

#: Bisection steps of :func:`approach_speed` (relative resolution ~ 2**-12).
_APPROACH_STEPS = 12


@functools.lru_cache(maxsize=8)
def _unit_grids(samples: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """Return ``np.linspace(0, 1, k)[None, :]`` per ``k`` of ``samples``, read-only (once)."""
    grids = []
    for k in samples:
        grid = np.linspace(0.0, 1.0, k)[None, :]
        grid.setflags(write=False)
        grids.append(grid)
    return tuple(grids)


def braking_block(v0: ArrayLike, v1: float, a_max: ArrayLike, j_max: ArrayLike,
                  samples: tuple[int, int, int] = _APPROACH_SAMPLES
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return samples of jerk-limited braking blocks ``v0 -> v1`` (``v0 >= v1``).

    The block of the boundary scans (:func:`speed_change_distance`): jerk
    ``-j_max`` up to the peak deceleration (``a_max``, or less where the
    speed change is too small to reach it), a plateau, jerk ``+j_max`` back
    to zero; zero acceleration at both ends.

    Parameters
    ----------
    v0 : float or array_like
        (F,) start speeds (m/s), ``>= v1``.
    v1 : float
        End speed (m/s), >= 0.
    a_max, j_max : float or array_like
        (F,) peak decelerations (m/s^2) and jerks (m/s^3), > 0.
    samples : tuple of int, optional
        Samples on the first ramp, the plateau and the second ramp (each
        phase's both ends included).

    Returns
    -------
    x, v, a : numpy.ndarray
        (F, K) distance from each block's start (m), speed (m/s) and path
        acceleration (m/s^2, <= 0); ``x[:, -1]`` are the blocks' lengths.
    """
    v0, a_max, j_max = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (v0, a_max, j_max))
    dv = np.maximum(v0 - float(v1), 0.0)
    a_pk = np.where(dv > a_max ** 2 / j_max, a_max, np.sqrt(dv * j_max))
    t_ramp = (a_pk / j_max)[:, None]
    t_flat = np.where(a_pk > 0.0, dv / np.maximum(a_pk, 1e-300) - t_ramp[:, 0], 0.0)
    u = _unit_grids(tuple(samples))
    t1, t2, t3 = t_ramp * u[0], np.maximum(t_flat, 0.0)[:, None] * u[1], t_ramp * u[2]
    v0c, a_c, j_c = v0[:, None], a_pk[:, None], j_max[:, None]
    x1 = v0c * t1 - j_c * t1 ** 3 / 6.0
    v1s = v0c - 0.5 * j_c * t1 ** 2
    va, xa = v1s[:, -1:], x1[:, -1:]
    x2 = xa + va * t2 - 0.5 * a_c * t2 ** 2
    v2s = va - a_c * t2
    vb, xb = v2s[:, -1:], x2[:, -1:]
    x3 = xb + vb * t3 - 0.5 * a_c * t3 ** 2 + j_c * t3 ** 3 / 6.0
    v3s = vb - a_c * t3 + 0.5 * j_c * t3 ** 2
    x = np.concatenate((x1, x2, x3), axis=1)
    v = np.maximum(np.concatenate((v1s, v2s, v3s), axis=1), 0.0)
    a = np.concatenate((-j_c * t1, np.broadcast_to(-a_c, t2.shape), -a_c + j_c * t3), axis=1)
    return x, v, a


def _blocks_fit(blocks_fit: Callable[..., Optional[np.ndarray]], v0: np.ndarray, v1: float,
                a_max: np.ndarray, j_max: np.ndarray, s_end: float, limit: float,
                samples: tuple[int, int, int] = _APPROACH_SAMPLES) -> Optional[np.ndarray]:
    """Return ``blocks_fit``'s answer for the braking blocks ``v0 -> v1`` ending at ``s_end``.

    Each block's peak deceleration, ramp and plateau times and its ramps'
    cubes ``t ** 3`` as :func:`braking_block` forms them (numpy's ``power``:
    its kernel is chosen by the CPU, so the cubes are not left to the
    compiled loop); the samples and their check are ``blocks_fit``'s
    (:func:`toas_planner.planner.repair.joint_blocks_fit`). None where a
    sample is not finite.

    Parameters
    ----------
    v0, a_max, j_max : numpy.ndarray
        (F,) start speeds (m/s), peak decelerations (m/s^2), jerks (m/s^3).
    v1, s_end, limit : float
        End speed (m/s), where the blocks end (m), the largest joint ratio.
    """
    dv = np.maximum(v0 - float(v1), 0.0)
    a_pk = np.where(dv > a_max ** 2 / j_max, a_max, np.sqrt(dv * j_max))
    t_ramp = a_pk / j_max
    t_flat = np.maximum(np.where(a_pk > 0.0, dv / np.maximum(a_pk, 1e-300) - t_ramp, 0.0), 0.0)
    u = _unit_grids(tuple(samples))
    cube1 = (t_ramp[:, None] * u[0]) ** 3
    # The two ramps share their grid by default (the same products, the same cubes).
    cube3 = cube1 if samples[2] == samples[0] else (t_ramp[:, None] * u[2]) ** 3
    return blocks_fit(s_end, v0, a_pk, t_ramp, t_flat, j_max, cube1, cube3, u[0][0], u[1][0],
                      u[2][0], limit)


def approach_speed(s_end: float, v_end: float, length: float, a_max: float, j_max: float,
                   ratio: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                   limit: float = 1.0,
                   rows_fit: Optional[Callable[[np.ndarray, np.ndarray, np.ndarray, float],
                                               np.ndarray]] = None,
                   blocks_fit: Optional[Callable[..., Optional[np.ndarray]]] = None) -> float:
    """Return the highest speed from which one braking block reaches ``v_end`` at ``s_end``.

    The boundary scans give a segment the end-effector deceleration; near
    a stop the joints may allow less (at ``sd -> 0`` the joint acceleration
    is ``q' sdd`` alone, and on the way down ``q'' sd^2`` adds to it). Here
    the braking blocks of :func:`braking_block` placed to end at ``s_end``
    (peak deceleration and jerk :data:`APPROACH_SCALES` of ``a_max`` and
    ``j_max``, at most ``length`` long) are checked against the joint
    constraint ``ratio(s, sd, sdd) <= limit`` at their samples, the start
    speed of each bisected (all scales at once); the highest one is
    returned. Only the block is checked (not a cruise before it), and the
    bisection takes the fits of a block as falling with its start speed: a
    cap from one family of profiles, not a search: a segment search may
    find more, or less.

    Parameters
    ----------
    s_end : float
        Where the block ends (m).
    v_end : float
        Speed there (m/s), >= 0.
    length : float
        Longest block (m), > 0: the segment's length.
    a_max, j_max : float
        End-effector deceleration (m/s^2) and jerk (m/s^3) bounds, > 0.
    ratio : callable
        ``ratio(s, sd, sdd) -> (K,)`` largest joint-limit ratio at (K,)
        samples (m, m/s, m/s^2), e.g.
        :func:`toas_planner.planner.repair.joint_ratio`.
    limit : float, optional
        Largest admissible ratio (<= 1: the searches' own margin).
    rows_fit : callable, optional
        ``rows_fit(s, sd, sdd, limit) -> (R,)`` bool of (R, K) samples, equal
        to ``np.all(ratio(...).reshape(R, K) <= limit, axis=1)``
        (:func:`toas_planner.planner.repair.joint_rows_fit`, compiled);
        default: that expression.
    blocks_fit : callable, optional
        The blocks' samples and ``rows_fit`` in one compiled loop
        (:func:`toas_planner.planner.repair.joint_blocks_fit`, the same
        answers: tested); where it answers None (a sample not finite), and
        without it, the blocks are formed by :func:`braking_block`.

    Returns
    -------
    float
        Start speed (m/s), ``>= v_end``; ``v_end`` when no block fits.
    """
    f = np.asarray(APPROACH_SCALES, dtype=float)
    a, j = f * a_max, f * j_max
    lo = np.full(f.size, float(v_end))
    hi = np.array([max_reachable_speed(v_end, length, ai, ji) for ai, ji in zip(a, j)])

    def fits(v0: np.ndarray, rows: slice | np.ndarray = slice(None)) -> np.ndarray:
        if blocks_fit is not None:
            # ~20 numpy steps and the check's wrapper less per bisection step
            # (the diamond's two calls were ~3 ms of its plan).
            got = _blocks_fit(blocks_fit, v0, v_end, a[rows], j[rows], s_end, limit)
            if got is not None:
                return got
        x, v, acc = braking_block(v0, v_end, a[rows], j[rows])
        s = s_end - x[:, -1:] + x
        if rows_fit is not None:
            return rows_fit(s, v, acc, limit)
        r = ratio(s.ravel(), v.ravel(), acc.ravel())
        return np.all(r.reshape(x.shape) <= limit, axis=1)

    ok = fits(hi)
    if ok[0]:  # the end-effector block fits: nothing is faster (hi falls with the scale)
        return float(hi[0])
    lo[ok] = hi[ok]
    # Only the largest start speed is returned, and each scale's stays in
    # [lo, hi]: a scale whose hi is at most the best lo so far cannot raise
    # it and is not bisected further (each block's samples and fit are its
    # own, so the other scales' steps are the same). On the path suite's
    # 172 calls: 12097 blocks checked instead of at most 33540; with the
    # paper's paths (175 calls) CPU 0.60 -> 0.37 s, the same speeds.
    for _ in range(_APPROACH_STEPS):
        # (The arrays' own methods: numpy's functions add two Python layers a step.)
        rows = (~ok & (hi > lo.max())).nonzero()[0]
        if rows.size == 0:
            break
        mid = 0.5 * (lo[rows] + hi[rows])
        good = fits(mid, rows)
        lo[rows] = np.where(good, mid, lo[rows])
        hi[rows] = np.where(good, hi[rows], mid)
    return float(np.max(lo))
