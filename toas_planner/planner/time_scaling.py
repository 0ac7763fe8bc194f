"""Time scaling of a running joint trajectory: speed override and controlled stop.

The stream sends, at wall sample k, the trajectory's pose at trajectory time
``tau_k``; the clock advances by ``rate * Ts`` per sample. At rate 1 the
samples are the plan's own; a lower constant rate r scales joint velocity by
r and joint acceleration by r^2, so it is always within the limits. A change
of the rate is the only risky part (it adds ``Q'(tau) * rate_dot`` to the
joint acceleration): it follows the jerk-limited rate profile of
:mod:`toas_planner.planner.stopping` and is checked against the joint limits
before it is taken (:func:`~toas_planner.planner.stopping.plan_rate_change`);
a stop is a change to rate 0, the same code as ``plan_stop``. The class is
clock-free: the sample index is its clock, so tests drive it without time.
The core never imports rclpy.
"""

import math
import threading
from dataclasses import dataclass
from typing import Optional

import numpy as np
import numpy.typing as npt

from toas_planner.kinematics.joint_limits import JointLimits
from toas_planner.planner.stopping import RateChange, plan_rate_change, warp_samples

#: Lowest speed scale (a lower request is raised to it): the stream always moves on.
MIN_SPEED_SCALE = 0.05

#: Accelerations of the rate tried for a speed change (1/s^2): gentle before quick.
SCALE_ACCELERATIONS = (4.0, 2.0, 1.0, 0.5, 0.25)

#: A change is planned from this far ahead of the stream (s), doubled while it overtakes.
LEAD_S = 0.05


def check_speed_scale(value: float, field: str) -> float:
    """Return a speed scale in [MIN_SPEED_SCALE, 1] from ``value`` in [0, 1], or raise.

    Parameters
    ----------
    value : float
        Requested scale; values in [0, MIN_SPEED_SCALE) are raised to it.
    field : str
        Name of the input for the error message.

    Raises
    ------
    ValueError
        If ``value`` is not a finite number in [0, 1]; the message names ``field``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or not 0.0 <= value <= 1.0:
        raise ValueError(f"{field} must be a number in [0, 1], got {value!r}")
    return max(float(value), MIN_SPEED_SCALE)


@dataclass(frozen=True)
class _Schedule:
    """The clock from sample ``k0`` on: constant ``rate0``, then optionally one change."""

    k0: int
    tau0: float
    rate0: float
    change_k: int = -1  # first sample of the change, or -1
    change: Optional[RateChange] = None
    rate_after: float = 1.0


@dataclass(frozen=True)
class WarpSample:
    """One command of the warped stream.

    Attributes
    ----------
    q, qd : numpy.ndarray
        (n,) command (rad, rad/s).
    tau : float
        Trajectory time of the command (s).
    rate : float
        Clock rate (the speed scale in effect).
    last : bool
        True for the last command (the end of the trajectory or of a stop).
    """

    q: np.ndarray
    qd: np.ndarray
    tau: float
    rate: float
    last: bool


class TimeWarp:
    """The stream's clock over a planned trajectory; thread-safe between one sender and callers.

    Parameters
    ----------
    q, qd : numpy.ndarray
        (N, n) the trajectory (rad, rad/s) at ``k ts``; within the limits,
        ending at rest.
    ts : float
        Sampling period (s).
    limits : JointLimits
        Joint limits every change is checked against.
    scale : float
        Initial clock rate in (0, 1] (from rest any constant rate is feasible).
    """

    def __init__(self, q: npt.ArrayLike, qd: npt.ArrayLike, ts: float, limits: JointLimits,
                 scale: float = 1.0) -> None:
        self.q = np.asarray(q, dtype=float)
        self.qd = np.asarray(qd, dtype=float)
        if self.q.ndim != 2 or self.q.shape != self.qd.shape or self.q.shape[0] < 2:
            raise ValueError(f"q and qd must both be (N, n) with N >= 2, got {self.q.shape}, "
                             f"{self.qd.shape}")
        self.ts = float(ts)
        self.limits = limits
        scale = check_speed_scale(scale, "scale")
        self.end_tau = (self.q.shape[0] - 1) * self.ts
        self._lock = threading.Lock()
        self._schedule = _Schedule(k0=0, tau0=0.0, rate0=scale, rate_after=scale)
        self._latest = -1  # last sample index handed out
        self._stopping = False

    @property
    def stopping(self) -> bool:
        """Return True once a stop to rest is scheduled."""
        return self._stopping

    @property
    def latest(self) -> int:
        """Return the index of the last sample handed out (-1 before the first)."""
        return self._latest

    def max_samples(self) -> int:
        """Return an upper bound of the samples the stream can send (at the lowest scale)."""
        return int(math.ceil(self.end_tau / (self.ts * MIN_SPEED_SCALE))) + 1 + \
            int(math.ceil(10.0 / self.ts))

    def _clock(self, schedule: "_Schedule", k: int) -> tuple[float, float, int]:
        """Return (tau, rate, change row or -1) of sample ``k`` under ``schedule``."""
        if schedule.change is not None and k >= schedule.change_k:
            j = k - schedule.change_k
            width = len(schedule.change.tau)
            if j < width:
                return float(schedule.change.tau[j]), float(schedule.change.rate[j]), j
            return (float(schedule.change.tau[-1]) + (j - width + 1) * schedule.rate_after
                    * self.ts, schedule.rate_after, -1)
        return schedule.tau0 + (k - schedule.k0) * schedule.rate0 * self.ts, schedule.rate0, -1

    def clock(self, k: int) -> tuple[float, float]:
        """Return ``(tau, rate)`` of sample ``k`` (s, 1) as scheduled now."""
        tau, rate, _ = self._clock(self._schedule, int(k))
        return min(tau, self.end_tau), rate

    def time_to_end(self, k: int) -> float:
        """Return the seconds from sample ``k`` to the last one as scheduled now.

        During a stop, the time to rest; otherwise the rest of the trajectory
        at the rate of sample ``k``.
        """
        schedule = self._schedule
        if self._stopping and schedule.change is not None:
            last = schedule.change_k + len(schedule.change.tau) - 1
            return max(0, last - int(k)) * self.ts
        tau, rate = self.clock(k)
        return (self.end_tau - tau) / rate if rate > 0.0 else 0.0

    def sample(self, k: int) -> WarpSample:
        """Return the command of sample ``k`` (called by the sender, k increasing).

        Returns
        -------
        WarpSample
        """
        schedule = self._schedule  # one read: a change swaps it whole
        self._latest = k
        tau, rate, row = self._clock(schedule, k)
        if row >= 0:
            change = schedule.change
            assert change is not None  # a change row only exists under a change
            last = rate == 0.0 and row == len(change.tau) - 1
            return WarpSample(change.q[row], change.qd[row], tau, rate, last)
        if tau >= self.end_tau - 1e-12:
            return WarpSample(self.q[-1], np.zeros_like(self.qd[-1]), self.end_tau, rate, True)
        index = tau / self.ts
        nearest = round(index)
        if abs(index - nearest) < 1e-9:  # on a sample (always at rate 1 from the start)
            return WarpSample(self.q[nearest], self.qd[nearest] * rate, tau, rate, False)
        pos, vel = warp_samples(self.q, self.qd, self.ts, np.array([tau]))
        return WarpSample(pos[0], vel[0] * rate, tau, rate, False)

    def request(self, scale: float,
                lead_s: float = LEAD_S) -> tuple[str, RateChange | None, int]:
        """Change the clock rate to ``scale`` (0 = stop to rest), jerk-limited, within the limits.

        Planned from a little ahead of the sender; if the sender overtakes the
        planned start while this computes, it is planned again further ahead.

        Parameters
        ----------
        scale : float
            Target rate: 0 for a controlled stop, else in (0, 1] (raised to
            :data:`MIN_SPEED_SCALE`).
        lead_s : float
            First lead (s) ahead of the last sample handed out.

        Returns
        -------
        (str, RateChange or None, int)
            ``"changed"`` (the change and its first sample index), ``"same"``
            (already at that rate), ``"finishes"`` (a stop: finishing the plan is
            the soonest rest, or a speed change: too close to the end),
            ``"stopping"`` (a stop is already scheduled) or ``"infeasible"``
            (no change within the limits from here; the rate stays).
        """
        target = 0.0 if scale == 0.0 else check_speed_scale(scale, "scale")
        lead = max(1, int(round(lead_s / self.ts)))
        for _ in range(50):
            schedule = self._schedule
            if self._stopping:
                return "stopping", None, -1
            k_from = self._latest + lead
            if schedule.change is not None and target != 0.0:
                # One speed change at a time: a new one starts where the pending
                # one ends (a stop does not wait; its check includes the samples
                # of the change before it).
                k_from = max(k_from, schedule.change_k + len(schedule.change.tau))
            tau_from, rate_from, _ = self._clock(schedule, k_from)
            if rate_from == target:
                return "same", None, -1
            if tau_from >= self.end_tau - 2 * self.ts:
                return "finishes", None, -1
            history = np.array([self._pose_at(schedule, k) for k in (k_from - 2, k_from - 1)
                                if k >= 0]).reshape(-1, self.q.shape[1])
            rest = (self.end_tau - tau_from) / rate_from
            change = plan_rate_change(
                self.q, self.qd, self.ts, self.limits, tau_from, rate_from, target, history,
                accelerations=None if target == 0.0 else SCALE_ACCELERATIONS,
                max_time=rest if target == 0.0 else np.inf)
            if change is None:
                return ("finishes" if target == 0.0 else "infeasible"), None, -1
            with self._lock:
                if self._latest < k_from and self._schedule is schedule:
                    self._schedule = _Schedule(k0=k_from, tau0=tau_from, rate0=rate_from,
                                               change_k=k_from + change.delay, change=change,
                                               rate_after=target)
                    self._stopping = target == 0.0
                    return "changed", change, k_from + change.delay
            lead *= 2
        return "infeasible", None, -1

    def _pose_at(self, schedule: "_Schedule", k: int) -> np.ndarray:
        """Return the commanded pose (n,) of sample ``k`` under ``schedule`` (rad)."""
        tau, _, row = self._clock(schedule, k)
        if row >= 0:
            assert schedule.change is not None  # a change row only exists under a change
            return schedule.change.q[row]
        return warp_samples(self.q, self.qd, self.ts, np.array([min(tau, self.end_tau)]))[0][0]
