"""Vectorised construction and feasibility test of candidate duration vectors.

A candidate is a row of seven phase durations. :func:`fit_candidates` turns
a population of them into block accelerations that meet the equality
constraints of Eq. 4 for the segment's :class:`ProfileType`, and
:func:`feasible_candidates` tests the inequality constraints: |a| <= the
acceleration/deceleration limits (Eq. 5), v <= v_max (Eq. 6) and
v <= v_lim(x) (Eq. 39, sampled), an optional path constraint on (x, v, a)
(sampled; the planner's joint limits), J1, J5 >= 0 (Eq. 15-16), every jerk <= J_max,
durations >= 0, speeds >= 0 and the relaxed end-speed constraint (Eq. 12, 14).
"""

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from toas_planner import tolerances
from toas_planner.scurve.jerk_solve import (block_coefficients, solve_acceleration_only,
                                            solve_deceleration_only, solve_type1)
from toas_planner.scurve import tables
from toas_planner.scurve.limits import SegmentLimits
from toas_planner.scurve.profile import (evaluate_batch, evaluate_in_phases,
                                         jerks_from_accelerations)
from toas_planner.scurve.profile_type import ProfileType

_TOL = tolerances.PROFILE_LIMIT_RELATIVE
_END_TOL = tolerances.PROFILE_END_RELATIVE


def _empty_table() -> tables.RateTable:
    table = np.zeros((1, 2))
    table.setflags(write=False)
    return tables.RateTable(0.0, 1.0, 2, table, 0)


def _empty_nodes() -> Tuple[np.ndarray, np.ndarray]:
    nodes = np.zeros(1)
    nodes.setflags(write=False)
    return nodes, nodes


#: Tests set this to run the numpy reference of the compiled fit.
_NUMPY_ONLY = False

#: Placeholders of an absent limit in the compiled loop (same argument types).
_NO_TABLE = _empty_table()
_NO_NODES = _empty_nodes()
_NO_GROUPS = np.zeros(0, dtype=np.intp)


@dataclass(frozen=True)
class SegmentProblem:
    """One segment to schedule: length, boundary speeds, limits, block structure.

    Attributes
    ----------
    profile_type : ProfileType
        Block structure to plan.
    length : float
        L (m).
    v_start, v_end : float
        Boundary speeds (m/s); for Types 2.1/2.2 ``v_end`` is an upper bound.
    limits : SegmentLimits
        Kinematic limits.
    """

    profile_type: ProfileType
    length: float
    v_start: float
    v_end: float
    limits: SegmentLimits

    def zero_mask(self) -> np.ndarray:
        """Return the durations forced to zero by the type, bool array (7,)."""
        mask = np.zeros(7, dtype=bool)
        kind = self.profile_type
        v_max = self.limits.v_max
        if kind is ProfileType.TYPE_2_1 or (kind is ProfileType.TYPE_1 and self.v_end >= v_max):
            mask[4:] = True
        if kind is ProfileType.TYPE_2_2 or (kind is ProfileType.TYPE_1
                                            and self.v_start >= v_max):
            mask[:3] = True
        if kind is ProfileType.TYPE_2_3:
            mask[:] = True
            mask[3] = False
        return mask


@dataclass(frozen=True)
class Candidates:
    """A fitted population.

    Attributes
    ----------
    durations : ndarray, shape (N, 7)
        Durations after the type's zeroing and any T4 repair (s).
    a_acc, a_dec : ndarray, shape (N,)
        Block accelerations (m/s^2), NaN where no fit exists.
    v_end : ndarray, shape (N,)
        Resulting end speed (m/s).
    """

    durations: np.ndarray
    a_acc: np.ndarray
    a_dec: np.ndarray
    v_end: np.ndarray

    @property
    def jerks(self) -> np.ndarray:
        """ndarray, shape (N, 7): signed jerks (m/s^3)."""
        return jerks_from_accelerations(self.durations, self.a_acc, self.a_dec)


def fit_candidates(problem: SegmentProblem, durations: ArrayLike) -> "Candidates":
    """Solve the equality constraints of every candidate.

    Type 1 with both blocks non-empty uses the 2x2 system. When one block is
    empty (forced, or every duration of it clipped to zero) the two
    equations determine that block's acceleration (speed equation) and the
    cruise time T4 (distance equation), which then replaces the candidate's
    T4. Types 2.1 / 2.2 use the distance equation with a free end speed;
    Type 2.3 sets T4 = L / v_s.

    Parameters
    ----------
    problem : SegmentProblem
        The segment.
    durations : ndarray, shape (N, 7)
        Candidate durations (s).

    Returns
    -------
    Candidates
    """
    T = np.array(durations, dtype=float, ndmin=2)
    T[:, problem.zero_mask()] = 0.0
    L, vs, ve = problem.length, problem.v_start, problem.v_end
    n = T.shape[0]
    kind = problem.profile_type
    if kind is ProfileType.TYPE_2_3:
        T[:, 3] = L / vs
        zeros = np.zeros(n)
        return Candidates(T, zeros, zeros.copy(), np.full(n, vs))
    if kind is ProfileType.TYPE_2_1:
        a_acc, v_end = solve_acceleration_only(T, L, vs)
        return Candidates(T, a_acc, np.zeros(n), v_end)
    if kind is ProfileType.TYPE_2_2:
        a_dec, v_end = solve_deceleration_only(T, L, vs)
        return Candidates(T, np.zeros(n), a_dec, v_end)
    if tables.HAVE_NUMBA and not _NUMPY_ONLY:
        from toas_planner.scurve import compiled

        # One compiled loop; the sum and the power are numpy's (their
        # rounding is numpy's reduction and pow), the rest per candidate.
        total = T.sum(axis=1)
        largest = np.maximum(total, 1e-300)
        # A cube by products: the compiled loops form it the same way (numpy's
        # SIMD power and libm's pow differ in the last bit for ~4 % of inputs).
        threshold = 1e-14 * (largest * largest * largest)
        a_acc, a_dec, v_end = np.empty(n), np.empty(n), np.empty(n)
        compiled.fit_type1_loop(T, total, threshold, float(L), float(vs), float(ve), a_acc,
                                a_dec, v_end)
        return Candidates(T, a_acc, a_dec, v_end)
    c = block_coefficients(T)
    acc_empty = c["A_T"] <= 0.0
    dec_empty = c["C_T"] <= 0.0
    a_acc, a_dec = solve_type1(T, L, vs, ve, c)
    with np.errstate(divide="ignore", invalid="ignore"):
        # Deceleration block only: speed equation -> a_dec, distance -> T4.
        only_dec = acc_empty & ~dec_empty
        d_only = 2.0 * (vs - ve) / np.where(only_dec, c["C_T"], 1.0)
        t4_dec = (L - vs * c["T_dec"] + d_only * c["P_dec"]) / vs
        # Acceleration block only: speed equation -> a_acc, cruise at ve.
        only_acc = dec_empty & ~acc_empty
        a_only = 2.0 * (ve - vs) / np.where(only_acc, c["A_T"], 1.0)
        ta = T[:, 0] + T[:, 1] + T[:, 2]
        t4_acc = (L - vs * ta - a_only * c["P_acc"]) / ve
        neither = acc_empty & dec_empty
        t4_cruise = L / vs if vs > 0.0 else np.inf
    a_acc = np.where(only_dec | neither, 0.0, np.where(only_acc, a_only, a_acc))
    a_dec = np.where(only_acc | neither, 0.0, np.where(only_dec, d_only, a_dec))
    T[:, 3] = np.where(only_dec, t4_dec, np.where(only_acc, t4_acc,
                                                  np.where(neither, t4_cruise, T[:, 3])))
    if vs != ve:
        # A pure cruise cannot change speed.
        a_acc = np.where(neither, np.nan, a_acc)
    # T4 does not enter A_T / C_T, so the coefficients stay valid after the repair.
    v_end = vs + 0.5 * a_acc * c["A_T"] - 0.5 * a_dec * c["C_T"]
    return Candidates(T, a_acc, a_dec, v_end)


@dataclass(frozen=True)
class SamplePlan:
    """Where v(t) <= v_lim(x(t)) is checked: positions inside each phase.

    Sampling per phase (instead of uniformly in time) never skips a short
    jerk phase. The profile's end point is always included.

    Attributes
    ----------
    phase : ndarray of int, shape (K,)
        Phase index 0..6 of every sample.
    fraction : ndarray, shape (K,)
        Position inside the phase, in [0, 1].
    """

    phase: np.ndarray
    fraction: np.ndarray

    @classmethod
    def uniform(cls, per_phase: Sequence[int]) -> "SamplePlan":
        """Return ``per_phase[k]`` uniform samples in every phase k (plus the end).

        Parameters
        ----------
        per_phase : sequence of 7 int
            Samples per phase.

        Returns
        -------
        SamplePlan
        """
        phase = np.concatenate([np.full(int(c), k) for k, c in enumerate(per_phase)] + [[6]])
        frac = np.concatenate([np.arange(int(c)) / int(c) for c in per_phase] + [[1.0]])
        return cls(phase.astype(int), frac)

    def with_samples(self, phase: ArrayLike, fraction: ArrayLike) -> "SamplePlan":
        """Return a plan with extra samples.

        Parameters
        ----------
        phase : array_like of int, shape (M,)
            Phase indices.
        fraction : array_like, shape (M,)
            Positions inside the phases, clipped to [0, 1].

        Returns
        -------
        SamplePlan
        """
        return SamplePlan(np.concatenate([self.phase, np.asarray(phase, dtype=int)]),
                          np.concatenate([self.fraction, np.clip(fraction, 0.0, 1.0)]))


def velocity_limit_ok(problem: SegmentProblem, candidates: Candidates, plan: SamplePlan,
                      margin: float = 0.0, constraint_margin: float = 0.0,
                      groups: Optional[np.ndarray] = None) -> np.ndarray:
    """Check v_lim and the path constraint at the samples of a plan.

    Parameters
    ----------
    problem : SegmentProblem
        The segment (``limits.v_lim`` or ``limits.path_constraint`` set).
    candidates : Candidates
        Fitted population, shape N.
    plan : SamplePlan
        Sample positions.
    margin : float
        Relative safety margin below v_lim: v(t) <= v_lim(x(t)) - margin *
        d(v) (absorbs the variation of v - v_lim between samples during a
        search). It scales with d(v) = min(|v - v_s|, |v - v_e|), the
        distance to the nearer boundary speed, because the boundary speeds
        may sit exactly on v_lim at the segment ends.
    constraint_margin : float
        The path constraint must be <= 1 - constraint_margin at the samples.
    groups : ndarray of int, shape (N,), optional
        Non-decreasing group labels: only the last feasible candidate of
        each group is wanted (a grid search keeps its largest feasible
        member), so the others come back False and the compiled check does
        not look at the candidates before it.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    status = _compiled_status(problem, candidates, plan, margin, constraint_margin, groups)
    if status is None:
        ok = _numpy_velocity_limit_ok(problem, candidates, plan, margin, constraint_margin)
        return ok if groups is None else _last_of_groups(ok, groups)
    return settle_status(problem, candidates, status, plan, margin, constraint_margin, groups)


def settle_status(problem: SegmentProblem, candidates: Candidates, status: np.ndarray,
                  plan: SamplePlan, margin: float, constraint_margin: float,
                  groups: Optional[np.ndarray]) -> np.ndarray:
    """Feasibility from the compiled status; the numpy check settles the undecided ones."""
    ok = status == 1
    undecided = np.flatnonzero(status < 0)
    if undecided.size:
        sub = Candidates(candidates.durations[undecided], candidates.a_acc[undecided],
                         candidates.a_dec[undecided], candidates.v_end[undecided])
        ok[undecided] = _numpy_velocity_limit_ok(problem, sub, plan, margin, constraint_margin)
    return ok if groups is None else _last_of_groups(ok, groups)


def _last_of_groups(ok: np.ndarray, groups: ArrayLike) -> np.ndarray:
    """Keep only the last True of every run of equal labels in ``groups``."""
    groups = np.asarray(groups)
    last = np.ones(ok.shape[0], dtype=bool)
    idx = np.flatnonzero(ok)
    if idx.size:
        # Among the True ones, a later True of the same group replaces it.
        later_same = np.zeros(idx.size, dtype=bool)
        later_same[:-1] = groups[idx[1:]] == groups[idx[:-1]]
        last[idx[later_same]] = False
    return ok & last


def tabulated_limits(problem: SegmentProblem) -> Optional[Tuple[tuple, tuple]]:
    """Compiled-loop arguments of the problem's v_lim and path constraint, or None.

    None when numba is missing or a limit is not in a tabulated form
    (:mod:`toas_planner.scurve.tables`); the numpy check then runs.
    """
    lim = problem.limits
    v_lim, rate = lim.v_lim, lim.path_constraint
    if not tables.HAVE_NUMBA:
        return None
    if v_lim is not None and not (isinstance(v_lim, tables.InterpolatedSpeedLimit)
                                  and v_lim.strictly_increasing):
        return None
    if rate is not None and not (isinstance(rate, tables.ShiftedRateConstraint)
                                 and rate.compiled):
        return None
    nodes = _NO_NODES if v_lim is None else (v_lim.s, v_lim.v)
    tab = _NO_TABLE if rate is None else rate.table
    return ((v_lim is not None, 0.0 if v_lim is None else v_lim.offset, nodes[0], nodes[1],
             _TOL),
            (rate is not None, 0.0 if rate is None else rate.offset, float(tab.s_lo),
             float(tab.h), int(tab.count), tab.table, int(tab.n)))


def _compiled_status(problem: SegmentProblem, candidates: Candidates, plan: SamplePlan,
                     margin: float, constraint_margin: float,
                     groups: Optional[np.ndarray] = None,
                     bounds: Optional[Tuple[float, ...]] = None) -> Optional[np.ndarray]:
    """Status per candidate from the compiled loop (1, 0, -1 undecided), or None.

    None when :func:`tabulated_limits` is None. ``bounds``
    (:func:`bound_values`): also the cheap checks of
    :func:`feasible_candidates`, first.
    """
    args = tabulated_limits(problem)
    if args is None:
        return None
    from toas_planner.scurve import compiled

    speed, rate = args
    T = np.ascontiguousarray(candidates.durations, dtype=float)
    status = np.empty(T.shape[0], dtype=np.int8)
    compiled.feasible_loop(
        T, np.ascontiguousarray(candidates.a_acc, dtype=float),
        np.ascontiguousarray(candidates.a_dec, dtype=float),
        np.ascontiguousarray(candidates.v_end, dtype=float), bounds is not None,
        (0.0,) * 11 if bounds is None else bounds, float(problem.v_start),
        float(problem.v_end), np.ascontiguousarray(plan.phase, dtype=np.intp),
        np.ascontiguousarray(plan.fraction, dtype=float), *speed, float(margin), *rate,
        1.0 - constraint_margin,
        _NO_GROUPS if groups is None else np.ascontiguousarray(groups, dtype=np.intp), status)
    return status


def bound_values(problem: SegmentProblem) -> Tuple[float, ...]:
    """Return the scalar bounds of :func:`feasible_candidates`, formed as it forms them."""
    lim = problem.limits
    return (float(-_TOL * lim.a_acc_max), float(-_TOL * lim.a_dec_max),
            float(lim.a_acc_max * (1.0 + _TOL)), float(lim.a_dec_max * (1.0 + _TOL)),
            float(lim.j_max * (1.0 + _TOL)), float(lim.v_max * (1.0 + _TOL)),
            float(-_TOL * lim.v_max), 1.0 if problem.profile_type is ProfileType.TYPE_1 else 0.0,
            float(_END_TOL * lim.v_max), float(problem.v_end),
            float(problem.v_end * (1.0 + _END_TOL)))


def _numpy_velocity_limit_ok(problem: SegmentProblem, candidates: Candidates, plan: SamplePlan,
                             margin: float, constraint_margin: float) -> np.ndarray:
    """:func:`velocity_limit_ok` in numpy (the reference of the compiled loop)."""
    lim = problem.limits
    x, v, a = evaluate_in_phases(candidates.durations, candidates.jerks, problem.v_start,
                                 plan.phase, plan.fraction, acceleration=True)
    ok = np.ones(x.shape[0], dtype=bool)
    if lim.v_lim is not None:
        v_lim = np.asarray(lim.v_lim(x.reshape(-1)), dtype=float).reshape(x.shape)
        bound = v_lim * (1.0 + _TOL)
        if margin > 0.0:
            bound = bound - margin * np.minimum(np.abs(v - problem.v_start),
                                                np.abs(v - problem.v_end))
        ok &= np.all(v <= bound, axis=1)
    if lim.path_constraint is not None and np.any(ok):
        idx = np.flatnonzero(ok)
        ratio = np.asarray(lim.path_constraint(x[idx].reshape(-1), v[idx].reshape(-1),
                                               a[idx].reshape(-1)), dtype=float)
        ok[idx] = np.all(ratio.reshape(idx.size, -1) <= 1.0 - constraint_margin, axis=1)
    return ok


def velocity_violations(problem: SegmentProblem, profile_durations: np.ndarray,
                        jerks: np.ndarray, times: ArrayLike, first_only: bool = False,
                        start: int = 0) -> np.ndarray:
    """Return the sample times (s) of one candidate that break v_lim or the constraint.

    Parameters
    ----------
    problem : SegmentProblem
        The segment (``limits.v_lim`` or ``limits.path_constraint`` set).
    profile_durations, jerks : ndarray, shape (7,)
        The candidate.
    times : ndarray, shape (K,)
        Sample times (s).
    first_only : bool, optional
        Return at most one violating time (enough to reject the candidate;
        the compiled check stops there): the first from ``times[start]`` on,
        wrapping around, in the compiled check, the first in time otherwise.
        Whether one is returned does not depend on ``start``.
    start : int, optional
        With ``first_only``, the index the compiled check starts at (where
        a similar candidate broke the limit).

    Returns
    -------
    ndarray, shape (M,)
        The violating sample times: v(t) > v_lim(x(t)) or path constraint > 1.
    """
    t = np.asarray(times, dtype=float)
    args = tabulated_limits(problem)
    if args is not None:
        from toas_planner.scurve import compiled

        bad = np.zeros(t.shape[0], dtype=bool)
        speed, rate = args
        if compiled.dense_bad_loop(
                np.ascontiguousarray(profile_durations, dtype=float),
                np.ascontiguousarray(jerks, dtype=float), float(problem.v_start),
                np.ascontiguousarray(t), *speed, *rate, bool(first_only), bad, int(start)):
            return t[bad][:1] if first_only else t[bad]
    bad_t = _numpy_violations(problem, profile_durations, jerks, t)
    return bad_t[:1] if first_only else bad_t


def _numpy_violations(problem: SegmentProblem, profile_durations: np.ndarray,
                      jerks: np.ndarray, times: ArrayLike) -> np.ndarray:
    """:func:`velocity_violations` in numpy (the reference of the compiled loop)."""
    lim = problem.limits
    t = np.asarray(times, dtype=float)[None, :]
    x, v, a, _ = evaluate_batch(profile_durations[None, :], jerks[None, :], problem.v_start, t)
    bad = np.zeros(x.shape, dtype=bool)
    if lim.v_lim is not None:
        v_lim = np.asarray(lim.v_lim(x.reshape(-1)), dtype=float).reshape(x.shape)
        bad |= v > v_lim * (1.0 + _TOL)
    if lim.path_constraint is not None:
        ratio = np.asarray(lim.path_constraint(x.reshape(-1), v.reshape(-1), a.reshape(-1)),
                           dtype=float).reshape(x.shape)
        bad |= ratio > 1.0 + _TOL
    return t[bad]


def feasible_candidates(problem: SegmentProblem, candidates: Candidates,
                        plan: Optional[SamplePlan] = None, margin: float = 0.0,
                        constraint_margin: float = 0.0,
                        groups: Optional[np.ndarray] = None) -> np.ndarray:
    """Test every inequality constraint of the candidates.

    Parameters
    ----------
    problem : SegmentProblem
        The segment.
    candidates : Candidates
        Fitted population, shape N.
    plan : SamplePlan, optional
        Samples of the v_lim check; required iff the limits carry a ``v_lim``.
    margin : float
        Relative margin below v_lim (see :func:`velocity_limit_ok`).
    constraint_margin : float
        Margin below 1 of the path constraint (see :func:`velocity_limit_ok`).
    groups : ndarray of int, shape (N,), optional
        Only the last feasible candidate of each group is wanted (see
        :func:`velocity_limit_ok`); the others come back False.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    lim = problem.limits
    if lim.constrained and plan is not None:
        # The whole test in one compiled loop where the limits allow it.
        status = _compiled_status(problem, candidates, plan, margin, constraint_margin, groups,
                                  bound_values(problem))
        if status is not None:  # undecided ones passed the bounds, not the samples
            return settle_status(problem, candidates, status, plan, margin, constraint_margin,
                                 groups)
    T = candidates.durations
    A = candidates.a_acc
    D = candidates.a_dec
    with np.errstate(invalid="ignore"):
        ok = np.all(np.isfinite(T), axis=1) & np.all(T >= 0.0, axis=1)
        ok &= np.isfinite(A) & np.isfinite(D) & np.isfinite(candidates.v_end)
        # J1, J5 >= 0 (Eq. 15-16): non-negative block accelerations.
        ok &= (A >= -_TOL * lim.a_acc_max) & (D >= -_TOL * lim.a_dec_max)
        ok &= (A <= lim.a_acc_max * (1.0 + _TOL)) & (D <= lim.a_dec_max * (1.0 + _TOL))
        # Every jerk <= J_max, written as a <= J_max * T (no division by T = 0).
        jt = lim.j_max * (1.0 + _TOL)
        ok &= (A <= jt * T[:, 0]) & (A <= jt * T[:, 2])
        ok &= (D <= jt * T[:, 4]) & (D <= jt * T[:, 6])
        c = block_coefficients(np.where(np.isfinite(T), T, 0.0))
        v_peak = problem.v_start + 0.5 * A * c["A_T"]
        ok &= v_peak <= lim.v_max * (1.0 + _TOL)
        ok &= candidates.v_end >= -_TOL * lim.v_max
        if problem.profile_type is ProfileType.TYPE_1:
            # Relative to the segment's speed scale v_max (v_e may be 0).
            ok &= np.abs(candidates.v_end - problem.v_end) <= _END_TOL * lim.v_max
        else:
            ok &= candidates.v_end <= problem.v_end * (1.0 + _END_TOL)
    if lim.constrained and np.any(ok):
        if plan is None:
            raise ValueError("plan is required when limits.v_lim or path_constraint is set")
        idx = np.flatnonzero(ok)
        sub = Candidates(T[idx], A[idx], D[idx], candidates.v_end[idx])
        ok[idx] = velocity_limit_ok(problem, sub, plan, margin, constraint_margin,
                                    None if groups is None else np.asarray(groups)[idx])
    elif groups is not None:
        ok = _last_of_groups(ok, groups)
    return ok
