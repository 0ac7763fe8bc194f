"""JointPath: Hermite interpolation, FK between nodes, joint velocity/acceleration prediction."""

import numpy as np
import pinocchio as pin
import pytest

from toas_planner import tolerances
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.kinematics.clik import ClikStatus, track_path
from toas_planner.kinematics.joint_path import JointPath, task_errors
from toas_planner.path.library import BUILTIN_PATHS, load_curve
from toas_planner.kinematics.robot import RobotModel, default_tool_rotation
from toas_planner.scurve.tables import HAVE_NUMBA


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


@pytest.fixture(scope="module")
def joint_paths(robot):
    out = {}
    for name in BUILTIN_PATHS:
        path = ArcLengthPath(load_curve(name))
        result = JointPath.from_path(robot, path, spacing=1e-3)
        assert result.ok, result.message
        out[name] = (path, result)
    return out


def test_quintic_polynomials_are_reproduced_exactly():
    # Nodes sampled from a degree-5 polynomial per joint: the interpolant is that polynomial.
    rng = np.random.default_rng(21)
    coef = rng.normal(size=(6, 3))
    s_nodes = np.sort(rng.uniform(0, 2, 7))

    def poly(s, order):
        out = np.zeros((len(s), 3))
        for j in range(order, 6):
            factor = np.prod(np.arange(j - order + 1, j + 1))
            out += factor * coef[j] * s[:, None] ** (j - order)
        return out

    jp = JointPath(s_nodes, poly(s_nodes, 0), poly(s_nodes, 1), poly(s_nodes, 2))
    s = np.linspace(s_nodes[0], s_nodes[-1], 501)
    for order in range(4):
        tol = 1e-9 if order < 3 else 1e-6  # q''' differences nearly equal node data
        np.testing.assert_allclose(jp.q(s, order), poly(s, order), rtol=tol, atol=tol)


def test_interpolant_is_c2_and_matches_the_nodes(joint_paths):
    path, result = joint_paths["diamond"]
    jp, clik = result.joint_path, result.clik
    nodes = jp.s_nodes
    np.testing.assert_allclose(jp.q(nodes), clik.q, atol=1e-14)
    np.testing.assert_allclose(jp.q(nodes, 1), clik.dq_ds, atol=1e-12)
    np.testing.assert_allclose(jp.q(nodes, 2), clik.d2q_ds2, atol=1e-9)
    inner = nodes[1:-1]
    eps = 1e-12
    for order in range(3):
        left, right = jp.q(inner - eps, order), jp.q(inner + eps, order)
        scale = max(1.0, np.abs(left).max())
        assert np.abs(left - right).max() <= 1e-7 * scale
    assert jp.length == pytest.approx(path.length, abs=1e-12)


@pytest.mark.parametrize("name", BUILTIN_PATHS)
def test_fk_between_nodes_stays_on_the_path(robot, joint_paths, name):
    path, result = joint_paths[name]
    jp = result.joint_path
    rng = np.random.default_rng(22)
    s = np.concatenate([rng.uniform(0, path.length, 3000),
                        0.5 * (jp.s_nodes[1:] + jp.s_nodes[:-1])])
    pos_err, rot_err = task_errors(robot, robot.make_data(), jp.q(s), path.path(s, 0),
                                   default_tool_rotation())
    assert pos_err.max() <= tolerances.PATH_POSITION_M
    assert rot_err.max() <= tolerances.PATH_ORIENTATION_RAD
    q = jp.q(s)
    assert np.all(np.abs(q) < robot.position_upper)


def _motion(s0, s1, duration, t):
    """s(t) from s0 to s1, always moving: speed varies between 0.1 and 1.9 (s1 - s0) / T."""
    length = s1 - s0
    tau = t / duration
    w = 2 * np.pi
    s = s0 + length * (tau - 0.9 * np.sin(w * tau) / w)
    sd = length / duration * (1 - 0.9 * np.cos(w * tau))
    sdd = length / duration ** 2 * 0.9 * w * np.sin(w * tau)
    return np.clip(s, s0, s1), sd, sdd


def _sharpest_turn(path):
    s = np.linspace(0, path.length, 20001)
    curvature = np.linalg.norm(path.path(s, 2), axis=1)
    return s, curvature


# Relative tolerances (of the largest |qd|, |qdd|) cover the FD truncation error and the
# different O(h^2) null-space integration error of the two discretisations, which peaks
# at the sharp turns (diamond corners: curvature ~140 1/m; butterfly: up to ~1e4 1/m).
@pytest.mark.parametrize("name, window, duration, vel_tol, acc_tol", [
    ("diamond", None, 10.0, 1e-3, 2e-2),
    ("butterfly", None, 10.0, 1e-2, 3e-2),
    # The butterfly's sharpest turn (radius ~0.1 mm) crossed slowly, so that finite
    # differences at 1 ms resolve it (~10 um of path per sample).
    ("butterfly", 0.005, 2.0, 5e-3, 1e-2),
])
def test_joint_velocity_and_acceleration_predicted_from_path_motion(
        robot, joint_paths, name, window, duration, vel_tol, acc_tol):
    path, result = joint_paths[name]
    jp = result.joint_path
    grid, curvature = _sharpest_turn(path)
    if window is None:
        s0, s1 = 0.0, path.length
    else:
        s_sharp = grid[np.argmax(curvature)]
        s0, s1 = s_sharp - window, s_sharp + window
    dt = 1e-3
    t = np.arange(0.0, duration + dt / 2, dt)
    s, sd, sdd = _motion(s0, s1, duration, t)
    # Second source: the IK solutions of the sampled motion themselves, differenced in time.
    sampled = track_path(robot, path, s, q_start=jp.q(s0))
    assert sampled.ok, sampled.message
    q = sampled.q
    qd_fd = (q[2:] - q[:-2]) / (2 * dt)
    qdd_fd = (q[2:] - 2 * q[1:-1] + q[:-2]) / dt ** 2
    inner = s[1:-1]
    qd_pred = jp.q(inner, 1) * sd[1:-1, None]
    qdd_pred = jp.q(inner, 1) * sdd[1:-1, None] + jp.q(inner, 2) * sd[1:-1, None] ** 2
    # Same task-space path; the self-motion of two discretisations (1 mm nodes vs. this
    # grid) differs only by the O(h^2) integration error of the null-space term.
    assert np.abs(jp.q(s) - q).max() < 1e-4
    if window is None:
        # 1 ms steps (up to 0.26 mm of path) cannot resolve turns of radius < 1 mm:
        # leave samples within 3 mm of them to the windowed case.
        sharp = grid[curvature > 1000.0]
        if sharp.size:
            near = np.abs(inner[:, None] - sharp[None, :]).min(axis=1) < 3e-3
            qd_fd, qdd_fd = qd_fd[~near], qdd_fd[~near]
            qd_pred, qdd_pred = qd_pred[~near], qdd_pred[~near]
    vel_err = np.abs(qd_pred - qd_fd).max()
    acc_err = np.abs(qdd_pred - qdd_fd).max()
    assert vel_err <= vel_tol * np.abs(qd_fd).max()
    assert acc_err <= acc_tol * np.abs(qdd_fd).max()


def test_failure_is_a_result_not_a_path(robot):
    class FarLine:
        length = 0.1

        def path(self, s, order=0):
            s = np.atleast_1d(s)[:, None]
            out = np.zeros((len(s), 3))
            if order == 0:
                out[:] = (3.7, -0.15, 1.0)
                out[:, 1:2] += s
            elif order == 1:
                out[:, 1] = 1.0
            return out

    result = JointPath.from_path(robot, FarLine())
    assert result.status is ClikStatus.UNREACHABLE
    assert not result.ok and result.joint_path is None
    assert result.clik.failed_s == 0.0
    with pytest.raises(ValueError, match="successful ClikResult"):
        JointPath.from_clik(result.clik)


@pytest.mark.parametrize("kwargs, message", [
    (dict(s=[0.0]), "at least 2 nodes"),
    (dict(s=[0.0, 0.0]), r"s must be strictly increasing: s\[1\]"),
    (dict(q=np.zeros((2, 3, 1))), r"q must have shape \(N, n\)"),
    (dict(dq_ds=np.zeros((2, 2))), r"dq_ds must have shape \(N, 3\)"),
    (dict(d2q_ds2=np.zeros((3, 3))), "d2q_ds2 must have 2 rows"),
    (dict(q=[[0, 0, np.inf], [0, 0, 0]]), r"q\[0, 2\] must be finite"),
])
def test_constructor_validates_fields(kwargs, message):
    args = dict(s=[0.0, 1.0], q=np.zeros((2, 3)), dq_ds=np.zeros((2, 3)),
                d2q_ds2=np.zeros((2, 3)))
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        JointPath(**args)


def test_evaluation_outside_the_path_and_bad_order_are_rejected(joint_paths):
    jp = joint_paths["diamond"][1].joint_path
    with pytest.raises(ValueError, match=r"s\[1\] = 2.0 is outside"):
        jp.q([0.1, 2.0])
    with pytest.raises(ValueError, match="order must be 0, 1, 2 or 3"):
        jp.q(0.1, order=4)
    assert jp.q(0.1).shape == (9,)
    assert jp.q(np.array([0.1, 0.2]), 2).shape == (2, 9)


@pytest.mark.parametrize("seed", range(4))
def test_compiled_evaluation_equals_the_numpy_horner_bit_for_bit(seed):
    from toas_planner.scurve.tables import HAVE_NUMBA

    assert HAVE_NUMBA, "numba is a pinned dependency"
    rng = np.random.default_rng(seed)
    s_nodes = np.cumsum(rng.uniform(1e-4, 3e-3, int(rng.integers(2, 400))))
    n = int(rng.integers(1, 10))
    jp = JointPath(s_nodes, rng.normal(size=(s_nodes.size, n)),
                   rng.normal(size=(s_nodes.size, n)) * 10.0,
                   rng.normal(size=(s_nodes.size, n)) * 100.0)
    # Inside, at the nodes, just beside them and at the clipped ends.
    queries = np.concatenate([rng.uniform(s_nodes[0], s_nodes[-1], 3000), s_nodes,
                              np.nextafter(s_nodes, np.inf), np.nextafter(s_nodes, -np.inf)])
    queries = np.clip(queries, s_nodes[0], s_nodes[-1])
    readonly = queries.copy()
    readonly.setflags(write=False)
    for order in range(4):
        want = jp._numpy_q(np.atleast_1d(queries), order, False)
        for arg in (queries, readonly, queries[::-1][::-1], list(queries[:5])):
            got = jp.q(arg, order)
            assert np.array_equal(got, want[:len(got)]), order
        assert np.array_equal(jp.q(float(queries[7]), order), want[7])
        assert jp.q(np.zeros(0), order).shape == (0, n)


def _same_clik(a, b):
    return (a.status is b.status and a.iterations == b.iterations
            and all(np.array_equal(getattr(a, f), getattr(b, f))
                    for f in ("s", "q", "dq_ds", "d2q_ds2", "residual")))


def test_refinement_resumes_the_ik_and_gets_the_ik_of_its_final_nodes(robot):
    from toas_planner.kinematics.clik import track_path_resumable

    # The butterfly is refined twice (nodes added near its sharp features).
    path = ArcLengthPath(load_curve("butterfly"))
    result = JointPath.from_path(robot, path, spacing=1e-3)
    assert result.ok and result.clik.s.size > 1387
    fresh = track_path(robot, path, result.clik.s)
    assert _same_clik(result.clik, fresh)
    # Resuming from a run on the first nodes only, and from one on other nodes.
    s = result.clik.s
    for first in (s[: s.size // 3], np.linspace(0.0, path.length, 50)):
        _, state = track_path_resumable(robot, path, first)
        resumed, _ = track_path_resumable(robot, path, s, resume=state)
        assert _same_clik(resumed, fresh)
    # A different setting shares nothing.
    _, state = track_path_resumable(robot, path, s[:200])
    other = np.eye(3)[[1, 2, 0]]
    assert state.common_prefix((robot, other, None, None, None), s, state.inputs) == 0
    assert state.common_prefix((robot, None, None, None, None), s, state.inputs) == 200
    bumped = state.inputs.copy()
    bumped[17, 0] = np.nextafter(bumped[17, 0], 1.0)
    assert state.common_prefix((robot, None, None, None, None), s, bumped) == 17


def test_path_samples_are_pointwise_and_reused_bit_for_bit():
    from toas_planner.kinematics.clik import rows_by_value
    from toas_planner.path.suite import generate_suite

    curves = [load_curve("butterfly")] + [e.curve for e in generate_suite(seed=20261214)[2:12]]
    rng = np.random.default_rng(11)
    for curve in curves:
        path = ArcLengthPath(curve)
        s = np.unique(rng.uniform(0.0, path.length, 400))
        every = np.concatenate(path.path_orders(s), axis=1)
        # Any subset (one point too) gives the same rows as the whole call.
        for pick in (rng.choice(s.size, 37, replace=False), np.array([5])):
            pick.sort()
            part = np.concatenate(path.path_orders(s[pick]), axis=1)
            assert np.array_equal(part.view(np.int64), every[pick].view(np.int64))
        assert np.array_equal(path.path(s[::7], 0), every[::7, :3])
        # Rows at known arc lengths copied, the others evaluated.
        calls = []

        def evaluate(x):
            calls.append(x.size)
            return np.concatenate(path.path_orders(x), axis=1)
        known = s[::3]
        new = np.union1d(s, 0.5 * (s[:-1] + s[1:])[::5])
        rows = rows_by_value(new, known, every[::3], evaluate)
        assert np.array_equal(rows.view(np.int64), evaluate(new).view(np.int64))
        assert calls[0] == new.size - known.size
    # Large batches (above BLAS's threading thresholds) and odd offsets too.
    path = ArcLengthPath(curves[0])
    big = np.unique(rng.uniform(0.0, path.length, 4096))
    every = np.concatenate(path.path_orders(big), axis=1)
    for part in (slice(1, None, 3), slice(3, 2051), slice(big.size - 1, None)):
        rows = np.concatenate(path.path_orders(big[part]), axis=1)
        assert np.array_equal(rows.view(np.int64), every[part].view(np.int64))
    assert rows_by_value(s, None, None, lambda x: x[:, None] * 2.0).shape == (s.size, 1)
    # -0.0 is not taken for 0.0.
    out = rows_by_value(np.array([-0.0, 1.0]), np.array([0.0, 1.0]),
                        np.array([[7.0], [8.0]]), lambda x: np.full((x.size, 1), 9.0))
    assert out.ravel().tolist() == [9.0, 8.0]


@pytest.mark.parametrize("name", ["butterfly", "random_18", "near_cusp_02",
                                  pytest.param("long_02", marks=pytest.mark.integration)])
def test_midpoint_errors_equal_task_errors_of_every_pass(robot, monkeypatch, name):
    from toas_planner.kinematics import joint_path as jp_module
    from toas_planner.path.suite import generate_suite

    curve = (load_curve(name) if name == "butterfly" else
             {e.name: e.curve for e in generate_suite(seed=20261214)}[name])
    if name == "near_cusp_02":
        from toas_planner.path.split import split_curve
        curve = split_curve(curve)[0].curve
    path = ArcLengthPath(curve)
    original = jp_module._MidpointErrors.errors
    passes = []
    tol = 0.01 * tolerances.PATH_POSITION_M  # from_path's default refine_tol

    def checked(self, robot_, data, joint_path, mid, R, exact_above):
        assert exact_above == 0.5 * tol
        pos, rot = original(self, robot_, data, joint_path, mid, R, exact_above)
        q, target = joint_path.q(mid), path.path(mid, 0)
        mine = jp_module._refinement_errors(robot_, data, q, target, R, exact_above)
        ref_pos, ref_rot = task_errors(robot_, data, q, target, R)
        assert np.array_equal(pos.view(np.int64), mine[0].view(np.int64))
        assert np.array_equal(rot.view(np.int64), mine[1].view(np.int64))
        # Pinocchio's bits wherever an error is above half the tolerance, so
        # the same intervals refined; within 1e-12 of them elsewhere.
        exact = (ref_pos > exact_above) | (ref_rot > exact_above)
        assert np.array_equal(pos[exact].view(np.int64), ref_pos[exact].view(np.int64))
        assert np.array_equal(rot[exact].view(np.int64), ref_rot[exact].view(np.int64))
        np.testing.assert_allclose(pos, ref_pos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rot, ref_rot, rtol=0, atol=1e-12)
        assert np.array_equal((pos > tol) | (rot > tol), (ref_pos > tol) | (ref_rot > tol))
        passes.append(int(np.count_nonzero(exact)))
        return pos, rot
    monkeypatch.setattr(jp_module._MidpointErrors, "errors", checked)
    result = JointPath.from_path(robot, path, spacing=1e-3)
    assert result.ok
    assert len(passes) >= 2  # refined at least once: the reuse was exercised
    assert max(passes) > 0  # some errors above half the tolerance: Pinocchio's rows


@pytest.mark.parametrize("name", ["butterfly", "random_18"])
def test_compiled_midpoint_errors_refine_as_pinocchio_does(robot, monkeypatch, name):
    # The joint path of every refinement, bit for bit, with Pinocchio's FK
    # of the midpoints and with the compiled kinematics (the reference's
    # flag off and on).
    from toas_planner.kinematics import joint_path as jp_module
    from toas_planner.path.suite import generate_suite

    curve = (load_curve(name) if name == "butterfly" else
             {e.name: e.curve for e in generate_suite(seed=20261214)}[name])
    path = ArcLengthPath(curve)
    results = []
    for compiled in (False, True):
        monkeypatch.setattr(jp_module, "_COMPILED_TASK_ERRORS", compiled)
        results.append(JointPath.from_path(robot, path, spacing=1e-3))
    reference, mine = results
    assert reference.ok and mine.ok and mine.message == reference.message
    for a, b in ((reference.joint_path.s_nodes, mine.joint_path.s_nodes),
                 (reference.joint_path.q_nodes, mine.joint_path.q_nodes),
                 (reference.clik.dq_ds, mine.clik.dq_ds),
                 (reference.clik.d2q_ds2, mine.clik.d2q_ds2)):
        assert np.array_equal(a.view(np.int64), b.view(np.int64))


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")
def test_refinement_errors_are_pinocchios_above_the_threshold(robot):
    from toas_planner.kinematics.joint_path import _refinement_errors

    rng = np.random.default_rng(5)
    data = robot.make_data()
    R = default_tool_rotation()
    q = rng.uniform(-2.0, 2.0, (400, 9))
    # Targets near the tool: position errors from ~1e-16 to ~1e-6 m, straddling
    # the thresholds (the orientation errors are those of random q: ~1 rad).
    tool = np.empty((q.shape[0], 3))
    for k in range(q.shape[0]):
        pin.forwardKinematics(robot.pinocchio_model, data.pin_data, q[k])
        tool[k] = pin.updateFramePlacement(robot.pinocchio_model, data.pin_data,
                                           robot.tool_frame_id).translation
    scale = 10.0 ** rng.uniform(-16.0, -6.0, (q.shape[0], 1))
    target = tool + rng.normal(0.0, 1.0, (q.shape[0], 3)) * scale
    ref_pos, ref_rot = task_errors(robot, data, q, target, R)
    for threshold in (1e-9, 1e-7, 1.0, 10.0):
        pos, rot = _refinement_errors(robot, data, q, target, R, threshold)
        np.testing.assert_allclose(pos, ref_pos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rot, ref_rot, rtol=0, atol=1e-12)
        exact = (ref_pos > threshold) | (ref_rot > threshold)
        assert np.array_equal(pos[exact].view(np.int64), ref_pos[exact].view(np.int64))
        assert np.array_equal(rot[exact].view(np.int64), ref_rot[exact].view(np.int64))
        if threshold == 1e-9:
            # Some position errors on either side of the threshold.
            assert 0 < np.count_nonzero(ref_pos > threshold) < q.shape[0]
    # Orientation errors below the thresholds too (targets at the tool's own
    # orientation): all rows compiled but those of the position errors.
    R_tool = np.empty((q.shape[0], 3, 3))
    for k in range(q.shape[0]):
        pin.forwardKinematics(robot.pinocchio_model, data.pin_data, q[k])
        R_tool[k] = pin.updateFramePlacement(robot.pinocchio_model, data.pin_data,
                                             robot.tool_frame_id).rotation
    for k in range(0, q.shape[0], 40):
        ref = task_errors(robot, data, q[k:k + 1], target[k:k + 1], R_tool[k])
        mine = _refinement_errors(robot, data, q[k:k + 1], target[k:k + 1], R_tool[k], 1e-9)
        assert ref[1][0] < 1e-12
        np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("refine_tol", [5e-17, 3e-12, 1e-6])
def test_a_tiny_refinement_tolerance_leaves_the_decisions_to_pinocchio(
        robot, monkeypatch, refine_tol):
    # The compiled errors are within 1e-12 of Pinocchio's: below a few 1e-12
    # the refinement's threshold leaves no row to them that the tolerance
    # could tell apart (an absurd tolerance, but a caller's to ask).
    from toas_planner.kinematics import joint_path as jp_module

    asked = []
    original = jp_module._MidpointErrors.errors

    def recorded(self, robot_, data, joint_path, mid, R, exact_above):
        asked.append(exact_above)
        return original(self, robot_, data, joint_path, mid, R, exact_above)
    monkeypatch.setattr(jp_module._MidpointErrors, "errors", recorded)
    path = ArcLengthPath(load_curve("diamond"))
    JointPath.from_path(robot, path, spacing=1e-3, refine_tol=refine_tol, min_spacing=1e-5)
    assert asked and all(a == min(0.5 * refine_tol, refine_tol - jp_module._EXACT_GAP)
                         for a in asked)
    assert all(refine_tol - a >= jp_module._EXACT_GAP for a in asked)
    if refine_tol < 2.0 * jp_module._EXACT_GAP:
        assert all(a < 0.5 * refine_tol for a in asked)
    # Where the threshold is below every error (here: negative), every row is Pinocchio's.
    rng = np.random.default_rng(9)
    data = robot.make_data()
    q = rng.uniform(-2.0, 2.0, (50, 9))
    target = rng.uniform(-0.5, 0.5, (50, 3))
    R = default_tool_rotation()
    mine = jp_module._refinement_errors(robot, data, q, target, R, -1e-12)
    ref = jp_module.task_errors(robot, data, q, target, R)
    assert all(np.array_equal(a.view(np.int64), b.view(np.int64)) for a, b in zip(mine, ref))


def test_task_errors_are_per_sample(robot):
    path = ArcLengthPath(load_curve("diamond"))
    result = JointPath.from_path(robot, path, spacing=1e-3)
    rng = np.random.default_rng(3)
    s = np.sort(rng.uniform(0.0, path.length, 300))
    q = result.joint_path.q(s)
    target = path.path(s, 0) + rng.normal(0.0, 1e-6, (s.size, 3))
    data = robot.make_data()
    R = default_tool_rotation()
    pos, rot = task_errors(robot, data, q, target, R)
    for lo, hi in ((0, 1), (10, 11), (17, 300), (0, 150), (299, 300)):
        p, r = task_errors(robot, data, q[lo:hi], target[lo:hi], R)
        assert np.array_equal(p, pos[lo:hi]) and np.array_equal(r, rot[lo:hi])


def _eager_coefficients(s, q, dq, ddq):
    """The four orders' coefficients as JointPath formed them at construction (reference)."""
    h = np.diff(s)[:, None]
    delta0 = q[1:] - (q[:-1] + h * dq[:-1] + 0.5 * h * h * ddq[:-1])
    delta1 = dq[1:] - (dq[:-1] + h * ddq[:-1])
    delta2 = ddq[1:] - ddq[:-1]
    coef = np.empty((s.size - 1, 6, q.shape[1]))
    coef[:, 0] = q[:-1]
    coef[:, 1] = dq[:-1]
    coef[:, 2] = 0.5 * ddq[:-1]
    coef[:, 3] = (20 * delta0 - 8 * h * delta1 + h * h * delta2) / (2 * h ** 3)
    coef[:, 4] = (-30 * delta0 + 14 * h * delta1 - 2 * h * h * delta2) / (2 * h ** 4)
    coef[:, 5] = (12 * delta0 - 6 * h * delta1 + h * h * delta2) / (2 * h ** 5)
    powers = np.arange(6, dtype=float)
    out = []
    for order in range(4):
        factor = np.ones(6 - order)
        for j in range(order):
            factor *= powers[order:] - j
        out.append(np.ascontiguousarray(coef[:, order:] * factor[None, :, None]))
    return out


@pytest.mark.parametrize("seed", range(4))
def test_coefficients_formed_on_first_use_equal_the_eager_ones(seed):
    # Each order's coefficients are formed when first asked for (q or
    # coefficients), in any order of asking: the same arrays, bit for bit.
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 300))
    s = np.cumsum(rng.uniform(1e-4, 2e-3, n))
    q, dq, ddq = (rng.normal(size=(n, 9)) for _ in range(3))
    ref = _eager_coefficients(s, q, dq, ddq)
    jp = JointPath(s, q, dq, ddq)
    x = rng.uniform(s[0], s[-1], 50)
    for order in rng.permutation(4):
        if rng.random() < 0.5:
            values = jp.q(x, int(order))
            assert np.array_equal(values, JointPath(s, q, dq, ddq)._numpy_q(x, int(order), False))
        got = jp.coefficients(int(order))
        assert got.tobytes() == ref[order].tobytes() and not got.flags.writeable
        assert jp.coefficients(int(order)) is got
