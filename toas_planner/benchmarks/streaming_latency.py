"""Benchmark: 200 Hz command streaming from planner_node to servo_bridge.

Starts ``servo_bridge`` and ``planner_node`` as separate processes (loopback
DDS, a domain of its own) and the probe :mod:`toas_planner.ros.streaming_probe`,
which executes the diamond under the ``experiment`` limits with ``bla``
(22,431 commands, 112 s of motion) and listens to ``/joint_commands`` as a
third process. Figures:

* send lateness (send time minus the absolute deadline ``t0 + k Ts``), from
  the planner's streamer (``planner_*``) and, independently, from the
  publish stamps in the execution's bag against ``stamp_0 + k Ts``
  (``bag_*``);
* receive inter-arrival at a subscriber (p1/p50/p99/max) and the DDS
  latency (arrival minus header stamp, one system clock);
* commands lost: sent by the planner minus counted by the bridge, and
  minus received by the probe.

This module stays ROS-free: everything that needs rclpy runs in the three
child processes, which are stopped by PID (their process groups) in any case.
"""

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from toas_planner.runtime.dds_env import loopback_environ
from toas_planner.runtime.processes import ManagedProcess
from toas_planner.resources import config_path

TITLE = "Command streaming at 200 Hz: send lateness, inter-arrival, losses"
#: ROS_DOMAIN_ID of the benchmark's processes (away from tests and the demo).
DOMAIN_ID = 66
#: The execution: 22,431 commands at 5 ms.
PATH, METHOD, LIMITS = "diamond", "bla", "experiment"
SAMPLE_PERIOD_S = 0.005
#: Longest the probe may take beyond the motion (start-up, planning, settling).
OVERHEAD_TIMEOUT_S = 180.0
#: Aim of the issue for the send lateness p99 (ms).
AIM_P99_MS = 0.5


def _environment():
    env = loopback_environ(domain_id=DOMAIN_ID)
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONUNBUFFERED"] = "1"
    source_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (source_root, env.get("PYTHONPATH")) if p)
    return env


def _percentiles_ms(values_s, quantiles):
    values_ms = 1e3 * np.asarray(values_s, dtype=float)
    return {f"p{q:g}": float(np.percentile(values_ms, q)) for q in quantiles} | \
        {"max": float(values_ms.max())}


def _bag_send_stamps_ns(bag_dir):
    from toas_planner.bags.reader import BagReader

    return np.array([m.log_time_ns for m in BagReader(bag_dir).messages(["/joint_commands"])],
                    dtype=np.int64)


def analyse(record, bag_stamps_ns, period_s=SAMPLE_PERIOD_S):
    """Turn the probe's record and the bag's send stamps into the benchmark figures.

    Parameters
    ----------
    record : dict
        What :mod:`toas_planner.ros.streaming_probe` wrote.
    bag_stamps_ns : numpy.ndarray
        (N,) publish stamps of ``/joint_commands`` in the bag (ns), in order.
    period_s : float
        The schedule's period (s).

    Returns
    -------
    dict
        Lateness, inter-arrival and latency percentiles in ms, counts.
    """
    status = record["planner_status"]
    sent = int(status["sent"])
    k = np.arange(len(bag_stamps_ns))
    # Relative to the first stamp: the planner's own t0 is taken just before.
    bag_late_s = (bag_stamps_ns - bag_stamps_ns[0]) * 1e-9 - k * period_s
    arrival = np.asarray(record["arrival_ns"], dtype=np.int64)
    stamps = np.asarray(record["stamp_ns"], dtype=np.int64)
    inter_arrival_s = np.diff(arrival) * 1e-9
    latency_s = (arrival - stamps) * 1e-9
    return {
        "commands_planned": record["planned"],
        "commands_sent": sent,
        "commands_in_bag": int(len(bag_stamps_ns)),
        "commands_received_bridge": int(record["bridge_commands_received"]),
        "commands_received_probe": int(len(arrival)),
        "lost_bridge": sent - int(record["bridge_commands_received"]),
        "lost_probe": sent - int(len(arrival)),
        "bridge_faults": list(record["bridge_faults"]),
        "motion_s": record["duration_s"],
        "planner_lateness_ms": {"p50": float(status["lateness_p50_ms"]),
                                "p99": float(status["lateness_p99_ms"]),
                                "max": float(status["lateness_max_ms"])},
        "bag_lateness_ms": _percentiles_ms(bag_late_s, (50, 99)),
        "bag_late_over_1ms": int(np.sum(bag_late_s > 1e-3)),
        "inter_arrival_ms": _percentiles_ms(inter_arrival_s, (1, 50, 99)),
        "latency_ms": _percentiles_ms(latency_s, (50, 99)),
        "aim_p99_ms": AIM_P99_MS,
    }


def run(path=PATH, method=METHOD, limits=LIMITS, out_dir=None):
    """Run the three processes once and return the figures (see :func:`analyse`).

    Parameters
    ----------
    path, method, limits : str
        The execution (default: diamond, bla, experiment: 22,431 commands).
    out_dir : str or pathlib.Path, optional
        Where logs, the bag and the probe's record go (default: a temporary
        directory).

    Returns
    -------
    dict
        The figures, plus ``logs``.

    Raises
    ------
    RuntimeError
        When a process fails; the message has the tail of its log.
    """
    out_dir = Path(out_dir or tempfile.mkdtemp(prefix="toas_bench_streaming_"))
    out_dir.mkdir(parents=True, exist_ok=True)
    env = _environment()
    record_path = out_dir / "probe.json"
    python = sys.executable
    children = []
    try:
        children.append(ManagedProcess("servo_bridge", [
            python, "-m", "toas_planner.ros.servo_bridge_node", "--ros-args",
            "--params-file", str(config_path("servo_bridge.yaml"))], env,
            out_dir / "servo_bridge.log"))
        children.append(ManagedProcess("planner_node", [
            python, "-m", "toas_planner.ros.planner_node", "--ros-args",
            "--params-file", str(config_path("toas_planner.yaml")),
            "-p", f"bag_directory:={out_dir / 'bags'}"], env, out_dir / "planner_node.log"))
        probe = ManagedProcess("streaming_probe", [
            python, "-m", "toas_planner.ros.streaming_probe", "--path", path,
            "--method", method, "--limits", limits, "--out", str(record_path)], env,
            out_dir / "streaming_probe.log")
        children.append(probe)
        deadline = time.monotonic() + OVERHEAD_TIMEOUT_S + 600.0
        while probe.popen.poll() is None:
            for child in children[:2]:
                if child.popen.poll() is not None:
                    raise RuntimeError(f"{child.name} exited early:\n{child.tail()}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"streaming probe did not finish:\n{probe.tail()}")
            time.sleep(0.5)
        if probe.popen.returncode != 0:
            raise RuntimeError(f"streaming probe failed:\n{probe.tail()}")
        record = json.loads(record_path.read_text())
    finally:
        for child in reversed(children):
            child.stop()
    figures = analyse(record, _bag_send_stamps_ns(record["planner_status"]["bag"]))
    figures["logs"] = str(out_dir)
    return figures


def markdown(result):
    """Return the report table of :func:`run`'s figures."""
    pl, bl = result["planner_lateness_ms"], result["bag_lateness_ms"]
    ia, lat = result["inter_arrival_ms"], result["latency_ms"]
    return [
        f"{result['commands_sent']} commands sent at 200 Hz ({result['motion_s']:.1f} s); "
        f"aim: send lateness p99 <= {result['aim_p99_ms']} ms.",
        "",
        "| figure | p1 | p50 | p99 | max |",
        "|---|---|---|---|---|",
        f"| send lateness, planner streamer (ms) | | {pl['p50']:.3f} | {pl['p99']:.3f} "
        f"| {pl['max']:.3f} |",
        f"| send lateness, bag publish stamps (ms) | | {bl['p50']:.3f} | {bl['p99']:.3f} "
        f"| {bl['max']:.3f} |",
        f"| inter-arrival at a subscriber (ms) | {ia['p1']:.3f} | {ia['p50']:.3f} "
        f"| {ia['p99']:.3f} | {ia['max']:.3f} |",
        f"| DDS latency stamp -> arrival (ms) | | {lat['p50']:.3f} | {lat['p99']:.3f} "
        f"| {lat['max']:.3f} |",
        "",
        f"Lost: {result['lost_bridge']} at the bridge "
        f"({result['commands_received_bridge']} received), {result['lost_probe']} at the "
        f"subscriber; drive faults: {len(result['bridge_faults'])}.",
    ]
