"""``toas demo``: the whole ROS pipeline, orchestrated without ros2 launch.

Starts ``servo_bridge`` and ``planner_node`` as separate processes
(loopback-only DDS), enables the drives, sends the path as an
``/toas_planner/execute_path`` goal, logs its progress from the feedback,
and prints a summary: planned
duration, planning time, commands sent / received / lost, send lateness,
end-effector tracking error from ``/joint_states`` through FK, and the bag.
Every failure ends the demo with a non-zero exit code; the processes it
started are stopped by PID in any case.
"""

import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from toas_planner.runtime.dds_env import apply_loopback_env, loopback_environ

apply_loopback_env()

import rclpy  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from toas_planner import interface_names as ifn  # noqa: E402
from toas_planner.path.library import load_curve  # noqa: E402
from toas_planner.runtime.processes import ManagedProcess  # noqa: E402
from toas_planner.resources import config_path  # noqa: E402
from toas_planner.ros import interfaces as ifc  # noqa: E402
from toas_planner.ros.client_tools import (DiagnosticsWatch, call_service,  # noqa: E402
                                           spin_until)
from toas_planner.ros.execute_client import ExecuteError, execute_path, make_goal  # noqa: E402
from builtin_interfaces.msg import Duration, Time  # noqa: E402
from rclpy.executors import Executor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from toas_planner.path.nurbs import NurbsCurve  # noqa: E402

if TYPE_CHECKING:
    from toas_planner_interfaces.action import ExecutePath

#: ``analyse_bag(bag_dir, first_command, t_plan (N,) s, q_plan (N, n) rad, curve)``:
#: figures measured in a closed bag.
BagAnalysis = Callable[[str, int, np.ndarray, np.ndarray, NurbsCurve], dict[str, Any]]

#: Seconds to wait for the planner to close an execution's bag.
BAG_CLOSE_TIMEOUT_S = 120.0
#: Seconds to wait for a node's services at start-up.
STARTUP_TIMEOUT_S = 60.0
#: The monitor's queue on the 200 Hz topics: deep, so it misses nothing.
MONITOR_DEPTH = 200


class DemoError(Exception):
    """A step of the demo failed; the message says which and why."""


#: The demo logs a progress line each time the path's fraction passes a multiple of this.
PROGRESS_STEP = 0.1


class _Monitor(DiagnosticsWatch):
    """Collects what the demo watches on the bus (the diagnostics, see the base)."""

    def __init__(self, node: Node) -> None:
        super().__init__(node)
        self.commands: list[JointState] = []
        self.states: list[JointState] = []
        self.planned: JointTrajectory | None = None
        ifc.subscription(node, ifn.PLANNED_TRAJECTORY, self._on_planned)
        ifc.subscription(node, ifn.JOINT_COMMANDS, self.commands.append, depth=MONITOR_DEPTH)
        ifc.subscription(node, ifn.JOINT_STATES, self.states.append, depth=MONITOR_DEPTH)

    def _on_planned(self, msg: JointTrajectory) -> None:
        self.planned = msg


def _spin_until(executor: Executor, predicate: Callable[[], bool], timeout: float,
                what: str) -> None:
    spin_until(executor, predicate, timeout, what, error=DemoError)


def _stamp_s(stamp: Time | Duration) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def run_demo(path: str = "diamond", limits: str = "simulation", method: str = "toas",
             out_dir: str | os.PathLike[str] | None = None,
             log: Callable[[str], object] = print, bridge_params: Sequence[str] = (),
             planner_params: Sequence[str] = (),
             analyse_bag: BagAnalysis | None = None) -> dict[str, Any]:
    """Run the demo and return its summary.

    Parameters
    ----------
    path : str
        Built-in path name or a path YAML file.
    limits : str
        Joint-limit set (``simulation``, ``experiment``).
    method : str
        Planning method (``toas``, ``bla``).
    out_dir : str or pathlib.Path, optional
        Where logs and bags go (default: a new temporary directory).
    log : callable
        Progress lines (to stderr in the CLI).
    bridge_params : sequence of str
        ``NAME:=VALUE`` overrides of the bridge's parameters (``-p``).
    planner_params : sequence of str
        ``NAME:=VALUE`` overrides of the planner node's parameters (``-p``).
    analyse_bag : callable, optional
        ``analyse_bag(bag_dir, first_command, t_plan, q_plan, curve) -> dict`` of
        figures measured in the closed bag (the CLI passes
        :func:`toas_planner.review.bag_data.tracking_from_bag`; the ROS layer does not
        import the review layer).

    Returns
    -------
    dict
        The summary (also what the CLI prints).

    Raises
    ------
    DemoError
        When any step fails.
    """
    curve = load_curve(path)
    out_dir = Path(out_dir or tempfile.mkdtemp(prefix="toas_demo_"))
    out_dir.mkdir(parents=True, exist_ok=True)
    bag_dir = out_dir / "bags"
    env = loopback_environ()
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONUNBUFFERED"] = "1"
    processes: list[ManagedProcess] = []
    rclpy.init()
    node = rclpy.create_node("toas_demo")
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    try:
        log(f"demo: ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID', '0')}, logs and bags in {out_dir}")
        processes.append(ManagedProcess("servo_bridge", [
            sys.executable, "-m", "toas_planner.ros.servo_bridge_node", "--ros-args",
            "--params-file", str(config_path("servo_bridge.yaml")),
            *[arg for item in bridge_params for arg in ("-p", item)]], env,
            out_dir / "servo_bridge.log"))
        processes.append(ManagedProcess("planner_node", [
            sys.executable, "-m", "toas_planner.ros.planner_node", "--ros-args",
            "--params-file", str(config_path("toas_planner.yaml")),
            "-p", f"bag_directory:={bag_dir}",
            *[arg for item in planner_params for arg in ("-p", item)]], env,
            out_dir / "planner_node.log"))
        monitor = _Monitor(node)
        enable = ifc.client(node, ifn.ENABLE)
        plan = ifc.client(node, ifn.PLAN)
        action = ifc.action_client(node, ifn.EXECUTE_PATH)
        for client, process in ((enable, processes[0]), (plan, processes[1])):
            deadline = time.monotonic() + STARTUP_TIMEOUT_S
            while not client.wait_for_service(timeout_sec=0.2):
                if not process.alive():
                    raise DemoError(f"{process.name} exited during start-up:\n{process.tail()}")
                if time.monotonic() > deadline:
                    raise DemoError(f"{client.srv_name} not available after "
                                    f"{STARTUP_TIMEOUT_S:.0f} s")
        # Re-sent where the reply is lost to the client just created (enable
        # is idempotent before a stream).
        enabled = call_service(executor, enable, Trigger.Request(), 30.0, "enabling the drives",
                               DemoError, service_timeout=STARTUP_TIMEOUT_S, resend_after=5.0)
        if not enabled.success:
            raise DemoError(f"servo_bridge refused to enable: {enabled.message}")
        log(f"demo: drives enabled; planning {path} ({method}, {limits} limits)")
        _spin_until(executor, lambda: len(monitor.drives) > 0, 10.0, "bridge diagnostics")
        received_before = monitor.commands_received()
        log(f"demo: sending {ifn.EXECUTE_PATH.name} goal (planning inside the goal)")
        shown = [-1]

        def progress(feedback: "ExecutePath.Feedback") -> None:
            step = int(feedback.fraction / PROGRESS_STEP + 1e-9)
            if step > shown[0]:
                shown[0] = step
                log(f"demo: {100 * feedback.fraction:5.1f} % of {feedback.path_length:.4f} m, "
                    f"t {feedback.time_from_start:.2f} s, remaining "
                    f"{feedback.time_remaining:.2f} s, path deviation "
                    f"{feedback.path_deviation * 1e3:.3f} mm, segment {feedback.segment}")

        try:
            outcome = execute_path(node, executor, make_goal(curve, method, limits),
                                   on_feedback=progress, timeout=600.0, client=action)
        except ExecuteError as exc:
            raise DemoError(str(exc)) from None
        result = outcome.result
        if not outcome.accepted or result is None:  # (no result: rejected)
            raise DemoError("the planner rejected the goal (an execution is running)")
        if outcome.status != "SUCCEEDED":
            raise DemoError(f"execute_path {outcome.status.lower()}: {result.message}")
        log(f"demo: {result.message}")
        # One more round of bridge diagnostics after the joints settled.
        settle_end = time.monotonic() + 1.0
        _spin_until(executor, lambda: time.monotonic() > settle_end, 5.0, "settling")
        # The plan (latched) for the tracking analysis, and the planner's
        # diagnostics of this execution (published when its bag closed).
        _spin_until(executor, lambda: monitor.planned is not None, 30.0, "the planned trajectory")
        _spin_until(executor, lambda: (monitor.planner_status or {}).get("bag") == result.bag
                    and (monitor.planner_status or {}).get("busy") == "false"
                    and "sent" in (monitor.planner_status or {}), 30.0,
                    "the planner's diagnostics of the execution")
        response = _PlanFigures(duration=result.planned_duration,
                                planning_time=result.planning_time, segments=result.segments,
                                path_length=result.path_length, trajectory=monitor.planned)
        status = dict(monitor.planner_status or {})  # (set: waited for above)
        received = monitor.commands_received() - received_before
        faults = monitor.faults()
        summary = _summary(response, status, received, monitor, curve, faults, out_dir,
                           analyse_bag)
        if summary.get("commands_late"):
            log(f"demo: {summary['commands_late']} commands missed their servo cycle "
                "(sent later than the bridge's late window)")
        if faults:
            raise DemoError(f"drive fault(s) during the execution: {faults}")
        if summary["commands_lost"] != 0:
            raise DemoError(f"{summary['commands_lost']} commands lost")
        if status.get("stopped") == "true" or status.get("error"):
            raise DemoError(f"execution ended early: {status.get('error') or 'stopped'}")
        return summary
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
        for process in reversed(processes):
            process.stop()


class _PlanFigures:
    """What the summary reads of the plan (the fields of a PlanTrajectory response)."""

    def __init__(self, duration: float, planning_time: float, segments: int,
                 path_length: float, trajectory: JointTrajectory) -> None:
        self.duration = duration
        self.planning_time = planning_time
        self.segments = segments
        self.path_length = path_length
        self.trajectory = trajectory


def _summary(response: _PlanFigures, status: dict[str, str], received: int, monitor: _Monitor,
             curve: NurbsCurve, faults: dict[str, str], out_dir: Path,
             analyse_bag: BagAnalysis | None) -> dict[str, Any]:
    trajectory = response.trajectory
    t_plan = np.array([_stamp_s(p.time_from_start) for p in trajectory.points])
    q_plan = np.array([p.positions for p in trajectory.points])
    sent = int(status.get("sent", 0))
    result = {
        "planned_duration_s": response.duration,
        "planning_time_s": response.planning_time,
        "segments": response.segments,
        "path_length_m": response.path_length,
        "approach_s": float(status.get("approach_s", 0.0)),
        # Counted from the live diagnostics until the bag is read (below).
        "commands_sent": sent,
        "commands_received": received,
        "commands_late": 0,
        "commands_lost": sent - received,
        "commands_seen_by_monitor": len(monitor.commands),
        "lateness_p50_ms": float(status.get("lateness_p50_ms", "nan")),
        "lateness_p99_ms": float(status.get("lateness_p99_ms", "nan")),
        "lateness_max_ms": float(status.get("lateness_max_ms", "nan")),
        "drive_faults": len(faults),
        "bag": status.get("bag", ""),
        "logs": str(out_dir),
    }
    bag = status.get("bag", "")
    if bag and analyse_bag is not None:
        # The node closes the bag after its settle time; metadata.yaml is
        # written last, on close.
        deadline = time.monotonic() + BAG_CLOSE_TIMEOUT_S
        while not (Path(bag) / "metadata.yaml").is_file():
            if time.monotonic() > deadline:
                raise DemoError(f"bag {bag} was not closed within {BAG_CLOSE_TIMEOUT_S:.0f} s")
            time.sleep(0.1)
        # The bag holds every command and joint state (the live monitor may
        # miss some on a loaded machine): measure the tracking error there.
        # Commands before the trajectory's first point are the approach.
        first = int(status.get("planned", len(t_plan))) - len(t_plan)
        result.update(analyse_bag(bag, first, t_plan, q_plan, curve))
    return result
