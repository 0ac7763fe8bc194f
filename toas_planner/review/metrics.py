"""Numbers a review derives from one execution's arrays.

Limit ratios, the joint-limit set a plan was made for, command lateness
from the sent stamps, measured accelerations and tool speed. Plain numpy on
the arrays of :class:`toas_planner.review.bag_data.ExecutionData`.
"""

from dataclasses import dataclass
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from toas_planner.tolerances import LIMIT_SET_INFERENCE_RELATIVE

if TYPE_CHECKING:
    from toas_planner.kinematics.joint_limits import JointLimits
    from toas_planner.kinematics.robot import RobotModel

#: Sampling period assumed when a bag has no planned trajectory (s).
DEFAULT_PERIOD_S = 0.005


def max_abs_ratio(values: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Return the per-joint maximum of ``|values| / limit``.

    Parameters
    ----------
    values : numpy.ndarray
        (N, n) joint values (rad/s or rad/s^2).
    limit : numpy.ndarray
        (n,) positive limits, same unit.

    Returns
    -------
    numpy.ndarray
        (n,) ratios (0 for an empty ``values``); NaN samples are ignored.
    """
    values = np.abs(np.asarray(values, dtype=float))
    if values.size == 0:
        return np.zeros(len(limit))
    return np.nanmax(values, axis=0) / np.asarray(limit, dtype=float)


@dataclass(frozen=True)
class LimitSetGuess:
    """The limit set a trajectory was most likely planned for.

    Attributes
    ----------
    name : str
        The chosen set.
    fits : bool
        Whether the trajectory is within the chosen set's velocity and
        acceleration limits (relative tolerance ``LIMIT_SET_INFERENCE_RELATIVE``).
    worst_ratio : dict
        Set name -> max over joints and samples of ``|qd|/v_lim`` and
        ``|qdd|/a_lim`` (the larger of the two).
    """

    name: str
    fits: bool
    worst_ratio: dict[str, float]


def infer_limit_set(qd: np.ndarray, qdd: np.ndarray,
                    candidates: "Mapping[str, JointLimits]") -> LimitSetGuess:
    """Guess the joint-limit set a planned trajectory was made for.

    A planner under limits L uses them nearly fully, so among the sets the
    trajectory fits, the one it comes closest to is chosen; if it fits
    none, the one it exceeds least.

    Parameters
    ----------
    qd, qdd : numpy.ndarray
        (N, n) planned joint velocities (rad/s) and accelerations (rad/s^2).
    candidates : dict
        Set name -> :class:`toas_planner.kinematics.joint_limits.JointLimits`.

    Returns
    -------
    LimitSetGuess
    """
    if not candidates:
        raise ValueError("candidates must name at least one limit set")
    worst = {name: float(max(max_abs_ratio(qd, lim.velocity).max(),
                             max_abs_ratio(qdd, lim.acceleration).max()))
             for name, lim in candidates.items()}
    margin = 1.0 + LIMIT_SET_INFERENCE_RELATIVE
    fitting = [name for name, ratio in worst.items() if ratio <= margin]
    if fitting:
        name = max(fitting, key=lambda n: worst[n])
    else:
        name = min(worst, key=lambda n: worst[n])
    return LimitSetGuess(name=name, fits=bool(fitting), worst_ratio=worst)


def sampling_period(t: npt.ArrayLike) -> float:
    """Return the median spacing of sample times ``t`` (s), or the 5 ms default."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return DEFAULT_PERIOD_S
    return float(np.median(np.diff(t)))


def command_lateness_s(stamp_ns: np.ndarray, period_s: float) -> np.ndarray:
    """Return each command's lateness against an ideal periodic schedule.

    The schedule is ``t0 + k period`` with ``t0`` the latest start for which
    no command was early, so the lateness is >= 0 and a lower bound of the
    lateness against the streamer's own deadlines (which a bag does not
    record).

    Parameters
    ----------
    stamp_ns : numpy.ndarray
        (C,) integer send stamps of commands 0..C-1 (ns).
    period_s : float
        Command period (s).

    Returns
    -------
    numpy.ndarray
        (C,) lateness (s).
    """
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    if stamp_ns.size == 0:
        return np.zeros(0)
    # Integer differences first: epoch seconds as floats only resolve 0.24 us.
    offset = (stamp_ns - stamp_ns[0]) * 1e-9 - period_s * np.arange(stamp_ns.size)
    return offset - offset.min()


def percentiles_ms(values_s: npt.ArrayLike) -> dict[str, float]:
    """Return ``{"p50", "p99", "max"}`` of ``values_s`` in milliseconds (NaN if empty)."""
    values_s = np.asarray(values_s, dtype=float)
    if values_s.size == 0:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    return {"p50": float(np.percentile(values_s, 50) * 1e3),
            "p99": float(np.percentile(values_s, 99) * 1e3),
            "max": float(values_s.max() * 1e3)}


def differentiate(t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Return the time derivative of sampled values (second-order central differences).

    Parameters
    ----------
    t : numpy.ndarray
        (M,) strictly increasing times (s).
    values : numpy.ndarray
        (M,) or (M, n) samples.

    Returns
    -------
    numpy.ndarray
        Same shape as ``values``, per second; zeros for fewer than two samples.
    """
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if t.size < 2:
        return np.zeros_like(values)
    return np.gradient(values, t, axis=0)


def uniform_grid(t: np.ndarray, period_s: float) -> np.ndarray:
    """Return ``t[0] + k period_s`` for every k that stays within ``t[-1]``.

    Parameters
    ----------
    t : numpy.ndarray
        (M,) increasing times (s), M >= 1.
    period_s : float
        Grid spacing (s), > 0.

    Returns
    -------
    numpy.ndarray
        (K,) grid times (s), K >= 1.
    """
    return t[0] + period_s * np.arange(int(np.floor((t[-1] - t[0]) / period_s)) + 1)


def resampled_derivative(t: np.ndarray, values: np.ndarray,
                         period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Differentiate irregularly stamped samples on a uniform grid.

    Stamps that arrive in bursts (0.1 ms apart after a late cycle) make
    point-to-point differences meaningless; values are first interpolated
    linearly onto ``t[0] + k period_s``, then differentiated there.

    Parameters
    ----------
    t : numpy.ndarray
        (M,) strictly increasing times (s).
    values : numpy.ndarray
        (M, n) samples.
    period_s : float
        Grid spacing (s), > 0.

    Returns
    -------
    grid : numpy.ndarray
        (K,) grid times (s).
    derivative : numpy.ndarray
        (K, n) derivative on the grid (per second).
    """
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if t.size < 2:
        return t.copy(), np.zeros_like(values)
    grid = uniform_grid(t, period_s)
    resampled = np.column_stack([np.interp(grid, t, values[:, j])
                                 for j in range(values.shape[1])])
    return grid, differentiate(grid, resampled)


def windowed_speed(t: np.ndarray, distance: np.ndarray, period_s: float,
                   window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the speed of a travelled distance, averaged over a centred time window.

    Joint states stamped at publish time jitter by whole servo cycles
    against the positions they carry, so point-to-point speeds are mostly
    noise; the distance is resampled onto a uniform grid and differenced
    across ``window_s``.

    Parameters
    ----------
    t : numpy.ndarray
        (M,) strictly increasing times (s).
    distance : numpy.ndarray
        (M,) non-decreasing distance travelled (m).
    period_s : float
        Grid spacing (s), > 0.
    window_s : float
        Averaging window (s), >= ``period_s``.

    Returns
    -------
    grid_distance : numpy.ndarray
        (K,) distance at the grid times (m).
    speed : numpy.ndarray
        (K,) mean speed over the window centred on each grid time (m/s).
    """
    t = np.asarray(t, dtype=float)
    distance = np.asarray(distance, dtype=float)
    if t.size < 2:
        return distance.copy(), np.zeros_like(distance)
    grid = uniform_grid(t, period_s)
    d = np.interp(grid, t, distance)
    half = max(int(round(window_s / (2.0 * period_s))), 1)
    lo = np.clip(np.arange(d.size) - half, 0, d.size - 1)
    hi = np.clip(np.arange(d.size) + half, 0, d.size - 1)
    span = np.maximum((hi - lo) * period_s, period_s)
    return d, (d[hi] - d[lo]) / span


def increasing_samples(t: npt.ArrayLike) -> np.ndarray:
    """Return a boolean mask keeping the samples whose time increases strictly.

    Duplicated or out-of-order stamps would make finite differences infinite.
    """
    t = np.asarray(t, dtype=float)
    keep = np.ones(t.size, dtype=bool)
    latest = -np.inf
    for i, value in enumerate(t):
        if value <= latest:
            keep[i] = False
        else:
            latest = value
    return keep


def tool_positions(robot: "RobotModel", q: np.ndarray) -> np.ndarray:
    """Return the tool-origin positions ``oMtool.translation`` of joint samples.

    Parameters
    ----------
    robot : toas_planner.kinematics.robot.RobotModel
    q : numpy.ndarray
        (M, 9) joint positions (rad).

    Returns
    -------
    numpy.ndarray
        (M, 3) positions (m, base frame).
    """
    data = robot.make_data()
    q = np.asarray(q, dtype=float)
    out = np.empty((len(q), 3))
    for m in range(len(q)):
        out[m] = robot.fk(q[m], data)[1]
    return out


def densify_polyline(points: np.ndarray, factor: int) -> np.ndarray:
    """Return a polyline with ``factor - 1`` evenly spaced points inserted per edge.

    Parameters
    ----------
    points : numpy.ndarray
        (P, 3) vertices.
    factor : int
        Sub-intervals per edge, >= 1.

    Returns
    -------
    numpy.ndarray
        ((P - 1) factor + 1, 3) points (the input when P < 2).
    """
    points = np.asarray(points, dtype=float)
    if len(points) < 2 or factor <= 1:
        return points
    fractions = np.arange(factor) / factor
    edges = points[:-1, None, :] + fractions[None, :, None] * np.diff(points, axis=0)[:, None, :]
    return np.vstack([edges.reshape(-1, 3), points[-1:]])


__all__ = ["max_abs_ratio", "LimitSetGuess", "infer_limit_set", "sampling_period",
           "command_lateness_s", "percentiles_ms", "differentiate", "resampled_derivative",
           "windowed_speed", "increasing_samples", "tool_positions", "densify_polyline"]
