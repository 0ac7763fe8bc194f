"""``toas bench``: run the benchmark suite and write its report."""

import argparse
from pathlib import Path
from typing import Any

from toas_planner.cli.errors import Subparsers


def register(subparsers: Subparsers) -> None:
    """Add the ``bench`` sub-command."""
    parser = subparsers.add_parser("bench", help="run the benchmark suite")
    parser.add_argument("--only", action="append", metavar="NAME",
                        help="run only this benchmark (repeatable)")
    parser.add_argument("--out", type=Path, default=Path("bench"),
                        help="directory for results.json and results.md (default: bench)")
    parser.add_argument("--update-readme", type=Path, metavar="README",
                        help="also replace the README's generated performance section")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("--jobs", type=_jobs, default=1, metavar="N",
                        help="worker processes for benchmarks of independent plans "
                             "(the path suite); default 1")
    parser.set_defaults(handler=run)


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def run(args: argparse.Namespace) -> dict[str, Any] | None:
    """Run the benchmarks; return the report (printed by the dispatcher)."""
    from toas_planner.benchmarks.runner import run_benchmarks, update_readme, write_report

    if args.update_readme is not None and not args.update_readme.is_file():
        raise ValueError(f"--update-readme: {args.update_readme} is not a file")
    report = run_benchmarks(args.only, jobs=args.jobs)
    json_path, md_path = write_report(report, args.out)
    if args.update_readme is not None:
        update_readme(args.update_readme, md_path.read_text())
    if args.json:
        return report
    print(md_path.read_text(), end="")
    print(f"\nwritten: {json_path}, {md_path}")
    return None
