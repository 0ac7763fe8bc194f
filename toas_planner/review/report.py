"""The offline review of one recorded execution: PNG figures and ``summary.md``.

:func:`write_report` reads a bag (:func:`toas_planner.review.bag_data.load_execution`),
draws every figure the bag's topics allow (:mod:`toas_planner.review.figures`)
and writes ``summary.md`` with the table of figures, the figures it could
not draw and why, and the demo's summary numbers recomputed from the bag.

Time origin of the measured signals: the stamp of the first sent command
(``/joint_commands``); without that topic, the streamer's ``started`` time
from ``/diagnostics`` (wall clock, a few ms early).
"""

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from toas_planner.review import figures
from toas_planner.review.bag_data import (DIAGNOSTICS, JOINT_COMMANDS, JOINT_STATES,
                                          PLANNED_SPEED, command_counts, PLANNED_TRAJECTORY,
                                          SEGMENT_BOUNDARIES, VELOCITY_LIMIT, ExecutionData,
                                          PlannedJoints, load_execution)
from toas_planner.review.metrics import (DEFAULT_PERIOD_S, command_lateness_s, densify_polyline,
                                         increasing_samples, infer_limit_set, max_abs_ratio,
                                         percentiles_ms, resampled_derivative, sampling_period,
                                         tool_positions, windowed_speed)

if TYPE_CHECKING:  # deferred where used: Pinocchio load
    from toas_planner.kinematics.joint_limits import JointLimits
    from toas_planner.kinematics.robot import RobotModel

#: Name of the summary file written beside the figures.
SUMMARY_FILENAME = "summary.md"
#: Sub-intervals per planned sample for the path-deviation polyline (5 ms
#: samples are <= 0.5 mm apart at 0.1 m/s; 4 brings chords to ~0.1 mm).
PATH_DENSIFY = 4

#: Window of the measured tool speed in the speed figure (s).
SPEED_WINDOW_S = 0.05

#: (name, file, topics it needs, what it shows) of every review figure.
FIGURE_SPECS = (
    ("ee_speed", "ee_speed.png", (PLANNED_SPEED,),
     "Figure 7 style: planned (and measured) end-effector speed along arc length, with the "
     "velocity-limit curve and the segment boundaries."),
    ("joint_limits", "joint_velocity_acceleration.png", (PLANNED_TRAJECTORY,),
     "Figure 8 style: per joint planned and measured velocity and acceleration over time "
     "against the dashed limits, worst ratio |value|/limit annotated per panel."),
    ("joint_averages", "joint_averages.png", (PLANNED_TRAJECTORY,),
     "Figure 9 style: mean |joint velocity| and |joint acceleration| per joint, planned "
     "vs measured, as bars."),
    ("tracking_error", "tracking_error.png", (PLANNED_TRAJECTORY, JOINT_STATES),
     "Tables 3-5 metrics: end-effector position error, path deviation and orientation "
     "error of the measured joints (FK) over time, mean/max in the title."),
    ("arm_along_path", "arm_along_path.png", (PLANNED_TRAJECTORY,),
     "The arm (links as lines from FK of the measured joints, else the planned ones) at "
     "several instants with the planned tool path and the measured tool trace, in 3D and "
     "from the top."),
)
#: Instants at which the arm is drawn in arm_along_path.png.
ARM_INSTANTS = 6


@dataclass(frozen=True)
class ReviewFigure:
    """One PNG of a review.

    Attributes
    ----------
    name : str
        Figure key (``ee_speed``, ``joint_limits``, ``joint_averages``,
        ``tracking_error``).
    path : str
        The PNG written.
    caption : str
        What it shows.
    """

    name: str
    path: str
    caption: str


@dataclass(frozen=True)
class SkippedFigure:
    """A figure the bag could not support.

    Attributes
    ----------
    name : str
        Figure key.
    reason : str
        Which topics are missing.
    """

    name: str
    reason: str


@dataclass(frozen=True)
class ReviewReport:
    """Outcome of :func:`write_report`.

    Attributes
    ----------
    bag : str
    out_dir : str
    figures : tuple of ReviewFigure
        Figures written, in :data:`FIGURE_SPECS` order.
    skipped : tuple of SkippedFigure
        Figures not drawn.
    warnings : tuple of str
        Everything drawn with less than the full data, and why.
    summary : dict
        Demo-style numbers (JSON-serialisable; NaN where not derivable).
    summary_md : str
        Path of ``summary.md``.
    """

    bag: str
    out_dir: str
    figures: tuple[ReviewFigure, ...] = ()
    skipped: tuple[SkippedFigure, ...] = ()
    warnings: tuple[str, ...] = ()
    summary: dict[str, Any] = field(default_factory=dict)
    summary_md: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Return the report as a JSON-serialisable dict (NaN becomes None)."""
        def clean(value: Any) -> Any:
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            return value

        return {"bag": self.bag, "out_dir": self.out_dir,
                "figures": [{"name": f.name, "path": f.path, "caption": f.caption}
                            for f in self.figures],
                "skipped": [{"name": s.name, "reason": s.reason} for s in self.skipped],
                "warnings": list(self.warnings), "summary": clean(self.summary),
                "summary_md": self.summary_md}


def _missing(data: ExecutionData, topic: str) -> bool:
    """Return whether the review topic ``topic`` is absent from ``data``."""
    present = {
        PLANNED_SPEED: data.has_speed,
        PLANNED_TRAJECTORY: data.has_plan,
        JOINT_STATES: data.has_states,
        JOINT_COMMANDS: data.has_commands,
        VELOCITY_LIMIT: data.vlc_s is not None,
        SEGMENT_BOUNDARIES: data.segment_boundaries_s is not None,
        DIAGNOSTICS: data.streamer is not None,
    }
    return not present[topic]


def _topic_label(topic: str) -> str:
    return topic if topic.startswith("/") else f"/toas_planner/{topic}"


def _time_origin(data: ExecutionData, warnings: list[str]) -> int | None:
    """Return the stamp (int ns) the measured signals count from, or None."""
    if data.has_commands and data.command_stamp_ns is not None:
        return int(data.command_stamp_ns[0])
    started = (data.streamer or {}).get("started")
    if started:
        try:
            origin = int(round(float(started) * 1e9))
        except ValueError:
            origin = None
        if origin is not None:
            warnings.append(f"{JOINT_COMMANDS} missing: measured signals are aligned to the "
                            "streamer's start time from /diagnostics (a few ms early)")
            return origin
    return None


def _limits(plan: PlannedJoints, given: "JointLimits | None", robot: "RobotModel",
            warnings: list[str]) -> "tuple[JointLimits, dict[str, Any]]":
    from toas_planner.kinematics.joint_limits import LIMIT_SETS, load_joint_limits

    if given is not None:
        return given, {"limit_set": given.set_name, "limit_set_inferred": False}
    candidates = {name: load_joint_limits(name, robot) for name in LIMIT_SETS}
    guess = infer_limit_set(plan.qd, plan.qdd, candidates)
    if not guess.fits:
        warnings.append(f"the planned trajectory exceeds every limit set; drawn against "
                        f"{guess.name!r} (worst ratio {guess.worst_ratio[guess.name]:.3f})")
    return candidates[guess.name], {"limit_set": guess.name, "limit_set_inferred": True}


def _float(value: str | float) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def _execution_numbers(data: ExecutionData) -> dict[str, Any]:
    summary: dict[str, Any] = {}
    plan, states = data.plan, data.states
    if plan is not None:
        summary["planned_duration_s"] = float(plan.t[-1] - plan.t[0])
        summary["planned_samples"] = int(plan.t.size)
    if data.has_speed and data.speed_s is not None:
        summary["path_length_m"] = float(data.speed_s[-1])
    if data.segment_boundaries_s is not None:
        summary["segments"] = max(int(data.segment_boundaries_s.size) - 1, 0)
    streamer = data.streamer or {}
    summary.update(command_counts(data))
    summary["commands_recorded"] = int(data.message_counts.get(JOINT_COMMANDS, 0))
    for key in ("p50", "p99", "max"):
        if f"lateness_{key}_ms" in streamer:
            summary[f"lateness_{key}_ms"] = _float(streamer[f"lateness_{key}_ms"])
    if data.has_commands and data.command_stamp_ns is not None:
        period = sampling_period(plan.t) if plan is not None else DEFAULT_PERIOD_S
        late = percentiles_ms(command_lateness_s(data.command_stamp_ns, period))
        summary.update({f"stamp_lateness_{k}_ms": v for k, v in late.items()})
    if states is not None:
        delay = percentiles_ms(states.log_delay_s)
        summary["joint_state_record_delay_p50_ms"] = delay["p50"]
        summary["joint_state_record_delay_max_ms"] = delay["max"]
        summary["joint_states"] = int(states.stamp_ns.size)
    return summary


def write_report(bag: str | os.PathLike[str], out_dir: str | os.PathLike[str],
                 limits: str | None = None, robot: "RobotModel | None" = None) -> ReviewReport:
    """Draw the review figures of one recorded execution and write ``summary.md``.

    Parameters
    ----------
    bag : str or os.PathLike
        The execution's bag directory.
    out_dir : str or os.PathLike
        Directory for the PNGs and ``summary.md`` (created if needed).
    limits : str, optional
        Joint-limit set name; default: inferred from the planned trajectory
        (:func:`toas_planner.review.metrics.infer_limit_set`).
    robot : toas_planner.kinematics.robot.RobotModel, optional
        Default: the package URDF.

    Returns
    -------
    ReviewReport

    Raises
    ------
    ValueError
        If ``bag`` is not a readable bag, or ``limits`` is not a known set.
    """
    data = load_execution(bag)
    if robot is None:
        from toas_planner.kinematics.robot import RobotModel  # deferred: Pinocchio load
        robot = RobotModel.from_urdf()
    given: JointLimits | None = None
    if limits is not None:
        from toas_planner.kinematics.joint_limits import load_joint_limits
        given = load_joint_limits(limits, robot)  # bad names fail before any file is written
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    warnings: list[str] = []
    drawn: list[ReviewFigure] = []
    skipped: list[SkippedFigure] = []
    summary = _execution_numbers(data)
    plan, states = data.plan, data.states
    t0 = _time_origin(data, warnings) if states is not None else None

    measured_t: np.ndarray | None = None
    measured_qd: np.ndarray | None = None
    acc_t: np.ndarray | None = None
    measured_qdd: np.ndarray | None = None
    q_meas: np.ndarray | None = None
    tool_s: np.ndarray | None = None
    tool_speed: np.ndarray | None = None
    if states is not None:
        keep = increasing_samples(states.stamp_ns)
        # Seconds from the time origin, differenced in integer ns for precision.
        reference_ns = t0 if t0 is not None else int(states.stamp_ns[0])
        stamps = (states.stamp_ns[keep] - reference_ns) * 1e-9
        q_meas, qd_meas = states.q[keep], states.qd[keep]
        period = sampling_period(plan.t) if plan is not None else DEFAULT_PERIOD_S
        if t0 is not None:
            measured_t, measured_qd = stamps, qd_meas
            acc_t, measured_qdd = resampled_derivative(stamps, qd_meas, period)
        p_meas = tool_positions(robot, q_meas)
        travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p_meas, axis=0),
                                                                    axis=1))])
        tool_s, tool_speed = windowed_speed(stamps, travelled, period, SPEED_WINDOW_S)
    if plan is not None and t0 is None and states is not None:
        warnings.append(f"{JOINT_COMMANDS} and the streamer status missing: measured joint "
                        "signals cannot be aligned with the plan and are left out")

    def figure_ready(name: str, needs: tuple[str, ...]) -> bool:
        missing = [_topic_label(t) for t in needs if _missing(data, t)]
        if missing:
            skipped.append(SkippedFigure(name, f"missing topic(s): {', '.join(missing)}"))
        return not missing

    specs = {name: (file, needs, caption) for name, file, needs, caption in FIGURE_SPECS}

    def add(name: str, path: str | os.PathLike[str]) -> None:
        drawn.append(ReviewFigure(name, str(path), specs[name][2]))

    # Figure 7 style.
    file, needs, _ = specs["ee_speed"]
    if figure_ready("ee_speed", needs) and data.speed_s is not None \
            and data.speed_sd is not None:
        for topic in (VELOCITY_LIMIT, SEGMENT_BOUNDARIES):
            if _missing(data, topic):
                warnings.append(f"ee_speed drawn without {_topic_label(topic)} (missing)")
        add("ee_speed", figures.speed_profile_figure(
            out_dir / file, data.speed_s, data.speed_sd, data.vlc_s, data.vlc_v,
            data.segment_boundaries_s, tool_s, tool_speed,
            measured_label=(f"measured tool speed (FK of {JOINT_STATES}, "
                            f"{SPEED_WINDOW_S * 1e3:.0f} ms mean)"),
            title=f"End-effector speed along the path ({Path(data.bag_path).name})"))

    limit_set: JointLimits | None = None
    window: np.ndarray | None = None
    acc_window: np.ndarray | None = None
    if plan is not None:
        limit_set, limit_info = _limits(plan, given, robot, warnings)
        summary.update(limit_info)
        summary["max_planned_velocity_ratio"] = float(
            max_abs_ratio(plan.qd, limit_set.velocity).max())
        summary["max_planned_acceleration_ratio"] = float(
            max_abs_ratio(plan.qdd, limit_set.acceleration).max())
    if plan is not None and limit_set is not None and measured_t is not None \
            and measured_qd is not None and acc_t is not None and measured_qdd is not None:
        window = (measured_t >= 0.0) & (measured_t <= plan.t[-1])
        acc_window = (acc_t >= 0.0) & (acc_t <= plan.t[-1])
        summary["max_measured_velocity_ratio"] = float(
            max_abs_ratio(measured_qd[window], limit_set.velocity).max())
        summary["max_measured_acceleration_ratio"] = float(
            max_abs_ratio(measured_qdd[acc_window], limit_set.acceleration).max())

    # Figure 8 style.
    file, needs, _ = specs["joint_limits"]
    if figure_ready("joint_limits", needs) and plan is not None and limit_set is not None:
        if states is None:
            warnings.append(f"joint_limits drawn without measured curves ({JOINT_STATES} "
                            "missing)")
        add("joint_limits", figures.joint_limits_figure(
            out_dir / file, data.joint_names, plan.t, plan.qd, plan.qdd, limit_set.velocity,
            limit_set.acceleration, measured_t, measured_qd, acc_t, measured_qdd,
            title=f"Joint velocity and acceleration vs the {limit_set.set_name!r} limits"))

    # Figure 9 style: measured averages over the planned duration only, so the
    # rest before and after the motion does not dilute them.
    file, needs, _ = specs["joint_averages"]
    if figure_ready("joint_averages", needs) and plan is not None:
        add("joint_averages", figures.joint_averages_figure(
            out_dir / file, data.joint_names, plan.qd, plan.qdd,
            measured_qd[window] if window is not None and measured_qd is not None else None,
            measured_qdd[acc_window] if acc_window is not None and measured_qdd is not None
            else None,
            title="Average |joint velocity| and |joint acceleration| over the motion"))

    # Tables 3-5.
    file, needs, _ = specs["tracking_error"]
    if figure_ready("tracking_error", needs) and plan is not None:
        if t0 is None or measured_t is None or q_meas is None:  # (all three set together)
            skipped.append(SkippedFigure(
                "tracking_error", f"missing topic(s): {JOINT_COMMANDS} and the streamer "
                                  f"status on {DIAGNOSTICS} (no time origin)"))
        else:
            from toas_planner.kinematics.tracking_error import tracking_error

            path_points = densify_polyline(tool_positions(robot, plan.q), PATH_DENSIFY)
            error = tracking_error(robot, measured_t, q_meas, plan.t, plan.q, path_points)
            summary.update({f"tracking_{k}": v for k, v in error.summary().items()})
            add("tracking_error", figures.tracking_error_figure(
                out_dir / file, error, title="End-effector tracking error (measured joints "
                                             "through FK vs the plan at the same time)"))

    # The arm along the path: measured configurations during the motion when
    # they can be aligned with it, else the planned ones.
    file, needs, _ = specs["arm_along_path"]
    if figure_ready("arm_along_path", needs) and plan is not None:
        add("arm_along_path", _arm_figure(out_dir / file, data, robot, measured_t, q_meas))

    report = ReviewReport(bag=data.bag_path, out_dir=str(out_dir), figures=tuple(drawn),
                          skipped=tuple(skipped), warnings=tuple(warnings), summary=summary,
                          summary_md=str(out_dir / SUMMARY_FILENAME))
    (out_dir / SUMMARY_FILENAME).write_text(summary_markdown(report), encoding="utf-8")
    return report


@dataclass(frozen=True)
class ArmAlongPath:
    """What arm_along_path.png draws.

    Attributes
    ----------
    arms : numpy.ndarray
        (K, L, 3) link-frame origins at K instants (m, base frame), base
        first, tool last.
    times : numpy.ndarray
        (K,) time of each instant from the motion's start (s).
    path_points : numpy.ndarray
        (N, 3) planned tool positions (m).
    tool_trace : numpy.ndarray or None
        (M, 3) measured tool positions (m).
    source : str
        ``measured`` or ``planned``: where the K configurations come from.
    """

    arms: np.ndarray
    times: np.ndarray
    path_points: np.ndarray
    tool_trace: Optional[np.ndarray]
    source: str


def arm_along_path(data: ExecutionData, robot: "RobotModel",
                   measured_t: np.ndarray | None = None, q_meas: np.ndarray | None = None,
                   instants: int = ARM_INSTANTS) -> ArmAlongPath:
    """Return the arm at ``instants`` times evenly over the planned motion.

    Parameters
    ----------
    data : toas_planner.review.bag_data.ExecutionData
        With the planned trajectory.
    robot : toas_planner.kinematics.robot.RobotModel
    measured_t : numpy.ndarray, optional
        (M,) time of each measured joint state from the motion's start (s).
    q_meas : numpy.ndarray, optional
        (M, n) measured joints (rad, ``data.joint_names`` order). With
        ``measured_t``, the arm is drawn at the measured configurations
        nearest the instants; else at the planned ones.
    instants : int
        Number of configurations (>= 2).

    Returns
    -------
    ArmAlongPath

    Raises
    ------
    ValueError
        If ``data`` has no planned trajectory.
    """
    from toas_planner.kinematics.link_transforms import LinkTree
    from toas_planner.resources import urdf_path

    plan = data.plan
    if plan is None:
        raise ValueError(f"data: {data.bag_path} has no planned trajectory")
    tree = LinkTree.from_urdf_file(robot, urdf_path())
    scratch = robot.make_data()
    order = [list(data.joint_names).index(n) for n in robot.joint_names]
    t_end = float(plan.t[-1])
    wanted = np.linspace(0.0, t_end, int(instants))
    trace = None if q_meas is None else tool_positions(robot, q_meas[:, order])
    configurations: np.ndarray | None = None
    source = "planned"
    if q_meas is not None and measured_t is not None:
        window = (measured_t >= 0.0) & (measured_t <= t_end)
        if np.count_nonzero(window) >= len(wanted):
            t_w, q_w = measured_t[window], q_meas[window]
            picks = [int(np.argmin(np.abs(t_w - t))) for t in wanted]
            configurations, times, source = q_w[picks], t_w[picks], "measured"
            trace = tool_positions(robot, q_w[:, order])
    if configurations is None:
        picks = [int(np.argmin(np.abs(plan.t - t))) for t in wanted]
        configurations, times = plan.q[picks], plan.t[picks]
    arms = np.array([tree.link_positions(q[order], scratch) for q in configurations])
    return ArmAlongPath(arms=arms, times=np.asarray(times, dtype=float),
                        path_points=tool_positions(robot, plan.q[:, order]),
                        tool_trace=trace, source=source)


def _arm_figure(out_png: str | os.PathLike[str], data: ExecutionData, robot: "RobotModel",
                measured_t: np.ndarray | None, q_meas: np.ndarray | None) -> Path:
    arm = arm_along_path(data, robot, measured_t, q_meas)
    return figures.arm_along_path_figure(
        out_png, arm.arms, arm.times, arm.path_points, arm.tool_trace, arm_source=arm.source,
        title=f"The arm along the path ({Path(data.bag_path).name}): {len(arm.times)} "
              f"instants, {arm.source} joints")


def _fmt(value: object, spec: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return format(value, spec)


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """Return the demo's summary block recomputed from a bag (list of str).

    Parameters
    ----------
    summary : dict
        :attr:`ReviewReport.summary` (durations s, lengths m, lateness ms).
    """
    s = summary.get
    lines = ["toas report summary"]
    if "planned_duration_s" in summary:
        lines.append(f"  planned duration      {_fmt(s('planned_duration_s'), '.3f')} s over "
                     f"{_fmt(s('path_length_m'), '.4f')} m, {s('segments', 'n/a')} segments")
    if "commands_sent" in summary or "commands_recorded" in summary:
        lines.append(f"  commands              sent {s('commands_sent', 'n/a')}, received "
                     f"{s('commands_received', 'n/a')}, late {s('commands_late', 'n/a')}, lost "
                     f"{s('commands_lost', 'n/a')}"
                     + (f", pending {s('commands_pending')}" if s("commands_pending") else "")
                     + f" (recorded {s('commands_recorded', 0)})")
    if "lateness_p50_ms" in summary:
        lines.append(f"  send lateness         p50 {_fmt(s('lateness_p50_ms'), '.3f')} ms, p99 "
                     f"{_fmt(s('lateness_p99_ms'), '.3f')} ms, max "
                     f"{_fmt(s('lateness_max_ms'), '.3f')} ms (streamer, /diagnostics)")
    if "stamp_lateness_p50_ms" in summary:
        lines.append(f"  stamp lateness        p50 {_fmt(s('stamp_lateness_p50_ms'), '.3f')} ms,"
                     f" p99 {_fmt(s('stamp_lateness_p99_ms'), '.3f')} ms, max "
                     f"{_fmt(s('stamp_lateness_max_ms'), '.3f')} ms (command stamps vs an "
                     "ideal 5 ms grid, lower bound)")
    if "tracking_samples" in summary:
        lines += [
            f"  tracking error        position mean {_fmt(s('tracking_mean_position_m'), '.3e')}"
            f" m, max {_fmt(s('tracking_max_position_m'), '.3e')} m "
            f"({s('tracking_samples')} joint states)",
            f"                        orientation mean "
            f"{_fmt(s('tracking_mean_orientation_rad'), '.3e')} rad, max "
            f"{_fmt(s('tracking_max_orientation_rad'), '.3e')} rad",
            f"  path deviation        mean {_fmt(s('tracking_mean_path_deviation_m'), '.3e')} m,"
            f" max {_fmt(s('tracking_max_path_deviation_m'), '.3e')} m"]
    if "limit_set" in summary:
        how = "inferred" if s("limit_set_inferred") else "given"
        lines.append(f"  limit set             {s('limit_set')} ({how}); max planned ratio "
                     f"velocity {_fmt(s('max_planned_velocity_ratio'), '.4f')}, acceleration "
                     f"{_fmt(s('max_planned_acceleration_ratio'), '.4f')}")
    if "max_measured_velocity_ratio" in summary:
        lines.append(f"                        max measured ratio velocity "
                     f"{_fmt(s('max_measured_velocity_ratio'), '.4f')}, acceleration "
                     f"{_fmt(s('max_measured_acceleration_ratio'), '.4f')}")
    return lines


def summary_markdown(report: ReviewReport) -> str:
    """Return ``summary.md`` of a review: figures, skipped figures, warnings, numbers."""
    out = [f"# Review of `{Path(report.bag).name}`", "", f"Bag: `{report.bag}`", "",
           "## Figures", "", "| figure | file | shows |", "|---|---|---|"]
    for fig in report.figures:
        caption = fig.caption.replace("|", "\\|")  # a bare | would end the table cell
        out.append(f"| {fig.name} | [{Path(fig.path).name}]({Path(fig.path).name}) | "
                   f"{caption} |")
    if report.skipped:
        out += ["", "## Not drawn", ""]
        out += [f"- **{s.name}**: {s.reason}" for s in report.skipped]
    if report.warnings:
        out += ["", "## Warnings", ""]
        out += [f"- {w}" for w in report.warnings]
    out += ["", "## Summary", "", "```", *summary_lines(report.summary), "```", "",
            "| quantity | value |", "|---|---|"]
    for key, value in report.summary.items():
        text = _fmt(value, ".6g") if isinstance(value, float) else str(value)
        out.append(f"| {key} | {text} |")
    return "\n".join(out) + "\n"


__all__ = ["FIGURE_SPECS", "ArmAlongPath", "arm_along_path", "ReviewFigure", "SkippedFigure",
           "ReviewReport", "write_report",
           "summary_lines", "summary_markdown", "SUMMARY_FILENAME"]
