"""Issue 12's bad-input cases at the validation layer and in the core (no ROS graph).

Each case of the issue's battery is a named regression: the request is
refused by ``PlannerNodeConfig.request_inputs`` with the field named, in
bounded time and memory, or (for what only numerics can tell) the core
raises a ValueError instead of looping.
"""

import resource

import numpy as np
import pytest
from bad_requests import diamond, issue_cases, limit_cases
from toas_planner.path.arc_length import MAX_PIECES, ArcLengthPath, adaptive_simpson
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.path.bounds import PathBounds, check_path_arrays, echo
from toas_planner.path.library import load_curve
from toas_planner.ros.conversions import plan_request
from toas_planner.ros.node_config import PlannerNodeConfig

LIMIT_SETS = ("simulation", "experiment")


@pytest.fixture(scope="module")
def config():
    return PlannerNodeConfig.from_parameters({})


@pytest.mark.parametrize("name,request_,expected", issue_cases(),
                         ids=[c[0] for c in issue_cases()])
def test_issue_case_is_refused_with_its_field_named(config, name, request_, expected):
    if expected is None:
        # Uniformly scaled weights describe the same curve, a cusp or a
        # repeated point is the planner's to handle: accepted here (and
        # must not blow up later, see the core test below and the node's).
        inputs = config.request_inputs(request_, LIMIT_SETS)
        assert inputs["curve"].n_control_points == len(request_.control_points)
        return
    with pytest.raises(ValueError) as error:
        config.request_inputs(request_, LIMIT_SETS)
    assert expected in str(error.value), str(error.value)


#: The issue's cases refused with a request field named.
FIELD_CASES = [c for c in issue_cases() if (c[2] or "").startswith("request.")]


def test_there_are_cases_with_a_field_named():
    # The parametrized tests below would pass by running none.
    assert len(FIELD_CASES) >= 5


@pytest.mark.parametrize("name,request_,expected", FIELD_CASES,
                         ids=[c[0] for c in FIELD_CASES])
def test_a_goal_gets_its_fields_named_as_the_goals(config, name, request_, expected):
    # execute_path plans its goal through the same validation: the message
    # names the goal's field, written so by the validation itself.
    with pytest.raises(ValueError) as error:
        config.request_inputs(request_, LIMIT_SETS, "goal")
    field = expected.removeprefix("request.")
    assert f"goal.{field}" in str(error.value), str(error.value)
    assert "request." not in str(error.value), str(error.value)


@pytest.mark.parametrize("field", ["method", "limits"])
def test_a_client_string_is_echoed_as_sent_under_either_name(config, field):
    # Found in a hostile-client test: execute_path rewrote every "request."
    # of the message into "goal.", inside the client's own string too
    # ('bla.request.v2' came back as 'bla.goal.v2').
    sent = "bla.request.v2"
    for name in ("request", "goal"):
        with pytest.raises(ValueError) as error:
            config.request_inputs(diamond(**{field: sent}), LIMIT_SETS, name)
        message = str(error.value)
        assert message.startswith(f"{name}.{field}: unknown "), message
        assert repr(sent) in message, message


def test_uniformly_tiny_weights_give_the_diamond_itself():
    curve = load_curve("diamond")
    tiny = NurbsCurve(curve.degree, curve.knots, curve.control_points, curve.weights * 1e-300)
    assert ArcLengthPath(tiny).length == pytest.approx(ArcLengthPath(curve).length, rel=1e-9)


@pytest.mark.parametrize("field", ["method", "limits"])
def test_a_long_string_is_echoed_cut_short(config, field):
    with pytest.raises(ValueError) as error:
        config.request_inputs(diamond(**{field: "x" * 100_000}), LIMIT_SETS)
    message = str(error.value)
    assert f"request.{field}" in message
    assert len(message) < 400, len(message)
    assert "100000 characters" in message


def test_echo_keeps_short_values_whole():
    assert echo("toas") == "'toas'"
    assert echo("y" * 1000).endswith("(1000 characters)")


def test_valid_requests_still_pass(config):
    inputs = config.request_inputs(diamond(), LIMIT_SETS)
    assert inputs["curve"].n_control_points == 9
    butterfly = plan_request(load_curve("butterfly"), "toas")
    assert config.request_inputs(butterfly, LIMIT_SETS)["curve"].degree == 3


def test_bounds_reject_what_they_name():
    curve = load_curve("diamond")
    args = (curve.degree, curve.knots, curve.control_points, curve.weights)
    check_path_arrays(*args, PathBounds())  # the diamond passes
    cases = [
        (PathBounds(max_degree=1), "degree"),
        (PathBounds(workspace_max=(0.5, 4.0, 4.0)), "control_points[0]"),
        (PathBounds(min_path_length=10.0), "control_points:"),
        (PathBounds(max_weight_ratio=1.0), "weights"),
        (PathBounds(max_knot_domain=0.5), "knots"),
        (PathBounds(max_abs_knot=0.5), "knots[7]"),
        (PathBounds(min_knot_span_ratio=0.3), "knots[3]"),
    ]
    for bounds, field in cases:
        with pytest.raises(ValueError) as error:
            check_path_arrays(*args, bounds, prefix="")
        assert str(error.value).startswith(field), (field, str(error.value))


def test_bounds_validate_themselves():
    for kwargs in ({"workspace_min": (0, 0, 0), "workspace_max": (0, 1, 1)},
                   {"max_degree": 0}, {"min_path_length": float("nan")},
                   {"max_weight_ratio": 0.5}):
        with pytest.raises(ValueError):
            PathBounds(**kwargs)


def test_node_parameters_carry_the_bounds_and_reject_bad_ones():
    config = PlannerNodeConfig.from_parameters({"path_bounds.max_degree": 3,
                                                "planning_timeout": 2.5,
                                                "plan_queue_depth": 4})
    assert config.path_bounds.max_degree == 3
    assert config.planning_timeout == 2.5 and config.plan_queue_depth == 4
    for name, value in (("planning_timeout", 0.0), ("plan_queue_depth", 0),
                        ("path_bounds.min_path_length", -1.0),
                        ("planning_memory_limit_mb", 10)):
        with pytest.raises(ValueError) as error:
            PlannerNodeConfig.from_parameters({name: value})
        assert name.split(".")[0] in str(error.value)


# -- the core's own bounds ---------------------------------------------------------

def _address_space_limit(nbytes):
    """Context: limit this process's address space growth (restored after)."""
    class Limit:
        def __enter__(self):
            self.old = resource.getrlimit(resource.RLIMIT_AS)
            with open("/proc/self/statm") as f:
                current = int(f.read().split()[0]) * resource.getpagesize()
            resource.setrlimit(resource.RLIMIT_AS, (current + nbytes, self.old[1]))

        def __exit__(self, *exc):
            resource.setrlimit(resource.RLIMIT_AS, self.old)
    return Limit()


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_adaptive_simpson_refuses_a_non_finite_integrand(bad):
    def speed(u):
        values = np.ones_like(u)
        values[u > 0.3] = bad
        return values

    with pytest.raises(ValueError, match="not finite"):
        adaptive_simpson(speed, np.array([[0.0, 1.0]]), 1e-9)


def test_adaptive_simpson_stops_at_its_piece_budget_within_bounded_memory():
    # Noise never passes the Richardson test: before the budget the active
    # pieces doubled at every depth up to 2**30.
    rng = np.random.default_rng(12)

    def speed(u):
        return 1.0 + rng.random(np.shape(u))

    with _address_space_limit(2_000_000_000):
        with pytest.raises(ValueError, match=f"{MAX_PIECES} Simpson pieces"):
            adaptive_simpson(speed, np.array([[0.0, 1.0]]), 1e-12)


def test_arc_length_of_the_issue_curves_fails_fast_or_not_at_all():
    # The curves the validation layer now refuses, built directly: the core
    # must raise (never loop or exhaust memory) or give a finite length.
    curve = load_curve("diamond")
    points = curve.control_points.copy()
    points[1, 0] *= 1e300
    weights = np.where(np.arange(curve.n_control_points) % 2, 1e-200, 1e200)
    cases = [NurbsCurve(curve.degree, curve.knots * 1e-300, curve.control_points,
                        curve.weights),
             NurbsCurve(curve.degree, curve.knots * 1e300, curve.control_points,
                        curve.weights),
             NurbsCurve(curve.degree, curve.knots, points, curve.weights),
             NurbsCurve(curve.degree, curve.knots, curve.control_points, weights)]
    with _address_space_limit(2_000_000_000):
        for case in cases:
            try:
                length = ArcLengthPath(case).length
            except ValueError as exc:
                assert "curve" in str(exc)
            else:
                assert np.isfinite(length)


@pytest.mark.parametrize("field, value", [
    ("v_max", -0.1), ("v_max", 0.3), ("a_max", float("nan")), ("a_max", 1e9),
    ("j_max", float("inf")), ("j_max", -1.0), ("speed_scale", 1.5), ("speed_scale", -0.2),
    ("speed_scale", 0.01), ("speed_scale", float("nan")),
])
def test_per_request_limits_and_speed_scale_are_checked_with_the_field_named(config, field,
                                                                             value):
    with pytest.raises(ValueError) as error:
        config.request_inputs(diamond(**{field: value}), LIMIT_SETS)
    assert f"request.{field}" in str(error.value), str(error.value)


def test_per_request_limits_lower_the_configured_ones(config):
    configured = config.end_effector_limits["simulation"]
    inputs = config.request_inputs(diamond(), LIMIT_SETS)
    assert inputs["ee_limits"] == configured and not inputs["v_max_cap"]
    assert inputs["speed_scale"] == 1.0
    inputs = config.request_inputs(diamond(v_max=0.1, j_max=5.0, speed_scale=0.5), LIMIT_SETS)
    assert inputs["ee_limits"] == (0.1, configured[1], 5.0)
    assert inputs["v_max_cap"] and inputs["speed_scale"] == 0.5
    # The start speed is checked against the request's own v_max.
    with pytest.raises(ValueError, match="request.start_velocity"):
        config.request_inputs(diamond(v_max=0.1, start_velocity=0.15), LIMIT_SETS)


def test_the_default_orientation_is_the_cores_exact_matrix_and_others_are_kept():
    """A request for the default orientation plans what plan() does by default.

    The quaternion's matrix has 2.2e-16 round-off against the core's exact
    default, and the TOAS back-off search may decide differently on it
    (near_cusp_00 moved by 1.5e-4 rad at the same duration).
    """
    import math

    from toas_planner.kinematics.link_transforms import rotation_from_xyzw
    from toas_planner.kinematics.robot import default_tool_rotation

    half = math.sqrt(0.5)
    assert np.any(rotation_from_xyzw(0.0, half, 0.0, half) != default_tool_rotation())
    for values in ({}, {"default_orientation": [0.0, half, 0.0, half]},
                   {"default_orientation": [0.0, -half, 0.0, -half]}):  # the same rotation
        config = PlannerNodeConfig.from_parameters(values)
        np.testing.assert_array_equal(config.default_rotation, default_tool_rotation())
    tilted = [0.0, math.sin(0.4), 0.0, math.cos(0.4)]
    config = PlannerNodeConfig.from_parameters({"default_orientation": tilted})
    np.testing.assert_array_equal(config.default_rotation, rotation_from_xyzw(*tilted))


@pytest.mark.parametrize("name,request_,expected", limit_cases(),
                         ids=[c[0] for c in limit_cases()])
def test_a_tiny_end_effector_limit_is_refused_by_the_core_before_any_work(
        config, name, request_, expected):
    # The node's request passes validation (each field is a valid number);
    # plan() with the node's max_samples refuses it at once, naming the
    # limit, within bounded memory (1.5 GB here; the trial profile of
    # v_max 1e-4 took more than 3000 MB).
    from toas_planner.planner.api import PlanRequest, plan
    from toas_planner.planner.planner_config import EndEffectorLimits

    inputs = config.request_inputs(request_, LIMIT_SETS)
    with _address_space_limit(1_500_000_000):
        with pytest.raises(ValueError) as error:
            plan(PlanRequest(curve=inputs["curve"], method=inputs["method"],
                             ee_limits=EndEffectorLimits(*inputs["ee_limits"]),
                             max_samples=config.max_samples))
    assert expected in str(error.value), str(error.value)
    assert f"max_samples = {config.max_samples}" in str(error.value)


@pytest.mark.parametrize("seed", range(12))
def test_the_least_duration_is_below_every_planned_duration(seed):
    # The second source of truth: durations actually planned (BLA, TSS, TOAS)
    # on generated paths under drawn end-effector limits, from rest to rest.
    from toas_planner.path.suite import generate_suite
    from toas_planner.planner.api import PlanRequest, PlanStatus, least_duration, plan
    from toas_planner.planner.planner_config import EndEffectorLimits

    rng = np.random.default_rng([20261218, 4, seed])
    paths = [p for p in generate_suite(20261214) if p.expect == "plan"
             and p.kind in ("random", "circle", "line", "arc", "tiny")]
    path = paths[int(rng.integers(len(paths)))]
    ee = EndEffectorLimits(float(rng.uniform(0.02, 0.3)), float(rng.uniform(0.2, 2.0)),
                           float(rng.uniform(2.0, 20.0)))
    v_end = 0.0  # (a drawn end speed may be unreachable under the joint limits)
    method = ("bla", "tss", "toas")[seed % 3]
    r = plan(PlanRequest(curve=path.curve, method=method, limits=path.limits, ee_limits=ee,
                         v_end=v_end))
    assert r.status in (PlanStatus.SUCCESS, PlanStatus.LIMITS_VIOLATED), r.message
    length = ArcLengthPath(path.curve).length
    least, which = least_duration(length, 0.0, v_end, ee)
    assert which in ("v_max", "a_max", "j_max")
    # (TOAS may pass v_max where the joints allow: only its a_max bound holds.)
    bound = least if method != "toas" else least_duration(
        length, 0.0, v_end, EndEffectorLimits(1e9, ee.a_max, ee.j_max))[0]
    assert 0.0 < bound <= r.trajectory.duration + 1e-9, (path.name, method, bound)


@pytest.mark.parametrize("seed", range(4))
def test_the_least_duration_holds_with_speeds_at_both_ends(seed):
    # Symmetric S-curves (TSS) of random segments with non-zero boundary
    # speeds keep every end-effector limit: none is faster than the bound.
    from toas_planner.planner.api import least_duration
    from toas_planner.planner.planner_config import EndEffectorLimits
    from toas_planner.scurve import plan_symmetric
    from toas_planner.scurve.result import SCurveStatus

    rng = np.random.default_rng([20261218, 6, seed])
    planned = 0
    for _ in range(300):
        ee = EndEffectorLimits(float(rng.uniform(0.05, 1.0)), float(rng.uniform(0.3, 3.0)),
                               float(10.0 ** rng.uniform(0.5, 2.0)))
        vs, ve = (float(v) for v in rng.uniform(0.0, ee.v_max, 2))
        L = float(10.0 ** rng.uniform(-3.0, 0.5))
        r = plan_symmetric(L, vs, ve, ee.v_max, ee.a_max, ee.j_max)
        if r.status is not SCurveStatus.SUCCESS or abs(r.profile.v_end - ve) > 1e-9:
            continue  # (an end speed relaxed: another request)
        planned += 1
        least, _ = least_duration(L, vs, ve, ee)
        assert least <= r.profile.duration * (1.0 + 1e-12), (L, vs, ve, ee)
    assert planned > 150
