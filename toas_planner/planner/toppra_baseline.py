"""TOPP-RA on the same joint path: the jerk-unlimited time-optimal lower bound.

Comparison only. The joint path ``q(s)`` (exact q', q'' from the CLIK
interpolant) is augmented with a tenth coordinate equal to ``s`` itself, so
toppra's own joint acceleration constraint on that coordinate is
``|sdd| <= a_max`` (and its velocity constraint a path-speed cap when the
request keeps ``v_max`` hard). Constraints use the Interpolation
discretisation on a dense uniform grid, and the ConstAccel parametriser
turns the grid speeds into ``s(t)``. The 5 ms samples are then mapped to
joints through the same ``q(s)`` and verified like every other method.
"""

import functools
from dataclasses import dataclass
from typing import Optional

import numpy as np
import numpy.typing as npt

from toas_planner.arrays import readonly
from toas_planner.kinematics.joint_limits import JointLimits
from toas_planner.kinematics.joint_path import JointPath

from toas_planner.planner.sampling import PathMotion
from toas_planner.planner.scheduler import SchedulingProblem, WholePathScheduler

#: Path-speed bound standing in for "no bound" on the augmented coordinate (m/s).
_NO_SPEED_BOUND = 1e3


@functools.lru_cache(maxsize=1)
def _augmented_path_type() -> type:
    """Return the ``_AugmentedJointPath`` class, importing toppra on first use.

    toppra imports matplotlib.pyplot when it loads (about 2 s); every
    process that imports the method registry (the CLI, the nodes, the
    planning worker) would pay that even when it never plans TOPP-RA.
    """
    import toppra.interpolator

    class _AugmentedJointPath(toppra.interpolator.AbstractGeometricPath):
        """``(q(s), s)``: the joint path with arc length appended as a coordinate."""

        def __init__(self, joint_path: JointPath, length: float) -> None:
            self._jp = joint_path
            self._length = float(length)

        def __call__(self, path_positions: npt.ArrayLike, order: int = 0) -> np.ndarray:
            s = np.clip(np.asarray(path_positions, dtype=float), 0.0, self._length)
            scalar = s.ndim == 0
            s1 = np.atleast_1d(s)
            q = np.asarray(self._jp.q(s1, order), dtype=float)
            extra = s1 if order == 0 else (np.ones_like(s1) if order == 1
                                           else np.zeros_like(s1))
            out = np.column_stack([q, extra])
            return out[0] if scalar else out

        @property
        def dof(self) -> int:
            return self._jp.n_joints + 1

        @property
        def path_interval(self) -> np.ndarray:
            return np.array([0.0, self._length])

    return _AugmentedJointPath


@dataclass(frozen=True)
class ToppraResult:
    """Outcome of :func:`plan_toppra`.

    Attributes
    ----------
    ok : bool
    message : str
    motion : PathMotion or None
        ``s(t)``, ``sd``, ``sdd`` every ``ts``.
    duration : float or None
        Continuous duration of the parametrisation (s).
    gridpoints : int
    """

    ok: bool
    message: str
    motion: Optional[PathMotion] = None
    duration: Optional[float] = None
    gridpoints: int = 0


def plan_toppra(joint_path: JointPath, length: float, limits: JointLimits, a_max: float,
                ts: float, v_start: float = 0.0, v_end: float = 0.0, v_cap: float | None = None,
                grid_m: float = 5e-4) -> ToppraResult:
    """Time-optimal parametrisation without a jerk limit.

    Parameters
    ----------
    joint_path : JointPath
    length : float
        Path arc length (m).
    limits : JointLimits
        Joint velocity (rad/s) and acceleration (rad/s^2) limits.
    a_max : float
        Path acceleration bound (m/s^2).
    ts : float
        Output sampling period (s).
    v_start, v_end : float, optional
        Path speed at the ends (m/s).
    v_cap : float, optional
        Hard path-speed cap (m/s); none by default.
    grid_m : float, optional
        Grid spacing (m).

    Returns
    -------
    ToppraResult
    """
    import toppra.algorithm
    import toppra.constraint

    n = joint_path.n_joints
    path = _augmented_path_type()(joint_path, length)
    vel = np.asarray(limits.velocity, dtype=float)
    acc = np.asarray(limits.acceleration, dtype=float)
    s_cap = _NO_SPEED_BOUND if v_cap is None else float(v_cap)
    vlim = np.column_stack([-np.append(vel, s_cap), np.append(vel, s_cap)])
    alim = np.column_stack([-np.append(acc, a_max), np.append(acc, a_max)])
    constraints = [
        toppra.constraint.JointVelocityConstraint(vlim),
        toppra.constraint.JointAccelerationConstraint(
            alim, discretization_scheme=toppra.constraint.DiscretizationType.Interpolation),
    ]
    n_grid = max(int(np.ceil(length / grid_m)) + 1, 3)
    grid = np.linspace(0.0, length, n_grid)
    algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid,
                                   parametrizer="ParametrizeConstAccel")
    traj = algo.compute_trajectory(v_start, v_end)
    if traj is None:
        # (Not "(infeasible)": the plan's status, put in front of the message.)
        return ToppraResult(False, "toppra found no parametrisation",
                            gridpoints=n_grid)
    duration = float(traj.duration)
    steps = int(np.ceil(duration / ts - 1e-9))
    t = np.arange(steps + 1) * ts
    tc = np.minimum(t, duration)
    s = np.clip(np.asarray(traj(tc, 0))[:, n], 0.0, length)
    sd = np.asarray(traj(tc, 1))[:, n]
    sdd = np.asarray(traj(tc, 2))[:, n]
    sdd[t > duration] = 0.0
    motion = PathMotion(readonly(t), readonly(s), readonly(sd), readonly(sdd),
                        readonly(np.zeros(t.size), dtype=int), readonly([0.0, duration]),
                        float(ts))
    return ToppraResult(True, "", motion, duration, n_grid)


class ToppraScheduler(WholePathScheduler):
    """TOPP-RA (comparison only): the jerk-unlimited time-optimal parametrisation."""

    name = "toppra"
    label = "TOPP-RA"
    feasible_by_construction = False
    description = "TOPP-RA, no jerk limit (comparison; verified at 5 ms like every method)"

    def plan_motion(self, problem: SchedulingProblem) -> tuple[PathMotion | None, str]:
        """Run TOPP-RA on q(s) with |sdd| <= a_max (and v_max when capped)."""
        ee = problem.ee_limits
        result = plan_toppra(problem.joint_path, problem.path_length, problem.limits, ee.a_max,
                             problem.ts, problem.v_start, problem.v_end,
                             ee.v_max if problem.v_max_hard_cap else None)
        return (result.motion, "") if result.ok else (None, result.message)
