"""Critical points of a velocity-limit curve: where Algorithm 2 splits the path.

The paper splits the path at the local minima of the VLC. A sampled VLC
(the trial one in particular) ripples from sample to sample, and every ripple
is a local minimum; splitting there would make many tiny segments. This
module therefore takes minima of ``log v_lim`` after Gaussian smoothing over
a few millimetres, keeps only minima whose *prominence* (the relative rise
needed on both sides before reaching a lower value) exceeds a ratio, and
keeps them apart by a minimum segment length. Working in ``log v`` makes the
threshold a ratio, the same on a 15 mm/s experiment and a 0.3 m/s
simulation.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import find_peaks

from toas_planner.planner.boundary_scan import _speed_change_distance_float
from toas_planner.scurve.tables import HAVE_NUMBA

#: Grid size above which the windows of a sorted grid (:func:`open_window`,
#: :func:`closed_window`, and :func:`toas_planner.planner.repair.window_min`)
#: are found by bisection instead of a mask over the whole grid (up to it
#: one mask is as fast: measured on the suite's VLCs of 600-2000 and
#: 6600-20700 samples).
WINDOW_MIN_SAMPLES = 4096


def bisectable(s: np.ndarray) -> bool:
    """Return whether windows of ``s`` are taken by bisection (see :data:`WINDOW_MIN_SAMPLES`).

    Parameters
    ----------
    s : numpy.ndarray
        (N,) grid (m).

    Returns
    -------
    bool
        True when ``N > WINDOW_MIN_SAMPLES`` and ``s`` is non-decreasing (no NaN).
    """
    return s.size > WINDOW_MIN_SAMPLES and bool(np.all(s[1:] >= s[:-1]))


def open_window(s: np.ndarray, a: float, c: float, ordered: bool) -> np.ndarray:
    """Return the indices ``k`` with ``a < s[k] < c``, increasing.

    ``np.flatnonzero((s > a) & (s < c))``; with ``ordered`` (``s``
    non-decreasing, see :func:`bisectable`) the same indices from two
    bisections, without a mask over the whole grid.

    Parameters
    ----------
    s : numpy.ndarray
        (N,) grid (m).
    a, c : float
        Open interval (m).
    ordered : bool
        ``s`` is non-decreasing.

    Returns
    -------
    numpy.ndarray
        (K,) int indices.
    """
    return _window(s, a, c, ordered, closed=False)


def closed_window(s: np.ndarray, a: float, c: float, ordered: bool) -> np.ndarray:
    """Return the indices ``k`` with ``a <= s[k] <= c``, increasing.

    ``np.flatnonzero((s >= a) & (s <= c))``, found as :func:`open_window`
    finds its indices (same parameters and return, the interval closed).
    """
    return _window(s, a, c, ordered, closed=True)


def _window(s: np.ndarray, a: float, c: float, ordered: bool, closed: bool) -> np.ndarray:
    """Return the indices of ``s`` in the interval from ``a`` to ``c``, open or ``closed``."""
    if ordered and a == a and c == c:  # (a NaN bound selects nothing: the mask's way)
        # The array's own searchsorted: numpy.searchsorted's, without its two
        # Python layers (a TOAS plan takes ~60 windows).
        lo = int(s.searchsorted(a, side="left" if closed else "right"))
        hi = int(s.searchsorted(c, side="right" if closed else "left"))
        return np.arange(lo, max(lo, hi))
    inside = (s >= a) & (s <= c) if closed else (s > a) & (s < c)
    return np.flatnonzero(inside)


@dataclass(frozen=True)
class SegmentationOptions:
    """How minima are picked.

    Attributes
    ----------
    min_prominence_ratio : float
        A minimum must lie at least this factor below the VLC on both sides
        (``v_side / v_min - 1``); 0.1 means 10 %.
    smoothing_m : float
        Standard deviation of the Gaussian smoothing in arc length (m).
    min_segment_m : float
        Smallest distance between critical points, and from them to the
        path's ends (m).
    grid_m : float
        Spacing of the uniform arc-length grid the VLC is resampled on (m).
    """

    min_prominence_ratio: float = 0.1
    smoothing_m: float = 0.003
    min_segment_m: float = 0.02
    grid_m: float = 5e-4

    def __post_init__(self) -> None:
        """Validate the fields."""
        for name in ("min_prominence_ratio", "smoothing_m", "min_segment_m", "grid_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if not self.grid_m > 0.0:
            raise ValueError(f"grid_m must be > 0, got {self.grid_m}")


@dataclass(frozen=True)
class Segmentation:
    """The path split at critical points.

    Attributes
    ----------
    boundaries_s : numpy.ndarray
        (M+1,) arc length of segment boundaries, ``0 .. length`` (m).
    critical_v : numpy.ndarray
        (M-1,) the raw VLC minimum near each interior boundary (m/s).
    """

    boundaries_s: np.ndarray
    critical_v: np.ndarray

    def __post_init__(self) -> None:
        """Validate the fields and freeze the arrays."""
        b = np.array(self.boundaries_s, dtype=float)
        v = np.array(self.critical_v, dtype=float)
        if b.ndim != 1 or b.size < 2 or not np.all(np.diff(b) > 0.0):  # (NaN fails)
            raise ValueError("boundaries_s must be strictly increasing with >= 2 entries")
        if v.shape != (b.size - 2,):
            raise ValueError(f"critical_v must have shape ({b.size - 2},), got {v.shape}")
        b.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "boundaries_s", b)
        object.__setattr__(self, "critical_v", v)

    @property
    def count(self) -> int:
        """Number of segments ``M``."""
        return self.boundaries_s.size - 1

    @property
    def lengths(self) -> np.ndarray:
        """(M,) segment arc lengths (m)."""
        return np.diff(self.boundaries_s)


def critical_points(s: np.ndarray, v_lim: np.ndarray,
                    options: Optional[SegmentationOptions] = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Return the ripple-robust local minima of a VLC.

    Parameters
    ----------
    s : numpy.ndarray
        (N,) strictly increasing arc length (m), ``s[0] = 0``.
    v_lim : numpy.ndarray
        (N,) speed limit (m/s), >= 0.
    options : SegmentationOptions, optional

    Returns
    -------
    s_critical : numpy.ndarray
        (K,) arc length of the interior minima (m), increasing: each is
        the sample of the raw (unsmoothed) minimum of ``v_lim`` within one
        smoothing width of a minimum of the smoothed curve.
    v_critical : numpy.ndarray
        (K,) ``v_lim`` there (m/s).
    """
    options = SegmentationOptions() if options is None else options
    s = np.asarray(s, dtype=float)
    v_lim = np.asarray(v_lim, dtype=float)
    if s.ndim != 1 or v_lim.shape != s.shape or s.size < 2:
        raise ValueError("s and v_lim must be 1-D of equal length >= 2")
    length = s[-1] - s[0]
    n_grid = max(int(np.ceil(length / options.grid_m)) + 1, 3)
    grid = np.linspace(s[0], s[-1], n_grid)
    ds = grid[1] - grid[0]
    # Floor keeps log finite where the VLC touches 0 (a trial at rest).
    floor = max(1e-9, 1e-6 * float(np.max(v_lim)))
    log_v = np.log(np.maximum(np.interp(grid, s, v_lim), floor))
    sigma = options.smoothing_m / ds
    smooth = gaussian_filter1d(log_v, sigma, mode="nearest") if sigma > 0 else log_v
    distance = max(1, int(round(options.min_segment_m / ds)))
    peaks, _ = find_peaks(-smooth, prominence=np.log1p(options.min_prominence_ratio),
                          distance=distance)
    keep = (grid[peaks] - s[0] >= options.min_segment_m) & \
        (s[-1] - grid[peaks] >= options.min_segment_m)
    peaks = peaks[keep]
    half = max(options.smoothing_m, ds)
    s_crit: list[float] = []
    v_crit: list[float] = []
    ordered = bisectable(s)
    for p in peaks:
        # Snap to the raw minimum: smoothing shifts a narrow, skewed dip (the
        # butterfly's near-cusps are < 1 mm wide), and a dip left inside a
        # segment, below both its boundary speeds, is what a single-peak
        # S-curve cannot follow.
        near = closed_window(s, grid[p] - half, grid[p] + half, ordered)
        if near.size == 0:
            s_crit.append(float(grid[p]))
            v_crit.append(float(np.interp(grid[p], s, v_lim)))
            continue
        k = near[np.argmin(v_lim[near])]
        s_crit.append(float(s[k]))
        v_crit.append(float(v_lim[k]))
    return np.array(s_crit), np.array(v_crit)


def segment(s: np.ndarray, v_lim: np.ndarray,
            options: Optional[SegmentationOptions] = None) -> Segmentation:
    """Split ``[s[0], s[-1]]`` at the critical points of a VLC.

    Parameters
    ----------
    s, v_lim, options
        As for :func:`critical_points`.

    Returns
    -------
    Segmentation
        ``count`` segments; ``critical_v`` are the interior boundary limits.
    """
    s_crit, v_crit = critical_points(s, v_lim, options)
    s_crit, v_crit = _add_deep_dips(np.asarray(s, dtype=float), np.asarray(v_lim, dtype=float),
                                    s_crit, v_crit)
    boundaries = np.concatenate([[float(s[0])], s_crit, [float(s[-1])]])
    return Segmentation(boundaries, v_crit)


#: A raw VLC minimum inside a segment below this fraction of both boundary
#: limits becomes a boundary itself.
DEEP_DIP_RATIO = 0.5


def _add_deep_dips(s: np.ndarray, v_lim: np.ndarray, s_crit: np.ndarray,
                   v_crit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split segments whose raw VLC dips far below both boundary limits.

    A dip narrower than the resampling grid (a near-cusp a fraction of a
    millimetre wide) can vanish from the smoothed curve; left inside a
    segment, below both its boundary speeds, no single-peak S-curve can
    follow it (measured: a near-cusp with a 0.4 mm/s dip inside a 0.16 m
    segment made TOAS fail). Each such dip becomes a boundary, deepest
    first, until none is left.
    """
    at_s = [float(x) for x in s_crit]
    at_v = [float(x) for x in v_crit]
    ordered = bisectable(s)
    for _ in range(s.size):
        bounds = [float(s[0])] + at_s + [float(s[-1])]
        v_bounds = [float(v_lim[0])] + at_v + [float(v_lim[-1])]
        worst: Optional[int] = None
        for i in range(len(bounds) - 1):
            inside = open_window(s, bounds[i], bounds[i + 1], ordered)
            if inside.size == 0:
                continue
            k = inside[np.argmin(v_lim[inside])]
            if v_lim[k] < DEEP_DIP_RATIO * min(v_bounds[i], v_bounds[i + 1]):
                if worst is None or v_lim[k] < v_lim[worst]:
                    worst = int(k)
        if worst is None:
            break
        at = int(np.searchsorted(at_s, s[worst]))
        at_s.insert(at, float(s[worst]))
        at_v.insert(at, float(v_lim[worst]))
    return np.array(at_s), np.array(at_v)


def subdivide(s: np.ndarray, v_lim: np.ndarray, boundaries_s: np.ndarray, ratio: float,
              a_max: float, j_max: float) -> np.ndarray:
    """Split every segment where its speed limit changes by more than ``ratio``.

    One seven-phase S-curve per segment has a single speed peak and one
    acceleration plateau per block: where the limit falls inside a segment
    its speed must stay under the lowest stretch of the limit after the
    peak, and where it rises steeply then slowly the one plateau cannot
    follow it (measured on the path suite: most of TOAS's time over the
    optimum was lost this way; a segment whose limit rose from 0.028 to
    0.066 m/s and fell to 0.017 m/s was crossed at about 0.026 m/s, a
    line's rising limit 0.025 -> 0.046 m/s at 0.029 m/s). Walking along
    the path, a boundary is placed where the limit has fallen below
    ``1 / (1 + ratio)`` of its highest value, or risen above ``1 + ratio``
    times its lowest value, since the last boundary, but only once that
    change fits a jerk-limited speed change in the distance since it
    (:func:`~toas_planner.planner.boundary_scan.speed_change_distance` at
    ``a_max``, ``j_max``): shorter pieces cost more in their ramps of
    acceleration to and from zero than they gain.

    Parameters
    ----------
    s, v_lim : numpy.ndarray
        (N,) the speed limit on arc length (m, m/s), as for :func:`segment`.
    boundaries_s : numpy.ndarray
        (M+1,) the boundaries to keep (m), increasing.
    ratio : float
        Relative change of the limit that starts a new segment (> 0).
    a_max, j_max : float
        Path acceleration (m/s^2) and jerk (m/s^3) bounds (> 0).

    Returns
    -------
    numpy.ndarray
        (M'+1,) the boundaries, every one of ``boundaries_s`` among them (m).
    """
    s = np.asarray(s, dtype=float)
    v_lim = np.asarray(v_lim, dtype=float)
    boundaries_s = np.asarray(boundaries_s, dtype=float)
    if not (ratio > 0.0 and a_max > 0.0 and j_max > 0.0):
        raise ValueError(f"ratio, a_max and j_max must be > 0, got {ratio}, {a_max}, {j_max}")
    if (HAVE_NUMBA and s.ndim == 1 and s.size and boundaries_s.ndim == 1 and boundaries_s.size
            and v_lim.shape == s.shape and bool(np.all(s[1:] >= s[:-1]))
            and bool(np.all(boundaries_s == boundaries_s))):
        from toas_planner.planner import compiled_setup

        # The walk below, compiled (bit for bit; in Python 0.47 s of the
        # suite's plans in cProfile): on a sorted grid without NaN the open
        # windows are the bisected ones.
        return compiled_setup.subdivide(s, v_lim, boundaries_s, ratio, a_max, j_max)
    return _subdivide_python(s, v_lim, boundaries_s, ratio, a_max, j_max)


def _subdivide_python(s: np.ndarray, v_lim: np.ndarray, boundaries_s: np.ndarray, ratio: float,
                      a_max: float, j_max: float) -> np.ndarray:
    """:func:`subdivide` in Python: the reference of the compiled walk."""
    out = [float(boundaries_s[0])]
    # Python floats (the same values and operations as numpy scalars).
    s_list, v_list = s.tolist(), v_lim.tolist()
    ordered = bisectable(s)
    for a, c in zip(boundaries_s[:-1], boundaries_s[1:]):
        last = float(a)
        lo = hi = float(np.interp(a, s, v_lim))
        for k in open_window(s, a, c, ordered).tolist():
            v = v_list[k]
            lo, hi = min(lo, v), max(hi, v)
            fell = v * (1.0 + ratio) < hi
            ref = hi if fell else lo
            if not (fell or v > (1.0 + ratio) * lo):
                continue
            if s_list[k] - last >= _speed_change_distance_float(ref, v, a_max, j_max):
                last = s_list[k]
                out.append(last)
                lo = hi = v
        out.append(float(c))
    return np.array(out)
