"""``toas report BAG_DIR --out DIR``: review figures and summary.md from a recorded bag."""

import argparse
import sys
from typing import Any

from toas_planner.cli.errors import CliError, Subparsers


def register(subparsers: Subparsers) -> None:
    """Add the ``report`` sub-command to ``subparsers``."""
    parser = subparsers.add_parser(
        "report", help="PNG figures and summary.md for offline review of a recorded bag",
        description=__doc__.splitlines()[0])
    parser.add_argument("bag", metavar="BAG_DIR", help="bag directory of one execution")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="directory for the PNGs and summary.md (created if needed)")
    parser.add_argument("--limits", default=None,
                        help="joint-limit set to draw (default: inferred from the plan)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> dict[str, Any] | None:
    """Write the review; return its figures, skipped figures, warnings and numbers.

    Every figure that could not be drawn, and every figure drawn with less
    than the full data, is also a ``toas report: warning:`` line on stderr.
    """
    from pathlib import Path

    from toas_planner.review.report import summary_lines, write_report

    bag = Path(args.bag)
    if not bag.exists():
        raise CliError(f"bag {str(bag)!r} does not exist")
    if not bag.is_dir():
        raise CliError(f"{str(bag)!r} is not a directory (expected a bag directory)")
    report = write_report(bag, args.out, limits=args.limits)
    for skipped in report.skipped:
        sys.stderr.write(f"toas report: warning: {skipped.name} not drawn: {skipped.reason}\n")
    for warning in report.warnings:
        sys.stderr.write(f"toas report: warning: {warning}\n")
    result = report.to_dict()
    if args.json:
        return result
    lines = summary_lines(report.summary)
    lines += ["figures"] + [f"  {f.path}" for f in report.figures]
    lines += [f"not drawn: {s.name} ({s.reason})" for s in report.skipped]
    lines.append(f"summary   {report.summary_md}")
    print("\n".join(lines))
    return None
