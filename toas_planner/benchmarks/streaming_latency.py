"""Benchmark: 200 Hz command streaming from planner_node to servo_bridge.

Starts ``servo_bridge`` and ``planner_node`` as separate processes (loopback
DDS, a domain of its own) and the probe :mod:`toas_planner.ros.streaming_probe`,
which executes the diamond under the ``experiment`` limits with ``bla``
(22,431 commands, 112 s of motion) and listens to ``/joint_commands`` as a
third process. Figures:

* send lateness (send time minus the absolute deadline ``t0 + k Ts``), from
  the planner's streamer (``planner_*``) and, independently, from the bag:
  each command's publish time (taken right after the publish) minus its
  scheduled send time, its stamp minus the planner's ``command_lead``
  (``bag_*``);
* receive inter-arrival at a subscriber (p1/p50/p99/max) and the DDS
  latency (arrival at the subscriber minus the publish time in the bag,
  one system clock);
* commands lost: sent by the planner minus counted by the bridge, and
  minus received by the probe;
* CPU time of the planner node's process (its planning worker and bag
  recorder are processes of their own, counted apart) idle for
  :data:`IDLE_WINDOW_S` before the execution and over the execution, as a
  share of one core, and the load average of the machine at start and end
  (the figures depend on what else runs).

This module stays ROS-free: everything that needs rclpy runs in the three
child processes, which are stopped by PID (their process groups) in any case.
"""

import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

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
#: Aim of the issue for the send lateness p99 and max (ms).
AIM_P99_MS = 0.5
AIM_MAX_MS = 5.0
#: The servo bridge's late_window_s (config/servo_bridge.yaml): a command
#: sent later than this after its stamp is a missed frame.
LATE_WINDOW_S = 0.01
#: Seconds the planner node's idle CPU use is measured before the execution.
IDLE_WINDOW_S = 10.0
#: What the planner node logs once it serves.
READY_LINE = "ready:"


def _environment() -> dict[str, str]:
    env = loopback_environ(domain_id=DOMAIN_ID)
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONUNBUFFERED"] = "1"
    source_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (source_root, env.get("PYTHONPATH")) if p)
    return env


def _percentiles_ms(values_s: npt.ArrayLike, quantiles: Iterable[float]) -> dict[str, float]:
    values_ms = 1e3 * np.asarray(values_s, dtype=float)
    return {f"p{q:g}": float(np.percentile(values_ms, q)) for q in quantiles} | \
        {"max": float(values_ms.max())}


def process_cpu_s(pid: int) -> float:
    """Return the CPU time (user + system, s) of one process so far, or NaN if it is gone.

    Parameters
    ----------
    pid : int
        The process (its threads included, its children not).
    """
    try:
        with open(f"/proc/{pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    # Fields 14 and 15 of proc(5) (utime, stime), after the command's ")".
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def child_pids(pid: int, marker: str) -> list[int]:
    """Return the pids of ``pid``'s direct children whose command line contains ``marker``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(
                errors="replace")
        except (OSError, ValueError, IndexError):
            continue
        if ppid == pid and marker in cmdline:
            found.append(int(entry.name))
    return found


class _CpuMeter:
    """CPU share (of one core) of a few processes between :meth:`start` and :meth:`stop`."""

    def __init__(self, pids: Mapping[str, int]) -> None:
        self.pids = dict(pids)  # name -> pid

    def start(self) -> None:
        """Note the wall clock and each process's CPU time."""
        self._t0 = time.monotonic()
        self._cpu0 = {name: process_cpu_s(pid) for name, pid in self.pids.items()}

    def stop(self) -> dict[str, float]:
        """Return each process's CPU share (of one core) since :meth:`start`."""
        wall = time.monotonic() - self._t0
        return {name: (process_cpu_s(pid) - self._cpu0[name]) / wall
                for name, pid in self.pids.items()}


def _bag_commands_ns(bag_dir: str) -> tuple[np.ndarray, np.ndarray]:
    """Return (stamps, publish times) of the bag's ``/joint_commands``, ns, shape (N,) each."""
    from toas_planner.bags.reader import BagReader

    # The planner writes each command with its stamp as log time and the
    # system time right after its publish as publish time.
    rows = [(m.log_time_ns, m.publish_time_ns)
            for m in BagReader(bag_dir).messages(["/joint_commands"])]
    table = np.array(rows, dtype=np.int64).reshape(-1, 2)
    return table[:, 0], table[:, 1]


def analyse(record: Mapping[str, Any], bag_commands_ns: tuple[np.ndarray, np.ndarray],
            lead_s: float = 0.0) -> dict[str, Any]:
    """Turn the probe's record and the bag's commands into the benchmark figures.

    Parameters
    ----------
    record : dict
        What :mod:`toas_planner.ros.streaming_probe` wrote.
    bag_commands_ns : tuple of numpy.ndarray
        (N,) stamps and (N,) publish times of ``/joint_commands`` in the bag (ns).
    lead_s : float
        The planner's ``command_lead`` (s): command k was due to be sent
        that long before its stamp.

    Returns
    -------
    dict
        Lateness, inter-arrival and latency percentiles in ms, counts.
    """
    status = record["planner_status"]
    sent = int(status["sent"])
    bag_stamps_ns, bag_publish_ns = bag_commands_ns
    bag_late_s = (bag_publish_ns - bag_stamps_ns) * 1e-9 + lead_s
    arrival = np.asarray(record["arrival_ns"], dtype=np.int64)
    stamps = np.asarray(record["stamp_ns"], dtype=np.int64)
    inter_arrival_s = np.diff(arrival) * 1e-9
    published = dict(zip(bag_stamps_ns.tolist(), bag_publish_ns.tolist()))
    matched = np.array([(a, published[st]) for a, st in zip(arrival.tolist(), stamps.tolist())
                        if st in published], dtype=np.int64).reshape(-1, 2)
    latency_s = (matched[:, 0] - matched[:, 1]) * 1e-9
    return {
        "commands_planned": record["planned"],
        "commands_sent": sent,
        "commands_in_bag": int(len(bag_stamps_ns)),
        "command_lead_ms": 1e3 * lead_s,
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
        # By its publish time; the bridge judges by the DDS source timestamp.
        "sent_after_late_window": int(np.sum(bag_publish_ns - bag_stamps_ns
                                             > LATE_WINDOW_S * 1e9)),
        "inter_arrival_ms": _percentiles_ms(inter_arrival_s, (1, 50, 99)),
        "latency_ms": _percentiles_ms(latency_s, (50, 99)),
        "aim_p99_ms": AIM_P99_MS,
        "aim_max_ms": AIM_MAX_MS,
    }


def run(path: str = PATH, method: str = METHOD, limits: str = LIMITS,
        out_dir: str | os.PathLike[str] | None = None) -> dict[str, Any]:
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
    children: list[ManagedProcess] = []
    try:
        children.append(ManagedProcess("servo_bridge", [
            python, "-m", "toas_planner.ros.servo_bridge_node", "--ros-args",
            "--params-file", str(config_path("servo_bridge.yaml"))], env,
            out_dir / "servo_bridge.log"))
        planner = ManagedProcess("planner_node", [
            python, "-m", "toas_planner.ros.planner_node", "--ros-args",
            "--params-file", str(config_path("toas_planner.yaml")),
            "-p", f"bag_directory:={out_dir / 'bags'}"], env, out_dir / "planner_node.log")
        children.append(planner)
        deadline = time.monotonic() + OVERHEAD_TIMEOUT_S
        while READY_LINE not in planner.log():
            if not planner.alive() or time.monotonic() > deadline:
                raise RuntimeError(f"planner_node did not get ready:\n{planner.tail()}")
            time.sleep(0.2)
        load_start = os.getloadavg()
        idle = _CpuMeter({"planner": planner.pid})
        idle.start()
        time.sleep(IDLE_WINDOW_S)
        idle_cpu = idle.stop()
        recorders = child_pids(planner.pid, "recorder_process")
        busy = _CpuMeter({"planner": planner.pid,
                          **({"recorder": recorders[0]} if recorders else {})})
        busy.start()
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
        busy_cpu = busy.stop()
        load_end = os.getloadavg()
        if probe.popen.returncode != 0:
            raise RuntimeError(f"streaming probe failed:\n{probe.tail()}")
        record = json.loads(record_path.read_text())
    finally:
        for child in reversed(children):
            child.stop()
    status = record["planner_status"]
    figures = analyse(record, _bag_commands_ns(status["bag"]),
                      lead_s=float(status.get("command_lead_s", 0.0)))
    figures["cpu_share"] = {"planner_idle": idle_cpu["planner"],
                            "planner_executing": busy_cpu["planner"],
                            "recorder_executing": busy_cpu.get("recorder", float("nan"))}
    figures["load_average_1min"] = {"start": load_start[0], "end": load_end[0]}
    figures["logs"] = str(out_dir)
    return figures


def markdown(result: Mapping[str, Any]) -> list[str]:
    """Return the report table of :func:`run`'s figures."""
    pl, bl = result["planner_lateness_ms"], result["bag_lateness_ms"]
    ia, lat = result["inter_arrival_ms"], result["latency_ms"]
    return [
        f"{result['commands_sent']} commands sent at 200 Hz ({result['motion_s']:.1f} s); "
        f"aim: send lateness p99 <= {result['aim_p99_ms']} ms, max <= "
        f"{result.get('aim_max_ms', AIM_MAX_MS)} ms; each command sent "
        f"{result.get('command_lead_ms', 0.0):g} ms before its stamp.",
        "",
        "| figure | p1 | p50 | p99 | max |",
        "|---|---|---|---|---|",
        f"| send lateness, planner streamer (ms) | | {pl['p50']:.3f} | {pl['p99']:.3f} "
        f"| {pl['max']:.3f} |",
        f"| send lateness, bag publish times (ms) | | {bl['p50']:.3f} | {bl['p99']:.3f} "
        f"| {bl['max']:.3f} |",
        f"| inter-arrival at a subscriber (ms) | {ia['p1']:.3f} | {ia['p50']:.3f} "
        f"| {ia['p99']:.3f} | {ia['max']:.3f} |",
        f"| DDS latency publish -> arrival (ms) | | {lat['p50']:.3f} | {lat['p99']:.3f} "
        f"| {lat['max']:.3f} |",
        "",
        f"Sent more than {1e3 * LATE_WINDOW_S:g} ms after their stamp (missed frames): "
        f"{result.get('sent_after_late_window', 'n/a')}. "
        f"Lost: {result['lost_bridge']} at the bridge "
        f"({result['commands_received_bridge']} received), {result['lost_probe']} at the "
        f"subscriber; drive faults: {len(result['bridge_faults'])}.",
        *_cpu_lines(result),
    ]


def _cpu_lines(result: Mapping[str, Any]) -> list[str]:
    cpu, load = result.get("cpu_share"), result.get("load_average_1min")
    if not cpu or not load:
        return []
    recorder = cpu["recorder_executing"]
    return ["", f"CPU (share of one core): planner node idle {100 * cpu['planner_idle']:.0f} %, "
            f"while executing {100 * cpu['planner_executing']:.0f} % (its bag recorder "
            + ("in-process" if math.isnan(recorder) else f"process {100 * recorder:.0f} %")
            + f"); load average (1 min) {load['start']:.1f} at start, {load['end']:.1f} at end."]
