"""TOAS searches the joint constraint at the limit; ``toas_paper`` keeps the options' headroom.

``ToasPaperScheduler.constraint_margin`` (None: the search options' own,
``config/woa.yaml`` 0.01) and ``ToasScheduler.constraint_margin`` (0), and
the same for ``samples_per_phase`` (TOAS: ``TOAS_SAMPLES_PER_PHASE``): the
options each method searches with (:meth:`search_options`), that every
search of a plan is given them (the schedules' and those after them), and
on a suite path what TOAS gains by the headroom, every 5 ms sample still
within the limits.
"""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.path.library import load_curve
from toas_planner.path.suite import suite_path
from toas_planner.planner import cruise_split
from toas_planner.planner import toas as toas_module
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.toas import ToasPaperScheduler, ToasScheduler
from toas_planner.scurve.options import AsymmetricOptions, load_options
from toggled_plans import verified_toggled_plans


def _problem(options=None):
    # search_options reads the problem's woa_options alone.
    return SimpleNamespace(woa_options=options)


def _without(options, *names):
    fields = dataclasses.asdict(options)
    for name in names:
        fields.pop(name)
    return fields


def test_toas_searches_without_headroom_on_its_own_samples_and_else_as_configured():
    defaults = load_options()
    assert defaults.constraint_margin == 0.01  # config/woa.yaml
    assert defaults.samples_per_phase == (16, 8, 16, 32, 16, 8, 16)
    got = ToasScheduler().search_options(_problem())
    assert got.constraint_margin == 0.0
    assert got.samples_per_phase == toas_module.TOAS_SAMPLES_PER_PHASE == (6, 3, 6, 12, 6, 3, 6)
    changed = ("constraint_margin", "samples_per_phase")
    assert _without(got, *changed) == _without(defaults, *changed)
    # The same object for the same options: later searches key their own
    # constants on it.
    assert ToasScheduler().search_options(_problem()) is got
    # A caller's options: TOAS replaces their headroom and coarse samples alone.
    given = dataclasses.replace(defaults, constraint_margin=0.05, iterations=4,
                                samples_per_phase=(2, 2, 2, 2, 2, 2, 2))
    mine = ToasScheduler().search_options(_problem(given))
    assert mine.constraint_margin == 0.0 and mine.iterations == 4
    assert mine.samples_per_phase == toas_module.TOAS_SAMPLES_PER_PHASE


def test_toas_paper_keeps_the_options_headroom_and_runs_the_woa_after_seeds():
    defaults = load_options()
    got = ToasPaperScheduler().search_options(_problem())
    assert got.constraint_margin == defaults.constraint_margin
    assert got.samples_per_phase == defaults.samples_per_phase
    assert got.seeded_iterations == got.iterations == defaults.iterations
    assert ToasPaperScheduler().search_options(_problem()) is got
    given = dataclasses.replace(defaults, constraint_margin=0.05)
    assert ToasPaperScheduler().search_options(_problem(given)).constraint_margin == 0.05


def test_options_that_need_no_change_are_returned_as_they_are():
    given = dataclasses.replace(load_options(), constraint_margin=0.0,
                                samples_per_phase=toas_module.TOAS_SAMPLES_PER_PHASE)
    assert ToasScheduler().search_options(_problem(given)) is given


@pytest.mark.integration
def test_on_a_suite_path_toas_is_faster_without_the_headroom_and_within_the_limits(monkeypatch):
    """circle_01 of the path suite: TOAS as it ships against TOAS with the 0.01 headroom.

    Measured (session 23): 11.965 s with the headroom, 11.855 s without
    (max q̈ ratio at the samples 0.450 and 0.501). Both trajectories are
    verified by ``plan()`` at every 5 ms sample (finite differences and
    the analytic rates); the analytic rates are checked here again from the
    returned samples against the limit set itself.
    """
    at_limit, with_headroom = verified_toggled_plans(monkeypatch, "circle_01",
                                                     "constraint_margin", None)
    assert at_limit.trajectory.duration < with_headroom.trajectory.duration - 0.05
    # A second source: the samples' analytic rates against the limit set itself.
    limits = load_joint_limits(suite_path("circle_01").limits)
    tr = at_limit.trajectory
    qd_lim, qdd_lim = np.asarray(limits.velocity), np.asarray(limits.acceleration)
    assert np.all(np.abs(tr.qd) <= qd_lim * (1.0 + 1e-6))
    assert np.all(np.abs(tr.qdd) <= qdd_lim * (1.0 + 1e-6))
    # It runs closer to them than with the headroom (it is what the time was spent on).
    assert (at_limit.diagnostics.max_acceleration_ratio
            >= with_headroom.diagnostics.max_acceleration_ratio)


def _recording(monkeypatch, module, name, seen):
    """Replace ``module.name`` by a wrapper that records every AsymmetricOptions it is given."""
    original = getattr(module, name)

    def wrapper(*args, **kwargs):
        found = [a for a in (*args, *kwargs.values()) if isinstance(a, AsymmetricOptions)]
        seen.setdefault(name, []).extend(found)
        return original(*args, **kwargs)
    monkeypatch.setattr(module, name, wrapper)


@pytest.mark.integration
@pytest.mark.parametrize("method, margin, samples", [
    ("toas", 0.0, (6, 3, 6, 12, 6, 3, 6)), ("toas_paper", 0.01, (16, 8, 16, 32, 16, 8, 16))])
def test_every_search_of_a_plan_runs_with_its_method_s_headroom(monkeypatch, method, margin,
                                                                samples):
    """The diamond: every search a plan runs, in the schedules and after them, sees the margin.

    The searches of the schedules (and their back-off probes), and those of
    TOAS's refinement after them (:meth:`ToasScheduler.sloped`: cruise
    splits, merges, sloped plateaus and one-block profiles), are each
    given the options they search with; recorded at the functions the
    planner calls, every one must carry the method's headroom
    (``config/woa.yaml``'s 0.01 for ``toas_paper``, 0 for TOAS) and coarse
    sample plan (``config/woa.yaml``'s for ``toas_paper``,
    ``TOAS_SAMPLES_PER_PHASE`` for TOAS), so a stage that read the
    configured options itself would fail here.
    """
    seen: dict[str, list[AsymmetricOptions]] = {}
    hooks = [(toas_module, "plan_asymmetric"), (toas_module, "probe_seeds"),
             (toas_module, "slope_plateaus"), (toas_module, "sloped_one_block"),
             (toas_module, "merge_segments"), (toas_module, "split_cruise"),
             (cruise_split, "plan_asymmetric")]
    for module, name in hooks:
        _recording(monkeypatch, module, name, seen)
    result = plan(PlanRequest(curve=load_curve("diamond"), method=method, limits="simulation"))
    assert result.status is PlanStatus.SUCCESS, result.message
    assert seen.get("plan_asymmetric"), "no search was recorded"
    if method == "toas":
        # Every stage ran on the diamond (else this test would not see it).
        assert {name for name, got in seen.items() if got} >= {
            "plan_asymmetric", "probe_seeds", "slope_plateaus", "sloped_one_block",
            "merge_segments", "split_cruise"}
    margins = {name: sorted({o.constraint_margin for o in got}) for name, got in seen.items()}
    assert all(m == [margin] for m in margins.values() if m), margins
    plans = {name: sorted({o.samples_per_phase for o in got}) for name, got in seen.items()}
    assert all(p == [samples] for p in plans.values() if p), plans
    if method == "toas_paper":
        assert all(o.seeded_iterations == o.iterations for o in seen["plan_asymmetric"])
