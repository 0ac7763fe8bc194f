"""The planner node's ``execute_path`` action: plan, stream, report, cancel, preempt.

A thin layer over the node's own machinery: the goal is planned through the
node's plan queue (the same worker, deadline and validation as ``~/plan``),
streamed by the node's execution (approach move, drive-feedback watchdog,
bag), cancelled or preempted by the node's controlled stop, and its
feedback and result figures come from :mod:`toas_planner.planner.progress`.

Goal status: a path the planner refuses is accepted and then aborted with
the planner's reason (``STATUS_PLANNING_FAILED``); a cancel brings the arm to
rest along the path (``STATUS_CANCELED``, drives stay enabled); a goal
replaced by a newer one (``preemption: replace``) is stopped the same way
and aborted with ``preempted``; ``~/stop`` or a signal to the node stops it
the same way too, aborted ``aborted: stopped (...)``; ``~/halt`` ends its
stream at once, aborted ``halted: ...`` (a second signal halts too, but the
node then exits at once: its goal's client may get no result).
"""

import math
import threading
import time
from typing import TYPE_CHECKING, Any

import numpy as np
from geometry_msgs.msg import Point
from rclpy.action import CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import CallbackGroup

from toas_planner import interface_names as ifn
from toas_planner.planner.progress import PathProgress
from toas_planner.ros import interfaces as ifc

if TYPE_CHECKING:  # the node imports this module
    from toas_planner.ros.planner_node import PlannerNode, _PlanJob
    from toas_planner_interfaces.action import ExecutePath

#: Feedback period (s): 15 Hz, inside the 10-20 Hz the action promises.
FEEDBACK_PERIOD_S = 1.0 / 15.0
#: Longest a goal waits for its bag to close after the last command (s), beyond settle_time.
BAG_CLOSE_WAIT_S = 60.0
#: Longest a goal waits for the execution it replaces to come to rest (s).
PREEMPT_WAIT_S = 120.0

#: The request fields a goal shares with PlanTrajectory.
_PLAN_FIELDS = ("degree", "knots", "control_points", "weights", "orientation",
                "start_velocity", "end_velocity", "method", "limits", "seed",
                "v_max", "a_max", "j_max", "speed_scale")


def _point(p: np.ndarray | None) -> Point:
    if p is None or not np.all(np.isfinite(p)):
        return Point(x=math.nan, y=math.nan, z=math.nan)
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


class _Goal:
    """One goal's shared state: asked to give way (preempted), and finished."""

    def __init__(self) -> None:
        self.preempted = threading.Event()
        self.finished = threading.Event()


class ExecutePathServer:
    """Serve ``/toas_planner/execute_path`` for a planner node.

    Parameters
    ----------
    node : toas_planner.ros.planner_node.PlannerNode
        The node whose plan queue, execution and controlled stop are used.
    callback_group : rclpy callback group
        Reentrant: a running goal's execute callback blocks one executor thread.
    """

    def __init__(self, node: "PlannerNode", callback_group: CallbackGroup) -> None:
        self.node = node
        self.action = ifc.message_class(ifn.EXECUTE_PATH.type_name)
        self._plan_type = ifc.message_class(ifn.PLAN.type_name)
        self._lock = threading.Lock()
        self._active: _Goal | None = None  # the _Goal that streams or will stream next
        self._in_flight = 0  # accepted goals whose execute callback has not returned
        self._idle = threading.Condition(self._lock)  # notified as _in_flight falls
        # The goal and cancel callbacks guarded as the node's others: one that
        # raised would end the node; guarded, it returns None, which rclpy
        # takes as a rejection. (rclpy catches what the execute callback
        # raises itself, and _execute turns it into an aborted result.)
        guard = node.callback_guard
        self.server = ifc.action_server(
            node, ifn.EXECUTE_PATH, self._execute,
            goal_callback=guard.wrap(f"{ifn.EXECUTE_PATH.name} goal", self._goal_response),
            cancel_callback=guard.wrap(f"{ifn.EXECUTE_PATH.name} cancel", self._on_cancel),
            callback_group=callback_group)

    @property
    def goals_in_flight(self) -> int:
        """Return the accepted goals whose execute callback has not returned."""
        with self._lock:
            return self._in_flight

    def wait_idle(self, timeout: float) -> bool:
        """Wait (bounded) until no accepted goal's execute callback runs.

        Parameters
        ----------
        timeout : float
            Longest wait (s).

        Returns
        -------
        bool
            True when one ran at the call and none does now; False when
            none ran, or one still does after ``timeout``.
        """
        with self._lock:
            if self._in_flight == 0:
                return False
            return self._idle.wait_for(lambda: self._in_flight == 0, timeout)

    def destroy(self) -> None:
        """Destroy the action server (before the node: rclpy's destroy_node leaves it)."""
        self.server.destroy()

    # -- goal and cancel requests -------------------------------------------
    def _on_goal(self, goal_request: "ExecutePath.Goal") -> GoalResponse:
        refusing = self.node.refusing
        if refusing:  # a signal is shutting the node down
            self.node.get_logger().warning(f"execute_path goal rejected: {refusing}")
            return GoalResponse.REJECT
        with self._lock:
            busy = (self._in_flight > 0 or self.node.executing
                    or self.node.execution_requested)
            if busy and self.node.config.preemption == "reject":
                self.node.get_logger().warning(
                    "execute_path goal rejected: an execution is running or a ~/plan "
                    "request with execute is being planned (preemption: reject)")
                return GoalResponse.REJECT
            self._in_flight += 1
        return GoalResponse.ACCEPT

    def _goal_response(self, goal_request: "ExecutePath.Goal") -> GoalResponse:
        """Answer a goal request (:meth:`_on_goal`), freeing a rejected goal's Points."""
        response = None
        try:
            response = self._on_goal(goal_request)
            return response
        finally:
            if response is not GoalResponse.ACCEPT:  # rejected, or _on_goal raised
                # rclpy drops a rejected goal when this returns: its Points in
                # chunks first (PlannerNode.release_points). An accepted goal's
                # go once planned, with its plan request's (the two share the
                # list), or when its execute callback returns (_execute).
                self.node.release_points(goal_request)

    def _on_cancel(self, goal_handle: ServerGoalHandle) -> CancelResponse:
        return CancelResponse.ACCEPT

    # -- execution ----------------------------------------------------------
    def _execute(self, goal_handle: ServerGoalHandle) -> "ExecutePath.Result":
        state = _Goal()
        with self._lock:
            previous, self._active = self._active, state
        try:
            if previous is not None:
                previous.preempted.set()
                self.node.controlled_stop("preempted by a new execute_path goal")
            return self._run_goal(goal_handle, state, previous)
        except Exception as exc:  # noqa: BLE001 - a goal never ends without a result
            self.node.get_logger().error(f"execute_path failed: {type(exc).__name__}: {exc}")
            return self._finish(goal_handle, self.action.Result.STATUS_ABORTED,
                                f"internal error: {type(exc).__name__}: {exc}")
        finally:
            # rclpy keeps the goal (its result_timeout, 900 s) and would drop
            # its Points whole then, beside whatever streams: in chunks now,
            # whether it was planned or ended before (an invalid tolerance).
            self.node.release_points(goal_handle.request)
            state.finished.set()
            with self._lock:
                self._in_flight -= 1
                if self._active is state:
                    self._active = None
                self._idle.notify_all()

    def _finish(self, goal_handle: ServerGoalHandle, status: int, message: str,
                **figures: Any) -> "ExecutePath.Result":
        result = self.action.Result(status=status, message=message)
        for name, value in figures.items():
            setattr(result, name, value)
        if status == self.action.Result.STATUS_SUCCEEDED:
            goal_handle.succeed()
        elif status == self.action.Result.STATUS_CANCELED and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        self.node.get_logger().info(f"execute_path: {message}")
        return result

    def _plan(self, goal: "ExecutePath.Goal", state: _Goal,
              goal_handle: ServerGoalHandle) -> "tuple[_PlanJob | None, str]":
        """Plan the goal in the node's queue; return the job, or (None, why)."""
        request = self._plan_type.Request()
        for name in _PLAN_FIELDS:
            setattr(request, name, getattr(goal, name))
        request.execute = False  # the goal starts the stream itself (after a preempted one)
        # Errors name the goal's fields (goal.weights[8]): they are the
        # request's, and the validation writes the name in front itself, so
        # a client's string echoed in the message is left as it was sent.
        job = self.node.queue_plan(request, self._plan_type.Response(), name="goal")
        if isinstance(job, str):
            return None, job
        while not job.done.wait(0.1):
            pass  # planning has its own deadline (planning_timeout)
        response = job.response
        if not response.success:
            return None, response.message
        return job, ""

    def _run_goal(self, goal_handle: ServerGoalHandle, state: _Goal,
                  previous: _Goal | None) -> "ExecutePath.Result":
        node = self.node
        Result = self.action.Result
        goal = goal_handle.request
        for name in ("path_tolerance", "goal_tolerance"):
            value = getattr(goal, name)
            if not (math.isfinite(value) and 0.0 <= value <= 10.0):
                return self._finish(goal_handle, Result.STATUS_PLANNING_FAILED,
                                    f"goal.{name} must be 0 (configured) or in (0, 10] m, "
                                    f"got {value!r}")
        path_tol = goal.path_tolerance or node.config.path_tolerance
        goal_tol = goal.goal_tolerance or node.config.goal_tolerance
        job, why = self._plan(goal, state, goal_handle)
        if job is None:
            return self._finish(goal_handle, Result.STATUS_PLANNING_FAILED, why)
        result, inputs = job.result, job.inputs
        assert result is not None and inputs is not None  # set for a successful plan
        planned = float(result.trajectory.duration)
        planning = dict(planning_time=float(result.diagnostics.planning_time),
                        segments=int(result.diagnostics.segments))
        if goal_handle.is_cancel_requested:
            return self._finish(goal_handle, Result.STATUS_CANCELED,
                                "canceled before the execution started", planned_duration=planned,
                                **planning)
        if state.preempted.is_set():
            return self._finish(goal_handle, Result.STATUS_ABORTED,
                                "preempted: replaced by a newer goal before it started",
                                planned_duration=planned, **planning)
        # The execution this goal replaces (or a ~/plan one) comes to rest first.
        if previous is not None:
            previous.finished.wait(PREEMPT_WAIT_S)
        if node.executing:
            node.controlled_stop("a new execute_path goal (preemption: replace)")
            node.wait_execution(PREEMPT_WAIT_S)
        trajectory = result.trajectory
        progress = PathProgress(node.robot, inputs["curve"], float(trajectory.s[-1]),
                                result.diagnostics.segment_boundaries_s,
                                node.config.sample_period)
        started, why, run = node.start_planned_execution(job)
        if not started or run is None:  # a started execution has its run
            return self._finish(goal_handle, Result.STATUS_ABORTED, f"not executed: {why}",
                                planned_duration=planned, **planning)
        progress.start(run["s"], run["n_approach"])
        warp = run["warp"]
        reason = ""  # why the goal ends before the path's end
        status = Result.STATUS_SUCCEEDED
        feedback = self.action.Feedback()
        period_ns = round(node.config.sample_period * 1e9)
        next_feedback = time.monotonic()
        while not run["done"].wait(max(0.0, next_feedback - time.monotonic())):
            next_feedback += FEEDBACK_PERIOD_S
            if not reason:
                if goal_handle.is_cancel_requested:
                    reason, status = "canceled", Result.STATUS_CANCELED
                elif state.preempted.is_set():
                    reason, status = "preempted: replaced by a newer goal", \
                        Result.STATUS_ABORTED
                if reason:
                    node.controlled_stop(f"execute_path {reason}")
            if not run["sent_tau"]:
                continue
            # (The streaming thread appends sent_tau after sent_q: its length
            # is that of the commands whose both are there.)
            k = len(run["sent_tau"]) - 1
            tau = run["sent_tau"][k]
            _, rate = warp.clock(k)
            # The measured joints trail the commands (by seconds on a loaded
            # host): place them on the stream's sample grid by their stamp,
            # so the arm still finishing the approach is not judged against
            # the path.
            q_measured, measured_ns = node.measured_joint_state
            # (The commands' grid is the stream's, at any clock rate: the
            # measured sample's trajectory time is that command's.)
            measured_k = math.floor((measured_ns - run["stamp0_ns"]) / period_ns)
            measured_tau = (run["sent_tau"][min(measured_k, k)] if measured_k >= 0
                            else -math.inf)
            now = progress.progress(k, tau, rate, run["sent_q"][k], q_measured,
                                    warp.time_to_end(k), measured_tau=measured_tau)
            if not reason and now.path_deviation > path_tol:
                reason = (f"path_tolerance: the measured tool is {now.path_deviation:.4f} m "
                          f"from the path (tolerance {path_tol:g} m)")
                status = Result.STATUS_ABORTED
                node.controlled_stop(f"execute_path {reason}")
            feedback.arc_length = now.arc_length
            feedback.path_length = now.path_length
            feedback.fraction = now.fraction
            feedback.time_from_start = now.time_from_start
            feedback.time_remaining = now.time_remaining
            feedback.segment = now.segment
            feedback.commanded_position = _point(now.commanded_position)
            feedback.measured_position = _point(now.measured_position)
            feedback.path_deviation = now.path_deviation
            feedback.speed_scale = now.rate
            goal_handle.publish_feedback(feedback)
        run["closed"].wait(node.config.settle_time + BAG_CLOSE_WAIT_S)
        report = run.get("report")
        stamps = np.array([stamp for stamp, _ in run["stamps"]], dtype=np.int64)
        origin = int(stamps[0]) if stamps.size else 0
        measured = list(run["measured"])
        outcome = progress.outcome(
            (stamps - origin) * 1e-9, np.array(run["sent_q"]), np.array(run["sent_tau"]),
            np.array([t for t, _ in measured]) - origin * 1e-9,
            np.array([q for _, q in measured]))
        late = report.lateness_percentiles_ms() if report is not None else {"p99": math.nan}
        figures = dict(planned_duration=planned, execution_time=outcome.execution_time,
                       arc_length=outcome.arc_length, path_length=progress.path_length,
                       max_path_deviation=outcome.max_path_deviation,
                       max_tracking_error=outcome.max_tracking_error,
                       lateness_p99_ms=float(late["p99"]),
                       bag=node.execution_bag, **planning)
        failure = run.get("failure") or (report.error if report is not None else "")
        where = (f"at s = {outcome.arc_length:.4f} m of {progress.path_length:.4f} m")
        if not reason and run["stop_message"]:
            # Stopped by ~/stop or a signal to the node, not by this goal's client.
            reason = f"aborted: stopped ({run.get('stop_why') or '~/stop'})"
            status = Result.STATUS_ABORTED
        # Cut short by ~/halt or a second signal before the stream's last
        # command (the plan's end, or rest after a stop or cancel: run
        # "ended"; report.stopped would not do, a controlled stop's rest
        # stops the streamer too): not at rest along the path, whatever stop
        # or cancel came before, so neither "came to rest" nor the goal
        # tolerance describes it. Aborted, as ~/stop is: CANCELED answers
        # this goal's own client's cancel only.
        halted = bool(run["halt_why"]) and not run["ended"]
        if failure:
            status, message = Result.STATUS_ABORTED, f"aborted: {failure} ({where})"
        elif halted:
            status, message = Result.STATUS_ABORTED, (
                f"halted: the stream ended at once ({run['halt_why']}) {where}; the drives "
                f"fault if the arm was moving")
        elif reason:
            message = f"{reason}: came to rest {where}; {run['stop_message']}"
        elif outcome.samples and outcome.final_distance_to_end > goal_tol:
            status, message = Result.STATUS_ABORTED, (
                f"goal_tolerance: the tool ended {outcome.final_distance_to_end:.4f} m from "
                f"the path's end (tolerance {goal_tol:g} m)")
        else:
            measured_note = "" if outcome.samples else " (no /joint_states measured)"
            approach = run["n_approach"] * node.config.sample_period
            message = (f"succeeded: {progress.path_length:.4f} m in "
                       f"{outcome.execution_time:.3f} s (planned {planned:.3f} s + approach "
                       f"{approach:.3f} s), max path deviation "
                       f"{outcome.max_path_deviation:.3e} m{measured_note}")
        if run["no_approach"]:
            # Open loop without a measured pose: the start was a step, whatever the outcome.
            message += f"; {run['no_approach']}"
        return self._finish(goal_handle, status, message, **figures)
