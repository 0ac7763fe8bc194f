"""``toas report``: figures and summary.md from a bag recorded in the test.

The bag is written with the project's BagWriter from real ROS message
objects built by the planner node's own converters, with synthetic arrays
whose review numbers are known in closed form: joint speeds at exactly half
the ``simulation`` limits, one command 3 ms late, one command lost, and
measured joints equal to the plan but with joint1 offset by a known angle
and the joint names in reverse order.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from toas_planner.cli import main
from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.review.report import FIGURE_SPECS, SUMMARY_FILENAME, write_report
from toas_planner.kinematics.robot import RobotModel
from toas_planner.ros import conversions
from toas_planner.ros.bag_writer import BagWriter

from builtin_interfaces.msg import Time  # noqa: I100
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

T_START_NS = 1_765_000_000_000_000_000
TS = 0.005
N = 201  # 1 s of 5 ms samples
LATE_K, LATE_S = 50, 0.003
OFFSET_RAD = 1e-3  # measured joint1 - planned joint1
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ALL_TOPICS = ("/toas_planner/planned_trajectory", "/toas_planner/path",
              "/toas_planner/velocity_limit", "/toas_planner/planned_speed",
              "/toas_planner/segment_boundaries", "/joint_commands", "/joint_states",
              "/diagnostics")


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


@pytest.fixture(scope="module")
def plan(robot):
    """A 1 s rest-to-rest motion: qd peaks at exactly half the simulation limits."""
    limits = load_joint_limits("simulation", robot)
    t = TS * np.arange(N)
    amplitude = limits.velocity / np.pi  # qd = amplitude pi/2 sin(pi t): peak v/2 at t = 0.5
    phase = (1.0 - np.cos(np.pi * t)) / 2.0
    q = robot.home_configuration() + np.outer(phase, amplitude)
    qd = np.outer(np.pi / 2.0 * np.sin(np.pi * t), amplitude)
    qdd = np.outer(np.pi ** 2 / 2.0 * np.cos(np.pi * t), amplitude)
    length = 0.3
    return dict(t=t, q=q, qd=qd, qdd=qdd, names=list(robot.joint_names), limits=limits,
                s=length * phase, sd=length * np.pi / 2.0 * np.sin(np.pi * t),
                sdd=length * np.pi ** 2 / 2.0 * np.cos(np.pi * t),
                boundaries=np.array([0.0, 0.1, 0.3]))


def _time(t_ns):
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _diagnostics(received, sent=None):
    msg = DiagnosticArray()
    msg.status = [DiagnosticStatus(name="servo_bridge: joint1", values=[
        KeyValue(key="commands_received", value=str(received))])]
    if sent is not None:
        msg.status.append(DiagnosticStatus(name="toas_planner: command streamer", values=[
            KeyValue(key=k, value=v) for k, v in (
                ("sent", str(sent)), ("planned", str(N)), ("lateness_p50_ms", "0.1000"),
                ("lateness_p99_ms", "2.5000"), ("lateness_max_ms", "3.0000"),
                ("started", f"{T_START_NS * 1e-9:.6f}"))]))
    return msg


def record_bag(directory, plan, robot, skip=()):
    """Write the synthetic execution's bag, leaving out the topics in ``skip``."""
    names = plan["names"]
    rotation, _ = robot.fk(plan["q"][0], robot.make_data())
    stamp = _time(T_START_NS - 200_000_000)
    latched = {
        "/toas_planner/planned_trajectory": conversions.joint_trajectory_msg(
            names, plan["t"], plan["q"], plan["qd"], plan["qdd"]),
        "/toas_planner/path": conversions.path_msg(
            np.array([robot.fk(q, robot.make_data())[1] for q in plan["q"][::10]]),
            rotation, "base_link", stamp),
        "/toas_planner/velocity_limit": conversions.series_msg(
            {"s_m": np.linspace(0.0, 0.3, 61), "v_lim_m_s": np.full(61, 0.6)}),
        "/toas_planner/planned_speed": conversions.series_msg(
            {"t_s": plan["t"], "s_m": plan["s"], "sd_m_s": plan["sd"],
             "sdd_m_s2": plan["sdd"]}),
        "/toas_planner/segment_boundaries": conversions.series_msg(
            {"s_m": plan["boundaries"]}),
    }
    types = {"/joint_commands": "sensor_msgs/msg/JointState",
             "/joint_states": "sensor_msgs/msg/JointState",
             "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"}
    with BagWriter(directory) as bag:
        for topic in ALL_TOPICS:
            if topic in skip:
                continue
            type_name = types.get(topic) or (
                f"{type(latched[topic]).__module__.split('.')[0]}/msg/"
                f"{type(latched[topic]).__name__}")
            bag.add_topic(topic, type_name)
        for topic, msg in latched.items():
            if topic not in skip:
                bag.write(topic, msg, log_time_ns=T_START_NS - 100_000_000)
        if "/diagnostics" not in skip:
            bag.write("/diagnostics", _diagnostics(0), log_time_ns=T_START_NS - 50_000_000)
        # Joint states, joint names reversed; at rest before and after the motion.
        reverse = names[::-1]
        q_meas = plan["q"].copy()
        q_meas[:, 0] += OFFSET_RAD
        for k in range(-20, N + 20):
            i = min(max(k, 0), N - 1)
            t_ns = T_START_NS + k * 5_000_000
            if "/joint_states" not in skip:
                qd = plan["qd"][i] if 0 <= k < N else np.zeros(len(names))
                msg = conversions.joint_state_msg(reverse, q_meas[i][::-1], qd[::-1],
                                                  _time(t_ns))
                bag.write("/joint_states", msg, log_time_ns=t_ns + 1_000_000)
            if 0 <= k < N and "/joint_commands" not in skip:
                sent_ns = t_ns + (int(LATE_S * 1e9) if k == LATE_K else 0)
                bag.write("/joint_commands", conversions.joint_state_msg(
                    names, plan["q"][k], plan["qd"][k], _time(sent_ns)), log_time_ns=sent_ns)
        if "/diagnostics" not in skip:
            end_ns = T_START_NS + (N + 20) * 5_000_000
            bag.write("/diagnostics", _diagnostics(N - 1, sent=N), log_time_ns=end_ns)
    return Path(directory)


def _check_png(path, min_size=(400, 300)):
    path = Path(path)
    assert path.is_file(), path
    assert path.read_bytes()[:8] == PNG_SIGNATURE, path
    with Image.open(path) as image:
        image.verify()
    with Image.open(path) as image:
        width, height = image.size
        assert image.format == "PNG"
        # Not blank: a drawn figure has many distinct colours.
        colours = image.convert("RGB").getcolors(maxcolors=1 << 20)
    assert min_size[0] <= width <= 4000 and min_size[1] <= height <= 4000, (width, height)
    assert colours is None or len(colours) > 50, f"{path.name}: {len(colours)} colours"
    assert path.stat().st_size > 10_000, path


@pytest.fixture(scope="module")
def full_report(tmp_path_factory, plan, robot):
    bag = record_bag(tmp_path_factory.mktemp("bags") / "full", plan, robot)
    return write_report(bag, tmp_path_factory.mktemp("report"), robot=robot)


def test_every_figure_is_a_valid_png(full_report):
    assert [f.name for f in full_report.figures] == [spec[0] for spec in FIGURE_SPECS]
    assert full_report.skipped == ()
    assert full_report.warnings == ()
    for figure in full_report.figures:
        _check_png(figure.path)


def test_summary_numbers_match_the_recorded_execution(full_report, plan, robot):
    s = full_report.summary
    assert s["planned_duration_s"] == pytest.approx(TS * (N - 1), abs=1e-12)
    assert s["path_length_m"] == pytest.approx(0.3, abs=1e-12)
    assert s["segments"] == 2
    assert (s["commands_sent"], s["commands_received"], s["commands_lost"]) == (N, N - 1, 1)
    assert s["commands_recorded"] == N
    # One command 3 ms late against a 5 ms grid, all others on time.
    assert s["stamp_lateness_max_ms"] == pytest.approx(LATE_S * 1e3, abs=1e-3)
    assert s["stamp_lateness_p50_ms"] == pytest.approx(0.0, abs=1e-3)
    assert s["lateness_max_ms"] == 3.0  # the streamer's own, from /diagnostics
    # Inferred: the plan is at half of 'simulation', 4x over 'experiment'.
    assert s["limit_set"] == "simulation" and s["limit_set_inferred"]
    assert s["max_planned_velocity_ratio"] == pytest.approx(0.5, rel=1e-9)
    # Tracking: measured = plan + OFFSET on joint1, so the position error of
    # each sample is |p(q + offset e1) - p(q)|, computed here directly.
    data = robot.make_data()
    shifted = plan["q"].copy()
    shifted[:, 0] += OFFSET_RAD
    expected = np.array([np.linalg.norm(robot.fk(a, data)[1] - robot.fk(b, data)[1])
                         for a, b in zip(shifted, plan["q"])])
    assert s["tracking_samples"] == N
    assert s["tracking_max_position_m"] == pytest.approx(expected.max(), rel=1e-6)
    assert s["tracking_mean_position_m"] == pytest.approx(expected.mean(), rel=1e-6)
    # A pure rotation of joint1 turns the tool by the same angle.
    assert s["tracking_max_orientation_rad"] == pytest.approx(OFFSET_RAD, rel=1e-6)


def test_summary_md_lists_every_figure(full_report):
    text = Path(full_report.summary_md).read_text(encoding="utf-8")
    assert Path(full_report.summary_md).name == SUMMARY_FILENAME
    for figure in full_report.figures:
        assert f"]({Path(figure.path).name})" in text
    assert "sent 201, received 200, late n/a, lost 1" in text  # a wall bridge: no late count
    assert "Not drawn" not in text


def test_missing_topics_still_draw_what_they_can(tmp_path, plan, robot, capsys):
    bag = record_bag(tmp_path / "partial", plan, robot,
                     skip=("/joint_states", "/toas_planner/velocity_limit"))
    out = tmp_path / "report"
    code = main(["report", str(bag), "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    report = json.loads(captured.out)
    drawn = [f["name"] for f in report["figures"]]
    assert drawn == ["ee_speed", "joint_limits", "joint_averages", "arm_along_path"]
    assert [s["name"] for s in report["skipped"]] == ["tracking_error"]
    assert "/joint_states" in report["skipped"][0]["reason"]
    warnings = [line for line in captured.err.splitlines() if "warning" in line]
    assert any("tracking_error" in w and "/joint_states" in w for w in warnings), captured.err
    assert any("/toas_planner/velocity_limit" in w for w in warnings), captured.err
    for figure in report["figures"]:
        _check_png(figure["path"])
    text = (out / SUMMARY_FILENAME).read_text(encoding="utf-8")
    assert "Not drawn" in text and "/joint_states" in text


def test_missing_plan_speed_skips_the_speed_figure(tmp_path, plan, robot):
    bag = record_bag(tmp_path / "no_speed", plan, robot,
                     skip=("/toas_planner/planned_speed", "/joint_commands"))
    report = write_report(bag, tmp_path / "report", robot=robot)
    assert [s.name for s in report.skipped] == ["ee_speed"]
    assert "/toas_planner/planned_speed" in report.skipped[0].reason
    # Without /joint_commands the streamer's start time aligns the measurements.
    assert any("/joint_commands" in w for w in report.warnings)
    assert report.summary["tracking_max_orientation_rad"] == pytest.approx(OFFSET_RAD,
                                                                           rel=1e-6)


@pytest.mark.parametrize("make", ["missing", "empty_dir", "file", "garbage_mcap"])
def test_bad_bag_paths_are_one_line_errors(tmp_path, capsys, make):
    target = tmp_path / "bag"
    if make == "empty_dir":
        target.mkdir()
    elif make == "file":
        target.write_text("not a bag\n")
    elif make == "garbage_mcap":
        target.mkdir()
        (target / "bag_0.mcap").write_bytes(b"definitely not mcap")
    code = main(["report", str(target), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("toas report: error:"), captured.err
    assert not (tmp_path / "out").exists()


def test_unknown_limit_set_is_an_error(tmp_path, plan, robot, capsys):
    bag = record_bag(tmp_path / "bag", plan, robot)
    code = main(["report", str(bag), "--out", str(tmp_path / "out"), "--limits", "fast"])
    captured = capsys.readouterr()
    assert code == 2
    assert "fast" in captured.err and len(captured.err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_arm_along_path_is_the_fk_chain_with_its_tool_on_the_path(tmp_path, plan, robot):
    from toas_planner.review.bag_data import load_execution
    from toas_planner.review.report import ARM_INSTANTS, arm_along_path

    bag = record_bag(tmp_path / "arm", plan, robot)
    data = load_execution(bag)
    fk = robot.make_data()
    tool = np.array([robot.fk(q, fk)[1] for q in plan["q"]])
    arm = arm_along_path(data, robot)  # planned configurations
    assert arm.source == "planned" and arm.arms.shape == (ARM_INSTANTS, 11, 3)
    np.testing.assert_allclose(arm.path_points, tool, atol=1e-12)
    np.testing.assert_allclose(arm.arms[:, 0], 0.0, atol=1e-15)  # the base
    for arm_tip, t in zip(arm.arms[:, -1], arm.times):
        k = int(round(t / TS))
        np.testing.assert_allclose(arm_tip, tool[k], atol=1e-12)  # on the path
    # Each link is a rigid segment: its length does not change along the path.
    lengths = np.linalg.norm(np.diff(arm.arms, axis=1), axis=2)
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape), atol=1e-12)
    # Measured: the configurations are the joint states (plan + offset on joint 1).
    t_meas = np.arange(N) * TS
    q_meas = plan["q"].copy()
    q_meas[:, 0] += OFFSET_RAD
    measured = arm_along_path(data, robot, t_meas, q_meas)
    assert measured.source == "measured"
    for arm_tip, t in zip(measured.arms[:, -1], measured.times):
        np.testing.assert_allclose(arm_tip, robot.fk(q_meas[int(round(t / TS))], fk)[1],
                                   atol=1e-12)
    assert measured.tool_trace.shape == (N, 3)


def test_typed_views_are_the_recorded_arrays_or_none(tmp_path, plan, robot):
    from toas_planner.review.bag_data import load_execution
    from toas_planner.review.report import arm_along_path

    data = load_execution(record_bag(tmp_path / "full", plan, robot))
    # What the bag was written from is the second source.
    np.testing.assert_allclose(data.plan.t, plan["t"], atol=1e-9)
    for name in ("q", "qd", "qdd"):
        np.testing.assert_array_equal(getattr(data.plan, name), plan[name])
    reverse = [plan["names"].index(n) for n in data.joint_names]  # the states' order
    assert data.states.stamp_ns.shape == (N + 40,)
    np.testing.assert_array_equal(data.states.stamp_ns[20:20 + N],
                                  T_START_NS + 5_000_000 * np.arange(N))
    np.testing.assert_allclose(data.states.q[20:20 + N, reverse[0]],
                               plan["q"][:, 0] + OFFSET_RAD, atol=1e-15)
    np.testing.assert_allclose(data.states.log_delay_s, 1e-3, atol=1e-9)

    partial = load_execution(record_bag(
        tmp_path / "partial", plan, robot,
        skip=("/joint_states", "/toas_planner/planned_trajectory")))
    assert partial.plan is None and partial.states is None
    with pytest.raises(ValueError, match="no planned trajectory"):
        arm_along_path(partial, robot)
