"""TOAS's segment searches under the VLC's velocity part (``toas.velocity_part``).

The relaxed limit is compared with the joint velocity limits over the
seeded joint-path derivatives the VLC was built from; the repair loop's
caps are checked to hold the searches above the VLC too; an integration test on a generated
suite path checks that the planner then passes above the VLC where the
optimum does (accelerating, the joints within their limits at every 5 ms
sample) and is faster for it.
"""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.planner_config import load_planner_defaults
from toas_planner.planner.toas import ToasPaperScheduler, ToasScheduler, velocity_part
from toas_planner.planner.velocity_limit import VLC_CEILING_MPS, geometric_vlc
from toas_planner.scurve.options import load_options
from toggled_plans import verified_toggled_plans


def _derivatives(seed):
    rng = np.random.default_rng([20261217, seed])
    n, k = 4, int(rng.integers(5, 300))
    s = np.unique(rng.uniform(0.0, 1.0, k))
    q1 = rng.normal(0.0, 1.0, (s.size, n))
    q2 = rng.normal(0.0, 20.0, (s.size, n))
    return q1, q2, s, rng


def _vlc(seed):
    q1, q2, s, rng = _derivatives(seed)
    return geometric_vlc(s, q1, q2, np.full(q1.shape[1], 1.5), np.full(q1.shape[1], 3.0)), rng


@pytest.mark.parametrize("seed", range(12))
def test_the_search_limit_is_the_velocity_part_and_never_below_the_vlc(seed):
    vlc, rng = _vlc(seed)
    v_max = float(rng.uniform(0.2, 3.0)) if seed % 2 else None
    if v_max is not None:
        vlc = vlc.capped(v_max)  # as plan() caps it for v_max_hard_cap
    got = velocity_part(vlc, v_max)
    assert got.shape == vlc.s.shape and not got.flags.writeable
    # Joint by joint, from the joint path's q' (a second computation of the part).
    q1 = _derivatives(seed)[0]
    per_joint = np.min(1.5 / np.abs(q1), axis=1)
    reference = np.maximum(np.minimum(per_joint, VLC_CEILING_MPS), vlc.v_lim)
    if v_max is not None:
        reference = np.minimum(reference, v_max)
        assert np.all(got <= v_max)
    np.testing.assert_allclose(got, reference, rtol=1e-15, atol=0.0)
    assert np.all(got >= vlc.v_lim)
    # Somewhere the acceleration part binds the VLC, and the search limit is above it.
    assert np.any(got > vlc.v_lim * 1.01)


def test_the_trial_vlc_is_not_relaxed():
    vlc, _ = _vlc(0)
    trial = dataclasses.replace(vlc, kind="trial")
    assert velocity_part(trial) is None


def test_a_repair_cap_above_the_vlc_holds_the_searches(monkeypatch):
    """schedule_and_repair: the searches' limit is the velocity part under the repairs' caps.

    A cap between the VLC and the velocity part (a violation where a profile
    passed above the VLC) must hold the next schedule's searches: it is
    invisible in ``min(VLC, caps)``.
    """
    from toas_planner.planner import repair

    vlc, _ = _vlc(3)
    part = velocity_part(vlc)
    seen = []

    class Caps:
        def __init__(self, s, boundaries):
            self.grid = np.where(part > vlc.v_lim * 1.01, 0.5 * (part + vlc.v_lim), np.inf)
            self.boundary = np.full(boundaries.size, np.inf)

    monkeypatch.setattr(repair, "_SpeedCaps", Caps)

    def factory(v_lim_fn, boundaries_s):
        seen.append(np.asarray(v_lim_fn.v).copy())
        raise _Stop

    problem = repair.ScheduleProblem(
        1.0, np.array([0.0, 1.0]), vlc, None, SimpleNamespace(acceleration=[], names=()),
        0.0, 0.0, 1.0, 10.0, 0.005, search_v_lim=part)
    with pytest.raises(_Stop):
        repair.schedule_and_repair(problem, factory, 0)
    caps = Caps(None, np.array([0.0, 1.0])).grid
    np.testing.assert_array_equal(seen[0], np.minimum(part, caps))
    assert np.any(seen[0] < part) and np.all(seen[0] >= vlc.v_lim)


class _Stop(Exception):
    """Raised by a stand-in factory once it has seen its limit."""


def test_only_toas_relaxes_its_search_limit():
    assert ToasScheduler.relax_search_limit
    assert not ToasPaperScheduler.relax_search_limit


@pytest.mark.integration
def test_a_hard_v_max_holds_the_relaxed_searches():
    """random_18 with ``v_max_hard_cap`` under a v_max below its unrelaxed plan's peak."""
    case = suite_path("random_18")
    free = plan(PlanRequest(curve=case.curve, method="toas", limits=case.limits))
    assert free.status is PlanStatus.SUCCESS, free.message
    v_max = 0.8 * float(np.max(free.trajectory.sd))
    ee = dataclasses.replace(load_planner_defaults().end_effector[case.limits], v_max=v_max)
    capped = plan(PlanRequest(curve=case.curve, method="toas", limits=case.limits,
                              ee_limits=ee, v_max_hard_cap=True))
    assert capped.status is PlanStatus.SUCCESS, capped.message
    assert np.max(capped.trajectory.sd) <= v_max * (1.0 + 1e-9)


@pytest.mark.integration
def test_toas_on_a_suite_path_passes_above_the_vlc_and_is_faster(monkeypatch):
    """random_18 of the path suite: TOAS's searches under the velocity part against the VLC.

    Measured: 5.690 s under the VLC, 5.620 s relaxed, at most 1.062 times
    the VLC (the optimum: 5.265 s); with the searches' first headroom
    (``ToasScheduler.constraint_margin`` None: the options' 0.01), as it was
    measured. At the limit: 5.675 s under the VLC, 5.665 s relaxed (its
    raise is dropped there: the raised schedule breaks a limit at a sample).
    Since TOAS's searches check their candidates first at
    ``TOAS_SAMPLES_PER_PHASE`` (session 25): 5.695 s under the VLC, at most
    1.0055 times it, and 5.625 s relaxed, at most 1.0203 times it.

    Under the VLC a profile stays under it up to the dense checks' sampling
    of the limit: they read the (piecewise linear) limit at samples at most
    ``verify_dx`` (25 um) apart, and at a V-shaped minimum on one of its
    nodes the limit between two samples is lower than at both. random_18's
    VLC falls to 0.0852 m/s at s = 22.48 mm from 0.105 and 0.099 m/s 0.25 mm
    either side (about 1 % in 12.5 um), and a sloped plateau of a cruise
    split's part passes that node at 1.0063 times it (its 5 ms sample nearest
    at 1.0055). So each sample is held to the highest the limit reaches
    within ``verify_dx`` of it (under the VLC at most 0.9845 of that, relaxed
    up to 1.0072), and the relaxed plan must pass above that somewhere.
    """
    monkeypatch.setattr(ToasScheduler, "constraint_margin", None)
    relaxed, under_vlc = verified_toggled_plans(monkeypatch, "random_18", "relax_search_limit",
                                                False)
    assert relaxed.trajectory.duration < under_vlc.trajectory.duration - 0.05
    reach = load_options().verify_dx
    # It passes above the VLC, where the path accelerates or brakes.
    traj, diag = relaxed.trajectory, relaxed.diagnostics
    above = traj.sd > _limit_near(traj.s, diag.vlc_s, diag.vlc_v, reach) * (1.0 + 1e-3)
    assert above.any()
    assert np.all(np.abs(traj.sdd[above]) > 0.0)
    traj, diag = under_vlc.trajectory, under_vlc.diagnostics
    assert not np.any(traj.sd > _limit_near(traj.s, diag.vlc_s, diag.vlc_v, reach)
                      * (1.0 + 1e-3))


def _limit_near(s, nodes_s, nodes_v, reach):
    """The largest value of the piecewise linear limit within ``reach`` (m) of each ``s``.

    The ends of ``[s - reach, s + reach]`` by interpolation and every node
    inside it (a linear piece takes its largest value at an end).
    """
    s = np.asarray(s, dtype=float)
    out = np.maximum(np.interp(s - reach, nodes_s, nodes_v),
                     np.interp(s + reach, nodes_s, nodes_v))
    first = np.searchsorted(nodes_s, s - reach, side="right")
    last = np.searchsorted(nodes_s, s + reach, side="left")
    for k in np.flatnonzero(last > first):
        out[k] = max(out[k], float(np.max(nodes_v[first[k]:last[k]])))
    return out
