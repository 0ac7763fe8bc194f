"""Kinematic limits of one path segment (Eq. 5, 6, 39 and the jerk limit)."""

import math
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np


def _positive(name: str, value: Any) -> float:
    value = float(value)
    # One chained comparison: False for NaN, +-inf and <= 0 (what
    # ``not isfinite(value) or value <= 0`` rejects), without a call.
    if not 0.0 < value < math.inf:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


@dataclass(frozen=True)
class SegmentLimits:
    """Limits of the path speed on one segment.

    Parameters
    ----------
    v_max : float
        Path-speed limit (m/s), Eq. 6.
    a_acc_max : float
        Acceleration limit of the acceleration block (m/s^2), Eq. 5.
    a_dec_max : float
        Deceleration magnitude limit of the deceleration block (m/s^2).
    j_max : float
        Jerk magnitude limit of every phase (m/s^3).
    v_lim : callable or None
        Optional velocity-limit function of Eq. 39: maps an array of
        distances x (m, measured from the segment start, any shape) to the
        largest admissible path speed (m/s) at each x, same shape. It is
        applied in addition to ``v_max``.
    path_constraint : callable or None
        Optional vectorised constraint on the motion itself: maps arrays x
        (m, from the segment start), v (m/s) and a (m/s^2) of one shape to
        a non-negative ratio of that shape; the motion is feasible where the
        ratio is <= 1. The planner passes the joint limits here, e.g.
        ``max_i max(|q_i'(s) v| / qd_lim_i, |q_i'(s) a + q_i''(s) v^2| /
        qdd_lim_i)``, which a speed limit alone cannot express (the
        ``q' a`` term).
    """

    v_max: float
    a_acc_max: float
    a_dec_max: float
    j_max: float
    v_lim: Optional[Callable[[np.ndarray], np.ndarray]] = None
    path_constraint: Optional[Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]] = None

    def __post_init__(self) -> None:
        """Validate and normalise every field (ValueError names it)."""
        # The fields in order, unrolled (every segment search and fallback
        # candidate builds limits; the loop's getattr calls were a third of it).
        setattr_ = object.__setattr__
        setattr_(self, "v_max", _positive("v_max", self.v_max))
        setattr_(self, "a_acc_max", _positive("a_acc_max", self.a_acc_max))
        setattr_(self, "a_dec_max", _positive("a_dec_max", self.a_dec_max))
        setattr_(self, "j_max", _positive("j_max", self.j_max))
        if self.v_lim is not None and not callable(self.v_lim):
            raise ValueError(f"v_lim must be callable or None, got {type(self.v_lim).__name__}")
        if self.path_constraint is not None and not callable(self.path_constraint):
            raise ValueError(f"path_constraint must be callable or None, got "
                             f"{type(self.path_constraint).__name__}")

    @property
    def constrained(self) -> bool:
        """bool: True when a v_lim or a path constraint must be sampled."""
        return self.v_lim is not None or self.path_constraint is not None


def check_segment_request(length: float, v_start: float, v_end: float,
                          v_max: float) -> tuple[float, ...]:
    """Validate the boundary data of one segment.

    Parameters
    ----------
    length : float
        Segment length L (m), finite and > 0.
    v_start, v_end : float
        Start and end path speed (m/s), finite, in [0, v_max].
    v_max : float
        Path-speed limit (m/s), already validated.

    Returns
    -------
    tuple of float
        ``(length, v_start, v_end)`` as floats.

    Raises
    ------
    ValueError
        Naming the offending field.
    """
    # Unrolled, in the order of the fields (the first bad one is named); the
    # chained comparisons reject what ``not isfinite(x) or x <= 0`` (length)
    # and ``not isfinite(x) or x < 0`` (speeds) reject: NaN, +-inf, the range.
    length = float(length)
    if not 0.0 < length < math.inf:
        raise ValueError(f"L must be finite and > 0, got {length!r}")
    vs = float(v_start)
    if not 0.0 <= vs < math.inf:
        raise ValueError(f"v_start must be finite and >= 0, got {vs!r}")
    if vs > v_max:
        raise ValueError(f"v_start must be <= v_max = {v_max!r}, got {vs!r}")
    ve = float(v_end)
    if not 0.0 <= ve < math.inf:
        raise ValueError(f"v_end must be finite and >= 0, got {ve!r}")
    if ve > v_max:
        raise ValueError(f"v_end must be <= v_max = {v_max!r}, got {ve!r}")
    return length, vs, ve
