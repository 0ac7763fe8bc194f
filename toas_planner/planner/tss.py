"""TSS baseline: symmetric S-curves under end-effector limits on the TOAS segments.

Paper Section 4: the segments and their boundary speeds come from the VLC
minima (so TSS starts every segment from a speed the joints allow), but
inside a segment only the end-effector ``v_max``, ``a_max``, ``j_max`` apply
-- TSS may violate joint limits there, and the planner reports it rather
than repairing it.
"""

from collections.abc import Callable

import numpy as np

from toas_planner.planner.scheduler import (
    SchedulingProblem, SegmentPlanner, SegmentPlannerFactory, SegmentScheduler, SpeedLimitFn)
from toas_planner.planner.velocity_limit import VelocityLimitCurve
from toas_planner.scurve import plan_symmetric
from toas_planner.scurve.result import SCurveResult


def symmetric_segment_planner(v_max: float, j_max: float
                              ) -> Callable[[SpeedLimitFn, np.ndarray], SegmentPlanner]:
    """Return the ``plan_factory`` of TSS for :func:`schedule_and_repair`.

    Parameters
    ----------
    v_max : float
        End-effector speed limit (m/s).
    j_max : float
        End-effector jerk limit (m/s^3).

    Returns
    -------
    callable
        ``factory(v_lim_fn, boundaries_s) -> plan_segment``; ``v_lim_fn`` is ignored
        inside segments by design.
    """
    def factory(_v_lim_fn: SpeedLimitFn, _boundaries_s: np.ndarray) -> SegmentPlanner:
        def plan_segment(_i: int, length: float, v_start: float, v_end: float, a_acc: float,
                         a_dec: float) -> SCurveResult:
            return plan_symmetric(length, min(v_start, v_max), min(v_end, v_max), v_max,
                                  min(a_acc, a_dec), j_max)
        return plan_segment
    return factory


class TssScheduler(SegmentScheduler):
    """TSS baseline: symmetric S-curves under the end-effector limits on the TOAS segments."""

    name = "tss"
    label = "TSS"
    feasible_by_construction = False
    description = "symmetric S-curves on the VLC segments, end-effector limits only"

    def scheduled_vlc(self, problem: SchedulingProblem) -> VelocityLimitCurve:
        """Return the VLC capped at the end-effector v_max."""
        return problem.vlc.capped(problem.ee_limits.v_max)

    def segment_planner(self, problem: SchedulingProblem) -> SegmentPlannerFactory:
        """Return a symmetric S-curve planner per segment."""
        return symmetric_segment_planner(problem.ee_limits.v_max, problem.ee_limits.j_max)
