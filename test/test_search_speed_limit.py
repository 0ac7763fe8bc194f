"""TOAS's segment searches under the VLC's velocity part (``toas.search_speed_limit``).

The relaxed limit is compared with a per-sample reference on a VLC built
from seeded joint-path derivatives; an integration test on a generated
suite path checks that the planner then passes above the VLC where the
optimum does (accelerating, the joints within their limits at every 5 ms
sample) and is faster for it.
"""

import numpy as np
import pytest

from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.toas import ToasPaperScheduler, ToasScheduler, search_speed_limit
from toas_planner.planner.velocity_limit import geometric_vlc
from toas_planner.scurve.tables import InterpolatedSpeedLimit


def _vlc(seed):
    rng = np.random.default_rng([20261217, seed])
    n, k = 4, int(rng.integers(5, 300))
    s = np.sort(rng.uniform(0.0, 1.0, k))
    s = np.unique(s)
    q1 = rng.normal(0.0, 1.0, (s.size, n))
    q2 = rng.normal(0.0, 20.0, (s.size, n))
    return geometric_vlc(s, q1, q2, np.full(n, 1.5), np.full(n, 3.0)), rng


@pytest.mark.parametrize("seed", range(12))
def test_the_relaxed_limit_is_the_velocity_part_where_no_cap_holds_the_vlc(seed):
    vlc, rng = _vlc(seed)
    caps = np.where(rng.uniform(size=vlc.s.size) < 0.3, rng.uniform(0.0, 2.0, vlc.s.size),
                    np.inf)
    v = np.minimum(vlc.v_lim, caps)
    v_max = float(rng.uniform(0.2, 3.0)) if seed % 2 else None
    got = search_speed_limit(vlc, InterpolatedSpeedLimit(vlc.s, v), v_max)
    assert isinstance(got, InterpolatedSpeedLimit)
    expected = []
    for i in range(vlc.s.size):  # sample by sample
        value = v[i] if v[i] < vlc.v_lim[i] else max(vlc.velocity_bound[i], v[i])
        expected.append(value if v_max is None else min(value, v_max))
    np.testing.assert_array_equal(got(vlc.s), expected)
    if v_max is None:
        assert np.all(got(vlc.s) >= v)
    assert np.all(got(vlc.s) <= np.maximum(vlc.velocity_bound, v))


def test_a_limit_on_another_grid_or_shifted_is_returned_as_it_is():
    vlc, _ = _vlc(0)
    other = InterpolatedSpeedLimit(vlc.s[:-1], vlc.v_lim[:-1])
    assert search_speed_limit(vlc, other) is other
    shifted = InterpolatedSpeedLimit(vlc.s, vlc.v_lim).shifted(0.1)
    assert search_speed_limit(vlc, shifted) is shifted

    def plain(x):
        return np.interp(x, vlc.s, vlc.v_lim)
    assert search_speed_limit(vlc, plain) is plain


def test_only_toas_relaxes_its_search_limit():
    assert ToasScheduler.relax_search_limit
    assert not ToasPaperScheduler.relax_search_limit


@pytest.mark.integration
def test_toas_on_a_suite_path_passes_above_the_vlc_and_is_faster(monkeypatch):
    """random_18 of the path suite: TOAS's searches under the velocity part against the VLC.

    Measured: 5.690 s under the VLC, 5.620 s relaxed, at most 1.062 times
    the VLC (the optimum: 5.265 s).
    """
    case = suite_path("random_18")
    request = PlanRequest(curve=case.curve, method="toas", limits=case.limits)
    relaxed = plan(request)
    monkeypatch.setattr(ToasScheduler, "relax_search_limit", False)
    under_vlc = plan(request)
    for result in (relaxed, under_vlc):
        assert result.status is PlanStatus.SUCCESS, result.message
        # plan() verified every 5 ms sample (finite differences and analytic rates).
        assert result.diagnostics.verification is not None
        assert result.diagnostics.verification.ok
    assert relaxed.trajectory.duration < under_vlc.trajectory.duration - 0.05
    # It passes above the VLC, where the path accelerates or brakes.
    traj, diag = relaxed.trajectory, relaxed.diagnostics
    v_lim = np.interp(traj.s, diag.vlc_s, diag.vlc_v)
    above = traj.sd > v_lim * (1.0 + 1e-3)
    assert above.any()
    assert np.all(np.abs(traj.sdd[above]) > 0.0)
    assert not np.any(under_vlc.trajectory.sd > np.interp(
        under_vlc.trajectory.s, under_vlc.diagnostics.vlc_s,
        under_vlc.diagnostics.vlc_v) * (1.0 + 1e-3))
