"""The ROS side of the streaming benchmark: drive one execution and time its commands.

Run as ``python -m toas_planner.ros.streaming_probe --out FILE.json`` with
``servo_bridge`` and ``planner_node`` already running (the benchmark
:mod:`toas_planner.benchmarks.streaming_latency` starts all three). It
enables the drives, calls ``/toas_planner/plan`` with ``execute=true``,
subscribes to ``/joint_commands`` like any other listener (reliable,
volatile, depth 10) and records for every command its header stamp and its
arrival time, both on the system clock in ns. When the planner reports the
execution finished it writes a JSON file:

``planned``, ``duration_s``, ``planning_time_s``
    From the plan response.
``planner_status``
    The planner's final ``/diagnostics`` values (``sent``, lateness
    percentiles from its streamer, ``bag``).
``bridge_commands_received``
    Commands the servo bridge counted during the execution.
``stamp_ns``, ``arrival_ns``
    One entry per command this probe received, in arrival order.
``bridge_faults``
    Drives whose diagnostics showed an active fault.
"""

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from toas_planner.runtime.dds_env import apply_loopback_env

apply_loopback_env()

import rclpy  # noqa: E402
from rclpy.client import Client  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from toas_planner import interface_names as ifn  # noqa: E402
from toas_planner.path.library import load_curve  # noqa: E402
from toas_planner.ros import interfaces as ifc  # noqa: E402
from toas_planner.ros.client_tools import (DiagnosticsWatch, call_service,  # noqa: E402
                                           spin_until)
from toas_planner.ros.conversions import plan_request  # noqa: E402


class ProbeError(Exception):
    """A step of the probe failed; the message says which."""


class _Probe(DiagnosticsWatch):
    """The probe's node, executor and what it saw on the bus (diagnostics: the base)."""

    def __init__(self, node: Node) -> None:
        super().__init__(node)
        self.node = node
        self.stamp_ns: list[int] = []
        self.arrival_ns: list[int] = []
        ifc.subscription(node, ifn.JOINT_COMMANDS, self._on_command)
        self.executor = rclpy.executors.SingleThreadedExecutor()
        self.executor.add_node(node)

    def _on_command(self, msg: JointState) -> None:
        # Arrival first: everything after it is the probe's own overhead.
        self.arrival_ns.append(time.time_ns())
        self.stamp_ns.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

    def spin_until(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        """Spin until ``predicate()`` holds; raise ProbeError after ``timeout`` s."""
        spin_until(self.executor, predicate, timeout, what, ProbeError)

    def call(self, client: Client, request: Any, timeout: float, what: str) -> Any:
        """Call a service and return its response (ProbeError after ``timeout`` s)."""
        return call_service(self.executor, client, request, timeout, what, ProbeError)


def run_probe(path: str, method: str, limits: str,
              startup_timeout_s: float = 60.0) -> dict[str, Any]:
    """Enable the drives, execute one plan and return the record (see module docstring).

    Parameters
    ----------
    path : str
        Built-in path name or path YAML.
    method : str
        Planning method.
    limits : str
        Joint-limit set.
    startup_timeout_s : float
        Longest wait for the nodes' services (s).

    Returns
    -------
    dict
        The record written by :func:`main`.

    Raises
    ------
    ProbeError
        When a step fails.
    """
    rclpy.init()
    node = rclpy.create_node("toas_streaming_probe")
    try:
        probe = _Probe(node)
        enable = ifc.client(node, ifn.ENABLE)
        plan = ifc.client(node, ifn.PLAN)
        response = probe.call(enable, Trigger.Request(), startup_timeout_s, "enabling drives")
        if not response.success:
            raise ProbeError(f"servo_bridge refused to enable: {response.message}")
        probe.spin_until(lambda: len(probe.drives) > 0, 10.0, "bridge diagnostics")
        # The planner must see this probe's subscription before it streams.
        probe.spin_until(lambda: node.count_publishers(ifn.JOINT_COMMANDS.name) > 0, 30.0,
                         "the /joint_commands publisher")
        received_before = probe.commands_received()
        request = plan_request(load_curve(path), method, limits, execute=True)
        response = probe.call(plan, request, 600.0, "planning")
        if not response.success:
            raise ProbeError(f"planning failed: {response.message}")
        planned = len(response.trajectory.points)

        def finished() -> bool:
            status = probe.planner_status or {}
            return (status.get("busy") == "false" and status.get("sent") is not None
                    and int(status.get("planned", -1)) == planned)

        probe.spin_until(finished, response.duration + 60.0, "the end of the execution")
        settle_end = time.monotonic() + 1.0
        probe.spin_until(lambda: time.monotonic() > settle_end, 5.0, "settling")
        faults = sorted(probe.faults())
        return {"planned": planned, "duration_s": response.duration,
                "planning_time_s": response.planning_time,
                "planner_status": dict(probe.planner_status or {}),
                "bridge_commands_received": probe.commands_received() - received_before,
                "bridge_faults": faults,
                "stamp_ns": probe.stamp_ns, "arrival_ns": probe.arrival_ns}
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: run the probe and write its JSON record; return an exit code."""
    parser = argparse.ArgumentParser(prog="streaming_probe", description=__doc__.split("\n")[0])
    parser.add_argument("--path", default="diamond")
    parser.add_argument("--method", default="bla")
    parser.add_argument("--limits", default="experiment")
    parser.add_argument("--out", required=True, help="JSON file to write")
    args = parser.parse_args(argv)
    try:
        record = run_probe(args.path, args.method, args.limits)
    except ProbeError as exc:
        sys.stderr.write(f"streaming_probe: {exc}\n")
        return 1
    with open(args.out, "w") as out:
        json.dump(record, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
