"""Test-only PlanTrajectory server that reflects each request into its reply.

Used to prove the service type crosses a process boundary with every field
intact: the reply carries every request field back (numbers in the numeric
fields, the rest as JSON in ``message``) plus a trajectory built from it.
"""

import json
import sys

from toas_planner.runtime.dds_env import apply_loopback_env

apply_loopback_env()

import rclpy  # noqa: E402
from toas_planner.ros.node_main import run_node  # noqa: E402
from toas_planner_interfaces.srv import PlanTrajectory  # noqa: E402
from trajectory_msgs.msg import JointTrajectoryPoint  # noqa: E402


def reflect(request, response):
    points = [[p.x, p.y, p.z] for p in request.control_points]
    q = request.orientation
    response.success = True
    response.message = json.dumps({
        "degree": request.degree, "knots": list(request.knots), "control_points": points,
        "weights": list(request.weights), "orientation": [q.x, q.y, q.z, q.w],
        "start_velocity": request.start_velocity, "end_velocity": request.end_velocity,
        "method": request.method, "limits": request.limits, "execute": request.execute,
        "seed": request.seed,
    })
    response.trajectory.joint_names = [f"j{i}" for i in range(len(points))]
    for k, point in enumerate(points):
        msg = JointTrajectoryPoint(positions=point, velocities=[request.start_velocity] * 3,
                                   accelerations=[request.end_velocity] * 3)
        msg.time_from_start.nanosec = 5_000_000 * k
        response.trajectory.points.append(msg)
    response.duration = float(sum(request.knots))
    response.planning_time = float(sum(request.weights))
    response.segments = request.degree + 1
    response.max_velocity_ratio = request.start_velocity
    response.max_acceleration_ratio = request.end_velocity
    response.path_length = float(len(points))
    response.violations = request.seed
    return response


def main(args=None):
    def make_node():
        node = rclpy.create_node("plan_echo_server")
        node.create_service(PlanTrajectory, "/toas_planner/plan", reflect)
        return node

    return run_node("plan_echo_server", make_node, args=args)


if __name__ == "__main__":
    sys.exit(main())
