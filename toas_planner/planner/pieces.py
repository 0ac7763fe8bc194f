"""Plan a path with tangent corners or cusps as pieces that rest at each of them.

:func:`toas_planner.path.split.split_curve` cuts the curve where it has no
tangent; every piece is planned on its own by the same method (its IK
starts from the joint angles the previous piece ended with, so q is
continuous across the split), starts and ends at rest (the path speed a
finite jerk admits across a tangent jump is 0), and the pieces' samples
are chained: piece i+1's sample 0 is piece i's last sample. The chained
trajectory is verified again as a whole, so a jump at a junction would
show as a violation there.
"""

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from toas_planner.arrays import readonly as _frozen
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.split import split_curve
from toas_planner.planner.verify import verify_samples

if TYPE_CHECKING:
    from toas_planner.kinematics.joint_limits import JointLimits
    from toas_planner.path.split import CurvePiece
    from toas_planner.planner.api import PlanRequest, PlanResult, PlanStatus


def split_request(request: "PlanRequest") -> "tuple[CurvePiece, ...] | None":
    """Return the request's curve pieces, or None when it needs no split.

    Parameters
    ----------
    request : PlanRequest

    Returns
    -------
    tuple of CurvePiece or None
    """
    if request.curve is not None:
        curve = request.curve
    else:
        assert request.path is not None  # PlanRequest holds exactly one of the two
        curve = request.path.curve
    pieces = split_curve(curve)
    if len(pieces) == 1 and pieces[0].start_kind == "end" and pieces[0].end_kind == "end":
        return None
    return pieces


def plan_pieces(request: "PlanRequest", pieces: "tuple[CurvePiece, ...]",
                plan_one: "Callable[[PlanRequest], PlanResult]", limits: "JointLimits",
                make_result: "Callable[..., PlanResult]",
                status_type: "type[PlanStatus]") -> "PlanResult":
    """Plan every piece with ``plan_one`` and chain the results.

    Parameters
    ----------
    request : PlanRequest
        The caller's request (its ``v_start`` applies to the first piece,
        ``v_end`` to the last; every split point is passed at rest).
    pieces : tuple of CurvePiece
    plan_one : callable
        ``PlanRequest -> PlanResult`` for one unsplit path.
    limits : JointLimits
        The limits the chained samples are verified against.
    make_result : callable
        :func:`toas_planner.planner.api.plan_result` (flat fields ->
        ``PlanResult``).
    status_type : type
        ``PlanStatus`` (both passed in: this module is imported by
        :mod:`toas_planner.planner.api`).

    Returns
    -------
    PlanResult
        On failure of a piece: that piece's status and message, prefixed
        with the piece and its arc-length range on the whole path, and
        ``diagnostics.failed_s`` on the whole path.
    """
    results: list[PlanResult] = []
    offsets: list[float] = []
    offset = 0.0
    q_start = request.q_start
    n = len(pieces)
    stage_times: dict[str, float] = {}
    for i, piece in enumerate(pieces):
        path = ArcLengthPath(piece.curve)
        sub = dataclasses.replace(
            request, curve=None, path=path, q_start=q_start,
            v_start=request.v_start if i == 0 else 0.0,
            v_end=request.v_end if i == n - 1 else 0.0)
        result = plan_one(sub)
        diag = result.diagnostics
        for name, seconds in diag.stage_times.items():
            stage_times[name] = stage_times.get(name, 0.0) + seconds
        where = (f"piece {i + 1} of {n} (s = {offset:.4f} .. {offset + path.length:.4f} m, "
                 f"from a {piece.start_kind} to a {piece.end_kind})")
        if result.status is not status_type.SUCCESS and result.trajectory.n_samples == 0:
            failed_s = None if diag.failed_s is None else offset + diag.failed_s
            return dataclasses.replace(
                result, message=f"{where}: {result.message}",
                diagnostics=dataclasses.replace(
                    diag, failed_s=failed_s, stage_times=stage_times,
                    planning_time=sum(r.diagnostics.planning_time for r in results)
                    + diag.planning_time))
        results.append(result)
        offsets.append(offset)
        offset += path.length
        q_start = result.trajectory.q[-1]
    return _chain(results, offsets, pieces, limits, stage_times, make_result, status_type)


def _chain(results: "list[PlanResult]", offsets: list[float], pieces: "tuple[CurvePiece, ...]",
           limits: "JointLimits", stage_times: dict[str, float],
           make_result: "Callable[..., PlanResult]",
           status_type: "type[PlanStatus]") -> "PlanResult":
    first = results[0]
    ts = first.trajectory.ts
    parts: dict[str, list[np.ndarray]] = {name: [] for name in ("s", "sd", "sdd", "q", "qd",
                                                                "qdd")}
    vlc_s: list[np.ndarray] = []
    vlc_v: list[np.ndarray] = []
    vlc_used: list[np.ndarray] = []
    bounds: list[np.ndarray] = []
    t_offset = 0.0
    continuous = 0.0
    for k, (result, off) in enumerate(zip(results, offsets)):
        traj, diag = result.trajectory, result.diagnostics
        start = 0 if k == 0 else 1  # sample 0 repeats the previous piece's last
        parts["s"].append(np.asarray(traj.s[start:]) + off)
        for name in ("sd", "sdd", "q", "qd", "qdd"):
            parts[name].append(np.asarray(getattr(traj, name))[start:])
        vlc_s.append(np.asarray(diag.vlc_s) + off)
        vlc_v.append(diag.vlc_v)
        vlc_used.append(diag.vlc_used)
        bounds.append(np.asarray(diag.segment_boundaries_s) + off)
        continuous = t_offset + diag.continuous_duration
        t_offset += traj.duration
    arrays = {name: np.concatenate(chunks) for name, chunks in parts.items()}
    t = np.arange(arrays["s"].size) * ts
    report = verify_samples(arrays["q"], ts, limits, s=arrays["s"], qd=arrays["qd"],
                            qdd=arrays["qdd"])
    failed = [i for i, r in enumerate(results) if r.status is not status_type.SUCCESS]
    if failed:
        i = failed[0]
        status = results[i].status
        message = (f"piece {i + 1} of {len(results)} (from s = {offsets[i]:.4f} m): "
                   f"{results[i].message}")
    elif report.ok:
        status, message = status_type.SUCCESS, ""
    else:
        strict = any(r.status is status_type.SUCCESS for r in results)
        status = status_type.INFEASIBLE if strict else status_type.LIMITS_VIOLATED
        assert report.first_violation is not None  # a report that is not ok has one
        message = f"at a junction of pieces: {report.first_violation.describe()}"
    first_violation = report.first_violation
    return make_result(
        status=status, method=first.method, message=message, t=_frozen(t),
        s=_frozen(arrays["s"]), sd=_frozen(arrays["sd"]), sdd=_frozen(arrays["sdd"]),
        q=_frozen(arrays["q"]), qd=_frozen(arrays["qd"]), qdd=_frozen(arrays["qdd"]),
        joint_names=first.trajectory.joint_names, duration=float(t[-1]),
        continuous_duration=float(continuous),
        segments=int(sum(r.diagnostics.segments for r in results)),
        segment_boundaries_s=_frozen(np.unique(np.concatenate(bounds))),
        planning_time=float(sum(r.diagnostics.planning_time for r in results)),
        stage_times=stage_times, verification=report,
        vlc_s=_frozen(np.concatenate(vlc_s)), vlc_v=_frozen(np.concatenate(vlc_v)),
        vlc_used=_frozen(np.concatenate(vlc_used)), vlc_kind=first.diagnostics.vlc_kind,
        repair_iterations=int(sum(r.diagnostics.repair_iterations for r in results)),
        max_piece_repair_iterations=int(max(r.diagnostics.max_piece_repair_iterations
                                            for r in results)),
        failed_s=None if report.ok or first_violation is None else first_violation.s_m,
        failed_joint=None if report.ok or first_violation is None
        else first_violation.joint_name,
        ts=ts, rest_points_s=_frozen(offsets[1:]))
