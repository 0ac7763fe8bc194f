"""The cheaper questions a schedule asks of a segment planner, beside "plan this".

A :data:`~toas_planner.planner.scheduler.SegmentPlanner` plans one segment.
The repairs and the raises often need less than its plan:

- :func:`plannable_of`: *could* the segment be planned at these speeds?
  (the local back-off search asks this of every speed it tries);
- :func:`planned_below_of`: the plan, but only where it is shorter than a
  bound (the raise keeps a replanned pair only where it is faster, and
  TOAS's mix takes the paper's segment of a stretch only where that is
  faster than the split's segments).

A planner answers them itself where it has a cheaper way (TOAS's
:class:`~toas_planner.planner.toas.SegmentSearch` has both attributes);
for any other planner the answer comes from its plan.
"""

from typing import TYPE_CHECKING, Callable, Optional

if TYPE_CHECKING:  # scheduler imports repair, which imports boundary_raise, which imports this
    from toas_planner.planner.scheduler import SegmentPlanner, SegmentResult

#: ``plannable(i, L, v_start, v_end, a_acc, a_dec) -> bool``, arguments as a
#: :data:`~toas_planner.planner.scheduler.SegmentPlanner`'s.
Plannable = Callable[[int, float, float, float, float, float], bool]

#: ``plan_below(i, L, v_start, v_end, a_acc, a_dec, below) -> SegmentResult | None``:
#: the plan where it succeeds with a profile shorter than ``below`` (s),
#: else None.
PlannedBelow = Callable[[int, float, float, float, float, float, float],
                        "Optional[SegmentResult]"]


def plannable_of(plan_segment: "SegmentPlanner") -> Plannable:
    """Return ``plannable(i, L, v_start, v_end, a_acc, a_dec) -> bool`` of a segment planner.

    The planner's own cheaper answer where it has one (TOAS:
    :class:`~toas_planner.planner.toas.SegmentSearch`), else whether its
    plan succeeds.
    """
    own = getattr(plan_segment, "plannable", None)
    if own is not None:
        return own

    def plannable(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                  a_dec: float) -> bool:
        return plan_segment(i, length, v_start, v_end, a_acc, a_dec).ok
    return plannable


def planned_below_of(plan_segment: "SegmentPlanner") -> PlannedBelow:
    """Return ``plan_below(i, L, v_start, v_end, a_acc, a_dec, below)`` of a segment planner.

    The planner's own where it has one (TOAS:
    :attr:`~toas_planner.planner.toas.SegmentSearch.plan_below`, whose
    search may stop early where its candidates are all too long: see
    ``plan_asymmetric``'s ``below``), else its plan, returned where it
    succeeds in less than ``below`` (s).
    """
    own = getattr(plan_segment, "plan_below", None)
    if own is not None:
        return own

    def plan_below(i: int, length: float, v_start: float, v_end: float, a_acc: float,
                   a_dec: float, below: float) -> "Optional[SegmentResult]":
        result = plan_segment(i, length, v_start, v_end, a_acc, a_dec)
        return result if shorter(result, below) else None
    return plan_below


def shorter(result: "Optional[SegmentResult]", below: float) -> bool:
    """Whether ``result`` succeeded with a profile shorter than ``below`` (s)."""
    return (result is not None and result.ok and result.profile is not None
            and result.profile.duration < below)
