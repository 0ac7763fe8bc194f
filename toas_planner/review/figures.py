"""Review figures in the style of the paper's Figures 7-9 and Tables 3-5 (PNG, Agg).

Each function draws one figure from plain arrays, writes it to ``out_png``
and returns the path; none needs a display or ROS. Lines: planned solid,
measured thin; limits dashed; segment boundaries dashed black; the VLC
dotted grey (as in the paper).
"""

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from toas_planner.kinematics.tracking_error import TrackingError  # noqa: E402

#: Resolution of every review PNG (dots per inch).
DPI = 100
PLANNED_STYLE: dict[str, Any] = dict(color="tab:orange", linewidth=1.6)
MEASURED_STYLE: dict[str, Any] = dict(color="tab:blue", linewidth=0.8, alpha=0.75)
LIMIT_STYLE: dict[str, Any] = dict(color="0.35", linestyle="--", linewidth=1.0)
VLC_STYLE: dict[str, Any] = dict(color="0.55", linestyle=":", linewidth=1.6)
BOUNDARY_STYLE: dict[str, Any] = dict(color="black", linestyle="--", linewidth=0.7, alpha=0.7)


def _save(fig: Figure, out_png: str | os.PathLike[str]) -> Path:
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=DPI)
    return out_png


def draw_vlc_and_boundaries(ax: Axes, vlc_s: np.ndarray | None = None,
                            vlc_v: np.ndarray | None = None,
                            boundaries_s: np.ndarray | None = None) -> None:
    """Draw the VLC (dotted grey) and segment boundaries (dashed black) on ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    vlc_s, vlc_v : numpy.ndarray, optional
        (L,) arc length (m) and speed limit (m/s).
    boundaries_s : numpy.ndarray, optional
        (M+1,) segment boundaries (m); the interior ones are drawn.
    """
    if vlc_s is not None and vlc_v is not None and len(vlc_s):
        ax.plot(vlc_s, vlc_v, label="velocity-limit curve (VLC)", **VLC_STYLE)
    if boundaries_s is not None and len(boundaries_s) > 2:
        for k, s in enumerate(boundaries_s[1:-1]):
            ax.axvline(s, label="segment boundaries" if k == 0 else None, **BOUNDARY_STYLE)


def speed_profile_figure(out_png: str | os.PathLike[str], s: np.ndarray, sd: np.ndarray,
                         vlc_s: np.ndarray | None = None, vlc_v: np.ndarray | None = None,
                         boundaries_s: np.ndarray | None = None,
                         measured_s: np.ndarray | None = None,
                         measured_sd: np.ndarray | None = None, title: str = "",
                         measured_label: str = "measured tool speed") -> Path:
    """Figure 7: end-effector speed along arc length with the VLC and segments.

    Parameters
    ----------
    out_png : str or os.PathLike
    s, sd : numpy.ndarray
        (K,) planned arc length (m) and tool speed (m/s).
    vlc_s, vlc_v : numpy.ndarray, optional
        (L,) the velocity-limit curve (m, m/s).
    boundaries_s : numpy.ndarray, optional
        (M+1,) segment boundaries (m).
    measured_s, measured_sd : numpy.ndarray, optional
        (J,) distance travelled by the measured tool (m) and its speed (m/s).
    title : str
    measured_label : str
        Legend entry of the measured speed (say how it was smoothed).

    Returns
    -------
    pathlib.Path
    """
    fig = Figure(figsize=(10, 5.2))
    ax = fig.add_subplot()
    draw_vlc_and_boundaries(ax, vlc_s, vlc_v, boundaries_s)
    ax.plot(s, sd, label="planned tool speed", **PLANNED_STYLE)
    if measured_s is not None and measured_sd is not None and len(measured_s):
        ax.plot(measured_s, measured_sd, label=measured_label, **MEASURED_STYLE)
    top = max(float(np.max(sd)) if len(sd) else 0.0, 1e-6)
    ax.set_ylim(0.0, 1.35 * top)  # the VLC shoots up on straight pieces; keep the profile
    ax.set_xlim(0.0, float(np.max(s)) if len(s) else 1.0)
    ax.set_xlabel("arc length s (m)")
    ax.set_ylabel("end-effector speed (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "End-effector speed along the path", fontsize=10)
    fig.tight_layout()
    return _save(fig, out_png)


def _worst(values: npt.ArrayLike, limit: float) -> tuple[float, int | None]:
    """Return (ratio, sample index) of the largest |values| / limit, or (nan, None)."""
    magnitude = np.abs(np.asarray(values, dtype=float))
    if magnitude.size == 0 or np.all(np.isnan(magnitude)):
        return float("nan"), None
    k = int(np.nanargmax(magnitude))
    return float(magnitude[k] / limit), k


def joint_limits_figure(out_png: str | os.PathLike[str], joint_names: Sequence[str],
                        planned_t: np.ndarray, planned_qd: np.ndarray, planned_qdd: np.ndarray,
                        velocity_limit: np.ndarray, acceleration_limit: np.ndarray,
                        measured_t: np.ndarray | None = None,
                        measured_qd: np.ndarray | None = None,
                        measured_acc_t: np.ndarray | None = None,
                        measured_qdd: np.ndarray | None = None, title: str = "") -> Path:
    """Figure 8: per joint velocity and acceleration, planned and measured, against limits.

    Parameters
    ----------
    out_png : str or os.PathLike
    joint_names : sequence of str
        n names.
    planned_t : numpy.ndarray
        (N,) time from start (s).
    planned_qd, planned_qdd : numpy.ndarray
        (N, n) planned velocities (rad/s) and accelerations (rad/s^2).
    velocity_limit, acceleration_limit : numpy.ndarray
        (n,) symmetric limits (rad/s, rad/s^2), drawn dashed at +-limit.
    measured_t, measured_qd : numpy.ndarray, optional
        (M,) times from start (s) and (M, n) measured velocities.
    measured_acc_t, measured_qdd : numpy.ndarray, optional
        (K,) times from start (s) and (K, n) measured accelerations.
    title : str

    Returns
    -------
    pathlib.Path

    Notes
    -----
    Each panel names its worst ratio ``max |value| / limit`` (planned and
    measured) and marks the planned worst sample with a star.
    """
    n = len(joint_names)
    fig = Figure(figsize=(12, 2.0 * n + 1.2))
    axes = fig.subplots(n, 2, sharex=True, squeeze=False)
    worst_overall = (-1.0, "", "")
    for j, name in enumerate(joint_names):
        for col, (planned, limit, meas_t, measured, unit, quantity) in enumerate((
                (planned_qd, velocity_limit, measured_t, measured_qd, "rad/s", "velocity"),
                (planned_qdd, acceleration_limit, measured_acc_t, measured_qdd, "rad/s²",
                 "acceleration"))):
            ax = axes[j, col]
            lim = float(limit[j])
            if meas_t is not None and measured is not None and len(meas_t):
                ax.plot(meas_t, measured[:, j], label="measured", **MEASURED_STYLE)
            ax.plot(planned_t, planned[:, j], label="planned", **PLANNED_STYLE)
            ax.axhline(lim, label="limit", **LIMIT_STYLE)
            ax.axhline(-lim, **LIMIT_STYLE)
            ratio, k = _worst(planned[:, j], lim)
            text = f"planned max {ratio:.3f}·limit"
            if k is not None:
                ax.plot(planned_t[k], planned[k, j], marker="*", color="red", markersize=9)
                if ratio > worst_overall[0]:
                    worst_overall = (ratio, name, quantity)
            if measured is not None and len(measured):
                m_ratio, _ = _worst(measured[:, j], lim)
                text += f", measured {m_ratio:.3f}"
            ax.text(0.01, 0.97, text, transform=ax.transAxes, fontsize=7, va="top",
                    bbox=dict(boxstyle="round", facecolor="white", alpha=0.8, linewidth=0))
            ax.set_ylabel(f"{name}\n({unit})", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            low, high = ax.get_ylim()
            span = max(abs(low), abs(high), 1.15 * lim)
            ax.set_ylim(-span, span)
            if j == 0:
                ax.set_title(f"joint {quantity}", fontsize=10)
                ax.legend(loc="upper right", fontsize=7, ncol=3)
    for col in range(2):
        axes[-1, col].set_xlabel("time from start (s)")
    worst_text = (f"worst planned ratio {worst_overall[0]:.3f} ({worst_overall[1]} "
                  f"{worst_overall[2]})" if worst_overall[1] else "")
    fig.suptitle("; ".join(t for t in (title or "Joint velocity and acceleration vs limits",
                                       worst_text) if t), fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    return _save(fig, out_png)


def joint_averages_figure(out_png: str | os.PathLike[str], joint_names: Sequence[str],
                          planned_qd: np.ndarray, planned_qdd: np.ndarray,
                          measured_qd: np.ndarray | None = None,
                          measured_qdd: np.ndarray | None = None, title: str = "") -> Path:
    """Figure 9: average |joint velocity| and |joint acceleration| per joint as bars.

    Parameters
    ----------
    out_png : str or os.PathLike
    joint_names : sequence of str
    planned_qd, planned_qdd : numpy.ndarray
        (N, n) planned velocities (rad/s) and accelerations (rad/s^2).
    measured_qd, measured_qdd : numpy.ndarray, optional
        (M, n) and (K, n) measured velocities and accelerations.
    title : str

    Returns
    -------
    pathlib.Path
    """
    n = len(joint_names)
    x = np.arange(n)
    fig = Figure(figsize=(12, 4.6))
    axes = fig.subplots(1, 2)
    for ax, planned, measured, label, unit in (
            (axes[0], planned_qd, measured_qd, "velocity", "rad/s"),
            (axes[1], planned_qdd, measured_qdd, "acceleration", "rad/s²")):
        series = [("planned", planned, PLANNED_STYLE["color"])]
        if measured is not None and len(measured):
            series.append(("measured", measured, MEASURED_STYLE["color"]))
        width = 0.8 / len(series)
        for i, (name, values, color) in enumerate(series):
            means = np.nanmean(np.abs(np.asarray(values, dtype=float)), axis=0)
            ax.bar(x + (i - (len(series) - 1) / 2) * width, means, width, label=name,
                   color=color)
        ax.set_xticks(x, [str(name).replace("joint", "J") for name in joint_names])
        ax.set_ylabel(f"mean |joint {label}| ({unit})")
        ax.set_title(f"({'ab'[label == 'acceleration']}) average joint {label}", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title or "Average joint velocity and acceleration", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return _save(fig, out_png)


def tracking_metrics_title(summary: Mapping[str, Any]) -> str:
    """Return the Tables 3-5 metrics of a TrackingError summary as one title line."""
    return (f"position error mean {summary['mean_position_m']:.3e} m, max "
            f"{summary['max_position_m']:.3e} m | orientation error mean "
            f"{summary['mean_orientation_rad']:.3e} rad, max "
            f"{summary['max_orientation_rad']:.3e} rad\npath deviation mean "
            f"{summary['mean_path_deviation_m']:.3e} m, max "
            f"{summary['max_path_deviation_m']:.3e} m ({summary['samples']} joint states)")


def tracking_error_figure(out_png: str | os.PathLike[str], tracking: TrackingError,
                          title: str = "") -> Path:
    """End-effector position and orientation tracking error over time (Tables 3-5).

    Parameters
    ----------
    out_png : str or os.PathLike
    tracking : toas_planner.kinematics.tracking_error.TrackingError
        Errors of the measured joint states against the plan.
    title : str
        First title line; the metrics line is added below it.

    Returns
    -------
    pathlib.Path
    """
    fig = Figure(figsize=(11, 6.4))
    ax_p, ax_o = fig.subplots(2, 1, sharex=True)
    ax_p.plot(tracking.t, tracking.position_m * 1e3, label="position error |p - p_design|",
              color="tab:red", linewidth=1.0)
    ax_p.plot(tracking.t, tracking.path_deviation_m * 1e3,
              label="path deviation (distance to the path)", color="tab:green",
              linewidth=1.0)
    ax_p.set_ylabel("position (mm)")
    ax_p.legend(fontsize=8, loc="upper right")
    ax_p.grid(alpha=0.3)
    ax_o.plot(tracking.t, tracking.orientation_rad * 1e3, color="tab:purple", linewidth=1.0,
              label="orientation error angle(R_design^T R)")
    ax_o.set_ylabel("orientation (mrad)")
    ax_o.set_xlabel("time from start (s)")
    ax_o.legend(fontsize=8, loc="upper right")
    ax_o.grid(alpha=0.3)
    metrics = tracking_metrics_title(tracking.summary())
    fig.suptitle(f"{title or 'End-effector tracking error'}\n{metrics}", fontsize=9.5)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return _save(fig, out_png)


def arm_along_path_figure(out_png: str | os.PathLike[str], arms: npt.ArrayLike,
                          arm_times: npt.ArrayLike, path_points: npt.ArrayLike,
                          tool_trace: npt.ArrayLike | None = None, title: str = "",
                          arm_source: str = "planned") -> Path:
    """Draw the arm (links as lines from FK) at several instants, the path and the tool trace.

    A 3D view, the top view (x-y) and the front view (y-z, looking along
    -x: the plane of the paper's paths); the arm's colour goes from light
    (early) to dark (late), the tool is a red star, the base a black square.

    Parameters
    ----------
    out_png : str or os.PathLike
    arms : array_like
        (K, L, 3) link-frame origins (m, base frame), base first and tool
        last, at K instants
        (:meth:`toas_planner.kinematics.link_transforms.LinkTree.link_positions`).
    arm_times : array_like
        (K,) time of each instant (s), for the legend.
    path_points : array_like
        (P, 3) the planned tool path (m).
    tool_trace : array_like, optional
        (M, 3) the measured tool positions (m).
    title : str
    arm_source : str
        What the arm configurations are (``planned`` or ``measured``), for the legend.

    Returns
    -------
    pathlib.Path
    """
    from matplotlib import colormaps

    arms = np.asarray(arms, dtype=float)
    arm_times = np.asarray(arm_times, dtype=float)
    path_points = np.asarray(path_points, dtype=float)
    trace = None if tool_trace is None else np.asarray(tool_trace, dtype=float)
    fig = Figure(figsize=(17, 6.2))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    ax2 = fig.add_subplot(1, 3, 2)
    ax_front = fig.add_subplot(1, 3, 3)
    shades = colormaps["Blues"](np.linspace(0.35, 1.0, max(len(arms), 1)))
    for ax, axes in ((ax3, (0, 1, 2)), (ax2, (0, 1)), (ax_front, (1, 2))):
        coords = [path_points[:, i] for i in axes]
        ax.plot(*coords, color="tab:orange", linewidth=2.2, label="planned tool path")
        if trace is not None and len(trace):
            ax.plot(*[trace[:, i] for i in axes], color="tab:green", linewidth=1.0,
                    linestyle="--", label="measured tool trace (FK of /joint_states)")
        for k, (arm, shade) in enumerate(zip(arms, shades)):
            ax.plot(*[arm[:, i] for i in axes], color=shade, linewidth=2.4, marker="o",
                    markersize=3.5, label=f"arm ({arm_source}) at t = {arm_times[k]:.2f} s")
            ax.plot(*[arm[-1:, i] for i in axes], color="tab:red", marker="*", markersize=9)
        ax.plot(*[[0.0] for _ in axes], color="black", marker="s", markersize=8)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    # Equal scale on every axis, so the arm's proportions are true.
    everything = np.concatenate([arms.reshape(-1, 3), path_points, np.zeros((1, 3))])
    centre = (everything.max(axis=0) + everything.min(axis=0)) / 2.0
    half = (everything.max(axis=0) - everything.min(axis=0)).max() / 2.0 * 1.05
    ax3.set_xlim(centre[0] - half, centre[0] + half)
    ax3.set_ylim(centre[1] - half, centre[1] + half)
    ax3.set_zlim(max(centre[2] - half, -0.05), centre[2] + half)
    ax3.set_box_aspect((1, 1, 1))
    ax3.view_init(elev=18, azim=-60)
    ax3.set_title("3D view", fontsize=10)
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.grid(alpha=0.3)
    ax2.set_title("top view (x-y)", fontsize=10)
    ax_front.set_xlabel("y (m)")
    ax_front.set_ylabel("z (m)")
    ax_front.set_aspect("equal", adjustable="datalim")
    ax_front.grid(alpha=0.3)
    ax_front.set_title("front view (y-z)", fontsize=10)
    ax2.legend(fontsize=7, loc="best")
    fig.suptitle(title or "The arm along the path", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return _save(fig, out_png)


__all__ = ["arm_along_path_figure", "speed_profile_figure", "joint_limits_figure",
           "joint_averages_figure",
           "tracking_error_figure", "tracking_metrics_title", "draw_vlc_and_boundaries"]
