"""Message conversions and node parameter validation (no ROS graph needed)."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Quaternion
from scipy.spatial.transform import Rotation
from toas_planner.path.library import load_curve
from toas_planner.ros import conversions
from toas_planner.ros.node_config import PlannerNodeConfig


def test_quaternion_to_rotation_agrees_with_scipy_both_ways():
    rng = np.random.default_rng(1234)
    for xyzw in Rotation.random(50, random_state=rng).as_quat():
        q = Quaternion(x=xyzw[0], y=xyzw[1], z=xyzw[2], w=xyzw[3])
        R = conversions.rotation_from_quaternion(q)
        np.testing.assert_allclose(R, Rotation.from_quat(xyzw).as_matrix(), atol=1e-12)
        back = conversions.quaternion_from_rotation(R)
        back = np.array([back.x, back.y, back.z, back.w])
        assert min(np.abs(back - xyzw).max(), np.abs(back + xyzw).max()) < 1e-12


def test_all_zero_quaternion_means_default_and_bad_ones_are_named():
    assert conversions.rotation_from_quaternion(Quaternion(x=0.0, y=0.0, z=0.0, w=0.0)) is None
    with pytest.raises(ValueError, match="request.orientation must be a unit quaternion"):
        conversions.rotation_from_quaternion(Quaternion(x=0.0, y=2.0, z=0.0, w=0.0))
    with pytest.raises(ValueError, match="request.orientation must be finite"):
        conversions.rotation_from_quaternion(Quaternion(x=math.nan, y=0.0, z=0.0, w=1.0))


def test_plan_request_round_trips_the_curve():
    curve = load_curve("butterfly")
    request = conversions.plan_request(curve, "bla", "experiment", execute=True)
    rebuilt = conversions.curve_from_request(request, max_control_points=100)
    assert rebuilt.degree == curve.degree
    np.testing.assert_array_equal(rebuilt.knots, curve.knots)
    np.testing.assert_array_equal(rebuilt.control_points, curve.control_points)
    np.testing.assert_array_equal(rebuilt.weights, curve.weights)
    assert (request.method, request.limits, request.execute) == ("bla", "experiment", True)
    with pytest.raises(ValueError, match="more than the configured limit of 50"):
        conversions.curve_from_request(request, max_control_points=50)


def test_trajectory_message_times_are_nanosecond_exact():
    t = 0.005 * np.arange(2001)
    q = np.random.default_rng(5).normal(size=(t.size, 9))
    msg = conversions.joint_trajectory_msg([f"j{i}" for i in range(9)], t, q, 2 * q, 3 * q)
    stamps = [p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec
              for p in msg.points]
    assert stamps == [5_000_000 * k for k in range(t.size)]
    np.testing.assert_array_equal(msg.points[1234].positions, q[1234])
    np.testing.assert_array_equal(msg.points[1234].accelerations, 3 * q[1234])


def test_series_message_round_trip():
    series = {"s_m": np.linspace(0.0, 1.0, 7), "v_lim_m_s": np.arange(7.0)}
    back = conversions.series_from_msg(conversions.series_msg(series))
    assert list(back) == ["s_m", "v_lim_m_s"]
    for key in series:
        np.testing.assert_array_equal(back[key], series[key])
    with pytest.raises(ValueError, match="same length"):
        conversions.series_msg({"a": [1.0], "b": [1.0, 2.0]})


def test_node_parameters_defaults_are_valid():
    config = PlannerNodeConfig.from_parameters({})
    np.testing.assert_allclose(config.default_rotation,
                               [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]], atol=1e-12)
    assert config.sample_period == 0.005
    assert set(config.end_effector_limits) == {"simulation", "experiment"}


@pytest.mark.parametrize("name, value, message", [
    ("sample_period", -1.0, "sample_period"),
    ("sample_period", 5, "sample_period"),
    ("end_effector_limits.simulation", [0.2, -1.0, 2.0], "end_effector_limits.simulation"),
    ("end_effector_limits.experiment", [0.2, 1.0], "end_effector_limits.experiment"),
    ("default_limits", "lab", "default_limits"),
    ("woa.agents", -3, "woa.agents"),
    ("default_orientation", [0.0, 0.0, 0.0, 0.0], "default_orientation"),
    ("default_orientation", [0.0, 3.0, 0.0, 0.0], "default_orientation"),
    ("max_samples", 0, "max_samples"),
    ("settle_time", -0.5, "settle_time"),
    ("command_lead", -0.01, "command_lead"),
    ("command_lead", 2.0, "command_lead"),
    ("tool_frame", "", "tool_frame"),
])
def test_invalid_parameters_are_named(name, value, message):
    with pytest.raises(ValueError, match=message):
        PlannerNodeConfig.from_parameters({name: value})


def test_the_bag_directory_is_made_absolute_at_start(tmp_path, monkeypatch):
    # Found in a hostile-client test: a result's ``bag`` was relative to the
    # planner's working directory ("bags/toas_..."), useless to its client.
    import os

    monkeypatch.chdir(tmp_path)
    assert PlannerNodeConfig.from_parameters({}).bag_directory == str(tmp_path / "bags")
    assert PlannerNodeConfig.from_parameters(
        {"bag_directory": "~/b"}).bag_directory == os.path.expanduser("~/b")
    assert PlannerNodeConfig.from_parameters({"bag_directory": ""}).bag_directory == ""


def test_request_inputs_validate_fields_by_name():
    config = PlannerNodeConfig.from_parameters({})
    request = conversions.plan_request(load_curve("diamond"))
    inputs = config.request_inputs(request, ("simulation", "experiment"))
    assert inputs["method"] == "toas" and inputs["limits"] == "simulation"
    assert inputs["seed"] == config.woa_seed
    np.testing.assert_array_equal(inputs["rotation"], config.default_rotation)
    for field, value, match in [("method", "fast", "request.method"),
                                ("limits", "lab", "request.limits"),
                                ("end_velocity", math.inf, "request.end_velocity")]:
        bad = conversions.plan_request(load_curve("diamond"))
        setattr(bad, field, value)
        with pytest.raises(ValueError, match=match):
            config.request_inputs(bad, ("simulation", "experiment"))


def test_node_end_effector_limits_come_from_the_planner_config_with_overrides():
    import yaml
    from toas_planner.planner.planner_config import load_planner_defaults
    from toas_planner.resources import config_path

    planner = load_planner_defaults().end_effector
    node_file = yaml.safe_load(config_path("toas_planner.yaml").read_text())
    # One source: the node's parameter file does not repeat the limits.
    assert "end_effector_limits" not in node_file["toas_planner"]["ros__parameters"]
    defaults = PlannerNodeConfig.from_parameters({}).end_effector_limits
    assert set(defaults) == set(planner)
    for name, ee in planner.items():
        assert defaults[name] == (ee.v_max, ee.a_max, ee.j_max), name
    # An override replaces its set only.
    overridden = PlannerNodeConfig.from_parameters(
        {"end_effector_limits.simulation": [0.1, 0.5, 5.0]}).end_effector_limits
    assert overridden["simulation"] == (0.1, 0.5, 5.0)
    assert overridden["experiment"] == defaults["experiment"]


def test_every_node_parameter_has_a_description():
    from toas_planner.ros.node_config import PARAMETER_DESCRIPTIONS

    missing = [name for name in PlannerNodeConfig.parameter_defaults()
               if not PARAMETER_DESCRIPTIONS.get(name, ("",))[0]]
    assert not missing, (f"describe {missing} in node_config.PARAMETER_DESCRIPTIONS "
                         "(ros2 param describe shows it)")


def test_a_request_without_a_seed_plans_with_the_cores_seed_as_toas_plan_does():
    import dataclasses

    import yaml
    from ros_testing import REPO_ROOT
    from toas_planner.planner.api import PlanRequest

    shipped = yaml.safe_load((REPO_ROOT / "config" / "toas_planner.yaml").read_text())
    woa_seed = shipped["toas_planner"]["ros__parameters"]["woa"]["seed"]
    core_seed = {f.name: f.default for f in dataclasses.fields(PlanRequest)}["seed"]
    assert woa_seed == PlannerNodeConfig.parameter_defaults()["woa.seed"] == core_seed
    config = PlannerNodeConfig.from_parameters({"woa.seed": woa_seed})
    request = conversions.plan_request(load_curve("diamond"), "toas")
    assert request.seed == 0
    assert config.request_inputs(request, ("simulation",))["seed"] == core_seed
    request.seed = 5  # a request's own seed wins
    assert config.request_inputs(request, ("simulation",))["seed"] == 5
    # A configured seed serves requests that leave theirs at 0.
    configured = PlannerNodeConfig.from_parameters({"woa.seed": 7})
    request.seed = 0
    assert configured.request_inputs(request, ("simulation",))["seed"] == 7


def test_the_woa_parameters_say_they_apply_where_no_seed_is_feasible():
    # With a feasible seed a toas segment search runs config/woa.yaml's
    # seeded_iterations (0: no WOA), whatever woa.iterations says (toas_paper
    # runs woa.iterations in every search); the description `ros2 param
    # describe` shows must say so.
    from toas_planner.ros.node_config import PARAMETER_DESCRIPTIONS
    from toas_planner.scurve import load_options

    defaults = load_options()
    options = PlannerNodeConfig.from_parameters(
        {"woa.agents": 30, "woa.iterations": 40}).woa_options(defaults)
    assert (options.population_size, options.iterations) == (30, 40)
    assert options.seeded_iterations == defaults.seeded_iterations == 0
    text = PARAMETER_DESCRIPTIONS["woa.iterations"][0]
    assert "no feasible seed" in text and "seeded_iterations" in text
    assert "every segment search of toas_paper" in text
    assert "woa.iterations" in PARAMETER_DESCRIPTIONS["woa.agents"][0]
