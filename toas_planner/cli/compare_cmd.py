"""``toas compare NAME_OR_FILE``: run every method on one path and compare them."""

import argparse
from typing import Any

from toas_planner.cli.errors import Failed, Subparsers
from toas_planner.cli.plan_cmd import add_common_arguments
from toas_planner.path.library import load_curve
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.planner.methods import METHODS


def register(subparsers: Subparsers) -> None:
    """Add the ``compare`` sub-command to ``subparsers``."""
    parser = subparsers.add_parser(
        "compare", help=f"run {', '.join(METHODS)} on one path",
        description=__doc__.splitlines()[0])
    add_common_arguments(parser)
    parser.add_argument("--plot", metavar="FILE.png",
                        help="also draw the Figure 7 overlay (speed vs arc length, VLC, "
                             "durations) to this PNG")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> dict[str, Any] | Failed:
    """Return ``{"path", "limits", "methods": {method: plan report}, ...}``.

    :class:`~toas_planner.cli.errors.Failed` (exit code 1, the same report)
    when a method feasible by construction (the executable ones: ``toas``,
    ``bla``, ...) did not plan; a baseline that breaks a limit or finds
    nothing (``limits_violated``, TOPP-RA ``infeasible``) is what the
    comparison shows, not a failure of the command.

    Besides the TOAS ratios, ``over_optimal`` maps every registered method
    to its duration over ``optimal``'s.

    Each method's report has the ``toas plan`` keys; the ``tmp`` entry adds
    ``eq28_drift_m`` (how far the raw Eq. 28 update would have drifted).
    With ``--plot`` the report adds ``plot``, the PNG written by
    :func:`toas_planner.review.compare_plot.plot_comparison`.
    """
    plot_path = getattr(args, "plot", None)
    if plot_path is not None and not str(plot_path).lower().endswith(".png"):
        raise ValueError(f"--plot must name a .png file, got {plot_path!r}")
    curve = load_curve(args.name_or_file)
    methods, results = {}, {}
    for method in METHODS:
        result = plan(PlanRequest(curve=curve, method=method, limits=args.limits,
                                  seed=args.seed, report_eq28_drift=(method == "tmp")))
        results[method] = result
        report = result.summary()
        report["stage_times_s"] = result.diagnostics.stage_times
        if result.diagnostics.eq28_drift is not None:
            report["eq28_drift_m"] = result.diagnostics.eq28_drift.max_m
        methods[method] = report
    toas, bla, tss, toppra, optimal = (methods.get(m, {}).get("duration_s")
                                       for m in ("toas", "bla", "tss", "toppra", "optimal"))
    comparison = {"path": args.name_or_file, "limits": args.limits, "methods": methods,
                  "toas_vs_bla_saving": 1.0 - toas / bla if bla and toas else None,
                  "toas_vs_tss_saving": 1.0 - toas / tss if tss and toas else None,
                  "toas_over_toppra": toas / toppra if toppra and toas else None,
                  "toas_over_optimal": toas / optimal if optimal and toas else None,
                  # Every registered method against the jerk-limited optimum
                  # (None where either failed): a new method appears here too.
                  "over_optimal": {
                      m: (r["duration_s"] / optimal
                          if optimal and r.get("duration_s") else None)
                      for m, r in methods.items()}}
    if plot_path is not None:
        from toas_planner.review.compare_plot import plot_comparison

        comparison["plot"] = str(plot_comparison(
            results, plot_path, title=f"{args.name_or_file}: end-effector speed "
                                      f"({args.limits} limits)"))
    failed = tuple(f"{method}: {result.reason}" for method, result in results.items()
                   if METHODS[method].feasible_by_construction and not result.ok)
    return Failed(comparison, failed) if failed else comparison
