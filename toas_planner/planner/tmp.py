"""TMP baseline: the trial motion profile itself, executed as planned.

The trial profile (:mod:`toas_planner.planner.trial_profile`) is planned for
every method, since the paper's VLC is derived from its joint samples; as a
method it is the paper's "TMP" baseline: one S-curve under the end-effector
limits only, with joint-limit violations reported, not repaired.
"""

from toas_planner.planner.sampling import PathMotion
from toas_planner.planner.scheduler import SchedulingProblem, WholePathScheduler


class TmpScheduler(WholePathScheduler):
    """TMP: one symmetric S-curve over the whole path, end-effector limits only."""

    name = "tmp"
    label = "TMP"
    feasible_by_construction = False
    description = "the trial motion profile: one S-curve, end-effector limits only"

    def plan_motion(self, problem: SchedulingProblem) -> tuple[PathMotion | None, str]:
        """Return the trial profile's samples (already planned by the planner)."""
        return problem.trial.motion, ""
