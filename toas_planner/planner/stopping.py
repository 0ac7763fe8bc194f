"""A controlled stop of a running joint trajectory: slow its clock to rest, jerk-limited.

A stop must stay on the path and within the joint limits, and end at rest
so the drives stay enabled (a stream that ends while moving trips their
watchdog). Given the trajectory's samples ``q_k``, ``qd_k`` at ``k Ts`` this
module time-warps the rest of it: the commanded pose at wall time t is
``Q(tau(t))``, where the trajectory clock ``tau`` slows from rate 1 to 0 along
a jerk-limited profile (rate change: jerk ramp, constant deceleration
``A`` (1/s^2), jerk ramp). Joint velocity is ``Q'(tau) tau_dot`` (never above
the plan's), joint acceleration ``Q''(tau) tau_dot^2 + Q'(tau) tau_ddot``;
the second term can add to a joint that is already braking at its limit,
so candidates (start delay, ``A``) are tried in order of their time to rest
and the first one whose 5 ms samples pass the finite-difference limit check
(the planner's own verifier) is taken. Finishing the trajectory as planned
is always within the limits and ends at rest; it is the fallback when it is
sooner than any feasible deceleration. The core never imports rclpy.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from toas_planner import tolerances
from toas_planner.kinematics.joint_limits import JointLimits
from toas_planner.planner.verify import limit_ratios

#: Decelerations of the trajectory clock tried (1/s^2): 1/A s to rest plus the jerk ramp.
DECELERATIONS = (16.0, 8.0, 4.0, 2.0, 1.0, 0.5, 0.25)

#: Duration of each jerk ramp of the clock rate (s).
JERK_RAMP_S = 0.05

#: Latest start of the deceleration after the requested sample (s).
MAX_DELAY_S = 2.0

#: Step of the start delays tried (samples).
DELAY_STEP = 2


@dataclass(frozen=True)
class StopProfile:
    """How a running trajectory comes to rest.

    Attributes
    ----------
    start : int
        First sample index replaced; samples before it are sent as planned.
    q, qd : numpy.ndarray
        (W, n) the commands from ``start`` on (rad, rad/s); the last one is
        at rest (``qd`` exactly 0).
    tau : numpy.ndarray
        (W,) trajectory time of each command (s).
    deceleration : float
        ``A`` of the clock (1/s^2); 0 when the trajectory is finished as planned.
    finishes : bool
        True if no deceleration comes to rest sooner than the plan itself:
        the rest of the trajectory is sent unchanged.
    ts : float
        Wall time between commands (s).
    """

    start: int
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    deceleration: float
    finishes: bool

    ts: float = 0.005

    @property
    def time_to_rest(self) -> float:
        """Return the seconds from the ``start`` sample to the last command."""
        return float((len(self.tau) - 1) * self.ts) if len(self.tau) else 0.0


def clock_profile(acceleration: float, ramp_s: float, ts: float, rate_from: float = 1.0,
                  rate_to: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Return the trajectory clock's rate and position over wall time for one rate change.

    Parameters
    ----------
    acceleration : float
        Constant acceleration ``A`` of the rate (1/s^2), > 0.
    ramp_s : float
        Jerk ramp time (s); shortened to ``|rate_to - rate_from| / (2 A)`` if
        the rate change would not reach ``A``.
    ts : float
        Wall sampling period (s).
    rate_from, rate_to : float
        Clock rate at the start and the end (default 1 -> 0: a stop), >= 0.

    Returns
    -------
    rate : numpy.ndarray
        (W,) ``tau_dot`` at ``j ts``, from ``rate_from`` to exactly ``rate_to``.
    advance : numpy.ndarray
        (W,) ``tau(j ts) - tau(0)`` (s), non-decreasing.
    """
    a = float(acceleration)
    r0, r_end = float(rate_from), float(rate_to)
    change = abs(r_end - r0)
    sign = 1.0 if r_end >= r0 else -1.0
    if change == 0.0:
        return np.array([r0]), np.zeros(1)
    ramp = min(float(ramp_s), 0.5 * change / a)
    jerk = a / ramp
    hold = change / a - ramp  # constant phase: the ramps together change it by a * ramp
    t1, t2 = ramp, ramp + hold
    total = t2 + ramp
    n = int(np.ceil(total / ts)) + 1
    t = np.minimum(np.arange(n) * ts, total)
    # The rate change dr(t) >= 0 and its integral, then rate = r0 + sign * dr.
    dr = np.empty(n)
    dx = np.empty(n)
    p1 = t <= t1
    dr[p1] = 0.5 * jerk * t[p1] ** 2
    dx[p1] = jerk * t[p1] ** 3 / 6.0
    r1, x1 = 0.5 * jerk * t1 ** 2, jerk * t1 ** 3 / 6.0
    p2 = (t > t1) & (t <= t2)
    d = t[p2] - t1
    dr[p2] = r1 + a * d
    dx[p2] = x1 + r1 * d + 0.5 * a * d ** 2
    r2, x2 = r1 + a * hold, x1 + r1 * hold + 0.5 * a * hold ** 2
    p3 = t > t2
    d = t[p3] - t2
    dr[p3] = r2 + a * d - 0.5 * jerk * d ** 2
    dx[p3] = x2 + r2 * d + 0.5 * a * d ** 2 - jerk * d ** 3 / 6.0
    rate = r0 + sign * dr
    adv = r0 * t + sign * dx
    rate[-1] = r_end
    np.maximum(rate, 0.0, out=rate)
    return rate, np.maximum.accumulate(adv)


@dataclass(frozen=True)
class RateChange:
    """A jerk-limited change of the trajectory clock's rate, checked against the limits.

    Attributes
    ----------
    delay : int
        Samples after the requested one at which the change starts (the
        clock keeps ``rate_from`` until then).
    tau : numpy.ndarray
        (W,) trajectory time of each command of the change (s).
    rate : numpy.ndarray
        (W,) clock rate of each command, ``rate_from`` to ``rate_to``.
    q, qd : numpy.ndarray
        (W, n) the commands (rad, rad/s); ``qd`` is exactly 0 at the end of a stop.
    acceleration : float
        ``A`` of the rate (1/s^2).
    """

    delay: int
    tau: np.ndarray
    rate: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    acceleration: float


def warp_samples(q: np.ndarray, qd: np.ndarray, ts: float,
                 tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the trajectory's pose and velocity ``Q(tau)``, ``Q'(tau)`` (cubic Hermite).

    Parameters
    ----------
    q, qd : numpy.ndarray
        (N, n) samples at ``k ts`` (rad, rad/s).
    ts : float
        Sampling period (s).
    tau : numpy.ndarray
        (W,) trajectory times (s), clipped to ``[0, (N-1) ts]``.

    Returns
    -------
    pos, vel : numpy.ndarray
        (W, n) each; at a sample time exactly that sample.
    """
    return _hermite(q, qd, ts, np.asarray(tau, dtype=float))


def plan_rate_change(q: np.ndarray, qd: np.ndarray, ts: float, limits: JointLimits,
                     tau_from: float,
                     rate_from: float, rate_to: float, history: np.ndarray,
                     accelerations: Sequence[float] | None = None, max_time: float = np.inf,
                     max_delay_s: float | None = None,
                     rel_tol: float = tolerances.LIMIT_RELATIVE) -> RateChange | None:
    """Return the soonest rate change of the trajectory clock within the joint limits, or None.

    The clock runs at ``rate_from`` from trajectory time ``tau_from`` (the
    command of the requested sample) for a delay, then changes its rate to
    ``rate_to`` along :func:`clock_profile`. Candidates (delay, ``A``) are
    tried in order of the time to reach ``rate_to``; the first whose commands,
    with the ones before them and one held (a stop) or two at ``rate_to``
    after them, pass the finite-difference check of the planner's verifier
    is returned.

    Parameters
    ----------
    q, qd : numpy.ndarray
        (N, n) the trajectory's samples (rad, rad/s) at ``k ts``.
    ts : float
        Sampling period (s).
    limits : JointLimits
        Joint limits of the check.
    tau_from : float
        Trajectory time of the requested sample (s).
    rate_from, rate_to : float
        Clock rate before and after the change, in [0, 1]; ``rate_from`` > 0.
    history : numpy.ndarray
        (h, n) the commands sent just before the requested sample (rad), h >= 0.
    accelerations : sequence of float, optional
        Rate accelerations ``A`` tried (1/s^2); default :data:`DECELERATIONS`.
    max_time : float
        Only changes that reach ``rate_to`` sooner than this (s) are tried.
    max_delay_s : float, optional
        Latest start after the requested sample (s); default :data:`MAX_DELAY_S`.
    rel_tol : float
        Relative tolerance of the limit check.

    Returns
    -------
    RateChange or None
        None when no candidate passes (or all would run past the end).
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    end_tau = (q.shape[0] - 1) * ts
    accelerations = DECELERATIONS if accelerations is None else tuple(accelerations)
    max_delay = MAX_DELAY_S if max_delay_s is None else float(max_delay_s)
    history = np.asarray(history, dtype=float).reshape(-1, q.shape[1])
    profiles = {a: clock_profile(a, JERK_RAMP_S, ts, rate_from, rate_to) for a in accelerations}
    candidates = []
    for delay in range(0, int(round(max_delay / ts)) + 1, DELAY_STEP):
        tau_start = tau_from + delay * rate_from * ts
        if tau_start >= end_tau - ts:
            break
        for a, (rate, _) in profiles.items():
            reach = delay * ts + (len(rate) - 1) * ts
            if reach < max_time:
                candidates.append((reach, delay, a))
    candidates.sort()
    stop = rate_to == 0.0
    for _, delay, a in candidates:
        rate, advance = profiles[a]
        tau_start = tau_from + delay * rate_from * ts
        tau = tau_start + advance
        tail = tau[-1] + rate_to * ts * np.arange(1, 3)
        if (tau[-1] if stop else tail[-1]) > end_tau:
            continue  # would run past the end (for a stop finishing is as good)
        lead_tau = tau_from + rate_from * ts * np.arange(delay)
        pos, dpos = _hermite(q, qd, ts, np.concatenate([lead_tau, tau]))
        after = pos[-1:] if stop else _hermite(q, qd, ts, tail)[0]
        # The drives hold the last command of a stop: one more sample of it
        # closes the last acceleration difference.
        window = np.vstack([history, pos, after])
        ratios = limit_ratios(window, ts, limits)
        if (ratios.velocity.max() <= 1.0 + rel_tol
                and ratios.acceleration.max() <= 1.0 + rel_tol
                and not np.any(ratios.position_excess > 0.0)):
            vel = dpos[delay:] * rate[:, None]
            if stop:
                vel[-1] = 0.0
            return RateChange(delay=delay, tau=tau, rate=rate, q=pos[delay:], qd=vel,
                              acceleration=a)
    return None


def _hermite(q: np.ndarray, qd: np.ndarray, ts: float,
             tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite Q(tau) and Q'(tau) through the samples; tau in [0, (N-1) ts]."""
    f = np.clip(tau / ts, 0.0, len(q) - 1)
    i = np.minimum(np.floor(f).astype(int), len(q) - 2)
    u = (f - i)[:, None]
    p0, p1 = q[i], q[i + 1]
    m0, m1 = qd[i] * ts, qd[i + 1] * ts
    u2, u3 = u * u, u * u * u
    pos = ((2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0
           + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1)
    dpos = ((6 * u2 - 6 * u) * p0 + (3 * u2 - 4 * u + 1) * m0
            + (-6 * u2 + 6 * u) * p1 + (3 * u2 - 2 * u) * m1) / ts
    return pos, dpos


def plan_stop(q: np.ndarray, qd: np.ndarray, ts: float, limits: JointLimits, k_from: int,
              rel_tol: float = tolerances.LIMIT_RELATIVE) -> StopProfile:
    """Return the soonest controlled stop of a trajectory from sample ``k_from`` on.

    Parameters
    ----------
    q, qd : numpy.ndarray
        (N, n) the trajectory's commands (rad, rad/s) at ``k ts``; the
        trajectory itself passes the limit check and ends at rest.
    ts : float
        Sampling period (s).
    limits : JointLimits
        Joint limits the stop's samples are checked against (finite
        differences at ``ts``, as the planner verifies).
    k_from : int
        First sample that may differ from the plan (the samples before it
        may already be sent).
    rel_tol : float
        Relative tolerance of the limit check.

    Returns
    -------
    StopProfile
        ``finishes`` True when finishing as planned is the soonest rest.

    Raises
    ------
    ValueError
        If the arrays do not match or ``k_from`` is outside the trajectory.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    if q.ndim != 2 or q.shape != qd.shape or q.shape[0] < 2:
        raise ValueError(f"q and qd must both be (N, n) with N >= 2, got {q.shape}, "
                         f"{qd.shape}")
    n_samples = q.shape[0]
    k_from = int(k_from)
    if not 0 <= k_from < n_samples:
        raise ValueError(f"k_from must lie in [0, {n_samples - 1}], got {k_from}")
    finish_time = (n_samples - 1 - k_from) * ts

    def finish() -> StopProfile:
        # The trajectory ends at rest, but its last rate is q' times a path
        # speed that reaches 0 only to rounding (measured: 1e-16 rad/s at the
        # end of a TOAS diamond plan); a stop ends exactly at rest.
        tail = qd[k_from:].copy()
        tail[-1] = 0.0
        return StopProfile(start=k_from, q=q[k_from:].copy(), qd=tail,
                           tau=ts * np.arange(k_from, n_samples), deceleration=0.0,
                           finishes=True, ts=ts)

    history = q[max(0, k_from - 2):k_from]  # samples before the start in its differences
    change = plan_rate_change(q, qd, ts, limits, k_from * ts, 1.0, 0.0, history,
                              max_time=finish_time, rel_tol=rel_tol)
    if change is None or k_from + change.delay >= n_samples - 1:
        return finish()
    return StopProfile(start=k_from + change.delay, q=change.q, qd=change.qd, tau=change.tau,
                       deceleration=change.acceleration, finishes=False, ts=ts)
