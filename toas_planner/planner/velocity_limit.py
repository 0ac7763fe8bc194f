"""Velocity-limit curves (VLC): the largest end-effector speed the joints allow.

Two constructions, both returning a :class:`VelocityLimitCurve` sampled on
arc length:

* :func:`trial_vlc` -- the paper's Eq. (34)-(38). From a trial joint
  trajectory sampled at ``Ts`` it finds, per sample, the shortest interval
  ``T_k`` in which the step ``q_k -> q_{k+1}`` (and the second difference
  around ``q_k``) meets the joint velocity and acceleration limits, and scales
  the trial speed by ``Ts / T_k``. Eq. (37) is one-dimensional in
  ``Gamma_k = 1 / T_k`` with monotone constraints, so its optimum is the
  closed form of :func:`scaling_rate`; no interior-point solver is needed.
  (The paper prints the second difference as ``q_{k+1} - 2 q_k - q_{k-1}``;
  Eq. (35) and this module use ``q_{k+1} - 2 q_k + q_{k-1}``.)
* :func:`geometric_vlc` -- from the joint path's own derivatives
  ``q'(s)``, ``q''(s)``: ``sd <= qd_lim / |q'|`` and
  ``|q' sdd + q'' sd^2| <= qdd_lim`` for every ``|sdd| <= sdd_bound``
  (``sdd_bound = 0`` gives the simpler ``sd^2 <= qdd_lim / |q''|``).
  It does not depend on the trial profile's accelerations.
"""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from toas_planner.arrays import readonly as _readonly

#: Largest speed a VLC reports (m/s); stands in for "unbounded" where a joint
#: path is locally straight in joint space, so minima and logs stay finite.
VLC_CEILING_MPS = 1.0e3


@dataclass(frozen=True)
class VelocityLimitCurve:
    """An end-effector speed limit sampled along the path.

    Attributes
    ----------
    s : numpy.ndarray
        (N,) strictly increasing arc length of the samples (m).
    v_lim : numpy.ndarray
        (N,) largest allowed path speed at ``s`` (m/s), ``>= 0``.
    velocity_bound : numpy.ndarray
        (N,) the part of ``v_lim`` due to joint velocity limits (m/s).
    acceleration_bound : numpy.ndarray
        (N,) the part of ``v_lim`` due to joint acceleration limits (m/s).
    limiting_joint : numpy.ndarray
        (N,) int index of the joint that sets ``v_lim``.
    kind : str
        ``"trial"`` or ``"geometric"``.
    """

    s: np.ndarray
    v_lim: np.ndarray
    velocity_bound: np.ndarray
    acceleration_bound: np.ndarray
    limiting_joint: np.ndarray
    kind: str

    def __post_init__(self) -> None:
        """Validate the fields and freeze the arrays."""
        s = _readonly(self.s)
        v_lim = _readonly(self.v_lim)
        if s.ndim != 1 or s.size < 2:
            raise ValueError(f"s must be 1-D with >= 2 samples, got shape {s.shape}")
        # (not all > 0 rather than any <= 0: a NaN fails it; windows of s are
        # bisected on long grids, trusting this check.)
        if not np.all(np.diff(s) > 0.0):
            raise ValueError("s must be strictly increasing")
        for name in ("v_lim", "velocity_bound", "acceleration_bound", "limiting_joint"):
            value = np.asarray(getattr(self, name))
            if value.shape != s.shape:
                raise ValueError(f"{name} must have shape {s.shape}, got {value.shape}")
        if np.any(~np.isfinite(v_lim)) or np.any(v_lim < 0.0):
            raise ValueError("v_lim must be finite and >= 0")
        joints = np.array(self.limiting_joint, dtype=int)
        joints.setflags(write=False)
        object.__setattr__(self, "s", s)
        object.__setattr__(self, "v_lim", v_lim)
        object.__setattr__(self, "velocity_bound", _readonly(self.velocity_bound))
        object.__setattr__(self, "acceleration_bound", _readonly(self.acceleration_bound))
        object.__setattr__(self, "limiting_joint", joints)

    def __call__(self, s: float | np.ndarray) -> float | np.ndarray:
        """Return the limit at arc length ``s`` (m), linear between samples.

        Parameters
        ----------
        s : float or numpy.ndarray
            Arc length (m); clamped to ``[s[0], s[-1]]``.

        Returns
        -------
        float or numpy.ndarray
            Speed limit (m/s), same shape as ``s``.
        """
        return np.interp(s, self.s, self.v_lim)

    def scaled(self, factor: npt.ArrayLike) -> "VelocityLimitCurve":
        """Return a copy with ``v_lim`` multiplied by ``factor`` (scalar or (N,))."""
        factor = np.broadcast_to(np.asarray(factor, dtype=float), self.s.shape)
        if np.any(factor < 0.0) or np.any(~np.isfinite(factor)):
            raise ValueError("factor must be finite and >= 0")
        return VelocityLimitCurve(self.s, self.v_lim * factor, self.velocity_bound,
                                  self.acceleration_bound, self.limiting_joint, self.kind)

    def capped(self, v_cap: float) -> "VelocityLimitCurve":
        """Return a copy with ``v_lim`` limited to ``v_cap`` (m/s)."""
        return VelocityLimitCurve(self.s, np.minimum(self.v_lim, v_cap), self.velocity_bound,
                                  self.acceleration_bound, self.limiting_joint, self.kind)


def _check_limits(qd_lim: npt.ArrayLike, qdd_lim: npt.ArrayLike,
                  n_joints: int) -> tuple[np.ndarray, np.ndarray]:
    qd_lim = np.asarray(qd_lim, dtype=float)
    qdd_lim = np.asarray(qdd_lim, dtype=float)
    for name, value in (("qd_lim", qd_lim), ("qdd_lim", qdd_lim)):
        if value.shape != (n_joints,):
            raise ValueError(f"{name} must have shape ({n_joints},), got {value.shape}")
        bad = np.flatnonzero(~(value > 0.0) | ~np.isfinite(value))
        if bad.size:
            raise ValueError(f"{name}[{bad[0]}] must be finite and > 0, got {value[bad[0]]}")
    return qd_lim, qdd_lim


def scaling_rate(dq: np.ndarray, d2q: np.ndarray, qd_lim: np.ndarray,
                 qdd_lim: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve Eq. (37) in closed form: the largest admissible ``Gamma = 1/T``.

    ``max Gamma`` subject to ``|dq_i| Gamma <= qd_lim_i`` and
    ``|d2q_i| Gamma^2 <= qdd_lim_i`` for every joint ``i``. Each constraint
    is monotone in ``Gamma > 0``, so the feasible set is ``(0, Gamma*]`` with
    ``Gamma* = min_i min(qd_lim_i / |dq_i|, sqrt(qdd_lim_i / |d2q_i|))``.

    Parameters
    ----------
    dq : numpy.ndarray
        (K, n) first differences ``q_{k+1} - q_k`` (rad).
    d2q : numpy.ndarray
        (K, n) second differences ``q_{k+1} - 2 q_k + q_{k-1}`` (rad).
    qd_lim, qdd_lim : numpy.ndarray
        (n,) joint velocity (rad/s) and acceleration (rad/s^2) limits, > 0.

    Returns
    -------
    gamma : numpy.ndarray
        (K,) ``Gamma*`` (1/s); ``inf`` where every difference is zero.
    gamma_velocity : numpy.ndarray
        (K,) the velocity part ``min_i qd_lim_i / |dq_i|`` (1/s).
    gamma_acceleration : numpy.ndarray
        (K,) the acceleration part ``min_i sqrt(qdd_lim_i / |d2q_i|)`` (1/s).
    joint : numpy.ndarray
        (K,) int index of the joint that attains ``Gamma*``.
    """
    dq = np.atleast_2d(np.asarray(dq, dtype=float))
    d2q = np.atleast_2d(np.asarray(d2q, dtype=float))
    if dq.shape != d2q.shape:
        raise ValueError(f"dq and d2q must have the same shape, got {dq.shape}, {d2q.shape}")
    qd_lim, qdd_lim = _check_limits(qd_lim, qdd_lim, dq.shape[1])
    with np.errstate(divide="ignore"):
        g_vel = qd_lim / np.abs(dq)
        g_acc = np.sqrt(qdd_lim / np.abs(d2q))
    return _binding_bound(g_vel, g_acc)


def _binding_bound(vel: np.ndarray, acc: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per sample, the bound the joints impose and the joint that imposes it.

    Parameters
    ----------
    vel, acc : numpy.ndarray
        (K, n) the bound of each joint's velocity and acceleration limit
        (same units, e.g. 1/s or m/s).

    Returns
    -------
    bound, vel_min, acc_min : numpy.ndarray
        (K,) ``min_i min(vel_i, acc_i)``, ``min_i vel_i`` and ``min_i acc_i``.
    joint : numpy.ndarray
        (K,) int index of the joint that attains ``bound``.
    """
    if (_COLUMNWISE_BOUND and vel.ndim == 2 and vel.shape == acc.shape and vel.shape[1] > 0
            and vel.dtype == acc.dtype == np.float64):
        # Joint by joint (elementwise minima across the n columns instead of
        # reductions along K rows of n: ~2x faster on a VLC's arrays). Minima
        # are exact and NaN propagates either way; the first index of the
        # minimum by strict comparisons, as argmin takes it. Only where no
        # sample holds a NaN (argmin takes the first NaN) and no entry has its
        # sign bit set (a minimum of -0.0 and 0.0 may come out with either
        # sign, by rows or by columns): the reference below decides there.
        # (The VLC's bounds are quotients and roots of magnitudes.)
        per_joint = np.minimum(vel, acc)
        low = per_joint[:, 0].copy()
        vel_min, acc_min = vel[:, 0].copy(), acc[:, 0].copy()
        joint = np.zeros(low.size, dtype=np.intp)
        for c in range(1, per_joint.shape[1]):
            column = per_joint[:, c]
            joint[column < low] = c
            np.minimum(low, column, out=low)
            np.minimum(vel_min, vel[:, c], out=vel_min)
            np.minimum(acc_min, acc[:, c], out=acc_min)
        if not (np.isnan(low).any() or np.signbit(vel).any() or np.signbit(acc).any()):
            # The bound gathered at that joint, as below (the same entry).
            return per_joint[np.arange(joint.size), joint], vel_min, acc_min, joint
    per_joint = np.minimum(vel, acc)
    joint = np.argmin(per_joint, axis=1)
    bound = per_joint[np.arange(per_joint.shape[0]), joint]
    return bound, vel.min(axis=1), acc.min(axis=1), joint


#: False: :func:`_binding_bound` reduces along the rows (the tests' reference).
_COLUMNWISE_BOUND = True


def trial_vlc(s: np.ndarray, v_trial: np.ndarray, q_trial: np.ndarray, ts: float,
              qd_lim: np.ndarray, qdd_lim: np.ndarray) -> VelocityLimitCurve:
    """Return the paper's VLC (Eq. 34-38) from a trial joint trajectory.

    For interior samples ``k = 1 .. N-2``: ``T_k = 1 / Gamma_k`` from
    :func:`scaling_rate` with ``dq = q_{k+1} - q_k`` and
    ``d2q = q_{k+1} - 2 q_k + q_{k-1}``, and ``v_lim,k = v_c,k Ts / T_k``.
    The end samples copy their neighbours (no second difference exists
    there). Samples with equal ``s`` (a trial at rest) are merged, keeping
    the smallest limit.

    Parameters
    ----------
    s : numpy.ndarray
        (N,) non-decreasing arc length of the trial samples (m).
    v_trial : numpy.ndarray
        (N,) trial path speed ``v_c,k`` (m/s), >= 0.
    q_trial : numpy.ndarray
        (N, n) trial joint positions at ``k Ts`` (rad).
    ts : float
        Trial sampling period ``Ts`` (s).
    qd_lim, qdd_lim : numpy.ndarray
        (n,) joint velocity (rad/s) and acceleration (rad/s^2) limits.

    Returns
    -------
    VelocityLimitCurve
        ``kind == "trial"``, capped at :data:`VLC_CEILING_MPS`.
    """
    s = np.asarray(s, dtype=float)
    v_trial = np.asarray(v_trial, dtype=float)
    q_trial = np.asarray(q_trial, dtype=float)
    if q_trial.ndim != 2 or q_trial.shape[0] != s.shape[0] or v_trial.shape != s.shape:
        raise ValueError("s (N,), v_trial (N,) and q_trial (N, n) must agree in N")
    if s.shape[0] < 3:
        raise ValueError(f"the trial needs >= 3 samples, got {s.shape[0]}")
    if not ts > 0.0:
        raise ValueError(f"ts must be > 0, got {ts}")
    dq = q_trial[2:] - q_trial[1:-1]
    d2q = q_trial[2:] - 2.0 * q_trial[1:-1] + q_trial[:-2]
    gamma, g_vel, g_acc, joint = scaling_rate(dq, d2q, qd_lim, qdd_lim)
    v_c = v_trial[1:-1]
    with np.errstate(invalid="ignore"):
        # 0 * inf (trial at rest, no motion) carries no information: ceiling.
        v_lim = np.where(np.isfinite(gamma), v_c * ts * gamma, VLC_CEILING_MPS)
        v_vel = np.where(np.isfinite(g_vel), v_c * ts * g_vel, VLC_CEILING_MPS)
        v_acc = np.where(np.isfinite(g_acc), v_c * ts * g_acc, VLC_CEILING_MPS)
    pad = (lambda a: np.concatenate([a[:1], a, a[-1:]]))
    v_lim, v_vel, v_acc, joint = pad(v_lim), pad(v_vel), pad(v_acc), pad(joint)
    v_lim = np.minimum(np.nan_to_num(v_lim, nan=VLC_CEILING_MPS), VLC_CEILING_MPS)
    v_vel = np.minimum(np.nan_to_num(v_vel, nan=VLC_CEILING_MPS), VLC_CEILING_MPS)
    v_acc = np.minimum(np.nan_to_num(v_acc, nan=VLC_CEILING_MPS), VLC_CEILING_MPS)
    return _merge_equal_s(s, v_lim, v_vel, v_acc, joint, "trial")


def _merge_equal_s(s: np.ndarray, v_lim: np.ndarray, v_vel: np.ndarray, v_acc: np.ndarray,
                   joint: np.ndarray, kind: str) -> "VelocityLimitCurve":
    if np.any(np.diff(s) < 0.0):
        raise ValueError("s must be non-decreasing")
    # A trial at rest (start, end) repeats s; keep the smallest limit there.
    keys, start = np.unique(s, return_index=True)
    if keys.size == s.size:
        return VelocityLimitCurve(s, v_lim, v_vel, v_acc, joint, kind)
    out = np.minimum.reduceat(v_lim, start)
    best = [i0 + int(np.argmin(v_lim[i0:i1]))
            for i0, i1 in zip(start, list(start[1:]) + [s.size])]
    return VelocityLimitCurve(keys, out, np.minimum.reduceat(v_vel, start),
                              np.minimum.reduceat(v_acc, start), joint[best], kind)


def geometric_vlc(s: np.ndarray, q_prime: np.ndarray, q_second: np.ndarray, qd_lim: np.ndarray,
                  qdd_lim: np.ndarray, sdd_bound: float = 0.0) -> VelocityLimitCurve:
    """Return the VLC from the joint path's derivatives along arc length.

    With ``qd = q' sd`` and ``qdd = q' sdd + q'' sd^2``:
    ``sd <= qd_lim_i / |q'_i|`` and, for every ``|sdd| <= sdd_bound``,
    ``|q''_i| sd^2 <= qdd_lim_i - |q'_i| sdd_bound``. Where the right side
    is not positive (``sdd_bound`` alone saturates joint ``i``) the limit is
    0 and the caller must lower ``sdd_bound`` there.

    Parameters
    ----------
    s : numpy.ndarray
        (N,) strictly increasing arc length (m).
    q_prime : numpy.ndarray
        (N, n) ``dq/ds`` (rad/m).
    q_second : numpy.ndarray
        (N, n) ``d2q/ds2`` (rad/m^2).
    qd_lim, qdd_lim : numpy.ndarray
        (n,) joint velocity (rad/s) and acceleration (rad/s^2) limits.
    sdd_bound : float, optional
        Path acceleration magnitude the condition must hold for (m/s^2);
        0 gives ``sd^2 <= qdd_lim / |q''|``.

    Returns
    -------
    VelocityLimitCurve
        ``kind == "geometric"``, capped at :data:`VLC_CEILING_MPS`.
    """
    s = np.asarray(s, dtype=float)
    q_prime = np.asarray(q_prime, dtype=float)
    q_second = np.asarray(q_second, dtype=float)
    if q_prime.ndim != 2 or q_prime.shape != q_second.shape or q_prime.shape[0] != s.size:
        raise ValueError("q_prime and q_second must both be (N, n) with N == len(s)")
    if not (np.isfinite(sdd_bound) and sdd_bound >= 0.0):
        raise ValueError(f"sdd_bound must be finite and >= 0, got {sdd_bound}")
    qd_lim, qdd_lim = _check_limits(qd_lim, qdd_lim, q_prime.shape[1])
    headroom = np.maximum(qdd_lim - np.abs(q_prime) * sdd_bound, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        v_vel_j = qd_lim / np.abs(q_prime)
        v_acc_j = np.sqrt(headroom / np.abs(q_second))
    # No headroom: sdd_bound alone saturates the joint, even at rest.
    v_acc_j = np.where(headroom <= 0.0, 0.0, v_acc_j)
    v_lim, v_vel, v_acc, joint = _binding_bound(v_vel_j, v_acc_j)
    return VelocityLimitCurve(s, np.minimum(v_lim, VLC_CEILING_MPS),
                              np.minimum(v_vel, VLC_CEILING_MPS),
                              np.minimum(v_acc, VLC_CEILING_MPS), joint, "geometric")
