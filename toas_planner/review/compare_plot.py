"""The paper's Figure 7 overlay: several methods' tool speed along one path.

:func:`plot_comparison` draws the end-effector speed over arc length of
each :class:`toas_planner.planner.api.PlanResult` (TOAS solid, BLA dotted,
TSS dashed, TMP dash-dotted, as in the paper), the velocity-limit curve and
TOAS's segment boundaries, and a small table of durations.
"""

import os
from pathlib import Path
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from toas_planner.planner.methods import METHODS  # noqa: E402
from toas_planner.review.figures import DPI, draw_vlc_and_boundaries  # noqa: E402

if TYPE_CHECKING:
    from toas_planner.planner.api import PlanDiagnostics, PlanResult

#: Line style of the paper's methods (Figure 7; TMP and TOPP-RA added); a
#: registered method without one gets :func:`method_style`'s default.
METHOD_STYLES = {
    "toas": dict(color="#e6a700", linestyle="-", linewidth=2.0, label="TOAS"),
    "bla": dict(color="tab:blue", linestyle=":", linewidth=2.0, label="BLA"),
    "tss": dict(color="tab:red", linestyle="--", linewidth=1.6, label="TSS"),
    "tmp": dict(color="tab:green", linestyle="-.", linewidth=1.4, label="TMP"),
    "toppra": dict(color="tab:purple", linestyle=(0, (1, 1)), linewidth=1.2,
                   label="TOPP-RA"),
    "optimal": dict(color="black", linestyle=(0, (5, 2, 1, 2)), linewidth=1.2,
                    label="optimal"),
}
#: Order of the lines and table rows (the registry's); other keys follow in the given order.
METHOD_ORDER = tuple(METHODS)

_DEFAULT_COLORS = ("tab:brown", "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def method_style(method: str) -> dict[str, Any]:
    """Line style of ``method``: its own, or a distinct default with its registry label."""
    if method in METHOD_STYLES:
        return METHOD_STYLES[method]
    others = [m for m in METHOD_ORDER if m not in METHOD_STYLES]
    index = others.index(method) if method in others else len(others)
    label = METHODS[method].label if method in METHODS else method
    return dict(color=_DEFAULT_COLORS[index % len(_DEFAULT_COLORS)], linestyle="-",
                linewidth=1.2, label=label)


def _ordered(results: Mapping[str, "PlanResult"]) -> list[str]:
    known = [m for m in METHOD_ORDER if m in results]
    return known + [m for m in results if m not in known]


def _vlc_source(results: Mapping[str, "PlanResult"]) -> "PlanDiagnostics | None":
    """Return the diagnostics whose VLC and boundaries to draw (TOAS first)."""
    for method in ("toas", *results):
        result = results.get(method)
        if result is not None and len(result.diagnostics.vlc_s):
            return result.diagnostics
    return None


def duration_rows(results: dict[str, Any]) -> list[list[str]]:
    """Return the table rows ``[method, duration (s), vs TOAS, status]`` as strings.

    Parameters
    ----------
    results : dict
        Method -> PlanResult.

    Returns
    -------
    list of list of str
    """
    toas = results.get("toas")
    reference = (toas.trajectory.duration if toas is not None and toas.trajectory.n_samples
                 else None)
    rows = []
    for method in _ordered(results):
        result = results[method]
        traj = result.trajectory
        has_samples = traj.n_samples > 0
        duration = f"{traj.duration:.3f}" if has_samples else "-"
        if has_samples and reference and method != "toas":
            relative = f"{traj.duration / reference - 1.0:+.1%}"
        else:
            relative = ""
        style = method_style(method)
        rows.append([style.get("label", method), duration, relative, result.status.value])
    return rows


def plot_comparison(results: dict[str, Any], out_png: str | os.PathLike[str],
                    title: str = "") -> Path:
    """Draw the Figure 7 overlay of several plans of one path.

    Parameters
    ----------
    results : dict
        Method name (``toas``, ``bla``, ``tss``, ``tmp``, ``toppra`` or any)
        -> :class:`toas_planner.planner.api.PlanResult`; results without
        samples appear in the table only.
    out_png : str or os.PathLike
        The PNG to write (parent directories are created).
    title : str, optional
        Plot title.

    Returns
    -------
    pathlib.Path
        ``out_png``.

    Raises
    ------
    ValueError
        If ``results`` is empty or a value is not a PlanResult.
    """
    from toas_planner.planner.api import PlanResult

    if not results:
        raise ValueError("results must hold at least one method's PlanResult")
    for method, result in results.items():
        if not isinstance(result, PlanResult):
            raise ValueError(f"results[{method!r}] must be a PlanResult, got "
                             f"{type(result).__name__}")
    fig = Figure(figsize=(12, 5.4))
    grid = fig.add_gridspec(1, 2, width_ratios=(3.0, 1.3))
    ax = fig.add_subplot(grid[0, 0])
    source = _vlc_source(results)
    if source is not None:
        draw_vlc_and_boundaries(ax, source.vlc_s, source.vlc_v,
                                source.segment_boundaries_s if source.segments > 1 else None)
    top, length = 0.0, 0.0
    for method in _ordered(results):
        traj = results[method].trajectory
        if traj.n_samples == 0:
            continue
        style = dict(method_style(method))
        style["label"] = f"{style['label']} ({traj.duration:.3f} s)"
        ax.plot(traj.s, traj.sd, **style)
        top = max(top, float(np.max(traj.sd)))
        length = max(length, float(traj.s[-1]))
    ax.set_xlim(0.0, length if length > 0 else 1.0)
    ax.set_ylim(0.0, 1.3 * top if top > 0 else 1.0)  # the VLC is unbounded on straights
    ax.set_xlabel("arc length s (m)")
    ax.set_ylabel("end-effector speed (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "End-effector speed profiles along the path", fontsize=10)

    table_ax = fig.add_subplot(grid[0, 1])
    table_ax.axis("off")
    table = table_ax.table(cellText=duration_rows(results),
                           colLabels=["method", "duration (s)", "vs TOAS", "status"],
                           loc="center", cellLoc="center")
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.auto_set_column_width(col=list(range(4)))
    table.scale(1.0, 1.5)
    table_ax.set_title("execution time", fontsize=10)
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=DPI)
    return out_png


__all__ = ["plot_comparison", "duration_rows", "METHOD_STYLES", "METHOD_ORDER", "method_style"]
