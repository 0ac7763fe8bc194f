"""The plan service and the core planner agree on the suite's cusp paths.

Exact cusps (the path is cut there and the motion rests), near-cusps (|C'|
small, not cut) and an unreachable path go through ``/toas_planner/plan``
and through :func:`toas_planner.planner.api.plan` with the same seed; the
node must answer what the core computes: the same status, the same 5 ms
samples, and on failure the same named reason.
"""

import numpy as np

from ros_testing import call_service
from test_planner_node import NODE, PLAN
from toas_planner.path.suite import suite_path
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.ros.conversions import plan_request

#: Seed of both planners (the node's 0 means its configured woa.seed).
SEED = 5

#: Exact cusps in both limit sets, near-cusps (near_cusp_02 once took TOAS past the
#: node's planning_timeout), and an unreachable path.
PATHS = ("cusp_00", "cusp_01", "near_cusp_00", "near_cusp_01", "near_cusp_02", "unreachable_00")


def _positions(trajectory):
    return np.array([p.positions for p in trajectory.points])


def test_node_and_core_agree_on_exact_and_near_cusp_paths(launch_node, ros_node, tmp_path):
    from toas_planner_interfaces.srv import PlanTrajectory

    launch_node(NODE, "--ros-args", "-p", f"bag_directory:={tmp_path / 'bags'}",
                "-p", "require_drive_feedback:=false", wait_services=[PLAN])
    client = ros_node.create_client(PlanTrajectory, PLAN)
    for name in PATHS:
        path = suite_path(name)
        core = plan(PlanRequest(curve=path.curve, method="toas", limits=path.limits, seed=SEED))
        request = plan_request(path.curve, "toas", path.limits)
        request.seed = SEED
        reply = call_service(ros_node, client, request, timeout=180)
        traj = core.trajectory
        print(f"\n{name} [{path.limits}]: core {core.status.value} {traj.duration:.3f} s, "
              f"{len(traj.rest_points_s)} rests; node success={reply.success} "
              f"{reply.duration:.3f} s: {reply.message[:120]}")
        assert reply.success == core.ok, (name, reply.message, core.message)
        if path.expect == "unreachable":
            assert not core.ok and core.status.value == "unreachable", core.message
            # The node names the status and passes the core's reason on, where included.
            assert reply.message == f"unreachable: {core.message}", reply.message
            continue
        assert core.ok, (name, core.message)
        if path.kind == "cusp":
            assert len(traj.rest_points_s) == 1, name  # cut at the cusp, resting there
        assert reply.duration == traj.duration
        assert len(reply.trajectory.points) == traj.n_samples
        # The node plans in its worker process from the message's floats; the
        # samples agree to round-off (up to 3.6e-12 rad measured, near_cusp_02),
        # far below the 1e-6 path tolerance.
        difference = float(np.max(np.abs(_positions(reply.trajectory) - traj.q)))
        print(f"  max |q_node - q_core| = {difference:.2e} rad")
        assert difference <= 1e-9, (name, difference)
