"""TOAS searches the joint constraint at the limit; ``toas_paper`` keeps the options' headroom.

``ToasPaperScheduler.constraint_margin`` (None: the search options' own,
``config/woa.yaml`` 0.01) and ``ToasScheduler.constraint_margin`` (0): the
options each method searches with (:meth:`search_options`), and on a suite
path what TOAS gains by it, every 5 ms sample still within the limits.
"""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.path.suite import suite_path
from toas_planner.planner.toas import ToasPaperScheduler, ToasScheduler
from toas_planner.scurve.options import load_options
from toggled_plans import verified_toggled_plans


def _problem(options=None):
    # search_options reads the problem's woa_options alone.
    return SimpleNamespace(woa_options=options)


def _without(options, *names):
    fields = dataclasses.asdict(options)
    for name in names:
        fields.pop(name)
    return fields


def test_toas_searches_without_headroom_and_everything_else_as_configured():
    defaults = load_options()
    assert defaults.constraint_margin == 0.01  # config/woa.yaml
    got = ToasScheduler().search_options(_problem())
    assert got.constraint_margin == 0.0
    assert _without(got, "constraint_margin") == _without(defaults, "constraint_margin")
    # The same object for the same options: later searches key their own
    # constants on it.
    assert ToasScheduler().search_options(_problem()) is got
    # A caller's options: TOAS replaces their headroom alone.
    given = dataclasses.replace(defaults, constraint_margin=0.05, iterations=4)
    mine = ToasScheduler().search_options(_problem(given))
    assert mine.constraint_margin == 0.0 and mine.iterations == 4


def test_toas_paper_keeps_the_options_headroom_and_runs_the_woa_after_seeds():
    defaults = load_options()
    got = ToasPaperScheduler().search_options(_problem())
    assert got.constraint_margin == defaults.constraint_margin
    assert got.seeded_iterations == got.iterations == defaults.iterations
    assert ToasPaperScheduler().search_options(_problem()) is got
    given = dataclasses.replace(defaults, constraint_margin=0.05)
    assert ToasPaperScheduler().search_options(_problem(given)).constraint_margin == 0.05


def test_options_that_need_no_change_are_returned_as_they_are():
    given = dataclasses.replace(load_options(), constraint_margin=0.0)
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
