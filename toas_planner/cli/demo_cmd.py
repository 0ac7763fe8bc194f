"""``toas demo``: the whole ROS pipeline on a built-in path."""

import argparse
import sys
from collections.abc import Iterable
from typing import Any

from toas_planner.cli.errors import CliError, Subparsers
from toas_planner.planner.methods import executable_method_names


def register(subparsers: Subparsers) -> None:
    """Add the ``demo`` sub-command."""
    parser = subparsers.add_parser(
        "demo", help="run servo_bridge + planner_node, plan and execute a path, summarise")
    parser.add_argument("--path", default="diamond",
                        help="built-in path name or path YAML (default: diamond)")
    parser.add_argument("--limits", default="simulation",
                        help="joint-limit set: simulation (default) or experiment")
    parser.add_argument("--method", default="toas", choices=executable_method_names(),
                        help="planning method (default: toas)")
    parser.add_argument("--out", default=None,
                        help="directory for logs and bags (default: a new temp directory)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--bridge-param", action="append", default=[], metavar="NAME:=VALUE",
                        help="override a servo_bridge parameter of config/servo_bridge.yaml "
                             "(repeatable), e.g. watchdog_timeout_s:=2.0")
    parser.add_argument("--planner-param", action="append", default=[], metavar="NAME:=VALUE",
                        help="override a planner_node parameter of config/toas_planner.yaml "
                             "(repeatable), e.g. planning_timeout:=30.0")
    parser.set_defaults(handler=run)


def _node_params(option: str, items: Iterable[str]) -> list[str]:
    """Check ``NAME:=VALUE`` overrides; raise CliError naming ``option`` and a malformed one."""
    for item in items:
        name, sep, value = item.partition(":=")
        bare = name.replace("_", "").replace(".", "")
        if not sep or not name or not value or not bare.isalnum():
            raise CliError(f"{option} must be NAME:=VALUE, got {item!r}")
    return list(items)


def _print_summary(summary: dict[str, Any]) -> None:
    lines = [
        "toas demo summary",
        f"  planned duration      {summary['planned_duration_s']:.3f} s over "
        f"{summary['path_length_m']:.4f} m, {summary['segments']} segments",
        f"  planning time         {summary['planning_time_s'] * 1e3:.0f} ms",
        f"  approach to start     {summary['approach_s']:.3f} s (joint move from the arm's "
        "pose)",
        f"  commands              sent {summary['commands_sent']}, received "
        f"{summary['commands_received']}, late {summary.get('commands_late', 0)}, lost "
        f"{summary['commands_lost']}"
        + (f", pending {summary['commands_pending']}" if summary.get("commands_pending") else ""),
        f"  send lateness         p50 {summary['lateness_p50_ms']:.3f} ms, p99 "
        f"{summary['lateness_p99_ms']:.3f} ms, max {summary['lateness_max_ms']:.3f} ms",
    ]
    if "tracking_samples" in summary:
        lines += [
            f"  tracking error        position mean {summary['tracking_mean_position_m']:.3e}"
            f" m, max {summary['tracking_max_position_m']:.3e} m "
            f"({summary['tracking_samples']} joint states)",
            f"                        orientation mean "
            f"{summary['tracking_mean_orientation_rad']:.3e} rad, max "
            f"{summary['tracking_max_orientation_rad']:.3e} rad",
            f"  path deviation        mean {summary['tracking_mean_path_deviation_m']:.3e} m, "
            f"max {summary['tracking_max_path_deviation_m']:.3e} m",
        ]
    lines += [f"  drive faults          {summary['drive_faults']}",
              f"  bag                   {summary['bag']}",
              f"  logs                  {summary['logs']}"]
    print("\n".join(lines))


def run(args: argparse.Namespace) -> dict[str, Any] | None:
    """Run the demo; print its summary; exit non-zero on any failure."""
    from toas_planner.review.bag_data import tracking_from_bag
    from toas_planner.ros.demo import DemoError, run_demo

    try:
        summary = run_demo(args.path, args.limits, args.method, args.out,
                           log=lambda line: print(line, file=sys.stderr, flush=True),
                           bridge_params=_node_params("--bridge-param", args.bridge_param),
                           planner_params=_node_params("--planner-param", args.planner_param),
                           analyse_bag=tracking_from_bag)
    except DemoError as exc:
        raise CliError(str(exc).replace("\n", " | ")) from None
    if args.json:
        return summary
    _print_summary(summary)
    return None
