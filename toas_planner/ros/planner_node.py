"""The planner node: ``~/plan`` service, trajectory topics, 200 Hz streaming, bags.

Node name ``toas_planner``. The ROS layer is thin: it validates a request at
the boundary (:mod:`toas_planner.ros.conversions`), calls the core planner
in-process (:func:`toas_planner.planner.api.plan`) and converts the result.

Interfaces (declared in :mod:`toas_planner.interface_names`; docs/interfaces.md)
---------------------------------------------------------------------------------
``~/plan`` (toas_planner_interfaces/srv/PlanTrajectory)
    Plan along a NURBS path; with ``execute`` also stream the result. The
    reply never waits for the execution. Requests are queued (up to
    ``plan_queue_depth``, beyond it ``busy: queue full``) and planned in
    order by a worker process with a deadline (``planning_timeout``).
``~/stop`` (std_srvs/Trigger)
    Controlled stop of a running execution: jerk-limited deceleration along
    the path within the joint limits, drives stay enabled (also on
    SIGINT/SIGTERM).
``~/halt`` (std_srvs/Trigger)
    Emergency: end the stream at once; a moving arm's drives fault.
``~/planned_trajectory``, ``~/path`` (transient_local, depth 1)
    The last plan as JointTrajectory and nav_msgs/Path.
``~/velocity_limit``, ``~/planned_speed``, ``~/segment_boundaries``
    (std_msgs/Float64MultiArray, transient_local): the VLC along arc length,
    the planned tool speed over time/arc length and the segment boundaries,
    for review figures.
``~/markers`` (visualization_msgs/MarkerArray, transient_local)
    The path coloured by planned speed / VLC, segment boundaries, start
    and end (:mod:`toas_planner.ros.robot_topics`).
``/joint_commands`` (sensor_msgs/JointState, reliable, volatile, depth 10)
    200 Hz commands while executing, from a dedicated thread with absolute
    deadlines.
``/diagnostics``
    The streamer's state after each execution and at 1 Hz, with
    ``callback_errors`` (exceptions the node's timer, subscription and
    service callbacks raised, each logged with its traceback, at most once
    per 10 s per callback, and survived: :mod:`toas_planner.ros.callback_guard`)
    ``callback_error_counts`` (by callback) and ``last_callback_error``;
    the feedback poller thread is guarded the same way.
"""

import array
import collections
import gc
import math
import signal
import threading
import time
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, NotRequired, TypedDict

import numpy as np

from toas_planner.runtime.dds_env import apply_loopback_env

apply_loopback_env()

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from rclpy.callback_groups import (MutuallyExclusiveCallbackGroup,  # noqa: E402
                                   ReentrantCallbackGroup)
from rclpy._rclpy_pybind11 import RCLError  # noqa: E402
from rclpy.exceptions import (  # noqa: E402
    InvalidHandle, InvalidParameterValueException, ParameterUninitializedException)
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rcl_interfaces.msg import (  # noqa: E402
    FloatingPointRange, IntegerRange, ParameterDescriptor)
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,  # noqa: E402
                       ReliabilityPolicy)
from sensor_msgs.msg import JointState  # noqa: E402

from toas_planner.planner.approach import ApproachMotion, approach_motion  # noqa: E402
from toas_planner.kinematics.joint_limits import JointLimits, load_joint_limits  # noqa: E402
from toas_planner.path.nurbs import NurbsCurve  # noqa: E402
from toas_planner.planner.api import (  # noqa: E402
    PlanDiagnostics, PlanRequest, PlanResult, Trajectory)
from toas_planner.planner.path_display import path_display  # noqa: E402
from toas_planner.planner.planner_config import EndEffectorLimits  # noqa: E402
from toas_planner.planner.worker import PlanWorker, WorkerStatus  # noqa: E402
from toas_planner.resources import urdf_path  # noqa: E402
from toas_planner.kinematics.robot import RobotModel  # noqa: E402
from toas_planner import interface_names as ifn  # noqa: E402
from toas_planner.ros import conversions, robot_topics  # noqa: E402
from toas_planner.ros.callback_guard import CallbackGuard  # noqa: E402
from toas_planner.ros.execute_action import ExecutePathServer  # noqa: E402
from toas_planner.ros import interfaces as ifc  # noqa: E402
from toas_planner.ros.polled import polled_subscription, take  # noqa: E402
from toas_planner.bags.message_definitions import type_name_of  # noqa: E402
from toas_planner.ros.node_config import (  # noqa: E402
    PARAMETER_DESCRIPTIONS, PlannerNodeConfig, RequestInputs)
from toas_planner.ros.robot_topics import LatchedRecords  # noqa: E402
from toas_planner.scurve import load_options  # noqa: E402
from toas_planner.planner.time_scaling import TimeWarp, check_speed_scale  # noqa: E402
from toas_planner.runtime.streaming import PeriodicStreamer, StreamReport  # noqa: E402
from toas_planner.ros.recorder_process import RecorderProcess, RemoteBag  # noqa: E402

if TYPE_CHECKING:
    from toas_planner_interfaces.srv import PlanTrajectory
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    from trajectory_msgs.msg import JointTrajectory

#: Drive diagnostics (servo bridge, 10 Hz) older than this count as missing (s).
DRIVE_STATE_MAX_AGE_S = 2.0
#: Longest an execute that requires drive feedback waits for it (s): every
#: drive reporting Operation Enabled (an enable just requested takes a few
#: servo cycles and one 10 Hz diagnostics period) and a /joint_states younger
#: than ``feedback_timeout`` (200 Hz). A healthy bridge ends the wait at its
#: next message; the bound only delays the refusal of a missing or disabled
#: one, so it is generous, for a host loaded enough to hold the bridge or the
#: poller back for seconds.
FEEDBACK_WAIT_S = 5.0
#: History depth of the /joint_commands writer (5 s at 200 Hz).
COMMAND_WRITER_DEPTH = 1000
#: Commands a measured pose is compared with: those due in this many s up to its stamp.
FEEDBACK_WINDOW_S = 2.0
#: Prefix of the bridge's per-drive diagnostics status names.
DRIVE_STATUS_PREFIX = "servo_bridge: "
#: The arm counts as at a trajectory's start within this (rad, every joint).
APPROACH_TOLERANCE_RAD = 1e-3
#: Seconds an open-loop execute (``require_drive_feedback`` false: there may
#: be no bridge) waits for a /joint_states to approach the start from.
JOINT_STATE_WAIT_S = 1.0
#: Seconds between two takes of /joint_states and /diagnostics while no
#: command streams (while one does, the streaming thread takes them).
FEEDBACK_POLL_S = 0.02
#: History depth of those polled subscriptions: 1 s of /joint_states, so a
#: poller delayed by a loaded host loses none of the run's joint states.
FEEDBACK_DEPTH = 200
#: Poses in ~/path (a display of the path, not the trajectory's samples).
PATH_POINTS = 400
#: SCHED_FIFO priority of the streaming thread (where the OS allows it).
STREAM_PRIORITY = 50
# Only the streaming thread runs real-time: real-time executor threads
# shortened its waits for the interpreter lock, but on a 2-core machine they
# starved the servo bridge's process (measured: late servo cycles, watchdog
# faults), so the executor and planning stay at normal priority.


class FeedbackFailure(RuntimeError):
    """The drives' feedback says to stop streaming (lost, or too far from the commands)."""


class StreamRun(TypedDict):
    """One streaming run, shared by the streaming thread, the services and the action.

    Arrays are per sample k of the stream (approach move first, then the
    plan's samples at speed scale 1): ``q``, ``qd`` (N, n) rad, rad/s; ``s``
    (N,) arc length (m, 0 during the approach). ``stamps`` holds (stamp ns,
    sent ns) per command sent, ``sent_q``/``sent_qd`` (n,) each and
    ``sent_tau`` (s, the warped clock) what was sent, ``measured``
    (stamp s, (n,) rad) the joint states received. ``no_approach`` says why
    an open-loop run starts without the approach move ('' otherwise; with
    ``n_approach`` 0 the arm stood at the start). ``stop_message`` is what a
    controlled stop does and ``stop_why`` who asked for it ('' without one),
    ``stop_s`` where it comes to rest (m); ``halt_why`` who ended the stream
    at once (``~/halt``, a second signal; '' without a halt); ``ended`` is
    set by the stream's last command (the plan's end, or rest after a
    controlled stop), so a halt that comes after it did not cut the run
    short; ``report`` is set when the stream ends.
    """

    q: np.ndarray
    qd: np.ndarray
    s: np.ndarray
    limits: JointLimits
    stamps: list[tuple[int, int]]
    warp: TimeWarp
    sent_q: list[np.ndarray]
    sent_qd: list[np.ndarray]
    sent_tau: list[float]
    measured: list[tuple[float, np.ndarray]]
    n_approach: int
    no_approach: str
    stamp0_ns: int
    trajectory: Trajectory
    curve: NurbsCurve | None
    stop_message: str
    stop_why: str
    stop_s: float | None
    halt_why: str
    ended: bool
    failure: str
    done: threading.Event
    closed: threading.Event
    report: NotRequired[StreamReport]


class ExecutionStatus(TypedDict):
    """The running or last execution as ``/diagnostics`` reports it (times in s)."""

    method: str
    samples: int
    approach_s: float
    command_lead_s: float
    bag: str
    started: float
    report: StreamReport | None
    no_approach: NotRequired[str]
    stop: NotRequired[str]
    failure: NotRequired[str]
    bag_status: NotRequired[str]


def _descriptor(name: str, default: object) -> ParameterDescriptor:
    """Return the ParameterDescriptor of a node parameter (description, range, read-only)."""
    text, bounds = PARAMETER_DESCRIPTIONS.get(name, ("", None))
    descriptor = ParameterDescriptor(name=name, description=text, read_only=True)
    if bounds is not None and isinstance(default, float):
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(bounds[0]), to_value=float(bounds[1]), step=0.0)]
    elif bounds is not None and isinstance(default, int) and not isinstance(default, bool):
        descriptor.integer_range = [IntegerRange(from_value=int(bounds[0]),
                                                 to_value=int(bounds[1]), step=0)]
    return descriptor


def _service_qos(queue_depth: int) -> QoSProfile:
    """Return the QoS of ``~/plan``: deeper than the plan queue.

    The default service QoS keeps 10 requests; with plans answered one at a
    time the oldest of a burst were dropped by the middleware and never
    answered. Here the executor takes every request at once (the callback
    only queues it), so the depth needs to cover a burst arriving between
    two executor wake-ups; anything beyond ``plan_queue_depth`` is answered
    ``busy: queue full``.
    """
    return QoSProfile(depth=max(100, 4 * queue_depth), history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class _PlanJob:
    """One queued plan: the request, its response, and how the response goes back.

    A ``~/plan`` request's response is sent with its ``header``; a goal's
    (``on_done`` set) is handed to ``on_done``, and ``run`` is the execution
    it started (or None). ``name`` is what the client calls its message,
    in front of the field an error names (``request.weights[3]``, a goal's
    ``goal.weights[3]``). ``stops_seen`` is the node's count of ``~/stop``
    and ``~/halt`` calls when the request came: one after it means its
    execution must not start.
    """

    __slots__ = ("request", "response", "header", "received", "on_done", "run", "done",
                 "result", "review", "inputs", "name", "stops_seen")

    def __init__(self, request: "PlanTrajectory.Request", response: "PlanTrajectory.Response",
                 on_done: "Callable[[_PlanJob], None] | None" = None,
                 name: str = "request", stops_seen: int | None = None) -> None:
        self.request = request
        self.response = response
        self.name = name
        self.stops_seen = stops_seen
        self.header: Any = None  # rclpy's request header (untyped in rclpy)
        self.received = time.monotonic()
        self.on_done = on_done
        self.run: StreamRun | None = None
        self.done = threading.Event()
        self.result: PlanResult | None = None
        self.review: LatchedRecords | None = None
        self.inputs: RequestInputs | None = None


def feedback_hint(missing: str) -> str:
    """Return what to do about the drives' feedback an execute found ``missing``.

    No joint states: the bridge is not there. A drive in Fault must be
    reset first (the bridge refuses an enable then: "drives in Fault, call
    reset_fault first"); drives only disabled need an enable.
    """
    if "/joint_states" in missing:
        return "is the servo bridge running?"
    if ": Fault" in missing:
        return "call /servo_bridge/reset_fault, then /servo_bridge/enable"
    return "call /servo_bridge/enable"


def _joint_states_stale(measured_at: float, feedback_timeout: float) -> str:
    """Return 'no /joint_states for ... s' when the last (``time.monotonic()`` s) is too old."""
    age = time.monotonic() - measured_at
    if age > feedback_timeout:
        return (f"no /joint_states for {age:.3f} s (feedback_timeout = "
                f"{feedback_timeout:g} s)")
    return ""


class PlannerNode(Node):
    """The ``toas_planner`` node; see the module docstring.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).

    Raises
    ------
    ValueError
        If a parameter is invalid; the message names it.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("toas_planner", **kwargs)
        self._declare_parameters()
        self.config = PlannerNodeConfig.from_parameters(self._parameter_values())
        self.robot = RobotModel.from_urdf(self.config.urdf_path or None,
                                          tool_frame=self.config.tool_frame)
        if self.config.home_configuration is not None:
            self.robot.check_configuration(self.config.home_configuration,
                                           "home_configuration")
        self.joint_limits = {name: load_joint_limits(name, self.robot,
                                                     self.config.joint_limits_file or None)
                             for name in self.config.end_effector_limits}
        self.woa_options = self.config.woa_options(load_options())
        self.joint_names = tuple(self.robot.joint_names)
        # The URDF and its fixed transforms go into every bag, so a viewer
        # draws the arm from the recorded /tf.
        self.robot_topics = robot_topics.RobotModelTopics.from_urdf_file(
            self.robot, self.config.urdf_path or urdf_path())
        self._plan_group = MutuallyExclusiveCallbackGroup()
        self._other_group = ReentrantCallbackGroup()
        self._pub_trajectory = ifc.publisher(self, ifn.PLANNED_TRAJECTORY)
        self._pub_path = ifc.publisher(self, ifn.PATH)
        self._pub_vlc = ifc.publisher(self, ifn.VELOCITY_LIMIT)
        self._pub_speed = ifc.publisher(self, ifn.PLANNED_SPEED)
        self._pub_segments = ifc.publisher(self, ifn.SEGMENT_BOUNDARIES)
        self._pub_markers = ifc.publisher(self, ifn.MARKERS)
        # A writer history of 5 s: after a stall the streamer catches up
        # with a burst, and a reliable writer resends only what it holds.
        self._pub_commands = ifc.publisher(self, ifn.JOINT_COMMANDS,
                                           depth=COMMAND_WRITER_DEPTH)
        self._pub_diagnostics = ifc.publisher(self, ifn.DIAGNOSTICS)
        # (positions (n,) rad, header stamp ns) of the last joint state: one
        # attribute, so a reader on another thread gets a matching pair.
        self._measured: tuple[np.ndarray | None, int] = (None, 0)
        self._measured_at = -math.inf
        # joint -> (CiA 402 state, monotonic time seen)
        self._drive_states: dict[str, tuple[str, float]] = {}
        # The drives' feedback is taken, not called back: no executor wakes
        # for the 200 Hz /joint_states (see toas_planner.ros.polled); the
        # streaming thread takes it after each send, a poller otherwise.
        # Held while one of them takes; the poller notifies an execute
        # waiting for the feedback (_wait_feedback) after each take.
        self._feedback_lock = threading.Condition(threading.Lock())
        # (names as received, their index of each joint)
        self._state_names: tuple[list[str], np.ndarray] | None = None
        self._state_sub = polled_subscription(
            self, JointState, ifn.JOINT_STATES.name,
            ifc.qos_profile(ifn.JOINT_STATES, FEEDBACK_DEPTH))
        self._diagnostics_sub = polled_subscription(
            self, DiagnosticArray, ifn.DIAGNOSTICS.name,
            ifc.qos_profile(ifn.DIAGNOSTICS, FEEDBACK_DEPTH))
        # Plans run in a worker process (deadline, memory bound) fed by one
        # planning thread, so the executor threads only queue requests and
        # stay free for ~/stop, /joint_states and the timers.
        self._worker = PlanWorker(
            memory_limit_bytes=self.config.planning_memory_limit_mb * 1_000_000)
        self._jobs: collections.deque[_PlanJob] = collections.deque()
        self._jobs_ready = threading.Condition()
        self._deferred: dict[int, _PlanJob] = {}  # id(response) -> job until its header is known
        self._pending_jobs = 0  # queued, waiting for the header, or planning
        # Those of them from ~/plan with execute=true: an execution asked for,
        # not streaming yet (execute_path's goals under preemption: reject
        # are refused meanwhile, as during the execution).
        self._pending_executes = 0
        # Why no execution may start any more (a signal is shutting the node down).
        self._refusing = ""
        # ~/stop and ~/halt calls so far, and the last one's name: an
        # execution asked for before one of them never starts (a halt that
        # found nothing streaming must not be followed by the arm moving
        # once a goal or ~/plan being planned meanwhile is ready).
        self._stop_calls = 0
        self._last_stop_call = ""
        self._stop_calls_lock = threading.Lock()
        self._closing = False
        # Every timer, subscription and service callback is guarded: one that
        # raises is logged (throttled) and counted (callback_errors in
        # /diagnostics), and the executor goes on instead of ending the node.
        self.callback_guard = guard = CallbackGuard.for_node(self)
        self._plan_service = guard.service(
            self, ifn.PLAN, self._on_plan,
            qos_profile=_service_qos(self.config.plan_queue_depth),
            callback_group=self._plan_group)
        self._send_response = self._plan_service.send_response
        # The executor sends what the callback returns through this method;
        # a queued request's response is instead sent by the planning
        # thread once planned (rclpy has no deferred-response API, and an
        # async callback awaiting a future makes the executor poll it).
        self._plan_service.send_response = (  # type: ignore[method-assign]
            self._on_plan_response_ready)
        self._planning_thread = threading.Thread(target=self._planning_loop,
                                                 name="toas_planning", daemon=True)
        self._planning_thread.start()
        guard.service(self, ifn.STOP, self._on_stop, callback_group=self._other_group)
        guard.subscription(self, ifn.SPEED_SCALE, self._on_speed_scale,
                           callback_group=self._other_group)
        guard.service(self, ifn.HALT, self._on_halt, callback_group=self._other_group)
        self._run: StreamRun | None = None  # the streaming run: arrays, limits, stop profile
        self._stop_lock = threading.Lock()
        guard.timer(self, 1.0, self._publish_diagnostics, "diagnostics timer",
                    callback_group=self._other_group)
        self._streamer = PeriodicStreamer(self.config.sample_period,
                                          realtime_priority=STREAM_PRIORITY)
        self._feedback_thread = threading.Thread(target=self._feedback_loop,
                                                 name="toas_feedback", daemon=True)
        self._feedback_thread.start()
        self._execution_lock = threading.Lock()
        self._execution: ExecutionStatus | None = None  # the running/last execution
        # Commands sent but not yet in the bag: (bag, joint names, run, stamps).
        self._pending_commands: tuple[RemoteBag | None, list[str], StreamRun,
                                      list[tuple[int, int]]] | None = None
        self._bag: RemoteBag | None = None
        # The bag's subscriptions run in a process of their own, away from
        # the streaming thread's interpreter lock (recorder_process).
        self._recorder: RecorderProcess | None = None
        if self.config.bag_directory:
            self._recorder = RecorderProcess()
        self._execute_server = ExecutePathServer(self, ReentrantCallbackGroup())
        self.get_logger().info(
            f"ready: {len(self.joint_names)} joints, limit sets {sorted(self.joint_limits)}, "
            f"bags in {self.config.bag_directory or '(off)'}")

    # -- parameters ----------------------------------------------------------
    def _declare_parameters(self) -> None:
        for name, default in PlannerNodeConfig.parameter_defaults().items():
            descriptor = _descriptor(name, default)
            try:
                if isinstance(default, list) and not default:
                    self.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY, descriptor)
                else:
                    self.declare_parameter(name, default, descriptor)
            except InvalidParameterValueException as exc:
                # Out of its descriptor's range: the same exit as any invalid parameter.
                raise ValueError(f"{name}: {exc}") from None

    def _parameter_values(self) -> dict[str, Any]:
        values: dict[str, Any] = {}
        for name in PlannerNodeConfig.parameter_defaults():
            try:
                values[name] = self.get_parameter(name).value
            except ParameterUninitializedException:  # an empty array left unset
                values[name] = None
        return values

    # -- services ------------------------------------------------------------
    def _on_plan(self, request: "PlanTrajectory.Request",
                 response: "PlanTrajectory.Response") -> "PlanTrajectory.Response":
        # Before this runs, rclpy's take has deserialised the request: the
        # middleware's CDR into C structs (rcl_take_request_with_info) with
        # the interpreter lock held and no bytecode, then the C structs into
        # Python Points (which runs Point.__init__, so the lock changes
        # hands). Measured, the take: 84-87 ms for 1e6 control points (250 ms
        # on a loaded host) and 226-298 ms for 3e6, then 40-50 ms more for
        # each 3e6-long float64[] (knots, weights). Beside a streaming run, a
        # command then went out 258-297 ms late, and the bridge's 250 ms
        # watchdog tripped in 2 of 6 runs. Nothing in this node bounds that
        # (a middleware limit on the request's size might; a streamer in a
        # process of its own would not be held by it).
        with self._jobs_ready:
            why = self._queue_full()
            if not why:
                self._pending_jobs += 1
                self._pending_executes += bool(request.execute)
                self._deferred[id(response)] = _PlanJob(request, response,
                                                        stops_seen=self._stop_calls)
        if why:
            response.success, response.message = False, why
            # rclpy drops the request after this returns: its Points in chunks
            # first (conversions.release_points), outside the lock.
            self.release_points(request)
        return response

    def _queue_full(self) -> str:
        """Why no plan request may be queued now (``busy: queue full ...``), or ''.

        Called with ``_jobs_ready`` held.
        """
        if self._pending_jobs < self.config.plan_queue_depth:
            return ""
        return (f"busy: queue full ({self._pending_jobs} plan requests waiting, "
                f"plan_queue_depth = {self.config.plan_queue_depth}); try again later")

    def _on_plan_response_ready(self, response: "PlanTrajectory.Response", header: Any) -> None:
        """Queue a deferred request now that its header is known; send others."""
        with self._jobs_ready:
            job = self._deferred.pop(id(response), None)
            if job is not None:
                job.header = header
                self._jobs.append(job)
                self._jobs_ready.notify()
                return
        self._send_response(response, header)

    def _planning_loop(self) -> None:
        """Answer queued plan requests in order, one at a time."""
        while True:
            with self._jobs_ready:
                while not self._jobs and not self._closing:
                    self._jobs_ready.wait()
                if self._closing:
                    return
                job = self._jobs.popleft()
            try:
                self._answer(job.request, job.response, job)
            finally:
                with self._jobs_ready:
                    self._pending_jobs -= 1
                    if job.on_done is None:  # (a ~/plan request, not a goal's)
                        self._pending_executes -= bool(job.request.execute)
            try:
                if job.on_done is not None:
                    job.on_done(job)
                else:
                    self._send_response(job.response, job.header)
            except Exception as exc:  # noqa: BLE001 - the client or context may be gone
                self.get_logger().warning(f"plan reply not sent: {type(exc).__name__}: {exc}")
            # Nothing reads the request after its reply (a plan keeps the curve
            # as arrays): free its Points now, in chunks, rather than all at
            # once with the interpreter lock held wherever its last reference
            # goes (a ~/plan's at the next job; a goal's in rclpy, when its
            # result expires).
            self.release_points(job.request)

    def _answer(self, request: "PlanTrajectory.Request", response: "PlanTrajectory.Response",
                job: _PlanJob | None = None) -> None:
        try:
            self._plan(request, response, job)
        except Exception as exc:  # noqa: BLE001 - a node never dies on a request
            self.get_logger().error(f"plan request failed: {type(exc).__name__}: {exc}")
            response.success = False
            response.message = f"internal error: {type(exc).__name__}: {exc}"

    def _plan(self, request: "PlanTrajectory.Request", response: "PlanTrajectory.Response",
              job: _PlanJob | None = None) -> None:
        if request.execute and self._streamer.busy:
            response.success = False
            response.message = ("busy: an execution is running; call ~/stop or wait for it "
                                "to finish")
            return
        if request.execute and self._refusing:
            response.success = False
            response.message = f"not executed: {self._refusing}"
            return
        if (request.execute and self.config.preemption == "reject"
                and self._execute_server.goals_in_flight):
            # (The reverse of execute_path's own rule: a goal being planned
            # would stop this execution when it starts.)
            response.success = False
            response.message = ("busy: an execute_path goal is being planned or executed "
                                "(preemption: reject); wait for its result")
            return
        name = "request" if job is None else job.name
        try:
            inputs = self.config.request_inputs(request, tuple(self.joint_limits), name)
            plan_request = PlanRequest(
                curve=inputs["curve"], orientation=inputs["rotation"],
                v_start=inputs["v_start"], v_end=inputs["v_end"], method=inputs["method"],
                limits=self.joint_limits[inputs["limits"]],
                ee_limits=EndEffectorLimits(*inputs["ee_limits"]),
                woa_options=self.woa_options, seed=inputs["seed"],
                ts=self.config.sample_period,
                # A request's own v_max is a cap (the user asked for that speed).
                v_max_hard_cap=self.config.cap_at_v_max or inputs["v_max_cap"],
                q_start=self.config.home_configuration, robot=self.robot,
                max_samples=self.config.max_samples)
        except ValueError as exc:
            response.success = False
            response.message = str(exc)
            return
        outcome = self._worker.run(plan_request, self.config.planning_timeout)
        if outcome.status is not WorkerStatus.DONE:
            response.success = False
            response.planning_time = float(outcome.elapsed)
            prefix = {WorkerStatus.INVALID: name, WorkerStatus.TIMEOUT: "timeout",
                      WorkerStatus.RESOURCES: "resources",
                      WorkerStatus.ERROR: "internal error"}[outcome.status]
            if outcome.status is WorkerStatus.TIMEOUT:
                response.message = (f"timeout: planning took longer than planning_timeout = "
                                    f"{self.config.planning_timeout:g} s and was stopped")
            else:
                response.message = f"{prefix}: {outcome.message}"
            self.get_logger().warning(f"plan failed: {response.message}")
            return
        result = outcome.result
        assert result is not None  # WorkerStatus.DONE carries the PlanResult
        traj, diag = result.trajectory, result.diagnostics
        bounds = self.config.path_bounds
        if traj.s.size and float(traj.s[-1]) < bounds.min_path_length:
            response.success = False
            response.message = (f"{name}.control_points: the path is {float(traj.s[-1]):.3g} "
                                f"m long, below min_path_length = {bounds.min_path_length} m")
            return
        response.planning_time = float(diag.planning_time)
        response.segments = int(diag.segments)
        if traj.n_samples:
            response.duration = float(traj.duration)
            response.max_velocity_ratio = float(diag.max_velocity_ratio)
            response.max_acceleration_ratio = float(diag.max_acceleration_ratio)
            response.violations = max(int(diag.violations), 0)
            response.path_length = float(traj.s[-1])
        if not result.ok:
            # Baselines that break a joint limit are returned for review but
            # never executed; failures say where on the path and why.
            response.success = False
            response.message = result.reason
            if traj.n_samples:
                response.trajectory = conversions.joint_trajectory_msg(
                    self.joint_names, traj.t, traj.q, traj.qd, traj.qdd,
                    frame_id=self.config.base_frame)
            self.get_logger().warning(f"plan not executable: {response.message}")
            return
        if traj.n_samples > self.config.max_samples:
            response.success = False
            response.message = (f"trajectory has {traj.n_samples} samples, more than "
                                f"max_samples = {self.config.max_samples}")
            return
        trajectory = conversions.joint_trajectory_msg(
            self.joint_names, traj.t, traj.q, traj.qd, traj.qdd,
            frame_id=self.config.base_frame)
        response.trajectory = trajectory
        response.success = True
        response.message = (f"{inputs['method']}: {traj.duration:.3f} s over "
                            f"{response.path_length:.4f} m in {diag.segments} segments, "
                            f"planned in {diag.planning_time * 1e3:.0f} ms")
        review = self._publish_plan(trajectory, traj, diag, inputs["curve"], inputs["rotation"])
        self.get_logger().info(response.message)
        if job is not None:
            job.result, job.review, job.inputs = result, review, inputs
        if request.execute:
            started, why, run = self._start_execution(
                traj, review, inputs["method"], self.joint_limits[inputs["limits"]],
                inputs["speed_scale"], curve=inputs["curve"],
                stops_seen=None if job is None else job.stops_seen)
            if not started:
                response.success = False
                response.message = why
            else:
                response.message += "; executing"
                if run is not None and run["no_approach"]:
                    response.message += f" ({run['no_approach']})"
                if job is not None:
                    job.run = run

    # -- used by the execute_path action (toas_planner.ros.execute_action) ---
    def queue_plan(self, request: "PlanTrajectory.Request", response: "PlanTrajectory.Response",
                   name: str = "request") -> "_PlanJob | str":
        """Queue a plan like ``~/plan`` does; return the job (``done`` is set when planned).

        Parameters
        ----------
        request : toas_planner_interfaces.srv.PlanTrajectory.Request
            What to plan (``execute`` False: the caller starts the stream).
        response : toas_planner_interfaces.srv.PlanTrajectory.Response
            Filled in as ``~/plan``'s.
        name : str
            What the client calls the message whose fields ``request``
            holds: the field an error names is ``name.field``.

        Returns
        -------
        _PlanJob or str
            The job, or why it was not queued (``busy: queue full``). Either
            way the request's ``control_points`` list is emptied in place
            once planned or refused (:func:`conversions.release_points`),
            the list of a goal it was copied from with it.
        """
        job = _PlanJob(request, response, on_done=lambda job: job.done.set(), name=name,
                       stops_seen=self._stop_calls)
        with self._jobs_ready:
            why = self._queue_full()
            if not why:
                self._pending_jobs += 1
                self._jobs.append(job)
                self._jobs_ready.notify()
        if why:
            self.release_points(request)
            return why
        return job

    def start_planned_execution(self, job: _PlanJob) -> tuple[bool, str, StreamRun | None]:
        """Stream a job's successful plan; return (started, why not, the run dict)."""
        inputs = job.inputs
        if job.result is None or job.review is None or inputs is None:
            raise ValueError("job: not a successfully planned job (no result)")
        return self._start_execution(job.result.trajectory, job.review, inputs["method"],
                                     self.joint_limits[inputs["limits"]],
                                     inputs["speed_scale"], curve=inputs["curve"],
                                     stops_seen=job.stops_seen)

    @property
    def executing(self) -> bool:
        """Return True while commands stream."""
        return self._streamer.busy

    @property
    def execution_requested(self) -> bool:
        """Return True while a ``~/plan`` request with ``execute`` is queued or planning."""
        with self._jobs_ready:
            return self._pending_executes > 0

    def wait_execution(self, timeout: float) -> bool:
        """Wait (bounded) until no commands stream; return True if none does."""
        return self._streamer.wait(timeout)

    @property
    def measured_joint_state(self) -> tuple[np.ndarray | None, int]:
        """Return (positions (n,) rad or None, header stamp ns) of the last joint state."""
        return self._measured

    @property
    def execution_bag(self) -> str:
        """Return the bag directory of the last execution ('' when bags are off)."""
        execution = self._execution
        return execution.get("bag", "") if execution is not None else ""

    def _on_speed_scale(self, msg: "Float64") -> None:
        """Speed override of the running execution (jerk-limited, within the limits)."""
        try:
            scale = check_speed_scale(float(msg.data), ifn.SPEED_SCALE.name)
        except ValueError as exc:
            self.get_logger().warning(f"speed scale ignored: {exc}")
            return
        run = self._run
        if run is None or not self._streamer.busy:
            self.get_logger().info(f"speed scale {scale:g} ignored: no execution running")
            return
        outcome, change, start = run["warp"].request(scale)
        if outcome == "changed" and change is not None:
            self.get_logger().info(
                f"speed scale -> {scale:g} from sample {start} over "
                f"{(len(change.tau) - 1) * self.config.sample_period:.3f} s")
        else:
            self.get_logger().info(f"speed scale {scale:g}: {outcome}")

    def _on_stop(self, request: "Trigger.Request",
                 response: "Trigger.Response") -> "Trigger.Response":
        waiting = self._stop_call("~/stop")
        response.success, response.message = self.controlled_stop("~/stop")
        if not response.success and waiting:
            response.success, response.message = True, waiting
        return response

    def _on_halt(self, request: "Trigger.Request",
                 response: "Trigger.Response") -> "Trigger.Response":
        waiting = self._stop_call("~/halt")
        running = self.halt("~/halt")
        response.success = running or bool(waiting)
        response.message = ("halted: the stream ended at once (drives fault if moving)"
                            if running else waiting or "nothing to halt")
        return response

    def release_points(self, message: Any) -> None:
        """Free a request's or goal's Points in chunks (:func:`conversions.release_points`).

        Never raises: a failure to free is logged and counted in
        ``/diagnostics``; the planning thread and the replies go on.
        """
        try:
            conversions.release_points(message)
        except Exception as exc:  # noqa: BLE001 - freeing must not end the thread
            self.callback_guard.record("control point release", exc)

    def _stop_call(self, why: str) -> str:
        """Count a ``~/stop`` or ``~/halt`` call; say which waiting executions it cancels.

        Every execution asked for before it (a ``~/plan`` with execute, an
        execute_path goal, queued, being planned or waiting for the
        drives' feedback) is refused when it would start
        (:meth:`_start_execution`). Returns '' where none waits.
        """
        # Not the execution lock: _start_execution holds it while it waits
        # for the drives' feedback (seconds), and a stop must answer at once.
        with self._stop_calls_lock:
            self._stop_calls += 1
            self._last_stop_call = why
        if self._streamer.busy:
            return ""  # the reply is the running stream's stop or halt
        with self._jobs_ready:
            waiting = self._pending_executes
        waiting += self._execute_server.goals_in_flight
        if waiting <= 0:
            return ""
        return (f"nothing streaming; no execution asked for before this call starts "
                f"({waiting} goal(s) or ~/plan request(s) in progress)")

    def halt(self, why: str) -> bool:
        """End the running stream at once: the emergency path.

        The stream ends after the current command; a moving arm's drives
        then fault on their watchdog and hold position. The run records who
        halted it, so an execute_path goal's result says it was halted
        instead of judging where the arm happened to stop.

        Parameters
        ----------
        why : str
            Who asked (``~/halt``, a second signal), for the log and the run.

        Returns
        -------
        bool
            Whether a stream was running.
        """
        # No lock: a second signal runs this in the main thread, possibly
        # inside the first one's controlled_stop (which holds _stop_lock).
        run = self._run
        # Recorded before the stop: the goal reads it once the stream has
        # ended, and only where its last command was never sent (run
        # "ended" unset), so a run that ended or came to rest meanwhile is
        # not called halted.
        if run is not None and self._streamer.busy and not run["halt_why"]:
            run["halt_why"] = why
        running = self._streamer.stop()
        if running:
            self.get_logger().warning(f"emergency halt ({why})")
        return running

    def controlled_stop(self, why: str) -> tuple[bool, str]:
        """Bring a running execution to rest along its path within the joint limits.

        Parameters
        ----------
        why : str
            Who asked (for the log).

        Returns
        -------
        (bool, str)
            Whether an execution was running, and what the stop does: its
            start, time to rest and arc length covered.
        """
        with self._stop_lock:
            run = self._run
            if run is None or not self._streamer.busy:
                return False, "nothing to stop"
            if run["stop_message"]:
                return True, run["stop_message"]
            warp = run["warp"]
            outcome, change, start = warp.request(0.0)
            s_all = run["s"]
            index = np.arange(len(s_all))
            ts = self.config.sample_period
            if outcome == "changed" and change is not None:
                s_begin = float(np.interp(change.tau[0] / ts, index, s_all))
                s_end = float(np.interp(change.tau[-1] / ts, index, s_all))
                run["stop_s"] = s_end
                message = (f"stopping: decelerating along the path from s = {s_begin:.4f} m "
                           f"over {(len(change.tau) - 1) * ts:.3f} s and "
                           f"{s_end - s_begin:.4f} m, within the joint limits; drives stay "
                           f"enabled")
            else:
                # No deceleration comes to rest sooner than the plan itself.
                tau, rate = warp.clock(warp.latest + 1)
                s_begin = float(np.interp(tau / ts, index, s_all))
                run["stop_s"] = float(s_all[-1])
                message = (f"stopping: finishing the trajectory is the soonest rest "
                           f"({(warp.end_tau - tau) / max(rate, 1e-9):.3f} s, "
                           f"{float(s_all[-1]) - s_begin:.4f} m of path)")
            run["stop_message"] = message
            run["stop_why"] = why
            if self._execution is not None:  # set with self._run
                self._execution["stop"] = message
        self.get_logger().info(f"{why}: {message}")
        return True, message

        # -- publishing ----------------------------------------------------------
    def _publish_plan(self, trajectory: "JointTrajectory", traj: Trajectory, diag: PlanDiagnostics,
                      curve: NurbsCurve, rotation: np.ndarray) -> LatchedRecords:
        stamp = self.get_clock().now().to_msg()
        u_min, u_max = curve.domain
        points = curve.evaluate(np.linspace(u_min, u_max, PATH_POINTS))
        path = conversions.path_msg(points, rotation, self.config.base_frame, stamp)
        vlc = conversions.series_msg({"s_m": diag.vlc_s, "v_lim_m_s": diag.vlc_v})
        speed = conversions.series_msg({"t_s": traj.t, "s_m": traj.s,
                                        "sd_m_s": traj.sd, "sdd_m_s2": traj.sdd})
        segments = conversions.series_msg({"s_m": diag.segment_boundaries_s})
        self._pub_trajectory.publish(trajectory)
        self._pub_path.publish(path)
        self._pub_vlc.publish(vlc)
        self._pub_speed.publish(speed)
        self._pub_segments.publish(segments)
        markers = robot_topics.markers_msg(
            path_display(self.robot, traj.q, traj.s, traj.sd, diag.vlc_s, diag.vlc_v,
                         diag.segment_boundaries_s), self.config.base_frame, stamp)
        self._pub_markers.publish(markers)
        published = (trajectory, path, vlc, speed, segments)
        records = {publisher.topic_name: (msg, ifc.qos_profile(topic))
                   for publisher, topic, msg in zip(
                       (self._pub_trajectory, self._pub_path, self._pub_vlc, self._pub_speed,
                        self._pub_segments), ifn.PLAN_TOPICS, published)}
        return {**self.robot_topics.latched_records(stamp),
                self._pub_markers.topic_name: (markers, ifc.qos_profile(ifn.MARKERS)),
                **records}

    def _diagnostic_status(self) -> DiagnosticStatus:
        status = DiagnosticStatus(name="toas_planner: command streamer",
                                  hardware_id="toas_planner")
        execution = self._execution
        if execution is not None:
            # A snapshot: the streaming, stopping and bag threads add keys
            # while this timer runs, and iterating the live dict raised
            # "dictionary changed size during iteration" (a CI run: the node
            # died after a SIGTERM stop). dict.copy is one C call, so it
            # holds the interpreter lock throughout.
            execution = execution.copy()
        busy = self._streamer.busy
        # (Two ints read without the queue's lock: a status, not a decision.)
        values = {"busy": str(busy).lower(), "plans_pending": str(self._pending_jobs),
                  "execution_requested": str(self._pending_executes > 0).lower(),
                  **dict(self.callback_guard.diagnostic_values())}
        if execution is not None:
            values.update({k: str(v) for k, v in execution.items() if k != "report"})
            report = execution.get("report")
            if report is not None:
                late = report.lateness_percentiles_ms()
                values.update({"sent": str(report.sent), "planned": str(report.planned),
                               "stopped": str(report.stopped).lower(),
                               "realtime": str(report.realtime).lower(),
                               "lateness_p50_ms": f"{late['p50']:.4f}",
                               "lateness_p99_ms": f"{late['p99']:.4f}",
                               "lateness_max_ms": f"{late['max']:.4f}",
                               "error": report.error})
        status.level = DiagnosticStatus.OK
        if execution is not None and execution.get("failure"):
            status.level = DiagnosticStatus.ERROR
        elif execution is not None and (last := execution.get("report")) is not None:
            if last.error:
                status.level = DiagnosticStatus.ERROR
            elif last.stopped:
                status.level = DiagnosticStatus.WARN
        status.message = "executing" if busy else "idle"
        if execution is not None and execution.get("failure"):
            status.message = f"execution failed: {execution['failure']}"
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        return status

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [self._diagnostic_status()]
        self._pub_diagnostics.publish(msg)

    # -- execution -----------------------------------------------------------
    def _open_bag(self, method: str) -> RemoteBag | None:
        if not self.config.bag_directory:
            return None
        stamp = datetime.now(timezone.utc).strftime("%Y%m%d_%H%M%S_%f")
        directory = Path(self.config.bag_directory).expanduser() / f"toas_{stamp}_{method}"
        if self._recorder is None or not self._recorder.alive():
            if self._recorder is not None:
                self.get_logger().warning(
                    f"bag recorder process ended (exit code {self._recorder.popen.poll()}); "
                    "starting a new one")
            self._recorder = RecorderProcess()
        return self._recorder.open(directory, [(topic.name, topic.type_name)
                                               for topic in ifn.RECORDED_INPUTS])

    def _feedback_loop(self) -> None:
        """Take the drives' feedback while no command streams (the streaming thread does then)."""
        # Guarded as the executor's callbacks are: a message the handlers
        # raise on must not end this thread (every later execute that needs
        # the drives' feedback would wait for it in vain and be refused).
        take = self.callback_guard.wrap("feedback poller", self._take_feedback)
        while not self._closing:
            if not self._streamer.busy:
                take()
            time.sleep(FEEDBACK_POLL_S)

    def _take_feedback(self, block: bool = True) -> None:
        """Handle the /joint_states and /diagnostics waiting; skip if another thread is at it.

        A blocking take (the poller's, or a waiting execute's) also wakes
        :meth:`_wait_feedback`; the streaming thread's non-blocking one does
        not, as nothing waits while commands stream.
        """
        if not self._feedback_lock.acquire(blocking=block):
            return
        try:
            for msg, _ in take(self._state_sub):
                self._on_joint_state(msg)
            for msg, _ in take(self._diagnostics_sub):
                self._on_diagnostics(msg)
            if block:
                self._feedback_lock.notify_all()
        except RCLError:  # the context is shutting down
            pass
        finally:
            self._feedback_lock.release()

    def _on_joint_state(self, msg: JointState) -> None:
        if len(msg.position) != len(msg.name):
            return
        names = self._state_names
        if names is None or names[0] != msg.name:
            # The bridge sends the same names every time: map them once.
            by_name = {name: i for i, name in enumerate(msg.name)}
            if not all(name in by_name for name in self.joint_names):
                return
            names = self._state_names = (list(msg.name), np.array(
                [by_name[name] for name in self.joint_names]))
        q = np.frombuffer(msg.position, dtype=float)[names[1]]
        stamp = msg.header.stamp
        self._measured = (q, stamp.sec * 1_000_000_000 + stamp.nanosec)
        self._measured_at = time.monotonic()
        run = self._run
        # Kept for the goal's result (tracking error, path deviation),
        # bounded by the run's own length plus its settle time.
        if run is not None and not run["closed"].is_set() and \
                len(run["measured"]) < 2 * len(run["sent_q"]) + 10000:
            run["measured"].append((stamp.sec + 1e-9 * stamp.nanosec, q))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """Keep each drive's last reported CiA 402 state (the bridge's diagnostics)."""
        now = time.monotonic()
        for status in msg.status:
            if status.name.startswith(DRIVE_STATUS_PREFIX):
                state = next((kv.value for kv in status.values if kv.key == "state"), "")
                self._drive_states[status.name[len(DRIVE_STATUS_PREFIX):]] = (state, now)

    def _drives_not_enabled(self) -> str:
        """Return '' when every drive recently reported Operation Enabled, else why not."""
        now = time.monotonic()
        bad = []
        for name in self.joint_names:
            state, seen = self._drive_states.get(name, ("no report", now))
            if now - seen > DRIVE_STATE_MAX_AGE_S:
                state = "no recent report"
            if state != "Operation Enabled":
                bad.append(f"{name}: {state}")
        return ", ".join(bad)

    def _feedback_missing(self, drives: bool) -> str:
        """Return what an execute lacks of the drives' feedback, or '' when nothing.

        Parameters
        ----------
        drives : bool
            Whether every drive must report Operation Enabled (on
            ``/diagnostics``, within ``DRIVE_STATE_MAX_AGE_S``); a joint state
            received within ``feedback_timeout`` is needed either way, as
            the streaming thread judges the feedback from its first command.
        """
        missing = []
        if drives:
            not_enabled = self._drives_not_enabled()
            if not_enabled:
                missing.append(f"drives not enabled ({not_enabled})")
        if self._measured[0] is None:
            missing.append("no /joint_states received")
        elif stale := _joint_states_stale(self._measured_at, self.config.feedback_timeout):
            missing.append(stale)
        return "; ".join(missing)

    def _wait_feedback(self, drives: bool, timeout: float) -> str:
        """Wait (at most ``timeout`` s) until :meth:`_feedback_missing` is ''; return it.

        Woken by each take of the poller, not by polling the clock. Before a
        refusal the queued feedback is taken here as well, so a poller held
        back by a loaded host does not make a healthy bridge look absent.
        """
        deadline = time.monotonic() + timeout
        with self._feedback_lock:
            while True:
                missing = self._feedback_missing(drives)
                remaining = deadline - time.monotonic()
                if not missing or remaining <= 0.0:
                    break
                self._feedback_lock.wait(remaining)
        if missing:
            self._take_feedback()
            missing = self._feedback_missing(drives)
        return missing

    def _approach(self, q_start: np.ndarray, limits: JointLimits) -> ApproachMotion | None:
        """Return the move to ``q_start`` from the last measured joints (None: none needed)."""
        measured, _ = self._measured
        assert measured is not None  # _wait_feedback found a joint state
        if np.max(np.abs(measured - q_start)) <= APPROACH_TOLERANCE_RAD:
            return None
        return approach_motion(measured, q_start, limits.velocity, limits.acceleration,
                               self.config.sample_period)

    def _start_execution(self, traj: Trajectory, review: LatchedRecords, method: str,
                         limits: JointLimits, speed_scale: float = 1.0,
                         curve: NurbsCurve | None = None,
                         stops_seen: int | None = None) -> tuple[bool, str, StreamRun | None]:
        """Start streaming ``traj``; return (started, why not, the run dict).

        ``stops_seen``: the count of ``~/stop`` and ``~/halt`` calls when the
        execution was asked for (:attr:`_PlanJob.stops_seen`); where one came
        since, nothing starts. None: no such check.
        """
        with self._execution_lock:
            if self._refusing:
                return False, f"not started: {self._refusing}", None
            if self._streamer.busy:
                return False, "busy: an execution is running; call ~/stop or wait for it", None
            # Streaming to drives that cannot follow moves nothing (and a lost
            # enable went unnoticed before), and without a measured pose the
            # first command would be a step from wherever the arm stands to
            # the trajectory's start: refuse unless both are there.
            feedback = self.config.require_drive_feedback
            missing = self._wait_feedback(feedback, FEEDBACK_WAIT_S if feedback
                                          else JOINT_STATE_WAIT_S)
            # After the wait for the feedback (up to FEEDBACK_WAIT_S): a stop or
            # halt during it counts too.
            if stops_seen is not None and self._stop_calls != stops_seen:
                return False, (f"{self._last_stop_call} was called after this execution was "
                               f"asked for"), None
            if feedback and missing:
                hint = feedback_hint(missing)
                return False, (f"{missing}; {hint} (or set require_drive_feedback false "
                               f"to stream open-loop)"), None
            no_approach = ""
            if missing:
                no_approach = (f"no approach move: {missing} within {JOINT_STATE_WAIT_S:g} s, "
                               f"so the stream starts at the trajectory's first sample "
                               f"wherever the arm stands (require_drive_feedback is false)")
                self.get_logger().warning(no_approach)
            self._close_bag()
            try:
                opened = self._open_bag(method)
            except (OSError, ValueError) as exc:
                return False, f"cannot open a bag in bag_directory: {exc}", None
            if opened is not None:
                self._bag = opened
                for topic, (msg, qos) in review.items():
                    self._bag.add_topic(topic, type_name_of(msg), qos)
                    self._bag.record(topic, msg)
                self._bag.add_topic(ifn.JOINT_COMMANDS.name, ifn.JOINT_COMMANDS.type_name,
                                    ifc.qos_profile(ifn.JOINT_COMMANDS))
            q = np.asarray(traj.q, dtype=float)
            qd = np.asarray(traj.qd, dtype=float)
            s_all = np.asarray(traj.s, dtype=float)
            approach = None if missing else self._approach(q[0], limits)
            n_approach = 0
            if approach is not None:
                n_approach = len(approach.q) - 1
                # The arm stands elsewhere: move to the trajectory's start first.
                q = np.concatenate([approach.q[:-1], q])
                qd = np.concatenate([approach.qd[:-1], qd])
                s_all = np.concatenate([np.zeros(len(approach.q) - 1), s_all])
                self.get_logger().info(f"approach to the start: {approach.duration:.3f} s")
            names = list(self.joint_names)
            # Sample k is stamped with the instant it is due on the
            # sample-period grid of the system clock (ROS time), where the
            # servo bridge's distributed clock applies it, and sent
            # command_lead before that (the streamer's monotonic t0): a send
            # that is late by less than the lead still arrives before its
            # cycle, so the drives' motion does not depend on it.
            period_ns = round(self.config.sample_period * 1e9)
            lead_ns = round(self.config.command_lead * 1e9)
            now_ns, now_mono = time.time_ns(), time.monotonic()
            stamp0_ns = ((now_ns + lead_ns) // period_ns + 2) * period_ns
            t0 = now_mono + (stamp0_ns - lead_ns - now_ns) * 1e-9
            # The stream's clock: the plan's samples at speed scale 1; a
            # speed override or a stop warps it (jerk-limited, within the limits).
            warp = TimeWarp(q, qd, self.config.sample_period, limits, scale=speed_scale)
            sent_stamps_ns: list[tuple[int, int]] = []
            sent_q: list[np.ndarray] = []
            sent_qd: list[np.ndarray] = []
            sent_tau: list[float] = []
            run: StreamRun = {
                "q": q, "qd": qd, "s": s_all, "limits": limits, "stamps": sent_stamps_ns,
                "warp": warp, "sent_q": sent_q, "sent_qd": sent_qd, "sent_tau": sent_tau,
                "measured": [], "n_approach": n_approach, "no_approach": no_approach,
                "stamp0_ns": stamp0_ns,
                "trajectory": traj, "curve": curve, "stop_message": "", "stop_why": "",
                "stop_s": None, "halt_why": "", "ended": False,
                "failure": "", "done": threading.Event(), "closed": threading.Event()}
            streamer = self._streamer

            # One message, filled in place for every command: the send path
            # allocates no message, list or stamp object.
            command = JointState()
            command.name = names
            command.position = array.array("d", bytes(8 * len(names)))
            command.velocity = array.array("d", bytes(8 * len(names)))
            command_stamp = command.header.stamp
            position = np.frombuffer(command.position, dtype=float)
            velocity = np.frombuffer(command.velocity, dtype=float)
            pending_failure = [""]

            def send(k: int) -> bool:
                # Only fill and publish before the clock is read: the bag gets
                # the commands after the run, and the feedback is taken and
                # judged after the publish, for the next command.
                if k == 0 and feedback:
                    self._take_feedback(block=False)
                    pending_failure[0] = self._feedback_failure(sent_q, stamp0_ns)
                if pending_failure[0]:
                    # Ends the run here (the streamer reports it as the run's
                    # error); this command is not sent.
                    run["failure"] = pending_failure[0]
                    raise FeedbackFailure(pending_failure[0])
                sample = warp.sample(k)
                q_k, qd_k = sample.q, sample.qd
                stamp_ns = stamp0_ns + k * period_ns
                command_stamp.sec, command_stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
                position[:] = q_k
                velocity[:] = qd_k
                self._pub_commands.publish(command)
                sent_stamps_ns.append((stamp_ns, time.time_ns()))
                sent_q.append(q_k)
                sent_qd.append(qd_k)
                sent_tau.append(sample.tau)
                self._take_feedback(block=False)
                if feedback and k % 10 == 9:
                    pending_failure[0] = self._feedback_failure(sent_q, stamp0_ns)
                if sample.last:
                    # Before the stop below: a halt from now on finds the run
                    # over, not cut short (the streamer reads its stop flag
                    # only before the next send).
                    run["ended"] = True
                    if sample.rate == 0.0:
                        streamer.stop()  # at rest after a controlled stop: the last command
                    return False
                return True

            self._execution = {"method": method, "samples": len(q),
                               "approach_s": 0.0 if approach is None else approach.duration,
                               "command_lead_s": self.config.command_lead,
                               "bag": str(self._bag.path) if self._bag else "",
                               "started": time.time(), "report": None}
            if no_approach:
                self._execution["no_approach"] = no_approach
            self._pending_commands = (self._bag, names, run, sent_stamps_ns)
            self._run = run
            self._streamer.start(warp.max_samples(), send, on_done=self._on_execution_done,
                                 start_s=t0, planned=len(q))
            return True, "", run

    def _feedback_failure(self, sent_q: list[np.ndarray], stamp0_ns: int) -> str:
        """Return why the drives' feedback says to stop streaming, or ''.

        Parameters
        ----------
        sent_q : list of numpy.ndarray
            The commands sent so far, each (n,) rad; command k is stamped
            ``stamp0_ns + k`` sample periods.
        stamp0_ns : int
            Stamp of command 0 (ns).
        """
        stale = _joint_states_stale(self._measured_at, self.config.feedback_timeout)
        if stale:
            return f"feedback lost: {stale}"
        not_enabled = self._drives_not_enabled()
        if not_enabled:
            return f"drives left Operation Enabled: {not_enabled}"
        measured, measured_ns = self._measured
        if measured is not None and sent_q:
            # Against the commands due in the FEEDBACK_WINDOW_S up to the
            # joint state's own stamp (its servo cycle): the drives lag their
            # commands, and a bridge that publishes late (by seconds on a
            # loaded host) must not look like an arm off its commands.
            period_ns = round(self.config.sample_period * 1e9)
            window = max(1, round(FEEDBACK_WINDOW_S / self.config.sample_period))
            end = min(len(sent_q), max(0, (measured_ns - stamp0_ns) // period_ns) + 1)
            error = np.min(np.abs(np.asarray(sent_q[max(0, end - window):end]) - measured),
                           axis=0)
            j = int(np.argmax(error))
            if error[j] > self.config.feedback_max_error_rad:
                return (f"following error: {self.joint_names[j]} is {error[j]:.4f} rad from "
                        f"every command of the {FEEDBACK_WINDOW_S:g} s before its joint "
                        f"state's stamp (feedback_max_error_rad = "
                        f"{self.config.feedback_max_error_rad:g})")
        return ""

    def _on_execution_done(self, report: StreamReport) -> None:
        execution = self._execution
        run = self._run
        if run is not None:
            run["report"] = report
            run["done"].set()
        if execution is not None:
            execution["report"] = report
            if run is not None and run.get("failure"):
                execution["failure"] = run["failure"]
                self.get_logger().error(f"execution failed: {run['failure']}")
                try:
                    self._publish_diagnostics()  # ERROR now, recorded in the bag
                except Exception:  # noqa: BLE001 - the context may be shutting down
                    pass
        late = report.lateness_percentiles_ms()
        self.get_logger().info(
            f"execution {'stopped' if report.stopped else 'done'}: {report.sent}/"
            f"{report.planned} commands, lateness p50 {late['p50']:.3f} ms, p99 "
            f"{late['p99']:.3f} ms, max {late['max']:.3f} ms"
            + ("" if report.realtime else " (normal priority: SCHED_FIFO refused)")
            + (f", error {report.error}" if report.error else ""))
        # Keep recording the bridge while the joints settle, then close the bag.
        end_ns = run["stamps"][-1][0] if run is not None and run["stamps"] else None
        self._settle_after(end_ns, time.monotonic() + self.config.settle_time
                           + SETTLE_CATCH_UP_S)

    def _settle_after(self, end_ns: int | None, latest: float) -> None:
        """Close the execution once /joint_states cover the settle time after the last command.

        On a loaded host the measurements reach this node seconds after
        their stamps, so closing a wall-clock ``settle_time`` after the last
        send would cut the bag, and the goal's figures, before the arm's
        arrival had been measured. Waits until a joint state stamped
        ``settle_time`` after the last command's stamp (``end_ns``, ns) has
        arrived, for at most ``latest`` (monotonic s), and not at all when
        the feedback has stopped (no /joint_states for ``feedback_timeout``)
        or nothing was sent.
        """
        def check() -> None:
            now = time.monotonic()
            if settle_done(self._measured[1], end_ns, self.config.settle_time,
                           now - self._measured_at, self.config.feedback_timeout,
                           now >= latest):
                self._finish_execution()
                return
            timer = threading.Timer(SETTLE_POLL_S, check)
            timer.daemon = True
            timer.start()

        timer = threading.Timer(self.config.settle_time, check)
        timer.daemon = True
        timer.start()

    def _finish_execution(self) -> None:
        with self._execution_lock:
            if not self._streamer.busy:
                self._close_bag()
        try:
            self._publish_diagnostics()
        except Exception:  # noqa: BLE001 - the context may be shutting down
            pass

    def _record_sent_commands(self) -> StreamRun | None:
        """Write the commands of the last run into its bag; return that run (or None)."""
        pending, self._pending_commands = self._pending_commands, None
        if pending is None:
            return None
        bag, joint_names, run, stamps_ns = pending
        if bag is None:
            return run
        q, qd = run["sent_q"], run["sent_qd"]  # what was sent (warped by a stop/override)
        for k, (stamp_ns, sent_ns) in enumerate(list(stamps_ns)):
            stamp = rclpy.time.Time(nanoseconds=stamp_ns).to_msg()
            # Log time: the stamp (the deadline); publish time: when it went out.
            bag.write(ifn.JOINT_COMMANDS.name,
                      conversions.joint_state_msg(joint_names, q[k], qd[k], stamp),
                      log_time_ns=stamp_ns, publish_time_ns=sent_ns)
        return run

    def _close_bag(self) -> None:
        # Runs on the settle timer's thread too: every failure is reported
        # as one line and in the execution's status, never raised.
        why = ""
        run = self._pending_commands[2] if self._pending_commands is not None else None
        try:
            self._record_sent_commands()
        except (OSError, ValueError) as exc:
            why = f"commands not recorded: {exc}"
        try:
            self._close_recorder_and_bag(why)
        finally:
            if run is not None:
                run["closed"].set()  # the goal's result may read the bag now

    def _close_recorder_and_bag(self, why: str) -> None:
        bag, self._bag = self._bag, None
        if bag is not None:
            try:
                bag.close()
            except OSError as exc:
                why = why or str(exc)
            if why:
                self.get_logger().error(f"bag lost: {bag.path}: {why}")
                if self._execution is not None:
                    self._execution["bag_status"] = f"bag lost: {why}"
                    self._execution["failure"] = self._execution.get("failure") or \
                        f"bag lost: {why}"
            else:
                self.get_logger().info(f"bag written: {bag.path}")

    def refuse_executions(self, why: str) -> None:
        """Start no execution from now on (``~/plan`` with execute, goals).

        Parameters
        ----------
        why : str
            Why, for the refusals (e.g. ``"SIGTERM: the planner node is
            shutting down"``).
        """
        with self._execution_lock:
            self._refusing = why

    @property
    def refusing(self) -> str:
        """Return why no execution may start any more ('' while they may)."""
        return self._refusing

    def wait_goals(self, timeout: float) -> bool:
        """:meth:`ExecutePathServer.wait_idle` of this node's execute_path server.

        True when a goal was in flight and every one ended within
        ``timeout`` (s): their results are then for the executor to send.
        """
        return self._execute_server.wait_idle(timeout)

    def shutdown(self) -> None:
        """Stop a running execution and close its bag (also on SIGINT/SIGTERM)."""
        with self._jobs_ready:
            self._closing = True
            self._jobs_ready.notify_all()
        self._worker.close()
        self._streamer.stop()
        self._streamer.wait(timeout=2.0)
        with self._execution_lock:
            self._close_bag()
        if self._recorder is not None:
            self._recorder.stop()
        self._feedback_thread.join(timeout=2.0)
        # Node.destroy_node does not destroy an action server: left to the
        # interpreter's exit, its handle outlived the node's.
        self._execute_server.destroy()


def _on_signal(node: PlannerNode, signum: int, state: dict[str, bool]) -> None:
    """SIGINT/SIGTERM: stop a running execution under control, then shut down.

    From the first signal no execution starts (goals and ``~/plan`` with
    execute are refused); the running one comes to rest along its path, its
    bag is closed, and every execute_path goal gets its result before the
    context is shut down. A second signal during the stop halts at once
    (the emergency path).
    """
    name = signal.Signals(signum).name
    if state.get("stopping"):
        node.halt(f"{name} again")
        rclpy.try_shutdown()
        return
    state["stopping"] = True
    node.refuse_executions(f"{name}: the planner node is shutting down")
    running, message = node.controlled_stop(name)
    if running:
        # Bounded: a stop takes at most the rest of the trajectory.
        node._streamer.wait(timeout=SIGNAL_STOP_TIMEOUT_S)
        deadline = time.monotonic() + node.config.settle_time + SETTLE_CATCH_UP_S + 10.0
        while node._bag is not None and time.monotonic() < deadline:
            time.sleep(0.05)  # the settle timer closes the bag
    # An execute_path goal ends with its result (aborted: stopped) before the
    # context goes: shut down under it, its client waited for a result that
    # never came (the goal's feedback publisher was already invalid).
    if node.wait_goals(min(node.config.planning_timeout, 60.0) + GOAL_RESULT_WAIT_S):
        time.sleep(RESULT_SEND_S)  # the executor sends each result response
    rclpy.try_shutdown()


#: Longest a signal waits for the controlled stop before shutting down anyway (s).
SIGNAL_STOP_TIMEOUT_S = 120.0

#: Longest a signal waits, beyond ``planning_timeout`` (at most 60 s of it:
#: a goal being planned ends once planned, refused), for the execute_path
#: goals to end after the stop (their outcome and bag figures), s.
GOAL_RESULT_WAIT_S = 30.0

#: Time left to the executor to send a finished goal's result before the
#: context is shut down (s): the result response is an executor task, which
#: a loaded host runs within milliseconds; seconds of margin cost only the
#: shutdown of a node that had a goal.
RESULT_SEND_S = 2.0

#: Longest the bag stays open beyond ``settle_time`` waiting for the
#: /joint_states of the settle time to arrive (s); see ``_settle_after``.
SETTLE_CATCH_UP_S = 30.0

#: How often the settle wait looks at the newest joint-state stamp (s).
SETTLE_POLL_S = 0.05


def settle_done(measured_ns: int, end_ns: int | None, settle_time: float, silent_s: float,
                feedback_timeout: float, too_late: bool) -> bool:
    """Return whether an execution's settle wait is over (see ``PlannerNode._settle_after``).

    Parameters
    ----------
    measured_ns : int
        Stamp of the newest /joint_states (ns).
    end_ns : int or None
        Stamp of the last command sent (ns); None when nothing was sent.
    settle_time : float
        Time the arm is recorded after the last command's stamp (s).
    silent_s : float
        Time since the newest /joint_states arrived (s).
    feedback_timeout : float
        Silence after which the feedback counts as gone (s).
    too_late : bool
        The wait's upper bound has passed.

    Returns
    -------
    bool
        True when a joint state stamped ``settle_time`` after the last
        command has arrived, when the feedback has gone silent, when
        nothing was sent, or when the bound has passed.
    """
    if end_ns is None or too_late or silent_s > feedback_timeout:
        return True
    return measured_ns >= end_ns + int(round(settle_time * 1e9))


def main(args: list[str] | None = None) -> int:
    """Run the planner node until shutdown.

    SIGINT/SIGTERM while executing bring the arm to rest along the path
    first (a controlled stop; a second signal halts at once); the bag is
    closed cleanly either way.
    """
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = 0
    state: dict[str, bool] = {}
    try:
        try:
            node = PlannerNode()
        except ValueError as exc:
            rclpy.logging.get_logger("toas_planner").fatal(f"invalid parameter: {exc}")
            return 2

        def handler(signum: int, frame: FrameType | None) -> None:
            # Not in the handler itself: the stop waits for the stream.
            threading.Thread(target=_on_signal, args=(node, signum, state),
                             daemon=True).start()

        signal.signal(signal.SIGINT, handler)
        signal.signal(signal.SIGTERM, handler)
        # (The planner's compiled loop is warmed up in the planning worker,
        # before it reports ready.)
        gc.freeze()  # the model and modules stay: keep them out of full collections
        # Two more threads than before: a running execute_path goal (and one
        # replacing it) each block one while they report feedback.
        executor = MultiThreadedExecutor(num_threads=6)
        executor.add_node(node)
        while rclpy.ok():
            try:
                executor.spin()
            except (InvalidHandle, RCLError):
                # A bag recorder's subscriptions are destroyed (bag closed) from
                # another thread while the executor waits on them: wait again.
                # After SIGINT/SIGTERM the context is gone and the loop ends.
                if not rclpy.ok():
                    break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
