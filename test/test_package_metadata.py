"""Package metadata: package.xml, console scripts, installed data files."""

import configparser
import sys
from importlib import metadata
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

REPO_ROOT = Path(__file__).resolve().parent.parent

#: ROS message/service packages the nodes import at run time.
ROS_RUN_DEPENDS = {"rclpy", "std_srvs", "geometry_msgs", "nav_msgs", "sensor_msgs",
                   "trajectory_msgs", "diagnostic_msgs", "toas_planner_interfaces"}


def test_package_xml_parses_with_real_dependencies():
    package = parse_package(str(REPO_ROOT / "package.xml"))
    package.validate()
    assert package.name == "toas_planner"
    assert package.package_format == 3
    assert package.get_build_type() == "ament_python"
    run = {d.name for d in package.exec_depends}
    assert ROS_RUN_DEPENDS <= run
    assert {"python3-numpy", "python3-scipy"} <= run
    assert "python3-pytest" in {d.name for d in package.test_depends}


def test_interfaces_package_xml_parses():
    package = parse_package(str(REPO_ROOT / "toas_planner_interfaces" / "package.xml"))
    package.validate()
    assert package.get_build_type() == "ament_cmake"
    assert "rosidl_interface_packages" in {g.name for g in package.member_of_groups}
    srv = (REPO_ROOT / "toas_planner_interfaces" / "srv" / "PlanTrajectory.srv").read_text()
    request, response = srv.split("\n---\n")
    for field in ("uint32 degree", "float64[] knots", "geometry_msgs/Point[] control_points",
                  "float64[] weights", "geometry_msgs/Quaternion orientation",
                  "float64 start_velocity", "float64 end_velocity", "string method",
                  "string limits", "bool execute"):
        assert field in request
    for field in ("bool success", "string message",
                  "trajectory_msgs/JointTrajectory trajectory", "float64 duration",
                  "float64 planning_time", "uint32 segments", "float64 max_velocity_ratio",
                  "float64 max_acceleration_ratio"):
        assert field in response


def _console_scripts():
    dist = metadata.distribution("toas_planner")
    return {ep.name: ep for ep in dist.entry_points if ep.group == "console_scripts"}


def test_declared_console_scripts_import_and_are_callable():
    scripts = _console_scripts()
    assert {"toas", "planner_node", "servo_bridge", "topic_echo"} <= set(scripts)
    for name, entry_point in scripts.items():
        target = entry_point.load()
        assert callable(target), name
        assert (Path(sys.prefix) / "bin" / name).exists(), name  # .venv/bin/toas


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    config = configparser.ConfigParser()
    config.read(REPO_ROOT / "setup.cfg")
    assert config["install"]["install_scripts"] == "$base/lib/toas_planner"
    assert config["develop"]["script_dir"] == "$base/lib/toas_planner"


@pytest.mark.parametrize("relative", [
    "package.xml", "urdf/toas_9dof.urdf", "config/fastdds_loopback.xml",
    "config/joint_limits.yaml", "config/paths/diamond.yaml", "config/paths/butterfly.yaml",
])
def test_data_files_install_to_share_and_ament_index_finds_them(relative):
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory("toas_planner"))
    assert share == Path(sys.prefix) / "share" / "toas_planner"
    installed = share / relative
    assert installed.is_file(), installed
    assert installed.read_bytes() == (REPO_ROOT / relative).read_bytes(), \
        f"{installed} is stale: run make setup"
