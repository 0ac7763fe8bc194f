"""Foxglove live view: a plain ``websockets`` client against ``toas_live``.

The client speaks the Foxglove WebSocket protocol (subprotocol
``foxglove.sdk.v1``) by hand: ``serverInfo``, ``advertise``, ``subscribe``,
binary message frames (opcode 1, subscription id, timestamp, payload). The
payloads are decoded with rosbags from the advertised ``ros2msg`` schemas
alone, an independent reader; their content is checked against the URDF,
Pinocchio FK and the plan.
"""

import asyncio
import json
import re
import struct
import threading

import numpy as np
import pytest
from ros_testing import REPO_ROOT, call_service, wait_until, warm_up_plan
from std_srvs.srv import Trigger
from toas_planner.path.library import load_curve
from toas_planner.resources import urdf_path
from toas_planner.kinematics.robot import RobotModel
from toas_planner.ros.conversions import plan_request
from toas_planner.ros.live_view import FORWARDED, TOOL_SPEED_TOPIC
from toas_planner_interfaces.srv import PlanTrajectory

pytest.importorskip("foxglove", reason="foxglove-sdk (optional) is not installed")
websockets = pytest.importorskip("websockets")

BRIDGE = "toas_planner.ros.servo_bridge_node"
PLANNER = "toas_planner.ros.planner_node"
LIVE = "toas_planner.ros.live_view"
SUBPROTOCOL = "foxglove.sdk.v1"
#: Generous: three node processes start on a loaded 2-core machine.
DEADLINE_S = 120.0


class Collector(threading.Thread):
    """Connect, subscribe to every channel and keep the frames per channel."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.port = port
        self.server_info = None
        self.channels = {}  # channel id -> advertised channel
        self.frames = {}  # topic -> list of (timestamp, payload)
        self.error = None
        self.stop = threading.Event()
        self.lock = threading.Lock()

    def run(self):
        try:
            asyncio.run(self._main())
        except Exception as exc:  # noqa: BLE001 - reported by the test
            self.error = exc

    async def _main(self):
        async with websockets.connect(f"ws://127.0.0.1:{self.port}",
                                      subprotocols=[SUBPROTOCOL], max_size=None) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            self.server_info = json.loads(await ws.recv())
            subscriptions = {}
            while not self.stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.5)
                except asyncio.TimeoutError:
                    continue
                if isinstance(frame, str):
                    message = json.loads(frame)
                    if message.get("op") == "advertise":
                        new = []
                        for channel in message["channels"]:
                            self.channels[channel["id"]] = channel
                            sub_id = 1000 + channel["id"]
                            subscriptions[sub_id] = channel["topic"]
                            new.append({"id": sub_id, "channelId": channel["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                    continue
                opcode, sub_id, stamp = struct.unpack_from("<BIQ", frame, 0)
                assert opcode == 1, opcode
                with self.lock:
                    self.frames.setdefault(subscriptions[sub_id], []).append(
                        (stamp, bytes(frame[13:])))

    def topics_with_frames(self):
        with self.lock:
            return {t for t, f in self.frames.items() if f}


def _listening_addresses(port):
    """Local addresses of listening TCP sockets on ``port`` (from /proc/net/tcp{,6})."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, _, state = line.split()[1:4]
            address, port_hex = local.split(":")
            if int(port_hex, 16) == port and state == "0A":  # LISTEN
                found.append(address)
    return found


def test_live_view_serves_every_channel_decodable_on_loopback_only(
        launch_node, ros_node, tmp_path):
    launch_node(BRIDGE, "--ros-args", "--params-file",
                str(REPO_ROOT / "config" / "servo_bridge.yaml"),
                wait_services=["/servo_bridge/enable"], wait_topics=["/joint_states"])
    launch_node(PLANNER, "--ros-args", "--params-file",
                str(REPO_ROOT / "config" / "toas_planner.yaml"),
                "-p", f"bag_directory:={tmp_path / 'bags'}", wait_services=["/toas_planner/plan"])
    live = launch_node(LIVE, "--ros-args", "-p", "port:=0", "-p", "tool_speed_every:=2")
    found = []

    def port_logged():
        found[:] = re.findall(r"ws://127\.0\.0\.1:(\d+)", live.log())
        return bool(found)

    assert wait_until(port_logged, DEADLINE_S), live.log()
    port = int(found[0])
    # Bound to the loopback address only (00000000 would be every interface).
    assert _listening_addresses(port) == ["0100007F"], _listening_addresses(port)

    collector = Collector(port)
    collector.start()
    try:
        assert wait_until(lambda: collector.channels or collector.error, DEADLINE_S)
        assert collector.error is None, collector.error
        enable = ros_node.create_client(Trigger, "/servo_bridge/enable")
        assert call_service(ros_node, enable, Trigger.Request(), timeout=60,
                            resend_after=5.0).success
        plan = ros_node.create_client(PlanTrajectory, "/toas_planner/plan")
        warm_up_plan(ros_node, plan)  # the plan executes: sent once
        response = call_service(ros_node, plan, plan_request(load_curve("diamond"), "bla",
                                                             execute=True), timeout=120)
        assert response.success, response.message
        expected = {topic for topic, _, _ in FORWARDED} | {TOOL_SPEED_TOPIC}

        def planned_speed_seen():
            with collector.lock:
                frames = list(collector.frames.get(TOOL_SPEED_TOPIC, []))
            return any(json.loads(p)["planned_m_s"] is not None for _, p in frames)

        assert wait_until(lambda: collector.error is not None or (
            expected <= collector.topics_with_frames() and planned_speed_seen()), DEADLINE_S), \
            (expected - collector.topics_with_frames(), collector.error)
        assert collector.error is None, collector.error
    finally:
        collector.stop.set()
        collector.join(timeout=30)

    info = collector.server_info
    assert info["op"] == "serverInfo" and info["name"] == "toas_planner live view"
    advertised = {c["topic"]: c for c in collector.channels.values()}
    assert set(advertised) == expected
    for topic, type_name, _ in FORWARDED:
        assert advertised[topic]["encoding"] == "cdr"
        assert advertised[topic]["schemaEncoding"] == "ros2msg"
        assert advertised[topic]["schemaName"] == type_name
    assert advertised[TOOL_SPEED_TOPIC]["encoding"] == "json"

    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    decoded = {}
    for topic, type_name, _ in FORWARDED:
        store.register(get_types_from_msg(advertised[topic]["schema"], type_name))
        decoded[topic] = [store.deserialize_cdr(payload, type_name)
                          for _, payload in collector.frames[topic][:50]]
    robot = RobotModel.from_urdf()
    assert decoded["/robot_description"][0].data == urdf_path().read_text()
    assert [t.child_frame_id for t in decoded["/tf_static"][0].transforms] == ["tool0"]
    assert len(decoded["/tf"][0].transforms) == 9
    assert list(decoded["/joint_states"][0].name) == list(robot.joint_names)
    assert list(decoded["/joint_commands"][0].name) == list(robot.joint_names)
    assert len(decoded["/toas_planner/path"][0].poses) > 10
    assert "path_speed" in {m.ns for m in decoded["/toas_planner/markers"][0].markers}
    assert decoded["/toas_planner/planned_speed"][0].layout.dim[0].label.startswith("t_s")
    assert decoded["/toas_planner/velocity_limit"][0].data.size > 10
    # The tool speed is |J q_dot| of a joint state: recompute one (second source).
    data = robot.make_data()
    states = {(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec): m
              for m in (store.deserialize_cdr(p, "sensor_msgs/msg/JointState")
                        for _, p in collector.frames["/joint_states"])}
    speeds = [json.loads(p) for _, p in collector.frames[TOOL_SPEED_TOPIC]]
    checked = 0
    for speed in speeds:
        state = states.get(speed["t"])
        if state is None:
            continue
        v = robot.jacobian(state.position, data) @ state.velocity
        assert speed["measured_m_s"] == pytest.approx(np.linalg.norm(v[:3]), abs=1e-12)
        checked += 1
    assert checked >= 1
    planned = [s["planned_m_s"] for s in speeds if s["planned_m_s"] is not None]
    assert planned and all(0.0 <= v < 1.0 for v in planned)


def test_toas_live_rejects_a_bad_port_by_name(ros_env):
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "toas_planner.cli", "live", "--port", "70000"],
                            env=ros_env, capture_output=True, text=True, timeout=120,
                            cwd=str(REPO_ROOT))
    assert result.returncode == 2
    assert "--port must be in [0, 65535], got 70000" in result.stderr


def test_without_foxglove_sdk_the_error_says_what_to_install(monkeypatch):
    import sys

    from toas_planner.ros.live_view import import_foxglove

    monkeypatch.setitem(sys.modules, "foxglove", None)  # import foxglove -> ImportError
    with pytest.raises(ImportError, match=r"foxglove-sdk==0\.30\.3"):
        import_foxglove()
