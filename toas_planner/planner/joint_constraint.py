"""Joint velocity/acceleration limits as a constraint on the path motion (s, sd, sdd).

Along a geometric joint path q(s) the joint rates are::

    qd  = q'(s) sd
    qdd = q'(s) sdd + q''(s) sd^2

so a path motion is within the joint limits iff, for every joint i,
``|q_i' sd| <= qd_lim_i`` and ``|q_i' sdd + q_i'' sd^2| <= qdd_lim_i``. The
velocity-limit curve only holds the ``sdd = 0`` part of the second
condition; the segment scheduler gets this whole constraint
(:attr:`toas_planner.scurve.SegmentLimits.path_constraint`) so that its
profiles are feasible by construction, not after repair.

For speed (the WOA evaluates it at ~10^5 points per segment) ``q'/qdd_lim``,
``q''/qdd_lim`` and ``max_i |q_i'|/qd_lim_i`` are tabulated on a uniform
arc-length grid and interpolated linearly; the grid is fine (default 25 um)
against the joint path's features (the butterfly's near-cusps have radii of
~0.1 mm), and the scheduler searches with a margin below ratio 1.

The 5 ms finite differences of the verifier (Eq. 34-35) are weighted
averages of qd and qdd over one or two periods, so a motion whose
continuous ratio is <= 1 everywhere also passes the verifier.
"""

import numpy as np

#: Default spacing of the tabulation grid (m).
GRID_SPACING_M = 2.5e-5


class JointRateConstraint:
    """Vectorised ``ratio(s, sd, sdd)`` of the joint limits along a joint path.

    Parameters
    ----------
    joint_path : toas_planner.kinematics.joint_path.JointPath
        q(s) with ``q(s, 1)`` (rad/m) and ``q(s, 2)`` (rad/m^2).
    qd_lim, qdd_lim : array_like
        (n,) joint velocity (rad/s) and acceleration (rad/s^2) limits, > 0.
    spacing : float, optional
        Grid spacing of the tabulation (m), > 0.

    Notes
    -----
    Immutable after construction (its tables are read-only); calling it is
    thread-safe.
    """

    def __init__(self, joint_path, qd_lim, qdd_lim, spacing=GRID_SPACING_M):
        qd_lim = np.asarray(qd_lim, dtype=float)
        qdd_lim = np.asarray(qdd_lim, dtype=float)
        n = joint_path.n_joints
        for name, lim in (("qd_lim", qd_lim), ("qdd_lim", qdd_lim)):
            if lim.shape != (n,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0.0):
                raise ValueError(f"{name} must be ({n},) finite and > 0")
        if not (np.isfinite(spacing) and spacing > 0.0):
            raise ValueError(f"spacing must be finite and > 0, got {spacing!r}")
        s_lo, s_hi = float(joint_path.s_nodes[0]), float(joint_path.s_nodes[-1])
        count = max(2, int(np.ceil((s_hi - s_lo) / spacing)) + 1)
        grid = np.linspace(s_lo, s_hi, count)
        q1 = joint_path.q(grid, 1)
        q2 = joint_path.q(grid, 2)
        self._s_lo = s_lo
        self._h = (s_hi - s_lo) / (count - 1)
        #: Grid spacing of the tables (m): a sampled check of this
        #: constraint needs samples at most this far apart in arc length.
        self.spacing = self._h
        self._count = count
        self._n = n
        vel = np.max(np.abs(q1) / qd_lim, axis=1)
        # One row per grid interval: [P (n), Q (n), vel | dP (n), dQ (n), dvel]
        # with P = q'/qdd_lim, Q = q''/qdd_lim, so one gather serves all.
        base = np.hstack([q1 / qdd_lim, q2 / qdd_lim, vel[:, None]])
        self._table = np.ascontiguousarray(np.hstack([base[:-1], np.diff(base, axis=0)]))
        self._table.setflags(write=False)

    def __call__(self, s, sd, sdd):
        """Return the largest joint-limit ratio at each sample.

        Parameters
        ----------
        s : array_like
            Arc length (m), any shape; clipped to the path.
        sd : array_like
            Path speed (m/s), same shape.
        sdd : array_like
            Path acceleration (m/s^2), same shape.

        Returns
        -------
        numpy.ndarray
            Same shape: ``max_i max(|q_i' sd| / qd_lim_i,
            |q_i' sdd + q_i'' sd^2| / qdd_lim_i)``; <= 1 is within limits.
        """
        s = np.asarray(s, dtype=float)
        shape = s.shape
        s = s.reshape(-1)
        sd = np.asarray(sd, dtype=float).reshape(-1)
        sdd = np.asarray(sdd, dtype=float).reshape(-1)
        u = np.clip((s - self._s_lo) / self._h, 0.0, self._count - 1.0)
        i = np.minimum(u.astype(np.intp), self._count - 2)
        w = (u - i)[:, None]
        rows = self._table[i]
        m = 2 * self._n + 1
        pqv = rows[:, :m] + w * rows[:, m:]
        n = self._n
        acc = np.abs(pqv[:, :n] * sdd[:, None] + pqv[:, n:2 * n] * (sd * sd)[:, None])
        vel = np.abs(sd) * pqv[:, 2 * n]
        return np.maximum(vel, acc.max(axis=1)).reshape(shape)

    def shifted(self, s0):
        """Return ``f(x, v, a) = self(s0 + x, v, a)`` for a segment starting at ``s0`` (m)."""
        s0 = float(s0)

        def segment_constraint(x, v, a):
            return self(s0 + np.asarray(x, dtype=float), v, a)
        return segment_constraint
