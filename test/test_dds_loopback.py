"""DDS traffic of this project never leaves the loopback interface.

A talker and a listener run under strace with the project environment; the
test passes only if messages really flowed and every datagram either process
sent went to 127.0.0.1.
"""

import os
import re
import signal
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from toas_planner.runtime.dds_env import loopback_environ, loopback_profile_path

PROBE = str(Path(__file__).parent / "nodes" / "loopback_probe.py")
NS = {"dds": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
DESTINATION = re.compile(r'sin_addr=inet_addr\("([0-9.]+)"\)')


def test_profile_is_loopback_only():
    root = ET.parse(loopback_profile_path()).getroot()
    transports = root.findall(".//dds:transport_descriptor", NS)
    assert len(transports) == 1
    assert transports[0].find("dds:type", NS).text == "UDPv4"
    whitelist = [a.text for a in transports[0].findall("dds:interfaceWhiteList/dds:address", NS)]
    assert whitelist == ["127.0.0.1"]
    participant = root.find(".//dds:participant", NS)
    assert participant.get("is_default_profile") == "true"
    assert participant.find("dds:rtps/dds:useBuiltinTransports", NS).text == "false"
    addresses = [a.text for a in participant.findall(".//dds:address", NS)]
    assert addresses and set(addresses) == {"127.0.0.1"}


def test_environment_forces_localhost_unless_asked():
    env = loopback_environ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                            "FASTRTPS_DEFAULT_PROFILES_FILE": "/elsewhere.xml",
                            "ROS_STATIC_PEERS": "10.0.0.1"}, domain_id=7)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(loopback_profile_path())
    assert "ROS_STATIC_PEERS" not in env
    assert env["ROS_DOMAIN_ID"] == "7"
    kept = loopback_environ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                             "TOAS_KEEP_DDS_ENV": "1"})
    assert kept["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="strace is Linux-only")
def test_talker_and_listener_send_only_to_loopback(ros_env, tmp_path):
    strace = shutil.which("strace")
    assert strace, "strace is required (make setup installs it)"
    traces = []
    procs = []
    try:
        for role in ("listen", "talk"):
            trace = tmp_path / f"{role}.strace"
            traces.append(trace)
            procs.append(subprocess.Popen(
                [strace, "-f", "-qq", "-e", "trace=sendto,sendmsg,sendmmsg,connect",
                 "-o", str(trace), sys.executable, PROBE, role, "5"],
                env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                start_new_session=True))
        outputs = [p.communicate(timeout=60)[0].decode(errors="replace") for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                # The whole session: strace and the probe it traces (killing
                # strace alone detaches the probe, which would run on).
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)
    assert procs[0].returncode == 0, f"listener got no messages:\n{outputs[0]}"
    assert procs[1].returncode == 0, outputs[1]
    destinations = []
    for trace in traces:
        for line in trace.read_text().splitlines():
            if "AF_INET6" in line:
                destinations.append("IPv6:" + line)
            destinations.extend(DESTINATION.findall(line))
    assert destinations, "no datagrams traced: the probe did not use UDP"
    assert set(destinations) == {"127.0.0.1"}, sorted(set(destinations))
