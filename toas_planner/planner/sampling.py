"""Chain per-segment S-curves into one path motion s(t) sampled at Ts.

Segment ``i`` starts at arc length ``s_start[i]`` and at the time the
previous segments end; its profile gives the distance ``x``, speed ``v`` and
acceleration ``a`` from its own start. Samples are at ``t_k = k Ts`` for
``k = 0 .. K`` with ``K = ceil(T / Ts)``: the last sample is the first at or
after the continuous duration ``T`` and holds the end state (``s = length``),
so the sampled trajectory lasts ``K Ts``, a whole number of 5 ms periods.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from toas_planner.arrays import readonly as _readonly
from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.tables import HAVE_NUMBA

#: Samples within this fraction of Ts of the continuous end count as on it.
_END_SLACK = 1e-9


@dataclass(frozen=True)
class PathMotion:
    """A path motion sampled at a fixed period.

    Attributes
    ----------
    t : numpy.ndarray
        (N,) sample times ``k ts`` (s).
    s : numpy.ndarray
        (N,) arc length (m).
    sd : numpy.ndarray
        (N,) path speed (m/s).
    sdd : numpy.ndarray
        (N,) path acceleration (m/s^2).
    segment : numpy.ndarray
        (N,) int index of the segment each sample lies in.
    segment_start_t : numpy.ndarray
        (M+1,) start time of each segment and the continuous end time (s).
    ts : float
        Sampling period (s).
    """

    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    segment: np.ndarray
    segment_start_t: np.ndarray
    ts: float

    @property
    def continuous_duration(self) -> float:
        """Sum of the segment durations (s)."""
        return float(self.segment_start_t[-1])

    @property
    def duration(self) -> float:
        """Time of the last sample (s), a multiple of ``ts``."""
        return float(self.t[-1])


def sample_segments(profiles: Sequence[Any], s_start: np.ndarray, length: float,
                    ts: float) -> PathMotion:
    """Sample a chain of segment profiles every ``ts``.

    Parameters
    ----------
    profiles : sequence
        M objects with ``.duration`` (s) and ``.evaluate(t) -> (x, v, a, j)``
        for t (K,) local to the segment (clamped outside ``[0, duration]``),
        e.g. :class:`toas_planner.scurve.SCurveProfile`.
    s_start : numpy.ndarray
        (M,) arc length at which each segment starts (m), increasing.
    length : float
        Arc length of the whole path (m); samples are clipped to it.
    ts : float
        Sampling period (s), > 0.

    Returns
    -------
    PathMotion
    """
    profiles = list(profiles)
    s_start = np.asarray(s_start, dtype=float)
    if not profiles:
        raise ValueError("profiles must not be empty")
    if s_start.shape != (len(profiles),):
        raise ValueError(f"s_start must have shape ({len(profiles)},), got {s_start.shape}")
    if not ts > 0.0:
        raise ValueError(f"ts must be > 0, got {ts}")
    durations = np.array([float(p.duration) for p in profiles])
    if np.any(durations < 0.0) or np.any(~np.isfinite(durations)):
        raise ValueError("every profile duration must be finite and >= 0")
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    total = starts[-1]
    n_steps = int(np.ceil(total / ts - _END_SLACK)) if total > 0 else 0
    t = np.arange(n_steps + 1) * ts
    seg = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(profiles) - 1)
    s = np.empty_like(t)
    sd = np.empty_like(t)
    sdd = np.empty_like(t)
    # seg is non-decreasing (t is increasing): segment i's samples are one
    # run of indices, found by bisection (the indices of seg == i).
    ends = np.searchsorted(seg, np.arange(len(profiles) + 1), side="left")
    if HAVE_NUMBA and all(type(p) is SCurveProfile for p in profiles):
        # One compiled pass over every segment's samples, the operations of
        # SCurveProfile.evaluate (numpy per segment was ~4 ms of each of the
        # five verifications of a butterfly plan's 77 segments). Fresh
        # writable arrays throughout: the one signature the warm-up compiles.
        from toas_planner.scurve import compiled

        compiled.sample_chain_loop(
            np.array([p.durations for p in profiles], dtype=float),
            np.array([p.jerks for p in profiles], dtype=float),
            np.array([p.v_start for p in profiles], dtype=float), starts,
            np.array(s_start, dtype=float), t, ends.astype(np.intp), s, sd, sdd)
    else:
        for i, profile in enumerate(profiles):
            idx = np.arange(ends[i], ends[i + 1])
            if idx.size == 0:
                continue
            x, v, a, _ = profile.evaluate(t[idx] - starts[i])
            s[idx] = s_start[i] + np.asarray(x, dtype=float)
            sd[idx] = v
            sdd[idx] = a
    # Past the continuous end the motion holds the end state (a = 0).
    after = t > total
    sdd[after] = 0.0
    s = np.clip(s, s_start[0], length)
    return PathMotion(_readonly(t), _readonly(s), _readonly(sd), _readonly(sdd),
                      _readonly(seg, int), _readonly(starts), float(ts))
