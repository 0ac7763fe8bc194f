"""A suite path planned by TOAS as configured and again with one scheduler attribute changed.

Several tests measure what one of TOAS's departures buys on a suite path:
they plan it, change one ``ToasScheduler`` attribute (through pytest's
``monkeypatch``, undone after the test) and plan it again; both plans must
succeed and pass ``plan()``'s verification at every 5 ms sample.
"""

from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, PlanResult, PlanStatus, plan
from toas_planner.planner.toas import ToasScheduler


def verified_toggled_plans(monkeypatch, name: str, attribute: str,
                           value) -> tuple[PlanResult, PlanResult]:
    """Return TOAS's plans of suite path ``name``, then with ``ToasScheduler.<attribute> = value``.

    Both are asserted successful and verified (finite differences and the
    analytic rates at every 5 ms sample); the attribute stays changed for
    the rest of the test (``monkeypatch`` undoes it).
    """
    case = suite_path(name)
    request = PlanRequest(curve=case.curve, method="toas", limits=case.limits)
    before = plan(request)
    monkeypatch.setattr(ToasScheduler, attribute, value)
    after = plan(request)
    for result in (before, after):
        assert result.status is PlanStatus.SUCCESS, result.message
        assert result.diagnostics.verification is not None
        assert result.diagnostics.verification.ok
    return before, after
