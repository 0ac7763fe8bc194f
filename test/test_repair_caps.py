"""The repair's speed caps: no plateau next to a boundary, widths from the speed, not a floor.

A near-cusp of the generated path suite (near_cusp_02) failed TOAS because
a violation at the near-cusp, at 0.44 mm/s, was capped over +-2 mm (a fixed
floor of the cap's width; 10 s of travel there): a plateau at the boundary
speed reaching into both neighbouring segments, which no single-peak
S-curve can follow, so every reschedule failed. These tests pin the
properties that rule that out, on seeded random grids and violations.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.kinematics.joint_path import JointPath
from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.repair import (CAP_HALF_WIDTH_S, REPAIR_MARGIN, _SpeedCaps,
                                         _curvature_spread)
from toas_planner.planner.segmentation import subdivide
from toas_planner.planner.boundary_scan import speed_change_distance


def _random_case(rng):
    # A non-uniform grid (refined somewhere, like the IK's nodes next to a
    # near-cusp), a few interior boundaries on it, a violation anywhere, at
    # speeds from a near-stop to fast.
    coarse = np.sort(rng.uniform(0.0, 0.5, rng.integers(50, 400)))
    centre = rng.uniform(0.05, 0.45)
    fine = centre + rng.uniform(-1e-3, 1e-3, rng.integers(0, 200))
    s = np.unique(np.concatenate([[0.0, 0.5], coarse, fine]))
    boundaries = np.concatenate([[0.0], np.sort(rng.choice(s[1:-1], rng.integers(1, 6),
                                                           replace=False)), [0.5]])
    s_k = float(rng.choice([rng.uniform(0.0, 0.5), rng.choice(boundaries[1:-1]) +
                            rng.normal(0.0, 1e-5)]))
    v_k = float(10.0 ** rng.uniform(-4.0, -0.5))
    return s, boundaries, float(np.clip(s_k, 0.0, 0.5)), v_k


@pytest.mark.parametrize("seed", range(200))
def test_a_cap_is_as_wide_as_the_speed_needs_and_never_a_plateau_at_a_boundary(seed):
    rng = np.random.default_rng([20261215, seed])
    s, boundaries, s_k, v_k = _random_case(rng)
    caps = _SpeedCaps(s, boundaries)
    v_cap = 0.9 * v_k
    caps.apply(s_k, v_cap, v_k)
    k = int(np.clip(np.searchsorted(s, s_k), 1, s.size - 1))
    half = max(CAP_HALF_WIDTH_S * v_k, s_k - s[k - 1], s[k] - s_k)
    interior = boundaries[1:-1]
    capped = np.flatnonzero(np.isfinite(caps.grid))
    if np.any(np.abs(interior - s_k) <= half):
        # Next to a boundary: the boundary's speed is capped, the limit is not.
        assert capped.size == 0
        assert np.nanmin(caps.boundary) == v_cap
        assert np.isinf(caps.boundary[0]) and np.isinf(caps.boundary[-1])
    else:
        assert np.all(np.isinf(caps.boundary))
        # The grid nodes on both sides of the violation are capped (so the
        # interpolated limit there is), and nothing further than the distance
        # travelled in CAP_HALF_WIDTH_S at the violating speed, or than those nodes.
        assert {k - 1, k} <= set(capped.tolist())
        assert np.all(np.abs(s[capped] - s_k) <= half)
        assert np.all(caps.grid[capped] == v_cap)
        # No capped stretch reaches a boundary: it could not be followed.
        assert not np.any(np.abs(interior[:, None] - s[capped][None, :]) < 1e-15)


@pytest.mark.integration
def test_the_generated_near_cusp_that_failed_now_plans_within_the_limits():
    # near_cusp_02 of the seeded suite: a cubic with three control points
    # spread over 0.1 mm (generated, not a file).
    path = suite_path("near_cusp_02")
    r = plan(PlanRequest(curve=path.curve, method="toas", limits=path.limits))
    assert r.status is PlanStatus.SUCCESS, r.message
    assert r.diagnostics.violations == 0
    assert r.diagnostics.repair_iterations <= 3


@pytest.mark.parametrize("seed", range(50))
def test_subdivide_keeps_the_boundaries_and_splits_only_where_the_limit_changed(seed):
    rng = np.random.default_rng([20261216, seed])
    s = np.linspace(0.0, rng.uniform(0.05, 2.0), rng.integers(100, 2000))
    phases = rng.uniform(0, 2 * np.pi, 3)
    v = 0.05 + 0.04 * sum(np.sin(f * s / s[-1] * np.pi * 2 + p) / f
                          for f, p in zip((1, 3, 7), phases)) ** 2
    keep = np.concatenate([[0.0], np.sort(rng.choice(s[1:-1], 3, replace=False)), [s[-1]]])
    ratio, a_max, j_max = 0.1, rng.uniform(0.05, 1.0), rng.uniform(0.1, 10.0)
    b = subdivide(s, v, keep, ratio, a_max, j_max)
    assert np.all(np.diff(b) > 0.0) and set(keep) <= set(b)
    for left, right in zip(b[:-1], b[1:]):
        if right in keep:
            continue
        # An added boundary: the limit changed by more than the ratio since
        # the previous one, and that change fits in the distance.
        piece = v[(s >= left) & (s <= right)]
        v_here = float(np.interp(right, s, v))
        assert piece.max() > (1 + ratio) * v_here or v_here > (1 + ratio) * piece.min()
        ref = piece.max() if piece.max() > (1 + ratio) * v_here else piece.min()
        assert right - left >= speed_change_distance(ref, v_here, a_max, j_max)


def _boundary_case():
    s = np.linspace(0.0, 0.5, 501)
    boundaries = np.array([0.0, 0.2, 0.35, 0.5])
    return _SpeedCaps(s, boundaries)


def test_a_boundary_capped_by_a_later_pass_gets_the_extra_margin_once_per_pass():
    caps = _boundary_case()
    # First pass: two violations at the same boundary; the cap is the lower
    # one, with no extra margin (the boundary had not been capped before).
    caps.apply(0.2, 0.10, 0.11)
    caps.apply(0.2 + 1e-4, 0.09, 0.11)
    caps.end_pass()
    assert caps.boundary[1] == 0.09
    assert caps.boundary_passes.tolist() == [0, 1, 0, 0]
    # Second pass: the speed-term cap 0.088 is lowered by one more margin.
    caps.apply(0.2, 0.088, 0.09)
    caps.apply(0.2, 0.0885, 0.09)
    caps.end_pass()
    assert caps.boundary[1] == pytest.approx(0.088 * (1.0 - REPAIR_MARGIN))
    # Third pass: two margins; the other boundary's first cap has none.
    caps.apply(0.2, 0.087, 0.088)
    caps.apply(0.35, 0.2, 0.21)
    caps.end_pass()
    assert caps.boundary[1] == pytest.approx(0.087 * (1.0 - REPAIR_MARGIN) ** 2)
    assert caps.boundary[2] == 0.2
    assert caps.boundary_passes.tolist() == [0, 3, 1, 0]


def test_caps_on_the_grid_get_no_extra_margin():
    caps = _boundary_case()
    for _ in range(3):
        caps.apply(0.1, 0.05, 0.06)
        caps.end_pass()
    assert np.nanmin(caps.grid) == 0.05
    assert np.all(caps.boundary_passes == 0)


@pytest.mark.integration
@pytest.mark.parametrize("name, seed, most", [
    # generate_suite(seed=7) near_cusp_00: one boundary next to the near-cusp
    # was capped by four verification passes (violation 1.058 -> 1.032 ->
    # 1.0085 -> 1.0005), 5 repair iterations in all; the extra margin per
    # earlier pass of a boundary's cap.
    ("near_cusp_00", 7, 3),
    # generate_suite(606) near_cusp_02: a boundary at 0.3 mm/s where |q''|
    # peaks at 3e7 rad/m^2 within a micrometre. Capped from the sample's own
    # q'' the next schedule's sample there was at 1.0014 of the limit, and
    # was capped again: 5 repair iterations (2 of them back-offs of another
    # segment), 4 with the curvature spread.
    ("near_cusp_02", 606, 4)])
def test_a_boundary_cap_next_to_a_near_cusp_does_not_creep(name, seed, most):
    path = suite_path(name, seed=seed)
    r = plan(PlanRequest(curve=path.curve, method="toas", limits=path.limits))
    assert r.status is PlanStatus.SUCCESS, r.message
    assert r.diagnostics.violations == 0
    assert r.diagnostics.repair_iterations <= most


def _spike_path(width, spacing, centre=0.01, length=0.02, offset=0.0):
    # Joint 0 a Gaussian bump of the given width (m) on nodes ``spacing``
    # apart (refined around it, as the IK refines next to a near-cusp;
    # ``offset`` of a spacing off the peak), joint 1 a gentle sine: exact
    # derivatives at the nodes.
    coarse = np.linspace(0.0, length, 201)
    fine = centre + (np.arange(-40, 41) + offset) * spacing
    s = np.unique(np.concatenate([coarse, fine]))
    x = (s - centre) / width
    g = np.exp(-x ** 2)
    amp = 1e-6
    q = np.column_stack([amp * g, 0.1 * np.sin(30.0 * s)])
    dq = np.column_stack([amp * g * (-2.0 * x / width), 3.0 * np.cos(30.0 * s)])
    ddq = np.column_stack([amp * g * (4.0 * x ** 2 - 2.0) / width ** 2,
                           -90.0 * np.sin(30.0 * s)])
    return JointPath(s, q, dq, ddq)


@pytest.mark.parametrize("seed", range(40))
def test_a_speed_term_repair_finds_the_curvature_peak_within_one_sample_travel(seed):
    # The second source of truth: |q''| of the joint path at 20001 points of
    # the same window. The spread's maximum (65 points over the window and
    # the joint path's nodes in it) is within 5 % of it, never above; with a
    # node on the peak (every other seed) within 1 %.
    rng = np.random.default_rng([20261218, seed])
    width = float(10.0 ** rng.uniform(-6.7, -5.7))   # 0.2-2 um, as the measured near-cusp
    on_node = seed % 2 == 0
    path = _spike_path(width, width / 2.0, offset=0.0 if on_node else 0.5)
    sd = float(10.0 ** rng.uniform(-4.0, -3.0))
    ts = 0.005
    reach = sd * ts
    s_k = 0.01 + float(rng.uniform(-1.0, 1.0)) * reach
    problem = SimpleNamespace(joint_path=path, ts=ts)
    q2_k = abs(float(path.q(s_k, 2)[0]))
    spread = _curvature_spread(problem, s_k, sd, 0, q2_k)
    dense = np.linspace(s_k - reach, s_k + reach, 20001)
    peak = float(np.max(np.abs(path.q(dense, 2)[:, 0])))
    assert spread >= 1.0
    assert spread * q2_k <= peak * (1.0 + 1e-12)
    assert spread * q2_k >= (0.99 if on_node else 0.95) * peak
    # Off the peak by more than its width the spread is large: the case the
    # sample's own q'' under-caps.
    if abs(s_k - 0.01) > 3.0 * width:
        assert spread > 10.0


def test_the_spread_is_one_where_the_joint_path_is_smooth_or_the_sample_at_rest():
    path = _spike_path(1e-6, 5e-7)
    problem = SimpleNamespace(joint_path=path, ts=0.005)
    s_k = 0.003   # far from the bump: joint 1's sine alone, 90 sin(30 s)
    q2_k = abs(float(path.q(s_k, 2)[1]))
    spread = _curvature_spread(problem, s_k, 0.01, 1, q2_k)
    # At 1 cm/s one sample travels 50 um: the sine's own growth over it.
    assert spread == pytest.approx(np.sin(30.0 * (s_k + 0.01 * 0.005)) / np.sin(30.0 * s_k),
                                   rel=1e-4)
    assert _curvature_spread(problem, s_k, 1e-5, 1, q2_k) == pytest.approx(1.0, abs=1e-4)
    assert _curvature_spread(problem, s_k, 0.0, 1, q2_k) == 1.0
    assert _curvature_spread(problem, s_k, 0.01, 1, 0.0) == 1.0
