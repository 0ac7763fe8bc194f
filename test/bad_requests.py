"""Issue 12's battery of bad plan requests, shared by the validation and the node tests.

``test_request_hardening`` sends each case through ``PlannerNodeConfig.request_inputs``
(no ROS graph); ``test_planner_node_hardening`` sends the same cases to the planner
node as a process. Both read the expected outcome from the same row.
"""

from geometry_msgs.msg import Point
from toas_planner.path.library import load_curve
from toas_planner.ros.conversions import plan_request


def diamond(method="bla", **overrides):
    """Return a PlanTrajectory request of the diamond with ``overrides`` set on it."""
    request = plan_request(load_curve("diamond"), method)
    for name, value in overrides.items():
        setattr(request, name, value)
    return request


def scaled_points(request, factor, index=None):
    """Multiply ``x`` of control point ``index`` (all when None) by ``factor``, in place."""
    for i, p in enumerate(request.control_points):
        if index is None or i == index:
            p.x *= factor
    return request


def issue_cases():
    """Return ``(name, request, text)`` for every case of issue 12.

    ``text`` is what the refusal must contain (the field it names), or None
    for a case the validation accepts: the planner decides (a plan, or a
    reason).
    """
    base = diamond()
    n_w = len(base.weights)
    out_and_back = diamond(control_points=[Point(x=0.7, y=0.0, z=1.0),
                                           Point(x=0.7, y=0.1, z=1.0),
                                           Point(x=0.7, y=0.2, z=1.0),
                                           Point(x=0.7, y=0.1, z=1.0),
                                           Point(x=0.7, y=0.0, z=1.0)],
                           knots=[0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 1.0],
                           weights=[1.0] * 5, degree=2)
    duplicated = diamond()
    duplicated.control_points[1] = Point(x=duplicated.control_points[0].x,
                                         y=duplicated.control_points[0].y,
                                         z=duplicated.control_points[0].z)
    tiny = diamond(control_points=[Point(x=0.7 + 1e-9 * (p.x - 0.7), y=1e-9 * p.y,
                                         z=1.0 + 1e-9 * (p.z - 1.0))
                                   for p in base.control_points])
    return [
        ("knots_times_1e-300", diamond(knots=[k * 1e-300 for k in base.knots]),
         "request.knots"),
        ("knots_times_1e300", diamond(knots=[k * 1e300 for k in base.knots]),
         "request.knots"),
        ("control_point_1_x_1e300", scaled_points(diamond(), 1e300, 1),
         "request.control_points[1]"),
        ("all_control_points_x_1e300", scaled_points(diamond(), 1e300),
         "request.control_points[0]"),
        ("weights_1e-300", diamond(weights=[1e-300] * n_w), None),
        ("weights_alternating_1e-200_1e200",
         diamond(weights=[1e-200 if i % 2 else 1e200 for i in range(n_w)]), "request.weights"),
        ("path_1e-9_m", tiny, "min_path_length"),
        ("out_and_back_cusp", out_and_back, None),
        ("duplicated_first_point", duplicated, None),
        ("start_velocity_1", diamond(start_velocity=1.0), "request.start_velocity"),
        ("start_velocity_1e6", diamond(start_velocity=1e6), "request.start_velocity"),
        ("end_velocity_1", diamond(end_velocity=1.0), "request.end_velocity"),
        ("degree_above_max", diamond(degree=12), "request.degree"),
        ("method_of_100000_characters", diamond(method="m" * 100_000), "request.method"),
    ]


def limit_cases():
    """Return ``(name, request, text)`` of tiny end-effector limits: the core refuses them.

    Found in a hostile-client test: a tiny limit made the trial profile
    millions of samples long (a planning worker ran out of its 3000 MB),
    or failed it with no field named. The request fields are valid; the
    plan's least duration (``api.least_duration``) is what exceeds the
    node's ``max_samples``, so the refusal comes from ``plan()`` before any
    work, naming the limit.
    """
    return [
        ("v_max_1e-4", diamond(v_max=1e-4), "v_max = 0.0001 is too small"),
        ("v_max_denormal", diamond(v_max=5e-324), "v_max = 4.94066e-324 is too small"),
        ("a_max_1e-9", diamond(a_max=1e-9), "a_max = 1e-09 is too small"),
        ("j_max_1e-9_slow", diamond(v_max=5e-4, j_max=1e-9), "j_max = 1e-09 is too small"),
    ]
