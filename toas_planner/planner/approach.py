"""A joint-space approach move from where the arm is to where a trajectory starts.

A planned trajectory starts at the IK solution of the path's first point; the
arm may stand elsewhere (another path was executed before). Streaming such a
trajectory would command a jump. The approach is one synchronised,
jerk-limited rest-to-rest move: every joint follows q(τ) = q_from + Δq·σ(τ),
with σ a symmetric S-curve from 0 to 1 whose speed, acceleration and jerk
limits are the tightest of the joints' (scaled by a margin), so each joint
stays within its own limits and all arrive together.
"""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from toas_planner.scurve import plan_symmetric

#: Fraction of the joint limits the approach may use.
APPROACH_LIMIT_FRACTION = 0.8
#: Jerk of σ per unit of σ's acceleration limit (1/s): smooth but quick.
JERK_PER_ACCELERATION_1_S = 10.0


@dataclass(frozen=True)
class ApproachMotion:
    """Sampled approach move.

    Attributes
    ----------
    t : numpy.ndarray
        (N,) sample times from the start of the move (s), spacing ``ts``.
    q, qd : numpy.ndarray
        (N, n) joint positions (rad) and velocities (rad/s); q[0] = q_from,
        q[-1] = q_to, qd zero at both ends.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray

    @property
    def duration(self) -> float:
        """Return the time of the last sample (s)."""
        return float(self.t[-1]) if self.t.size else 0.0


def approach_motion(q_from: npt.ArrayLike, q_to: npt.ArrayLike, velocity_limit: npt.ArrayLike,
                    acceleration_limit: npt.ArrayLike, ts: float,
                    fraction: float = APPROACH_LIMIT_FRACTION) -> ApproachMotion:
    """Plan the synchronised rest-to-rest move from ``q_from`` to ``q_to``.

    Parameters
    ----------
    q_from, q_to : array_like
        (n,) start and goal joint positions (rad).
    velocity_limit, acceleration_limit : array_like
        (n,) joint limits (rad/s, rad/s^2), > 0.
    ts : float
        Sample period (s), > 0.
    fraction : float
        Share of the limits to use, in (0, 1].

    Returns
    -------
    ApproachMotion
        A single sample at q_to when the positions are equal.

    Raises
    ------
    ValueError
        Naming the bad argument.
    """
    q_from = np.asarray(q_from, dtype=float)
    q_to = np.asarray(q_to, dtype=float)
    qd_lim = np.asarray(velocity_limit, dtype=float)
    qdd_lim = np.asarray(acceleration_limit, dtype=float)
    if q_from.shape != q_to.shape or q_from.ndim != 1:
        raise ValueError(f"q_from and q_to must be equal 1-D shapes, got {q_from.shape} "
                         f"and {q_to.shape}")
    for name, value in (("velocity_limit", qd_lim), ("acceleration_limit", qdd_lim)):
        if value.shape != q_from.shape or not np.all(np.isfinite(value) & (value > 0)):
            raise ValueError(f"{name} must be {q_from.shape} finite values > 0")
    if not (np.all(np.isfinite(q_from)) and np.all(np.isfinite(q_to))):
        raise ValueError("q_from and q_to must be finite")
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction!r}")
    if not ts > 0.0:
        raise ValueError(f"ts must be > 0, got {ts!r}")
    delta = q_to - q_from
    distance = np.abs(delta)
    if not np.any(distance > 0.0):
        return ApproachMotion(np.zeros(1), q_to[None, :].copy(), np.zeros((1, q_to.size)))
    moving = distance > 0.0
    # sigma in [0, 1]: joint i moves delta_i * sigma, so its limits bound sigma's.
    v_sigma = fraction * float(np.min(qd_lim[moving] / distance[moving]))
    a_sigma = fraction * float(np.min(qdd_lim[moving] / distance[moving]))
    result = plan_symmetric(1.0, 0.0, 0.0, v_sigma, a_sigma, JERK_PER_ACCELERATION_1_S * a_sigma)
    profile = result.profile
    if profile is None:  # never: a rest-to-rest move under positive limits always exists
        raise RuntimeError(f"approach move: {result.message}")
    n = int(np.ceil(profile.duration / ts))
    t = np.minimum(ts * np.arange(n + 1), profile.duration)
    sigma, sigma_d, _, _ = profile.evaluate(t)
    sigma[-1], sigma_d[-1] = 1.0, 0.0
    q = q_from[None, :] + sigma[:, None] * delta[None, :]
    qd = sigma_d[:, None] * delta[None, :]
    return ApproachMotion(ts * np.arange(n + 1), q, qd)
