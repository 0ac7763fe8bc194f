"""The nodes' DDS sockets: where they are bound, and whether a datagram goes out twice.

Measured, not assumed: ``ss`` lists every UDP/TCP socket of the node
processes (by PID), and strace, attached to the running nodes, records
every datagram they send (destination, socket, payload). A datagram "sent
twice" is the same payload to the same destination from two different
sockets of one process: the signature of two UDP transports carrying the
same traffic.

Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps (Jazzy, 8.4.3)
appends its own shared-memory and UDPv4 transports to the ones of the XML
profile, and its UDPv4 transport has no interface whitelist: each process
then binds a send socket on 0.0.0.0 and one per non-loopback interface, and
sends every datagram from it as well as from the profile's 127.0.0.1
socket (no datagram leaves loopback: the destinations are all 127.0.0.1,
test_dds_loopback checks that). The profile alone (discovery range
``SYSTEM_DEFAULT``, where rmw adds nothing) binds only 127.0.0.1 and sends
each datagram once; the second test shows that, with a plan answered over
that set-up.
"""

import collections
import ipaddress
import re
import shutil
import signal
import subprocess
import time

import pytest

from ros_testing import call_service
from test_system import (BRIDGE, BRIDGE_ARGS, BRIDGE_SERVICES, PLAN, PLANNER, PLANNER_PARAMS,
                         diamond_request)

SS_USER = re.compile(r"pid=(\d+),fd=(\d+)")
SEND = re.compile(r'^(\d+)\s+send(?:to|msg)\((\d+),.*?"((?:[^"\\]|\\.)*)".*?'
                  r'sin_port=htons\((\d+)\), sin_addr=inet_addr\("([0-9.]+)"\)')


def node_sockets(pids):
    """Return ``[(proto, address, port, pid, fd)]`` of every UDP/TCP socket of ``pids``."""
    rows = []
    for proto, flag in (("udp", "-uapnH"), ("tcp", "-tapnH")):
        out = subprocess.run(["ss", flag], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            fields = line.split()
            for pid, fd in SS_USER.findall(line):
                if int(pid) in pids:
                    address, _, port = fields[3].rpartition(":")
                    rows.append((proto, address.strip("[]"), int(port), int(pid), int(fd)))
    return rows


def trace_sends(pids, tmp_path, min_sends=100, timeout=90.0):
    """Attach strace to ``pids``; return ``{pid: [(fd, (ip, port), payload_hex)]}``.

    Traces until ``min_sends`` datagrams were seen in total or ``timeout``
    seconds passed (a count, not a time window, decides what is enough).
    """
    strace = shutil.which("strace")
    assert strace, "strace is required (make setup installs it)"
    traces, procs = {}, []
    for pid in pids:
        traces[pid] = tmp_path / f"send-{pid}.strace"
        procs.append(subprocess.Popen(
            [strace, "-f", "-qq", "-x", "-s", "96", "-e", "trace=sendto,sendmsg",
             "-o", str(traces[pid]), "-p", str(pid)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))

    def parsed():
        out = {}
        for pid, trace in traces.items():
            text = trace.read_text(errors="replace") if trace.exists() else ""
            out[pid] = [(int(m.group(2)), (m.group(5), int(m.group(4))), m.group(3))
                        for m in map(SEND.match, text.splitlines()) if m]
        return out

    try:
        deadline = time.monotonic() + timeout
        while sum(map(len, parsed().values())) < min_sends and time.monotonic() < deadline:
            time.sleep(0.5)
    finally:
        for proc in procs:
            proc.send_signal(signal.SIGINT)  # detaches; the node goes on
        for proc in procs:
            proc.wait(timeout=30)
    return parsed()


def duplicated_sends(sends):
    """Return the (destination, payload) pairs one process sent from two or more sockets."""
    fds = collections.defaultdict(set)
    for fd, destination, payload in sends:
        fds[(destination, payload)].add(fd)
    return {key: sorted(f) for key, f in fds.items() if len(f) > 1}


def _start_nodes(launch_node, tmp_path, env=None):
    bridge = launch_node(BRIDGE, *BRIDGE_ARGS, wait_services=BRIDGE_SERVICES,
                         wait_topics=("/joint_states",), env=env)
    planner = launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                          "-p", f"bag_directory:={tmp_path / 'bags'}", wait_services=[PLAN],
                          env=env)
    return bridge, planner


def _measure(launch_node, ros_node, tmp_path, env=None):
    from toas_planner_interfaces.srv import PlanTrajectory

    bridge, planner = _start_nodes(launch_node, tmp_path, env)
    # A plan request answered: discovery and service traffic really flow.
    client = ros_node.create_client(PlanTrajectory, PLAN)
    response = call_service(ros_node, client, diamond_request("toas", execute=False),
                            timeout=120)
    assert response.success, response.message
    pids = {bridge.pid, planner.pid}
    sockets = node_sockets(pids)
    sends = trace_sends(pids, tmp_path)
    print("\nsockets (proto, address, port, pid, fd):")
    for row in sorted(sockets):
        print("  ", row)
    for pid, rows in sends.items():
        per_fd = collections.Counter(fd for fd, _, _ in rows)
        print(f"  pid {pid}: {len(rows)} datagrams, per socket fd {dict(per_fd)}, "
              f"{len(duplicated_sends(rows))} sent from two sockets")
    return sockets, sends


def _assert_loopback_once(sockets, sends):
    assert sockets, "no sockets found for the node processes"
    outside = [s for s in sockets if not ipaddress.ip_address(s[1]).is_loopback]
    assert outside == [], f"sockets bound beyond 127.0.0.0/8: {outside}"
    assert sum(map(len, sends.values())) > 0, "no datagrams traced"
    for pid, rows in sends.items():
        assert {ip for _, (ip, _), _ in rows} <= {"127.0.0.1"}, pid
        assert duplicated_sends(rows) == {}, f"pid {pid} sends datagrams twice"


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "rmw_fastrtps 8.4.3 appends an unwhitelisted UDPv4 (and a SHM) transport under "
    "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, which docs/interfaces.md requires: a send "
    "socket on 0.0.0.0 and one per interface, every datagram sent twice"))
def test_nodes_bind_only_loopback_and_send_each_datagram_once(launch_node, ros_node,
                                                              tmp_path):
    sockets, sends = _measure(launch_node, ros_node, tmp_path)
    _assert_loopback_once(sockets, sends)


def test_the_profile_alone_binds_only_loopback_and_sends_each_datagram_once(
        launch_node, ros_node, tmp_path):
    # The same nodes and profile with the discovery range rmw adds nothing for.
    sockets, sends = _measure(launch_node, ros_node, tmp_path,
                              env={"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
                                   "TOAS_KEEP_DDS_ENV": "1"})
    _assert_loopback_once(sockets, sends)
