"""The generated path suite, splitting at corners and cusps, and planning a fixed subset."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from toas_planner import tolerances
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.path.library import load_curve
from toas_planner.path.split import find_split_points, insert_knot, split_curve, sub_curve
from toas_planner.path.suite import (KINDS, TEST_SUBSET, generate_suite, suite_path,
                                     write_suite)
from toas_planner.planner import api
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.verify import verify_samples
from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.kinematics.robot import default_tool_rotation


@pytest.fixture(scope="module")
def suite():
    return generate_suite()


def test_suite_is_seeded_and_covers_every_kind(suite):
    again = generate_suite()
    assert [p.name for p in suite] == [p.name for p in again]
    for a, b in zip(suite, again):
        assert np.array_equal(a.curve.control_points, b.curve.control_points)
    other = generate_suite(seed=1)
    assert not np.array_equal(suite[5].curve.control_points, other[5].curve.control_points)
    assert len([p for p in suite if p.kind != "paper"]) >= 60
    assert {p.kind for p in suite} == set(KINDS)
    for kind in KINDS:
        assert {p.limits for p in suite if p.kind == kind} == {"simulation", "experiment"}, kind
    random_n = [p.curve.n_control_points for p in suite if p.kind == "random"]
    assert min(random_n) == 4 and max(random_n) == 500
    assert all(p.expect == ("unreachable" if p.kind == "unreachable" else "plan") for p in suite)
    assert set(TEST_SUBSET) <= {p.name for p in suite}


def _length(curve):
    return sum(ArcLengthPath(piece.curve).length for piece in split_curve(curve))


def test_long_and_tiny_paths_have_the_lengths_they_claim(suite):
    for p in suite:
        if p.kind == "long":
            assert _length(p.curve) >= 5.0, p.name
        if p.kind == "tiny":
            assert _length(p.curve) <= 1e-3 * (1 + 1e-9), p.name


def test_written_suite_replays_as_the_same_curves(tmp_path, suite):
    files = write_suite(tmp_path)
    assert len(files) == len(suite)
    u = np.linspace(0.0, 1.0, 101)
    for p, f in zip(suite, files):
        back = load_curve(f)
        lo, hi = p.curve.domain
        assert np.allclose(back.evaluate(lo + u * (hi - lo)), p.curve.evaluate(lo + u * (hi - lo)),
                           atol=1e-12, rtol=0), p.name
        assert f"--limits {p.limits}" in f.read_text().splitlines()[1]


def _random_curve(seed, degree=3, n=9):
    rng = np.random.default_rng(seed)
    inner = np.sort(rng.uniform(0.0, 1.0, n - degree - 1))
    knots = np.concatenate([[0.0] * (degree + 1), inner, [1.0] * (degree + 1)])
    return NurbsCurve(degree, knots, rng.uniform(-1, 1, (n, 3)), rng.uniform(0.5, 2.0, n))


@pytest.mark.parametrize("seed", range(5))
def test_knot_insertion_and_sub_curves_keep_the_points(seed):
    curve = _random_curve(seed)
    u = np.linspace(0.0, 1.0, 201)
    knots, pw = insert_knot(curve, 0.37, 2)
    again = NurbsCurve(curve.degree, knots, pw[:, :3] / pw[:, 3:], pw[:, 3])
    assert np.allclose(again.evaluate(u), curve.evaluate(u), atol=1e-12, rtol=0)
    rng = np.random.default_rng(100 + seed)
    a, b = np.sort(rng.uniform(0.0, 1.0, 2))
    part = sub_curve(curve, a, b)
    assert tuple(part.domain) == (0.0, 1.0)
    assert np.allclose(part.evaluate(u), curve.evaluate(a + u * (b - a)), atol=1e-12, rtol=0)


def test_split_points_are_found_where_the_generator_put_them(suite):
    by_name = {p.name: p for p in suite}
    for p in suite:
        points = find_split_points(p.curve)
        if p.kind == "polyline":
            corners = int(p.description.split(",")[1].split()[0])
            assert len(points) == corners and all(sp.kind == "corner" for sp in points), p.name
        elif p.kind == "cusp":
            assert [sp.kind for sp in points] == ["cusp"], p.name
            # The skipped bit around the cusp is far below the path tolerance.
            sp = points[0]
            gap = np.linalg.norm(np.diff(p.curve.evaluate(np.array([sp.u_left, sp.u_right])),
                                         axis=0))
            assert gap <= 2e-9
        elif p.kind in ("random", "circle", "arc", "helix", "line", "near_cusp", "tiny", "paper"):
            assert points == (), p.name
    assert find_split_points(by_name["paper_00"].curve) == ()


def _distance_to_curve(curve, points):
    """Distance of each point from the curve: dense search, then Newton on |C(u) - p|^2.

    Newton starts from the 4 nearest grid points (next to a corner the
    nearest one may lie on the other side of it) and stays within one grid
    cell of its start.
    """
    lo, hi = curve.domain
    grid = np.linspace(lo, hi, 200_001)
    tree = cKDTree(curve.evaluate(grid))
    _, nearest = tree.query(points, k=4)
    best = np.full(len(points), np.inf)
    for index in nearest.T:
        u = grid[index]
        best = np.minimum(best, np.linalg.norm(curve.evaluate(u) - points, axis=1))
        for _ in range(12):
            c0, c1, c2 = curve.derivatives(u, 2)
            d = c0 - points
            f = np.sum(d * c1, axis=1)
            fp = np.sum(c1 * c1, axis=1) + np.sum(d * c2, axis=1)
            step = np.where(fp > 0, f / np.where(fp > 0, fp, 1.0), 0.0)
            u = np.clip(u - step, grid[np.maximum(index - 1, 0)],
                        grid[np.minimum(index + 1, grid.size - 1)])
            best = np.minimum(best, np.linalg.norm(curve.evaluate(u) - points, axis=1))
    return best


PLANNED = [name for name in TEST_SUBSET if not name.startswith("unreachable")]


@pytest.fixture(scope="module", params=PLANNED)
def planned(request):
    path = suite_path(request.param)
    return path, {m: plan(PlanRequest(curve=path.curve, method=m, limits=path.limits))
                  for m in ("toas", "bla", "optimal")}


@pytest.mark.integration
def test_subset_plans_within_every_limit_and_on_the_path(planned):
    path, results = planned
    robot = api._robot()
    data = robot.make_data()
    limits = load_joint_limits(path.limits)
    for method, r in results.items():
        assert r.status is PlanStatus.SUCCESS, (path.name, method, r.message)
        traj = r.trajectory
        assert verify_samples(traj.q, traj.ts, limits).n_violations == 0, (path.name, method)
        fk = [robot.fk(q, data) for q in traj.q]
        positions = np.array([p for _, p in fk])
        distance = _distance_to_curve(path.curve, positions)
        assert distance.max() <= tolerances.PATH_POSITION_M, (path.name, method)
        rot = np.array([R for R, _ in fk])
        cos = (np.einsum("ij,kij->k", default_tool_rotation(), rot) - 1) / 2
        assert np.arccos(np.clip(cos, -1, 1)).max() <= tolerances.PATH_ORIENTATION_RAD, (
            path.name, method)
        assert traj.sd[0] == pytest.approx(0, abs=1e-9), (path.name, method)
        assert traj.sd[-1] == pytest.approx(0, abs=1e-9), (path.name, method)


@pytest.mark.integration
def test_subset_optimal_is_no_slower_than_toas_or_bla(planned):
    path, results = planned
    optimal = results["optimal"].trajectory
    opt = optimal.duration
    # 0.5 % and one sample per rest (each piece ends on a 5 ms sample).
    slack = 0.005 * opt + optimal.ts * (1 + len(optimal.rest_points_s))
    assert opt <= results["toas"].trajectory.duration + slack, path.name
    assert opt <= results["bla"].trajectory.duration + slack, path.name


@pytest.mark.integration
def test_subset_toas_is_never_slower_than_bla(planned):
    # TOAS's profiles may rise above a segment's cruise where BLA only
    # scales its speed down; on the same segments it must not lose.
    path, results = planned
    assert results["toas"].trajectory.duration <= results["bla"].trajectory.duration, path.name


@pytest.mark.integration
def test_subset_reports_the_repairs_of_its_worst_piece_beside_their_sum(planned):
    path, results = planned
    for method, r in results.items():
        d = r.diagnostics
        if len(r.trajectory.rest_points_s):  # planned in pieces: the sum over them
            assert 0 <= d.max_piece_repair_iterations <= d.repair_iterations, (path.name, method)
        else:
            assert d.max_piece_repair_iterations == d.repair_iterations, (path.name, method)


@pytest.mark.integration
def test_subset_rests_at_every_corner_and_cusp(planned):
    path, results = planned
    n_split = len([sp for sp in find_split_points(path.curve)
                   if path.curve.domain[0] < sp.u < path.curve.domain[1]])
    for method, r in results.items():
        traj = r.trajectory
        assert len(traj.rest_points_s) == n_split, (path.name, method)
        for s_rest in traj.rest_points_s:
            # The samples at the rest point: a piece's last sample that falls
            # microseconds before its end is there too, to 1e-17 m (long_01:
            # 10 us before, at 5.6e-12 m/s); the piece ends on the next one.
            at = np.flatnonzero(np.abs(traj.s - s_rest) <= 1e-9)
            assert at.size, (path.name, method)
            k = int(at[np.argmin(np.abs(traj.sd[at]))])
            assert abs(traj.sd[k]) <= 1e-9 and abs(traj.sdd[k]) <= 1e-6, (path.name, method)


@pytest.mark.integration
@pytest.mark.parametrize("name", [n for n in TEST_SUBSET if n.startswith("unreachable")])
def test_unreachable_suite_paths_fail_with_where(name):
    path = suite_path(name)
    for method in ("toas", "optimal"):
        r = plan(PlanRequest(curve=path.curve, method=method, limits=path.limits))
        assert r.status is PlanStatus.UNREACHABLE, (method, r.message)
        assert "s = " in r.message and r.diagnostics.failed_s is not None
