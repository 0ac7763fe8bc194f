"""The registry of velocity-scheduling methods: one line per method.

Every list of method names -- request validation, the node, the CLI's
choices, figure order, the ``PlanTrajectory.srv`` comment (checked by a
test) -- is derived from :data:`METHODS`. A new method is one module with a
:class:`~toas_planner.planner.scheduler.Scheduler` subclass plus one line
below.
"""

from types import MappingProxyType
from typing import Mapping, Tuple

from toas_planner.planner.bla import BlaScheduler
from toas_planner.planner.optimal import OptimalScheduler
from toas_planner.planner.scheduler import Scheduler
from toas_planner.planner.tmp import TmpScheduler
from toas_planner.planner.toas import ToasPaperScheduler, ToasScheduler
from toas_planner.planner.toppra_baseline import ToppraScheduler
from toas_planner.planner.tss import TssScheduler

#: Method name -> scheduler, in the order tables and figures show them.
METHODS: Mapping[str, Scheduler] = MappingProxyType({s.name: s for s in (
    ToasScheduler(),
    ToasPaperScheduler(),
    BlaScheduler(),
    TssScheduler(),
    TmpScheduler(),
    OptimalScheduler(),
    ToppraScheduler(),
)})


def method_names() -> Tuple[str, ...]:
    """Every registered method name, in registry order."""
    return tuple(METHODS)


def executable_method_names() -> Tuple[str, ...]:
    """Methods whose successful plans are guaranteed within the joint limits."""
    return tuple(name for name, s in METHODS.items() if s.feasible_by_construction)
