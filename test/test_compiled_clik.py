"""The compiled CLIK loop against Pinocchio: kinematics, solves, whole tracked paths."""

import numpy as np
import pinocchio as pin
import pytest

from toas_planner.kinematics import clik
from toas_planner.kinematics.clik import ClikStatus, track_path
from toas_planner.kinematics.joint_limits import JointLimits, load_joint_limits
from toas_planner.kinematics.joint_path import JointPath
from toas_planner.kinematics.robot import RobotModel, default_tool_rotation
from toas_planner.kinematics.serial_chain import PRISMATIC, REVOLUTE, SerialChain, serial_chain
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.library import load_curve
from toas_planner.path.suite import generate_suite
from toas_planner.scurve.tables import HAVE_NUMBA

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")

if HAVE_NUMBA:
    from toas_planner.kinematics import compiled_clik as cc


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def _kinematics(chain, q, dq):
    n = q.size
    axis, origin = np.empty((n, 3)), np.empty((n, 3))
    R, p = np.empty((3, 3)), np.empty(3)
    cc.forward(*cc.chain_arguments(chain), q, axis, origin, R, p)
    J, dJ = np.empty((6, n)), np.empty((6, n))
    cc.jacobian(chain.kinds, axis, origin, p, J)
    cc.jacobian_rate(chain.kinds, axis, origin, p, J, dq, dJ)
    return R, p, J, dJ


def _pinocchio(model, frame_id, q, dq):
    data = model.createData()
    J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
    placement = data.oMf[frame_id]
    pin.computeJointJacobiansTimeVariation(model, data, q, dq)
    dJ = pin.getFrameJacobianTimeVariation(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
    return placement.rotation, placement.translation, J, dJ


def _mixed_model():
    """Five joints: revolute and prismatic, rotated placements, a tool offset (built here)."""
    model = pin.Model()
    joints = [pin.JointModelRZ(), pin.JointModelPX(), pin.JointModelRY(), pin.JointModelPZ(),
              pin.JointModelRX()]
    parent = 0
    rng = np.random.default_rng(3)
    for k, joint in enumerate(joints):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.2)
        parent = model.addJoint(parent, joint, placement, f"j{k}")
    tool = pin.SE3(pin.exp3(rng.normal(size=3)), np.array([0.1, -0.05, 0.2]))
    model.addFrame(pin.Frame("tool", parent, 0, tool, pin.FrameType.OP_FRAME))
    return model, model.getFrameId("tool")


def test_kinematics_equal_pinocchio_on_the_arm(robot):
    chain = robot.serial_chain
    assert chain is not None and np.all(chain.kinds == REVOLUTE)
    rng = np.random.default_rng(0)
    for _ in range(100):
        q, dq = rng.uniform(-3, 3, 9), rng.normal(size=9)
        mine = _kinematics(chain, q, dq)
        theirs = _pinocchio(robot.pinocchio_model, robot.tool_frame_id, q, dq)
        for a, b in zip(mine, theirs):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_kinematics_equal_pinocchio_with_prismatic_joints_and_rotated_placements():
    model, frame_id = _mixed_model()
    chain = serial_chain(model, frame_id)
    assert chain is not None and list(chain.kinds) == [REVOLUTE, PRISMATIC, REVOLUTE,
                                                       PRISMATIC, REVOLUTE]
    rng = np.random.default_rng(1)
    for _ in range(100):
        q, dq = rng.uniform(-2, 2, 5), rng.normal(size=5)
        for a, b in zip(_kinematics(chain, q, dq), _pinocchio(model, frame_id, q, dq)):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_dj_is_the_time_derivative_of_j(robot):
    # A second source of truth besides Pinocchio: central differences of J along q + t dq.
    chain = robot.serial_chain
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, dq = rng.uniform(-2, 2, 9), rng.normal(size=9)
        h = 1e-6
        J_plus = _kinematics(chain, q + h * dq, dq)[2]
        J_minus = _kinematics(chain, q - h * dq, dq)[2]
        np.testing.assert_allclose(_kinematics(chain, q, dq)[3], (J_plus - J_minus) / (2 * h),
                                   rtol=0, atol=1e-7)


def test_models_that_are_not_a_serial_chain_of_one_axis_joints_get_none():
    model = pin.Model()
    a = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "a")
    model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "b")  # a second branch
    model.addFrame(pin.Frame("tool", a, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert serial_chain(model, model.getFrameId("tool")) is None
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelRevoluteUnaligned(np.array([0.6, 0.8, 0.0])),
                       pin.SE3.Identity(), "a")
    model.addFrame(pin.Frame("tool", j, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert serial_chain(model, model.getFrameId("tool")) is None


def test_serial_chain_validates_its_arrays():
    good = dict(kinds=[REVOLUTE], axes=[[0, 0, 1]], placement_rotation=[np.eye(3)],
                placement_translation=[[0, 0, 0]], tool_rotation=np.eye(3),
                tool_translation=[0, 0, 0])
    SerialChain(**good)
    with pytest.raises(ValueError, match="axes"):
        SerialChain(**{**good, "axes": [[0, 0]]})
    with pytest.raises(ValueError, match="tool_translation"):
        SerialChain(**{**good, "tool_translation": [0, np.nan, 0]})
    with pytest.raises(ValueError, match="kinds"):
        SerialChain(**{**good, "kinds": [7]})


def test_log3_equals_pinocchio_and_declines_near_half_turns():
    rng = np.random.default_rng(4)
    out = np.empty(3)
    for scale in (1e-12, 1e-7, 1e-3, 0.5, 2.5):
        for _ in range(20):
            w = rng.normal(size=3)
            w *= scale / np.linalg.norm(w)
            R = pin.exp3(w)
            assert cc.log3(R, out)
            np.testing.assert_allclose(out, pin.log3(R), rtol=1e-12, atol=1e-15)
    assert not cc.log3(pin.exp3(np.array([0.0, 3.0, 0.0])), out)


def test_cholesky_solve_equals_numpy_and_rejects_indefinite_matrices():
    rng = np.random.default_rng(5)
    L, x = np.empty((6, 6)), np.empty(6)
    for _ in range(20):
        M = rng.normal(size=(6, 9))
        A, b = M @ M.T, rng.normal(size=6)
        assert cc.cholesky_solve(A, b, L, x)
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-9, atol=1e-12)
    A = np.eye(6)
    A[2, 2] = -1.0
    assert not cc.cholesky_solve(A, np.ones(6), L, x)
    A[2, 2] = np.nan
    assert not cc.cholesky_solve(A, np.ones(6), L, x)


def _both(monkeypatch, run):
    monkeypatch.setattr(clik, "_PINOCCHIO_ONLY", True)
    reference = run()
    monkeypatch.setattr(clik, "_PINOCCHIO_ONLY", False)
    return reference, run()


def _paths():
    suite = {p.name: p for p in generate_suite()}
    yield "diamond", load_curve("diamond"), "simulation"
    for name in ("random_03", "near_cusp_02", "helix_01"):
        yield name, suite[name].curve, suite[name].limits


@pytest.mark.parametrize("name,curve,limits", list(_paths()), ids=lambda x: str(x)[:12])
def test_tracked_joint_paths_equal_the_pinocchio_loop(robot, monkeypatch, name, curve, limits):
    # Including the refinements (the nodes they add depend on the tracked values).
    from toas_planner.path.split import split_curve
    piece = split_curve(curve)[0].curve
    path = ArcLengthPath(piece)
    lim = load_joint_limits(limits, robot)
    reference, compiled = _both(monkeypatch, lambda: JointPath.from_path(
        robot, path, default_tool_rotation(), limits=lim))
    assert compiled.status is reference.status is ClikStatus.SUCCESS
    a, b = reference.joint_path, compiled.joint_path
    np.testing.assert_array_equal(a.s_nodes, b.s_nodes)
    np.testing.assert_allclose(b.q_nodes, a.q_nodes, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.q(np.linspace(0.0, path.length, 997)),
                               a.q(np.linspace(0.0, path.length, 997)), rtol=0, atol=1e-12)
    # q' and q'' at the nodes, as the CLIK computed them (the interpolant's
    # derivatives between nodes scale these differences by 1 / spacing^order,
    # and near a cusp the refinement spaces nodes nanometres apart).
    for name in ("dq_ds", "d2q_ds2"):
        mine, theirs = getattr(compiled.clik, name), getattr(reference.clik, name)
        np.testing.assert_allclose(mine, theirs, rtol=1e-9, atol=1e-9 * np.abs(theirs).max())


def test_failures_are_the_pinocchio_loops(robot, monkeypatch):
    # The samples the compiled loop declines go to the Python loop, with its statuses.
    from test_clik import DIAMOND_START, JumpPath, LinePath
    cases = [(LinePath(DIAMOND_START, (1, 0, 0), 0.5), 501, None),
             (JumpPath(s_jump=0.0405), 101, None)]
    base = load_joint_limits("simulation", robot)
    upper = np.array(base.position_upper)
    upper[3] = 0.8
    narrow = JointLimits(base.names, -upper, upper, base.velocity, base.acceleration)
    cases.append((ArcLengthPath(load_curve("diamond")), 1388, narrow))
    for path, n, limits in cases:
        s = np.linspace(0.0, path.length, n)
        reference, compiled = _both(monkeypatch, lambda: track_path(robot, path, s,
                                                                    limits=limits))
        assert not reference.ok
        assert compiled.status is reference.status
        assert compiled.failed_s == reference.failed_s
        assert compiled.iterations == reference.iterations
        assert compiled.q.shape == reference.q.shape
        np.testing.assert_allclose(compiled.q, reference.q, rtol=0, atol=1e-9)
        # The same kind of failure at the same place; the residual of an
        # unreachable pose may differ (the damped solve that does not converge
        # magnifies the 1e-15 differences of its start).
        assert compiled.message.split(":")[0] == reference.message.split(":")[0]
