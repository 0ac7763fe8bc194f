"""Time-optimal jerk-limited speed transitions and peak-speed search.

A change of path speed by dv >= 0 from rest acceleration to rest
acceleration, with jerk limit J and acceleration limit A, is fastest with
phases T1 = T3 = min(A/J, sqrt(dv/J)) and T2 = max(0, dv/A - A/J): the
acceleration limit is reached iff dv > A^2/J (the A^2/J^2 printed in Eq. 7 is
a typo). The speed curve of such a block is point-symmetric about its
midpoint, so its distance is exactly (v0 + v1)/2 times its duration, which
is why the "trapezoidal" Eq. 7-8 are exact.

These closed forms build the constant-limit time-optimal profile (the TSS
baseline and the seed of the WOA search).
"""

import math

import numpy as np
from scipy.optimize import brentq


def transition_phases(dv: float | np.ndarray, a_max: float | np.ndarray,
                      j_max: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (T1, T2) of the fastest block changing speed by ``dv``.

    Parameters
    ----------
    dv : float or ndarray
        Speed change magnitude (m/s), >= 0.
    a_max, j_max : float
        Acceleration (m/s^2) and jerk (m/s^3) limits.

    Returns
    -------
    t1, t2 : ndarray
        Jerk-phase duration T1 = T3 (s) and constant-acceleration duration (s).
    """
    dv = np.maximum(np.asarray(dv, dtype=float), 0.0)
    saturated = dv * j_max > a_max * a_max
    t1 = np.where(saturated, a_max / j_max, np.sqrt(dv / j_max))
    t2 = np.where(saturated, dv / a_max - a_max / j_max, 0.0)
    return t1, t2


def transition_time(dv: float | np.ndarray, a_max: float | np.ndarray,
                    j_max: float | np.ndarray) -> float | np.ndarray:
    """Return the duration (s) of the fastest block changing speed by ``dv`` (float for floats)."""
    t1, t2 = transition_phases(dv, a_max, j_max)
    return 2.0 * t1 + t2


def block_distance(v0: float | np.ndarray, v1: float | np.ndarray, a_max: float | np.ndarray,
                   j_max: float | np.ndarray) -> float | np.ndarray:
    """Return the distance (m) of the fastest block from speed v0 to v1 (a float for floats)."""
    v0 = np.asarray(v0, dtype=float)
    v1 = np.asarray(v1, dtype=float)
    return 0.5 * (v0 + v1) * transition_time(np.abs(v1 - v0), a_max, j_max)


def peak_distance(v_peak: float | np.ndarray, v_start: float | np.ndarray,
                  v_end: float | np.ndarray, a_acc: float | np.ndarray, a_dec: float | np.ndarray,
                  j_acc: float | np.ndarray, j_dec: float | np.ndarray) -> float | np.ndarray:
    """Return the distance (m) of accelerating to ``v_peak`` and braking to ``v_end``."""
    return (block_distance(v_start, v_peak, a_acc, j_acc)
            + block_distance(v_peak, v_end, a_dec, j_dec))


def max_peak_velocity(length: float, v_start: float, v_end: float, v_cap: float, a_acc: float,
                      a_dec: float, j_acc: float, j_dec: float) -> float | None:
    """Largest peak speed of an accelerate-cruise-brake profile of length L.

    Parameters
    ----------
    length : float
        Segment length (m).
    v_start, v_end : float
        Boundary speeds (m/s).
    v_cap : float
        Upper bound of the peak speed (m/s), >= max(v_start, v_end).
    a_acc, a_dec, j_acc, j_dec : float
        Acceleration/deceleration (m/s^2) and jerk (m/s^3) limits of the
        two blocks.

    Returns
    -------
    float or None
        The peak speed (m/s); ``v_cap`` when a cruise phase remains; None
        when even the direct transition v_start -> v_end is longer than L.
    """
    # Float twin of peak_distance (same bits, no array overhead: the numpy
    # version was most of the WOA seed search's time).
    vs, ve = float(v_start), float(v_end)
    aa, ad, ja, jd = float(a_acc), float(a_dec), float(j_acc), float(j_dec)

    def distance(vp: float) -> float:
        return _block_distance_float(vs, vp, aa, ja) + _block_distance_float(vp, ve, ad, jd)

    v_low = max(v_start, v_end)
    if distance(float(v_cap)) <= length:
        return float(v_cap)
    if distance(float(v_low)) > length:
        return None
    # Both blocks acceleration-saturated: distance is quadratic in v_peak.
    # Squares as products: ``x ** 2`` is libm's pow, which is not always
    # correctly rounded (and compiled.peak_speed_loop forms x * x). Divisions
    # as the compiled loop's (numpy's): by zero an infinity or NaN, not an
    # exception (a zero acceleration: that block's speed change never ends).
    L = float(length)
    qa = _quotient(0.5, aa) + _quotient(0.5, ad)
    qb = _quotient(0.5 * aa, ja) + _quotient(0.5 * ad, jd)
    qc = (_quotient(-(vs * vs), 2.0 * aa) + _quotient(vs * aa, 2.0 * ja)
          - _quotient(ve * ve, 2.0 * ad) + _quotient(ve * ad, 2.0 * jd) - L)
    disc = qb * qb - 4.0 * qa * qc
    if disc >= 0.0:
        vp = _quotient(-qb + math.sqrt(disc), 2.0 * qa)
        if (v_low <= vp <= v_cap and (vp - v_start) * j_acc >= a_acc * a_acc
                and (vp - v_end) * j_dec >= a_dec * a_dec):
            return float(vp)
    # Otherwise distance is monotone in v_peak: bracketing root search.
    return float(brentq(lambda vp: distance(vp) - length, v_low, v_cap,
                        xtol=1e-15 * max(v_cap, 1e-300), rtol=1e-15, maxiter=200))


def _block_distance_float(v0: float, v1: float, a_max: float, j_max: float) -> float:
    """:func:`block_distance` of Python floats, operation for operation (same bits).

    A division by zero gives numpy's infinity or NaN (as the compiled
    ``_block_distance``), not an exception.
    """
    dv = abs(v1 - v0)
    if dv * j_max > a_max * a_max:
        t1 = a_max / j_max if j_max else _quotient(a_max, j_max)
        t2 = (dv / a_max if a_max else _quotient(dv, a_max)) - t1
    else:
        t1, t2 = math.sqrt(dv / j_max if j_max else _quotient(dv, j_max)), 0.0
    return 0.5 * (v0 + v1) * (2.0 * t1 + t2)


def _quotient(x: float, y: float) -> float:
    """Return ``x / y`` as numpy divides floats: by zero +-inf (0 or NaN: NaN), no warning."""
    if y != 0.0:  # (a NaN y too)
        return x / y
    if x != x or x == 0.0:
        return math.nan
    return math.copysign(math.inf, x) * math.copysign(1.0, y)


def cruise_profile_durations(length: float, v_start: float, v_end: float | np.ndarray,
                             v_peak: np.ndarray, a_acc: float | np.ndarray,
                             a_dec: float | np.ndarray, j_acc: float | np.ndarray,
                             j_dec: float | np.ndarray) -> np.ndarray:
    """Durations of accelerate-to-``v_peak``, cruise, brake-to-``v_end`` profiles.

    Parameters
    ----------
    length : float
        Segment length (m).
    v_start : float
        Start speed (m/s).
    v_end : float or ndarray, shape (M,)
        End speed(s) (m/s).
    v_peak : ndarray, shape (M,)
        Cruise speeds (m/s), each >= max(v_start, v_end) and small enough
        that the two blocks fit into ``length``; must be > 0.
    a_acc, a_dec, j_acc, j_dec : float or ndarray, shape (M,)
        Block limits.

    Returns
    -------
    ndarray, shape (M, 7)
        Phase durations (s); T4 is clipped at 0 against rounding.
    """
    v_peak = np.atleast_1d(np.asarray(v_peak, dtype=float))
    t1, t2 = transition_phases(v_peak - v_start, a_acc, j_acc)
    t5, t6 = transition_phases(v_peak - v_end, a_dec, j_dec)
    gap = length - peak_distance(v_peak, v_start, v_end, a_acc, a_dec, j_acc, j_dec)
    t4 = np.maximum(gap, 0.0) / v_peak
    return np.stack([t1, t2, t1, t4, t5, t6, t5], axis=1)


def max_end_velocity(length: float, v_start: float, v_end_cap: float, a_acc: float,
                     j_acc: float) -> float:
    """Largest end speed reachable by accelerating only over distance L.

    Parameters
    ----------
    length : float
        Segment length (m).
    v_start : float
        Start speed (m/s).
    v_end_cap : float
        Upper bound (m/s) on the end speed, > v_start.
    a_acc, j_acc : float
        Acceleration (m/s^2) and jerk (m/s^3) limits.

    Returns
    -------
    float
        The end speed (m/s): ``v_end_cap`` if reachable within L, else the
        speed at which the fastest block is exactly L long.
    """
    vs, aa, ja = float(v_start), float(a_acc), float(j_acc)

    def gap(v1: float) -> float:
        # block_distance on floats (the same bits; brentq asks ~10 times).
        return _block_distance_float(vs, float(v1), aa, ja) - length

    if gap(v_end_cap) <= 0.0:
        return float(v_end_cap)
    return float(brentq(gap, v_start, v_end_cap, xtol=1e-15 * v_end_cap, rtol=1e-15,
                        maxiter=200))
