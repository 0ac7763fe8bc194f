"""The planner node as users meet it: a separate process serving ~/plan."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Point
from ros_testing import call_service, spin_until, warm_up_plan
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from toas_planner.path.library import load_curve
from toas_planner.kinematics.robot import RobotModel
from toas_planner.planner.api import PlanStatus
from toas_planner.ros.conversions import plan_request
from toas_planner_interfaces.srv import PlanTrajectory

NODE = "toas_planner.ros.planner_node"
PLAN = "/toas_planner/plan"
STOP = "/toas_planner/stop"


def diamond_request(method="bla", execute=False, **overrides):
    request = plan_request(load_curve("diamond"), method, execute=execute)
    for name, value in overrides.items():
        setattr(request, name, value)
    return request


@pytest.fixture
def planner(launch_node, tmp_path):
    # No servo bridge here: executions stream open-loop.
    return launch_node(NODE, "--ros-args", "-p", f"bag_directory:={tmp_path / 'bags'}",
                       "-p", "require_drive_feedback:=false", wait_services=[PLAN, STOP])


def test_plan_returns_a_trajectory_at_5ms_with_urdf_joint_names(planner, ros_node):
    client = ros_node.create_client(PlanTrajectory, PLAN)
    response = call_service(ros_node, client, diamond_request("bla"), timeout=120)
    assert response.success, response.message
    trajectory = response.trajectory
    assert list(trajectory.joint_names) == list(RobotModel.from_urdf().joint_names)
    t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                  for p in trajectory.points])
    assert np.allclose(np.diff(t), 0.005, atol=1e-9)
    assert t[0] == 0.0 and math.isclose(t[-1], response.duration, abs_tol=1e-9)
    for point in trajectory.points[::50]:
        assert len(point.positions) == len(point.velocities) == len(point.accelerations) == 9
    assert response.segments >= 1
    assert response.violations == 0
    assert 0.0 < response.max_velocity_ratio <= 1.0 + 1e-6
    assert 0.0 < response.max_acceleration_ratio <= 1.0 + 1e-6
    assert math.isclose(response.path_length, 1.38647, abs_tol=1e-4)
    assert response.planning_time > 0.0


def _bad_requests():
    nan_point = diamond_request()
    nan_point.control_points[3].y = float("nan")
    too_many = diamond_request()
    too_many.control_points = [Point(x=0.7, y=0.0, z=1.0)] * 5000
    far = diamond_request()
    far.control_points = [Point(x=p.x + 3.0, y=p.y, z=p.z) for p in far.control_points]
    return [
        ("knots", diamond_request(knots=[0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0])),
        ("control_points[3]", nan_point),
        ("weights[2]", diamond_request(weights=[1.0, 10.0, -1.0] + [1.0] * 6)),
        ("method", diamond_request(method="fastest")),
        ("limits", diamond_request(limits="lab")),
        ("start_velocity", diamond_request(start_velocity=-0.1)),
        ("orientation", diamond_request(orientation=type(nan_point.orientation)(
            x=0.0, y=2.0, z=0.0, w=0.0))),
        ("control_points has 5000", too_many),
        ("s = 0.0000 m", far),
    ]


def test_bad_requests_get_clear_errors_and_the_node_keeps_serving(planner, ros_node):
    client = ros_node.create_client(PlanTrajectory, PLAN)
    for expected, request in _bad_requests():
        # Refused at once: re-sent where the reply is lost to a client the
        # server has just discovered (see call_service; refusals are idempotent).
        response = call_service(ros_node, client, request, timeout=120, resend_after=30.0)
        assert not response.success, expected
        assert expected in response.message, (expected, response.message)
        # At most one status word: an unreachable pose read "unreachable:
        # path not trackable ...: unreachable: pose ...".
        statuses = sum(response.message.count(f"{status.value}:") for status in PlanStatus)
        assert statuses <= 1, response.message
        assert planner.alive(), planner.log()
    good = call_service(ros_node, client, diamond_request("bla"), timeout=120)
    assert good.success, good.message


def test_second_execute_is_refused_while_streaming_and_halt_ends_it_at_once(planner, ros_node):
    received = []
    ros_node.create_subscription(JointState, "/joint_commands", received.append, 10)
    client = ros_node.create_client(PlanTrajectory, PLAN)
    stop = ros_node.create_client(Trigger, "/toas_planner/halt")
    warm_up_plan(ros_node, client)  # the plans execute: each sent once
    first = call_service(ros_node, client, diamond_request("bla", execute=True), timeout=120)
    assert first.success, first.message
    assert spin_until(ros_node, lambda: len(received) >= 20, timeout=60.0)
    second = call_service(ros_node, client, diamond_request("bla", execute=True), timeout=120)
    assert not second.success
    assert "busy" in second.message
    stopped = call_service(ros_node, stop, Trigger.Request())
    assert stopped.success, stopped.message
    assert stopped.message.startswith("halted")
    count = len(received)
    spin_until(ros_node, lambda: False, timeout=0.5)
    assert len(received) - count <= 10  # at most what was in flight
    assert len(received) < len(first.trajectory.points)
    assert list(received[0].name) == list(first.trajectory.joint_names)
    # What arrived is the trajectory's own points, in order. This 10-deep
    # reader keeps only the newest while the test thread waits (and may
    # match after the stream began), so it may skip points: find each one.
    points = np.array([p.positions for p in first.trajectory.points])
    got = np.array([m.position for m in received])
    gaps = np.abs(points[None, :, :] - got[:, None, :]).max(axis=2)
    index = gaps.argmin(axis=1)
    assert gaps[np.arange(len(got)), index].max() <= 1e-12
    assert np.all(np.diff(index) > 0)


def test_invalid_parameter_stops_the_node_with_its_name(launch_node):
    from ros_testing import NodeProcess  # noqa: F401 - type of the returned process

    process = launch_node(NODE, "--ros-args", "-p", "sample_period:=-1.0")
    code = process.wait_exit(timeout=30)
    assert code == 2, process.log()
    assert "sample_period" in process.log()


def test_parameters_are_described_read_only_with_their_ranges(planner, ros_node):
    from rcl_interfaces.srv import DescribeParameters

    from toas_planner.ros.node_config import PARAMETER_DESCRIPTIONS, PlannerNodeConfig

    client = ros_node.create_client(DescribeParameters, "/toas_planner/describe_parameters")
    request = DescribeParameters.Request(names=list(PlannerNodeConfig.parameter_defaults()))
    response = call_service(ros_node, client, request, timeout=120, resend_after=10.0)
    by_name = {d.name: d for d in response.descriptors}
    assert set(by_name) == set(PlannerNodeConfig.parameter_defaults())
    for name, descriptor in by_name.items():
        assert descriptor.description == PARAMETER_DESCRIPTIONS.get(name, ("",))[0], name
        assert descriptor.read_only, name
    assert by_name["sample_period"].floating_point_range[0].to_value == 0.1
    assert by_name["max_samples"].integer_range[0].from_value == 1
    # The method names a ROS user reads from the node are the registry's.
    from rcl_interfaces.srv import GetParameters
    from toas_planner.planner.methods import executable_method_names, method_names

    client = ros_node.create_client(GetParameters, "/toas_planner/get_parameters")
    got = call_service(ros_node, client, GetParameters.Request(
        names=["methods", "executable_methods"]), timeout=120, resend_after=10.0)
    assert [list(v.string_array_value) for v in got.values] == \
        [list(method_names()), list(executable_method_names())]
