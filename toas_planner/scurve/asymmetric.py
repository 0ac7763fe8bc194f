"""WOA-based asymmetric S-curve of one segment (paper Section 2.4, Algorithm 1).

The search is over the seven durations; the block accelerations follow from
the equality constraints (:mod:`toas_planner.scurve.candidates`). Structure
that makes it exact and fast:

1. Seeds. The fastest-block family of the segment's type
   (:mod:`toas_planner.scurve.time_optimal`) is time-optimal for constant
   limits. With a velocity-limit function the largest feasible member is
   found by a vectorised grid bisection on its speed parameter, for several
   jerk scales of the two blocks (gentler blocks can hug a rising v_lim).
   When no symmetric member is feasible, skewed blocks are tried: a gentle
   jerk next to the boundary speed (J1, J7) and hard J3 / J5, the shape a
   v_lim rising from a near-stop needs.
   Every feasible seed joins the initial population, so the result is never
   worse than the best seed.
2. WOA (Eq. 17-25) over the seven durations, box [0, sum(theta T_seed)/theta_j],
   where the seed grids found no seed (``iterations``); with a seed only
   for ``seeded_iterations`` (default 0: no WOA, measured on the path
   suite in ``config/woa.yaml``).
3. A deterministic polish (of the WOA's best, or of the best seed):
   repeated batched shrink trials of each duration.
4. The returned profile is re-checked against v_lim every ``verify_dt``, at
   most ``verify_dx`` apart along the path, and
   at ``verify_per_phase`` points of every phase. The first candidate (polished,
   WOA best, seeds) that passes is returned; if one that passed the coarse
   check fails here, its violating phase positions join the sample plan and
   steps 1-3 are repeated (at most ``refinements`` times), so the coarse
   plan adapts to where this v_lim is tight.
"""

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from toas_planner.scurve.candidates import (Candidates, SamplePlan, SegmentProblem,
                                            bound_values, feasible_candidates, fit_candidates,
                                            settle_status, tabulated_limits,
                                            velocity_violations)
from toas_planner.scurve import candidates as candidates_module, tables, time_optimal
from toas_planner.scurve.limits import SegmentLimits, check_segment_request
from toas_planner.scurve.options import AsymmetricOptions, load_options
from toas_planner.scurve.profile import (SCurveProfile, _checked_profile, _one_profile_jerks,
                                         evaluate_batch)
from toas_planner.scurve.profile_type import ProfileType, classify_valid
from toas_planner.scurve.result import SCurveResult, SCurveStatus
from toas_planner.scurve.time_optimal import (family_durations, skewed_family_durations,
                                              skewed_speed_range, speed_range)
from toas_planner.scurve.transitions import block_distance
from toas_planner.scurve.woa import WoaResult, WoaStatus, maximize_woa, sweep_draws


#: Upper bound of the uniform verification samples of one candidate.
_MAX_VERIFY_SAMPLES = 200_000

#: :mod:`toas_planner.scurve.compiled` once loaded (:func:`_compiled_module`).
_COMPILED_MODULE: Any = None

#: Bisect the seed grids of constrained Type 2.1 segments (whose fit is not
#: compiled: ``_Evaluator._fixed`` is None) in ``compiled.seed_grid_type21_loop``,
#: and form every Type 2.1 family's speed range in ``compiled.end_speed_loop``
#: (:func:`_type21_end_speeds`); tests set it False for the Python bisection
#: and scipy's ranges (the references).
_COMPILED_TYPE21_GRID = True


def _compiled_module() -> Any:
    """Return :mod:`toas_planner.scurve.compiled`, imported on first use.

    Not at the top: this module stays usable without loading numba. Kept
    here after the first call (an import statement in each of a search's
    ~10 calls into the module was a measurable part of its Python).
    """
    global _COMPILED_MODULE
    if _COMPILED_MODULE is None:
        from toas_planner.scurve import compiled
        _COMPILED_MODULE = compiled
    return _COMPILED_MODULE


#: ``durations(p, rows)``: (M, 7) durations (s) of seed-family members at speed
#: parameters ``p`` (M,) (m/s) of the families ``rows`` (M,).
FamilyDurations = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: What :func:`_family` returns: kept pair indices, their speed ranges lo, hi
#: (m/s), the duration function and the kept pairs' block limits as
#: ``compiled.seed_grid_type1_loop`` takes them: (K, 4) j_acc, j_dec, a_acc,
#: a_dec of the symmetric families, (K, 6) J1, J3, a_acc, J5, J7, a_dec of the
#: skewed ones.
Family = tuple[list[int], np.ndarray, np.ndarray, FamilyDurations, np.ndarray]


class _Evaluator:
    """Fitness of Eq. 25 and feasibility of a population; counts evaluations."""

    def __init__(self, problem: SegmentProblem, weights: npt.ArrayLike,
                 samples_per_phase: Sequence[int], margin: float,
                 constraint_margin: float) -> None:
        self.problem = problem
        self.weights = np.asarray(weights, dtype=float)
        # Grown by the verification step where a denser check found a violation.
        self.plan = _uniform_plan(tuple(map(int, samples_per_phase)))
        self.margin = margin
        self.constraint_margin = constraint_margin
        self.count = 0
        #: Seed families by (scale pairs, skewed) or (grid scales, skewed,
        #: "grid"), see :func:`_seeds_for_scales`.
        self.families: dict[tuple[Any, ...], Family] = {}
        #: The families and journal of :func:`_compiled_seed_population`
        #: (``compiled.seed_population_type1_loop``; None: not yet asked).
        self.seed_state: tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]] | None = None
        #: The grids and refinement rounds ``seed_state`` was sized and filled for.
        self.seed_state_key: tuple[Any, ...] | None = None
        #: The last seed search closed a pair by its bound (``_seed_population``'s
        #: ``prune``): only its first seed is that of the unbounded search.
        self.pruned = False
        #: Where (fraction of its duration) the last rejected candidate broke
        #: the dense check: the next one's check starts there (the ranked
        #: candidates of a search tend to break at the same place; on the
        #: suite's random_18 the first violation was at ~96 % of the scan).
        self.dense_hint = 0.0
        #: Arguments of :meth:`_fit_compiled` that do not change within a search
        #: (None: the general path of :meth:`fit`); the sample plan's arrays are
        #: formed again when the plan grows.
        self._fixed = _compiled_fit_arguments(problem)
        self._plan_arrays: tuple[np.ndarray, np.ndarray] | None = None
        #: :meth:`_population_arguments` of the current sample plan (None: form them).
        self._population_args: tuple[Any, ...] | None = None
        #: :meth:`uniform_weights` (None: not yet asked).
        self._uniform_weights: bool | None = None
        #: :func:`_type21_grid_arguments` of a Type 2.1 segment (None: another
        #: type, or its seed grids are not compiled).
        self._fixed21 = None if problem.profile_type is not ProfileType.TYPE_2_1 else \
            _type21_grid_arguments(problem)

    def uniform_weights(self) -> bool:
        """Return whether every weight equals the first and is > 0 (the seed bound's condition).

        ``bool(numpy.all(w == w[0])) and w[0] > 0`` on the weights' floats
        (the same comparisons), once per evaluator.
        """
        if self._uniform_weights is None:
            w = self.weights.tolist()
            # ``list.count`` compares by identity first, then ``==``: a NaN
            # first weight counts itself, but fails ``> 0`` (the same answer).
            self._uniform_weights = bool(w.count(w[0]) == len(w) and w[0] > 0.0)
        return self._uniform_weights

    def add_samples(self, durations: np.ndarray, bad_times: npt.ArrayLike) -> None:
        """Add the phase positions of violating times to the sample plan.

        Parameters
        ----------
        durations : ndarray, shape (7,)
            The candidate's phase durations (s).
        bad_times : array_like, shape (K,)
            Its violating times (s).
        """
        tau = np.concatenate([[0.0], np.cumsum(durations)])
        k = np.clip(np.searchsorted(tau, bad_times, side="right") - 1, 0, 6)
        keep = durations[k] > 0.0
        k = k[keep]
        f = (np.asarray(bad_times)[keep] - tau[k]) / durations[k]
        self.plan = self.plan.with_samples(np.repeat(k, 3),
                                           (f[:, None] + [-0.01, 0.0, 0.01]).reshape(-1))
        self._plan_arrays = None
        self._population_args = None

    def fit(self, X: np.ndarray,
            groups: np.ndarray | None = None) -> tuple[Candidates, np.ndarray]:
        """Fit ``X`` and test it; with ``groups`` only each group's last feasible row is True.

        Parameters
        ----------
        X : ndarray, shape (N, 7)
            Phase durations (s) of N candidates.
        groups : ndarray of int, shape (N,), optional
            Group of each row (see :func:`feasible_candidates`).

        Returns
        -------
        cands : Candidates
            The fitted candidates (block accelerations from the equality constraints).
        ok : ndarray of bool, shape (N,)
            Feasibility of each.
        """
        # Far-out WOA moves may overflow; such candidates come out non-finite
        # and are rejected by the feasibility test.
        with np.errstate(all="ignore"):
            if self._fixed is not None:
                cands, ok = self._fit_compiled(X, groups)
            else:
                cands = fit_candidates(self.problem, X)
                ok = feasible_candidates(self.problem, cands, self.plan, self.margin,
                                         self.constraint_margin, groups)
        self.count += cands.durations.shape[0]
        return cands, ok

    def _fit_compiled(self, X: np.ndarray,
                      groups: np.ndarray | None) -> tuple[Candidates, np.ndarray]:
        """:meth:`fit` of Type 1 under tabulated limits: the same two compiled loops.

        ``fit_candidates`` and ``feasible_candidates`` call
        ``compiled.fit_type1_loop`` and ``compiled.feasible_loop`` with these
        arguments, formed as they form them; here those of the search are
        formed once (a search makes ~30 calls, most of them on 12 rows, where
        forming them again was most of a call's cost).
        """
        compiled = _COMPILED_MODULE or _compiled_module()

        T = np.array(X, dtype=float, ndmin=2)
        n = T.shape[0]
        a_acc, a_dec, v_fit = np.empty(n), np.empty(n), np.empty(n)
        status = np.empty(n, dtype=np.int8)
        # The type's zero columns, the sums in order (numpy's T.sum(axis=1) of
        # 7 columns), fit_type1_loop and feasible_loop in one call
        # (compiled._fit_population, as the seed grids use it): forming the
        # sums and thresholds in numpy was about half of a call's cost.
        undecided = compiled._fit_population(
            T, *self._population_arguments(),
            _NO_GROUPS if groups is None else np.ascontiguousarray(groups, dtype=np.intp),
            a_acc, a_dec, v_fit, status)
        cands = Candidates(T, a_acc, a_dec, v_fit)
        if undecided:
            # Undecided rows: the numpy check settles them, as feasible_candidates does.
            return cands, settle_status(self.problem, cands, status, self.plan, self.margin,
                                        self.constraint_margin, groups)
        # With groups the compiled loop already keeps only each group's last
        # feasible row (it checks a group from its end and stops there).
        return cands, status == 1

    def woa(self, initial: np.ndarray, lower: np.ndarray, upper: np.ndarray,
            options: AsymmetricOptions, rng: np.random.Generator,
            iterations: int | None = None) -> WoaResult:
        """:func:`~toas_planner.scurve.woa.maximize_woa` of this fitness.

        ``iterations`` sweeps (default ``options.iterations``).

        Where the fit is compiled (:meth:`_fit_compiled`), the sweeps run
        in one compiled loop (``compiled.woa_type1_loop``: the same
        random numbers, moves and fits, so the same result); if a
        candidate there needs the numpy check, the search runs
        :func:`maximize_woa` instead, from the same random state.
        """
        iterations = options.iterations if iterations is None else int(iterations)
        if self._fixed is None:
            return maximize_woa(self, initial, lower, upper, iterations, rng,
                                options.spiral_b, options.spiral_l_range)
        compiled = _COMPILED_MODULE or _compiled_module()

        state, count = rng.bit_generator.state, self.count
        lower = np.asarray(lower, dtype=float)
        upper = np.asarray(upper, dtype=float)
        X = np.clip(np.array(initial, dtype=float, ndmin=2), lower, upper)
        n = X.shape[0]
        fitness, feasible = self(X)
        fitness = np.where(feasible, fitness, -np.inf)
        best = int(np.argmax(fitness))
        best_x = X[best].copy()
        draws = sweep_draws(rng, n, iterations, options.spiral_l_range)
        # exp and cos by numpy, as maximize_woa forms them (elementwise).
        spiral_exp = np.exp(options.spiral_b * draws.ell)
        spiral_cos = np.cos(2.0 * np.pi * draws.ell)
        code, best_fit, accepted = compiled.woa_type1_loop(
            X, fitness, best_x, float(fitness[best]), lower, upper, draws.r1, draws.r2,
            draws.p, spiral_exp, spiral_cos, np.ascontiguousarray(draws.partner, dtype=np.intp),
            self.weights, *self._population_arguments())
        if code:
            rng.bit_generator.state = state
            self.count = count
            return maximize_woa(self, initial, lower, upper, iterations, rng,
                                options.spiral_b, options.spiral_l_range)
        self.count += n * iterations
        evaluations = n * (iterations + 1)
        if not np.isfinite(best_fit):
            return WoaResult(WoaStatus.NO_FEASIBLE_AGENT, None, -np.inf, evaluations,
                             int(accepted))
        best_x.setflags(write=False)
        return WoaResult(WoaStatus.SUCCESS, best_x, float(best_fit), evaluations, int(accepted))

    def _population_arguments(self) -> tuple[Any, ...]:
        """Return the arguments the compiled population loops share, in their order.

        ``zero, length, v_start, v_end, bounds, phase, fraction``, the speed
        limit's arrays, the margin, the rate table's arrays and the
        constraint's bound: what ``compiled._fit_population`` takes after the
        population (the WOA, seed grid and polish loops pass them on).
        Only where the fit is compiled (``_fixed`` is not None).
        """
        assert self._fixed is not None
        if self._population_args is None or self._plan_arrays is None:
            # Formed once per sample plan (the seed grids of a search ask ~5 times).
            zero, length, v_start, v_end, bounds, speed, rate = self._fixed
            phase, fraction = self._sample_plan_arrays()
            self._population_args = (zero, length, v_start, v_end, bounds, phase, fraction,
                                     *speed, float(self.margin), *rate,
                                     1.0 - self.constraint_margin)
        return self._population_args

    def _sample_plan_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the sample plan's (phase, fraction) arrays as the compiled loops take them."""
        if self._plan_arrays is None:
            self._plan_arrays = (np.ascontiguousarray(self.plan.phase, dtype=np.intp),
                                 np.ascontiguousarray(self.plan.fraction, dtype=float))
        return self._plan_arrays

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the fitness (1 / weighted duration, -inf if infeasible) and feasibility."""
        cands, ok = self.fit(X)
        with np.errstate(divide="ignore", invalid="ignore"):
            # A sum along each row, in order (as the compiled WOA forms it; a
            # matrix product's BLAS kernel may add in another order).
            cost = (cands.durations * self.weights).sum(axis=1)
            fitness = np.where(ok & (cost > 0), 1.0 / cost, -np.inf)
        return fitness, ok


#: An empty group array (no groups) of the compiled population check.
_NO_GROUPS = np.zeros(0, dtype=np.intp)


@functools.lru_cache(maxsize=8)
def _uniform_plan_arrays(per_phase: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Return the (phase, fraction) arrays of ``SamplePlan.uniform(per_phase)``, read-only."""
    plan = SamplePlan.uniform(per_phase)
    plan.phase.setflags(write=False)
    plan.fraction.setflags(write=False)
    return plan.phase, plan.fraction


def _uniform_plan(per_phase: tuple[int, ...]) -> SamplePlan:
    """Return ``SamplePlan.uniform(per_phase)``, its arrays copied from one formed once.

    Every search starts from this plan (~0.1 ms to form); the copies are
    writable, as the plan's own arrays, and the compiled loops are compiled
    for writable arrays.
    """
    phase, fraction = _uniform_plan_arrays(per_phase)
    return SamplePlan(phase.copy(), fraction.copy())


def _compiled_fit_arguments(problem: SegmentProblem) -> tuple | None:
    """Return the per-search arguments of ``_Evaluator._fit_compiled``, or None.

    None unless the segment is Type 1 (the only type ``fit_candidates``
    fits in a compiled loop) under a speed limit or a path constraint in
    tabulated form (:func:`~toas_planner.scurve.candidates.tabulated_limits`)
    with numba installed.
    """
    if (problem.profile_type is not ProfileType.TYPE_1 or not problem.limits.constrained
            or not tables.HAVE_NUMBA or candidates_module._NUMPY_ONLY):
        return None
    return _tabulated_arguments(problem)


def _tabulated_arguments(problem: SegmentProblem) -> tuple | None:
    """Return ``(zero, length, v_start, v_end, bounds, speed, rate)`` of a constrained segment.

    What the compiled fit and check loops take of ``problem``; None where
    its limits have no tabulated form
    (:func:`~toas_planner.scurve.candidates.tabulated_limits`).
    """
    args = tabulated_limits(problem)
    if args is None:
        return None
    speed, rate = args
    # The columns the type forces to zero (an index array: the same assignment
    # as fit_candidates' boolean mask, empty for most segments).
    return (_zero_columns(problem), float(problem.length), float(problem.v_start),
            float(problem.v_end), bound_values(problem), speed, rate)


#: ``(problem.zero_mask(), numpy.flatnonzero(problem.zero_mask()))`` by
#: ``(type, v_start >= v_max, v_end >= v_max)``, which is all the mask depends
#: on; shared by every search, so never written (the mask read-only; the index
#: array writable, as the compiled loops are compiled for writable arrays).
_ZERO_MASKS: dict[tuple[ProfileType, bool, bool], tuple[np.ndarray, np.ndarray]] = {}


def _zero_masks(problem: SegmentProblem) -> tuple[np.ndarray, np.ndarray]:
    """Return ``problem.zero_mask()`` (read-only) and its ``numpy.flatnonzero`` (shared).

    Formed once per case (every search formed both, a few us).
    """
    v_max = problem.limits.v_max
    key = (problem.profile_type, problem.v_start >= v_max, problem.v_end >= v_max)
    masks = _ZERO_MASKS.get(key)
    if masks is None:
        mask = problem.zero_mask()
        mask.setflags(write=False)
        masks = _ZERO_MASKS[key] = (mask, np.flatnonzero(mask))
    return masks


def _zero_columns(problem: SegmentProblem) -> np.ndarray:
    """Return ``numpy.flatnonzero(problem.zero_mask())`` (intp, shared: never written)."""
    return _zero_masks(problem)[1]


def _seed_population(problem: SegmentProblem, options: AsymmetricOptions,
                     evaluator: _Evaluator, prune: bool = False) -> np.ndarray:
    """Feasible seed durations (M, 7), best first (may be empty).

    Under a v_lim or a path constraint the coarse scale grid is tried first;
    only when none of its scale pairs yields a feasible seed is the finer
    grid searched. A single grid misses narrow feasible windows of the block
    acceleration (a falling v_lim near a stop may admit only a_dec in a
    band between two coarse scales), and which coarse member happens to
    pass can then hinge on rounding. The best pair is then refined: each
    block's scale alone is varied geometrically around it (``seed_refine_rounds``
    rounds, the step shrinking fourfold each round), because the fastest
    profile under a joint constraint usually uses a block acceleration
    between two grid values. If neither grid yields a seed, the skewed
    family (``seed_skewed_scales`` for J1 and J7, see :func:`_family`) is
    searched and refined the same way.

    ``prune``: where the search is compiled, its seed grids are bounded
    by the best seed so far (branch and bound, see
    ``compiled.seed_population_type1_loop``): ``seeds[0]`` is the same bit
    for bit, the others may be slower; ``evaluator.pruned`` then tells
    whether any pair was closed by the bound (False: the same seeds).
    """
    evaluator.pruned = False
    if not problem.limits.constrained:
        return _seeds_for_scales(problem, options, evaluator, [(1.0, 1.0)])[0]
    seeds = _compiled_seed_population(problem, options, evaluator, prune)
    if seeds is not None:
        return seeds
    return _seed_population_python(problem, options, evaluator)


def _seed_population_python(problem: SegmentProblem, options: AsymmetricOptions,
                            evaluator: _Evaluator) -> np.ndarray:
    """:func:`_seed_population` of a constrained segment in Python (the reference).

    Where :func:`_compiled_seed_population` cannot decide, and the tests'
    reference of it.
    """
    coarse = tuple(options.seed_jerk_scales)
    seeds, pairs = _seeds_for_scales(problem, options, evaluator, _grid_pairs(coarse),
                                     grid=coarse)
    step = max(coarse) / min(coarse) if len(coarse) > 1 else 2.0
    step = step ** (1.0 / max(len(coarse) - 1, 1))
    fine = tuple(options.seed_jerk_scales_fine)
    skewed = False
    if seeds.shape[0] == 0:
        seeds, pairs = _seeds_for_scales(problem, options, evaluator, _grid_pairs(fine),
                                         grid=fine)
        step = max(fine) / min(fine) if len(fine) > 1 else 2.0
        step = step ** (1.0 / max(len(fine) - 1, 1))
    if seeds.shape[0] == 0 and problem.profile_type is not ProfileType.TYPE_2_3:
        skewed = True
        skew = tuple(options.seed_skewed_scales)
        seeds, pairs = _seeds_for_scales(problem, options, evaluator, _grid_pairs(skew),
                                         skewed=True, grid=skew)
        step = max(skew) / min(skew) if len(skew) > 1 else 2.0
        step = step ** (1.0 / max(len(skew) - 1, 1))
    found, tried = [seeds], set(pairs)
    for _ in range(options.seed_refine_rounds):
        if not pairs:
            break
        sa0, sd0 = pairs[0]
        factors = step ** (np.arange(-3, 4) / 4.0)
        trial = [(min(1.0, sa0 * f), sd0) for f in factors] + \
            [(sa0, min(1.0, sd0 * f)) for f in factors]
        trial = [pair for pair in dict.fromkeys(trial) if pair not in tried]
        tried.update(trial)
        more, more_pairs = _seeds_for_scales(problem, options, evaluator, trial, skewed)
        found.append(more)
        if more.shape[0] and (not seeds.shape[0] or more[0] @ evaluator.weights
                              < seeds[0] @ evaluator.weights):
            seeds, pairs = more, more_pairs
        step = step ** 0.25
    seeds = np.concatenate(found, axis=0)
    if seeds.shape[0]:
        seeds = seeds[np.argsort(seeds @ evaluator.weights, kind="stable")]
    return seeds


def _compiled_seed_population(problem: SegmentProblem, options: AsymmetricOptions,
                              evaluator: _Evaluator, prune: bool = False
                              ) -> np.ndarray | None:
    """:func:`_seed_population` of a constrained Type 1 segment in one compiled call, or None.

    ``compiled.seed_population_type1_loop``: the same grids, families, seed
    grids, refinement rounds and orders as :func:`_seed_population_python`,
    so the same seeds in the same order and the same evaluation count;
    here the final order is numpy's, as there. None where the fit is not
    compiled (see :meth:`_Evaluator._fit_compiled`), and where the loop
    cannot decide (a candidate needs the numpy check, a peak speed needs
    scipy, or two seeds' weighted sums are too close to order without
    numpy's own sums): the caller then searches in Python, from scratch
    (the loop changed nothing but the search's cached families, which
    depend on the segment alone).
    """
    if evaluator._fixed is None or time_optimal._NUMPY_ONLY:
        return None
    compiled = _COMPILED_MODULE or _compiled_module()

    key, head, sizes = _seed_search_constants(options)
    # The loop does not check its arrays' bounds and finds its cached families
    # by grid index: other grids or rounds (other options) need new ones.
    state = evaluator.seed_state
    if state is None or evaluator.seed_state_key != key:
        evaluator.seed_state_key = key
        state = evaluator.seed_state = _seed_state(sizes)
    else:
        state[1][0].fill(0)  # nothing kept from an earlier sample plan
    families, journal = state
    weights = evaluator.weights
    if not weights.flags.c_contiguous:
        weights = np.ascontiguousarray(weights)
    # The bound needs weighted sums that fall with a family's speed
    # parameter: durations do, other weightings need not.
    prune = bool(prune) and evaluator.uniform_weights()
    grids, factors, rounds, fractions, seed_rounds = head
    lim = problem.limits
    # What the calls of this search share, formed once (the loop's limits
    # as floats, as ``float`` forms them).
    args = (grids, factors, rounds, float(max(problem.v_start, problem.v_end)),
            float(lim.v_max), float(lim.j_max), float(lim.a_acc_max), float(lim.a_dec_max),
            fractions, seed_rounds, weights, prune)
    population = evaluator._population_arguments()
    answers = _NO_ANSWERS
    # A call asks at most once per grid and round and twice per round (its
    # order, the comparison): beyond that something is amiss, and the Python
    # search decides.
    for _ in range(4 + 3 * rounds):
        code, evaluations, out, i, j = compiled.seed_population_type1_loop(
            *args, answers, families, journal, *population)
        # The loop's questions on seeds too close to order, answered by
        # numpy's sums as the Python search forms them (each on arrays of
        # its own, as there).
        if code == 4:
            answer = np.argsort(np.array(out[i:i + j]) @ evaluator.weights, kind="stable")
        elif code == 5:
            answer = np.array([np.array(out[i]) @ evaluator.weights
                               < np.array(out[j]) @ evaluator.weights])
        else:
            break
        answers = np.concatenate([answers, answer.astype(np.intp)])
        journal[0][0] = 0  # the calls kept are taken from the journal
    if code:
        return None
    evaluator.count += int(evaluations)
    evaluator.pruned = bool(journal[0][3])
    seeds = out[:i]
    if i:
        # numpy's stable order of numpy's sums, as the Python search sorts
        # (``take`` gathers the same rows as indexing, in half its time).
        seeds = seeds.take((seeds @ evaluator.weights).argsort(kind="stable"), axis=0)
    return seeds


def _seed_state(sizes: tuple[int, int, int]
                ) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Return a fresh ``_Evaluator.seed_state``: the families and journal of the loop.

    Sized by ``sizes`` (:func:`_seed_search_constants`): the largest
    grid's pair count, the loop's calls of
    ``_pair_seeds`` per search (3 grids + refinement rounds) and the
    journal's seed rows (every grid's pairs + 14 per round).
    """
    largest, calls, rows = sizes
    return ((np.empty((3, largest)), np.empty((3, largest), dtype=np.int8),
             np.zeros(3, dtype=bool)),
            (np.zeros(4, dtype=np.intp), np.empty(calls, dtype=np.intp),
             np.empty(calls, dtype=np.intp), np.empty(calls, dtype=np.intp),
             np.empty((rows, 7)), np.empty(rows, dtype=np.intp)))


#: No answers yet (:func:`_compiled_seed_population`).
_NO_ANSWERS = np.zeros(0, dtype=np.intp)

#: :func:`_seed_search_constants` per options: ``id(options) -> (options, constants)``.
_SEED_CONSTANTS: dict[int, tuple[AsymmetricOptions, tuple[Any, ...]]] = {}


def _seed_search_constants(options: AsymmetricOptions) -> tuple[Any, ...]:
    """Return what :func:`_compiled_seed_population` forms from ``options`` alone.

    ``(key, head, sizes)``: the seed state's key ``(coarse, fine, skew,
    rounds)``; ``head = (grids, factors, rounds, fractions, seed_rounds)``:
    :func:`_seed_grids`, :func:`_refine_factors`, the refinement rounds,
    :func:`_grid_fractions` and ``seed_rounds`` as the loop takes them;
    ``sizes`` those of :func:`_seed_state`. Formed once per options
    object (a plan searches ~10^2 times with one; hashing the three grids
    for the cached arrays was a few us a search); the entry holds
    ``options``, so its id stays its own.
    """
    hit = _SEED_CONSTANTS.get(id(options))
    if hit is not None and hit[0] is options:
        return hit[1]
    coarse = tuple(options.seed_jerk_scales)
    fine = tuple(options.seed_jerk_scales_fine)
    skew = tuple(options.seed_skewed_scales)
    rounds = int(options.seed_refine_rounds)
    head = (_seed_grids(coarse, fine, skew), _refine_factors(coarse, fine, skew, rounds),
            rounds, _grid_fractions(int(options.seed_grid)), int(options.seed_rounds))
    sizes = (max(len(coarse), len(fine), len(skew)) ** 2, 3 + rounds,
             len(coarse) ** 2 + len(fine) ** 2 + len(skew) ** 2 + 14 * rounds)
    constants = ((coarse, fine, skew, rounds), head, sizes)
    if len(_SEED_CONSTANTS) >= 16:
        _SEED_CONSTANTS.clear()
    _SEED_CONSTANTS[id(options)] = (options, constants)
    return constants


@functools.lru_cache(maxsize=16)
def _seed_grids(coarse: tuple[float, ...], fine: tuple[float, ...],
                skew: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the three seed grids' scales as arrays, (G,) each, read-only (shared)."""
    grids = tuple(np.array(grid, dtype=float) for grid in (coarse, fine, skew))
    for grid in grids:
        grid.setflags(write=False)
    return grids[0], grids[1], grids[2]


@functools.lru_cache(maxsize=16)
def _refine_factors(coarse: tuple[float, ...], fine: tuple[float, ...], skew: tuple[float, ...],
                    rounds: int) -> np.ndarray:
    """Return the refinement rounds' scale factors after each grid, shape (3, rounds, 7).

    ``[g, r]`` the factors of round ``r`` after grid ``g`` (coarse, fine,
    skewed) searched last, formed as :func:`_seed_population_python` forms
    them (the step between neighbouring scales, its fourth root each
    round); read-only (shared).
    """
    out = np.empty((3, rounds, 7))
    for g, grid in enumerate((coarse, fine, skew)):
        step = max(grid) / min(grid) if len(grid) > 1 else 2.0
        step = step ** (1.0 / max(len(grid) - 1, 1))
        for r in range(rounds):
            out[g, r] = step ** (np.arange(-3, 4) / 4.0)
            step = step ** 0.25
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=64)
def _grid_pairs(scales: tuple[float, ...]) -> tuple[tuple[float, float], ...]:
    """Return every scale pair ``(a, b)`` of ``scales``, ``a`` the outer one.

    Formed once per grid (a search asks for the skewed grid's 900 pairs).
    """
    return tuple((a, b) for a in scales for b in scales)


@functools.lru_cache(maxsize=64)
def _grid_scales(scales: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Return the outer and inner scale of every pair of :func:`_grid_pairs`, shape (P,) each.

    ``numpy.array(_grid_pairs(scales))``'s two columns, formed once per grid
    (converting the skewed grid's 900 pairs took ~0.1 ms a search);
    read-only, as they are shared.
    """
    pairs = np.array(_grid_pairs(scales), dtype=float).reshape(-1, 2)
    s_acc, s_dec = np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1])
    s_acc.setflags(write=False)
    s_dec.setflags(write=False)
    return s_acc, s_dec


def _family(problem: SegmentProblem, scales: Sequence[tuple[float, float]],
            skewed: bool, split: tuple[np.ndarray, np.ndarray] | None = None,
            grid: tuple[float, ...] | None = None) -> Family:
    """Speed ranges and a duration function of the seed families of scale pairs.

    Symmetric families (``skewed`` False) scale each block's jerk AND
    acceleration limit by its factor: a slowly rising v_lim needs a gentle
    block, not just a softer jerk. Skewed families scale only the jerk next
    to the boundary speed (J1 of the acceleration block, J7 of the
    deceleration block) and keep J3, J5 and the acceleration limits: from a
    near-stop along a v_lim that rises with x the acceleration may only grow
    as slowly as v itself, but the block must then end hard, before the
    speed overshoots the boundary speed's neighbourhood of v_lim.

    ``split``: the pairs' two scales as arrays, (P,) each, where the caller
    has them (:func:`_grid_scales`); they are formed from ``scales``
    otherwise. ``grid``: the scales whose :func:`_grid_pairs` ``scales``
    are; the pairs' block limits are then formed once per grid and limits
    (:func:`_grid_block_limits`: a path's segments share their limits, and
    forming them was most of this function's cost), not per search.

    The same families as :func:`_family_reference` (the same products,
    speed ranges and kept pairs; tested): the block limits of every pair
    are formed first and the kept pairs' rows taken from them, where the
    reference formed them from the kept pairs' scales.

    Returns
    -------
    keep : list of int
        Indices of the pairs with a family member that fits into L.
    lo, hi : ndarray, shape (len(keep),)
        Speed-parameter range (m/s).
    durations : callable
        ``durations(p, rows)`` -> (M, 7) for speed parameters ``p`` of the
        kept pairs ``rows`` (indices into ``keep``).
    block : ndarray, shape (len(keep), 4) or (len(keep), 6)
        The kept pairs' block limits (see :data:`Family`).
    """
    lim = problem.limits
    if grid is not None:
        limits = _grid_block_limits(grid, bool(skewed), lim.j_max, lim.a_acc_max, lim.a_dec_max)
    else:
        if split is None:
            pairs = np.array(scales, dtype=float).reshape(-1, 2)
            split = (np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1]))
        limits = _block_limits(split[0], split[1], bool(skewed), lim.j_max, lim.a_acc_max,
                               lim.a_dec_max)
    every, columns = limits
    if skewed:
        lo, hi = skewed_speed_range(problem, every)
        rows = np.flatnonzero(np.isfinite(hi))
        shapes = every[rows]

        def durations(p: np.ndarray, rows: np.ndarray) -> np.ndarray:
            return skewed_family_durations(problem, p, shapes[rows])
        return rows.tolist(), lo[rows], hi[rows], durations, shapes
    j_acc, j_dec, a_acc, a_dec = columns
    if problem.profile_type is ProfileType.TYPE_2_1:
        peaks = _type21_end_speeds(problem, a_acc, j_acc)
    else:
        peaks = None if problem.profile_type is not ProfileType.TYPE_1 or not tables.HAVE_NUMBA \
            else time_optimal.type1_peak_speeds(problem, lim.v_max, a_acc, a_dec, j_acc, j_dec)
    if peaks is None or np.any(peaks[1] < 0):
        # speed_range decides some pair (or every pair): the reference's loop.
        return _family_reference(problem, scales, False,
                                 _grid_scales(grid) if grid is not None else split)
    top, state = peaks
    rows = np.flatnonzero(state == 1)
    block = every[rows]
    # (Type 2.1: speed_range's range is (v_start, top), every pair kept.)
    low = problem.v_start if problem.profile_type is ProfileType.TYPE_2_1 else \
        max(problem.v_start, problem.v_end)

    def symmetric_durations(p: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return family_durations(problem, p, block[rows, 0], block[rows, 1], block[rows, 2],
                                block[rows, 3])
    return rows.tolist(), np.full(rows.size, low), top[rows], symmetric_durations, block


def _type21_end_speeds(problem: SegmentProblem, a_acc: np.ndarray,
                       j_acc: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """``speed_range``'s tops of a Type 2.1 segment's pairs in one compiled loop, or None.

    ``compiled.end_speed_loop``: ``max_end_velocity`` of each pair's
    acceleration block (``a_acc`` (m/s^2), ``j_acc`` (m/s^3), (P,) each),
    capped by ``min(v_end, v_max)``, as ``speed_range`` asks it (the same
    operations and ``brentq`` steps). Returns ``(top, state)`` as
    :func:`_peak_speeds` does (state 1, or -1 where scipy must decide);
    None where ``_COMPILED_TYPE21_GRID`` is off, numba is missing or a
    numpy reference is asked for (``_NUMPY_ONLY`` of ``time_optimal`` or
    ``candidates``). Constrained or not, the speed limit tabulated or not:
    the ranges depend on the segment's length and start speed, its end
    speed's cap and the block limits alone.
    """
    if (not _COMPILED_TYPE21_GRID or not tables.HAVE_NUMBA or time_optimal._NUMPY_ONLY
            or candidates_module._NUMPY_ONLY):
        return None
    compiled = _COMPILED_MODULE or _compiled_module()

    top = np.empty(a_acc.size)
    state = np.empty(a_acc.size, dtype=np.int8)
    compiled.end_speed_loop(float(problem.length), float(problem.v_start),
                            float(min(problem.v_end, problem.limits.v_max)),
                            np.ascontiguousarray(a_acc, dtype=float),
                            np.ascontiguousarray(j_acc, dtype=float), top, state)
    return top, state


#: What :func:`_block_limits` returns: every pair's block limits (P, 4) or
#: (P, 6) as in :data:`Family`, and for the symmetric families also their
#: four columns j_acc, j_dec, a_acc, a_dec (P,) each, contiguous (the
#: compiled peak-speed loop takes them).
BlockLimits = tuple[np.ndarray, tuple[np.ndarray, ...]]


def _block_limits(s_acc: np.ndarray, s_dec: np.ndarray, skewed: bool, j_max: float,
                  a_acc_max: float, a_dec_max: float) -> BlockLimits:
    """Return the block limits of the scale pairs ``(s_acc, s_dec)`` (P,) each.

    The products of :func:`_family_reference` (each limit times its scale):
    symmetric (P, 4) j_acc, j_dec (m/s^3), a_acc, a_dec (m/s^2); skewed
    (P, 6) J1, J3, a_acc, J5, J7, a_dec (the scales on J1 and J7 only).
    """
    if skewed:
        one = np.ones_like(s_acc)
        every = np.stack([s_acc * j_max, one * j_max, one * a_acc_max, one * j_max,
                          s_dec * j_max, one * a_dec_max], axis=1)
        return every, ()
    columns = (s_acc * j_max, s_dec * j_max, s_acc * a_acc_max, s_dec * a_dec_max)
    return np.stack(columns, axis=1), columns


@functools.lru_cache(maxsize=64)
def _grid_block_limits(scales: tuple[float, ...], skewed: bool, j_max: float,
                       a_acc_max: float, a_dec_max: float) -> BlockLimits:
    """:func:`_block_limits` of every pair of :func:`_grid_pairs`, formed once per grid and limits.

    Shared by every search with these limits, so never written (they stay
    writable: the compiled loops are compiled for writable arrays, and
    :func:`_family` passes copies of their rows on, the peak-speed loop
    only reads its columns).
    """
    s_acc, s_dec = _grid_scales(scales)
    return _block_limits(s_acc, s_dec, skewed, j_max, a_acc_max, a_dec_max)


def _family_reference(problem: SegmentProblem, scales: Sequence[tuple[float, float]],
                      skewed: bool,
                      split: tuple[np.ndarray, np.ndarray] | None = None) -> Family:
    """:func:`_family` as it was formed before its lean path (the tests' reference).

    The same families, parameters (without ``grid``) and results as
    :func:`_family` (see it for the families and what it returns); here
    every pair's block limits and speed range are formed from its scales.
    """
    lim = problem.limits
    if split is None:
        pairs = np.array(scales, dtype=float).reshape(-1, 2)
        s_acc, s_dec = np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1])
    else:
        s_acc, s_dec = split
    if skewed:
        one = np.ones_like(s_acc)
        shapes = np.stack([s_acc * lim.j_max, one * lim.j_max, one * lim.a_acc_max,
                           one * lim.j_max, s_dec * lim.j_max, one * lim.a_dec_max], axis=1)
        lo, hi = skewed_speed_range(problem, shapes)
        keep = np.flatnonzero(np.isfinite(hi)).tolist()
        shapes = shapes[keep]

        def durations(p: np.ndarray, rows: np.ndarray) -> np.ndarray:
            return skewed_family_durations(problem, p, shapes[rows])
        return keep, lo[keep], hi[keep], durations, np.ascontiguousarray(shapes)
    n = len(scales)
    lows, highs = np.empty(n), np.empty(n)
    peaks = _peak_speeds(problem, s_acc, s_dec)
    if peaks is None:
        have, ask = np.zeros(n, dtype=bool), list(range(n))
    else:  # the compiled max_peak_velocity; speed_range where it cannot decide
        have = peaks[1] == 1
        lows[have] = max(problem.v_start, problem.v_end)
        highs[have] = peaks[0][have]
        ask = np.flatnonzero(peaks[1] < 0).tolist()
    # speed_range of Type 2.1 depends on the acceleration block alone, of
    # Type 2.2 on the deceleration block alone: a grid asks it once per
    # scale there (a 14 x 14 grid 14 times, not 196; each a root search).
    kind = problem.profile_type
    spans: dict[tuple[float, ...], tuple[float, float] | None] = {}
    for k in ask:
        sa, sd = scales[k]
        key = (sa,) if kind is ProfileType.TYPE_2_1 else \
            (sd,) if kind is ProfileType.TYPE_2_2 else (sa, sd)
        if key not in spans:
            spans[key] = speed_range(problem, lim.j_max * sa, lim.j_max * sd,
                                     a_acc=lim.a_acc_max * sa, a_dec=lim.a_dec_max * sd)
        span = spans[key]
        if span is not None:
            have[k] = True
            lows[k], highs[k] = span
    kept = np.flatnonzero(have).tolist()
    sa_kept, sd_kept = s_acc[kept], s_dec[kept]

    def symmetric_durations(p: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return family_durations(problem, p, sa_kept[rows] * lim.j_max,
                                sd_kept[rows] * lim.j_max, sa_kept[rows] * lim.a_acc_max,
                                sd_kept[rows] * lim.a_dec_max)
    block = np.stack([sa_kept * lim.j_max, sd_kept * lim.j_max, sa_kept * lim.a_acc_max,
                      sd_kept * lim.a_dec_max], axis=1).reshape(-1, 4)
    return kept, lows[kept], highs[kept], symmetric_durations, block


def _peak_speeds(problem: SegmentProblem, s_acc: np.ndarray,
                 s_dec: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """``speed_range`` of Type 1 for every scale pair in one compiled loop, or None.

    Returns ``(top, state)``: state 1 where the range is ``(max(v_s, v_e),
    top)``, 0 where no member fits, -1 where :func:`speed_range` must be asked
    (the cases in which scipy's root search would raise). None without numba
    or for other types.
    """
    if problem.profile_type is not ProfileType.TYPE_1 or not tables.HAVE_NUMBA:
        return None
    lim = problem.limits
    # The block limits formed as speed_range's callers form them (one product each).
    return time_optimal.type1_peak_speeds(problem, lim.v_max, lim.a_acc_max * s_acc,
                                          lim.a_dec_max * s_dec, lim.j_max * s_acc,
                                          lim.j_max * s_dec)


def _seeds_for_scales(problem: SegmentProblem, options: AsymmetricOptions,
                      evaluator: _Evaluator, scales: Sequence[tuple[float, float]],
                      skewed: bool = False, grid: tuple[float, ...] | None = None
                      ) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """Best feasible family member per (acc, dec) scale pair.

    Parameters
    ----------
    scales : list of (float, float)
        Scale pairs (acceleration block, deceleration block).
    skewed : bool
        Which family the scales shape (see :func:`_family`).
    grid : tuple of float, optional
        The scales whose :func:`_grid_pairs` ``scales`` are: the family
        cache's key then (hashing the skewed grid's 900 pairs on every call
        was a measurable part of a search) and the pairs' arrays are formed
        once (:func:`_grid_scales`).

    Returns
    -------
    seeds : ndarray, shape (M, 7)
        Best first.
    pairs : list of (float, float)
        The scale pair of each seed, same order.
    """
    lim = problem.limits
    # The families depend on the problem only, not on the sample plan, so a
    # refinement's repeated seed search reuses them.
    key: tuple[Any, ...] = (tuple(scales), bool(skewed)) if grid is None else \
        (grid, bool(skewed), "grid")
    family = evaluator.families.get(key)
    if family is None:
        family = _family(problem, scales, skewed, grid=grid)
        evaluator.families[key] = family
    keep, lo, hi, durations, block = family
    if not keep:
        return np.zeros((0, 7)), []
    compiled_grid = lim.constrained and _compiled_seed_grid(evaluator, options, lo, hi,
                                                            block, skewed)
    if compiled_grid:
        best, have = compiled_grid
        seeds = best[have]
        if not seeds.shape[0]:
            return seeds, []
        order = np.argsort(seeds @ evaluator.weights, kind="stable")
        found_rows = np.flatnonzero(have)
        return seeds[order], [scales[keep[found_rows[k]]] for k in order]
    rows = [scales[k] for k in keep]
    every = np.arange(len(rows))
    found = []
    if not lim.constrained:
        cands, ok = evaluator.fit(durations(hi, every))
        found.append(cands.durations[ok])
        pair_of = [r for r, good in zip(rows, ok) if good]
    else:
        # Grid bisection on the speed parameter, all jerk scales at once.
        g = options.seed_grid
        frac = np.linspace(0.0, 1.0, g)
        best = np.empty((len(rows), 7))
        have = np.zeros(len(rows), dtype=bool)
        lo, hi = lo.copy(), hi.copy()  # (the search's cached families stay as they are)
        active = every
        for _ in range(options.seed_rounds):
            m = active.size
            p = lo[active, None] + (hi[active] - lo[active])[:, None] * frac[None, :]
            # Only the largest feasible grid point of each pair is used.
            cands, ok = evaluator.fit(durations(p.reshape(-1), np.repeat(active, g)),
                                      groups=np.repeat(np.arange(m), g))
            ok = ok.reshape(m, g)
            # Per pair: the largest feasible grid point k brackets the next
            # round [p_k, p_k+1]; a pair with none closes (hi = lo).
            has = ok.any(axis=1)
            k = g - 1 - np.argmax(ok[:, ::-1], axis=1)
            kept = np.flatnonzero(has)
            best[active[kept]] = cands.durations[kept * g + k[kept]]
            have[active[kept]] = True
            rows_m = np.arange(m)
            lo[active], hi[active] = (np.where(has, p[rows_m, k], lo[active]),
                                      np.where(has, p[rows_m, np.minimum(k + 1, g - 1)],
                                               lo[active]))
            # A closed pair (hi = lo) is done: its grid would be lo ten times,
            # whose outcome this round knows (its seed stays what it is).
            active = np.flatnonzero(hi > lo)
            if active.size == 0:
                break
        found.append(best[have])
        pair_of = [rows[r] for r in np.flatnonzero(have)]
    seeds = np.concatenate(found, axis=0)
    if not seeds.shape[0]:
        return seeds, []
    order = np.argsort(seeds @ evaluator.weights, kind="stable")
    return seeds[order], [pair_of[k] for k in order]


def _compiled_seed_grid(evaluator: _Evaluator, options: AsymmetricOptions, lo: np.ndarray,
                        hi: np.ndarray, block: np.ndarray, skewed: bool = False
                        ) -> tuple[np.ndarray, np.ndarray] | None:
    """Run the grid bisection of :func:`_seeds_for_scales` in one compiled loop, or None.

    ``compiled.seed_grid_type1_loop``: the same grids, family members
    (symmetric, or with ``skewed`` the skewed ones; ``block`` as in
    :data:`Family`), fits and checks, so the same seeds. Where the fit is
    not compiled (see :meth:`_Evaluator._fit_compiled`), the symmetric
    families of a Type 2.1 segment (:func:`_compiled_seed_grid_type21`).
    None where neither is compiled, and where a candidate needs the numpy
    check (the caller then bisects as before; the evaluation count is
    restored).

    Returns
    -------
    best : ndarray, shape (K, 7)
        The seed of each pair where ``have``.
    have : ndarray of bool, shape (K,)
    """
    if evaluator._fixed is None:
        return None if skewed else _compiled_seed_grid_type21(evaluator, options, lo, hi, block)
    if time_optimal._NUMPY_ONLY:
        return None
    compiled = _COMPILED_MODULE or _compiled_module()

    n = lo.size
    best = np.empty((n, 7))
    have = np.zeros(n, dtype=bool)
    code, evaluations = compiled.seed_grid_type1_loop(
        np.array(lo, dtype=float), np.array(hi, dtype=float),
        _grid_fractions(int(options.seed_grid)), int(options.seed_rounds), bool(skewed),
        np.ascontiguousarray(block, dtype=float), *evaluator._population_arguments(), best,
        have)
    if code:
        return None
    evaluator.count += int(evaluations)
    return best, have


def _compiled_seed_grid_type21(evaluator: _Evaluator, options: AsymmetricOptions,
                               lo: np.ndarray, hi: np.ndarray, block: np.ndarray
                               ) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`_compiled_seed_grid` of a Type 2.1 segment's symmetric families, or None.

    ``compiled.seed_grid_type21_loop``: the same grids, family members,
    fits and checks as the Python bisection of :func:`_seeds_for_scales`
    (``family_durations``, ``fit_candidates`` and ``feasible_candidates``
    of Type 2.1), so the same seeds and evaluation count. None where
    :func:`_type21_grid_arguments` is (another type, untabulated limits, no
    numba, a reference flag) and where a candidate needs the numpy check.
    ``block`` (K, 4) as in :data:`Family`.
    """
    fixed = evaluator._fixed21
    if fixed is None or not _COMPILED_TYPE21_GRID:
        return None
    compiled = _COMPILED_MODULE or _compiled_module()

    zero, length, v_start, v_end, bounds, speed, rate = fixed
    phase, fraction = evaluator._sample_plan_arrays()
    n = lo.size
    best = np.empty((n, 7))
    have = np.zeros(n, dtype=bool)
    code, evaluations = compiled.seed_grid_type21_loop(
        np.array(lo, dtype=float), np.array(hi, dtype=float),
        _grid_fractions(int(options.seed_grid)), int(options.seed_rounds),
        np.ascontiguousarray(block, dtype=float), zero, length, v_start, v_end, bounds, phase,
        fraction, *speed, float(evaluator.margin), *rate, 1.0 - evaluator.constraint_margin,
        best, have)
    if code:
        return None
    evaluator.count += int(evaluations)
    return best, have


def _type21_grid_arguments(problem: SegmentProblem) -> tuple | None:
    """Return the per-search arguments of ``compiled.seed_grid_type21_loop``, or None.

    ``(zero, length, v_start, v_end, bounds, speed, rate)`` as
    :func:`_compiled_fit_arguments` forms them, for a Type 2.1 segment
    under a speed limit or a path constraint in tabulated form with numba
    installed (where ``feasible_candidates`` checks in the compiled loop);
    None otherwise, and where a test runs a numpy reference.
    """
    if (problem.profile_type is not ProfileType.TYPE_2_1 or not problem.limits.constrained
            or not tables.HAVE_NUMBA or candidates_module._NUMPY_ONLY
            or time_optimal._NUMPY_ONLY):
        return None
    return _tabulated_arguments(problem)


@functools.lru_cache(maxsize=8)
def _grid_fractions(points: int) -> np.ndarray:
    """Return ``numpy.linspace(0, 1, points)``, shape (points,): the seed grid's fractions.

    One cached array shared by every search, so read-only (a write raises);
    ``compiled.warm_up`` compiles the seed grid loop for a read-only one.
    """
    frac = np.linspace(0.0, 1.0, points)
    frac.setflags(write=False)
    return frac


def _bounds(problem: SegmentProblem, seeds: np.ndarray, weights: np.ndarray,
            options: AsymmetricOptions) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds (lower, upper) of the seven durations."""
    zero = _zero_masks(problem)[0]
    if seeds.shape[0]:
        budget = float(seeds[0] @ weights) * options.bound_factor
    else:
        # No feasible seed: allow profiles down to 1 % of v_max on average.
        budget = 100.0 * problem.length / problem.limits.v_max
    upper = np.where(zero, 0.0, budget / np.asarray(weights))
    return np.zeros(7), upper


def _initial_population(seeds: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                        options: AsymmetricOptions, rng: np.random.Generator) -> np.ndarray:
    n = options.population_size
    pop = rng.uniform(lower, upper, size=(n, 7))
    n_seed = min(seeds.shape[0], n)
    pop[:n_seed] = seeds[:n_seed]
    n_pert = int(round(options.perturbed_fraction * (n - n_seed)))
    if seeds.shape[0] and n_pert:
        base = seeds[rng.integers(0, seeds.shape[0], n_pert)]
        factor = np.exp(rng.uniform(-options.perturbation, options.perturbation, (n_pert, 7)))
        pop[n_seed:n_seed + n_pert] = np.clip(base * factor, lower, upper)
    return pop


def _polish(x: np.ndarray, evaluator: _Evaluator, lower: np.ndarray, upper: np.ndarray,
            options: AsymmetricOptions) -> np.ndarray:
    """Shrink single durations of ``x`` while feasible (batched trials)."""
    free = np.flatnonzero(upper > lower)
    if free.size == 0 or options.polish_sweeps == 0:
        return x
    steps = _polish_steps(options.polish_factors)
    polished = _compiled_polish(x, evaluator, free, steps, options.polish_sweeps)
    if polished is not None:
        return polished
    fit_x, _ = evaluator(x[None, :])
    best_fit = fit_x[0]
    for _ in range(options.polish_sweeps):
        trials = np.repeat(x[None, :], free.size * steps.size, axis=0)
        rows = np.arange(trials.shape[0])
        cols = np.repeat(free, steps.size)
        trials[rows, cols] *= 1.0 - np.tile(steps, free.size)
        fitness, _ = evaluator(trials)
        top = int(np.argmax(fitness))
        if not fitness[top] > best_fit:
            break
        best_fit = fitness[top]
        x = trials[top]
    return x


@functools.lru_cache(maxsize=8)
def _polish_steps(factors: int) -> np.ndarray:
    """Return ``0.5 ** numpy.arange(1, factors + 1)``, the polish's shrink steps (shared).

    Never written (writable: the compiled polish is compiled for writable arrays).
    """
    return 0.5 ** np.arange(1, factors + 1)


def _compiled_polish(x: np.ndarray, evaluator: _Evaluator, free: np.ndarray,
                     steps: np.ndarray, sweeps: int) -> np.ndarray | None:
    """:func:`_polish` in one compiled loop (``compiled.polish_type1_loop``), or None.

    The same trials, fits, checks and fitness, so the same result and
    evaluation count. None where the fit is not compiled (see
    :meth:`_Evaluator._fit_compiled`), without trials, or where a candidate
    needs the numpy check (the caller then polishes as before; the count
    is restored).
    """
    if evaluator._fixed is None or steps.size == 0:
        return None
    compiled = _COMPILED_MODULE or _compiled_module()

    out = np.array(x, dtype=float)
    code, evaluations = compiled.polish_type1_loop(
        out, np.ascontiguousarray(free, dtype=np.intp), np.ascontiguousarray(steps, dtype=float),
        int(sweeps), np.ascontiguousarray(evaluator.weights, dtype=float),
        *evaluator._population_arguments())
    if code:
        return None
    evaluator.count += int(evaluations)
    return out


def _dense_violations(problem: SegmentProblem, cands: Candidates, options: AsymmetricOptions,
                      first_only: bool = False,
                      evaluator: _Evaluator | None = None, row: int = 0) -> np.ndarray:
    """Violating times of one fitted candidate (row ``row``) at the verification spacing.

    ``first_only``: at most one (enough to reject the candidate), searched
    from ``evaluator.dense_hint`` on when an evaluator is given (which is
    then moved to the violation found).
    """
    T = cands.durations[row]
    total = float(T.sum())
    hint = evaluator if first_only else None
    bad = _compiled_dense_violations(problem, cands, row, total, options, first_only,
                                     0.0 if hint is None else hint.dense_hint,
                                     None if evaluator is None else evaluator._fixed)
    if bad is None:
        bad = _numpy_dense_violations(problem, cands, row, T, total, options, first_only,
                                      None if hint is None else hint.dense_hint)
    if hint is not None and len(bad) and total > 0.0:
        hint.dense_hint = min(max(float(bad[0]) / total, 0.0), 1.0)
    return bad


def _numpy_dense_violations(problem: SegmentProblem, cands: Candidates, row: int,
                            T: np.ndarray, total: float, options: AsymmetricOptions,
                            first_only: bool, hint: float | None) -> np.ndarray:
    """:func:`_dense_violations` in numpy (where the compiled loop cannot decide).

    ``hint`` is the fraction of the duration to search from (first_only).
    """
    if row:
        cands = Candidates(cands.durations[row:row + 1], cands.a_acc[row:row + 1],
                           cands.a_dec[row:row + 1], cands.v_end[row:row + 1])
    # Dense in time and in distance: at most verify_dx apart along the path,
    # since a path constraint may have features as narrow as its own grid.
    # The peak speed of the S-curve is at a block boundary (a = 0 there).
    tau = np.concatenate([[0.0], np.cumsum(T)])
    _, v_knots, _, _ = evaluate_batch(T[None, :], cands.jerks[0][None, :], problem.v_start,
                                      tau[None, :])
    per_time = total / options.verify_dt
    per_space = total * float(np.max(v_knots)) / options.verify_dx
    # Capped so that an absurdly long candidate cannot stall the check.
    n = int(min(np.ceil(max(per_time, per_space)) + 1, _MAX_VERIFY_SAMPLES))
    per_phase = tau[:7, None] + T[:, None] * (np.arange(options.verify_per_phase)
                                              / options.verify_per_phase)[None, :]
    times = np.concatenate([np.linspace(0.0, total, n), per_phase.reshape(-1)])
    start = 0 if hint is None else int(round(hint * (n - 1)))
    return velocity_violations(problem, T, cands.jerks[0], times, first_only, start)


def _compiled_dense_violations(problem: SegmentProblem, cands: Candidates, row: int,
                               total: float, options: AsymmetricOptions, first_only: bool,
                               hint: float, fixed: tuple | None = None) -> np.ndarray | None:
    """:func:`_dense_violations` in one compiled loop, or None.

    Its sample times are formed inside the loop
    (:func:`~toas_planner.scurve.compiled.dense_scan_loop`): building a
    check's ~10^4 sample times in numpy was most of its cost, and a search
    that finds no profile checks every ranked candidate of its last round
    densely (random_17 of the path suite: 1078 checks, 0.40 of 1.45 s CPU
    in its 21 failed searches). None where the limits are not tabulated or
    a value is not finite (the numpy path decides then). ``fixed``: the
    search's :func:`_compiled_fit_arguments` of ``problem`` where it has
    them (its tabulated limits, formed by the same call).
    """
    args = tabulated_limits(problem) if fixed is None else fixed[5:7]
    if args is None:
        return None
    compiled = _COMPILED_MODULE or _compiled_module()

    speed, rate = args
    per_phase = int(options.verify_per_phase)
    bad = np.empty(1 if first_only else _MAX_VERIFY_SAMPLES + 7 * per_phase)
    found = compiled.dense_scan_loop(
        cands.durations, cands.a_acc, cands.a_dec, int(row), float(problem.v_start), total,
        float(options.verify_dt), float(options.verify_dx), per_phase,
        float(_MAX_VERIFY_SAMPLES), float(hint), bool(first_only), bad, *speed, *rate)
    return None if found < 0 else bad[:found].copy()


def _verified_seed_duration(problem: SegmentProblem, seeds: np.ndarray, evaluator: _Evaluator,
                            options: AsymmetricOptions) -> float | None:
    """Duration (s) of the best seed that also passes the dense check, or None."""
    for x in seeds:
        cands, ok = evaluator.fit(np.asarray(x, dtype=float)[None, :])
        if ok[0] and (not problem.limits.constrained
                      or len(_dense_violations(problem, cands, options)) == 0):
            return float(cands.durations[0].sum())
    return None


def _least_duration(problem: SegmentProblem, rows: list[np.ndarray]) -> float:
    """Return a lower bound (s) of the durations of the profiles ``rows`` would give.

    ``rows`` (K,) phase-duration rows (7,) of a search's candidates. Each
    is fitted as the search fits it (:func:`fit_candidates`: the type's
    zero phases zeroed, an empty block's cruise solved for) and its phases
    clipped at 0, as :func:`_profile` forms a profile; the least sum, less
    a relative :data:`_LEAST_SLACK` for the order of the sums and the
    compiled fit's rounding. A row whose fit is not finite counts as 0 (it
    never passes, but it bounds nothing either); no rows: inf.
    """
    if not rows:
        return math.inf
    with np.errstate(all="ignore"):
        T = np.maximum(fit_candidates(problem, np.array(rows, dtype=float).reshape(-1, 7))
                       .durations, 0.0)
        d = T.sum(axis=1)
    d[~np.isfinite(d)] = 0.0
    return float(d.min()) * (1.0 - _LEAST_SLACK)


#: Relative slack of :func:`_least_duration`: far above the rounding of a
#: 7-term sum in another order and of the fit's arithmetic (~1e-15), far
#: below any gain that counts.
_LEAST_SLACK = 1e-12


def _profile(problem: SegmentProblem, cands: Candidates, row: int = 0) -> SCurveProfile:
    T = np.maximum(cands.durations[row], 0.0)
    a_acc, a_dec = float(cands.a_acc[row]), float(cands.a_dec[row])
    # SCurveProfile.from_accelerations without its copy and shape check of the
    # durations (a fresh (7,) float array here): the same jerks and checked
    # profile; where a check fails, the constructor decides as there.
    profile = _checked_profile(SCurveProfile, T, _one_profile_jerks(T, a_acc, a_dec),
                               problem.v_start)
    return SCurveProfile.from_accelerations(T, a_acc, a_dec, problem.v_start) \
        if profile is None else profile


def _segment_search(L: float, v_start: float, v_end: float, limits: SegmentLimits,
                    options: AsymmetricOptions
                    ) -> tuple[SegmentProblem, _Evaluator] | SCurveResult:
    """Validate a segment request; return its problem and evaluator, or a certain failure.

    The failure: a relaxed Type 2.2 segment that cannot brake from
    ``v_start`` to ``v_end`` within ``L`` (UNREACHABLE_END_VELOCITY).
    ValueError for an invalid request, naming the field.
    """
    if not isinstance(limits, SegmentLimits):
        raise ValueError(f"limits must be a SegmentLimits, got {type(limits).__name__}")
    if not isinstance(options, AsymmetricOptions):
        raise ValueError(f"options must be an AsymmetricOptions, got {type(options).__name__}")
    L, vs, ve = check_segment_request(L, v_start, v_end, limits.v_max)
    # classify without checking again: the request was just checked, the
    # limits when the SegmentLimits was built, the rule when the options were.
    kind = classify_valid(L, vs, ve, limits.v_max, limits.a_acc_max, limits.j_max,
                          limits.a_dec_max, options.type_rule)
    if kind is ProfileType.TYPE_2_2 and float(
            block_distance(vs, ve, limits.a_dec_max, limits.j_max)) > L:
        return SCurveResult(SCurveStatus.UNREACHABLE_END_VELOCITY, None, kind,
                            f"cannot brake from v_start={vs} m/s to v_end={ve} m/s within "
                            f"L={L} m")
    problem = SegmentProblem(kind, L, vs, ve, limits)
    evaluator = _Evaluator(problem, np.asarray(options.weights), options.samples_per_phase,
                           options.v_lim_margin, options.constraint_margin)
    return problem, evaluator


def _check_rng_seed(rng_seed: Any) -> None:
    """Raise ValueError unless ``rng_seed`` is an integer >= 0 or a sequence of them.

    What ``numpy.random.default_rng`` accepts of these types, checked at
    once (the generator is formed only where the WOA runs).
    """
    items: Sequence[Any]
    if isinstance(rng_seed, np.ndarray):
        items = rng_seed.ravel().tolist()
    else:
        items = rng_seed if isinstance(rng_seed, (list, tuple)) else (rng_seed,)
    for item in items:
        if isinstance(item, bool) or not isinstance(item, (int, np.integer)) or item < 0:
            raise ValueError(f"rng_seed must be an integer >= 0 or a sequence of them, "
                             f"got {rng_seed!r}")


def plan_asymmetric(L: float, v_start: float, v_end: float, limits: SegmentLimits,
                    options: AsymmetricOptions | None = None,
                    rng: np.random.Generator | None = None, *,
                    seedless: bool = False,
                    rng_seed: int | Sequence[int] | None = None,
                    below: float = math.inf) -> SCurveResult:
    """Plan the time-optimal asymmetric S-curve of one segment.

    Parameters
    ----------
    L : float
        Segment length (m), > 0.
    v_start, v_end : float
        Path speed at the segment start and end (m/s), in [0, v_max]. For the
        relaxed Types 2.1 / 2.2 the end speed is an upper bound.
    limits : SegmentLimits
        Speed, separate acceleration/deceleration and jerk limits, the
        optional velocity-limit function v_lim(x) and the optional path
        constraint ratio(x, v, a) <= 1 (searched with
        ``options.constraint_margin`` of headroom, verified densely at 1).
    options : AsymmetricOptions, optional
        Search parameters; defaults from ``config/woa.yaml``.
    rng : numpy.random.Generator, optional
        Random source of the WOA; defaults to
        ``numpy.random.default_rng(rng_seed)`` (``rng_seed`` defaults to
        ``options.seed``) so a call is reproducible.
    seedless : bool, optional
        The caller knows that the seed grids find no seed for this request
        on the first sample plan (:attr:`SeedProbe.seedless` of
        :func:`probe_seeds` with the same request and options): the first
        seed search is skipped, its result being empty. The status and
        profile are the same (the seed search draws nothing from ``rng``);
        ``evaluations`` leaves out the skipped search's candidates.
    rng_seed : int or sequence of int, optional
        Without ``rng``: the seed of its default generator, which is then
        formed only where the WOA runs (the same draws as passing
        ``numpy.random.default_rng(rng_seed)``; forming a generator costs
        ~14 us, and most searches find a seed and run no WOA). Not with ``rng``.
    below : float, optional
        The caller wants only a profile shorter than this (s). A candidate
        that fails the dense check starts the search again on a denser
        sample plan; where that candidate and every one after it last at
        least ``below``, a bounded search stops there instead and returns
        ABOVE_BOUND (no profile). Otherwise it runs as without the bound,
        so any other result is the unbounded search's, bit for bit. (The
        search it does not start could have found other candidates,
        shorter ones among them.) Default inf: no bound.

    Returns
    -------
    SCurveResult
        ``status`` SUCCESS with a feasible profile, UNREACHABLE_END_VELOCITY
        when the start speed cannot be braked to v_end within L,
        VELOCITY_LIMIT_INFEASIBLE when no candidate satisfies v_lim and the
        path constraint, or ABOVE_BOUND (only with a finite ``below``).

    Raises
    ------
    ValueError
        For invalid L, speeds, limits or options (the field is named).
    """
    options = load_options() if options is None else options
    # Checked before anything returns: the generator itself is formed only
    # where the WOA draws from it, so a bad seed would otherwise pass
    # unnoticed on every request that needs no WOA.
    if rng is not None and rng_seed is not None:
        raise ValueError("give rng or rng_seed, not both")
    if rng_seed is not None:
        _check_rng_seed(rng_seed)
    if not below > 0.0:  # (NaN too: a bound no duration is under is a caller's error)
        raise ValueError(f"below must be > 0 (s) or inf, got {below!r}")
    search = _segment_search(L, v_start, v_end, limits, options)
    if isinstance(search, SCurveResult):
        return search
    problem, evaluator = search
    L, vs, kind = problem.length, problem.v_start, problem.profile_type
    weights = evaluator.weights
    if rng_seed is None:
        rng_seed = options.seed
    seed_duration = None
    # Without the WOA after seeds and without the seed duration's report
    # only the best seed is read unless every candidate before it fails:
    # the seed grids are bounded by the best seed so far (the same best
    # seed), and the unbounded seeds are formed where the rest is read.
    prune = options.seeded_iterations == 0 and not options.report_seed_duration
    for attempt in range(options.refinements + 1):
        seeds = np.zeros((0, 7)) if seedless and attempt == 0 else \
            _seed_population(problem, options, evaluator, prune)
        partial = prune and evaluator.pruned
        lower, upper = _bounds(problem, seeds, weights, options)
        ranked = []
        if np.any(upper > lower) and seeds.shape[0] and options.seeded_iterations == 0:
            # A seed was found and the WOA does not run then: the polish
            # starts from the best seed (see config/woa.yaml).
            ranked.append(_polish(np.array(seeds[0]), evaluator, lower, upper, options))
        elif np.any(upper > lower):
            # The generator where it is first drawn from (nothing before draws).
            rng = np.random.default_rng(rng_seed) if rng is None else rng
            pop = _initial_population(seeds, lower, upper, options, rng)
            woa = evaluator.woa(pop, lower, upper, options, rng,
                                options.seeded_iterations if seeds.shape[0]
                                else options.iterations)
            if woa.status is WoaStatus.SUCCESS:
                best = np.array(woa.best_x)
                ranked.append(_polish(best, evaluator, lower, upper, options))
                ranked.append(best)
        ranked.extend(seeds)
        refined = False
        # The first ranked candidate alone (it usually passes), the others
        # as one population (each row's outcome is its own: in a search
        # that finds no profile, every one is tested); counted as if one at
        # a time, up to the one the loop stops at.
        count = evaluator.count
        # Where the seeds after the best one (ranked[rest:]) are bounded ones,
        # the best seed is fitted alone and the rest is formed unbounded when
        # it is read (a row's fit and check are its own).
        rest = len(ranked) - seeds.shape[0] + 1 if partial else -1
        k, start = -1, 0
        while True:
            k += 1
            if k == rest:
                # The unbounded search, on the same sample plan: the same
                # best seed first (the bounded one may have fewer seeds).
                before = evaluator.count
                seeds = _seed_population(problem, options, evaluator)
                count += evaluator.count - before
                ranked[rest:] = list(seeds[1:])
            if k >= len(ranked):
                break
            if k < 2 or k == rest:
                start = k
                cands, ok = evaluator.fit(np.array(
                    ranked[k:k + 1] if k == 0 or rest == k + 1 else ranked[k:], dtype=float))
            r = k - start
            evaluator.count = count + k + 1
            if not ok[r]:
                continue
            # The violating times are needed only to refine the sample plan.
            bad = _dense_violations(problem, cands, options,
                                    first_only=attempt >= options.refinements,
                                    evaluator=evaluator, row=r) \
                if limits.constrained else ()
            if len(bad) == 0:
                return SCurveResult(SCurveStatus.SUCCESS, _profile(problem, cands, r), kind, "",
                                    _verified_seed_duration(problem, seeds, evaluator, options)
                                    if options.report_seed_duration else None,
                                    evaluator.count)
            if attempt < options.refinements:
                if below < math.inf and _least_duration(problem, ranked[k:]) >= below:
                    # Neither this candidate nor any after it is short enough:
                    # the bounded search stops instead of searching again.
                    return SCurveResult(SCurveStatus.ABOVE_BOUND, None, kind,
                                        f"every candidate left lasts at least {below} s",
                                        None, evaluator.count)
                # The coarse sample plan missed this violation: check there from
                # now on and search again.
                evaluator.add_samples(cands.durations[r], bad[:: max(1, len(bad) // 8)])
                refined = True
                break
        if not refined:
            break
    return SCurveResult(SCurveStatus.VELOCITY_LIMIT_INFEASIBLE, None, kind,
                        f"no candidate profile satisfies v <= v_lim(x) and the path constraint "
                        f"on L={L} m from "
                        f"v_start={vs} m/s (type {kind.value})", seed_duration, evaluator.count)


#: Bisection rounds of each seed grid in :func:`seed_plannable` (the search's
#: own: ``seed_rounds``, 3). One round finds the largest feasible grid point of
#: every scale pair, which is all a yes/no question needs.
PROBE_SEED_ROUNDS = 1


@dataclasses.dataclass(frozen=True)
class SeedProbe:
    """What :func:`probe_seeds` found for one segment request.

    Attributes
    ----------
    plannable : bool
        A seed profile satisfies every limit densely (see :func:`seed_plannable`).
    seedless : bool
        The seed grids found no seed at all on the first (uniform) sample
        plan. Then those of :func:`plan_asymmetric` find none there either
        (one bisection round decides: a scale pair without a feasible grid
        point closes in its first round, and without a seed nothing is
        refined), so its first seed search can be skipped (``seedless``).
    """

    plannable: bool
    seedless: bool


def seed_plannable(L: float, v_start: float, v_end: float, limits: SegmentLimits,
                   options: AsymmetricOptions | None = None) -> bool:
    """Return True when a seed of :func:`plan_asymmetric`'s search passes its dense check.

    The question a back-off search asks of a segment ("can it be planned
    at these boundary speeds?") without the answer's profile: the seeds
    are searched on the grids of :func:`plan_asymmetric` (coarse, then fine,
    then skewed, each only where the one before gave no seed; the same
    sample-plan refinements), but any feasible seed will do, not the
    fastest: one bisection round per grid (:data:`PROBE_SEED_ROUNDS`) and no
    refinement of the best scale pair; neither the WOA nor the polish runs,
    and the first seed that passes the dense check ends the call.
    :func:`plan_asymmetric` returns its best feasible candidate, never
    worse than its best seed, so True means it usually finds a profile too
    (its seeds are bisected further, towards the limits, and its sample plan
    is refined on its own candidates); False can differ where only the WOA
    finds one. Measured on the back-off searches of the path suite's
    31-path subset (343 searches): no False where the WOA found a profile,
    2 True where it did not (the deterministic fallback did), at 39 % of
    the CPU of a search that finds a profile and 51 % of one that does not.

    Parameters
    ----------
    L : float
        Segment length (m), > 0.
    v_start, v_end : float
        Path speed at the segment start and end (m/s), as for
        :func:`plan_asymmetric`.
    limits : SegmentLimits
        As for :func:`plan_asymmetric`.
    options : AsymmetricOptions, optional
        Search parameters; defaults from ``config/woa.yaml``.

    Returns
    -------
    bool
        True when a seed profile satisfies every limit densely.

    Raises
    ------
    ValueError
        For invalid L, speeds or limits (as :func:`plan_asymmetric`).
    """
    return probe_seeds(L, v_start, v_end, limits, options).plannable


def probe_seeds(L: float, v_start: float, v_end: float, limits: SegmentLimits,
                options: AsymmetricOptions | None = None) -> SeedProbe:
    """:func:`seed_plannable`, also telling whether the seed grids found no seed at all.

    Parameters and errors as for :func:`seed_plannable`.

    Returns
    -------
    SeedProbe
        ``plannable`` (the answer of :func:`seed_plannable`) and
        ``seedless`` (for :func:`plan_asymmetric` of the same request).
    """
    options = load_options() if options is None else options
    if not isinstance(options, AsymmetricOptions):
        raise ValueError(f"options must be an AsymmetricOptions, got {type(options).__name__}")
    options = _probe_options(options)
    search = _segment_search(L, v_start, v_end, limits, options)
    if isinstance(search, SCurveResult):
        return SeedProbe(False, False)
    problem, evaluator = search
    for attempt in range(options.refinements + 1):
        refined = False
        seeds = _seed_population(problem, options, evaluator)
        if attempt == 0 and seeds.shape[0] == 0:
            return SeedProbe(False, True)
        for x in seeds:
            cands, ok = evaluator.fit(np.asarray(x, dtype=float)[None, :])
            if not ok[0]:
                continue
            if not limits.constrained:
                return SeedProbe(True, False)
            bad = _dense_violations(problem, cands, options,
                                    first_only=attempt >= options.refinements,
                                    evaluator=evaluator)
            if len(bad) == 0:
                return SeedProbe(True, False)
            if attempt < options.refinements:
                evaluator.add_samples(cands.durations[0], bad[:: max(1, len(bad) // 8)])
                refined = True
                break
        if not refined:
            break
    return SeedProbe(False, False)


#: The probes' options per search options: ``id(options) -> (options, probe options)``.
_PROBE_OPTIONS: dict[int, tuple[AsymmetricOptions, AsymmetricOptions]] = {}


def _probe_options(options: AsymmetricOptions) -> AsymmetricOptions:
    """Return ``options`` with :data:`PROBE_SEED_ROUNDS` seed rounds and no seed refinement.

    Formed once per options object (``dataclasses.replace`` validates every
    field again, ~0.2 ms, and a plan probes ~10^2 times with one options
    object); the entry holds ``options``, so its id stays its own.
    """
    hit = _PROBE_OPTIONS.get(id(options))
    if hit is not None and hit[0] is options:
        return hit[1]
    probe = dataclasses.replace(options, seed_rounds=PROBE_SEED_ROUNDS, seed_refine_rounds=0)
    if len(_PROBE_OPTIONS) >= 16:
        _PROBE_OPTIONS.clear()
    _PROBE_OPTIONS[id(options)] = (options, probe)
    return probe
