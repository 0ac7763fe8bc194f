"""From phase durations to block accelerations (and so jerks), Eq. 4 and 9-14.

For fixed durations the end conditions x(tau_7) = L and v(tau_7) = v_e are
*linear* in the two block accelerations (a_acc, a_dec), because the jerk of
every phase is one of +-a/T. Derivation (unit-peak block, zero start speed):

* velocity gained by the acceleration block: a_acc * A_T / 2, with
  A_T = T1 + 2 T2 + T3 (likewise C_T = T5 + 2 T6 + T7 for the deceleration);
* distance gained inside the block: a_acc * P(T1, T2, T3) with
  P = T1^2/6 + T1 T2/2 + T2^2/2 + (T1/2 + T2) T3 + T3^2/3.

So, with T = sum(T_j) and T_d = T5 + T6 + T7,

    v_e = v_s + a_acc A_T/2 - a_dec C_T/2
    L   = v_s T + a_acc (P_acc + A_T/2 (T4 + T_d)) - a_dec P_dec,

a 2x2 system (Type 1) that is solved in closed form here instead of
transcribing the misprinted Eq. 9. With an empty deceleration block the
distance equation alone gives a_acc and the end speed is an output
(Type 2.1, Eq. 11-12); with an empty acceleration block it gives a_dec
(Type 2.2, Eq. 13-14); with both empty only the cruise remains (Type 2.3).
Every function is vectorised over a population of duration vectors.
"""

from typing import Any

import numpy as np


def block_coefficients(durations: np.ndarray) -> dict[str, np.ndarray]:
    """Return the linear coefficients of the two blocks.

    Parameters
    ----------
    durations : ndarray, shape (N, 7)
        Phase durations (s).

    Returns
    -------
    dict of ndarray, shape (N,)
        ``A_T``, ``C_T`` (s): velocity gain per unit block acceleration
        times 2; ``P_acc``, ``P_dec`` (s^2): distance per unit block
        acceleration inside the block; ``total`` (s); ``T4`` (s);
        ``T_dec`` (s) = T5 + T6 + T7.
    """
    T = np.asarray(durations, dtype=float)
    t1, t2, t3, t4, t5, t6, t7 = (T[:, k] for k in range(7))
    return {
        "A_T": t1 + 2.0 * t2 + t3,
        "C_T": t5 + 2.0 * t6 + t7,
        "P_acc": t1 * t1 / 6.0 + 0.5 * t1 * t2 + 0.5 * t2 * t2 + (0.5 * t1 + t2) * t3
        + t3 * t3 / 3.0,
        "P_dec": t5 * t5 / 6.0 + 0.5 * t5 * t6 + 0.5 * t6 * t6 + (0.5 * t5 + t6) * t7
        + t7 * t7 / 3.0,
        "total": T.sum(axis=1),
        "T4": t4,
        "T_dec": t5 + t6 + t7,
    }


def solve_type1(durations: np.ndarray, length: float, v_start: float, v_end: float,
                coefficients: dict[str, Any] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Solve the 2x2 system of Eq. 4 for (a_acc, a_dec).

    Parameters
    ----------
    durations : ndarray, shape (N, 7)
        Phase durations (s); both blocks must be non-empty.
    length : float
        Segment length L (m).
    v_start, v_end : float
        Start and end speed (m/s).
    coefficients : dict, optional
        :func:`block_coefficients` of ``durations``, if already computed.

    Returns
    -------
    a_acc, a_dec : ndarray, shape (N,)
        Block accelerations (m/s^2); NaN where the system is singular
        (an empty block).
    """
    c = block_coefficients(durations) if coefficients is None else coefficients
    m11 = 0.5 * c["A_T"]
    m12 = -0.5 * c["C_T"]
    m21 = c["P_acc"] + 0.5 * c["A_T"] * (c["T4"] + c["T_dec"])
    m22 = -c["P_dec"]
    r1 = v_end - v_start
    r2 = length - v_start * c["total"]
    det = m11 * m22 - m12 * m21
    # An empty block makes det exactly 0 (A_T = P_acc = 0 or C_T = P_dec = 0);
    # scale-free guard: det has units s^3.
    largest = np.maximum(c["total"], 1e-300)
    singular = np.abs(det) <= 1e-14 * (largest * largest * largest)
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(singular, 1.0, det)
        a_acc = np.where(singular, np.nan, (r1 * m22 - m12 * r2) / safe)
        a_dec = np.where(singular, np.nan, (m11 * r2 - m21 * r1) / safe)
    return a_acc, a_dec


def solve_acceleration_only(durations: np.ndarray, length: float,
                            v_start: float) -> tuple[np.ndarray, np.ndarray]:
    """Type 2.1 (Eq. 11): a_acc from x(tau_4) = L with T5 = T6 = T7 = 0.

    Parameters
    ----------
    durations : ndarray, shape (N, 7)
        Phase durations (s); T5..T7 are ignored (taken as zero).
    length, v_start : float
        Segment length (m) and start speed (m/s).

    Returns
    -------
    a_acc : ndarray, shape (N,)
        Block acceleration (m/s^2); NaN for an empty acceleration block.
    v_end : ndarray, shape (N,)
        Resulting end speed v_{e,r} (m/s), Eq. 12.
    """
    T = np.array(durations, dtype=float)
    T[:, 4:] = 0.0
    c = block_coefficients(T)
    denom = c["P_acc"] + 0.5 * c["A_T"] * c["T4"]
    with np.errstate(divide="ignore", invalid="ignore"):
        a_acc = np.where(denom > 0.0, (length - v_start * c["total"])
                         / np.where(denom > 0.0, denom, 1.0), np.nan)
    return a_acc, v_start + 0.5 * a_acc * c["A_T"]


def solve_deceleration_only(durations: np.ndarray, length: float,
                            v_start: float) -> tuple[np.ndarray, np.ndarray]:
    """Type 2.2 (Eq. 13): a_dec from x(tau_7) = L with T1 = T2 = T3 = 0.

    Parameters
    ----------
    durations : ndarray, shape (N, 7)
        Phase durations (s); T1..T3 are ignored (taken as zero).
    length, v_start : float
        Segment length (m) and start speed (m/s).

    Returns
    -------
    a_dec : ndarray, shape (N,)
        Block deceleration magnitude (m/s^2); NaN for an empty block.
    v_end : ndarray, shape (N,)
        Resulting end speed v_{e,r} (m/s), Eq. 14.
    """
    T = np.array(durations, dtype=float)
    T[:, :3] = 0.0
    c = block_coefficients(T)
    denom = c["P_dec"]
    with np.errstate(divide="ignore", invalid="ignore"):
        a_dec = np.where(denom > 0.0, (v_start * c["total"] - length)
                         / np.where(denom > 0.0, denom, 1.0), np.nan)
    return a_dec, v_start - 0.5 * a_dec * c["C_T"]
