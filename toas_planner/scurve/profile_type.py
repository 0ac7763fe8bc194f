"""The four S-curve types of Section 2.2 and the reference length (Eq. 7-8)."""

import enum
import math
from typing import Any

from toas_planner.scurve.limits import check_segment_request
from toas_planner.scurve.transitions import _block_distance_float, block_distance

#: Classification rules accepted by :func:`classify`.
RULES = ("paper", "reachable")


class ProfileType(enum.Enum):
    """Block structure of a segment profile."""

    #: Acceleration, cruise and deceleration blocks; exact end speed (Eq. 9).
    TYPE_1 = "1"
    #: Acceleration block and cruise only; end speed relaxed to <= v_e (Eq. 11-12).
    TYPE_2_1 = "2.1"
    #: Cruise and deceleration block only; end speed relaxed to <= v_e (Eq. 13-14).
    TYPE_2_2 = "2.2"
    #: Cruise only, T4 = L / v_s.
    TYPE_2_3 = "2.3"


def _positive(name: str, value: Any) -> float:
    value = float(value)
    if not 0.0 < value < math.inf:  # NaN, +-inf or <= 0
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


def reference_length(vs: float, ve: float, v_max: float, a_max: float, j_max: float,
                     a_dec_max: float | None = None) -> float:
    """Return L_ref = L_acc + L_dec of Eq. 7-8 (m).

    The acceleration limit is reached iff the speed change exceeds
    A^2/J (Eq. 7 misprints the threshold as A^2/J^2). Both branches equal
    the exact distance of the fastest jerk-limited block.

    Parameters
    ----------
    vs, ve : float
        Start and end speed (m/s), in [0, v_max].
    v_max : float
        Speed limit (m/s).
    a_max : float
        Acceleration limit (m/s^2); also the deceleration limit unless
        ``a_dec_max`` is given.
    j_max : float
        Jerk limit (m/s^3).
    a_dec_max : float, optional
        Separate deceleration limit (m/s^2).

    Returns
    -------
    float
        Distance (m) needed to accelerate from vs to v_max and brake to ve.
    """
    v_max = _positive("v_max", v_max)
    a_max = _positive("a_max", a_max)
    j_max = _positive("j_max", j_max)
    a_dec = a_max if a_dec_max is None else _positive("a_dec_max", a_dec_max)
    check_segment_request(1.0, vs, ve, v_max)
    return _reference_length(vs, ve, v_max, a_max, j_max, a_dec)


def _reference_length(vs: float, ve: float, v_max: float, a_max: float, j_max: float,
                      a_dec: float) -> float:
    """:func:`reference_length` of arguments it has already validated (m)."""
    return float(block_distance(vs, v_max, a_max, j_max) + block_distance(v_max, ve, a_dec, j_max))


def classify(L: float, vs: float, ve: float, v_max: float, a_max: float, j_max: float, *,
             a_dec_max: float | None = None, rule: str = "paper") -> ProfileType:
    """Return the :class:`ProfileType` of a segment.

    Parameters
    ----------
    L : float
        Segment length (m), > 0.
    vs, ve : float
        Start and end speed (m/s), in [0, v_max].
    v_max, a_max, j_max : float
        Speed (m/s), acceleration (m/s^2) and jerk (m/s^3) limits.
    a_dec_max : float, optional
        Separate deceleration limit (m/s^2); defaults to ``a_max``.
    rule : {"paper", "reachable"}
        ``"paper"``: Section 2.2 literally -- TYPE_1 iff L >= L_ref, else
        2.1 / 2.2 / 2.3 for vs < ve / vs > ve / vs = ve. ``"reachable"``:
        TYPE_1 whenever an accelerate-brake profile can meet v_e exactly
        (L at least the length of the direct transition vs -> ve, with a
        reduced peak speed when L < L_ref), which is never slower; 2.1 /
        2.2 only when it cannot. Under both rules vs = ve = 0 is TYPE_1
        (a cruise at zero speed cannot cover L > 0).

    Returns
    -------
    ProfileType
    """
    if rule not in RULES:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    v_max = _positive("v_max", v_max)
    a_max = _positive("a_max", a_max)
    j_max = _positive("j_max", j_max)
    a_dec = a_max if a_dec_max is None else _positive("a_dec_max", a_dec_max)
    L, vs, ve = check_segment_request(L, vs, ve, v_max)
    return classify_valid(L, vs, ve, v_max, a_max, j_max, a_dec, rule)


def classify_valid(L: float, vs: float, ve: float, v_max: float, a_max: float, j_max: float,
                   a_dec: float, rule: str) -> ProfileType:
    """:func:`classify` of arguments that are already valid, without checking them again.

    For callers whose floats passed :func:`classify`'s checks already:
    ``L``, ``vs``, ``ve`` from :func:`check_segment_request` with this
    ``v_max``, the limits from a
    :class:`~toas_planner.scurve.limits.SegmentLimits` (validated when it
    was built), ``rule`` from an ``AsymmetricOptions`` (one of
    :data:`RULES`). The same arithmetic as :func:`classify`, so the same type.

    Parameters
    ----------
    L, vs, ve : float
        Segment length (m) and boundary speeds (m/s), valid floats.
    v_max, a_max, j_max, a_dec : float
        Speed (m/s), acceleration and deceleration (m/s^2) and jerk
        (m/s^3) limits, finite and > 0.
    rule : {"paper", "reachable"}

    Returns
    -------
    ProfileType
    """
    if rule == "paper":
        if L >= _reference_length(vs, ve, v_max, a_max, j_max, a_dec):
            return ProfileType.TYPE_1
        if vs < ve:
            return ProfileType.TYPE_2_1
        if vs > ve:
            return ProfileType.TYPE_2_2
        return ProfileType.TYPE_2_3 if vs > 0.0 else ProfileType.TYPE_1
    if vs == ve:
        return ProfileType.TYPE_1
    # block_distance's operations on floats (the same bits; the symmetric
    # fallback classifies ~20 requests a segment).
    if vs < ve:
        direct = _block_distance_float(vs, ve, a_max, j_max)
        return ProfileType.TYPE_1 if L >= direct else ProfileType.TYPE_2_1
    direct = _block_distance_float(vs, ve, a_dec, j_max)
    return ProfileType.TYPE_1 if L >= direct else ProfileType.TYPE_2_2
