"""``toas execute PATH``: plan and execute a path through the running planner node.

Sends an ``execute_path`` goal to ``/toas_planner/execute_path`` (the planner
node and the servo bridge must be running, e.g. ``ros2 launch toas_planner
demo.launch.py``), draws a progress bar from the feedback on stderr, cancels
on Ctrl-C (the node's controlled stop: the arm comes to rest along the path,
drives stay enabled) and prints the result.
"""

import argparse
import sys
from typing import Any, TYPE_CHECKING

from toas_planner.cli.errors import CliError, Failed, Subparsers
from toas_planner.planner.methods import executable_method_names

if TYPE_CHECKING:
    from toas_planner.ros.execute_client import ExecuteOutcome
    from toas_planner_interfaces.action import ExecutePath

#: Width of the progress bar (characters).
BAR_WIDTH = 30


def register(subparsers: Subparsers) -> None:
    """Add the ``execute`` sub-command."""
    parser = subparsers.add_parser(
        "execute", help="plan and execute a path on the running planner node (action goal)")
    parser.add_argument("path", help="built-in path name or path YAML")
    parser.add_argument("--limits", default="", help="joint-limit set (default: the node's)")
    parser.add_argument("--method", default="toas", choices=executable_method_names(),
                        help="planning method (default: toas)")
    parser.add_argument("--speed-scale", type=float, default=0.0,
                        help="time scale in (0, 1] (default: 1)")
    for name, unit in (("v-max", "m/s"), ("a-max", "m/s^2"), ("j-max", "m/s^3")):
        parser.add_argument(f"--{name}", type=float, default=0.0,
                            help=f"end-effector limit ({unit}; default: the node's)")
    parser.add_argument("--timeout", type=float, default=600.0,
                        help="longest wait for the result (s, default 600)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.set_defaults(handler=run)


def progress_line(feedback: "ExecutePath.Feedback") -> str:
    """Return the one-line progress bar of a feedback message (``ExecutePath.Feedback``)."""
    fraction = min(max(feedback.fraction, 0.0), 1.0)
    filled = int(round(fraction * BAR_WIDTH))
    deviation = feedback.path_deviation
    deviation_text = "  n/a  " if deviation != deviation else f"{deviation * 1e3:6.3f}"
    return (f"[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {100 * fraction:5.1f} % "
            f"{feedback.arc_length:.3f}/{feedback.path_length:.3f} m"
            f"  t {feedback.time_from_start:6.2f} s"
            f"  remaining {feedback.time_remaining:6.2f} s  deviation {deviation_text} mm"
            f"  scale {feedback.speed_scale:.2f}  segment {feedback.segment}")


def result_report(outcome: "ExecuteOutcome") -> dict[str, Any]:
    """Return the result of a goal as a dict (the printed report)."""
    result = outcome.result
    if result is None:
        raise ValueError("outcome: the goal was rejected (no result)")
    return {"status": outcome.status, "message": result.message,
            "planned_duration_s": result.planned_duration,
            "execution_time_s": result.execution_time, "arc_length_m": result.arc_length,
            "path_length_m": result.path_length,
            "max_path_deviation_m": result.max_path_deviation,
            "max_tracking_error_m": result.max_tracking_error,
            "lateness_p99_ms": result.lateness_p99_ms, "bag": result.bag,
            "feedback_messages": len(outcome.feedback)}


def run(args: argparse.Namespace) -> dict[str, Any] | Failed:
    """Send the goal, show progress, return the result; Failed (exit 1) unless it succeeded."""
    from toas_planner.path.library import load_curve
    from toas_planner.ros.execute_client import ExecuteError, execute_standalone, make_goal

    curve = load_curve(args.path)
    goal = make_goal(curve, args.method, args.limits, speed_scale=args.speed_scale,
                     v_max=args.v_max, a_max=args.a_max, j_max=args.j_max)
    tty = sys.stderr.isatty()

    def show(feedback: "ExecutePath.Feedback") -> None:
        line = progress_line(feedback)
        sys.stderr.write(("\r" + line) if tty else (line + "\n"))
        sys.stderr.flush()

    sys.stderr.write(f"toas execute: {args.path} ({args.method}); Ctrl-C stops the arm "
                     "along the path\n")
    try:
        outcome = execute_standalone(goal, on_feedback=show, timeout=args.timeout)
    except ExecuteError as exc:
        raise CliError(str(exc)) from None
    finally:
        if tty:
            sys.stderr.write("\n")
    if not outcome.accepted:
        # It ran: the server answered, and refused (exit 1, as any goal that
        # did not succeed; exit 2 is for what could not run at all).
        why = "goal rejected: an execution is running (preemption: reject)"
        return Failed({"status": outcome.status, "message": why}, (f"{outcome.status}: {why}",))
    report = result_report(outcome)
    if outcome.status != "SUCCEEDED":
        # The result on stdout as on success, and why on stderr (before, only
        # in the report).
        return Failed(report, (f"{outcome.status}: {report['message']}",))
    return report
