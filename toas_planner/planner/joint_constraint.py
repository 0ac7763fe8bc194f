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

For speed (a segment search evaluates it at ~10^5 points) ``q'/qdd_lim``,
``q''/qdd_lim`` and ``max_i |q_i'|/qd_lim_i`` are tabulated on a uniform
arc-length grid and interpolated linearly; the grid is fine (default 25 um)
against the joint path's features (the butterfly's near-cusps have radii of
~0.1 mm), and the scheduler searches with a margin below ratio 1.

The 5 ms finite differences of the verifier (Eq. 34-35) are weighted
averages of qd and qdd over one or two periods, so a motion whose
continuous ratio is <= 1 everywhere also passes the verifier.

Evaluating it was the largest single item of a TOAS plan's profile (31 %
of the CPU time on both paper paths: the numpy version gathers 38 table
columns per point and makes a dozen temporaries of shape (N, 9)), so a
compiled loop (numba) does the same arithmetic in the same order when numba
is installed, bit for bit equal to the numpy version (tested).
"""

import importlib.util

import numpy as np
from numpy.typing import ArrayLike

from toas_planner.kinematics.joint_path import JointPath
from toas_planner.scurve.tables import RateTable, ShiftedRateConstraint

#: numba is a pinned dependency; the numpy path stays as the reference and
#: is used where numba is missing. Imported on first use only: importing it
#: costs about a second, which a process that never plans need not pay.
HAVE_NUMBA = importlib.util.find_spec("numba") is not None


def warm_up() -> None:
    """Load (or compile) the compiled loops now, e.g. at a node's start-up.

    The first call in a process otherwise pays it: about a second with
    numba's on-disk cache, a few seconds without. No-op without numba.
    """
    if not HAVE_NUMBA:
        return
    from toas_planner.kinematics import compiled as joint_path_loops
    from toas_planner.kinematics import compiled_clik
    from toas_planner.path import compiled_nurbs
    from toas_planner.planner import compiled_bla, compiled_setup, compiled_verify
    from toas_planner.scurve import compiled

    compiled.warm_up()
    joint_path_loops.warm_up()
    compiled_clik.warm_up()
    compiled_verify.warm_up()
    compiled_setup.warm_up()
    compiled_nurbs.warm_up()
    compiled_bla.warm_up()


#: Default spacing of the tabulation grid (m).
GRID_SPACING_M = 2.5e-5


def _numpy_table(q1: np.ndarray, q2: np.ndarray, qd_lim: np.ndarray,
                 qdd_lim: np.ndarray) -> np.ndarray:
    """Return the rate table of q' and q'' on the grid (the compiled loop's reference).

    Parameters
    ----------
    q1, q2 : numpy.ndarray
        (count, n) q'(s) (rad/m) and q''(s) (rad/m^2) at the grid nodes.
    qd_lim, qdd_lim : numpy.ndarray
        (n,) joint velocity (rad/s) and acceleration (rad/s^2) limits.

    Returns
    -------
    numpy.ndarray
        (count - 1, 2 (2 n + 1)) rows ``[P, Q, c | dP, dQ, dc]`` (see
        :class:`~toas_planner.scurve.tables.RateTable`).
    """
    n = q1.shape[1]
    count = q1.shape[0]
    m = 2 * n + 1
    # Filled in place: two hstacks of this (count, 4n + 2) table were a
    # tenth of a diamond plan's profile.
    base = np.empty((count, m))
    np.divide(q1, qdd_lim, out=base[:, :n])
    np.divide(q2, qdd_lim, out=base[:, n:2 * n])
    np.max(np.abs(q1) / qd_lim, axis=1, out=base[:, 2 * n])
    table = np.empty((count - 1, 2 * m))
    table[:, :m] = base[:-1]
    np.subtract(base[1:], base[:-1], out=table[:, m:])
    return table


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
    compiled : bool, optional
        Evaluate with the compiled loop when numba is installed (False:
        always the numpy version; both give the same bits).

    Notes
    -----
    Immutable after construction (its tables are read-only); calling it is
    thread-safe.
    """

    def __init__(self, joint_path: JointPath, qd_lim: ArrayLike, qdd_lim: ArrayLike,
                 spacing: float = GRID_SPACING_M, compiled: bool = True) -> None:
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
        self._s_lo = s_lo
        self._h = (s_hi - s_lo) / (count - 1)
        #: True when calls run the compiled loop.
        self.compiled = bool(compiled) and HAVE_NUMBA
        #: Grid spacing of the tables (m): a sampled check of this
        #: constraint needs samples at most this far apart in arc length.
        self.spacing = self._h
        self._count = count
        self._n = n
        # One row per grid interval: [P (n), Q (n), vel | dP (n), dQ (n), dvel]
        # with P = q'/qdd_lim, Q = q''/qdd_lim, so one gather serves all.
        if self.compiled and isinstance(joint_path, JointPath):
            from toas_planner.kinematics import compiled as path_loops

            # q' and q'' on the grid and the table's divisions and subtractions
            # in one pass, without the two (count, n) arrays (tested bit for
            # bit against both forms below: long paths' grids have ~3e5 nodes).
            table = np.empty((count - 1, 2 * (2 * n + 1)))
            # (Copies: one compiled signature for read-only limit arrays too.)
            path_loops.rate_table_path_loop(
                joint_path.s_nodes, joint_path.coefficients(1), joint_path.coefficients(2),
                grid, np.array(qd_lim), np.array(qdd_lim), table)
        elif self.compiled:
            from toas_planner.scurve import compiled as loops

            # The same divisions and subtractions in one pass (tested bit for bit).
            table = np.empty((count - 1, 2 * (2 * n + 1)))
            loops.rate_table_loop(joint_path.q(grid, 1), joint_path.q(grid, 2),
                                  np.array(qd_lim), np.array(qdd_lim), table)
        else:
            table = _numpy_table(joint_path.q(grid, 1), joint_path.q(grid, 2), qd_lim, qdd_lim)
        self._table = table
        self._table.setflags(write=False)
        #: The tables as the segment searches' compiled check reads them.
        self.rate_table = RateTable(s_lo, self._h, count, table, n)

    def __call__(self, s: ArrayLike, sd: ArrayLike, sdd: ArrayLike) -> np.ndarray:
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
        if self.compiled:
            from toas_planner.scurve import compiled

            out = np.empty(s.shape[0])
            compiled.rate_ratio_loop(np.ascontiguousarray(s), np.ascontiguousarray(sd),
                                     np.ascontiguousarray(sdd), self._s_lo, self._h,
                                     self._count, self._table, self._n, out)
            return out.reshape(shape)
        return self._numpy_ratio(s, sd, sdd).reshape(shape)

    def _numpy_ratio(self, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray) -> np.ndarray:
        u = np.clip((s - self._s_lo) / self._h, 0.0, self._count - 1.0)
        i = np.minimum(u.astype(np.intp), self._count - 2)
        w = (u - i)[:, None]
        rows = self._table[i]
        m = 2 * self._n + 1
        pqv = rows[:, :m] + w * rows[:, m:]
        n = self._n
        acc = np.abs(pqv[:, :n] * sdd[:, None] + pqv[:, n:2 * n] * (sd * sd)[:, None])
        vel = np.abs(sd) * pqv[:, 2 * n]
        return np.maximum(vel, acc.max(axis=1))

    def shifted(self, s0: float) -> ShiftedRateConstraint:
        """Return ``f(x, v, a) = self(s0 + x, v, a)`` for a segment starting at ``s0`` (m).

        A :class:`~toas_planner.scurve.tables.ShiftedRateConstraint`, so the
        segment search's sampled check can evaluate the table in its own
        compiled loop (when this constraint is compiled).
        """
        return ShiftedRateConstraint(self, self.rate_table, float(s0), self.compiled)
