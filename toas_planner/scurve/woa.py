"""Generic whale optimisation algorithm (Eq. 17-23, Algorithm 1), vectorised.

Algorithm 1 updates every agent from the best agent of the *previous*
sweep, so one sweep over the population is one batched numpy step here
without changing the algorithm. A moved agent is kept only if its new
position is feasible ("If not, discard it"), so an agent that starts
feasible stays feasible. As in Mirjalili's reference implementation the
coefficients A and C are drawn per agent (scalars), which makes the test
|A| < 1 of Algorithm 1 unambiguous.
"""

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Optional

import numpy as np


class WoaStatus(enum.Enum):
    """Outcome of :func:`maximize_woa`."""

    #: At least one feasible agent was seen; ``best_x`` is the best of them.
    SUCCESS = "success"
    #: No agent was ever feasible.
    NO_FEASIBLE_AGENT = "no_feasible_agent"


@dataclass(frozen=True)
class WoaResult:
    """Result of :func:`maximize_woa`.

    Attributes
    ----------
    status : WoaStatus
    best_x : ndarray, shape (D,) or None
        Best feasible position.
    best_fitness : float
        Its fitness (-inf when none).
    evaluations : int
        Number of positions evaluated.
    accepted : int
        Number of moves accepted (feasible new positions).
    """

    status: WoaStatus
    best_x: Optional[np.ndarray]
    best_fitness: float
    evaluations: int
    accepted: int


@dataclass(frozen=True)
class SweepDraws:
    """The random numbers of every sweep of :func:`maximize_woa`, (iterations, N) each.

    Attributes
    ----------
    r1, r2 : ndarray
        Uniform [0, 1) of the coefficients A and C (Eq. 19-20).
    p : ndarray
        Uniform [0, 1): encircle / search (< 0.5) or spiral.
    ell : ndarray
        The spiral parameter l, uniform in ``spiral_l_range``.
    partner : ndarray of int
        The random agent of the search move.
    """

    r1: np.ndarray
    r2: np.ndarray
    p: np.ndarray
    ell: np.ndarray
    partner: np.ndarray


def sweep_draws(rng: np.random.Generator, n: int, iterations: int,
                spiral_l_range: tuple[float, float]) -> SweepDraws:
    """Draw the random numbers of ``iterations`` sweeps over ``n`` agents, in sweep order.

    Per sweep r1, r2, p, l and the partners, as one sweep uses them: the
    stream, and so a seeded run, does not depend on drawing them all first.
    """
    low, high = float(spiral_l_range[0]), float(spiral_l_range[1])
    uniform = np.empty((iterations, 4 * n))
    partner = np.empty((iterations, n), dtype=np.int64)
    for sweep in range(iterations):
        # rng.random(n) three times and rng.uniform(low, high, n) are 4 n
        # consecutive doubles of the stream (uniform is low + (high - low) u).
        uniform[sweep] = rng.random(4 * n)
        partner[sweep] = rng.integers(0, n, n)
    ell = low + (high - low) * uniform[:, 3 * n:]
    r1, r2, p = (np.ascontiguousarray(uniform[:, k * n:(k + 1) * n]) for k in range(3))
    return SweepDraws(r1, r2, p, ell, partner)


def maximize_woa(evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                 initial: np.ndarray, lower: np.ndarray, upper: np.ndarray, iterations: int,
                 rng: np.random.Generator, spiral_b: float = 1.0,
                 spiral_l_range: tuple[float, float] = (0.0, 1.0)) -> WoaResult:
    """Maximise a fitness over a box with the whale optimisation algorithm.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(X) -> (fitness, feasible)`` for X of shape (N, D):
        fitness (N,) float and feasible (N,) bool. Infeasible agents never
        become the best agent.
    initial : ndarray, shape (N, D)
        Initial population (clipped to the box).
    lower, upper : ndarray, shape (D,)
        Box bounds; ``lower == upper`` fixes a coordinate.
    iterations : int
        N_iter, number of sweeps.
    rng : numpy.random.Generator
        Source of every random number (a seed reproduces a run exactly).
    spiral_b : float
        Spiral constant b of Eq. 21.
    spiral_l_range : (float, float)
        Range of the uniform spiral parameter l.

    Returns
    -------
    WoaResult
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    X = np.clip(np.array(initial, dtype=float, ndmin=2), lower, upper)
    n, dim = X.shape
    fitness, feasible = evaluate(X)
    fitness = np.where(feasible, fitness, -np.inf)
    evaluations = n
    accepted = 0
    best = int(np.argmax(fitness))
    best_x = X[best].copy()
    best_fit = float(fitness[best])
    draws = sweep_draws(rng, n, iterations, spiral_l_range)
    for sweep in range(iterations):
        a = 2.0 - 2.0 * sweep / iterations  # decreases linearly from 2 to 0
        r1, r2, p = draws.r1[sweep], draws.r2[sweep], draws.p[sweep]
        coef_a = (2.0 * a * r1 - a)[:, None]  # Eq. 19
        coef_c = (2.0 * r2)[:, None]  # Eq. 20
        ell = draws.ell[sweep][:, None]
        x_rand = X[draws.partner[sweep]]
        encircle = best_x - coef_a * np.abs(coef_c * best_x - X)  # Eq. 17-18
        search = x_rand - coef_a * np.abs(coef_c * x_rand - X)  # Eq. 22-23
        spiral = (np.abs(best_x - X) * np.exp(spiral_b * ell) * np.cos(2.0 * np.pi * ell)
                  + best_x)  # Eq. 21, second line
        exploit = (np.abs(coef_a) < 1.0)
        candidate = np.where((p < 0.5)[:, None], np.where(exploit, encircle, search), spiral)
        candidate = np.clip(candidate, lower, upper)
        cand_fit, cand_ok = evaluate(candidate)
        evaluations += n
        accepted += int(np.count_nonzero(cand_ok))
        X[cand_ok] = candidate[cand_ok]
        fitness[cand_ok] = cand_fit[cand_ok]
        top = int(np.argmax(fitness))
        if fitness[top] > best_fit:
            best_fit = float(fitness[top])
            best_x = X[top].copy()
    if not np.isfinite(best_fit):
        return WoaResult(WoaStatus.NO_FEASIBLE_AGENT, None, -np.inf, evaluations, accepted)
    best_x.setflags(write=False)
    return WoaResult(WoaStatus.SUCCESS, best_x, best_fit, evaluations, accepted)
