"""PlanTrajectory crosses a process boundary through DDS with every field intact."""

import json
import math
from pathlib import Path

from geometry_msgs.msg import Point, Quaternion
from ros_testing import call_service
from toas_planner_interfaces.srv import PlanTrajectory

SERVER = str(Path(__file__).parent / "nodes" / "plan_echo_server.py")


def test_request_and_response_round_trip(launch_node, ros_node):
    launch_node(SERVER, wait_services=["/toas_planner/plan"])
    client = ros_node.create_client(PlanTrajectory, "/toas_planner/plan")
    request = PlanTrajectory.Request()
    request.degree = 2
    request.knots = [0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0]
    request.control_points = [Point(x=0.7, y=-0.15 * i, z=1.0 + 0.01 * i) for i in range(4)]
    request.weights = [1.0, 10.0, 1.0, 2.5]
    half = math.sqrt(0.5)
    request.orientation = Quaternion(x=0.0, y=half, z=0.0, w=half)
    request.start_velocity = 0.125
    request.end_velocity = 0.0625
    request.method = "bla"
    request.limits = "experiment"
    request.execute = True
    request.seed = 424242

    # The echo is idempotent and answers at once: a reply lost to discovery
    # under load (see call_service) is asked for again.
    response = call_service(ros_node, client, request, timeout=120.0, resend_after=10.0)

    echoed = json.loads(response.message)
    assert echoed == {
        "degree": 2, "knots": request.knots.tolist(),
        "control_points": [[p.x, p.y, p.z] for p in request.control_points],
        "weights": request.weights.tolist(), "orientation": [0.0, half, 0.0, half],
        "start_velocity": 0.125, "end_velocity": 0.0625, "method": "bla",
        "limits": "experiment", "execute": True, "seed": 424242,
    }
    assert response.success is True
    assert response.duration == sum(request.knots)
    assert response.planning_time == sum(request.weights)
    assert response.segments == 3
    assert response.max_velocity_ratio == 0.125
    assert response.max_acceleration_ratio == 0.0625
    assert response.path_length == 4.0
    assert response.violations == 424242
    trajectory = response.trajectory
    assert trajectory.joint_names == ["j0", "j1", "j2", "j3"]
    assert len(trajectory.points) == 4
    for k, (point, sent) in enumerate(zip(trajectory.points, request.control_points)):
        assert list(point.positions) == [sent.x, sent.y, sent.z]
        assert list(point.velocities) == [0.125] * 3
        assert list(point.accelerations) == [0.0625] * 3
        assert point.time_from_start.sec == 0
        assert point.time_from_start.nanosec == 5_000_000 * k
